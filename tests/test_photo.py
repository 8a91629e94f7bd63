"""Tests of ricecal.measure.photo: AOR from synthetic photos of known angle, and rendered dumps."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from ricecal.errors import InputError
from ricecal.model.particles import Particles
from ricecal.measure.photo import PhotoMeasurement, annotate, measure_photo, render_silhouette
from ricecal.measure.synthphoto import LEVELS, synth_pile_photo

TOL_DEG = 0.5

# name -> generator keywords; each is one disturbance (the last ones combine several)
DISTURBANCES = {
    "clean": {},
    "gradient": {"gradient": 0.6},
    "vignetting": {"vignetting": 0.45},
    "gradient+vignetting": {"gradient": 0.5, "vignetting": 0.4},
    "noise": {"noise_sigma": 12.0},
    "jpeg": {"jpeg_quality": 20},
    "blur": {"blur_sigma": 2.5},
    "clutter": {"clutter": 14},
    "tilt+4": {"tilt_deg": 4.0},
    "tilt-3": {"tilt_deg": -3.0},
    "dark-pile": {"polarity": "dark"},
    "dark-pile+clutter+tilt": {"polarity": "dark", "clutter": 10, "tilt_deg": 2.5},
    "plate-like-pile": {"plate_level": LEVELS["bright"]["pile"]},
    "plate-like-backdrop": {"plate_level": LEVELS["bright"]["background"] + 10},
    "table-like-pile": {"below_level": LEVELS["bright"]["pile"]},
    "no-plate-line+tilt": {"plate_level": 45.0, "below_level": 45.0, "tilt_deg": 3.0},
    "color": {"color": True},
    "everything": {"gradient": 0.5, "vignetting": 0.35, "noise_sigma": 8.0, "jpeg_quality": 40,
                   "blur_sigma": 1.5, "clutter": 10, "tilt_deg": 3.0},
    "everything-dark": {"polarity": "dark", "gradient": 0.5, "vignetting": 0.35,
                        "noise_sigma": 8.0, "jpeg_quality": 40, "blur_sigma": 1.5,
                        "clutter": 10, "tilt_deg": -2.0},
}
ANGLES = (30.0, 33.0, 36.0, 39.0, 42.0, 45.0)


def _check(m: PhotoMeasurement, truth, tol: float = TOL_DEG) -> None:
    assert abs(m.aor.aor_deg - truth.angle_deg) <= tol, (m.aor.aor_deg, truth.angle_deg)
    assert m.polarity == truth.polarity
    assert abs(m.plate_tilt_deg - truth.tilt_deg) < 0.3
    # the plate row is the surface, or the bottom of the plate edge in the worst case
    assert abs(m.plate_row_px - truth.plate_row_px) < 4.0, (m.plate_row_px, truth.plate_row_px)
    assert abs(m.axis_col_px - truth.axis_col_px) < 4.0


@pytest.mark.parametrize("name", list(DISTURBANCES))
def test_angle_recovered_under_disturbance(name):
    kw = DISTURBANCES[name]
    i = list(DISTURBANCES).index(name)
    angle = ANGLES[i % len(ANGLES)]
    img, truth = synth_pile_photo(angle, seed=100 + i, **kw)
    m = measure_photo(img, mm_per_px=truth.mm_per_px)
    _check(m, truth)
    assert m.aor.r2_left > 0.99 and m.aor.r2_right > 0.99
    assert m.profile.source == "photo" and m.profile.meta["units"] == "mm"


@pytest.mark.parametrize("angle", [30.0, 35.0, 40.0, 45.0])
@pytest.mark.parametrize("polarity", ["bright", "dark"])
def test_angle_range(angle, polarity):
    img, truth = synth_pile_photo(angle, polarity=polarity, seed=int(angle))
    _check(measure_photo(img, mm_per_px=truth.mm_per_px), truth)


def test_profile_geometry_and_px_units():
    img, truth = synth_pile_photo(38.0, seed=5)
    mm = measure_photo(img, mm_per_px=truth.mm_per_px)
    px = measure_photo(img)
    assert px.profile.meta["units"] == "px" and px.profile.resolution_mm == 1.0
    assert px.aor.aor_deg == pytest.approx(mm.aor.aor_deg, abs=1e-9)  # scale-free
    p = mm.profile
    assert np.all(np.diff(p.x_mm) > 0)
    ok = np.isfinite(p.h_mm)
    assert p.x_mm[ok].min() < 0 < p.x_mm[ok].max()
    # pile height: cone plus at most one grain width sticking out at the apex
    assert truth.pile_height_mm - 1 < p.height_mm < truth.pile_height_mm + 2.2 + 1
    assert mm.aor.base_radius_mm == pytest.approx(truth.base_radius_mm, abs=3.0)
    assert mm.boundary_px.shape[1] == 2 and mm.mask.shape == img.shape


def test_given_plate_row_and_tilt():
    img, truth = synth_pile_photo(35.0, tilt_deg=2.0, seed=9)
    auto = measure_photo(img, mm_per_px=truth.mm_per_px)
    given = measure_photo(img, mm_per_px=truth.mm_per_px, plate_row_px=truth.plate_row_px,
                          plate_tilt_deg=truth.tilt_deg)
    assert given.plate_source == "given"
    # the levelled image is rotated about its centre: the row moves by the cosine
    cy = 0.5 * (img.shape[0] - 1)
    levelled = cy + (truth.plate_row_px - cy) * math.cos(math.radians(truth.tilt_deg))
    assert given.plate_row_px == pytest.approx(levelled, abs=1e-6)
    assert given.aor.aor_deg == pytest.approx(auto.aor.aor_deg, abs=0.1)


def test_file_inputs_and_dtypes(tmp_path):
    img, truth = synth_pile_photo(37.0, seed=11, noise_sigma=4.0)
    ref = measure_photo(img, mm_per_px=truth.mm_per_px).aor.aor_deg
    png, jpg = tmp_path / "pile.png", tmp_path / "pile.jpg"
    cv2.imwrite(str(png), img)
    cv2.imwrite(str(jpg), cv2.cvtColor(img, cv2.COLOR_GRAY2BGR), [cv2.IMWRITE_JPEG_QUALITY, 70])
    m = measure_photo(png, mm_per_px=truth.mm_per_px)
    assert m.aor.aor_deg == pytest.approx(ref, abs=1e-9)
    assert m.source == str(png) and m.profile.meta["path"] == str(png)
    assert measure_photo(str(jpg), mm_per_px=truth.mm_per_px).aor.aor_deg == pytest.approx(ref, abs=0.2)
    as16 = img.astype(np.uint16) * 257
    assert measure_photo(as16).aor.aor_deg == pytest.approx(ref, abs=0.05)
    assert measure_photo(img / 255.0).aor.aor_deg == pytest.approx(ref, abs=0.05)


def test_forced_polarity_and_threshold():
    img, truth = synth_pile_photo(34.0, polarity="dark", seed=12)
    auto = measure_photo(img)
    forced = measure_photo(img, polarity="dark", threshold=auto.threshold)
    assert forced.aor.aor_deg == pytest.approx(auto.aor.aor_deg, abs=1e-9)
    with pytest.raises(InputError, match="no pile|no contrast"):
        measure_photo(img, polarity="bright")
    with pytest.raises(ValueError):
        measure_photo(img, polarity="grey")


def test_window_is_passed_to_fit():
    img, truth = synth_pile_photo(40.0, seed=13)
    m = measure_photo(img, mm_per_px=truth.mm_per_px, window=(0.3, 0.7))
    assert tuple(m.aor.window) == (0.3, 0.7)
    assert abs(m.aor.aor_deg - 40.0) < TOL_DEG


def test_to_dict_and_annotate(tmp_path):
    img, truth = synth_pile_photo(36.0, seed=14, tilt_deg=3.0, clutter=6)
    m = measure_photo(img, mm_per_px=truth.mm_per_px)
    d = m.to_dict()
    json.dumps(d)
    assert d["aor_deg"] == pytest.approx(m.aor.aor_deg) and d["polarity"] == "bright"
    assert d["units"] == "mm" and d["file"] == "<array>"
    out = annotate(m, img, tmp_path / "annotated.png")
    back = cv2.imread(str(out), cv2.IMREAD_COLOR)
    assert back.shape == (*img.shape, 3)
    # coloured overlay was drawn: the grey input has no coloured pixels
    b, g, r = cv2.split(back.astype(int))
    assert np.count_nonzero((r - b > 100) | (b - r > 100) | (g - r > 100)) > 500


# ------------------------------------------------------------------ broken inputs
def test_unreadable_file(tmp_path):
    bad = tmp_path / "broken.png"
    bad.write_bytes(b"this is not a PNG at all")
    with pytest.raises(InputError, match="broken.png: cannot read image") as err:
        measure_photo(bad)
    assert "\n" not in str(err.value)
    with pytest.raises(InputError, match="missing.jpg: photo not found"):
        measure_photo(tmp_path / "missing.jpg")


@pytest.mark.parametrize("kw", [{}, {"clutter": 12}, {"polarity": "dark", "vignetting": 0.3}])
def test_no_pile(kw):
    img, _ = synth_pile_photo(35.0, pile=False, seed=21, **kw)
    with pytest.raises(InputError, match="<array>: no pile found") as err:
        measure_photo(img)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("noise", [0.0, 6.0])
def test_no_contrast(noise):
    rng = np.random.default_rng(3)
    img = np.clip(128 + rng.normal(0, noise, (480, 640)), 0, 255).astype(np.uint8)
    with pytest.raises(InputError, match="no contrast") as err:
        measure_photo(img)
    assert "\n" not in str(err.value)


# ------------------------------------------------------------ rendered simulation
def _sphere_cone(angle_deg: float, base_radius_mm: float = 40.0, r_mm: float = 1.0,
                 seed: int = 0) -> Particles:
    """Spheres of radius ~r packed on and inside a cone standing on z = 0 (SI metres)."""
    rng = np.random.default_rng(seed)
    tan_a = math.tan(math.radians(angle_deg))
    height = base_radius_mm * tan_a
    pts = []
    step = 1.6 * r_mm
    # surface shell: centres one radius inside the cone surface
    for z in np.arange(r_mm, height - r_mm, step * math.sin(math.radians(angle_deg))):
        rc = (height - z) / tan_a - r_mm / math.sin(math.radians(angle_deg))
        if rc <= 0:
            break
        n = max(1, int(2 * math.pi * rc / step))
        phi = rng.uniform(0, 2 * math.pi) + np.arange(n) * 2 * math.pi / n
        pts.append(np.c_[rc * np.cos(phi), rc * np.sin(phi), np.full(n, z)])
    # random interior fill
    n_in = 3000
    p = rng.uniform([-base_radius_mm, -base_radius_mm, r_mm], [base_radius_mm, base_radius_mm, height], (n_in, 3))
    inside = np.hypot(p[:, 0], p[:, 1]) < (height - p[:, 2]) / tan_a - 2 * r_mm
    pts.append(p[inside])
    pos = np.concatenate(pts)
    rad = r_mm * rng.uniform(0.9, 1.1, len(pos))
    pos[:, 2] = np.maximum(pos[:, 2], rad)  # resting on the plate
    return Particles(positions_m=pos * 1e-3, radii_m=rad * 1e-3)


@pytest.mark.parametrize("angle,view,polarity", [(35.0, "front", "dark"), (35.0, "side", "bright"),
                                                 (30.0, "front", "bright"), (42.0, 30.0, "dark")])
def test_render_silhouette_measures_back(angle, view, polarity):
    parts = _sphere_cone(angle, seed=int(angle))
    img = render_silhouette(parts, mm_per_px=0.125, view=view, polarity=polarity)
    assert img.dtype == np.uint8 and img.ndim == 2
    m = measure_photo(img, mm_per_px=0.125)
    assert abs(m.aor.aor_deg - angle) <= 1.0, m.aor.aor_deg
    assert m.polarity == polarity
    assert abs(m.plate_tilt_deg) < 0.1
    u = parts.positions_m[:, 0] if view == "front" else parts.positions_m[:, 1]
    if not isinstance(view, str):
        a = math.radians(view)
        u = parts.positions_m[:, 0] * math.cos(a) + parts.positions_m[:, 1] * math.sin(a)
    assert m.aor.base_radius_mm == pytest.approx(1e3 * np.max(np.abs(u) + parts.radii_m), abs=1.0)


def test_rendered_dump_agrees_with_dump_fit():
    """One slope fit for photos and dumps: the photo of a dump gives the dump's angle."""
    from ricecal.measure.profile import measure_aor

    for angle in (31.0, 38.0):
        parts = _sphere_cone(angle, seed=int(angle) + 1)
        photo = measure_photo(render_silhouette(parts, mm_per_px=0.125), mm_per_px=0.125)
        dump = measure_aor(parts, "front")
        assert photo.aor.aor_deg == pytest.approx(dump.aor_deg, abs=0.2)
        assert photo.aor.pile_height_mm == pytest.approx(dump.pile_height_mm, abs=0.5)


def test_render_silhouette_image_size():
    parts = _sphere_cone(35.0)
    img = render_silhouette(parts, mm_per_px=0.25, image_size=(640, 400))
    assert img.shape == (400, 640)
    m = measure_photo(img, mm_per_px=0.25)
    assert abs(m.aor.aor_deg - 35.0) <= 1.0
    assert m.plate_row_px == pytest.approx(0.8 * 400, abs=2.0)


def test_roi_coordinates(tmp_path):
    img, truth = synth_pile_photo(36.0, seed=15, tilt_deg=2.0)
    img = img.copy()
    col = int(truth.axis_col_px)
    apex = int(truth.plate_row_px - truth.pile_height_mm / truth.mm_per_px)
    img[: apex - 30, col - 30: col + 30] = LEVELS["bright"]["pile"]  # a funnel above the apex
    ref = measure_photo(img, mm_per_px=truth.mm_per_px)
    roi = (50, apex - 20, img.shape[1] - 20, img.shape[0])
    m = measure_photo(img, mm_per_px=truth.mm_per_px, roi=roi)
    assert m.image_shape == img.shape
    assert m.aor.aor_deg == pytest.approx(ref.aor.aor_deg, abs=0.1)
    assert abs(m.aor.aor_deg - 36.0) < TOL_DEG
    # boundary in whole-photo coordinates, on the boundary found without the roi
    ref_rows = np.interp(m.boundary_px[:, 0], ref.boundary_px[:, 0], ref.boundary_px[:, 1])
    assert np.median(np.abs(m.boundary_px[:, 1] - ref_rows)) < 0.5
    assert m.boundary_px[:, 1].min() > apex - 20
    annotate(m, img, tmp_path / "roi.png")
    with pytest.raises(InputError, match="roi"):
        measure_photo(img, roi=(0, 0, 5000, 10))


# grains lying one deep on the plate around the pile (a dense, flat layer: its top is a straight
# line one grain thickness above the plate, which an edge-on plate band also shows)
LAYER = {"scattered": 300, "scatter_tilt_deg": 2.0, "grain_mm": (6.83, 1.98), "grain_thickness_mm": 1.7,
         "mm_per_px": 0.125, "width_px": 1200, "height_px": 700, "base_radius_mm": 40.0, "noise_sigma": 4.0}


@pytest.mark.parametrize("scene,source", [
    ({"plate_level": 45.0, "below_level": 45.0}, "under-grains"),        # no plate edge seen: the layer's bottom
    ({"plate_level": 120.0, "below_level": 80.0}, "plate-band"),         # plate edge beneath the layer
    ({"plate_level": LEVELS["bright"]["pile"]}, "plate-band"),           # plate edge as bright as the rice
])
@pytest.mark.parametrize("thickness_known", [True, False])
def test_plate_line_found_beneath_grains_lying_on_the_plate(scene, source, thickness_known):
    img, truth = synth_pile_photo(32.0, seed=1, **LAYER, **scene)
    m = measure_photo(img, mm_per_px=0.125, grain_thickness_mm=1.7 if thickness_known else None)
    assert m.plate_source == source
    assert abs(m.plate_row_px - truth.plate_row_px) < 1.5, (m.plate_row_px, truth.plate_row_px)
    given = measure_photo(img, mm_per_px=0.125, plate_row_px=truth.plate_row_px)
    assert m.aor.pile_height_mm == pytest.approx(given.aor.pile_height_mm, abs=0.2)
    assert m.aor.base_radius_mm == pytest.approx(given.aor.base_radius_mm, abs=0.5)
    assert abs(m.aor.aor_deg - 32.0) < TOL_DEG


def test_a_layer_thicker_than_a_grain_is_not_taken_for_grains():
    """Three grain thicknesses of rice lying round the pile: with the thickness known it is not one
    layer, so the band's top stays the plate (as for a plate edge), not its bottom."""
    img, truth = synth_pile_photo(32.0, seed=1, **{**LAYER, "grain_thickness_mm": 5.1},
                                  plate_level=45.0, below_level=45.0)
    m = measure_photo(img, mm_per_px=0.125, grain_thickness_mm=1.7)
    assert m.plate_source != "under-grains"


@pytest.mark.parametrize("name", ["small_pile_hwr_seed1.dump", "small_pile_hwr_seed2.dump"])
def test_plate_of_a_flat_simulated_pile_found_without_being_given(name):
    """A 21-degree pile of 147 clumps: its widening foot is no plate band (it ends inside the frame
    and is thicker than a grain); the plate is the region's flat bottom."""
    from conftest import DATA
    from ricecal.measure.profile import read_dump

    img, row = render_silhouette(read_dump(DATA / name), mm_per_px=0.125, blur_sigma=0.0, return_plate_row=True)
    m = measure_photo(img, mm_per_px=0.125)
    assert abs(m.plate_row_px - row) < 1.5, (m.plate_row_px, row)
    assert m.aor.aor_deg == pytest.approx(measure_photo(img, mm_per_px=0.125, plate_row_px=row).aor.aor_deg, abs=1.0)
