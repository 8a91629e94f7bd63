"""Gaussian-process surrogates of simulated responses over the coded factor box.

A thin layer over scikit-learn's ``GaussianProcessRegressor``: a Matérn-5/2 kernel with one
length scale per factor, times a signal variance, plus a white-noise term that absorbs the
seed-to-seed scatter of DEM piles. ``predict`` returns the posterior mean and the standard
deviation of the *latent* response (the noise term removed), which is what a search for a
parameter point should trust.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ricecal.errors import InputError

#: Coded length-scale bounds: below 0.1 the surface would wiggle between neighbouring points.
LENGTH_BOUNDS = (0.1, 20.0)
#: Noise variance bounds, as a share of the response variance. The floor (noise sd >= 10 % of the
#: spread of the observations) keeps the surrogate from threading through seed scatter: with 1e-6
#: it did on the bench rig (noise fitted as 0, the search chasing single noisy runs).
NOISE_BOUNDS = (1e-2, 1.0)


@dataclass(frozen=True)
class GPFit:
    """A fitted surrogate of one response.

    Attributes
    ----------
    name : str
        Response name (a ``result.json`` key).
    n : int
        Number of observations.
    length_scales : tuple of float
        Fitted Matérn length scales, coded units.
    noise_sd : float
        Fitted noise standard deviation, response units.
    signal_sd : float
        Fitted signal standard deviation, response units.
    """

    name: str
    n: int
    length_scales: tuple[float, ...]
    noise_sd: float
    signal_sd: float
    model: object

    def predict(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and latent standard deviation at coded points ``x`` (n x k)."""
        x = np.atleast_2d(np.asarray(x, float))
        mu, sd = self.model.predict(x, return_std=True)
        var = np.clip(sd ** 2 - self.noise_sd ** 2, 0.0, None)
        return np.asarray(mu, float), np.sqrt(var)

    def to_dict(self) -> dict:
        return {"response": self.name, "n": self.n, "length_scales": list(self.length_scales),
                "noise_sd": self.noise_sd, "signal_sd": self.signal_sd}


def fit_gp(x: np.ndarray, y: np.ndarray, name: str, seed: int = 0, noise_sd: float | None = None) -> GPFit:
    """Fit a Gaussian process to observations ``y`` at coded points ``x``.

    Parameters
    ----------
    x : numpy.ndarray
        Coded design points, shape (n, k).
    y : numpy.ndarray
        Observed response, shape (n,).
    name : str
        Response name.
    seed : int
        Seed of the optimiser restarts (the fit is deterministic for a seed).
    noise_sd : float, optional
        Known seed-to-seed standard deviation of one run, in response units (e.g. from
        replicate runs). Given, the noise term is fixed at it instead of fitted.
    """
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

    x = np.atleast_2d(np.asarray(x, float))
    y = np.asarray(y, float)
    ok = np.isfinite(y)
    x, y = x[ok], y[ok]
    if len(y) < 3:
        raise InputError(f"a surrogate of {name} needs >= 3 observations, got {len(y)}")
    k = x.shape[1]
    spread = float(np.std(y)) or 1.0
    if noise_sd is not None and not (np.isfinite(noise_sd) and noise_sd > 0):
        raise InputError(f"noise_sd of {name} must be a positive number, got {noise_sd!r}")
    white = (WhiteKernel(0.05, NOISE_BOUNDS) if noise_sd is None
             else WhiteKernel((noise_sd / spread) ** 2, "fixed"))
    kernel = ConstantKernel(1.0, (1e-2, 1e2)) * Matern(np.ones(k), LENGTH_BOUNDS, nu=2.5) + white
    gp = GaussianProcessRegressor(kernel, normalize_y=True, n_restarts_optimizer=8, random_state=seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        gp.fit(x, y)
    scale = float(np.std(y)) or 1.0
    kern = gp.kernel_
    signal = float(np.sqrt(kern.k1.k1.constant_value)) * scale
    noise = float(np.sqrt(kern.k2.noise_level)) * scale
    ls = tuple(float(v) for v in np.atleast_1d(kern.k1.k2.length_scale))
    return GPFit(name, int(len(y)), ls, noise, signal, gp)
