"""The processing kernels against their definitions: dtypes kept, the floor exact,
channels averaged non-coherently, the dB offset of the unit, any leading shape."""

from __future__ import annotations

import numpy as np
import pytest

from fmcw_sim import power_db, range_doppler_map, range_doppler_spectrum


def tone(n_ch=1, n_c=16, n_s=32, *, k=5, m=3, amp=1e-3, complex_=True, dtype=np.complex128):
    """A tone on range bin k and Doppler bin m (before the shift): |X|^2 = amp^2 at its bin."""
    c, s = np.arange(n_c)[:, None], np.arange(n_s)[None, :]
    x = amp * np.exp(2j * np.pi * (k * s / n_s + m * c / n_c))
    x = np.broadcast_to(x, (n_ch, n_c, n_s))
    return (x if complex_ else np.sqrt(2) * x.real).astype(dtype)


@pytest.mark.parametrize("dtype, real, out", [(np.complex64, False, np.complex64), (np.float32, True, np.complex64),
                                              (np.complex128, False, np.complex128), (np.float64, True, np.complex128)])
def test_single_precision_stays_single(dtype, real, out):
    x = tone(complex_=not real, dtype=dtype)
    spec = range_doppler_spectrum(x, window_name="hann", sampling="real" if real else "complex", range_bins=16)
    assert spec.dtype == out


@pytest.mark.parametrize("sampling", ["real", "complex"])
def test_a_tone_on_a_bin_reads_its_power_and_zero_reads_the_floor(sampling):
    x = tone(complex_=sampling == "complex", dtype=np.complex128 if sampling == "complex" else np.float64)
    rd = range_doppler_map(x, window_name="hann", sampling=sampling, range_bins=16)
    assert rd.shape == (16, 16) and rd.dtype == np.float64  # range bins kept from bin 0: 16 of 32 (or 17)
    # amplitude 1e-3 sqrt(W): 1e-6 W = -30 dBm at (Doppler 8 + 3 after the shift, range 5)
    assert rd[8 + 3, 5] == pytest.approx(-30.0, abs=1e-9)
    codes = range_doppler_map(x, window_name="hann", sampling=sampling, range_bins=16, offset_db=0.0)
    assert codes[8 + 3, 5] == pytest.approx(-60.0, abs=1e-9)  # dB re 1 unit^2: no +30
    z = np.zeros_like(x)
    assert (range_doppler_map(z, window_name="hann", sampling=sampling, range_bins=16) == -300.0).all()
    assert (power_db(np.zeros((1, 4, 4)), offset_db=0.0) == -300.0).all()
    assert (power_db(np.zeros((1, 4, 4)), floor_db=-120.0) == -120.0).all()


def test_channels_average_in_power_and_leading_shapes_survive():
    spec = np.zeros((2, 3, 4), complex)
    spec[0, 1, 2], spec[1, 1, 2] = 1e-3, 2e-3j  # 1e-6 W and 4e-6 W: mean 2.5e-6 W
    assert power_db(spec)[1, 2] == pytest.approx(10 * np.log10(2.5e-6) + 30, abs=1e-12)
    one = np.zeros((1, 1, 3, 4), complex)  # (frames, channels, doppler, range)
    one[0, 0, 1, 2] = 1e-3
    out = power_db(one)
    assert out.shape == (1, 3, 4) and out[0, 1, 2] == pytest.approx(-30.0)
