"""ricecal.calibrate.analysis against the paper: Table 4 -> 5, Table 6 (Eq. 6), Table 8 -> 9, Eq. 7/8.

Findings pinned here (see also the ricecal.calibrate.analysis module docstring):

* Table 5 HWR X2: printed p 0.3408 is a misprint of 0.3108 (its own effect and SS give
  t = -1.0675 on 10 df); 0.3408 is no other p in Table 5 and would need |t| = 1.000.
* Table 6 HWR step 4: 6.34 / 32.38 = 19.580 %, printed 19.57 (truncated, not rounded).
* Table 9 HWR: the ** on X5^2 (p 0.0362) and X6^2 (p 0.0453) should be *; the mean-square
  column is truncated in places (X5 2.34 for 2.347, lack of fit 0.16 for 0.167, pure
  error 0.07 for 0.080).
* Eq. 7 (HWR) = our coded fit except two signs: X6^2 +1.686 (printed -1.686) and X5X6
  -0.0625 (printed +0.062).
* Eq. 8 / Table 9 DWR are close to, not equal to, a fit of the printed Table 8; DWR run 2
  = 32.32 instead of 32.30 reproduces Eq. 8 and the DWR SS of Table 9 except the
  lack-of-fit / pure-error split (0.42 / 0.60 vs printed 0.43 / 0.61). Eq. 8's
  +2.133 X5^2 is genuine (the data give +2.131).
* Verification: the paper's DWR point (0.55, 0.0258) lies on the 33.46 curve; its HWR point
  (0.5, 0.0146) does not lie on the 32.38 curve -- the model gives 33.38 there, and it is
  the friction_rr = 0.5 solution for a target of 33.38. The printed HWR verification
  errors (2.42, 1.67, 0.57 %) are relative to about 33.46, not to 32.38.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from ricecal.calibrate import analysis as A
from ricecal.calibrate import target as T
from ricecal.calibrate import verdict as V
from ricecal.calibrate.doe import PAPER_CCD_LEVELS, PAPER_FACTORS, paper_ccd
from ricecal.errors import InputError

DATA = Path(__file__).parent / "data"
T4, T6, T8 = DATA / "paper_table4.csv", DATA / "paper_table6.csv", DATA / "paper_table8.csv"
SYMS = [f"X{i}" for i in range(1, 10)]

# Table 5 as printed: effect, SS, p for X1..X9 (None = "<0.0001").
TABLE5 = {
    "HWR": {"effect": [0.706, -1.126, 1.296, 0.104, 4.946, 14.516, -0.084, 0.154, 0.424],
            "ss": [2.49, 6.34, 8.40, 0.05, 122.31, 1053.57, 0.04, 0.12, 0.9],
            "p": [0.5184, 0.3408, 0.2473, 0.9234, 0.0009, None, 0.9381, 0.8868, 0.6962]},
    "DWR": {"effect": [-0.146, 1.006, 0.760, -0.790, 2.640, 15.040, 0.456, 0.990, -0.070],
            "ss": [0.11, 5.06, 2.89, 3.12, 34.85, 1131.01, 1.04, 4.90, 0.02],
            "p": [0.7725, 0.0678, 0.1530, 0.1390, 0.0003, None, 0.3753, 0.0716, 0.8895]},
}

HWR_TEXT = """\
Plackett-Burman significance analysis: HWR (20 runs, 9 factors, residual df 10)
Parameter Key                   Effect  Sum of squares     P value
X1        poisson_ratio          0.706            2.49      0.5184
X2        density_kg_m3         -1.126            6.34      0.3108
X3        shear_modulus_mpa      1.296            8.40      0.2473
X4        restitution_rr         0.104            0.05      0.9234
X5        friction_rr            4.946          122.31    0.0009**
X6        rolling_rr            14.516         1053.57   <0.0001**
X7        restitution_rs        -0.084            0.04      0.9381
X8        friction_rs            0.154            0.12      0.8868
X9        rolling_rs             0.424            0.90      0.6962
R^2 = 0.9555   MSE = 5.5631
Note: ** P<0.01, * P<0.05"""


@pytest.mark.parametrize("resp", ["HWR", "DWR"])
def test_pb_reproduces_table5(resp):
    r = A.analyze_file(T4, design="pb", response=resp)
    t, exp = r.table, TABLE5[resp]
    assert list(t.factor) == SYMS and list(t.key) == [f.key for f in PAPER_FACTORS]
    np.testing.assert_array_equal(t.effect.round(3), exp["effect"])
    np.testing.assert_array_equal(t.ss.round(2), exp["ss"])
    np.testing.assert_allclose(t.coef, t.effect / 2)
    np.testing.assert_allclose(t.ss, 20 * t.effect ** 2 / 4)  # orthogonal: SS = N e^2 / 4
    for i, p in enumerate(exp["p"]):
        if resp == "HWR" and i == 1:
            continue  # misprint, see test_table5_hwr_x2_p_is_a_misprint
        if p is None:
            assert t.p[i] < 1e-4
        else:
            assert round(t.p[i], 4) == p
    assert list(t.flag) == ["", "", "", "", "**", "**", "", "", ""]
    assert r.significant() == ["X5", "X6"] and r.df_resid == 10


def test_table5_hwr_x2_p_is_a_misprint():
    t = A.analyze_file(T4, design="pb", response="HWR").table.set_index("factor")
    assert t.at["X2", "t"] == pytest.approx(-1.0675, abs=1e-4)
    assert round(t.at["X2", "p"], 4) == 0.3108  # printed 0.3408: one digit (1 -> 4) off
    printed = [p for r in TABLE5.values() for p in r["p"] if p is not None]
    assert printed.count(0.3408) == 1  # 0.3408 is not another factor's p
    assert stats.t.isf(0.3408 / 2, 10) == pytest.approx(1.000, abs=1e-3)  # would need |t| = 1.000


def test_pb_to_text_and_json():
    r = A.analyze_file(T4, design="pb", response="HWR")
    assert r.to_text() == HWR_TEXT
    d = json.loads(json.dumps(r.to_dict()))
    assert d["kind"] == "plackett_burman" and d["n_runs"] == 20
    assert d["table"][5]["factor"] == "X6" and d["table"][5]["flag"] == "**"


def test_pb_from_natural_columns_gives_the_same_result():
    t4 = pd.read_csv(T4)
    nat = pd.DataFrame({f.key: np.where(t4[f.symbol] > 0, f.high, f.low) for f in PAPER_FACTORS})
    nat["HWR"] = t4.HWR
    a, b = A.analyze_pb(nat, "HWR"), A.analyze_pb(t4, "HWR")
    pd.testing.assert_frame_equal(a.table, b.table)
    sub = A.analyze_pb(t4, "HWR", factors=["X5", "rolling_rr"])
    assert list(sub.table.factor) == ["X5", "X6"] and sub.df_resid == 17


def test_relative_error_eq6_and_table6():
    t6 = pd.read_csv(T6)
    for resp, alpha in (("HWR", 32.38), ("DWR", 33.46)):
        y = A.relative_error(t6[resp], alpha) * 100
        printed = t6[f"{resp}_Y_pct"].to_numpy()
        np.testing.assert_allclose(y, printed, atol=0.0100001)
        exact = np.round(y, 2) == printed
        if resp == "HWR":  # 6.34 / 32.38 = 19.580 %, printed 19.57 (truncated)
            assert list(np.flatnonzero(~exact)) == [3] and y[3] == pytest.approx(19.580, abs=1e-3)
        else:
            assert exact.all()
    assert A.relative_error(30.15, 32.38) == pytest.approx(0.0689, abs=1e-4)
    with pytest.raises(InputError, match="non-zero"):
        A.relative_error(1.0, 0.0)


def test_steepest_ascent_bracket_matches_paper_choice():
    t6 = pd.read_csv(T6)
    h = A.steepest_ascent_bracket(t6, 32.38, "HWR")
    assert (h.best_step, h.low_step, h.high_step, h.bracketed) == (2, 1, 3, True)
    d = A.steepest_ascent_bracket(t6, 33.46, "DWR")
    assert (d.best_step, d.low_step, d.high_step) == (3, 2, 4)
    for res, variety in ((h, "HWR"), (d, "DWR")):  # -> Table 7
        lv = res.levels.set_index("factor")
        for key, (lo, hi) in PAPER_CCD_LEVELS[variety].items():
            assert (lv.at[key, "low"], lv.at[key, "high"]) == (lo, hi)
    json.dumps(h.to_dict())
    assert "CCD -1 = step 1, +1 = step 3" in h.to_text()
    end = A.steepest_ascent_bracket(t6, 50.0, "HWR")
    assert not end.bracketed and (end.low_step, end.high_step) == (5, 6)


def test_the_monotone_centre_pools_a_scattered_path_and_agrees_on_the_papers():
    """The paper's smooth EDEM paths give the same CCD either way; the 40 g LIGGGHTS HWR path
    (one seed a step, docs/calibration/hwr) has its least error at step 3 while the pooled fit
    crosses 32.38 deg at step 1.77: CCD on steps 1-3."""
    t6 = pd.read_csv(T6)
    for col, target, centre in (("HWR", 32.38, 2), ("DWR", 33.46, 3)):
        b = A.steepest_ascent_bracket(t6, target, col, rule="monotone")
        assert (b.best_step, b.least_error_step, b.rule) == (centre, centre, "monotone")
    hwr = pd.DataFrame({"step": range(1, 7), "friction_rr": [0.45, 0.5, 0.55, 0.6, 0.65, 0.7],
                        "aor": [29.8, 33.8, 32.5, 37.4, 32.7, 37.3]})
    least = A.steepest_ascent_bracket(hwr, 32.38, "aor")
    mono = A.steepest_ascent_bracket(hwr, 32.38, "aor", rule="monotone")
    assert (least.best_step, least.low_step, least.high_step) == (3, 2, 4)
    assert (mono.best_step, mono.low_step, mono.high_step, mono.least_error_step) == (2, 1, 3, 3)
    # the fit pools steps 2-3 (33.15) and 4-5 (35.05): 1 + (32.38 - 29.8) / (33.15 - 29.8)
    assert mono.crossing == pytest.approx(1 + (32.38 - 29.8) / (33.15 - 29.8))
    assert list(mono.levels.set_index("factor").loc["friction_rr"]) == [0.45, 0.55]
    # a step left out (no AOR) leaves a gap in the step numbers; the crossing is in step numbers
    gap = A.steepest_ascent_bracket(hwr.drop(index=1), 32.38, "aor", rule="monotone")
    assert gap.crossing == pytest.approx(1 + 2 * (32.38 - 29.8) / (32.5 - 29.8)) and gap.best_step == 3
    # wholly above or below the target: the path's start or end, not bracketed
    assert A.steepest_ascent_bracket(hwr, 20.0, "aor", rule="monotone").best_step == 1
    top = A.steepest_ascent_bracket(hwr, 45.0, "aor", rule="monotone")
    assert (top.best_step, top.bracketed, top.crossing) == (6, False, None)
    with pytest.raises(InputError, match="centre rule"):
        A.steepest_ascent_bracket(hwr, 32.38, "aor", rule="nearest")


# Table 9 as printed: source -> (df, SS HWR, SS DWR, MS HWR, MS DWR, p HWR, p DWR).
TABLE9 = {
    "Model": (5, 32.38, 30.42, 6.48, 6.08, None, None),
    "X5": (1, 2.35, 0.83, 2.34, 0.83, 0.0029, 0.0494),
    "X6": (1, 29.24, 28.38, 29.24, 28.38, None, None),
    "X5X6": (1, 0.02, 0.10, 0.02, 0.10, 0.7260, 0.4396),
    "X5^2": (1, 0.78, 1.11, 0.78, 1.11, 0.0362, 0.0289),
    "X6^2": (1, 0.69, 0.98, 0.69, 0.98, 0.0453, 0.0366),
    "Residual": (7, 0.82, 1.03, 0.12, 0.15, np.nan, np.nan),
    "Lack of fit": (3, 0.50, 0.43, 0.16, 0.14, 0.2432, 0.4990),
    "Pure error": (4, 0.32, 0.61, 0.07, 0.15, np.nan, np.nan),
    "Total": (12, 33.21, 31.45, np.nan, np.nan, np.nan, np.nan),
}
EQ7 = {"Intercept": 33.446, "X5": 0.722, "X6": 2.549, "X5^2": -1.794, "X6^2": -1.686, "X5X6": 0.062}
EQ8 = {"Intercept": 34.327, "X5": 0.43, "X6": 2.511, "X5^2": 2.133, "X6^2": -2.007, "X5X6": 0.157}


def _fit(resp, df=None):
    df = pd.read_csv(T8) if df is None else df
    return A.fit_ccd(df, resp, levels=PAPER_CCD_LEVELS[resp], source=str(T8))


def test_ccd_hwr_reproduces_table9():
    f = _fit("HWR")
    a = f.anova.set_index("source")
    assert list(a.index) == list(TABLE9)
    for src, (dof, ss, _, ms, _, p, _) in TABLE9.items():
        assert a.at[src, "df"] == dof
        assert round(a.at[src, "ss"], 2) == ss
        if np.isfinite(ms):  # MS partly truncated in print (X5, lack of fit, pure error)
            assert a.at[src, "ms"] == pytest.approx(ms, abs=0.0101)
        if p is None:
            assert a.at[src, "p"] < 1e-4
        elif np.isfinite(p):
            assert round(a.at[src, "p"], 4) == p
    assert round(f.r_squared, 4) == 0.9753
    # paper flags X5^2 and X6^2 "**"; p > 0.01 means "*"
    assert a.at["X5^2", "flag"] == "*" and a.at["X6^2", "flag"] == "*"
    assert f.formula == "HWR ~ X5 + X6 + X5:X6 + I(X5 ** 2) + I(X6 ** 2)"


def test_eq7_vs_fit_two_sign_misprints():
    c = _fit("HWR").coefficients.set_index("term")["coef"]
    for term, printed in EQ7.items():
        if term in ("X6^2", "X5X6"):
            assert round(c[term], 3) == pytest.approx(-printed, abs=0.001)  # sign differs
        else:
            assert round(c[term], 3) == printed
    assert c["X6^2"] == pytest.approx(1.6863, abs=1e-4) and c["X5X6"] == pytest.approx(-0.0625)
    assert _fit("HWR").equation() == ("HWR = 33.446 + 0.722 X5 + 2.549 X6 - 1.794 X5^2 + 1.686 X6^2"
                                      " - 0.062 X5X6")


def test_ccd_dwr_close_to_table9_and_eq8():
    f = _fit("DWR")
    a = f.anova.set_index("source")
    for src, (dof, _, ss, _, ms, p, _) in TABLE9.items():
        assert a.at[src, "df"] == dof and a.at[src, "ss"] == pytest.approx(ss, abs=0.1)
    assert f.r_squared == pytest.approx(0.9671, abs=5e-4) and round(f.r_squared, 4) == 0.9675
    assert round(a.at["X5", "p"], 4) == 0.0503  # printed 0.0494*: not significant on Table 8
    assert round(a.at["Lack of fit", "p"], 4) == 0.5049  # printed 0.4990
    c = f.coefficients.set_index("term")["coef"]
    for term, printed in EQ8.items():
        assert c[term] == pytest.approx(printed, abs=0.006)
    assert c["X5^2"] == pytest.approx(2.1314, abs=1e-4)  # +2.133 X5^2 is what the data say


def test_dwr_run2_32_32_reproduces_eq8_and_table9_ss():
    t8 = pd.read_csv(T8)
    t8.loc[t8.run == 2, "DWR"] = 32.32
    f = _fit("DWR", t8)
    c = f.coefficients.set_index("term")["coef"]
    for term, printed in EQ8.items():
        assert c[term] == pytest.approx(printed, abs=0.0031)
    a = f.anova.set_index("source")
    for src, (_, _, ss, *_rest) in TABLE9.items():
        if src not in ("Lack of fit", "Pure error"):
            assert round(a.at[src, "ss"], 2) == ss
    # the residual 1.03 splits 0.42 + 0.60 here, printed 0.43 + 0.61
    assert (round(a.at["Lack of fit", "ss"], 2), round(a.at["Pure error", "ss"], 2)) == (0.42, 0.60)


def test_ccd_result_api():
    f = _fit("HWR")
    d = json.loads(json.dumps(f.to_dict()))
    assert d["kind"] == "central_composite" and d["levels"][0]["key"] == "friction_rr"
    assert "X6^2" in f.to_text() and "R^2 = 0.9753" in f.to_text()
    t8 = pd.read_csv(T8)
    np.testing.assert_allclose(f.predict(t8), f.model.fittedvalues)
    nat = f.natural_coefficients().set_index("term")["coef"]
    u = {"friction_rr": 0.52, "rolling_rr": 0.021}
    by_hand = (nat["Intercept"] + nat["friction_rr"] * 0.52 + nat["rolling_rr"] * 0.021
               + nat["friction_rr^2"] * 0.52 ** 2 + nat["rolling_rr^2"] * 0.021 ** 2
               + nat["friction_rr*rolling_rr"] * 0.52 * 0.021)
    assert f.predict(u, natural=True)[0] == pytest.approx(by_hand)
    assert f.predict({"X5": 0.4, "X6": 0.4})[0] == pytest.approx(f.predict(u, natural=True)[0])
    assert 0 < f.r_squared_pred < f.r_squared_adj < f.r_squared
    # levels inferred from coded + natural columns side by side
    both = paper_ccd("HWR").assign(HWR=t8.HWR)
    g = A.fit_ccd(both, "HWR", factors=["X5", "X6"])
    pd.testing.assert_frame_equal(g.levels, f.levels)


def test_solve_target_hwr_paper_point_is_not_on_the_curve():
    f = _fit("HWR")
    s = T.solve_target(f, 32.38)
    np.testing.assert_allclose(s.curve.predicted, 32.38, atol=1e-9)
    assert s.curve.X5.between(-1, 1).all() and s.curve.X6.between(-1, 1).all()
    assert {"branch", "X5", "X6", "friction_rr", "rolling_rr", "predicted"} <= set(s.curve.columns)
    p = s.point.iloc[0]  # default rule: closest to the design centre
    assert (round(p.friction_rr, 4), round(p.rolling_rr, 4)) == (0.4825, 0.0107)
    assert p.predicted == pytest.approx(32.38)
    paper = f.predict({"friction_rr": 0.5, "rolling_rr": 0.0146}, natural=True)[0]
    assert paper == pytest.approx(33.38, abs=0.005)  # 1.00 deg above the 32.38 target
    d = np.hypot(s.curve.X5 - 0.0, s.curve.X6 - (0.0146 - 0.015) / 0.015)
    assert d.min() > 0.1  # coded distance from the paper's point to the 32.38 curve
    with pytest.raises(InputError, match="no solution"):  # nothing at friction_rr = 0.5
        T.solve_target(f, 32.38, bounds={"X5": (0, 0)})
    near = T.solve_target(f, 32.38, closest_to={"friction_rr": 0.5}).point.iloc[0]
    assert near.friction_rr == pytest.approx(0.4945, abs=1e-3) and near.rolling_rr < 0.005
    # the paper's HWR point is the friction_rr = 0.5 solution for a target of 33.38
    alt = T.solve_target(f, 33.38, closest_to={"friction_rr": 0.5}).point.iloc[0]
    assert (alt.friction_rr, round(alt.rolling_rr, 4)) == (0.5, 0.0146)
    json.dumps(s.to_dict())
    assert "closest to the design centre" in s.to_text()


def test_solve_target_dwr_paper_point_is_on_the_curve():
    f = _fit("DWR")
    assert f.predict({"friction_rr": 0.55, "rolling_rr": 0.0258}, natural=True)[0] == pytest.approx(33.46, abs=0.005)
    p = T.solve_target(f, 33.46, closest_to={"friction_rr": 0.55}).point.iloc[0]
    assert (p.friction_rr, round(p.rolling_rr, 4)) == (0.55, 0.0258)
    c = T.solve_target(f, 33.46).point.iloc[0]
    assert (round(c.friction_rr, 3), round(c.rolling_rr, 4)) == (0.549, 0.0258)
    lo = T.solve_target(f, 33.46, minimise=lambda z: z["X6"]).point.iloc[0]
    assert lo.predicted == pytest.approx(33.46) and lo.X6 == pytest.approx(-0.7989, abs=1e-3)
    other = T.solve_target(f, 33.46, minimise=_fit("HWR"))
    assert "minimum of HWR" in other.rule


def _mean_band(t8: pd.DataFrame, rice: str, x5: float, x6: np.ndarray, level: float = 0.95):
    """The fitted mean and its confidence half-width along X6, by hand: the quadratic's design
    matrix, least squares, s^2 = RSS / (n - p) and t * sqrt(s^2 x (X'X)^-1 x')."""
    def rows(a, b):
        a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
        return np.column_stack([np.ones_like(a), a, b, a * b, a * a, b * b])
    X, y = rows(paper_ccd(rice)["X5"], paper_ccd(rice)["X6"]), t8[rice].to_numpy(float)
    beta, rss = np.linalg.lstsq(X, y, rcond=None)[:2]
    dof = len(y) - X.shape[1]
    cov = float(rss[0]) / dof * np.linalg.inv(X.T @ X)
    x = rows(x5, x6)
    return x @ beta, stats.t.ppf(0.5 + level / 2, dof) * np.sqrt(np.einsum("ij,jk,ik->i", x, cov, x))


def test_calibration_interval_of_the_paper_dwr_point():
    """The paper's DWR surface pins rolling_rr to 0.0241-0.0272 at friction_rr 0.55 (its EDEM runs scatter
    little about the quadratic): where its 95 %
    interval of the mean holds 33.46 deg, checked at the ends against the band computed by hand."""
    f = _fit("DWR")
    p = T.solve_target(f, 33.46, closest_to={"friction_rr": 0.55}).point.iloc[0]
    iv = T.calibration_interval(f, 33.46, {"X5": p.X5, "X6": p.X6}, "X6")
    assert (iv["factor"], iv["symbol"], iv["n_rows"], iv["level"]) == ("rolling_rr", "X6", 13, 0.95)
    assert (round(iv["low"], 4), round(iv["high"], 4)) == (0.0241, 0.0272) and iv["low"] < iv["value"] < iv["high"]
    assert not iv["low_open"] and not iv["high_open"]
    step = 2 / 800 * 0.015                      # the grid's step in rolling_rr (DWR's CCD: 0.015..0.045)
    ends = (np.array([iv["low"], iv["low"] - step, iv["high"], iv["high"] + step]) - 0.03) / 0.015
    mean, half = _mean_band(pd.read_csv(T8), "DWR", p.X5, ends)
    holds = np.abs(mean - 33.46) <= half
    assert holds.tolist() == [True, False, True, False]
    # the HWR surface at friction_rr 0.5 reaches 32.38 only near rolling_rr 0: the interval runs to the box's edge
    h = _fit("HWR")
    q = T.solve_target(h, 32.38, closest_to={"friction_rr": 0.5}).point.iloc[0]
    hv = T.calibration_interval(h, 32.38, {"X5": q.X5, "X6": q.X6}, "X6")
    assert hv["low_open"] and hv["low"] == 0.0 and not hv["high_open"] and hv["high"] > hv["value"]
    # a point the interval does not hold (as after runs that moved the surface): the nearest part of it
    away = T.calibration_interval(f, 33.46, {"X5": p.X5, "X6": -1.0}, "X6")
    assert not away["holds_value"] and (away["low"], away["high"]) == (iv["low"], iv["high"])
    assert "not at 0.015, the verified point" in V.interval_words(away)
    none = T.calibration_interval(f, 60.0, {"X5": p.X5, "X6": p.X6}, "X6")      # held nowhere on the line
    assert none["low"] is None and none["high"] is None and not none["holds_value"]
    assert V.interval_words(none).startswith("none: the surface's 95 % interval of the mean (13 runs) holds")
    with pytest.raises(InputError, match="solve_for 'X9'"):
        T.calibration_interval(f, 33.46, {"X5": 0.0, "X6": 0.0}, "X9")
    assert V.interval_words(iv) == "rolling_rr 0.0241 to 0.0272 (95 %, 13 runs)"
    assert V.interval_words(hv).endswith("; at the CCD box's low edge: the runs do not bound it there)")


def test_verification_errors_in_paper_are_relative_to_33_46():
    hwr, dwr = [32.64, 34.02, 33.27], [33.29, 32.70, 33.36]
    e32 = A.relative_error(hwr, 32.38) * 100
    e33 = A.relative_error(hwr, 33.46) * 100
    np.testing.assert_allclose(e33, [2.42, 1.67, 0.57], atol=0.035)  # printed HWR errors
    assert e32.max() > 3  # against its own 32.38 run 2 is 5.06 %, not < 3 %
    np.testing.assert_allclose(A.relative_error(dwr, 33.46) * 100, [0.51, 2.25, 0.29], atol=0.025)


def _csv(tmp_path, text):
    p = tmp_path / "t.csv"
    p.write_text(text)
    return p


def test_analyze_file_errors(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        A.analyze_file(tmp_path / "none.csv", response="HWR")
    with pytest.raises(InputError, match=r"paper_table4.csv: missing column 'AOR'"):
        A.analyze_file(T4, response="AOR")
    with pytest.raises(InputError, match="design"):
        A.analyze_file(T4, design="bbd", response="HWR")
    bad = pd.read_csv(T4).astype(object)
    bad.loc[4, "X3"] = "high"
    with pytest.raises(InputError, match=r"column 'X3', row 5: 'high' is not a number"):
        A.analyze_file(_csv(tmp_path, bad.to_csv(index=False)), response="HWR")
    with pytest.raises(InputError, match="too few runs: 8 runs for 9 factors"):
        A.analyze_file(_csv(tmp_path, pd.read_csv(T4).head(8).to_csv(index=False)), response="HWR")
    with pytest.raises(InputError, match=r"column 'X5', row 5: coded level -0.5 is not -1/\+1"):
        A.analyze_file(T8, design="pb", response="HWR")
    with pytest.raises(InputError, match="too few runs: 6 runs"):
        A.analyze_file(_csv(tmp_path, pd.read_csv(T8).head(6).to_csv(index=False)), design="ccd", response="HWR")
    with pytest.raises(InputError, match="no factor columns"):
        A.analyze_file(_csv(tmp_path, "a,b\n1,2\n3,4\n"), response="b")
    with pytest.raises(InputError, match="missing factor column 'X7'"):
        A.analyze_file(T8, design="ccd", response="HWR", factors=["X5", "X7"])
    nat = pd.DataFrame({"friction_rr": [0.45, 0.55], "HWR": [1, 2]})
    with pytest.raises(InputError, match=r"'friction_rr' holds natural values; .*levels="):
        A.fit_ccd(nat, "HWR")
    with pytest.raises(InputError, match="cannot support a quadratic"):
        A.fit_ccd(pd.read_csv(T4).assign(X9=1.0), "HWR", factors=["X1", "X2"])
    with pytest.raises(InputError, match="cannot read|no rows|no factor"):
        A.analyze_file(_csv(tmp_path, ""), response="HWR")


def test_analyze_file_ccd_and_tab_separated(tmp_path):
    r = A.analyze_file(T8, design="ccd", response="DWR")
    assert round(r.r_squared, 4) == 0.9675 and r.levels is None
    tsv = _csv(tmp_path, pd.read_csv(T4).to_csv(index=False, sep="\t"))
    assert A.analyze_file(tsv, response="HWR").to_text() == HWR_TEXT


# ---------------------------------------------------------------- verification verdict
@pytest.mark.parametrize("aors,predicted,reached,passed,cause,resolved", [
    ([33.2, 33.5, 33.8], 33.4, True, True, None, True),        # met, interval inside +-3 % (+-1.00 deg)
    ([31.0, 34.5, 35.0], 33.4, True, True, None, False),       # met on the mean, interval too wide
    ([30.0, 34.0, 28.0], 33.4, True, False, "scatter", False),  # 30.67: -8.3 %, the target inside the interval
    ([31.0, 31.5, 30.5], 33.3, True, False, "model", False),    # 31.00: the interval 29.76..32.24 excludes it
    ([30.0, 30.5, 31.0], 31.0, False, False, "surface", False),  # the surface never reached the target
])
def test_verification_verdict_names_why_the_criterion_is_missed(aors, predicted, reached, passed, cause, resolved):
    v = V.verification_verdict(aors, 33.46, predicted, reached)
    assert (v["passed"], v["cause"], v["resolved"]) == (passed, cause, resolved)
    mean = sum(aors) / 3
    assert v["error_pct"] == pytest.approx((mean - 33.46) / 33.46 * 100)
    assert v["over_pct"] == pytest.approx(max(0.0, abs(v["error_pct"]) - 3.0))
    assert v["sentence"].startswith("met" if passed else f"missed by {v['over_pct']:.2f} percentage points")
    words = {"scatter": "within the run-to-run scatter", "model": "the quadratic model predicted 33.30 deg",
             "surface": "does not reach the target inside the CCD box", None: "from 33.46 deg"}
    assert words[cause] in v["sentence"]


def test_verification_verdict_runs_to_resolve_follow_the_scatter():
    # sd 2 deg, tolerance 3 % of 33.46 = 1.0038 deg: t(0.975, 17) 2 / sqrt(18) = 0.994, t(0.975, 16) 2 / sqrt(17)
    # = 1.028 -> 18 runs (the normal quantile's (1.96 * 2 / 1.0038)^2 = 15.25 would say 16)
    assert V.verification_verdict([31.46, 33.46, 35.46], 33.46, 33.46)["runs_to_resolve"] == 18
    # the DWR chain's verification: a mean 0.06 deg inside the edge is not settled by replicates
    v = V.verification_verdict([34.69, 31.64, 35.65, 35.70, 34.34], 33.46, 33.46)
    assert v["passed"] and not v["resolved"] and v["edge_margin_deg"] == pytest.approx(1.0038 - (34.404 - 33.46), abs=1e-6)
    assert v["runs_to_resolve"] > V.SETTLE_MAX_RUNS and "would hardly settle which side" in v["sentence"]
    # a miss within the scatter: the count is to bring the interval off the edge the mean lies beyond
    w = V.verification_verdict([36.3, 37.0, 37.1, 32.0, 38.0], 33.46, 33.46)
    assert w["cause"] == "scatter" and w["edge_margin_deg"] == pytest.approx(36.08 - 33.46 - 1.0038)
    assert w["runs_to_resolve"] == V.replicates_to_resolve(2.3605, w["edge_margin_deg"]) == 11
    # a tight pair: the t interval of 2 or 3 runs is wide, so it takes more than the pair
    assert V.replicates_to_resolve(0.49, 1.0038) == 4
    assert V.verification_verdict([33.0], 33.46, 33.46)["runs_to_resolve"] is None


def test_settle_chance_is_the_predictive_probability_of_the_seeds_left():
    """verdict.settle_chance: the chance that the interval at n_max runs lies on one side of each edge
    of ±3 %, under the posterior of the sd and the mean given the runs so far; checked against a Monte
    Carlo of exactly that draw, and at its limits."""
    target, lo, hi = 33.46, 33.46 * 0.97, 33.46 * 1.03
    # the DWR multi-view verification's first five seeds: mean 32.66 deg, 0.20 deg above the -3 % edge
    first5 = [34.84, 33.24, 30.92, 32.16, 32.13]
    c = V.settle_chance(first5, target, 15)
    rng = np.random.default_rng(7)
    m, s, n, big = np.mean(first5), np.std(first5, ddof=1), 5, 400_000
    sigma = s * np.sqrt((n - 1) / rng.chisquare(n - 1, big))
    mu = rng.normal(m, sigma / np.sqrt(n))
    final = (n * m + rng.normal(mu, sigma / np.sqrt(10)) * 10) / 15      # the 10 runs left, their mean
    half = stats.t.ppf(0.975, 14) * sigma / np.sqrt(15)
    mc = np.mean((np.abs(final - lo) > half) & (np.abs(final - hi) > half))
    assert c == pytest.approx(mc, abs=0.005) and 0.08 < c < 0.12
    # a mean on the target settles inside almost surely when the runs agree; one far outside, outside
    assert V.settle_chance([33.2, 33.5, 33.7, 33.4, 33.5], target, 15) > 0.99
    assert V.settle_chance([40.1, 40.6, 39.8, 40.3, 40.0], target, 15) > 0.99
    # nothing left to add: 1 if the interval is settled now, 0 if not; no sd yet: NaN
    assert V.settle_chance([33.4, 33.5, 33.6], target, 3) == 1.0
    assert V.settle_chance(first5, target, 5) == 0.0
    assert np.isnan(V.settle_chance([33.0], target, 15))
    # more seeds left, a better chance for the same runs so far (a mean 0.4 deg inside the edge)
    some = [31.2, 34.9, 33.0, 32.1, 34.1]
    assert V.settle_chance(some, target, 7) < V.settle_chance(some, target, 15) < V.settle_chance(some, target, 41)
