"""Camera effects on a drawn scene, shared by the synthetic photos of the tests and ``ricecal synth``.

Lighting (a linear gradient and vignetting), defocus blur, additive sensor noise and JPEG
compression, on 8-bit grey images (row 0 at the top).
"""

from __future__ import annotations

import cv2
import numpy as np

from ricecal.errors import InputError


def camera_effects(img: np.ndarray, rng: np.random.Generator, *, gradient: float = 0.0,
                   vignetting: float = 0.0, blur_sigma: float = 0.0, noise_sigma: float = 0.0) -> np.ndarray:
    """What a camera does to a drawn scene: uneven lighting, defocus, sensor noise.

    Parameters
    ----------
    img : numpy.ndarray
        (rows, columns) grey image, 0-255 scale (any dtype).
    rng : numpy.random.Generator
        Source of the sensor noise.
    gradient : float
        Relative illumination change across the image (0.5: from 75 % to 125 %).
    vignetting : float
        Relative darkening in the corners (0.4: corners at 60 %).
    blur_sigma : float
        Gaussian blur, px.
    noise_sigma : float
        Standard deviation of additive Gaussian noise, grey levels.

    Returns
    -------
    numpy.ndarray
        uint8 image of the same shape.
    """
    img = np.asarray(img, np.float32)
    height_px, width_px = img.shape[:2]
    yy, xx = np.mgrid[0:height_px, 0:width_px].astype(np.float32)
    xn, yn = (xx - 0.5 * width_px) / width_px, (yy - 0.5 * height_px) / height_px
    light = np.ones_like(img)
    if gradient:
        light *= 1.0 + gradient * (0.8 * xn + 0.6 * yn)
    if vignetting:
        rr = (xn ** 2 + yn ** 2) / 0.5
        light *= 1.0 - vignetting * rr
    img = img * light
    if blur_sigma:
        img = cv2.GaussianBlur(img, (0, 0), blur_sigma)
    if noise_sigma:
        img = img + rng.normal(0, noise_sigma, img.shape).astype(np.float32)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def jpeg_roundtrip(img: np.ndarray, quality: int) -> np.ndarray:
    """Encode and decode ``img`` as JPEG at ``quality`` (1-100): block and ringing artefacts."""
    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise InputError("cannot encode the image as JPEG")
    return cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
