"""Rendering: scene -> paths (backend) -> IF cube or spectrum (fidelity level) -> RD maps
and labels. The orchestration only; it imports downwards (backends, levels, labels).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .backend import AnalyticBackend, Backend
from .core.processing import power_db
from .errors import ConfigError
from .fidelity import frame_cubes, frame_signals
from .labelling import frame_labels, label_paths
from .noise import add_map_noise, empty_maps
from .resolution import backend_for, resolve
from .scene import Scene, empty_maps_path
from .timing import noise_map_rng

__all__ = ["Frame", "backend_for", "render_cubes", "render_frame"]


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


def render_cubes(scene: Scene, frame: int, *, sequence: int = 0, backend: Backend | None = None,
                 level: str = "chirp"):
    """IF cubes of one frame at a cube level (``frame``, ``chirp`` or ``sample``).

    Parameters
    ----------
    scene : Scene
    frame : int
        Frame index.
    sequence : int
        Sequence index (seeds the noise with ``scene.seed`` and ``frame``).
    backend : Backend, optional
        Default `backend_for` the scene.
    level : str
        ``"frame"``, ``"chirp"`` or ``"sample"`` (``rd-direct`` makes no cube).

    Returns
    -------
    clean, noisy : ndarray, shape (n_channels, n_chirps, n_samples)
        ``noisy is clean`` when the scene has no noise.
    """
    clean, noise, _ = frame_cubes(scene, frame, level, sequence=sequence, backend=backend or backend_for(scene))
    return clean, (clean if noise is None else clean + noise)


def render_frame(scene: Scene, frame: int, *, sequence: int = 0, with_adc: bool = False,
                 backend: Backend | None = None, level: str | None = None) -> Frame:
    """Render frame ``frame`` of a scene (frames are independent: any order, any subset).

    Parameters
    ----------
    scene : Scene
        The scene (`load_scene`, `scene_from_dict`).
    frame : int
        Frame index, 0 <= frame < ``scene.frames``; its start time is
        ``frame / radar.frame_rate_hz`` s.
    sequence : int
        Sequence index of a randomised dataset: the thermal noise is seeded by
        (``scene.seed``, sequence, frame), so a frame renders the same alone or in a run.
    backend : Backend, optional
        Default `backend_for` (make one and pass it when rendering many frames:
        the ray tracer keeps its compiled scene).
    level : str, optional
        Fidelity level (``rd-direct``, ``frame``, ``chirp``, ``sample``); default the
        scene's, with ``auto`` resolved by prediction (resolve once and pass it when
        rendering many frames).
    with_adc : bool
        Also return the noisy IF cube (not available at ``rd-direct``, which makes none).

    Returns
    -------
    Frame
        ``rd_db`` and ``rd_clean_db`` (n_doppler, range_bins) float32 in dBm (Doppler
        fftshifted: row ``n_doppler // 2`` is zero velocity), ``adc`` or None, the truth
        rows ``targets`` and the label boxes ``boxes``.

    Raises
    ------
    ConfigError
        ``with_adc`` at ``rd-direct`` or with ``noise.empty_maps`` (which adds noise to
        maps, not to cubes).

    Examples
    --------
    A point target 8 m out, approaching at 2 m/s, at the fastest level:

    >>> import numpy as np
    >>> import fmcw_sim as fs
    >>> scene = fs.scene_from_dict({
    ...     "radar": {"preset": "tef810x-paper"}, "frames": 1, "fidelity": "rd-direct",
    ...     "targets": [{"type": "point", "position_m": [8.0, 0.0, 1.0],
    ...                  "velocity_mps": [-2.0, 0.0, 0.0], "rcs_dbsm": 10.0}]})
    >>> frame = fs.render_frame(scene, 0)
    >>> frame.rd_db.shape                          # (n_doppler, range_bins)
    (128, 128)
    >>> d, r = np.unravel_index(np.argmax(frame.rd_clean_db), frame.rd_clean_db.shape)
    >>> print(f"{scene.radar.range_axis_m[r]:.1f} m, {scene.radar.velocity_axis_mps[d]:.1f} m/s")
    8.0 m, -2.0 m/s
    >>> frame.boxes                                # sequence, frame, target, class, Doppler and range bins
    array([[ 0,  0,  0,  0, 43, 46, 78, 81]], dtype=int32)
    """
    level = level or resolve(scene).level
    if with_adc and scene.noise.empty_maps is not None:
        raise ConfigError("noise.empty_maps", "adds noise to maps, not to IF cubes: store cubes with thermal noise, "
                          "or no cubes")
    if with_adc and level == "rd-direct":
        raise ConfigError("fidelity", "rd-direct renders maps without an IF cube; to store IF cubes use frame, "
                          "chirp or sample")
    backend = backend or backend_for(scene)
    # the analytic backend's label paths are rd-direct's paths too (the environment's
    # included); at the cube levels the labels need the targets' direct paths only
    analytic = isinstance(backend, AnalyticBackend) and level == "rd-direct"
    labelled = label_paths(scene, frame, environment=analytic and backend.environment)
    sig = frame_signals(scene, frame, level, sequence=sequence, backend=backend,
                        label_paths=labelled if analytic else None)
    rd_clean = power_db(sig.spec_clean)  # (n_doppler, range_bins)
    rd = power_db(sig.spec_noisy) if sig.spec_noisy is not sig.spec_clean else rd_clean
    if scene.noise.empty_maps is not None:  # the paper's noise step: measured empty maps, in power
        radar = scene.radar
        em = empty_maps(str(empty_maps_path(scene)), (radar.n_doppler, radar.range_bins),
                        scene.noise.empty_maps_offset_db)
        rd = add_map_noise(rd_clean, em.draw(noise_map_rng(scene.seed, sequence, frame),
                                             mode=scene.noise.empty_maps_draw))
    targets, boxes = frame_labels(scene, frame=frame, sequence=sequence, paths=labelled, visible=sig.visible)
    adc = sig.cube_noisy.astype(np.complex64) if with_adc else None
    return Frame(rd.astype(np.float32), rd_clean.astype(np.float32), adc, targets, boxes)
