"""A finished simulation run read back as what a lab would have measured.

:func:`load_finished_run` reads a run directory (``statepoint.json``, ``result.json``,
``final.dump``, ``discharge.txt``) into the settled pile's particles and the discharge
curve at the outlet (cut at the deck's first tap of a jammed funnel: a lab does not tap, and
its balance records the flow stopping there); :func:`observables_from_runs` turns the seeds of one state point
into an :class:`~ricecal.diagnose.observables.ObservableSet`, measuring each pile through the
recording's camera (the photo path) or its dump profile, and each discharge as a balance
under the plate would see it (delayed by the fall from the outlet).
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from ricecal.measure.discharge import DischargeCurve, arrival_curve, run_discharge_curve, until
from ricecal.errors import InputError, ResultError, RicecalError
from ricecal.model.rig import RigSpec
from ricecal.diagnose.observables import ObservableSet, build_observables
from ricecal.model.particles import Particles
from ricecal.measure.pile import PileProfile
from ricecal.sim.results import FINAL_DUMP, HANGUP_DUMP, first_tap_time_s, pile_only
from ricecal.sim.store import RESULT_NAME, STATEPOINT_NAME

log = logging.getLogger(__name__)

VIA = ("photo", "dump")


@dataclass(frozen=True)
class FinishedRun:
    """One finished run, as measured quantities.

    Parameters
    ----------
    run_dir : Path
        The run directory.
    result : dict
        Its ``result.json``.
    rig : RigSpec
        The rig it ran in (from ``statepoint.json``).
    particles : Particles
        The pile: spheres below the gate (grains left in the funnel excluded), SI; for a run whose
        outlet jammed, as it stood when the flow first stopped (before the deck's taps).
    outflow : DischargeCurve or None
        Mass that has left the funnel (g) against time since the gate opened (s), up to the
        deck's first tap if the outlet jammed, or None when the run has no usable discharge record;
        with ``weighs="plate"``, less the grains that have rolled off the plate.
    """

    run_dir: Path
    result: dict[str, Any]
    rig: RigSpec
    particles: Particles
    outflow: DischargeCurve | None

    def balance_curve(self) -> DischargeCurve | None:
        """The outflow as a balance under the plate records it (delayed by the fall), g vs s."""
        return None if self.outflow is None else arrival_curve(self.outflow, self.rig.outlet_height_mm)


def _json(path: Path) -> dict[str, Any]:
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise ResultError(f"{path}: cannot read ({err}); is this a finished ricecal run directory?") from err
    if not isinstance(doc, dict):
        raise ResultError(f"{path}: not a JSON object")
    return doc


#: Run statuses whose pile is measured: a run still jammed after its taps has the pile of what
#: came out, as a lab photographs a funnel that hung up.
MEASURED = ("ok", "jammed")


def load_finished_run(run_dir: str | Path, statuses: Sequence[str] = ("ok",), weighs: str = "outflow") -> FinishedRun:
    """Read a run directory whose ``result.json`` status is one of ``statuses``.

    ``statuses`` is ``("ok",)`` for a settled pile (the paper comparison) or :data:`MEASURED` to
    take a run whose outlet jammed as a lab's funnel that hung up (diagnose). ``weighs`` is what
    the balance weighs (a recording's ``balance.weighs``: ``outflow`` or ``plate``).

    Raises
    ------
    ResultError
        Missing or unreadable files, or a run of another status.
    """
    from ricecal.measure.profile import read_dump  # scipy: import late

    d = Path(run_dir)
    result = _json(d / RESULT_NAME)
    if result.get("status") not in statuses:
        raise ResultError(f"{d}: run status is {result.get('status')!r}, not {' or '.join(statuses)}; "
                          "it has no pile to measure")
    sp = _json(d / STATEPOINT_NAME).get("statepoint", {})
    rig = RigSpec.from_mapping(sp.get("rig"), source=str(d / STATEPOINT_NAME))
    tapped = int(result.get("taps") or 0) > 0 or result.get("status") == "jammed"
    dump = d / FINAL_DUMP
    if tapped and (d / HANGUP_DUMP).is_file():
        dump = d / HANGUP_DUMP  # the pile when the outlet first hung up: a lab does not tap
    elif tapped:
        log.warning("%s: the outlet jammed and the run has no %s (an older deck); its pile is the one after "
                    "the taps", d, HANGUP_DUMP)
    particles = pile_only(read_dump(dump), rig.gate_z_mm * 1e-3 - 1e-3)
    outflow = None
    try:
        outflow = run_discharge_curve(d, result, weighs)
    except RicecalError as err:
        log.warning("%s: no discharge curve: %s", d, err)
    t_tap = first_tap_time_s(d) if tapped else None
    if outflow is not None and t_tap is not None and result.get("t_gate_s") is not None:
        outflow = until(outflow, t_tap - float(result["t_gate_s"]))
    return FinishedRun(d, result, rig, particles, outflow)


def pile_profile(run: FinishedRun, via: str = "photo", mm_per_px: float = 0.125,
                 azimuth_deg: float = 0.0) -> PileProfile:
    """The pile's profile through the photo path (rendered view) or from the dump, mm, seen by a
    camera at ``azimuth_deg`` (0: the front view)."""
    if via == "photo":
        from ricecal.measure.photos import measure_particles_as_photo

        return measure_particles_as_photo(run.particles, mm_per_px=mm_per_px, view=float(azimuth_deg)).profile
    if via == "dump":
        from ricecal.measure.profile import profile_from_particles

        return profile_from_particles(run.particles, azimuth=float(azimuth_deg))
    raise InputError(f"via must be one of {', '.join(VIA)}, got {via!r}")


def pile_views(run: FinishedRun, via: str = "photo", mm_per_px: float = 0.125, n_views: int = 1) -> list[PileProfile]:
    """The pile's profile from ``n_views`` camera azimuths evenly spread over 180° (view 0 is the
    front view of :func:`pile_profile`), each measured as ``via`` measures the front view, mm."""
    from ricecal.measure.multiview import view_azimuths

    return [pile_profile(run, via, mm_per_px, float(az)) for az in view_azimuths(n_views)]


def observables_from_runs(run_dirs: Sequence[str | Path], *, via: str = "photo", mm_per_px: float = 0.125,
                          label: str = "simulation", views: int = 1, weighs: str = "outflow",
                          **kwargs) -> ObservableSet:
    """The observables of a state point's seeds (one finished run directory per seed).

    Parameters
    ----------
    run_dirs : sequence of path
        Run directories (status ``ok`` or ``jammed``).
    via : {"photo", "dump"}
        Measure each pile as the recording's camera sees it (default) or from its dump.
    mm_per_px : float
        Camera scale for ``via="photo"``, mm per pixel (use the recording's).
    label : str
        Name of the set.
    views : int
        Camera azimuths each pile is measured from, evenly spread over 180° (1: the front view,
        as one lab photograph); each seed's pile observables are the means over its views.
    weighs : {"outflow", "plate"}
        What the balance weighs (the recording's ``balance.weighs``).
    **kwargs
        ``radius_units``, ``grid``, ``window`` of :func:`ricecal.diagnose.observables.build_observables`.
    """
    runs = [load_finished_run(d, MEASURED, weighs) for d in run_dirs]
    curves = [c for c in (r.balance_curve() for r in runs) if c is not None]
    profiles = [pile_profile(r, via, mm_per_px) if views == 1 else pile_views(r, via, mm_per_px, views)
                for r in runs]
    return build_observables(profiles, curves or None, label=label, **kwargs)
