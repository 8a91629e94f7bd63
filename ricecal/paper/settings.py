"""The paper's settings: its varieties, physical angles, Table 6, verification points and rig.

Constants and loaders only; :mod:`ricecal.paper.table` builds the comparison tables from them.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd

from ricecal.errors import InputError
from ricecal.model.design import Design

VARIETIES = ("HWR", "DWR")


#: Physical AOR of the paper (five repeats, left and right flanks), deg.
PHYSICAL_AOR_DEG = {"HWR": 32.38, "DWR": 33.46}


#: The calibrated points (friction_rr, rolling_rr), section "Verification test".
VERIFICATION_POINT = {"HWR": (0.5, 0.0146), "DWR": (0.55, 0.0258)}


#: The paper's EDEM verification replicates at those points, deg (text of "Verification test").
VERIFICATION_AOR_DEG = {"HWR": (32.64, 34.02, 33.27), "DWR": (33.29, 32.70, 33.36)}


#: The paper's clumps (spheres per grain) and the rig values the paper gives.
PAPER_SPHERES = {"HWR": 9, "DWR": 7}


PAPER_RIG = {"outlet_diameter_mm": 15.0, "tube_length_mm": 50.0, "outlet_height_mm": 50.0}


PAPER_FILL_MASS_G = 40.0


#: Rolling-friction model closest to EDEM's (the reference variant) and the reference time step.
REFERENCE_ROLLING = "cdt"


REFERENCE_DT_FRACTION = 0.5


#: The model variant that uses the paper's settings (the others are named by what differs).
PAPER_VARIANT = "paper settings"


NOT_RUN = "not run"


#: Status of a paper setting that none of the given campaign files covers.
NO_CAMPAIGN = "not run (no campaign)"


_TOL = 1e-9


def paper_table6(path: str | Path | None = None) -> pd.DataFrame:
    """The paper's Table 6: step, friction_rr, rolling_rr, HWR and DWR AOR (deg), relative errors.

    Parameters
    ----------
    path : str or Path, optional
        Another CSV of the same layout; default the packaged ``ricecal/data/paper_table6.csv``.
    """
    src = Path(path) if path is not None else resources.files("ricecal").joinpath("data/paper_table6.csv")
    try:
        with src.open("r", encoding="utf-8") as fh:
            df = pd.read_csv(fh)
    except (OSError, ValueError) as err:
        raise InputError(f"{src}: cannot read the paper's Table 6 ({err})") from err
    need = {"step", "friction_rr", "rolling_rr", *VARIETIES}
    if not need <= set(df.columns):
        raise InputError(f"{src}: Table 6 needs the columns {sorted(need)}, has {list(df.columns)}")
    return df


def paper_settings(table6: pd.DataFrame | None = None) -> pd.DataFrame:
    """The paper's settings with an AOR, long form: Table 6 steps and the verification point.

    Returns
    -------
    DataFrame
        Columns ``variety, setting, step, friction_rr, rolling_rr, paper_aor_deg,
        paper_sd_deg, paper_n, physical_aor_deg``; ``setting`` is ``step 1`` ... ``step 6``
        or ``verification`` (whose AOR is the mean of the three replicates, sd over them).
    """
    t6 = paper_table6() if table6 is None else table6
    rows = []
    for v in VARIETIES:
        for _, r in t6.iterrows():
            rows.append({"variety": v, "setting": f"step {int(r['step'])}", "step": int(r["step"]),
                         "friction_rr": float(r["friction_rr"]), "rolling_rr": float(r["rolling_rr"]),
                         "paper_aor_deg": float(r[v]), "paper_sd_deg": math.nan, "paper_n": 1})
        reps = np.array(VERIFICATION_AOR_DEG[v])
        fr, rr = VERIFICATION_POINT[v]
        rows.append({"variety": v, "setting": "verification", "step": None, "friction_rr": fr, "rolling_rr": rr,
                     "paper_aor_deg": round(float(reps.mean()), 4), "paper_sd_deg": round(float(reps.std(ddof=1)), 4),
                     "paper_n": len(reps)})
    df = pd.DataFrame(rows)
    df["step"] = df["step"].astype("Int64")
    df["physical_aor_deg"] = df["variety"].map(PHYSICAL_AOR_DEG)
    return df


def variant_of(design: Design) -> str:
    """What differs from the paper's settings in a design (``paper settings`` if nothing).

    Raises
    ------
    InputError
        If the sample label is not one of the paper's varieties.
    """
    v = design.sample.label
    if v not in VARIETIES:
        raise InputError(f"{design.source or design.name}: sample.label {v!r} is not one of the paper's "
                         f"varieties ({', '.join(VARIETIES)}); paper-compare needs label HWR or DWR")
    parts = []
    if design.contact.rolling_friction != REFERENCE_ROLLING:
        parts.append(f"{design.contact.rolling_friction} rolling friction")
    if design.contact.rolling_lever == "edem":
        parts.append("EDEM rolling lever")
    if design.sample.spheres_per_grain != PAPER_SPHERES[v]:
        parts.append(f"{design.sample.spheres_per_grain}-sphere clump")
    if design.contact.cohesion:
        parts.append(f"{design.contact.cohesion} cohesion")
    if abs(design.fill_mass_g - PAPER_FILL_MASS_G) > _TOL:
        parts.append(f"{design.fill_mass_g:g} g")
    rig = design.rig.as_dict()
    if any(abs(rig[k] - val) > _TOL for k, val in PAPER_RIG.items()):
        parts.append("other rig")
    dt = design.simulation.dt_fraction
    if isinstance(dt, str) or abs(dt - REFERENCE_DT_FRACTION) > _TOL:
        parts.append(f"dt_fraction {dt:g}" if not isinstance(dt, str) else f"dt_fraction {dt}")
    return ", ".join(parts) or PAPER_VARIANT
