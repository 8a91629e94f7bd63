"""Helpers shared by the crash, resume and bad-input tests (real processes, the small rig).

Not a test module. The *reference campaign* is the small rig (campaigns/test-small.yaml)
with seeds 1 and 2, run once, uninterrupted, on one worker, into the pytest session's
base temporary folder. Every test module that needs it calls :func:`reference_campaign`;
ricecal itself skips the finished runs, so only the first call in a session runs
LIGGGHTS (about 2 x 20 s).
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from conftest import write_design

RICECAL = shutil.which("ricecal") or "ricecal"
REFERENCE_SEEDS = [1, 2]
#: result.json fields that depend on the machine, not on the state point
TIMING_KEYS = {"wall_time_s", "cpu_time_s"}


def ricecal(*args: str, env: dict | None = None, timeout: float = 600, cwd: Path | None = None
            ) -> subprocess.CompletedProcess:
    """Run the real ``ricecal`` CLI to completion.

    Give ``cwd`` (a temporary folder): ``liggghts -h``, which ricecal runs for the version,
    leaves a ``log.liggghts`` in the working directory.
    """
    return subprocess.run([RICECAL, *args], capture_output=True, text=True, timeout=timeout, cwd=cwd,
                          env={**os.environ, **(env or {})}, stdin=subprocess.DEVNULL)


def start_ricecal(*args: str, env: dict | None = None, log_to: Path | None = None, cwd: Path | None = None
                  ) -> subprocess.Popen:
    """Start ``ricecal`` in its own process group (so a test can SIGKILL exactly that group)."""
    out = open(log_to, "ab") if log_to else subprocess.DEVNULL
    try:
        return subprocess.Popen([RICECAL, *args], stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                env={**os.environ, **(env or {})}, start_new_session=True, cwd=cwd)
    finally:
        if log_to:
            out.close()


def processes_in(folder: Path) -> list[int]:
    """PIDs of processes whose working directory is ``folder`` or below (e.g. a run's LIGGGHTS).

    Only looks, never signals: other people's LIGGGHTS on the machine work elsewhere.
    """
    folder = Path(folder).resolve()
    pids = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            cwd = Path(os.readlink(proc / "cwd"))
        except OSError:
            continue
        if cwd == folder or folder in cwd.parents:
            pids.append(int(proc.name))
    return pids


def wait_no_processes_in(folder: Path, timeout_s: float = 10.0) -> list[int]:
    """Wait until no process works in ``folder``; returns those still there at the timeout."""
    deadline = time.monotonic() + timeout_s
    while True:
        left = processes_in(folder)
        if not left or time.monotonic() > deadline:
            return left
        time.sleep(0.05)


def launch_wrapper(tmp: Path) -> tuple[Path, Path]:
    """An executable for RICECAL_LIGGGHTS that logs each deck launch, then execs the real LIGGGHTS.

    Returns (wrapper, log); the log gets one line per launch: the run directory.
    """
    real = shutil.which("liggghts")
    log = tmp / "launches.log"
    wrapper = tmp / "liggghts-logged"
    wrapper.write_text(f'#!/bin/sh\nif [ "$1" = "-in" ]; then echo "$PWD" >> "{log}"; fi\nexec "{real}" "$@"\n')
    wrapper.chmod(0o755)
    return wrapper, log


def launches(log: Path) -> list[str]:
    """Run-directory names launched so far, in order (from :func:`launch_wrapper`'s log)."""
    if not log.exists():
        return []
    return [Path(line).name for line in log.read_text().splitlines() if line.strip()]


@dataclass(frozen=True)
class Reference:
    """The reference campaign: its design, output folder and results."""

    design: Path
    out: Path
    table: pd.DataFrame

    def run_dir(self, seed: int) -> Path:
        """Run directory of one seed."""
        h = self.table.loc[self.table["seed"] == seed, "statepoint_hash"].item()
        return self.out / h

    def result(self, seed: int) -> dict:
        """result.json of one seed."""
        return json.loads((self.run_dir(seed) / "result.json").read_text())


def reference_campaign(base_temp: Path) -> Reference:
    """Run (or reuse, within one pytest session) the uninterrupted reference campaign.

    Under pytest-xdist each worker has its own ``base_temp`` inside the session's folder; the
    reference then lives in that shared parent, so the workers make it once between them.
    """
    base_temp = Path(base_temp)
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base_temp = base_temp.parent
    folder = base_temp / "small-rig-reference"
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / ".session-lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # if two modules (or xdist workers) ask at once
        design = write_design(folder, seeds=REFERENCE_SEEDS)
        t0 = time.monotonic()
        proc = ricecal("run", str(design), "--workers", "1", "--no-progress", timeout=900, cwd=folder)
        assert proc.returncode == 0, proc.stderr[-3000:]
        table = pd.read_csv(folder / "out" / "results.csv")
        assert list(table["status"]) == ["ok", "ok"], table.to_string()
        if time.monotonic() - t0 > 5:
            print(f"\nreference campaign (2 small-rig runs) took {time.monotonic() - t0:.0f} s", file=sys.stderr)
    return Reference(design, folder / "out", table)


def physics(result: dict) -> dict:
    """A result.json without its timing fields: what must be equal between identical runs."""
    return {k: v for k, v in result.items() if k not in TIMING_KEYS}
