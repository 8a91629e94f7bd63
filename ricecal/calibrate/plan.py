"""The chain's stage logic, pure: which factors go on, the steepest-ascent path and its
continuation, the CCD box from the bracket, per-point means over seeds, the point chosen on the
fitted surface. Nothing here runs a simulation; :mod:`ricecal.calibrate.chain` runs the stages.
"""

from __future__ import annotations

import math
from typing import Callable, Mapping

import numpy as np
import pandas as pd

from ricecal.calibrate.analysis import CCDResult, fit_ccd
from ricecal.calibrate.target import calibration_interval, solve_target
from ricecal.calibrate.doe import PAPER_FACTORS, path_value, verification_design
from ricecal.calibrate.spec import CampaignSpec
from ricecal.calibrate.verdict import mean_interval, settle_chance
from ricecal.errors import CampaignStop, ConfigError, InputError
from ricecal.model.factors import FACTOR_BY_KEY, FACTOR_BY_SYMBOL

RESPONSE = "aor_deg"
#: Other observables carried from each run's result into the stage tables (mean per point).
OBSERVABLES = ("aor_azimuthal_deg", "pile_height_mm", "base_radius_mm", "discharge_start_s", "discharge_rate_g_s",
               "discharge_end_s", "discharge_intermittency")
#: Stages whose runs must hold the campaign's response itself (they fit the surface or verify it);
#: the screening and the path may count a run measured before it with its front view.
RESPONSE_STAGES = ("ccd", "verification", "refinement", "adaptive", "adaptive_verification")
#: Where a row's response came from when the run was measured before the multi-view AOR existed.
FRONT_FALLBACK = "aor_deg (no kept pile: measured before the multi-view AOR)"


def response_value(result: dict, response: str) -> float | None:
    """The campaign's response of one run's ``result.json``.

    A run measured before ``response`` existed (its result has no such key, and it kept no pile to
    measure it again from: ``ricecal remeasure``) counts with its front view, ``aor_deg``; the stage
    tables say so (:func:`response_source`). A run whose measurement of the response failed gives None.
    """
    if response in result or response == "aor_deg":
        return result.get(response)
    return result.get("aor_deg")


def response_source(result: dict, response: str) -> str | None:
    """Which result key :func:`response_value` read (None for a run without a result)."""
    if not result:
        return None
    return response if response in result or response == "aor_deg" else FRONT_FALLBACK


#: The chain's stages, in the order they finish, and their names in words.
#: The chain's stages in order; ``refinement`` runs only after a missed verification, when
#: ``campaign.verification.refine`` allows it (beyond the paper).
STAGES = ("screening", "steepest_ascent", "ccd", "target", "verification", "refinement")
STAGE_WORDS = {"screening": "Plackett-Burman screening", "steepest_ascent": "steepest ascent", "ccd": "CCD",
               "target": "target curve", "verification": "verification", "refinement": "refinement",
               "adaptive": "adaptive search", "adaptive_verification": "adaptive verification"}
#: Seed offset of the j-th replicate of an identical design point (e.g. CCD centre points).
REPLICATE_SEED_OFFSET = 1000


def row_seeds(df: pd.DataFrame, cols: list[str], seeds: tuple[int, ...]) -> list[tuple[int, ...]]:
    """Seeds per design row; the j-th repeat of an identical point gets seeds + j * 1000."""
    seen: dict[tuple, int] = {}
    out = []
    for key in map(tuple, np.round(df[cols].to_numpy(float), 9)):
        j = seen.get(key, 0)
        seen[key] = j + 1
        out.append(tuple(int(s) + REPLICATE_SEED_OFFSET * j for s in seeds))
    return out


def select_factors(table: pd.DataFrame, spec: CampaignSpec) -> tuple[list[str], str, list[str]]:
    """Factors (keys, Table 3 order) that go on to the steepest ascent, the rule, and notes."""
    t = table.assign(abs_effect=table["effect"].abs()).sort_values("abs_effect", ascending=False)
    key = {r.factor: FACTOR_BY_SYMBOL[r.factor].key for r in t.itertuples()}
    by_effect = [key[s] for s in t["factor"]]
    notes: list[str] = []
    by_p = [key[s] for s in t.loc[t["p"] < spec.alpha, "factor"]]
    if spec.significant:
        chosen, rule = list(spec.significant), "fixed by campaign.screening.significant"
        notes.append(f"the PB alone (p < {spec.alpha:g}) would select: {', '.join(by_p) or 'none'}")
    elif spec.top_k:
        chosen, rule = by_effect[:spec.top_k], f"the {spec.top_k} largest |effect|"
    else:
        rule = f"p < {spec.alpha:g}"
        chosen = by_p
        if len(chosen) < spec.min_factors:
            add = [k for k in by_effect if k not in chosen][:spec.min_factors - len(chosen)]
            notes.append(f"{len(chosen)} factor(s) significant at p < {spec.alpha:g}; the CCD needs "
                         f"{spec.min_factors}: added {', '.join(add)} (largest |effect|, NOT significant)")
            chosen += add
        if len(chosen) > spec.max_factors:
            notes.append(f"{len(chosen)} significant; kept the {spec.max_factors} largest |effect|, "
                         f"held {', '.join(chosen[spec.max_factors:])}")
            chosen = [k for k in by_effect if k in chosen][:spec.max_factors]
    return [f.key for f in PAPER_FACTORS if f.key in chosen], rule, notes


def ascent_plan(spec: CampaignSpec, selected: list[str], effects: Mapping[str, float],
                levels: Mapping[str, tuple[float, float]]) -> tuple[dict, dict, list[str]]:
    """Start and natural step of each selected factor, and notes (the rules: :mod:`ricecal.calibrate.chain`)."""
    half = {k: (levels[k][1] - levels[k][0]) / 2 for k in selected}
    notes = [f"{k} is named in the path but not selected: held at its base value"
             for k in spec.step if k not in selected]
    given = {k: v for k, v in spec.step.items() if k in selected}
    if given:
        base = max(given, key=lambda k: abs(effects[k]))
        rule = "steps from campaign.steepest_ascent.step"
    else:
        base = spec.base_factor if spec.base_factor in selected else max(selected, key=lambda k: abs(effects[k]))
        lo, hi = levels[base]
        bstep = spec.base_step or (hi - lo) / (spec.steps - 1)
        given = {base: math.copysign(abs(bstep), effects[base] or 1.0)}
        rule = f"steepest ascent of the PB effects, base factor {base} step {given[base]:.4g}"
    step = {}
    for k in selected:
        if k in given:
            step[k] = given[k]
        else:
            step[k] = float(f"{given[base] * (effects[k] / effects[base]) * (half[k] / half[base]):.6g}")
            notes.append(f"{k}: step {step[k]:.4g} derived from its effect relative to {base}")
    start = {k: spec.start.get(k, levels[k][0] if step[k] >= 0 else levels[k][1]) for k in selected}
    for k in selected:
        end = _path_value(start, step, k, spec.steps)
        for v in (start[k], end):
            try:
                FACTOR_BY_KEY[k].check(v, "campaign.steepest_ascent")
            except ConfigError as err:
                raise ConfigError("campaign.steepest_ascent", f"the path of {k} runs {start[k]:g} -> {end:g}: "
                                  f"{err.problem}; give start/step or base_step", None) from None
    return start, step, [rule] + notes


def _path_value(start: Mapping[str, float], step: Mapping[str, float], k: str, i: int) -> float:
    """Natural value of factor ``k`` at 1-based path step ``i`` (:func:`~ricecal.calibrate.doe.path_value`)."""
    return float(path_value(start[k], step[k], i))


def extension(start: Mapping[str, float], step: Mapping[str, float], n: int, spec: CampaignSpec) -> int | None:
    """Length of the path continued by up to two steps, or None if ``campaign.steepest_ascent.extend``
    is used up or the next step would take a factor outside its physical range."""
    m = min(n + 2, spec.steps + spec.extend)
    while m > n and not all(_inside(k, _path_value(start, step, k, m)) for k in step):
        m -= 1
    return m if m > n else None


def _inside(k: str, v: float) -> bool:
    try:
        FACTOR_BY_KEY[k].check(v, "campaign.steepest_ascent")
    except ConfigError:
        return False
    return True


def extension_limit(start: Mapping[str, float], step: Mapping[str, float], n: int, spec: CampaignSpec) -> str:
    """Why the path was not continued further (for the NOT-bracketed note)."""
    if n >= spec.steps + spec.extend:
        return (f"the target may lie beyond the path (campaign.steepest_ascent.extend {spec.extend} "
                "is used up: raise it, or a larger step)")
    out = [k for k in step if not _inside(k, _path_value(start, step, k, n + 1))]
    return (f"the target may lie beyond the path, whose next step would take {', '.join(out)} outside "
            "its physical range")


def path_outside(start: Mapping[str, float], step: Mapping[str, float], n: int,
                 levels: Mapping[str, tuple[float, float]]) -> list[str]:
    """Notes on the path leaving the screening ranges (Table 3 unless campaign.screening.ranges)."""
    notes = []
    for k in step:
        lo, hi = levels[k]
        out = [i for i in range(1, n + 1) if not lo - 1e-12 <= _path_value(start, step, k, i) <= hi + 1e-12]
        if out:
            vals = ", ".join(f"{_path_value(start, step, k, i):g}" for i in out)
            notes.append(f"{k} is outside its screening range {lo:g}..{hi:g} at step(s) "
                         f"{', '.join(map(str, out))} ({vals}): the path widens the range, within the "
                         "factor's physical range")
    return notes


def ccd_levels(bracket_levels: pd.DataFrame) -> dict[str, tuple[float, float]]:
    """CCD -1/+1 natural levels from the bracket (sorted: -1 is the smaller value)."""
    out = {}
    for r in bracket_levels.itertuples():
        lo, hi = sorted((float(r.low), float(r.high)))
        if not hi > lo:
            raise CampaignStop(f"bracket of {r.factor} is one value ({lo:g}); the CCD needs two levels")
        out[r.factor] = (lo, hi)
    return out


def aggregate(points: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """Add mean AOR over the ok runs of each design point, its sd and status counts."""
    g = runs.groupby("point")
    ok = runs[runs["status"] == "ok"].groupby("point")[RESPONSE]
    out = points.copy()
    idx = out["run"]
    out[RESPONSE] = idx.map(ok.mean())
    out["aor_sd"] = idx.map(ok.std(ddof=1))
    okr = runs[runs["status"] == "ok"]
    if "response_from" in runs:  # a campaign on another AOR than the front view: the front view beside it
        out["aor_front_deg"] = idx.map(pd.to_numeric(okr["aor_front_deg"], errors="coerce").groupby(okr["point"]).mean())
        out["aor_front_sd"] = idx.map(pd.to_numeric(okr["aor_front_deg"], errors="coerce").groupby(okr["point"]).std(ddof=1))
    for col in OBSERVABLES:
        if col in runs:
            out[col] = idx.map(pd.to_numeric(okr[col], errors="coerce").groupby(okr["point"]).mean())
    out["n_runs"] = idx.map(g.size()).fillna(0).astype(int)
    out["n_ok"] = idx.map(ok.size()).fillna(0).astype(int)
    worst = g["status"].agg(lambda s: next((x for x in ("failed", "timeout", "jammed") if x in set(s)), "ok"))
    out["status"] = np.where(out["n_ok"] == out["n_runs"], "ok",
                             np.where(out["n_ok"] > 0, "partial", idx.map(worst)))
    return out


def pb_exclusion_effects(df: pd.DataFrame, excluded: list[int], syms: list[str]) -> pd.DataFrame | None:
    """Effects without the excluded rows and with them imputed at the lowest/highest observed AOR."""
    if not excluded:
        return None
    ok = df[~df["run"].isin(excluded)]
    cols = {"without": ok}
    for name, v in (("if_lowest", ok[RESPONSE].min()), ("if_highest", ok[RESPONSE].max())):
        cols[name] = pd.concat([ok, df[df["run"].isin(excluded)].assign(**{RESPONSE: v})])
    rows = {s: {"factor": s, "key": FACTOR_BY_SYMBOL[s].key} for s in syms}
    for name, d in cols.items():
        y = d[RESPONSE].to_numpy(float)
        for s in syms:
            x = d[s].to_numpy(float)
            rows[s][f"effect_{name}"] = y[x > 0].mean() - y[x < 0].mean()
    return pd.DataFrame(list(rows.values()))


def choose_point(fit, spec: CampaignSpec) -> dict:
    """Solve the fit for the target (curve + chosen point) or, if unreachable, the closest approach."""
    syms = list(fit.factors)
    fl = fit.factor_levels()
    keys = {f.key: s for s, f in fl.items()}
    near = {k: v for k, v in spec.closest_to.items() if k in keys}
    notes = [f"choose.closest_to {k} ignored: not a CCD factor" for k in spec.closest_to if k not in keys]
    solve_for = spec.solve_for if spec.solve_for in syms else None
    try:
        sol = solve_target(fit, spec.target, closest_to=near or None, solve_for=solve_for)
    except InputError as err:
        if "no solution" not in str(err):
            raise
        g = np.array(np.meshgrid(*[np.linspace(-1, 1, 41 if len(syms) < 3 else 17)] * len(syms))).reshape(len(syms), -1).T
        dev = np.abs(fit.predict(g) - spec.target)
        ref = np.array([fl[s].to_coded(near[fl[s].key]) if fl[s].key in near else 0.0 for s in syms])
        dist = ((g - ref) ** 2).sum(axis=1)
        i = int(np.lexsort((dist, np.round(dev, 9)))[0])
        x = g[i]
        pred = float(fit.predict(x[None, :])[0])
        lo, hi = float(fit.predict(g).min()), float(fit.predict(g).max())
        notes.append(f"the fitted surface does not reach {spec.target:g} deg inside the CCD box (it spans "
                     f"{lo:.2f} .. {hi:.2f} deg); verifying at the point of closest approach (model {pred:.2f} deg)")
        return {"reached": False, "coded": dict(zip(syms, map(float, x))),
                "natural": {fl[s].key: float(fl[s].to_natural(v)) for s, v in zip(syms, x)},
                "predicted": pred, "rule": "closest approach of the model to the target (|model - target| least)",
                "curve": None, "notes": notes, "model_range": [lo, hi]}
    p = sol.point.iloc[0]
    coded = {s: float(p[s]) for s in syms}
    return {"reached": True, "coded": coded,
            "natural": {fl[s].key: float(p[fl[s].key]) for s in syms}, "predicted": float(p["predicted"]),
            "rule": sol.rule, "curve": sol.curve, "notes": notes, "solved_for": sol.solved_for,
            "interval": _interval(fit, spec.target, coded, sol.solved_for)}


def _interval(fit, target: float, coded: Mapping[str, float], solve_for: str | None) -> dict | None:
    """:func:`~ricecal.calibrate.target.calibration_interval` of the solved factor, or None
    where the fit cannot give one (no statsmodels model, e.g. a fit rebuilt from a table)."""
    if solve_for is None or getattr(fit, "model", None) is None:
        return None
    return calibration_interval(fit, target, coded, solve_for)


def refit_with_runs(ccd_points: pd.DataFrame, syms: list[str], verified) -> CCDResult:
    """The CCD's quadratic refitted with verification runs as data (the chain's refinement).

    Parameters
    ----------
    ccd_points : pandas.DataFrame
        The CCD's usable points: coded ``syms`` columns, their natural columns and ``aor_deg``.
    syms : list of str
        The CCD's factor symbols (``X5``, ``X6``).
    verified : iterable of (dict, sequence of float)
        Per verification round its chosen point (``coded`` by symbol, ``natural`` by key, as
        :func:`choose_point` gives it) and the AOR of its usable runs, deg: each run is one more
        row of the regression at the round's point, as the CCD's centre replicates are.

    Raises
    ------
    InputError
        If the quadratic cannot be fitted (from :func:`~ricecal.calibrate.analysis.fit_ccd`).
    """
    rows = [ccd_points]
    for chosen, aors in verified:
        rows.append(pd.DataFrame([{**{x: chosen["coded"][x] for x in syms}, **chosen["natural"], RESPONSE: float(a)}
                                  for a in aors]))
    return fit_ccd(pd.concat(rows, ignore_index=True), RESPONSE, factors=syms)


def refinement_rounds(spec: CampaignSpec, first: tuple[dict, dict], refit: Callable[[list], CCDResult],
                      verify: Callable[[dict, int, CCDResult], dict]) -> tuple[list[tuple[dict, dict]], list[str]]:
    """The refinement's rounds after a verification that leaves the campaign unverified
    (``campaign.verification.refine``; :func:`wants_refinement`: a missed mean, or an interval
    that its added seeds could not settle).

    Round k (2, 3, ... up to ``refine + 1``) refits the quadratic with every verification run so
    far, solves it again for the target by ``campaign.choose`` (:func:`choose_point`) and verifies
    the new point (adding seeds as the first round may); the rounds stop when one meets the
    criterion (its interval settled, where seeds may be added), when the refitted surface no
    longer reaches the target inside the CCD box, or after ``refine`` rounds. The chain runs it on
    LIGGGHTS, ``ricecal bench-refine`` on a known response: one loop for both.

    Parameters
    ----------
    spec : CampaignSpec
        The campaign (its ``refine``, ``choose`` and ``target``).
    first : (dict, dict)
        The paper's verification: its chosen point (as :func:`choose_point` gives it) and its
        summary (``aor_deg``: the usable runs' AOR, deg; ``verdict``: from
        :func:`~ricecal.calibrate.verdict.verification_verdict`).
    refit : callable
        ``refit(verified)``: the quadratic refitted with the rounds so far, a list of
        ``(chosen, summary)`` (:func:`refit_with_runs` on their ``aor_deg``).
    verify : callable
        ``verify(chosen, round, fit)``: run and judge one round at ``chosen``, chosen on ``fit``;
        returns its summary (``aor_deg``, ``verdict``).

    Returns
    -------
    verified : list of (dict, dict)
        Every round, the paper's verification first.
    notes : list of str
        What the rounds' choices noted, and why the rounds stopped short of ``refine``.
    """
    verified, notes = [first], []
    for k in range(2, spec.refine + 2):
        fit = refit(verified)
        ch = choose_point(fit, spec)
        notes += [f"round {k}: {n}" for n in ch["notes"]]
        if not ch["reached"]:
            notes.append(f"round {k}: the surface refitted with the verification runs does not reach "
                         f"{spec.target:g} deg inside the CCD box: no further round")
            break
        summ = verify(ch, k, fit)
        verified.append((ch, summ))
        if not wants_refinement(spec, summ):
            break
    return verified, notes


def round_block(spec: CampaignSpec) -> int:
    """How many seeds each verification round holds in the seed list: ``max_replicates`` (the
    round's ``replicates`` and the seeds it may add), or ``replicates`` where none may be added."""
    return max(spec.replicates, spec.max_replicates or spec.replicates)


def added_verification_seeds(spec: CampaignSpec, round_: int = 1) -> list[int]:
    """The seeds verification round ``round_`` may add (``campaign.verification.max_replicates``):
    the rest of its block of :func:`round_block` seeds in ``campaign.verification.seeds`` or the
    primes > 10000, after its ``replicates`` (:func:`verification_seeds`)."""
    m, n = round_block(spec), spec.replicates
    if m <= n:
        return []
    given = spec.ver_seeds[:m * round_] if spec.ver_seeds else None
    return [int(x) for x in verification_design({}, m * round_, given)["seed"].tolist()[m * (round_ - 1) + n:]]


def wants_refinement(spec: CampaignSpec, summ: dict) -> bool:
    """Whether a verification round leaves the campaign unverified, so that a refinement round
    (``campaign.verification.refine``) follows: its mean misses the 3 % criterion, or, where seeds
    may be added (``max_replicates``), its 95 % interval still reaches across an edge of the
    criterion after them (more seeds at this point would not settle it)."""
    if not summ["verdict"]["passed"]:
        return True
    return bool(spec.max_replicates) and not summ.get("settled", True)


def settled(values, target: float, tol_pct: float = 3.0) -> bool:
    """Whether the 95 % interval of the mean of ``values`` lies wholly on one side of each edge of the
    criterion (inside it, or outside it): more seeds would not change the verdict at this level."""
    iv = mean_interval(values)
    if not np.isfinite(iv["ci_half"]):
        return False
    lo, hi = target * (1 - tol_pct / 100), target * (1 + tol_pct / 100)
    return bool((lo <= iv["ci_low"] and iv["ci_high"] <= hi) or iv["ci_high"] < lo or iv["ci_low"] > hi)


def keep_adding(values, spec: CampaignSpec, n_added_left: int) -> bool:
    """Whether a verification round adds its next seeds: its interval is not settled
    (:func:`settled`), seeds are left (``n_added_left``), and the chance that they settle it
    (:func:`~ricecal.calibrate.verdict.settle_chance` at the round's size with all of them) is
    not below ``campaign.verification.futility``."""
    if n_added_left <= 0 or settled(values, spec.target):
        return False
    n = int(np.isfinite(np.asarray(values, dtype=float)).sum())
    chance = settle_chance(values, spec.target, n + n_added_left)
    return not (spec.futility > 0 and np.isfinite(chance) and chance < spec.futility)


def interval_clause(summ: dict) -> str:
    """How a verification round that may add seeds left its 95 % interval, in words: settled, or
    still across an edge (and, where it stopped short of ``max_replicates``, why)."""
    if summ.get("settled"):
        return "lies on one side of each edge of the criterion"
    left, chance = summ.get("seeds_left", 0), summ.get("settle_chance")
    if left and chance is not None:
        pct = "under 1 %" if chance < 0.005 else f"{100 * chance:.0f} %"
        return (f"still reaches across an edge; the {left} seed(s) left would settle it with a chance of "
                f"{pct} given the runs so far (below campaign.verification.futility "
                f"{summ.get('futility', 0):g}), so they were not run")
    return "still reaches across an edge"


def verification_seeds(spec: CampaignSpec, round_: int = 1) -> list[int]:
    """The seeds of verification round ``round_`` (1: the paper's verification, the first
    ``replicates`` of ``campaign.verification.seeds`` or of the primes > 10000; round k the first
    ``replicates`` of the k-th block of :func:`round_block` seeds)."""
    m, n = round_block(spec), spec.replicates
    given = spec.ver_seeds[:m * (round_ - 1) + n] if spec.ver_seeds else None
    return [int(x) for x in verification_design({}, m * (round_ - 1) + n, given)["seed"].tolist()[-n:]]
