"""The committed results are what the code gives: every committed evaluation's ``pours.csv``
reproduces, on a sample of its pours, from the agent and liquid model its ``command.txt`` and
``config.yml`` name; ``docs/results.md`` is ``pour-gym report``'s page of them."""

import shlex
from dataclasses import fields
from pathlib import Path

import pytest
import yaml

from pour_gym.commands.evaluate import PourSpec, run_pour
from pour_gym.commands.evaluate.runner import CUP_DEPTHS, read_pours_csv, write_rows

REPO = Path(__file__).resolve().parent.parent
RESULTS = REPO / "docs" / "results"
RUNS = sorted(d for d in RESULTS.iterdir() if (d / "pours.csv").exists())
#: Pours rerun per committed run: the flow liquid's are quick, a particle pour takes ~30 s.
SAMPLE = {"flow": 3, "particles": 1}
SPEC_COLUMNS = tuple(f.name for f in fields(PourSpec))


def _args(run: Path) -> dict:
    """The run's agent and liquid model, as its config records them (and its command says)."""
    args = yaml.safe_load((run / "config.yml").read_text())["args"]
    command = shlex.split((run / "command.txt").read_text())
    assert command[:2] == ["pour-gym", "evaluate"], command
    if "--agent" in command:
        assert command[command.index("--agent") + 1] == args["agent"]
    return args


def _sample(rows: list[dict], n: int) -> list[dict]:
    """``n`` pours spread over the run (first, middle, last, ...)."""
    return [rows[(len(rows) - 1) * i // max(n - 1, 1)] for i in range(n)]


def _rerun(run: Path, tmp_path: Path) -> None:
    args = _args(run)
    liquid_model = args.get("liquid_model", "particles")
    committed = _sample(read_pours_csv(run / "pours.csv"), SAMPLE[liquid_model])
    # A randomised run's physics: drawn from each pour's seed over the ranges it recorded.
    ranges = yaml.safe_load((run / "config.yml").read_text()).get("randomize")
    env_kwargs = {"randomize": {k: tuple(v) for k, v in ranges.items()}} if ranges else {}
    if args.get("cup_depths"):  # a sensitivity run's cups, made that deep (--cup-depth)
        env_kwargs[CUP_DEPTHS] = dict(args["cup_depths"])
    fresh = []
    for row in committed:
        spec = PourSpec(*(row[c] for c in SPEC_COLUMNS))
        fresh.append(run_pour(spec, args["agent"], liquid_model, env_kwargs or None))
    # Through the CSV as the run wrote it: the same rounding on both sides.
    write_rows(tmp_path / "pours.csv", fresh)
    assert read_pours_csv(tmp_path / "pours.csv") == committed


FLOW = [r for r in RUNS if "particles" not in r.name]
PARTICLES = [r for r in RUNS if "particles" in r.name]


@pytest.mark.parametrize("run", FLOW, ids=[r.name for r in FLOW])
def test_a_committed_flow_run_reproduces(run, tmp_path):
    _rerun(run, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("run", PARTICLES, ids=[r.name for r in PARTICLES])
def test_a_committed_particle_run_reproduces(run, tmp_path):
    _rerun(run, tmp_path)


def test_the_results_page_is_the_reports_page_of_the_committed_runs():
    from pour_gym.commands.evaluate.page import results_page

    page = REPO / "docs" / "results.md"
    assert page.read_text() == results_page(RESULTS, page), (
        "regenerate: pour-gym report docs/results --page docs/results.md"
    )


def test_each_randomised_run_is_set_beside_the_nominal_plants_run():
    """The page's randomised-physics table pairs a run with its agent's run on the nominal plant
    and the catalog's cups: never with a sensitivity run whose cup was made deeper."""
    import re

    page = (REPO / "docs" / "results.md").read_text()
    table = page.split("## Nominal and randomised physics", 1)[1].split("\n## ", 1)[0]
    rows = [r for r in table.splitlines() if r.startswith("| `")]
    assert rows
    for row in rows:
        nominal, randomised = re.findall(r"\]\(results/([^/]+)/summary\.md\)", row)[:2]
        args = yaml.safe_load((RESULTS / nominal / "config.yml").read_text())["args"]
        assert not args.get("randomize") and not args.get("cup_depths"), (row, nominal)
        rand_args = yaml.safe_load((RESULTS / randomised / "config.yml").read_text())["args"]
        assert rand_args.get("randomize") and rand_args["agent"] == args["agent"], row
