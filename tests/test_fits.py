"""The fitted constants are what their fitting commands give on today's code (slow: each refit
simulates its particle pours again).

Run: ``python -m pytest -m slow tests/test_fits.py``. A failure means the simulation changed
under a fitted file: rerun the fit command and commit its output (the message says which).
"""

from importlib import resources

import pytest
import yaml


def _packaged(name: str) -> dict:
    return yaml.safe_load(resources.files("pour_gym.data").joinpath(name).read_text())


@pytest.mark.slow
def test_flow_constants_are_the_refit_of_the_particle_pours():
    from pour_gym.commands.fit_flow import main

    committed = _packaged("flow.yml")
    refit = main(dry_run=True)
    hint = "the particle liquid changed: rerun `pour-gym fit-flow` and commit flow.yml"
    assert refit["discharge"] == pytest.approx(committed["discharge"], rel=0.03), hint
    assert refit["viscous_drag"] == pytest.approx(committed["viscous_drag"], rel=0.15), hint
    assert refit["lag_s"] == pytest.approx(committed["lag_s"], abs=0.005), hint
    for key, rms in committed["cup_rms_ml"].items():
        assert refit["cup_rms_ml"][key] == pytest.approx(rms, abs=1.0), (key, hint)
    # The crater fitted to the particles' surfaces: the surfaces' RMS as committed.
    for key, rms in committed["surface_rms_mm"].items():
        assert refit["surface_rms_mm"][key] == pytest.approx(rms, abs=0.1), (key, hint)


@pytest.mark.slow
def test_kalman_parameters_are_the_refit_of_the_sensed_pours():
    from pour_gym.commands.fit_kalman import main

    committed = _packaged("kalman.yml")
    refit = main(write=False)
    hint = "the sensor changed: rerun `pour-gym fit-kalman` and commit kalman.yml"
    for cls in ("transparent", "opaque"):
        # R is a mean of squares over ~110 frames; q comes from a grid of factor-1.33 steps.
        assert refit[cls]["r_mm2"] == pytest.approx(committed[cls]["r_mm2"], rel=0.25), hint
        ratio = refit[cls]["q_mm2_per_s3"] / committed[cls]["q_mm2_per_s3"]
        assert 0.5 <= ratio <= 2.0, (cls, ratio, hint)
