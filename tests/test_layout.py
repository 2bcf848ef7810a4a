"""The package's layering, read from its import graph, and a wheel that works on its own."""

import ast
import importlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
STAGES = (
    "pour_gym.world",
    "pour_gym.liquid",
    "pour_gym.sim",
    "pour_gym.sensing",
    "pour_gym.env",
    "pour_gym.task",
)
#: The longest function outside the compiled kernels, lines.
MAX_FUNCTION_LINES = 120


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
        if not name.endswith(".__main__"):  # a script: importing it runs it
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
    # Each floor imports only the floors below it: the world nothing of pour_gym but itself,
    # the liquid the world, the simulation (scene and liquid advanced together) both.
    order = [
        "pour_gym.world",
        "pour_gym.liquid",
        "pour_gym.sim",
        "pour_gym.sensing",
        "pour_gym.env",
    ]
    for i, layer in enumerate(order):
        above = tuple(order[i + 1 :])
        for mod, deps in graph.items():
            if mod.startswith(layer):
                assert not {d for d in deps if d.startswith(above)}, (mod, deps)
    world = {d for m, deps in graph.items() if m.startswith("pour_gym.world") for d in deps}
    assert all(d.startswith("pour_gym.world") for d in world), world
    # The task's rules are applied above the liquid, which is given a validated fill.
    liquid = {d for m, deps in graph.items() if m.startswith("pour_gym.liquid") for d in deps}
    assert not {d for d in liquid if d.startswith("pour_gym.task")}, liquid


#: The scored quantity's readers: the ruler's height (the cup's volume through its height
#: function) and the task's scoring.
SCORING = {"true_cup_height_mm", "_cup_height_mm", "true_height_mm", "pour_gym.task"}


def _names(node: ast.AST) -> set[str]:
    """Every attribute and name a piece of code reads, and the modules it imports."""
    out = set()
    for n in ast.walk(node):
        if isinstance(n, ast.Attribute):
            out.add(n.attr)
        elif isinstance(n, ast.Name):
            out.add(n.id)
        elif isinstance(n, ast.ImportFrom):
            out.add(n.module or "")
        elif isinstance(n, ast.Import):
            out.update(a.name for a in n.names)
    return out


def test_the_sensing_never_reads_the_score():
    """Neither the sensing package nor what a liquid gives the camera (``view`` and every
    method of its class it calls, transitively) reads the scored height."""
    for mod, path in _modules("pour_gym/sensing").items():
        assert not _names(ast.parse(path.read_text())) & SCORING, mod
    methods: dict[str, ast.FunctionDef] = {}
    for path in (REPO / "pour_gym" / "liquid").glob("*.py"):
        for cls in ast.walk(ast.parse(path.read_text())):
            if isinstance(cls, ast.ClassDef):
                for f in cls.body:
                    if isinstance(f, ast.FunctionDef):
                        methods[f"{cls.name}.{f.name}"] = f
    todo = [k for k in methods if k.endswith((".view", "._view"))]
    assert len(todo) >= 3  # the interface's and both models'
    seen = set()
    while todo:
        key = todo.pop()
        if key in seen:
            continue
        seen.add(key)
        names = _names(methods[key])
        assert not names & SCORING, (key, names & SCORING)
        # The methods it calls on self, in any liquid class (a model's or the interface's).
        called = {
            n.func.attr
            for n in ast.walk(methods[key])
            if isinstance(n, ast.Call)
            and isinstance(n.func, ast.Attribute)
            and isinstance(n.func.value, ast.Name)
            and n.func.value.id == "self"
        }
        todo += [k for k in methods if k.split(".")[1] in called]
    assert {"FlowLiquid.cup_surface_mm", "FlowLiquid.surface_z"} <= seen
    # The surfaces the models hand over are built in pour_gym.liquid.surface, which reads
    # particles and the stream only.
    surface = ast.parse((REPO / "pour_gym" / "liquid" / "surface.py").read_text())
    assert not _names(surface) & SCORING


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


def test_no_function_is_longer_than_a_page_outside_the_kernels():
    """Functions of more than MAX_FUNCTION_LINES lines are numba kernels only (one compiled
    call per pass over the particles is their speed)."""
    long = []
    for path in [*(REPO / "pour_gym").rglob("*.py"), *(REPO / "agents").rglob("*.py")]:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                compiled = any("njit" in ast.unparse(d) for d in node.decorator_list)
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES and not compiled:
                    long.append((path.relative_to(REPO).as_posix(), node.name, n))
    assert not long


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


def _wheel_venv(tmp_path: Path) -> Path:
    """A fresh venv with the wheel built from this checkout installed in it (its third-party
    packages seen through a .pth line of this environment's site-packages, not its pour_gym).
    Returns the venv's bin folder."""
    import site

    # Built from a copy of the files git keeps (a clean clone's), so that nothing ignored (an
    # old build/ folder, caches) can reach the wheel.
    src = tmp_path / "src"
    files = (
        subprocess.run(
            ["git", "ls-files", "-co", "--exclude-standard", "-z"],
            cwd=REPO,
            capture_output=True,
            check=True,
        )
        .stdout.decode()
        .split("\0")
    )
    for rel in filter(None, files):
        if (REPO / rel).is_file():
            (src / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / rel, src / rel)
    wheels = tmp_path / "wheels"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", ".", "--no-deps", "-q", "-w", wheels],
        cwd=src,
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
    return venv / "bin"


WHEEL_CHECK = """
import gymnasium as gym
import pour_gym
from agents.loader import AGENTS, agent_files, load_agent

assert "site-packages" in pour_gym.__file__, pour_gym.__file__
for spec in AGENTS:
    if not spec.endswith(":PATH"):
        agent = load_agent(spec)
        assert all(f.is_file() for f in agent_files(spec)), spec
        print(spec, type(agent).__name__)
env = gym.make("Pour-v1")
obs, info = env.reset(seed=0)
assert env.observation_space.contains(obs)
print("Pour-v1", info["liquid"], pour_gym.__version__)
"""


@pytest.mark.heavy
def test_wheel_installs_and_runs_every_shipped_agent_outside_the_repo(tmp_path):
    """Build the wheel, install it into a fresh venv, and from a folder outside the repository:
    ``load_agent`` for every shipped agent, ``gym.make("Pour-v1")``, and ``pour-gym evaluate``
    with every shipped agent (one pour per condition of the liquids experiment)."""
    sys.path.insert(0, str(REPO))
    from agents.loader import AGENTS

    shipped = [a for a in AGENTS if not a.endswith(":PATH")]
    bin_ = _wheel_venv(tmp_path)
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    r = subprocess.run(
        [bin_ / "python", "-c", WHEEL_CHECK], cwd=work, env=env, capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert str(REPO) not in r.stdout, r.stdout  # the wheel's copy, not the checkout
    assert [line.split()[0] for line in r.stdout.splitlines()] == [*shipped, "Pour-v1"]
    for agent in shipped:
        out = work / agent
        r = subprocess.run(
            [
                bin_ / "pour-gym", "evaluate", "--agent", agent, "--experiment", "liquids",
                "--pours", "1", "--liquid-model", "flow", "--workers", "1", "--out", out,
            ],
            cwd=work,
            env=env,
            capture_output=True,
            text=True,
        )  # fmt: skip
        assert r.returncode == 0, (agent, r.stderr[-2000:])
        rows = (out / "pours.csv").read_text().splitlines()
        assert len(rows) == 6, (agent, rows)  # header + 5 pours


def _floors() -> tuple[dict[str, str], str]:
    """pyproject.toml's floors (``name>=version`` of every dependency and optional extra, by
    normalised name) and its lowest Python."""
    import re

    try:
        import tomllib
    except ImportError:  # Python 3.10: pip's own copy of the same parser
        from pip._vendor import tomli as tomllib

    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    extras = project["optional-dependencies"].values()
    reqs = [*project["dependencies"], *(req for extra in extras for req in extra)]
    floors = {}
    for req in reqs:
        m = re.fullmatch(r"([A-Za-z0-9_.-]+)>=([0-9.]+)", req)
        if m:
            floors[re.sub(r"[-_.]+", "-", m[1]).lower()] = m[2]
        else:  # an exact pin (the formatter's) is its own floor
            assert re.fullmatch(r"[A-Za-z0-9_.-]+==[0-9.]+", req), req
    return floors, project["requires-python"].removeprefix(">=")


def test_the_floors_file_pins_every_dependency_at_its_claimed_floor():
    """``constraints/floors.txt`` (what ``.ci/floors`` installs and tests) is the lowest version
    of every dependency pyproject.toml claims, and ``.ci/floors`` runs the lowest Python."""
    import re

    floors, python = _floors()
    pinned = {}
    for line in (REPO / "constraints" / "floors.txt").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            name, version = line.split("==")
            pinned[re.sub(r"[-_.]+", "-", name).lower()] = version

    def release(version: str) -> tuple[int, ...]:
        parts = [int(x) for x in version.split(".")]
        while parts and parts[-1] == 0:  # "1.0" and "1.0.0" are one version
            parts.pop()
        return tuple(parts)

    claimed = {n: release(v) for n, v in pinned.items() if n in floors}
    assert claimed == {n: release(v) for n, v in floors.items()}
    assert set(pinned) - set(floors) <= {"sb3-contrib"}  # rl-zoo3's own, pinned to its match
    assert f'PY="${{1:-python{python}}}"' in (REPO / ".ci" / "floors").read_text()
    tested = (REPO / "constraints" / "tested.txt").read_text().lower().replace("_", "-")
    assert all(f"\n{n}==" in tested for n in floors), "a dependency missing from the lock"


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
