"""Designs of ricecal.calibrate.doe against the paper's Tables 3, 4, 6, 7 and 8 and pyDOE3."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyDOE3
import pytest

from ricecal.calibrate import doe
from ricecal.errors import InputError

DATA = Path(__file__).parent / "data"
KEYS = ["poisson_ratio", "density_kg_m3", "shear_modulus_mpa", "restitution_rr", "friction_rr",
        "rolling_rr", "restitution_rs", "friction_rs", "rolling_rs"]
SYMS = [f"X{i}" for i in range(1, 10)]

# Table 3 of the paper: symbol, low (-1), high (+1).
TABLE3 = [("X1", 0.2, 0.3), ("X2", 1350, 1550), ("X3", 1, 3.75), ("X4", 0.25, 0.55),
          ("X5", 0.45, 0.95), ("X6", 0.001, 0.15), ("X7", 0.3, 0.6), ("X8", 0.35, 0.55),
          ("X9", 0.01, 0.1)]


def test_paper_factors_are_table3():
    assert [f.key for f in doe.PAPER_FACTORS] == KEYS
    assert [(f.symbol, f.low, f.high) for f in doe.PAPER_FACTORS] == TABLE3
    t = doe.factor_table()
    assert list(t.columns) == ["symbol", "key", "unit", "low", "high", "center", "description"]
    assert t.loc[t.key == "density_kg_m3", "center"].item() == 1450
    assert t.loc[t.key == "density_kg_m3", "unit"].item() == "kg/m^3"


def test_paper_pb20_reproduces_table4_exactly():
    t4 = pd.read_csv(DATA / "paper_table4.csv")
    d = doe.paper_pb20()
    assert list(d.columns) == ["run"] + SYMS + KEYS
    np.testing.assert_array_equal(d[SYMS].to_numpy(), t4[SYMS].to_numpy())
    np.testing.assert_array_equal(d["run"], t4["run"])
    for f in doe.PAPER_FACTORS:  # natural values are the Table 3 levels
        np.testing.assert_allclose(d[f.key], np.where(t4[f.symbol] > 0, f.high, f.low))


def test_table4_is_a_cyclic_orthogonal_pb20():
    X = pd.read_csv(DATA / "paper_table4.csv")[SYMS].to_numpy()
    gen = [1 if c == "+" else -1 for c in "++--++++-+-+----++-"]  # Plackett & Burman (1946)
    np.testing.assert_array_equal(X[:19, 0], gen)
    for j in range(1, 9):  # each column is the previous one shifted down one row
        np.testing.assert_array_equal(X[:19, j], np.roll(X[:19, j - 1], 1))
    np.testing.assert_array_equal(X[19], -np.ones(9))
    np.testing.assert_array_equal(X.T @ X, 20 * np.eye(9))  # orthogonal and balanced
    # rows: row i+1 is row i shifted right by one with a new first entry
    np.testing.assert_array_equal(X[1, 1:], X[0, :-1])


@pytest.mark.parametrize("n", [4, 8, 12, 20, 24])
def test_cyclic_generators_are_orthogonal(n):
    d = doe.plackett_burman({f"f{i}": (0, 1) for i in range(n - 1)}, n, "cyclic")
    X = d[[f"X{i}" for i in range(10, 9 + n)]].to_numpy()
    np.testing.assert_array_equal(X.T @ X, n * np.eye(n - 1))


def test_pydoe3_pb_api_and_sizes():
    d = doe.plackett_burman()
    assert len(d) == 12  # pyDOE3: next multiple of 4 above 9 factors
    np.testing.assert_array_equal(d[SYMS].to_numpy(), pyDOE3.pbdesign(9))
    d20 = doe.plackett_burman(n_runs=20)
    X = d20[SYMS].to_numpy()
    np.testing.assert_array_equal(X, pyDOE3.pbdesign(19)[:, :9])
    np.testing.assert_array_equal(X.T @ X, 20 * np.eye(9))
    np.testing.assert_array_equal(X[-1], np.ones(9))  # pyDOE3's order differs from Table 4
    assert len(doe.plackett_burman(n_runs=16)) == 16
    for bad in (8, 10, 28):
        with pytest.raises(InputError, match="n_runs|no 28-run"):
            doe.plackett_burman(n_runs=bad)
    with pytest.raises(InputError, match="cyclic"):
        doe.plackett_burman(n_runs=16, generator="cyclic")
    with pytest.raises(InputError, match="generator"):
        doe.plackett_burman(generator="hadamard")


def test_steepest_ascent_reproduces_table6_design():
    t6 = pd.read_csv(DATA / "paper_table6.csv")
    d = doe.steepest_ascent({"friction_rr": 0.45, "rolling_rr": 0.0},
                            {"X5": 0.05, "X6": 0.015}, n_steps=6)
    np.testing.assert_array_equal(d["step"], t6["step"])
    np.testing.assert_array_equal(d["friction_rr"], t6["friction_rr"])
    np.testing.assert_array_equal(d["rolling_rr"], t6["rolling_rr"])
    means = {"poisson_ratio": 0.25, "density_kg_m3": 1450, "shear_modulus_mpa": 2.375,
             "restitution_rr": 0.4, "restitution_rs": 0.45, "friction_rs": 0.45, "rolling_rs": 0.055}
    for k, v in means.items():  # others at the Table 3 means
        assert (d[k] == v).all()
        assert (d[doe.as_factors([k])[0].symbol] == 0).all()
    np.testing.assert_allclose(d["X5"], [-1, -0.8, -0.6, -0.4, -0.2, 0])
    with pytest.raises(InputError, match="different factors"):
        doe.steepest_ascent({"X5": 0.45}, {"X6": 0.1}, 3)
    with pytest.raises(InputError, match="unknown factor"):
        doe.steepest_ascent({"mu": 0.45}, {"mu": 0.1}, 3)


def test_steepest_path_from_effects_is_proportional_to_effect_times_half_range():
    eff = {"X5": 4.946, "X6": 14.516}  # Table 5, HWR
    d = doe.steepest_path_from_effects(eff, 6, base_step=0.015, start={"X5": 0.45, "X6": 0.0})
    step = d.attrs["step"]
    assert d.attrs["base_factor"] == "rolling_rr"
    assert step["rolling_rr"] == pytest.approx(0.015)
    # du_i / du_j = (b_i h_i) / (b_j h_j); gives 0.01715, not the paper's 0.05 for X5
    assert step["friction_rr"] == pytest.approx(0.015 * (4.946 * 0.25) / (14.516 * 0.0745))
    assert step["friction_rr"] == pytest.approx(0.017151, abs=1e-6)
    np.testing.assert_allclose(np.diff(d["friction_rr"]), step["friction_rr"])
    down = doe.steepest_path_from_effects(eff, 3, sense="descent")
    assert (np.diff(down["X6"]) < 0).all() and (np.diff(down["X5"]) < 0).all()
    np.testing.assert_allclose(down["X6"].iloc[1], -0.2)  # default base step 0.2 coded
    assert down["X5"].iloc[0] == 0  # default start: the centre


TABLE8_CODED = [(-1, -1), (1, -1), (-1, 1), (1, 1), (-0.5, 0), (0.5, 0), (0, -0.5), (0, 0.5)] + [(0, 0)] * 5


def test_ccd_alpha_half_reproduces_table8_layout():
    d = doe.central_composite({"friction_rr": (0.45, 0.55), "rolling_rr": (0, 0.03)}, alpha=0.5, center=5)
    np.testing.assert_array_equal(d[["X5", "X6"]].to_numpy(), TABLE8_CODED)
    t8 = pd.read_csv(DATA / "paper_table8.csv")
    np.testing.assert_array_equal(d[["X5", "X6"]].to_numpy(), t8[["X5", "X6"]].to_numpy())
    assert list(d.point_type) == ["factorial"] * 4 + ["axial"] * 4 + ["center"] * 5
    assert d.attrs["alpha"] == 0.5
    # pyDOE3's row order is a permutation of the same points
    p = doe.central_composite({"friction_rr": (0.45, 0.55), "rolling_rr": (0, 0.03)}, alpha=0.5,
                              center=5, order="pyDOE3")
    key = ["X5", "X6"]
    pd.testing.assert_frame_equal(p.sort_values(key)[key].reset_index(drop=True),
                                  d.sort_values(key)[key].reset_index(drop=True))


def test_paper_ccd_natural_levels_are_table7():
    for variety, (x5, x6) in {"HWR": ((0.45, 0.55), (0, 0.03)), "DWR": ((0.5, 0.6), (0.015, 0.045))}.items():
        d = doe.paper_ccd(variety)
        assert (d.friction_rr.iloc[0], d.friction_rr.iloc[1]) == x5
        assert (d.rolling_rr.iloc[0], d.rolling_rr.iloc[2]) == x6
        assert d.friction_rr.iloc[-1] == pytest.approx(sum(x5) / 2)
    hwr = doe.paper_ccd("HWR")
    np.testing.assert_allclose(hwr.friction_rr.iloc[4:8], [0.475, 0.525, 0.5, 0.5])
    np.testing.assert_allclose(hwr.rolling_rr.iloc[4:8], [0.015, 0.015, 0.0075, 0.0225])
    with pytest.raises(InputError, match="variety"):
        doe.paper_ccd("XYZ")


def test_ccd_alpha_rules_follow_pydoe3():
    f2 = {"friction_rr": (0.45, 0.55), "rolling_rr": (0, 0.03)}
    r = doe.central_composite(f2, alpha="rotatable", center=(4, 4))
    assert r.attrs["alpha"] == pytest.approx(np.sqrt(2))
    assert len(r) == 4 + 4 + 8
    o = doe.central_composite(f2, alpha="orthogonal", center=(4, 4), order="pyDOE3")
    np.testing.assert_allclose(o[["X5", "X6"]].to_numpy(), pyDOE3.ccdesign(2, center=(4, 4)))
    fc = doe.central_composite(f2, face="faced")
    assert fc.attrs["alpha"] == 1 and set(fc.X5) == {-1, 0, 1}
    ins = doe.central_composite(f2, alpha="rotatable", face="inscribed", center=(0, 1), order="pyDOE3")
    np.testing.assert_allclose(ins[["X5", "X6"]].to_numpy(),
                               pyDOE3.ccdesign(2, center=(0, 1), alpha="r", face="cci"))
    three = doe.central_composite({"X4": (0.25, 0.55), "X5": (0.45, 0.95), "X6": (0.001, 0.15)}, alpha=1.5, center=2)
    assert len(three) == 8 + 6 + 2
    for kw, msg in [({"alpha": "weird"}, "alpha"), ({"alpha": -1}, "positive"), ({"face": "x"}, "face"),
                    ({"face": "ccf", "alpha": 2}, "faced"), ({"center": (1, 2, 3)}, "center"),
                    ({"order": "random"}, "order")]:
        with pytest.raises(InputError, match=msg):
            doe.central_composite(f2, **kw)
    with pytest.raises(InputError, match="two factors"):
        doe.central_composite({"X5": (0.45, 0.55)})


def test_verification_design():
    d = doe.verification_design({"friction_rr": 0.5, "rolling_rr": 0.0146}, 3)
    assert list(d.seed) == [10007, 10009, 10037]
    assert list(d.replicate) == [1, 2, 3]
    assert (d.friction_rr == 0.5).all() and (d.rolling_rr == 0.0146).all()
    assert (d.density_kg_m3 == 1450).all()
    assert d.X5.iloc[0] == pytest.approx(-0.8)
    d2 = doe.verification_design({"X5": 0.55}, 2, seeds=[15485863, 32452843])
    assert list(d2.seed) == [15485863, 32452843]
    for seeds, msg in [([10007], "2 replicates"), ([10007, 10008], "prime"), ([7, 11], "prime"),
                       ([10007, 10007], "differ")]:
        with pytest.raises(InputError, match=msg):
            doe.verification_design({"X5": 0.55}, 2, seeds=seeds)
    with pytest.raises(InputError, match="unknown factor"):
        doe.verification_design({"mu_s": 0.55})


def test_factor_spec_errors():
    with pytest.raises(InputError, match="low < high"):
        doe.as_factors({"friction_rr": (0.5, 0.5)})
    with pytest.raises(InputError, match="unknown factor"):
        doe.as_factors(["mu_s"])
    with pytest.raises(InputError, match=r"\(low, high\)"):
        doe.as_factors({"friction_rr": 0.5})
    custom = doe.as_factors({"friction_rr": (0.4, 0.6), "cohesion": (0, 1)})
    assert [(f.symbol, f.key) for f in custom] == [("X5", "friction_rr"), ("X10", "cohesion")]
    with pytest.raises(InputError, match="duplicate symbol X5"):
        doe.as_factors({"X5": (0.4, 0.6), "friction_rr": (0.5, 0.7)})


def test_paper_factors_agree_with_ricecal_factors():
    from ricecal.model.factors import FACTOR_TABLE

    assert [(f.symbol, f.key, f.unit, f.low, f.high) for f in doe.PAPER_FACTORS] == \
        [(f.symbol, f.key, f.unit, f.low, f.high) for f in FACTOR_TABLE]
