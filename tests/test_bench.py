"""``pour-gym bench``: what it prints is what it ran (speeds themselves are not asserted)."""

import numpy as np
import pytest

from pour_gym.commands import bench


def test_physics_bench_reports_the_pour_it_ran(capsys):
    r = bench.bench_physics(volume_ml=300.0, angle_deg=95.0, hold_s=1.0, liquid_model="flow")
    assert r["volume_ml"] == 300.0 and r["angle_deg"] == 95.0
    assert r["control_steps"] > 20 and r["control_steps_per_s"] > 0
    assert 0.0 < r["poured_ml"] < 300.0
    bench.print_physics(r)
    out = capsys.readouterr().out
    assert "300 ml water" in out and "tilt 95 deg" in out


def test_targets_say_met_or_not(capsys):
    bench.print_targets(
        {
            "env_flow_random": {"steps_per_s": 1200.0},
            "reset_flow": {"mean_ms": 80.0},
            "vec": {"scaling": 1.9},
        }
    )
    out = capsys.readouterr().out.splitlines()
    assert any("random actions" in x and "met)" in x and "NOT" not in x for x in out)
    assert any("reset, flow" in x and "NOT met" in x for x in out)
    assert any("vector env" in x and "met)" in x and "NOT" not in x for x in out)
    assert not any("P-controller" in x for x in out)  # only the parts that ran


def test_vec_report_names_each_ratio(capsys):
    bench.print_vec(
        {
            "liquid_model": "flow",
            "one": 800.0,
            "two": 1000.0,
            "scaling": 1.25,
            "solo": 1250.0,
            "independent_pair": 2400.0,
            "independent_scaling": 1.92,
            "lockstep_ceiling": 1.6,
        }
    )
    out = capsys.readouterr().out
    assert "1000.0  (1.25x)" in out
    assert "vs a plain env  0.80x" in out
    assert "2400.0  (1.92x one alone, 1250.0" in out
    assert "lockstep ceiling            1.60x" in out


def test_lockstep_ceiling_is_two_for_equal_steps_and_falls_with_their_spread():
    even = np.full(100, 1e-3)
    assert bench.lockstep_ceiling(even, even) == pytest.approx(2.0)
    # Alternating slow and fast steps, out of phase: every lockstep step waits for a slow one.
    slow_fast = np.tile([2e-3, 1e-3], 50)
    assert bench.lockstep_ceiling(slow_fast, slow_fast[::-1]) == pytest.approx(1.5)
    assert bench.lockstep_ceiling(slow_fast, slow_fast) == pytest.approx(2.0)
    # Only the calls both envs made are compared.
    assert bench.lockstep_ceiling(even, np.full(30, 1e-3)) == pytest.approx(2.0)


@pytest.mark.heavy
def test_bench_against_a_commit_runs_both_trees_and_prints_a_ratio_per_figure(capsys):
    """``bench --against HEAD`` (env and sensing) on a tiny budget: both trees ran (a
    worktree of the commit and this tree, each its own numba cache), one ratio line per
    figure; the worktree is gone afterwards."""
    import subprocess
    from pathlib import Path

    from pour_gym.commands import bench_against

    repo = Path(__file__).resolve().parents[1]
    res = bench_against.compare(
        "HEAD", ["env", "sensing"], rounds=1, steps=2, episodes=1, repo=repo
    )
    row = res["rounds"][0]
    assert set(row) == {"rev:env", "tree:env", "rev:sensing", "tree:sensing"}
    assert row["rev:env"]["steps"] > 0 and row["tree:env"]["steps"] > 0
    # The sensing probe is timed with liquid in the cup.
    assert row["rev:sensing"]["height_mm"] > 0 and row["tree:sensing"]["env_steps_per_s"] > 0
    f = res["figures"]["env: env_steps_per_s"]
    assert f["ratio"] > 0 and f["ratio_low"] <= f["ratio"] <= f["ratio_high"]
    text = bench_against.table(res, "HEAD")
    assert "env: env_steps_per_s" in text and "x" in text.splitlines()[-2]
    worktrees = subprocess.run(
        ["git", "worktree", "list"], cwd=repo, capture_output=True, text=True
    ).stdout
    assert "pour_gym_bench_" not in worktrees


def test_bench_against_a_bad_revision_is_one_line_exit_2(capsys):
    from pour_gym.commands.cli import main

    with pytest.raises(SystemExit) as err:
        main(["bench", "--against", "no-such-rev-123", "--part", "env"])
    assert err.value.code == 2
    msg = capsys.readouterr().err.strip()
    assert "no such commit" in msg and len(msg.splitlines()) == 1
    with pytest.raises(SystemExit) as err:
        main(["bench", "--against", "HEAD", "--part", "threads"])
    assert err.value.code == 2
    assert "valid: physics, env" in capsys.readouterr().err


def test_bench_out_writes_the_runs_record_and_the_speed_page_is_written_from_records(
    tmp_path, capsys
):
    """``bench --out FILE`` writes what ran, where and when, and its results; the speed page's
    figures are a table per record, the targets met or not as the record's values say."""
    import json

    from pour_gym import __version__
    from pour_gym.commands import bench_record
    from pour_gym.commands.cli import main

    out = tmp_path / "bench" / "physics.json"
    assert main(["bench", "--part", "physics", "--liquid-model", "flow", "--out", str(out)]) == 0
    rec = json.loads(out.read_text())
    assert rec["kind"] == "bench" and rec["version"] == __version__
    assert rec["command"].endswith(f"--out {out}") and len(rec["commit"]) >= 40
    assert rec["machine"]["cores"] >= 1 and rec["machine"]["numba"]
    assert rec["results"]["physics_flow"]["control_steps_per_s"] > 0
    # A made-up record of each kind: the page shows its values, not typed ones.
    fake = dict(rec, results={"reset_flow": {"mean_ms": 80.0}})
    bench_record.write(tmp_path / "bench" / "a.json", fake)
    against = dict(rec, kind="against", results={
        "rev": "f" * 40, "rounds": [{}, {}],
        "figures": {"physics: x": {"rev": 2.0, "tree": 1.0, "ratio": 2.0, "ratio_low": 1.9,
                                   "ratio_high": 2.1}},
    })  # fmt: skip
    bench_record.write(tmp_path / "bench" / "b.json", against)
    page = bench_record.speed_page(f"top\n{bench_record.BEGIN}\nold\n{bench_record.END}\nend\n",
                                   tmp_path / "bench")  # fmt: skip
    assert page.startswith("top\n") and page.endswith("end\n") and "old" not in page
    assert "| reset, flow, ms (mean) | <= 50 | 80.00 | **no** |" in page
    assert "| physics: x | 2.000 | 1.000 | 2.00x | 1.90-2.10x |" in page
    with pytest.raises(ValueError, match="markers"):
        bench_record.speed_page("no markers", tmp_path / "bench")


@pytest.mark.heavy
def test_the_learners_bench_times_each_learner_with_its_config(capsys):
    r = bench.bench_learners(steps=64)
    labels = [x["label"] for x in r["learners"]]
    assert labels == [x[0] for x in bench.LEARNERS]
    assert all(x["steps_per_s"] > 0 for x in r["learners"])
    assert r["ppo_steps_per_s"] == max(x["steps_per_s"] for x in r["learners"][:3])
    bench.print_learners(r)
    bench.print_targets({"learners": r})
    out = capsys.readouterr().out
    assert "PPO, 8 envs in 1 process" in out and "train, flow: PPO env steps/s" in out
