"""What a rig can see: the smallest effect of each candidate that diagnose would not miss.

A verdict of "no missing physics" means the calibrated base model fits the recording within
noise. It cannot mean that no candidate is at work: an effect small enough leaves residuals the
noise hides, or changes the observables only along directions the calibrated frictions absorb.
This module turns each candidate's probe signature (:func:`ricecal.diagnose.attribution.signature`,
the change of every fitted observable from the calibrated point to the probe) and the noise
model of the diagnosis (each item's SE: the recording's and the simulations' repeats and the
camera term, :func:`ricecal.diagnose.attribution.residuals`) into a **detection limit**: the
candidate's size at which the base model is rejected in half of the recordings (and the size for
nine in ten), by the same test as :func:`ricecal.diagnose.attribution.base_is_clean`.

The model is linear, as the refit's is: an effect of ``theta`` probe units adds ``theta`` times
the signature to the observables; the base refit then moves the calibrated factors along the
linear model's slopes and leaves the part of the signature they cannot mimic. In units of each
item's SE, the residual is ``(I - P) (theta s + e)``, with ``P`` the projection onto the slopes and
``e`` standard normal noise, and the base is rejected when its chi-square exceeds the
chi-square(m - k) quantile at ``alpha`` or one |z| exceeds the Bonferroni bound. The rejection
rate is estimated over :data:`DRAWS` noise draws of a fixed seed (the same draws at every
size, so it rises smoothly with ``theta``) and the size found by bisection.

A candidate whose signature the frictions absorb entirely, or whose limit lies beyond the
catalogue's bound, is reported as not detectable in its range on this rig.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import pandas as pd
from scipy import stats

from ricecal.diagnose.attribution import combined_se
from ricecal.errors import InputError

__all__ = ["DRAWS", "POWERS", "DetectionLimit", "rejection_rate", "detection_limit", "detection_table", "load_detection",
           "item_se", "undetectable_words"]

#: Noise draws per rejection rate.
DRAWS = 4000
#: The rejection rates reported: half of the recordings, and nine in ten.
POWERS = (0.5, 0.9)
#: Bisection steps on the effect size (each halves the bracket).
BISECTIONS = 40


@dataclass(frozen=True)
class DetectionLimit:
    """Where one candidate becomes visible on one rig.

    Attributes
    ----------
    candidate : str
        Catalogue name.
    base_value, probe_value : float
        The candidate's parameter at the calibrated point and at its probe (its own units).
    limits : dict
        By rejection rate (:data:`POWERS`): the parameter value at which the base model is
        rejected that often (its own units), or None where that is beyond ``bound``.
    bound : float
        The end of the candidate's range in the probe's direction (its own units).
    visible_share : float
        Share of the signature's length (in SE units) the calibrated factors cannot mimic: 0 when
        the base refit absorbs the whole effect, 1 when none of it.
    items : int
        Fitted items the limit is computed on.
    seen_at_probe : float
        How often the base model would be rejected with the effect at the probe's size (the only
        size of an on/off candidate).
    """

    candidate: str
    base_value: float
    probe_value: float
    limits: dict
    bound: float
    visible_share: float
    items: int
    seen_at_probe: float = math.nan

    def limit(self, power: float = POWERS[0]) -> float | None:
        """The parameter value at which the base is rejected with ``power``, or None."""
        return self.limits.get(power)

    @classmethod
    def from_row(cls, row: Mapping) -> "DetectionLimit":
        """The limit back from one row of :func:`detection_table` (a diagnosis.json's ``detection``)."""
        def num(x):
            return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else float(x)

        return cls(str(row["candidate"]), float(row["base"]), float(row["probe"]),
                   {p: num(row.get(f"limit_{round(100 * p)}")) for p in POWERS}, float(row["bound"]),
                   float(row["visible_share"]), int(row["items"]),
                   math.nan if row.get("seen_at_probe") is None else float(row["seen_at_probe"]))

    def row(self) -> dict:
        """One row of :func:`detection_table`."""
        return {"candidate": self.candidate, "base": self.base_value, "probe": self.probe_value,
                **{f"limit_{round(100 * p)}": v for p, v in self.limits.items()}, "bound": self.bound,
                "visible_share": self.visible_share, "seen_at_probe": self.seen_at_probe, "items": self.items}


def _whitened(signature: pd.Series, slopes: pd.DataFrame, se: pd.Series,
              items: Sequence[str]) -> tuple[np.ndarray, np.ndarray, list[str]]:
    use = [i for i in items if i in signature.index and i in slopes.index and i in se.index
           and np.isfinite(signature[i]) and np.isfinite(se[i]) and se[i] > 0
           and np.all(np.isfinite(slopes.loc[i].to_numpy(float)))]
    w = 1.0 / se[use].to_numpy(float)
    s = signature[use].to_numpy(float) * w
    j = slopes.loc[use].to_numpy(float).reshape(len(use), -1) * w[:, None]
    return s, j, use


def _residual_maker(j: np.ndarray) -> np.ndarray:
    """``I - P``: what a least-squares refit on the columns of ``j`` leaves."""
    m = j.shape[0]
    if j.size == 0 or j.shape[1] == 0:
        return np.eye(m)
    q, r = np.linalg.qr(j)
    keep = np.abs(np.diag(r)) > 1e-10 * max(1.0, float(np.abs(r).max()))
    q = q[:, keep]
    return np.eye(m) - q @ q.T


def rejection_rate(theta: float, s: np.ndarray, residual_maker: np.ndarray, k: int, alpha: float,
                   noise: np.ndarray) -> float:
    """Share of the ``noise`` draws (rows, standard normal in SE units) in which an effect of
    ``theta`` probe units makes the base fail :func:`~ricecal.diagnose.attribution.base_is_clean`'s
    test: chi-square above the chi-square(m - k) quantile at ``alpha``, or one |z| above the
    Bonferroni bound.

    >>> rng = np.random.default_rng(0)
    >>> noise = rng.standard_normal((20000, 1))
    >>> round(rejection_rate(0.0, np.array([1.0]), np.eye(1), 0, 0.05, noise), 2)  # no effect: alpha
    0.05
    """
    m = s.size
    res = (theta * s[None, :] + noise) @ residual_maker.T
    c2 = np.einsum("ij,ij->i", res, res)
    crit = stats.chi2.isf(alpha, max(m - k, 1))
    zb = stats.norm.isf(alpha / 2.0 / max(m, 1))
    return float(np.mean((c2 > crit) | (np.abs(res).max(axis=1) > zb)))


def detection_limit(candidate: str, signature: pd.Series, step: float, base_value: float, bound: float,
                    slopes: pd.DataFrame, se: pd.Series, items: Sequence[str], k: int, alpha: float,
                    powers: Sequence[float] = POWERS, draws: int = DRAWS, seed: int = 0) -> DetectionLimit:
    """The candidate's detection limits on this rig (module docstring).

    Parameters
    ----------
    candidate : str
        Catalogue name.
    signature : pandas.Series
        Change of every item from the calibrated point to the probe (item units).
    step : float
        Probe value minus base value (the candidate's units): one probe unit.
    base_value, bound : float
        The candidate's value at the calibrated point and the end of its range beyond the probe.
    slopes : pandas.DataFrame
        The linear model's slopes, items x coded factors (item units per coded unit).
    se : pandas.Series
        Each item's SE in the diagnosis (item units).
    items : sequence of str
        The fitted items.
    k : int
        Calibrated factors (the test's degrees of freedom are ``m - k``).
    alpha : float
        ``diagnose.alpha``.
    powers : sequence of float
        Rejection rates to report.
    draws, seed : int
        Noise draws and their seed.
    """
    s, j, use = _whitened(signature, slopes, se, items)
    probe_value = base_value + step
    theta_max = (bound - base_value) / step if step else 0.0
    if not use:
        return DetectionLimit(candidate, base_value, probe_value, {p: None for p in powers}, bound, 0.0, 0)
    theta_max = max(theta_max, 1.0)  # at least the probe itself (an on/off candidate's only size)
    rm = _residual_maker(j)
    norm = float(np.linalg.norm(s))
    visible = float(np.linalg.norm(rm @ s)) / norm if norm > 0 else 0.0
    noise = np.random.default_rng(seed).standard_normal((draws, len(use)))
    seen = rejection_rate(1.0, s, rm, k, alpha, noise)
    limits = {}
    for p in powers:
        if visible < 1e-9 or rejection_rate(theta_max, s, rm, k, alpha, noise) < p:
            limits[p] = None
            continue
        lo, hi = 0.0, theta_max
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if rejection_rate(mid, s, rm, k, alpha, noise) >= p else (mid, hi)
        limits[p] = float(f"{base_value + hi * step:.6g}")
    return DetectionLimit(candidate, base_value, probe_value, limits, bound, visible, len(use), seen)


def detection_table(limits: Sequence[DetectionLimit]) -> pd.DataFrame:
    """One row per candidate: base, probe, the limit at each rate, bound, visible share, items."""
    return pd.DataFrame([d.row() for d in limits])


def load_detection(path: str | Path) -> list[DetectionLimit]:
    """The detection limits a diagnosis wrote (``diagnosis.json``, its ``detection`` rows).

    Raises
    ------
    InputError
        If the file is missing, is not JSON, or holds no detection limits (its candidates were not probed).
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
        rows = data.get("detection") or []
    except FileNotFoundError:
        raise InputError(f"{path}: no such diagnosis.json (diagnose.detection_from); run the rig's null case "
                         "with ricecal diagnose --probe-all to write it") from None
    except (OSError, ValueError, AttributeError) as err:
        raise InputError(f"{path}: not a diagnosis.json ({err}) (diagnose.detection_from)") from None
    if data.get("detection_from"):
        rows = []
    if not rows:
        raise InputError(f"{path}: its diagnosis probed no candidate, so it has no detection limits "
                         "(diagnose.detection_from); rerun it with ricecal diagnose --probe-all")
    try:
        return [DetectionLimit.from_row(r) for r in rows]
    except (KeyError, TypeError, ValueError) as err:
        raise InputError(f"{path}: a detection row lacks {err} (diagnose.detection_from)") from None


def undetectable_words(limits: Sequence[DetectionLimit], describe) -> str:
    """What a "no missing physics" verdict cannot rule out, in words.

    ``describe(name, value)`` says a candidate's value in its units (the catalogue's
    ``Candidate.describe``).
    """
    parts = []
    for d in limits:
        v = d.limit(POWERS[0])
        if v is None:
            parts.append(f"{d.candidate} anywhere in its range (to {describe(d.candidate, d.bound)})")
        else:
            parts.append(f"{d.candidate} short of {describe(d.candidate, v)}")
    if not parts:
        return ""
    return ("it cannot rule out, on this rig and with these repeats (the size at which the base model "
            "would fail in half of such recordings): " + "; ".join(parts))


def item_se(rec: pd.DataFrame, point: pd.DataFrame, sd: pd.Series, items: Sequence[str],
            instrument: pd.Series | None = None) -> pd.Series:
    """Each item's SE as the refit weighs it (:func:`ricecal.diagnose.attribution.refit`): one recording
    mean against one simulated mean, floored by resolution, with the camera term in quadrature."""
    cam = instrument if instrument is not None else pd.Series(dtype=float)
    out = {}
    for i in items:
        if i in rec.index and i in point.index:
            c = float(cam.get(i, 0.0))
            out[i] = math.hypot(combined_se(rec.loc[i], point.loc[i], sd.get(i, math.nan)), c if math.isfinite(c) else 0.0)
    return pd.Series(out, dtype=float)
