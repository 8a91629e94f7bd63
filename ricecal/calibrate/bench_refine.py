"""How often the chain's verification meets the 3 % criterion, and how often after its refinement.

A benchmark of the chain's last stages as ``campaigns/hwr.yaml`` runs them: the CCD (13 points,
alpha 0.5, 5 centre points) on the box the HWR path is expected to bracket, the quadratic fit,
the point chosen by the campaign's rule (friction_rr nearest 0.5, solved for rolling_rr), five
verification seeds judged by :func:`~ricecal.calibrate.verdict.verification_verdict`, and, on a
miss (at the solution or at the surface's closest approach), up to ``refine`` rounds of
:func:`~ricecal.calibrate.plan.refit_with_runs` and :func:`~ricecal.calibrate.plan.choose_point`
at five new seeds each (:func:`~ricecal.calibrate.plan.refinement_rounds`): the chain's own
functions, on a known response instead of LIGGGHTS (no run; 300 campaigns take about a minute).

The response (:func:`hwr_like_aor`) rises with friction_rr and rolling_rr at the main effects
the 40 g HWR screening runs measured, and one run scatters by ``noise_sd`` between seeds
(Gaussian). A ``bump`` (deg) adds a local rise around the answer that the quadratic fitted to
the CCD's 13 points only partly sees: the surface is then off at the chosen point (a miss of
cause "model"), besides the scatter.

``ricecal bench-refine`` prints :func:`refinement_text` of :func:`compare_refinement`.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pandas as pd

from ricecal.calibrate.doe import central_composite
from ricecal.calibrate.target import calibration_interval
from ricecal.calibrate.plan import RESPONSE, choose_point, refinement_rounds, refit_with_runs
from ricecal.calibrate.spec import parse_campaign
from ricecal.calibrate.verdict import verification_verdict
from ricecal.errors import InputError

log = logging.getLogger(__name__)

TARGET_DEG = 32.38
#: The CCD box: steps 2-4 of the HWR path at the paper's Table 6 steps (the first 40 g HWR CCD's
#: box), whose centre holds the target on this response.
BOX = {"friction_rr": (0.5, 0.6), "rolling_rr": (0.015, 0.045)}
#: Where the bump is centred (natural rolling_rr) and its width.
BUMP_AT, BUMP_WIDTH = 0.035, 0.008


def hwr_like_aor(friction_rr, rolling_rr, bump: float = 0.0):
    """A front AOR (deg) with the main effects of the 40 g HWR screening runs, no seed scatter.

    ``24.37 + 4.877 friction_rr + 36.75 rolling_rr + 9.694 * 0.45`` (the slopes of the linear fit
    to the screening runs, friction_rs at its Table 3 mean 0.45; the intercept puts the target at
    the box's centre) ``- 150 rolling_rr^2`` (a little saturation)
    ``+ bump exp(-((rolling_rr - 0.035) / 0.008)^2)``.

    >>> round(float(hwr_like_aor(0.55, 0.03)), 2)
    32.38
    """
    rr = np.asarray(rolling_rr, dtype=float)
    return (24.37 + 4.877 * np.asarray(friction_rr, dtype=float) + 36.75 * rr + 9.694 * 0.45 - 150.0 * rr ** 2
            + bump * np.exp(-((rr - BUMP_AT) / BUMP_WIDTH) ** 2))


def _spec(refine: int, replicates: int):
    return parse_campaign({"target_aor_deg": TARGET_DEG, "ccd": {"alpha": 0.5, "center": 5},
                           "choose": {"closest_to": {"friction_rr": 0.5}, "solve_for": "rolling_rr"},
                           "verification": {"replicates": replicates, "refine": refine}}, "bench-refine")


def one_campaign(realisation: int, noise_sd: float = 1.6, refine: int = 2, replicates: int = 5,
                 bump: float = 0.0) -> dict:
    """The CCD, the chosen point, its verification and the refinement rounds of one noise realisation.

    Returns
    -------
    dict
        ``realisation``, ``met_verification`` (the paper's verification met 3 %), ``rounds`` (refinement
        rounds run), ``met`` (the last round met it), ``error_pct`` (signed error of the last round's
        mean, %), ``first_error_pct``, ``true_error_pct`` and ``first_true_error_pct`` (the response's
        own error at the last and the first verified point, without scatter, %: whether the point
        is better, not only its runs' mean luckier), ``runs`` (CCD, verification and refinement),
        ``cause`` (the verification's miss: scatter, model or surface; None when met).
    """
    rng = np.random.default_rng([realisation, 20261222])
    spec = _spec(refine, replicates)
    df = central_composite(BOX, spec.ccd_alpha, spec.ccd_face, spec.ccd_center)
    df[RESPONSE] = hwr_like_aor(df["friction_rr"], df["rolling_rr"], bump) + rng.normal(0.0, noise_sd, len(df))
    syms = ["X5", "X6"]
    truths = []

    def verify(chosen: dict, k: int, fit=None) -> dict:
        n = chosen["natural"]
        true = float(hwr_like_aor(n["friction_rr"], n["rolling_rr"], bump))
        aors = true + rng.normal(0.0, noise_sd, replicates)
        truths.append((true - TARGET_DEG) / TARGET_DEG * 100)
        return {"aor_deg": aors, "verdict": verification_verdict(aors, TARGET_DEG, chosen["predicted"],
                                                                 chosen["reached"])}

    def refit(verified):
        return refit_with_runs(df, syms, [(ch, v["aor_deg"]) for ch, v in verified])

    first = choose_point(refit([]), spec)       # the solution, or the surface's closest approach to the target
    verified = [(first, verify(first, 1))]
    if not verified[0][1]["verdict"]["passed"]:
        verified, _ = refinement_rounds(spec, verified[0], refit, verify)
    verdicts = [v["verdict"] for _, v in verified]
    runs = len(df) + replicates * len(verified)
    last = verified[-1][0]
    # the same interval from the quadratic refitted with every verification run (what the chain does not
    # report: its coverage falls short of 95 %, the verified points being chosen on the same CCD runs)
    final = (calibration_interval(refit(verified), TARGET_DEG, last["coded"], last["solved_for"])
             if last["reached"] else None)
    return {"realisation": realisation, "met_verification": verdicts[0]["passed"], "rounds": len(verdicts) - 1,
            "met": verdicts[-1]["passed"], "error_pct": verdicts[-1]["error_pct"],
            "first_error_pct": verdicts[0]["error_pct"], "true_error_pct": truths[-1],
            "first_true_error_pct": truths[0], "runs": runs, "cause": verdicts[0]["cause"],
            **_coverage("", first.get("interval"), first["natural"]["friction_rr"], bump),
            **_coverage("final_", final, last["natural"]["friction_rr"], bump)}


def true_rolling_rr(friction_rr: float, bump: float = 0.0) -> float:
    """The rolling_rr at which :func:`hwr_like_aor` is the target at ``friction_rr`` (no scatter);
    NaN where it is not reached on 0..0.12 (where the response rises with rolling_rr)."""
    from scipy.optimize import brentq

    g = lambda r: float(hwr_like_aor(friction_rr, r, bump)) - TARGET_DEG  # noqa: E731
    return brentq(g, 0.0, 0.12) if g(0.0) < 0 < g(0.12) else math.nan


def _coverage(prefix: str, interval: dict | None, friction_rr: float, bump: float) -> dict:
    """Whether a calibration interval holds the true rolling_rr at its friction_rr (an end at the
    box's edge counts as open), and its width (natural units)."""
    if not interval:      # a closest approach: nothing solved for, no interval
        return {f"{prefix}interval_covers": np.nan, f"{prefix}interval_width": np.nan}
    if interval.get("low") is None:
        return {f"{prefix}interval_covers": False, f"{prefix}interval_width": np.nan}
    truth = true_rolling_rr(friction_rr, bump)
    lo = -math.inf if interval["low_open"] else interval["low"]
    hi = math.inf if interval["high_open"] else interval["high"]
    return {f"{prefix}interval_covers": bool(lo <= truth <= hi),
            f"{prefix}interval_width": interval["high"] - interval["low"]}


def compare_refinement(realisations: int = 300, noise_sd: float = 1.6, refine: int = 2, replicates: int = 5,
                       bumps=(0.0, 1.5), progress: bool = False) -> pd.DataFrame:
    """:func:`one_campaign` for each realisation and bump: one row per campaign (``bump`` column added)."""
    if realisations < 1 or not noise_sd > 0 or not 0 <= refine <= 5 or replicates < 2:
        raise InputError("bench-refine needs --realisations >= 1, --noise-sd > 0 (deg), --refine 0..5 and "
                         "--replicates >= 2")
    from tqdm import tqdm

    todo = [(b, r) for b in bumps for r in range(realisations)]
    return pd.DataFrame([{"bump_deg": b, **one_campaign(r, noise_sd, refine, replicates, b)}
                         for b, r in tqdm(todo, disable=not progress, unit="campaign", desc="ricecal bench-refine")])


def refinement_text(table: pd.DataFrame, noise_sd: float, refine: int, replicates: int) -> str:
    """Per bump: the share of campaigns that met 3 % at the verification and after refinement."""
    lines = [f"{len(table[table['bump_deg'] == table['bump_deg'].iloc[0]])} campaigns a row; one run's seed scatter "
             f"{noise_sd:g} deg, {replicates} verification seeds a round, up to {refine} refinement round(s); "
             f"target {TARGET_DEG:g} deg, 3 % = {0.03 * TARGET_DEG:.2f} deg",
             "met: the runs' mean within 3 %; truly within: the response itself within 3 % at the point",
             f"{'bump / deg':>10}  {'met, verification':>17}  {'met, refined':>12}  {'truly within, verification':>26}  "
             f"{'truly within, refined':>21}  {'rounds (mean)':>13}  {'runs (mean)':>11}  "
             f"{'interval holds truth, CCD / all runs':>36}  misses by cause"]
    for b, g in table.groupby("bump_deg", sort=True):
        miss = g[~g["met_verification"]]
        causes = ", ".join(f"{c} {n}" for c, n in miss["cause"].value_counts().items()) or "none"
        t0 = (g["first_true_error_pct"].abs() <= 3.0).mean()
        t1 = (g["true_error_pct"].abs() <= 3.0).mean()
        cover = f"{g['interval_covers'].astype(float).mean():.0%} / {g['final_interval_covers'].astype(float).mean():.0%}"
        lines.append(f"{b:>10.2f}  {g['met_verification'].mean():>17.0%}  {g['met'].mean():>12.0%}  {t0:>26.0%}  "
                     f"{t1:>21.0%}  {g['rounds'].mean():>13.2f}  {g['runs'].mean():>11.1f}  {cover:>36}  {causes}")
    return "\n".join(lines)
