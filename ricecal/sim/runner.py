"""Batches of runs: prepare, skip what is done, run the rest on N workers, collect.

Composes the deck writer (:mod:`ricecal.sim.deck`), the launcher (:mod:`ricecal.sim.launcher`)
and the reader (:mod:`ricecal.sim.results`) around the run store (:mod:`ricecal.sim.store`).
A LIGGGHTS failure is recorded in that run's ``result.json`` (with the log's tail) and
the batch goes on.
"""

from __future__ import annotations

import json
import logging
import math
import os
import signal
import threading
import time
from functools import partial
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable, Sequence

import pandas as pd
from tqdm import tqdm

from ricecal.model.design import DEFAULT_VIEWS, Design
from ricecal.sim.deck import DECK_NAME, FILL_RESTART, FILL_STATUS, FILLS_DIR, PreparedRun, prepare
from ricecal.sim.launcher import LaunchResult, Liggghts
from ricecal.sim.results import build_result
from ricecal.sim.statepoint import StatePoint, statepoints
from ricecal.fileio import atomic_write, write_json
from ricecal.sim.store import RESULT_NAME, STATEPOINT_NAME, RunBusy, RunStore

log = logging.getLogger(__name__)

#: Sphere-steps per second assumed when estimating a run's time limit (measured 3.7-5.5 M here).
ASSUMED_RATE = 2.0e6
#: Simulated seconds assumed for a run when estimating its time limit.
ASSUMED_SIM_TIME_S = 4.0
FINAL_STATUSES = ("ok", "jammed")


@dataclass(frozen=True)
class RunRecord:
    """One state point of a batch and what became of it.

    ``skipped`` is True when the result was already there (``waited`` too if another
    process was running it and this one waited for its result); ``busy`` when another
    process was running it and no result is available here (``result`` is None).
    """

    prepared: PreparedRun
    run_dir: Path
    result: dict[str, Any] | None
    skipped: bool = False
    busy: bool = False
    waited: bool = False


def default_timeout(prep: PreparedRun) -> float:
    """CPU-time limit for one run, s: 5x a pessimistic estimate, at least 10 min."""
    d = prep.derived
    steps = ASSUMED_SIM_TIME_S / d.dt_s
    est = d.n_clumps * d.clump.n_spheres * steps / ASSUMED_RATE
    return max(600.0, 5.0 * est)


def _killed_waiting(result: dict[str, Any], limit_s: float) -> bool:
    """True for a run recorded as timed out whose CPU time was well inside ``limit_s`` (s): one the
    old wall-clock limit stopped while it waited for a busy core, not one that would not finish.

    >>> _killed_waiting({"status": "timeout", "cpu_time_s": 292.0, "wall_time_s": 5849.0}, 5849.0)
    True
    >>> _killed_waiting({"status": "timeout", "cpu_time_s": 5840.0, "wall_time_s": 5849.0}, 5849.0)
    False
    >>> _killed_waiting({"status": "timeout", "wall_time_s": 5849.0}, 5849.0)  # CPU not recorded
    False
    """
    cpu = result.get("cpu_time_s")
    return result.get("status") == "timeout" and cpu is not None and float(cpu) < 0.9 * limit_s


def _unless_killed_waiting(done: dict[str, Any] | None, prep: PreparedRun,
                           timeout_s: float | None, say: bool = True) -> dict[str, Any] | None:
    """``done``, or None (run it again) where :func:`_killed_waiting` says the old limit stopped it
    (``say``: with a warning that says so)."""
    limit = timeout_s or default_timeout(prep)
    if done is None or not _killed_waiting(done, limit):
        return done
    if say:
        log.warning("%s was stopped by a wall-clock limit after %.0f s of CPU in %.0f s, waiting for its core; "
                    "the limit is now on CPU time (%.0f s): it is run again", prep.hash, float(done["cpu_time_s"]),
                    float(done.get("wall_time_s") or 0.0), limit)
    return None


def prepare_all(sps: Sequence[StatePoint], output_dir: Path,
                processors: tuple[int, int, int] | None = None) -> list[PreparedRun]:
    """Render every state point (no LIGGGHTS yet); meshes go to ``output_dir/meshes``.

    ``processors`` (the engine's :attr:`~ricecal.sim.launcher.Liggghts.processors`) sets the MPI grid
    of every run; None keeps each state point's own.
    """
    mesh_dir = Path(output_dir) / "meshes"
    if processors is not None:
        sps = [replace(sp, processors=tuple(processors)) for sp in sps]
    return [prepare(sp, mesh_dir) for sp in sps]


def materialise(store: RunStore, prep: PreparedRun) -> Path:
    """Write statepoint.json, the deck and its input files into the run directory."""
    d = store.run_dir(prep.hash)
    write_json(d / STATEPOINT_NAME, prep.identity)
    for name, data in prep.files.items():
        atomic_write(d / name, data)
    return d


#: What a finished shared fill leaves beside its restart file.
FILL_RESULT_NAME = "fill.json"


def _fill_done(fills: RunStore, fill: PreparedRun) -> dict[str, Any] | None:
    """The record of a complete shared fill (restart written, every clump inserted), else None."""
    if fills.integrity_problem(fill.hash):
        return None
    d = fills.run_dir(fill.hash)
    try:
        doc = json.loads((d / FILL_RESULT_NAME).read_text())
    except (OSError, ValueError):
        return None
    ok = doc.get("statepoint_hash") == fill.hash and doc.get("status") == "ok" and (d / FILL_RESTART).is_file()
    return doc if ok else None


def ensure_fill(store: RunStore, fill: PreparedRun, engine: Liggghts, timeout_s: float | None,
                stop: threading.Event | None = None) -> tuple[dict[str, Any], bool]:
    """Make the shared fill a ``reuse_fill`` run starts from, unless it exists (waits for a process
    making it). The fill always runs serially: its insertion does not depend on the MPI grid.

    Returns
    -------
    record : dict
        ``fill.json``: status (``ok`` or ``failed``), clumps inserted, gate time, wall time, error.
    made : bool
        True if this call ran the fill.
    """
    fills = RunStore(store.root / FILLS_DIR)
    with fills.locked(fill.hash, wait=True, stop=stop) as d:
        done = _fill_done(fills, fill)
        if done is not None:
            return done, False
        if stop is not None and stop.is_set():
            raise _Interrupted(fill.hash)
        fills.reset(fill.hash)
        materialise(fills, fill)
        launch = engine.run(d, DECK_NAME, timeout_s if timeout_s else default_timeout(fill), serial=True)
        if stop is not None and stop.is_set() and not launch.ok:
            raise _Interrupted(fill.hash)
        doc: dict[str, Any] = {"statepoint_hash": fill.hash, **launch.times(), "liggghts_version": engine.version()}
        try:
            status = json.loads((d / FILL_STATUS).read_text())
        except (OSError, ValueError):
            status = {}
        doc.update(status)
        if not launch.ok or not (d / FILL_RESTART).is_file():
            why = "timed out" if launch.timed_out else launch.error_line() or f"exit code {launch.returncode}"
            doc.update(status="failed", error=f"the shared fill {fill.hash} failed: {why}")
        elif int(status.get("n_inserted", -1)) != int(status.get("n_clumps", -2)):
            doc.update(status="failed", error=f"the shared fill {fill.hash} inserted {status.get('n_inserted')} of "
                                              f"{status.get('n_clumps')} clumps; widen the funnel top or fill less")
        else:
            doc["status"] = "ok"
        write_json(d / FILL_RESULT_NAME, doc)
        log.info("shared fill %s: %s in %.0f s", fill.hash, doc["status"], launch.wall_time_s)
        return doc, True


def lacks(result: dict[str, Any], require: Sequence[str]) -> bool:
    """Whether a finished (ok) run's result lacks one of the ``require`` fields (it was measured
    before they existed)."""
    return bool(require) and result.get("status") == "ok" and any(k not in result for k in require)


class _Interrupted(Exception):
    """Internal: the batch is being stopped (Ctrl-C); the run is left partial, to be redone."""


def execute(store: RunStore, prep: PreparedRun, engine: Liggghts, timeout_s: float | None,
            window: tuple[float, float], retry_failed: bool = False, wait: bool = False,
            stop: threading.Event | None = None, views: int = DEFAULT_VIEWS,
            require: Sequence[str] = ()) -> RunRecord:
    """Run one prepared state point unless it is complete; never raises for a failed run.

    A finished run whose result lacks one of ``require`` (measured before that field existed, and
    not measurable again: :func:`measure_again`) is not complete: it is run again, and its old
    record stays in the store until then.

    With ``wait``, a run locked by another process is waited for: its result is then
    returned (``waited``), or, if that process stopped without one, it is run here.
    When ``stop`` is set (the batch is interrupted) nothing is started and a run whose
    LIGGGHTS was killed is left partial instead of being recorded as failed.
    """
    try:
        with store.locked(prep.hash, wait=wait, stop=stop) as d:
            done = store.load_result(prep.hash)
            if done is not None and lacks(done, require):
                done = None
            done = _unless_killed_waiting(done, prep, timeout_s, say=False)  # said by run_batch
            if done is not None and (done["status"] in FINAL_STATUSES or not retry_failed):
                return RunRecord(prep, d, done, skipped=True, waited=wait)
            if stop is not None and stop.is_set():
                raise _Interrupted(prep.hash)
            store.reset(prep.hash)
            materialise(store, prep)
            fill_doc = None
            if prep.fill is not None:
                fill_doc, made = ensure_fill(store, prep.fill, engine, timeout_s, stop)
                fill_doc = {**fill_doc, "made_by_this_run": made}
            if fill_doc is not None and fill_doc["status"] != "ok":
                launch = LaunchResult(1, 0.0, False, f"ERROR: {fill_doc.get('error', 'the shared fill failed')}")
            else:
                launch = engine.run(d, DECK_NAME, timeout_s if timeout_s else default_timeout(prep))
            if stop is not None and stop.is_set() and not launch.ok:
                raise _Interrupted(prep.hash)  # killed by the interrupt: not a failure of the run
            result = build_result(d, prep, launch, engine.version(), window, views)
            if fill_doc is not None:
                result["fill"] = {k: fill_doc.get(k) for k in ("statepoint_hash", "status", "wall_time_s",
                                                                "t_gate_s", "made_by_this_run")}
            write_json(d / RESULT_NAME, result)
            return RunRecord(prep, d, result)
    except RunBusy as busy:
        if not wait:
            log.warning("run %s is being run by another process%s; will wait for it after the other runs",
                        prep.hash, _holder(busy))
        return RunRecord(prep, store.run_dir(prep.hash), None, busy=True)


def measure_again(store: RunStore, sp_hash: str, window: tuple[float, float], views: int,
                  require: Sequence[str]) -> dict[str, Any] | None:
    """A finished run lacking the ``require`` fields, measured again from its ``pile.npz`` or
    ``final.dump`` (:func:`ricecal.sim.remeasure.remeasure_run`); where it has neither, None is
    returned so that the batch runs it again (:func:`execute` resets it when its run starts: until
    then its old record stays, and ``ricecal status`` and a session cut short still find it). A
    run another process holds is left as it is."""
    from ricecal.errors import ResultError
    from ricecal.sim.remeasure import remeasure_run

    try:
        with store.locked(sp_hash) as d:
            try:
                remeasure_run(d, window, views)
                res = store.load_result(sp_hash)
                if res is not None and all(k in res for k in require):
                    log.info("%s measured again from its kept pile (%s)", sp_hash, ", ".join(require))
                    return res
            except ResultError as err:
                log.debug("%s: %s", sp_hash, err)
            log.warning("%s was measured before %s existed and kept no pile: it is run again (the same state "
                        "point)", sp_hash, ", ".join(require))
            return None
    except RunBusy:
        return store.load_result(sp_hash)


def _kill_own_children(root: Path) -> None:
    """SIGKILL the LIGGGHTS this process started in run directories under ``root``.

    The launcher starts each LIGGGHTS in its own session, so a Ctrl-C at the terminal
    does not reach it, and the worker threads would wait for it. Only children of this
    process working below ``root`` are killed (with their process group). Linux (/proc).
    """
    me, root = os.getpid(), Path(root).resolve()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
            if ppid != me:
                continue
            cwd = Path(os.readlink(stat.parent / "cwd"))
        except (OSError, IndexError, ValueError):
            continue
        if root not in cwd.parents:
            continue
        pid = int(stat.parent.name)
        try:
            if os.getpgid(pid) == pid:
                os.killpg(pid, signal.SIGKILL)
            else:
                os.kill(pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass


def _holder(busy: RunBusy) -> str:
    pid, _, host = busy.holder.partition(" ")
    return f" (pid {pid} on {host})" if pid and host else ""


def results_table(records: Sequence[RunRecord]) -> pd.DataFrame:
    """One row per run: seed, the nine factors, and the scalar result fields."""
    rows = []
    for rec in records:
        sp = rec.prepared.statepoint
        row: dict[str, Any] = {"statepoint_hash": rec.prepared.hash, "seed": sp.seed, **sp.factors.to_dict()}
        for k, v in (rec.result or {"status": "busy" if rec.busy else "missing"}).items():
            if k in ("statepoint_hash", "log_tail") or isinstance(v, (list, dict)):
                continue
            row[k] = v
        rows.append(row)
    return pd.DataFrame(rows)


def run_batch(preps: Sequence[PreparedRun], store: RunStore, engine: Liggghts, workers: int,
              timeout_s: float | None = None, window: tuple[float, float] = (0.2, 0.8),
              retry_failed: bool = False, progress: bool = True,
              on_done: Callable[[RunRecord], None] | None = None, executor=None,
              label: str = "ricecal run", views: int = DEFAULT_VIEWS,
              require: Sequence[str] = ()) -> list[RunRecord]:
    """Run a batch on ``workers`` local threads (each drives one LIGGGHTS process).

    Completed runs are returned at once without starting LIGGGHTS. The order of the
    returned records is the order of ``preps``. ``executor`` (from
    :func:`ricecal.sim.executors.make_executor`) sends the runs to a Dask cluster instead;
    ``None`` or a local executor runs them on local threads. ``label`` names the batch on the
    progress bar (a campaign names its stage). ``window`` and ``views`` are the instrument's settings
    (``post:``) for the runs made here. ``require`` names result keys a finished run must hold (a
    campaign's response): one measured before they existed is measured again from its kept pile
    or dump, and run again (the same state point) where it has neither (:func:`measure_again`).
    """
    records: dict[int, RunRecord] = {}
    todo = []
    for i, prep in enumerate(preps):
        done = store.load_result(prep.hash)  # raises ResultError for a tampered run directory
        stale = done is not None and lacks(done, require)
        if stale:
            done = measure_again(store, prep.hash, window, views, require)
        recorded = done
        done = _unless_killed_waiting(done, prep, timeout_s)
        if done is not None and (done["status"] in FINAL_STATUSES or not retry_failed):
            records[i] = RunRecord(prep, store.run_dir(prep.hash), done, skipped=True)
        else:
            if recorded is None and not stale and (store.run_dir(prep.hash) / RESULT_NAME).exists():
                log.warning("%s is unreadable or incomplete; the run will be redone",
                            store.run_dir(prep.hash) / RESULT_NAME)
            todo.append(i)
    if todo:
        engine.executable()  # one clear error before any work if LIGGGHTS is missing
        log.info("%d of %d runs to do (%d done), %d worker(s)", len(todo), len(preps),
                 len(preps) - len(todo), workers)
    bar = tqdm(total=len(todo), disable=not progress or not todo, unit="run", desc=label,
               dynamic_ncols=True)
    t0 = time.monotonic()
    stop = threading.Event()

    def collect(fut, i: int) -> None:
        collect_record(fut.result(), i)

    def collect_record(rec: RunRecord, i: int) -> None:
        records[i] = rec
        if rec.busy:
            return  # waited for below; counted then
        res = rec.result or {}
        status = res.get("status", "busy")
        aor = res.get("aor_deg")
        bar.set_postfix_str(f"{rec.prepared.hash[:8]} {status}" + (f" {aor:.1f} deg" if aor else ""))
        bar.update(1)
        if status in ("failed", "timeout"):
            log.warning("run %s %s: %s", rec.prepared.hash, status, res.get("error", ""))
        if on_done:
            on_done(rec)

    if executor is not None and executor.name != "local" and todo:
        # remote workers: each task waits for a run another process holds, so nothing comes back busy
        tasks = [partial(execute, store, preps[i], engine, timeout_s, window, retry_failed, wait=True, views=views,
                         require=require) for i in todo]
        try:
            for k, rec in executor.run(tasks):
                collect_record(rec, todo[k])
        finally:
            bar.close()
        log.info("batch of %d runs on %s took %.0f s", len(todo), executor.name, time.monotonic() - t0)
        return [records[i] for i in range(len(preps))]
    pool = ThreadPoolExecutor(max_workers=max(1, min(workers, len(todo) or 1)))
    try:
        futures = {pool.submit(execute, store, preps[i], engine, timeout_s, window, retry_failed,
                               stop=stop, views=views, require=require): i for i in todo}
        for fut in as_completed(futures):
            collect(fut, futures[fut])
        # runs another process was running: wait for its result (or run them if it stopped without one),
        # so that this process also ends with a complete table
        busy = [i for i in todo if records[i].busy]
        if busy:
            log.warning("waiting for %d run(s) that another ricecal process is running (%s)", len(busy),
                        ", ".join(preps[i].hash for i in busy[:3]) + (", ..." if len(busy) > 3 else ""))
            futures = {pool.submit(execute, store, preps[i], engine, timeout_s, window, retry_failed,
                                   wait=True, stop=stop, views=views, require=require): i for i in busy}
            for fut in as_completed(futures):
                collect(fut, futures[fut])
    except KeyboardInterrupt:
        # Ctrl-C: start nothing more, kill the running LIGGGHTS and leave their runs partial (redone on
        # the next call); without this the worker threads would go on through the whole queue
        stop.set()
        pool.shutdown(wait=False, cancel_futures=True)
        _kill_own_children(store.root)
        pool.shutdown(wait=True)
        raise
    except BaseException:
        pool.shutdown(wait=True, cancel_futures=True)  # let the running runs finish, start no more
        raise
    pool.shutdown(wait=True)
    bar.close()
    if todo:
        log.info("batch of %d runs took %.0f s", len(todo), time.monotonic() - t0)
    return [records[i] for i in range(len(preps))]


def run_design(design: Design, engine: Liggghts, workers: int, timeout_s: float | None = None,
               dry_run: bool = False, retry_failed: bool = False, progress: bool = True,
               executor=None) -> list[RunRecord]:
    """Run (or, with ``dry_run``, only render) every state point of a design.

    Writes ``results.csv`` (one row per run) into the design's output folder.
    """
    store = RunStore(design.output_dir)
    preps = prepare_all(statepoints(design), design.output_dir, getattr(engine, "processors", None))
    if dry_run:
        recs = []
        for prep in preps:
            d = store.run_dir(prep.hash)
            if store.load_result(prep.hash) is None:
                try:
                    with store.locked(prep.hash):
                        materialise(store, prep)
                except RunBusy as busy:  # being run right now: its deck is already there
                    log.warning("run %s is being run by another process%s; its deck is left as it is",
                                prep.hash, _holder(busy))
            recs.append(RunRecord(prep, d, store.load_result(prep.hash), skipped=True))
        return recs
    records = run_batch(preps, store, engine, workers, timeout_s, design.post.window, retry_failed, progress,
                        executor=executor, views=design.post.views)
    table = results_table(records)
    atomic_write(design.output_dir / "results.csv", table.to_csv(index=False))
    return records


def _origin(rec: RunRecord) -> str:
    if rec.waited:
        return "(done by another process)"
    return "(done before)" if rec.skipped else ""


def summarise(records: Sequence[RunRecord]) -> str:
    """Human-readable lines: one per run, and the seed spread of AOR per factor set."""
    lines = []
    for rec in records:
        r = rec.result or {}
        aor = r.get("aor_deg")
        aor_s = f"{aor:6.2f} deg (L {r.get('aor_left_deg', math.nan):.2f}, R {r.get('aor_right_deg', math.nan):.2f})" \
            if isinstance(aor, (int, float)) else "   --"
        lines.append(f"{rec.prepared.hash}  seed {rec.prepared.statepoint.seed:<4d} {r.get('status', 'busy'):8s} "
                     f"{aor_s}  taps {r.get('taps', 0)}  {_origin(rec)}".rstrip())
    table = results_table(records)
    if "aor_deg" in table and table["aor_deg"].notna().sum() >= 2:
        fac = [c for c in table.columns if c in records[0].prepared.statepoint.factors.to_dict()]
        for _, grp in table.groupby(fac):
            a = grp["aor_deg"].dropna()
            if len(a) >= 2:
                lines.append(f"seed spread over {len(a)} seeds: mean {a.mean():.2f} deg, sd {a.std(ddof=1):.2f} deg, "
                             f"range {a.max() - a.min():.2f} deg")
    return "\n".join(lines)
