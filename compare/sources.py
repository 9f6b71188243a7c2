"""Sources of a comparison: datasets in the project's format, loaded and checked before
any training starts.

A source is any dataset ``fmcw_sim.dataset`` reads: neural (``neural-gen sample``),
simulated at any fidelity and backend (``fmcw-sim render-dataset``), measured
(``fmcw-sim import-adc`` without boxes, ``fmcw-sim import-rd`` with them). Every
check names the source (``--source NAME``) and what is allowed.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmcw_sim.boxes import Box, frame_rows
from fmcw_sim.dataset import DatasetAttrs, DatasetError, open_dataset


class ReportError(ValueError):
    """Bad input to ``compare``: raised before any training starts."""


@dataclass
class Source:
    """One dataset, in memory: noisy and clean dB maps (S, F, D, R), boxes, truths.

    Attributes
    ----------
    name : str
        The source's name in the report.
    path : Path
    attrs : fmcw_sim.DatasetAttrs
    noisy : ndarray of float32, shape (S, F, D, R)
        Noisy maps in dB of ``attrs.power_unit``.
    clean : ndarray of float32, shape (S, F, D, R), or None
        Clean maps (None for measured data).
    boxes : ndarray of int, shape (n, 8)
    targets : ndarray of float, shape (m, 6)
    classes : tuple of str
    velocity_mps : ndarray, shape (D,)
        Radial velocity of each Doppler bin (m/s).
    places : ndarray of int, shape (S,), or None
        The place each sequence was rendered in (`sequence_places`), None where the
        dataset stores no scenes (neural, measured).
    """

    name: str
    path: Path
    attrs: DatasetAttrs
    noisy: np.ndarray
    clean: np.ndarray | None
    boxes: np.ndarray
    targets: np.ndarray
    classes: tuple[str, ...]
    velocity_mps: np.ndarray
    places: np.ndarray | None = None

    @property
    def n_sequences(self) -> int:
        """Number of sequences S."""
        return self.noisy.shape[0]

    @property
    def map_shape(self) -> tuple[int, int]:
        """Shape (D, R) in bins of one map."""
        return tuple(self.noisy.shape[-2:])

    def frame_boxes(self, sequence: int, frame: int) -> np.ndarray:
        """The label boxes of one frame.

        Parameters
        ----------
        sequence, frame : int
            Sequence and frame index.

        Returns
        -------
        ndarray of int32, shape (n, 8)
            Box rows in `fmcw_sim.boxes.BOX_COLUMNS` order.
        """
        return frame_rows(self.boxes, sequence, frame)

    def subset(self, sequences, name: str | None = None) -> Source:
        """The sequences ``sequences`` (renumbered 0..n-1, boxes and truths with them).

        Parameters
        ----------
        sequences : array_like of int
            Sequence indices kept, in the order given.
        name : str, optional
            The subset's name (default this source's).

        Returns
        -------
        Source
        """
        seqs = np.asarray(sequences, np.int64)
        new = {int(s): i for i, s in enumerate(seqs)}

        def take(table):
            keep = np.isin(table[:, Box.SEQUENCE], seqs)
            t = table[keep].copy()
            t[:, 0] = [new[int(s)] for s in t[:, 0]]
            return t

        return Source(name or self.name, self.path, self.attrs, self.noisy[seqs],
                      None if self.clean is None else self.clean[seqs], take(self.boxes), take(self.targets),
                      self.classes, self.velocity_mps, None if self.places is None else self.places[seqs])


def load_source(name: str, path: str | Path, *, role: str = "sources", max_sequences: int | None = None) -> Source:
    """Open and read a dataset (its first ``max_sequences``), or a `ReportError` naming ``role``
    (the parameter the source came in: ``sources``, ``test``, ``measured``) and ``name=path``.

    Parameters
    ----------
    name : str
        The source's name in the report.
    path : str or Path
        A dataset (``.h5`` or ``.zarr``).
    role : str
        The parameter the source came in, for the error message.
    max_sequences : int, optional
        Read at most this many sequences.

    Returns
    -------
    Source

    Raises
    ------
    ReportError
        A missing, unreadable or empty dataset.
    """
    p = Path(path)
    if not p.exists():
        raise ReportError(f"{role} {name}={path}: no such file")
    try:
        with open_dataset(p) as ds:
            n = ds.n_sequences if max_sequences is None else min(ds.n_sequences, max_sequences)
            if n < 1 or ds.n_frames < 1:
                raise ReportError(f"{role} {name}={path}: the dataset is empty")
            noisy = np.asarray(ds.rd_db[:n], np.float32)
            clean = None if ds.rd_clean_db is None else np.asarray(ds.rd_clean_db[:n], np.float32)
            boxes = np.asarray(ds.boxes)
            boxes = boxes[boxes[:, Box.SEQUENCE] < n]
            targets = np.asarray(ds.targets)
            targets = targets[targets[:, 0] < n]
            return Source(name, p, ds.attrs, noisy, clean, boxes, targets, tuple(ds.classes),
                          np.asarray(ds.velocity_mps), sequence_places(ds, n))
    except DatasetError as exc:
        raise ReportError(f"{role} {name}={path}: not a dataset in the project's format ({exc})") from None


def source_identity(path: Path) -> str:
    """What a finished detector run of the report is keyed on: the dataset's content
    digest (from the checksums stored in it: every frame's CRC, every table's, the
    attributes), so that a source sampled or rendered again into the same path, even
    of the same size, is not taken for the old one.

    Parameters
    ----------
    path : Path
        A dataset.

    Returns
    -------
    str
        The dataset's ``content_digest()``.
    """
    from fmcw_sim.dataset import open_dataset

    with open_dataset(path) as ds:
        return ds.content_digest()


def check_compatible(sources: list[Source]) -> None:
    """One map size, one radar waveform (the range and velocity axes, the frame period and
    the carrier: what makes bins comparable; antenna patterns, gains and impairments may
    differ, they are what is compared) and one power unit (the error names both).

    Parameters
    ----------
    sources : list of Source

    Raises
    ------
    ReportError
        Two sources differ in map size, radar waveform or power unit.
    """
    first = sources[0]
    for s in sources[1:]:
        if s.map_shape != first.map_shape:
            raise ReportError(f"sources {first.name!r} and {s.name!r} have different map sizes: "
                              f"{first.map_shape} and {s.map_shape} (Doppler x range bins)")
        ra, rb = first.attrs.radar, s.attrs.radar
        for what, a, b in (("range axis (m)", ra.range_axis_m, rb.range_axis_m),
                           ("velocity axis (m/s)", ra.velocity_axis_mps, rb.velocity_axis_mps),
                           ("frame period (s)", ra.frame_period_s, rb.frame_period_s),
                           ("wavelength (m)", ra.wavelength_m, rb.wavelength_m)):
            if np.shape(a) != np.shape(b) or not np.allclose(a, b, rtol=1e-9, atol=0):
                fa, fb = (np.ravel(a)[-1], np.ravel(b)[-1]) if np.size(a) and np.size(b) else (a, b)
                raise ReportError(f"sources {first.name!r} and {s.name!r} are of different radars: their "
                                  f"{what} differ ({fa:.6g} vs {fb:.6g} at the last bin)")
        if s.attrs.power_unit != first.attrs.power_unit:
            raise ReportError(f"sources {first.name!r} and {s.name!r} are in different power units: "
                              f"{first.attrs.power_unit!r} and {s.attrs.power_unit!r}")


def sequence_places(ds, n: int) -> np.ndarray | None:
    """The place of each of a dataset's first ``n`` sequences: sequences whose scenes
    have the same environment and radar pose share a number (0, 1, ... in order of
    first appearance).

    Parameters
    ----------
    ds : fmcw_sim.dataset.DatasetReader
        An open dataset.
    n : int
        Sequences.

    Returns
    -------
    ndarray of int, shape (n,), or None
        None where the dataset stores no per-sequence scenes.
    """
    import yaml

    if "scene" not in ds.sequence_fields():
        return None
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    ids: dict[str, int] = {}
    out = np.empty(n, np.int64)
    for s in range(n):
        doc = yaml.load(ds.sequence_info(s)["scene"], Loader=loader) or {}
        radar = doc.get("radar") or {}
        where = yaml.safe_dump([doc.get("environment"), radar.get("position_m"), radar.get("orientation_deg")])
        out[s] = ids.setdefault(where, len(ids))
    return out


def split_sequences(n: int, test_fraction: float, seed: int = 0, groups: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """A seeded split of ``n`` sequences into (train, test), whole sequences each, and
    whole places where the sequences come from several (``groups``): the held-out
    sequences are then of places that no training sequence shows, as a detector
    deployed in a new street meets them.

    Parameters
    ----------
    n : int
        Sequences.
    test_fraction : float
        Share held out for testing, in (0, 1).
    seed : int
    groups : ndarray of int, shape (n,), optional
        Each sequence's place (`Source.places`). With fewer than 5 places (one place
        renders every sequence of the one-place reference) the split is by sequence.

    Returns
    -------
    train, test : ndarray of int
        Sorted sequence indices.

    Raises
    ------
    ReportError
        A split that leaves no training or no test sequence.
    """
    rng = np.random.default_rng(seed)
    n_test = max(1, int(round(test_fraction * n)))
    if n - n_test < 1:
        raise ReportError(f"the test source has {n} sequences: too few to split into a training and a test part")
    if groups is not None and len(np.unique(groups)) >= _MIN_PLACES:
        held = np.zeros(n, bool)
        for g in rng.permutation(np.unique(groups)):  # whole places until the share is reached
            if held.sum() >= n_test:
                break
            held |= groups == g
        return np.flatnonzero(~held), np.flatnonzero(held)
    order = rng.permutation(n)
    return np.sort(order[n_test:]), np.sort(order[:n_test])


#: places below which a test source is split by sequence (a held-out place would be
#: most of the data)
_MIN_PLACES = 5
