"""Backend and level resolution: which backend a scene renders with, at which fidelity
level and re-tracing interval, and why (``backend: auto``, ``fidelity: auto``).

The levels themselves (what each synthesises) are in :mod:`fmcw_sim._src.fidelity`;
the error model that ``fidelity: auto`` picks by is in :mod:`fmcw_sim._src.prediction`.
"""

from __future__ import annotations

from dataclasses import dataclass

from .backend import AnalyticBackend, Backend
from .prediction import LEVELS, predict_errors
from .raytrace.backend import RaytraceBackend, retrace_choice
from .environment import MAX_IMAGE_REFLECTORS
from .scene import Scene, rd_direct_adc_problem_of


@dataclass(frozen=True)
class Resolution:
    """How a scene renders: which backend, at which level, how often it re-traces, and why.

    Attributes
    ----------
    backend : {"analytic", "raytrace"}
    level : {"rd-direct", "frame", "chirp", "sample"}
    retrace_every_chirps : int or None
        Chirps per ray trace (``raytrace`` only).
    backend_reason, level_reason, retrace_reason : str
    """

    backend: str
    level: str
    retrace_every_chirps: int | None
    backend_reason: str
    level_reason: str
    retrace_reason: str = ""

    @property
    def why(self) -> str:
        """One line: the three reasons."""
        parts = [f"backend {self.backend}: {self.backend_reason}", f"level {self.level}: {self.level_reason}"]
        if self.retrace_every_chirps is not None:
            parts.append(f"re-trace every {self.retrace_every_chirps} chirps: {self.retrace_reason}")
        return "; ".join(parts)


#: the image method's error on the target region against the ray tracer (mean |dB| of the
#: clean map over the targets' boxes at chirp; the 95th percentile over 50 drawn streets and
#: the shipped environment scenes, `python benchmarks/analytic_multipath.py`, 2026-12-22:
#: median 0.135, p95 0.853, max 0.972 dB). An upper figure: the ray tracer it is measured
#: against re-traces every 128 chirps, and in the worst street that, not the image method,
#: is most of the difference (0.98 dB against re-tracing every chirp; the image method 0.11)
IMAGE_METHOD_ERROR_DB = 0.85


def resolve_backend(scene: Scene) -> tuple[str, str]:
    """The backend a scene renders with, and why. ``auto``: free space is analytic; an
    environment of planes, boxes and cylinders is analytic (the image method) when its
    measured error against the ray tracer, `IMAGE_METHOD_ERROR_DB`, meets the scene's
    ``tolerance_db``; meshes, or a tighter tolerance, take the ray tracer."""
    env = scene.environment
    has_env = env is not None and not env.is_empty
    if scene.backend != "auto":
        return scene.backend, "set in the scene"
    if not has_env:
        return "analytic", "auto: free space"
    if env.meshes:
        return "raytrace", "auto: the environment has meshes, which only the ray tracer renders"
    if env.n_reflectors > MAX_IMAGE_REFLECTORS:
        return "raytrace", (f"auto: {env.n_reflectors} flat reflectors, more than the image method's "
                            f"{MAX_IMAGE_REFLECTORS}")
    if scene.tolerance_db >= IMAGE_METHOD_ERROR_DB:
        return "analytic", (f"auto: the image method renders this environment of planes, boxes and cylinders "
                            f"within {IMAGE_METHOD_ERROR_DB:g} dB of the ray tracer (measured) <= tolerance_db "
                            f"{scene.tolerance_db:g} dB")
    return "raytrace", (f"auto: tolerance_db {scene.tolerance_db:g} dB is below the image method's measured "
                        f"{IMAGE_METHOD_ERROR_DB:g} dB against the ray tracer")


def backend_for(scene: Scene) -> Backend:
    """The backend a scene renders with (``backend: auto`` resolved, `resolve_backend`): the
    ray tracer only for a scene that asks for it or needs it. Sionna RT is imported then,
    and never for a scene the analytic backend renders.

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    Backend
        An `AnalyticBackend` or a `RaytraceBackend` (on ``scene.raytrace.device``);
        make one per scene and pass it to `render_frame` when rendering many frames.

    Raises
    ------
    RayTracingUnavailable
        The scene needs the ray tracer and Sionna RT cannot be imported or the device
        asked for is missing.
    """
    name, _ = resolve_backend(scene)
    if name == "raytrace":
        return RaytraceBackend(scene.raytrace.device)
    return AnalyticBackend()


def resolve(scene: Scene) -> Resolution:
    """Resolve ``backend: auto``, ``fidelity: auto`` and, for ray tracing, the re-tracing
    interval.

    ``fidelity: auto`` picks the cheapest level predicted within ``tolerance_db``
    (`predict_errors`); the ray tracer's default interval then takes what that level
    leaves of the budget (at least a quarter of it). Ray-traced paths move as their
    scatterers do (each path length changes by the scatterer's displacement projected
    on the path's directions at it, at most twice the direct path's rate), so the
    levels' error is predicted from the direct paths' kinematics.

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    Resolution
        Backend, level and re-tracing interval, each with the reason it was chosen
        (``Resolution.why``: one line).

    Examples
    --------
    >>> import fmcw_sim as fs
    >>> scene = fs.scene_from_dict({"radar": {"preset": "tef810x-paper"}, "frames": 1,
    ...     "fidelity": "auto", "targets": [{"type": "point", "position_m": [8.0, 0.0, 1.0]}]})
    >>> r = fs.resolve(scene)
    >>> r.backend, r.level
    ('analytic', 'rd-direct')
    """
    backend, backend_why = resolve_backend(scene)
    # only what is asked needs the prediction (render_frame resolves every frame it is not given a level)
    pred = predict_errors(scene) if backend == "raytrace" or scene.fidelity == "auto" else None
    k, k_why = None, ""
    if backend == "raytrace":
        k, k_why, _ = retrace_choice(scene, pred)
    if scene.fidelity != "auto":
        return Resolution(backend, scene.fidelity, k, backend_why, "set in the scene", k_why)
    level, why = pred.pick(scene.tolerance_db)
    if level == "rd-direct" and scene.impairments is not None:
        skip = ("phase noise acts on IF samples" if scene.impairments.phase_noise is not None
                else rd_direct_adc_problem_of(scene))
        if skip:
            level, why = pred.pick(scene.tolerance_db, levels=LEVELS[1:])
            why += f" (rd-direct skipped: {skip})"
    return Resolution(backend, level, k, backend_why, why, k_why)
