"""It pours like a liquid: onset, head, neck, opening, viscosity, after-flow."""

import numpy as np
import pytest
from helpers import after_flow, onset_angle, ramp_interval, scripted_pour

#: Every test here pours the particle liquid (the marked set, `-m heavy`).
pytestmark = pytest.mark.heavy


def _outflow(recs, volume):
    return np.array([volume - r.volumes.bottle_ml for r in recs])


def _flow_start(out):
    return int(np.argmax(out > 1.0))


def test_onset_angle_is_larger_for_less_liquid():
    a200, a500 = onset_angle(200.0), onset_angle(500.0)
    assert np.isfinite(a200) and np.isfinite(a500)
    assert a200 > a500 + 5.0


def test_flow_rate_grows_with_head():
    rates = {}
    for vol in (300.0, 500.0):
        recs, _ = scripted_pour("water", "small_opening", vol, 95.0, 3.0)
        out = _outflow(recs, vol)
        k = _flow_start(out)
        rates[vol] = out[k + 10] - out[k]  # ml in the first second of flow
    assert rates[500.0] > 1.2 * rates[300.0]


def test_neck_does_not_clog():
    recs, _ = scripted_pour("water", "small_opening", 500.0, 95.0, 3.0)
    out = _outflow(recs, 500.0)
    k = _flow_start(out)
    per_step = np.diff(out[k : k + 20])  # two seconds of flow at a fixed tilt
    assert (per_step > 0).all(), per_step


def _time_to_deliver(liquid, bottle, ml):
    recs, _ = scripted_pour(liquid, bottle, 400.0, 95.0, 2.5)
    out = _outflow(recs, 400.0)
    k = _flow_start(out)
    reached = np.nonzero(out >= ml)[0]
    assert len(reached), f"{liquid}/{bottle} never delivered {ml} ml"
    return (reached[0] - k) * 0.1


def test_wide_bottle_delivers_faster():
    assert _time_to_deliver("water", "wide_opening", 100.0) < 0.8 * _time_to_deliver(
        "water", "small_opening", 100.0
    )


def test_olive_oil_pours_slower_than_water():
    assert _time_to_deliver("olive_oil", "small_opening", 100.0) >= 1.3 * _time_to_deliver(
        "water", "small_opening", 100.0
    )


#: Olive oil's time from the first ml to 40 ml under a rising tilt, over water's, on the
#: particles: the known 1.02x (docs/fidelity.md: viscosity where the flow is thin; the flow
#: liquid meets the fidelity target of 1.15x, test_flow.py). Held in a band on both sides, so a
#: fix and a worse regression both show.
THIN_FLOW_RATIO = 1.02


def test_olive_oil_from_its_first_ml_under_a_rising_tilt_is_the_known_ratio():
    """Under 0.2 rad/s from upright: within 0.06 of :data:`THIN_FLOW_RATIO`."""
    ratio = ramp_interval("olive_oil") / ramp_interval("water")
    assert abs(ratio - THIN_FLOW_RATIO) <= 0.06, ratio


def test_liquid_keeps_arriving_after_tilt_back_then_stops():
    recs, _ = scripted_pour("water", "small_opening", 400.0, 95.0, 2.0)
    phases = [r.phase for r in recs]
    stop, flying, cup = after_flow(recs)  # the bottle has stopped losing liquid
    flight = np.array([r.volumes.flight_ml for r in recs])
    assert flying > 0.1 and cup[stop + 2] > cup[stop]  # the stream still arrives
    upright = phases.index("settle")
    t_up = recs[upright].t
    later = [i for i, r in enumerate(recs) if r.t >= t_up + 2.0]
    assert later, "scripted pour too short"
    i = later[0]
    assert flight[i] == 0.0
    assert cup[i:].max() == cup[i:].min()
    for r in recs:
        assert r.volumes.spilled_ml <= 2.0
