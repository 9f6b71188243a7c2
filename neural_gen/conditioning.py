"""Box maps: the generator's input, drawn from label boxes. Pure numpy.

Three conditionings:

* ``paper`` (the paper's, one channel): a white map (1) with black boxes (0) where the
  objects should be; class and direction are not given.
* ``class`` (beyond the paper, two channels: pedestrian, cyclist): 0 outside the
  boxes, inside each box of that class +1 for an object moving away from the radar
  (positive radial velocity) and -1 for one coming towards it, so that a user can
  ask for "a cyclist here, riding towards the radar". Point targets have no channel.
* ``centre`` (the ``class`` channels and signs, with the place of the body): inside each
  box the value falls linearly along Doppler from +-1 on the object's Doppler centre to
  +-0.5 on its edges (``1 - |row - centre| / height``), measured across the +-v_max wrap
  for an object whose box wraps (two rows of one target, at rows 0 and n - 1). A flat box
  tells a convolutional generator where the box is but not, within a 66-row cyclist box,
  where its middle lies; the simulator draws the body there (a rider's body moves at the
  mean of its wheel contact, 0, and its top, 2 v), and a generator given only the flat
  ``class`` box draws the strongest bin a quarter of the way in.

Boxes follow `fmcw_sim.boxes` (inclusive bins; Doppler bins index the
fftshifted axis, row 0 is -v_max; maps are (n_doppler, range_bins)).
"""

from __future__ import annotations

import numpy as np
from fmcw_sim.boxes import CLASSES, Box, Truth

CONDITIONINGS = ("paper", "class", "centre")
"""Box-map conditionings: ``paper`` (one channel, the paper's), ``class`` (one channel per
class) or ``centre`` (one channel per class, peaking on each object's Doppler centre)."""
CENTRE_EDGE = 0.5
"""The ``centre`` conditioning's magnitude at a box's Doppler edges (1 at its centre)."""
CLASS_CHANNELS = ("pedestrian", "cyclist")
"""The classes with a channel in the ``class`` conditioning, in channel order."""


def n_channels(conditioning: str) -> int:
    """Channels of a box map of ``conditioning``.

    Parameters
    ----------
    conditioning : {"paper", "class", "centre"}
        ``paper``: one channel (the paper's box map); ``class`` and ``centre``: one per class.

    Returns
    -------
    int

    Raises
    ------
    ValueError
        An unknown conditioning.
    """
    if conditioning == "paper":
        return 1
    if conditioning in ("class", "centre"):
        return len(CLASS_CHANNELS)
    raise ValueError(f"unknown conditioning {conditioning!r}; allowed: {', '.join(CONDITIONINGS)}")


def box_map(boxes: np.ndarray, map_shape: tuple[int, int], conditioning: str = "paper", *,
            directions: np.ndarray | None = None, classes: tuple[str, ...] = CLASSES) -> np.ndarray:
    """The box map of one frame.

    Parameters
    ----------
    boxes : ndarray, shape (n, 8)
        Box rows of the frame (``fmcw_sim.boxes`` columns).
    map_shape : (n_doppler, n_range)
    conditioning : {"paper", "class", "centre"}
    directions : ndarray, shape (n,), optional
        +1 (moving away) or -1 (coming towards) per row; required for ``class`` and ``centre``.
    classes : tuple of str
        The dataset's class names (its ``class_id`` order).

    Returns
    -------
    ndarray, float32, shape (channels, n_doppler, n_range)
    """
    c = n_channels(conditioning)
    boxes = np.asarray(boxes).reshape(-1, 8)
    if conditioning == "paper":
        out = np.ones((1,) + tuple(map_shape), np.float32)
        for b in boxes:
            out[0, b[Box.DOPPLER_LO]:b[Box.DOPPLER_HI] + 1, b[Box.RANGE_LO]:b[Box.RANGE_HI] + 1] = 0.0
        return out
    if directions is None or len(directions) != len(boxes):
        raise ValueError(f"the {conditioning} conditioning needs one direction (+1 away, -1 towards) per box")
    out = np.zeros((c,) + tuple(map_shape), np.float32)
    profile = doppler_profiles(boxes, map_shape[0]) if conditioning == "centre" else None
    for i, (b, d) in enumerate(zip(boxes, directions)):
        name = classes[int(b[Box.CLASS_ID])]
        if name not in CLASS_CHANNELS:
            continue
        lo, hi = int(b[Box.DOPPLER_LO]), int(b[Box.DOPPLER_HI])
        value = 1.0 if d > 0 else -1.0
        if profile is not None:
            value = value * profile[i, lo:hi + 1, None]
        out[CLASS_CHANNELS.index(name), lo:hi + 1, b[Box.RANGE_LO]:b[Box.RANGE_HI] + 1] = value
    return out


def doppler_profiles(boxes: np.ndarray, n_doppler: int) -> np.ndarray:
    """The ``centre`` conditioning's magnitude along Doppler for each box row.

    An object's box rows (one sequence, frame and target) that touch along Doppler, across
    the +-v_max wrap included (a box that wraps is stored as two rows of one target), make
    one span of h rows; its row at offset p from the span's start gets
    ``1 - (1 - CENTRE_EDGE) |p - (h - 1) / 2| / (h / 2)``: 1 on the centre, `CENTRE_EDGE`
    (0.5) just past the edges. Rows of an object that do not touch are spans of their own.

    Parameters
    ----------
    boxes : ndarray of int, shape (n, 8)
        One frame's box rows.
    n_doppler : int
        Doppler bins of the map.

    Returns
    -------
    ndarray of float32, shape (n, n_doppler)
        Row i's magnitude at every Doppler bin (meaningful inside its span).
    """
    boxes = np.asarray(boxes).reshape(-1, 8)
    out = np.zeros((len(boxes), n_doppler), np.float32)
    # an object is (sequence, frame, target): a training map that combines two frames'
    # objects holds rows of the same target number from another sequence
    who = boxes[:, [Box.SEQUENCE, Box.FRAME, Box.TARGET]]
    for key in np.unique(who, axis=0):
        members = np.flatnonzero((who == key).all(axis=1))
        lit = np.zeros(n_doppler, bool)
        for i in members:
            lit[boxes[i, Box.DOPPLER_LO]:boxes[i, Box.DOPPLER_HI] + 1] = True
        weight = np.zeros(n_doppler, np.float32)
        start = 0 if lit.all() else int(np.flatnonzero(~lit)[0])  # spans begin after an unlit row
        rolled = np.roll(lit, -start)  # no span crosses the rolled axis's ends
        edges = np.flatnonzero(np.diff(np.concatenate([[False], rolled, [False]]).astype(np.int8)))
        for p, q in edges.reshape(-1, 2):  # each span's first row and one past its last
            h = q - p
            offset = np.arange(h)
            from_centre = np.abs(offset - (h - 1) / 2.0) / (h / 2.0)  # 0 on the centre, 1 past the edges
            weight[(start + p + offset) % n_doppler] = 1.0 - (1.0 - CENTRE_EDGE) * from_centre
        out[members] = weight
    return out


def box_directions(boxes: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """+1 / -1 per box row from the truth table of the same frame: the sign of the
    target's radial velocity (its label reference point; 0 counts as away).

    Parameters
    ----------
    boxes : ndarray of int, shape (n, 8)
        One frame's box rows.
    targets : ndarray of float, shape (m, 6)
        The same frame's truth rows.

    Returns
    -------
    ndarray of float32, shape (n,)
        +1 (away, or no truth row) or -1 (approaching).
    """
    out = np.ones(len(boxes), np.float32)
    for i, b in enumerate(np.asarray(boxes).reshape(-1, 8)):
        rows = targets[targets[:, Truth.TARGET] == b[Box.TARGET]]
        if len(rows) and rows[0, Truth.RADIAL_VELOCITY_MPS] < 0:
            out[i] = -1.0
    return out


def mirror_doppler(x: np.ndarray, axis: int = -2) -> np.ndarray:
    """A map mirrored in velocity about the zero-Doppler bin: bin k (velocity k dv) goes
    to -k. Row 0 (-v_max, which has no mirror on an even axis) stays.

    Parameters
    ----------
    x : ndarray
        Map(s) with an fftshifted Doppler axis.
    axis : int
        The Doppler axis.

    Returns
    -------
    ndarray
        The shape of ``x``.
    """
    n = x.shape[axis]
    idx = (-np.arange(n) + n // 2 * 2) % n  # fftshifted: index i is k = i - n/2; -k is index n - i
    return np.take(x, idx, axis=axis)


def mirror_boxes(boxes: np.ndarray, n_doppler: int) -> np.ndarray:
    """Box rows mirrored as `mirror_doppler` mirrors the map (a box touching row 0
    becomes two rows: row 0 and its mirrored span).

    Parameters
    ----------
    boxes : ndarray of int, shape (n, 8)
        Box rows.
    n_doppler : int
        Doppler bins of the map.

    Returns
    -------
    ndarray of int32, shape (m, 8)
        m >= n rows.
    """
    rows = []
    odd = n_doppler % 2
    for b in np.asarray(boxes).reshape(-1, 8):
        lo, hi = int(b[Box.DOPPLER_LO]), int(b[Box.DOPPLER_HI])
        if odd:  # every row has a mirror: i -> n - 1 - i
            m = b.copy()
            m[Box.DOPPLER_LO], m[Box.DOPPLER_HI] = n_doppler - 1 - hi, n_doppler - 1 - lo
            rows.append(m)
            continue
        spans = [(0, 0), (1, hi)] if lo == 0 and hi > 0 else [(lo, hi)]
        for a, z in spans:
            m = b.copy()
            if (a, z) == (0, 0):
                m[Box.DOPPLER_LO] = m[Box.DOPPLER_HI] = 0
            else:
                m[Box.DOPPLER_LO], m[Box.DOPPLER_HI] = n_doppler - z, n_doppler - a
            rows.append(m)
    return np.array(rows, dtype=np.int32).reshape(-1, 8)
