"""The package's layering, read from its import graph, and a wheel that works on its own."""

import ast
import importlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
STAGES = ("pour_gym.world", "pour_gym.liquid", "pour_gym.sensing", "pour_gym.env", "pour_gym.task")


def _modules(package: str) -> dict[str, Path]:
    root = REPO / package
    out = {}
    for path in root.rglob("*.py"):
        rel = path.relative_to(REPO).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        out[".".join(parts)] = path
    return out


def _imports(path: Path, module: str) -> set[str]:
    """Every module a file imports (absolute names; relative imports resolved)."""
    tree = ast.parse(path.read_text())
    pkg = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join([*up, base] if base else up)
            found.add(base)
            found.update(f"{base}.{a.name}" for a in node.names)
    return found


def _graph():
    mods = {**_modules("pour_gym"), **_modules("agents")}
    return {m: {i for i in _imports(p, m) if i in mods} for m, p in mods.items()}


def test_every_module_imports():
    for name in _modules("pour_gym"):
        importlib.import_module(name)


def test_imports_run_one_way():
    graph = _graph()
    for mod, deps in graph.items():
        if mod.startswith(STAGES):
            bad = {d for d in deps if d.startswith(("pour_gym.commands", "agents"))}
            assert not bad, f"stage {mod} imports {bad}"
        if mod.startswith("pour_gym") and not mod.startswith("pour_gym.commands"):
            assert not {d for d in deps if d.startswith("agents")}, mod
        if mod.startswith("agents"):
            assert not {d for d in deps if d.startswith("pour_gym.commands")}, mod
    # The world never imports the sensing or the env; the liquid never the sensing or the env.
    order = ["pour_gym.world", "pour_gym.liquid", "pour_gym.sensing", "pour_gym.env"]
    for i, layer in enumerate(order):
        above = tuple(order[i + 1 :])
        for mod, deps in graph.items():
            if mod.startswith(layer) and mod != "pour_gym.world.world":
                assert not {d for d in deps if d.startswith(above)}, (mod, deps)
    # pour_gym.world.world joins scene and liquid: it may import the liquid, nothing above.
    assert not {d for d in graph["pour_gym.world.world"] if d.startswith(tuple(order[2:]))}


def test_no_import_cycle():
    graph = _graph()
    state: dict[str, int] = {}

    def visit(m, path):
        state[m] = 1
        for d in graph[m]:
            if state.get(d) == 1:
                raise AssertionError(f"import cycle: {' -> '.join([*path, m, d])}")
            if d not in state:
                visit(d, [*path, m])
        state[m] = 2

    for m in graph:
        if m not in state:
            visit(m, [])


def test_only_the_scene_imports_pybullet():
    users = [m for m, p in _modules("pour_gym").items() if "pybullet" in _imports(p, m)]
    assert users == ["pour_gym.world.scene"]


def test_no_caches_or_build_files_tracked():
    files = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True)
    if files.returncode != 0:
        pytest.skip("not a git checkout")
    cache = (".nbi", ".nbc", ".pyc")
    bad = [
        f
        for f in files.stdout.splitlines()
        if "__pycache__" in f or f.endswith(cache) or "egg-info" in f
    ]
    assert not bad


def test_wheel_installs_and_evaluates_outside_the_repo(tmp_path):
    """Build the wheel, install it into a fresh venv (which sees this environment's third-party
    packages through a .pth line, not its pour_gym), and run a short evaluation from a folder
    outside the repository."""
    import site

    wheels = tmp_path / "wheels"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", ".", "--no-deps", "-q", "-w", wheels],
        cwd=REPO,
        check=True,
    )
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", venv], check=True)
    py = venv / "bin" / "python"
    purelib = subprocess.run(
        [py, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    # Directories named in a .pth join sys.path, but their own .pth files (this checkout's
    # editable install) are not processed.
    Path(purelib, "deps.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    wheel = next(wheels.glob("pour_gym-*.whl"))
    subprocess.run(
        [py, "-m", "pip", "install", "-q", "--no-deps", "--force-reinstall", wheel], check=True
    )
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    where = subprocess.run(
        [py, "-c", "import pour_gym; print(pour_gym.__file__)"],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    assert str(REPO) not in where.stdout, where.stdout  # the wheel's copy, not the checkout
    r = subprocess.run(
        [
            venv / "bin" / "pour-gym",
            "evaluate",
            "--experiment",
            "liquids",
            "--pours",
            "1",
            "--liquid-model",
            "flow",
            "--workers",
            "1",
            "--out",
            "out",
        ],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    rows = (work / "out" / "pours.csv").read_text().splitlines()
    assert len(rows) == 6  # header + 5 pours


def test_every_break_check_names_a_line_of_the_code_and_its_table_row():
    """Each break of ``tests/break_checks.py`` changes a line that is in its file exactly once
    (a break whose line has changed would break nothing), and ``docs/break_checks.md`` has its
    row."""
    sys.path.insert(0, str(REPO / "tests"))
    try:
        breaks = importlib.import_module("break_checks").BREAKS
    finally:
        sys.path.remove(str(REPO / "tests"))
    stale = [
        (name, rel) for name, rel, code, _, _ in breaks if (REPO / rel).read_text().count(code) != 1
    ]
    assert not stale
    table = (REPO / "docs" / "break_checks.md").read_text()
    rows = {line.split(" | ")[0][2:] for line in table.splitlines() if line.startswith("| ")}
    assert {b[0] for b in breaks} <= rows
    assert len(rows - {"behaviour broken"}) == len(breaks)
