"""The committed calibration records (docs/calibration/<rice>/) regenerate the committed tables.

Each folder holds the archived runs of ``campaigns/<rice>.yaml`` (``runs/``: statepoint.json and
result.json per run) and the report and tables ``ricecal report`` made from them. Restored into an
empty run store, the same runs must give the same tables: a record edited by hand, a table
regenerated from other runs, or a change to the chain that moves a committed number fails here.
No simulation runs (``ricecal report`` runs nothing).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pandas as pd
import pytest
import yaml

from ricecal.calibrate.chain import run_campaign
from ricecal.model.design import load_design
from ricecal.sim.store import RunStore, restore_runs

ROOT = Path(__file__).resolve().parents[1]
RECORDS = sorted(p.parent for p in (ROOT / "docs" / "calibration").glob("*/runs"))
#: Reports of an earlier form of a campaign, kept beside its records: (report folder, its design
#: file, the records folder whose runs it reads).
ARCHIVED = [(ROOT / "docs" / "calibration" / "hwr" / "first-ccd", ROOT / "campaigns" / "archive" / "hwr-first-ccd.yaml",
             ROOT / "docs" / "calibration" / "hwr" / "runs")]
#: The multi-view campaigns' reports (campaigns/multiview/<rice>.yaml), on the same records.
MULTIVIEW = [(f / "multiview", ROOT / "campaigns" / "multiview" / f"{f.name}.yaml", f / "runs") for f in RECORDS
             if (f / "multiview").is_dir()]
REPORTS = [(f, ROOT / "campaigns" / f"{f.name}.yaml", f / "runs") for f in RECORDS] + \
          ARCHIVED + MULTIVIEW


def test_there_are_committed_records():
    assert RECORDS, "docs/calibration/<rice>/runs is missing: `make calibration-records` writes it"


@pytest.mark.parametrize("folder,src,records", REPORTS, ids=[str(f.relative_to(ROOT / "docs" / "calibration"))
                                                               for f, _, _ in REPORTS])
def test_committed_records_regenerate_the_committed_tables(folder, src, records, tmp_path, monkeypatch):
    doc = yaml.safe_load(src.read_text())
    monkeypatch.chdir(tmp_path)   # the checkout's layout, as the committed report names it: campaigns/<rice>.yaml
    design_path = tmp_path / src.relative_to(ROOT)
    design_path.parent.mkdir(parents=True)
    design_path.write_text(yaml.safe_dump(doc, sort_keys=False))
    design = load_design(design_path.relative_to(tmp_path))
    restored = restore_runs(records, RunStore(design.output_dir))
    assert len(restored) == len(list(records.iterdir()))
    run_campaign(design, None, 1, progress=False, stored_only=True, out=tmp_path / "report")
    tables = sorted(folder.glob("*.csv"))
    assert any(t.name == "runs.csv" for t in tables)
    for table in tables:
        want, got = pd.read_csv(table), pd.read_csv(tmp_path / "report" / table.name)
        pd.testing.assert_frame_equal(got, want, check_exact=False, rtol=1e-9, obj=str(table.relative_to(ROOT)))
    for summary in sorted(folder.glob("*.json")):
        _assert_close(json.loads((tmp_path / "report" / summary.name).read_text()), json.loads(summary.read_text()),
                      str(summary.relative_to(ROOT)))
    # the report's words and layout; its numbers are the tables' above (printed, so compared there)
    html = [_skeleton((d / "report.html").read_text()) for d in (folder, tmp_path / "report")]
    assert html[1] == html[0], f"{folder.name}/report.html differs from what its runs give: `make calibration-records`"
    runs = pd.read_csv(folder / "runs.csv")
    done = runs[runs["status"] != "not run yet"]
    assert set(done["statepoint_hash"]) <= {p.name for p in records.iterdir()}


@pytest.mark.parametrize("folder", RECORDS, ids=[p.name for p in RECORDS])
def test_a_verified_campaign_commits_its_material_as_export_writes_it(folder, tmp_path):
    """Once the verification (and its refinement, where one runs) finished, material/ holds
    `ricecal export --from-campaign` of the records."""
    from ricecal.calibrate.export import export_material
    from ricecal.paper.calibrated import MULTIVIEW, calibration_folder, verified

    if not verified(folder) and not verified(folder / MULTIVIEW):
        assert not (folder / "material").exists(), "material/ of a campaign whose verification is not finished"
        return
    src = calibration_folder(folder)     # the multi-view calibration once it is verified
    design = ROOT / "campaigns" / (f"{MULTIVIEW}/{folder.name}.yaml" if src != folder else f"{folder.name}.yaml")
    ex = export_material(load_design(design), tmp_path, from_campaign=src)
    assert sorted(p.name for p in (folder / "material").iterdir()) == \
        sorted(p.name for p in (ex.include, ex.clump, ex.json, ex.verify)), "material/ holds files export does not write"
    for path in (ex.include, ex.clump, ex.json, ex.verify):
        committed = folder / "material" / path.name
        assert committed.is_file(), f"{committed.relative_to(ROOT)} missing: `make calibration-records`"
        assert committed.read_text() == path.read_text(), f"{committed.relative_to(ROOT)} is not what the records give"


def _skeleton(html: str) -> str:
    return re.sub(r"[-+]?\d+(\.\d+)?(e[-+]?\d+)?", "#", html)


def _assert_close(got, want, where: str) -> None:
    """JSON values equal, numbers to a relative 1e-9 (another numpy or statsmodels version)."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and got.keys() == want.keys(), f"{where}: keys {sorted(got)} != {sorted(want)}"
        for k in want:
            _assert_close(got[k], want[k], f"{where}.{k}")
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), f"{where}: {got!r} != {want!r}"
        for i, (g, w) in enumerate(zip(got, want)):
            _assert_close(g, w, f"{where}[{i}]")
    elif isinstance(want, float) and not isinstance(got, bool) and isinstance(got, (int, float)):
        assert got == pytest.approx(want, rel=1e-9, abs=1e-12, nan_ok=True), f"{where}: {got} != {want}"
    else:
        assert got == want, f"{where}: {got!r} != {want!r}"


def test_the_readme_states_what_the_committed_records_hold():
    """The README's "Calibrated parameters" table is the one the committed records give, not typed."""
    from ricecal.paper.calibrated import readme_block, section

    folders = {rice: ROOT / "docs" / "calibration" / rice.lower() for rice in ("HWR", "DWR")}
    assert readme_block(ROOT / "README.md") == section(folders), \
        "README.md is behind docs/calibration/: run `ricecal calibrated-readme README.md`"


def test_the_readme_advice_is_short_and_says_each_caveat_once():
    """One block per rice (use, fixed by the AOR, how sure, check it), the shared caveat once, at most
    200 words of prose for both rices, numbers rounded as a person writes them."""
    from ricecal.paper.advice import word_count
    from ricecal.paper.calibrated import readme_block

    block = readme_block(ROOT / "README.md")
    prose = "\n".join(ln for ln in block.splitlines() if not ln.startswith("|"))
    assert word_count(prose) <= 200
    for rice in ("HWR", "DWR"):
        assert f"**{rice}**" in prose and f"material/{rice}-verify.yaml" in prose
    assert prose.count("One angle fixes one combination") == 1 and prose.count("**How sure**") == 2
    assert not re.search(r"\d\.\d{5,}", prose) and not re.search(r"(?<![.\d])\d{4,}\b", prose)  # 0.0155, not 0.015455; no "2828 runs"


def test_word_count_leaves_out_tables_code_and_link_targets():
    from ricecal.paper.advice import word_count

    assert word_count("| a | b |\nTwo words") == 2
    assert word_count("Run `ricecal run x.yaml` in [the folder](docs/a/b/) now.") == 5


def _screening(selected, rule, p):
    keys = ["poisson_ratio", "density_kg_m3", "shear_modulus_mpa", "restitution_rr", "friction_rr",
            "rolling_rr", "restitution_rs", "friction_rs", "rolling_rs"]
    return {"selected": selected, "rule": rule, "pb": {"table": [{"key": k, "p": v} for k, v in zip(keys, p)]}}


def test_the_readme_says_which_factors_the_chain_moved_and_why():
    from ricecal.paper.calibrated import moved_factors

    p = [0.7, 0.04, 0.16, 0.34, 0.003, 0.0003, 0.46, 0.21, 0.81]
    assert moved_factors(_screening(["friction_rr", "rolling_rr"], "fixed by campaign.screening.significant", p)) == \
        "X5, X6 (named in the campaign file, campaign.screening.significant; X2 significant but held)"
    assert moved_factors(_screening(["density_kg_m3", "friction_rr", "rolling_rr"], "p < 0.05", p)) == "X2, X5, X6"
    p_dwr = [0.7, 0.4, 0.16, 0.34, 0.08, 0.0003, 0.46, 0.21, 0.81]
    assert moved_factors(_screening(["rolling_rr", "friction_rs"], "p < 0.05", p_dwr)) == \
        "X6, X8 (X8 added, not significant: the CCD needs 2 factors)"
    assert moved_factors(_screening(["friction_rr", "rolling_rr"], "the 2 largest |effect|", p)) == \
        "X5, X6 (the 2 largest |effect|; X2 significant but held)"
    assert moved_factors({}) == "—"


def test_a_solution_not_verified_yet_says_so(tmp_path):
    from ricecal.paper.calibrated import _factor_rows, _value_note

    rows = _factor_rows("HWR", tmp_path, {"friction_rr": 0.5, "rolling_rr": 0.0213}, _value_note(tmp_path))
    assert rows["rolling_rr (X6)"] == "0.0213, the surface's solution, to be verified (EDEM 0.0146)"
    assert _factor_rows("HWR", tmp_path, {"friction_rr": 0.5})["friction_rr (X5)"] == "0.5 (EDEM 0.5)"


def test_a_value_whose_verification_missed_says_so_and_whether_a_refinement_runs(tmp_path):
    import json

    from ricecal.paper.calibrated import _value_note

    def put(name, doc):
        (tmp_path / f"{name}.json").write_text(json.dumps(doc))

    put("verification", {"rel_error_of_mean_pct": 6.18, "verdict": {"error_pct": 6.18, "passed": False}})
    assert _value_note(tmp_path) == ", its verification missed 3 % (below)"
    put("refinement", {"stage": "refinement", "stopped": True, "not_run": 5})
    assert _value_note(tmp_path) == ", its verification missed 3 %; a refinement is under way"
    put("refinement", {"mean_aor_deg": 33.1, "refined_rounds": 1, "verdict": {"error_pct": -3.4}})
    assert _value_note(tmp_path) == ", its verification missed 3 % (below)"
    put("refinement", {"mean_aor_deg": 32.9, "refined_rounds": 1, "verdict": {"error_pct": 1.6}})
    assert _value_note(tmp_path) == ""


def test_the_advice_says_where_ricecal_and_the_paper_s_edem_point_coincide():
    from ricecal.paper.advice import coincides_with_edem

    def _beside_edem(rice, point, iv):
        return "carries over" if coincides_with_edem(rice, point, iv) else "other angles in LIGGGHTS"

    iv = {"factor": "rolling_rr", "low": 0.0, "high": 0.03}
    # HWR's verified point: friction_rr within 5 % of EDEM's 0.5, EDEM's rolling_rr 0.0146 inside the interval
    same = _beside_edem("HWR", {"friction_rr": 0.4966, "rolling_rr": 0.01546}, iv)
    assert "carries over" in same
    # the same point with a tight interval that excludes 0.0146, and a friction 10 % off: the warning
    assert "other angles in LIGGGHTS" in _beside_edem("HWR", {"friction_rr": 0.4966, "rolling_rr": 0.01546},
                                                      iv | {"low": 0.015, "high": 0.016})
    assert "other angles in LIGGGHTS" in _beside_edem("HWR", {"friction_rr": 0.55, "rolling_rr": 0.0146}, iv)
    # DWR: friction_rr held at 0.7 (EDEM 0.55)
    assert "other angles in LIGGGHTS" in _beside_edem("DWR", {"friction_rr": 0.7, "rolling_rr": 0.0703},
                                                      {"factor": "rolling_rr", "low": 0.0, "high": 0.0837})


def test_what_a_second_measurement_adds_is_what_the_records_give():
    """docs/calibration/second-measurement.md: its tables are `ricecal second-measurement` of the records."""
    from ricecal.calibrate.second import second_measurement, second_measurement_markdown

    doc = (ROOT / "docs" / "calibration" / "second-measurement.md").read_text()
    block = doc.split("do not edit -->\n", 1)[1].split("<!-- /second-measurement -->", 1)[0]
    folders = [ROOT / "docs" / "calibration" / r for r in ("hwr", "dwr")]
    assert block == "\n".join(second_measurement_markdown(f, f.name.upper()) for f in folders)
    t = second_measurement(folders[0])
    alone = t[(t["targets"] == "AOR") & (t["lab"] == "lab repeats")].set_index("factor")
    assert alone.loc["rolling_rr", "box_share_pct"] == pytest.approx(100.0)   # the AOR leaves rolling_rr open


def test_the_values_come_from_the_multiview_calibration_once_it_is_verified(tmp_path):
    from ricecal.paper.calibrated import calibration_folder

    rice = tmp_path / "dwr"
    (rice / "multiview").mkdir(parents=True)
    (rice / "verification.json").write_text(json.dumps({"rel_error_of_mean_pct": 2.8, "mean_aor_deg": 34.4}))
    assert calibration_folder(rice) == rice                      # the multi-view chain has not verified yet
    (rice / "multiview" / "verification.json").write_text(json.dumps({"stopped": True}))
    assert calibration_folder(rice) == rice
    (rice / "multiview" / "verification.json").write_text(json.dumps({"rel_error_of_mean_pct": 1.0,
                                                                       "mean_aor_deg": 33.8}))
    assert calibration_folder(rice) == rice / "multiview"
    (rice / "multiview" / "refinement.json").write_text(json.dumps({"stopped": True}))
    assert calibration_folder(rice) == rice                      # its refinement is under way


def test_a_refined_calibration_shows_the_point_it_verified_with_its_signed_error():
    """The DWR multi-view calibration was refined once: its column shows the refined round (the point
    a user takes) with the error's sign, the front view and the azimuthal profile of the same runs,
    and the round before it in a row of its own; the multi-view rows follow the factor rows."""
    from ricecal.paper.calibrated import _refined, section

    folder = ROOT / "docs" / "calibration" / "dwr"
    ref = _refined(folder / "multiview")
    ver = json.loads((folder / "multiview" / "verification.json").read_text())
    assert ref, "the committed DWR multi-view records hold a finished refinement"
    md = section({"DWR": folder})
    rows = {ln.split(" | ")[0].strip("| "): ln.split(" | ")[1].rstrip(" |") for ln in md.splitlines()[2:]
            if ln.startswith("| ")}
    iv, err = ref["interval"], ref["verdict"]["error_pct"]
    assert rows["verification AOR, multi-view"] == (f"{ref['mean_aor_deg']:.2f}° [{iv['ci_low']:.2f}, "
                                                    f"{iv['ci_high']:.2f}] (95 %, {iv['n']} seeds)")
    assert rows["error of the mean vs physical"].startswith(f"{err:+.2f} % (within 3 %")
    assert rows["verification AOR, front (mean of L and R)"].startswith(f"{ref['front']['mean']:.2f}° [")
    assert rows["verification AOR, azimuthal mean"] == f"{ref['azimuthal']['mean']:.2f}°"
    before = rows["before the refinement (beyond the paper)"]
    assert f"{ver['mean_aor_deg']:.2f}°" in before and f"{ver['verdict']['error_pct']:+.2f} %" in before
    assert f"rolling_rr {ver['point']['rolling_rr']:.4g}" in before
    assert f"({err:+.1f} %, {iv['n']} seeds)" in md                    # How sure: the sign kept
    order = list(rows)
    assert order.index("rolling_rr (X6)") < order.index("calibrated on") < order.index("verification AOR, multi-view")
