"""The verification's statistics: the interval of a mean of replicate runs, whether it meets the
paper's relative-error criterion, and, if not, why and what would close it.

Used by the chain's and the adaptive search's verification (:mod:`ricecal.calibrate.chain`,
:mod:`ricecal.calibrate.adaptive`) and by the README's table (:mod:`ricecal.paper.calibrated`).
"""

from __future__ import annotations

import numpy as np
from scipy import stats

__all__ = ["mean_interval", "replicates_to_resolve", "settle_chance", "settle_clause", "verification_verdict", "SETTLE_MAX_RUNS"]


def mean_interval(values, level: float = 0.95) -> dict[str, float]:
    """Mean of replicate runs and its Student-t interval.

    Parameters
    ----------
    values : array_like
        One value per replicate (e.g. AOR, deg); NaN are dropped.
    level : float
        Confidence level of the interval.

    Returns
    -------
    dict
        ``n``, ``mean``, ``sd`` (sample, ddof 1), ``ci_low``, ``ci_high``, ``ci_half`` (same unit
        as ``values``); the interval is NaN for fewer than 2 values.

    Examples
    --------
    >>> r = mean_interval([30.0, 32.0, 34.0])
    >>> round(r["ci_half"], 3)    # t(0.975, 2) = 4.303, sd 2, n 3
    4.968
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    n = len(v)
    mean = float(v.mean()) if n else float("nan")
    if n < 2:
        return {"n": n, "mean": mean, "sd": float("nan"), "ci_low": float("nan"), "ci_high": float("nan"),
                "ci_half": float("nan")}
    sd = float(v.std(ddof=1))
    half = float(stats.t.ppf(0.5 + level / 2, n - 1) * sd / np.sqrt(n))
    return {"n": n, "mean": mean, "sd": sd, "ci_low": mean - half, "ci_high": mean + half, "ci_half": half}


def replicates_to_resolve(sd: float, tol: float, level: float = 0.95) -> int | None:
    """Replicates whose Student-t interval of the mean narrows to ``tol`` at this sd.

    The smallest ``n >= 2`` with ``t(0.5 + level/2, n - 1) sd / sqrt(n) <= tol`` (the interval
    :func:`mean_interval` gives), or None when the sd is unknown (fewer than 2 runs) or zero.

    Parameters
    ----------
    sd : float
        Run-to-run sd, deg (or any unit).
    tol : float
        Half-width wanted, same unit as ``sd``.
    level : float
        Confidence level of the interval.

    Examples
    --------
    >>> replicates_to_resolve(2.0, 1.0038)   # the normal quantile alone would say 16
    18
    """
    if not (np.isfinite(sd) and sd > 0 and tol > 0):
        return None
    q = 0.5 + level / 2
    n = max(2, int(np.ceil((stats.norm.ppf(q) * sd / tol) ** 2)))
    while stats.t.ppf(q, n - 1) * sd / np.sqrt(n) > tol:
        n += 1
    return n


#: Points of the quadrature over the run-to-run sd in :func:`settle_chance` (its posterior's quantiles).
SD_QUADRATURE = 64


def settle_chance(values, target: float, n_max: int, tol_pct: float = 3.0, level: float = 0.95) -> float:
    """The chance that replicates added up to ``n_max`` settle the verification's interval.

    Settled means the Student-t interval of the mean (:func:`mean_interval`) lies on one side of
    each edge of the ±``tol_pct`` % criterion: inside it, or wholly outside. The chance is the
    predictive probability of a sequential test (Spiegelhalter, Freedman & Blackburn 1986): the
    runs so far give the run-to-run sd σ its posterior, ``(n - 1) s² / χ²(n - 1)``, and the
    expectation a normal about today's mean with sd ``σ / √n`` (flat priors); the mean of all
    ``n_max`` runs then scatters about today's mean by ``σ √((n_max - n) / (n_max n))``, and the
    interval at ``n_max`` runs is taken at σ. Averaged over σ (:data:`SD_QUADRATURE` quantiles of
    its posterior). Where the mean sits closer to an edge than that interval's half-width, the
    chance is small: the seeds left cannot be expected to settle it. Deterministic.

    Parameters
    ----------
    values : array_like
        The replicates so far (deg); NaN are dropped.
    target : float
        The physical AOR (deg).
    n_max : int
        Replicates the verification may grow to.
    tol_pct : float
        The criterion, % of ``target``.
    level : float
        Confidence level of the interval.

    Returns
    -------
    float
        Between 0 and 1; 1.0 or 0.0 where no replicate may be added (settled or not), NaN with
        fewer than 2 values (no sd yet).

    Examples
    --------
    >>> round(settle_chance([32.0, 32.5, 33.0, 33.5, 34.0], 33.0, 15), 2)   # mean on the target
    0.75
    >>> round(settle_chance([34.84, 33.24, 30.92, 32.16, 32.13], 33.46, 15), 2)   # 0.2 deg inside -3 %
    0.1
    """
    iv = mean_interval(values, level)
    n = iv["n"]
    if n < 2:
        return float("nan")
    lo, hi = target * (1 - tol_pct / 100), target * (1 + tol_pct / 100)
    if n_max <= n:
        inside = lo <= iv["ci_low"] and iv["ci_high"] <= hi
        return float(inside or iv["ci_high"] < lo or iv["ci_low"] > hi)
    m, s = iv["mean"], iv["sd"]
    if s == 0:
        return float(abs(m - lo) > 0 and abs(m - hi) > 0)
    q = (np.arange(SD_QUADRATURE) + 0.5) / SD_QUADRATURE
    sigma = s * np.sqrt((n - 1) / stats.chi2.ppf(q, n - 1))
    half = stats.t.ppf(0.5 + level / 2, n_max - 1) * sigma / np.sqrt(n_max)
    spread = sigma * np.sqrt((n_max - n) / (n_max * n))   # the final mean about today's
    cdf = lambda x: stats.norm.cdf(x, m, spread)  # noqa: E731
    # the final mean leaves the interval unsettled within a half-width of either edge
    apart = cdf(lo + half) - cdf(lo - half) + cdf(hi + half) - cdf(hi - half)
    merged = cdf(hi + half) - cdf(lo - half)              # the two bands overlap: one band
    miss = np.where(2 * half >= hi - lo, merged, apart)
    return float(np.clip(1.0 - miss.mean(), 0.0, 1.0))


#: Above this many replicates :func:`verification_verdict` says replicates alone would hardly
#: settle the criterion (the mean lies too close to its edge).
SETTLE_MAX_RUNS = 100


def settle_clause(runs_to_resolve: int | None, edge_margin_deg: float, deg: str = " deg") -> str:
    """How many replicates would settle which side of the criterion's edge the mean is on, in words.

    The one wording of it, for the verdict's sentence and for the README's table and caveat.

    Parameters
    ----------
    runs_to_resolve : int or None
        :func:`replicates_to_resolve` at the observed scatter (None: one run, no scatter known).
    edge_margin_deg : float
        How far the mean lies from the criterion's edge, deg.
    deg : str
        The unit as printed (``" deg"``; ``"°"`` in Markdown).

    Examples
    --------
    >>> settle_clause(11, 1.6)
    "the mean lies 1.60 deg from the criterion's edge: about 11 runs would settle it"
    >>> settle_clause(2828, 0.06, "°")
    "the mean lies 0.06° from the criterion's edge, so replicates alone would hardly settle which side it is on (about 2828 runs at this scatter)"
    """
    if runs_to_resolve is None:
        return "one run cannot resolve it"
    if runs_to_resolve > SETTLE_MAX_RUNS:
        return (f"the mean lies {edge_margin_deg:.2f}{deg} from the criterion's edge, so replicates alone would hardly "
                f"settle which side it is on (about {runs_to_resolve} runs at this scatter)")
    return f"the mean lies {edge_margin_deg:.2f}{deg} from the criterion's edge: about {runs_to_resolve} runs would settle it"


def verification_verdict(values, target: float, predicted: float, reached: bool = True,
                         tol_pct: float = 3.0, level: float = 0.95, model: str = "the quadratic model",
                         box: str = "the CCD box", model_remedy: str | None = None, surface_remedy: str | None = None) -> dict:
    """Whether the verification meets the relative-error criterion, and if not, why and what closes it.

    Parameters
    ----------
    values : array_like
        The verification replicates' AOR, deg (NaN dropped).
    target : float
        Physical AOR, deg.
    predicted : float
        The response surface's AOR at the verified point, deg.
    reached : bool
        Whether the surface reaches the target inside the CCD box (False: the point is the closest
        approach).
    tol_pct : float
        The criterion on the relative error of the mean, % (the paper's 3).
    level : float
        Confidence level of the interval of the mean.
    model : str
        What predicted ``predicted``, for the sentence (the chain's quadratic surface; the
        adaptive search's surrogate).
    box : str
        Where ``model`` was fitted, for the sentence.
    model_remedy, surface_remedy : str, optional
        What would close a miss of cause ``"model"`` or ``"surface"`` (default: the chain's, a
        refit with the verification runs or a CCD centred on the point; a CCD box beyond it).

    Returns
    -------
    dict
        ``passed``, ``error_pct`` (signed relative error of the mean, %), ``over_pct`` (by how much
        ``|error_pct|`` exceeds ``tol_pct``, 0 when passed), ``resolved`` (the whole interval lies
        within the criterion), ``cause`` (None, ``"surface"``, ``"scatter"`` or ``"model"``),
        ``edge_margin_deg`` (how far the mean lies from the criterion's edge, deg),
        ``runs_to_resolve`` (replicates whose interval, at the observed sd and mean, would lie on
        one side of that edge: it grows without bound as the mean nears the edge) and
        ``sentence`` (the verdict in words).

    Examples
    --------
    >>> v = verification_verdict([31.0, 31.5, 30.5], 33.46, predicted=33.3)
    >>> v["passed"], v["cause"]
    (False, 'model')
    """
    iv = mean_interval(values, level)
    m, sd, n = iv["mean"], iv["sd"], iv["n"]
    tol = tol_pct / 100 * target
    err = (m - target) / target * 100
    passed = abs(err) <= tol_pct
    resolved = bool(np.isfinite(iv["ci_half"]) and target - tol <= iv["ci_low"] and iv["ci_high"] <= target + tol)
    margin = abs(abs(m - target) - tol)
    need = replicates_to_resolve(sd, margin, level)
    out = {"passed": bool(passed), "error_pct": float(err), "over_pct": float(max(0.0, abs(err) - tol_pct)),
           "resolved": resolved, "edge_margin_deg": float(margin), "runs_to_resolve": need, "cause": None}
    settle = settle_clause(need, margin)
    ci = (f"its 95 % interval {iv['ci_low']:.2f}..{iv['ci_high']:.2f} deg, {n} runs"
          if np.isfinite(iv["ci_half"]) else f"{n} run(s): no interval")
    if passed:
        out["sentence"] = (f"met: the mean {m:.2f} deg is {err:+.2f} % from {target:g} deg ({ci}); "
                           + ("the whole interval lies within the criterion" if resolved else
                              f"the interval reaches beyond +-{tol_pct:g} %; {settle}" if need else settle))
        return out
    over = f"missed by {out['over_pct']:.2f} percentage points: the mean {m:.2f} deg is {err:+.2f} % from {target:g} deg ({ci})"
    if not reached:
        out["cause"] = "surface"
        why = (f"{model} does not reach the target inside {box} (its closest approach, {predicted:.2f} "
               "deg, was verified); " + (surface_remedy or "a CCD box beyond it (a longer steepest-ascent path, "
                                         "or wider ranges) would close it"))
    elif np.isfinite(iv["ci_half"]) and iv["ci_low"] <= target <= iv["ci_high"]:
        out["cause"] = "scatter"
        why = (f"the target lies inside the interval: the miss is within the run-to-run scatter (sd {sd:.2f} deg); "
               + settle)
    else:
        out["cause"] = "model"
        why = (f"{model} predicted {predicted:.2f} deg at this point but the runs gave {m:.2f} deg: it is off "
               "here by more than the scatter; " + (model_remedy or "solving again with the verification runs in "
                                                   "the fit, or a CCD centred on this point, would close it"))
    out["sentence"] = f"{over}; {why}"
    return out


def interval_words(interval: dict | None, digits: int = 3) -> str:
    """A calibration interval (:func:`~ricecal.calibrate.target.calibration_interval`) in words.

    >>> interval_words({"factor": "rolling_rr", "low": 0.0, "high": 0.0837, "low_open": True,
    ...                 "high_open": False, "level": 0.95, "n_rows": 13})
    "rolling_rr 0 to 0.0837 (95 %, 13 runs; at the CCD box's low edge: the runs do not bound it there)"
    """
    if not interval:
        return ""
    if interval.get("low") is None:
        return (f"none: the surface's {interval['level'] * 100:.0f} % interval of the mean ({interval['n_rows']} runs) "
                f"holds the target nowhere along {interval['factor']} at these factors")
    off = ("" if interval.get("holds_value", True) else
           f"; not at {interval['value']:.{digits}g}, the verified point: these runs moved the surface off it")
    ends = [side for side in ("low", "high") if interval.get(f"{side}_open")]
    edge = (f"; at the CCD box's {' and '.join(ends)} edge{'s' if len(ends) > 1 else ''}: the runs do not "
            f"bound it there" if ends else "")
    return (f"{interval['factor']} {interval['low']:.{digits}g} to {interval['high']:.{digits}g} "
            f"({interval['level'] * 100:.0f} %, {interval['n_rows']} runs{edge}{off})")
