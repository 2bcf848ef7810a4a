"""The P-controller baseline and the evaluation command."""

import csv
import subprocess
import sys

import numpy as np
import pytest
import yaml

from agents.p_controller import PController
from pour_gym.evaluate import CSV_COLUMNS, PourSpec, expand, load_grid, run_pour, validate_grid


def _obs(est=0.0, rate=0.0, target=40.0, angle=0.5, valid=1.0, age=0.0):
    return np.array([est, rate, target, target - est, angle, 0.0, valid, age, 0.0], np.float32)


def test_policy_rules_and_call_shape():
    pc = PController()
    a, s = pc.predict(_obs(valid=0.0, age=0.5))
    assert a.shape == (1,) and a[0] == pytest.approx(pc.search_speed)  # nothing seen: slow
    a, s = pc.predict(_obs(est=10.0, rate=5.0, valid=0.0, age=0.2))
    assert a[0] == 0.0  # no fresh measurement: hold
    a, s = pc.predict(_obs(est=39.0, rate=5.0))
    assert a[0] == -1.0 and s[0]  # target reached: back to the start, latched
    a, s = pc.predict(_obs(est=20.0, rate=5.0), state=s)
    assert a[0] == -1.0
    a, s = pc.predict(_obs(est=20.0, rate=5.0), state=s, episode_start=np.array([True]))
    assert a[0] != -1.0  # a new episode clears the latch
    far = pc.predict(_obs(est=5.0, rate=10.0))[0][0]
    near = pc.predict(_obs(est=30.0, rate=10.0))[0][0]
    assert far > near  # proportional to the remaining height
    batch, _ = pc.predict(np.stack([_obs(), _obs(est=39.0)]))
    assert batch.shape == (2, 1)
    d, _ = pc.predict({"state": _obs(), "depth": np.zeros((64, 64), np.float32)})
    assert d.shape == (1,)


# Opaque and transparent, two cups. (In the narrow text cup the tuned controller stops early:
# -4 to -6 mm in the pours measured; see the README's results.)
CASES = [
    PourSpec("t", "milk/blue", "milk", "small_opening", "blue", 300.0, 40.0, 0.0, 7),
    PourSpec("t", "water/blue", "water", "small_opening", "blue", 350.0, 30.0, 0.0, 8),
    PourSpec("t", "milk/patterned", "milk", "small_opening", "patterned", 350.0, 40.0, 0.0, 9),
    PourSpec("t", "water/patterned", "water", "small_opening", "patterned", 400.0, 50.0, 0.0, 10),
]


@pytest.fixture(scope="module")
def baseline_rows():
    return [run_pour(c) for c in CASES]


def test_p_controller_pours_to_target(baseline_rows):
    for row in baseline_rows:
        assert row["terminated"], row
        assert row["abs_error_mm"] <= 5.0, row
        assert row["spill_ml"] == 0.0, row


def test_grid_validation():
    grid = load_grid()
    with pytest.raises(ValueError, match="unknown experiment.*valid: liquids"):
        expand(grid, ["liquidz"])
    bad = yaml.safe_load(yaml.safe_dump(grid))
    bad["experiments"]["liquids"]["conditions"] = ["water", "honey"]
    with pytest.raises(ValueError, match="unknown liquid 'honey'; valid: carbonated_water"):
        validate_grid(bad)
    bad = yaml.safe_load(yaml.safe_dump(grid))
    bad["experiments"]["initial_volume"]["conditions"] = [350, "lots"]
    with pytest.raises(ValueError, match="initial_volume_ml must be a number"):
        validate_grid(bad)
    bad = yaml.safe_load(yaml.safe_dump(grid))
    bad["experiments"]["cups"]["vary"] = "colour"
    with pytest.raises(ValueError, match="vary must be one of"):
        validate_grid(bad)


def test_grid_is_the_papers_and_fixed():
    grid = load_grid()
    specs = expand(grid)
    assert len(specs) == 290
    assert specs == expand(grid)  # same draws every run
    counts = {}
    for s in specs:
        counts[s.experiment] = counts.get(s.experiment, 0) + 1
    assert counts == {"liquids": 50, "initial_volume": 80, "target_height": 80,
                      "bottle_opening": 20, "cups": 40, "prefilled": 20}  # fmt: skip
    for s in specs:
        from pour_gym import get_cup

        cup = get_cup(s.cup)
        need = cup.volume_ml(s.target_height_mm) - cup.volume_ml(s.initial_cup_height_mm)
        assert s.initial_volume_ml >= need + 100.0
        if s.initial_cup_height_mm > 0:
            assert s.target_height_mm >= s.initial_cup_height_mm + 10.0
    # A subset draws the same pours as the full grid.
    assert expand(grid, ["cups"]) == [s for s in specs if s.experiment == "cups"]


def _evaluate(tmp_path, name):
    out = tmp_path / name
    cmd = [sys.executable, "-m", "pour_gym.cli", "evaluate", "--experiment", "liquids",
           "--pours", "1", "--workers", "2", "--out", str(out)]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    with open(out / "pours.csv") as fh:
        rows = list(csv.DictReader(fh))
    return out, rows


@pytest.mark.slow
def test_evaluate_end_to_end_and_repeatable(tmp_path):
    out, rows = _evaluate(tmp_path, "a")
    assert len(rows) == 5
    assert tuple(rows[0]) == CSV_COLUMNS
    for f in ("summary.md", "config.yml", "command.txt", "fig_liquids.png"):
        assert (out / f).exists()
    _, again = _evaluate(tmp_path, "b")
    assert rows == again


def test_report_rebuilds_summary_and_figures(tmp_path):
    from pour_gym.evaluate import compare, report, write_outputs

    specs = expand(load_grid(), ["liquids", "cups"], 2)
    rng = np.random.default_rng(0)
    rows = []
    for s in specs:
        err = float(rng.normal(1.0, 2.0))
        rows.append({**s.__dict__, "final_true_height_mm": s.target_height_mm + err,
                     "error_mm": err, "abs_error_mm": abs(err), "error_ml": 5 * err,
                     "abs_error_ml": abs(5 * err), "spill_ml": 0.0, "duration_s": 12.0,
                     "success": abs(err) <= 5, "steps": 120, "terminated": True})  # fmt: skip
    cfg = {"args": {"agent": "p-controller", "workers": 1, "liquid_model": "flow"}}
    first = write_outputs(tmp_path, rows, cfg, "pour-gym evaluate ...", 61.0)
    for f in ("pours.csv", "summary.md", "fig_liquids.png", "fig_cups.png", "fig_all.png"):
        assert (tmp_path / f).stat().st_size > 0, f
    (tmp_path / "summary.md").unlink()
    again = report(tmp_path)
    assert again == first  # the CSV alone gives back the same report
    line = next(x for x in again.splitlines() if "| cups | water | text |" in x)
    assert float(line.split("|")[5]) == pytest.approx(
        np.mean([r["abs_error_mm"] for r in rows if r["condition"] == "text"
                 and r["liquid"] == "water"]), abs=0.005)  # fmt: skip
    side = compare(tmp_path, tmp_path)
    assert "| cups | water | text | 2/2 |" in side
    summary_line = side.splitlines()[-1]
    a = summary_line.split("mean abs error A ")[1].split(" mm")[0]
    assert summary_line.count(f"{a} mm") == 2  # a run beside itself: A equals B
    bad = subprocess.run([sys.executable, "-m", "pour_gym.cli", "report", str(tmp_path / "no")],
                         capture_output=True, text=True)  # fmt: skip
    assert bad.returncode == 2 and "pours.csv not found" in bad.stderr


def test_interrupted_run_resumes_to_the_same_rows(tmp_path):
    """Finished pours survive an interruption; --resume runs only the rest."""
    from pour_gym.evaluate import main

    full = main("p-controller", "liquids", 1, 1, str(tmp_path / "a"), liquid_model="flow")
    assert len(full) == 5 and not (tmp_path / "a" / "pours.partial.csv").exists()
    # An interrupted run: its partial file holds the header and the first two pours.
    lines = (tmp_path / "a" / "pours.csv").read_text().splitlines(keepends=True)
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "pours.partial.csv").write_text("".join(lines[:3]))
    with pytest.raises(FileExistsError, match="--resume"):
        main("p-controller", "liquids", 1, 1, str(tmp_path / "b"), liquid_model="flow")
    resumed = main("p-controller", "liquids", 1, 1, str(tmp_path / "b"), resume=True,
                   liquid_model="flow")  # fmt: skip
    assert (tmp_path / "b" / "pours.csv").read_text() == "".join(lines)
    assert [r["error_mm"] for r in resumed] == [r["error_mm"] for r in full]
    assert "resumed" in (tmp_path / "b" / "summary.md").read_text()
