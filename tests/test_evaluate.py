"""The evaluation command: the grid, the runner (resume, workers), the report."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from pour_gym.commands.evaluate import (
    CSV_COLUMNS,
    compare,
    expand,
    load_grid,
    main,
    report,
    validate_grid,
    write_outputs,
)

REPO = Path(__file__).resolve().parent.parent


def test_packaged_grid_is_the_one_in_configs():
    packaged = REPO / "pour_gym" / "data" / "experiments.yml"
    assert packaged.read_text() == (REPO / "configs" / "experiments.yml").read_text()
    assert load_grid() == load_grid(REPO / "configs" / "experiments.yml")


def test_the_test_grid_is_off_the_papers_values_and_read_by_no_choice():
    """``--grid test`` is the shipped test grid (``configs/test_grid.yml``, packaged): the
    paper's experiments with a seed of their own, none of its pours at a grid value pair, and
    no code that trains, tunes or selects reads it (only the grid loader names its file)."""
    from pour_gym.commands.evaluate.grid import GRIDS
    from pour_gym.task import PAPER_TARGETS_MM, PAPER_VOLUMES_ML

    packaged = REPO / "pour_gym" / "data" / GRIDS["test"]
    assert packaged.read_text() == (REPO / "configs" / "test_grid.yml").read_text()
    test, paper = load_grid("test"), load_grid("paper")
    assert test == load_grid(REPO / "configs" / "test_grid.yml") and paper == load_grid()
    assert test["seed"] != paper["seed"] and list(test["experiments"]) == list(paper["experiments"])
    pours = expand(test)
    assert len(pours) == 116
    assert not any(
        s.initial_volume_ml in PAPER_VOLUMES_ML or s.target_height_mm in PAPER_TARGETS_MM
        for s in pours
    )
    readers = sorted(
        f.relative_to(REPO).as_posix()
        for folder in ("pour_gym", "agents")
        for f in (REPO / folder).rglob("*.py")
        if "test_grid" in f.read_text() or 'grid="test"' in f.read_text()
    )
    # The evaluate command's option, the grid loader, and the results page that names it.
    assert readers == [
        "pour_gym/commands/cli/evaluate.py",
        "pour_gym/commands/evaluate/grid.py",
        "pour_gym/commands/evaluate/page.py",
    ]
    with pytest.raises(FileNotFoundError, match="packaged grids: paper, test"):
        load_grid("tset")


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
    for spec in ({"uniform": [30, 10]}, {"uniform": [10]}, {"range": [10, 30]}):
        bad = yaml.safe_load(yaml.safe_dump(grid))
        bad["experiments"]["prefilled"]["conditions"] = [spec]
        with pytest.raises(ValueError, match=r"must be \{uniform: \[lo, hi\]\}"):
            validate_grid(bad)
    bad = yaml.safe_load(yaml.safe_dump(grid))
    bad["experiments"]["cups"]["conditions"] = [{"uniform": [1, 2]}]
    with pytest.raises(ValueError, match="cup as a mapping"):
        validate_grid(bad)


def test_grid_is_the_papers_and_fixed():
    grid = load_grid()
    specs = expand(grid)
    assert len(specs) == 290
    assert specs == expand(grid)  # same draws every run
    counts = {}
    for s in specs:
        counts[s.experiment] = counts.get(s.experiment, 0) + 1
    assert counts == {
        "liquids": 50,
        "initial_volume": 80,
        "target_height": 80,
        "bottle_opening": 20,
        "cups": 40,
        "prefilled": 20,
    }
    for s in specs:
        from pour_gym import get_cup

        cup = get_cup(s.cup)
        need = cup.volume_ml(s.target_height_mm) - cup.volume_ml(s.initial_cup_height_mm)
        assert s.initial_volume_ml >= need + 100.0
        if s.initial_cup_height_mm > 0:
            assert s.target_height_mm >= s.initial_cup_height_mm + 10.0
    # The pre-fill is drawn continuously in the paper's 10-30 mm, not from a few values.
    pre = [s.initial_cup_height_mm for s in specs if s.experiment == "prefilled"]
    assert all(10.0 <= p <= 30.0 for p in pre) and len(set(pre)) >= 15
    assert any(p % 5 != 0 for p in pre)
    # A subset draws the same pours as the full grid.
    assert expand(grid, ["cups"]) == [s for s in specs if s.experiment == "cups"]


def _cli(*args):
    cmd = [sys.executable, "-m", "pour_gym.commands.cli", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True)


def _evaluate(tmp_path, name, *extra):
    out = tmp_path / name
    r = _cli("evaluate", "--experiment", "liquids", "--pours", "1", "--out", out, *extra)
    assert r.returncode == 0, r.stderr
    with open(out / "pours.csv") as fh:
        rows = list(csv.DictReader(fh))
    return out, rows


@pytest.mark.slow
def test_evaluate_end_to_end_and_repeatable(tmp_path):
    out, rows = _evaluate(tmp_path, "a", "--workers", "2")
    assert len(rows) == 5
    assert tuple(rows[0]) == CSV_COLUMNS
    for f in ("summary.md", "config.yml", "command.txt", "fig_liquids.png"):
        assert (out / f).exists()
    _, again = _evaluate(tmp_path, "b", "--workers", "2")
    assert rows == again


def test_evaluate_flow_cli_same_rows_with_one_and_two_workers(tmp_path):
    out, rows = _evaluate(tmp_path, "one", "--liquid-model", "flow", "--workers", "1")
    assert len(rows) == 5 and tuple(rows[0]) == CSV_COLUMNS
    assert {r["liquid"] for r in rows} == {
        "water",
        "carbonated_water",
        "olive_oil",
        "milk",
        "orange_juice",
    }
    for f in ("summary.md", "config.yml", "command.txt", "fig_liquids.png"):
        assert (out / f).exists()
    _, two = _evaluate(tmp_path, "two", "--liquid-model", "flow", "--workers", "2")
    assert two == rows
    # The duration is steps x the control period.
    for r in rows:
        assert float(r["duration_s"]) == pytest.approx(int(r["steps"]) * 0.1, abs=0.006)


@pytest.mark.parametrize(
    "args, match",
    [
        (["--pours", "0"], "--pours must be in \\[1, 10\\]"),
        (["--pours", "11"], "--pours must be in \\[1, 10\\]"),
        (["--agent", "p-controller:foo=1"], "bad p-controller option 'foo=1'; valid"),
        (["--agent", "nope"], "unknown agent 'nope'; valid: p-controller"),
        (["--experiment", "nope"], "unknown experiment"),
        (["--liquid-model", "goo"], "invalid choice"),
    ],
)
def test_evaluate_bad_input_is_one_line_exit_2(tmp_path, args, match):
    import re

    r = _cli("evaluate", "--liquid-model", "flow", "--out", tmp_path / "x", *args)
    assert r.returncode == 2, r.stderr
    assert re.search(match, r.stderr), r.stderr
    assert "Traceback" not in r.stderr


def test_report_rebuilds_summary_and_figures(tmp_path):

    specs = expand(load_grid(), ["liquids", "cups"], 2)
    rng = np.random.default_rng(0)
    rows = []
    for s in specs:
        err = float(rng.normal(1.0, 2.0))
        rows.append(
            {
                **s.__dict__,
                "final_true_height_mm": s.target_height_mm + err,
                "error_mm": err,
                "abs_error_mm": abs(err),
                "error_ml": 5 * err,
                "abs_error_ml": abs(5 * err),
                "spill_ml": 0.0,
                "duration_s": 12.0,
                "success": abs(err) <= 5,
                "steps": 120,
                "terminated": True,
            }
        )
    cfg = {"args": {"agent": "p-controller", "workers": 1, "liquid_model": "flow"}}
    first = write_outputs(tmp_path, rows, cfg, "pour-gym evaluate ...", 61.0)
    for f in ("pours.csv", "summary.md", "fig_liquids.png", "fig_cups.png", "fig_all.png"):
        assert (tmp_path / f).stat().st_size > 0, f
    (tmp_path / "summary.md").unlink()
    again = report(tmp_path)
    assert again == first  # the CSV alone gives back the same report
    line = next(x for x in again.splitlines() if "| cups | water | text |" in x)
    assert float(line.split("|")[5]) == pytest.approx(
        np.mean(
            [r["abs_error_mm"] for r in rows if r["condition"] == "text" and r["liquid"] == "water"]
        ),
        abs=0.005,
    )
    # Against a run whose every pour ends 2 mm higher: the table shows the shift.
    other = tmp_path / "shifted"
    shifted = [
        {**r, "error_mm": r["error_mm"] + 2.0, "abs_error_mm": abs(r["error_mm"] + 2.0)}
        for r in rows
    ]
    write_outputs(other, shifted, cfg, "pour-gym evaluate ...", 61.0)
    side = compare(tmp_path, other)
    assert "| cups | water | text | 2/2 |" in side
    summary_line = side.splitlines()[-1]
    sa = float(summary_line.split("mean signed A ")[1].split(",")[0])
    sb = float(summary_line.split(", B ")[-1].split(" mm")[0])
    assert sb - sa == pytest.approx(2.0, abs=0.011)
    bad = _cli("report", tmp_path / "no")
    assert bad.returncode == 2 and "pours.csv not found" in bad.stderr


def _grid_rows(error_of):
    """Rows of the whole grid with the final error (mm) that ``error_of(spec)`` gives."""
    rows = []
    for s in expand(load_grid()):
        err = float(error_of(s))
        rows.append(
            {
                **s.__dict__,
                "final_true_height_mm": s.target_height_mm + err,
                "error_mm": err,
                "abs_error_mm": abs(err),
                "error_ml": 5 * err,
                "abs_error_ml": abs(5 * err) * (2.0 if s.cup == "patterned" else 1.0),
                "spill_ml": 0.0,
                "duration_s": 12.0,
                "success": abs(err) <= 5,
                "steps": 120,
                "terminated": True,
            }
        )
    return rows


def test_findings_table_from_a_grid_run(tmp_path):
    from pour_gym.commands.evaluate.findings import FINDINGS, check_all

    rng = np.random.default_rng(1)
    transparent = {"water", "carbonated_water", "olive_oil"}

    def paper_like(s):
        # Over-pours ~2 mm, transparent liquids noisier, more error from a fuller bottle.
        noise = 1.5 if s.liquid in transparent else 0.2
        return 2.0 + (s.initial_volume_ml - 350) / 150 + abs(rng.normal(0, noise))

    verdicts = {f.key: v.verdict for f, v in check_all(_grid_rows(paper_like))}
    assert len(FINDINGS) == 13
    assert verdicts["over-pour"] == "reproduced" and verdicts["opaque delay"] == "calibrated"
    assert verdicts["transparent worse"] == "reproduced"
    assert verdicts["volume rise"] == "reproduced" and verdicts["alike in mm"] == "reproduced"
    assert verdicts["worst trials"] == "reproduced"
    # A run that under-pours milk by 4 mm in the text cup, and everything else by 1 mm.
    under = check_all(_grid_rows(lambda s: -4.0 if s.cup == "text" else -1.0))
    v = {f.key: x.verdict for f, x in under}
    assert v["over-pour"] == "not" and v["cups alike"] != "reproduced"
    assert v["opaque delay"] == "calibrated"  # shown, never counted
    assert v["volume rise"] != "reproduced"
    # report writes findings.md for a run, and --findings puts runs side by side.
    cfg = {"args": {"agent": "p-controller", "workers": 1, "liquid_model": "flow"}}
    write_outputs(tmp_path / "a", _grid_rows(paper_like), cfg, "pour-gym evaluate", 1.0)
    text = (tmp_path / "a" / "findings.md").read_text()
    assert text.count("\n| ") == 1 + 13 and "reproduced" in text
    assert "of 12 (the calibrated one aside)" in text
    write_outputs(tmp_path / "b", _grid_rows(lambda s: -1.0), cfg, "pour-gym evaluate", 1.0)
    r = _cli("report", tmp_path / "a", "--findings", tmp_path / "b")
    assert r.returncode == 0, r.stderr
    assert "p-controller, flow (a)" in r.stdout and "p-controller, flow (b)" in r.stdout
    assert "**not**: 0 % above target" in r.stdout


def _seeded_rows(error_of, grid_seeds):
    """:func:`_grid_rows` over ``grid_seeds`` draws of the grid; ``error_of(spec)``."""
    rows = []
    for s in expand(load_grid(), grid_seeds=grid_seeds):
        err = float(error_of(s))
        rows.append({**s.__dict__, "final_true_height_mm": s.target_height_mm + err,
                     "error_mm": err, "abs_error_mm": abs(err), "error_ml": 5 * err,
                     "abs_error_ml": abs(5 * err), "spill_ml": 0.0, "duration_s": 12.0,
                     "success": abs(err) <= 5, "steps": 120, "terminated": True})  # fmt: skip
    return rows


def test_findings_compare_paired_pours_with_errors_over_grid_draws():
    """A comparison's pours are each other's pair (same volume, target and seed); with several
    grid draws a finding carries a standard error, and one the draws cannot decide is
    undecided, not refuted."""
    from pour_gym.commands.evaluate.findings import FINDINGS, check

    specs = expand(load_grid(), grid_seeds=3)
    assert len(specs) == 3 * 290 and len({s.grid_seed for s in specs}) == 3
    ref = {(s.grid_seed, s.liquid, s.seed): s for s in specs if s.experiment == "liquids"}
    for s in specs:
        if s.experiment in ("bottle_opening", "cups", "prefilled"):
            r = ref[(s.grid_seed, s.liquid, s.seed)]
            assert s.target_height_mm == r.target_height_mm
            if s.experiment == "bottle_opening":
                assert s.initial_volume_ml == r.initial_volume_ml and s.bottle == "wide_opening"
    vol = [s for s in specs if s.experiment == "initial_volume"]
    by_seed = {}
    for s in vol:
        by_seed.setdefault((s.grid_seed, s.liquid, s.seed), set()).add(s.initial_volume_ml)
    assert all(v == {350.0, 400.0, 450.0, 500.0} for v in by_seed.values())  # one set each
    wide = next(f for f in FINDINGS if f.key == "wide opening")
    # The wide bottle 0.7 mm worse on every pour: reproduced, with no scatter at all.
    v = check(wide, _seeded_rows(lambda s: 2.0 + 0.7 * (s.bottle == "wide_opening"), 3))
    assert v.verdict == "reproduced" and "+0.70 +- 0.00 mm" in v.value

    # 6 mm worse on one draw of three, no different on the others: +2 +- 2 mm, outside the
    # claim but within two standard errors of it: too scattered to refute.
    def one_draw(s):
        return 2.0 + (6.0 if s.grid_seed == 2024 else 0.0) * (s.bottle == "wide_opening")

    assert check(wide, _seeded_rows(one_draw, 3)).verdict == "undecided"
    # 3 mm worse on every draw: refuted.
    assert (
        check(wide, _seeded_rows(lambda s: 2.0 + 3 * (s.bottle == "wide_opening"), 3)).verdict
        == "not"
    )
    rise = next(f for f in FINDINGS if f.key == "volume rise")

    # +0.2 mm from 350 to 500 ml: under +0.5 mm and within noise-free draws... exactly +0.2 on
    # every draw (no scatter): two standard errors above zero, so reproduced.
    def rising(s):
        return 2.0 + 0.2 * (s.initial_volume_ml >= 500) * (s.experiment == "initial_volume")

    assert check(rise, _seeded_rows(rising, 3)).verdict == "reproduced"

    # The same +0.2 mm on one draw only: neither +0.5 mm nor two standard errors.
    def once(s):
        return 2.0 + 0.2 * (s.initial_volume_ml >= 500) * (s.grid_seed == 2025) * (
            s.experiment == "initial_volume"
        )

    assert check(rise, _seeded_rows(once, 3)).verdict != "reproduced"


def test_interrupted_run_resumes_to_the_same_rows(tmp_path):
    """Finished pours survive an interruption, even one in the middle of writing a row; --resume
    runs only the rest; a resume with another agent or liquid model is refused."""
    full = main("p-controller", "liquids", 1, 1, str(tmp_path / "a"), liquid_model="flow")
    assert len(full) == 5 and not (tmp_path / "a" / "pours.partial.csv").exists()
    lines = (tmp_path / "a" / "pours.csv").read_text().splitlines(keepends=True)
    from agents.loader import agent_sha1
    from pour_gym.commands.evaluate.runner import run_info

    info = run_info("p-controller", "flow", load_grid(), agent_sha1("p-controller"))
    b = tmp_path / "b"
    b.mkdir()
    # Interrupted after two pours, while writing the third (cut mid-row).
    (b / "pours.partial.csv").write_text("".join(lines[:3]) + lines[3][:20])
    (b / "pours.partial.csv.json").write_text(json.dumps(info))
    from pour_gym.commands.evaluate.runner import read_pours_csv

    try:
        kept = read_pours_csv(b / "pours.partial.csv")
    except Exception as err:  # the cut row must be left out, not parsed
        pytest.fail(f"the row cut short was read: {err!r}")
    assert [r["seed"] for r in kept] == [r["seed"] for r in full[:2]]
    with pytest.raises(FileExistsError, match="--resume"):
        main("p-controller", "liquids", 1, 1, str(b), liquid_model="flow")
    with pytest.raises(ValueError, match="written by another run.*agent"):
        main("p-controller:kp=0.001", "liquids", 1, 1, str(b), resume=True, liquid_model="flow")
    with pytest.raises(ValueError, match="written by another run.*liquid_model"):
        main("p-controller", "liquids", 1, 1, str(b), resume=True, liquid_model="particles")
    resumed = main("p-controller", "liquids", 1, 1, str(b), resume=True, liquid_model="flow")
    assert (b / "pours.csv").read_text() == "".join(lines)
    assert [r["error_mm"] for r in resumed] == [r["error_mm"] for r in full]
    assert "resumed" in (b / "summary.md").read_text()


def test_resume_refuses_another_policy_under_the_same_agent_spec(tmp_path):
    """A run of ``ppo:FOLDER`` interrupted, the folder's zip replaced by other weights: the
    resume is refused in one line (exit 2), naming the agent's hash; the run info records it."""
    import shutil

    import torch
    from stable_baselines3 import PPO

    from agents.loader import SHIPPED_RESIDUAL, agent_files, agent_sha1
    from pour_gym.commands.evaluate.runner import run_info

    pol = tmp_path / "pol"
    shutil.copytree(SHIPPED_RESIDUAL.parent, pol)
    spec = f"ppo:{pol}"
    assert [f.name for f in agent_files(spec)][:3] == [
        "Pour-v1.zip",
        "Pour-v1.vecnormalize.pkl",
        "Pour-v1.residual.json",
    ]
    before = agent_sha1(spec)
    assert before == agent_sha1("ppo-residual")  # the same files: the same agent
    out = tmp_path / "run"
    out.mkdir()
    header = (
        (REPO / "docs" / "results" / "flow_ppo-residual" / "pours.csv").read_text().splitlines()[0]
    )
    (out / "pours.partial.csv").write_text(header + "\n")
    info = run_info(spec, "flow", load_grid(), before)
    (out / "pours.partial.csv.json").write_text(json.dumps(info))
    model = PPO.load(pol / "Pour-v1.zip", device="cpu")
    with torch.no_grad():
        model.policy.action_net.bias += 0.5  # other weights, the same file name
    model.save(pol / "Pour-v1.zip")
    assert agent_sha1(spec) != before
    r = _cli(
        "evaluate", "--agent", spec, "--experiment", "liquids", "--pours", "1",
        "--liquid-model", "flow", "--out", str(out), "--resume",
    )  # fmt: skip
    assert r.returncode == 2, r.stderr
    # pybullet prints its build time on import, before any line of ours.
    lines = [x for x in r.stderr.splitlines() if x.strip() and "pybullet build" not in x]
    assert len(lines) == 1 and "written by another run (its agent_sha1 differs" in lines[0], lines


@pytest.mark.heavy
@pytest.mark.skipif(
    __import__("importlib").util.find_spec("ray") is None,
    reason="ray not installed (pip install 'pour_gym[ray]')",
)
def test_ray_backend_gives_the_rows_of_the_process_pool(tmp_path):
    _, local = _evaluate(tmp_path, "local", "--liquid-model", "flow", "--workers", "2")
    _, ray_rows = _evaluate(
        tmp_path, "ray", "--liquid-model", "flow", "--workers", "2", "--backend", "ray"
    )
    key = lambda r: (r["liquid"], r["seed"])  # noqa: E731
    assert sorted(ray_rows, key=key) == sorted(local, key=key)


@pytest.mark.parametrize(
    "args, match",
    [
        (["--backend", "dask"], "unknown backend 'dask'; valid: local, ray"),
        (["--backend", "ray", "--address", "127.0.0.1:1"], "no Ray cluster answers there"),
    ],
)
def test_backend_bad_input_is_one_line_exit_2(tmp_path, args, match):
    r = _cli("evaluate", "--liquid-model", "flow", "--out", tmp_path / "x", *args)
    assert r.returncode == 2 and match in r.stderr and "Traceback" not in r.stderr


def test_pour_duration_is_steps_times_the_control_period():
    from pour_gym.commands.evaluate import PourSpec, run_pour

    spec = PourSpec("t", "milk/blue", "milk", "small_opening", "blue", 400.0, 30.0, 0.0, 3)
    for hz in (10.0, 20.0):
        row = run_pour(spec, "p-controller", "flow", {"control_hz": hz})
        assert row["steps"] > 50
        assert row["duration_s"] == pytest.approx(row["steps"] / hz, abs=0.006)


def test_a_cup_made_deeper_or_shallower_keeps_its_floor_and_wall():
    """``--cup-depth CUP=MM``: the catalog cup cut (or continued) at the new depth, its floor
    and wall slope kept; the pours it cannot hold are left out; a bad item is one line and
    exit code 2."""
    from pour_gym.commands.evaluate import _fit_depths
    from pour_gym.task import max_target_mm
    from pour_gym.world.catalog import cup_with_depth, get_cup

    text = get_cup("text")
    short, deep = cup_with_depth("text", 80), cup_with_depth("text", 120)
    assert short.inner_height == pytest.approx(0.08) and deep.inner_height == pytest.approx(0.12)
    assert short.profile_r[0] == deep.profile_r[0] == text.profile_r[0]
    slope = (text.profile_r[-1] - text.profile_r[0]) / text.inner_height
    assert short.profile_r[-1] == pytest.approx(text.profile_r[0] + slope * 0.08)
    assert deep.profile_r[-1] == pytest.approx(text.profile_r[0] + slope * 0.12)
    assert short.volume_ml(40) == pytest.approx(text.volume_ml(40))  # the same cup below 8 cm
    specs = [s for s in expand(load_grid(), ["cups"]) if s.cup == "text"]
    kept = _fit_depths(specs, {"text": 60})  # targets of at most 40 mm fit
    assert 0 < len(kept) < len(specs)
    assert all(s.target_height_mm <= max_target_mm(cup_with_depth("text", 60)) for s in kept)
    for item, msg in (("text=deep", "must be CUP=MM"), ("mug=80", "unknown cup 'mug'")):
        r = _cli("evaluate", "--cup-depth", item, "--experiment", "cups", "--pours", "1")
        errors = [line for line in r.stderr.splitlines() if "error" in line]
        assert r.returncode == 2 and len(errors) == 1 and msg in errors[0]
