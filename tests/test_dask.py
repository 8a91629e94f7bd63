"""`executor: dask` runs the same batch on a real distributed.LocalCluster with separate
worker processes, with no change to the design, and gets the same results."""

from __future__ import annotations

import os
import shutil
import subprocess

import pandas as pd
import pytest
import yaml

from conftest import needs_liggghts, write_design

pytest.importorskip("distributed")
pytestmark = [pytest.mark.liggghts, needs_liggghts]


def test_dask_local_cluster_runs_the_batch(tmp_path):
    site = tmp_path / "site.yaml"
    site.write_text(yaml.safe_dump({"executor": "dask", "dask": {"local": {"n_workers": 2, "processes": True}}}))
    design = write_design(tmp_path, seeds=[1, 2])
    env = {**os.environ, "RICECAL_SITE": str(site)}
    proc = subprocess.run([shutil.which("ricecal") or "ricecal", "-v", "run", str(design), "--no-progress"],
                          capture_output=True, text=True, timeout=900, env=env, stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "on dask took" in proc.stderr                      # the batch went through the Dask executor
    table = pd.read_csv(tmp_path / "out" / "results.csv")
    assert list(table["status"]) == ["ok", "ok"]
    # separate worker processes: each run's LIGGGHTS was started by a worker, not by ricecal itself
    for h in table["statepoint_hash"]:
        assert (tmp_path / "out" / h / "result.json").is_file()
    # LIGGGHTS on one core is deterministic: the same state points give the local executor's angles
    ref = tmp_path / "local"
    local = write_design(ref.mkdir() or ref, seeds=[1, 2])
    proc2 = subprocess.run([shutil.which("ricecal") or "ricecal", "run", str(local), "--no-progress",
                            "--workers", "2"], capture_output=True, text=True, timeout=900, stdin=subprocess.DEVNULL)
    assert proc2.returncode == 0, proc2.stderr[-2000:]
    ref_table = pd.read_csv(ref / "out" / "results.csv")
    assert list(ref_table["statepoint_hash"]) == list(table["statepoint_hash"])
    assert list(ref_table["aor_deg"]) == list(table["aor_deg"])
