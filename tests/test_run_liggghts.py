"""End to end with the real LIGGGHTS at small particle counts, through the CLI.

The small rig (campaigns/test-small.yaml, ~150 clumps, outlet 12 mm above the plate)
checks the pipeline — fill, gate, discharge, jam handling, settle, AOR — not the
paper's physics: a pile of 150 grains is a few grains high.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess

import pandas as pd
import pytest

from conftest import needs_liggghts, write_design

pytestmark = [pytest.mark.liggghts, needs_liggghts]

RICECAL = shutil.which("ricecal") or "ricecal"


def _ricecal(*args: str, env: dict | None = None, timeout: float = 900) -> subprocess.CompletedProcess:
    return subprocess.run([RICECAL, *args], capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, **(env or {})}, stdin=subprocess.DEVNULL)


def test_small_funnel_two_seeds_then_rerun_runs_nothing(tmp_path):
    design = write_design(tmp_path)
    proc = _ricecal("run", str(design), "--workers", "2", "--no-progress")
    assert proc.returncode == 0, proc.stderr[-2000:]
    table = pd.read_csv(tmp_path / "out" / "results.csv")
    assert len(table) == 2 and set(table["seed"]) == {1, 2}
    for _, row in table.iterrows():
        assert row["status"] == "ok"
        assert row["discharged_fraction"] == 1.0          # the funnel drained
        assert row["n_grains"] <= 150 and row["n_lost_grains"] == 0
        assert row["pile_height_mm"] > 5.0                 # a pile exists: more than two grain thicknesses
        assert row["base_radius_mm"] > 10.0
        assert 15.0 <= row["aor_deg"] <= 60.0              # plausible angle of repose
        assert bool(row["settled"])
        assert row["liggghts_version"].startswith("LIGGGHTS")
    spread = table["aor_deg"].max() - table["aor_deg"].min()
    print(f"\nsmall rig AOR by seed: {dict(zip(table['seed'], table['aor_deg'].round(2)))}; "
          f"seed-to-seed spread {spread:.2f} deg")
    assert "seed spread over 2 seeds" in proc.stdout
    for h in table["statepoint_hash"]:
        run_dir = tmp_path / "out" / h
        for name in ("statepoint.json", "in.deck", "log.liggghts", "result.json", "final.dump", "funnel.stl"):
            assert (run_dir / name).is_file(), name
        assert json.loads((run_dir / "result.json").read_text())["statepoint_hash"] == h

    mtimes = {h: (tmp_path / "out" / h / "result.json").stat().st_mtime_ns for h in table["statepoint_hash"]}
    again = _ricecal("run", str(design), "--no-progress")
    assert again.returncode == 0, again.stderr
    assert again.stdout.count("(done before)") == 2
    assert "runs to do" not in again.stderr
    assert all((tmp_path / "out" / h / "result.json").stat().st_mtime_ns == m for h, m in mtimes.items())


def test_jammed_outlet_is_tapped_then_recorded_as_jammed(tmp_path):
    design = write_design(tmp_path, rig={"outlet_diameter_mm": 8, "tube_length_mm": 10, "outlet_height_mm": 30,
                                         "cone_half_angle_deg": 30, "top_diameter_mm": 60, "plate_radius_mm": 60},
                          jam={"stall_time_s": 0.1, "max_taps": 1}, seeds=[1])
    proc = _ricecal("run", str(design), "--no-progress")
    assert proc.returncode == 0, proc.stderr[-2000:]
    (row,) = pd.read_csv(tmp_path / "out" / "results.csv").to_dict("records")
    assert row["status"] == "jammed"
    assert row["taps"] == 1
    assert 0.0 <= row["discharged_fraction"] < 1.0
    assert pd.isna(row["aor_deg"])                         # never an AOR for a jammed run
    assert "jammed" in proc.stdout


def test_a_tap_that_throws_grains_out_fails_the_run_and_names_the_tap(tmp_path):
    # a 15 mm shake of a jammed 8 mm outlet is violent enough to eject grains from the box
    design = write_design(tmp_path, rig={"outlet_diameter_mm": 8, "tube_length_mm": 10, "outlet_height_mm": 30,
                                         "cone_half_angle_deg": 30, "top_diameter_mm": 60, "plate_radius_mm": 60},
                          jam={"stall_time_s": 0.1, "max_taps": 1, "tap_amplitude_mm": 15.0, "tap_period_s": 0.01},
                          seeds=[1])
    proc = _ricecal("run", str(design), "--no-progress")
    (row,) = pd.read_csv(tmp_path / "out" / "results.csv").to_dict("records")
    assert row["status"] == "failed", row
    assert "tap 1" in row["error"] and "jam.tap_amplitude_mm" in row["error"]
    assert proc.returncode != 0


def test_missing_binary_is_one_clear_error(tmp_path):
    design = write_design(tmp_path, seeds=[7])
    proc = _ricecal("run", str(design), env={"RICECAL_LIGGGHTS": "/nonexistent/liggghts"})
    assert proc.returncode == 3
    lines = proc.stderr.strip().splitlines()
    assert lines[-1].startswith("ricecal: LIGGGHTS command") and "RICECAL_LIGGGHTS" in lines[-1]
    assert "Traceback" not in proc.stderr


def test_liggghts_failure_is_recorded_and_batch_goes_on(tmp_path):
    # a command that exists but is not LIGGGHTS: every run fails, each is recorded with its log tail
    design = write_design(tmp_path, seeds=[11, 12])
    proc = _ricecal("run", str(design), "--no-progress", env={"RICECAL_LIGGGHTS": "false"})
    assert proc.returncode == 3
    table = pd.read_csv(tmp_path / "out" / "results.csv")
    assert list(table["status"]) == ["failed", "failed"]
    assert "run(s) failed" in proc.stderr.strip().splitlines()[-1]


def test_plate_coefficients_and_cohesion_run_in_liggghts(tmp_path):
    """The optional contact terms are real deck options: LIGGGHTS accepts and runs them."""
    design = write_design(tmp_path, contact={"rolling_friction": "cdt", "rolling_lever": "edem", "plate_friction": 0.25,
                                             "plate_rolling_friction": 0.02, "cohesion": "sjkr",
                                             "cohesion_energy_density_rr": 2e3,
                                             "cohesion_energy_density_rs": 1e3}, seeds=[1])
    proc = _ricecal("run", str(design), "--no-progress")
    assert proc.returncode == 0, proc.stderr[-2000:]
    (row,) = pd.read_csv(tmp_path / "out" / "results.csv").to_dict("records")
    assert row["status"] in ("ok", "jammed"), row
    deck = next((tmp_path / "out").glob("*/in.deck")).read_text()
    assert "primitive type 3" in deck and "cohesion sjkr rolling_friction cdt" in deck
    assert "variable edem_rolling_rr" in deck  # EDEM-lever rolling coefficients, scaled in the deck
    log = next((tmp_path / "out").glob("*/log.liggghts")).read_text()
    assert "RICECAL done" in log
    run_dir = next((tmp_path / "out").glob("*/result.json")).parent
    res = json.loads((run_dir / "result.json").read_text())
    given = json.loads((run_dir / "statepoint.json").read_text())["statepoint"]["factors"]["rolling_rr"]
    assert res["rolling_lever_ratio_rr"] > 2.0  # a clump's lever to its centre is longer than r1 r2/(r1+r2)
    assert res["liggghts_rolling_rr"] == float(f"{res['rolling_lever_ratio_rr'] * given:.6g}")  # the deck's value
    assert f"variable rolling_rr      equal {res['liggghts_rolling_rr']}\n" in deck
    plate_rp = float(f"{res['rolling_lever_ratio_rs'] * 0.02:.6g}")  # plate_rolling_friction 0.02, EDEM lever
    assert f"variable rolling_rp      equal {plate_rp}\n" in deck



def test_polydisperse_and_broken_mixture_settles_in_liggghts(tmp_path):
    """Size classes (Table 1 HWR spread) and 20 % broken grains: four clump templates in one pour."""
    import numpy as np

    from ricecal.model.grain import GrainDims, grain_mixture, read_multisphere
    from ricecal.measure.profile import read_dump

    grain = {"length_mm": 6.83, "width_mm": 1.98, "thickness_mm": 1.70,
             "length_sd_mm": 0.26, "width_sd_mm": 0.10, "thickness_sd_mm": 0.07}
    sample = {"label": "HWR", "grain": grain, "spheres_per_grain": 9, "broken_fraction": 0.2}
    design = write_design(tmp_path, sample=sample, fill_mass_g=1.8, seeds=[1])
    proc = _ricecal("run", str(design), "--no-progress")
    assert proc.returncode == 0, proc.stderr[-2000:]
    (run_dir,) = [p.parent for p in (tmp_path / "out").glob("*/result.json")]
    res = json.loads((run_dir / "result.json").read_text())
    assert res["status"] == "ok", res
    # the mixture's number-mean grain: fill mass / grains = 1 / sum(mass fraction / grain mass)
    mix = grain_mixture(GrainDims(**grain), 9, broken_fraction=0.2)
    mean_mg = 1.0 / sum(t.mass_fraction / (t.clump.mass_kg(1450.0) * 1e6) for t in mix)
    assert res["grain_mass_mg"] == pytest.approx(mean_mg, rel=1e-9)
    assert res["n_grains"] == res["n_grains_requested"] == round(1800.0 / mean_mg) == 129
    assert res["n_spheres_per_grain"] == 9 and res["n_lost_grains"] == 0
    # every template was inserted: each clump file's radii are in the dump (written to 6 digits) ...
    dump = read_dump(run_dir / "final.dump")
    files = ["clump_small.txt", "clump.txt", "clump_large.txt", "clump_broken.txt"]
    template_radii = [read_multisphere(run_dir / f)[:, 3] for f in files]
    for f, rs in zip(files, template_radii):
        assert all(np.isclose(dump.radii_m, r, rtol=2e-5).any() for r in rs), f
    known = np.concatenate(template_radii)
    assert all(np.isclose(known, r, rtol=2e-5).any() for r in np.unique(dump.radii_m))
    # ... and each clump is one of them (told apart by its end sphere, the smallest; mean and broken
    # grains share the largest): about 129 x (0.113, 0.452, 0.113, 0.322) of each
    ends = np.array([rs.min() for rs in template_radii])
    kinds = [int(np.argmin(abs(ends - dump.radii_m[dump.mol == m].min()))) for m in np.unique(dump.mol)]
    counts = np.bincount(kinds, minlength=4)
    assert counts.sum() == 129 and counts.min() > 0, counts


def test_probe_dumps_the_chosen_steps_and_ricecal_stability_reads_them(tmp_path):
    """simulation.probe: LIGGGHTS writes the dumps at exactly the steps asked, in the columns that
    `ricecal stability` reads, without changing the run (same result as without the probe)."""
    sim = {"dt_fraction": 0.25, "settle_velocity_mm_s": 2.0, "max_settle_time_s": 1.5}
    for d in ("plain", "probed"):
        (tmp_path / d).mkdir()
    plain = write_design(tmp_path / "plain", simulation=sim, seeds=[1])
    probed = write_design(tmp_path / "probed", simulation={**sim, "probe": {"from_step": 3000, "to_step": 3010,
                                                                            "every": 5}}, seeds=[1])
    for design in (plain, probed):
        proc = _ricecal("run", str(design), "--workers", "2", "--no-progress")
        assert proc.returncode == 0, proc.stderr[-2000:]
    run_dir = next((tmp_path / "probed" / "out").glob("*/result.json")).parent
    assert sorted(p.name for p in run_dir.glob("probe.*.txt")) == ["probe.3000.txt", "probe.3005.txt",
                                                                  "probe.3010.txt"]
    dump = (run_dir / "probe.3005.txt").read_text().splitlines()
    assert dump[1] == "3005" and dump[8].split()[2:5] == ["id", "mol", "type"]
    a, b = (pd.read_csv(tmp_path / d / "out" / "results.csv").iloc[0] for d in ("plain", "probed"))
    assert a["statepoint_hash"] != b["statepoint_hash"] and a["status"] == b["status"] == "ok"
    assert (a["aor_deg"], a["n_grains"], a["sim_time_s"]) == (b["aor_deg"], b["n_grains"], b["sim_time_s"])
    mol = dump[9].split()[1]
    proc = _ricecal("stability", str(run_dir), str(run_dir / "probe.3005.txt"), "--mol", mol)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert f"clump {mol}" in proc.stdout and "critical dt_fraction" in proc.stdout
