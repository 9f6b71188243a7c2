"""Rendering: scene -> paths (backend) -> IF cube -> RD maps and labels."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import constants

from .core.labels import rd_boxes
from .core.paths import Paths, point_scatterer_paths
from .core.processing import power_db
from .errors import ConfigError
from .radar import MAINLOBE_HALF_WIDTH_BINS, RadarConfig
from .scene import Scene
from .targets import CLASSES, PointTarget, Scatterers, point_batch_scatterers

#: columns of the per-frame target table (dataset ``targets``)
TARGET_COLUMNS = ("sequence", "frame", "target", "class_id", "range_m", "radial_velocity_mps")
#: columns of the boxes table (dataset ``boxes``), inclusive bin indices
BOX_COLUMNS = ("sequence", "frame", "target", "class_id", "doppler_lo", "doppler_hi", "range_lo", "range_hi")


def chirp_offsets_s(radar: RadarConfig) -> np.ndarray:
    """Start of each transmitter's chirps relative to the frame start.

    Returns
    -------
    ndarray, shape (n_tx, n_chirps)
        ``n * T_c + k * T_c / n_tx`` for chirp n of transmitter k (TDM).
    """
    n = np.arange(radar.chirps_per_frame) * radar.chirp_interval_s
    k = np.arange(radar.n_tx)[:, None] * (radar.chirp_interval_s / radar.n_tx)
    return n[None, :] + k  # (n_tx, n_chirps)


#: instants per frame at which labels are evaluated (first to last chirp, evenly)
LABEL_INSTANTS = 9


def label_chirps(radar: RadarConfig) -> np.ndarray:
    """Chirp indices at which label boxes are evaluated: about LABEL_INSTANTS from the
    first to the last chirp, always including the middle chirp ``n // 2`` (the
    reference of the ``rd-direct`` level, which reuses these paths)."""
    return _label_chirps(radar.chirps_per_frame).copy()


@lru_cache(maxsize=64)
def _label_chirps(n: int) -> np.ndarray:
    return np.unique(np.concatenate([np.linspace(0, n - 1, LABEL_INSTANTS).round(), [n // 2]])).astype(int)


def label_mid_index(radar: RadarConfig) -> int:
    """Position of the middle chirp ``n // 2`` (the labels' reference instant) in ``label_chirps``."""
    n = radar.chirps_per_frame
    return int(np.flatnonzero(_label_chirps(n) == n // 2)[0])


def label_offsets_s(radar: RadarConfig) -> np.ndarray:
    """Instants (relative to the frame start) at which label boxes are evaluated.

    Returns
    -------
    ndarray, shape (n_tx, len(label_chirps(radar)))
        Chirp starts of :func:`label_chirps`, per transmitter. The same for every
        fidelity level, so labels do not depend on the level.
    """
    return chirp_offsets_s(radar)[:, label_chirps(radar)]


def scene_scatterers(scene: Scene, t0_s: float, dt_s: np.ndarray, *, with_velocity: bool = True,
                     states: list | None = None, state_index: int = 0) -> tuple[list[Scatterers], list[slice]]:
    """Scatterers of every target at ``t0_s + dt_s`` (dt_s: (n_tx, n_times)).

    Point targets are evaluated together (one group), every other model per target.

    Returns
    -------
    groups : list of Scatterers
        Shapes (n_tx, n_times, n_group, 3); concatenated in order they give the
        scatterer index used by ``owners``.
    owners : list of slice
        The scatterer indices of each target, in scene order.
    states : see :meth:`AnalyticBackend.paths`.
    """
    radar = scene.radar
    points = [i for i, t in enumerate(scene.targets) if isinstance(t, PointTarget)]
    groups: list[tuple[list[int], Scatterers]] = []
    if points:
        groups.append((points, point_batch_scatterers([scene.targets[i] for i in points], t0_s, dt_s)))
    for i, t in enumerate(scene.targets):
        if not isinstance(t, PointTarget):
            groups.append(([i], t.scatterers(t0_s, dt_s, radar.position_m, with_velocity=with_velocity)))
    owners: list[slice] = [slice(0, 0)] * len(scene.targets)
    start = 0
    for members, sc in groups:
        per = sc.n // len(members)  # scatterers per member target
        for k, i in enumerate(members):
            owners[i] = slice(start + k * per, start + (k + 1) * per)
            if states is not None:
                states.append((i, scene.targets[i].reference_from(sc, k, per, state_index)))
        start += sc.n
    return [sc for _, sc in groups], owners


class AnalyticBackend:
    """Point scatterers in free space, direct paths from the radar equation.

    Capabilities: no environment (free space only); fidelity ``chirp``: positions
    exact at every chirp start (stop-and-hop), first-order Doppler within each chirp.
    """

    name = "analytic"
    fidelities = ("chirp",)
    supports_environment = False

    def paths(self, scene: Scene, t0_s: float, dt_s: np.ndarray | None = None, *,
              with_velocity: bool = True, states: list | None = None, state_index: int = 0
              ) -> tuple[Paths, list[slice]]:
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
        states : list, optional
            Filled with ``(target index, (position, velocity) or None)``: each
            target's label reference state at the instant ``dt_s[0, state_index]``,
            taken from the scatterers just evaluated where the model can.

        Returns
        -------
        paths : Paths, shapes (n_channels, n_times, n_paths)
        owners : list of slice
            The path indices belonging to each target, in scene order.
        """
        radar = scene.radar
        dt = chirp_offsets_s(radar) if dt_s is None else dt_s
        tx, rx = radar.antenna_positions_m()
        groups, owners = scene_scatterers(scene, t0_s, dt, with_velocity=with_velocity, states=states,
                                          state_index=state_index)
        items: list[Paths] = []
        for sc in groups:
            items.append(point_scatterer_paths(
                sc.positions_m, sc.velocities_mps, sc.rcs_m2, tx, rx,
                wavelength_m=radar.wavelength_m, tx_power_w=radar.tx_power_w,
                antenna_gain=radar.antenna_gain_linear,
            ))
        return Paths.concatenate(items, radar.n_channels, dt.shape[1]), owners


#: backend names: ``analytic`` (free space, every fidelity level) and ``raytrace``
#: (Sionna RT, :class:`fmcw_sim._src.raytrace.backend.RaytraceBackend`, made by
#: :func:`backend_for` for ``fidelity: raytrace``)
ALL_BACKENDS = ("analytic", "raytrace")


def backend_for(scene: Scene):
    """The backend a scene needs: the ray tracer only for ``fidelity: raytrace`` (Sionna RT
    is imported then, and never for a free-space scene at an analytic level)."""
    if scene.fidelity == "raytrace":
        from .raytrace.backend import RaytraceBackend

        return RaytraceBackend(scene.raytrace.device)
    return AnalyticBackend()


@dataclass(frozen=True)
class Frame:
    """One rendered frame.

    Attributes
    ----------
    rd_db, rd_clean_db : ndarray, shape (n_doppler, range_bins), float32
        Noisy and noise-free RD maps (dBm).
    adc : ndarray or None, shape (n_channels, n_chirps, n_samples), complex64
        Noisy IF cube, when asked for.
    targets : ndarray, shape (n_targets, len(TARGET_COLUMNS)), float64
    boxes : ndarray, shape (n_boxes, len(BOX_COLUMNS)), int32
    """

    rd_db: np.ndarray
    rd_clean_db: np.ndarray
    adc: np.ndarray | None
    targets: np.ndarray
    boxes: np.ndarray


def frame_rng(seed: int, sequence: int, frame: int) -> np.random.Generator:
    """Independent, reproducible noise stream per (seed, sequence, frame) (SFC64: the
    fastest of numpy's generators for the millions of normals a frame draws)."""
    return np.random.Generator(np.random.SFC64(np.random.SeedSequence([seed, sequence, frame])))


def render_cubes(scene: Scene, frame: int, *, sequence: int = 0, backend=None, level: str = "chirp"):
    """IF cubes of one frame at a cube level (``frame``, ``chirp`` or ``sample``).

    Returns
    -------
    clean, noisy : ndarray, shape (n_channels, n_chirps, n_samples)
        ``noisy is clean`` when the scene has no noise.
    """
    from .fidelity import frame_cubes

    clean, noise = frame_cubes(scene, frame, level, sequence=sequence, backend=backend)
    return clean, (clean if noise is None else clean + noise)


def render_frame(scene: Scene, frame: int, *, sequence: int = 0, with_adc: bool = False, backend=None,
                 level: str | None = None) -> Frame:
    """Render frame ``frame`` of a scene (frames are independent: any order, any subset).

    Parameters
    ----------
    level : str, optional
        Fidelity level (``rd-direct``, ``frame``, ``chirp``, ``sample``); default the
        scene's, with ``auto`` resolved by prediction (resolve once and pass it when
        rendering many frames).
    with_adc : bool
        Also return the noisy IF cube (not available at ``rd-direct``, which makes none).
    """
    from .fidelity import frame_signals, resolve_level

    level = level or resolve_level(scene)[0]
    if with_adc and level == "rd-direct":
        raise ConfigError("fidelity", "rd-direct renders maps without an IF cube; for --adc use frame, chirp or sample")
    backend = backend or backend_for(scene)
    radar = scene.radar
    states: list = []
    labeller = getattr(backend, "label_backend", backend)
    labelled = labeller.paths(scene, frame * radar.frame_period_s, label_offsets_s(radar), states=states,
                             state_index=label_mid_index(radar))
    sig = frame_signals(scene, frame, level, sequence=sequence, backend=backend,
                        label_paths=labelled[0] if labeller is backend else None)
    rd_clean = power_db(sig.spec_clean)  # (n_doppler, range_bins)
    rd = power_db(sig.spec_noisy) if sig.spec_noisy is not sig.spec_clean else rd_clean
    targets, boxes = frame_labels(scene, frame=frame, sequence=sequence, backend=labeller, paths=labelled,
                                  states=dict(states))
    visible = getattr(backend, "last_visible", None)  # the ray tracer: drop boxes of fully shadowed targets
    if visible is not None:
        boxes = boxes[np.isin(boxes[:, 2], sorted(visible))]
    adc = sig.cube_noisy.astype(np.complex64) if with_adc else None
    return Frame(rd.astype(np.float32), rd_clean.astype(np.float32), adc, targets, boxes)


def frame_labels(scene: Scene, *, frame: int, sequence: int = 0, backend=None,
                 paths: tuple[Paths, list[slice]] | None = None, states: dict | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Per-target truth (range, radial velocity at the middle chirp n // 2) and RD boxes.

    Boxes come from where each target's returns appear over the frame (paths at
    ``LABEL_INSTANTS`` instants from the first to the last chirp): the IF frequency of
    each path of channel 0 gives its range bin (this includes range-Doppler coupling
    and range migration), its Doppler its (unwrapped) velocity bin. ``paths`` and
    ``states`` (target index -> reference position and velocity at mid-frame, or
    None) pass what :meth:`AnalyticBackend.paths` already computed.
    """
    radar = scene.radar
    backend = getattr(backend, "label_backend", backend) or AnalyticBackend()
    t0_s = frame * radar.frame_period_s
    paths, owners = paths or backend.paths(scene, t0_s, label_offsets_s(radar))
    origin = np.asarray(radar.position_m)
    t_mid = t0_s + (radar.chirps_per_frame // 2) * radar.chirp_interval_s  # the middle chirp
    hw = MAINLOBE_HALF_WIDTH_BINS[radar.window]
    n_fft = radar.samples_per_chirp
    rows_t, rows_b = [], []
    for i, (target, sl) in enumerate(zip(scene.targets, owners)):
        cid = CLASSES.index(target.class_name)
        known = (states or {}).get(i)
        p, v = known if known is not None else target.reference_state(t_mid)
        d = p - origin
        r = float(np.linalg.norm(d))
        vr = float(np.dot(d, v) / r) if r > 0 else 0.0
        rows_t.append((sequence, frame, i, cid, r, vr))
        tau = paths.delay_s[0, :, sl]
        fd = paths.doppler_hz[0, :, sl]
        nu = (radar.slope_hz_per_s * tau - fd) / radar.sample_rate_hz  # cycles / sample
        range_bin = nu * n_fft
        if radar.sampling == "real":
            range_bin = np.abs(range_bin)  # a real spectrum folds negative frequencies
        else:
            range_bin = np.mod(range_bin, n_fft)  # a complex spectrum wraps them
        keep = radar.slope_hz_per_s * tau < (radar.sample_rate_hz / (2 if radar.sampling == "real" else 1))
        vel = -fd * constants.c / (2.0 * radar.carrier_frequency_hz)
        dop_bin = radar.chirps_per_frame // 2 + vel / radar.velocity_resolution_mps
        for box in rd_boxes(range_bin[keep], dop_bin[keep], n_range=radar.range_bins,
                            n_doppler=radar.n_doppler, half_width_bins=hw):
            rows_b.append((sequence, frame, i, cid, *box))
    targets = np.asarray(rows_t, dtype=np.float64).reshape(-1, len(TARGET_COLUMNS))
    boxes = np.asarray(rows_b, dtype=np.int32).reshape(-1, len(BOX_COLUMNS))
    return targets, boxes
