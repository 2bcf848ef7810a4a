"""``pour-gym report``: a finished run's summary, findings and figures; runs side by side."""

from __future__ import annotations

import argparse


def add_parser(sub) -> None:
    r = sub.add_parser(
        "report",
        help="rebuild summary.md and figures from a run's pours.csv",
        description="Rebuild summary.md, findings.md (the paper's 13 findings checked on the "
        "run) and the figures from a run's pours.csv; or a per-condition table beside another "
        "run; or the findings of several runs side by side; or one page of every run under a "
        "folder.",
    )
    r.add_argument(
        "out", help="the --out folder of a finished evaluate run (with --page: a folder of runs)"
    )
    r.add_argument(
        "--page",
        metavar="FILE",
        help="write one Markdown page of every run folder under OUT (evaluations and training)",
    )
    r.add_argument("--compare", metavar="OTHER", help="print a per-condition table beside OTHER")
    r.add_argument(
        "--findings",
        metavar="OTHER",
        nargs="*",
        default=None,
        help="print the paper's findings checked on this run and the OTHER runs, a column each",
    )
    r.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pour_gym.commands.evaluate import compare, findings, report

    if args.page is not None:
        from pour_gym.commands.evaluate.page import write_page

        write_page(args.out, args.page)
        print(f"wrote {args.page}")
    elif args.findings is not None:
        print(findings([args.out, *args.findings]))
    elif args.compare:
        print(compare(args.out, args.compare))
    else:
        print(report(args.out))
    return 0
