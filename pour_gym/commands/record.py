"""``pour-gym record``: one pour as a video of three panels, frame by frame.

Left, the scene from the side with the liquid drawn (:class:`~pour_gym.sim.view.SideView`);
middle, the depth crop around the cup as the device reports it (colour-mapped, invalid pixels
black); right, the heights so far: true, raw (h_r), after Eq. 1, Kalman-filtered and the target,
with the wrist angle. imageio writes GIF or MP4 (its ffmpeg plugin).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

FORMATS = (".gif", ".mp4")


def _figure(width_px: int, height_px: int, dpi: int = 80):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi)
    axes = [
        fig.add_axes(r)
        for r in ((0.0, 0.0, 0.3, 1.0), (0.31, 0.08, 0.26, 0.84), (0.63, 0.14, 0.32, 0.76))
    ]
    return fig, (*axes, axes[2].twinx())


def record(
    out: str | Path,
    agent: str = "p-controller",
    task: dict | None = None,
    liquid_model: str = "flow",
    seed: int = 0,
    fps: float = 10.0,
    max_s: float = 60.0,
    size: tuple[int, int] = (960, 320),
    every: int = 1,
) -> dict:
    """Run one pour with ``agent`` and write it to ``out`` (.gif or .mp4).

    Args:
        out: Output file; its extension picks the format.
        agent: An agent spec (:func:`agents.loader.load_agent`).
        task: Task keys for ``Pour-v1`` (None entries are sampled).
        liquid_model: ``flow`` or ``particles``.
        seed: Reset seed.
        fps: Frames per second of the video.
        max_s: Longest simulated time recorded, s.
        size: Frame size (width, height), px.
        every: Keep every n-th control step as a frame.

    Returns:
        Frame count, frame size and the pour's final error.

    Raises:
        ValueError: on an extension other than .gif or .mp4, or a bad agent or task.
    """
    import gymnasium as gym
    import imageio.v2 as imageio  # MP4 through its ffmpeg plugin
    from tqdm import tqdm

    import pour_gym  # noqa: F401
    from agents.loader import load_agent
    from pour_gym.sim.view import SideView

    out = Path(out)
    if out.suffix.lower() not in FORMATS:
        raise ValueError(f"--out must end in {' or '.join(FORMATS)}, got {out.name!r}")
    policy = load_agent(agent)
    env = gym.make(
        "Pour-v1",
        liquid_model=liquid_model,
        **{k: v for k, v in (task or {}).items() if v is not None},
    )
    obs, info = env.reset(seed=seed)
    u = env.unwrapped
    u.sensing.whole_crop = True  # the figure shows the whole crop every frame
    side = SideView(u.world, 320, 320)
    fig, axes = _figure(*size)
    hist: dict[str, list] = {k: [] for k in ("t", "true", "raw", "eq1", "est", "angle")}
    frames, state, done, k = [], None, False, 0
    steps = int(max_s / u.world.control_dt)
    bar = tqdm(total=steps, desc="recording", unit="step")
    while True:
        hist["t"].append(k * u.world.control_dt)
        hist["true"].append(info["true_height_mm"])
        hist["raw"].append(np.nan if info["raw_height_mm"] is None else info["raw_height_mm"])
        hist["eq1"].append(
            np.nan if info["measured_height_mm"] is None else info["measured_height_mm"]
        )
        hist["est"].append(info["estimated_height_mm"])
        hist["angle"].append(np.degrees(info["wrist_angle_rad"]))
        if k % every == 0 or done:
            frames.append(_draw(fig, axes, side.render(), u.sensing.last_frame.depth, hist, info))
        if done or k >= steps:
            break
        action, state = policy.predict(obs, state=state, deterministic=True)
        obs, _, term, trunc, info = env.step(action)
        done = term or trunc
        k += 1
        bar.update()
    bar.close()
    env.close()
    import matplotlib.pyplot as plt

    plt.close(fig)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix.lower() == ".gif":
        from PIL import Image

        # 64 colours per frame keep a pour GIF to a few hundred kB (the panels are flat colours).
        ims = [
            Image.fromarray(f).quantize(colors=64, method=Image.Quantize.MEDIANCUT) for f in frames
        ]
        ims[0].save(
            out,
            save_all=True,
            append_images=ims[1:],
            duration=int(1000 / fps),
            loop=0,
            optimize=True,
        )
    else:
        imageio.mimsave(out, frames, fps=fps, macro_block_size=1)
    return {
        "frames": len(frames),
        "size": frames[0].shape[1::-1],
        "error_mm": info["true_height_mm"] - info["target_height_mm"],
    }


def _draw(fig, axes, side_rgb, depth, hist, info) -> np.ndarray:
    ax_side, ax_depth, ax_plot, ax2 = axes
    for ax in axes:
        ax.clear()
    ax_side.imshow(side_rgb)
    ax_side.set_axis_off()
    ax_side.text(
        4,
        14,
        f"{info['liquid'].replace('_', ' ')}, {info['cup']} cup\n"
        f"bottle {info['bottle_ml']:.0f} ml, cup {info['cup_ml']:.0f} ml",
        fontsize=7,
        va="top",
        color="white",
        bbox={"facecolor": "black", "alpha": 0.5, "pad": 2},
    )
    valid = depth > 0
    shown = np.ma.masked_where(~valid, depth)
    import matplotlib

    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="black")
    lo, hi = np.percentile(depth[valid], [2, 98]) if valid.any() else (0.6, 0.9)
    ax_depth.imshow(shown, cmap=cmap, vmin=lo, vmax=hi)
    ax_depth.set_title("depth crop (black: invalid)", fontsize=8)
    ax_depth.set_axis_off()
    t = hist["t"]
    lines = (
        ("true", "k-", "true"),
        ("raw", "C1.", "raw h_r"),
        ("eq1", "C2.", "after Eq. 1"),
        ("est", "C0-", "filtered"),
    )
    for key, style, label in lines:
        ax_plot.plot(t, hist[key], style, ms=2, lw=1.2, label=label)
    ax_plot.axhline(info["target_height_mm"], color="r", ls="--", lw=1, label="target")
    ax_plot.set_xlabel("time [s]", fontsize=8)
    ax_plot.set_ylabel("height [mm]", fontsize=8)
    ax_plot.set_xlim(0, max(5.0, t[-1]))
    ax_plot.set_ylim(-5, max(20.0, info["target_height_mm"] * 1.3))
    ax_plot.tick_params(labelsize=7)
    ax_plot.legend(fontsize=6, loc="upper left")
    ax2.yaxis.tick_right()
    ax2.yaxis.set_label_position("right")
    ax2.plot(t, hist["angle"], color="0.6", lw=1)
    ax2.set_ylim(0, 140)
    ax2.set_ylabel("wrist [deg]", fontsize=8, color="0.4")
    ax2.tick_params(labelsize=7)
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
