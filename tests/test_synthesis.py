"""IF synthesis: the factorised evaluation against the direct formula, and invariants."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import constants

import fmcw_sim as fs
from fmcw_sim._src.core.synthesis import synthesize_if_direct
from fmcw_sim import chirp_offsets_s

from conftest import on_boresight, peak, point_scene


def _random_paths(rng, n_ch, n_chirps, n_paths, radar):
    amp = rng.uniform(0.1, 1.0, (n_ch, n_chirps, n_paths))
    delay = rng.uniform(0, 0.9 * radar.max_range_m, (n_ch, n_chirps, n_paths)) * 2 / constants.c
    dop = rng.uniform(-3, 3, (n_ch, n_chirps, n_paths)) * 2 * radar.max_velocity_mps / radar.wavelength_m
    return amp, delay, dop


@pytest.mark.parametrize("n_samples", [2, 7, 64, 100, 512])
@pytest.mark.parametrize("sampling", ["real", "complex"])
def test_factorised_synthesis_equals_direct_formula(n_samples, sampling):
    """The cumulative-product factorisation is exact to float64 rounding: relative
    error far below anything a 16-bit ADC or float32 output could show."""
    radar = fs.load_preset("tef810x-paper", samples_per_chirp=n_samples, sampling=sampling,
                           range_bins=n_samples // 2 if sampling == "real" else n_samples)
    rng = np.random.default_rng(1)
    amp, delay, dop = _random_paths(rng, 2, 5, 700, radar)  # > one chunk of paths
    kw = dict(carrier_frequency_hz=radar.carrier_frequency_hz, slope_hz_per_s=radar.slope_hz_per_s,
              sample_rate_hz=radar.sample_rate_hz, n_samples=n_samples, sampling=sampling)
    fast = fs.synthesize_if(amp, delay, dop, **kw)
    ref = synthesize_if_direct(amp, delay, dop, **kw)
    assert fast.shape == ref.shape == (2, 5, n_samples)
    assert np.max(np.abs(fast - ref)) <= 1e-11 * np.sum(amp, axis=-1).max()


def test_if_lowpass_removes_paths_beyond_unambiguous_range():
    radar = fs.load_preset("tef810x-paper")
    delay = np.array([[[1.01 * 2 * radar.max_range_m / constants.c]]])
    x = fs.synthesize_if(np.ones((1, 1, 1)), delay, np.zeros((1, 1, 1)),
                         carrier_frequency_hz=radar.carrier_frequency_hz, slope_hz_per_s=radar.slope_hz_per_s,
                         sample_rate_hz=radar.sample_rate_hz, n_samples=radar.samples_per_chirp, sampling="real")
    assert np.all(x == 0)
    # a real ADC's band ends at f_s / 2, half a complex one's: a path at 0.75 of the complex
    # band is filtered out of a real IF and kept in a complex one, by the fast synthesis
    # and by the reference evaluation alike
    kw = dict(carrier_frequency_hz=radar.carrier_frequency_hz, slope_hz_per_s=radar.slope_hz_per_s,
              sample_rate_hz=radar.sample_rate_hz, n_samples=radar.samples_per_chirp)
    mid = np.array([[[0.75 * radar.sample_rate_hz / radar.slope_hz_per_s]]])
    for fn in (fs.synthesize_if, synthesize_if_direct):
        assert np.all(fn(np.ones((1, 1, 1)), mid, np.zeros((1, 1, 1)), sampling="real", **kw) == 0)
        assert np.abs(fn(np.ones((1, 1, 1)), mid, np.zeros((1, 1, 1)), sampling="complex", **kw)).max() > 0.5



@pytest.mark.parametrize("sampling", ["real", "complex"])
def test_if_lowpass_edge_is_open_a_beat_at_the_edge_is_removed(sampling):
    """The ideal IF low-pass keeps beats S tau strictly below its edge (f_s / 2 real,
    f_s complex, or a given one): a beat exactly at the edge is the first ambiguous
    frequency (a real ADC's Nyquist bin, a complex one's wrap to 0 Hz) and is removed;
    the float just below it is kept. Powers of two make S tau exact: S = 2^40 Hz/s,
    f_s = 2^21 Hz, tau = edge / S."""
    from fmcw_sim._src.core.synthesis import if_lowpass

    slope, fs_hz = 2.0**40, 2.0**21
    edge = fs_hz / 2 if sampling == "real" else fs_hz
    for e_hz, want_edge in ((None, edge), (2.0**19, 2.0**19)):
        tau_at = want_edge / slope
        delay = np.array([[[tau_at, np.nextafter(tau_at, 0.0), 0.0]]])
        assert slope * delay[0, 0, 0] == want_edge  # exact
        got = if_lowpass(np.full((1, 1, 3), 2.5), delay, slope_hz_per_s=slope, sample_rate_hz=fs_hz,
                         sampling=sampling, edge_hz=e_hz)
        np.testing.assert_array_equal(got, [[[0.0, 2.5, 2.5]]])


def test_paths_must_share_one_three_dimensional_shape():
    """Paths are (n_channels, n_chirps, n_paths) arrays of one shape; arrays of two
    shapes, or of one shape that is not 3-D, are refused with the shapes named."""
    a = np.zeros((2, 3, 4))
    with pytest.raises(ValueError, match=r"one 3-D shape, got \[\(2, 3, 4\), \(2, 3, 5\)\]"):
        fs.Paths(a, a.copy(), np.zeros((2, 3, 5)))
    with pytest.raises(ValueError, match=r"one 3-D shape, got \[\(3, 4\)\]"):
        fs.Paths(np.zeros((3, 4)), np.zeros((3, 4)), np.zeros((3, 4)))
    assert fs.Paths(a, a.copy(), a.copy()).n_paths == 4

@settings(max_examples=15, deadline=None)
@given(r1=st.floats(1.0, 11.0), r2=st.floats(1.0, 11.0), v=st.floats(-6.0, 6.0))
def test_doppler_bin_does_not_depend_on_range(r1, r2, v):
    radar = fs.load_preset("tef810x-paper", position_m=[0, 0, 0])
    d = [peak(fs.render_frame(point_scene("tef810x-paper", [on_boresight(radar, r, v)], position_m=[0, 0, 0]),
                              0).rd_clean_db)[0] for r in (r1, r2)]
    assert d[0] == pytest.approx(d[1], abs=0.05)


@settings(max_examples=10, deadline=None)
@given(shift_frames=st.integers(1, 50_000), v=st.floats(-3.0, 3.0))
def test_time_shift_changes_phase_only(shift_frames, v):
    """Starting the same motion k frame periods later moves nothing in the map: the
    maps of frame k and of a scene shifted back by k periods agree to rounding,
    even 50 000 frames (40 min) in, where f_c * t ~ 2e14 cycles would ruin float64
    if the carrier phase were accumulated from time."""
    radar = fs.load_preset("tef810x-paper", position_m=[0, 0, 0])
    start = on_boresight(radar, 6.0, v)
    t = shift_frames * radar.frame_period_s
    late = dict(start, position_m=list(np.asarray(start["position_m"]) - np.asarray(start["velocity_mps"]) * t))
    a = fs.render_frame(point_scene("tef810x-paper", [start], position_m=[0, 0, 0]), 0)
    b = fs.render_frame(point_scene("tef810x-paper", [late], position_m=[0, 0, 0], frames=shift_frames + 1),
                        shift_frames)
    top = a.rd_clean_db > a.rd_clean_db.max() - 60
    assert np.max(np.abs(a.rd_clean_db[top] - b.rd_clean_db[top])) < 1e-3


def test_tdm_transmitters_chirp_in_turn():
    radar = fs.load_preset("openradar-xwr")
    dt = chirp_offsets_s(radar)
    assert dt.shape == (2, radar.chirps_per_frame)
    assert dt[1, 0] == pytest.approx(radar.chirp_interval_s / 2)
    assert np.allclose(np.diff(dt, axis=1), radar.chirp_interval_s)


def test_virtual_array_phase_follows_angle():
    """Channel-to-channel phase of a far target at azimuth theta on a half-wavelength
    virtual array is pi sin(theta) (monostatic ULA, Richards 2nd ed. §2.7)."""
    radar = fs.load_preset("openradar-xwr", position_m=[0, 0, 0])
    theta = np.deg2rad(20.0)
    r = 4.0
    scene = point_scene("openradar-xwr", [{"position_m": [r * np.cos(theta), r * np.sin(theta), 0.0]}],
                        position_m=[0, 0, 0])
    from fmcw_sim import AnalyticBackend

    paths = AnalyticBackend().paths(scene, 0.0).paths
    phase = 2 * np.pi * radar.carrier_frequency_hz * paths.delay_s[:, 0, 0]  # (8 channels,)
    step = np.angle(np.exp(-1j * np.diff(phase)))
    assert np.allclose(step, np.pi * np.sin(theta), atol=0.01)


@pytest.mark.parametrize("name", ["rect", "hann", "hamming", "blackman"])
def test_window_response_equals_the_dtft_of_the_periodic_window(name):
    """G(f) = sum_m w[m] exp(j 2 pi f m), evaluated by brute force for scipy's window."""
    from fmcw_sim._src.core.processing import window
    from fmcw_sim._src.core.rd_direct import window_dtft, window_response

    n = 64
    w = window(name, n)
    f = np.array([0.0, 0.0137, 0.25, 3.0 / n, -0.31, 0.5])
    k = np.arange(40)
    brute = np.exp(2j * np.pi * (f[:, None, None] - k[None, :, None] / n) * np.arange(n)) @ w
    np.testing.assert_allclose(window_dtft(name, n, f[:, None] - k / n), brute, atol=1e-9)
    np.testing.assert_allclose(window_response(name, n, f, 40), brute, atol=1e-9)
