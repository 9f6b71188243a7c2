"""The box kernels against their definition, computed here independently: a box holds
every bin whose centre lies strictly inside the window mainlobe (first nulls, +-2 bins
for Hann: Harris 1978, Table 1) of some return, and wraps circularly in Doppler."""

from __future__ import annotations

import numpy as np
import pytest

from fmcw_sim.boxes import box_mask, wrap_doppler_span, wrap_span
from fmcw_sim import rd_boxes

HW = 2.0  # Hann mainlobe half-width (bins)


def expected_span(positions, n=None):
    """Bins k with |k - x| < HW for some x, as (lo, hi); clipped to 0..n-1 if n is given."""
    ks = [k for k in range(-10, 400) if any(abs(k - x) < HW for x in positions)]
    if n is not None:
        ks = [k for k in ks if 0 <= k < n]
    return (min(ks), max(ks)) if ks else None


@pytest.mark.parametrize("r", [40.0, 40.3, 40.5, 40.999, 0.0, 0.7, 126.5, 127.0])
@pytest.mark.parametrize("d", [64.0, 64.25, 10.6])
def test_a_single_return_gets_its_mainlobe(r, d):
    boxes = rd_boxes(np.array([r]), np.array([d]), n_range=128, n_doppler=128, half_width_bins=HW)
    assert len(boxes) == 1  # one return: one box
    d_lo, d_hi, r_lo, r_hi = boxes[0]
    assert (r_lo, r_hi) == expected_span([r], 128)
    assert (d_lo, d_hi) == expected_span([d])


def test_a_migrating_return_spans_its_path_and_the_map_clips_it():
    r = np.linspace(30.2, 33.9, 9)
    (d_lo, d_hi, r_lo, r_hi), = rd_boxes(r, np.full(9, 64.0), n_range=128, n_doppler=128, half_width_bins=HW)
    assert (r_lo, r_hi) == (29, 35) == expected_span(r)
    (_, _, r_lo, r_hi), = rd_boxes(np.array([126.6]), np.array([64.0]), n_range=128, n_doppler=128,
                                   half_width_bins=HW)
    assert (r_lo, r_hi) == (125, 127)  # 128 would be past the map
    assert rd_boxes(np.array([131.0]), np.array([64.0]), n_range=128, n_doppler=128, half_width_bins=HW) == []
    assert rd_boxes(np.array([128.8]), np.array([64.0]), n_range=128, n_doppler=128,
                    half_width_bins=HW) == [(63, 65, 127, 127)]  # the skirt's last bin inside the map
    assert rd_boxes(np.array([129.9]), np.array([64.0]), n_range=128, n_doppler=128, half_width_bins=HW) == []
    # below bin 0 (a kernel input only: the renderer folds or wraps negative frequencies)
    assert rd_boxes(np.array([-1.5]), np.array([64.0]), n_range=128, n_doppler=128,
                    half_width_bins=HW) == [(63, 65, 0, 0)]
    assert rd_boxes(np.array([-2.0]), np.array([64.0]), n_range=128, n_doppler=128, half_width_bins=HW) == []
    assert rd_boxes(np.array([]), np.array([]), n_range=128, n_doppler=128, half_width_bins=HW) == []


@pytest.mark.parametrize("n_range", [128, 100])
@pytest.mark.parametrize("r", [0.3, -0.1, -3.0, 5.0, 126.5, 63.5])
def test_a_circular_range_axis_wraps_below_bin_zero(r, n_range):
    """A complex ADC's 128-bin range spectrum is circular: the mainlobe of a return
    near zero range (or at a negative IF frequency) reaches bins 127, 126... The
    expected bins are those k with |k - r| < HW, taken mod 128 here and kept if the
    map keeps them (n_range 128: all; 100: the wrapped part is cropped)."""
    period = 128
    want = sorted({k % period for k in range(-10, 140) if abs(k - r) < HW} & set(range(n_range)))
    boxes = rd_boxes(np.array([r]), np.array([64.0]), n_range=n_range, n_doppler=128, half_width_bins=HW,
                     range_period=period)
    got = sorted(k for (_, _, lo, hi) in boxes for k in range(lo, hi + 1))
    assert got == want
    assert all(b[:2] == (63, 65) for b in boxes)
    assert len(boxes) == len({b[2:] for b in boxes})  # no range row twice


def test_a_circular_range_span_of_the_whole_axis_is_one_row():
    """A span at least as long as the axis (a return that migrates through every bin) is
    the whole axis once; on a line (real ADC) the same span is clipped to the map."""
    r = np.array([-5.0, 130.0])
    assert rd_boxes(r, np.full(2, 64.0), n_range=128, n_doppler=128, half_width_bins=HW,
                    range_period=128) == [(63, 65, 0, 127)]
    assert rd_boxes(r, np.full(2, 64.0), n_range=128, n_doppler=128, half_width_bins=HW) == [(63, 65, 0, 127)]
    # a return at -0.1 bins: on a line only bins 0 and 1 are inside the map
    assert rd_boxes(np.array([-0.1]), np.array([64.0]), n_range=128, n_doppler=128,
                    half_width_bins=HW) == [(63, 65, 0, 1)]


@pytest.mark.parametrize("n", [16, 17])
def test_doppler_wrap_split(n):
    """A span past +-v_max is two rows, one at each edge; n bins or more: the whole axis;
    a span of one bin is one row (odd and even axis lengths)."""
    assert wrap_doppler_span(3, 3, n) == [(3, 3)]
    assert wrap_doppler_span(-1, -1, n) == [(n - 1, n - 1)]
    assert wrap_doppler_span(-2, 1, n) == [(n - 2, n - 1), (0, 1)]
    assert wrap_doppler_span(n - 1, n, n) == [(n - 1, n - 1), (0, 0)]
    assert wrap_doppler_span(0, n - 1, n) == [(0, n - 1)]
    assert wrap_doppler_span(-3, n - 3, n) == [(0, n - 1)]  # n + 1 bins
    assert wrap_doppler_span(-3, n - 4, n) == [(0, n - 1)]  # exactly n bins: one row, not two halves
    assert wrap_doppler_span(-3, n - 5, n) == [(n - 3, n - 1), (0, n - 5)]  # n - 1 bins: still two rows
    (lo, hi, _, _), = rd_boxes(np.array([5.0]), np.array([n // 2]), n_range=16, n_doppler=n, half_width_bins=HW)
    assert (lo, hi) == (n // 2 - 1, n // 2 + 1)


@pytest.mark.parametrize("n", [16, 17])
def test_wrap_span_is_the_doppler_wrap_under_its_general_name(n):
    """`wrap_span` serves any circular axis (a complex ADC's range axis too);
    `wrap_doppler_span` is the same function under its first published name."""
    for lo, hi in [(3, 3), (-1, -1), (-2, 1), (n - 1, n), (0, n - 1), (-3, n - 4), (-3, n - 5), (n + 2, n + 4)]:
        assert wrap_span(lo, hi, n) == wrap_doppler_span(lo, hi, n)
    assert wrap_span(n + 2, n + 4, n) == [(2, 4)]  # a span past one period lands on its bins


def test_box_mask_counts_exactly_its_bins():
    row = np.array([[0, 0, 0, 1, 2, 4, 5, 8]])
    m = box_mask(row, (16, 10))
    assert m.sum() == 3 * 4 and m[2:5, 5:9].all()
    edge = box_mask(np.array([[0, 0, 0, 1, 2, 4, 7, 9]]), (16, 10), dilate=3)
    assert edge[:, 9].any() and edge.sum() == 9 * 6  # Doppler -1..7 (wrapping into 15), range 4..9
    assert edge[15, 4] and not edge[14, 4]
    with pytest.raises(ValueError, match="dilate must be >= 0 bins, got -1"):
        box_mask(row, (16, 10), dilate=-1)
