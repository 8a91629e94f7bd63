"""Tests of ricecal.measure.profile (profiles, flank fit) and ricecal.measure.dumpio (readers)."""

from __future__ import annotations

import dataclasses
import gzip
import json
import logging
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from ricecal.errors import InputError, ResultError
from ricecal.model.particles import Particles
from ricecal.measure.pile import PileProfile
from ricecal.measure.profile import (
    DEFAULT_WINDOW, AORResult, azimuthal_profile, default_bin_mm, fit_flanks, measure_aor,
    profile_from_particles, read_dump, read_particles, read_vtu,
)

DATA = Path(__file__).parent / "data"
TINY_DUMP = DATA / "liggghts_tiny.dump"
TINY_SCALED = DATA / "liggghts_tiny_scaled.dump"
TINY_VTU = DATA / "liggghts_tiny.vtu"
CONES = {30: DATA / "cone_30deg.dump", 40: DATA / "cone_40deg.dump"}


@pytest.fixture(scope="module")
def cones():
    return {a: read_dump(p) for a, p in CONES.items()}


def _profile(particles, method, **kw):
    if method == "azimuthal":
        return azimuthal_profile(particles, **kw)
    return profile_from_particles(particles, azimuth=method, **kw)


def _with_extra(p: Particles, centres_m, radius_m=1e-3) -> Particles:
    centres_m = np.atleast_2d(centres_m)
    return Particles(np.vstack([p.positions_m, centres_m]),
                     np.r_[p.radii_m, np.full(len(centres_m), radius_m)],
                     meta={"path": "synthetic"})


def _write_dump(path: Path, cols: list[str], table, timestep=5, n=None) -> Path:
    n = len(table) if n is None else n
    lines = ["ITEM: TIMESTEP", str(timestep), "ITEM: NUMBER OF ATOMS", str(n),
             "ITEM: BOX BOUNDS ff ff ff", "-0.05 0.05", "-0.05 0.05", "0 0.1",
             "ITEM: ATOMS " + " ".join(cols) + " "]
    lines += [" ".join(f"{v:.9g}" for v in row) + " " for row in table]
    path.write_text("\n".join(lines) + "\n")
    return path


# ----------------------------------------------------------------------- text dumps

def test_read_liggghts_dump_takes_last_snapshot():
    p = read_dump(TINY_DUMP)
    assert p.timestep == 1
    assert len(p) == 6
    np.testing.assert_array_equal(p.meta["ids"], [1, 2, 3, 4, 5, 6])  # sorted by id
    np.testing.assert_array_equal(p.mol, [1, 1, 2, 2, 3, 3])
    np.testing.assert_array_equal(p.atom_type, [1, 1, 1, 1, 2, 2])
    np.testing.assert_allclose(p.radii_m, [8e-4] * 4 + [6e-4] * 2)
    np.testing.assert_allclose(p.positions_m[0], [1e-7, -2e-7, 0.0009995])
    np.testing.assert_allclose(p.velocities_m_s[:, 2], -0.0500981)
    assert p.meta["format"] == "dump" and p.meta["skipped_incomplete"] == 0
    assert p.n_clumps == 3


def test_scaled_coordinates_use_box_bounds():
    a, b = read_dump(TINY_DUMP), read_dump(TINY_SCALED)
    assert b.mol is None and b.velocities_m_s is None
    np.testing.assert_allclose(b.positions_m, a.positions_m, atol=1e-7)
    np.testing.assert_allclose(b.radii_m, a.radii_m)


def test_header_column_order_and_extra_columns(tmp_path, cones):
    ref = cones[30]
    ids = ref.meta["ids"]
    cols = ["c_stress[1]", "radius", "z", "mol", "y", "type", "fx", "x", "id"]
    rng = np.random.default_rng(1)
    table = np.column_stack([rng.normal(size=len(ref)), ref.radii_m, ref.positions_m[:, 2],
                             ref.mol, ref.positions_m[:, 1], ref.atom_type,
                             rng.normal(size=len(ref)), ref.positions_m[:, 0], ids])
    path = _write_dump(tmp_path / "perm.dump", cols, table[rng.permutation(len(ref))])
    p = read_dump(path)
    np.testing.assert_allclose(p.positions_m, ref.positions_m)
    np.testing.assert_array_equal(p.mol, ref.mol)
    np.testing.assert_array_equal(p.meta["ids"], ids)
    assert p.velocities_m_s is None


def _cut(src: Path, dst: Path, nbytes_from_end: int) -> Path:
    data = src.read_bytes()
    dst.write_bytes(data[:-nbytes_from_end])
    return dst


def test_truncated_last_snapshot_falls_back(tmp_path, caplog):
    lines = TINY_DUMP.read_text().splitlines(keepends=True)
    # second snapshot missing its last two atom lines
    cut = tmp_path / "cut_lines.dump"
    cut.write_text("".join(lines[:-2]))
    with caplog.at_level(logging.WARNING, logger="ricecal.measure.dumpio"):
        p = read_dump(cut)
    assert p.timestep == 0 and len(p) == 6
    assert p.meta["skipped_incomplete"] == 1
    assert "incomplete" in caplog.text and str(cut) in caplog.text
    # cut in the middle of a line (no final newline)
    p = read_dump(_cut(TINY_DUMP, tmp_path / "cut_mid.dump", 7))
    assert p.timestep == 0
    # second snapshot header only
    header_only = tmp_path / "header_only.dump"
    header_only.write_text("".join(lines[:-6]))  # drops the 6 atom lines
    assert read_dump(header_only).timestep == 0
    header_only.write_text("".join(lines[:-7]))  # drops ITEM: ATOMS too
    assert read_dump(header_only).timestep == 0


def test_truncated_single_snapshot_is_an_error(tmp_path):
    lines = TINY_DUMP.read_text().splitlines(keepends=True)
    one = tmp_path / "one.dump"
    one.write_text("".join(lines[:13]))  # first snapshot, 4 of 6 atom lines
    with pytest.raises(ResultError, match=r"no complete snapshot.*4 of 6"):
        read_dump(one)
    one.write_text("".join(lines[:4]))  # header only
    with pytest.raises(ResultError, match="no complete snapshot"):
        read_dump(one)


def test_more_atom_lines_than_announced_is_skipped(tmp_path):
    table = np.array([[1, 1, 0.0, 0.0, 0.001, 0.001]] * 3)
    path = _write_dump(tmp_path / "extra.dump", ["id", "type", "x", "y", "z", "radius"],
                       table, n=2)
    with pytest.raises(ResultError, match="more atom lines"):
        read_dump(path)


def test_missing_radius_column(tmp_path):
    path = _write_dump(tmp_path / "norad.dump", ["id", "type", "x", "y", "z"],
                       [[1, 1, 0.0, 0.0, 0.001]])
    with pytest.raises(ResultError, match=r"norad\.dump.*radius.*dump"):
        read_dump(path)


def test_diameter_column_accepted(tmp_path):
    path = _write_dump(tmp_path / "diam.dump", ["id", "x", "y", "z", "diameter"],
                       [[1, 0.0, 0.0, 0.001, 0.002]])
    np.testing.assert_allclose(read_dump(path).radii_m, [0.001])


def test_gzip_dump(tmp_path):
    gz = tmp_path / "tiny.dump.gz"
    gz.write_bytes(gzip.compress(TINY_DUMP.read_bytes()))
    np.testing.assert_allclose(read_particles(gz).positions_m, read_dump(TINY_DUMP).positions_m)


@pytest.mark.parametrize("reader", [read_dump, read_vtu, read_particles])
def test_missing_and_empty_files(tmp_path, reader):
    with pytest.raises(ResultError, match="not found"):
        reader(tmp_path / "nope.dump")
    empty = tmp_path / ("empty.vtu" if reader is read_vtu else "empty.dump")
    empty.write_bytes(b"")
    with pytest.raises(ResultError, match=r"empty.*0 bytes"):
        reader(empty)


def test_not_a_dump(tmp_path):
    bad = tmp_path / "bad.dump"
    bad.write_text("hello world\n")
    with pytest.raises(ResultError, match="not a LIGGGHTS"):
        read_dump(bad)
    unknown = tmp_path / "bad.xyz"
    unknown.write_text("hello world\n")
    with pytest.raises(InputError, match="unknown particle file format"):
        read_particles(unknown)


# ----------------------------------------------------------------------------- VTU

def test_read_liggghts_vtu_matches_text_dump():
    v, d = read_vtu(TINY_VTU), read_dump(TINY_DUMP)
    # array names as LIGGGHTS 3.8 `dump custom/vtk` writes them
    assert set(v.meta["arrays"]) == {"id", "type", "mol", "radius", "v", "omega"}
    np.testing.assert_array_equal(v.meta["ids"], d.meta["ids"])
    np.testing.assert_array_equal(v.atom_type, d.atom_type)
    np.testing.assert_array_equal(v.mol, d.mol)
    np.testing.assert_allclose(v.radii_m, d.radii_m)
    np.testing.assert_allclose(v.positions_m, d.positions_m, atol=1e-8)  # Float32 points
    np.testing.assert_allclose(v.velocities_m_s, d.velocities_m_s, rtol=1e-5)
    assert v.meta["format"] == "vtu"


def test_vtu_timestep_from_name_and_corrupt_file(tmp_path):
    named = tmp_path / "rice12000.vtu"
    shutil.copy(TINY_VTU, named)
    assert read_particles(named).timestep == 12000
    broken = tmp_path / "broken.vtu"
    broken.write_bytes(TINY_VTU.read_bytes()[:900])
    with pytest.raises(ResultError, match="broken.vtu.*cannot read"):
        read_vtu(broken)


def test_vtu_without_radius(tmp_path):
    text = TINY_VTU.read_text().replace('Name="radius"', 'Name="density"')
    path = tmp_path / "norad.vtu"
    path.write_text(text)
    with pytest.raises(ResultError, match="radius"):
        read_vtu(path)


def test_read_particles_dispatch(tmp_path):
    numeric = tmp_path / "dump.1"
    shutil.copy(TINY_DUMP, numeric)
    sniff_txt, sniff_xml = tmp_path / "a.out", tmp_path / "b.out"
    shutil.copy(TINY_DUMP, sniff_txt)
    shutil.copy(TINY_VTU, sniff_xml)
    assert read_particles(numeric).meta["format"] == "dump"
    assert read_particles(sniff_txt).meta["format"] == "dump"
    assert read_particles(sniff_xml).meta["format"] == "vtu"
    assert read_particles(TINY_VTU).meta["format"] == "vtu"


@pytest.mark.liggghts
@pytest.mark.skipif(shutil.which("liggghts") is None, reason="liggghts not installed")
def test_liggghts_still_writes_the_fixture_format(tmp_path):
    shutil.copy(DATA / "liggghts_tiny.in", tmp_path)
    subprocess.run(["liggghts", "-in", "liggghts_tiny.in", "-echo", "none", "-log", "none"],
                   cwd=tmp_path, check=True, capture_output=True, timeout=60)
    new_v, new_d = read_vtu(tmp_path / "liggghts_tiny.vtu"), read_dump(tmp_path / "liggghts_tiny.dump")
    assert set(new_v.meta["arrays"]) == set(read_vtu(TINY_VTU).meta["arrays"])
    np.testing.assert_allclose(new_v.positions_m, new_d.positions_m, atol=1e-8)


# ------------------------------------------------------------------------ profiles

def test_default_bin_is_half_median_radius(cones):
    assert default_bin_mm(cones[30]) == pytest.approx(0.5)
    prof = profile_from_particles(cones[30])
    assert prof.resolution_mm == pytest.approx(0.5)
    assert prof.meta["bin_rule"] == "0.5 * median radius"


def test_silhouette_is_exact_disc_envelope():
    # one sphere r = 1 mm resting on the plate, a second one hidden behind it (y = 5 mm)
    # but higher; bins of 0.1 mm
    p = Particles(np.array([[0.0, 0.0, 1e-3], [0.0005, 0.005, 1.5e-3]]), np.array([1e-3, 1e-3]))
    prof = profile_from_particles(p, bin_mm=0.1, axis_x_mm=0.0)
    x, h = prof.x_mm, prof.h_mm
    lo, hi = x - 0.05, x + 0.05
    expect = np.full_like(x, np.nan)
    for cx, cz in ((0.0, 1.0), (0.5, 1.5)):
        d = np.maximum.reduce([lo - cx, np.zeros_like(x), cx - hi])
        with np.errstate(invalid="ignore"):
            hh = np.where(d < 1.0, cz + np.sqrt(1.0 - d ** 2), np.nan)
        expect = np.fmax(expect, hh)
    np.testing.assert_allclose(h, expect, equal_nan=True)
    assert np.nanmax(h) == pytest.approx(2.5)
    assert prof.source == "dump" and x[np.nanargmax(h)] == pytest.approx(0.5)


@pytest.mark.parametrize("method", ["front", "side", "azimuthal"])
def test_profiles_shape(cones, method):
    prof = _profile(cones[30], method)
    assert isinstance(prof, PileProfile)
    assert np.all(np.diff(prof.x_mm) > 0)
    assert np.nanmin(prof.h_mm) > 0
    assert abs(prof.axis_x_mm) < 1.0
    if method == "azimuthal":
        assert prof.source == "azimuthal"
        np.testing.assert_allclose(prof.x_mm, -prof.x_mm[::-1])
        np.testing.assert_allclose(prof.h_mm, prof.h_mm[::-1], equal_nan=True)


@pytest.mark.parametrize("method", ["front", "azimuthal"])
@pytest.mark.parametrize("angle", [30, 40])
def test_fit_recovers_cone_angle(cones, angle, method):
    res = fit_flanks(_profile(cones[angle], method))
    assert res.aor_deg == pytest.approx(angle, abs=1.0)
    assert res.aor_left_deg == pytest.approx(angle, abs=1.0)
    assert res.aor_right_deg == pytest.approx(angle, abs=1.0)
    assert res.slope_left > 0 > res.slope_right
    assert res.window == DEFAULT_WINDOW == (0.2, 0.8)
    assert res.window_mm == pytest.approx((0.2 * res.pile_height_mm, 0.8 * res.pile_height_mm))
    assert res.n_points_left >= 20 and res.n_points_right >= 20
    assert min(res.r2_left, res.r2_right) > 0.98
    assert 0 < res.stderr_left_deg < 1 and 0 < res.stderr_right_deg < 1
    # the cone surface is at most r = 1 mm above the top sphere; toe cut by the plate
    height = CONE_BASE_MM[angle] * math.tan(math.radians(angle))
    assert height - 1.5 < res.pile_height_mm <= height
    assert CONE_BASE_MM[angle] - 4 < res.base_radius_mm <= CONE_BASE_MM[angle]
    assert res.warnings == ()


CONE_BASE_MM = {30: 32.0, 40: 27.0}  # tests/data/make_cones.py CONES


def test_window_is_recorded(cones):
    res = fit_flanks(profile_from_particles(cones[40]), window=(0.3, 0.7))
    assert res.window == (0.3, 0.7)
    assert fit_flanks(profile_from_particles(cones[40]), window=None).window == DEFAULT_WINDOW
    assert res.to_dict()["window"] == [0.3, 0.7]
    assert res.aor_deg == pytest.approx(40, abs=1.0)


def test_strays_are_excluded(cones):
    strays = np.array([
        [0.055, 0.0, 0.001],     # bounced far away on the plate (right)
        [-0.045, 0.01, 0.001],   # ... and left
        [0.005, 0.0, 0.040],     # in the air above the apex
        [0.0, 0.0, 0.060],       # stuck in the funnel
        [0.012, 0.012, 0.014],   # airborne over the flank at 45 deg azimuth
    ])
    p = _with_extra(cones[30], strays)
    for method in ("front", "azimuthal"):
        prof = _profile(p, method)
        assert prof.meta["n_dropped"] == len(strays)
        res = fit_flanks(prof)
        assert res.aor_deg == pytest.approx(30, abs=1.0)
        assert res.pile_height_mm < 19
        assert res.base_radius_mm < 32
    front = profile_from_particles(p)
    assert np.isnan(front.h_mm[np.abs(front.x_mm - 55) < 1]).all()
    # without the stray rule the far grains widen the pile
    raw = profile_from_particles(p, remove_strays=False)
    assert np.nanmax(raw.h_mm) > 50


def test_shifted_pile_axis_and_filters(cones):
    ref = cones[40]
    moved = Particles(ref.positions_m + [0.010, -0.005, 0.0], ref.radii_m,
                      atom_type=ref.atom_type)
    prof = profile_from_particles(moved)
    assert prof.axis_x_mm == pytest.approx(10.0, abs=0.5)
    assert fit_flanks(prof).aor_deg == pytest.approx(40, abs=1.0)
    az = azimuthal_profile(moved)
    assert az.axis_x_mm == pytest.approx(10.0, abs=0.5)
    assert az.meta["axis_y_mm"] == pytest.approx(-5.0, abs=0.5)
    assert fit_flanks(az).aor_deg == pytest.approx(40, abs=1.0)
    # given axis, type filter, height cut
    assert profile_from_particles(moved, axis_x_mm=10.0).axis_x_mm == 10.0
    assert profile_from_particles(moved, atom_types=1).meta["n_spheres"] == len(ref)
    with pytest.raises(ResultError, match="no spheres left"):
        profile_from_particles(moved, atom_types=2)
    low = profile_from_particles(moved, z_max_mm=10.0)
    assert np.nanmax(low.h_mm) <= 11.0 + 1e-9
    with pytest.raises(InputError, match="azimuth"):
        profile_from_particles(moved, azimuth="top")
    with pytest.raises(InputError, match="bin_mm"):
        profile_from_particles(moved, bin_mm=-1)


def test_flat_monolayer_pile_gives_small_angle():
    rng = np.random.default_rng(3)
    n = 1500
    rho, phi = 40e-3 * np.sqrt(rng.uniform(size=n)), rng.uniform(0, 2 * np.pi, n)
    pos = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), rng.uniform(0.99e-3, 1.01e-3, n)])
    p = Particles(pos, np.full(n, 1e-3))
    for method in ("front", "azimuthal"):
        res = fit_flanks(_profile(p, method))
        assert abs(res.aor_deg) < 3.0


def test_empty_snapshot_is_an_error():
    with pytest.raises(ResultError, match="no particles"):
        profile_from_particles(Particles(np.zeros((0, 3)), np.zeros(0)))


# ----------------------------------------------------------------------------- fit

def _triangle(angle_l, angle_r, half_width=30.0, step=0.2, apex_round=1.0, noise=0.0,
              source="photo", seed=0):
    x = np.arange(-half_width, half_width + step / 2, step)
    height = 20.0
    h = np.where(x < 0, height + x * math.tan(math.radians(angle_l)),
                 height - x * math.tan(math.radians(angle_r)))
    h = np.minimum(h, height - apex_round)  # flattened apex
    h += np.random.default_rng(seed).normal(0, noise, x.size)
    h[h <= 0] = np.nan
    return PileProfile(x_mm=x, h_mm=h, source=source, resolution_mm=step)


def test_fit_is_independent_of_profile_source():
    res = fit_flanks(_triangle(32.0, 36.0, noise=0.05))
    assert res.source == "photo"
    assert res.aor_left_deg == pytest.approx(32.0, abs=0.3)
    assert res.aor_right_deg == pytest.approx(36.0, abs=0.3)
    assert res.aor_deg == pytest.approx(34.0, abs=0.3)
    assert res.pile_height_mm == pytest.approx(19.0, abs=0.2)
    exact = fit_flanks(_triangle(35.0, 35.0))
    assert exact.aor_deg == pytest.approx(35.0, abs=1e-9)
    assert exact.r2_left == pytest.approx(1.0) and exact.stderr_left_deg < 1e-9
    assert exact.intercept_left_mm == pytest.approx(20.0)
    assert exact.base_radius_mm == pytest.approx(20 / math.tan(math.radians(35)), abs=0.2)


def test_stderr_matches_regression_formula():
    prof = _triangle(30.0, 30.0, noise=0.2, seed=5)
    res = fit_flanks(prof)
    x, h = prof.x_mm, prof.h_mm
    sel = (x > 0) & np.isfinite(h) & (h >= 0.2 * res.pile_height_mm) & (h <= 0.8 * res.pile_height_mm)
    coef, cov = np.polyfit(x[sel], h[sel], 1, cov="unscaled")
    resid = h[sel] - np.polyval(coef, x[sel])
    se = math.sqrt(cov[0, 0] * np.sum(resid ** 2) / (sel.sum() - 2))
    assert res.slope_right == pytest.approx(coef[0])
    assert res.stderr_right_deg == pytest.approx(math.degrees(se / (1 + coef[0] ** 2)))
    assert res.n_points_right == sel.sum()


def test_flat_plateau_gives_zero_angle_with_warning(caplog):
    x = np.arange(-20, 20.01, 0.5)
    with caplog.at_level(logging.WARNING, logger="ricecal.measure.profile"):
        res = fit_flanks(PileProfile(x, np.full(x.size, 2.0), source="photo", resolution_mm=0.5))
    assert res.aor_deg == pytest.approx(0.0, abs=1e-9)
    assert res.warnings and "flat pile" in res.warnings[0]
    low = fit_flanks(_triangle(3.0, 3.0, half_width=200, step=1.0, apex_round=0.0))
    assert low.aor_deg == pytest.approx(3.0, abs=0.05)


def test_fit_errors():
    x = np.arange(-3.0, 3.01, 1.0)
    tiny = PileProfile(x, 3 - np.abs(x) + 0.1, source="photo", resolution_mm=1.0)
    with pytest.raises(ResultError, match="pile too small"):
        fit_flanks(tiny)
    empty = PileProfile(x, np.full(x.size, np.nan), source="photo", resolution_mm=1.0)
    with pytest.raises(ResultError, match="empty"):
        fit_flanks(empty)
    spike = _triangle(30, 30, half_width=10, step=0.2, apex_round=14.0)  # flat 6 mm mound
    h = spike.h_mm.copy()
    h[np.argmin(np.abs(spike.x_mm))] = 60.0  # one outlier far above
    with pytest.raises(ResultError, match="outlier"):
        fit_flanks(PileProfile(spike.x_mm, h, source="photo", resolution_mm=0.2))
    good = _triangle(30, 30)
    for bad in [(0.8, 0.2), (-0.1, 0.5), (0.2, 1.5), "ab"]:
        with pytest.raises(InputError, match="window"):
            fit_flanks(good, window=bad)
    with pytest.raises(InputError, match="min_points"):
        fit_flanks(good, min_points=2)


def test_result_is_frozen_and_json_ready(cones):
    res = measure_aor(CONES[30], method="azimuthal")
    assert isinstance(res, AORResult)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.aor_deg = 1.0
    d = res.to_dict()
    text = json.dumps(d, allow_nan=False)
    assert json.loads(text)["aor_deg"] == pytest.approx(res.aor_deg)
    for key in ("aor_deg", "aor_left_deg", "aor_right_deg", "r2_left", "r2_right",
                "stderr_left_deg", "stderr_right_deg", "pile_height_mm", "base_radius_mm",
                "slope_left", "slope_right", "intercept_left_mm", "intercept_right_mm"):
        assert type(d[key]) is float
    assert type(d["n_points_left"]) is int and d["source"] == "azimuthal"
    assert measure_aor(cones[30]).aor_deg == pytest.approx(30, abs=1.0)
    with pytest.raises(InputError, match="method"):
        measure_aor(cones[30], method="top")
