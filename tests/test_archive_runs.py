"""ricecal archive / restore: a campaign's run records survive a new machine."""

from __future__ import annotations

import json

from conftest import write_design
from ricecal.fileio import write_json
from ricecal.model.design import load_design
from ricecal.sim.results import RESULT_KEYS
from ricecal.sim.runner import materialise, prepare_all
from ricecal.sim.statepoint import statepoints
from ricecal.sim.store import RunStore, archive_runs, restore_runs


def _finished_store(tmp_path):
    design = load_design(write_design(tmp_path))
    store = RunStore(design.output_dir)
    preps = prepare_all(statepoints(design), design.output_dir)
    for i, p in enumerate(preps):
        materialise(store, p)
        doc = {k: 0 for k in RESULT_KEYS}
        doc.update(status="ok", aor_deg=20.0 + i, statepoint_hash=p.hash, liggghts_version="LIGGGHTS-PUBLIC 3.8.0")
        write_json(store.run_dir(p.hash) / "result.json", doc)
    return design, store, preps


def test_archive_then_restore_into_a_fresh_store(tmp_path):
    design, store, preps = _finished_store(tmp_path)
    dest = tmp_path / "archive"
    assert sorted(archive_runs(store, dest)) == sorted(p.hash for p in preps)
    assert archive_runs(store, dest) == []                                    # unchanged: nothing rewritten
    assert sorted(f.name for f in (dest / preps[0].hash).iterdir()) == ["result.json", "statepoint.json"]
    fresh = RunStore(tmp_path / "fresh")
    assert sorted(restore_runs(dest, fresh)) == sorted(p.hash for p in preps)
    assert fresh.load_result(preps[1].hash)["aor_deg"] == 21.0
    assert restore_runs(dest, fresh) == []                                    # done: nothing to put back


def test_a_tampered_record_is_not_restored(tmp_path):
    design, store, preps = _finished_store(tmp_path)
    dest = tmp_path / "archive"
    archive_runs(store, dest)
    sp = dest / preps[0].hash / "statepoint.json"
    doc = json.loads(sp.read_text())
    doc["statepoint"]["seed"] = 99
    sp.write_text(json.dumps(doc))
    restored = restore_runs(dest, RunStore(tmp_path / "fresh"))
    assert restored == [preps[1].hash]
