"""Aggregate statistics for the leaderboard: mean and IQM with bootstrap intervals, Wilson rates.

docs/design.md ("Evaluation protocol") asks for the mean and the interquartile mean (IQM, the mean
of the middle 50% of the values, robust to a few outlier episodes) with 95% bootstrap confidence
intervals, and a success rate with a Wilson score interval (which, unlike the normal
approximation, stays inside [0, 1] and behaves at 0/n and n/n).

The bootstrap is the percentile bootstrap. When values from several scenarios are pooled, pass
``strata`` (e.g. the scenario id of each value): each resample then draws, *within every stratum*,
as many values as that stratum has, so the mix of scenarios is the same in every resample and the
interval reflects episode-to-episode noise, not a random re-weighting of scenarios. Every
randomised function takes a ``seed`` (int) or a ``np.random.Generator``; nothing seeds globally.

NaN values (e.g. the mission time of an unsuccessful episode) are dropped before aggregation;
the returned ``n`` says how many values were used.

Paired comparisons (`paired_difference`, `paired_success_difference`): every policy runs on the
same seeds, so two policies are compared seed by seed. The mean of the per-seed differences
``B - A`` gets a percentile-bootstrap interval that resamples seeds (whole pairs); a claim that
one policy beats another needs that interval to exclude zero (and at least `MIN_PAIRED_SEEDS`
paired seeds). Per-seed pairing removes the seed-to-seed spread of difficulty that both policies
share, which two separate per-policy intervals would count twice.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass

import numpy as np
from scipy import stats as _sps

DEFAULT_RESAMPLES = 2000
DEFAULT_CONFIDENCE = 0.95

Statistic = Callable[[np.ndarray], np.ndarray]  # (B, n) -> (B,), reduces along axis 1


@dataclass(frozen=True)
class Interval:
    """A point estimate with a confidence interval ``[lo, hi]`` from ``n`` values."""

    estimate: float
    lo: float
    hi: float
    n: int

    def to_dict(self) -> dict[str, float | int]:
        return asdict(self)

    def format(self, fmt: str = "{:.1f}") -> str:
        """``"12.3 [11.0, 13.9]"``; ``"n/a"`` when there were no values."""
        if self.n == 0 or not math.isfinite(self.estimate):
            return "n/a"
        return f"{fmt.format(self.estimate)} [{fmt.format(self.lo)}, {fmt.format(self.hi)}]"


def _check_confidence(confidence: float) -> None:
    if not (0.0 < confidence < 1.0):
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")


def _as_generator(seed: int | np.random.Generator) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, (bool, float)) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed must be an int or np.random.Generator, got {type(seed).__name__}")
    return np.random.default_rng(int(seed))


def iqm(x: Sequence[float] | np.ndarray) -> float:
    """Interquartile mean: ``scipy.stats.trim_mean(x, 0.25)`` of the finite values (NaN if none)."""
    a = np.asarray(x, dtype=np.float64)
    a = a[np.isfinite(a)]
    return float(_sps.trim_mean(a, 0.25)) if a.size else math.nan


def _mean_rows(b: np.ndarray) -> np.ndarray:
    return b.mean(axis=1)


def _iqm_rows(b: np.ndarray) -> np.ndarray:
    return _sps.trim_mean(b, 0.25, axis=1)


def _clean(
    x: Sequence[float] | np.ndarray, strata: Sequence[object] | np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(x, dtype=np.float64).ravel()
    if strata is None:
        s = np.zeros(a.size, dtype=np.int64)
    else:
        s_raw = np.asarray(strata, dtype=object).ravel()
        if s_raw.size != a.size:
            raise ValueError(f"strata: length {s_raw.size} does not match {a.size} values")
        # Stable integer codes in order of first appearance (deterministic for any label type).
        codes: dict[object, int] = {}
        s = np.array([codes.setdefault(v, len(codes)) for v in s_raw.tolist()], dtype=np.int64)
    keep = np.isfinite(a)
    return a[keep], s[keep]


def bootstrap_ci(
    x: Sequence[float] | np.ndarray,
    statistic: Statistic,
    *,
    strata: Sequence[object] | np.ndarray | None = None,
    n_resamples: int = DEFAULT_RESAMPLES,
    confidence: float = DEFAULT_CONFIDENCE,
    seed: int | np.random.Generator = 0,
) -> Interval:
    """Percentile-bootstrap interval of ``statistic`` (a row-wise reducer ``(B, n) -> (B,)``).

    Resampling is stratified by ``strata`` when given (see the module docstring).
    """
    _check_confidence(confidence)
    if not isinstance(n_resamples, (int, np.integer)) or n_resamples < 1:
        raise ValueError(f"n_resamples must be a positive int, got {n_resamples!r}")
    a, s = _clean(x, strata)
    if a.size == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    estimate = float(statistic(a[None, :])[0])
    rng = _as_generator(seed)
    # Build each resample stratum by stratum; columns of one stratum stay together.
    parts = []
    for code in np.unique(s):
        members = a[s == code]
        idx = rng.integers(0, members.size, size=(int(n_resamples), members.size))
        parts.append(members[idx])
    boot = statistic(np.concatenate(parts, axis=1))
    alpha = 1.0 - confidence
    lo, hi = np.quantile(boot, [alpha / 2.0, 1.0 - alpha / 2.0])
    return Interval(estimate, float(lo), float(hi), int(a.size))


def mean_ci(
    x: Sequence[float] | np.ndarray,
    *,
    strata: Sequence[object] | np.ndarray | None = None,
    n_resamples: int = DEFAULT_RESAMPLES,
    confidence: float = DEFAULT_CONFIDENCE,
    seed: int | np.random.Generator = 0,
) -> Interval:
    """Mean of the finite values with a (stratified) percentile-bootstrap interval."""
    return bootstrap_ci(
        x, _mean_rows, strata=strata, n_resamples=n_resamples, confidence=confidence, seed=seed
    )


def iqm_ci(
    x: Sequence[float] | np.ndarray,
    *,
    strata: Sequence[object] | np.ndarray | None = None,
    n_resamples: int = DEFAULT_RESAMPLES,
    confidence: float = DEFAULT_CONFIDENCE,
    seed: int | np.random.Generator = 0,
) -> Interval:
    """Interquartile mean of the finite values with a (stratified) percentile-bootstrap interval."""
    return bootstrap_ci(
        x, _iqm_rows, strata=strata, n_resamples=n_resamples, confidence=confidence, seed=seed
    )


def wilson_interval(successes: int, n: int, confidence: float = DEFAULT_CONFIDENCE) -> Interval:
    """Success rate ``successes / n`` with the Wilson score interval.

    ``lo, hi = (p + z²/2n ± z·sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n)``, ``z`` the normal quantile.
    """
    _check_confidence(confidence)
    for name, v in (("successes", successes), ("n", n)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
            raise ValueError(f"{name} must be a non-negative int, got {v!r}")
    if successes > n:
        raise ValueError(f"successes ({successes}) must not exceed n ({n})")
    if n == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    z = float(_sps.norm.ppf(1.0 - (1.0 - confidence) / 2.0))
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2.0 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n))
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return Interval(p, lo, hi, int(n))


def success_rate(
    successes: Sequence[bool] | np.ndarray, confidence: float = DEFAULT_CONFIDENCE
) -> Interval:
    """Wilson interval of a sequence of per-episode success flags."""
    flags = np.asarray(successes, dtype=bool).ravel()
    return wilson_interval(int(flags.sum()), int(flags.size), confidence)


def summarize(
    x: Sequence[float] | np.ndarray,
    *,
    strata: Sequence[object] | np.ndarray | None = None,
    n_resamples: int = DEFAULT_RESAMPLES,
    confidence: float = DEFAULT_CONFIDENCE,
    seed: int = 0,
) -> dict[str, dict[str, float | int]]:
    """``{"mean": Interval-dict, "iqm": Interval-dict}`` of one metric (same seed for both)."""
    kw: dict = {
        "strata": strata,
        "n_resamples": n_resamples,
        "confidence": confidence,
        "seed": seed,
    }
    return {"mean": mean_ci(x, **kw).to_dict(), "iqm": iqm_ci(x, **kw).to_dict()}


#: Fewer paired seeds than this and a paired comparison is never called significant: the
#: percentile bootstrap of a mean over one or two values is degenerate or nearly so.
MIN_PAIRED_SEEDS = 5


@dataclass(frozen=True)
class PairedDifference:
    """Mean per-seed difference ``B - A`` with a percentile-bootstrap interval over seeds.

    ``n``: paired seeds used (both values finite); ``n_seeds``: seeds offered (the aligned
    length); ``significant``: the interval excludes zero and ``n >= min_pairs``.
    """

    estimate: float
    lo: float
    hi: float
    n: int
    n_seeds: int
    significant: bool

    def to_dict(self) -> dict[str, float | int | bool]:
        return asdict(self)

    @property
    def excludes_zero(self) -> bool:
        """The interval lies strictly above or strictly below zero (NaN bounds: False)."""
        return bool(self.lo > 0.0 or self.hi < 0.0)


def paired_difference(
    a: Sequence[float] | np.ndarray,
    b: Sequence[float] | np.ndarray,
    *,
    n_resamples: int = DEFAULT_RESAMPLES,
    confidence: float = DEFAULT_CONFIDENCE,
    seed: int | np.random.Generator = 0,
    min_pairs: int = MIN_PAIRED_SEEDS,
) -> PairedDifference:
    """Paired comparison of two per-seed value lists aligned by seed (``a[i]``, ``b[i]``: seed i).

    The per-seed differences ``d_i = b_i - a_i`` are taken over the seeds where both values are
    finite (e.g. mission time: NaN where the episode failed, so only seeds where both
    succeeded); the estimate is their mean and the interval the percentile bootstrap of that mean,
    resampling *seeds* (whole pairs), ``n_resamples`` times with a generator from ``seed``.
    """
    _check_confidence(confidence)
    if not isinstance(n_resamples, (int, np.integer)) or n_resamples < 1:
        raise ValueError(f"n_resamples must be a positive int, got {n_resamples!r}")
    xa = np.asarray(a, dtype=np.float64).ravel()
    xb = np.asarray(b, dtype=np.float64).ravel()
    if xa.size != xb.size:
        raise ValueError(f"paired values: lengths {xa.size} and {xb.size} differ")
    keep = np.isfinite(xa) & np.isfinite(xb)
    d = xb[keep] - xa[keep]
    if d.size == 0:
        return PairedDifference(math.nan, math.nan, math.nan, 0, int(xa.size), False)
    rng = _as_generator(seed)
    idx = rng.integers(0, d.size, size=(int(n_resamples), d.size))
    boot = d[idx].mean(axis=1)
    alpha = 1.0 - confidence
    lo, hi = (float(v) for v in np.quantile(boot, [alpha / 2.0, 1.0 - alpha / 2.0]))
    est = float(d.mean())
    # The resample means of a constant difference can differ from d.mean() in the last bit;
    # keep the estimate inside its own interval.
    lo, hi = min(lo, est), max(hi, est)
    excludes = lo > 0.0 or hi < 0.0
    return PairedDifference(
        est, lo, hi, int(d.size), int(xa.size), bool(excludes and d.size >= min_pairs)
    )


def paired_success_difference(
    a: Sequence[bool] | np.ndarray,
    b: Sequence[bool] | np.ndarray,
    *,
    n_resamples: int = DEFAULT_RESAMPLES,
    confidence: float = DEFAULT_CONFIDENCE,
    seed: int | np.random.Generator = 0,
    min_pairs: int = MIN_PAIRED_SEEDS,
) -> PairedDifference:
    """Success rate of B minus that of A over all (aligned) seeds, bootstrap over seeds."""
    fa = np.asarray(a, dtype=bool).ravel().astype(np.float64)
    fb = np.asarray(b, dtype=bool).ravel().astype(np.float64)
    return paired_difference(
        fa, fb, n_resamples=n_resamples, confidence=confidence, seed=seed, min_pairs=min_pairs
    )
