"""pour-gym record: GIF and MP4 with the three panels, frames that change over time."""

import subprocess
import sys

import imageio.v2 as imageio
import numpy as np
import pytest

from pour_gym.commands.record import record

TASK = {"liquid": "milk", "cup": "blue", "initial_volume_ml": 400.0, "target_height_mm": 40.0}


@pytest.mark.parametrize("ext", [".gif", ".mp4"])
def test_record_writes_three_panel_frames_that_change(tmp_path, ext):
    out = tmp_path / f"pour{ext}"
    res = record(out, task=TASK, max_s=3.0, size=(480, 160), every=2)
    assert res["frames"] == 16  # steps 0, 2, ..., 30
    frames = np.array(imageio.mimread(out))[..., :3]
    assert frames.shape[0] == res["frames"] and frames.shape[1:3] == (160, 480)
    # Three panels: the side view (left), the depth crop (middle), the plot (right); all change.
    third = 480 // 3
    for k in range(3):
        panel = frames[:, :, k * third : (k + 1) * third].astype(int)
        assert np.abs(panel[-1] - panel[0]).mean() > 0.5, k


def test_record_bad_extension_is_one_line_exit_2(tmp_path):
    cmd = [
        sys.executable,
        "-m",
        "pour_gym.commands.cli",
        "record",
        "--out",
        str(tmp_path / "x.avi"),
    ]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 2 and "--out must end in .gif or .mp4" in r.stderr
