"""Tests of ricecal.model.grain: Table 1 quantities, ellipsoid, clump filling, multisphere file, grain CSV.

tests/data/grains_hwr.csv is SYNTHETIC: 20 grains drawn with a fixed seed from the paper's
Table 1 HWR means and sds (see the comment lines at its top). It is not measured data.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ricecal.errors import ConfigError, InputError
from ricecal.model.grain import (
    MAX_VOLUME_ERROR, PAPER_TABLE1, Clump, Ellipsoid, GrainDims, broken_ellipsoid, build_clump, grain_mixture,
    grains_table, mass_weights, number_fractions, read_multisphere, size_classes, sphericity, summary_table,
)

DATA = Path(__file__).parent / "data"
HWR, DWR = PAPER_TABLE1["HWR"], PAPER_TABLE1["DWR"]


# ---------------------------------------------------------------- Table 1, Eq. 1-3

def test_table1_sphericity_and_short_axis_follow_eq_2_and_3():
    # DWR: Eq. 3 reproduces the printed S_p = 0.54.
    assert round(DWR.sphericity, 2) == 0.54
    # HWR: Eq. 3 on the printed means gives 0.416, NOT the printed 0.44.
    assert HWR.sphericity == pytest.approx(0.4163, abs=1e-4)
    assert round(HWR.sphericity, 2) == 0.42
    # Eq. 2 on the printed means: 1.84 (HWR) and 2.245 (DWR). Table 1 prints 1.98 and 2.45.
    assert HWR.short_axis_mm == pytest.approx(1.84)
    assert DWR.short_axis_mm == pytest.approx(2.245)
    assert Ellipsoid.from_dims(HWR).short_axis_mm == pytest.approx(1.84)
    # The printed HWR D_S = 1.98 and S_p = 0.44 agree with each other if (B + T)/2 = 1.98 (e.g. T = B):
    assert round(sphericity(6.83, 1.98, 1.98), 2) == 0.44


def test_per_grain_averaging_does_not_explain_the_hwr_gap():
    table = summary_table(grains_table(DATA / "grains_hwr.csv"))
    dims = GrainDims.from_csv(DATA / "grains_hwr.csv")
    assert table.loc["mean", "S_p"] == pytest.approx(dims.sphericity, abs=0.002)
    assert table.loc["mean", "S_p"] < 0.43


def test_sphericity_arrays_and_errors():
    sp = sphericity([6.83, 5.59], [1.98, 2.61], [1.70, 1.88])
    assert isinstance(sp, np.ndarray) and sp.shape == (2,)
    assert sphericity(2.0, 2.0, 2.0) == pytest.approx(1.0)
    with pytest.raises(InputError):
        sphericity(6.83, -1.0, 1.7)


@pytest.mark.parametrize("kwargs, word", [
    (dict(length_mm=-1, width_mm=1, thickness_mm=1), "length_mm"),
    (dict(length_mm=float("nan"), width_mm=1, thickness_mm=1), "length_mm"),
    (dict(length_mm="abc", width_mm=1, thickness_mm=1), "length_mm"),
    (dict(length_mm=True, width_mm=1, thickness_mm=1), "length_mm"),
    (dict(length_mm=2, width_mm=3, thickness_mm=1), "longest"),
    (dict(length_mm=6, width_mm=2, thickness_mm=1, width_sd_mm=-0.1), "width_sd_mm"),
    (dict(length_mm=6, width_mm=2, thickness_mm=1, n_grains=0), "n_grains"),
])
def test_grain_dims_validation(kwargs, word):
    with pytest.raises(InputError, match=word):
        GrainDims(**kwargs)


def test_grain_dims_b_below_t_allowed_and_frozen():
    d = GrainDims(6.0, 1.5, 1.8)  # B >= T is not required
    assert d.n_grains is None and d.length_sd_mm is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.length_mm = 7.0


# ---------------------------------------------------------------- ellipsoid

def test_ellipsoid_volume_and_validation():
    e = Ellipsoid.from_dims(HWR)
    assert e.long_axis_mm == 6.83
    assert e.volume_mm3 == pytest.approx(4 / 3 * math.pi * 3.415 * 0.92 ** 2)
    with pytest.raises(InputError, match="short_axis_mm"):
        Ellipsoid(2.0, 3.0)
    with pytest.raises(InputError, match="long_axis_mm"):
        Ellipsoid(0.0, 0.0)


@pytest.mark.parametrize("dims", [HWR, DWR], ids=["HWR", "DWR"])
def test_inscribed_radius_equals_brute_force_distance_to_surface(dims):
    e = Ellipsoid.from_dims(dims)
    a, b = e.semi_axes_mm
    t = np.linspace(0.0, np.pi, 400001)
    px, py = a * np.cos(t), b * np.sin(t)  # the meridian ellipse
    for x in np.linspace(-a * 0.999, a * 0.999, 41):
        brute = np.min(np.hypot(px - x, py))
        assert e.inscribed_radius_mm(x) == pytest.approx(brute, abs=1e-6)
    switch = a - b * b / a  # the side and tip formulas meet here with r = b^2/a
    assert e.inscribed_radius_mm(switch) == pytest.approx(b * b / a)
    assert e.inscribed_radius_mm(switch + 1e-9) == pytest.approx(b * b / a, abs=1e-8)
    assert e.inscribed_radius_mm(a) == 0.0


# ---------------------------------------------------------------- clump

def _sphere_points(n=400):
    """Fibonacci points on the unit sphere."""
    i = np.arange(n) + 0.5
    phi, theta = np.arccos(1 - 2 * i / n), np.pi * (1 + 5 ** 0.5) * i
    return np.c_[np.cos(phi), np.sin(phi) * np.cos(theta), np.sin(phi) * np.sin(theta)]


@pytest.mark.parametrize("dims, n, expected", [(HWR, 9, -0.0706), (DWR, 7, -0.0492)], ids=["HWR-9", "DWR-7"])
def test_paper_clumps_inside_with_bounded_volume_error(dims, n, expected):
    e = Ellipsoid.from_dims(dims)
    clump = build_clump(e, n)
    assert clump.n_spheres == n
    assert clump.volume_error == pytest.approx(expected, abs=5e-4)
    assert -MAX_VOLUME_ERROR < clump.volume_error < 0  # inscribed spheres: always smaller
    a, b = e.semi_axes_mm
    unit = _sphere_points()
    for c, r in zip(clump.centres_xyz_mm, clump.radii_mm):
        p = c + r * unit
        level = p[:, 0] ** 2 / a ** 2 + (p[:, 1] ** 2 + p[:, 2] ** 2) / b ** 2
        assert level.max() <= 1 + 1e-9  # inside ...
        assert level.max() > 0.99       # ... and touching: the radius is the largest that fits
    np.testing.assert_allclose(clump.centres_mm, -np.array(clump.centres_mm[::-1]), atol=0)
    assert build_clump(e, n) == clump  # deterministic


def test_volume_error_shrinks_with_more_spheres_and_bound_is_enforced():
    e = Ellipsoid.from_dims(HWR)
    errs = [build_clump(e, n, max_volume_error=1.0).volume_error for n in range(1, 13)]
    assert all(abs(x) > abs(y) for x, y in zip(errs, errs[1:]))
    assert errs[0] == pytest.approx(0.92 / 3.415 - 1)  # one sphere of radius b
    with pytest.raises(InputError, match="volume error"):
        build_clump(e, 7)  # -10.9 % for HWR
    assert build_clump(Ellipsoid.from_dims(DWR), 5).volume_error == pytest.approx(-0.090, abs=1e-3)


@pytest.mark.parametrize("n", [0, -3, 2.5, True, "9"])
def test_build_clump_rejects_bad_n(n):
    with pytest.raises(InputError, match="n_spheres"):
        build_clump(Ellipsoid.from_dims(HWR), n)


def test_union_volume_exact_cases():
    r1, r2, d = 1.0, 0.7, 1.2  # two overlapping spheres: V1 + V2 - lens
    lens = (math.pi * (r1 + r2 - d) ** 2
            * (d * d + 2 * d * r2 - 3 * r2 ** 2 + 2 * d * r1 + 6 * r1 * r2 - 3 * r1 ** 2) / (12 * d))
    sph = lambda r: 4 / 3 * math.pi * r ** 3
    assert Clump((0.0, d), (r1, r2)).volume_mm3 == pytest.approx(sph(r1) + sph(r2) - lens, rel=1e-12)
    assert Clump((0.0, 5.0), (1.0, 2.0)).volume_mm3 == pytest.approx(sph(1) + sph(2), rel=1e-12)
    assert Clump((0.0, 0.2), (1.0, 0.5)).volume_mm3 == pytest.approx(sph(1), rel=1e-12)  # nested
    assert Clump((1.0, 1.0), (1.0, 1.0)).volume_mm3 == pytest.approx(sph(1), rel=1e-12)  # coincident


def test_union_volume_matches_monte_carlo():
    clump = build_clump(Ellipsoid.from_dims(HWR), 9)
    rng = np.random.default_rng(7)
    lo = np.array([-3.5, -1.0, -1.0])
    hi = -lo
    pts = rng.uniform(lo, hi, size=(400_000, 3))
    inside = np.zeros(len(pts), dtype=bool)
    for c, r in zip(clump.centres_xyz_mm, clump.radii_mm):
        inside |= np.sum((pts - c) ** 2, axis=1) < r * r
    box, frac = np.prod(hi - lo), inside.mean()
    sigma = box * math.sqrt(frac * (1 - frac) / len(pts))
    assert abs(box * frac - clump.volume_mm3) < 4 * sigma
    assert abs(box * frac - clump.volume_mm3) / clump.volume_mm3 < 0.01


def test_mass_and_inertia():
    one = Clump((0.3,), (2.0,))
    m = one.mass_kg(1000.0)
    assert m == pytest.approx(1000.0 * 4 / 3 * math.pi * 8.0 * 1e-9)
    np.testing.assert_allclose(one.principal_inertia_kg_m2(1000.0), [0.4 * m * 4e-6] * 3, rtol=1e-12)
    ia, iy, iz = build_clump(Ellipsoid.from_dims(HWR), 9).principal_inertia_kg_m2(1400.0)
    assert iy == iz and ia < iy  # prolate
    with pytest.raises(InputError, match="density"):
        one.mass_kg(-1.0)


def test_clump_validation_and_read_only():
    with pytest.raises(InputError):
        Clump((0.0, 1.0), (1.0,))
    with pytest.raises(InputError):
        Clump((0.0,), (0.0,))
    with pytest.raises(InputError):
        Clump((), ())
    c = Clump(np.array([0.0, 1.0]), np.array([1.0, 1.0]))
    assert isinstance(c.centres_mm, tuple) and c.volume_error is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.radii_mm = (2.0, 2.0)


# ---------------------------------------------------------------- multisphere file

def test_multisphere_round_trip_in_metres(tmp_path):
    clump = build_clump(Ellipsoid.from_dims(HWR), 9)
    path = clump.write_multisphere(tmp_path / "sub" / "hwr9.txt")
    text = path.read_text()
    lines = text.splitlines()
    comments = [ln for ln in lines if ln.startswith("#")]
    assert comments and all(ln.startswith("#") for ln in lines[: len(comments)])
    # LIGGGHTS treats quotes specially and joins a line ending in '&' with the next one
    assert not any(q in ln for ln in comments for q in "\"'")
    assert not any(ln.rstrip().endswith("&") for ln in lines)
    data = read_multisphere(path)
    assert data.shape == (9, 4)
    np.testing.assert_allclose(data[:, 0], np.array(clump.centres_mm) * 1e-3, rtol=1e-9)
    np.testing.assert_allclose(data[:, 3], np.array(clump.radii_mm) * 1e-3, rtol=1e-9)
    assert np.all(data[:, 1:3] == 0.0) and data[:, 3].max() < 1e-3  # metres, not mm
    np.testing.assert_allclose(np.loadtxt(path, comments="#"), data)
    assert clump.write_multisphere(tmp_path / "again.txt").read_text() == text  # deterministic
    bare = clump.write_multisphere(tmp_path / "bare.txt", header=False).read_text().splitlines()
    assert len(bare) == 9 and "-0.000000000e+00" not in text


def test_read_multisphere_errors(tmp_path):
    bad = tmp_path / "bad.txt"
    bad.write_text("# header\n1e-3 0 0\n")
    with pytest.raises(InputError, match="line 2"):
        read_multisphere(bad)
    with pytest.raises(InputError, match="does not exist"):
        read_multisphere(tmp_path / "none.txt")


# ---------------------------------------------------------------- grain CSV

def test_grains_csv_to_mean_sd_table():
    df = grains_table(DATA / "grains_hwr.csv")
    assert list(df.columns) == ["length_mm", "width_mm", "thickness_mm"] and len(df) == 20
    table = summary_table(df)
    assert list(table.index) == ["mean", "sd"]
    assert list(table.columns) == ["L_mm", "B_mm", "T_mm", "D_S_mm", "S_p"]
    assert table.loc["mean", "D_S_mm"] == pytest.approx((df.width_mm + df.thickness_mm).mean() / 2)
    assert table.loc["sd", "L_mm"] == pytest.approx(df.length_mm.std(ddof=1))
    dims = GrainDims.from_csv(DATA / "grains_hwr.csv")
    assert dims.n_grains == 20 and dims.length_mm == pytest.approx(table.loc["mean", "L_mm"])
    assert dims.thickness_sd_mm == pytest.approx(table.loc["sd", "T_mm"])
    # the synthetic sample is close to the Table 1 HWR row it was drawn from
    for col, mean, sd in [("L_mm", 6.83, 0.26), ("B_mm", 1.98, 0.10), ("T_mm", 1.70, 0.07)]:
        assert abs(table.loc["mean", col] - mean) < 3 * sd / math.sqrt(20)


def test_short_headers_accepted(tmp_path):
    p = tmp_path / "dwr.csv"
    p.write_text("id, l ,B,T\n1,5.6,2.6,1.9\n2,5.5,2.7,1.8\n")
    df = grains_table(p)
    assert df.length_mm.tolist() == [5.6, 5.5]
    assert summary_table(pd.DataFrame({"L": [5.6, 5.5], "B": [2.6, 2.7], "T": [1.9, 1.8]})).shape == (2, 5)


@pytest.mark.parametrize("content, words", [
    ("", ["empty"]),
    ("length_mm,width_mm\n6.8,2.0\n6.9,2.1\n", ["thickness_mm"]),
    ("length_mm,width_mm,thickness_mm\n6.8,2.0,1.7\n6.9,abc,1.7\n", ["width_mm", "row 2", "abc"]),
    ("length_mm,width_mm,thickness_mm\n6.8,,1.7\n6.9,2.0,1.7\n", ["width_mm", "row 1", "empty"]),
    ("length_mm,width_mm,thickness_mm\n6.8,2.0,-1.7\n6.9,2.0,1.7\n", ["thickness_mm", "row 1"]),
    ("length_mm,width_mm,thickness_mm\n1.8,2.0,1.7\n6.9,2.0,1.7\n", ["length_mm", "longest", "[1]"]),
    ("length_mm,width_mm,thickness_mm\n6.8,2.0,1.7\n", ["at least 2"]),
    ("length_mm,L,width_mm,thickness_mm\n6.8,6.8,2.0,1.7\n6.9,6.9,2.0,1.7\n", ["both"]),
])
def test_bad_csv_errors_name_file_and_column(tmp_path, content, words):
    p = tmp_path / "grains.csv"
    p.write_text(content)
    with pytest.raises(InputError) as err:
        grains_table(p)
    msg = str(err.value)
    assert "grains.csv" in msg
    for w in words:
        assert w in msg


def test_missing_csv_and_bad_summary_input(tmp_path):
    with pytest.raises(InputError, match="nothere.csv"):
        GrainDims.from_csv(tmp_path / "nothere.csv")
    with pytest.raises(InputError, match="DataFrame"):
        summary_table([[6.8, 2.0, 1.7]])


# ---------------------------------------------------------------- mixtures: size classes, broken grains

def test_size_classes_are_gauss_hermite_points_of_correlated_dimensions():
    # HWR Table 1: L 6.83 +- 0.26, B 1.98 +- 0.10, T 1.70 +- 0.07; z = -sqrt(3), 0, +sqrt(3)
    classes = size_classes(HWR)
    assert [c[0] for c in classes] == ["small", "mean", "large"]
    assert [c[2] for c in classes] == pytest.approx([1 / 6, 2 / 3, 1 / 6], abs=1e-15)
    # small: L = 6.83 - 0.450333, B = 1.98 - 0.173205, T = 1.70 - 0.121244, D_S = (B + T)/2
    assert classes[0][1].long_axis_mm == pytest.approx(6.379667, abs=1e-6)
    assert classes[0][1].short_axis_mm == pytest.approx(1.692776, abs=1e-6)
    assert classes[1][1] == Ellipsoid.from_dims(HWR)            # the mean class is the mean grain, bit for bit
    assert classes[2][1].long_axis_mm == pytest.approx(7.280333, abs=1e-6)
    assert classes[2][1].short_axis_mm == pytest.approx(1.987224, abs=1e-6)
    # the three points reproduce the mean and the sd of L exactly
    w = np.array([c[2] for c in classes])
    lengths = np.array([c[1].long_axis_mm for c in classes])
    assert w @ lengths == pytest.approx(6.83, abs=1e-12)
    assert math.sqrt(w @ (lengths - 6.83) ** 2) == pytest.approx(0.26, abs=1e-12)


def test_mass_weights_from_number_weights():
    assert mass_weights([1 / 6, 2 / 3, 1 / 6], [1.0, 8.0, 27.0]) == pytest.approx((1 / 60, 32 / 60, 27 / 60))
    # the HWR classes by ellipsoid volume (V ~ L D_S^2): 0.131022, 0.662920, 0.206058
    vols = [e.volume_mm3 for _, e, _ in size_classes(HWR)]
    assert mass_weights([1 / 6, 2 / 3, 1 / 6], vols) == pytest.approx((0.131022, 0.662920, 0.206058), abs=1e-6)
    # and back: number fractions of those mass fractions are the quadrature weights again
    assert number_fractions(mass_weights([1, 4, 1], vols), vols) == pytest.approx((1 / 6, 2 / 3, 1 / 6))
    assert number_fractions([1.0], [1.6e-5]) == (1.0,)        # one template: exactly 1


def test_grain_mixture_polydisperse_and_broken_mass_fractions():
    mix = grain_mixture(HWR, 9)
    assert [t.name for t in mix] == ["small", "mean", "large"]
    # by the 9-sphere clumps' union volumes (8.8757, 11.2524, 14.0172 mm^3), which LIGGGHTS weighs
    assert [t.mass_fraction for t in mix] == pytest.approx([0.130713, 0.662856, 0.206431], abs=1e-6)
    assert mix[1].clump == build_clump(Ellipsoid.from_dims(HWR), 9)
    mix = grain_mixture(HWR, 9, broken_fraction=0.2, broken_length_share=0.5)
    assert [t.name for t in mix] == ["small", "mean", "large", "broken"]
    assert [t.mass_fraction for t in mix] == pytest.approx([0.104570, 0.530285, 0.165145, 0.2], abs=1e-6)
    assert sum(t.mass_fraction for t in mix) == pytest.approx(1.0, abs=1e-15)
    assert mix[3].clump.ellipsoid == Ellipsoid(0.5 * 6.83, HWR.short_axis_mm)
    assert {t.clump.n_spheres for t in mix} == {9}              # every grain has the same sphere count
    assert all(abs(t.clump.volume_error) < MAX_VOLUME_ERROR for t in mix)


def test_grain_mixture_without_spread_or_broken_is_the_single_mean_clump():
    for dims in (GrainDims(6.83, 1.98, 1.70), GrainDims(6.83, 1.98, 1.70, 0.0, 0.0, 0.0)):
        (only,) = grain_mixture(dims, 9)
        assert only.name == "mean" and only.mass_fraction == 1.0
        assert only.clump == build_clump(Ellipsoid.from_dims(dims), 9)
    broken_only = grain_mixture(GrainDims(6.83, 1.98, 1.70), 9, broken_fraction=0.3, broken_length_share=0.6)
    assert [(t.name, t.mass_fraction) for t in broken_only] == [("mean", 0.7), ("broken", 0.3)]
    assert broken_only[1].clump.ellipsoid.long_axis_mm == pytest.approx(0.6 * 6.83)


@pytest.mark.parametrize("kwargs, key", [
    (dict(length_sd_mm=2.4), "length_sd_mm"),        # 6.83 - sqrt(3) 2.4 = 2.67 mm < 40 % of 6.83
    (dict(width_sd_mm=0.7), "width_sd_mm"),          # 1.98 - 1.21 = 0.77 mm < 0.79 mm
    (dict(thickness_sd_mm=1.2), "thickness_sd_mm"),  # 1.70 - 2.08 < 0
])
def test_too_large_sd_is_refused_naming_the_field(kwargs, key):
    dims = GrainDims(6.83, 1.98, 1.70, **{"length_sd_mm": 0.26, "width_sd_mm": 0.10, "thickness_sd_mm": 0.07,
                                          **kwargs})
    with pytest.raises(ConfigError) as err:
        size_classes(dims)
    assert err.value.key == key and "40 %" in err.value.problem


def test_broken_piece_shorter_than_wide_and_out_of_range_values_are_refused():
    assert broken_ellipsoid(Ellipsoid(6.83, 1.84), 0.5) == Ellipsoid(0.5 * 6.83, 1.84)
    with pytest.raises(ConfigError) as err:   # DWR: 0.35 x 5.59 = 1.96 mm < D_S 2.245 mm
        broken_ellipsoid(Ellipsoid.from_dims(DWR), 0.35)
    assert err.value.key == "broken_length_share"
    for kwargs, key in ((dict(broken_fraction=0.7), "broken_fraction"),
                        (dict(broken_fraction=-0.1), "broken_fraction"),
                        (dict(broken_fraction=0.1, broken_length_share=0.95), "broken_length_share")):
        with pytest.raises(ConfigError) as err:
            grain_mixture(HWR, 9, **kwargs)
        assert err.value.key == key


def test_dot3_is_the_avx512_fma_order_exactly():
    """grain._dot3 (the clump volume's three-point sums) is fma(a2, b2, fma(a1, b1, a0 b0)), each step rounded
    once, whatever the CPU: checked against exact rationals on vectors over six decades."""
    from fractions import Fraction

    from ricecal.model.grain import _dot3

    rng = np.random.default_rng(7)
    for _ in range(2000):
        a, b = (rng.normal(size=3) * 10.0 ** rng.uniform(-3, 3, 3) for _ in range(2))
        acc = float(a[0]) * float(b[0])
        for x, y in zip(a[1:], b[1:]):
            acc = float(Fraction(float(x)) * Fraction(float(y)) + Fraction(acc))
        assert _dot3(a, b) == acc
