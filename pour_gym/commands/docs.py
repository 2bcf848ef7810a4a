"""``python -m pour_gym.commands.docs [DOCS]``: write the pages that are read off the code.

``docs/env.md`` is the env's docstring (the spec of ``Pour-v1``), ``docs/commands.md`` the
help of every ``pour-gym`` command, as its parser prints it, and ``docs/speed.md``'s figures
the bench records in ``docs/bench/`` (``pour-gym bench --out``); ``tests/test_docs.py`` checks
that the committed pages equal what this writes.
"""

from __future__ import annotations

import argparse
import inspect
import os
import sys
from pathlib import Path

#: Width of the help text in ``commands.md``: argparse wraps to the terminal's, so it is fixed.
HELP_COLUMNS = 100


def env_page() -> str:
    """``docs/env.md``: the ``PourEnv`` docstring under a title."""
    from pour_gym.env import PourEnv

    doc = inspect.getdoc(PourEnv)
    summary, _, body = doc.partition("\n")
    return (
        "# Pour-v1\n\n"
        "The env's specification: the docstring of `pour_gym.env.PourEnv` "
        "(`help(pour_gym.env.PourEnv)`), written here by `python -m pour_gym.commands.docs`.\n\n"
        f"{summary}\n{body}\n\n{randomize_table()}"
    )


def randomize_table() -> str:
    """The parameters of ``Pour-v1(randomize=...)`` (:data:`pour_gym.randomize.PARAMS`)."""
    from pour_gym.randomize import PARAMS

    lines = [
        "## Randomised parameters",
        "",
        "`randomize=True` draws each parameter of the env's liquid model uniformly over its "
        "default range per reset; `pour-gym evaluate --randomize heldout` draws over the "
        "held-out set's wider ranges (`pour_gym/data/physics_heldout.yml`). Nominal: the value "
        'without randomisation ("argument": the env\'s own argument of that name).',
        "",
        "| name | unit | nominal | default range | physical limits | liquid models | changes |",
        "|---|---|---|---|---|---|---|",
    ]
    for p in PARAMS:
        nominal = "argument" if p.nominal is None else f"{p.nominal:g}"
        lines.append(
            f"| `{p.name}` | {p.unit or '-'} | {nominal} | {p.default[0]:g} .. "
            f"{p.default[1]:g} | {p.limits[0]:g} .. {p.limits[1]:g} | {', '.join(p.models)} | "
            f"{p.doc} |"
        )
    return "\n".join(lines) + "\n"


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:  # argparse keeps its subcommands only here
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def commands_page() -> str:
    """``docs/commands.md``: ``pour-gym --help`` and each command's ``--help``."""
    from pour_gym.commands.cli import build_parser

    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(HELP_COLUMNS)
    try:
        parser = build_parser()
        parts = [
            "# Commands\n",
            "Every `pour-gym` command's `--help`, written by `python -m pour_gym.commands.docs`"
            " from the parser itself. A bad argument is one line naming the valid values, exit"
            " code 2.\n",
            "```\n" + parser.format_help().rstrip() + "\n```\n",
        ]
        for name, sub in _subparsers(parser).items():
            parts += [f"## pour-gym {name}\n", "```\n" + sub.format_help().rstrip() + "\n```\n"]
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old
    return "\n".join(parts)


def speed_page() -> str:
    """``docs/speed.md`` with its figures written from the records in ``docs/bench/``."""
    from pour_gym.commands import bench_record

    root = Path(__file__).resolve().parents[2]
    page = (root / "docs" / "speed.md").read_text()
    return bench_record.speed_page(page, root / bench_record.RECORDS)


PAGES = {"env.md": env_page, "commands.md": commands_page, "speed.md": speed_page}


def main(argv: list[str] | None = None) -> int:
    """Write the pages into DOCS (default ``docs``)."""
    ap = argparse.ArgumentParser(prog="python -m pour_gym.commands.docs", description=__doc__)
    ap.add_argument("docs", nargs="?", default="docs", help="the folder to write into")
    args = ap.parse_args(argv)
    out = Path(args.docs)
    if not out.is_dir():
        print(f"error: {out} is not a folder", file=sys.stderr)
        return 2
    for name, page in PAGES.items():
        (out / name).write_text(page())
        print(f"wrote {out / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
