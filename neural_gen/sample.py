"""The Generator-Predictor system (the paper's Fig. 1): box maps -> generator -> predictor
-> noise step, written as a dataset in the project's format (``source: neural``).

* Box maps: drawn like the paper's (0-2 objects per sequence; each a pedestrian or a
  cyclist, towards or away from the radar with equal odds; its box's Doppler and range
  extents drawn from the training data's boxes of that class, stored in the
  checkpoint; its place uniform over the half of the map of its direction), or taken
  from a dataset's first frame of each sequence (``boxes=PATH``).
* The boxes of every frame: the first frame's, moved in range by the radial velocity
  at the box's Doppler centre times the frame period (an object moves at its Doppler
  velocity; the truth rows hold the box centre's range and velocity), or a dataset's
  own boxes of frames t .. t+4.
* ``paper`` architecture: the generator makes the clean frame t from its box map; the
  predictor maps it (in [0, 1]) to five frames, the current one and the next four, as
  in the paper. ``frames``: the generator makes every frame from its own box map.
  ``sequence``: one generator makes the five frames from the five box maps
  (`neural_gen.train`).
* Labels: every frame carries its boxes.
* Noise (the paper's step, `pixel_noise`): every pixel from a randomly chosen one
  of N empty maps, added in power. Where the maps come from (`noise_groups`):

  - ``simulated``: N = 50 empty frames rendered with ``fmcw_sim`` at the
    checkpoint's radar (thermal noise, no target);
  - ``PATH``: the maps of a dataset of empty maps (measured or simulated, in the
    checkpoint's power unit);
  - ``object-free:PATH``: the noisy maps of a labelled set (a measured import), each
    bin drawn only from the maps where it lies outside every box (dilated by 2
    bins): the set's own noise where it has no empty maps;
  - ``scene:PATH``: ``object-free:PATH`` whose clean maps keep the set's clean
    background: a labelled set with clean maps (for a measured set, its denoised
    targets: `neural_gen.denoiser.denoise_dataset`, ``neural-gen denoise``), each bin
    of a frame drawn from one of its maps where it is object-free, the noisy bin into
    the noisy map and the clean bin of the same map into the clean map. The static
    scene (walls, cars, ground) is then in both, as it is in the set's own pairs: a
    detector trained on maps whose noise holds a street and whose clean maps do not
    learns to remove the objects with the street;
  - ``front-ends:CONFIG``: a dataset config's scene without its moving objects,
    rendered for ``noise_draws`` drawn front ends (and places, when the config draws
    them) of ``EMPTY_FRAMES_PER_DRAW`` frames each: each generated sequence takes its
    noise from one draw, so that a neural set spans noise regimes as a simulated
    one does. As with ``scene:``, the draw's clean maps go into the clean maps (the
    same bin of the same frame as the noisy one): a drawn street's static returns are
    in both maps; a free-space draw's clean maps are empty, so nothing is added there.

  ``noise_per="sequence"`` makes a ``PATH``, ``object-free:PATH`` or ``scene:PATH`` source draw each
  generated sequence's noise from one of its sequences (in turn) instead of pooling
  every map (``"set"``, the paper's).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch
from fmcw_sim.boxes import CLASSES, Box, Truth, class_id
from fmcw_sim.dataset import DatasetAttrs, DatasetError, DatasetWriter, open_dataset
from fmcw_sim.db import MAP_FLOOR_DB, DynamicRange

import fmcw_sim as fs

from . import __version__
from .checkpoint import CheckpointError, chain_totals, load_config, load_weights
from .conditioning import CLASS_CHANNELS, box_directions, box_map
from .networks import Generator, Predictor
from .train import architecture_of, build_networks, pick_device

N_EMPTY_MAPS = 50
"""Empty maps the paper draws its noise pixels from."""
EMPTY_FRAMES_PER_DRAW = 10
"""Empty frames rendered per drawn front end (``noise="front-ends:CONFIG"``)."""
NOISE_DRAWS = 32
"""Front ends drawn for ``noise="front-ends:CONFIG"`` (default of ``noise_draws``)."""
NOISE_PER = ("set", "sequence")
"""How a noise dataset's maps are grouped: pooled (``set``, the paper's) or one group per sequence."""


class SampleError(ValueError):
    """Bad input to ``neural-gen sample``."""


class NoiseGroup(NamedTuple):
    """The maps one generated sequence's noise step draws from (`noise_groups`)."""

    #: (N, D, R) maps in dB: each noisy bin adds one of them, in power
    maps: np.ndarray
    #: (N, D, R) bool, where each map may give its bin (None: every bin of every map)
    free: np.ndarray | None = None
    #: (N, D, R) clean maps in dB of the same frames (``scene:``), whose bin of the map
    #: drawn goes into the clean map; None: the clean map is the generator's alone
    background: np.ndarray | None = None


pixel_noise = fs.pixel_noise
"""The paper's noise step, shared with the simulator's ``noise: {empty_maps: ...}``."""


def simulated_empty_maps(radar, n: int = N_EMPTY_MAPS, seed: int = 0) -> np.ndarray:
    """``n`` noisy maps of an empty scene at ``radar`` (dBm), rendered by fmcw_sim.

    Parameters
    ----------
    radar : fmcw_sim.RadarConfig
        The checkpoint's radar.
    n : int
        Maps to render (the paper draws from 50).
    seed : int
        Seeds the thermal noise.

    Returns
    -------
    ndarray of float32, shape (n, D, R)
        Thermal-noise maps in dBm, at ``rd-direct``.
    """
    scene = fs.scene_from_dict({"radar": radar.model_dump(mode="json"), "frames": n, "seed": seed, "targets": [],
                                "fidelity": "rd-direct", "noise": {"thermal": True}})
    return np.stack([fs.render_frame(scene, f).rd_db for f in range(n)]).astype(np.float32)


def dataset_empty_maps(path: str | Path, map_shape, power_unit: str) -> np.ndarray:
    """Every map of a dataset of empty scenes, the noise step's source.

    Parameters
    ----------
    path : str or Path
        A dataset in the project's format (measured or simulated empty maps).
    map_shape : (int, int)
        The checkpoint's map shape (D, R); the dataset's must match.
    power_unit : str
        The checkpoint's power unit (a name of `fmcw_sim.db.POWER_UNITS`); the dataset's must match.

    Returns
    -------
    ndarray, shape (S * F, D, R)
        The noisy maps in dB, sequence by sequence.

    Raises
    ------
    SampleError
        The file is not a dataset, or its map shape or power unit differ.
    """
    try:
        r = open_dataset(path)
    except DatasetError as exc:
        raise SampleError(f"noise: {exc}") from None
    if r.map_shape != tuple(map_shape):
        raise SampleError(f"noise: {Path(path).name} holds {r.map_shape} maps, the checkpoint makes {tuple(map_shape)}")
    if r.attrs.power_unit != power_unit:
        raise SampleError(f"noise: {Path(path).name} is in {r.attrs.power_unit!r}, the checkpoint's maps in "
                          f"{power_unit!r}")
    return np.stack([np.asarray(r.rd_db[s, f]) for s in range(r.n_sequences) for f in range(r.n_frames)])


def _open_labelled(path, map_shape, power_unit, what: str):
    try:
        r = open_dataset(path)
    except DatasetError as exc:
        raise SampleError(f"{what}: {exc}") from None
    if r.map_shape != tuple(map_shape):
        raise SampleError(f"{what}: {Path(path).name} holds {r.map_shape} maps, the checkpoint makes "
                          f"{tuple(map_shape)}")
    if r.attrs.power_unit != power_unit:
        raise SampleError(f"{what}: {Path(path).name} is in {r.attrs.power_unit!r}, the checkpoint's maps in "
                          f"{power_unit!r}")
    return r


def object_free_maps(path: str | Path, map_shape, power_unit: str, dilate: int = 2) -> list[tuple]:
    """The noisy maps of a labelled dataset, per sequence, with the bins that lie outside
    every box of their frame (dilated by ``dilate`` bins): noise where a set has no
    empty maps. Only the noisy maps and boxes are read.

    Parameters
    ----------
    path : str or Path
        A dataset with boxes in the checkpoint's map shape and power unit.
    map_shape : (int, int)
    power_unit : str
    dilate : int
        Bins added around each box on every side.

    Returns
    -------
    list of (maps, free)
        Per sequence: maps (F, D, R) in dB and ``free`` (F, D, R) bool.

    Raises
    ------
    SampleError
        The set cannot be read, does not fit, or has no object-free bin.
    """
    r = _open_labelled(path, map_shape, power_unit, "noise")
    return [(g.maps, g.free) for g in _object_free_groups(r, path, dilate, clean=False)]


def _object_free_groups(r, path, dilate: int, *, clean: bool) -> list[NoiseGroup]:
    """Per sequence of the open labelled set ``r``: its noisy maps, the bins outside every
    box of their frame (dilated by ``dilate``) and, with ``clean``, its clean maps."""
    from .metrics import dilated_mask

    out = []
    for s in range(r.n_sequences):
        maps = np.asarray(r.rd_db[s], np.float32)
        free = np.stack([~dilated_mask(r.frame_boxes(s, f), maps.shape[1:], dilate) for f in range(r.n_frames)])
        out.append(NoiseGroup(maps, free, np.asarray(r.rd_clean_db[s], np.float32) if clean else None))
    if not any(g.free.any() for g in out):
        raise SampleError(f"noise: {Path(path).name} has no bin outside its boxes to draw noise from")
    return out


def scene_maps(path: str | Path, map_shape, power_unit: str, dilate: int = 2) -> list[NoiseGroup]:
    """`object_free_maps` with each sequence's clean maps beside its noisy ones: the
    ``scene:`` noise step's groups.

    Parameters
    ----------
    path : str or Path
        A labelled dataset with clean maps (for a measured set, its denoised targets).
    map_shape : (int, int)
    power_unit : str
    dilate : int
        Bins added around each box on every side.

    Returns
    -------
    list of NoiseGroup
        Per sequence: its noisy maps, object-free bins and clean maps.

    Raises
    ------
    SampleError
        The set cannot be read, does not fit, has no clean maps or no object-free bin.
    """
    r = _open_labelled(path, map_shape, power_unit, "noise")
    if r.rd_clean_db is None:
        raise SampleError(f"noise: scene:{Path(path).name} holds no clean maps; a measured set's are its denoised "
                          "targets (neural-gen denoise --denoiser DENOISER --data SET.h5 -o SET.denoised.h5)")
    return _object_free_groups(r, path, dilate, clean=True)


def front_end_empty_maps(config: str | Path, map_shape, power_unit: str, *, draws: int = NOISE_DRAWS,
                         frames: int = EMPTY_FRAMES_PER_DRAW, seed: int = 0) -> list[NoiseGroup]:
    """Empty maps of ``draws`` front ends (and places) drawn from a dataset config: its
    scene rendered without moving objects, ``frames`` frames per draw, noisy and clean.

    Parameters
    ----------
    config : str or Path
        A dataset config (YAML) whose radar makes the checkpoint's maps, with its
        ``front_end`` (and ``environment``) distributions.
    map_shape : (int, int)
    power_unit : str
    draws : int
        Front ends drawn (the rendered sequences).
    frames : int
        Frames per draw.
    seed : int
        The rendering seed (the config's own is replaced).

    Returns
    -------
    list of NoiseGroup
        One group per draw: its noisy maps (frames, D, R) in dB and, as ``background``,
        their clean twins (the static scene; empty in free space).

    Raises
    ------
    SampleError
        The config cannot be read, or its maps do not fit the checkpoint.
    """
    import tempfile

    try:
        cfg = fs.load_dataset_config(config).model_dump(mode="json")
    except (OSError, ValueError) as exc:
        raise SampleError(f"noise: front-ends:{config}: {str(exc).splitlines()[0]}") from None
    cfg.pop("base_dir", None)
    cfg.update(objects={"min": 0, "max": 0}, n_sequences=int(draws), frames=int(frames), seed=int(seed))
    base = Path(config).resolve().parent
    with tempfile.TemporaryDirectory() as tmp:
        try:
            dc = fs.dataset_config_from_dict(cfg, base_dir=base)
        except ValueError as exc:
            raise SampleError(f"noise: front-ends:{config}: {str(exc).splitlines()[0]}") from None
        path = fs.render_dataset_to_file(dc, Path(tmp) / "empty.h5")
        r = _open_labelled(path, map_shape, power_unit, "noise")
        return [NoiseGroup(np.asarray(r.rd_db[s], np.float32), None, np.asarray(r.rd_clean_db[s], np.float32))
                for s in range(r.n_sequences)]


def masked_pixel_noise(maps: np.ndarray, free: np.ndarray | None, rng: np.random.Generator) -> np.ndarray:
    """`pixel_noise` restricted, bin by bin, to the maps where the bin is free: each
    bin from a random one of the maps whose ``free`` holds there (from any map where
    none does).

    Parameters
    ----------
    maps : ndarray, shape (N, D, R)
    free : ndarray of bool, shape (N, D, R), or None (every bin of every map)
    rng : numpy.random.Generator

    Returns
    -------
    ndarray of float32, shape (D, R)
    """
    if free is None:
        return pixel_noise(maps, rng)
    return _take(maps, masked_pick(free, rng))


def masked_pick(free: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """For every bin, the index of a random one of the maps whose ``free`` holds there (of
    any map where none does): the draw of `masked_pixel_noise`.

    Parameters
    ----------
    free : ndarray of bool, shape (N, D, R)
    rng : numpy.random.Generator

    Returns
    -------
    ndarray of int, shape (D, R)
    """
    free = np.asarray(free, bool)
    count = free.sum(0)
    free = np.where(count > 0, free, True)  # a bin busy in every map: any map
    count = free.sum(0)
    rank = np.minimum((rng.random(count.shape) * count).astype(np.int64), count - 1)
    return np.argmax(np.cumsum(free, axis=0) > rank[None], axis=0)


def _take(maps: np.ndarray, pick: np.ndarray) -> np.ndarray:
    """Bin (d, r) of map ``pick[d, r]``: (N, D, R), (D, R) -> (D, R) float32."""
    return np.take_along_axis(maps, pick[None], axis=0)[0].astype(np.float32)


def noisy_and_clean(clean_db: np.ndarray, group: NoiseGroup, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    """The noise step on one generated clean frame: its noisy map and the clean map
    written beside it (the generator's, or with ``group``'s background of the same bins).

    Parameters
    ----------
    clean_db : ndarray, shape (D, R)
        The generator's clean frame in dB.
    group : NoiseGroup
    rng : numpy.random.Generator

    Returns
    -------
    noisy, clean : ndarray of float32, shape (D, R)
    """
    if group.background is None:
        return fs.add_map_noise(clean_db, masked_pixel_noise(group.maps, group.free, rng)), clean_db
    # the draw of pixel_noise (free is None) or of masked_pixel_noise: the same stream
    pick = (rng.integers(group.maps.shape[0], size=group.maps.shape[1:]) if group.free is None
            else masked_pick(group.free, rng))
    return (fs.add_map_noise(clean_db, _take(group.maps, pick)),
            fs.add_map_noise(clean_db, _take(group.background, pick)))


def noise_groups(noise: str, radar, map_shape, power_unit: str, *, noise_per: str = "set",
                 draws: int = NOISE_DRAWS, seed: int = 0) -> list[NoiseGroup]:
    """The maps the noise step draws from, in groups: a generated sequence takes its
    pixels from one group (module docstring).

    Parameters
    ----------
    noise : str
        ``simulated``, a dataset path, ``object-free:PATH``, ``scene:PATH`` or
        ``front-ends:CONFIG``.
    radar : fmcw_sim.RadarConfig
        The checkpoint's radar (for ``simulated``).
    map_shape : (int, int)
    power_unit : str
    noise_per : {"set", "sequence"}
        Pool a dataset's maps into one group, or one group per sequence.
    draws : int
        Front ends drawn for ``front-ends:``.
    seed : int

    Returns
    -------
    list of NoiseGroup

    Raises
    ------
    SampleError
        An unknown ``noise_per``, or a noise source that cannot be read or does not fit.
    """
    if noise_per not in NOISE_PER:
        raise SampleError(f"noise_per must be one of {', '.join(NOISE_PER)}, got {noise_per!r}")
    if noise == "simulated":
        return [NoiseGroup(simulated_empty_maps(radar, seed=seed))]
    if noise.startswith("front-ends:"):
        if isinstance(draws, bool) or not isinstance(draws, int) or draws < 1:
            raise SampleError(f"noise_draws must be an integer >= 1, got {draws!r}")
        return front_end_empty_maps(noise.split(":", 1)[1], map_shape, power_unit, draws=draws, seed=seed)
    for kind in ("object-free:", "scene:"):
        if noise.startswith(kind):
            path = noise.split(":", 1)[1]
            groups = ([NoiseGroup(m, f) for m, f in object_free_maps(path, map_shape, power_unit)]
                      if kind == "object-free:" else scene_maps(path, map_shape, power_unit))
            if noise_per == "set":
                bg = None if groups[0].background is None else np.concatenate([g.background for g in groups])
                return [NoiseGroup(np.concatenate([g.maps for g in groups]),
                                   np.concatenate([g.free for g in groups]), bg)]
            return [g for g in groups if g.free.any()]
    if noise_per == "set":
        return [NoiseGroup(dataset_empty_maps(noise, map_shape, power_unit))]
    r = _open_labelled(noise, map_shape, power_unit, "noise")
    return [NoiseGroup(np.asarray(r.rd_db[s], np.float32)) for s in range(r.n_sequences)]


def _noise_name(noise: str) -> str:
    """``noise`` as the dataset records it: file names without their folders."""
    kind, _, path = noise.partition(":")
    if noise == "simulated":
        return noise
    if kind in ("object-free", "scene", "front-ends") and path:
        return f"{kind}:{Path(path).name}"
    return Path(noise).name


@dataclass(frozen=True)
class System:
    """A checkpoint's generator and predictor, ready to run, with what they need."""

    config: dict
    generator: Generator
    predictor: Predictor | None  # None: the sequence architecture
    dynamic_range: DynamicRange
    classes: tuple[str, ...]
    device: torch.device

    @property
    def map_shape(self) -> tuple[int, int]:
        """Shape (D, R) in bins of the maps the checkpoint makes."""
        return tuple(self.config["map_shape"])

    @property
    def frames(self) -> int:
        """Frames of a sequence the system makes (t .. t + frames - 1)."""
        return int(self.config["frames_out"])

    @property
    def architecture(self) -> str:
        """``paper`` (generator -> predictor) or ``sequence`` (one generator of every frame)."""
        return architecture_of(self.config)


def load_system(checkpoint: str | Path, device: str = "auto") -> System:
    """Load a checkpoint's generator and predictor (safetensors) in eval mode.

    Parameters
    ----------
    checkpoint : str or Path
        A checkpoint folder.
    device : str
        ``"auto"``, ``"cpu"`` or a CUDA device.

    Returns
    -------
    System

    Raises
    ------
    CheckpointError
        The checkpoint cannot be read or does not fit its configuration.
    """
    config = load_config(checkpoint)
    n_d, _ = config["map_shape"]
    dev = pick_device(device)
    G, _, P = build_networks(config, n_d)
    load_weights(checkpoint, "generator", G)
    G.to(dev).eval()
    if P is not None:
        load_weights(checkpoint, "predictor", P)
        P.to(dev).eval()
    return System(config, G, P, DynamicRange(**config["dynamic_range"]), tuple(config.get("classes", CLASSES)), dev)


def _per_frame(system: System, boxes, directions) -> tuple[list, list]:
    """Each frame's box rows and directions of one sequence: as given (a list per frame),
    or the first frame's moved by their Doppler velocities (`moved_boxes`)."""
    if isinstance(boxes, (list, tuple)):
        if len(boxes) < system.frames or len(directions) < system.frames:
            raise SampleError(f"boxes: {len(boxes)} frames of boxes given, the checkpoint makes {system.frames}")
        return list(boxes[:system.frames]), list(directions[:system.frames])
    radar = fs.radar_from_dict(system.config["radar"])
    out_b, out_d = [], []
    for f in range(system.frames):
        b, _, kept = moved_boxes(np.asarray(boxes).reshape(-1, 8), f, radar, system.map_shape[1])
        out_b.append(b)
        out_d.append(np.asarray(directions, np.float32)[kept])
    return out_b, out_d


def clean_frames(system: System, boxes, directions) -> np.ndarray:
    """The system's clean frames (len(boxes), frames_out, D, R) in dB for box rows and
    their directions: box maps -> generator -> predictor (in [0, 1]) for the ``paper``
    architecture, box maps of every frame -> generator for ``sequence``.

    Bins below the first 8-bit step of the checkpoint's dynamic range (u < 1/255) are
    below that range: they hold no power the networks can state, and read
    ``MAP_FLOOR_DB`` like the simulator's empty bins (not the range's floor, which a
    metric with a lower floor would count as power everywhere).

    Parameters
    ----------
    system : System
        From `load_system`.
    boxes : sequence, one item per sequence
        Each the box rows (k, 8) of frame t (for ``sequence``, moved to the next
        frames by `moved_boxes`), or a list of ``frames_out`` such arrays, one per
        frame (the ``paper`` architecture uses frame t's).
    directions : sequence, one item per sequence
        +1 (away) or -1 (approaching) per box, as ``boxes``: an array, or a list of
        one per frame.

    Returns
    -------
    ndarray of float32, shape (len(boxes), frames_out, D, R)
        Clean frames in dB of the checkpoint's power unit.
    """
    conditioning = system.config["conditioning"]

    def one(b, d):
        return box_map(np.asarray(b).reshape(-1, 8), system.map_shape, conditioning, directions=np.asarray(d),
                       classes=system.classes)

    if system.architecture == "frames":  # the generator on every frame's own box map
        cond = np.stack([one(b, d) for bs, ds in zip(boxes, directions) for b, d in zip(*_per_frame(system, bs, ds))])
        with torch.no_grad():
            g = system.generator(torch.from_numpy(cond).to(system.device))
        seq = ((g + 1) / 2).reshape(len(boxes), system.frames, *system.map_shape).cpu().numpy()
        out = system.dynamic_range.from_unit(seq)
        out[seq < 1.0 / 255.0] = MAP_FLOOR_DB
        return out
    if system.predictor is None:
        cond = np.stack([np.concatenate([one(b, d) for b, d in zip(*_per_frame(system, bs, ds))])
                         for bs, ds in zip(boxes, directions)])
    else:
        cond = np.stack([one(b[0], d[0]) if isinstance(b, (list, tuple)) else one(b, d)
                         for b, d in zip(boxes, directions)])
    with torch.no_grad():
        g = system.generator(torch.from_numpy(cond).to(system.device))
        seq = ((g + 1) / 2 if system.predictor is None else system.predictor((g + 1) / 2)).cpu().numpy()
    out = system.dynamic_range.from_unit(seq)
    out[seq < 1.0 / 255.0] = MAP_FLOOR_DB
    return out


def random_boxes(config: dict, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Box rows (frame 0, sequence 0) and directions of 0-2 objects, drawn like the paper's.

    Parameters
    ----------
    config : dict
        A checkpoint's config; its ``box_sizes`` give the boxes' extents.
    rng : numpy.random.Generator

    Returns
    -------
    boxes : ndarray of int32, shape (k, 8), k in 0..2
    directions : ndarray of float32, shape (k,)

    Raises
    ------
    CheckpointError
        The checkpoint records no pedestrian or cyclist box sizes.
    """
    n_d, n_r = config["map_shape"]
    sizes = {k: np.asarray(v) for k, v in config.get("box_sizes", {}).items() if k in CLASS_CHANNELS and len(v)}
    if not sizes:
        raise CheckpointError("the checkpoint records no pedestrian or cyclist boxes to draw sizes from")
    names = sorted(sizes)
    rows, dirs = [], []
    for t in range(int(rng.integers(0, 3))):
        name = names[int(rng.integers(len(names)))]
        dd, dr = sizes[name][int(rng.integers(len(sizes[name])))]
        dd, dr = int(min(dd, n_d // 2)), int(min(dr, n_r))
        away = rng.random() < 0.5
        lo_half, hi_half = (n_d // 2, n_d - 1) if away else (0, n_d // 2 - 1)
        d0 = int(rng.integers(lo_half, max(lo_half, hi_half - dd + 1) + 1))
        r0 = int(rng.integers(0, n_r - dr + 1))
        rows.append([0, 0, t, class_id(name), d0, min(d0 + dd - 1, n_d - 1), r0, r0 + dr - 1])
        dirs.append(1.0 if away else -1.0)
    return np.array(rows, np.int32).reshape(-1, 8), np.array(dirs, np.float32)


def moved_boxes(boxes: np.ndarray, frame: int, radar, n_r: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The box rows of ``frame``: frame 0's shifted in range by v T_frame per frame (v the
    velocity of the box's Doppler centre), clipped to the map; with their truth rows.

    Parameters
    ----------
    boxes : ndarray of int, shape (k, 8)
        Frame 0's box rows.
    frame : int
        Frames after frame 0.
    radar : fmcw_sim.RadarConfig
        Gives the velocity axis, range resolution and frame period.
    n_r : int
        Range bins of the map.

    Returns
    -------
    boxes : ndarray of int32, shape (m, 8)
        m <= k: a box moved wholly off the map is dropped.
    truth : ndarray of float64, shape (m, 6)
        The box centre's range and velocity (``fmcw_sim.boxes.TARGET_COLUMNS``).
    kept : ndarray of int, shape (m,)
        The rows of ``boxes`` that stayed on the map.
    """
    v_axis, dr = radar.velocity_axis_mps, radar.range_resolution_m
    out, truth, kept = [], [], []
    for k, b in enumerate(boxes):
        v = float(v_axis[(int(b[Box.DOPPLER_LO]) + int(b[Box.DOPPLER_HI])) // 2])
        shift = int(round(v * radar.frame_period_s * frame / dr))
        lo, hi = int(b[Box.RANGE_LO]) + shift, int(b[Box.RANGE_HI]) + shift
        lo, hi = max(lo, 0), min(hi, n_r - 1)
        if lo > hi:
            continue  # moved off the map
        m = b.copy()
        m[Box.FRAME], m[Box.RANGE_LO], m[Box.RANGE_HI] = frame, lo, hi
        out.append(m)
        kept.append(k)
        truth.append([b[Box.SEQUENCE], frame, b[Box.TARGET], b[Box.CLASS_ID], (lo + hi) / 2 * dr, v])
    return (np.array(out, np.int32).reshape(-1, 8), np.array(truth, np.float64).reshape(-1, 6),
            np.array(kept, np.int64))


def sample(checkpoint: str | Path, n: int, out: str | Path, *, boxes: str = "random", noise: str = "simulated",
           seed: int = 0, batch: int = 64, device: str = "auto", overwrite: bool = False, noise_per: str = "set",
           noise_draws: int = NOISE_DRAWS, log=print) -> Path:
    """Generate ``n`` sequences of 5 frames into the dataset ``out`` (``source: neural``).

    Box maps (drawn, or taken from a dataset) -> generator -> predictor -> the noise
    step, as the module docstring describes; labels move with each object's Doppler
    velocity from frame to frame.

    Parameters
    ----------
    checkpoint : str or Path
        A checkpoint folder (``config.json`` and safetensors weights), for example
        `neural_gen.checkpoint.DEFAULT_CHECKPOINT`, the shipped one.
    n : int
        Sequences to generate, >= 1.
    out : str or Path
        The ``.h5`` dataset to write (atomic: it appears only when complete).
    boxes : str
        ``"random"`` (0-2 objects per sequence, drawn like the paper's) or the path of a
        dataset whose sequences' first-frame boxes are used in turn.
    noise : str
        ``"simulated"`` (50 empty frames rendered by fmcw_sim at the checkpoint's radar),
        the path of a dataset of empty maps in the checkpoint's power unit,
        ``"object-free:PATH"`` (a labelled set's bins outside its boxes),
        ``"scene:PATH"`` (the same, its clean maps' bins into the clean maps) or
        ``"front-ends:CONFIG"`` (empty maps of front ends drawn from a dataset config,
        one draw per generated sequence); see `noise_groups`.
    seed : int
        Seeds the boxes drawn, the simulated empty maps and the noise pixels.
    batch : int
        Sequences per forward pass, >= 1.
    device : str
        ``"auto"``, ``"cpu"`` or a CUDA device (`neural_gen.train.pick_device`).
    overwrite : bool
        Replace ``out`` if it exists.
    noise_per : {"set", "sequence"}
        A dataset's maps pooled (the paper's) or one of its sequences per generated one.
    noise_draws : int
        Front ends drawn for ``front-ends:`` (each generated sequence takes one at random).
    log : callable
        Called with one line of text when done (default ``print``).

    Returns
    -------
    Path
        ``out``: maps (n, 5, D, R) in dB of the checkpoint's power unit, noisy and clean,
        with boxes and truth rows for every frame.

    Raises
    ------
    SampleError
        ``n`` or ``batch`` < 1, or a ``boxes`` / ``noise`` dataset that cannot be read
        or does not match the checkpoint (map shape, power unit).
    FileExistsError
        ``out`` exists and ``overwrite`` is false.
    CheckpointError
        The checkpoint cannot be read.

    References
    ----------
    R. G. de Oliveira and M. J. G. Bekooij, "Generating synthetic short-range FMCW
    range-Doppler maps using generative adversarial networks and deep convolutional
    autoencoders", IEEE Radar Conference (RadarConf), 2020 (its Fig. 1).

    Examples
    --------
    Two sequences from the shipped checkpoint, on the CPU:

    >>> import pathlib, tempfile
    >>> import fmcw_sim as fs
    >>> from neural_gen.checkpoint import DEFAULT_CHECKPOINT
    >>> from neural_gen.sample import sample
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "neural.h5"
    >>> path = sample(DEFAULT_CHECKPOINT, 2, out, seed=0, device="cpu", log=lambda line: None)
    >>> with fs.open_dataset(path) as ds:
    ...     print(ds.rd_db.shape, ds.attrs.source, ds.attrs.power_unit)
    (2, 5, 128, 128) neural dBm
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise SampleError(f"n must be an integer >= 1, got {n!r}")
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise SampleError(f"batch must be an integer >= 1, got {batch!r}")
    out = Path(out)
    if out.exists() and not overwrite:
        raise FileExistsError(f"out: {out} exists (overwrite replaces it)")
    t_start = time.perf_counter()
    system = load_system(checkpoint, device)
    config, dr = system.config, system.dynamic_range
    radar = fs.radar_from_dict(config["radar"])
    n_d, n_r = system.map_shape
    frames = int(config["frames_out"])
    rng = np.random.default_rng(seed)

    def moved(b, d):  # frame t's boxes moved to every frame, with truth rows
        per = [moved_boxes(b, f, radar, n_r) for f in range(frames)]
        return [p[0] for p in per], [np.asarray(d, np.float32)[p[2]] for p in per], [p[1] for p in per]

    if boxes == "random":
        requests = [moved(*random_boxes(config, rng)) for _ in range(n)]
    else:
        try:
            src = open_dataset(boxes)
        except DatasetError as exc:
            raise SampleError(f"boxes: {exc}") from None
        if src.map_shape != (n_d, n_r):
            raise SampleError(f"boxes: {Path(boxes).name} holds {src.map_shape} maps, the checkpoint makes "
                              f"{(n_d, n_r)}")
        if len(src.boxes) == 0:
            raise SampleError(f"boxes: {Path(boxes).name} holds no boxes")
        # the frames and sequence architectures draw every frame from its own boxes: a
        # dataset's boxes of frames t .. t+4 where it has them (the paper's predictor sees frame t's)
        own = system.predictor is None and src.n_frames >= frames
        requests = []
        for i in range(n):
            s = i % src.n_sequences
            if own:
                bs = [src.frame_boxes(s, f) for f in range(frames)]
                ts = [np.asarray(src.frame_targets(s, f), np.float64).reshape(-1, 6) for f in range(frames)]
                requests.append((bs, [box_directions(b, t) for b, t in zip(bs, ts)], ts))
            else:
                b = src.frame_boxes(s, 0)
                requests.append(moved(b, box_directions(b, src.frame_targets(s, 0))))
    groups = noise_groups(noise, radar, (n_d, n_r), config["power_unit"], noise_per=noise_per, draws=noise_draws,
                          seed=seed)
    # the group of each generated sequence: in turn for a dataset's sequences, at random
    # for drawn front ends (a draw is a draw; its own stream, so that boxes stay those of the seed)
    if noise.startswith("front-ends:"):
        group_of = np.random.default_rng([seed, 1]).integers(len(groups), size=n)
    else:
        group_of = np.arange(n) % len(groups)
    startup = time.perf_counter() - t_start

    attrs = DatasetAttrs(source="neural", backend="neural", fidelity="neural", power_unit=config["power_unit"],
                         radar=radar, generator=f"neural_gen {__version__} sample", seed=seed,
                         extra={"checkpoint": str(Path(checkpoint).name), "checkpoint_iteration": config["iteration"],
                                "checkpoint_train_seconds": chain_totals(config)[1],
                                "recipe": config["recipe"], "conditioning": config["conditioning"],
                                "architecture": system.architecture,
                                "boxes": "random" if boxes == "random" else Path(boxes).name,
                                "noise": _noise_name(noise),
                                "noise_per": noise_per, "noise_groups": len(groups),
                                "dynamic_range_json": json.dumps(dr.to_dict())})
    with DatasetWriter(out, attrs, (n, frames, n_d, n_r), resume=False) as w:
        w.add_startup_seconds(startup)
        for start in range(0, n, batch):
            t0 = time.perf_counter()
            chunk = range(start, min(n, start + batch))
            generated = clean_frames(system, [requests[i][0] for i in chunk], [requests[i][1] for i in chunk])
            pairs = [[noisy_and_clean(generated[j, f], groups[group_of[i]], rng) for f in range(frames)]
                     for j, i in enumerate(chunk)]
            noisy = np.stack([[p[0] for p in row] for row in pairs])
            clean = np.stack([[p[1] for p in row] for row in pairs])
            w.add_seconds(time.perf_counter() - t0)
            for j, i in enumerate(chunk):
                for f, (fb, ft) in enumerate(zip(requests[i][0], requests[i][2])):
                    fb, ft = np.asarray(fb).copy(), np.asarray(ft).copy()
                    fb[:, Box.SEQUENCE], fb[:, Box.FRAME] = i, f
                    ft[:, Truth.SEQUENCE], ft[:, Truth.FRAME] = i, f
                    w.write_frame(i, f, noisy[j, f], clean[j, f], boxes=fb, targets=ft)
        path = w.commit()
    log(f"wrote {path}: {n} sequences x {frames} frames")
    return path


assert Truth.RADIAL_VELOCITY_MPS == 5  # the truth rows above are built in TARGET_COLUMNS order
