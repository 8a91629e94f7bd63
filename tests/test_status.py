"""``ricecal status``: where a campaign's runs stand, read from the run store alone.

The stores are the committed 40 g records (docs/calibration/<rice>/runs) restored into a
temporary folder, whole or in part; a run "being made" is a lock held by a real second process.
No simulation runs.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml

from ricecal.calibrate.status import CHAIN, held_locks, so_far, spent, status
from ricecal.model.design import load_design
from ricecal.sim.store import LOCK_NAME, RunStore, restore_runs

ROOT = Path(__file__).resolve().parents[1]
DWR = ROOT / "docs" / "calibration" / "dwr"
RECORDS = sorted(p.parent for p in (ROOT / "docs" / "calibration").glob("*/runs"))


def _design(tmp_path: Path, rice: str):
    doc = yaml.safe_load((ROOT / "campaigns" / f"{rice}.yaml").read_text())
    doc["output"] = str(tmp_path / "runs")
    path = tmp_path / f"{rice}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return load_design(path)


@pytest.mark.parametrize("folder", RECORDS, ids=[p.name for p in RECORDS])
def test_status_of_the_committed_records_is_what_their_tables_say(folder, tmp_path):
    import json

    design = _design(tmp_path, folder.name)
    restore_runs(folder / "runs", RunStore(design.output_dir))
    before = sorted(p.name for p in design.output_dir.iterdir())
    st = status(design)
    assert sorted(p.name for p in design.output_dir.iterdir()) == before, "status wrote into the run store"
    runs = pd.read_csv(folder / "runs.csv")
    assert (st.spent_runs, st.core_hours) == pytest.approx(spent(runs[runs["status"] != "not run yet"]), rel=1e-9)
    camp = json.loads((folder / "campaign.json").read_text())
    done = [s for s in CHAIN if s in camp["stages_done"] and not json.loads((folder / f"{s}.json").read_text()).get("stopped")]
    assert [s for s in st.stages_done if s in CHAIN] == done
    if "verification" in done and st.stage is None:
        assert st.to_come == [] and st.remaining == (0, 0) and "chain finished" in st.text()
    else:
        mine = runs[runs["stage"] == st.stage]
        waiting = int((mine["status"] == "not run yet").sum())
        assert (st.done, st.runs) == (len(mine) - waiting, len(mine))
        assert st.to_come[0].stage == st.stage and st.to_come[0].low == waiting
        assert f"{st.done} of {st.runs} runs done" in st.text()


def test_a_multiview_rerun_part_way_through_the_ccd(tmp_path):
    """The HWR records on the multi-view campaign: the path counts its older runs with their front
    view, the CCD waits for those recorded without a pile (run again), whatever was rerun is done."""
    import json

    doc = yaml.safe_load((ROOT / "campaigns" / "multiview" / "hwr.yaml").read_text())
    doc["output"] = str(tmp_path / "runs")
    (tmp_path / "hwr.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    design = load_design(tmp_path / "hwr.yaml")
    restore_runs(ROOT / "docs" / "calibration" / "hwr" / "runs", RunStore(design.output_dir))
    ccd = list(dict.fromkeys(pd.read_csv(ROOT / "docs" / "calibration" / "hwr" / "ccd_runs.csv")["statepoint_hash"]))
    for h in ccd[:2]:                                       # two CCD runs as the front-view era recorded them
        path = design.output_dir / h / "result.json"
        res = {k: v for k, v in json.loads(path.read_text()).items() if "multiview" not in k and "rerun_" not in k}
        path.write_text(json.dumps(res))
        (design.output_dir / h / "pile.npz").unlink(missing_ok=True)
    have = [h for h in ccd if "aor_multiview_deg" in json.loads((design.output_dir / h / "result.json").read_text())]
    st = status(design)
    assert "steepest_ascent" in st.stages_done
    assert st.stage == "ccd" and (st.done, st.runs) == (len(have), len(ccd)) and len(have) <= len(ccd) - 2
    # the runs made again are timed by their reruns (today's deck on this machine), spent beside the rest
    again = [r["rerun_cpu_time_s"] for r in (json.loads(p.read_text()) for p in design.output_dir.glob("*/result.json"))
             if "rerun_cpu_time_s" in r]
    assert st.rerun_runs == len(again) and st.rerun_core_hours == pytest.approx(sum(again) / 3600)
    if len(again) >= 3:
        assert sorted(st.estimate_per_run_s) == pytest.approx(sorted(again))
        assert f"the {len(again)} runs made again" in st.text() and "made again:" in st.text()


def test_a_campaign_part_way_through_its_screening(tmp_path):
    """17 of DWR's 20 PB runs restored: 3 to go, then the whole rest of the chain and the adaptive search."""
    design = _design(tmp_path, "dwr")
    screening = pd.read_csv(DWR / "screening_runs.csv")
    keep = set(screening["statepoint_hash"][:17])
    part = tmp_path / "part"
    part.mkdir()
    for h in keep:
        (part / h).symlink_to(DWR / "runs" / h)
    restore_runs(part, RunStore(design.output_dir))
    st = status(design)
    assert (st.stage, st.done, st.runs, st.running) == ("screening", 17, 20, [])
    by = {t.stage: t for t in st.to_come}
    assert (by["screening"].low, by["screening"].high) == (3, 3)
    assert (by["steepest_ascent"].low, by["steepest_ascent"].high) == (6, 12)   # 6 steps, extend 6, one seed
    assert (by["ccd"].low, by["ccd"].high) == (10, 19)   # 2 factors: 13 (3 may be path steps); 3 factors: 19
    assert (by["verification"].low, by["verification"].high) == (5, 5)
    assert by["adaptive"].high == 15                     # its budget
    lo, hi = st.remaining
    assert lo == 3 + 6 + 10 + 5 + by["adaptive"].low and hi == 3 + 12 + 19 + 5 + 15
    kept = screening.set_index("statepoint_hash").loc[sorted(keep)]
    assert kept["cpu_time_s"].isna().all()    # runs made before ricecal measured CPU time: timed by their wall time
    assert st.remaining_core_hours()[0] == pytest.approx(lo * kept["wall_time_s"].mean() / 3600)
    # on 2 workers a stage of n runs takes ceil(n / 2) run times: 3 PB runs take 2, not 1.5
    low_rounds = sum(-(-t.low // 2) for t in st.to_come)
    assert st.remaining_wall_hours(2)[0] == pytest.approx(low_rounds * kept["wall_time_s"].mean() / 3600)
    assert st.timed_by == "wall"
    text = st.text(workers=2)
    assert "Plackett-Burman screening, 17 of 20 runs done, 0 running, 3 waiting" in text and "h on 2 workers" in text
    assert "(wall " in text and "over the 17 runs that recorded it" in text
    # what the finished PB runs gave, in the design's order, the latest 8 on the line
    ran = screening[screening["statepoint_hash"].isin(keep)]
    assert st.so_far == [f"point {r.point} {r.aor_deg:.1f}°" if r.status == "ok" else f"point {r.point} {r.status}"
                         for r in ran.itertuples()]     # DWR's PB run 17 failed (no AOR)
    assert f"  so far (target 33.46°): 9 earlier, {', '.join(st.so_far[-8:])}" in text


def test_what_remains_is_timed_by_the_runs_after_the_screening():
    """The screening's high-friction corners run longest (grains hang up in the outlet): once 3
    runs after it have recorded their CPU time, the estimate scales by those."""
    from ricecal.calibrate.status import Status

    screening, later = [3600.0] * 4, [1200.0, 1000.0, 1100.0]
    st = Status("x", 0, 10, cpu_per_run_s=screening + later, campaign=False,
                estimate_per_run_s=later, estimate_from="the mean CPU time of the 3 runs after the screening, 18 min")
    assert st.remaining_core_hours() == pytest.approx((10 * 1100 / 3600,) * 2)
    assert st.remaining_wall_hours(2) == pytest.approx((5 * 1100 / 3600,) * 2)
    assert "(at the mean CPU time of the 3 runs after the screening, 18 min)" in st.text(workers=2)
    plain = Status("x", 0, 10, cpu_per_run_s=screening + later, campaign=False)
    assert plain.remaining_core_hours()[0] == pytest.approx(10 * (4 * 3600 + 3300) / 7 / 3600)
    assert "after the screening" not in plain.text()


def test_the_hwr_records_estimate_by_the_path_runs(tmp_path):
    """HWR's screening and path restored: the CCD is next, timed by the 6 path runs, not the PB's."""
    hwr = ROOT / "docs" / "calibration" / "hwr"
    design = _design(tmp_path, "hwr")
    runs = pd.read_csv(hwr / "runs.csv").drop_duplicates("statepoint_hash")
    runs = runs[runs["stage"].isin(["screening", "steepest_ascent"])]
    part = tmp_path / "part"
    part.mkdir()
    for h in runs["statepoint_hash"]:
        (part / h).symlink_to(hwr / "runs" / h)
    restore_runs(part, RunStore(design.output_dir))
    st = status(design)
    path = runs[runs["stage"] == "steepest_ascent"]
    assert st.stage == "ccd" and path["cpu_time_s"].notna().all() and len(path) == 6
    assert sorted(st.estimate_per_run_s) == pytest.approx(sorted(path["cpu_time_s"]))
    assert st.remaining_core_hours()[0] == pytest.approx(st.remaining[0] * path["cpu_time_s"].mean() / 3600)
    assert "the 6 runs after the screening" in st.text()


@pytest.mark.skipif(not Path("/proc/locks").is_file(), reason="the kernel's lock table is Linux's /proc/locks")
def test_a_run_whose_lock_another_process_holds_is_running(tmp_path):
    design = _design(tmp_path, "dwr")
    screening = pd.read_csv(DWR / "screening_runs.csv")
    first, busy = screening["statepoint_hash"][0], screening["statepoint_hash"][1]
    part = tmp_path / "part"
    part.mkdir()
    (part / first).symlink_to(DWR / "runs" / first)
    store = RunStore(design.output_dir)
    restore_runs(part, store)
    d = store.run_dir(busy)
    d.mkdir(parents=True)
    (d / "discharge.txt").write_text("0.9 23697 23697 1.5e-10\n0.92 23670 23697 3.9e-09\n1.5 11848 23697 2e-8\n")
    # the lock holder starts its engine (here a sleep) in the run's directory, as a worker does
    holder = subprocess.Popen([sys.executable, "-c", "import fcntl, subprocess, sys, time\n"
                               f"f = open({str(d / LOCK_NAME)!r}, 'a+'); fcntl.flock(f, fcntl.LOCK_EX)\n"
                               f"e = subprocess.Popen(['sleep', '120'], cwd={str(d)!r})\n"
                               "print('locked', e.pid, flush=True); e.wait()"], stdout=subprocess.PIPE, text=True)
    said = []
    try:
        said = holder.stdout.readline().split()
        assert said[0] == "locked"
        if "FLOCK" not in Path("/proc/locks").read_text():
            pytest.skip("this kernel's /proc/locks does not list flock locks (a sandboxed /proc)")
        assert holder.pid in held_locks().values()
        st = status(design)
        assert [r.hash for r in st.running] == [busy] and st.running[0].pid == holder.pid
        assert st.running[0].engine_pid == int(said[1]) and f"LIGGGHTS pid {said[1]}," in st.text()
        assert st.running[0].sim_time_s == pytest.approx(1.5) and st.running[0].out_fraction == pytest.approx(0.5, abs=1e-4)
        assert "1 running, 18 waiting" in st.text() and "simulated 1.50 s, 50% out of the funnel" in st.text()
    finally:
        if len(said) > 1:
            with contextlib.suppress(ProcessLookupError):
                os.kill(int(said[1]), signal.SIGKILL)
        holder.kill()
        holder.wait()
    time.sleep(0.1)
    assert status(design).running == []      # released: waiting again, not running


def test_status_of_a_plain_design_and_the_cli(tmp_path, capsys):
    from ricecal.cli import main

    doc = yaml.safe_load((ROOT / "campaigns" / "test-small.yaml").read_text())
    doc["output"] = str(tmp_path / "runs")
    path = tmp_path / "small.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    st = status(load_design(path))
    n = len(load_design(path).seeds)
    assert (st.done, st.runs, st.remaining) == (0, st.runs, (st.runs, st.runs)) and st.runs >= n
    assert main(["status", str(path)]) == 0
    out = capsys.readouterr().out
    assert f"0 of {st.runs} run" in out and "no run has finished yet" in out
    assert main(["status", str(tmp_path / "missing.yaml")]) == 2
    # a time-step study of the design: its runs at every step
    assert status(load_design(path), dt_fractions=(0.25, 0.5)).runs == 2 * st.runs
    assert main(["status", str(path), "--dt", "0.25", "0.5"]) == 0
    assert f"0 of {2 * st.runs} run" in capsys.readouterr().out
    assert main(["status", str(ROOT / "campaigns" / "ci.yaml"), "--dt", "0.25"]) == 2  # a campaign: refused


def test_a_refinement_is_to_come_only_as_far_as_its_rounds_allow():
    from ricecal.calibrate.spec import parse_campaign
    from ricecal.calibrate.status import _to_come

    design = load_design(ROOT / "campaigns" / "hwr.yaml")
    spec = parse_campaign({"target_aor_deg": 32.38, "verification": {"replicates": 5, "refine": 2}}, "x.yaml")
    done = {s: {} for s in ("screening", "steepest_ascent", "ccd", "target")}
    come = {t.stage: t for t in _to_come(spec, design, done, "verification", 5)}
    assert (come["verification"].low, come["verification"].high) == (5, 5)
    assert (come["refinement"].low, come["refinement"].high) == (0, 10) and "only if the verification misses" in \
        come["refinement"].describe()
    done["verification"] = {}
    now = {t.stage: t for t in _to_come(spec, design, done, "refinement", 3, current_record={"round": 2})}
    assert (now["refinement"].low, now["refinement"].high) == (3, 8)     # this round's 3, then one more round of 5
    last = {t.stage: t for t in _to_come(spec, design, done, "refinement", 5, current_record={"round": 3})}
    assert (last["refinement"].low, last["refinement"].high) == (5, 5)
    plain = parse_campaign({"target_aor_deg": 32.38}, "x.yaml")           # refine 0: the paper's chain, no such stage
    assert "refinement" not in {t.stage for t in _to_come(plain, design, done, "verification", 3)}


def test_so_far_names_path_steps_and_verification_seeds():
    runs = pd.DataFrame({"point": [1, 2, 3], "seed": [10007, 10009, 10037], "status": ["ok", "jammed", "not run yet"],
                         "aor_deg": [29.845, float("nan"), float("nan")]})
    assert so_far("steepest_ascent", runs) == ["step 1 29.8°", "step 2 jammed"]
    assert so_far("ccd", runs.assign(aor_deg=[29.845, 41.26, None])) == ["point 1 29.8°", "point 2 41.3° (jammed)"]
    assert so_far("verification", runs) == ["seed 10007 29.8°", "seed 10009 jammed"]
    assert so_far("refinement", runs.assign(round=2)) == ["round 2 seed 10007 29.8°", "round 2 seed 10009 jammed"]
    assert so_far("ccd", runs.iloc[:0]) == [] and so_far("ccd", None) == []


def test_what_remains_of_a_campaign_measured_again_is_timed_by_its_reruns(tmp_path):
    """DWR's multi-view records: the runs made again on today's deck time what is still to come."""
    import json

    doc = yaml.safe_load((ROOT / "campaigns" / "multiview" / "dwr.yaml").read_text())
    doc["output"] = str(tmp_path / "runs")
    (tmp_path / "dwr.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    design = load_design(tmp_path / "dwr.yaml")
    restore_runs(ROOT / "docs" / "calibration" / "dwr" / "runs", RunStore(design.output_dir))
    again = [r["rerun_cpu_time_s"] for r in (json.loads(p.read_text()) for p in design.output_dir.glob("*/result.json"))
             if "rerun_cpu_time_s" in r]
    assert len(again) >= 13                                  # the whole CCD was made again
    st = status(design)
    assert st.rerun_runs == len(again)
    if st.stage is not None:                                 # still running: what remains is timed by them
        assert sorted(st.estimate_per_run_s) == pytest.approx(sorted(again))
    assert f"made again: {len(again)} runs, {sum(again) / 3600:.1f} core-hours" in st.text()


def test_a_verification_that_adds_seeds_shows_its_interval_and_the_chance_the_rest_settle_it():
    """status.verification_progress: the current round's mean and 95 % interval against the target,
    and the chance (verdict.settle_chance) that the runs it may grow to settle it."""
    from ricecal.calibrate.spec import parse_campaign
    from ricecal.calibrate.status import verification_progress
    from ricecal.calibrate.verdict import settle_chance

    spec = parse_campaign({"target_aor_deg": 33.46, "verification": {"replicates": 5, "max_replicates": 15}}, "x.yaml")
    edge = [34.84, 33.24, 30.92, 32.16, 32.13, 32.58, 31.56]            # the DWR round's first seven
    runs = pd.DataFrame({"seed": range(9), "aor_deg": edge + [float("nan")] * 2,
                         "status": ["ok"] * 7 + ["not run yet"] * 2})
    text = verification_progress("verification", runs, spec)
    assert text.startswith("mean 32.49° (-2.90 %), 95 % interval") and "7 runs" in text
    assert f"the chance that 15 runs settle it {100 * settle_chance(edge, 33.46, 15):.0f} %" in text
    assert "no more seeds" not in text                    # two are still running: the rule judges after them
    done = runs.iloc[:7]
    assert text.split("%")[0] == verification_progress("verification", done, spec).split("%")[0]
    assert "below campaign.verification.futility 0.05: no more seeds" in verification_progress("verification", done, spec)
    calm = pd.DataFrame({"aor_deg": [33.4, 33.5, 33.6, 33.3, 33.5], "status": ["ok"] * 5})
    assert verification_progress("verification", calm, spec).endswith("on one side of each edge of 3 %: no seed added")
    # a later round: its own runs only; other stages, and rounds that add no seeds, say nothing
    rounds = pd.concat([runs.assign(round=1), calm.assign(round=2)], ignore_index=True)
    assert "5 runs" in verification_progress("refinement", rounds, spec)
    assert verification_progress("ccd", runs, spec) == ""
    assert verification_progress("verification", runs, parse_campaign({"target_aor_deg": 33.46}, "x.yaml")) == ""
