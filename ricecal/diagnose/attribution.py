"""The statistics of ``ricecal diagnose``: observables as item tables, pooled scatter, z-scores,
the linear calibration model, the bounded refit of base and base + candidate, and the verdict.

Pure functions of tables (no simulation): :mod:`ricecal.diagnose.diagnosis` runs the simulations and
composes these. An *item* is a scalar observable (its key) or a bin of the folded flank
profile (``profile@<r/R>``); an item table has one row per item with ``kind``, ``r``,
``mean``, ``sd`` (one repeat), ``n`` and ``floor`` (measurement resolution).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pandas as pd
from scipy import optimize, stats

from ricecal.diagnose.spec import PROFILE, DiagnoseSpec
from ricecal.diagnose.observables import ObservableSet
from ricecal.diagnose.observables_text import WORDS, summarise

# ---------------------------------------------------------------- observables as item tables
def item_table(obs: ObservableSet, keys: Sequence[str]) -> pd.DataFrame:
    """One row per item (scalar observable, profile bin): mean, sample sd, n, resolution floor,
    and the camera's share of a photograph's scatter where each repeat was seen from several views.

    Items are named by the observable key, profile bins ``profile@<r/R>``. ``views`` is the views
    a repeat's value is the mean of (1 for a photograph and for the discharge); ``view_var`` the
    variance of one view about its repeat's mean, averaged over the repeats (NaN for one view):
    see :func:`view_share`.
    """
    rows = []
    for k in keys:
        if k not in obs.samples:
            continue
        v = np.asarray(obs.samples[k], float)
        f = np.asarray(obs.floors[k], float)
        ok = np.isfinite(v)
        if not ok.any():
            continue
        vv = obs.view_var.get(k)
        rows.append({"item": k, "kind": "scalar", "r": math.nan, "mean": float(v[ok].mean()),
                     "sd": float(v[ok].std(ddof=1)) if ok.sum() > 1 else math.nan, "n": int(ok.sum()),
                     "floor": float(np.sqrt(np.mean(np.where(np.isfinite(f[ok]), f[ok], 0.0) ** 2))),
                     **_views(obs.views, None if vv is None else np.asarray(vv, float)[ok])})
    for j, r in enumerate(obs.grid):
        col = obs.profile_samples[:, j]
        pv = obs.profile_view_var
        rows.append({"item": f"{PROFILE}@{r:.2f}", "kind": "profile", "r": float(r), "mean": float(col.mean()),
                     "sd": float(col.std(ddof=1)) if col.size > 1 else math.nan, "n": int(col.size),
                     "floor": float(np.sqrt(np.mean(obs.profile_floor ** 2))),
                     **_views(obs.views, None if pv is None else pv[:, j])})
    return pd.DataFrame(rows).set_index("item")


def _views(k: int, view_var: np.ndarray | None) -> dict:
    """An item's ``views`` and ``view_var`` columns: one view where it has no view variances (a
    photograph, a discharge key), else the mean of its repeats' finite ones."""
    vv = view_var[np.isfinite(view_var)] if view_var is not None else np.array([])
    if view_var is None or k <= 1:
        return {"views": 1, "view_var": math.nan}
    return {"views": int(k), "view_var": float(vv.mean()) if vv.size else math.nan}


def view_share(row: pd.Series) -> float:
    """The variance a group's repeats lack against one photograph, from seeing each pile from
    ``views`` azimuths: ``view_var (1 - 1/views)`` (0 for one view).

    One photograph of a pile scatters by the pile's own variation plus where the camera stood,
    ``s_1^2 = s_pile^2 + s_view^2``; the mean over K views of one pile by
    ``s_pile^2 + s_view^2 / K``, which is ``s_1^2`` less this share. ``view_var`` (each view's
    variance about its pile's mean over the views) estimates ``s_view^2`` from the group's own
    piles.

    >>> view_share(pd.Series({"views": 4, "view_var": 2.0}))
    1.5
    >>> view_share(pd.Series({"views": 1, "view_var": float("nan")}))
    0.0
    """
    k = int(row.get("views", 1) or 1)
    vv = float(row.get("view_var", math.nan))
    return vv * (1.0 - 1.0 / k) if k > 1 and math.isfinite(vv) else 0.0


def pooled_sd(tables: Sequence[pd.DataFrame]) -> pd.Series:
    """Per item, one photograph's SD pooled over groups: sqrt(sum (n-1) (s^2 + share) / sum (n-1)).

    ``share`` (:func:`view_share`) is 0 for groups measured one photograph a repeat (the
    recording); a group whose repeats are means over several views scatters less by it, and
    it is added back so that every group estimates the same one-photograph scatter.
    """
    num, den = {}, {}
    for t in tables:
        for item, row in t.iterrows():
            if row["n"] > 1 and np.isfinite(row["sd"]):
                num[item] = num.get(item, 0.0) + (row["n"] - 1) * (row["sd"] ** 2 + view_share(row))
                den[item] = den.get(item, 0.0) + (row["n"] - 1)
    return pd.Series({k: math.sqrt(num[k] / den[k]) for k in num if den[k] > 0}, dtype=float)


#: A group's own scatter replaces the pooled one when it exceeds it beyond this chance
#: (:func:`own_scatter`).
SCATTER_ALPHA = 1e-3


#: A group seen from several views is never trusted to scatter by less than this share of one
#: photograph's variance (the camera's share is estimated, and the pooled scatter is noisy).
VIEW_FLOOR = 0.05


def own_scatter(row: pd.Series, sd_one: float, alpha: float = SCATTER_ALPHA) -> float:
    """One repeat's scatter of one group (a row of an item table): the pooled ``sd_one``, or the
    group's own sample sd where that exceeds it beyond chance.

    ``sd_one`` is one photograph's scatter (:func:`pooled_sd`); for a group whose repeats are
    means over several camera views it is first lowered by the camera's share
    (:func:`view_share`), never below :data:`VIEW_FLOOR` of its variance.

    The pooled scatter assumes every setting scatters alike. A threshold effect breaks that: under
    cohesion the funnel arches over its outlet in one seed and not the next, so the mass it lets
    out scatters by grams where the recording and the free-flowing calibration points agree to a
    few hundredths of a gram, and a residual inside that setting's own scatter would read as tens
    of SE. A group's own sd is used when ``(n - 1) s^2 / sd_one^2`` lies beyond the upper
    ``alpha`` tail of chi-square(n - 1) (one-sided: a group is never trusted to scatter less than
    the pool).

    >>> row = pd.Series({"sd": 0.56, "n": 2})
    >>> own_scatter(row, 0.024)
    0.56
    >>> own_scatter(pd.Series({"sd": 0.03, "n": 2}), 0.024)
    0.024
    """
    s, n = float(row.get("sd", math.nan)), int(row.get("n", 0))
    if not np.isfinite(sd_one):
        return sd_one
    share = view_share(row)
    if share > 0.0:   # the repeats are means over several views: they scatter by less than one photograph
        sd_one = math.sqrt(max(sd_one ** 2 - share, VIEW_FLOOR * sd_one ** 2))
    if n < 2 or not np.isfinite(s) or s <= sd_one:
        return sd_one
    if sd_one <= 0:
        return s
    return s if stats.chi2.sf((n - 1) * s ** 2 / sd_one ** 2, n - 1) < alpha else sd_one


def combined_se(a: pd.Series, b: pd.Series, sd_one: float) -> float:
    """SE of the difference of two item means (rows ``a``, ``b`` of item tables).

    ``sd_one`` is one repeat's pooled scatter (NaN: unknown, then only the floor counts); each
    group's scatter is :func:`own_scatter` (the pooled one unless its own exceeds it beyond chance):
    max(sqrt(s_a^2 / n_a + s_b^2 / n_b), sqrt(floor_a^2 / n_a + floor_b^2 / n_b)).
    """
    if np.isfinite(sd_one):
        s_a, s_b = own_scatter(a, sd_one), own_scatter(b, sd_one)
        se_pool = math.sqrt(s_a ** 2 / a["n"] + s_b ** 2 / b["n"])
    else:
        se_pool = 0.0
    return max(se_pool, math.sqrt(a["floor"] ** 2 / a["n"] + b["floor"] ** 2 / b["n"]))


def residuals(rec: pd.DataFrame, sim: pd.DataFrame, sd: pd.Series, label: str = "simulated",
              instrument: pd.Series | None = None) -> pd.DataFrame:
    """Residual simulated - recorded, SE (pooled scatter, floored by resolution) and z per item.

    The frame has the columns of :func:`ricecal.diagnose.observables.compare` (``observable``, ``kind``,
    ``r``, ``recorded``, ``simulated``, ``residual``, ``se``, ``z``), so
    :func:`ricecal.diagnose.observables_text.summarise` can say it in words. ``instrument`` (item ->
    sd, :func:`ricecal.diagnose.instrument.load_instrument`) is how far a photo and a silhouette of one
    pile disagree: it adds in quadrature, ``se = sqrt(se_stat^2 + se_camera^2)``, and never shrinks
    with repeats; ``se_stat`` and ``se_camera`` are kept as columns.
    """
    items = [i for i in rec.index if i in sim.index]
    rows = []
    for i in items:
        a, b = rec.loc[i], sim.loc[i]
        se_stat = combined_se(a, b, sd.get(i, math.nan))
        cam = float(instrument.get(i, 0.0)) if instrument is not None else 0.0
        cam = cam if math.isfinite(cam) else 0.0
        se = math.sqrt(se_stat ** 2 + cam ** 2)
        res = b["mean"] - a["mean"]
        z = res / se if se > 0 else (0.0 if res == 0 else math.nan)
        rows.append({"item": i, "observable": PROFILE if a["kind"] == "profile" else i, "kind": a["kind"],
                     "r": a["r"], "recorded": a["mean"], "n_recorded": int(a["n"]), label: b["mean"],
                     "simulated": b["mean"], "n_simulated": int(b["n"]), "residual": res, "se": se, "z": z,
                     "se_stat": se_stat, "se_camera": cam,
                     "unit": "mm" if a["kind"] == "profile" else WORDS[i][0]})
    df = pd.DataFrame(rows).set_index("item")
    df.attrs["radius_units"] = "r/R"
    df.attrs["base_radius_mm"] = float(rec.loc["base_radius_mm", "mean"]) if "base_radius_mm" in rec.index else None
    return df


def chi2(df: pd.DataFrame, items: Sequence[str]) -> tuple[float, int]:
    """Sum of z^2 over the finite z of ``items``, and how many there were."""
    z = df.loc[[i for i in items if i in df.index], "z"].to_numpy(float)
    z = z[np.isfinite(z)]
    return float(np.sum(z * z)), int(z.size)


def chi2_gap(a: pd.DataFrame, b: pd.DataFrame, items: Sequence[str]) -> tuple[float, float]:
    """chi2(b) - chi2(a) over ``items`` and its standard deviation from the noise of the means.

    ``a`` and ``b`` are :func:`residuals` frames of two simulations against one recording. Each
    item's SE splits into the recording's and the simulation's share of the variance
    (``se^2 = v_rec + v_sim`` in the ratio ``1/n_rec : 1/n_sim``); ``z_a`` and ``z_b`` then are
    Gaussian with the observed z as mean, unit-ish variance and covariance ``v_rec / (se_a se_b)``
    (the shared recording), and ``Var(z_b^2 - z_a^2)`` is exact for Gaussians:
    ``2 s_a^4 + 4 mu_a^2 s_a^2 + 2 s_b^4 + 4 mu_b^2 s_b^2 - 4 c^2 - 8 mu_a mu_b c``.

    Returns
    -------
    gap, sd : float
        The chi2 difference (positive: ``a`` fits better) and its SD; a gap of a few SD is one the
        seeds and lab repeats would not reverse.
    """
    common = [i for i in items if i in a.index and i in b.index
              and np.isfinite(a.loc[i, "z"]) and np.isfinite(b.loc[i, "z"])]
    gap, var = 0.0, 0.0
    for i in common:
        ra, rb = a.loc[i], b.loc[i]
        inv_r = 1.0 / ra["n_recorded"]
        sa2, sb2 = float(ra["se"]) ** 2, float(rb["se"]) ** 2
        if sa2 <= 0 or sb2 <= 0:
            continue
        cam2 = float(ra.get("se_camera", 0.0) or 0.0) ** 2  # the camera's share is common to both, as the recording
        v_rec = (sa2 - cam2) * inv_r / (inv_r + 1.0 / ra["n_simulated"]) + cam2
        c = v_rec / math.sqrt(sa2 * sb2)
        mu_a, mu_b = float(ra["z"]), float(rb["z"])
        gap += mu_b ** 2 - mu_a ** 2
        # s_a = s_b = 1: z = d / se has unit variance by construction
        var += 4 + 4 * mu_a ** 2 + 4 * mu_b ** 2 - 4 * c ** 2 - 8 * mu_a * mu_b * c
    return float(gap), float(math.sqrt(max(var, 0.0)))


#: A simulated rival within this many SD of the chosen candidate's chi2 (:func:`chi2_gap`) makes the
#: verdict "ambiguous": one-sided, about 2.5 % that the seeds and repeats alone made the gap.
RIVAL_SD = 2.0


def told_apart(gap: float, sd: float, margin: float) -> bool:
    """Whether a chi2 gap (:func:`chi2_gap`) separates two simulated candidates: at least ``margin``
    (``diagnose.bic_margin``) and :data:`RIVAL_SD` of its noise SD."""
    return gap >= max(margin, RIVAL_SD * sd)


def calibration_points(k: int) -> np.ndarray:
    """Coded 2^k factorial plus centre, (2^k + 1, k)."""
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=k)))
    return np.vstack([corners, np.zeros((1, k))])


@dataclass(frozen=True)
class LinearModel:
    """Per item: intercept and slopes on the coded factors (OLS over the calibration points)."""

    items: tuple[str, ...]
    intercept: np.ndarray
    slopes: np.ndarray  # (n items, k)

    def predict(self, coded: np.ndarray) -> np.ndarray:
        return self.intercept + self.slopes @ np.asarray(coded, float)


def fit_linear(x: np.ndarray, tables: Sequence[pd.DataFrame], items: Sequence[str]) -> LinearModel:
    """OLS of every item's mean on the coded points ``x`` (points with no value skipped)."""
    a, sl, used = [], [], []
    for i in items:
        y = np.array([t.loc[i, "mean"] if i in t.index else np.nan for t in tables], float)
        ok = np.isfinite(y)
        if ok.sum() < x.shape[1] + 1:
            continue
        X = np.column_stack([np.ones(ok.sum()), x[ok]])
        coef = np.linalg.lstsq(X, y[ok], rcond=None)[0]
        a.append(coef[0])
        sl.append(coef[1:])
        used.append(i)
    return LinearModel(tuple(used), np.array(a), np.array(sl).reshape(len(used), x.shape[1]))


def solve_calibration(model: LinearModel, rec: pd.DataFrame, sd: pd.Series, responses: Sequence[str]) -> np.ndarray:
    """Coded point in [-1, 1]^k whose linear prediction meets the recorded responses (WLS)."""
    idx = [model.items.index(r) for r in responses]
    w = np.array([1.0 / max(sd.get(r, 0.0), rec.loc[r, "floor"], 1e-12) for r in responses])
    A = model.slopes[idx] * w[:, None]
    b = (rec.loc[list(responses), "mean"].to_numpy(float) - model.intercept[idx]) * w
    k = model.slopes.shape[1]
    return optimize.lsq_linear(A, b, bounds=(-np.ones(k), np.ones(k))).x


def calibration_interval(model: LinearModel, base: pd.DataFrame, responses: Sequence[str], coded: np.ndarray,
                         factors: Sequence, level: float = 0.95) -> pd.DataFrame:
    """The calibrated factors' confidence interval, linearised around the calibrated point.

    The responses' noise at the calibrated point (each one's SE in ``base``, the base residuals: the
    recording's mean and the calibrated point's simulated mean, and the camera's share) is carried
    through the linear model's slopes: the coded covariance is ``(S^T W S)^-1`` with ``S`` the
    responses' slopes on the coded factors and ``W = diag(1 / SE^2)``. The slopes are taken as
    exact, so a factor the responses barely move gets a wide interval and one they do not move an
    unbounded one.

    Parameters
    ----------
    model : LinearModel
        The calibration's linear model (coded factors).
    base : DataFrame
        :func:`residuals` of the calibrated base point (column ``se``).
    responses : sequence of str
        The calibrated responses.
    coded : ndarray
        The calibrated point, coded.
    factors : sequence of Factor
        The calibrated factors (``key``, ``to_natural``), in the order of ``coded``.
    level : float
        Two-sided confidence level.

    Returns
    -------
    DataFrame
        Index factor key; columns ``value``, ``low``, ``high`` (natural units, clipped at zero: every
        calibrated factor is a non-negative friction or density; NaN where unbounded) and ``se_coded``.
    """
    idx = [model.items.index(r) for r in responses if r in model.items and r in base.index]
    se = np.array([float(base.loc[r, "se"]) for r in responses if r in model.items and r in base.index])
    S = model.slopes[idx]
    k = len(factors)
    cov = np.full((k, k), np.inf)
    if len(idx) >= k and np.all(np.isfinite(se)) and np.all(se > 0):
        info = S.T @ (S / se[:, None] ** 2)
        if np.linalg.cond(info) < 1e12:
            cov = np.linalg.inv(info)
    zq = float(stats.norm.ppf(0.5 + level / 2))
    rows = []
    for j, f in enumerate(factors):
        sc = math.sqrt(cov[j, j]) if math.isfinite(cov[j, j]) and cov[j, j] >= 0 else math.inf
        lo_c, hi_c = coded[j] - zq * sc, coded[j] + zq * sc
        nat = sorted(max(float(f.to_natural(c)), 0.0) for c in (lo_c, hi_c)) if math.isfinite(sc) else [math.nan] * 2
        rows.append({"factor": f.key, "value": float(f.to_natural(coded[j])), "low": nat[0], "high": nat[1],
                     "se_coded": sc})
    return pd.DataFrame(rows).set_index("factor")


# ---------------------------------------------------------------- attribution
@dataclass(frozen=True)
class Refit:
    """A linear refit of the model (base or base + candidate) to the fitted items."""

    name: str
    chi2: float
    m: int
    p: int
    coded: np.ndarray
    theta: float  # candidate parameter change in probe units (0 for the base)
    predicted: pd.Series  # every item: predicted simulated mean

    @property
    def bic(self) -> float:
        return self.chi2 + self.p * math.log(max(self.m, 1))


def refit(name: str, base: pd.DataFrame, rec: pd.DataFrame, sd: pd.Series, model: LinearModel,
          coded0: np.ndarray, fit_items: Sequence[str], signature: pd.Series | None = None,
          theta_bounds: tuple[float, float] = (0.0, 1.0), fixed_theta: float | None = None,
          instrument: pd.Series | None = None) -> Refit:
    """Bounded WLS of (coded factors, candidate theta) on the fitted items around the calibrated point.

    Prediction: simulated(calibrated) + slopes (coded - coded0) + signature theta. Weights
    use each item's SE (pooled scatter of one recording mean and one simulated mean, and the
    ``instrument`` term as in :func:`residuals`).
    """
    items = [i for i in fit_items if i in model.items and i in base.index and i in rec.index
             and (signature is None or i in signature.index)]
    all_items = [i for i in base.index if i in model.items and i in rec.index]
    k = model.slopes.shape[1]

    cam = instrument if instrument is not None else pd.Series(dtype=float)
    se = {i: math.hypot(combined_se(rec.loc[i], base.loc[i], sd.get(i, math.nan)), float(cam.get(i, 0.0)))
          for i in items}
    items = [i for i in items if se[i] > 0]
    w = np.array([1.0 / se[i] for i in items])
    J = np.array([model.slopes[model.items.index(i)] for i in items]).reshape(len(items), k)
    r = np.array([rec.loc[i, "mean"] - base.loc[i, "mean"] for i in items])
    lo, hi = -np.ones(k) - coded0, np.ones(k) - coded0
    extra = 0.0
    if signature is not None:
        s = np.array([signature[i] for i in items])
        if fixed_theta is not None:
            r = r - s * fixed_theta
            extra = fixed_theta
        else:
            J = np.column_stack([J, s])
            lo, hi = np.append(lo, theta_bounds[0]), np.append(hi, theta_bounds[1])
    sol = optimize.lsq_linear(J * w[:, None], r * w, bounds=(lo, hi)).x
    dx, theta = sol[:k], (sol[k] if J.shape[1] > k else extra)
    c2 = float(np.sum(((J @ sol - r) * w) ** 2))
    pred = {}
    for i in all_items:
        v = base.loc[i, "mean"] + model.slopes[model.items.index(i)] @ dx
        if signature is not None and i in signature.index:
            v += signature[i] * theta
        pred[i] = v
    p = k + (1 if signature is not None else 0)
    return Refit(name, c2, len(items), p, coded0 + dx, float(theta), pd.Series(pred, dtype=float))


def signature(probe: pd.DataFrame, base: pd.DataFrame) -> pd.Series:
    """Change of every item from the calibrated point to the probe (per probe unit)."""
    items = [i for i in base.index if i in probe.index]
    return pd.Series({i: probe.loc[i, "mean"] - base.loc[i, "mean"] for i in items}, dtype=float)


def signature_chi2(probe: pd.DataFrame, point: pd.DataFrame, sd: pd.Series,
                   items: Sequence[str]) -> tuple[float, int, float]:
    """Is a probe's change from the calibrated point above the simulations' own scatter?

    Both are simulations, so no camera term enters: the :func:`residuals` of the probe against the
    point (pooled one-repeat scatter, floored by resolution), their :func:`chi2` over ``items``
    tested against chi-square(m).

    Returns
    -------
    (chi2, m, p) : (float, int, float)
        The sum of z^2, the items counted, and its upper-tail p-value (small: a real change).
    """
    c2, m = chi2(residuals(point, probe, sd), items)
    return c2, m, (float(stats.chi2.sf(c2, m)) if m else math.nan)


#: A probe whose change is within the scatter is repeated this many times as far from the base value.
PROBE_LADDER = 4.0
#: At most this many farther probes a candidate.
MAX_PROBE_RUNGS = 2


def farther_probe(base: float, probe: float, bounds: tuple[float, float], factor: float = PROBE_LADDER) -> float | None:
    """The next probe on the ladder: ``factor`` times as far from ``base``, or None if that lies
    beyond ``bounds``.

    A probe already more than ``1 / factor`` of the way to its bound has seen enough of the range
    for the linear refit, which reaches the bound at most ``factor`` times the probe's change (a
    candidate none of whose settings fits within noise is simulated at its bound when it is
    modelled, :func:`ricecal.diagnose.diagnosis.bound_rung`); only a probe a small way up its range
    (cohesion's 5 kJ/m^3 of about 100) climbs.

    >>> farther_probe(0.0, 5000.0, (0.0, 100000.0))
    20000.0
    >>> farther_probe(0.0, 20000.0, (0.0, 97300.0))
    80000.0
    >>> farther_probe(0.0, 50000.0, (0.0, 100000.0)) is None
    True
    >>> farther_probe(0.45, 0.35, (0.05, 1.0))
    0.05
    >>> farther_probe(0.45, 0.15, (0.05, 1.0)) is None
    True
    """
    lo, hi = bounds
    v = base + factor * (probe - base)
    tol = 1e-12 * max(1.0, abs(lo), abs(hi))
    return float(f"{min(hi, max(lo, v)):.12g}") if lo - tol <= v <= hi + tol else None


@dataclass(frozen=True)
class Verdict:
    """What diagnose concludes."""

    kind: str  # "none" | "named" | "ambiguous" | "unexplained" | "unconfirmed" (a check recording)
    candidate: str | None
    text: str


def base_is_clean(df: pd.DataFrame, fit_items: Sequence[str], k: int, alpha: float) -> tuple[bool, float, float]:
    """(residuals within noise?, chi2 p-value, Bonferroni |z| bound) on the fitted items."""
    c2, m = chi2(df, fit_items)
    p = float(stats.chi2.sf(c2, max(m - k, 1)))
    zb = float(stats.norm.isf(alpha / 2.0 / max(m, 1)))
    zs = df.loc[[i for i in fit_items if i in df.index], "z"].abs()
    return bool(p >= alpha and (zs[np.isfinite(zs)] < zb).all()), p, zb


def rank(refits: Sequence[Refit], base: Refit, alpha: float) -> pd.DataFrame:
    """Candidates against the base refit: delta BIC, LR p-value, share of the misfit explained."""
    rows = []
    for r in refits:
        d = base.chi2 - r.chi2
        rows.append({"candidate": r.name, "chi2": r.chi2, "m": r.m, "delta_chi2": d,
                     "p_lr": float(stats.chi2.sf(max(d, 0.0), r.p - base.p)) if r.p > base.p else math.nan,
                     "delta_bic": r.bic - base.bic, "share_explained": d / base.chi2 if base.chi2 > 0 else 0.0,
                     "p_fit": float(stats.chi2.sf(r.chi2, max(r.m - r.p, 1))), "theta_probe_units": r.theta})
    df = pd.DataFrame(rows)
    return df.sort_values("delta_bic").reset_index(drop=True) if len(df) else df


def screen(ranking: pd.DataFrame, spec: DiagnoseSpec) -> tuple[str | None, str]:
    """The best candidate if the linear refit finds it significant, or None and why not.

    Significant: it lowers the BIC by ``bic_margin`` and its likelihood-ratio p-value is below
    ``alpha``. The share of the misfit it explains is reported but not required here: a linear
    extrapolation from one probe understates a nonlinear effect (a strong cohesion), so the
    ``min_share`` bar is applied to the simulated recalibration (:func:`confirm`) instead.
    """
    if not len(ranking):
        return None, "no candidate could be simulated"
    best = ranking.iloc[0]
    p_lr = float(best.p_lr) if "p_lr" in best and np.isfinite(best.p_lr) else 0.0
    bars = {f"it lowers the BIC by only {-best.delta_bic:.1f} (needs {spec.bic_margin:g})":
            best.delta_bic <= -spec.bic_margin,
            f"its likelihood-ratio p-value is {p_lr:.3g} (needs < {spec.alpha:g})": p_lr < spec.alpha}
    failed = [k for k, v in bars.items() if not v]
    if failed:
        return None, f"the best candidate, {best.candidate}, fails because " + " and ".join(failed)
    return str(best.candidate), (f"{best.candidate} lowers the BIC by {-best.delta_bic:.1f} and explains "
                                 f"{100 * best.share_explained:.0f} % of the misfit in the linear refit")


def confirm(name: str, why: str, before: pd.DataFrame, after: pd.DataFrame | None, fit_items: Sequence[str],
            held_items: Sequence[str], k: int, spec: DiagnoseSpec) -> Verdict:
    """The verdict once the screened candidate's recalibrated setting has been simulated.

    Named when the simulation removes at least ``min_share`` of the fitted misfit and lowers the
    held-out misfit; said plainly whether the residuals left are within noise.
    """
    if after is None:
        return Verdict("unexplained", None, f"not explained by the catalogue: {why}, but its recalibrated "
                       "setting jammed the outlet; nothing confirmed")
    (c0, m), (c1, _) = chi2(before, fit_items), chi2(after, fit_items)
    (h0, nh), (h1, _) = chi2(before, held_items), chi2(after, held_items)
    share = 1.0 - c1 / c0 if c0 > 0 else 0.0
    held_ok = nh == 0 or h1 < h0
    held_txt = f"held-out chi2 {h0:.1f} -> {h1:.1f}" if nh else "no held-out observable"
    if share < spec.min_share or not held_ok:
        return Verdict("unexplained", None, f"not explained by the catalogue: {why}, but the recalibrated "
                       f"simulation removes {100 * share:.0f} % of the fitted misfit ({held_txt})")
    p_after = float(stats.chi2.sf(c1, max(m - k - 1, 1)))
    rest = ("the residuals left are within noise" if p_after >= spec.alpha else
            "the residuals left still exceed the noise: part of the misfit is not explained by the catalogue")
    return Verdict("named", name, f"missing physics: {name} — the recalibrated model removes {100 * share:.0f} % "
                   f"of the fitted misfit (chi2 {c0:.1f} -> {c1:.1f}; {held_txt}); {rest} (p {p_after:.3g})")


#: At most this many candidates are simulated (modelled) in one diagnosis.
MAX_MODELLED = 3


def contenders(ranking: pd.DataFrame, spec: DiagnoseSpec) -> list[str]:
    """The screened candidates worth simulating, best linear refit first: significant (as in
    :func:`screen`). However far behind the first the linear refit puts one, it is simulated in
    turn until the simulated fits are told apart (:func:`separated`): a linear extrapolation from a
    poor base ranks weakly."""
    p = ranking["p_lr"].fillna(0.0) if "p_lr" in ranking else pd.Series(0.0, index=ranking.index)
    ok = ranking[(ranking["delta_bic"] <= -spec.bic_margin) & (p < spec.alpha)].sort_values("delta_bic")
    return [str(c) for c in ok["candidate"]]


def separated(fits: dict[str, pd.DataFrame], chi2s: dict[str, float], items: Sequence[str],
              margin: float) -> tuple[bool, str | None]:
    """Whether the best simulated candidate is told apart from the runner-up (:func:`told_apart`).

    ``fits`` and ``chi2s`` are each simulated candidate's residual frame and fitted chi2. Returns
    (separated, runner-up); one candidate alone is not separated from anything.
    """
    if len(chi2s) < 2:
        return False, None
    order = sorted(chi2s, key=chi2s.get)
    gap, sd = chi2_gap(fits[order[0]], fits[order[1]], items)
    return told_apart(gap, sd, margin), order[1]


def words(df: pd.DataFrame) -> str:
    """:func:`ricecal.diagnose.observables_text.summarise` of a :func:`residuals` frame."""
    flat = df.reset_index(drop=True)
    flat.attrs = dict(df.attrs)
    return summarise(flat)
