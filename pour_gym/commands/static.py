"""``pour-gym static``: the paper's Table 1 (static error at 60 mm) in simulation."""

from __future__ import annotations

import numpy as np

from pour_gym.sensing.camera import RGBDSensor
from pour_gym.sensing.perception import LiquidHeightEstimator, PerceptionConfig, eq1_factor
from pour_gym.sim.world import PourWorld

#: Table 1 of Do & Burgard: (mean, std) in mm at 60 mm in the blue cup.
PAPER_TABLE1 = {
    "water (raw)": (18.64, 0.18),
    "water": (58.77, 0.56),
    "milk (raw)": (60.37, 0.12),
}


def _scene_at_rest(liquid: str, cup: str, height_mm: float, seed: int):
    """A cup filled to ``height_mm`` (settled; empty when 0), its sensor and the pipeline with
    the cup found: ``(world, rng, sensor, estimator, liquid view)``."""
    world = PourWorld(liquid, "small_opening", cup)
    world.reset(0.0, height_mm)
    if height_mm > 0:
        world.liquid.advance([world.bottle_pose()] * 240, world.config.pbf.substep)
    rng = np.random.default_rng(seed)
    sensor = RGBDSensor(world.scene, world.liquid_props)
    props = world.liquid_props
    est = LiquidHeightEstimator(props.refractive_index, props.transparent, world.cup.floor_z)
    view = world.liquid.view()
    est.find_cup(sensor.capture(view, rng, full=True), rng)
    return world, rng, sensor, est, view


def static_error(
    liquid: str, height_mm: float = 60.0, cup: str = "blue", frames: int = 200, seed: int = 0
) -> dict:
    """Fill the cup to ``height_mm``, settle, and measure ``frames`` frames.

    Returns:
        Dict with true height, raw and corrected mean/std (mm), the Eq. 1 factor and alpha.
    """
    world, rng, sensor, est, view = _scene_at_rest(liquid, cup, height_mm, seed)
    props = world.liquid_props
    raw, corr, alpha = [], [], []
    for _ in range(frames):
        m = est.measure(sensor.capture(view, rng))
        if m.detected:
            raw.append(m.raw_mm)
            corr.append(m.height_mm)
            alpha.append(m.alpha_rad)
    world.close()
    a = float(np.mean(alpha)) if alpha else float("nan")
    return {
        "liquid": liquid,
        "cup": cup,
        "true_mm": float(world.liquid.true_cup_height_mm()),
        "frames": frames,
        "detected": len(raw),
        "raw_mean": float(np.mean(raw)) if raw else float("nan"),
        "raw_std": float(np.std(raw)) if raw else float("nan"),
        "mean": float(np.mean(corr)) if corr else float("nan"),
        "std": float(np.std(corr)) if corr else float("nan"),
        "alpha_deg": float(np.degrees(a)),
        "factor": eq1_factor(props.refractive_index, a) if props.transparent else 1.0,
        "cup_radius_mm": est.cup.radius * 1e3,
    }


def empty_cup_readings(liquid: str, cup: str = "blue", frames: int = 500, seed: int = 0) -> list:
    """What the pipeline reads of an empty cup at rest, frame by frame, with no "liquid
    present" test: the :class:`~pour_gym.sensing.perception.Measurement` of each frame (the
    device's noise alone)."""
    world, rng, sensor, est, view = _scene_at_rest(liquid, cup, 0.0, seed)
    out = [est.measure(sensor.capture(view, rng), bare=True) for _ in range(frames)]
    world.close()
    return out


def empty_table(liquids, cups, frames: int, seed: int) -> list[dict]:
    """:func:`empty_cup_readings` per liquid and cup: the raw height's mean and std over the
    frames (mm), the points' scatter over sqrt(points) (the standard error were the points
    independent, mm), their ratio (the noise's correlation factor, which
    ``PerceptionConfig.noise_correlation`` holds), the points' scatter itself
    (``PerceptionConfig.static_spread``), the largest reading in the packaged test's standard
    errors, and the frames the packaged test takes for liquid (false detections)."""
    cfg = PerceptionConfig()
    rows = []
    for liq in liquids:
        for cup in cups:
            ms = [m for m in empty_cup_readings(liq, cup, frames, seed) if m.raw_mm is not None]
            raw = np.array([m.raw_mm for m in ms])
            naive = np.array([m.spread_mm / np.sqrt(m.n_points) for m in ms])
            z = raw / (1e3 * cfg.empty_se(np.array([m.n_points for m in ms])))
            rows.append({
                "liquid": liq, "cup": cup, "frames": frames, "points": float(np.mean(
                    [m.n_points for m in ms])), "raw_mean": float(raw.mean()),
                "raw_std": float(raw.std()), "naive_se": float(naive.mean()),
                "spread": float(np.mean([m.spread_mm for m in ms])),
                "correlation": float(raw.std() / naive.mean()), "max_sigmas": float(z.max()),
                "false_detections": int(np.sum(z >= cfg.detect_sigmas)),
                "detect_sigmas": cfg.detect_sigmas,
            })  # fmt: skip
    return rows


def print_empty(rows: list[dict]) -> None:
    print(
        f"Empty cups at rest, {rows[0]['frames']} frames each: the pipeline's raw height with "
        f"no test (mm); liquid present at {rows[0]['detect_sigmas']:.0f} standard errors"
    )
    head = ("liquid", "cup", "points", "mean", "std", "scatter", "naive SE", "factor", "max SEs",
            "false")  # fmt: skip
    print("".join(f"{h:>11}" for h in head))
    for r in rows:
        vals = (r["points"], r["raw_mean"], r["raw_std"], r["spread"], r["naive_se"],
                r["correlation"], r["max_sigmas"])  # fmt: skip
        print(
            f"{r['liquid']:>11}{r['cup']:>11}"
            + "".join(f"{v:>11.2f}" for v in vals)
            + f"{r['false_detections']:>11}"
        )


def print_table(results: list[dict]) -> None:
    print(f"Static error, {results[0]['frames']} frames (simulation vs. Do & Burgard Table 1)")
    print(f"{'measurement':<22}{'true mm':>9}{'sim mean +- std':>20}{'paper':>18}")
    for r in results:
        name = r["liquid"]
        rows = [(f"{name} (raw)", r["raw_mean"], r["raw_std"])]
        if r["factor"] != 1.0:
            rows.append((name, r["mean"], r["std"]))
        for label, m, s in rows:
            paper = PAPER_TABLE1.get(label)
            ptxt = f"{paper[0]:.2f} +- {paper[1]:.2f}" if paper else "-"
            print(f"{label:<22}{r['true_mm']:>9.2f}{m:>12.2f} +- {s:<5.2f}{ptxt:>18}")
    for r in results:
        if r["factor"] != 1.0:
            print(
                f"Eq. 1 magnification for {r['liquid']}: {r['factor']:.2f} "
                f"(alpha {r['alpha_deg']:.1f} deg; paper ~4.03)"
            )
