"""A calibration beside the concealed truth of a synthetic recording (``ricecal report --truth``).

A proof case records a lab made by ``ricecal synth`` from a truth design whose factors the campaign
file does not know. Once the campaign has solved, this module sets the truth beside the answer:
each calibrated factor's true value against the solution and its interval, whether the truth lies
in the joint region of several targets (its chi-square above the minimum, against the region's
threshold), and where the AOR alone would have put the answer (the campaign's single-target rule,
``campaign.choose``, on the AOR surface), in natural units and in fractions of the CCD box.

The truth is read only here, after the fact: the chain's stages never see it.
"""

from __future__ import annotations

import math
from typing import Mapping

from ricecal.calibrate.plan import choose_point

__all__ = ["truth_beside", "truth_lines"]

#: Relative tolerance under which a held factor counts as the truth's value.
HELD_RTOL = 1e-6


def truth_beside(truth: Mapping[str, float], fit, spec, chosen: dict, base: Mapping[str, float],
                 joint=None) -> dict:
    """Compare the calibrated point with a concealed truth.

    Parameters
    ----------
    truth : mapping
        Natural value of every factor of the truth design (key -> value; friction dimensionless,
        rolling friction dimensionless, density kg/m^3, shear modulus MPa).
    fit : CCDResult
        The campaign's AOR surface (the CCD's quadratic).
    spec : CampaignSpec
        The campaign (its AOR target and ``choose`` rule give the AOR-only answer).
    chosen : dict
        The target stage's answer (``natural``, ``coded``).
    base : mapping
        The factors the campaign holds (its design's ``factors``, natural).
    joint : JointSolution, optional
        The joint solution of several targets; without it only the AOR's answer is compared.

    Returns
    -------
    dict
        ``factors``: per calibrated factor the truth, the answer, its interval (joint region's
        projection or the calibration interval), whether the truth is inside it, the error in
        natural units and in CCD box widths, and the AOR-only answer's error; ``held``: factors
        the campaign holds at values the truth does not have (the answer cannot recover them);
        ``in_box``; ``inside_region``, ``chi2_truth``, ``delta_chi2``, ``threshold`` (with
        ``joint``); ``aor_only``: the single-target answer (natural, coded, predicted AOR) and its
        distance from the truth in box units.
    """
    fl = fit.factor_levels()
    syms = list(fit.factors)
    keys = {s: fl[s].key for s in syms}
    missing = [k for k in keys.values() if k not in truth]
    if missing:
        raise KeyError(f"the truth gives no value for {', '.join(missing)}")
    coded_truth = {s: float(fl[s].to_coded(truth[keys[s]])) for s in syms}
    in_box = all(-1.0 - 1e-9 <= v <= 1.0 + 1e-9 for v in coded_truth.values())
    held = {k: {"truth": float(truth[k]), "held_at": float(v)} for k, v in base.items()
            if k not in keys.values() and k in truth
            and not math.isclose(float(truth[k]), float(v), rel_tol=HELD_RTOL, abs_tol=1e-12)}
    aor = choose_point(fit, spec)
    aor.pop("curve", None)
    if joint is not None:
        intervals = joint.intervals
    else:   # one target: the solved factor's calibration interval (keyed by its factor key)
        iv = chosen.get("interval")
        intervals = {iv["factor"]: iv} if iv else {}
    rows = {}
    for s in syms:
        k = keys[s]
        width = 2.0 * float(fl[s].half_range)
        iv = intervals.get(k)
        row = {"symbol": s, "truth": float(truth[k]), "answer": float(chosen["natural"][k]),
               "error": float(chosen["natural"][k]) - float(truth[k]),
               "error_box": (float(chosen["natural"][k]) - float(truth[k])) / width,
               "aor_only": float(aor["natural"][k]), "aor_only_error": float(aor["natural"][k]) - float(truth[k]),
               "aor_only_error_box": (float(aor["natural"][k]) - float(truth[k])) / width}
        if iv is not None and iv.get("low") is not None and iv.get("high") is not None \
                and all(math.isfinite(float(iv[e])) for e in ("low", "high")):
            row.update(low=float(iv["low"]), high=float(iv["high"]),
                       inside_interval=bool(float(iv["low"]) - 1e-12 <= float(truth[k]) <= float(iv["high"]) + 1e-12))
        rows[k] = row
    dist = lambda c: math.sqrt(sum((c[s] - coded_truth[s]) ** 2 for s in syms)) / 2.0  # noqa: E731  (box widths)
    out = {"factors": rows, "coded": coded_truth, "in_box": in_box, "held": held,
           "distance_box": dist(chosen["coded"]),
           "aor_only": {"natural": aor["natural"], "coded": aor["coded"], "predicted": aor["predicted"],
                        "reached": aor["reached"], "rule": aor["rule"], "distance_box": dist(aor["coded"])}}
    if joint is not None:
        c2 = joint.chi2(coded_truth) if in_box else math.nan
        out.update(chi2_truth=c2, delta_chi2=c2 - joint.chi2_min, threshold=joint.threshold,
                   inside_region=bool(in_box and c2 - joint.chi2_min <= joint.threshold))
    return out


def truth_lines(t: Mapping) -> list[str]:
    """Sentences for the report: the truth, the answer, and the AOR alone's answer."""
    lines = []
    for k, r in t["factors"].items():
        iv = (f", interval {r['low']:.4g} to {r['high']:.4g}: truth {'inside' if r['inside_interval'] else 'OUTSIDE'}"
              if "inside_interval" in r else "")
        lines.append(f"{k}: truth {r['truth']:.4g}, answer {r['answer']:.4g} ({r['error']:+.3g}, "
                     f"{100 * r['error_box']:+.0f} % of the box){iv}; the AOR alone: {r['aor_only']:.4g} "
                     f"({100 * r['aor_only_error_box']:+.0f} % of the box)")
    if "inside_region" in t:
        lines.append(("The truth lies inside" if t["inside_region"] else "The truth lies OUTSIDE")
                     + f" the joint region: its chi-square is {t['delta_chi2']:.2f} above the minimum "
                       f"(the region's edge: {t['threshold']:.2f})." if t["in_box"] else
                     "The truth lies outside the CCD box: the surfaces say nothing there.")
    lines.append(f"The answer lies {100 * t['distance_box']:.0f} % of the box from the truth; the AOR alone's "
                 f"answer ({t['aor_only']['rule']}) {100 * t['aor_only']['distance_box']:.0f} %.")
    for k, h in t["held"].items():
        lines.append(f"{k} is held at {h['held_at']:.4g}, the truth has {h['truth']:.4g}: no answer recovers it.")
    return lines
