"""Labels of a rendered frame: per-target truth and RD boxes, from the targets' own
geometry (the analytic direct paths), whatever backend rendered the maps."""

from __future__ import annotations

import numpy as np
from scipy import constants

from .backend import AnalyticBackend, PathSet
from .boxes import BOX_COLUMNS, TARGET_COLUMNS, class_id
from .core.labels import rd_boxes
from .radar import MAINLOBE_HALF_WIDTH_BINS
from .scene import Scene
from .timing import label_mid_index, label_offsets_s

_ANALYTIC = AnalyticBackend()
_DIRECT = AnalyticBackend(environment=False)


def label_paths(scene: Scene, frame: int, *, environment: bool = True) -> PathSet:
    """Paths of every target at the label instants of ``frame`` (with the reference states
    at the middle chirp): what `frame_labels` needs (the targets' own direct paths come
    first, by ``owners``).

    Parameters
    ----------
    scene : Scene
    frame : int
        Frame index.
    environment : bool
        Also the environment's paths (image method), which rd-direct renders from when
        the analytic backend renders the frame; without, the direct paths only.

    Returns
    -------
    PathSet
        Paths at `label_offsets_s` after the frame start."""
    radar = scene.radar
    return (_ANALYTIC if environment else _DIRECT).paths(scene, frame * radar.frame_period_s, label_offsets_s(radar),
                                                         state_index=label_mid_index(radar), include_static=False)


def frame_labels(scene: Scene, *, frame: int, sequence: int = 0, paths: PathSet | None = None,
                 visible: frozenset[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per-target truth (range, radial velocity at the middle chirp n // 2) and RD boxes.

    A target exactly at the radar has range 0 and radial velocity 0 (no direction to
    project its velocity on).

    Boxes come from where each target's returns appear over the frame (paths at
    ``LABEL_INSTANTS`` instants from the first to the last chirp): the IF frequency of
    each path of channel 0 gives its range bin (this includes range-Doppler coupling
    and range migration), its Doppler its (unwrapped) velocity bin.

    Parameters
    ----------
    scene : Scene
    frame : int
        Frame index.
    sequence : int
        Sequence index written into the rows.
    paths : PathSet, optional
        What `label_paths` gives, if already computed.
    visible : frozenset of int, optional
        The targets that the rendering backend reached (None: all); the others keep
        their truth row but get no box (a fully shadowed target shows nowhere in the map).

    Returns
    -------
    targets : ndarray of float64, shape (n_targets, 6)
        Truth rows (`fmcw_sim.boxes.TARGET_COLUMNS`): range in m and radial velocity
        in m/s at the middle chirp.
    boxes : ndarray of int32, shape (n_boxes, 8)
        Box rows (`fmcw_sim.boxes.BOX_COLUMNS`); two rows for a target whose Doppler
        span wraps past +-v_max.
    """
    radar = scene.radar
    paths = paths if paths is not None else label_paths(scene, frame)
    p, owners, states = paths.paths, paths.owners, paths.states
    origin = np.asarray(radar.position_m)
    t_mid = frame * radar.frame_period_s + (radar.chirps_per_frame // 2) * radar.chirp_interval_s
    hw = MAINLOBE_HALF_WIDTH_BINS[radar.window]
    n_fft = radar.samples_per_chirp
    rows_t, rows_b = [], []
    for i, (target, sl) in enumerate(zip(scene.targets, owners)):
        cid = class_id(target.class_name)
        known = states.get(i)
        pos, vel = known if known is not None else target.reference_state(t_mid)
        d = pos - origin
        r = float(np.linalg.norm(d))
        vr = float(np.dot(d, vel) / r) if r > 0 else 0.0
        rows_t.append((sequence, frame, i, cid, r, vr))
        if visible is not None and i not in visible:
            continue
        tau = p.delay_s[0, :, sl]
        fd = p.doppler_hz[0, :, sl]
        nu = (radar.slope_hz_per_s * tau - fd) / radar.sample_rate_hz  # cycles / sample
        range_bin = nu * n_fft
        if radar.sampling == "real":
            range_bin = np.abs(range_bin)  # a real spectrum folds negative frequencies onto positive ones
            period, band_hz = None, radar.sample_rate_hz / 2  # IF band: f_s / 2
        else:
            period = n_fft  # a complex spectrum is circular: they wrap to the top bins
            band_hz = radar.sample_rate_hz  # IF band: f_s
        keep = radar.slope_hz_per_s * tau < band_hz
        v = -fd * constants.c / (2.0 * radar.carrier_frequency_hz)
        dop_bin = radar.chirps_per_frame // 2 + v / radar.velocity_resolution_mps
        for box in rd_boxes(range_bin[keep], dop_bin[keep], n_range=radar.range_bins,
                            n_doppler=radar.n_doppler, half_width_bins=hw,
                            range_period=period):
            rows_b.append((sequence, frame, i, cid, *box))
    targets = np.asarray(rows_t, dtype=np.float64).reshape(-1, len(TARGET_COLUMNS))
    boxes = np.asarray(rows_b, dtype=np.int32).reshape(-1, len(BOX_COLUMNS))
    return targets, boxes
