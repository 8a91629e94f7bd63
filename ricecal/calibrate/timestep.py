"""Is a design's time step safe for its clumps at the lowest restitution its runs and campaign use?

``ricecal run`` warns before it starts (:func:`time_step_warning`); the limit itself is measured
by :mod:`ricecal.sim.stability` (:data:`~ricecal.sim.stability.MEASURED_CRITICAL_DT`).
"""

from __future__ import annotations

from ricecal.calibrate.spec import parse_campaign
from ricecal.model.design import AUTO
from ricecal.sim.stability import auto_dt_fraction, measured_dt_limit
from ricecal.sim.statepoint import statepoints


def lowest_restitution(design) -> float:
    """The lowest restitution coefficient (rice–rice or rice–steel) that a design's runs use,
    including the low levels its campaign screens or searches."""
    keys = ("restitution_rr", "restitution_rs")
    values = [getattr(sp.factors, k) for sp in statepoints(design) for k in keys]
    if design.extra.get("campaign") is not None:
        spec = parse_campaign(design.extra["campaign"], design.source, len(design.seeds))
        searched = list(spec.screen) + (list(spec.adaptive.factors) if spec.adaptive is not None else [])
        values += [f.low for f in searched if f.key in keys]
    return float(min(values))


def time_step_warning(design) -> str | None:
    """A warning if a clump design's ``simulation.dt_fraction`` is above :data:`MEASURED_CRITICAL_DT`
    at its lowest restitution; None for spheres or a step below it."""
    dt = design.simulation.dt_fraction
    if design.sample.spheres_per_grain == 1 or dt == AUTO:  # auto: each run takes a share of its own limit
        return None
    e = lowest_restitution(design)
    limit = measured_dt_limit(e)
    if dt <= limit:
        return None
    return (f"simulation.dt_fraction {dt:g} is above {limit:.2f}, the largest step at which squeezed clumps stayed "
            f"stable at restitution {e:.2f} in the probed blow-ups of the paper's rig (docs/paper-comparison.md): "
            f"expect some runs to blow up at the plate impact; to avoid it, lower simulation.dt_fraction to "
            f"{auto_dt_fraction(e):g} or less (or to auto)")
