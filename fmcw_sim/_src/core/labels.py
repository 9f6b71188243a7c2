"""Label boxes in range-Doppler bins. Pure numpy."""

from __future__ import annotations

import math

import numpy as np


def rd_boxes(
    range_bin: np.ndarray,
    doppler_bin: np.ndarray,
    *,
    n_range: int,
    n_doppler: int,
    half_width_bins: float,
) -> list[tuple[int, int, int, int]]:
    """Boxes (doppler_lo, doppler_hi, range_lo, range_hi), inclusive bin indices.

    Parameters
    ----------
    range_bin : ndarray, any shape
        Fractional range-FFT bin at which each return of one target appears
        (its IF frequency times n_samples / f_s), over all its scatterers and chirps.
    doppler_bin : ndarray, same shape
        Fractional Doppler bin *before wrapping*: n_doppler // 2 + v / dv. Values
        outside [0, n_doppler) alias.
    n_range, n_doppler : int
        Map size.
    half_width_bins : float
        Mainlobe half-width of the window (first null, in bins); the box holds every
        bin whose centre lies strictly inside the mainlobe of some return.

    Returns
    -------
    list of tuple
        Empty when the target lies outside the kept range bins. A box whose Doppler
        span wraps past +-v_max is split in two, one at each edge of the map; a span
        of n_doppler bins or more covers the whole Doppler axis.
    """
    if range_bin.size == 0:
        return []
    r_lo = math.floor(float(np.min(range_bin)) - half_width_bins) + 1
    r_hi = math.ceil(float(np.max(range_bin)) + half_width_bins) - 1
    if r_hi < 0 or r_lo > n_range - 1:
        return []
    r_lo, r_hi = max(r_lo, 0), min(r_hi, n_range - 1)
    d_lo = math.floor(float(np.min(doppler_bin)) - half_width_bins) + 1
    d_hi = math.ceil(float(np.max(doppler_bin)) + half_width_bins) - 1
    if d_hi - d_lo + 1 >= n_doppler:
        return [(0, n_doppler - 1, r_lo, r_hi)]
    lo, hi = d_lo % n_doppler, d_hi % n_doppler
    if lo <= hi:
        return [(lo, hi, r_lo, r_hi)]
    return [(lo, n_doppler - 1, r_lo, r_hi), (0, hi, r_lo, r_hi)]
