"""Adaptive calibration (``campaign.strategy: adaptive`` or ``both``): a sequential design.

The paper's chain spends ~40 simulations (PB, path, CCD, verification) and still leaves a
*curve* of parameter sets that give the target AOR. The adaptive mode asks for a second
measured response (e.g. the funnel's mean discharge rate from the balance) so that the
two targets meet in one point, and spends simulations only where they help:

1. a Latin hypercube of ``initial`` points in the searched box (:func:`ricecal.calibrate.doe.latin_hypercube`);
2. a Gaussian-process surrogate per response (:mod:`ricecal.calibrate.surrogate`);
3. the next point minimises the surrogate misfit
   ``J = sum_i ((mu_i - target_i) / tol_i)^2`` (``tol_i`` = tolerance x target); if that
   point was already simulated (closer than :data:`MIN_DISTANCE` coded units), the next
   point is the unsimulated candidate whose optimistic misfit (each mean moved 2 latent sd
   towards its target) is least, farthest from the simulated ones: exploration where the
   level sets may still cross; with ``replicate`` on (``auto``: when one run's seed scatter
   exceeds the tolerance) the best point is first run again with a new seed, up to
   :data:`MAX_REPLICATES` runs near it (off by default: on a response with seed scatter above
   the tolerance it met the criterion no more often, :mod:`ricecal.calibrate.replication`);
4. it stops searching when the surrogate is confident (``J <= 1``, both latent sd under half
   the tolerance at its best point, and the runs already made there within tolerance) or
   when only the verification budget is left,
   and verifies the surrogate's best point with the verification seeds;
5. a failed verification adds its runs to the data and the search goes on while the budget
   allows. Every simulation counts against ``budget``, verification and jam retries
   included.

Without a second response (a rice with no recorded discharge, as in the paper) one AOR leaves
a curve of answers, and the search looks for the point of that curve that the chain's own rule
picks, ``campaign.choose.closest_to`` (default: the box centre): the point where the
surrogate AOR equals the target that lies nearest the reference in coded units of the listed
factors (:func:`propose_on_curve`). Both strategies then aim at the same point, so their
verified errors and simulation counts compare like with like.

Schema (inside ``campaign:``; ``target_aor_deg``, ``verification`` and ``jam_retry`` are
shared with the chain):

.. code-block:: yaml

    strategy: both                 # chain (default) | adaptive | both (side by side)
    adaptive:
      factors: {friction_rr: [0.45, 0.95], rolling_rr: null}   # null: Table 3 range
      second_response: {key: discharge_rate_g_s, target: 11.2, tolerance_pct: 5}
      tolerance_pct: 3             # AOR, % of the target (the paper's criterion)
      budget: 15                   # simulations, verification included
      initial: 6                   # Latin-hypercube start (default 2k + 2)
      seed: 0                      # start design and surrogate fits
      noise_sd: {aor_deg: 2.1, discharge_rate_g_s: 1.6}   # optional: one run's seed scatter
                                   # (from replicates); fixes the surrogates' noise term
      after_screening: false       # true: the factors were picked from this campaign's PB screening,
                                   # whose runs the comparison then counts for the adaptive search too
      replicate: false             # false | true | auto: a best point already simulated is run again
                                   # with a new seed instead of exploring (auto: one run's scatter > tolerance)
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from ricecal.calibrate.spec import SECOND_RESPONSES, AdaptiveSpec
from ricecal.calibrate.verdict import mean_interval, verification_verdict
from ricecal.calibrate.doe import design_frame, latin_hypercube, verification_design
from ricecal.calibrate.plan import REPLICATE_SEED_OFFSET, verification_seeds
from ricecal.errors import InputError
from ricecal.calibrate.surrogate import fit_gp

log = logging.getLogger(__name__)

RESPONSE = "aor_deg"
#: Coded distance under which a proposal counts as a point already simulated.
MIN_DISTANCE = 0.1
#: Candidates scanned for the next point (a scrambled Sobol set in the coded box).
N_CANDIDATES = 4096
#: The search is confident when the latent sd at its best point is below this share of each
#: tolerance, the misfit J <= 1, and the runs already made there are within tolerance.
CONFIDENT_SD = 0.5
#: Latent sd a proposal's optimistic misfit allows towards each target.
OPTIMISM_SD = 2.0
#: With replication on, the runs a best point may have near it (closer than MIN_DISTANCE)
#: before the search explores instead of running it once more.
MAX_REPLICATES = 3


@dataclass(frozen=True)
class Proposal:
    """What the surrogates say after one refit.

    Attributes
    ----------
    best : numpy.ndarray
        Coded point of least surrogate misfit (the current answer).
    best_pred, best_sd : tuple of float
        Surrogate means and latent sd of (AOR, second response) there; (AOR,) without a second
        response.
    best_misfit : float
        ``J`` at ``best``.
    next : numpy.ndarray
        Coded point to simulate next.
    kind : str
        ``exploit`` (next = best) or ``explore``.
    confident : bool
        ``J <= 1``, both latent sd below :data:`CONFIDENT_SD` x tolerance at ``best``, and the
        runs already simulated there (closer than :data:`MIN_DISTANCE`) within tolerance.
    """

    best: np.ndarray
    best_pred: tuple[float, ...]
    best_sd: tuple[float, ...]
    best_misfit: float
    next: np.ndarray
    kind: str
    confident: bool


def candidates(k: int, seed: int = 0, n: int = N_CANDIDATES) -> np.ndarray:
    """Scrambled Sobol points in the coded box ``[-1, 1]^k`` plus its corners and centre."""
    from scipy.stats import qmc

    pts = 2.0 * qmc.Sobol(d=k, scramble=True, seed=seed).random(n) - 1.0
    corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * k)).reshape(k, -1).T
    return np.vstack([pts, corners, np.zeros((1, k))])


def propose(x: np.ndarray, y: np.ndarray, targets: tuple[float, float], tols: tuple[float, float],
            cands: np.ndarray, names: tuple[str, str] = (RESPONSE, "second"), seed: int = 0,
            noise_sd: tuple[float | None, float | None] = (None, None),
            replicate: bool | str = False) -> tuple[Proposal, list]:
    """Fit one surrogate per response and choose the next point (rules in the module docstring).

    Parameters
    ----------
    x : numpy.ndarray
        Coded points simulated so far, (n, k); repeated points allowed.
    y : numpy.ndarray
        Their responses, (n, 2): AOR (deg) and the second response.
    targets, tols : (float, float)
        Targets and absolute tolerances of the two responses.
    cands : numpy.ndarray
        Candidate coded points (:func:`candidates`).
    noise_sd : (float or None, float or None)
        Known seed scatter of one run of each response (``campaign.adaptive.noise_sd``);
        ``None``: fitted.
    replicate : bool or "auto"
        Run an already simulated best point again instead of exploring (:func:`replicates`).

    Returns
    -------
    (Proposal, list of GPFit)
    """
    x, y = np.atleast_2d(np.asarray(x, float)), np.asarray(y, float)
    fits = [fit_gp(x, y[:, i], names[i], seed, noise_sd[i]) for i in range(2)]
    preds = [f.predict(cands) for f in fits]
    mu = np.stack([p[0] for p in preds], 1)
    sd = np.stack([p[1] for p in preds], 1)
    t, s = np.asarray(targets, float), np.asarray(tols, float)
    j = (((mu - t) / s) ** 2).sum(1)
    i = int(np.argmin(j))
    dist = _distance_to_runs(cands, x)
    confident = _confident(x, y, cands[i], j[i], sd[i], t, s)
    if dist[i] >= MIN_DISTANCE:
        nxt, kind = cands[i], "exploit"
    else:
        opt = ((np.clip(np.abs(mu - t) - OPTIMISM_SD * sd, 0.0, None) / s) ** 2).sum(1)
        nxt, kind = _next_when_simulated(cands[i], x, replicates(replicate, fits, s),
                                         lambda: _explore(cands, dist, opt, -dist))  # ties: farthest from the runs
    prop = Proposal(cands[i].copy(), tuple(map(float, mu[i])), tuple(map(float, sd[i])), float(j[i]),
                    nxt.copy(), kind, confident)
    return prop, fits


def replicates(replicate, fits, tols) -> bool:
    """Whether a best point already simulated is run again (a new seed) rather than explored.

    ``replicate`` is ``campaign.adaptive.replicate``: True, False, or ``"auto"``: when one run's
    seed scatter (the surrogates' noise sd, known or fitted) exceeds the tolerance of any
    response. Such single runs can each miss the answer by more than the tolerance, and a
    surrogate fitted to one run a point takes part of their scatter for structure; a second
    seed where the surrogate places its answer tests that answer where exploring would not.

    Examples
    --------
    >>> from types import SimpleNamespace as F
    >>> replicates("auto", [F(noise_sd=1.3)], [1.0]), replicates("auto", [F(noise_sd=0.7)], [1.0])
    (True, False)
    """
    if replicate == "auto":
        return any(f.noise_sd > t for f, t in zip(fits, np.atleast_1d(tols)))
    return bool(replicate)


def _next_when_simulated(best, x, replicate: bool, explore):
    """``(next, kind)`` when the best point lies within MIN_DISTANCE of a run: ``best`` again
    (``"replicate"``) while it has fewer than MAX_REPLICATES runs near it and replication is on,
    else ``explore()`` (``"explore"``)."""
    near = int(_near(x, best).sum())
    if replicate and near < MAX_REPLICATES:
        return np.asarray(best, float), "replicate"
    return explore(), "explore"


def _distance_to_runs(points: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Coded distance of each of ``points`` to the nearest simulated point of ``x``."""
    return np.sqrt(((np.atleast_2d(points)[:, None, :] - x[None, :, :]) ** 2).sum(-1)).min(1)


def _near(x: np.ndarray, point) -> np.ndarray:
    """Which rows of ``x`` lie closer than :data:`MIN_DISTANCE` (coded) to ``point``."""
    return _distance_to_runs(x, np.atleast_2d(np.asarray(point, float))) < MIN_DISTANCE


def _confident(x: np.ndarray, y: np.ndarray, best: np.ndarray, misfit: float, sd, targets, tols) -> bool:
    """The stop rule of the module docstring: misfit <= 1, every latent sd under :data:`CONFIDENT_SD`
    of its tolerance at ``best``, and the runs already made there (closer than :data:`MIN_DISTANCE`)
    within tolerance of every target."""
    y2 = np.asarray(y, float).reshape(len(x), -1)
    t, s = np.atleast_1d(np.asarray(targets, float)), np.atleast_1d(np.asarray(tols, float))
    near = _near(x, best)
    seen_ok = bool(near.any() and np.all(np.abs(y2[near].mean(0) - t) <= s))
    return bool(misfit <= 1.0 and np.all(np.asarray(sd) <= CONFIDENT_SD * s) and seen_ok)


def _explore(cands: np.ndarray, dist: np.ndarray, optimistic: np.ndarray, tie: np.ndarray) -> np.ndarray:
    """The unsimulated candidate of least optimistic misfit (to 6 decimals), ties broken by ``tie``."""
    free = dist >= MIN_DISTANCE
    if not free.any():
        raise InputError("no unsimulated candidate left in the box; lower MIN_DISTANCE")
    idx = np.flatnonzero(free)
    return cands[idx[np.lexsort((tie[idx], np.round(optimistic[idx], 6)))[0]]]


def propose_on_curve(x: np.ndarray, y: np.ndarray, target: float, tol: float, cands: np.ndarray,
                     ref: np.ndarray, weight: np.ndarray, name: str = RESPONSE, seed: int = 0,
                     noise_sd: float | None = None, replicate: bool | str = False) -> tuple[Proposal, list]:
    """One response: the point of the surrogate's target curve nearest a reference point.

    Parameters
    ----------
    x : numpy.ndarray
        Coded points simulated so far, (n, k).
    y : numpy.ndarray
        Their AOR, deg, (n,) or (n, 1).
    target, tol : float
        Target AOR and its absolute tolerance, deg.
    cands : numpy.ndarray
        Candidate coded points (:func:`candidates`).
    ref, weight : numpy.ndarray
        Coded reference point and per-factor weights of the distance ``sum w (x - ref)^2``
        (``campaign.choose.closest_to``: weight 1 on the named factors, ~0 on the others).
    noise_sd : float or None
        Known seed scatter of one run; ``None``: fitted.
    replicate : bool or "auto"
        Run an already simulated ``best`` again instead of exploring (:func:`replicates`).

    Returns
    -------
    (Proposal, list of GPFit)
        ``best`` is the nearest candidate with ``|mu - target| <= tol / 4``, polished onto the
        curve ``mu = target``; when no candidate reaches the target it is the candidate of least
        ``|mu - target|`` (the target lies outside the box). ``next`` is ``best`` unless that was
        simulated, else (``kind`` ``"replicate"``) ``best`` again when replication is on and it
        has fewer than :data:`MAX_REPLICATES` runs near it, else the unsimulated candidate that
        could lie on the curve (mean within :data:`OPTIMISM_SD` latent sd of the target) nearest
        the reference.
    """
    from scipy import optimize

    x, y = np.atleast_2d(np.asarray(x, float)), np.asarray(y, float).reshape(-1)
    fit = fit_gp(x, y, name, seed, noise_sd)
    mu, sd = fit.predict(cands)
    ref, w = np.asarray(ref, float), np.asarray(weight, float)
    d_ref = (w * (cands - ref) ** 2).sum(1)
    on = np.abs(mu - target) <= tol / 4.0
    if on.any():
        idx = np.flatnonzero(on)
        i = int(idx[np.argmin(d_ref[idx])])
        res = optimize.minimize(lambda z: float((w * (z - ref) ** 2).sum()), cands[i], method="SLSQP",
                                bounds=[(-1.0, 1.0)] * x.shape[1],
                                constraints=[{"type": "eq", "fun": lambda z: float(fit.predict(z[None, :])[0][0])
                                              - target}])
        best = np.clip(res.x, -1.0, 1.0) if res.success else cands[i]
        if abs(float(fit.predict(best[None, :])[0][0]) - target) > tol / 4.0:
            best = cands[i]
    else:
        best = cands[int(np.argmin(np.abs(mu - target)))]
    m_b, s_b = (float(v[0]) for v in fit.predict(best[None, :]))
    j = ((m_b - target) / tol) ** 2
    confident = _confident(x, y, best, j, s_b, target, tol)
    if _distance_to_runs(best, x)[0] >= MIN_DISTANCE:
        nxt, kind = best, "exploit"
    else:
        opt = np.clip(np.abs(mu - target) - OPTIMISM_SD * sd, 0.0, None) / tol
        nxt, kind = _next_when_simulated(best, x, replicates(replicate, [fit], [tol]),
                                         lambda: _explore(cands, _distance_to_runs(cands, x), opt, d_ref))
    prop = Proposal(np.asarray(best, float).copy(), (m_b,), (s_b,), float(j), np.asarray(nxt, float).copy(),
                    kind, confident)
    return prop, [fit]


def reference_point(factors, closest_to: dict) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Coded reference and weights of ``campaign.choose.closest_to`` in a searched box.

    Factors the mapping names get weight 1 at their coded value, the others weight 1e-6 at the
    centre (as the chain's :func:`ricecal.calibrate.target.solve_target`); an empty mapping
    weighs every factor at the centre. Returns ``(ref, weight, notes)``; names outside the box
    are noted and ignored.
    """
    keys = [f.key for f in factors]
    near = {k: v for k, v in (closest_to or {}).items() if k in keys}
    notes = [f"choose.closest_to {k} ignored: not a searched factor" for k in (closest_to or {}) if k not in keys]
    ref = np.array([f.to_coded(float(near[f.key])) if f.key in near else 0.0 for f in factors])
    w = np.array([1.0 if (f.key in near or not near) else 1e-6 for f in factors])
    return ref, w, notes


def _coded_frame(coded: np.ndarray, factors, first_run: int, **front) -> pd.DataFrame:
    df = design_frame(np.atleast_2d(coded), factors, None)
    df["run"] = np.arange(first_run, first_run + len(df))
    for k, v in front.items():
        df[k] = v
    return df


class AdaptiveSearch:
    """Runs one adaptive calibration through a :class:`ricecal.calibrate.chain.Chain`'s batches.

    The chain object is only the batch runner here (run store, jam retries, problem
    list); the stages are ``adaptive`` (search) and ``adaptive_verification``.
    """

    STAGES = ("adaptive", "adaptive_verification")

    def __init__(self, chain, spec: AdaptiveSpec, target: float):
        self.chain, self.spec, self.target = chain, spec, target
        self.factors = spec.factors
        self.keys = [f.key for f in spec.factors]
        self.syms = [f.symbol for f in spec.factors]
        self.two = spec.second is not None
        self.targets = (target, spec.second_target) if self.two else (target,)
        self.tols = ((target * spec.tol_pct / 100.0, spec.second_target * spec.second_tol_pct / 100.0)
                     if self.two else (target * spec.tol_pct / 100.0,))
        self.cols = [RESPONSE, spec.second] if self.two else [RESPONSE]
        self.ref, self.weight, ref_notes = reference_point(self.factors, chain.spec.closest_to)
        self.points: list[pd.DataFrame] = []
        self.runs: list[pd.DataFrame] = []
        self.history: list[dict] = []
        self.notes: list[str] = [] if self.two else ref_notes

    @property
    def sims(self) -> int:
        """Simulations spent so far (the chain's count of these stages: jam retries included)."""
        return sum(self.chain.sims.get(s, 0) for s in self.STAGES)

    # ------------------------------------------------------------ bookkeeping
    def _run(self, df: pd.DataFrame, stage: str, seeds) -> pd.DataFrame:
        points, runs = self.chain.run_points(stage, df, self.keys, seeds, strategy="adaptive")
        runs = runs.assign(stage=stage)
        self.points.append(points.assign(stage=stage))
        self.runs.append(runs)
        return points

    def save_stopped(self) -> None:
        """On a stop mid-search (a batch not in the store yet: ``ricecal report``), save under
        "adaptive" every batch that ran and the batch that stopped (which the chain saved alone,
        so that the earlier batches' runs were missing from ``runs.csv`` and the run counts)."""
        pending = self.chain.stages.get("adaptive")  # set only by the stop of an "adaptive" batch
        pts, runs, summary = list(self.points), list(self.runs), {"stage": "adaptive", "stopped": True}
        if pending is not None:
            pts.append(pending["table"].assign(stage="adaptive"))
            runs.append(pending["runs"].assign(stage="adaptive"))
            summary = {k: v for k, v in pending.items() if k not in ("table", "runs")}
        if runs:
            self.chain._save("adaptive", pd.concat(pts, ignore_index=True), pd.concat(runs, ignore_index=True),
                             summary)

    def _data(self) -> tuple[np.ndarray, np.ndarray]:
        runs = pd.concat(self.runs, ignore_index=True)
        pts = pd.concat(self.points, ignore_index=True)
        ok = runs[(runs["status"] == "ok") & runs[self.cols].notna().all(axis=1)]
        coded = pts.set_index("run")[self.syms]
        x = coded.loc[ok["point"]].to_numpy(float)
        return x, ok[self.cols].to_numpy(float)

    def _propose(self, x: np.ndarray, y: np.ndarray, cands: np.ndarray) -> tuple[Proposal, list]:
        spec = self.spec
        if self.two:
            return propose(x, y, self.targets, self.tols, cands, (RESPONSE, spec.second), spec.seed,
                           (spec.noise_sd_aor, spec.noise_sd_second), spec.replicate)
        return propose_on_curve(x, y[:, 0], self.target, self.tols[0], cands, self.ref, self.weight, RESPONSE,
                                spec.seed, spec.noise_sd_aor, spec.replicate)

    def _seeds(self, n: int) -> list[tuple[int, ...]]:
        return [tuple(self.chain.design.seeds)] * n

    def _replicate_seeds(self, point: np.ndarray) -> list[tuple[int, ...]]:
        """Seeds for one more run at ``point``: the design's plus ``j * REPLICATE_SEED_OFFSET``
        (as the chain seeds a repeated design point) for the least ``j >= 1`` that no run near it
        (closer than MIN_DISTANCE) has used, so that a replicate is another realisation."""
        pts = pd.concat(self.points, ignore_index=True)
        runs = pd.concat(self.runs, ignore_index=True)
        near = pts.loc[_near(pts[self.syms].to_numpy(float), point), "run"]
        used = set(runs.loc[runs["point"].isin(near), "seed"].astype(int))
        j = 1
        while any(s + j * REPLICATE_SEED_OFFSET in used for s in self.chain.design.seeds):
            j += 1
        return [tuple(s + j * REPLICATE_SEED_OFFSET for s in self.chain.design.seeds)]

    # ------------------------------------------------------------ the search
    def run(self) -> dict:
        spec, design = self.spec, self.chain.design
        n_seeds, n_ver = len(design.seeds), self.chain.spec.replicates
        start = latin_hypercube(self.factors, spec.initial, spec.seed)
        start["iteration"], start["kind"] = 0, "start"
        self._run(start, "adaptive", self._seeds(len(start)))
        cands = candidates(len(self.keys), spec.seed)
        next_run, it, verified = len(start) + 1, 0, None
        while True:
            x, y = self._data()
            if len(y) < 3:
                raise InputError(f"adaptive: only {len(y)} of {spec.initial} start runs gave both responses; "
                                 "the surrogates need >= 3 (see the problems table)")
            prop, fits = self._propose(x, y, cands)
            left = spec.budget - self.sims
            rec = {"iteration": it + 1, "n_data": len(y), "sims_so_far": self.sims,
                   "best_coded": prop.best.tolist(), "best_natural": self._natural(prop.best),
                   "best_pred": prop.best_pred, "best_sd": prop.best_sd, "best_misfit": prop.best_misfit,
                   "confident": prop.confident, "fits": [f.to_dict() for f in fits]}
            if prop.confident or left < n_seeds + n_ver:
                rec["decision"] = "verify: " + ("the surrogates are confident" if prop.confident else
                                                f"{left} simulation(s) left, the verification needs {n_ver}")
                self.history.append(rec)
                if left < n_ver:
                    self.notes.append(f"budget exhausted ({self.sims} of {spec.budget} used): no verification "
                                      "of the last estimate")
                    break
                verified = self._verify(prop, next_run)
                next_run += 1
                if verified["success"] or spec.budget - self.sims < n_seeds + n_ver:
                    break
                self.notes.append(f"verification at iteration {it + 1} missed the tolerance; its runs join the "
                                  "data and the search continues")
                it += 1
                continue
            rec["decision"] = f"{prop.kind}: simulate {self._natural(prop.next)}"
            rec["next_coded"] = prop.next.tolist()
            self.history.append(rec)
            it += 1
            df = _coded_frame(prop.next, self.factors, next_run, iteration=it, kind=prop.kind,
                              pred_aor_deg=float(prop.best_pred[0]) if prop.kind == "exploit" else np.nan)
            next_run += 1
            self._run(df, "adaptive", self._replicate_seeds(prop.next) if prop.kind == "replicate" else self._seeds(1))
        return self._summary(verified, fits)

    def _natural(self, coded) -> dict[str, float]:
        return {f.key: float(f.to_natural(c)) for f, c in zip(self.factors, np.asarray(coded, float))}

    def _verify(self, prop: Proposal, run_no: int) -> dict:
        chain = self.chain
        point = self._natural(prop.best)
        seeds = verification_design(point, chain.spec.replicates, verification_seeds(chain.spec),
                                    factors=self.factors)["seed"]
        df = _coded_frame(prop.best, self.factors, run_no, iteration=len(self.history), kind="verification")
        pts = self._run(df, "adaptive_verification", [tuple(int(s) for s in seeds)])  # one point, several seeds
        runs = self.runs[-1]
        ok = runs[runs["status"] == "ok"]
        aor = ok[RESPONSE].astype(float)
        res = {"point": point, "coded": prop.best.tolist(), "predicted": prop.best_pred, "seeds": runs["seed"].tolist(),
               "aor_deg": aor.tolist(), "n_ok": int(len(ok))}
        if self.two:
            res["second"] = ok[self.spec.second].astype(float).tolist()
        if len(ok):
            res.update(mean_aor_deg=float(aor.mean()),
                       rel_error_of_mean_pct=float(abs(aor.mean() - self.target) / self.target * 100),
                       rel_error_pct=(abs(aor - self.target) / self.target * 100).tolist(),
                       interval=mean_interval(aor.to_numpy()),
                       azimuthal=mean_interval(ok["aor_azimuthal_deg"].astype(float).to_numpy()))
            res["max_rel_error_pct"] = float(max(res["rel_error_pct"]))
            res["success"] = bool(res["rel_error_of_mean_pct"] <= self.spec.tol_pct)
            res["verdict"] = adaptive_verdict(aor.to_numpy(), self.target, self.spec.tol_pct, prop.best_pred[0],
                                              prop.best_sd[0], self.spec.noise_sd_aor)
            if self.two:
                sec = np.asarray(res["second"])
                res.update(mean_second=float(sec.mean()),
                           second_rel_error_pct=float(abs(sec.mean() - self.targets[1]) / self.targets[1] * 100))
                res["success"] = bool(res["success"] and res["second_rel_error_pct"] <= self.spec.second_tol_pct)
        else:
            res["success"] = False
        res["table"] = pts
        return res

    def _summary(self, verified: dict | None, fits) -> dict:
        return {"stage": "adaptive", "factors": self.keys,
                "box": {f.key: [f.low, f.high] for f in self.factors},
                "second_response": self.spec.second,
                "second_unit": SECOND_RESPONSES[self.spec.second] if self.two else None,
                "reference": None if self.two else {"coded": self.ref.tolist(), "weight": self.weight.tolist(),
                                                    "closest_to": dict(self.chain.spec.closest_to)},
                "targets": list(self.targets), "tolerances": list(self.tols), "budget": self.spec.budget,
                "simulations": self.sims, "history": self.history, "verification": verified,
                "final_fits": [f.to_dict() for f in fits], "notes": self.notes,
                "points": pd.concat(self.points, ignore_index=True),
                "runs": pd.concat(self.runs, ignore_index=True), "models": fits}


def adaptive_verdict(aor, target: float, tol_pct: float, predicted: float, latent_sd: float,
                     noise_sd: float | None) -> dict:
    """The 3 % criterion on the adaptive verification, in the surrogate's words.

    :func:`~ricecal.calibrate.verdict.verification_verdict`, with a miss of cause ``"model"``
    explained by the search's own data: its points are single runs, so when one run's seed
    scatter exceeds the tolerance the surrogate places its answer from runs that each can miss
    it by more.

    Parameters
    ----------
    aor : array_like
        The verification runs' front AOR, deg.
    target : float
        Physical AOR, deg.
    tol_pct : float
        ``campaign.adaptive.tolerance_pct``, % of ``target``.
    predicted, latent_sd : float
        The surrogate's AOR at the verified point and its latent sd there, deg.
    noise_sd : float or None
        One run's AOR seed scatter, deg (``campaign.adaptive.noise_sd``; None: fitted).

    Returns
    -------
    dict
        As :func:`~ricecal.calibrate.verdict.verification_verdict`.

    Examples
    --------
    >>> v = adaptive_verdict([36.3, 37.0, 36.6], 33.46, 3.0, 33.46, 0.9, 1.3)
    >>> v["cause"], "one run's seed scatter (sd 1.3 deg" in v["sentence"]
    ('model', True)
    """
    tol = target * tol_pct / 100.0
    aor = np.asarray(aor, float)
    aor = aor[np.isfinite(aor)]
    scatter = ""
    if noise_sd is not None and noise_sd > 0 and len(aor) >= 3:
        sd = float(np.std(aor, ddof=1))
        p = float(stats.chi2.sf((len(aor) - 1) * sd ** 2 / noise_sd ** 2, len(aor) - 1))
        if p < SCATTER_ALPHA:
            scatter = (f"the verification runs scatter by sd {sd:.2f} deg, more than the {noise_sd:g} deg the "
                       f"surrogate assumed (campaign.adaptive.noise_sd; chi-square p = {p:.2g}): one run scatters "
                       "more at this point than where that sd was measured, so the single runs the search placed "
                       "its answer by weighed more than they should; ")
    single = (f"each search point is one run, and one run's seed scatter (sd {noise_sd:g} deg, "
              f"campaign.adaptive.noise_sd) is larger than the tolerance (+-{tol:.2f} deg), so the surrogate "
              "places its answer from runs that each can miss it by more than that; "
              if not scatter and noise_sd is not None and noise_sd > tol else "")
    remedy = (scatter + single + "continuing the search with these verification runs in its data (a larger "
              "campaign.adaptive.budget), or the chain's replicated CCD around this point, would close it")
    return verification_verdict(aor, target, float(predicted), reached=abs(float(predicted) - target) <= tol,
                                tol_pct=tol_pct, model=f"the surrogate (latent sd {float(latent_sd):.2f} deg)",
                                box="the searched box", model_remedy=remedy,
                                surface_remedy="a wider searched box (campaign.adaptive.factors) would close it")


#: p below which :func:`adaptive_verdict` says the verification runs scatter more than
#: ``campaign.adaptive.noise_sd`` (one-sided chi-square test of their variance).
SCATTER_ALPHA = 0.05


CHAIN_STAGES = ("screening", "steepest_ascent", "ccd", "verification")


#: A missed verification's ``cause`` (:func:`~ricecal.calibrate.verdict.verification_verdict`) in a table cell.
CAUSE_WORDS = {"surface": "the surface does not reach the target",
               "scatter": "the target within the runs' scatter",
               "model": "the model off there by more than the scatter"}


def _verdict_cell(verdict: dict | None) -> str:
    """``met`` or ``missed by 6.12 points: the model off there ...``: the 3 % criterion on the mean,
    for a table cell."""
    if not verdict:
        return ""
    if verdict["passed"]:
        return "met"
    cause = verdict.get("cause")
    return f"missed by {verdict['over_pct']:.2f} points" + (f": {CAUSE_WORDS.get(cause, cause)}" if cause else "")


def compare_strategies(stages: dict, sims: dict[str, int], target: float, spec: AdaptiveSpec | None) -> pd.DataFrame:
    """One row per strategy that ran: simulations, verified point, AOR and second-response errors.

    Parameters
    ----------
    stages : dict
        ``Chain.stages`` (the chain's ``verification`` and the ``adaptive`` stage).
    sims : dict
        Simulations per stage (``Chain.sims``).
    target : float
        Target AOR, deg.
    spec : AdaptiveSpec or None
        Gives the second response and its target (``None``: AOR columns only).
    """
    rows = []
    sec = spec.second if spec else None

    def row(strategy: str, simulations: int, point: dict, ver: dict, second: dict | None = None) -> dict:
        ci, az = ver.get("interval") or {}, ver.get("azimuthal") or {}
        return {"strategy": strategy, "simulations": simulations,
                "point": ", ".join(f"{k} {x:.4g}" for k, x in point.items()),
                "mean_aor_deg": ver["mean_aor_deg"], "aor_error_of_mean_pct": ver["rel_error_of_mean_pct"],
                "max_replicate_error_pct": ver["max_rel_error_pct"],
                "aor_ci95_low_deg": ci.get("ci_low", np.nan), "aor_ci95_high_deg": ci.get("ci_high", np.nan),
                "aor_azimuthal_mean_deg": az.get("mean", np.nan), **(second or {}),
                "verdict": _verdict_cell(ver.get("verdict"))}

    v = stages.get("verification")
    if v and "mean_aor_deg" in v:
        second = None
        if sec is not None and v.get("runs") is not None and sec in v["runs"]:
            r = v["runs"]
            val = pd.to_numeric(r.loc[r["status"] == "ok", sec], errors="coerce").mean()
            second = {"mean_second": val, "second_error_pct": abs(val - spec.second_target) / spec.second_target * 100}
        rows.append(row("chain (paper)", sum(sims.get(s, 0) for s in CHAIN_STAGES),
                        (stages.get("target") or {}).get("natural", {}), v, second))
    r = stages.get("refinement")
    if r and "mean_aor_deg" in r and r.get("refined_rounds"):   # the chain's refinement rounds after a miss
        rows.append(row(f"chain + refinement ({r['refined_rounds']} round(s))",
                        sum(sims.get(s, 0) for s in (*CHAIN_STAGES, "refinement")),
                        (r.get("chosen") or {}).get("natural", {}), r))
    a = stages.get("adaptive")
    if a and a.get("verification") and a["verification"].get("n_ok"):
        av = a["verification"]
        screened = sims.get("screening", 0) if spec is not None and spec.after_screening else 0
        second = ({"mean_second": av["mean_second"], "second_error_pct": av["second_rel_error_pct"]}
                  if "mean_second" in av else None)
        rows.append(row("adaptive" + (" (after the screening)" if screened else ""), a["simulations"] + screened,
                        av["point"], av, second))
    out = pd.DataFrame(rows)
    if len(out):
        out.insert(4, "target_aor_deg", target)
    return out
