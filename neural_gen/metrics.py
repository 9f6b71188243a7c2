"""Pure numpy metrics of generated against reference maps (no torch): PSNR, SSIM, box
energy, object extents and peak level, range drift, nearest-neighbour distance.

Shared by ``neural-gen evaluate`` and ``compare`` (which re-exports them), so that both
compute the same numbers. Maps in [0, 1] are normalised by a
`fmcw_sim.db.DynamicRange` the caller states.
"""

from __future__ import annotations

import numpy as np
from fmcw_sim.boxes import Box

DILATE_BINS = 2
"""Bins by which requested boxes are dilated for the box-energy and extent checks."""
EXTENT_DB = 20.0
"""Level below an object's peak that counts for its extent (dB)."""


def psnr_db(a: np.ndarray, b: np.ndarray) -> float:
    """PSNR (dB) of maps in [0, 1]: 10 log10(1 / MSE); infinite for identical maps.

    Parameters
    ----------
    a, b : ndarray
        Maps already in [0, 1] (the same shape); `compare.metrics.psnr_db` takes dB
        maps and a dynamic range.

    Returns
    -------
    float
        PSNR in dB.

    Examples
    --------
    >>> import numpy as np
    >>> from neural_gen.metrics import psnr_db
    >>> round(psnr_db(np.full((8, 8), 0.5), np.full((8, 8), 0.6)), 2)   # MSE 0.01
    20.0
    """
    mse = float(np.mean((np.asarray(a, np.float64) - np.asarray(b, np.float64)) ** 2))
    return float("inf") if mse == 0 else float(10.0 * np.log10(1.0 / mse))


def ssim(a: np.ndarray, b: np.ndarray) -> float:
    """SSIM of maps in [0, 1] (scikit-image, data_range 1, 7 x 7 windows).

    Parameters
    ----------
    a, b : ndarray, shape (D, R)
        Maps already in [0, 1]; both sides at least 7 bins.

    Returns
    -------
    float
        SSIM in [-1, 1].

    References
    ----------
    Z. Wang, A. C. Bovik, H. R. Sheikh and E. P. Simoncelli, "Image quality assessment:
    from error visibility to structural similarity", IEEE Trans. Image Processing 13 (4),
    2004.
    """
    from skimage.metrics import structural_similarity

    return float(structural_similarity(np.asarray(a, np.float64), np.asarray(b, np.float64), data_range=1.0,
                                       win_size=7))


def dilated_mask(boxes: np.ndarray, shape: tuple[int, int], bins: int = DILATE_BINS) -> np.ndarray:
    """The bins inside any box, each box grown by ``bins`` on every side.

    Parameters
    ----------
    boxes : ndarray of int, shape (n, 8)
        Box rows in `fmcw_sim.boxes.BOX_COLUMNS` order (inclusive bin spans).
    shape : (int, int)
        Map shape (D, R) in bins.
    bins : int
        Dilation in bins on both axes (clipped at the map's edges, not wrapped).

    Returns
    -------
    ndarray of bool, of the given shape
        True inside a dilated box.
    """
    m = np.zeros(shape, bool)
    for b in np.asarray(boxes).reshape(-1, 8):
        m[max(0, b[Box.DOPPLER_LO] - bins):b[Box.DOPPLER_HI] + bins + 1,
          max(0, b[Box.RANGE_LO] - bins):b[Box.RANGE_HI] + bins + 1] = True
    return m


def above_floor_power(x_db: np.ndarray, floor_db: float) -> np.ndarray:
    """Linear power above a floor: ``max(10^(x/10) - 10^(floor/10), 0)``.

    Parameters
    ----------
    x_db : ndarray
        Map(s) in dB of a power unit (dBm, or dB re 1 ADC code^2), any shape.
    floor_db : float
        The floor in the same dB unit; bins at or below it give 0.

    Returns
    -------
    ndarray of float64
        Power above the floor in the linear unit of ``x_db`` (mW for dBm), the shape of
        ``x_db``.
    """
    return np.clip(10.0 ** (np.asarray(x_db, np.float64) / 10.0) - 10.0 ** (floor_db / 10.0), 0.0, None)


def box_energy_fraction(x_db: np.ndarray, boxes: np.ndarray, floor_db: float) -> float:
    """Fraction of the above-floor power inside the boxes dilated by 2 bins (nan: no power).

    Parameters
    ----------
    x_db : ndarray, shape (D, R)
        One map in dB.
    boxes : ndarray of int, shape (n, 8)
        Its box rows.
    floor_db : float
        Power at or below this level (dB, the map's unit) counts as none.

    Returns
    -------
    float
        In [0, 1]; NaN for a map with no power above the floor.
    """
    p = above_floor_power(x_db, floor_db)
    total = p.sum()
    return float(p[dilated_mask(boxes, p.shape)].sum() / total) if total > 0 else float("nan")


def box_energy_by_frame(maps_db, boxes_of, floor_db: float) -> list[list[float]]:
    """`box_energy_fraction` of every frame of sequences of maps ``(n, F, D, R)``
    against ``boxes_of(i, f)``, the boxes of sequence ``i``'s frame ``f``: one list per
    frame of the finite values (frames without boxes, or without power, left out).

    Parameters
    ----------
    maps_db : array_like, shape (n, F, D, R)
        Sequences of maps in dB.
    boxes_of : callable
        ``boxes_of(i, f)`` gives the box rows (k, 8) of sequence i, frame f.
    floor_db : float
        As for `box_energy_fraction`.

    Returns
    -------
    list of F lists of float
        Per frame index, the fractions of the sequences that have boxes and power there.
    """
    per: list[list[float]] = [[] for _ in range(np.shape(maps_db)[1])]
    for i in range(len(maps_db)):
        for f, out in enumerate(per):
            b = boxes_of(i, f)
            if len(b):
                v = box_energy_fraction(maps_db[i, f], b, floor_db)
                if np.isfinite(v):
                    out.append(v)
    return per


def _in_box(x_db: np.ndarray, box: np.ndarray) -> np.ndarray:
    """The map (float64) inside the box dilated by ``DILATE_BINS``, -inf outside."""
    return np.where(dilated_mask(box, np.shape(x_db)), np.asarray(x_db, np.float64), -np.inf)


def extents(x_db: np.ndarray, box: np.ndarray, level_db: float = EXTENT_DB) -> tuple[int, int]:
    """(Doppler rows, range columns) of the dilated box holding a bin within ``level_db``
    of the box's peak.

    Parameters
    ----------
    x_db : ndarray, shape (D, R)
        One map in dB.
    box : ndarray of int, shape (8,) or (1, 8)
        One box row.
    level_db : float
        Bins within this many dB of the box's peak count.

    Returns
    -------
    rows, columns : int
        Extents in bins along Doppler and range.
    """
    sub = _in_box(x_db, box)
    strong = sub >= sub.max() - level_db
    return int(np.unique(np.nonzero(strong)[0]).size), int(np.unique(np.nonzero(strong)[1]).size)


def box_peak_db(x_db: np.ndarray, box: np.ndarray, floor_db: float, ceiling_db: float) -> float:
    """The strongest bin of the box dilated by ``DILATE_BINS``, clipped to the dynamic
    range [floor_db, ceiling_db] (an object drawn below the floor scores the floor):
    the object's level, which the extents (relative to this peak) do not see.

    Parameters
    ----------
    x_db : ndarray, shape (D, R)
        One map in dB.
    box : ndarray of int, shape (8,)
        One box row.
    floor_db, ceiling_db : float
        The dynamic range (dB).

    Returns
    -------
    float
        The peak in dB.
    """
    m = dilated_mask(box, np.shape(x_db))
    return float(np.clip(np.max(np.asarray(x_db, np.float64)[m]), floor_db, ceiling_db))


def peak_position(x_db: np.ndarray, box: np.ndarray) -> float:
    """Where along Doppler the strongest bin of the box dilated by ``DILATE_BINS`` lies,
    as a fraction of the box's rows: 0 at its first row, 1 at its last (a peak in the
    margin lies a little outside [0, 1]). A walking or riding body moves at the mean of
    its limbs' or wheels' speeds, so the simulator's peak sits near 0.5 of a box that
    holds the whole object (a wheel's contact point is at rest, its top at twice the
    bike's speed); where a generator draws it says whether it knows that.

    Parameters
    ----------
    x_db : ndarray, shape (D, R)
        One map in dB.
    box : ndarray of int, shape (8,)
        One box row.

    Returns
    -------
    float
    """
    sub = _in_box(x_db, box)
    row = int(np.unravel_index(int(np.argmax(sub)), sub.shape)[0])
    lo, hi = int(box[Box.DOPPLER_LO]), int(box[Box.DOPPLER_HI])
    return (row - lo) / max(hi - lo, 1)


def range_centroid(x_db: np.ndarray, box: np.ndarray, floor_db: float, reach: int = 4) -> float:
    """Power-weighted range bin of the box's Doppler rows, over its range span dilated
    by 2 bins plus ``reach`` (room to move).

    Parameters
    ----------
    x_db : ndarray, shape (D, R)
        One map in dB.
    box : ndarray of int, shape (8,)
        One box row.
    floor_db : float
        Power above this level (dB) is weighed (`above_floor_power`).
    reach : int
        Extra range bins on each side.

    Returns
    -------
    float
        Range bin (fractional); NaN where there is no power.
    """
    b = np.asarray(box).reshape(8)
    d0, d1 = max(0, b[Box.DOPPLER_LO] - DILATE_BINS), b[Box.DOPPLER_HI] + DILATE_BINS + 1
    r0 = max(0, b[Box.RANGE_LO] - DILATE_BINS - reach)
    r1 = min(x_db.shape[1], b[Box.RANGE_HI] + DILATE_BINS + reach + 1)
    p = above_floor_power(x_db[d0:d1, r0:r1], floor_db).sum(axis=0)
    return float(np.sum(p * np.arange(r0, r1)) / p.sum()) if p.sum() > 0 else float("nan")


def drift_bins_per_frame(centroids: np.ndarray) -> float:
    """Slope of a least-squares line through per-frame centroids, skipping NaNs.

    Parameters
    ----------
    centroids : ndarray, shape (F,)
        A box's range centroid (bins) in each frame (`range_centroid`), NaN where
        it holds no power.

    Returns
    -------
    float
        Drift in bins per frame; NaN with fewer than two finite centroids.
    """
    c = np.asarray(centroids, np.float64)
    ok = np.isfinite(c)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.arange(len(c))[ok], c[ok], 1)[0])


def _rms_distances(x: np.ndarray, bank: np.ndarray) -> np.ndarray:
    """(n, m) RMS distances between the maps of ``x`` (n, D, R) and of ``bank`` (m, D, R)."""
    xf = x.reshape(len(x), -1).astype(np.float64)
    bf = bank.reshape(len(bank), -1).astype(np.float64)
    d2 = (xf**2).sum(1)[:, None] + (bf**2).sum(1)[None] - 2.0 * xf @ bf.T
    return np.sqrt(np.maximum(d2, 0.0) / xf.shape[1])


def nearest_rms(x: np.ndarray, bank: np.ndarray) -> np.ndarray:
    """For each map in ``x`` (n, D, R), the RMS distance to its nearest map in ``bank`` (m, D, R).

    Parameters
    ----------
    x : ndarray, shape (n, D, R)
        Maps (in [0, 1] or dB; both arguments alike).
    bank : ndarray, shape (m, D, R)
        The maps searched.

    Returns
    -------
    ndarray, shape (n,)
        RMS distances in the maps' unit.
    """
    return _rms_distances(x, bank).min(axis=1)


def copying_distances(x: np.ndarray, x_group: np.ndarray, train_banks, heldout: np.ndarray,
                      heldout_group: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(dt, dh): per map of ``x``, its nearest-neighbour RMS distance to each training
    bank, (n, K), and to the held-out bank without its own sequence, (n,). The two
    halves of `copying_ratio`.

    Parameters
    ----------
    x, x_group, train_banks, heldout, heldout_group
        As for `copying_ratio`.

    Returns
    -------
    dt : ndarray, shape (n, K)
    dh : ndarray, shape (n,)

    Raises
    ------
    ValueError
        Banks of unequal size once each map's own sequence is left out.
    """
    x_group = np.asarray(x_group)
    heldout_group = np.asarray(heldout_group)
    dh = _rms_distances(x, heldout)
    own = x_group[:, None] == heldout_group[None, :]
    sizes = len(heldout) - own.sum(axis=1)
    for bank in train_banks:
        if np.any(sizes != len(bank)):
            raise ValueError(f"banks of unequal size: held-out {sorted(set(sizes.tolist()))} frames after "
                             f"leaving out each map's own sequence, training {len(bank)}")
    dh = np.where(own, np.inf, dh).min(axis=1)
    dt = np.stack([nearest_rms(x, bank) for bank in train_banks], axis=1)
    return dt, dh


def copying_ratio(x: np.ndarray, x_group: np.ndarray, train_banks, heldout: np.ndarray,
                  heldout_group: np.ndarray) -> np.ndarray:
    """(n, K): per map of ``x`` and training draw, its nearest-neighbour RMS distance to
    the training frames over that to held-out frames of the same distribution, banks of
    equal size.

    A distance to the nearest training frame alone cannot tell copying from fainter
    maps (a map with less energy is nearer every mostly-empty frame). Against a second
    bank drawn like the training one but never trained on, that cancels: a generator
    that does not copy its training data is as near the held-out bank as the training
    bank (ratio ~1), one that copies is nearer the training bank (ratio < 1); the
    data-copying test of Meehan, Chaudhuri & Dasgupta (AISTATS 2020) compares the same
    two distances.

    Parameters
    ----------
    x : ndarray, shape (n, D, R)
        The generated maps.
    x_group : ndarray of int, shape (n,)
        Each map's own group: the held-out sequence whose boxes it was drawn for, or -1.
        That sequence is left out of the held-out bank, because frames of one sequence
        are near copies of each other.
    train_banks : sequence of K ndarrays, shape (m, D, R)
        Training subsets (random draws, so that the whole training set is looked at;
        a copied frame is in about m / M of the draws and scores ~0 in each of them).
    heldout : ndarray, shape (m + k, D, R)
        Held-out frames of the training distribution.
    heldout_group : ndarray of int, shape (m + k,)
        The sequence of each held-out frame. Every bank must keep the same number of
        frames after the exclusion (the caller draws whole sequences), else the ratio
        compares banks of different densities.

    Returns
    -------
    ndarray, shape (n, K)
        Ratios: ~1 for a generator that does not copy, < 1 for one that copies.

    References
    ----------
    C. Meehan, K. Chaudhuri and S. Dasgupta, "A non-parametric test to detect
    data-copying in generative models", AISTATS 2020.
    """
    dt, dh = copying_distances(x, x_group, train_banks, heldout, heldout_group)
    with np.errstate(divide="ignore", invalid="ignore"):
        return dt / dh[:, None]


def copying_banks(heldout: np.ndarray, n_train: int, read_train, *, draws: int,
                  rng: np.random.Generator) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """The banks of `copying_ratio` from whole sequences: (training banks, held-out
    bank, its sequence per frame).

    ``heldout`` (S, F, D, R) holds S whole held-out sequences of F frames; each of the
    ``draws`` training banks is S - 1 whole training sequences drawn without replacement
    from ``n_train`` with ``rng`` and read by ``read_train(indices)`` (sorted indices ->
    (S - 1, F, D, R)), so that every bank holds as many frames as the held-out bank keeps
    after leaving out a map's own sequence. The group of held-out frame ``s F + f`` is
    ``s`` (an index into ``heldout``).

    Parameters
    ----------
    heldout : ndarray, shape (S, F, D, R)
        S >= 2 whole held-out sequences.
    n_train : int
        Training sequences to draw from, >= S - 1.
    read_train : callable
        ``read_train(indices)`` gives the training sequences at the sorted indices,
        shape (S - 1, F, D, R).
    draws : int
        Number of training banks K.
    rng : numpy.random.Generator
        Draws the training sequences.

    Returns
    -------
    train_banks : list of K ndarrays, shape ((S - 1) F, D, R)
    heldout : ndarray, shape (S F, D, R)
    heldout_group : ndarray of int, shape (S F,)

    Raises
    ------
    ValueError
        ``heldout`` not 4-D, too few sequences, or ``read_train`` giving another shape.
    """
    heldout = np.asarray(heldout)
    if heldout.ndim != 4:
        raise ValueError(f"heldout must be (sequences, frames, D, R), not {heldout.shape}")
    s, f = heldout.shape[:2]
    if s < 2 or n_train < s - 1:
        raise ValueError(f"the copying ratio needs >= 2 held-out sequences and at least as many training "
                         f"sequences as held-out ones less one ({n_train} training, {s} held-out)")
    banks = []
    for _ in range(draws):
        pick = np.sort(rng.choice(n_train, s - 1, replace=False))
        bank = np.asarray(read_train(pick))
        if bank.shape[:2] != (s - 1, f) or bank.shape[2:] != heldout.shape[2:]:
            raise ValueError(f"read_train gave {bank.shape}, expected {(s - 1, f, *heldout.shape[2:])}")
        banks.append(bank.reshape(-1, *heldout.shape[2:]))
    return banks, heldout.reshape(-1, *heldout.shape[2:]), np.repeat(np.arange(s), f)
