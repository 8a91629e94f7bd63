"""Where a batch's runs execute: local threads, or a Dask distributed cluster.

Chosen by site settings (``executor: local | dask``), never by a design, so the same
design runs on a laptop and on a cluster unchanged. Each task drives one LIGGGHTS
process and writes into its run directory, so a cluster needs the output folder on a
file system the workers share.

Dask settings (site file, ``dask:``)::

    dask:
      scheduler: tcp://head-node:8786        # an existing scheduler, or
      local: {n_workers: 2}                  # a LocalCluster of worker processes, or
      jobqueue:                              # a dask-jobqueue cluster
        kind: slurm                          # slurm | pbs
        jobs: 8                              # how many batch jobs (one run each at a time)
        cores: 1
        memory: 2GB
        walltime: "02:00:00"
        queue: compute
        account: myproject
        job_extra_directives: ["--constraint=cpu"]
"""

from __future__ import annotations

import logging
import os
from concurrent.futures import ThreadPoolExecutor, as_completed
from typing import Any, Callable, Iterator, Mapping, Sequence

from ricecal.errors import ConfigError
from ricecal.sim.site import SiteSettings

log = logging.getLogger(__name__)

Task = Callable[[], Any]
JOBQUEUE_KINDS = {"slurm": "SLURMCluster", "pbs": "PBSCluster"}


class LocalExecutor:
    """Runs tasks on ``workers`` threads of this process (each waits on a LIGGGHTS child)."""

    name = "local"

    def __init__(self, workers: int):
        self.workers = max(1, int(workers))

    def run(self, tasks: Sequence[Task]) -> Iterator[tuple[int, Any]]:
        """Yield ``(index, result)`` for each task as it finishes."""
        if not tasks:
            return
        with ThreadPoolExecutor(max_workers=min(self.workers, len(tasks))) as pool:
            futures = {pool.submit(t): i for i, t in enumerate(tasks)}
            for fut in as_completed(futures):
                yield futures[fut], fut.result()

    def close(self) -> None:
        """Nothing to release."""


class DaskExecutor:
    """Runs tasks on a Dask distributed cluster (scheduler address, LocalCluster or jobqueue).

    Parameters
    ----------
    options : mapping
        The site file's ``dask:`` section (see module docstring).
    ranks : int
        MPI ranks of every run (site ``ranks``): a worker runs one task at a time and holds that
        many cores (a jobqueue job books them: ``job_cpu`` on SLURM, ``ncpus`` on PBS; a
        LocalCluster gets cores / ranks workers).
    """

    name = "dask"

    def __init__(self, options: Mapping[str, Any], ranks: int = 1):
        try:
            from distributed import Client, LocalCluster
        except ImportError as err:  # pragma: no cover - depends on the installation
            raise ConfigError("executor", "dask needs the 'distributed' package: pip install 'dask[distributed]'") from err
        self._cluster = None
        kinds = [k for k in ("scheduler", "local", "jobqueue") if k in options]
        if len(kinds) > 1:
            raise ConfigError("dask", f"give one of scheduler, local or jobqueue, not {', '.join(kinds)}")
        if "scheduler" in options:
            self.client = Client(str(options["scheduler"]))
        elif "jobqueue" in options:
            self._cluster = _jobqueue_cluster(options["jobqueue"], ranks)
            self.client = Client(self._cluster)
        else:
            local = dict(options.get("local") or {})
            local.setdefault("n_workers", max(1, (os.cpu_count() or 2) // ranks) if ranks > 1 else 2)
            local.setdefault("threads_per_worker", 1)
            local.setdefault("processes", True)
            self._cluster = LocalCluster(**local)
            self.client = Client(self._cluster)
        log.info("dask executor: %s", self.client)

    def run(self, tasks: Sequence[Task]) -> Iterator[tuple[int, Any]]:
        """Submit every task (pure=False: reruns are decided by the run store) and yield as done."""
        from distributed import as_completed as dask_completed

        futures = [self.client.submit(t, pure=False, key=f"ricecal-run-{i}-{id(t)}") for i, t in enumerate(tasks)]
        index = {f.key: i for i, f in enumerate(futures)}
        for fut in dask_completed(futures):
            yield index[fut.key], fut.result()

    def close(self) -> None:
        """Close the client and any cluster this executor started."""
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()


def _jobqueue_cluster(spec: Any, ranks: int = 1):
    if not isinstance(spec, Mapping):
        raise ConfigError("dask.jobqueue", "must be a mapping with kind: slurm | pbs and the job resources")
    opts = dict(spec)
    kind = opts.pop("kind", "slurm")
    if kind not in JOBQUEUE_KINDS:
        raise ConfigError("dask.jobqueue.kind", f"must be one of {', '.join(JOBQUEUE_KINDS)}, got {kind!r}")
    jobs = int(opts.pop("jobs", 1))
    try:
        import dask_jobqueue
    except ImportError as err:  # pragma: no cover
        raise ConfigError("dask.jobqueue", "needs the 'dask-jobqueue' package: pip install dask-jobqueue") from err
    opts.setdefault("cores", 1)  # worker threads: one run at a time
    opts.setdefault("memory", "2GB")
    if ranks > 1:  # ... and the job books the cores its MPI ranks use
        if kind == "slurm":
            opts.setdefault("job_cpu", ranks)
        else:
            opts.setdefault("resource_spec", f"select=1:ncpus={ranks}")
    cluster = getattr(dask_jobqueue, JOBQUEUE_KINDS[kind])(**opts)
    cluster.scale(jobs=jobs)
    return cluster


def make_executor(site: SiteSettings, workers: int | None = None) -> LocalExecutor | DaskExecutor:
    """The executor the site settings ask for (``workers`` overrides the local count)."""
    if site.executor == "dask":
        return DaskExecutor(site.dask, site.ranks)
    return LocalExecutor(workers or site.workers)
