"""Does running a point again help the adaptive search when one run scatters more than the tolerance?

A benchmark of :func:`ricecal.calibrate.adaptive.propose_on_curve` with replication off
(explore when the best point was simulated) and on (run it again with a new seed), paired on
the same noise, against a known response that behaves as the 40 g DWR funnel test did: the
AOR rises with rolling friction and saturates (~37° beyond rolling_rr 0.1), rises with
friction_rs, and one run's front AOR scatters by ~1.6° between seeds against a tolerance of
3 % (1.00°). The search runs as ``campaigns/dwr.yaml``'s: 6 Latin-hypercube starts, a budget of
15 simulations with 5 verification seeds, the answer nearest friction_rs 0.45 on the curve.
No LIGGGHTS run: the response is a formula, so hundreds of searches take a minute or two.

The seed scatter has a shape (:class:`Scatter`): Gaussian, Student t with 3 degrees of freedom
(a heavy tail: one run in 45 lies beyond 2.5 sd, against one in 80 for the Gaussian), or the
residuals measured between seeds at the same factors in a campaign's ``runs.csv``
(:func:`replicate_residuals`), resampled; each scaled to the same sd.

``ricecal bench-adaptive`` prints :func:`replication_text` of :func:`compare_replication`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ricecal.calibrate.adaptive import candidates, propose_on_curve, reference_point
from ricecal.calibrate.doe import PAPER_FACTORS, latin_hypercube
from ricecal.errors import InputError

log = logging.getLogger(__name__)

#: The searched box of ``campaigns/dwr.yaml``: natural low and high of rolling_rr and friction_rs.
BOX = {"rolling_rr": (0.0, 0.225), "friction_rs": (0.35, 0.586)}
TARGET_DEG = 33.46
TOL_PCT = 3.0
#: Shapes of one run's seed scatter (:class:`Scatter`).
SHAPES = ("gaussian", "student-t", "residuals")
#: Columns besides the factors that make two rows of a runs table different points.
GROUP_BY = ("design", "variety", "variant", "dt_fraction")
#: Degrees of freedom of the ``student-t`` shape.
T_DOF = 3


def dwr_like_aor(rolling_rr, friction_rs):
    """A front AOR (deg) shaped as the 40 g DWR runs measured it, without the seed scatter.

    ``26 + 40 (friction_rs - 0.35) + 9 tanh(rolling_rr / 0.08)``: 26° at the box's low corner
    (the chain's 25.6°), saturating at 35-39° beyond rolling_rr ~0.15 (the path's 36.5-36.9°).
    At friction_rs 0.45 the target 33.46° lies at rolling_rr 0.0324.

    >>> round(float(dwr_like_aor(0.0324, 0.45)), 2)
    33.46
    """
    return 26.0 + 40.0 * (np.asarray(friction_rs) - 0.35) + 9.0 * np.tanh(np.asarray(rolling_rr) / 0.08)


def replicate_residuals(runs: pd.DataFrame, response: str = "aor_deg") -> np.ndarray:
    """Seed-to-seed residuals of ``response`` in a campaign's ``runs.csv``, deg.

    Rows that ran (``status`` ok) are grouped by their nine factor values (and by ``design``,
    ``variety``, ``variant`` and ``dt_fraction`` where the table has them: other grain or another
    time step is another point); in each group of ``n >= 2`` distinct runs (``statepoint_hash``)
    a run's residual is its deviation from the group mean times ``sqrt(n / (n - 1))``, so that
    the residuals scatter as one run does about its expectation.

    >>> rows = pd.DataFrame({"statepoint_hash": list("abcdd"), "status": ["ok"] * 5,
    ...                      "friction_rr": [0.7, 0.7, 0.5, 0.5, 0.5], "aor_deg": [30.0, 32.0, 28.0, 29.0, 29.0]})
    >>> replicate_residuals(rows).round(3).tolist()
    [-0.707, 0.707, -1.414, 1.414]
    """
    keys = [f.key for f in PAPER_FACTORS if f.key in runs] + [k for k in GROUP_BY if k in runs]
    ok = runs[runs["status"] == "ok"].drop_duplicates("statepoint_hash")
    out = []
    for _, g in ok.groupby(keys):
        y = pd.to_numeric(g[response], errors="coerce").dropna().to_numpy(float)
        if len(y) >= 2:
            out.append((y - y.mean()) * np.sqrt(len(y) / (len(y) - 1)))
    return np.concatenate(out) if out else np.empty(0)


def residuals_from(path) -> tuple[float, ...]:
    """:func:`replicate_residuals` of the runs table at ``path`` (a campaign's ``runs.csv``), deg.

    Raises
    ------
    InputError
        The file is missing, is not a runs table, or has fewer than 2 residuals.
    """
    from pathlib import Path

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such runs table (--residuals); give a campaign's runs.csv")
    try:
        pool = tuple(float(r) for r in replicate_residuals(pd.read_csv(path)))
    except (KeyError, ValueError, pd.errors.ParserError) as err:
        raise InputError(f"{path}: not a campaign's runs.csv ({err}); it needs status, statepoint_hash, "
                         "the factor columns and aor_deg") from err
    if len(pool) < 2:
        raise InputError(f"{path}: fewer than 2 runs repeat a point with another seed; no residuals to resample "
                         "(--residuals)")
    return pool


@dataclass(frozen=True)
class Scatter:
    """One run's seed scatter: a shape scaled to an sd.

    Attributes
    ----------
    shape : str
        ``gaussian``, ``student-t`` (:data:`T_DOF` degrees of freedom) or ``residuals``
        (``pool`` resampled).
    sd : float
        Standard deviation of one run's scatter, deg.
    pool : tuple of float
        For ``residuals``: the measured residuals (deg, :func:`replicate_residuals`); they are
        scaled to unit root-mean-square, then to ``sd``.
    """

    shape: str = "gaussian"
    sd: float = 1.6
    pool: tuple[float, ...] = ()

    def __post_init__(self):
        if self.shape not in SHAPES:
            raise ValueError(f"scatter shape {self.shape!r}: one of {', '.join(SHAPES)}")
        if self.shape == "residuals" and len(self.pool) < 2:
            raise ValueError("the residuals scatter needs at least 2 residuals")

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` runs' scatter, deg."""
        if self.shape == "gaussian":
            return rng.normal(0.0, self.sd, n)
        if self.shape == "student-t":
            return self.sd * np.sqrt((T_DOF - 2) / T_DOF) * rng.standard_t(T_DOF, n)
        pool = np.asarray(self.pool, float)
        return self.sd / np.sqrt(np.mean(pool ** 2)) * rng.choice(pool, n)

    def ceiling(self, tol: float, n_verify: int, draws: int = 200_000) -> float:
        """How often the mean of ``n_verify`` runs at the true answer lies within ``tol`` deg."""
        if self.shape == "gaussian":
            from scipy import stats

            return float(2 * stats.norm.cdf(tol / (self.sd / np.sqrt(n_verify))) - 1)
        means = self.draw(np.random.default_rng(12345), draws * n_verify).reshape(draws, n_verify).mean(axis=1)
        return float(np.mean(np.abs(means) <= tol))

    def describe(self) -> str:
        """The shape in words, for the benchmark's text."""
        if self.shape == "gaussian":
            return f"Gaussian, sd {self.sd:g} deg"
        if self.shape == "student-t":
            return f"Student t ({T_DOF} dof), sd {self.sd:g} deg"
        return f"{len(self.pool)} measured seed residuals resampled, scaled to sd {self.sd:g} deg"


@dataclass(frozen=True)
class SearchOutcome:
    """One search: simulations, the verified point (natural) and its verification mean (deg)."""

    replicate: bool
    realisation: int
    simulations: int
    replicates_run: int
    rolling_rr: float
    friction_rs: float
    verified_mean_deg: float

    @property
    def error_pct(self) -> float:
        """Signed relative error of the verification mean, %."""
        return (self.verified_mean_deg - TARGET_DEG) / TARGET_DEG * 100


def one_search(replicate: bool, realisation: int, noise_sd: float = 1.6, budget: int = 15,
               initial: int = 6, n_verify: int = 5, scatter: Scatter | None = None) -> SearchOutcome:
    """Run one adaptive search on :func:`dwr_like_aor` plus seed scatter.

    Parameters
    ----------
    replicate : bool
        ``campaign.adaptive.replicate``.
    realisation : int
        Seed of the scatter; the same realisation gives both rules the same run-to-run noise
        sequence (draws are taken in the order runs are made).
    noise_sd : float
        One run's seed scatter, deg (also given to the surrogate as ``noise_sd``).
    budget, initial, n_verify : int
        Simulations in all, Latin-hypercube starts, verification runs.
    scatter : Scatter, optional
        The scatter's shape (default Gaussian); its sd is ``noise_sd``.
    """
    rng = np.random.default_rng(realisation)
    scatter = Scatter(sd=noise_sd) if scatter is None else Scatter(scatter.shape, noise_sd, scatter.pool)
    factors = [f.with_levels(*BOX[f.key]) for k in BOX for f in PAPER_FACTORS if f.key == k]
    x = latin_hypercube(factors, initial, 0)[[f.symbol for f in factors]].to_numpy(float)

    def natural(pts: np.ndarray) -> list[np.ndarray]:
        return [f.to_natural(c) for f, c in zip(factors, np.atleast_2d(pts).T)]

    def measure(pts: np.ndarray) -> np.ndarray:
        return dwr_like_aor(*natural(pts)) + scatter.draw(rng, len(np.atleast_2d(pts)))

    y = measure(x)
    tol = TOL_PCT / 100 * TARGET_DEG
    ref, w, _ = reference_point(factors, {"friction_rs": 0.45})       # the DWR campaign's choose.closest_to
    cands = candidates(2, 0)
    again = 0
    while True:
        prop, _ = propose_on_curve(x, y, TARGET_DEG, tol, cands, ref, w, noise_sd=noise_sd, replicate=replicate)
        if prop.confident or budget - len(y) < 1 + n_verify:
            break
        again += prop.kind == "replicate"
        x, y = np.vstack([x, prop.next]), np.append(y, measure(prop.next))
    ver = measure(np.tile(prop.best, (n_verify, 1)))
    r, s = (float(v[0]) for v in natural(prop.best))
    return SearchOutcome(bool(replicate), realisation, len(y) + n_verify, again, r, s, float(ver.mean()))


def compare_replication(realisations: int = 40, noise_sd: float = 1.6, first: int = 0,
                        budget: int = 15, progress: bool = False, scatter: Scatter | None = None) -> pd.DataFrame:
    """Both rules on the same ``realisations`` noise sequences: one row per search.

    ``budget``: simulations per search, its 5 verification runs included (the DWR campaign's 15);
    ``progress``: a progress bar over the realisations (stderr); ``scatter``: the scatter's shape
    (default Gaussian; its sd is ``noise_sd``).

    Returns
    -------
    DataFrame
        ``replicate``, ``realisation``, ``simulations``, ``replicates_run``, the verified
        ``rolling_rr`` and ``friction_rs``, ``verified_mean_deg``, ``error_pct`` and ``met``
        (``|error_pct| <= 3``).
    """
    from tqdm import tqdm

    rows = []
    for i in tqdm(range(first, first + realisations), disable=not progress, unit="pair",
                  desc="ricecal bench-adaptive"):
        for rep in (False, True):
            o = one_search(rep, i, noise_sd, budget, scatter=scatter)
            rows.append({**o.__dict__, "error_pct": o.error_pct, "met": abs(o.error_pct) <= TOL_PCT})
        log.info("realisation %d of %d done", i - first + 1, realisations)
    return pd.DataFrame(rows)


def replication_text(table: pd.DataFrame, noise_sd: float = 1.6, n_verify: int = 5,
                     scatter: Scatter | None = None) -> str:
    """Per rule: searches, met, mean |error|, the verified rolling_rr; paired wins; and the
    ceiling: how often the true answer itself would meet the criterion with ``n_verify`` runs."""
    tol = TOL_PCT / 100 * TARGET_DEG
    scatter = Scatter(sd=noise_sd) if scatter is None else Scatter(scatter.shape, noise_sd, scatter.pool)
    ceiling = scatter.ceiling(tol, n_verify)
    lines = [f"adaptive search on a DWR-like response (target {TARGET_DEG} deg, tolerance {TOL_PCT:g} % = "
             f"{tol:.2f} deg, one run's scatter: {scatter.describe()}), {table['realisation'].nunique()} paired noise "
             f"realisations; the true answer verified with {n_verify} runs would meet the criterion in "
             f"{ceiling:.0%}"]
    for rep, g in table.groupby("replicate"):
        lines.append(f"  replicate {str(rep).lower():5s}: met {int(g['met'].sum())} of {len(g)} "
                     f"({g['met'].mean():.0%}); mean |error| {g['error_pct'].abs().mean():.2f} %, "
                     f"median {g['error_pct'].abs().median():.2f} %; verified rolling_rr "
                     f"{g['rolling_rr'].median():.3f} (median; truth 0.032); replicates run "
                     f"{g['replicates_run'].mean():.1f} a search; simulations {g['simulations'].mean():.1f}")
    p = table.pivot(index="realisation", columns="replicate", values="error_pct").abs()
    lines.append(f"  paired: replication closer to the target in {int((p[True] < p[False]).sum())}, "
                 f"farther in {int((p[True] > p[False]).sum())}, equal in {int((p[True] == p[False]).sum())} "
                 f"of {len(p)} realisations")
    return "\n".join(lines)
