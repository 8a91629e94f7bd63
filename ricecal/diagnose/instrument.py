"""How far a photograph and a simulated silhouette of the same pile disagree: the instrument term.

``ricecal diagnose`` compares a lab's photographs with simulated piles rendered as silhouettes.
Even for the very same pile the two would not measure the same: the lab's camera has another
scale, focus, lighting, noise and compression, and the plate line in its photo is found, not
known. That disagreement does not shrink with more repeats, so it is not in the repeats' scatter;
left out, a residual of a pixel at the toe reads as tens of standard errors.

It is measured here, on piles whose every grain is known (the committed dumps of real LIGGGHTS
runs): each pile is measured as the diagnosis measures a simulation (the silhouette, plate row
known, :func:`ricecal.measure.photos.measure_particles_as_photo`) and as each camera of
:data:`CAMERAS` photographs it (the silhouette drawn at that camera's scale, then its lighting,
blur, noise and compression, the plate line found by :func:`ricecal.measure.photo.measure_photo`).
Per observable and profile bin, the differences give

- ``offset``: their mean, a systematic difference a camera makes (named as such in a report);
- ``sd``: their root mean square about zero, added in quadrature to every standard error of a
  residual between a recording and a simulation (:func:`ricecal.diagnose.attribution.residuals`).

``ricecal/data/instrument.csv`` holds the table; :func:`instrument_table` regenerates it
(``python -m ricecal.diagnose.instrument`` rewrites the file) and a test checks the committed
file against it.
"""

from __future__ import annotations

import logging
import math
from importlib import resources
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from ricecal.diagnose.observables import NORMALISED_GRID, folded_profile, pile_observables
from ricecal.diagnose.spec import DIAG_KEYS, PROFILE
from ricecal.diagnose.synth import SynthSpec, photo_of
from ricecal.measure.photo import measure_photo
from ricecal.measure.photos import measure_particles_as_photo

log = logging.getLogger(__name__)

#: The committed table (item, offset, sd, n, unit).
TABLE = "instrument.csv"
#: Reference scale of the simulated silhouettes, mm/px (the diagnosis default).
REFERENCE_MM_PER_PX = 0.125


#: The cameras a lab might have (:class:`ricecal.diagnose.synth.SynthSpec`'s camera settings): other
#: scales, lighting, focus, noise, compression and polarity; the plate line is found, never given.
CAMERAS = {
    "as simulated, plate found": SynthSpec(noise_sigma=0.0, blur_px=0.0, gradient=0.0, vignetting=0.0),
    "coarser (0.2 mm/px)": SynthSpec(mm_per_px=0.2, noise_sigma=3.0, blur_px=0.8, gradient=0.0, vignetting=0.0),
    "finer (0.08 mm/px)": SynthSpec(mm_per_px=0.08, noise_sigma=3.0, blur_px=1.2, gradient=0.0, vignetting=0.0),
    "defocused": SynthSpec(blur_px=2.5, noise_sigma=3.0, gradient=0.0, vignetting=0.0),
    "uneven light": SynthSpec(gradient=0.5, vignetting=0.35, noise_sigma=4.0, blur_px=0.0),
    "noisy, compressed": SynthSpec(noise_sigma=10.0, jpeg_quality=40, blur_px=0.8, gradient=0.0, vignetting=0.0),
    "white rice on dark cloth": SynthSpec(polarity="bright", noise_sigma=4.0, blur_px=1.0, gradient=0.0,
                                          vignetting=0.0),
    "everything": SynthSpec(mm_per_px=0.15, gradient=0.4, vignetting=0.3, blur_px=1.5, noise_sigma=6.0,
                            jpeg_quality=50),
}


def _items(profile, grain_thickness_mm: float | None = None) -> dict[str, float]:
    """Scalar observables and the folded profile on the r / R grid of one measured pile."""
    values, _, fit = pile_observables(profile)
    prof = folded_profile(profile, fit, NORMALISED_GRID, "r/R")
    out = {k: float(values[k]) for k in DIAG_KEYS if k in values}
    out.update({f"{PROFILE}@{r:.2f}": float(h) for r, h in zip(NORMALISED_GRID, prof)})
    return out


def photograph(particles, camera: SynthSpec, seed: int = 0, grain_thickness_mm: float | None = None):
    """A pile photographed by ``camera`` (:func:`ricecal.diagnose.synth.photo_of`) and measured like a
    lab's photo, the plate line found (the profile)."""
    img = photo_of(particles, camera, None, np.random.default_rng(seed))
    return measure_photo(img, mm_per_px=camera.mm_per_px, grain_thickness_mm=grain_thickness_mm).profile


def disagreements(piles: Sequence, cameras: dict[str, SynthSpec] | None = None, seed: int = 0,
                  grain_thickness_mm: float | None = None) -> pd.DataFrame:
    """Photo minus silhouette, per pile, camera and item (long table: pile, camera, item, difference).

    Parameters
    ----------
    piles : sequence of Particles
        Settled piles (SI, plate at z = 0).
    cameras : dict, optional
        Name -> camera settings (default :data:`CAMERAS`).
    seed : int
        Seed of the cameras' noise.
    grain_thickness_mm : float, optional
        Grain thickness the photo measurement is told (a recording's grain).
    """
    rows = []
    for i, p in enumerate(piles):
        ref = _items(measure_particles_as_photo(p, mm_per_px=REFERENCE_MM_PER_PX).profile)
        for j, (name, cam) in enumerate((cameras or CAMERAS).items()):
            got = _items(photograph(p, cam, seed=seed + 101 * i + j, grain_thickness_mm=grain_thickness_mm))
            rows += [{"pile": i, "camera": name, "item": k, "difference": got[k] - v}
                     for k, v in ref.items() if k in got and math.isfinite(v) and math.isfinite(got[k])]
    return pd.DataFrame(rows)


def instrument_table(piles: Sequence, cameras: dict[str, SynthSpec] | None = None, seed: int = 0,
                     grain_thickness_mm: float | None = None) -> pd.DataFrame:
    """Per item: ``offset`` (mean difference), ``sd`` (root mean square difference), ``n``, ``unit``.

    Same units as the items (deg, mm, 1/mm, or a share); see the module docstring.
    """
    from ricecal.diagnose.observables_text import WORDS

    d = disagreements(piles, cameras, seed, grain_thickness_mm)
    g = d.groupby("item", sort=False)["difference"]
    out = pd.DataFrame({"offset": g.mean(), "sd": g.apply(lambda x: float(np.sqrt(np.mean(np.square(x))))),
                        "n": g.size()})
    out["unit"] = [("mm" if i.startswith(PROFILE) else WORDS[i][0]) for i in out.index]
    out.index.name = "item"
    return out


def reference_piles() -> list:
    """The committed piles the table is measured on: two 147-clump HWR piles of real LIGGGHTS runs."""
    from ricecal.measure.profile import read_dump

    data = Path(__file__).resolve().parents[2] / "tests" / "data"
    return [read_dump(data / f"small_pile_hwr_seed{s}.dump") for s in (1, 2)]


def load_instrument() -> pd.DataFrame:
    """The committed instrument table (``ricecal/data/instrument.csv``), indexed by item."""
    with resources.files("ricecal").joinpath("data", TABLE).open("r", encoding="utf-8") as fh:
        return pd.read_csv(fh, comment="#").set_index("item")


def instrument_sd(setting: str = "measured") -> pd.Series | None:
    """Item -> sd of the committed table (``diagnose.instrument: measured``), or None (``none``)."""
    return load_instrument()["sd"] if setting == "measured" else None


def main() -> None:  # pragma: no cover - writes the committed table
    """Rewrite ``ricecal/data/instrument.csv`` from :func:`reference_piles`."""
    t = instrument_table(reference_piles())
    path = Path(__file__).resolve().parents[1] / "data" / TABLE
    head = ("# photo minus silhouette of the same pile over the cameras of ricecal.diagnose.instrument.CAMERAS,\n"
            "# measured on tests/data/small_pile_hwr_seed{1,2}.dump; written by python -m ricecal.diagnose.instrument\n")
    path.write_text(head + t.to_csv(float_format="%.6g"))


if __name__ == "__main__":  # pragma: no cover
    main()
