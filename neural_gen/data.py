"""Training data for the Generator-Predictor: PyTorch datasets over ``fmcw_sim.dataset``.

`MapSource` opens any number of dataset files of one radar through the project's
one dataset class, `fmcw_sim.torchdata.RDFrames` (HDF5 files or Zarr stores;
simulated, measured with boxes, or neural), and normalises their clean maps
with one `fmcw_sim.db.DynamicRange`, which the checkpoint stores. Two views:

* `GeneratorPairs`: (box map, clean frame in [-1, 1]) per labelled frame, the
  generator's and discriminator's data;
* `PredictorSequences`: (clean frame t, clean frames t .. t+4 in [0, 1]), the
  predictor's;
* `SequencePairs`: (the box maps of frames t .. t+4, those five clean frames in
  [-1, 1]), the data of the ``sequence`` architecture (one generator of the five
  frames, `neural_gen.networks`).

Augmentation (the paper's, both optional and drawn from the item's own random
stream, so that a run is reproducible): ``mirror`` flips a frame in velocity (map and
boxes; an approaching object becomes a receding one); ``combine`` adds the objects of a
second frame (power sum of the clean maps, union of the boxes).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import torch
from fmcw_sim.boxes import Box
from fmcw_sim.dataset import DatasetError
from fmcw_sim.db import DynamicRange
from fmcw_sim.torchdata import RDFrames

import fmcw_sim as fs

from .conditioning import box_directions, box_map, mirror_boxes, mirror_doppler, n_channels

DEFAULT_SPAN_DB = 60.0
"""The span of the default dynamic range below the training data's peak (dB)."""
_PEAK_SAMPLE = 512
"""Frames looked at to find the data's peak when no range is given."""


class DataError(ValueError):
    """Training data that cannot be used (mixed radars, no clean maps, no boxes...)."""


class MapSource:
    """Clean maps, boxes and truths of several dataset files of one radar.

    Parameters
    ----------
    paths : sequence of paths
        Files in the project's format, each with clean maps (``rd_clean_db``).
    dynamic_range : DynamicRange, optional
        Default: ``DEFAULT_SPAN_DB`` below the peak of up to 512 clean frames spread
        over the files, the ceiling rounded up to a whole dB.
    """

    def __init__(self, paths, *, dynamic_range: DynamicRange | None = None):
        self.paths = [Path(p) for p in paths]
        if not self.paths:
            raise DataError("paths: give at least one dataset")
        try:  # the project's one dataset class opens and checks the files (radar, unit, map size)
            self.frames_view = RDFrames(self.paths, fields=("clean",))
        except DatasetError as exc:
            msg = str(exc)
            if "holds no clean maps" in msg:
                msg = msg.split(";")[0] + "; the generator learns clean maps"
            raise DataError(msg) from None
        self.readers = self.frames_view.readers
        first = self.readers[0]
        self.radar = first.attrs.radar
        self.power_unit = first.attrs.power_unit
        self.classes = first.classes
        self.map_shape = first.map_shape
        self.frames = [(k, s, f) for k, r in enumerate(self.readers)
                       for s in range(r.n_sequences) for f in range(r.n_frames)]
        self.dynamic_range = dynamic_range or self._default_range()

    def _default_range(self) -> DynamicRange:
        idx = np.unique(np.linspace(0, len(self.frames) - 1, min(_PEAK_SAMPLE, len(self.frames))).astype(int))
        peak = max(float(np.max(self.clean_db(*self.frames[i]))) for i in idx)
        top = math.ceil(peak)
        return DynamicRange(top - DEFAULT_SPAN_DB, top)

    def clean_db(self, k: int, s: int, f: int) -> np.ndarray:
        """One clean map.

        Parameters
        ----------
        k, s, f : int
            File index (in ``paths`` order), sequence and frame.

        Returns
        -------
        ndarray of float32, shape (D, R)
            The clean map in the files' power unit (dB).
        """
        return np.asarray(self.readers[k].rd_clean_db[s, f], dtype=np.float32)

    def boxes(self, k: int, s: int, f: int) -> np.ndarray:
        """The label boxes of one frame.

        Parameters
        ----------
        k, s, f : int
            File index, sequence and frame.

        Returns
        -------
        ndarray of int32, shape (n, 8)
            Box rows in `fmcw_sim.boxes.BOX_COLUMNS` order.
        """
        return self.readers[k].frame_boxes(s, f)

    def directions(self, k: int, s: int, f: int, boxes: np.ndarray) -> np.ndarray:
        """Direction of each box's object, from the frame's truth rows.

        Parameters
        ----------
        k, s, f : int
            File index, sequence and frame.
        boxes : ndarray of int, shape (n, 8)
            That frame's box rows (`boxes`).

        Returns
        -------
        ndarray of float32, shape (n,)
            +1 for an object moving away from the radar, -1 towards it (see
            `neural_gen.conditioning.box_directions`).
        """
        return box_directions(boxes, self.readers[k].frame_targets(s, f))

    def box_sizes(self) -> dict[str, list[list[int]]]:
        """Per class, the (Doppler, range) extents in bins of every box (for sampling)."""
        out: dict[str, list[list[int]]] = {}
        for r in self.readers:
            b = r.boxes
            for row in b:
                name = r.classes[int(row[Box.CLASS_ID])]
                out.setdefault(name, []).append([int(row[Box.DOPPLER_HI] - row[Box.DOPPLER_LO] + 1),
                                                 int(row[Box.RANGE_HI] - row[Box.RANGE_LO] + 1)])
        return out


def _mirror_labels(boxes: np.ndarray, dirs: np.ndarray, n_doppler: int) -> tuple[np.ndarray, np.ndarray]:
    """Boxes and directions of a map mirrored in Doppler (``mirror_doppler``): on an
    even axis a box that starts at row 0 and spans more becomes two (row 0 is its own
    mirror), and each keeps its object's direction, negated."""
    counts = [2 if (n_doppler % 2 == 0 and b[Box.DOPPLER_LO] == 0 and b[Box.DOPPLER_HI] > 0) else 1 for b in boxes]
    return mirror_boxes(boxes, n_doppler), -np.repeat(dirs, counts)


def _windows(source: MapSource, frames: int, who: str) -> list[tuple[int, int, int]]:
    """Every (file, sequence, first frame) of a window of ``frames`` frames inside a sequence;
    a `DataError` naming ``who`` when no sequence is that long."""
    windows = [(k, s, f) for k, r in enumerate(source.readers) for s in range(r.n_sequences)
               for f in range(r.n_frames - frames + 1)]
    if not windows:
        longest = max(r.n_frames for r in source.readers)
        raise DataError(f"{who} needs sequences of at least {frames} frames; the longest has {longest}")
    return windows


class GeneratorPairs(torch.utils.data.Dataset):
    """(box map, clean frame) pairs: ``(C, D, R)`` float32 and ``(1, D, R)`` in [-1, 1].

    Frames without a box are kept (the paper's data has empty frames too); the
    augmentations are drawn from ``np.random.default_rng([seed, index, epoch])``.
    """

    def __init__(self, source: MapSource, *, conditioning: str = "paper", mirror: bool = False,
                 combine: float = 0.0, seed: int = 0):
        n_channels(conditioning)
        if not 0.0 <= combine <= 1.0:
            raise ValueError(f"combine is a probability in [0, 1], got {combine}")
        self.source, self.conditioning, self.mirror = source, conditioning, mirror
        self.combine, self.seed = combine, seed
        self.epoch = 0

    def __len__(self) -> int:
        return len(self.source.frames)

    def _frame(self, i: int):
        k, s, f = self.source.frames[i]
        clean = self.source.clean_db(k, s, f)
        boxes = self.source.boxes(k, s, f)
        return clean, boxes, self.source.directions(k, s, f, boxes)

    def item(self, i: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """The pair of frame ``i`` with augmentations drawn from ``rng`` (numpy arrays).

        Parameters
        ----------
        i : int
            Frame index, 0 <= i < ``len(self)``.
        rng : numpy.random.Generator
            Draws the augmentations (a second frame combined in, a Doppler mirror).

        Returns
        -------
        box_map : ndarray of float32, shape (channels, D, R)
            The generator's input.
        target : ndarray of float32, shape (1, D, R)
            The clean map in [-1, 1] of the source's dynamic range.
        """
        clean, boxes, dirs = self._frame(i)
        if self.combine and rng.random() < self.combine:
            c2, b2, d2 = self._frame(int(rng.integers(len(self))))
            clean = fs.add_map_noise(clean, c2)
            boxes, dirs = np.concatenate([boxes, b2]), np.concatenate([dirs, d2])
        if self.mirror and rng.random() < 0.5:
            clean = mirror_doppler(clean, axis=0)
            boxes, dirs = _mirror_labels(boxes, dirs, clean.shape[0])
        cond = box_map(boxes, clean.shape, self.conditioning, directions=dirs, classes=self.source.classes)
        unit = self.source.dynamic_range.to_unit(clean)
        return cond, (2.0 * unit - 1.0)[None].astype(np.float32)

    def __getitem__(self, i: int):
        rng = np.random.default_rng([self.seed, int(i), self.epoch])
        cond, target = self.item(int(i), rng)
        return torch.from_numpy(cond), torch.from_numpy(target)


class PredictorSequences(torch.utils.data.Dataset):
    """(frame t, frames t .. t + frames_out - 1) of clean maps in [0, 1]: ``(1, D, R)``
    and ``(frames_out, D, R)``, every window inside a sequence."""

    def __init__(self, source: MapSource, *, frames_out: int = 5, mirror: bool = False, seed: int = 0,
                 conditioning: str = "paper"):
        n_channels(conditioning)
        self.source, self.frames_out, self.mirror, self.seed = source, frames_out, mirror, seed
        self.conditioning = conditioning
        self.windows = _windows(source, frames_out, "the predictor")
        self.epoch = 0

    def __len__(self) -> int:
        return len(self.windows)

    def item(self, i: int, rng: np.random.Generator, *, with_boxes: bool = False) -> tuple[np.ndarray, ...]:
        """Window ``i`` (mirrored as drawn from ``rng``): frame t and the sequence; with
        ``with_boxes`` also frame t's box map (mirrored with it), the generator's input
        for that frame.

        Parameters
        ----------
        i : int
            Window index.
        rng : numpy.random.Generator
            Draws the Doppler mirror.
        with_boxes : bool
            Also return the box map.

        Returns
        -------
        frame : ndarray of float32, shape (1, D, R)
            Frame t in [0, 1].
        sequence : ndarray of float32, shape (frames_out, D, R)
            Frames t .. t + frames_out - 1 in [0, 1].
        box_map : ndarray of float32, shape (channels, D, R)
            Only with ``with_boxes``.
        """
        k, s, f = self.windows[i]
        seq = np.stack([self.source.clean_db(k, s, f + j) for j in range(self.frames_out)])
        mirrored = self.mirror and rng.random() < 0.5
        if mirrored:
            seq = mirror_doppler(seq, axis=-2)
        unit = self.source.dynamic_range.to_unit(seq)
        out = (unit[:1].astype(np.float32), unit.astype(np.float32))
        if not with_boxes:
            return out
        boxes = self.source.boxes(k, s, f)
        dirs = self.source.directions(k, s, f, boxes)
        if mirrored:
            boxes, dirs = _mirror_labels(boxes, dirs, seq.shape[-2])
        return (*out, box_map(boxes, seq.shape[-2:], self.conditioning, directions=dirs, classes=self.source.classes))

    def __getitem__(self, i: int):
        rng = np.random.default_rng([self.seed, int(i), self.epoch])
        x, y = self.item(int(i), rng)
        return torch.from_numpy(x), torch.from_numpy(y)


class SequencePairs(torch.utils.data.Dataset):
    """(box maps of frames t .. t+F-1, those F clean frames): ``(F * C, D, R)`` float32 (the
    frames' box maps stacked, frame-major) and ``(F, D, R)`` in [-1, 1], every window of F
    frames inside a sequence; the ``sequence`` architecture's data.

    The augmentations are `GeneratorPairs`' applied to the whole window: ``mirror``
    flips every frame and its boxes in velocity; ``combine`` adds a second window's
    objects frame by frame (power sum, union of the boxes).
    """

    def __init__(self, source: MapSource, *, frames: int = 5, conditioning: str = "class", mirror: bool = False,
                 combine: float = 0.0, seed: int = 0):
        n_channels(conditioning)
        if not 0.0 <= combine <= 1.0:
            raise ValueError(f"combine is a probability in [0, 1], got {combine}")
        self.source, self.frames, self.conditioning = source, frames, conditioning
        self.mirror, self.combine, self.seed = mirror, combine, seed
        self.windows = _windows(source, frames, "the sequence generator")
        self.epoch = 0

    def __len__(self) -> int:
        return len(self.windows)

    def _window(self, i: int):
        k, s, f = self.windows[i]
        out = []
        for j in range(self.frames):
            boxes = self.source.boxes(k, s, f + j)
            out.append((self.source.clean_db(k, s, f + j), boxes, self.source.directions(k, s, f + j, boxes)))
        return out

    def item(self, i: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Window ``i`` with augmentations drawn from ``rng`` (numpy arrays).

        Parameters
        ----------
        i : int
            Window index, 0 <= i < ``len(self)``.
        rng : numpy.random.Generator
            Draws the augmentations.

        Returns
        -------
        box_maps : ndarray of float32, shape (frames * channels, D, R)
            Frame t's box map, then frame t+1's, ...
        targets : ndarray of float32, shape (frames, D, R)
            The clean maps in [-1, 1] of the source's dynamic range.
        """
        window = self._window(i)
        if self.combine and rng.random() < self.combine:
            other = self._window(int(rng.integers(len(self))))
            window = [(fs.add_map_noise(c, c2), np.concatenate([b, b2]), np.concatenate([d, d2]))
                      for (c, b, d), (c2, b2, d2) in zip(window, other)]
        if self.mirror and rng.random() < 0.5:
            window = [(mirror_doppler(c, axis=0), *_mirror_labels(b, d, c.shape[0])) for c, b, d in window]
        shape = window[0][0].shape
        cond = np.concatenate([box_map(b, shape, self.conditioning, directions=d, classes=self.source.classes)
                               for _, b, d in window])
        unit = self.source.dynamic_range.to_unit(np.stack([c for c, _, _ in window]))
        return cond, (2.0 * unit - 1.0).astype(np.float32)

    def __getitem__(self, i: int):
        rng = np.random.default_rng([self.seed, int(i), self.epoch])
        cond, target = self.item(int(i), rng)
        return torch.from_numpy(cond), torch.from_numpy(target)
