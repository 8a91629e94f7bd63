"""Observables of a recording and of a simulation, and their comparison (issue #5, item 1).

Committed data only: the cone fixtures (30 and 40 degrees, seen from three azimuths, the
"repeats") and the two real small-rig piles (seeds 1 and 2 of campaigns/test-small.yaml).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import DATA
from ricecal.measure.discharge import DischargeCurve
from ricecal.errors import InputError
from ricecal.measure.photos import measure_particles_as_photo
from ricecal.diagnose.observables import DISCHARGE_KEYS, PILE_KEYS, build_observables, compare
from ricecal.measure.pile import PileProfile
from ricecal.measure.profile import profile_from_particles, read_dump

VIEWS = (0.0, 60.0, 120.0)


@pytest.fixture(scope="module")
def cones():
    return {a: [profile_from_particles(read_dump(DATA / f"cone_{a}deg.dump"), azimuth=v) for v in VIEWS]
            for a in (30, 40)}


@pytest.fixture(scope="module")
def small():
    return [profile_from_particles(read_dump(DATA / f"small_pile_hwr_seed{s}.dump")) for s in (1, 2)]


def _row(df, name):
    return df[df["observable"] == name].iloc[0]


def test_30_against_40_degree_cone(cones):
    rec = build_observables(cones[30], label="30")
    sim = build_observables(cones[40], label="40")
    assert rec.n == sim.n == 3
    assert rec.stats["aor_deg"].mean == pytest.approx(29.8, abs=0.3)
    df = compare(rec, sim)
    aor = _row(df, "aor_deg")
    assert aor["residual"] == pytest.approx(10.0, abs=0.5)          # 39.5 - 29.8
    assert aor["z"] > 20                                             # three views agree to ~0.2 deg
    for side in ("aor_left_deg", "aor_right_deg"):
        assert _row(df, side)["residual"] == pytest.approx(9.7, abs=0.5)
    assert _row(df, "pile_height_mm")["residual"] == pytest.approx(4.0, abs=0.3)   # 22.4 - 18.3 mm
    assert _row(df, "base_radius_mm")["residual"] == pytest.approx(-4.5, abs=0.3)  # 24.25 - 28.75 mm
    assert abs(_row(df, "apex_excess_mm")["residual"]) < 0.2        # both are sharp cones
    prof = df[df["kind"] == "profile"]
    assert list(prof["r"].round(2)) == [round(0.05 * i, 2) for i in range(21)]
    assert (prof["residual"].iloc[:-1] > 0.5).all()                 # steeper cone: higher at every r/R < 1
    words = df.attrs["summary"]
    assert words.startswith("the simulated AOR is 9.7° steeper")
    assert "the simulated pile is 4.0 mm higher" in words
    assert "apex height agrees within 1 SE" in words


def test_identical_sets_have_zero_z(small, cones):
    for profiles in (small, cones[30]):
        a = build_observables(profiles)
        b = build_observables(list(reversed(profiles)))
        df = compare(a, b)
        assert np.nanmax(np.abs(df["z"])) < 1e-9
        assert np.isfinite(df["z"]).all()
        assert df.attrs["summary"].startswith("no observable differs by 2 SE or more")
        assert "the flank profile agree within 1 SE" in df.attrs["summary"]


def test_standard_error_from_seeds_and_its_floor(small):
    two = build_observables(small)
    aor = two.stats["aor_deg"]
    assert aor.n == 2 and aor.mean == pytest.approx(0.5 * (21.215 + 19.102), abs=0.01)
    spread = abs(21.215 - 19.102) / 2                                 # sd / sqrt(2) for n = 2
    floor = math.sqrt(np.mean(two.floors["aor_deg"] ** 2) / 2)        # the fits' own standard errors
    assert aor.se == pytest.approx(max(spread, floor), abs=1e-3) and aor.se >= spread - 1e-3
    one = build_observables(small[:1])
    assert one.stats["aor_deg"].n == 1
    assert one.stats["aor_deg"].se == pytest.approx(2.01, abs=0.01)   # one pile: its fit's standard error
    assert one.stats["pile_height_mm"].se == pytest.approx(small[0].resolution_mm / math.sqrt(12))
    assert set(PILE_KEYS) <= set(two.stats) and not set(DISCHARGE_KEYS) & set(two.stats)


def test_folded_profile_of_a_cone(cones):
    s = build_observables(cones[30])
    assert s.profile_mean[0] == pytest.approx(s.stats["pile_height_mm"].mean, abs=0.3)
    assert np.all(np.diff(s.profile_mean) < 0.05)                    # falls from the apex to the toe
    # straight flank: the height falls by tan(30 deg) x base radius between r/R = 0.2 and 0.8
    drop = np.interp(0.2, s.grid, s.profile_mean) - np.interp(0.8, s.grid, s.profile_mean)
    assert drop == pytest.approx(0.6 * 28.75 * math.tan(math.radians(29.8)), rel=0.05)
    mm = build_observables(cones[30], radius_units="mm")
    assert mm.grid[0] == 0 and mm.grid[1] == 0.5 and mm.grid[-1] >= 28.75
    assert mm.profile_mean[-1] == 0.0                                # beyond the pile: the plate


def test_mm_grids_of_different_lengths_are_merged(cones):
    a = build_observables(cones[30], radius_units="mm")
    b = build_observables(cones[40], radius_units="mm")
    assert a.grid[-1] != b.grid[-1]
    df = compare(a, b)
    prof = df[df["kind"] == "profile"]
    assert prof["r"].max() == a.grid[-1] and np.isfinite(prof["z"]).all()
    with pytest.raises(InputError, match="radius_units"):
        compare(a, build_observables(cones[40]))


def test_lower_apex_is_located_in_words(cones):
    flat = []
    for p in cones[30]:
        cap = 0.8 * np.nanmax(p.h_mm)                                # the top 20 % cut off
        flat.append(PileProfile(p.x_mm, np.minimum(p.h_mm, cap), p.source, p.resolution_mm))
    df = compare(build_observables(cones[30]), build_observables(flat))
    words = df.attrs["summary"]
    assert "the simulated pile is 3.7 mm lower" in words
    assert "the simulated profile is up to 3.7 mm lower at the apex (r/R 0.00-" in words
    assert "the profile on the flanks" in words and "agree within 1 SE" in words
    assert abs(_row(df, "aor_deg")["z"]) < 2.0    # flanks untouched (the 20-80 % window moves with the top)


def test_photo_path_and_dump_path_give_the_same_observables():
    particles = [read_dump(DATA / f"small_pile_hwr_seed{s}.dump") for s in (1, 2)]
    dump = build_observables([profile_from_particles(p) for p in particles])
    photo = build_observables([measure_particles_as_photo(p).profile for p in particles])
    df = compare(dump, photo)
    assert abs(_row(df, "aor_deg")["residual"]) < 1.0
    assert abs(_row(df, "pile_height_mm")["residual"]) < 0.5
    assert np.abs(df.loc[df["kind"] == "profile", "z"]).max() < 2.0


def _curve(start_s: float, rate_g_s: float, total_g: float = 2.4, dt: float = 0.01) -> DischargeCurve:
    t = np.arange(0.0, start_s + total_g / rate_g_s + 0.3, dt)
    return DischargeCurve(t, np.clip((t - start_s) * rate_g_s, 0.0, total_g))


def test_discharge_observables(small):
    rec = build_observables(small, [_curve(0.05, 20.0), _curve(0.06, 21.0)])
    late = build_observables(small, [_curve(0.15, 10.0), _curve(0.17, 10.5)])
    assert rec.stats["discharge_rate_g_s"].mean == pytest.approx(20.5, rel=0.02)
    assert rec.stats["discharge_intermittency"].mean == 0.0
    df = compare(rec, late)
    assert _row(df, "discharge_start_s")["residual"] == pytest.approx(0.105, abs=0.01)
    assert _row(df, "discharge_rate_g_s")["residual"] == pytest.approx(-10.25, rel=0.05)
    words = df.attrs["summary"]
    assert "the discharge runs 10.2 g/s slower" in words or "the discharge runs 10.3 g/s slower" in words
    assert "the discharge starts 0.1" in words and "later" in words
    with pytest.raises(InputError, match="no mass was discharged"):
        build_observables(small, [DischargeCurve(np.array([0.0, 1.0]), np.zeros(2))])


def test_bad_inputs():
    with pytest.raises(InputError, match="no pile profile"):
        build_observables([])
    p = profile_from_particles(read_dump(DATA / "small_pile_hwr_seed1.dump"))
    with pytest.raises(InputError, match="radius units"):
        build_observables([p], radius_units="inch")
    with pytest.raises(InputError, match="increasing"):
        build_observables([p], grid=[0.5, 0.1])


def _hung_up(total_g, plateau_g, readability_g=0.05, t_end=2.0):
    """A balance record that rises at 10 g/s until ``plateau_g`` and stays there (the funnel hung up)."""
    t = np.arange(0.0, t_end, 0.01)
    m = np.minimum(10.0 * np.clip(t - 0.05, 0.0, None), min(plateau_g, total_g))
    return DischargeCurve(t, np.round(m / readability_g) * readability_g)


def test_a_funnel_that_hung_up_is_told_by_the_mass_it_let_out(small):
    from ricecal.diagnose.observables import readability_g

    lab = build_observables(small, [_hung_up(4.9, 1.45), _hung_up(4.9, 1.40)])
    full = build_observables(small, [_hung_up(4.9, 4.9, readability_g=0.0169), _hung_up(4.9, 4.9, 0.0169)])
    assert "discharged_mass_g" in DISCHARGE_KEYS
    assert readability_g(_hung_up(4.9, 1.45)) == pytest.approx(0.05)
    st = lab.stats["discharged_mass_g"]
    assert st.mean == pytest.approx(1.425) and st.se >= 0.05 / math.sqrt(12) / math.sqrt(2) - 1e-12
    df = compare(lab, full)
    row = _row(df, "discharged_mass_g")
    assert row["residual"] == pytest.approx(4.9 - 1.425, abs=0.02) and row["z"] > 50
    assert "3.5 g more of the fill leaves the simulated funnel before the flow stops" in df.attrs["summary"]
    # the rate is still the rate of what flowed, not of the fill
    assert lab.stats["discharge_rate_g_s"].mean == pytest.approx(10.0, rel=0.1)
