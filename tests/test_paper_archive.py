"""ricecal.paper.archive: archived run records standing in for runs the store lacks (no engine)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import CAMPAIGNS, ROOT, write_design
from ricecal.cli import main
from ricecal.model.design import load_design
from ricecal.errors import InputError
from ricecal.model.factors import Factors
from ricecal.paper.archive import factor_columns, fill_from_archive, load_archive
from ricecal.paper.compare import NOT_RUN, PAPER_VARIANT, collect_runs, compare_table

PAPER = CAMPAIGNS / "paper"
VERIFICATION_DWR = {**Factors().to_dict(), "friction_rr": 0.55, "rolling_rr": 0.0258}


def _record(seed, aor, design="paper-verification-dwr", old="0123456789abcdef", status="ok", **factors):
    return {"design": design, "variety": "DWR", "variant": PAPER_VARIANT, "statepoint_hash": old, "seed": seed,
            **{**VERIFICATION_DWR, **factors}, "status": status, "aor_deg": aor, "taps": 0, "wall_time_s": 600.0,
            "pile_height_mm": 20.0}


def _archive(tmp_path: Path, rows) -> Path:
    path = tmp_path / "runs.csv"
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


def _empty_store_runs(tmp_path: Path, name: str) -> pd.DataFrame:
    return collect_runs(dataclasses.replace(load_design(PAPER / f"{name}.yaml"), output_dir=tmp_path / "store"))


def test_archive_fills_not_run_rows_by_campaign_seed_and_factors(tmp_path):
    runs = _empty_store_runs(tmp_path, "verification-dwr")
    assert list(runs["seed"]) == [1, 2, 3] and set(runs["status"]) == {NOT_RUN}
    archive = load_archive(_archive(tmp_path, [
        _record(1, 33.0, old="aaaaaaaaaaaaaaaa"), _record(2, 34.0, old="bbbbbbbbbbbbbbbb"),
        _record(3, 40.0, friction_rr=0.6),                      # another setting: not this state point
        _record(3, 41.0, design="paper-lever-dwr"),             # another campaign
        _record(3, 42.0, status=NOT_RUN)]))                     # an archived row without a result
    assert len(archive) == 4
    out = fill_from_archive(runs, archive)
    assert list(out["status"]) == ["ok", "ok", NOT_RUN]
    assert out["aor_deg"].tolist()[:2] == [33.0, 34.0] and np.isnan(out["aor_deg"].iloc[2])
    assert list(out["statepoint_hash"]) == list(runs["statepoint_hash"])  # the hash a run has here
    assert list(out["archived_hash"])[:2] == ["aaaaaaaaaaaaaaaa", "bbbbbbbbbbbbbbbb"]
    assert list(out["result_source"]) == ["archive runs.csv", "archive runs.csv", ""]
    table = compare_table(out)
    row = table[(table["variety"] == "DWR") & (table["setting"] == "verification")].iloc[0]
    assert (row["n_ok"], row["n_not_run"], row["status"]) == (2, 1, "partial")
    assert row["ricecal_aor_deg"] == pytest.approx(33.5)


def test_the_store_wins_over_the_archive(tmp_path):
    keys = {"design": "paper-verification-dwr", "variant": PAPER_VARIANT, **VERIFICATION_DWR}
    runs = pd.DataFrame([{**keys, "statepoint_hash": "c" * 16, "seed": 1, "status": "ok", "aor_deg": 30.0,
                          "result_source": "store"},
                         {**keys, "statepoint_hash": "d" * 16, "seed": 2, "status": "failed", "aor_deg": np.nan,
                          "result_source": "store"}])
    archive = load_archive(_archive(tmp_path, [_record(1, 33.0), _record(2, 34.0, old="e" * 16)]))
    out = fill_from_archive(runs, archive)
    assert list(out["aor_deg"].fillna(-1)) == [30.0, -1] and list(out["status"]) == ["ok", "failed"]
    assert list(out["result_source"]) == ["store", "store"]


def test_a_refilled_record_keeps_the_hash_it_ran_under(tmp_path):
    rec = {**_record(1, 33.0, old="f" * 16), "archived_hash": "a" * 16}
    assert load_archive(_archive(tmp_path, [rec]))["archived_hash"].tolist() == ["a" * 16]
    assert load_archive(_archive(tmp_path, [_record(1, 33.0, old="f" * 16)]))["archived_hash"].tolist() == ["f" * 16]


def test_archive_errors_name_the_file_and_what_to_do(tmp_path):
    with pytest.raises(InputError, match=r"--archive .*nope.csv: no such file"):
        load_archive(tmp_path / "nope.csv")
    bad = {k: v for k, v in _record(1, 33.0).items() if k != "rolling_rs"}
    with pytest.raises(InputError, match=r"column\(s\) rolling_rs missing"):
        load_archive(_archive(tmp_path, [bad]))
    with pytest.raises(InputError, match="2 rows give results for the same state point"):
        load_archive(_archive(tmp_path, [_record(1, 33.0), _record(1, 34.0, old="9" * 16)]))
    assert factor_columns()[0] == "poisson_ratio" and len(factor_columns()) == 9


def test_cli_paper_compare_with_an_archive(tmp_path, capsys):
    design = write_design(tmp_path, "paper/verification-dwr.yaml")
    arch = _archive(tmp_path, [_record(1, 33.0), _record(3, 34.0, old="b" * 16)])
    assert main(["paper-compare", "--out", str(tmp_path / "cmp"), "--archive", str(arch), str(design)]) == 0
    assert "2 of 3 runs have a result (2 from the archive); 1 not run" in capsys.readouterr().out
    md = (tmp_path / "cmp" / "table.md").read_text()
    assert "2 of 3 runs have a result (2 of them from archived records, `runs.csv`" in md
    assert main(["paper-compare", "--out", str(tmp_path / "cmp"), "--archive", str(tmp_path / "x.csv"),
                 str(design)]) == 2
    assert "--archive" in capsys.readouterr().err


def test_the_committed_records_give_the_committed_table(tmp_path):
    """docs/paper-comparison/table.csv is what its runs.csv gives: the document's numbers can be
    regenerated from the committed records without the run directories."""
    docs = ROOT / "docs" / "paper-comparison"
    names = sorted(p.stem for p in PAPER.glob("*.yaml"))
    runs = pd.concat([_empty_store_runs(tmp_path, n) for n in names], ignore_index=True)
    table = compare_table(fill_from_archive(runs, load_archive(docs / "runs.csv")))
    committed = pd.read_csv(docs / "table.csv")
    assert list(table.columns) == list(committed.columns) and len(table) == len(committed)
    for col in committed.columns:
        a, b = table[col], committed[col]
        if pd.api.types.is_numeric_dtype(b) and pd.api.types.is_numeric_dtype(a):
            np.testing.assert_allclose(a.astype(float), b.astype(float), rtol=0, atol=1e-9, err_msg=col)
        else:
            assert a.astype(str).tolist() == b.astype(str).tolist(), col


def _plain_dot3(a, b) -> float:
    """The three-point dot product as OpenBLAS's AVX2 kernel sums it: (a0 b0 + a1 b1) + a2 b2, each
    product rounded (what the AMD machine's np.dot gave)."""
    return float(a[0]) * float(b[0]) + float(a[1]) * float(b[1]) + float(a[2]) * float(b[2])


def test_every_archived_record_is_its_campaign_state_point_in_the_rendering_it_ran_with(tmp_path, monkeypatch):
    """The first machine (AVX-512: the clump volume summed with fused multiply-adds, ricecal's order
    since) ran 64 of the records: the campaign files give exactly their hashes. The second machine's
    (AVX2, 2026-12-17) ran under np.dot's plain sums: rendered so, they give those runs' hashes. Each
    hash is that of the record matched to the state point (campaign, variant, seed, factors)."""
    import ricecal.sim.deck
    import ricecal.model.grain
    from ricecal.sim.deck import prepare
    from ricecal.paper.compare import variant_of
    from ricecal.sim.statepoint import statepoints

    raw = pd.read_csv(ROOT / "docs" / "paper-comparison" / "runs.csv")
    archive = load_archive(ROOT / "docs" / "paper-comparison" / "runs.csv")
    done = raw[raw["status"] != NOT_RUN]
    second = ((done["result_source"] == "store") if "result_source" in done
              else pd.Series(False, index=done.index)).to_numpy(copy=True)
    if "archived_hash" in done:  # rows carried over from an archive keep the machine they ran on
        second = second | (done["archived_hash"].notna()
                           & (done["archived_hash"] != done["statepoint_hash"])).to_numpy()
    assert int((~second).sum()) == 64

    def hashes_of(records: pd.DataFrame) -> set[str]:
        ricecal.sim.deck.mixture_for.cache_clear()  # clumps cached by other tests were built in another order
        ricecal.sim.deck._clump_files.cache_clear()
        seen = set()
        for path in sorted(PAPER.glob("*.yaml")):
            design = load_design(path)
            for sp in statepoints(design):
                hit = records[(records["design"] == design.name) & (records["variant"] == variant_of(design))
                              & (records["seed"] == sp.seed)
                              & np.isclose(records["friction_rr"], sp.factors.friction_rr, rtol=0, atol=1e-9)
                              & np.isclose(records["rolling_rr"], sp.factors.rolling_rr, rtol=0, atol=1e-9)]
                if len(hit):
                    assert prepare(sp, tmp_path).hash == hit["archived_hash"].iloc[0], (path.name, sp.seed)
                    seen.add(hit["archived_hash"].iloc[0])
        ricecal.sim.deck.mixture_for.cache_clear()
        ricecal.sim.deck._clump_files.cache_clear()
        return seen

    first_machine = archive[~second]
    assert hashes_of(first_machine) == set(first_machine["archived_hash"])
    assert (first_machine["archived_hash"] == first_machine["statepoint_hash"]).all()  # today's hashes too
    with monkeypatch.context() as m:
        m.setattr(ricecal.model.grain, "_dot3", _plain_dot3)
        second_machine = archive[second]
        assert hashes_of(second_machine) == set(second_machine["archived_hash"])
