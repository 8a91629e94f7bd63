"""Solving the fitted response surface for the target AOR, and how closely its runs pin the answer.

:func:`solve_target` gives the level set ``model(x) = target`` inside the CCD box and one point of
it chosen by a rule (closest to given factor values, the minimum of a second fit, or the design
centre); :func:`calibration_interval` the range of the solved factor where the surface's
confidence band of its mean still holds the target. Both take a
:class:`~ricecal.calibrate.analysis.CCDResult`.

Paper findings pinned by ``tests/test_analysis.py``: the paper's DWR choice (0.55, 0.0258) lies
on its 33.46 curve; its HWR choice (0.5, 0.0146) does not lie on its 32.38 curve.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import optimize

from ricecal.calibrate.analysis import CCDResult, result_dict
from ricecal.errors import InputError

__all__ = ["TargetSolution", "solve_target", "calibration_interval"]


@dataclass(frozen=True)
class TargetSolution:
    """Level set ``model(x) = target`` inside the bounds, and one chosen point.

    ``curve``: ``branch`` (0 = smaller root in ``solved_for``), coded, natural (if levels),
    ``predicted``. ``point``: one row (coded, natural, ``predicted``). ``rule``: how the
    point was chosen.
    """

    response: str
    target: float
    curve: pd.DataFrame
    point: pd.DataFrame
    rule: str
    solved_for: str
    bounds: dict

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return result_dict(self, "target_solution", bounds={k: list(v) for k, v in self.bounds.items()})

    def to_text(self) -> str:
        """The chosen point, the rule and the extent of the curve."""
        return "\n".join([f"{self.response} = {self.target:g}: {len(self.curve)} curve points "
                          f"(solved for {self.solved_for}); chosen by {self.rule}",
                          self.point.to_string(index=False, float_format=lambda v: f"{v:.5g}")])


def solve_target(fit: CCDResult, target: float, bounds: Mapping | None = None, closest_to: Mapping | None = None,
                 minimise=None, solve_for: str | None = None, n_points: int = 201) -> TargetSolution:
    """All solutions of ``fit(x) = target`` inside coded bounds, and a chosen one.

    Parameters
    ----------
    fit : CCDResult
        Quadratic fit.
    target : float
        Target response (the physical AOR).
    bounds : mapping, optional
        Coded (lo, hi) per symbol; default (-1, 1) for each factor.
    closest_to : mapping, optional
        Choose the point nearest (coded Euclidean distance over the named factors) to
        these values: natural values by key (``{"friction_rr": 0.5}``, e.g. a measured
        friction) or coded by symbol (``{"X5": 0}``). Ties go to the one nearest the centre.
    minimise : CCDResult or callable, optional
        Choose the point minimising this second fit (or ``callable(coded DataFrame)``).
    solve_for : str, optional
        Factor solved for along the curve (default: largest |linear coefficient|); the
        others are gridded with ``n_points`` values (fewer per axis above 2 factors).
    n_points : int
        Grid size.

    Returns
    -------
    TargetSolution
        Default rule: the solution closest to the design centre (coded origin).

    Notes
    -----
    The paper's DWR choice (0.55, 0.0258) lies on the DWR 33.46 curve (model 33.463). Its
    HWR choice (0.5, 0.0146) does not lie on the HWR 32.38 curve: the model gives 33.38
    there (1.00 too high); at friction_rr = 0.5 no rolling_rr in the design reaches 32.38.
    """
    syms = list(fit.factors)
    bnd = {s: (-1.0, 1.0) for s in syms}
    for s, v in dict(bounds or {}).items():
        if s not in bnd:
            raise InputError(f"solve_target: bounds: unknown factor {s!r}; factors are {syms}")
        bnd[s] = (float(v[0]), float(v[1]))
    lin = fit.coefficients.set_index("term")["coef"]
    s_ = solve_for or max(syms, key=lambda s: abs(lin[s]))
    if s_ not in syms:
        raise InputError(f"solve_target: solve_for {s_!r} is not one of {syms}")
    js, lo, hi = syms.index(s_), *bnd[s_]
    free = [j for j in range(len(syms)) if j != js]
    m = int(n_points) if len(free) == 1 else min(int(n_points), 41)
    G = np.array(np.meshgrid(*[np.linspace(*bnd[syms[j]], m) for j in free], indexing="ij")).reshape(len(free), -1).T

    def roots(Xf):  # the two roots in the solved factor (NaN if none inside its bounds)
        X = np.zeros((len(Xf), len(syms)))
        X[:, free] = Xf
        f0, f1, fm = (fit.predict(np.where(np.arange(len(syms)) == js, v, X)) for v in (0.0, 1.0, -1.0))
        a, b, c = (f1 + fm) / 2 - f0, (f1 - fm) / 2, f0 - target
        with np.errstate(invalid="ignore", divide="ignore"):
            sq, quad = np.sqrt(b * b - 4 * a * c), np.abs(a) > 1e-12 * np.maximum(1.0, np.abs(b))
            r = np.where(quad, [np.minimum((-b - sq) / (2 * a), (-b + sq) / (2 * a)),
                                np.maximum((-b - sq) / (2 * a), (-b + sq) / (2 * a))], [-c / b, np.nan * b])
        return np.where((r >= lo - 1e-9) & (r <= hi + 1e-9), np.clip(r, lo, hi), np.nan)
    R = roots(G)
    pts = [[br, *np.insert(g, js, v)] for br in (0, 1) for g, v in zip(G, R[br]) if np.isfinite(v)]
    if not pts:
        Xg = np.array(np.meshgrid(*[np.linspace(*bnd[s], 41) for s in syms])).reshape(len(syms), -1).T
        yg = fit.predict(Xg)
        raise InputError(f"solve_target: {fit.response} = {target} has no solution inside the bounds "
                         f"(model spans about {yg.min():.3f} .. {yg.max():.3f} there)")
    curve = pd.DataFrame(pts, columns=["branch"] + syms).sort_values(
        ["branch"] + [syms[j] for j in free], ignore_index=True)
    fl = fit.factor_levels() if fit.levels is not None else {}

    def frame(X):
        d = pd.DataFrame(np.atleast_2d(X), columns=syms)
        for s, f in fl.items():
            d[f.key] = f.to_natural(d[s]) + 0.0
        d["predicted"] = fit.predict(np.atleast_2d(X))
        return d
    curve = pd.concat([curve[["branch"]], frame(curve[syms].to_numpy())], axis=1)
    X = curve[syms].to_numpy()
    ref, w = np.zeros(len(syms)), np.ones(len(syms))
    if minimise is not None:
        g = minimise.predict if isinstance(minimise, CCDResult) else \
            (lambda Z: np.asarray(minimise(pd.DataFrame(Z, columns=syms)), dtype=float))
        obj = lambda x: float(np.ravel(g(np.atleast_2d(x)))[0])  # noqa: E731
        vals = np.ravel(g(X))
        rule = f"minimum of {getattr(minimise, 'response', 'the given function')} on the curve"
    else:
        rule = "closest to the design centre (coded Euclidean distance)"
        if closest_to:
            w[:] = 1e-6
            keys = {f.key: s for s, f in fl.items()}
            for name, v in dict(closest_to).items():
                if name not in syms and name not in keys:
                    raise InputError(f"solve_target: closest_to: unknown factor {name!r}")
                j = syms.index(keys.get(name, name))
                ref[j], w[j] = float(v) if name in syms else fl[keys[name]].to_coded(float(v)), 1.0
            rule = "closest to " + ", ".join(f"{k}={v}" for k, v in dict(closest_to).items()) + " (coded distance)"
        obj = lambda x: float(np.sum(w * (np.asarray(x) - ref) ** 2))  # noqa: E731
        vals = ((X - ref) ** 2 * w).sum(axis=1)
    i0 = int(np.argmin(vals))
    best = X[i0]
    res = optimize.minimize(obj, best, method="SLSQP", bounds=[bnd[s] for s in syms],
                            constraints=[{"type": "eq", "fun": lambda x: fit.predict(np.atleast_2d(x))[0] - target}])
    if res.success:  # polish: put the solved factor exactly back on the level set
        r = roots(np.atleast_2d(res.x[free]))[:, 0]
        if np.isfinite(r).any():
            x = np.insert(res.x[free], js, r[np.nanargmin(np.abs(r - res.x[js]))])
            best = x if obj(x) <= obj(best) + 1e-12 else best
    return TargetSolution(fit.response, float(target), curve, frame(best), rule, s_, bnd)


def calibration_interval(fit: CCDResult, target: float, coded: Mapping[str, float], solve_for: str,
                         level: float = 0.95, n_points: int = 801) -> dict:
    """Where along ``solve_for`` the surface's confidence band of its mean still holds the target.

    The set of values of the solved factor, the other factors held at ``coded``, where the
    ``level`` confidence interval of the fitted mean response contains ``target``: the classical
    calibration (inverse-prediction) interval of the factor value whose true mean response is the
    target, on a grid of ``n_points`` over the CCD box's coded -1..1. The part of it around the
    solution (or the part nearest it) is returned; a surface whose interval still holds the target at the box's edge says
    nothing beyond it (``low_open`` / ``high_open``). A wide interval means the runs pin the
    factor only loosely, whatever digits its solution is written with.

    Parameters
    ----------
    fit : CCDResult
        The quadratic (its statsmodels ``model`` and natural ``levels``).
    target : float
        Target response (deg).
    coded : mapping
        The solution, coded, by symbol (as :func:`solve_target` chooses it).
    solve_for : str
        The symbol solved for (``X6``).
    level : float
        Confidence level of the interval of the mean.

    Returns
    -------
    dict
        ``factor`` (key), ``symbol``, ``value`` (the solution, natural), ``low`` / ``high``
        (natural; None where the interval holds the target nowhere on the line), ``low_open`` /
        ``high_open`` (the interval reaches the box's edge there), ``holds_value`` (it contains
        ``value``: False for a fit with runs that moved it off the point, whose nearest part is
        then given), ``level``, ``n_rows`` (the runs in the fit).

    Raises
    ------
    InputError
        If ``solve_for`` is not a factor of the fit or the fit has no natural levels or model.
    """
    syms = list(fit.factors)
    if solve_for not in syms:
        raise InputError(f"calibration_interval: solve_for {solve_for!r} is not one of {syms}")
    if fit.model is None:
        raise InputError("calibration_interval: the fit has no model to take the interval of the mean from")
    f = fit.factor_levels()[solve_for]
    x = np.linspace(-1.0, 1.0, int(n_points))
    grid = pd.DataFrame({s: x if s == solve_for else np.full_like(x, float(coded[s])) for s in syms})
    band = fit.model.get_prediction(grid).summary_frame(alpha=1.0 - level)
    holds = ((band["mean_ci_lower"] <= target) & (target <= band["mean_ci_upper"])).to_numpy()
    i = int(np.argmin(np.abs(x - float(coded[solve_for]))))
    out = {"factor": f.key, "symbol": solve_for, "value": float(f.to_natural(coded[solve_for])), "level": float(level),
           "n_rows": int(fit.n_runs)}
    if not holds.any():     # e.g. refitted with runs that moved the surface away from the target here
        return {**out, "low": None, "high": None, "low_open": False, "high_open": False, "holds_value": False}
    on = np.flatnonzero(holds)
    j = int(on[np.argmin(np.abs(on - i))])      # the point itself, or the nearest place that holds it
    lo = hi = j
    while lo > 0 and holds[lo - 1]:
        lo -= 1
    while hi < len(x) - 1 and holds[hi + 1]:
        hi += 1
    return {**out, "low": float(f.to_natural(x[lo])) + 0.0, "high": float(f.to_natural(x[hi])) + 0.0,
            "low_open": lo == 0, "high_open": hi == len(x) - 1, "holds_value": bool(lo <= i <= hi)}
