"""The record of a ``pour-gym bench`` run (``--out FILE``) and the speed page's tables from them.

A record is one JSON file: what was run (the command, the version, the commit, whether the
tree had uncommitted changes), where (the machine: CPU model, cores, OS, Python and numba
versions, ``POUR_GYM_THREADS``), when (UTC), and what it measured (the bench's results, or the
``--against`` comparison). ``docs/speed.md``'s figures are written from the committed records
in ``docs/bench/`` by ``python -m pour_gym.commands.docs``, so no figure there is typed.
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

#: The folder of the committed records, relative to the repository root.
RECORDS = Path("docs") / "bench"
#: The markers around the generated part of ``docs/speed.md``.
BEGIN = "<!-- figures: written by python -m pour_gym.commands.docs from docs/bench/*.json -->"
END = "<!-- end of figures -->"


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _git(*args: str) -> str:
    root = Path(__file__).resolve().parents[2]
    try:
        proc = subprocess.run(["git", *args], cwd=root, capture_output=True, text=True)
    except OSError:
        return ""
    return proc.stdout.strip() if proc.returncode == 0 else ""


def machine() -> dict:
    """The machine a run is on: CPU model, logical cores, OS, Python, numba, the threads."""
    import numba

    return {
        "cpu": _cpu_model(),
        "cores": os.cpu_count(),
        "os": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
        "numba": numba.__version__,
        "pour_gym_threads": os.environ.get("POUR_GYM_THREADS", "1"),
    }


def record(kind: str, results: dict, argv: list[str] | None = None) -> dict:
    """A run's record.

    Args:
        kind: ``"bench"`` (the bench's parts) or ``"against"`` (a ``--against`` comparison).
        results: What the run measured (the parts' results, or the comparison).
        argv: The command's arguments (default ``sys.argv[1:]``).
    """
    from pour_gym import __version__

    commit = _git("rev-parse", "HEAD")
    dirty = bool(_git("status", "--porcelain", "--untracked-files=no"))
    args = sys.argv[1:] if argv is None else argv
    return {
        "kind": kind,
        "command": "pour-gym " + " ".join(args),
        "version": __version__,
        "commit": commit + (" +changes" if dirty else ""),
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": machine(),
        "results": results,
    }


def write(path: str | Path, rec: dict) -> Path:
    """Write ``rec`` as JSON to ``path`` (its folder made); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(rec, indent=1, sort_keys=True, default=float) + "\n")
    return path


def load(folder: str | Path) -> list[dict]:
    """The records in ``folder``, by name."""
    return [json.loads(p.read_text()) for p in sorted(Path(folder).glob("*.json"))]


def _where(rec: dict) -> str:
    m = rec["machine"]
    return (
        f"pour_gym {rec['version']} at `{rec['commit'][:12]}`"
        f"{' +changes' if rec['commit'].endswith('+changes') else ''}, {rec['date']}, "
        f"{m['cpu']} ({m['cores']} cores), numba {m['numba']}, "
        f"POUR_GYM_THREADS={m['pour_gym_threads']}: `{rec['command']}`"
    )


def bench_table(rec: dict) -> str:
    """The targets of a whole-bench record as a table (figure, target, value, met)."""
    from pour_gym.commands.bench import TARGETS

    res = rec["results"]
    lines = [_where(rec), "", "| measure | target | value | met |", "|---|---|---|---|"]
    for label, key, field, bound, at_least in TARGETS:
        if key not in res:
            continue
        v = res[key][field]
        ok = v >= bound if at_least else v <= bound
        lines.append(
            f"| {label} | {'>=' if at_least else '<='} {bound:g} | {v:.2f} | "
            f"{'yes' if ok else '**no**'} |"
        )
    return "\n".join(lines)


def against_table(rec: dict) -> str:
    """A ``--against`` record as a table (figure, REV, tree, ratio, the rounds' spread)."""
    res = rec["results"]
    lines = [
        _where(rec) + f"; REV `{res['rev'][:12]}`, {len(res['rounds'])} rounds",
        "",
        "| figure | REV | this tree | speed ratio | rounds' ratios |",
        "|---|---|---|---|---|",
    ]
    for name, f in res["figures"].items():
        lines.append(
            f"| {name} | {f['rev']:.3f} | {f['tree']:.3f} | {f['ratio']:.2f}x | "
            f"{f['ratio_low']:.2f}-{f['ratio_high']:.2f}x |"
        )
    return "\n".join(lines)


def figures(folder: str | Path) -> str:
    """The generated part of ``docs/speed.md``: a table per record in ``folder``."""
    parts = [BEGIN, ""]
    for rec in load(folder):
        parts += [against_table(rec) if rec["kind"] == "against" else bench_table(rec), ""]
    parts.append(END)
    return "\n".join(parts)


def speed_page(page: str, folder: str | Path) -> str:
    """``page`` (the text of ``docs/speed.md``) with its generated part written anew.

    Raises:
        ValueError: if the page lacks the markers.
    """
    if BEGIN not in page or END not in page:
        raise ValueError(f"docs/speed.md lacks the markers {BEGIN!r} ... {END!r}")
    head, _, rest = page.partition(BEGIN)
    _, _, tail = rest.partition(END)
    return head + figures(folder) + tail
