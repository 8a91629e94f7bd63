"""A shared settled fill (``simulation.reuse_fill``): made once, read by every run that shares it.

Real LIGGGHTS on the small CI rig. Two runs that differ only in rice-rice friction start from
one fill (a LIGGGHTS restart written at the Table 3 mean frictions, in ``<output>/fills/``),
re-settle with their own friction, discharge and settle like any run. The fill is part of each
run's identity; another restitution is another fill; the serial deck without the option is the
deck it always was.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from conftest import needs_liggghts, write_design
from ricecal.model.design import load_design
from ricecal.sim.deck import FILL_RESTART, FILLS_DIR, fill_statepoint, prepare
from ricecal.sim.launcher import Liggghts
from ricecal.sim.runner import FILL_RESULT_NAME, run_design
from ricecal.sim.site import SiteSettings
from ricecal.sim.statepoint import statepoints


def _design(tmp_path, runs, seeds=(1,), **sim):
    path = write_design(tmp_path, seeds=list(seeds), runs=runs)
    data = yaml.safe_load(path.read_text())
    data["simulation"] = {**data.get("simulation", {}), "reuse_fill": True, **sim}
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return load_design(path)


def test_runs_differing_only_in_friction_share_a_fill_and_others_do_not(tmp_path):
    d = _design(tmp_path, [{"friction_rr": 0.6}, {"friction_rr": 0.9, "rolling_rs": 0.02},
                           {"friction_rr": 0.6, "restitution_rr": 0.3}], seeds=(1, 2))
    preps = [prepare(sp, tmp_path / "m") for sp in statepoints(d)]
    fills = [p.fill.hash for p in preps]
    assert fills[0] == fills[2] and fills[1] == fills[3]      # seed 1 / seed 2 of the two friction settings
    assert fills[0] != fills[1]                               # another seed, another fill
    assert fills[4] not in fills[:4]                          # another restitution, another fill
    assert len({p.hash for p in preps}) == 6
    for p in preps:
        assert p.identity["inputs"]["fill"] == p.fill.hash    # the fill is part of the run's identity
        assert f"read_restart    ../{FILLS_DIR}/{p.fill.hash}/{FILL_RESTART}" in p.files["in.deck"].decode()
        assert "insert/rate/region" not in p.files["in.deck"].decode()
        fill_deck = p.fill.files["in.deck"].decode()
        assert "write_restart   fill.restart" in fill_deck and "gate_slide" not in fill_deck
        assert "variable friction_rr     equal 0.7" in fill_deck   # made at the Table 3 means
    fs = fill_statepoint(statepoints(d)[0])
    assert fs.factors.friction_rr == 0.7 and fs.processors == (1, 1, 1) and not fs.simulation.reuse_fill


def test_without_the_option_nothing_changes(tmp_path):
    path = write_design(tmp_path)
    base = [prepare(sp, tmp_path / "m") for sp in statepoints(load_design(path))]
    assert all(p.fill is None and "fill" not in p.identity["inputs"] for p in base)
    assert all("reuse_fill" not in p.identity["statepoint"]["simulation"] for p in base)


@pytest.mark.liggghts
@needs_liggghts
def test_two_runs_start_from_one_fill(tmp_path):
    d = _design(tmp_path, [{"friction_rr": 0.6}, {"friction_rr": 0.9}])
    engine = Liggghts(SiteSettings())
    recs = run_design(d, engine, workers=2, progress=False)
    fills_dir = Path(d.output_dir) / FILLS_DIR
    made = [p for p in fills_dir.iterdir() if p.is_dir()]
    assert len(made) == 1                                     # one fill for both runs
    fill = json.loads((made[0] / FILL_RESULT_NAME).read_text())
    assert fill["status"] == "ok" and fill["n_inserted"] == fill["n_clumps"]
    assert (made[0] / FILL_RESTART).is_file()
    runs = [r.result for r in recs]
    assert [r["status"] for r in runs] == ["ok", "ok"]
    assert sorted(r["fill"]["made_by_this_run"] for r in runs) == [False, True]
    for r in runs:
        assert r["fill"]["statepoint_hash"] == made[0].name
        assert r["n_lost_grains"] == 0 and r["discharged_fraction"] == 1.0
        assert r["t_gate_s"] > fill["t_gate_s"]               # re-settled after the fill's gate time
    # a rerun reuses the runs and the fill
    again = run_design(d, engine, workers=1, progress=False)
    assert all(r.skipped for r in again)


@pytest.mark.liggghts
@needs_liggghts
def test_speed_check_runs_every_option_and_mpi_on_the_ci_rig(tmp_path):
    """`ricecal speed-check` end to end on the CI rig, one seed: every option and 2 MPI ranks run
    (a parallel run keeps every clump whole and drains the funnel) and the report is made."""
    import shutil

    from ricecal.sim.speed import OPTIONS, compare_options, speed_check, speed_check_text

    if shutil.which("mpirun") is None:
        pytest.skip("no mpirun (apt-get install openmpi-bin)")
    d = load_design(write_design(tmp_path, seeds=[1]))
    options = ("default", "fast")                             # each option alone is the same code path
    assert set(options) <= set(OPTIONS)
    runs = speed_check(d, Liggghts(SiteSettings()), 2, Liggghts(SiteSettings(ranks=2)), options=options)
    assert list(runs["option"]) == [*options, "2 ranks"]
    assert (runs["status"] == "ok").all(), runs[["option", "status"]]
    assert list(runs["processors"]) == ["1x1x1"] * len(options) + ["1x2x1"]
    assert runs.loc[runs["option"] == "fast", "dt_fraction"].iloc[0] == 0.32      # dt auto at e 0.4
    assert (runs.loc[runs["option"] == "fast", "shared_fill_wall_s"] > 0).all()
    assert (runs["wall_discharge_s"] > 0).all() and (runs["sim_discharge_s"] > 0).all()
    mpi = runs[runs["option"] == "2 ranks"].iloc[0]
    result = json.loads((Path(d.output_dir) / mpi["statepoint_hash"] / "result.json").read_text())
    assert result["n_lost_grains"] == 0 and result["discharged_fraction"] == 1.0
    from ricecal.measure.dumpio import read_dump
    import numpy as np

    p = read_dump(Path(d.output_dir) / mpi["statepoint_hash"] / "final.dump")
    counts = np.bincount(np.asarray(p.mol, dtype=int))
    assert set(counts[counts > 0]) == {9}                     # every clump whole after the parallel run
    assert "within scatter" in speed_check_text(runs) and len(compare_options(runs)) == len(options) + 1


def test_speed_check_refuses_an_unknown_option_before_running_anything(tmp_path):
    from ricecal.errors import InputError
    from ricecal.sim.speed import speed_check

    d = load_design(write_design(tmp_path, seeds=[1]))
    for bad in (("default", "warp"), ("reuse fill",), ()):
        with pytest.raises(InputError, match="default' first"):
            speed_check(d, Liggghts(SiteSettings()), 1, options=bad)
    assert not any(Path(d.output_dir).glob("*/statepoint.json")) if Path(d.output_dir).exists() else True
