"""The one HDF5 dataset layout this project writes and reads.

Layout (``version`` 1)::

    rd_db         float32 (n_sequences, n_frames, n_doppler, n_range)  noisy RD maps (dB)
    rd_clean_db   float32, same shape       noise-free maps; absent for measured data
    range_m       float64 (n_range,)        range of each bin
    velocity_mps  float64 (n_doppler,)      radial velocity of each bin, positive receding
    boxes         int32   (n_boxes, 8)      sequence, frame, target, class_id,
                                            doppler_lo, doppler_hi, range_lo, range_hi
                                            (inclusive bins); attrs classes, columns
    targets       float64 (n_rows, 6)       sequence, frame, target, class_id, range_m,
                                            radial_velocity_mps (truth at mid-frame); attrs columns
    adc           complex64 (n_sequences, n_frames, n_channels, n_chirps, n_samples), optional
    attrs: source (simulated | neural | measured), scene_yaml, radar_json, version, seed,
           fidelity, render_seconds, power_unit

Writing is atomic: everything goes to ``OUT.partial`` beside the target, which is
renamed over ``OUT`` only when complete. A render that stops early leaves the
``.partial`` file with a ``done`` mask; rerunning the same job resumes from it.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from .errors import DatasetError
from .render import BOX_COLUMNS, TARGET_COLUMNS
from .targets import CLASSES

VERSION = 1
SOURCES = ("simulated", "neural", "measured")


def partial_path(path: str | Path) -> Path:
    path = Path(path)
    return path.with_name(path.name + ".partial")


class DatasetWriter:
    """Write a dataset frame by frame, atomically, resumably.

    Parameters
    ----------
    path : path
        Final file. Nothing appears there until :meth:`commit`.
    shape : (n_sequences, n_frames, n_doppler, n_range)
    range_m, velocity_mps : ndarray
        Map axes.
    attrs : dict
        File attributes (``source``, ``scene_yaml``, ``radar_json``, ``seed``, ``fidelity``...).
    adc_shape : tuple, optional
        (n_channels, n_chirps, n_samples) to store IF cubes.
    with_clean : bool
        Store ``rd_clean_db`` (not for measured data).
    resume : bool
        Continue a ``.partial`` file of the *same* job (same attributes and shapes);
        a different or unreadable one is replaced.

    Use as a context manager: leaving the block by an exception keeps the
    ``.partial`` file for a later resume (KeyboardInterrupt included) and never
    touches ``path``.
    """

    def __init__(self, path, shape, range_m, velocity_mps, attrs: dict[str, Any], *,
                 adc_shape=None, with_clean=True, resume=True):
        self.path = Path(path)
        self.tmp = partial_path(self.path)
        self.shape = tuple(int(x) for x in shape)
        key_src = json.dumps({"attrs": attrs, "shape": self.shape, "adc": adc_shape, "clean": with_clean},
                             sort_keys=True, default=str)
        self.job_key = hashlib.sha256(key_src.encode()).hexdigest()
        self.f: h5py.File | None = None
        if resume and self.tmp.exists():
            try:
                f = h5py.File(self.tmp, "r+")
                if f.attrs.get("job_key") == self.job_key and "done" in f:
                    self.f = f
                else:
                    f.close()
            except OSError:
                self.f = None
        if self.f is None:
            self.tmp.parent.mkdir(parents=True, exist_ok=True)
            f = h5py.File(self.tmp, "w")
            n_seq, n_frames, n_d, n_r = self.shape
            chunks = (1, 1, n_d, n_r)
            f.create_dataset("rd_db", shape=self.shape, dtype="f4", chunks=chunks, compression="gzip",
                             compression_opts=1, shuffle=True)
            if with_clean:
                f.create_dataset("rd_clean_db", shape=self.shape, dtype="f4", chunks=chunks,
                                 compression="gzip", compression_opts=1, shuffle=True)
            f.create_dataset("range_m", data=np.asarray(range_m, dtype="f8"))
            f.create_dataset("velocity_mps", data=np.asarray(velocity_mps, dtype="f8"))
            b = f.create_dataset("boxes", shape=(0, len(BOX_COLUMNS)), maxshape=(None, len(BOX_COLUMNS)),
                                 dtype="i4", chunks=(1024, len(BOX_COLUMNS)))
            b.attrs["classes"] = json.dumps(list(CLASSES))
            b.attrs["columns"] = json.dumps(list(BOX_COLUMNS))
            t = f.create_dataset("targets", shape=(0, len(TARGET_COLUMNS)), maxshape=(None, len(TARGET_COLUMNS)),
                                 dtype="f8", chunks=(1024, len(TARGET_COLUMNS)))
            t.attrs["columns"] = json.dumps(list(TARGET_COLUMNS))
            if adc_shape is not None:
                f.create_dataset("adc", shape=self.shape[:2] + tuple(adc_shape), dtype="c8",
                                 chunks=(1, 1) + tuple(adc_shape))
            f.create_dataset("done", shape=self.shape[:2], dtype=bool)
            for k, v in attrs.items():
                f.attrs[k] = v
            f.attrs["version"] = VERSION
            f.attrs["job_key"] = self.job_key
            f.attrs["render_seconds"] = 0.0
            self.f = f
        self._drop_rows_of_unfinished_frames()

    # a crash between appending rows and marking the frame done leaves stray rows
    def _drop_rows_of_unfinished_frames(self) -> None:
        done = self.f["done"][...]
        for name in ("boxes", "targets"):
            ds = self.f[name]
            rows = ds[...]
            if len(rows):
                keep = done[rows[:, 0].astype(int), rows[:, 1].astype(int)]
                if not keep.all():
                    rows = rows[keep]
                    ds.resize((len(rows), ds.shape[1]))
                    ds[...] = rows

    @property
    def done(self) -> np.ndarray:
        """Bool mask (n_sequences, n_frames) of frames already written."""
        return self.f["done"][...]

    def write_frame(self, sequence: int, frame: int, rd_db, rd_clean_db=None, adc=None,
                    boxes=None, targets=None) -> None:
        f = self.f
        f["rd_db"][sequence, frame] = rd_db
        if rd_clean_db is not None:
            f["rd_clean_db"][sequence, frame] = rd_clean_db
        if adc is not None:
            f["adc"][sequence, frame] = adc
        for name, rows in (("boxes", boxes), ("targets", targets)):
            if rows is not None and len(rows):
                ds = f[name]
                n = ds.shape[0]
                ds.resize((n + len(rows), ds.shape[1]))
                ds[n:] = rows
        f["done"][sequence, frame] = True
        f.flush()

    def add_seconds(self, seconds: float) -> None:
        self.f.attrs["render_seconds"] = float(self.f.attrs["render_seconds"]) + seconds

    def commit(self) -> Path:
        """Check completeness, sort the tables, close and rename onto ``path``."""
        f = self.f
        if not f["done"][...].all():
            raise DatasetError(f"{self.tmp}: {int((~f['done'][...]).sum())} frames were never written")
        for name in ("boxes", "targets"):
            rows = f[name][...]
            if len(rows):
                order = np.lexsort((rows[:, 2], rows[:, 1], rows[:, 0]))
                f[name][...] = rows[order]
        del f["done"]
        del f.attrs["job_key"]
        f.close()
        self.f = None
        os.replace(self.tmp, self.path)
        return self.path

    def close(self) -> None:
        if self.f is not None:
            self.f.close()
            self.f = None

    def __enter__(self) -> "DatasetWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass(frozen=True)
class Dataset:
    """A dataset read into memory (see the module docstring for the layout)."""

    rd_db: np.ndarray
    rd_clean_db: np.ndarray | None
    range_m: np.ndarray
    velocity_mps: np.ndarray
    boxes: np.ndarray
    targets: np.ndarray
    classes: tuple[str, ...]
    adc: np.ndarray | None
    attrs: dict[str, Any]

    @property
    def radar_config(self) -> dict[str, Any]:
        return json.loads(self.attrs["radar_json"])


_REQUIRED = ("rd_db", "range_m", "velocity_mps", "boxes")
_REQUIRED_ATTRS = ("source", "radar_json", "version")


def read_dataset(path: str | Path, *, load_adc: bool = True) -> Dataset:
    """Read and check a dataset file.

    Raises
    ------
    DatasetError
        The file is missing, not HDF5, or misses a required array or attribute, or
        its arrays disagree in shape; the message names which.
    """
    path = Path(path)
    if not path.exists():
        raise DatasetError(f"{path}: dataset file does not exist")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise DatasetError(f"{path}: not a readable HDF5 file ({exc})") from None
    with f:
        for name in _REQUIRED:
            if name not in f:
                raise DatasetError(f"{path}: missing dataset '{name}' (required: {', '.join(_REQUIRED)})")
        for name in _REQUIRED_ATTRS:
            if name not in f.attrs:
                raise DatasetError(f"{path}: missing attribute '{name}'")
        if int(f.attrs["version"]) > VERSION:
            raise DatasetError(f"{path}: layout version {f.attrs['version']} is newer than this reader ({VERSION})")
        if f.attrs["source"] not in SOURCES:
            raise DatasetError(f"{path}: attribute 'source' = {f.attrs['source']!r}; allowed: {', '.join(SOURCES)}")
        try:
            rd = f["rd_db"][...]
            clean = f["rd_clean_db"][...] if "rd_clean_db" in f else None
            adc = f["adc"][...] if load_adc and "adc" in f else None
            rng_m = f["range_m"][...]
            vel = f["velocity_mps"][...]
            boxes = f["boxes"][...]
            targets = f["targets"][...] if "targets" in f else np.zeros((0, len(TARGET_COLUMNS)))
            classes = tuple(json.loads(f["boxes"].attrs.get("classes", "[]")))
        except (OSError, ValueError) as exc:
            raise DatasetError(f"{path}: corrupt data ({exc})") from None
        attrs = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in f.attrs.items()}
    if rd.ndim != 4:
        raise DatasetError(f"{path}: rd_db must be 4-D (sequences, frames, doppler, range), got shape {rd.shape}")
    if rd.shape[2:] != (vel.size, rng_m.size):
        raise DatasetError(f"{path}: rd_db maps are {rd.shape[2:]} but the axes give ({vel.size}, {rng_m.size})")
    if clean is not None and clean.shape != rd.shape:
        raise DatasetError(f"{path}: rd_clean_db shape {clean.shape} differs from rd_db {rd.shape}")
    if boxes.ndim != 2 or boxes.shape[1] != len(BOX_COLUMNS):
        raise DatasetError(f"{path}: boxes must have {len(BOX_COLUMNS)} columns, got shape {boxes.shape}")
    if len(boxes) and (boxes[:, 0].max() >= rd.shape[0] or boxes[:, 1].max() >= rd.shape[1]
                       or boxes[:, 5].max() >= vel.size or boxes[:, 7].max() >= rng_m.size or boxes.min() < 0):
        raise DatasetError(f"{path}: boxes refer to sequences, frames or bins outside rd_db")
    return Dataset(rd, clean, rng_m, vel, boxes, targets, classes, adc, attrs)
