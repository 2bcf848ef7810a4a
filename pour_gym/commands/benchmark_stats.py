"""The benchmark table's statistics, in the form of rl-baselines3-zoo's and Open RL Benchmark's
tables (Agarwal et al. 2021, *Deep RL at the Edge of the Statistical Precipice*): per
algorithm the mean, median and interquartile mean (IQM) of a per-pour score pooled over seeds
and tasks, each with a 95 % bootstrap interval that resamples the seeds and, within each, the
tasks (so a lucky seed widens it); and when a run first beat a reference.
"""

from __future__ import annotations

import numpy as np

#: Bootstrap resamples of each interval.
RESAMPLES = 2000
#: The seed of the bootstrap's generator (the table is the same on every rebuild).
BOOTSTRAP_SEED = 0


def iqm(x) -> float:
    """The interquartile mean: the mean of the middle 50 % of the values (the lowest and the
    highest quarter dropped, fractional ends weighted as scipy's ``trim_mean`` does not; here
    by sorting and weighting, so that it is defined for any count)."""
    v = np.sort(np.asarray(x, float).ravel())
    n = len(v)
    if n == 0:
        raise ValueError("iqm of no values")
    lo, hi = 0.25 * n, 0.75 * n
    # Each value's share of [lo, hi] when value k covers [k, k + 1].
    k = np.arange(n)
    w = np.clip(np.minimum(k + 1, hi) - np.maximum(k, lo), 0.0, 1.0)
    return float(np.sum(w * v) / np.sum(w))


STATISTICS = {"mean": np.mean, "median": np.median, "IQM": iqm}


def bootstrap_ci(
    scores: list[np.ndarray],
    stat,
    resamples: int = RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
) -> tuple[float, float, float]:
    """The statistic of the pooled scores and its 95 % bootstrap interval.

    Args:
        scores: One array per seed, of its per-task scores.
        stat: A function of a 1-d array.
        resamples: Bootstrap resamples.
        seed: The generator's seed.

    Returns:
        ``(value, low, high)``.
    """
    runs = [np.asarray(s, float).ravel() for s in scores if len(s)]
    if not runs:
        raise ValueError("bootstrap of no scores")
    value = float(stat(np.concatenate(runs)))
    rng = np.random.default_rng(seed)
    out = np.empty(resamples)
    for b in range(resamples):
        picked = rng.integers(0, len(runs), len(runs))
        out[b] = stat(np.concatenate([runs[i][rng.integers(0, len(runs[i]), len(runs[i]))]
                                      for i in picked]))  # fmt: skip
    low, high = np.percentile(out, [2.5, 97.5])
    return value, float(low), float(high)


def first_beat(
    timesteps, wall_s, errors, successes, ref_error: float, ref_success: float
) -> tuple[int | None, float | None]:
    """The first evaluation at which a run's held-out error is below the reference's and its
    success at least the reference's: ``(timesteps, wall s)``, or ``(None, None)`` if none."""
    for t, w, e, s in zip(timesteps, wall_s, errors, successes, strict=True):
        if e < ref_error and s >= ref_success:
            return int(t), float(w)
    return None, None
