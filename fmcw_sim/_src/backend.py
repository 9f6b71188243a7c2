"""The backend contract, and the analytic backend (point scatterers in free space).

A *backend* answers one question: which propagation paths (amplitude, delay,
Doppler per virtual channel and instant) does a scene produce at given times. How
finely those times sample the motion is the fidelity level's business
(:mod:`.fidelity`); what the paths become (IF samples, maps) is shared by every
backend. Two backends exist: ``analytic`` (this module: the radar equation per
scatterer, free space) and ``raytrace`` (:mod:`.raytrace.backend`: Sionna RT through
an environment).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from .core.paths import Paths, point_scatterer_paths
from .scene import Scene
from .targets import PointTarget, Scatterers, point_batch_scatterers
from .timing import chirp_offsets_s

#: backend names: ``analytic`` (free space, the radar equation) and ``raytrace`` (Sionna RT)
ALL_BACKENDS = ("analytic", "raytrace")
"""Backend names: ``analytic`` (free space, the radar equation) and ``raytrace`` (Sionna RT)."""


@dataclass(frozen=True)
class PathSet:
    """What a backend returns for one set of instants: paths, who owns them, who is seen.

    Attributes
    ----------
    paths : Paths, shapes (n_channels, n_times, n_paths)
    owners : list of slice
        The path indices of each target, in scene order; empty slices where the
        backend does not split its paths by target (ray tracing: bounces mix them).
    visible : frozenset of int or None
        Targets that at least one path reaches; None when every target is (free space).
    states : dict
        Target index -> (position, velocity) at the instant ``dt_s[0, state_index]``,
        or None where the model cannot give it from the scatterers just evaluated;
        empty unless ``state_index`` was asked for.
    """

    paths: Paths
    owners: list[slice]
    visible: frozenset[int] | None = None
    states: dict = None  # type: ignore[assignment]

    def __post_init__(self):
        if self.states is None:
            object.__setattr__(self, "states", {})


@runtime_checkable
class Backend(Protocol):
    """What every backend provides (``AnalyticBackend``, ``RaytraceBackend``)."""

    #: ``analytic`` or ``raytrace``: recorded as the dataset's ``backend``
    name: str

    def paths(self, scene: Scene, t0_s: float, dt_s: np.ndarray | None = None, *, with_velocity: bool = True,
              state_index: int | None = None, include_static: bool = True, rcs_hold: int = 1) -> PathSet:
        """Paths of the scene at absolute times ``t0_s + dt_s``.

        Parameters
        ----------
        scene : Scene
        t0_s : float
            Start time in s (a frame's start: ``frame / frame_rate_hz``).
        dt_s : ndarray, shape (n_tx, n_times), optional
            Offsets in s; default the frame's chirp starts (`chirp_offsets_s`).
        with_velocity : bool
            Compute the scatterers' velocities (for the paths' Doppler).
        state_index : int, optional
            Also return each target's state at ``dt_s[0, state_index]`` (``states``).
        include_static : bool
            Also the paths that do not change with time (the environment's own
            returns), which a cube level adds once through `static_cube` instead.
        rcs_hold : int
            The targets' RCS may be held over that many consecutive times.

        Returns
        -------
        PathSet
            Paths with amplitude (sqrt(W)), delay (s) and Doppler (Hz) of shape
            (n_channels, n_times, n_paths).
        """
        ...

    def static_cube(self, scene: Scene) -> np.ndarray | None:
        """IF samples (n_channels, 1, n_samples) of the static paths (the same at every
        chirp), or None when the scene has none.

        Parameters
        ----------
        scene : Scene

        Returns
        -------
        ndarray of complex, shape (n_channels, 1, n_samples), or None
        """
        ...


def scene_scatterers(scene: Scene, t0_s: float, dt_s: np.ndarray, *, with_velocity: bool = True,
                     state_index: int | None = None, rcs_hold: int = 1) -> tuple[list[Scatterers], list[slice], dict]:
    """Scatterers of every target at ``t0_s + dt_s`` (dt_s: (n_tx, n_times)); ``rcs_hold``
    as in :meth:`fmcw_sim.PedestrianTarget.scatterers`.

    Point targets are evaluated together (one group), every other model per target.

    Returns
    -------
    groups : list of Scatterers
        Shapes (n_tx, n_times, n_group, 3); concatenated in order they give the
        scatterer index used by ``owners``.
    owners : list of slice
        The scatterer indices of each target, in scene order.
    states : dict
        See :class:`PathSet` (empty when ``state_index`` is None).
    """
    radar = scene.radar
    points = [i for i, t in enumerate(scene.targets) if isinstance(t, PointTarget)]
    groups: list[tuple[list[int], Scatterers]] = []
    if points:
        groups.append((points, point_batch_scatterers([scene.targets[i] for i in points], t0_s, dt_s)))
    for i, t in enumerate(scene.targets):
        if not isinstance(t, PointTarget):
            groups.append(([i], t.scatterers(t0_s, dt_s, radar.position_m, with_velocity=with_velocity,
                                                 wavelength_m=radar.wavelength_m, rcs_hold=rcs_hold)))
    owners: list[slice] = [slice(0, 0)] * len(scene.targets)
    states: dict = {}
    start = 0
    for members, sc in groups:
        per = sc.n // len(members)  # scatterers per member target
        for k, i in enumerate(members):
            owners[i] = slice(start + k * per, start + (k + 1) * per)
            if state_index is not None:
                states[i] = scene.targets[i].reference_from(sc, k, per, state_index)
        start += sc.n
    return [sc for _, sc in groups], owners, states


class AnalyticBackend:
    """Point scatterers, direct paths from the radar equation, and with an environment of
    planes, boxes and cylinders its specular paths and static returns by the image method
    (`fmcw_sim._src.images`).

    Positions are exact at every instant asked for; each path's Doppler is its
    scatterer's radial velocity at that instant.

    Parameters
    ----------
    environment : bool
        Render the scene's environment; False: the targets' direct paths only (what the
        labels and the fidelity prediction use, whatever backend renders the maps).
    """

    name = "analytic"

    def __init__(self, environment: bool = True):
        #: render the scene's environment (image method); False: the targets' direct paths only
        self.environment = environment

    def paths(self, scene: Scene, t0_s: float, dt_s: np.ndarray | None = None, *, with_velocity: bool = True,
              state_index: int | None = None, include_static: bool = True, rcs_hold: int = 1) -> PathSet:
        """Paths of all targets at times ``t0_s + dt_s``.

        Parameters
        ----------
        t0_s : float
            Frame start (absolute time, s).
        dt_s : ndarray, shape (n_tx, n_times), optional
            Offsets per transmitter (default: the chirp starts, ``chirp_offsets_s``).
        with_velocity : bool
            Compute scatterer velocities (for the Doppler of each path); without, the
            Doppler is zero and articulated models skip their finite differences.
        state_index : int, optional
            Also return each target's label reference state at ``dt_s[0, state_index]``.
        include_static : bool
            Free space has no static paths; accepted for the contract.
        rcs_hold : int
            Evaluate the targets' RCS at every ``rcs_hold``-th time and hold it between.

        Returns
        -------
        PathSet
            Paths of shape (n_channels, n_times, n_paths), split by target.
        """
        radar = scene.radar
        dt = chirp_offsets_s(radar) if dt_s is None else dt_s
        tx, rx = radar.antenna_positions_m()
        groups, owners, states = scene_scatterers(scene, t0_s, dt, with_velocity=with_velocity,
                                                  state_index=state_index, rcs_hold=rcs_hold)
        env = scene.environment if self.environment and scene.environment is not None else None
        env = None if env is not None and env.is_empty else env
        items: list[Paths] = []
        reflected: list[Paths] = []
        seen = []
        ref = dt.shape[1] // 2  # which paths exist: decided at the middle instant
        for sc in groups:
            p = point_scatterer_paths(
                sc.positions_m, sc.velocities_mps, sc.rcs_m2, tx, rx,
                wavelength_m=radar.wavelength_m, tx_power_w=radar.tx_power_w,
                antenna_gain=radar.antenna_gain_linear,
            )
            g = radar.pattern_gain(sc.positions_m - np.asarray(radar.position_m))  # (n_tx, n_times, n) or None
            if g is not None:  # two-way: sqrt(g_tx g_rx) = g in amplitude, the same direction both ways
                p = Paths(p.amplitude * np.repeat(g, radar.n_rx, axis=0), p.delay_s, p.doppler_hz)
            if env is not None:
                from .images import direct_visible, multipath_paths

                rcs = np.broadcast_to(sc.rcs_m2, sc.positions_m.shape[:-1])
                vis = direct_visible(scene, sc.positions_m[0, ref])
                p = Paths(p.amplitude * vis, p.delay_s, p.doppler_hz)  # a blocked direct path carries nothing
                mp, reached = multipath_paths(scene, sc.positions_m, sc.velocities_mps, rcs, ref)
                reflected.append(mp)
                seen.append(vis | reached)
            items.append(p)
        if env is None:
            return PathSet(Paths.concatenate(items, radar.n_channels, dt.shape[1]), owners, None, states)
        from .images import static_paths

        scat_seen = np.concatenate(seen) if seen else np.zeros(0, bool)
        visible = frozenset(i for i, sl in enumerate(owners) if scat_seen[sl].any())
        parts = items + reflected
        if include_static:
            st = static_paths(scene)
            parts.append(Paths(*(np.repeat(x, dt.shape[1], axis=1) for x in (st.amplitude, st.delay_s,
                                                                                st.doppler_hz))))
        return PathSet(Paths.concatenate(parts, radar.n_channels, dt.shape[1]), owners, visible, states)

    def static_paths(self, scene: Scene) -> Paths | None:
        """The environment's static paths (n_channels, 1, n), or None in free space.

        Parameters
        ----------
        scene : Scene

        Returns
        -------
        Paths or None
        """
        if not self.environment or scene.environment is None or scene.environment.is_empty:
            return None
        from .images import static_paths

        return static_paths(scene)

    def static_cube(self, scene: Scene) -> np.ndarray | None:
        """IF samples of the environment's static returns (image method: every specular
        return of up to two bounces, the rough surfaces' diffuse clutter), or None in free
        space.

        Parameters
        ----------
        scene : Scene
            The scene being rendered.

        Returns
        -------
        ndarray of complex, shape (n_channels, 1, n_samples), or None
        """
        if not self.environment or scene.environment is None or scene.environment.is_empty:
            return None
        from .images import static_cube

        return static_cube(scene)
