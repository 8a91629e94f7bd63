"""Where a design's runs stand, and what a campaign still has to run (``ricecal status``).

A full-scale campaign runs for many hours, often across several days and machines. Its status
is read from the run store alone, without starting or changing anything:

- the runs done, the runs being made now (a run directory whose lock another process holds,
  found in the kernel's lock table, ``/proc/locks``) with how far each has simulated, and the
  runs waiting;
- for a campaign, the stage the chain has reached (the chain replayed on the stored runs, as
  ``ricecal report`` does, with its tables written to a temporary folder), and an estimate of
  the runs still to come, stage by stage, and their core-hours at the CPU time its runs took so
  far.

The estimate is a range where the chain decides as it goes: a path continued while its end is
the closest to the target (``steepest_ascent.extend``), the CCD's size set by how many factors
the screening picks, CCD points that coincide with path steps (run once).
"""

from __future__ import annotations

import logging
import math
import os
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from ricecal.calibrate.plan import STAGE_WORDS, STAGES, keep_adding, round_block, settled
from ricecal.calibrate.verdict import mean_interval, settle_chance
from ricecal.calibrate.spec import CampaignSpec
from ricecal.model.design import Design
from ricecal.sim.store import LOCK_NAME, RunStore

log = logging.getLogger(__name__)

#: Order in which the chain's stages finish.
CHAIN = STAGES
#: Statuses of a run that ran (the others: not run yet).
RAN = ("ok", "jammed", "failed", "timeout")
#: Where Linux lists the file locks held (``flock``): pid and inode of each.
PROC_LOCKS = Path("/proc/locks")
#: The progress file a running deck appends to: simulated time (s), spheres in the funnel, spheres.
PROGRESS_FILE = "discharge.txt"


def _core_seconds(rows: pd.DataFrame, cpu: str, wall: str) -> float:
    """Per row, the CPU time where recorded, else the wall time; summed, s."""
    w = pd.to_numeric(rows[wall], errors="coerce") if wall in rows else pd.Series(np.nan, index=rows.index)
    c = pd.to_numeric(rows[cpu], errors="coerce") if cpu in rows else pd.Series(np.nan, index=rows.index)
    return float(c.where(c.notna(), w).sum())


def spent(runs: pd.DataFrame | None) -> tuple[int, float]:
    """Runs and core-hours behind a campaign's ``runs.csv`` rows that ran.

    A run is one distinct state point (a CCD point on a path step is one run in two stages' rows);
    a retried run (jam or time-step retry) is two: its first attempt (``first_hash``,
    ``first_wall_time_s``) and the retry. A run's core-hours are its CPU time (``cpu_time_s``,
    the LIGGGHTS process and its MPI ranks), or its wall time where the CPU time was not recorded
    (runs made before ricecal measured it; their wall time is longer when they shared the cores).

    >>> rows = pd.DataFrame({"statepoint_hash": ["a", "a", "b"], "wall_time_s": [3600.0, 3600.0, 1800.0],
    ...                      "first_hash": [None, None, "b0"], "first_wall_time_s": [None, None, 900.0]})
    >>> spent(rows)
    (3, 1.75)
    >>> spent(rows.assign(cpu_time_s=[1800.0, 1800.0, None]))
    (3, 1.25)
    >>> spent(rows.drop(columns=["first_hash", "first_wall_time_s"]))  # no run was retried
    (2, 1.5)
    """
    if runs is None or not len(runs):
        return 0, 0.0
    runs = runs.drop_duplicates("statepoint_hash")
    seconds = _core_seconds(runs, "cpu_time_s", "wall_time_s")
    if "first_hash" not in runs:
        return len(runs), seconds / 3600
    first = runs[runs["first_hash"].notna()]
    first = first[~first["first_hash"].isin(runs["statepoint_hash"])].drop_duplicates("first_hash")
    if len(first):
        seconds += _core_seconds(first, "first_cpu_time_s", "first_wall_time_s")
    return len(runs) + len(first), seconds / 3600


# ---------------------------------------------------------------- runs being made now
@dataclass(frozen=True)
class Running:
    """A run another process is making now.

    Attributes
    ----------
    hash : str
        The run's state-point hash (its directory name).
    pid : int
        The process holding its lock (the ``ricecal run`` worker).
    engine_pid : int or None
        The LIGGGHTS process working in the run's directory (its launcher, ``mpirun``, on MPI
        ranks), the one ``top`` shows and ``kill`` stops; None where ``/proc`` does not say.
    elapsed_s : float
        Wall time since its deck was written, s.
    sim_time_s : float or None
        Simulated time reached, s (None before the deck's first progress line).
    out_fraction : float or None
        Share of the spheres that have left the funnel.
    stalled_since_s : float or None
        Simulated time since which no sphere has left the funnel although some are still in it
        (a hung-up outlet, which the deck taps), s; None while it flows.
    """

    hash: str
    pid: int
    elapsed_s: float
    sim_time_s: float | None = None
    out_fraction: float | None = None
    stalled_since_s: float | None = None
    engine_pid: int | None = None

    def describe(self) -> str:
        """``<hash> (LIGGGHTS pid N, 12 min in; simulated 0.94 s, 3 % out of the funnel)``."""
        who = f"LIGGGHTS pid {self.engine_pid}" if self.engine_pid is not None else f"held by pid {self.pid}"
        what = f"{self.hash} ({who}, {self.elapsed_s / 60:.0f} min in"
        if self.sim_time_s is not None:
            what += f"; simulated {self.sim_time_s:.2f} s"
            if self.out_fraction is not None:
                what += f", {self.out_fraction:.0%} out of the funnel"
            if self.stalled_since_s is not None:
                what += f", no outflow since {self.stalled_since_s:.2f} s (hung up: the deck taps it)"
        return what + ")"


def held_locks(proc_locks: Path = PROC_LOCKS) -> dict[int, int]:
    """Inode -> pid of every ``flock`` lock held on this machine (empty where not readable).

    >>> import io, pathlib, tempfile
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "locks"
    >>> _ = p.write_text("1: FLOCK  ADVISORY  WRITE 7172 fe:00:5357725 0 EOF\\n"
    ...                  "2: POSIX  ADVISORY  WRITE 99 fe:00:12 0 EOF\\n")
    >>> held_locks(p)
    {5357725: 7172}
    """
    try:
        lines = proc_locks.read_text().splitlines()
    except OSError:
        return {}
    held = {}
    for line in lines:
        parts = line.split()
        if len(parts) >= 6 and parts[1] == "FLOCK" and "->" not in parts:  # '->' marks a waiter, not a holder
            try:
                held[int(parts[5].rsplit(":", 1)[1])] = int(parts[4])
            except (IndexError, ValueError):
                continue
    return held


def engine_pid(run_dir: Path, parent: int, proc: Path = Path("/proc")) -> int | None:
    """The lowest pid among the children of ``parent`` working in ``run_dir`` (None if none).

    A run's engine is started by the lock holder with the run directory as its working
    directory; on MPI ranks that is the launcher, whose ranks (its own children) work there too.
    """
    try:
        target = run_dir.resolve()
        entries = [e for e in proc.iterdir() if e.name.isdigit()]
    except OSError:
        return None
    found = []
    for e in entries:
        try:
            if Path(e / "cwd").resolve(strict=True) != target:
                continue
            stat = (e / "stat").read_text()
            ppid = int(stat.rsplit(")", 1)[1].split()[1])    # the command may hold spaces and ')'
        except (OSError, ValueError, IndexError):
            continue
        if ppid == parent:
            found.append(int(e.name))
    return min(found) if found else None


#: Progress records without outflow (with grains still in the funnel) that count as a hang-up.
STALL_RECORDS = 5


def _progress(run_dir: Path) -> tuple[float | None, float | None, float | None]:
    """Simulated time (s), share out of the funnel and the time the outflow stalled (s, else None),
    from the deck's progress file (``t_s n_funnel_spheres n_spheres ...`` a line).

    >>> import pathlib, tempfile
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / PROGRESS_FILE).write_text("t_s n_funnel_spheres n_spheres ke\\n" + "".join(
    ...     f"{0.1 * i:.1f} {max(50, 100 - 10 * i)} 100 0\\n" for i in range(12)))
    >>> _progress(d)
    (1.1, 0.5, 0.5)
    """
    try:
        text = (run_dir / PROGRESS_FILE).read_text()
    except OSError:
        return None, None, None
    rows = []
    for line in text.split("\n"):
        parts = line.split()
        try:
            rows.append((float(parts[0]), float(parts[1]), float(parts[2])))
        except (IndexError, ValueError):
            continue
    if not rows:
        return None, None, None
    t, in_funnel, total = rows[-1]
    frac = 1.0 - in_funnel / total if total > 0 else None
    stalled = None
    if frac is not None and 0.0 < frac < 1.0:
        same = [r for r in rows if r[1] == in_funnel]   # the count only falls once the gate opened
        if len(same) >= STALL_RECORDS:
            stalled = same[0][0]
    return t, frac, stalled


def running_runs(store: RunStore, hashes=None, proc_locks: Path = PROC_LOCKS) -> list[Running]:
    """The runs of ``store`` (of ``hashes`` if given) whose lock a live process holds now."""
    held = held_locks(proc_locks)
    if not held or not store.root.is_dir():
        return []
    names = sorted(hashes) if hashes is not None else sorted(d.name for d in store.root.iterdir() if d.is_dir())
    out = []
    for h in names:
        lock = store.run_dir(h) / LOCK_NAME
        try:
            st = lock.stat()
        except OSError:
            continue
        pid = held.get(st.st_ino)
        if pid is None or pid == os.getpid():
            continue
        t, frac, stalled = _progress(store.run_dir(h))
        out.append(Running(h, pid, max(0.0, time.time() - st.st_mtime), t, frac, stalled,
                           engine_pid(store.run_dir(h), pid)))
    return out


# ---------------------------------------------------------------- the campaign's stage and what is to come
@dataclass(frozen=True)
class ToCome:
    """A stage's runs still to come: at least ``low``, at most ``high``; ``why`` the range."""

    stage: str
    low: int
    high: int
    why: str = ""

    def describe(self) -> str:
        n = f"{self.low}" if self.low == self.high else f"{self.low} to {self.high}"
        return f"{STAGE_WORDS.get(self.stage, self.stage)} {n}" + (f" ({self.why})" if self.why else "")


@dataclass
class Status:
    """Where a design's runs stand (:func:`status`).

    Attributes
    ----------
    name : str
        The design's name.
    done, runs : int
        Runs complete, and in the current batch (a campaign's current stage) or the design.
    running : list of Running
        Runs of this design being made now by another process.
    spent_runs : int
        Runs made so far (a campaign: every stage's, retries included).
    core_hours : float
        Their CPU time, h (wall time where not recorded).
    cpu_per_run_s : list of float
        CPU time of each run made so far, s (what the estimate scales by; their wall time where no
        run recorded its CPU time, ``timed_by`` says which).
    stage : str or None
        A campaign's current stage; None when its chain has finished, or for a plain design.
    stages_done : list of str
        A campaign's finished stages.
    to_come : list of ToCome
        A campaign's runs still to come, stage by stage, the current stage's waiting runs first.
    stopped : str or None
        Why the replay stopped short of the current stage's runs (e.g. too few usable runs).
    campaign : bool
        Whether the design is a calibration campaign.
    timed_by : str
        ``CPU`` or ``wall``: what ``cpu_per_run_s`` holds.
    so_far : list of str
        What the current stage's finished runs gave, in its order (``step 1 29.8°``; a run without
        an AOR by its status); empty before one finished.
    target : float or None
        A campaign's target AOR, deg (shown beside ``so_far``).
    estimate_per_run_s : list of float
        The times the estimate of what remains scales by, s (empty: ``cpu_per_run_s``): a campaign's
        runs after its screening, once at least :data:`ESTIMATE_MIN_RUNS` have recorded it, since
        the screening's corners (high friction: grains hang up in the outlet) run longer than the
        path, the CCD and the verification do; ``estimate_from`` says so in words. Once at least
        that many runs were made again on today's deck (``rerun_cpu_time_s`` in their records: a
        campaign measured again with its piles kept), their times instead, which are what the runs
        still to come will take on this machine.
    rerun_runs, rerun_core_hours : int, float
        Runs of the campaign made again (a new instrument's reruns) and their CPU time, h: spent
        beside ``core_hours``, which counts each run's first making.
    interval : str
        A verification round that may add seeds: its mean and 95 % interval so far and the chance
        that the seeds it may still add settle it (:func:`verification_progress`); else empty.
    """

    name: str
    done: int
    runs: int
    running: list[Running] = field(default_factory=list)
    spent_runs: int = 0
    core_hours: float = 0.0
    cpu_per_run_s: list[float] = field(default_factory=list)
    stage: str | None = None
    stages_done: list[str] = field(default_factory=list)
    to_come: list[ToCome] = field(default_factory=list)
    stopped: str | None = None
    campaign: bool = False
    timed_by: str = "CPU"
    so_far: list[str] = field(default_factory=list)
    target: float | None = None
    estimate_per_run_s: list[float] = field(default_factory=list)
    estimate_from: str = ""
    rerun_runs: int = 0
    rerun_core_hours: float = 0.0
    interval: str = ""

    @property
    def remaining(self) -> tuple[int, int]:
        """Runs still to come in all (low, high), those running now included."""
        if not self.campaign:
            return (self.runs - self.done,) * 2
        return sum(t.low for t in self.to_come), sum(t.high for t in self.to_come)

    def _per_run_h(self) -> float | None:
        times = self.estimate_per_run_s or self.cpu_per_run_s
        return float(np.mean(times)) / 3600 if times else None

    def remaining_core_hours(self) -> tuple[float, float] | None:
        """Core-hours of :attr:`remaining` at the mean CPU time a run took so far (of
        ``estimate_per_run_s`` where given); None before one ran."""
        mean = self._per_run_h()
        if mean is None:
            return None
        lo, hi = self.remaining
        return lo * mean, hi * mean

    def remaining_wall_hours(self, workers: int) -> tuple[float, float] | None:
        """Wall hours of :attr:`remaining` on ``workers`` runs at once: each stage waits for the one
        before, so a stage of ``n`` runs takes ``ceil(n / workers)`` mean run times."""
        mean = self._per_run_h()
        if mean is None:
            return None
        w = max(1, workers)
        if not self.campaign:
            return (math.ceil((self.runs - self.done) / w) * mean,) * 2
        return (sum(math.ceil(t.low / w) for t in self.to_come) * mean,
                sum(math.ceil(t.high / w) for t in self.to_come) * mean)

    def text(self, workers: int = 1) -> str:
        """The status in a few lines; ``workers``: runs at once, for the wall-time estimate."""
        wait = self.runs - self.done - len(self.running)
        if self.campaign and self.stage is None:
            head = f"{self.name}: chain finished ({', '.join(STAGE_WORDS[s] for s in self.stages_done)})"
        elif self.stopped and not self.runs:
            head = f"{self.name}: stopped at {STAGE_WORDS.get(self.stage, self.stage)}"
        else:
            where = f"{STAGE_WORDS.get(self.stage, self.stage)}, " if self.stage else ""
            head = (f"{self.name}: {where}{self.done} of {_runs(self.runs)} done, {len(self.running)} running, "
                    f"{max(0, wait)} waiting")
        lines = [head]
        if self.campaign and self.stages_done and self.stage is not None:
            lines.append(f"  done: {', '.join(STAGE_WORDS[s] for s in self.stages_done)}")
        if self.so_far:
            shown = self.so_far[-SO_FAR_SHOWN:]
            more = f"{len(self.so_far) - len(shown)} earlier, " if len(self.so_far) > len(shown) else ""
            aim = f" (target {self.target:.2f}°)" if self.target is not None else ""
            lines.append(f"  so far{aim}: {more}{', '.join(shown)}")
        if self.interval:
            lines.append(f"  interval so far: {self.interval}")
        lines += [f"  running: {r.describe()}" for r in self.running]
        if self.stopped:
            lines.append(f"  stopped: {self.stopped}")
        cpu = self.cpu_per_run_s
        span = (f"{min(cpu) / 60:.0f}-{max(cpu) / 60:.0f} min a run, mean {np.mean(cpu) / 60:.0f}" if len(cpu) > 1
                else f"{cpu[0] / 60:.0f} min" if cpu else "")
        per = (f" ({self.timed_by} {span}, over the {len(cpu)} run{'s' if len(cpu) != 1 else ''} that recorded it)"
               if cpu else "")
        again = (f"; made again: {_runs(self.rerun_runs)}, {self.rerun_core_hours:.1f} core-hours"
                 if self.rerun_runs else "")
        lines.append(f"  spent: {_runs(self.spent_runs)}, {self.core_hours:.1f} core-hours{per}{again}")
        lo, hi = self.remaining
        if self.campaign and self.to_come:
            lines.append("  to come: " + ", ".join(t.describe() for t in self.to_come if t.high))
        if hi:
            n = f"{lo}" if lo == hi else f"{lo} to {hi}"
            est = self.remaining_core_hours()
            if est is None:
                lines.append(f"  remaining: {n} run{'s' if hi != 1 else ''} (no run has finished yet to time "
                             "them by)")
            else:
                wall = self.remaining_wall_hours(workers)
                h = (f"{est[0]:.1f}" if lo == hi else f"{est[0]:.1f} to {est[1]:.1f}")
                w = (f"{wall[0]:.1f}" if lo == hi else f"{wall[0]:.1f} to {wall[1]:.1f}")
                by = f" (at {self.estimate_from})" if self.estimate_per_run_s and self.estimate_from else ""
                lines.append(f"  remaining: {n} run{'s' if hi != 1 else ''}, ~{h} core-hours, ~{w} h on {workers} "
                             f"worker{'s' if workers != 1 else ''}{by}")
        return "\n".join(lines)


#: How many of the current stage's finished runs ``ricecal status`` lists (the latest).
SO_FAR_SHOWN = 8

#: How a stage's runs are named in ``so far``: by the ``point`` column as a path step, a design
#: point, or by seed (the verification's replicates share one point).
_SO_FAR_LABEL = {"steepest_ascent": "step", "verification": "seed", "refinement": "seed",
                 "adaptive_verification": "seed"}


def so_far(stage: str, runs: pd.DataFrame | None) -> list[str]:
    """What the finished runs of ``stage`` gave: ``step 1 29.8°`` per run in the stage's order
    (``seed 10007 34.7°`` for verification replicates; a run that hung up or failed says so, by
    its status alone where it gave no AOR; a run recorded before the stage's response existed is
    not among them: the stage waits for it)."""

    if runs is None or "status" not in runs or not len(runs):
        return []
    word = _SO_FAR_LABEL.get(stage, "point")
    col = "seed" if word == "seed" else "point"
    out = []
    for r in runs[runs["status"].isin(RAN)].itertuples():
        aor = getattr(r, "aor_deg", None)
        has = aor is not None and np.isfinite(aor)
        value = (f"{aor:.1f}°" if has else "") + ("" if r.status == "ok" else f" ({r.status})" if has else str(r.status))
        label = f"{word} {getattr(r, col)}"
        if "round" in runs and word == "seed":
            label = f"round {r.round} {label}"
        out.append(f"{label} {value}")
    return out


def verification_progress(stage: str | None, runs: pd.DataFrame | None, spec: CampaignSpec) -> str:
    """A verification round that may add seeds (``max_replicates``), in words: the mean of its
    finished runs and its 95 % interval against the target, and whether it is settled or, if not,
    the chance that the runs it may grow to settle it (:func:`~ricecal.calibrate.verdict.settle_chance`;
    below ``campaign.verification.futility`` it adds no more). Empty for other stages, or before
    two of its runs gave the response."""
    if stage not in ("verification", "refinement") or not spec.max_replicates or runs is None \
            or not len(runs) or not {"status", "aor_deg"} <= set(runs.columns):
        return ""
    rows = runs[runs["round"] == runs["round"].max()] if "round" in runs else runs
    vals = pd.to_numeric(rows.loc[rows["status"] == "ok", "aor_deg"], errors="coerce").dropna().to_numpy()
    if len(vals) < 2:
        return ""
    iv, t = mean_interval(vals), spec.target
    pct = lambda x: (x / t - 1) * 100  # noqa: E731
    text = (f"mean {iv['mean']:.2f}° ({pct(iv['mean']):+.2f} %), 95 % interval {iv['ci_low']:.2f}-{iv['ci_high']:.2f}° "
            f"({pct(iv['ci_low']):+.2f} to {pct(iv['ci_high']):+.2f} %), {len(vals)} runs")
    block = round_block(spec)
    if settled(vals, t):
        return text + "; on one side of each edge of 3 %: no seed added"
    if len(vals) >= block:
        return text + f"; across an edge of 3 % after all {block} runs"
    chance = settle_chance(vals, t, block)
    stop = (f", below campaign.verification.futility {spec.futility:g}: no more seeds"
            if len(rows) <= len(vals) and not keep_adding(vals, spec, block - len(vals)) else "")
    return text + f"; the chance that {block} runs settle it {100 * chance:.0f} %{stop}"


def _runs(n: int) -> str:
    return f"{n} run" if n == 1 else f"{n} runs"


def _ccd_size(k: int, spec: CampaignSpec) -> int:
    """Runs of the CCD on ``k`` factors as the campaign builds it (one seed a point)."""
    from ricecal.calibrate.doe import central_composite

    levels = {f"X{i + 1}": (0.0, 1.0) for i in range(k)}
    center = spec.ccd_center if isinstance(spec.ccd_center, (tuple, list)) else (spec.ccd_center, 0)
    return len(central_composite(levels, spec.ccd_alpha, spec.ccd_face, tuple(center)))


#: CCD points that can be path steps already run: the two corners at the bracket's ends (the path
#: moves every factor at once) and the centre (seed 1) when the bracket spans two steps.
CCD_ON_PATH = 3


def _to_come(spec: CampaignSpec, design: Design, done: dict, current: str | None, waiting: int,
             adaptive_used: int = 0, current_record: dict | None = None) -> list[ToCome]:
    """The runs still to come: the current stage's ``waiting`` ones, then the stages not begun.

    ``done`` maps the finished stages to their records (the screening's ``selected`` sets the
    CCD's size once it has run); ``adaptive_used``: simulations the adaptive search has made;
    ``current_record``: the current stage's record as far as it got (a refinement's ``round``).
    """
    seeds = max(1, len(design.seeds))
    out = []
    for stage in CHAIN if spec.strategy in ("chain", "both") else ():
        if stage == current:
            if stage == "refinement":   # this round's waiting runs, then up to the rounds left after it
                k = int((current_record or {}).get("round", 2))          # round 1 is the verification
                block = round_block(spec)
                left = max(0, spec.refine + 1 - k) * block + block - spec.replicates
                out.append(ToCome(stage, waiting, waiting + left, "more rounds if this one misses" if left else ""))
                continue
            if stage == "verification" and round_block(spec) > spec.replicates:
                rows = (current_record or {}).get("runs")
                total = rows["statepoint_hash"].nunique() if rows is not None and len(rows) else spec.replicates
                more = max(0, round_block(spec) - max(total, spec.replicates))
                out.append(ToCome(stage, waiting, waiting + more,
                                  f"up to {spec.max_replicates} while its interval reaches across an edge" if more else ""))
                continue
            extra = spec.extend * seeds if stage == "steepest_ascent" else 0
            out.append(ToCome(stage, waiting, waiting + extra, "more if the path is continued" if extra else ""))
        elif stage in done:
            continue
        elif stage == "screening":
            out.append(ToCome(stage, spec.pb_runs * seeds, spec.pb_runs * seeds))
        elif stage == "steepest_ascent":
            n = spec.steps * seeds
            out.append(ToCome(stage, n, n + spec.extend * seeds, "more if the path is continued" if spec.extend else ""))
        elif stage == "ccd":
            picked = (done.get("screening") or {}).get("selected")
            ks = ((len(picked),) if picked else (len(spec.significant),) if spec.significant
                  else (spec.top_k,) if spec.top_k else tuple(range(spec.min_factors, spec.max_factors + 1)))
            sizes = {k: _ccd_size(k, spec) for k in ks}
            why = ", ".join(f"{k} factors: {n}" for k, n in sizes.items())
            out.append(ToCome(stage, max(0, min(sizes.values()) - CCD_ON_PATH), max(sizes.values()),
                              f"{why}; up to {CCD_ON_PATH} fewer where its points are path steps already run"))
        elif stage == "verification":
            most = round_block(spec)
            out.append(ToCome(stage, spec.replicates, most, "more while its interval reaches across an edge"
                              if most > spec.replicates else ""))
        elif stage == "refinement" and spec.refine:
            block = round_block(spec)
            out.append(ToCome(stage, 0, block * spec.refine, "only if the verification misses"
                              + (" or its interval stays across an edge" if block > spec.replicates else "")))
    if spec.strategy in ("adaptive", "both") and spec.adaptive is not None and "adaptive" not in done:
        high = max(waiting, spec.adaptive.budget - adaptive_used)
        least = (waiting if current == "adaptive_verification" else waiting + spec.replicates
                 if adaptive_used or waiting else spec.adaptive.initial + spec.replicates)
        out.append(ToCome("adaptive", min(high, least), high,
                          f"a budget of {spec.adaptive.budget} simulations, verification included"))
    return out


def _replay(design: Design, spec: CampaignSpec):
    """The chain replayed on the stored runs (as ``ricecal report``) into a temporary folder; what the
    analysis warns of on the way (a PB design made unbalanced by an excluded run) is the report's to
    say, not the status's, and is not logged here."""
    from ricecal.calibrate.chain import replay

    quiet = logging.getLogger("ricecal.calibrate.analysis")
    level = quiet.level
    quiet.setLevel(logging.ERROR)
    try:
        with tempfile.TemporaryDirectory(prefix="ricecal-status-") as tmp:
            return replay(design, spec, Path(tmp) / "report", mesh_root=Path(tmp))
    finally:
        quiet.setLevel(level)


def status(design: Design, proc_locks: Path = PROC_LOCKS, dt_fractions: Sequence[float] = ()) -> Status:
    """Where ``design``'s runs stand: done, running, waiting; for a campaign, its stage and the runs to come.

    Reads the run store only (``design.output_dir``); runs nothing and writes nothing there (the
    decks it renders to find the runs' hashes go to a temporary folder). ``dt_fractions``: count
    the runs of a time-step study of the design at those steps (``ricecal dt-study``) instead of
    the design's own.
    """
    from ricecal.calibrate.spec import parse_campaign

    store = RunStore(design.output_dir)
    raw = design.extra.get("campaign")
    if raw is None:
        from ricecal.sim.runner import prepare_all
        from ricecal.sim.statepoint import statepoints

        from ricecal.calibrate.dtstudy import at_step

        designs = [at_step(design, f) for f in dt_fractions] or [design]
        with tempfile.TemporaryDirectory(prefix="ricecal-status-") as tmp:
            hashes = list(dict.fromkeys(p.hash for d in designs for p in prepare_all(statepoints(d), Path(tmp))))
        results = [store.load_result(h) for h in hashes]
        made = [r for r in results if r is not None]
        rows = pd.DataFrame([{"statepoint_hash": r.get("statepoint_hash"), "cpu_time_s": r.get("cpu_time_s"),
                              "wall_time_s": r.get("wall_time_s")} for r in made])
        n, hours = spent(rows if len(rows) else None)
        cpu, kind = _cpu_list(rows)
        return Status(design.name, len(made), len(hashes), running_runs(store, hashes, proc_locks), n, hours, cpu,
                      timed_by=kind)
    spec = parse_campaign(raw, design.source, len(design.seeds))
    chain, stopped = _replay(design, spec)
    stages = chain.stages
    current = next((s for s, st in stages.items() if st.get("stopped")), None)
    if current is None and stopped is None:
        return _finished(design, stages, store)
    runs = (stages.get(current) or {}).get("runs") if current else None
    if runs is not None and "status" in runs:
        waiting_rows = runs[runs["status"] == "not run yet"]
        hashes = list(dict.fromkeys(waiting_rows["statepoint_hash"]))
        done = int(runs["statepoint_hash"].nunique() - len(hashes))
        total = int(runs["statepoint_hash"].nunique())
        not_run_yet = True
    else:  # stopped before the stage's runs (e.g. too few usable ones), or on a stage without runs of its own
        hashes, done, total, not_run_yet = [], 0, 0, False
    stage = current or _next_stage(spec, stages)
    all_rows = _all_runs(stages)
    n, hours = spent(all_rows)
    running = running_runs(store, hashes, proc_locks) if hashes else []
    done_stages = [s for s, st in stages.items() if not st.get("stopped")]
    used = sum(chain.sims.get(s, 0) for s in ("adaptive", "adaptive_verification"))
    to_come = _to_come(spec, design, {s: stages[s] for s in done_stages}, stage, len(hashes), used,
                       stages.get(stage))
    cpu, kind = _cpu_list(all_rows)
    later, later_kind = _cpu_list(None if all_rows is None else all_rows[all_rows["stage"] != "screening"])
    use = later if len(later) >= ESTIMATE_MIN_RUNS and later_kind == kind else []
    since = (f"the mean {kind} time of the {len(use)} runs after the screening, {np.mean(use) / 60:.0f} min"
             if use else "")
    again, again_kind = rerun_times(store, all_rows)
    if len(again) >= ESTIMATE_MIN_RUNS:   # today's deck on this machine: what the runs to come will take
        use = again
        since = f"the mean {again_kind} time of the {len(again)} runs made again, {np.mean(again) / 60:.0f} min"
    return Status(design.name, done, total, running, n, hours, cpu, stage, done_stages,
                  to_come, None if not_run_yet else stopped, campaign=True, timed_by=kind,
                  so_far=so_far(stage, runs), target=spec.target, estimate_per_run_s=use,
                  estimate_from=since, rerun_runs=len(again), rerun_core_hours=sum(again) / 3600,
                  interval=verification_progress(stage, runs, spec))


def rerun_times(store: RunStore, rows: pd.DataFrame | None) -> tuple[list[float], str]:
    """CPU time of each of the campaign's runs that was made again, s (``rerun_cpu_time_s`` of its
    record; ``rerun_wall_time_s`` and ``wall`` where no rerun recorded its CPU time), and the kind."""
    if rows is None or not len(rows):
        return [], "CPU"
    records = [store.load_result(h) or {} for h in dict.fromkeys(rows["statepoint_hash"].dropna())]
    for key, kind in (("rerun_cpu_time_s", "CPU"), ("rerun_wall_time_s", "wall")):
        t = [float(r[key]) for r in records if isinstance(r.get(key), (int, float))]
        if t:
            return t, kind
    return [], "CPU"


def _next_stage(spec: CampaignSpec, stages: dict) -> str | None:
    order = (CHAIN if spec.strategy in ("chain", "both") else ()) + (
        ("adaptive",) if spec.strategy in ("adaptive", "both") else ())
    return next((s for s in order if s not in stages or stages[s].get("stopped")), None)


#: Runs after the screening that must have recorded their time before the estimate scales by them.
ESTIMATE_MIN_RUNS = 3


def _all_runs(stages: dict) -> pd.DataFrame | None:
    frames = [st["runs"] if "stage" in st["runs"] else st["runs"].assign(stage=name)
              for name, st in stages.items() if st.get("runs") is not None and len(st["runs"])]
    if not frames:
        return None
    rows = pd.concat(frames, ignore_index=True)
    return rows[rows["status"].isin(RAN)] if "status" in rows else rows


def _cpu_list(rows: pd.DataFrame | None) -> tuple[list[float], str]:
    """CPU time of each run, s, and ``CPU``; the wall time and ``wall`` where no run recorded its
    CPU time (older runs, whose wall time is longer when they shared the cores)."""
    if rows is None or not len(rows):
        return [], "CPU"
    rows = rows.drop_duplicates("statepoint_hash")
    for col, kind in (("cpu_time_s", "CPU"), ("wall_time_s", "wall")):
        if col in rows:
            t = pd.to_numeric(rows[col], errors="coerce").dropna()
            if len(t):
                return [float(x) for x in t], kind
    return [], "CPU"


def _finished(design: Design, stages: dict, store: RunStore) -> Status:
    rows = _all_runs(stages)
    n, hours = spent(rows)
    total = int(rows["statepoint_hash"].nunique()) if rows is not None else 0
    cpu, kind = _cpu_list(rows)
    again, _ = rerun_times(store, rows)
    return Status(design.name, total, total, [], n, hours, cpu, None,
                  [s for s in stages if s in STAGE_WORDS], [], None, campaign=True, timed_by=kind,
                  rerun_runs=len(again), rerun_core_hours=sum(again) / 3600)
