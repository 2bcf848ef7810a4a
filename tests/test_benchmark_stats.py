"""The benchmark table's statistics: the IQM, the bootstrap intervals over seeds and tasks,
and when a run first beat a reference."""

import numpy as np
import pytest

from pour_gym.commands.benchmark_stats import bootstrap_ci, first_beat, iqm


def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm([1, 2, 3, 4]) == pytest.approx(2.5)
    assert iqm([0, 1, 2, 3, 4, 5, 6, 100]) == pytest.approx(3.5)  # the outlier dropped
    # Fractional quarters: 5 values, [1.25, 3.75] of the sorted ranks.
    assert iqm([10, 0, 1, 2, 3]) == pytest.approx((0.75 * 1 + 2 + 0.75 * 3) / 2.5)
    with pytest.raises(ValueError):
        iqm([])


def test_bootstrap_interval_holds_the_value_is_seeded_and_widens_with_a_stray_seed():
    rng = np.random.default_rng(0)
    even = [rng.normal(5.0, 1.0, 16) for _ in range(3)]
    v, lo, hi = bootstrap_ci(even, np.mean)
    assert lo < v < hi and v == pytest.approx(np.mean(np.concatenate(even)))
    assert bootstrap_ci(even, np.mean) == (v, lo, hi)  # the same table on every rebuild
    stray = [*even[:2], even[2] + 10.0]
    _, lo2, hi2 = bootstrap_ci(stray, np.mean)
    assert hi2 - lo2 > 3 * (hi - lo)  # a seed apart from the others widens it
    with pytest.raises(ValueError):
        bootstrap_ci([], np.mean)


def test_first_beat_needs_a_lower_error_and_no_lower_success():
    t, w = [100, 200, 300], [1.0, 2.0, 3.0]
    assert first_beat(t, w, [5.0, 3.0, 2.0], [0.5, 0.6, 0.9], 4.0, 0.7) == (300, 3.0)
    assert first_beat(t, w, [5.0, 3.0, 2.0], [0.5, 0.8, 0.9], 4.0, 0.7) == (200, 2.0)
    assert first_beat(t, w, [5.0, 5.0, 5.0], [1.0, 1.0, 1.0], 4.0, 0.7) == (None, None)
