"""``ricecal remeasure``: every instrument field measured again from kept piles, no LIGGGHTS.

The committed record ``tests/data/records/`` is one small-rig run (``campaigns/test-small.yaml``,
seed 1) with its kept pile and discharge record, as ``ricecal archive`` writes them.
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from conftest import DATA, needs_liggghts
from ricecal.measure.instrument import INSTRUMENT_KEYS, MULTIVIEW_KEYS
from ricecal.measure.pilefile import PILE_NAME, read_pile
from ricecal.sim.remeasure import remeasure_run, remeasure_store
from ricecal.sim.store import RunStore, archive_runs, restore_runs
from smallrig import ricecal

RECORDS = DATA / "records"
RUN = "8331707e6f13c6a0"


def _old_record(tmp_path):
    """The committed record as a front-view-era archive had it: no multi-view keys."""
    folder = tmp_path / "records"
    shutil.copytree(RECORDS, folder)
    res_path = folder / RUN / "result.json"
    res = json.loads(res_path.read_text())
    for k in MULTIVIEW_KEYS:
        res.pop(k)
    res_path.write_text(json.dumps(res, indent=2, sort_keys=True))
    return folder


def test_remeasure_rebuilds_the_multiview_aor_from_a_committed_pile(tmp_path):
    folder = _old_record(tmp_path)
    proc = ricecal("remeasure", str(folder), "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert "1 run(s) measured again" in proc.stdout and "front view unchanged in every run" in proc.stdout
    new = json.loads((folder / RUN / "result.json").read_text())
    committed = json.loads((RECORDS / RUN / "result.json").read_text())
    assert new == committed  # every field, the multi-view ones included, to the last digit
    assert RunStore(folder).complete_hashes() == [RUN]  # still a valid record of its run


def test_remeasure_with_other_instrument_settings(tmp_path):
    folder = _old_record(tmp_path)
    before = json.loads((RECORDS / RUN / "result.json").read_text())
    (rec,) = remeasure_store(folder, views=4, progress=False)
    new = json.loads((folder / RUN / "result.json").read_text())
    assert new["aor_multiview_n_views"] == 4 and len(new["aor_multiview_views"]) == 4
    assert new["aor_deg"] == before["aor_deg"] and not rec.front_changed
    assert {k: new[k] for k in new if k not in INSTRUMENT_KEYS} == \
        {k: before[k] for k in before if k not in INSTRUMENT_KEYS}  # the physics is left alone
    (rec,) = remeasure_store(folder, window=(0.3, 0.7), progress=False)
    assert rec.front_changed and json.loads((folder / RUN / "result.json").read_text())["window"] == [0.3, 0.7]


def test_a_run_without_pile_or_dump_is_left_alone(tmp_path):
    folder = _old_record(tmp_path)
    (folder / RUN / PILE_NAME).unlink()
    assert remeasure_store(folder, progress=False) == []
    assert "aor_multiview_deg" not in json.loads((folder / RUN / "result.json").read_text())


def test_remeasure_of_a_design_needs_its_run_store(tmp_path):
    from conftest import write_design

    proc = ricecal("remeasure", str(write_design(tmp_path)))
    assert proc.returncode == 2 and "run the design first" in proc.stderr


@pytest.mark.liggghts
@needs_liggghts
def test_a_run_keeps_its_pile_and_remeasure_reproduces_it(tmp_path_factory, tmp_path):
    """A real small-rig run: its pile.npz is its final dump's pile to the last bit; measured again
    from the kept pile, and from the dump after the pile is removed, every field is the same; the
    archive carries the pile and a restore puts it back."""
    from smallrig import reference_campaign

    from ricecal.measure.dumpio import read_dump
    from ricecal.sim.results import pile_only

    ref = reference_campaign(tmp_path_factory.getbasetemp())
    run = tmp_path / "run"
    shutil.copytree(ref.run_dir(ref.table["seed"].iloc[0]), run)
    recorded = json.loads((run / "result.json").read_text())
    assert isinstance(recorded["aor_multiview_deg"], float) and recorded["aor_multiview_n_views"] == 12
    assert recorded["aor_multiview_views"][0]["aor_deg"] == recorded["aor_deg"]
    kept = read_pile(run / PILE_NAME)
    gate = json.loads((run / "statepoint.json").read_text())["statepoint"]["rig"]
    from ricecal.model.rig import RigSpec
    dumped = pile_only(read_dump(run / "final.dump"), RigSpec.from_mapping(gate).gate_z_mm * 1e-3 - 1e-3)
    np.testing.assert_array_equal(kept.positions_m, dumped.positions_m)
    np.testing.assert_array_equal(kept.mol, dumped.mol)
    rec = remeasure_run(run)
    assert rec.source == PILE_NAME and json.loads((run / "result.json").read_text()) == recorded
    (run / PILE_NAME).unlink()
    rec = remeasure_run(run)
    assert rec.source == "final.dump" and (run / PILE_NAME).is_file()
    assert json.loads((run / "result.json").read_text()) == recorded
    arch = tmp_path / "archive"
    archive_runs(RunStore(ref.out), arch)
    h = ref.run_dir(ref.table["seed"].iloc[0]).name
    assert {p.name for p in (arch / h).iterdir()} == {"statepoint.json", "result.json", PILE_NAME, "discharge.txt"}
    fresh = RunStore(tmp_path / "fresh")
    assert h in restore_runs(arch, fresh) and (fresh.run_dir(h) / PILE_NAME).is_file()


def test_a_rerun_that_reproduced_a_record_keeps_the_records_times_and_adds_its_pile(tmp_path):
    """Archiving a rerun of an archived run: the same physics, other wall times, a kept pile and the
    multi-view fields the record predates. The record keeps its times (the calibration's cost as it
    was made), gains the pile and the new fields, and says what the rerun took."""
    from ricecal.fileio import write_json

    records = _old_record(tmp_path)
    (records / RUN / PILE_NAME).unlink()
    store = RunStore(tmp_path / "store")
    shutil.copytree(RECORDS / RUN, store.run_dir(RUN))
    rerun = json.loads((store.run_dir(RUN) / "result.json").read_text())
    recorded = json.loads((records / RUN / "result.json").read_text())
    rerun["wall_time_s"] = recorded["wall_time_s"] + 100.0
    write_json(store.run_dir(RUN) / "result.json", rerun)
    recorded.pop("cpu_time_s")                                      # a record from before CPU time was kept
    write_json(records / RUN / "result.json", recorded)
    assert archive_runs(store, records) == [RUN]
    got = json.loads((records / RUN / "result.json").read_text())
    assert got["wall_time_s"] == recorded["wall_time_s"] and got["rerun_wall_time_s"] == rerun["wall_time_s"]
    assert "cpu_time_s" not in got and got["rerun_cpu_time_s"] == rerun["cpu_time_s"]
    assert got["aor_multiview_deg"] == rerun["aor_multiview_deg"] and (records / RUN / PILE_NAME).is_file()
    assert json.loads((store.run_dir(RUN) / "result.json").read_text()) == got   # the store holds the record
    assert archive_runs(store, records) == []                      # archived once: nothing to write again
    # a run whose physics differs is not a rerun of the record: its own result is archived
    rerun["aor_deg"] += 1.0
    write_json(store.run_dir(RUN) / "result.json", rerun)
    archive_runs(store, records)
    assert json.loads((records / RUN / "result.json").read_text()) == rerun


def test_archiving_keeps_the_fields_a_record_gained_after_its_run(tmp_path):
    """A record measured again (``ricecal remeasure`` adds the discharge's steady phase) while the run
    store still holds the run as made: archiving that run keeps the record's new fields."""
    from ricecal.fileio import write_json
    from ricecal.measure.discharge import STEADY_KEYS

    records = tmp_path / "records"
    shutil.copytree(RECORDS, records)
    store = RunStore(tmp_path / "store")
    shutil.copytree(RECORDS / RUN, store.run_dir(RUN))
    made = json.loads((store.run_dir(RUN) / "result.json").read_text())
    for k in STEADY_KEYS:
        made.pop(k)                                                # the run as an older ricecal wrote it
    made["wall_time_s"] += 5.0
    write_json(store.run_dir(RUN) / "result.json", made)
    archive_runs(store, records)
    got = json.loads((records / RUN / "result.json").read_text())
    assert set(STEADY_KEYS) <= set(got)
    assert {k: got[k] for k in STEADY_KEYS} == {k: json.loads((RECORDS / RUN / "result.json").read_text())[k]
                                                for k in STEADY_KEYS}


def _prepared_for(store: RunStore):
    """The committed record's PreparedRun, rebuilt from its statepoint (hash checked)."""
    from ricecal.model.design import design_from_mapping
    from ricecal.sim.runner import prepare_all
    from ricecal.sim.statepoint import statepoints
    import yaml

    from conftest import CAMPAIGNS

    data = yaml.safe_load((CAMPAIGNS / "test-small.yaml").read_text())
    data["output"] = str(store.root)
    data["seeds"] = [1]
    (prep,) = prepare_all(statepoints(design_from_mapping(data, None, store.root)), store.root / "render")
    assert prep.hash == RUN
    return prep


class _NoEngine:
    """Stands where LIGGGHTS would be asked for: a batch that needs no simulation never calls it."""

    class Asked(Exception):
        pass

    def executable(self):
        raise self.Asked


def test_a_batch_that_needs_the_multiview_aor_measures_an_older_run_again_from_its_pile(tmp_path):
    from ricecal.sim.runner import run_batch

    folder = _old_record(tmp_path)
    store = RunStore(folder)
    (rec,) = run_batch([_prepared_for(store)], store, _NoEngine(), 1, progress=False,
                       require=("aor_multiview_deg",))
    assert rec.skipped and rec.result["aor_multiview_deg"] == json.loads(
        (RECORDS / RUN / "result.json").read_text())["aor_multiview_deg"]


def test_a_run_started_for_the_multiview_aor_resets_the_older_record_only_then(tmp_path):
    from ricecal.sim.runner import execute

    folder = _old_record(tmp_path)
    (folder / RUN / PILE_NAME).unlink()
    store = RunStore(folder)

    class Engine:
        def run(self, *args, **kwargs):
            assert not (folder / RUN / "result.json").exists()      # reset when the run begins
            raise _NoEngine.Asked

    with pytest.raises(_NoEngine.Asked):
        execute(store, _prepared_for(store), Engine(), None, (0.2, 0.8), require=("aor_multiview_deg",))
    other = RunStore(_old_record(tmp_path / "b"))
    rec = execute(other, _prepared_for(other), Engine(), None, (0.2, 0.8))
    assert rec.skipped                                             # no requirement: the record is complete


def test_a_batch_that_needs_the_multiview_aor_runs_an_older_run_without_pile_again(tmp_path):
    from ricecal.sim.runner import run_batch

    folder = _old_record(tmp_path)
    (folder / RUN / PILE_NAME).unlink()
    store = RunStore(folder)
    with pytest.raises(_NoEngine.Asked):                           # LIGGGHTS is asked for: the run is redone
        run_batch([_prepared_for(store)], store, _NoEngine(), 1, progress=False, require=("aor_multiview_deg",))
    # until its run starts the old record stays in the store (a status, or a session cut short, finds it)
    assert store.load_result(RUN)["aor_deg"] == json.loads((RECORDS / RUN / "result.json").read_text())["aor_deg"]
    # without the requirement (the screening, the path) the record counts as it is
    folder = _old_record(tmp_path / "again")
    (folder / RUN / PILE_NAME).unlink()
    (rec,) = run_batch([_prepared_for(RunStore(folder))], RunStore(folder), _NoEngine(), 1, progress=False)
    assert rec.skipped and "aor_multiview_deg" not in rec.result
