"""Kernels against their definitions, evaluated here the slow, obvious way.

Each test names the quantity and where its definition comes from; tolerances are set
far below the smallest error the test guards (stated per test). Written after the
mutation run of docs/mutation.md found these paths unpinned.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import constants

import fmcw_sim as fs
from fmcw_sim._src.core.impairments import quantize
from fmcw_sim._src.core.rd_direct import dirichlet


@pytest.mark.parametrize("n", [1, 2, 7, 16, 128, 129])
def test_dirichlet_kernel_is_the_sum_of_phasors(n):
    """D(f) = sum_{m < n} exp(j 2 pi f m) (the DFT of a rectangular window; Oppenheim &
    Schafer, Discrete-Time Signal Processing, 3rd ed., eq. 7.30), for f far outside
    [-1/2, 1/2) (where the period matters: D(f + 1) = D(f) for every n), at and next to
    integers (the 0/0 limit, D = n), for odd and even n. Tolerance 1e-9 n against
    errors of order n."""
    f = np.concatenate([np.linspace(-2.7, 3.3, 241), np.arange(-3, 4, dtype=float),
                        np.arange(-3, 4) + 1e-7, np.arange(-3, 4) - 3e-13, [0.5, -0.5, 1.5, 1 / n, -2 / n]])
    m = np.arange(n)
    want = np.exp(2j * np.pi * f[:, None] * m[None, :]).sum(axis=1)
    np.testing.assert_allclose(dirichlet(f, n), want, rtol=0, atol=1e-9 * n + 1e-12)
    assert dirichlet(np.float32(0.25), n).dtype == np.complex128  # evaluated in double whatever comes in


@pytest.mark.parametrize("bits", [1, 4, 12])
@pytest.mark.parametrize("full_scale", [1.0, 0.37, 25.0])
@pytest.mark.parametrize("dtype", [np.float64, np.float32, np.complex128, np.complex64])
def test_quantiser_levels_error_and_clipping(bits, full_scale, dtype):
    """A mid-rise quantiser of ``bits`` over [-A, A): step D = 2 A / 2^bits; every output
    is a level (k + 1/2) D with -2^(bits-1) <= k < 2^(bits-1); inside the range the error
    is at most D / 2; outside it clips to the outermost levels (Widrow & Kollar,
    Quantization Noise, 2008, ch. 1). I and Q are quantised each on its own; the dtype
    is kept. Guards a step off by a factor (any), I and Q mixed or conjugated, and a
    dtype that changes."""
    step = 2.0 * full_scale / 2**bits
    rng = np.random.default_rng(bits)
    inside = rng.uniform(-full_scale, full_scale * (1 - 1e-9), 400)
    outside = np.concatenate([rng.uniform(1.0, 3.0, 50), -rng.uniform(1.0, 3.0, 50)]) * full_scale
    if np.issubdtype(dtype, np.complexfloating):
        x = (inside + 1j * inside[::-1]).astype(dtype)
        y = quantize(x, bits=bits, full_scale=full_scale)
        assert y.dtype == dtype
        for part_x, part_y in ((x.real, y.real), (x.imag, y.imag)):
            _check_levels(part_x, part_y, step, bits, full_scale)
        c = (outside + 1j * outside[::-1]).astype(dtype)
        yc = quantize(c, bits=bits, full_scale=full_scale)
        top = full_scale - step / 2
        np.testing.assert_allclose(np.abs(yc.real), top, rtol=1e-6)
        np.testing.assert_allclose(np.abs(yc.imag), top, rtol=1e-6)
        assert (np.sign(yc.real) == np.sign(c.real)).all() and (np.sign(yc.imag) == np.sign(c.imag)).all()
    else:
        x = inside.astype(dtype)
        y = quantize(x, bits=bits, full_scale=full_scale)
        assert y.dtype == dtype
        _check_levels(x, y, step, bits, full_scale)
        yc = quantize(outside.astype(dtype), bits=bits, full_scale=full_scale)
        np.testing.assert_allclose(np.abs(yc), full_scale - step / 2, rtol=1e-6)
        assert (np.sign(yc) == np.sign(outside)).all()


def _check_levels(x, y, step, bits, full_scale):
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    k = y / step - 0.5
    tol = 1e-6 if y.dtype == np.float32 or abs(full_scale) > 1 else 1e-9
    np.testing.assert_allclose(k, np.round(k), atol=1e-4)  # every output is a level
    assert k.min() >= -(2 ** (bits - 1)) - 1e-6 and k.max() <= 2 ** (bits - 1) - 1 + 1e-6
    assert np.max(np.abs(y - x)) <= step / 2 * (1 + 1e-5) + tol


@pytest.mark.parametrize("preset", ["tef810x-paper", "openradar-xwr"])
def test_derived_quantities_report_their_closed_forms(preset):
    """``fmcw-sim info`` and the reports print ``RadarConfig.derived()``: every entry,
    by its exact name, against its closed form from the radar's inputs (c / (2 B),
    lambda / (4 T_c), k T0 F B_n in dBm, ...)."""
    r = fs.load_preset(preset)
    lam = constants.c / r.carrier_frequency_hz
    t_adc = r.samples_per_chirp / r.sample_rate_hz
    dr = constants.c / (2 * r.bandwidth_hz)
    n_fft = r.samples_per_chirp // 2 if r.sampling == "real" else r.samples_per_chirp
    bn = r.sample_rate_hz / 2 if r.sampling == "real" else r.sample_rate_hz
    want = {
        "wavelength_m": lam,
        "adc_duration_s": t_adc,
        "slope_hz_per_s": r.bandwidth_hz / t_adc,
        "range_resolution_m": dr,
        "max_range_m": n_fft * dr,
        "map_max_range_m": r.range_bins * dr,
        "velocity_resolution_mps": lam / (2 * r.chirps_per_frame * r.chirp_interval_s),
        "max_velocity_mps": lam / (4 * r.chirp_interval_s),
        "active_frame_duration_s": r.chirps_per_frame * r.chirp_interval_s,
        "frame_period_s": 1 / r.frame_rate_hz,
        "noise_power_dbm": 10 * np.log10(constants.k * 290.0 * 10 ** (r.noise_figure_db / 10) * bn) + 30,
        "n_channels": r.n_tx * r.n_rx,
    }
    got = r.derived()
    assert set(got) == set(want)
    for name, value in want.items():
        assert got[name] == pytest.approx(value, rel=1e-12), name
