"""ricecal.sim.stability: the linearised LIGGGHTS time step, on analytic cases and on the blow-up of a real run.

tests/data/blowup/dwr.18890.txt and dwr.18896.txt are two steps of LIGGGHTS' own dump (`dump custom`,
every atom within 8 mm of (5, 4, 2) mm) from rerunning runs/paper/c3f3e951b7140f42 (DWR, Table 6
step 6, seed 1, dt 0.5 t_R) unchanged but for the dump; the rerun reproduced the original's
discharge record to the last digit and blew up at the same step: the largest sphere force grew
from 0.12 N (step 18896) to 170 N (18916), and 1727 of 13769 spheres were left in the box at 18958.
Clump 114 falls onto clump 553, which lies on the plate.

dwr11.23050.txt: the same for runs/paper/38c274d945e6e4da (the 11-sphere DWR clump, Table 6 step 4,
seed 1, dt 0.5 t_R), cut to the whole clumps within 7 mm of clump 323; force 0.06 N at step 23040,
1.0 N at 23058, 31 N at 23061.

hwr.38660.txt and hwr.38680.txt: the same for runs/paper/1697fdbf7dd96362 (HWR, Table 6 step 3,
seed 2, dt 0.5 t_R), cut to the whole clumps with a sphere within 7 mm of clump 106 (the cut
gives the same result as the whole dump). There the largest sphere force grew from 0.14 N (step
38660) to 0.49 N (38685) and 17 N (38692); 22 068 spheres became 54 within the next 0.02 s.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from ricecal.cli import main
from ricecal.model.design import load_design
from ricecal.sim.deck import derive
from ricecal.measure.dumpio import read_dump
from ricecal.errors import InputError
from ricecal.model.factors import Factors
from ricecal.model.grain import Clump
from ricecal.model.particles import Particles
from ricecal.calibrate.timestep import lowest_restitution, time_step_warning
from ricecal.sim.stability import (MEASURED_CRITICAL_DT, ContactMaterials, cluster_stability, leapfrog_growth,
                               least_stable, load_run)
from ricecal.sim.statepoint import statepoints

ROOT = Path(__file__).resolve().parent
BLOWUP = ROOT / "data" / "blowup"


def _scalar(omega_dt: float, g: float) -> float:
    """Growth of one oscillator, dt = 1: ω dt = omega_dt, damping gain c dt / m = g."""
    return leapfrog_growth(np.eye(1), np.array([[omega_dt ** 2]]), np.array([[g]]), 1.0)


def test_leapfrog_boundary_undamped_and_damped():
    assert _scalar(1.99, 0.0) <= 1 + 1e-9 < _scalar(2.01, 0.0)          # ω dt = 2
    # with damping the period-2 boundary is (ω dt)^2 + 2 g = 4: g = 1 -> ω dt = sqrt 2
    assert _scalar(math.sqrt(2) - 0.01, 1.0) < 1 < _scalar(math.sqrt(2) + 0.01, 1.0)
    assert _scalar(0.0, 1.99) <= 1 + 1e-9 < _scalar(0.0, 2.01)           # damping alone: g = 2
    assert _scalar(1.0, 0.5) < 1                                         # damped and inside: decays


def test_contact_materials_are_liggghts_combinations():
    f = Factors()  # Table 3 means: G 2.375 MPa, ν 0.25, e_rr 0.4
    y, g, beta = ContactMaterials.from_factors(f).effective(wall=False)
    youngs = 2 * 2.375e6 * 1.25
    assert y == pytest.approx(youngs / (2 * (1 - 0.25 ** 2)))          # 3.1667e6 Pa
    assert g == pytest.approx(youngs / (4 * (2 - 0.25) * (1 + 0.25)))  # 6.7857e5 Pa
    assert beta == pytest.approx(0.28000, abs=1e-5)                     # -ln 0.4 / sqrt(ln^2 0.4 + pi^2)
    y_w, _, beta_w = ContactMaterials.from_factors(f).effective(wall=True)
    assert youngs / (1 - 0.25 ** 2) < y_w * 1.0001 and y_w < youngs / (1 - 0.25 ** 2) * 1.001  # steel ~rigid
    assert beta_w == pytest.approx(-math.log(0.45) / math.sqrt(math.log(0.45) ** 2 + math.pi ** 2))


def test_one_sphere_on_the_plate_matches_the_closed_form():
    """A one-sphere clump pressed 50 µm into the plate, normal contact only: dt_c from ω² dt² + 2 g = 4."""
    r, delta, f = 1e-3, 50e-6, Factors()
    clump = Clump((0.0,), (r * 1e3,))
    p = Particles(np.array([[0.0, 0.0, r - delta]]), np.array([r]), mol=np.array([1]), timestep=7)
    t_r = 1e-4  # s: the unit of the time-step fractions below
    cs = cluster_stability(p, [1], clump, f, t_r, tangential=False)
    assert cs.bodies == (1,) and len(cs.contacts) == 1 and cs.step == 7
    y_w, _, beta = ContactMaterials.from_factors(f).effective(wall=True)
    m = clump.mass_kg(f.density_kg_m3)
    sn = 2 * y_w * math.sqrt(r * delta)
    a, b = sn / m, 2 * math.sqrt(5 / 6) * beta * math.sqrt(sn * m) / m
    dt_c = (-b + math.sqrt(b * b + 4 * a)) / a  # a dt^2 + 2 b dt = 4
    assert cs.critical_dt_fraction() == pytest.approx(dt_c / t_r, rel=1e-3)


def _dwr_step6():
    sp = next(s for s in statepoints(load_design(ROOT.parent / "campaigns" / "paper" / "table6-dwr.yaml"))
              if s.seed == 1 and s.factors.friction_rr == 0.7)
    return sp, derive(sp)


def test_the_dwr_blowup_is_predicted_at_its_step():
    sp, d = _dwr_step6()
    assert d.dt_s == pytest.approx(3.16e-5) and sp.simulation.dt_fraction == 0.5
    before = cluster_stability(read_dump(BLOWUP / "dwr.18890.txt"), [553, 114], d.clump, sp.factors, d.rayleigh_time_s)
    onset = cluster_stability(read_dump(BLOWUP / "dwr.18896.txt"), [553, 114], d.clump, sp.factors, d.rayleigh_time_s)
    assert before.growth(0.5) < 1 + 1e-6 and before.critical_dt_fraction() > 0.55
    assert onset.growth(0.5) == pytest.approx(1.52, abs=0.02)   # the run's step: grows ~1.5x a step
    assert onset.critical_dt_fraction() == pytest.approx(0.427, abs=0.005)
    assert onset.growth(0.25) < 1 + 1e-6                       # the half step of timestep-dwr.yaml is stable
    modes = onset.mode_shares(0.5).set_index("mol")
    assert modes["eigenvalue_real"].iloc[0] < -1                # period 2: the sign alternates every step
    assert modes.loc[114, "rotation"] > 0.6 and modes["translation"].sum() < 0.01
    # without the tangential springs (all contacts sliding) the same snapshot is still stable at 0.5
    sliding = cluster_stability(read_dump(BLOWUP / "dwr.18896.txt"), [553, 114], d.clump, sp.factors,
                                d.rayleigh_time_s, tangential=False)
    assert sliding.growth(0.5) < 1 + 1e-6


def test_the_hwr_blowup_is_predicted_at_its_step():
    sp = next(s for s in statepoints(load_design(ROOT.parent / "campaigns" / "paper" / "table6-hwr.yaml"))
              if s.seed == 2 and s.factors.friction_rr == 0.55)
    d = derive(sp)
    assert d.dt_s == pytest.approx(2.36e-5) and d.clump.n_spheres == 9
    runs = [cluster_stability(read_dump(BLOWUP / f"hwr.{step}.txt"), [106], d.clump, sp.factors, d.rayleigh_time_s)
            for step in (38660, 38680)]
    crit = [cs.critical_dt_fraction() for cs in runs]
    assert crit[0] == pytest.approx(0.505, abs=0.003) and crit[1] == pytest.approx(0.409, abs=0.003)  # crosses 0.5
    assert runs[0].growth(0.5) < 1 and runs[1].growth(0.5) == pytest.approx(1.65, abs=0.02)
    assert all(cs.growth(0.25) < 1 for cs in runs)
    assert runs[1].mode_shares(0.5)["eigenvalue_real"].iloc[0] < -1


def _case(campaign: str, seed: int, friction_rr: float, rolling_rr: float):
    """The run's state point: the campaign's clump and other factors with the run's two frictions."""
    sp = next(s for s in statepoints(load_design(ROOT.parent / "campaigns" / "paper" / f"{campaign}.yaml"))
              if s.seed == seed)
    sp = dataclasses.replace(sp, factors=dataclasses.replace(sp.factors, friction_rr=friction_rr,
                                                             rolling_rr=rolling_rr))
    return sp, derive(sp)


#: The three probed blow-ups: (campaign file with the run's clump and factors, seed, friction_rr, rolling_rr,
#: dump, clumps). The 11-sphere run was step 4 at dt 0.5 (runs/paper/38c274d945e6e4da, first machine);
#: clump-dwr.yaml now runs step 3 at 0.25; the time step changes neither the clump nor the Rayleigh time.
BLOWUPS = (("table6-dwr", 1, 0.7, 0.075, "dwr.18896.txt", [553, 114]),
           ("table6-hwr", 2, 0.55, 0.03, "hwr.38680.txt", [106]),
           ("clump-dwr", 1, 0.6, 0.045, "dwr11.23050.txt", [323]))


def test_the_critical_step_follows_the_restitution():
    """The documented table: on all three snapshots the limit is set by the damping, i.e. by e."""
    for campaign, seed, fr, rr, dump, core in BLOWUPS:
        sp, d = _case(campaign, seed, fr, rr)
        p = read_dump(BLOWUP / dump)
        crit = {e: cluster_stability(p, core, d.clump, dataclasses.replace(sp.factors, restitution_rr=e,
                                                                            restitution_rs=e),
                                     d.rayleigh_time_s).critical_dt_fraction() for e in (0.25, 0.6)}
        assert 0.30 < crit[0.25] < 0.33 and 0.57 < crit[0.6] < 0.60, (dump, crit)
        as_run = cluster_stability(p, core, d.clump, sp.factors, d.rayleigh_time_s).critical_dt_fraction()
        assert 0.40 < as_run < 0.43 and cluster_stability(p, core, d.clump, sp.factors, d.rayleigh_time_s).growth(0.5) > 1.4


def test_least_stable_finds_the_clump_that_blew_up():
    sp, d = _dwr_step6()
    table = least_stable(read_dump(BLOWUP / "dwr.18896.txt"), d.clump, sp.factors, d.rayleigh_time_s)
    assert len(table) == 20 and table["critical_dt_fraction"].is_monotonic_increasing
    assert table["mol"].iloc[0] == 114 and table["critical_dt_fraction"].iloc[0] == pytest.approx(0.427, abs=0.002)


def test_cli_on_a_run_directory(tmp_path, capsys):
    sp, d = _dwr_step6()
    (tmp_path / "statepoint.json").write_text(json.dumps({"statepoint": sp.to_dict()}))
    (tmp_path / "result.json").write_text(json.dumps({"rayleigh_time_s": d.rayleigh_time_s}))
    d.clump.write_multisphere(tmp_path / "clump.txt")
    clump, factors, t_r = load_run(tmp_path)
    assert factors == sp.factors and t_r == d.rayleigh_time_s and clump.n_spheres == 7
    assert main(["stability", str(tmp_path), str(BLOWUP / "dwr.18896.txt"), "--mol", "553,114"]) == 0
    out = capsys.readouterr().out
    assert "dt_fraction 0.5: growth per step 1.5" in out and "(unstable)" in out
    assert "critical dt_fraction 0.42" in out and "clump 114" in out
    assert main(["stability", str(tmp_path), str(BLOWUP / "dwr.18896.txt"), "--no-progress"]) == 0  # every clump
    out = capsys.readouterr().out
    assert "20 whole clumps; the least stable" in out and "  clump 114: 0.427" in out and "step 18896: clumps 114" in out
    assert main(["stability", str(tmp_path), str(BLOWUP / "dwr.18896.txt"), "--mol", "9999"]) == 2
    assert "clump 9999 has 0 spheres" in capsys.readouterr().err
    (tmp_path / "clump.txt").unlink()
    with pytest.raises(InputError, match="clump.txt is missing"):
        load_run(tmp_path)


def test_needs_mol_column():
    p = Particles(np.zeros((1, 3)), np.ones(1))
    with pytest.raises(InputError, match="no `mol` column"):
        cluster_stability(p, [1], Clump((0.0,), (1.0,)), Factors(), 1.0)


def test_find_contacts_literal():
    from ricecal.model.contacts import find_contacts

    mm = 1e-3
    p = Particles(np.array([[0.0, 0.0, 0.9], [1.9, 0.0, 0.9], [0.0, 5.0, 3.0], [0.5, 5.0, 3.0]]) * mm,
                  np.array([1.0, 1.0, 1.0, 1.0]) * mm, mol=np.array([1, 2, 3, 3]))
    c = find_contacts(p)
    assert len(c.i) == 1 and {int(c.i[0]), int(c.j[0])} == {0, 1}             # 2-3 are one clump: not a contact
    assert c.overlap_m[0] == pytest.approx(0.1 * mm)
    assert c.point_m[0] == pytest.approx(np.array([0.95, 0.0, 0.9]) * mm)
    assert c.normal[0] @ (p.positions_m[c.i[0]] - p.positions_m[c.j[0]]) > 0   # from j to i
    assert list(c.plate) == [0, 1] and c.plate_overlap_m == pytest.approx([0.1 * mm] * 2)
    assert c.plate_point_m[1] == pytest.approx(np.array([1.9, 0.0, 0.0]) * mm)


def test_time_step_warning_from_the_measured_limit(tmp_path):
    paper = load_design(ROOT.parent / "campaigns" / "paper" / "table6-dwr.yaml")   # dt 0.5, e 0.40 / 0.45
    assert lowest_restitution(paper) == 0.4
    w = time_step_warning(paper)
    assert w and w.startswith("simulation.dt_fraction 0.5 is above 0.41") and "to 0.32 or less" in w
    assert time_step_warning(load_design(ROOT.parent / "campaigns" / "ci.yaml")) is None          # dt 0.25
    chain = load_design(ROOT.parent / "campaigns" / "hwr.yaml")          # the PB screens e_rr from 0.25
    assert lowest_restitution(chain) == 0.25 and time_step_warning(chain) is None                # 0.25 < 0.31
    spheres = dataclasses.replace(paper, sample=dataclasses.replace(paper.sample, spheres_per_grain=1))
    assert time_step_warning(spheres) is None                             # measured on clumps only
    assert dict(MEASURED_CRITICAL_DT)[0.25] == 0.31                       # the documented table's minimum


def test_cli_run_warns_of_the_time_step(tmp_path, caplog):
    from conftest import write_design

    design = write_design(tmp_path, "paper/verification-dwr.yaml")
    with caplog.at_level("WARNING", logger="ricecal"):
        assert main(["run", str(design), "--dry-run", "--no-progress"]) == 0
    assert any("simulation.dt_fraction 0.5 is above 0.41" in r.getMessage() for r in caplog.records)
