"""``pour-gym sensor-error``: what the sensor makes of the simulated liquid while it pours.

Scripted pours (tilt, hold, back, settle; volumes and angles off the grid) of one liquid per
optical class and model are sensed every control step through the device model and the paper's
pipeline (the per-frame height after Eq. 1, before the filter), against the ground truth (the
cup's volume through its height function). Each step is labelled ``landing`` (liquid in flight
and in the cup), ``settled`` (the first second after the outflow ended and the last drop
landed) or neither; ``errors.csv`` holds every step, ``summary.md`` the mean and standard
deviation of measured minus true per class, model and phase, and ``fig_surface.png`` a frame
of a particle pour of milk while the stream lands: the depth crop the camera gives of the
reconstructed surface, the crop of a flat disc at the true height in its place, and the
surface itself.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

from pour_gym.commands.pours import tilt_hold_back
from pour_gym.env import SENSING_LATENCY_S
from pour_gym.sensing.camera import CameraConfig
from pour_gym.sensing.height import HeightSensing
from pour_gym.sim.world import PourWorld, WorldConfig

#: (liquid, optical class, cup, initial volume ml, hold angle deg, hold s, seed): off the
#: grid; water in each of the three cups, where the cup decides how much floor is seen.
POURS = [
    ("water", "transparent", "blue", 330.0, 97.0, 2.0, 21),
    ("water", "transparent", "text", 330.0, 97.0, 2.0, 25),
    ("water", "transparent", "patterned", 330.0, 97.0, 2.0, 26),
    ("olive_oil", "transparent", "blue", 380.0, 96.0, 2.5, 22),
    ("milk", "opaque", "blue", 330.0, 97.0, 2.0, 23),
    ("orange_juice", "opaque", "blue", 380.0, 96.0, 2.5, 24),
]
FIELDS = ("model", "liquid", "class", "cup", "t_s", "phase", "measured_mm", "true_mm", "error_mm")


def sense_pour(liquid: str, cls: str, cup: str, volume: float, angle: float, hold: float,
               seed: int, liquid_model: str) -> list[dict]:  # fmt: skip
    """Every control step of one scripted pour, sensed (see the module docstring)."""
    world = PourWorld(liquid, "small_opening", cup, WorldConfig(liquid_model=liquid_model))
    world.reset(volume)
    rng = np.random.default_rng(seed)
    sensing = HeightSensing(world)
    sensing.reset(rng)
    rows: list[dict] = []
    ended: list[float] = []

    def on_step(rec) -> None:
        m = sensing.step(rng).measured_mm
        v = rec.volumes
        if rec.phase in ("back", "settle") and v.flight_ml < 0.05 and not ended:
            ended.append(rec.t)
        if v.flight_ml >= 0.5 and v.cup_ml > 0:
            phase = "landing"
        elif ended and rec.t - ended[0] <= 1.0:
            phase = "settled"
        else:
            phase = ""
        true = world.true_height_mm()
        rows.append({
            "model": liquid_model, "liquid": liquid, "class": cls, "cup": cup,
            "t_s": round(rec.t, 4), "phase": phase, "measured_mm": "" if m is None else round(m, 4),
            "true_mm": round(true, 4), "error_mm": "" if m is None else round(m - true, 4),
        })  # fmt: skip

    tilt_hold_back(world, np.radians(angle), hold, settle_s=1.5, on_step=on_step)
    world.close()
    return rows


def summary(rows: list[dict]) -> str:
    """The markdown table of measured minus true height per model, class, cup and phase."""
    lines = [
        "| model | class | cup | phase | frames | valid | mean, mm | std, mm |",
        "|---|---|---|---|---|---|---|---|",
    ]

    def key(r: dict) -> tuple:
        return r["model"], r["class"], r["cup"], r["phase"]

    for k in sorted({key(r) for r in rows if r["phase"]}):
        sel = [r for r in rows if key(r) == k]
        e = np.array([float(r["error_mm"]) for r in sel if r["error_mm"] != ""])
        stats = f"{e.mean():+.2f} | {e.std():.2f}" if len(e) else "- | -"
        lines.append(f"| {' | '.join(k)} | {len(sel)} | {len(e)} | {stats} |")
    return "\n".join(lines) + "\n"


def first_seen(rows: list[dict]) -> str:
    """The markdown table of when each pour's first height is captured (the frame in which the
    pipeline first finds liquid; the loop delay comes on top in the env): the true height
    then, mm, and the time since the liquid first landed in the cup, s."""
    lines = [
        "| model | liquid | cup | first height at true mm | s after the liquid lands |",
        "|---|---|---|---|---|",
    ]
    for k in sorted({(r["model"], r["liquid"], r["cup"]) for r in rows}):
        sel = [r for r in rows if (r["model"], r["liquid"], r["cup"]) == k]
        landed = next((r for r in sel if float(r["true_mm"]) > 0), None)
        seen = next((r for r in sel if r["measured_mm"] != ""), None)
        if landed is None or seen is None:
            lines.append(f"| {' | '.join(k)} | - | - |")
            continue
        dt = float(seen["t_s"]) - float(landed["t_s"])
        lines.append(f"| {' | '.join(k)} | {float(seen['true_mm']):.1f} | {dt:.1f} |")
    return "\n".join(lines) + "\n"


def surface_figure(path: Path) -> None:
    """``fig_surface.png``: a particle pour of milk while the stream lands (see the module
    docstring)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pour_gym.liquid.base import LiquidView

    world = PourWorld("milk", "small_opening", "blue")
    world.reset(350.0, 30.0)
    sensing = HeightSensing(world, camera=CameraConfig(noise=False))
    sensing.reset(np.random.default_rng(0))
    while world.time < 3.0:
        world.step(1.0 if world.wrist_angle < np.radians(100) else 0.0)
    view = world.liquid.view()
    cp = world.scene.cup_pose.position
    floor = cp[2] + world.cup.floor_z
    true_z = floor + world.true_height_mm() * 1e-3
    crops = [
        sensing.sensor.capture(v, np.random.default_rng(1)).depth
        for v in (view, LiquidView(true_z, view.stream, view.particle_radius))
    ]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    fig.subplots_adjust(wspace=0.5)
    ours, disc = crops
    im = axes[0].imshow(np.where(ours > 0, ours, np.nan), cmap="viridis")
    axes[0].set_title("depth crop of the particles' surface", fontsize=10)
    fig.colorbar(im, ax=axes[0], label="depth, m (invalid: white)", shrink=0.8)
    both = (ours > 0) & (disc > 0)
    diff = np.where(both, (ours - disc) * 1e3, np.nan)
    lim = float(np.nanpercentile(np.abs(diff), 99)) or 1.0
    im1 = axes[1].imshow(diff, cmap="RdBu", vmin=-lim, vmax=lim)
    axes[1].set_title(f"minus a flat disc at the true {true_z - floor:.4f} m", fontsize=10)
    fig.colorbar(im1, ax=axes[1], label="depth difference, mm", shrink=0.8)
    for ax in axes[:2]:
        ax.axis("off")
    f = view.field
    g = np.arange(f.z.shape[0]) * f.cell
    ext = [(f.x0 - cp[0]) * 1e3, (f.x0 + g[-1] - cp[0]) * 1e3]
    ext += [(f.y0 - cp[1]) * 1e3, (f.y0 + g[-1] - cp[1]) * 1e3]
    zz = np.where(f.wet(), (f.z - floor) * 1e3, np.nan)
    im2 = axes[2].imshow(zz, origin="lower", extent=ext, cmap="magma")
    axes[2].set_title(f"reconstructed surface (true {world.true_height_mm():.1f} mm)", fontsize=10)
    axes[2].set_xlabel("x, mm")
    axes[2].set_ylabel("y, mm")
    fig.colorbar(im2, ax=axes[2], label="height above the floor, mm", shrink=0.8)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    world.close()


def main(out: str, models: tuple[str, ...] = ("particles", "flow"), figure: bool = True) -> str:
    """Sense every pour of :data:`POURS` with each model; write ``errors.csv``, ``summary.md``,
    ``command.txt`` (and ``fig_surface.png``) into ``out``; returns the summary."""
    from tqdm import tqdm

    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    jobs = [(p, m) for m in models for p in POURS]
    for pour, model in tqdm(jobs, desc="sensed pours", unit="pour"):
        rows += sense_pour(*pour, liquid_model=model)
    with open(folder / "errors.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=FIELDS)
        w.writeheader()
        w.writerows(rows)
    text = summary(rows)
    command = " ".join(["pour-gym", *sys.argv[1:]]) if sys.argv[1:] else "pour-gym sensor-error"
    (folder / "command.txt").write_text(command + "\n")
    (folder / "summary.md").write_text(
        "# Measured minus true height while pouring and settled\n\n"
        f"`{command}` (pour_gym/commands/sensor_error.py): the per-frame height after Eq. 1, "
        "before the filter; `landing`: liquid in flight and in the cup; `settled`: the first "
        "second after the last drop landed.\n\n" + text + "\nWhen the first height is "
        f"captured (the env's loop delay, {SENSING_LATENCY_S:g} s by default, comes on top):\n\n"
        + first_seen(rows)
    )
    if figure:
        surface_figure(folder / "fig_surface.png")
    return text
