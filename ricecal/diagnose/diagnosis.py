"""``ricecal diagnose RECORDING --design DESIGN.yaml``: where the model misses a recording, and why.

1. **Base calibration.** The recording fixes the rig, fill mass and mean grain; the design
   the physics. The ``diagnose.factors`` (default friction_rr, rolling_rr) are calibrated
   to the ``diagnose.responses`` (default AOR and mean discharge rate): a 2^k factorial
   plus centre in the factor box (``design_seeds`` seeds a point), a linear model of every
   observable on the coded factors (its Jacobian is reused below), the weighted
   least-squares point of the responses, then that point simulated with all the design's
   seeds.
2. **Residuals.** Every observable (:data:`~ricecal.diagnose.spec.DIAG_KEYS` and the
   folded flank profile on r / base radius) is compared: z = (simulated - recorded) / SE,
   with the scatter of one repeat pooled over the recording and every simulated point so
   far (3 repeats alone give a poor SD), SE = sd sqrt(1/n_rec + 1/n_sim), never under the
   measurement resolution; a group whose own scatter exceeds the pooled one beyond chance (a
   funnel that arches in one seed and not the next) counts with its own
   (:func:`~ricecal.diagnose.attribution.own_scatter`). The fitted set is every scalar not
   held out; ``chi2`` its sum of z^2. "No missing physics detected" when chi2 is within its
   chi-square(m - k) range at ``alpha`` and no |z| passes the Bonferroni bound.
3. **Attribution.** Each candidate (:mod:`ricecal.diagnose.candidates`) is simulated at its probe
   value around the calibrated point; its signature is the observables' change. A probe whose
   change lies within the simulations' scatter is simulated farther up its range
   (:func:`probe_ladder`), so that a threshold effect such as cohesion is not lost. Base and
   base + candidate are refitted linearly (bounded least squares on the coded factors and
   the candidate's parameter); ranked by BIC (chi2 + p ln m), with the likelihood-ratio
   p-value and the share of the base misfit explained. The best one goes on when it is
   significant (BIC lower by ``bic_margin``, likelihood-ratio p < ``alpha``); otherwise "not
   explained by the catalogue".
4. **Model it.** The significant candidates are simulated in the linear refit's order, each at
   its probe, its refitted setting and a secant-updated refit, until the best two simulated fits
   are told apart by the noise-scaled chi2 gap (at most
   :data:`~ricecal.diagnose.attribution.MAX_MODELLED`); the best simulated fit is *named* when it
   removes ``min_share`` of the fitted misfit and lowers
   the held-out misfit (never fitted), and "ambiguous" when a rival's chi2 is within
   :data:`~ricecal.diagnose.attribution.RIVAL_SD` SD of the noise (:func:`~ricecal.diagnose.attribution.chi2_gap`).

The statistics (item tables, pooled scatter, linear models, refits, verdict) are pure
functions in :mod:`ricecal.diagnose.attribution`; stage 1 (the recording's design, the simulator
and the base calibration) is :mod:`ricecal.diagnose.base`; this module runs stages 2-4 and
composes them.
Outputs go to ``OUT`` (default ``<design output>/diagnose-<recording folder>``); see
:mod:`ricecal.diagnose.report`.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from ricecal.diagnose.attribution import (MAX_MODELLED, MAX_PROBE_RUNGS, PROBE_LADDER, RIVAL_SD, Refit, Verdict,
                                          base_is_clean, calibration_interval, chi2, chi2_gap, confirm, contenders, farther_probe,
                                          rank, refit, residuals, screen, separated, signature,
                                          signature_chi2, told_apart, words)
from ricecal.diagnose.base import (Calibrated, Point, Simulator, at, calibrate, design_for_recording,
                                   recorded_items, stable_step)
from ricecal.diagnose.candidates import CATALOGUE, Candidate
from ricecal.diagnose.detection import (DetectionLimit, detection_limit, detection_table, item_se, load_detection,
                                        undetectable_words)
from ricecal.model.design import Design
from ricecal.diagnose.spec import PROFILE, DiagnoseSpec, parse_diagnose
from ricecal.errors import ConfigError, InputError
from ricecal.measure.recording import Recording

log = logging.getLogger(__name__)


def model_candidate(c: Candidate, sg: dict, cb: Calibrated, notes: list[str]):
    """Simulate a candidate's settings: its probe (already run), the linear refit, then refits after a
    secant (Broyden) update of its signature from what the last run gave (``model_steps`` in all;
    fewer when a step already fits within noise, which no further step could be told to beat), and
    last, if none fits within noise, the candidate at its catalogue bound (:func:`bound_rung`),
    then, if the bound overshoots what the best setting below it fell short of, the setting where
    the worst observable crosses zero (:func:`bracket_value`).

    Returns
    -------
    best : (float, DataFrame, dict, Design) or None
        Fitted chi2, residuals, setting and design of the best simulated setting.
    steps : list of dict
        One row per simulated setting (step 0 = the probe).
    tried : list of tuple
        Every simulated setting with a pile, as ``best`` (:func:`equally_good` picks among them).
    """
    r: Refit = sg["refit"]
    sig, step, b0 = sg["signature"].copy(), sg["probe"] - sg["base"], sg["base"]
    lo, hi = c.bounds(cb.base_design)
    cal_table, model = cb.point.table, cb.model

    def row(setting, res):
        return {**setting, "chi2_fitted": chi2(res, cb.fit_items)[0] if res is not None else math.nan,
                "chi2_held_out": chi2(res, cb.held_items)[0] if res is not None else math.nan}

    probe_res = residuals(cb.rec, sg["point"].table, cb.sd, "after", cb.instrument)
    setting = {"candidate": c.name, "value": sg["probe"], "words": c.describe(sg["probe"]), "step": 0,
               **cb.natural(cb.coded_cal), "n_ok": sg["point"].n_ok}
    steps = [row(setting, probe_res)]
    best = (steps[0]["chi2_fitted"], probe_res, setting, sg["point"].design)
    tried = [best]  # every simulated setting with a pile: (fitted chi2, residuals, setting, design)

    def simulate(label: str, design: Design, value: float, coded: np.ndarray):
        """One simulated setting: its row in ``steps``, kept as ``best`` if it fits better; returns
        the point and its residuals (None: no measurable pile)."""
        nonlocal best
        pt = cb.sim.points([(label, _probe_seeds(c.apply(design, value), cb.spec))], cb.keys)[label]
        setting = {"candidate": c.name, "value": value, "words": c.describe(value), "step": len(steps),
                   **cb.natural(coded), "n_ok": pt.n_ok}
        if pt.table is None:
            steps.append(row(setting, None))
            return pt, None
        res = residuals(cb.rec, pt.table, cb.sd, "after", cb.instrument)
        steps.append(row(setting, res))
        tried.append((steps[-1]["chi2_fitted"], res, setting, pt.design))
        if steps[-1]["chi2_fitted"] < best[0]:
            best = tried[-1]
        return pt, res

    for n in range(cb.spec.model_steps):
        value = float(np.clip(b0 + r.theta * step, lo, hi))
        if c.discrete:
            value = float(round(value))
        pt, res_n = simulate(f"{c.name}-model{n + 1}", at(cb.base_design, cb.factors, r.coded), value, r.coded)
        if res_n is None:
            notes.append(f"{c.name} step {n + 1} ({c.describe(value)}) gave no measurable pile ({pt.error})")
            break
        theta_now = (value - b0) / step
        if c.discrete or abs(theta_now) < 1e-9 or n + 1 == cb.spec.model_steps:
            break
        if base_is_clean(res_n, cb.fit_items, len(cb.factors) + 1, cb.spec.alpha)[0]:
            notes.append(f"{c.name}: step {n + 1} fits within noise; no secant step simulated")
            break  # a further step cannot be told better than this one
        # Broyden: what the linear model predicted at the simulated setting (factors and
        # signature x theta) against what the run gave; the miss per unit theta updates the signature
        pred = cal_table["mean"] + pd.Series({i: model.slopes[model.items.index(i)] @ (r.coded - cb.coded_cal)
                                              for i in cal_table.index if i in model.items}) + sig * theta_now
        sig = sig + (pt.table["mean"] - pred).reindex(sig.index).fillna(0.0) / theta_now
        r = refit(c.name, cal_table, cb.rec, cb.sd, model, cb.coded_cal, cb.fit_items, sig, sg["theta_bounds"],
                  instrument=cb.instrument)
    far = bound_rung(c, cb.point.design, steps, best[1], cb)
    if far is not None:  # the effect at the catalogue's strongest, at the calibrated factors
        below = best
        pt, res_b = simulate(f"{c.name}-bound", cb.point.design, far, cb.coded_cal)
        notes.append(f"{c.name}: no simulated setting fitted within noise; simulated at its catalogue bound "
                     f"({c.describe(far)}), where an effect that sets in beyond the probe's reach shows")
        if res_b is None:
            notes.append(f"{c.name} at its bound gave no measurable pile ({pt.error})")
        elif not base_is_clean(res_b, cb.fit_items, len(cb.factors) + 1, cb.spec.alpha)[0]:
            v = bracket_value(below[2]["value"], below[1], far, res_b, cb.fit_items)
            if v is not None:  # the bound overshoots what the best setting below it fell short of
                item, v_star = v
                simulate(f"{c.name}-bracket", cb.point.design, v_star, cb.coded_cal)
                notes.append(f"{c.name}: {item} changes sign between {c.describe(below[2]['value'])} and the "
                             f"bound; simulated where it crosses zero by linear interpolation "
                             f"({c.describe(v_star)})")
    return best, steps, tried


def equally_good(tried: Sequence[tuple], best: tuple, items: Sequence[str], margin: float) -> list[tuple]:
    """The other simulated settings of one candidate that the fitted observables do not tell from its
    best (:func:`told_apart` on :func:`chi2_gap`), best fitted chi2 first: the candidate's
    parameter is known only to within this set."""
    out = [t for t in tried if t is not best and not told_apart(*chi2_gap(best[1], t[1], items), margin)]
    return sorted(out, key=lambda t: t[0])


def representative(tried: Sequence[tuple], best: tuple, fit_items: Sequence[str], held_items: Sequence[str],
                   margin: float) -> tuple:
    """The setting a candidate is judged at: of its best fitted setting and those the fitted
    observables do not tell from it (:func:`equally_good`), the one whose held-out misfit is least.

    The fitted observables know the candidate's parameter only to within that set; the held-out
    ones (the flank profile) choose inside it, so that a rival, a check recording and the report
    meet the candidate where all of the recording agrees, not at an arbitrary member of the set
    (a slippery plate fitted as well with no rolling friction, where its profile missed by 8x).
    Without held-out observables, or on a tie, the best fitted setting.
    """
    if not held_items:
        return best

    def held(t: tuple) -> float:
        v = chi2(t[1], held_items)[0] if t[1] is not None else math.nan
        return v if np.isfinite(v) else math.inf

    return min([best, *equally_good(tried, best, fit_items, margin)], key=lambda t: (held(t), t[0]))


def bracket_value(va: float, res_a: pd.DataFrame, vb: float, res_b: pd.DataFrame,
                  items: Sequence[str]) -> tuple[str, float] | None:
    """Where the fitted observable that misses most at setting ``va`` crosses zero between ``va``
    and ``vb`` (regula falsi on its z), or None if it has the same sign at both.

    A threshold effect (the funnel's arch under cohesion) can fall short at one setting and overshoot
    at the next; the setting between them where the worst observable agrees is simulated once.
    """
    za = res_a.loc[[i for i in items if i in res_a.index], "z"].dropna()
    if za.empty:
        return None
    worst = str(za.abs().idxmax())
    if worst not in res_b.index or not np.isfinite(res_b.at[worst, "z"]):
        return None
    a, b = float(za[worst]), float(res_b.at[worst, "z"])
    if a * b >= 0:
        return None
    return worst, float(f"{va + (vb - va) * a / (a - b):.4g}")


def _on(value: float, bound: float) -> bool:
    """Whether a candidate's setting lies on one of its catalogue bounds (to rounding)."""
    return abs(value - bound) <= 1e-9 * max(1.0, abs(bound))


def bound_rung(c: Candidate, design: Design, steps: Sequence[dict], best_res: pd.DataFrame | None,
               cb: Calibrated) -> float | None:
    """The catalogue bound at which a candidate is simulated once more, or None.

    A probe a tenth of the way up a parameter's range gives a linear signature that cannot see an
    effect that sets in further up (cohesion strong enough to arch over the outlet and hang the
    funnel up). When no simulated setting of a continuous candidate fits within noise and none
    reached the bound on the side of its probe, the candidate is simulated at that bound.
    """
    if c.discrete or not steps:
        return None
    b0, probe = c.base(design), steps[0]["value"]
    lo, hi = c.bounds(design)
    far = hi if probe > b0 else lo
    if any(_on(s["value"], far) for s in steps):
        return None
    if best_res is not None and base_is_clean(best_res, cb.fit_items, len(cb.factors) + 1, cb.spec.alpha)[0]:
        return None
    return float(far)


# ---------------------------------------------------------------- the whole diagnosis
@dataclass
class Diagnosis:
    """Everything diagnose found (the report renders it)."""

    recording: Recording
    design: Design
    spec: DiagnoseSpec
    out_dir: Path
    responses: tuple[str, ...]
    factors: tuple
    fit_items: list[str]
    held_items: list[str]
    calibration: pd.DataFrame
    coded_cal: np.ndarray
    sd: pd.Series
    base: pd.DataFrame  # residuals of the calibrated base model
    clean: bool
    p_base: float
    z_bound: float
    signatures: dict[str, dict]
    ranking: pd.DataFrame
    verdict: Verdict
    after: pd.DataFrame | None
    after_setting: dict | None
    steps: list[dict]
    counts: dict
    wall_time_s: float
    notes: list[str]
    checks: list = field(default_factory=list)  # ricecal.diagnose.checks.Check, one per check recording
    #: The calibrated factors' 95 % interval (:func:`ricecal.diagnose.attribution.calibration_interval`).
    cal_interval: pd.DataFrame | None = None
    #: Only where no candidate was probed (:func:`borrowed_detection`): the rig's limits from
    #: ``diagnose.detection_from``, and that file in words ("" otherwise).
    borrowed_detection: list = field(default_factory=list)
    borrowed_from: str = ""

    @property
    def detection(self) -> pd.DataFrame:
        """Each probed candidate's detection limits on this rig (:func:`ricecal.diagnose.detection.detection_table`);
        where none was probed, those of ``diagnose.detection_from`` (:attr:`borrowed_from` says so)."""
        return detection_table(detections(self.signatures) or self.borrowed_detection)

    @property
    def located(self) -> str:
        """Where the base model's residuals lie, in words."""
        return words(self.base)


def _at_bound(c: Candidate, design: Design, value: float) -> str:
    """Words for a named setting that lies on the catalogue's bound ("" inside it)."""
    lo, hi = c.bounds(design)
    if c.discrete or not any(_on(value, b) for b in (lo, hi)):
        return ""
    return (f"; at the catalogue's bound ({c.describe(value)}): the recording may need a stronger effect "
            "than the catalogue allows")


def _gap_words(gap: float, sd: float) -> str:
    return f"chi2 gap {gap:.1f}, {gap / sd:.1f} SD" if sd > 0 else f"chi2 gap {gap:.1f}"


def _probe_value(c: Candidate, d: Design, given: float | None) -> float:
    v = c.probe(d) if given is None else given
    lo, hi = c.bounds(d)
    if not lo <= v <= hi or v == c.base(d):
        raise ConfigError(f"diagnose.candidates.{c.name}.probe", f"must differ from the base value "
                          f"{c.base(d):g} and lie in [{lo:g}, {hi:g}], got {v:g}", d.source)
    return v


def _probe_seeds(design: Design, spec: DiagnoseSpec) -> Design:
    """A candidate's design with the first ``diagnose.probe_seeds`` of its seeds (its probe and its
    modelled settings: the calibrated point, with every seed, is what each is compared with)."""
    return replace(design, seeds=design.seeds[:spec.probe_seeds])


def attribute(cb: Calibrated, notes: list[str]) -> tuple[dict[str, dict], list[Refit]]:
    """Stage 2: every candidate probed around the calibrated point, its signature refitted.

    Returns
    -------
    signatures : dict
        By candidate name: probe value, status, and for a measured probe its signature, refit,
        point, refitted value and theta bounds.
    refits : list of Refit
        The refits of the measured candidates, for :func:`ricecal.diagnose.attribution.rank`.
    """
    cal_design, spec = cb.point.design, cb.spec
    signatures: dict[str, dict] = {}
    refits: list[Refit] = []
    cands = [(CATALOGUE[n], _probe_value(CATALOGUE[n], cal_design, probe)) for n, probe in spec.candidates]
    probes = cb.sim.points([(c.name, _probe_seeds(c.apply(cal_design, v), spec)) for c, v in cands], cb.keys)
    measured: dict[str, tuple[float, Point]] = {}
    for c, v in cands:
        pt = probes[c.name]
        if pt.table is None and not c.discrete:  # the probe jammed, failed or lay flat: half-way, once
            half = c.base(cal_design) + 0.5 * (v - c.base(cal_design))
            notes.append(f"{c.name}: the probe {c.describe(v)} gave no measurable pile ({pt.error}); "
                         f"probed half-way, at {c.describe(half)}")
            v = half
            pt = cb.sim.points([(c.name + "-half", _probe_seeds(c.apply(cal_design, v), spec))],
                               cb.keys)[c.name + "-half"]
        if pt.table is None:
            signatures[c.name] = {"probe": v, "status": "not measured", "statuses": pt.statuses}
            notes.append(f"{c.name}: its probe ({c.describe(v)}) gave no measurable pile ({pt.error}); "
                         "not ranked")
            continue
        measured[c.name] = (v, pt)
    rungs = probe_ladder(cb, [c for c, _ in cands if c.name in measured], measured, notes)
    se = item_se(cb.rec, cb.point.table, cb.sd, cb.fit_items, cb.instrument)  # one noise model for every candidate
    slopes = pd.DataFrame(cb.model.slopes, index=list(cb.model.items))
    for c, _ in cands:
        if c.name not in rungs:
            continue
        b0, lo, hi = c.base(cal_design), *c.bounds(cal_design)
        best = None
        for v, pt in rungs[c.name]:  # each simulated probe linearises the candidate; the best refit speaks for it
            sig = signature(pt.table, cb.point.table)
            step = v - b0
            tb = tuple(sorted(((lo - b0) / step, (hi - b0) / step)))
            r = refit(c.name, cb.point.table, cb.rec, cb.sd, cb.model, cb.coded_cal, cb.fit_items, sig, tb,
                      fixed_theta=1.0 if c.discrete else None, instrument=cb.instrument)
            if best is None or r.chi2 < best[0].chi2 - 1e-9:
                best = (r, v, pt, sig, step, tb)
        r, v, pt, sig, step, tb = best
        if len(rungs[c.name]) > 1:
            notes.append(f"{c.name}: ranked by its probe at {c.describe(v)}, whose linear refit fits best "
                         f"(chi2 {r.chi2:.1f}) of the {len(rungs[c.name])} probes simulated")
        refits.append(r)
        signatures[c.name] = {"probe": v, "base": b0, "status": "ok", "signature": sig, "refit": r, "point": pt,
                              "value": b0 + r.theta * step, "theta_bounds": tb,
                              "detection": detection_limit(c.name, sig, step, b0, b0 + max(tb) * step, slopes, se,
                                                           cb.fit_items, len(cb.factors), spec.alpha)}
    return signatures, refits


def detections(signatures: dict[str, dict]) -> list[DetectionLimit]:
    """The detection limit of every candidate whose probe was measured, in catalogue order."""
    return [s["detection"] for s in signatures.values() if s.get("detection") is not None]


def _cannot_rule_out(signatures: dict[str, dict], borrowed: Sequence[DetectionLimit] = (),
                     borrowed_from: str = "") -> str:
    """The clause a "no missing physics" verdict adds: what it cannot rule out, or that it was not measured."""
    found = detections(signatures)
    describe = lambda name, v: CATALOGUE[name].describe(v)  # noqa: E731
    if not found and borrowed:
        return (f"; the candidates were not probed here: from this rig's diagnosis with every candidate probed "
                f"({borrowed_from}), " + undetectable_words(borrowed, describe))
    if not found:
        return ("; the candidates were not probed (diagnose.attribute_always: false), so which effects below which "
                "sizes this recording cannot rule out was not measured")
    return "; " + undetectable_words(found, describe)


def borrowed_detection(spec: DiagnoseSpec, signatures: dict[str, dict],
                       notes: list[str]) -> tuple[list[DetectionLimit], str]:
    """The detection limits of ``diagnose.detection_from`` where this diagnosis probed no candidate,
    and where they come from in words (``null/diagnosis.json``); a file that cannot give them is a note."""
    if detections(signatures) or spec.detection_from is None:
        return [], ""
    shown = f"{spec.detection_from.parent.name}/{spec.detection_from.name}"
    try:
        limits = load_detection(spec.detection_from)
    except InputError as err:
        notes.append(f"diagnose.detection_from: {str(err).split(': ', 1)[-1]} ({shown})")
        return [], ""
    wanted = {name for name, _ in spec.candidates}
    return [d for d in limits if d.candidate in wanted], shown


def probe_ladder(cb: Calibrated, cands: Sequence[Candidate], measured: dict[str, tuple[float, Point]],
                 notes: list[str]) -> dict[str, list[tuple[float, Point]]]:
    """Probes whose change lies within the simulations' scatter, simulated farther up their range.

    A probe chosen a small way up a parameter's range (cohesion's 5 kJ/m^3 is a twentieth of the
    water-bridge range) can leave no change a linear refit could use, and its candidate is then
    never simulated, however well it would fit. While a continuous candidate's last probe changes
    the fitted observables within noise (:func:`~ricecal.diagnose.attribution.signature_chi2`
    p >= ``diagnose.alpha``), it is simulated again at
    :data:`~ricecal.diagnose.attribution.PROBE_LADDER` times its distance from the base value
    when that lies inside the catalogue's bounds
    (:func:`~ricecal.diagnose.attribution.farther_probe`), at most
    :data:`~ricecal.diagnose.attribution.MAX_PROBE_RUNGS` times; the candidates' rungs are
    simulated together. A rung that gives no measurable pile ends the ladder.

    Returns
    -------
    dict
        By candidate name: every simulated probe, nearest first, as (value, point).
    """
    design, spec = cb.point.design, cb.spec
    out = {name: [vp] for name, vp in measured.items()}
    climbing = [c for c in cands if not c.discrete and c.name in out]
    for rung in range(1, MAX_PROBE_RUNGS + 1):
        todo = []
        for c in climbing:
            v, pt = out[c.name][-1]
            c2, m, p = signature_chi2(pt.table, cb.point.table, cb.sd, cb.fit_items)
            if not (m and p >= spec.alpha):
                continue
            far = farther_probe(c.base(design), v, c.bounds(design))
            if far is None:
                notes.append(f"{c.name}: its probe ({c.describe(v)}) changes the fitted observables within the "
                             f"simulations' scatter (chi2 {c2:.1f} on {m}, p {p:.2f}), but lies more than "
                             f"1/{PROBE_LADDER:g} of the way to its bound: no farther probe")
                continue
            notes.append(f"{c.name}: its probe ({c.describe(v)}) changed the fitted observables within the "
                         f"simulations' scatter (chi2 {c2:.1f} on {m}, p {p:.2f}); probed {PROBE_LADDER:g} times "
                         f"as far from the base value, at {c.describe(far)}")
            todo.append((c, far))
        climbing = [c for c, _ in todo]  # a candidate that did not climb this rung never climbs again
        if not todo:
            break
        pts = cb.sim.points([(f"{c.name}-far{rung}", _probe_seeds(c.apply(design, far), spec)) for c, far in todo],
                            cb.keys)
        for c, far in todo:
            pt = pts[f"{c.name}-far{rung}"]
            if pt.table is None:
                notes.append(f"{c.name}: the farther probe ({c.describe(far)}) gave no measurable pile ({pt.error}); "
                             "no farther probe")
                climbing.remove(c)
                continue
            out[c.name].append((far, pt))
    return out


@dataclass(frozen=True)
class Outcome:
    """Stages 3-4: the verdict and the model it names (``after`` is None when none was simulated)."""

    verdict: Verdict
    after: pd.DataFrame | None
    after_setting: dict | None
    steps: list[dict]
    checks: list


def decide(cb: Calibrated, ranking: pd.DataFrame, signatures: dict[str, dict], clean: bool, p_base: float,
           zb: float, checks: Sequence, notes: list[str], borrowed: Sequence[DetectionLimit] = (),
           borrowed_from: str = "") -> Outcome:
    """Stages 3-4: screen, simulate the contenders, confirm, rule out rivals, break a tie and judge
    by the check recordings (:mod:`ricecal.diagnose.checks`). ``borrowed``: the rig's detection
    limits from ``diagnose.detection_from`` (:func:`borrowed_detection`) for a verdict with no probe."""
    from ricecal.diagnose.checks import break_tie, judge, run_checks

    spec, n_k = cb.spec, len(cb.factors)
    after, after_setting, after_design, steps = None, None, None, []
    if clean:
        edge = cb.edge
        verdict = Verdict("none", None, "no missing physics detected: the calibrated base model matches every "
                          f"fitted observable within noise (chi2 p {p_base:.3g} >= {spec.alpha:g}, every |z| < {zb:.2f})"
                          + ("" if not edge else
                             f", but only at {', '.join(edge)}, the edge of the box widened beyond diagnose.factors: "
                             "the recorded observables cannot tell this value from physics it may stand in for; "
                             "judge whether it is plausible before trusting the calibrated values"
                             if cb.widened else
                             f", but at the edge of diagnose.factors ({', '.join(edge)}), which cannot widen beyond "
                             "the factors' Table 3 range for rice: judge the calibrated values before trusting them")
                          + _cannot_rule_out(signatures, borrowed, borrowed_from))
        chosen = None
    else:
        chosen, why = screen(ranking, spec)
        if chosen is None:
            verdict = Verdict("unexplained", None, f"not explained by the catalogue: {why}")
    if chosen is not None:  # 3. model it: every contender's probe, refitted setting and secant-updated refit
        modelled, tried, queue = {}, {}, contenders(ranking, spec)
        for name in queue:  # in the linear refit's order, until the simulated fits are told apart
            best, st, tried[name] = model_candidate(CATALOGUE[name], signatures[name], cb, notes)
            steps += st
            if best is not None:
                modelled[name] = representative(tried[name], best, cb.fit_items, cb.held_items, spec.bic_margin)
                if modelled[name] is not best:
                    rep = modelled[name]
                    notes.append(f"{name}: judged at {rep[2]['words']} (fitted chi2 {rep[0]:.1f}, held-out "
                                 f"{chi2(rep[1], cb.held_items)[0]:.1f}), which the fitted observables do not tell "
                                 f"from its best fitted setting, {best[2]['words']} (fitted {best[0]:.1f}, held-out "
                                 f"{chi2(best[1], cb.held_items)[0]:.1f})")
            apart, _ = separated({n: m[1] for n, m in modelled.items()}, {n: m[0] for n, m in modelled.items()},
                                 cb.fit_items, spec.bic_margin)
            if apart or len(modelled) >= MAX_MODELLED:
                break
        left = queue[queue.index(name) + 1:] if queue else []
        notes.append(f"{len(modelled)} candidate(s) simulated ({', '.join(modelled) or 'none'}) of the "
                     f"{len(queue)} the linear refit found significant"
                     + (f"; not simulated: {', '.join(left)}" if left else ""))
        verdict, chosen, rivals, why_named = judge_modelled(cb, modelled, tried, chosen, why)
        if verdict.kind == "ambiguous" and more_seeds(cb, modelled, tried, [chosen] + rivals, notes):
            verdict, chosen, rivals, why_named = judge_modelled(cb, modelled, tried, chosen, why)
        why = why_named
        if modelled:
            _, after, after_setting, after_design = modelled[chosen]
        if verdict.kind == "named" and after_setting is not None:
            verdict = replace(verdict, text=verdict.text + _at_bound(CATALOGUE[chosen], cb.point.design,
                                                                     after_setting["value"]))
    if verdict.kind == "ambiguous" and checks:  # 4. a tie broken by the check recordings, or left
        tie = [chosen] + rivals
        winner, why_tie = break_tie(checks, {n: modelled[n][3] for n in tie}, cb.sim.like, spec.bic_margin,
                                    cb.instrument)
        if winner is None:
            verdict = replace(verdict, text=f"{verdict.text}; {why_tie}")
        else:
            _, after, after_setting, after_design = modelled[winner]
            verdict = confirm(winner, f"{why}; {why_tie}", cb.base, after, cb.fit_items, cb.held_items, n_k, spec)
            if verdict.kind == "named":
                verdict = replace(verdict, text=f"{verdict.text}; {why_tie}")
    checked = run_checks(checks, cb.point.design, after_design if verdict.kind == "named" else None,
                         cb.sim.like, cb.instrument) if checks else []
    notes += [n for c in checked for n in c.notes]
    return Outcome(judge(verdict, checked, spec.alpha), after, after_setting, steps, checked)


def judge_modelled(cb: Calibrated, modelled: dict[str, tuple], tried: dict[str, list], chosen: str,
                   why: str) -> tuple[Verdict, str, list[str], str]:
    """Stage 3's verdict on the simulated candidates: the best simulated fit confirmed (or at one of
    its equals, :func:`equally_good`), and "ambiguous" while a rival's simulated fit is not told
    apart from it (:func:`~ricecal.diagnose.attribution.told_apart`).

    ``modelled`` (by candidate: fitted chi2, residuals, setting, design) may be updated in place
    when the confirmed setting is one of the best one's equals. With nothing simulated, ``chosen``
    (the linear refit's choice) is confirmed on the base residuals' terms.

    Returns
    -------
    verdict, chosen, rivals, why : Verdict, str, list of str, str
        The verdict, the candidate it is about, the rivals it could not be told from, and the
        reason in words (the screen's, plus which simulated fit was best).
    """
    spec, n_k = cb.spec, len(cb.factors)
    order = sorted(modelled, key=lambda n: modelled[n][0])
    if len(modelled) > 1:
        why += f"; simulated, {order[0]} fits best of {', '.join(order)}"
    if order:
        chosen = order[0]
    after = modelled[chosen][1] if modelled else None
    verdict = confirm(chosen, why, cb.base, after, cb.fit_items, cb.held_items, n_k, spec)
    if verdict.kind == "unexplained" and modelled:
        # the best fitted setting may be one of several the fitted observables cannot tell apart;
        # the candidate is confirmed if the held-out misfit falls at any of them
        for alt in equally_good(tried[chosen], modelled[chosen], cb.fit_items, spec.bic_margin):
            v_alt = confirm(chosen, why, cb.base, alt[1], cb.fit_items, cb.held_items, n_k, spec)
            if v_alt.kind == "named":
                g, g_sd = chi2_gap(modelled[chosen][1], alt[1], cb.fit_items)
                verdict = replace(v_alt, text=f"{v_alt.text}; at {alt[2]['words']}, which the fitted "
                                  f"observables do not tell from the best fitted setting, "
                                  f"{modelled[chosen][2]['words']} ({_gap_words(g, g_sd)}; "
                                  f"{RIVAL_SD:g} SD would be needed)")
                modelled[chosen] = alt
                break
    gaps = {n: chi2_gap(modelled[chosen][1], modelled[n][1], cb.fit_items) for n in order[1:]}
    rivals = [n for n, (g, g_sd) in gaps.items() if not told_apart(g, g_sd, spec.bic_margin)]
    if verdict.kind == "named" and rivals:
        verdict = Verdict("ambiguous", None, f"not named: {chosen} and {', '.join(rivals)} each explain the "
                          f"misfit about as well when simulated (fitted chi2 {chosen} {modelled[chosen][0]:.1f}, "
                          + ", ".join(f"{n} {modelled[n][0]:.1f} ({_gap_words(*gaps[n])})" for n in rivals)
                          + f"; a gap of {RIVAL_SD:g} SD of the seed and repeat noise is needed); the "
                          "observables cannot tell them apart")
    elif verdict.kind == "named" and gaps:
        verdict = replace(verdict, text=verdict.text + "; it beats " + ", ".join(
            f"{n} by {_gap_words(g, g_sd)}" for n, (g, g_sd) in gaps.items()))
    return verdict, chosen, rivals, why


def more_seeds(cb: Calibrated, modelled: dict[str, tuple], tried: dict[str, list], tie: Sequence[str],
               notes: list[str]) -> bool:
    """The tied candidates' settings simulated again at ``diagnose.tie_seeds`` seeds.

    Probes and modelled settings run at ``diagnose.probe_seeds`` (one, by default): one seed is
    enough where the candidates' simulated fits differ by more than the noise, and a second is
    spent only where they do not. Each tied candidate's setting in ``modelled`` is simulated at
    the first ``tie_seeds`` of the design's seeds (the runs it already has are reused from the
    store) and replaces its entry in ``modelled`` and ``tried``; the caller judges again.

    Returns
    -------
    bool
        Whether any setting gained a seed (False: they already had ``tie_seeds``, or none could
        be measured with more).
    """
    want = cb.point.design.seeds[:cb.spec.tie_seeds]
    todo = [n for n in tie if n in modelled and len(modelled[n][3].seeds) < len(want)]
    if not todo:
        return False
    pts = cb.sim.points([(f"{n}-tie", replace(modelled[n][3], seeds=want)) for n in todo], cb.keys)
    gained = []
    for n in todo:
        pt = pts[f"{n}-tie"]
        if pt.table is None:
            notes.append(f"{n}: its setting at {len(want)} seeds gave no measurable pile ({pt.error}); judged "
                         f"at {len(modelled[n][3].seeds)}")
            continue
        old = modelled[n]
        res = residuals(cb.rec, pt.table, cb.sd, "after", cb.instrument)
        new = (chi2(res, cb.fit_items)[0], res, {**old[2], "n_ok": pt.n_ok}, pt.design)
        tried[n] = [new if t is old else t for t in tried[n]]
        modelled[n] = new
        gained.append(n)
    if gained:
        notes.append(f"{' and '.join(tie)} were not told apart at {cb.spec.probe_seeds} seed(s) a setting: "
                     f"{', '.join(gained)} simulated again at {len(want)} seeds and judged again")
    return bool(gained)


def run_diagnosis(recording: Recording, design: Design, engine, workers: int, timeout_s: float | None = None,
                  progress: bool = True, out_dir: Path | None = None, checks: Sequence[Recording] = (),
                  probe_all: bool = False) -> Diagnosis:
    """Calibrate, locate, attribute and model (module docstring); nothing is written here.

    ``checks`` are recordings of the same rice at another fill or rig, never fitted: the base and
    recalibrated models are predicted on them (:mod:`ricecal.diagnose.checks`). ``probe_all``
    probes every candidate even when the base model fits (``diagnose.attribute_always: true`` for
    this diagnosis), so that the report says what the rig can see.
    """
    from ricecal.diagnose.checks import load_checks

    checks = load_checks(recording, checks)  # before any simulation: a wrong check recording fails at once
    t0 = time.monotonic()
    spec = parse_diagnose(design.extra.get("diagnose"), design.source, len(design.seeds))
    notes: list[str] = []
    if probe_all and not spec.attribute_always:
        spec = replace(spec, attribute_always=True)
        notes.append("every candidate was probed (--probe-all, as diagnose.attribute_always: true), whatever the base "
                     "model's fit, for the table of what this rig can see")
    base_design = stable_step(design_for_recording(design, recording, notes), notes)
    keys, rec = recorded_items(recording)
    responses = tuple(r for r in spec.responses if r in rec.index)
    factors = spec.factors
    if len(responses) < len(spec.responses):
        notes.append(f"the recording has no {', '.join(sorted(set(spec.responses) - set(responses)))}; "
                     f"calibrated to {', '.join(responses) or 'nothing'}")
    if not responses:
        raise ConfigError("diagnose.responses", "none of the responses is in the recording "
                          f"(it has {', '.join(keys)})", design.source)
    if len(factors) > len(responses):
        notes.append(f"only {len(responses)} response(s): calibrating {', '.join(f.key for f in factors[:len(responses)])}"
                     f", not {', '.join(f.key for f in factors[len(responses):])}")
        factors = factors[:len(responses)]
    held_scalars = [h for h in spec.held_out if h != PROFILE]
    sim = Simulator.for_recording(engine, workers, timeout_s, progress, spec, design, recording)

    cb = calibrate(sim, spec, design, base_design, factors, responses, rec, keys, held_scalars, notes)
    clean, p_base, zb = base_is_clean(cb.base, cb.fit_items, len(factors), spec.alpha)
    base_fit = refit("base", cb.point.table, rec, cb.sd, cb.model, cb.coded_cal, cb.fit_items,
                     instrument=cb.instrument)
    signatures, refits = attribute(cb, notes) if (not clean or spec.attribute_always) else ({}, [])
    ranking = rank(refits, base_fit, spec.alpha)
    borrowed, borrowed_from = borrowed_detection(spec, signatures, notes)
    out = decide(cb, ranking, signatures, clean, p_base, zb, checks, notes, borrowed, borrowed_from)
    wall = time.monotonic() - t0
    return Diagnosis(recording, base_design, spec, Path(out_dir or (design.output_dir / f"diagnose-{recording.folder.name}")),
                     responses, cb.factors, cb.fit_items, cb.held_items, cb.calibration, cb.coded_cal, cb.sd, cb.base,
                     clean, p_base, zb, signatures, ranking, out.verdict, out.after, out.after_setting, out.steps,
                     dict(sim.counts), wall, notes, out.checks,
                     calibration_interval(cb.model, cb.base, responses, cb.coded_cal, cb.factors),
                     borrowed, borrowed_from)
