"""Does ricecal reproduce the paper's trend along Table 6? Rank correlation, run-level slope, signs.

The paper publishes one EDEM AOR per steepest-ascent step (Table 6); ricecal has seeds per
step (:func:`ricecal.paper.compare.compare_table`). These functions judge the trend on a
chosen ricecal estimate (front photo or azimuthal mean) and say it in words.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import pandas as pd

from ricecal.errors import InputError
from ricecal.paper.settings import PAPER_VARIANT, VARIETIES, paper_settings
from ricecal.paper.table import pooled_seed_sd


def run_level_slope(x: Sequence[float], means: Sequence[float], sds: Sequence[float],
                    ns: Sequence[int]) -> tuple[float, float, float, float, int]:
    """Least-squares slope of every run's AOR on the paper's AOR, from the per-step summaries.

    The runs of a step share its ``x`` (the paper's AOR), so the run-level ordinary
    least-squares fit follows from the step means, sds and counts: the slope is the fit to the
    means weighted by ``n``, and its residual sum of squares adds the within-step scatter
    (sum of (n - 1) sd^2) to the weighted lack of fit of the means. Its standard error thus
    holds both the seed noise and any departure from a straight line.

    Returns
    -------
    slope, se, ci_lo, ci_hi : float
        Slope (deg per deg), its standard error and 95 % confidence interval (Student t with
        N - 2 degrees of freedom); NaN where not defined (fewer than 2 steps, or N < 3).
    n_runs : int
        N, the ``ok`` runs in the fit.
    """
    from scipy import stats

    x, m, sd, n = (np.asarray(v, dtype=float) for v in (x, means, sds, ns))
    keep = np.isfinite(x) & np.isfinite(m) & (n > 0)
    x, m, sd, n = x[keep], m[keep], np.where(np.isfinite(sd[keep]), sd[keep], 0.0), n[keep]
    N = int(n.sum())
    if len(x) < 2:
        return math.nan, math.nan, math.nan, math.nan, N
    xb, mb = np.average(x, weights=n), np.average(m, weights=n)
    sxx = float(np.sum(n * (x - xb) ** 2))
    slope = float(np.sum(n * (x - xb) * (m - mb)) / sxx)
    if N < 3:
        return slope, math.nan, math.nan, math.nan, N
    rss = float(np.sum((n - 1) * sd ** 2) + np.sum(n * (m - (mb + slope * (x - xb))) ** 2))
    se = math.sqrt(rss / (N - 2) / sxx)
    t = float(stats.t.ppf(0.975, N - 2))
    return slope, se, slope - t * se, slope + t * se, N


#: Draws of the paper's single-run scatter in :func:`reliability` (fixed seed: reproducible).
RELIABILITY_DRAWS = 20000


def reliability(x: Sequence[float], ns: Sequence[int], paper_sd: float) -> float:
    """The slope that agreement with EDEM would show, given the paper's single-run scatter.

    The paper's Table 6 has one EDEM run per step, so each x carries that run's seed scatter
    (sd ``paper_sd``, deg), and a least-squares slope on such x is attenuated (regression
    dilution): if LIGGGHTS and EDEM agreed, the expected slope would be below 1. For many
    steps it is 1 - paper_sd^2 / var(x); for six steps it is found by simulation: the x
    without their scatter are taken as the observed ones shrunk about their mean to the
    variance var(x) - paper_sd^2, scatter is added (``RELIABILITY_DRAWS`` draws, fixed seed),
    and the run-weighted (``ns``) slope of the unscattered on the scattered x is averaged.
    NaN if ``paper_sd`` is not finite, fewer than 3 steps, or the scatter swamps the spread.
    """
    x, n = np.asarray(x, dtype=float), np.asarray(ns, dtype=float)
    keep = np.isfinite(x) & (n > 0)
    x, n = x[keep], n[keep]
    if len(x) < 3 or not math.isfinite(paper_sd):
        return math.nan
    xb = np.average(x, weights=n)
    var = float(np.average((x - xb) ** 2, weights=n))
    if paper_sd ** 2 >= var:
        return math.nan
    truth = xb + math.sqrt(1.0 - paper_sd ** 2 / var) * (x - xb)
    obs = truth + np.random.default_rng(20261213).normal(0.0, paper_sd, (RELIABILITY_DRAWS, len(x)))
    dt = truth - np.average(truth, weights=n)
    do = obs - (obs @ n / n.sum())[:, None]
    return float(np.mean((do * dt * n).sum(axis=1) / (do * do * n).sum(axis=1)))


#: The AOR estimates the trend is checked on: (mean column, seed-sd column, words).
TREND_MEASURES = {"front": ("ricecal_aor_deg", "seed_sd_deg", "AOR"),
                  "azimuthal": ("aor_azimuthal_deg", "azimuthal_sd_deg", "azimuthal-mean AOR")}


def trend_check(table: pd.DataFrame, measure: str = "front", variant: str = PAPER_VARIANT,
                paper_sd: dict[str, float] | None = None) -> pd.DataFrame:
    """Does ricecal reproduce the paper's trend along Table 6 (paper settings variant)?

    ``measure`` picks ricecal's estimate (:data:`TREND_MEASURES`): ``front``, the left/right
    flank fit of the front envelope as the paper's photographs saw the pile, or ``azimuthal``,
    the mean over every view direction, which scatters less between seeds. ``variant`` picks
    the model variant whose Table 6 runs are judged (default: the paper's settings).

    For each variety: Spearman's rank correlation between the paper's and ricecal's AOR over
    the steps that have a ricecal mean, the least-squares slope of ricecal's AOR on the
    paper's (1: the same sensitivity to the two frictions), and the sign agreement of the
    successive differences (step k to k+1, where both steps have one). The slope is fitted to
    every ``ok`` run (:func:`run_level_slope`), with its 95 % interval. A ricecal difference
    counts as *resolved* when it exceeds twice its seed standard error (both steps with at
    least two ``ok`` seeds). The verdict: *reproduced* if every change agrees in sign and
    rho > 0; *not reproduced* if rho <= 0 or fewer than half agree; else *partly reproduced*.

    The paper's AOR are single EDEM runs with their own scatter, which dilutes the slope
    (:func:`reliability`); the slope divided by λ (and its interval) is the dilution-corrected
    slope. It is given for two values of that scatter, per variety, deg: ``paper_sd`` (default:
    the sd of the paper's three verification replicates, EDEM's own run-to-run scatter at one
    setting) and, as the pessimistic case, ricecal's front-AOR seed sd pooled over the table's
    rows of the variety (:func:`ricecal.paper.compare.pooled_seed_sd`: EDEM as noisy as LIGGGHTS).

    Returns
    -------
    DataFrame
        ``variety, variant, measure, n_steps, spearman_rho, spearman_p, slope, slope_se, slope_ci_lo,
        slope_ci_hi, n_runs, n_pairs, n_sign_agree, n_resolved, paper_sd_deg, reliability,
        slope_corrected, corrected_ci_lo, corrected_ci_hi``, the same four with the pooled sd
        (``ricecal_sd_deg, reliability_ricecal_sd, slope_corrected_ricecal_sd, corrected_ricecal_sd_ci_lo,
        corrected_ricecal_sd_ci_hi``), and ``statement`` (the verdict in words).

    Raises
    ------
    InputError
        If ``measure`` is not one of :data:`TREND_MEASURES`.
    """
    from scipy import stats

    if measure not in TREND_MEASURES:
        raise InputError(f"trend measure {measure!r}: use one of {', '.join(TREND_MEASURES)}")
    col, sd_col, words = TREND_MEASURES[measure]

    if paper_sd is None:
        ver = paper_settings()
        ver = ver[ver["setting"] == "verification"]
        paper_sd = dict(zip(ver["variety"], ver["paper_sd_deg"].astype(float)))
    ricecal_sd = {v: sd for v, (sd, _) in pooled_seed_sd(table).items()}
    out = []
    for v in VARIETIES:
        t = table[(table["variety"] == v) & (table["variant"] == variant) & table["step"].notna()]
        t = t.assign(step=t["step"].astype(int)).sort_values("step")
        have = t[t[col].notna()]
        rho = p = math.nan
        slope, slope_se, lo, hi, n_runs = run_level_slope(have["paper_aor_deg"], have[col], have[sd_col],
                                                          have["n_ok"])
        if len(have) < 3:
            slope = slope_se = lo = hi = math.nan
        elif have[col].nunique() > 1:  # rho is undefined when ricecal's AOR is constant
            res = stats.spearmanr(have["paper_aor_deg"], have[col])
            rho, p = float(res.statistic), float(res.pvalue)
        by_step = have.set_index("step")
        pairs, agree, resolved, against = 0, 0, 0, []
        for k in by_step.index:
            if k + 1 not in by_step.index:
                continue
            a, b = by_step.loc[k], by_step.loc[k + 1]
            dp, dr = b["paper_aor_deg"] - a["paper_aor_deg"], b[col] - a[col]
            se = math.sqrt(sum(r[sd_col] ** 2 / r["n_ok"] for r in (a, b))) if min(a["n_ok"], b["n_ok"]) >= 2 \
                else math.nan
            pairs += 1
            agree += int(np.sign(dp) == np.sign(dr))
            resolved += int(math.isfinite(se) and abs(dr) > 2 * se)
            if np.sign(dp) != np.sign(dr):
                against.append(f"step {k}->{k + 1} (paper {dp:+.2f}, ricecal {dr:+.2f} deg)")
        label = v + ("" if variant == PAPER_VARIANT else f", {variant}") + ("" if measure == "front" else f" ({words})")
        corrections = []
        for sd in (float(paper_sd.get(v, math.nan)), float(ricecal_sd.get(v, math.nan))):
            lam = reliability(have["paper_aor_deg"], have["n_ok"], sd)
            corrections.append((sd, lam, *((slope / lam, lo / lam, hi / lam) if math.isfinite(lam)
                                           else (math.nan,) * 3)))
        (sd_paper, lam, *corr), pooled = corrections
        out.append({"variety": v, "variant": variant, "measure": measure, "n_steps": len(have),
                    "spearman_rho": rho, "spearman_p": p, "slope": slope, "slope_se": slope_se, "slope_ci_lo": lo,
                    "slope_ci_hi": hi, "n_runs": n_runs, "n_pairs": pairs, "n_sign_agree": agree,
                    "n_resolved": resolved, "paper_sd_deg": sd_paper, "reliability": lam,
                    "slope_corrected": corr[0], "corrected_ci_lo": corr[1], "corrected_ci_hi": corr[2],
                    "ricecal_sd_deg": pooled[0], "reliability_ricecal_sd": pooled[1],
                    "slope_corrected_ricecal_sd": pooled[2], "corrected_ricecal_sd_ci_lo": pooled[3],
                    "corrected_ricecal_sd_ci_hi": pooled[4],
                    "statement": _statement(label, len(have), rho, (slope, lo, hi, n_runs), pairs, agree, resolved,
                                            against, corrections)})
    return pd.DataFrame(out)


#: A variant's Table 6 series is judged (and plotted as a series) from this many steps with a mean.
MIN_TREND_STEPS = 3


def trend_variants(table: pd.DataFrame, min_steps: int = MIN_TREND_STEPS) -> list[str]:
    """The paper settings, then every other variant with a ricecal mean at ``min_steps`` Table 6 steps."""
    t = table[table["step"].notna() & table["ricecal_aor_deg"].notna()]
    counts = t.groupby(["variant", "variety"])["step"].nunique()
    others = sorted({v for (v, _), n in counts.items() if n >= min_steps and v != PAPER_VARIANT})
    return [PAPER_VARIANT, *others]


def trend_table(table: pd.DataFrame, min_steps: int = MIN_TREND_STEPS) -> pd.DataFrame:
    """:func:`trend_check` of every measure for the paper settings (both varieties) and for each
    other variety and variant with a ricecal mean at ``min_steps`` Table 6 steps or more."""
    trend = pd.concat([trend_check(table, m, v) for v in trend_variants(table, min_steps) for m in TREND_MEASURES],
                      ignore_index=True)
    return trend[(trend["variant"] == PAPER_VARIANT) | (trend["n_steps"] >= min_steps)].reset_index(drop=True)


def _sensitivity(lo: float, hi: float) -> str:
    return ("less sensitive to the two frictions than EDEM" if hi < 1 else
            "more sensitive than EDEM" if lo > 1 else "consistent with EDEM's 1")


def _statement(v: str, n: int, rho: float, fit: tuple[float, float, float, int], pairs: int, agree: int,
               resolved: int, against: list[str],
               dilution: Sequence[tuple[float, float, float, float, float]] = ()) -> str:
    if n < 3 or pairs == 0:
        return (f"{v}: ricecal has a mean AOR at {n} of the 6 Table 6 steps; too few (3 or more, with at least "
                "two consecutive steps, are needed) to judge the trend.")
    slope, lo, hi, n_runs = fit
    rising = rho > 0 if math.isfinite(rho) else True  # rho is undefined when one side is constant
    verdict = "the paper's trend is reproduced" if agree == pairs and rising else \
        "the paper's trend is not reproduced" if not rising or agree < pairs / 2 else \
        "the paper's trend is partly reproduced"
    if math.isfinite(lo):
        ci = f", 95 % interval {lo:.2f} to {hi:.2f} over {n_runs} runs: "
        ci += _sensitivity(lo, hi) + (", and no resolved rise" if lo <= 0 else "")
    else:
        ci = f", {n_runs} runs: too few for an interval"
    text = (f"{v}: {verdict} over {n} of the 6 Table 6 steps: Spearman rho {rho:+.2f} between the paper's and "
            f"ricecal's AOR; the step-to-step changes agree in sign in {agree} of {pairs}, and {resolved} of "
            f"ricecal's {pairs} changes exceed twice their seed standard error; ricecal's AOR changes by "
            f"{slope:.2f} deg per degree of the paper's (least-squares slope{ci}).")
    words = ("the paper's single EDEM runs scatter like its three verification replicates",
             "they scattered like ricecal's front AOR")
    parts = [f"if {w} (sd {sd:.2f} deg), agreement would show as a slope of {lam:.2f}; corrected for that, "
             f"{c:.2f} ({c_lo:.2f} to {c_hi:.2f}): {_sensitivity(c_lo, c_hi)}"
             for w, (sd, lam, c, c_lo, c_hi) in zip(words, dilution) if math.isfinite(lam) and math.isfinite(c_lo)]
    if parts:
        text += " " + "; ".join(parts)[0].upper() + "; ".join(parts)[1:] + "."
    return text + (" Against the paper: " + "; ".join(against) + "." if against else "")
