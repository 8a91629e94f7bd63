"""The paper's calibration chain as one campaign, stage by stage (``ricecal run CAMPAIGN.yaml``).

Plackett-Burman screening -> significant factors -> steepest ascent -> bracket -> central
composite design on the bracket -> quadratic fit + ANOVA -> solve for the target AOR ->
verification replicates with other seeds -> relative errors (Eq. 6). Each stage is one
batch through :func:`ricecal.sim.runner.run_batch` and the run store, so a rerun skips every
finished run and continues where it stopped (the analyses are deterministic, so the same
results lead to the same next stage). Each stage writes ``<output>/<folder>/<stage>.csv``
(one row per design point: coded and natural columns, mean AOR over seeds, status counts),
``<stage>_runs.csv`` (one row per run) and ``<stage>.json``; at the end ``report.html``
(:mod:`ricecal.calibrate.report`) with PNG figures next to it. The folder is ``campaign``
unless ``campaign.folder`` names another (two campaign files sharing one run store).

Schema: a normal design (``sample``, ``rig``, ``fill_mass_g``, ``factors``, ``contact``,
``simulation``, ``jam``, ``seeds``, ``output``) plus ``campaign:``. The design's
``factors:`` are the *base* values: every factor that a stage does not vary is held there
(the Table 3 means unless the design overrides them). ``seeds`` are the seeds of every
design point; the stage response is the mean AOR over them.

.. code-block:: yaml

    campaign:
      target_aor_deg: 32.38            # required: the physical AOR, deg
      response: aor_deg                # aor_deg (front silhouette, as one photo; default) or
                                       #   aor_azimuthal_deg (azimuth-averaged: ~4x less seed scatter
                                       #   on a 1000-grain pile, measured)
      strategy: chain                  # chain | adaptive | both (ricecal.calibrate.adaptive; side by side)
      screening:
        runs: 20                       # PB run count, multiple of 4 > factors + 1 (default 20)
        generator: cyclic              # cyclic (Plackett & Burman 1946, Minitab, Table 4) or pyDOE3
        factors: [X5, X6, X8, X9]      # screened factors (default: all nine)
        ranges: {X5: [0.45, 0.95]}     # natural -1/+1 levels (default Table 3)
        alpha: 0.05                    # rule: factors with p < alpha ...
        top_k: 2                       # ... or instead the k largest |effect|
        min_factors: 2                 # the CCD needs >= 2: add the largest |effect| (stated)
        max_factors: 3                 # keep at most the largest 3
        significant: [X5, X6]          # or fix the factors (the PB is still run and reported)
      steepest_ascent:
        steps: 6                       # path points, >= 3 (default 6)
        start: {friction_rr: 0.45, rolling_rr: 0.0}   # natural start (default: low end of the
        step: {friction_rr: 0.05, rolling_rr: 0.015}  #   range, high end for a negative step)
        base_factor: X6                # derived path (no step given): base factor (largest |effect|)
        base_step: 0.015               #   and its step (default its range / (steps - 1))
        extend: 6                      # continue the path (2 steps at a time, up to 6) while its end
                                       #   is the closest to the target (0: the paper's fixed path)
        centre: least_error            # the CCD's centre step: least relative error (the paper's), or
                                       #   monotone: nearest where a monotone fit of the path crosses
      ccd: {alpha: 0.5, center: 5, face: circumscribed}   # default: the paper's Table 8 layout
      choose: {closest_to: {friction_rr: 0.5}, solve_for: X6}   # default: closest to the centre
      verification: {replicates: 3, seeds: [10007, 10009, 10037]} # primes > 10000 (default these)
      jam_retry: {max_taps: 10}        # rerun a jammed run with more taps (false: no retry)
      retry_failed: false              # rerun runs recorded as failed/timeout
      retry_unstable: true             # run a blow-up once more at half its time step (default)
      folder: campaign                 # <output>/<folder>: tables, figures, report (default campaign)

Rules stated in the report: selected factors move along the path; a factor named in
``step`` but not selected is held at its base value; a selected factor the path does not
name gets the steepest-ascent step from its PB effect relative to the named base factor
(step_i = step_b * (e_i / e_b) * (h_i / h_b), h = half range). The CCD -1/+1 levels are the
path steps either side of the least relative error (:func:`ricecal.calibrate.analysis.steepest_ascent_bracket`),
or with ``centre: monotone`` either side of the step nearest where the monotone (isotonic) fit of
the path's AOR crosses the target: with one run a step and a seed scatter near the AOR's rise per
step, the least-error step is often a neighbour of the right one, and the fit pools the runs.
When the centre lies at the path's end, the path is continued, two steps at a time, up to
``extend`` steps and never outside a factor's physical range, so the CCD is not built on a
path that stops short of the target (Box and Wilson's rule: follow the path while the response
improves); a path that leaves the screening ranges (Table 3) says so.
A jammed run is rerun with ``jam_retry.max_taps`` taps, a run that blew up (status failed) once at
half its time step (``retry_unstable``; the retry is its own state point); a run that stays jammed, fails or
times out is excluded from the analysis, listed in the report, and the effect of excluding
it is stated (PB: refit on the remaining runs, loss of orthogonality, and the effects if the
run had given the lowest/highest observed AOR). If the response surface does not reach the
target inside the CCD box, the chain verifies at the point of closest approach and says so.
A factor set that LIGGGHTS would refuse outright (Young's modulus below 5 MPa without
``soft_particles yes`` in the deck: Table 3's shear modulus of 1 MPa) is a ConfigError before
any run of the stage. Exit code 0: the chain finished; 3: it stopped (report written).
"""

from __future__ import annotations

import logging
import os
from dataclasses import replace
from pathlib import Path
from collections.abc import Mapping
from typing import Callable

import numpy as np
import pandas as pd

from ricecal.calibrate.analysis import (analyze_pb, fit_ccd, monotone_centre, relative_error,
                                       steepest_ascent_bracket)
from ricecal.calibrate.verdict import mean_interval, settle_chance, verification_verdict
from ricecal.calibrate.spec import (ADD_REPLICATES, SECOND_RESPONSES, CampaignSpec, check_engine_limits,
                            parse_campaign)
from ricecal.model.design import Design, with_runs
from ricecal.calibrate.doe import (PAPER_FACTORS, central_composite, plackett_burman, steepest_ascent,
                                  verification_design)
from ricecal.errors import CampaignStop, ConfigError, InputError
from ricecal.model.factors import FACTOR_BY_KEY, FACTOR_BY_SYMBOL, Factors
from ricecal.model.numbers import canonical_number
from ricecal.sim.launcher import Liggghts
from ricecal.sim.runner import RunRecord, lacks, prepare_all, run_batch
from ricecal.sim.statepoint import smaller_step, statepoints
from ricecal.fileio import atomic_write, jsonable, write_json
from ricecal.sim.store import RunStore
from ricecal.calibrate.joint import RESPONSE_WORDS, joint_solve, surfaces, target_verdicts
from ricecal.calibrate.truth import truth_beside
from ricecal.calibrate.plan import (OBSERVABLES, RESPONSE_STAGES, response_source, response_value, REPLICATE_SEED_OFFSET, RESPONSE, STAGE_WORDS, STAGES, aggregate,
                                   ascent_plan, ccd_levels, choose_point, extension, extension_limit, refinement_rounds,
                                   refit_with_runs, verification_seeds, added_verification_seeds, settled, keep_adding, interval_clause,
                                   wants_refinement,
                                   path_outside, pb_exclusion_effects, row_seeds, select_factors)

log = logging.getLogger(__name__)


# ---------------------------------------------------------------- the chain (engine)
class Chain:
    """Runs the stages of one campaign; ``self.stages`` collects what the report shows."""

    def __init__(self, design: Design, spec: CampaignSpec, engine: Liggghts, workers: int,
                 timeout_s: float | None, progress: bool, stored_only: bool = False, out: Path | None = None,
                 front_fallback: bool = False, truth: Mapping[str, float] | None = None):
        self.design, self.spec, self.engine, self.workers = design, spec, engine, workers
        #: A concealed truth's factors (``ricecal report --truth``): set beside the answer once it is
        #: solved (:mod:`ricecal.calibrate.truth`); no stage uses it.
        self.truth = dict(truth) if truth is not None else None
        self.timeout_s, self.progress, self.stored_only = timeout_s, progress, stored_only
        #: With ``stored_only``: count a run recorded before the response existed with its front view in
        #: every stage (``ricecal compare-responses``), not as a run still to be made.
        self.front_fallback = front_fallback
        self.store = RunStore(design.output_dir)
        self.out = Path(out) if out is not None else design.output_dir / spec.folder
        #: Where rendering puts the rig's meshes (``<output>/meshes``); ``ricecal status`` renders elsewhere.
        self.mesh_root = design.output_dir
        self.base = design.factors
        self.stages: dict[str, dict] = {}
        self._problems: dict[str, list[dict]] = {}  # per stage: its jammed, failed, retried runs
        self._seen: dict[str, bool] = {}             # hash -> reused from the store (first time seen)
        self.sims: dict[str, int] = {}  # simulations a stage added to its strategy, jam and dt retries included
        self._charged: dict[str, set[str]] = {}  # strategy -> hashes it has been charged for

    @property
    def problems(self) -> list[dict]:
        """Jammed, failed and retried runs of every stage, in stage order."""
        return [p for stage in self._problems.values() for p in stage]

    @property
    def counts(self) -> dict[str, int]:
        """Distinct runs made in this call and reused from the store (a path rerun counts once)."""
        reused = sum(self._seen.values())
        return {"run_now": len(self._seen) - reused, "reused": reused}

    def _batch(self, sps, what: str = "", stage: str = "") -> list:
        """Run (or, ``stored_only``, look up) a batch; ``what`` names it on the progress bar. The stages
        that fit or verify the response (:data:`RESPONSE_STAGES`) need it measured on every run: a
        run recorded before it existed is measured again from its pile, or run again."""
        preps = prepare_all(sps, self.mesh_root, getattr(self.engine, "processors", None))
        require = (self.spec.response,) if (stage in RESPONSE_STAGES and self.spec.response != "aor_deg"
                                            and not (self.stored_only and self.front_fallback)) else ()
        uniq = list({p.hash: p for p in preps}.values())
        if self.stored_only:
            recs = self._stored(uniq, require)
        else:
            recs = run_batch(uniq, self.store, self.engine, self.workers, self.timeout_s, self.design.post.window,
                             self.spec.retry_failed, self.progress,
                             label=f"ricecal run: {what}" if what else "ricecal run", views=self.design.post.views,
                             require=require)
        busy = [r for r in recs if r.busy]
        if busy:
            raise CampaignStop(f"{len(busy)} run(s) are being run by another process (e.g. {busy[0].run_dir}); "
                               "rerun this campaign when they have finished")
        for r in recs:
            if r.result is not None or not self.stored_only:
                self._seen.setdefault(r.prepared.hash, bool(r.skipped))
        by = {r.prepared.hash: r for r in recs}
        return [by[p.hash] for p in preps]

    def _stored(self, preps, require: tuple[str, ...] = ()) -> list:
        """The stored records of ``preps`` (``ricecal report``, ``ricecal status``); a run not made yet has
        result None, and so has one that lacks a ``require`` field (recorded before the response existed:
        ``ricecal run`` measures it again from its pile, or runs it again)."""
        out = []
        for p in preps:
            res = self.store.load_result(p.hash)
            if res is not None and lacks(res, require):
                res = None
            out.append(RunRecord(p, self.store.run_dir(p.hash), res, skipped=True))
        return out

    def run_points(self, stage: str, df: pd.DataFrame, keys: list[str], seeds: list[tuple[int, ...]],
                   strategy: str = "chain", so_far: tuple[pd.DataFrame, pd.DataFrame] | None = None):
        """Run every design row x its seeds (one batch, then one batch of jam retries).

        ``so_far``: the stage's design rows and runs of its earlier batches (a verification's added
        seeds), shown with this batch's where the stage stops short of its runs (``ricecal report``,
        ``ricecal status``).

        Adds to the stage's problem list (the adaptive search runs its stage in several batches; a
        continued path first forgets its previous pass, :meth:`_forget`) and charges the stage the
        runs new to ``strategy`` (:meth:`_charge`: "chain", or "adaptive" for the adaptive search)."""
        sps, owner = [], []
        for i, row_seeds_ in enumerate(seeds):
            f = Factors.from_mapping({k: canonical_number(df[k].iloc[i]) for k in keys}, f"campaign.{stage}", self.base)
            check_engine_limits(f, stage, int(df["run"].iloc[i]), self.design.source)
            for sp in statepoints(with_runs(self.design, [f], row_seeds_)):
                sps.append(sp)
                owner.append(int(df["run"].iloc[i]))
        log.info("campaign stage %s: %d design points, %d runs", stage, len(df), len(sps))
        words = STAGE_WORDS.get(stage, stage)
        recs = self._batch(sps, words, stage)
        jammed = [j for j, r in enumerate(recs) if (r.result or {}).get("status") == "jammed"]
        retry = {}
        if jammed and self.spec.jam_retry_taps and self.spec.jam_retry_taps > self.design.jam.max_taps:
            rs = [replace(sps[j], jam=replace(sps[j].jam, max_taps=self.spec.jam_retry_taps)) for j in jammed]
            retry = dict(zip(jammed, self._batch(rs, f"{words}, jam retries", stage)))
        # a blow-up (status failed) is run once more at a smaller time step (its own state point), not dropped
        failed = [j for j, r in enumerate(recs) if (r.result or {}).get("status") == "failed"]
        if failed and self.spec.retry_unstable:
            retry.update(zip(failed, self._batch([smaller_step(sps[j]) for j in failed], f"{words}, time-step retries",
                                                 stage)))
        rows, problems = [], []
        for j, rec in enumerate(recs):
            first = rec.result or {}
            rec = retry.get(j, rec)
            r = rec.result or {}
            rows.append({"point": owner[j], "seed": sps[j].seed, "statepoint_hash": rec.prepared.hash,
                         **sps[j].factors.to_dict(),
                         "status": r.get("status"), RESPONSE: response_value(r, self.spec.response),
                         **({"response_from": response_source(r, self.spec.response)}
                            if self.spec.response != "aor_deg" else {}),
                         "aor_front_deg": r.get("aor_deg"), "aor_left_deg": r.get("aor_left_deg"),
                         "aor_right_deg": r.get("aor_right_deg"), "taps": r.get("taps"),
                         "discharged_fraction": r.get("discharged_fraction"), "wall_time_s": r.get("wall_time_s"),
                         "cpu_time_s": r.get("cpu_time_s"),
                         **{k: r.get(k) for k in OBSERVABLES},
                         "jam_retry": j in retry and first.get("status") == "jammed",
                         "dt_retry": j in retry and first.get("status") == "failed",
                         "dt_fraction": rec.prepared.statepoint.simulation.dt_fraction,
                         "first_status": first.get("status") if j in retry else None,
                         "first_hash": recs[j].prepared.hash if j in retry else None,
                         "first_wall_time_s": first.get("wall_time_s") if j in retry else None,
                         "first_cpu_time_s": first.get("cpu_time_s") if j in retry else None,
                         "error": r.get("error")})
            if (r.get("status") != "ok" or j in retry) and r:  # r empty: not run yet (ricecal report)
                problems.append({"stage": stage, "point": owner[j], "seed": sps[j].seed,
                                 "status": r.get("status"), "taps": r.get("taps"), "run_dir": self._shown(rec.run_dir),
                                 "retried": j in retry, "first_status": first.get("status"),
                                 "dt_fraction": rec.prepared.statepoint.simulation.dt_fraction,
                                 "error": r.get("error") or ""})
        self._problems.setdefault(stage, []).extend(problems)
        runs = pd.DataFrame(rows)
        if self.stored_only and runs["status"].isna().any():  # ricecal report: the stage is not finished
            n = int(runs["status"].isna().sum())
            runs["status"] = runs["status"].fillna("not run yet")
            if so_far is not None:
                df, runs = (pd.concat([so_far[0], df], ignore_index=True),
                            pd.concat([so_far[1], runs], ignore_index=True))
            self._save(stage, aggregate(df, runs), runs, {"stage": stage, "stopped": True, "not_run": n})
            raise CampaignStop(f"{stage}: {n} of {len(runs)} runs are not in the store yet; "
                               f"`ricecal run {self.design.source}` runs them")
        self._charge(stage, strategy, [r.prepared.hash for r in recs] + [r.prepared.hash for r in retry.values()])
        return aggregate(df, runs), runs

    def _charge(self, stage: str, strategy: str, hashes: list[str]) -> None:
        """Count the runs a stage adds to its strategy (the chain, or the adaptive search).

        A run counts once a strategy: a CCD point on a path step, or a continued path's earlier
        steps, cost nothing more. The adaptive search has its own count, so that it is charged a run
        it shares with the chain as a search run alone would be."""
        charged = self._charged.setdefault(strategy, set())
        new = set(hashes) - charged
        charged |= new
        self.sims[stage] = self.sims.get(stage, 0) + len(new)

    def _forget(self, stage: str) -> None:
        """Drop a stage's problem list (before a pass that runs all of it again)."""
        self._problems.pop(stage, None)

    def _shown(self, run_dir: Path) -> str:
        """A run directory as the report shows it: relative to the design file's folder, as the
        design's ``output:`` is written (an absolute path would name the machine that ran it)."""
        if self.design.source:
            try:
                return os.path.relpath(Path(run_dir).resolve(), Path(self.design.source).resolve().parent)
            except ValueError:  # another drive (Windows)
                pass
        return str(run_dir)

    def _save(self, stage: str, table: pd.DataFrame, runs: pd.DataFrame | None, summary: dict) -> None:
        atomic_write(self.out / f"{stage}.csv", table.to_csv(index=False))
        if runs is not None:
            atomic_write(self.out / f"{stage}_runs.csv", runs.to_csv(index=False))
        write_json(self.out / f"{stage}.json", jsonable(summary))
        self.stages[stage] = {**summary, "table": table, "runs": runs}

    def _usable(self, stage: str, points: pd.DataFrame, need: int, what: str) -> tuple[pd.DataFrame, list[int]]:
        ok = points[points["n_ok"] > 0]
        excluded = points.loc[points["n_ok"] == 0, "run"].astype(int).tolist()
        if len(ok) < need:
            self._save(stage, points, None, {"stage": stage, "stopped": True})
            raise CampaignStop(f"{stage}: only {len(ok)} of {len(points)} design points gave an AOR "
                               f"(excluded: runs {excluded}); {what} needs {need}")
        return ok, excluded

    def screening(self) -> tuple[list[str], pd.DataFrame]:
        spec = self.spec
        syms, keys = [f.symbol for f in spec.screen], [f.key for f in spec.screen]
        df = plackett_burman(spec.screen, spec.pb_runs, spec.pb_generator)
        points, runs = self.run_points("screening", df, keys, row_seeds(df, syms, self.design.seeds))
        ok, excluded = self._usable("screening", points, len(syms) + 2, "a main-effects model")
        pb = analyze_pb(ok, RESPONSE, factors=syms)
        selected, rule, notes = select_factors(pb.table, spec)
        sens = pb_exclusion_effects(points, excluded, syms)
        if excluded:
            xc = np.corrcoef(ok[syms].to_numpy(float).T)
            notes.append(f"PB runs {excluded} gave no AOR and are excluded: the effects are refitted on "
                         f"{len(ok)} of {len(points)} runs (residual df {pb.df_resid}, was "
                         f"{len(points) - len(syms) - 1}); the design is no longer orthogonal (largest |r| "
                         f"between factor columns {np.abs(xc - np.eye(len(syms))).max():.2f}). The table "
                         "'effects if the excluded runs had given the lowest/highest observed AOR' bounds their influence.")
        summary = {"stage": "screening", "factors": [f.key for f in spec.screen],
                   "levels": {f.key: [f.low, f.high] for f in spec.screen}, "generator": spec.pb_generator,
                   "n_points": len(points), "excluded_runs": excluded, "pb": pb.to_dict(), "selected": selected,
                   "rule": rule, "notes": notes, "held": {k: v for k, v in self.base.to_dict().items() if k not in keys},
                   "exclusion_effects": sens}
        self._save("screening", points, runs, summary)
        self.stages["screening"].update(pb=pb, sensitivity=sens)
        atomic_write(self.out / "screening_effects.csv", pb.table.to_csv(index=False))
        return selected, pb.table

    def ascent(self, selected: list[str], effects_table: pd.DataFrame):
        spec = self.spec
        effects = {FACTOR_BY_SYMBOL[r.factor].key: float(r.effect) for r in effects_table.itertuples()}
        screen = {f.key: (f.low, f.high) for f in spec.screen}
        start, step, notes = ascent_plan(spec, selected, effects, screen)
        fs = tuple(f.with_levels(*screen[f.key]) if f.key in screen else f for f in PAPER_FACTORS)
        held = {k: v for k, v in self.base.to_dict().items() if k not in selected}
        syms = [FACTOR_BY_KEY[k].symbol for k in selected]
        n = spec.steps
        while True:  # the path, continued two steps at a time while its end is the closest to the target
            self._forget("steepest_ascent")  # each pass reruns (reuses) the steps before it
            df = steepest_ascent(start, step, n, fs, base=held)
            points, runs = self.run_points("steepest_ascent", df, selected, row_seeds(df, syms, self.design.seeds))
            ok, excluded = self._usable("steepest_ascent", points, 2, "the bracket")
            pinned = spec.centre if isinstance(spec.centre, int) else None
            br = steepest_ascent_bracket(ok, spec.target, RESPONSE, factors=selected,
                                         rule="monotone" if pinned else spec.centre, centre_step=pinned)
            more = extension(start, step, n, spec)
            if br.bracketed or br.best_step != n or not more:
                break
            n = more
        ext = n - spec.steps
        if ext:
            notes.append(f"extended by {ext} step(s) beyond the planned {spec.steps} "
                         f"(campaign.steepest_ascent.extend {spec.extend}): the path's end was the closest "
                         "to the target")
        notes += path_outside(start, step, n, screen)
        if isinstance(spec.centre, int):
            where = (f"crosses {spec.target:g} deg at step {br.crossing:.2f}" if br.crossing is not None else
                     f"does not cross {spec.target:g} deg on the path")
            notes.append(f"CCD centred on step {spec.centre}, pinned by campaign.steepest_ascent.centre; on this "
                         f"path the monotone fit of the AOR {where}, and the step of least relative error is "
                         f"step {br.least_error_step}")
        elif spec.centre == "monotone":
            where = (f"crosses {spec.target:g} deg at step {br.crossing:.2f}" if br.crossing is not None else
                     f"does not cross {spec.target:g} deg on the path")
            notes.append(f"CCD centred on step {br.best_step} (campaign.steepest_ascent.centre monotone): the "
                         f"monotone fit of the path's AOR {where}; the step of least relative error is step "
                         f"{br.least_error_step}")
        else:   # the paper's rule: say where the pooled path would put the CCD, before its runs are spent
            at, j = monotone_centre(br.table["step"], br.table[RESPONSE], spec.target)
            other = int(br.table["step"].iloc[j])
            if at is not None and other != br.best_step:
                notes.append(f"the monotone fit of the path's AOR crosses {spec.target:g} deg at step {at:.2f}: "
                             f"campaign.steepest_ascent.centre: monotone would centre the CCD on step {other} "
                             f"instead of {br.best_step}")
        points = points.merge(br.table[["step", "rel_error_pct"]], on="step", how="left")
        if excluded:
            notes.append(f"path steps {excluded} gave no AOR and are left out of the bracket search")
        if not br.bracketed:
            where = "start" if br.best_step == 1 else "end"
            why = ("the target may lie before the path's start" if where == "start" else
                   extension_limit(start, step, n, spec))
            centre = "the least relative error" if spec.centre == "least_error" else "the centre"
            notes.append(f"NOT bracketed: {centre} is at the path {where} (step {br.best_step}); "
                         f"{why}; the CCD uses the two steps at that end")
        levels = ccd_levels(br.levels)
        self._save("steepest_ascent", points, runs, {
            "stage": "steepest_ascent", "moving": selected, "start": start, "step": step, "held": held,
            "planned_steps": spec.steps, "steps": n, "extended_steps": ext,
            "best_step": br.best_step, "low_step": br.low_step, "high_step": br.high_step,
            "centre_rule": f"pinned at step {spec.centre}" if isinstance(spec.centre, int) else br.rule,
            "least_error_step": br.least_error_step, "crossing_step": br.crossing,
            "bracketed": br.bracketed, "ccd_levels": levels, "excluded_runs": excluded, "notes": notes})
        return levels

    def ccd(self, levels: dict):
        spec = self.spec
        df = central_composite(levels, spec.ccd_alpha, spec.ccd_face, spec.ccd_center)
        keys = list(levels)
        for k in keys:
            for v in df[k]:
                try:
                    FACTOR_BY_KEY[k].check(float(v), "campaign.ccd.alpha")
                except ConfigError as err:
                    raise ConfigError("campaign.ccd.alpha", f"the CCD puts {k} at {v:g} (levels {levels[k]}): "
                                      f"{err.problem}; lower alpha or use face: inscribed", self.design.source) from None
        syms = [FACTOR_BY_KEY[k].symbol for k in keys]
        points, runs = self.run_points("ccd", df, keys, row_seeds(df, syms, self.design.seeds))
        ok, excluded = self._usable("ccd", points, 2 + 2 * len(keys) + len(keys) * (len(keys) - 1) // 2,
                                    "a quadratic model")
        notes = []
        try:
            fit = fit_ccd(ok, RESPONSE, factors=syms)
        except InputError as err:
            raise CampaignStop(f"ccd: cannot fit the quadratic model on the {len(ok)} usable points: {err}") from None
        if excluded:
            notes.append(f"CCD runs {excluded} gave no AOR: fitted on {len(ok)} of {len(points)} points")
        an = fit.anova.set_index("source")
        if an.at["Model", "p"] >= 0.05:
            notes.append(f"the quadratic model is not significant (p = {an.at['Model', 'p']:.4f}): the surface is "
                         "not resolved above the run-to-run noise, so the solution for the target is uncertain")
        if "Lack of fit" in an.index and an.at["Lack of fit", "p"] < 0.05:
            notes.append(f"lack of fit is significant (p = {an.at['Lack of fit', 'p']:.4f}): the quadratic "
                         "model does not describe the surface within the noise")
        elif "Lack of fit" not in an.index:
            notes.append("no lack-of-fit test: the design has no replicated points (pure error); add centre points")
        if not fit.r_squared_pred > 0.5:
            notes.append(f"predicted R^2 (PRESS) is {fit.r_squared_pred:.2f}: the model predicts left-out points poorly")
        self._save("ccd", points, runs, {"stage": "ccd", "levels": levels, "alpha": df.attrs.get("alpha"),
                                         "fit": fit.to_dict(), "excluded_runs": excluded, "notes": notes})
        atomic_write(self.out / "ccd_anova.csv", fit.anova.to_csv(index=False))
        self.stages["ccd"]["fit"] = fit
        return fit

    def target(self, fit) -> dict:
        if self.spec.joint:
            return self._joint_target(fit)
        ch = choose_point(fit, self.spec)
        curve = ch.pop("curve")
        if self.truth is not None:
            ch["truth"] = truth_beside(self.truth, fit, self.spec, ch, self.base.to_dict())
        table = curve if curve is not None else pd.DataFrame([{**ch["coded"], **ch["natural"],
                                                               "predicted": ch["predicted"]}])
        self._save("target", table, None, {"stage": "target", "target_aor_deg": self.spec.target, **ch})
        return ch

    def _target_column(self, response: str) -> str:
        """The CCD points' column holding ``response`` (the campaign's AOR is in :data:`RESPONSE`)."""
        if response == self.spec.response:
            return RESPONSE
        return "aor_front_deg" if response == "aor_deg" else response

    def _joint_target(self, fit) -> dict:
        """Several targets: one surface per target on the CCD runs, solved jointly (:func:`joint_solve`)."""
        spec = self.spec
        ccd = self.stages["ccd"]
        ok = ccd["table"][ccd["table"]["n_ok"] > 0]
        syms = list(fit.factors)
        cols = {t.response: self._target_column(t.response) for t in spec.targets}
        try:
            fits = {t.response: (fit if cols[t.response] == RESPONSE else
                                 surfaces(ok.rename(columns={cols[t.response]: t.response}), syms, [t.response])
                                 [t.response]) for t in spec.targets}
        except InputError as err:
            raise CampaignStop(f"target: cannot fit the surface of every target on the CCD runs: {err}") from None
        sol = joint_solve(fits, spec.targets)
        notes = []
        off = [t for t in spec.targets if abs(sol.predicted[t.response]["z"]) > 1.96]
        if off:
            notes.append("the targets cannot all be met at one point of the CCD box: at the joint solution "
                         + ", ".join(f"{RESPONSE_WORDS[t.response]} is {sol.predicted[t.response]['z']:+.1f} "
                                     "standard uncertainties off" for t in off))
        for t in spec.targets:
            f = fits[t.response]
            if cols[t.response] != RESPONSE and f.anova.set_index("source").at["Model", "p"] >= 0.05:
                notes.append(f"the {RESPONSE_WORDS[t.response]} surface is not significant (p = "
                             f"{f.anova.set_index('source').at['Model', 'p']:.3f}): these runs do not resolve how "
                             "the factors move it, so it narrows the answer little")
        ch = {"reached": not off, "coded": sol.coded, "natural": sol.natural,
              "predicted": sol.predicted[spec.response]["mean"],
              "rule": f"joint: least chi-square of {len(spec.targets)} targets, each weighted by its uncertainty "
                      "and its surface's", "notes": notes, "joint": sol.to_dict(),
              "surfaces": {r: {"r_squared": f.r_squared, "equation": f.equation(),
                               "model_p": float(f.anova.set_index("source").at["Model", "p"])}
                           for r, f in fits.items()}}
        if self.truth is not None:
            ch["truth"] = truth_beside(self.truth, fit, spec, ch, self.base.to_dict(), joint=sol)
        region = sol.grid[sol.grid["inside"]].drop(columns="inside")
        fl = fit.factor_levels()
        for sym in syms:
            region[fl[sym].key] = fl[sym].to_natural(region[sym]) + 0.0
        self._save("target", region.reset_index(drop=True), None,
                   {"stage": "target", "target_aor_deg": spec.target, **ch})
        self.stages["target"]["fits"] = fits
        self.stages["target"]["region"] = sol.grid
        return ch

    def verification(self, chosen: dict) -> dict:
        """The paper's verification: replicates at the chosen point, on seeds no stage used."""
        points, runs, summ = self._verify(chosen, 1, "verification")
        self._save("verification", points, runs, summ)
        return summ

    def _refuse_stage_seeds(self, seeds) -> None:
        """ConfigError if a verification seed is also one a stage uses (its replicates' offsets included)."""
        clash = {int(x) for x in seeds} & {int(s) + REPLICATE_SEED_OFFSET * j for s in self.design.seeds
                                            for j in range(10)}
        if clash:
            raise ConfigError("campaign.verification.seeds", f"{sorted(clash)} are also stage seeds; "
                              "verification needs other seeds", self.design.source)

    def _verify(self, chosen: dict, round_: int, stage: str) -> tuple[pd.DataFrame, pd.DataFrame, dict]:
        """Run and judge the replicates of one verification round (round 1: the paper's verification;
        round k: the next ``replicates`` seeds of ``campaign.verification.seeds``)."""
        spec = self.spec
        point = {**self.base.to_dict(), **chosen["natural"]}
        df = verification_design(point, spec.replicates, verification_seeds(spec, round_))
        self._refuse_stage_seeds(df["seed"])
        keys = [f.key for f in PAPER_FACTORS]
        points, runs = self.run_points(stage, df, keys, [(int(s),) for s in df["seed"]])
        ok, excluded = self._usable(stage, points, 1, "a verification error")
        extra, added = added_verification_seeds(spec, round_), []
        self._refuse_stage_seeds(extra)
        while keep_adding(ok[RESPONSE], spec, len(extra)):
            # the interval straddles an edge of the criterion: more seeds (campaign.verification.max_replicates)
            take, extra = extra[:ADD_REPLICATES], extra[ADD_REPLICATES:]
            full = verification_design(point, len(df) + len(take), [*map(int, df["seed"]), *take])
            more = full.iloc[len(df):].reset_index(drop=True)
            p2, r2 = self.run_points(stage, more, keys, [(int(s),) for s in more["seed"]], so_far=(df, runs))
            points, runs = pd.concat([points, p2], ignore_index=True), pd.concat([runs, r2], ignore_index=True)
            df, added = full, [*added, *take]
            ok, excluded = self._usable(stage, points, 1, "a verification error")
        points["rel_error_pct"] = relative_error(points[RESPONSE], spec.target) * 100
        chance = settle_chance(ok[RESPONSE], spec.target, len(ok) + len(extra))
        rel = ok[RESPONSE].map(lambda b: relative_error(b, spec.target) * 100)
        summ = {"stage": stage, **({"round": round_, "coded": dict(chosen.get("coded") or {})} if round_ > 1 else {}),
                "point": point, "seeds": df["seed"].tolist(),
                "aor_deg": ok[RESPONSE].tolist(), "mean_aor_deg": float(ok[RESPONSE].mean()),
                "rel_error_pct": rel.tolist(), "max_rel_error_pct": float(rel.max()),
                "mean_rel_error_pct": float(rel.mean()),
                "rel_error_of_mean_pct": float(relative_error(ok[RESPONSE].mean(), spec.target) * 100),
                "predicted_aor_deg": chosen["predicted"], "target_reached": chosen["reached"],
                "interval": mean_interval(ok[RESPONSE]),
                "front": mean_interval(runs.loc[runs["status"] == "ok", "aor_front_deg"]),
                "azimuthal": mean_interval(runs.loc[runs["status"] == "ok", "aor_azimuthal_deg"]),
                "excluded_runs": excluded,
                **({"seeds_added": added, "max_replicates": spec.max_replicates,
                    "settled": settled(ok[RESPONSE], spec.target), "futility": spec.futility,
                    "settle_chance": float(chance) if np.isfinite(chance) else None,
                    "seeds_left": len(extra)} if spec.max_replicates else {}),
                "verdict": verification_verdict(ok[RESPONSE], spec.target, chosen["predicted"], chosen["reached"]),
                "notes": [f"replicates {excluded} gave no AOR"] if excluded else []}
        if spec.joint:   # every target: the verification runs' mean against the lab's value, within both uncertainties
            summ["targets"] = target_verdicts(spec.targets, runs[runs["status"] == "ok"].rename(
                columns={"aor_deg": spec.response} if spec.response != "aor_deg" else {}))
            summ["targets_met"] = all(t["met"] for t in summ["targets"])
        if spec.response != "aor_deg":  # the paper's criterion, on the front photograph, beside the response's
            front = runs.loc[runs["status"] == "ok", "aor_front_deg"].astype(float)
            summ["front_verdict"] = verification_verdict(front, spec.target, chosen["predicted"], chosen["reached"])
            summ["response"] = spec.response
        return points, runs, summ

    def refit(self, verified: list[tuple[dict, dict]]):
        """The CCD's quadratic refitted with the verification runs made so far as data.

        ``verified`` holds ``(chosen, summary)`` per round: each usable replicate is one more row
        of the regression at its round's coded point (as the CCD's centre replicates are).
        """
        ccd = self.stages["ccd"]
        table = ccd["table"]
        try:
            return refit_with_runs(table[table["n_ok"] > 0], list(ccd["fit"].factors),
                                   [(chosen, summ["aor_deg"]) for chosen, summ in verified])
        except InputError as err:
            raise CampaignStop(f"refinement: cannot refit the quadratic with the verification runs: {err}") from None

    def refinement(self, chosen: dict, ver: dict) -> dict:
        """Rounds after a verification that leaves the campaign unverified (``campaign.verification.refine``,
        beyond the paper): its mean missed the criterion, or its interval could not be settled by the
        seeds it may add (:func:`~ricecal.calibrate.plan.wants_refinement`; ``because`` says which).

        The rounds of :func:`~ricecal.calibrate.plan.refinement_rounds`: each refits the quadratic
        with every verification run so far (:meth:`refit`), solves it again for the target by
        ``campaign.choose`` and verifies the new point on the next seeds (:meth:`_verify`). The
        summary is the last round's, with every round (the paper's verification first) in ``rounds``.
        """
        tables, runs_all = [], []

        def verify(ch: dict, k: int, fit) -> dict:
            try:
                points, runs, summ = self._verify(ch, k, "refinement")
            except CampaignStop:
                if (self.stages.get("refinement") or {}).get("stopped"):
                    self.stages["refinement"]["round"] = k     # which round is under way (ricecal status)
                raise
            summ["refit"] = {"n_rows": int(fit.n_runs), "r_squared": float(fit.r_squared), "equation": fit.equation(),
                             "rule": ch["rule"]}
            summ["chosen"] = {"natural": dict(ch["natural"]), "solved_for": ch.get("solved_for"), "rule": ch["rule"]}
            tables.append(points.assign(round=k))
            runs_all.append(runs.assign(round=k))
            return summ

        verified, notes = refinement_rounds(self.spec, (chosen, ver), self.refit, verify)
        last = verified[-1][1] if len(verified) > 1 else None
        rounds = [_round_row(c, v) for c, v in verified]
        summary = {**(last or {}), "stage": "refinement", "rounds": rounds, "refined_rounds": len(verified) - 1,
                   "because": "missed" if not ver["verdict"]["passed"] else "unsettled",
                   "notes": (last or {}).get("notes", []) + notes}
        table = pd.concat(tables, ignore_index=True) if tables else pd.DataFrame()
        runs = pd.concat(runs_all, ignore_index=True) if runs_all else None
        self._save("refinement", table, runs, summary)
        return summary


def _round_row(chosen: dict, summ: dict) -> dict:
    """One verification round as the refinement's table of rounds shows it."""
    iv = summ.get("interval") or {}
    return {"round": summ.get("round", 1), **{k: float(v) for k, v in chosen["natural"].items()},
            "predicted_aor_deg": float(chosen["predicted"]), "n": len(summ["aor_deg"]),
            "mean_aor_deg": summ["mean_aor_deg"], "ci_low": iv.get("ci_low"), "ci_high": iv.get("ci_high"),
            "rel_error_of_mean_pct": summ["rel_error_of_mean_pct"], "passed": bool(summ["verdict"]["passed"]),
            "seeds": list(summ["seeds"])}


def _notes(notes) -> str:
    return "".join(f"\n  note: {n}" for n in notes)


def _run_chain(chain: Chain, spec: CampaignSpec, say: Callable[[str], None]) -> None:
    """The paper's chain: screening, steepest ascent, CCD, target, verification; ``say`` tells each stage."""
    selected, effects = chain.screening()
    s = chain.stages["screening"]
    say(f"screening: {s['n_points']} PB runs, selected {', '.join(selected)} (rule: {s['rule']})"
          + _notes(s["notes"]))
    levels = chain.ascent(selected, effects)
    a = chain.stages["steepest_ascent"]
    centre = "least error" if a.get("centre_rule", "least_error") == "least_error" else "CCD centred"
    say(f"steepest ascent: {centre} at step {a['best_step']}; CCD levels "
          + ", ".join(f"{k} {lo:g}..{hi:g}" for k, (lo, hi) in levels.items())
          + ("" if a["bracketed"] else " (NOT bracketed)") + _notes(a["notes"][1:]))
    fit = chain.ccd(levels)
    say(f"ccd: R^2 {fit.r_squared:.4f}, adjusted {fit.r_squared_adj:.4f}; {fit.equation()}"
          + _notes(chain.stages["ccd"]["notes"]))
    chosen = chain.target(fit)
    say(("target: " if chosen["reached"] else "target NOT reached; closest approach: ")
          + ", ".join(f"{k} = {v:.4g}" for k, v in chosen["natural"].items())
          + f" (model {chosen['predicted']:.2f} deg; {chosen['rule']})" + _notes(chosen["notes"]))
    v = chain.verification(chosen)
    say(f"verification: AOR {', '.join(f'{x:.2f}' for x in v['aor_deg'])} deg vs {spec.target:g} deg; "
          f"relative error {', '.join(f'{x:.2f}' for x in v['rel_error_pct'])} % "
          f"(mean {v['mean_rel_error_pct']:.2f} %, max {v['max_rel_error_pct']:.2f} %)"
          f"\n  3 % criterion on the mean: {v['verdict']['sentence']}")
    if v.get("max_replicates"):
        say(f"  {len(v['seeds_added'])} seed(s) added to the {spec.replicates} planned (up to "
            f"{v['max_replicates']}): {len(v['seeds'])} runs; the 95 % interval "
            + interval_clause(v))
    for t in v.get("targets", []):
        said = ("no usable run" if t["mean"] is None else f"{t['mean']:.4g}" + (f" ± {t['se']:.2g}" if t["se"] else ""))
        say(f"  {RESPONSE_WORDS[t['response']]}: {said} {t['unit']} against {t['value']:.4g} ± {t['uncertainty']:.2g}: "
            + ("met" if t["met"] else "NOT met") + (f" (z {t['z']:+.2f})" if t["z"] is not None else ""))
    if spec.refine and wants_refinement(spec, v):    # also at a closest approach: its runs may bring the target in
        r = chain.refinement(chosen, v)
        for row in r["rounds"][1:]:
            say(f"refinement round {row['round']}: " + ", ".join(f"{k} = {row[k]:.4g}" for k in chosen["natural"])
                + f" (model {row['predicted_aor_deg']:.2f} deg): mean AOR {row['mean_aor_deg']:.2f} deg, "
                  f"error of the mean {row['rel_error_of_mean_pct']:.2f} %")
        if r.get("verdict"):
            say(f"  3 % criterion on the mean after {r['refined_rounds']} refinement round(s): {r['verdict']['sentence']}"
                + _notes(r["notes"]))
        else:
            say("refinement: no round run" + _notes(r["notes"]))


def _run_adaptive(chain: Chain, spec: CampaignSpec, say: Callable[[str], None]) -> None:
    """The adaptive calibration (:mod:`ricecal.calibrate.adaptive`) through the chain's batches."""
    from ricecal.calibrate.adaptive import AdaptiveSearch

    search = AdaptiveSearch(chain, spec.adaptive, spec.target)
    try:
        res = search.run()
    except InputError as err:
        raise CampaignStop(str(err)) from None
    except CampaignStop:
        search.save_stopped()
        raise
    pts, runs = res.pop("points"), res.pop("runs")
    models = res.pop("models")
    ver = res.get("verification") or {}
    table = ver.pop("table", None) if ver else None
    chain._save("adaptive", pts, runs, res)
    chain.stages["adaptive"].update(models=models, verification_table=table)
    if ver.get("n_ok"):
        sec = ""
        if spec.adaptive.second:
            sec = (f", {spec.adaptive.second} {ver['mean_second']:.3g} {SECOND_RESPONSES[spec.adaptive.second]} "
                   f"(error {ver['second_rel_error_pct']:.2f} %)")
        say(f"adaptive: {res['simulations']} simulations; verified "
            + ", ".join(f"{k} = {v:.4g}" for k, v in ver["point"].items())
            + f": AOR {ver['mean_aor_deg']:.2f} deg (error of the mean {ver['rel_error_of_mean_pct']:.2f} %)"
            + sec + (f"\n  3 % criterion on the mean: {ver['verdict']['sentence']}" if ver.get("verdict") else "")
            + _notes(res["notes"]))
    else:
        say(f"adaptive: {res['simulations']} simulations; no verified point" + _notes(res["notes"]))


def replay(design: Design, spec: CampaignSpec, out: Path, mesh_root: Path | None = None) -> tuple[Chain, str | None]:
    """The campaign's stages built from the runs already in the store; runs nothing.

    The stage tables go to ``out`` and the rendered meshes to ``mesh_root`` (default
    ``<output>/meshes``). Returns the chain (its ``stages``, ``sims``) and why it stopped (the
    first stage with a run not made yet, or too few usable runs), None when it went to the end.
    """
    chain = Chain(design, spec, None, 1, None, False, stored_only=True, out=out)
    if mesh_root is not None:
        chain.mesh_root = Path(mesh_root)
    try:
        if spec.strategy in ("chain", "both"):
            _run_chain(chain, spec, log.debug)
        if spec.strategy in ("adaptive", "both"):
            _run_adaptive(chain, spec, log.debug)
    except (CampaignStop, ConfigError) as err:
        return chain, str(err)
    return chain, None


#: Files a stage writes besides ``<stage>.csv``, ``<stage>.json`` and ``<stage>_runs.csv``.
STAGE_EXTRAS = {"screening": ("screening_effects.csv",), "ccd": ("ccd_anova.csv",)}
#: The report's figures (:func:`~ricecal.calibrate.report.write_report` writes those its stages have).
FIGURES = ("pareto.png", "steepest_ascent.png", "response_surface.png", "verification.png", "refinement.png",
           "adaptive.png")


def remove_stale_stage_files(out: Path, present, with_comparison: bool = True) -> list[Path]:
    """Delete the tables of stages a report does not have, left in ``out`` by an earlier report.

    A report written into a folder that holds an older one (``ricecal report --out``, the
    committed records) would otherwise keep the tables of a stage that has since been replaced,
    e.g. the adaptive verification's own tables saved while its runs were still going, which the
    finished search reports inside ``adaptive.json``. Only the file names stages write are
    touched.

    Parameters
    ----------
    out : Path
        The report folder.
    present : collection of str, or mapping
        The stages this report has; as a mapping (``Chain.stages``), a stage whose summary says
        ``stopped`` loses its fit's tables too (``ccd_anova.csv``). Figures are always removed:
        the report draws again those its stages have.
    with_comparison : bool
        Whether this report wrote ``strategies.csv``.

    Returns
    -------
    list of Path
        The files removed.
    """
    from ricecal.calibrate.adaptive import AdaptiveSearch

    names = list(FIGURES)      # the report about to be written draws again the figures it has
    for stage in (*STAGES, *AdaptiveSearch.STAGES):
        if stage not in present:
            names += [f"{stage}.csv", f"{stage}.json", f"{stage}_runs.csv", *STAGE_EXTRAS.get(stage, ())]
        elif isinstance(present, Mapping) and (present[stage] or {}).get("stopped"):
            names += list(STAGE_EXTRAS.get(stage, ()))     # a stopped stage has its runs so far, no fit
    if not with_comparison:
        names.append("strategies.csv")
    removed = []
    for name in names:
        f = Path(out) / name
        if f.is_file():
            f.unlink()
            removed.append(f)
    return removed


def run_campaign(design: Design, engine: Liggghts, workers: int, timeout_s: float | None = None,
                 progress: bool = True, say: Callable[[str], None] = log.info,
                 warn: Callable[[str], None] = log.warning, stored_only: bool = False,
                 out: str | Path | None = None, front_fallback: bool = False,
                 truth: Mapping[str, float] | None = None) -> int:
    """Run (or continue) the whole chain of ``design.extra['campaign']``; returns the exit code.

    ``say`` receives a line per stage and the closing summary, ``warn`` a stop or the problem
    count (the CLI prints them to stdout and stderr; by default they are logged).
    ``stored_only`` runs nothing: the stages are built from the runs already in the store and
    the report stops at the first stage with a run missing (``ricecal report``), a run recorded
    before the campaign's response existed counting as missing in the stages that fit or verify it
    unless ``front_fallback`` (then it counts with its front view: ``ricecal compare-responses``). ``out`` is
    the folder of the report and the stage tables (default ``<output>/<campaign.folder>``); it also
    gets ``runs.csv``, one row per run of every stage (factors, seed, hash and observables).
    ``truth`` (a concealed truth's factors, natural; ``ricecal report --truth``) sets the truth
    beside the answer in the target stage and the report (:func:`~ricecal.calibrate.truth.truth_beside`).

    0: the chain finished (also when the target was not reached: the report says so);
    3: it stopped (too few usable runs, runs busy in another process, or, with
    ``stored_only``, runs not yet made); the report shows the stages done and why it stopped.
    """
    from ricecal.calibrate.report import write_report

    spec = parse_campaign(design.extra.get("campaign"), design.source, len(design.seeds))
    chain = Chain(design, spec, engine, workers, timeout_s, progress, stored_only, out, front_fallback, truth)
    stopped, fatal = None, None
    try:
        if spec.strategy in ("chain", "both"):
            _run_chain(chain, spec, say)
        if spec.strategy in ("adaptive", "both"):
            _run_adaptive(chain, spec, say)
    except (CampaignStop, ConfigError) as err:  # a ConfigError found mid-chain: report, then re-raise
        stopped = str(err)
        fatal = err if isinstance(err, ConfigError) else None
        if fatal is None:
            warn(f"ricecal: campaign stopped: {stopped}")
    summary = {"name": design.name, "target_aor_deg": spec.target, "stopped": stopped,
               "stages_done": list(chain.stages), "runs": chain.counts, "problems": chain.problems,
               "simulations": chain.sims}
    from ricecal.calibrate.adaptive import compare_strategies

    comparison = compare_strategies(chain.stages, chain.sims, spec.target, spec.adaptive)
    summary["comparison"] = comparison
    if len(comparison):
        atomic_write(chain.out / "strategies.csv", comparison.to_csv(index=False))
    for gone in remove_stale_stage_files(chain.out, chain.stages, with_comparison=bool(len(comparison))):
        log.info("removed %s: its stage is not in this report", gone)
    write_json(chain.out / "campaign.json", jsonable(summary))
    runs = [st["runs"] if "stage" in st["runs"] else st["runs"].assign(stage=name)
            for name, st in chain.stages.items() if st.get("runs") is not None]
    if runs:
        table = pd.concat(runs, ignore_index=True)
        atomic_write(chain.out / "runs.csv", table[["stage", *[c for c in table if c != "stage"]]].to_csv(index=False))
    report = write_report(chain.out, design, spec, chain.stages, chain.problems, chain.counts, stopped, comparison)
    if chain.problems:
        warn(f"{len(chain.problems)} run(s) jammed, failed or retried: listed in the report")
    say(f"runs: {chain.counts['run_now']} run now, {chain.counts['reused']} reused from the store")
    say(f"report: {report}")
    if fatal is not None:
        raise fatal
    return 3 if stopped else 0
