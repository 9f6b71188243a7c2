"""Kernels against their definitions, evaluated here the slow, obvious way.

Each test names the quantity and where its definition comes from; tolerances are set
far below the smallest error the test guards (stated per test). Written after the
mutation run of docs/mutation.md found these paths unpinned.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import constants, integrate

import fmcw_sim as fs
from fmcw_sim._src.core.impairments import quantize
from fmcw_sim._src.core.rd_direct import dirichlet

from conftest import on_boresight, point_scene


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
        # 4 pi over the pattern integrated over the sphere, by quadrature (the code uses erf)
        "antenna_directivity_dbi": 10 * np.log10(4 * np.pi / integrate.dblquad(
            lambda el, az: np.exp(-4 * np.log(2) * ((az / np.radians(r.azimuth_beamwidth_deg)) ** 2
                                                    + (el / np.radians(r.elevation_beamwidth_deg)) ** 2)) * np.cos(el),
            -np.pi, np.pi, -np.pi / 2, np.pi / 2, epsabs=1e-12, epsrel=1e-12)[0]),
    }
    got = r.derived()
    assert set(got) == set(want)
    for name, value in want.items():
        assert got[name] == pytest.approx(value, rel=1e-12), name


# ------------------------------------------------------------------ slow-time STFT
@pytest.mark.parametrize("window", ["rect", "hann"])
@pytest.mark.parametrize("k", [0, 3, -5])
def test_stft_of_tones_reads_their_power_on_their_bins(window, k):
    """Range-summed, channel-averaged STFT (fmcw_sim._src.core.stft): a slow-time tone on an
    FFT bin k of the segment length reads its power |A|^2 at index n_fft // 2 + k (positive
    frequencies above the centre, numpy's fftshift), the window's coherent gain divided
    out; tones in two range bins add in power, two channels average. Segments start
    every ``hop`` chirps: floor((N - segment) / hop) + 1 of them."""
    from fmcw_sim._src.core.stft import slow_time_stft

    n_chirps, segment, hop, n_fft = 50, 16, 7, 16
    m = np.arange(n_chirps)
    tone = np.exp(2j * np.pi * k * m / segment)
    a, b = 0.3, 2.0  # amplitudes in range bins 0 and 2 of channel 0; channel 1 holds a at bin 1 only
    prof = np.zeros((2, n_chirps, 3), complex)
    prof[0, :, 0], prof[0, :, 2], prof[1, :, 1] = a * tone, b * tone, a * tone
    s = slow_time_stft(prof, window_name=window, segment=segment, hop=hop, n_fft=n_fft)
    assert s.shape == ((n_chirps - segment) // hop + 1, n_fft)
    want = ((a**2 + b**2) + a**2) / 2  # power summed over range, averaged over the 2 channels
    np.testing.assert_allclose(s[:, n_fft // 2 + k], want, rtol=1e-12)
    if window == "rect":  # a rectangular window leaks nothing from an on-bin tone
        others = np.delete(s, n_fft // 2 + k, axis=1)
        assert others.max() < 1e-20 * want


def test_stft_segments_start_every_hop_and_cover_the_last_full_segment():
    """A tone that switches on at chirp 30 appears in the segments that contain it and
    only in them (segment i covers chirps i*hop .. i*hop + segment - 1)."""
    from fmcw_sim._src.core.stft import slow_time_stft

    n_chirps, segment, hop = 40, 8, 4
    prof = np.zeros((1, n_chirps, 1), complex)
    prof[0, 30:, 0] = 1.0
    s = slow_time_stft(prof, window_name="rect", segment=segment, hop=hop, n_fft=segment)
    assert s.shape[0] == (n_chirps - segment) // hop + 1 == 9
    starts = np.arange(s.shape[0]) * hop
    covered = starts + segment > 30
    assert (s[covered].sum(axis=1) > 0).all() and (s[~covered].sum(axis=1) == 0).all()
    assert s[-1, segment // 2] == pytest.approx(1.0, rel=1e-12)  # the last segment (chirps 32..39) is all tone


# ------------------------------------------------------------------ phase noise
PN = dict(dbc_hz_at_100khz=-80.0, slope_db_per_decade=-20.0, floor_dbc_hz=-300.0)


def test_phase_noise_psd_is_the_power_law_through_100_khz():
    """L(f) = L(100 kHz) + slope log10(f / 100 kHz), never below the floor; at f -> 0 it
    stays finite (f clamped at 1e-12 Hz). Exact at 100 kHz and a decade either side."""
    from fmcw_sim._src.core.impairments import phase_noise_psd

    f = np.array([1e4, 1e5, 1e6, 0.5, 2.0])
    want = -80.0 - 20.0 * np.log10(f / 1e5)
    np.testing.assert_allclose(phase_noise_psd(f, **PN), want, rtol=0, atol=1e-12)
    assert phase_noise_psd(np.array([1e5]), **PN)[0] == -80.0
    assert phase_noise_psd(np.array([0.0]), **PN)[0] == pytest.approx(-80.0 - 20.0 * np.log10(1e-12 / 1e5))
    assert phase_noise_psd(np.array([1e12]), **{**PN, "floor_dbc_hz": -150.0})[0] == -150.0
    # float32 frequencies (a float32 grid) are evaluated in double precision: the same
    # closed form of the same numbers, to 1e-12 dB (a float32 log10 errs by ~1e-6 dB)
    f32 = np.array([1e4, 3e5, 7.7e6, 0.5, 2.0], np.float32)
    got = phase_noise_psd(f32, **PN)
    assert got.dtype == np.float64
    np.testing.assert_allclose(got, -80.0 - 20.0 * np.log10(f32.astype(np.float64) / 1e5), rtol=0, atol=1e-12)


@pytest.mark.parametrize("n", [64, 65])
def test_phase_noise_spectrum_has_no_dc_and_no_lone_nyquist_bin(n):
    """The phase process is real and zero-mean: its rfft spectrum has bin 0 = 0 and, for
    even n, the unpaired Nyquist bin = 0 too (odd n has none: its last bin is an ordinary
    one). Bins 1 .. have complex Gaussian values with E|X_k|^2 = 2 S_phi(f_k) df N^2 / 2."""
    from fmcw_sim._src.core.impairments import phase_noise_psd, phase_noise_spectrum

    fs_hz = 1e6
    x, f = phase_noise_spectrum(n, fs_hz, np.random.default_rng(0), **PN)
    np.testing.assert_allclose(f, np.fft.rfftfreq(n, 1 / fs_hz))
    assert x[0] == 0
    assert (x[-1] == 0) == (n % 2 == 0)
    assert np.all(x[1:len(x) - (n % 2 == 0)] != 0)  # every other bin carries noise
    draws = np.array([np.abs(phase_noise_spectrum(n, fs_hz, np.random.default_rng(s), **PN)[0]) ** 2
                      for s in range(2000)]).mean(axis=0)
    s_phi = 2 * 10 ** (phase_noise_psd(f, **PN) / 10)
    want = 2 * s_phi * (fs_hz / n) * n**2 / 4  # two unit-variance Gaussians times sigma^2 = S df N^2 / 4
    k = slice(1, -1)
    np.testing.assert_allclose(draws[k] / want[k], 1.0, atol=0.15)  # 2000 draws: 1/sqrt(2000) ~ 2 % per bin


@pytest.mark.parametrize("n", [64, 63])
def test_residual_phase_is_the_lo_phase_minus_its_delayed_copy(n):
    """phi(t) - phi(t - tau) for each delay: with tau a whole number d of samples the
    delayed copy of the (periodic, FFT-built) process is phi rolled by d, exactly; one row
    per delay, in order; odd and even n."""
    from fmcw_sim._src.core.impairments import phase_noise_spectrum, residual_phase

    fs_hz = 2e6
    x, f = phase_noise_spectrum(n, fs_hz, np.random.default_rng(1), **{**PN, "dbc_hz_at_100khz": -40.0})
    phi = np.fft.irfft(x, n=n)
    delays = np.array([3, 0, 10]) / fs_hz
    out = residual_phase(x, f, n, delays)
    assert out.shape == (3, n)
    for row, d in zip(out, (3, 0, 10)):
        np.testing.assert_allclose(row, phi - np.roll(phi, d), rtol=0, atol=1e-12 * np.abs(phi).max())
    single = residual_phase(x, f, n, 5 / fs_hz)
    assert single.shape == (1, n)
    np.testing.assert_allclose(single[0], phi - np.roll(phi, 5), rtol=0, atol=1e-12 * np.abs(phi).max())


# ------------------------------------------------------------------ ADC codes of a capture
@pytest.mark.parametrize("values, complex_, want", [
    ([0, 100, 32768, 65535], False, [0, 100, -32768, -1]),          # unsigned codes: two's complement
    ([0, 100, 32767], False, [0, 100, 32767]),                       # all fit int16: taken as signed
    ([-5, 3, 40000], False, [-5, 3, 40000]),                         # a negative code: signed (and as is)
    ([0.5, 40000.0], False, [0.5, 40000.0]),                         # not integral: not codes
    ([0, 70000], False, [0, 70000]),                                 # past 65535: not uint16
    ([1 + 40000j, 32768 + 2j], True, [1 - 25536j, -32768 + 2j]),     # I and Q each as uint16
    ([3 + 4j, -1 + 32767j], True, [3 + 4j, -1 + 32767j]),
])
def test_auto_codes_detect_unsigned_adc_words(values, complex_, want):
    """TI captures store 16-bit ADC words, either signed or as their unsigned bit pattern.
    ``auto`` reads them as unsigned (and maps them to two's complement: 65535 -> -1,
    32768 -> -32768) only when every I and Q value is an integer in [0, 65535] and one
    exceeds 32767 (else no unsigned reading is needed, or none is possible)."""
    from fmcw_sim._src.measured import _codes

    a = np.array(values, dtype=complex if complex_ else float)
    got = _codes(a, "auto")
    assert got.dtype == (np.complex128 if complex_ else np.float64)
    np.testing.assert_array_equal(got, np.array(want, dtype=got.dtype))
    np.testing.assert_array_equal(_codes(a, "signed"), a.astype(got.dtype))


# ------------------------------------------------------------------ the front end in signal order
@pytest.mark.parametrize("preset", ["tef810x-paper", "openradar-xwr"])
def test_front_end_impairments_apply_in_signal_order(preset):
    """fidelity.impair: leakage and DC add at the mixer, IQ imbalance acts on the analogue
    I/Q paths, the ADC quantises last. Each stage against its own definition: DC of power
    P (real: d = sqrt(P); complex: d = sqrt(P / 2) (1 + j), |d|^2 = P), leakage a tone of
    power P at the beat frequency S 2 R / c, the IQ model of the kernel test, a
    quantiser of full scale A = sqrt(2 P_fs)."""
    from fmcw_sim._src.core.impairments import iq_imbalance, quantize
    from fmcw_sim._src.fidelity import impair

    radar = fs.load_preset(preset)
    complex_ = radar.sampling == "complex"
    rng = np.random.default_rng(0)
    shape = (radar.n_channels, 3, radar.samples_per_chirp)
    x = rng.standard_normal(shape) * 1e-5
    if complex_:
        x = x + 1j * rng.standard_normal(shape) * 1e-5

    def sc(**imp):
        return fs.scene_from_dict({"radar": {"preset": preset}, "frames": 1, "fidelity": "chirp", "impairments": imp})

    p = 10 ** ((-40.0 - 30) / 10)
    d = np.sqrt(p / 2) * (1 + 1j) if complex_ else np.sqrt(p)
    np.testing.assert_allclose(impair(sc(dc_offset_dbm=-40.0), x), x + d, rtol=1e-12)
    assert abs(d) ** 2 == pytest.approx(p, rel=1e-12)

    leak = impair(sc(leakage={"power_dbm": -30.0, "range_m": 0.4}), np.zeros(shape, x.dtype))
    beat_hz = radar.slope_hz_per_s * 2 * 0.4 / constants.c
    t = np.arange(radar.samples_per_chirp) / radar.sample_rate_hz
    fit = np.exp(-2j * np.pi * beat_hz * t)  # project each chirp onto the beat tone
    if complex_:
        amp = np.abs((leak * fit).mean(axis=-1))
        np.testing.assert_allclose(amp, np.sqrt(10 ** ((-30.0 - 30) / 10)), rtol=0.02)
    else:  # a real tone of power P: amplitude sqrt(2 P), its positive-frequency half sqrt(2 P) / 2
        amp = np.abs((leak * fit).mean(axis=-1))
        np.testing.assert_allclose(amp, np.sqrt(2 * 10 ** ((-30.0 - 30) / 10)) / 2, rtol=0.05)
    assert np.ptp(amp) < 1e-9 * amp.max()  # the same on every channel and chirp

    if complex_:
        iq = {"gain_db": 0.8, "phase_deg": 4.0}
        np.testing.assert_allclose(impair(sc(iq_imbalance=iq), x), iq_imbalance(x, **iq), rtol=1e-12)
    adc = {"bits": 10, "full_scale_dbm": -20.0}
    a_fs = np.sqrt(2 * 10 ** ((-20.0 - 30) / 10))
    np.testing.assert_array_equal(impair(sc(adc=adc), x), quantize(x, bits=10, full_scale=a_fs))
    # all at once, in order: DC before the quantiser (a DC of a tenth of a step survives only so)
    both = impair(sc(dc_offset_dbm=-40.0, adc=adc), x)
    np.testing.assert_array_equal(both, quantize(x + d, bits=10, full_scale=a_fs))
    if complex_:
        allq = impair(sc(dc_offset_dbm=-40.0, iq_imbalance=iq, adc=adc), x)
        np.testing.assert_array_equal(allq, quantize(iq_imbalance(x + d, **iq), bits=10, full_scale=a_fs))


# ------------------------------------------------------------------ the walker's label point
@pytest.mark.parametrize("height_m, speed_mps, arms_swing", [(1.75, 1.4, True), (1.55, 0.6, False), (1.95, 2.2, True)])
def test_torso_centre_is_the_middle_of_the_full_models_torso_segment(height_m, speed_mps, arms_swing):
    """The label reference point (core.walker.torso_centre, the trunk alone) is the middle
    of the torso segment pelvis -> neck of the full 17-joint Boulic model
    (walker_joints), at every phase, phases outside [0, 1) included (the gait is
    periodic): to 1e-12 m. Its mean height lies within 0.67-0.73 H (Winter, Biomechanics
    and Motor Control of Human Movement, 4th ed., Table 4.1: trunk between the greater
    trochanter at 0.530 H and the shoulder at 0.818 H)."""
    from fmcw_sim._src.core import walker as w

    phase = np.concatenate([np.linspace(0, 1, 48, endpoint=False), [1.25, -0.4, 7.9]])
    j = w.walker_joints(height_m, speed_mps, phase, arms_swing=arms_swing)
    mid = 0.5 * (j[:, w.JOINTS.index("pelvis")] + j[:, w.JOINTS.index("neck")])
    got = w.torso_centre(height_m, speed_mps, phase, arms_swing=arms_swing)
    np.testing.assert_allclose(got, mid, rtol=0, atol=1e-12)
    assert 0.67 < got[:48, 2].mean() / height_m < 0.73


# 40 paths: more than the chirps, 3 blocks of the direct sum; or through delay nodes (many moving paths)
@pytest.mark.parametrize("n_paths, chirps, direct", [(2, None, True), (40, 16, True), (40, 16, False)])
def test_phase_noise_delta_is_each_paths_if_times_its_residual_phase(n_paths, chirps, direct, monkeypatch):
    """fidelity.phase_noise_delta against the two models it joins, each pinned above by
    closed forms: every path's IF as the shared synthesis makes it (synthesize_if, one path
    at a time) times e^{j dphi_p(t)} - 1, with dphi_p = phi(t) - phi(t - tau_p) of one LO
    phase process over the frame (residual_phase, tau_p at the middle chirp), sampled at
    each chirp's own start time. Complex sampling, two moving paths, 3 chirps' spacing;
    to 1e-9 of the delta's scale (the IF frequency or phase being off by a fraction of a
    cycle is a difference of order 1)."""
    from fmcw_sim._src.core.impairments import phase_noise_spectrum, residual_phase
    from fmcw_sim._src.core.paths import Paths
    from fmcw_sim._src.core.synthesis import if_lowpass, synthesize_if
    from fmcw_sim._src.fidelity import phase_noise_delta
    from fmcw_sim._src.timing import chirp_offsets_s

    pn = {"dbc_hz_at_100khz": -60.0, "slope_db_per_decade": -20.0, "floor_dbc_hz": -120.0}
    extra = {} if chirps is None else {"chirps_per_frame": chirps}
    sc = fs.scene_from_dict({"radar": {"preset": "openradar-xwr", **extra}, "frames": 1, "fidelity": "chirp",
                             "impairments": {"phase_noise": pn}})
    radar = sc.radar
    n_ch, n_c, n_s = radar.n_channels, radar.chirps_per_frame, radar.samples_per_chirp
    chirp = np.arange(n_c)[None, :, None]
    tau0 = np.linspace(8e-9, 35e-9, n_paths)  # 1.2 .. 5.2 m: inside the 6.2 m unambiguous range
    delay = np.broadcast_to(tau0[None, None, :] - 2 * 3.0 / constants.c * radar.chirp_interval_s * chirp,
                            (n_ch, n_c, n_paths)).copy()
    fd0 = np.linspace(2 * 3.0 / radar.wavelength_m, -900.0, n_paths)
    doppler = np.broadcast_to(fd0[None, None, :], (n_ch, n_c, n_paths)).copy()
    amp = np.broadcast_to(np.linspace(1e-4, 3e-5, n_paths)[None, None, :], (n_ch, n_c, n_paths)).copy()
    paths = Paths(amp, delay, doppler)
    if direct:  # every path summed on its own, not through delay nodes
        from fmcw_sim._src import fidelity

        monkeypatch.setattr(fidelity, "_phase_noise_moving", lambda *a: fidelity._phase_noise_direct(*a[:-1]))
    got = phase_noise_delta(sc, paths, np.random.default_rng(11))

    dt = chirp_offsets_s(radar)
    idx = np.rint(dt * radar.sample_rate_hz).astype(np.int64)[..., None] + np.arange(n_s)
    n = 1 << int(np.ceil(np.log2(idx.max() + 1)))
    spectrum, f = phase_noise_spectrum(n, radar.sample_rate_hz, np.random.default_rng(11), **pn)
    want = np.zeros((n_ch, n_c, n_s), complex)
    tx = np.arange(n_ch) // radar.n_rx
    for p in range(n_paths):
        x = synthesize_if(amp[..., p:p + 1], delay[..., p:p + 1], doppler[..., p:p + 1], n_samples=n_s,
                          carrier_frequency_hz=radar.carrier_frequency_hz, slope_hz_per_s=radar.slope_hz_per_s,
                          sample_rate_hz=radar.sample_rate_hz, sampling="complex")
        dphi = residual_phase(spectrum, f, n, delay[0, n_c // 2, p])[0]
        want += x * (np.exp(1j * dphi[idx[tx]]) - 1.0)
    scale = np.abs(want).max()
    assert scale > 0
    # many moving paths go through delay nodes in single precision (complex64 signals, float32
    # modulation): ~1e-7 of the largest term, -140 dB; the direct sum is float64
    np.testing.assert_allclose(got, want, rtol=0, atol=(1e-9 if direct else 1e-6) * scale)
    # every path is inside the IF band and contributes (none is filtered away)
    assert (if_lowpass(amp, delay, slope_hz_per_s=radar.slope_hz_per_s, sample_rate_hz=radar.sample_rate_hz,
                       sampling="complex") > 0).all()


@pytest.mark.parametrize("interval_samples", [None, 513])  # 513: the frame's last sample index is 1024 = 2^10
def test_phase_noise_delta_of_a_real_adc_is_root_two_times_the_real_part_inside_its_band(interval_samples):
    """A real ADC samples sqrt(2) Re of the complex IF (synthesize_if's convention: the
    same power per tone as complex sampling), and its IF band ends at f_s / 2 (half the
    complex band): the phase-noise delta of a real-sampled tef810x-paper radar is
    sqrt(2) Re of the complex-sampled delta of the paths inside f_s / 2 only (a path
    at 0.75 of the complex range, past the real edge, adds nothing). Also with a chirp
    interval of 513 samples and 2 chirps, where the frame's last sample index, 1024,
    is a power of two: the phase process must be drawn on a grid of at least 1025
    samples."""
    from fmcw_sim._src.core.paths import Paths
    from fmcw_sim._src.fidelity import phase_noise_delta

    pn = {"dbc_hz_at_100khz": -60.0, "slope_db_per_decade": -20.0, "floor_dbc_hz": -120.0}
    base = fs.load_preset("tef810x-paper")
    extra = {} if interval_samples is None else {"chirps_per_frame": 2,
                                                 "chirp_interval_s": interval_samples / base.sample_rate_hz}

    def delta(sampling, keep):
        radar = {"preset": "tef810x-paper", "sampling": sampling, **extra}
        if sampling == "real":
            radar["range_bins"] = base.samples_per_chirp // 2
        sc = fs.scene_from_dict({"radar": radar, "frames": 1, "fidelity": "chirp", "noise": {"thermal": False},
                                 "impairments": {"phase_noise": pn}})
        r = sc.radar
        f_edge = r.sample_rate_hz  # complex band
        tau = np.array([0.2, 0.4, 0.75])[keep] * f_edge / r.slope_hz_per_s
        n_ch, n_c = r.n_channels, r.chirps_per_frame
        sh = (n_ch, n_c, len(tau))
        paths = Paths(np.full(sh, 1e-4), np.broadcast_to(tau, sh).copy(), np.full(sh, 300.0))
        return phase_noise_delta(sc, paths, np.random.default_rng(4))

    real = delta("real", slice(None))
    inside = delta("complex", slice(0, 2))  # 0.2 and 0.4 of f_s: inside the real band's 0.5
    assert np.isrealobj(real) and np.abs(inside).max() > 0
    np.testing.assert_allclose(real, np.sqrt(2.0) * inside.real, rtol=0, atol=1e-9 * np.abs(inside).max())


# ------------------------------------------------------------------ every window, rd-direct and chirp
@pytest.mark.parametrize("window", ["rect", "hamming", "blackman"])
@pytest.mark.parametrize("level", ["rd-direct", "chirp"])
def test_a_bin_centred_target_reads_the_radar_equation_with_every_window(window, level):
    """P_r = P_t G^2 lambda^2 sigma / ((4 pi)^3 R^4) (Skolnik, Radar Handbook, eq. 1.1) at
    the target's bin, whatever the window: the maps divide each window's coherent gain
    (sum w = c0 N for a cosine-sum window) out. Hann's c0 = c1 = 1/2 hides a c1 for c0;
    Hamming (0.54, 0.46) and Blackman (0.42, 0.5, 0.08) do not. Complex sampling (no
    mirror image); a stationary target on a range bin: to 0.01 dB."""
    radar = fs.load_preset("openradar-xwr")
    r = 23 * radar.range_resolution_m
    sc = point_scene("openradar-xwr", [on_boresight(radar, r, 0.0, rcs_dbsm=0.0)], window=window)
    sc = sc.with_overrides(fidelity=level)
    rd = fs.render_frame(sc, 0).rd_clean_db
    rr = sc.radar
    p_r = rr.tx_power_w * rr.antenna_gain_linear**2 * rr.wavelength_m**2 / ((4 * np.pi) ** 3 * r**4)
    assert rd.max() == pytest.approx(10 * np.log10(p_r) + 30, abs=0.01)


@pytest.mark.parametrize("window", ["hann", "hamming", "blackman"])
def test_noise_floor_of_every_window_at_rd_direct(window):
    """White noise of power sigma^2 = k T0 F f_s per complex sample reads, per map bin,
    sigma^2 sum(w_r^2) sum(w_d^2) / (sum(w_r) sum(w_d))^2 (each FFT's noise gain over its
    coherent gain squared; Harris, Proc. IEEE 66(1), 1978, eq. 13), averaged over the
    channels (a mean of C independent powers: same mean). rd-direct draws this noise in
    the spectral domain: its mean over 2 x 256 x 128 bins x 1 frame, to 0.1 dB."""
    from fmcw_sim._src.core.processing import window as win

    sc = point_scene("openradar-xwr", [], thermal=True, window=window).with_overrides(fidelity="rd-direct")
    rr = sc.radar
    sigma2 = constants.k * 290.0 * 10 ** (rr.noise_figure_db / 10) * rr.sample_rate_hz
    wr, wd = win(window, rr.samples_per_chirp), win(window, rr.chirps_per_frame)
    want = sigma2 * (wr**2).sum() * (wd**2).sum() / (wr.sum() * wd.sum()) ** 2
    noise = np.mean(10 ** ((fs.render_frame(sc, 0).rd_db - 30) / 10))
    assert 10 * np.log10(noise / want) == pytest.approx(0.0, abs=0.1)


# ---------------------------------------------------------------------------------------
# rd-direct's closed-form spectrum against the FFT of the IF samples it stands for


def _fft_of_tones(a, p0, mu, nu, *, window, sampling, n_chirps, n_samples, range_bins):
    """The windowed 2-D FFT of frame-constant tones a exp(j 2 pi (p0 + mu m + nu k)),
    built sample by sample (a real ADC keeps sqrt(2) Re, as the synthesis does)."""
    from fmcw_sim._src.core.processing import range_doppler_spectrum

    m = np.arange(n_chirps)[:, None, None]
    k = np.arange(n_samples)[None, :, None]
    s = np.sum(a * np.exp(2j * np.pi * (p0 + mu * m + nu * k)), axis=-1)  # (n_chirps, n_samples)
    cube = np.sqrt(2.0) * s.real if sampling == "real" else s
    return range_doppler_spectrum(cube[None], window_name=window, sampling=sampling, range_bins=range_bins)[0]


@pytest.mark.parametrize("window", ["rect", "hann", "hamming", "blackman"])
@pytest.mark.parametrize("sampling", ["real", "complex"])
@pytest.mark.parametrize("n_chirps,n_samples", [(8, 512), (7, 511)])
def test_rd_direct_spectrum_is_the_fft_of_its_tones_mirrors_included(window, sampling, n_chirps, n_samples):
    """Tones 40 bins from DC and 40 bins from Nyquist (where a real ADC's mirror image at
    -nu, or 1 - nu, lies 40 bins outside the map's edge, inside every window's cutoff:
    MIRROR_CUTOFF_BINS), and one on the last Doppler bin and range bin 25, exactly on
    its bins: the closed form (Dirichlet kernels of the cosine-sum windows) must equal
    the FFT to rounding, phase included. A mirror left out would leave its sidelobe in
    the first bins: Hann's at 40 bins is ~ 1 / (pi 40^3) = 5e-6 of the peak, far above
    rounding (1e-12)."""
    from fmcw_sim._src.core.rd_direct import rd_direct_spectrum

    n = n_samples
    nu = np.array([40.3 / n, 0.5 - 40.3 / n, 25.0 / n])
    mu = np.array([0.13, -0.31, (n_chirps - 1 - n_chirps // 2) / n_chirps])  # the last: the last Doppler bin
    a = np.array([1.0, 0.7, 0.3])
    p0 = np.array([0.1, 0.45, 0.2])
    range_bins = n // 2 if sampling == "real" else n
    want = _fft_of_tones(a, p0, mu, nu, window=window, sampling=sampling, n_chirps=n_chirps, n_samples=n,
                         range_bins=range_bins)
    got = rd_direct_spectrum(a[None], p0[None], mu[None], nu[None], window_name=window, n_chirps=n_chirps,
                             n_samples=n, range_bins=range_bins, sampling=sampling)[0]
    assert got.shape == want.shape
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * np.abs(want).max())


@pytest.mark.parametrize("window", ["hann", "blackman"])
def test_a_real_adcs_mirror_beyond_the_cutoff_is_below_a_millionth_of_the_peak(window):
    """Past MIRROR_CUTOFF_BINS (Hann 72, Blackman 55 bins between the mirror image and the
    map's nearest bin) the mirror is left out; what it would have added is below 1e-6 of
    the peak amplitude anywhere in the map (the bound the constant states: Hann's far
    sidelobes are ~ 1 / (pi k^3), 8.5e-7 at 72 bins), and nothing else differs."""
    from fmcw_sim._src.core.rd_direct import MIRROR_CUTOFF_BINS, rd_direct_spectrum

    n, n_chirps = 512, 8
    nu = np.array([(MIRROR_CUTOFF_BINS[window] + 0.5) / n])  # just past the cutoff, between bins
    a, p0, mu = np.array([1.0]), np.array([0.3]), np.array([0.11])
    want = _fft_of_tones(a, p0, mu, nu, window=window, sampling="real", n_chirps=n_chirps, n_samples=n,
                         range_bins=n // 2)
    got = rd_direct_spectrum(a[None], p0[None], mu[None], nu[None], window_name=window, n_chirps=n_chirps,
                             n_samples=n, range_bins=n // 2, sampling="real")[0]
    err = np.abs(got - want).max() / np.abs(want).max()
    assert 1e-12 < err < 1e-6


def test_an_if_passband_below_the_nyquist_edge_removes_the_paths_past_it():
    """if_passband_hz is an ideal IF low-pass: a path whose beat frequency S tau reaches
    the edge is removed, one below it is kept at full amplitude (not the default edge
    f_s / 2 of a real ADC, which would keep both)."""
    from fmcw_sim._src.core.synthesis import synthesize_if

    fs_hz, slope, n = 10e6, 30e12, 256
    beats = np.array([50.0, 80.0]) / n * fs_hz  # on bins 50 and 80; edge at bin 64: the first kept, the second removed
    tau = (beats / slope).reshape(1, 1, 2)
    kw = dict(carrier_frequency_hz=77e9, slope_hz_per_s=slope, sample_rate_hz=fs_hz, n_samples=n,
              sampling="complex")
    amp, dop = np.ones((1, 1, 2)), np.zeros((1, 1, 2))
    x = synthesize_if(amp, tau, dop, if_passband_hz=0.25 * fs_hz, **kw)[0, 0]
    spec = np.abs(np.fft.fft(x)) / n
    k = np.round(beats / fs_hz * n).astype(int)
    assert spec[k[0]] == pytest.approx(1.0, abs=1e-9)  # the kept tone, a bin-centred unit phasor
    assert spec[k[1]] < 1e-3
    both = np.abs(np.fft.fft(synthesize_if(amp, tau, dop, **kw)[0, 0])) / n  # default edge f_s: both kept
    assert both[k[1]] == pytest.approx(1.0, abs=1e-9)


# ---------------------------------------------------------------------------------------
# walker and cyclist geometry: Boulic's numbers, and directions that are directions


def test_an_arm_that_does_not_swing_keeps_boulics_10_degree_elbow():
    """arms_swing=False: the upper arm hangs 3 degrees forward and the forearm bends 10
    degrees more at the elbow (the walker docstring's figures): the angle between upper
    arm and forearm is 10 degrees, and between the upper arm and the trunk's downward
    axis (neck to pelvis) 3 degrees, on both sides at every phase."""
    from fmcw_sim._src.core.walker import JOINTS, walker_joints

    def angle(a, b):
        return np.degrees(np.arccos(np.sum(a * b, -1) / np.linalg.norm(a, axis=-1) / np.linalg.norm(b, axis=-1)))

    j = walker_joints(1.8, 1.3, np.linspace(0.0, 1.0, 9), arms_swing=False)
    idx = {n: i for i, n in enumerate(JOINTS)}
    down = j[:, idx["pelvis"]] - j[:, idx["neck"]]
    for side in "lr":
        upper = j[:, idx[f"{side}_elbow"]] - j[:, idx[f"{side}_shoulder"]]
        fore = j[:, idx[f"{side}_hand"]] - j[:, idx[f"{side}_elbow"]]
        np.testing.assert_allclose(angle(upper, fore), 10.0, atol=1e-9)
        np.testing.assert_allclose(angle(upper, down), 3.0, atol=1e-6)


@pytest.mark.parametrize("rv", [0.3, 0.45, 0.8])
def test_pelvis_lateral_and_forward_swings_follow_boulics_amplitudes(rv):
    """Boulic (1990): the pelvis translates laterally by A_L = -0.128 rv^2 + 0.128 rv and
    forwards by A_F = -0.084 rv^2 + 0.084 rv (units of the leg length H_t = 0.491 H) for
    rv < 0.5, and by 0.032 and 0.021 H_t above. The half peak-to-peak excursion of the
    pelvis joint over a cycle is that amplitude (the forward one at twice the cadence)."""
    from fmcw_sim._src.core.walker import JOINTS, walker_joints

    height = 1.75
    ht = 0.491 * height
    speed = rv * ht
    a_l = 0.032 if rv > 0.5 else -0.128 * rv**2 + 0.128 * rv
    a_f = 0.021 if rv > 0.5 else -0.084 * rv**2 + 0.084 * rv
    p = walker_joints(height, speed, np.linspace(0.0, 1.0, 4001)[:-1])[:, JOINTS.index("pelvis")]
    assert np.ptp(p[:, 1]) / 2 == pytest.approx(a_l * ht, rel=1e-5)
    assert np.ptp(p[:, 0]) / 2 == pytest.approx(a_f * ht, rel=1e-5)


def test_a_zero_length_segment_has_a_zero_axis_not_nan():
    """Coincident joints (a degenerate pose) give a segment without direction: its axis is
    the zero vector, never NaN (the RCS formulas then see no aspect), and nothing warns."""
    from fmcw_sim._src.core.walker import JOINTS, segment_geometry

    joints = np.zeros((len(JOINTS), 3))
    _, axes, _, _ = segment_geometry(joints, 1.8)
    assert np.all(axes == 0.0)


def test_every_cyclist_scatterer_axis_is_a_unit_vector():
    """The part RCS formulas take the aspect as the angle between a part's axis and the
    line of sight: every axis (frame tubes, cranks, rim tangents, spoke radii, the
    rider's segments) has unit length, whatever the time."""
    from fmcw_sim._src.core.cyclist import cyclist_points

    pts = cyclist_points(np.linspace(0.0, 0.5, 7), speed_mps=5.0, wheel_radius_m=0.34, n_spokes=3,
                         gear_ratio=2.0, coasting=False, rider_height_m=1.8)
    np.testing.assert_allclose(np.linalg.norm(pts["axes"], axis=-1), 1.0, atol=1e-12)


# ---------------------------------------------------------------------------------------
# phase noise: the residual's variance, and the paths it may leave out


def test_residual_phase_variance_is_the_closed_form_and_the_realised_variance():
    """Var[phi(t) - phi(t - tau)] = int S_phi(f) 4 sin^2(pi f tau) df. On the -20 dB/decade
    law S_phi = 2 10^(L100/10) (1e5 / f)^2 with f tau << 1 the integrand is the constant
    8 pi^2 tau^2 10^(L100/10) 1e10, so the variance is that times the band f_s/n .. f_s/2
    (the floor, -150 dBc/Hz, adds < 1e-4 of it). The phase processes that
    phase_noise_spectrum draws have that variance on average (200 draws, within 4 %)."""
    from fmcw_sim._src.core.impairments import phase_noise_spectrum, residual_phase, residual_phase_variance

    pn = {"dbc_hz_at_100khz": -80.0, "slope_db_per_decade": -20.0, "floor_dbc_hz": -150.0}
    fs_hz, n = 5e6, 1 << 14
    taus = np.array([2e-9, 10e-9])
    closed = 8 * np.pi**2 * taus**2 * 10 ** (-8.0) * 1e10 * (fs_hz / 2 - fs_hz / n)
    v = residual_phase_variance(taus, fs_hz=fs_hz, n=n, **pn)
    np.testing.assert_allclose(v, closed, rtol=2e-3)
    rng = np.random.default_rng(3)
    acc = np.zeros(taus.size)
    for _ in range(200):
        spectrum, f = phase_noise_spectrum(n, fs_hz, rng, **pn)
        acc += np.mean(residual_phase(spectrum, f, n, taus) ** 2, axis=-1) / 200
    np.testing.assert_allclose(acc, v, rtol=0.04)


def test_residual_phase_variance_of_a_flat_spectrum_at_long_delays():
    """Where f tau is not small the integrand oscillates: for a flat S_phi = 2 10^(L/10)
    (slope 0, floor = L) the integral is 2 S [(f2 - f1) - (sin 2 pi f2 tau - sin 2 pi f1 tau)
    / (2 pi tau)] over f1 = f_s / n .. f2 = f_s / 2, at 0.2-3 us (30-450 m; up to 8 cycles
    of sin^2 over the band): within 1e-4 (the quadrature's 2048 log-spaced points give
    3e-5 at 3 us)."""
    from fmcw_sim._src.core.impairments import residual_phase_variance

    fs_hz, n, level = 5.12e6, 512, -90.0
    f1, f2, s_phi = fs_hz / n, fs_hz / 2, 2 * 10 ** (level / 10)
    taus = np.array([2e-7, 1e-6, 3e-6])
    closed = 2 * s_phi * ((f2 - f1) - (np.sin(2 * np.pi * f2 * taus) - np.sin(2 * np.pi * f1 * taus))
                          / (2 * np.pi * taus))
    v = residual_phase_variance(taus, fs_hz=fs_hz, n=n, dbc_hz_at_100khz=level, slope_db_per_decade=0.0,
                                floor_dbc_hz=level)
    np.testing.assert_allclose(v, closed, rtol=1e-4)


@pytest.mark.parametrize("thermal", [True, False])
def test_phase_noise_leaves_out_only_what_stays_below_a_thousandth_of_the_noise(thermal, monkeypatch):
    """With thermal noise on, the weakest paths' phase-noise terms are left out while they
    stay below PN_NEGLIGIBLE_FRACTION (1e-3) of the thermal noise power per sample: the
    left-out part of the exact delta has at most that power. With thermal noise off there
    is no floor to hide under and every path is kept (the exact delta)."""
    from fmcw_sim._src import fidelity
    from fmcw_sim._src.core.paths import Paths

    pn = {"dbc_hz_at_100khz": -70.0, "slope_db_per_decade": -20.0, "floor_dbc_hz": -140.0}
    sc = fs.scene_from_dict({"radar": {"preset": "openradar-xwr", "chirps_per_frame": 16}, "frames": 1,
                             "fidelity": "chirp", "noise": {"thermal": thermal}, "impairments": {"phase_noise": pn}})
    radar = sc.radar
    n_ch, n_c = radar.n_channels, radar.chirps_per_frame
    rng = np.random.default_rng(5)
    n_paths = 120
    tau = rng.uniform(5e-9, 38e-9, n_paths)  # inside the 6.2 m unambiguous range
    amp = np.sqrt(radar.noise_power_w) * 10 ** rng.uniform(-1.0, 3.0, n_paths)  # -20 .. +60 dB over the noise
    amp[0] = 1e-4  # one strong return
    shape = (n_ch, n_c, n_paths)
    paths = Paths(np.broadcast_to(amp, shape).copy(), np.broadcast_to(tau, shape).copy(),
                  np.broadcast_to(rng.uniform(-500, 500, n_paths), shape).copy())
    got = fidelity.phase_noise_delta(sc, paths, np.random.default_rng(2))
    monkeypatch.setattr(fidelity, "PN_NEGLIGIBLE_FRACTION", 0.0)
    exact = fidelity.phase_noise_delta(sc, paths, np.random.default_rng(2))
    if not thermal:
        np.testing.assert_array_equal(got, exact)
        return
    left_out = np.mean(np.abs(exact - got) ** 2)
    assert 0 < left_out <= 1e-3 * radar.noise_power_w


def test_point_paths_hold_their_power_inside_min_range_and_their_doppler_near_the_radar():
    """The radar equation's 1 / R^4 is held at min_range_m (default one wavelength) so a
    scatterer at the antenna stays finite: one at 0.2 m reads what one at 0.5 m does
    when min_range_m is 0.5. The Doppler is -2 v_r / lambda at every range, 0.2 m
    included (the radial rate dR/dt = d.v / R, guarded only at R = 0)."""
    from fmcw_sim._src.core.paths import point_scatterer_paths

    lam, o = 0.0039, np.zeros((1, 3))
    pos = np.array([[0.2, 0, 0], [0.5, 0, 0], [3.0, 0, 0]])[None, None]
    vel = np.array([[2.0, 0, 0]] * 3)[None, None]
    p = point_scatterer_paths(pos, vel, np.ones(3), o, o, wavelength_m=lam, tx_power_w=1e-3, antenna_gain=1.0,
                              min_range_m=0.5)
    a = p.amplitude[0, 0]
    assert a[0] == pytest.approx(a[1], rel=1e-12)
    assert a[1] / a[2] == pytest.approx((3.0 / 0.5) ** 2, rel=1e-12)  # sqrt of the 1 / R^4 ratio
    np.testing.assert_allclose(p.doppler_hz[0, 0], -2 * 2.0 / lam, rtol=1e-12)


def test_point_paths_doppler_is_the_radial_rate_at_one_metre_and_zero_on_the_antenna():
    """f_D = -(dR_t/dt + dR_r/dt) / lambda with dR/dt = d.v / R (Skolnik, eq. 1.1's
    bistatic geometry differentiated): a scatterer exactly 1 m from a co-located
    transmitter and receiver, closing at 1.5 m/s, reads +2 * 1.5 / lambda (R = 1 is an
    exact float, so no special value of R may change the rate). One exactly on the
    antenna has no defined direction; the documented convention is a rate of 0, so a
    Doppler of 0, whatever its velocity."""
    from fmcw_sim._src.core.paths import point_scatterer_paths

    lam, o = 0.0039, np.zeros((1, 3))
    pos = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0]])[None, None]
    vel = np.array([[0.0, -1.5, 0.0], [0.7, 0.3, -0.2]])[None, None]
    p = point_scatterer_paths(pos, vel, np.ones(2), o, o, wavelength_m=lam, tx_power_w=1e-3, antenna_gain=1.0)
    assert p.doppler_hz[0, 0, 0] == pytest.approx(2 * 1.5 / lam, rel=1e-12)
    assert p.doppler_hz[0, 0, 1] == 0.0
    assert p.delay_s[0, 0, 0] == pytest.approx(2.0 / constants.c, rel=1e-15)


@pytest.mark.parametrize("dtype", [np.float32, np.int64])
def test_point_paths_of_float32_or_integer_geometry_are_computed_in_double_precision(dtype):
    """Positions, velocities, RCS and antenna centres given as float32 (a float32 dataset
    column) or as integers (metres typed by hand): the radar equation's amplitudes,
    delays and Dopplers come out in float64, equal to those of the same numbers widened to float64
    to 1e-12. Float32 arithmetic would put a 23 m one-way range 1e-6 m off (2^-24
    relative, IEEE 754 binary32): 3e-3 rad of the 77 GHz carrier's phase; integer
    arithmetic cannot hold the radial rate at all (and NumPy 2 keeps a Python float times
    a float32 array in float32, NEP 50, so the gain times a float32 RCS would round)."""
    from fmcw_sim._src.core.paths import point_scatterer_paths

    lam = constants.c / 77e9
    rng = np.random.default_rng(4)
    def draw(lo, hi, shape):  # values that the input dtype holds exactly, as float64
        if dtype is np.float32:
            return rng.uniform(lo, hi, shape).astype(np.float32).astype(np.float64)
        return rng.integers(lo, hi + 1, shape).astype(np.float64)

    pos64, vel64, rcs64 = draw(-20, 20, (2, 3, 4, 3)), draw(-3, 3, (2, 3, 4, 3)), draw(1, 5, 4)
    tx64 = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 1.0]])
    rx64 = np.array([[1.0, 0.0, 0.0], [3.0, 0.0, 0.0], [5.0, 0.0, 1.0]])
    kw = dict(wavelength_m=lam, tx_power_w=1e-3, antenna_gain=10.0)
    want = point_scatterer_paths(pos64, vel64, rcs64, tx64, rx64, **kw)
    got = point_scatterer_paths(pos64.astype(dtype), vel64.astype(dtype), rcs64.astype(dtype), tx64.astype(dtype),
                                rx64.astype(dtype), **kw)
    for g, w in zip((got.amplitude, got.delay_s, got.doppler_hz), (want.amplitude, want.delay_s, want.doppler_hz)):
        assert g.dtype == np.float64
        np.testing.assert_allclose(g, w, rtol=1e-12, atol=0)


@pytest.mark.parametrize("window", ["rect", "hann", "hamming", "blackman"])
@pytest.mark.parametrize("sampling", ["complex", "real"])
@pytest.mark.parametrize("dtype", [np.complex128, np.complex64])
def test_spectral_noise_has_the_windowed_fft_chains_power_per_bin(window, sampling, dtype):
    """Thermal noise drawn in the RD domain (rd-direct) against the closed form of the
    windowed FFT chain: white noise of power P_n per sample through a cosine-sum window
    (coefficients c_k) has sum w^2 = n (c0^2 + sum_k c_k^2 / 2) per axis; divided by
    the coherent gains (c0 M)(c0 N) of both axes, the mean power per bin is
    P_n (c0^2 + sum c_k^2 / 2)^2 / (c0^4 M N), twice that for a real ADC (the one-sided
    sqrt 2 scaling). In single precision as in double (the float32 draw viewed as
    complex64), to 5 % over 40 x 32 x 32 bins (the window correlates neighbours: fewer
    independent ones)."""
    from fmcw_sim._src.core.rd_direct import COSINE_SUM, spectral_noise

    m, n, r, p_n = 32, 64, 32, 2.0
    c = COSINE_SUM[window]
    x = spectral_noise((40, m, r), noise_power_w=p_n, window_name=window, n_chirps=m, n_samples=n, range_bins=r,
                       sampling=sampling, rng=np.random.default_rng(0), dtype=dtype)
    assert x.dtype == dtype and x.shape == (40, m, r)
    g = c[0] ** 2 + sum(ck**2 for ck in c[1:]) / 2
    want = p_n * g**2 / (c[0] ** 4 * m * n) * (2.0 if sampling == "real" else 1.0)
    assert np.mean(np.abs(x.astype(np.complex128)) ** 2) == pytest.approx(want, rel=0.05)


# ------------------------------------------------------------------ precision
# Part tables and phases may arrive as float32 (a user's arrays, a float32 dataset
# column). The kernels compute in double precision whatever their inputs' dtype: at
# 77 GHz a 0.4 m segment's k L = 2 pi L / lambda is 645 rad, and float32 (relative
# error 2^-24 = 6e-8, IEEE 754 binary32) puts it 4e-5 rad off, which moves the sinc's
# nulls; the same numbers widened to float64 must give the same answer to 1e-12.
LAMBDA_77 = constants.c / 77e9


@pytest.mark.parametrize("which", ["radius", "length"])
@pytest.mark.parametrize("kind", ["cylinder", "barrel"])
def test_part_rcs_of_float32_sizes_is_computed_in_double_precision(kind, which):
    """Cylinder sigma = k a L^2 cos(psi) sinc^2(k L sin psi) and the barrel's lobe and
    edge (core/rcs.py's module docstring) for float32 radii or lengths equal the same
    sizes given as float64, to 1e-12 relative, over aspects from broadside to 80 deg."""
    from fmcw_sim._src.core.rcs import barrel_rcs_m2, cylinder_rcs_m2

    psi = np.deg2rad(np.linspace(0.0, 80.0, 41))
    axis = np.stack([np.sin(psi), np.zeros_like(psi), np.cos(psi)], -1)  # tilted by psi off the normal
    los = np.broadcast_to([1.0, 0.0, 0.0], axis.shape)
    radius = np.full(psi.shape, 0.0437, np.float32)
    length = np.full(psi.shape, 0.4123, np.float32)
    f32 = {"radius": radius, "length": length}
    f64 = {k: v.astype(np.float64) for k, v in f32.items()}
    mixed = {k: (v if k == which else v.astype(np.float64)) for k, v in f32.items()}

    def sigma(sizes):
        if kind == "cylinder":
            return cylinder_rcs_m2(axis, los, sizes["radius"], sizes["length"], LAMBDA_77)
        return barrel_rcs_m2(axis, los, sizes["radius"], sizes["length"], LAMBDA_77, np.deg2rad(15.0))

    want = sigma(f64)
    assert want.dtype == np.float64 and np.all(want > 0)
    np.testing.assert_allclose(sigma(mixed), want, rtol=1e-12, atol=0)


def test_torso_centre_and_joints_of_float32_phases_are_computed_in_double_precision():
    """The torso's centre and every joint (Boulic's walker; core/walker.py) at float32
    gait-cycle phases equal those at the same phases given as float64, to 1e-12 m: the
    swings are evaluated in double precision whatever the phases' dtype. The joints'
    default is Boulic's walker with swinging arms (arms_swing=True)."""
    from fmcw_sim._src.core.walker import torso_centre, walker_joints

    ph32 = np.linspace(0.0, 3.0, 97, dtype=np.float32) + np.float32(0.0137)
    ph64 = ph32.astype(np.float64)
    for fn in (torso_centre, walker_joints):
        got, want = fn(1.8, 1.4, ph32), fn(1.8, 1.4, ph64)
        assert got.dtype == np.float64
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(walker_joints(1.8, 1.4, ph64), walker_joints(1.8, 1.4, ph64, arms_swing=True))
    assert not np.array_equal(walker_joints(1.8, 1.4, ph64), walker_joints(1.8, 1.4, ph64, arms_swing=False))


@pytest.mark.parametrize("reach", [1e-3, 0.01, 0.3, 0.5, 0.8199, 0.82, 0.9, 2.0])
def test_two_link_joint_keeps_the_first_links_length_at_any_reach(reach):
    """The middle joint of a two-link chain (a rider's knee between hip and pedal, an
    elbow) solves the law of cosines on a reach clipped to [|l1 - l2|, l1 + l2]: for any
    end point, reachable or not (a pedal past the stretched leg, or closer than the
    folded one), the joint lies l1 from the root, to rounding (1e-12 m; an unclipped
    reach puts it 0.1 m off at 2 m, a clip 1e-9 past l1 + l2 by 5e-10 m). Within reach
    it also lies l2 from the end. (An end on the root, reach 0, has no direction.)"""
    from fmcw_sim._src.core.cyclist import _two_link

    l1, l2 = 0.45, 0.37  # two unequal links, as a thigh and a shank
    root = np.array([0.1, -0.2, 1.0])
    direction = np.array([0.6, 0.0, -0.8])
    end = root + reach * direction
    knee = _two_link(root, end, l1, l2, np.array([1.0, 0.0, 0.3]))
    assert np.all(np.isfinite(knee))
    assert np.linalg.norm(knee - root) == pytest.approx(l1, abs=1e-12)
    if l1 - l2 + 1e-6 < reach < l1 + l2 - 1e-6:
        assert np.linalg.norm(knee - end) == pytest.approx(l2, abs=1e-9)


def test_cyclist_points_of_float32_times_and_the_default_phases():
    """The cyclist's scatterers at float32 times equal those at the same times given as
    float64, to 1e-12 m: the wheel and crank angles phase - omega t are evaluated in
    double precision (omega t of a 5 m/s wheel reaches 15 rad in a second, where float32
    errs by 1e-6 rad, 0.3 um at the rim). Without phases given, the crank and the wheel
    start at angle 0, as the documented defaults say."""
    from fmcw_sim._src.core.cyclist import cyclist_points

    kw = dict(speed_mps=5.0, wheel_radius_m=0.34, n_spokes=3, gear_ratio=2.0, coasting=False, rider_height_m=1.8)
    t32 = np.linspace(0.0, 1.3, 11, dtype=np.float32) + np.float32(0.0123)
    got = cyclist_points(t32, **kw, crank_phase_rad=0.4, wheel_phase_rad=-0.7)["positions"]
    want = cyclist_points(t32.astype(np.float64), **kw, crank_phase_rad=0.4, wheel_phase_rad=-0.7)["positions"]
    assert got.dtype == np.float64
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    t = t32.astype(np.float64)
    np.testing.assert_array_equal(cyclist_points(t, **kw)["positions"],
                                  cyclist_points(t, **kw, crank_phase_rad=0.0, wheel_phase_rad=0.0)["positions"])


@pytest.mark.parametrize("reference", [None, 0, 6, 8])
def test_if_frame_is_exact_at_its_reference_chirp(reference):
    """synthesize_if_frame holds every path's IF frequency at that of one reference chirp
    (default: the middle one, n // 2) and keeps each chirp's phase at its centre exact:
    at the reference chirp it is synthesize_if itself (to 1e-9 of the peak); chirps away
    from it carry the error of the range migration in between (here 3 bins over the
    frame, so the far chirps are off by more than 1e-3)."""
    from fmcw_sim._src.core.synthesis import synthesize_if, synthesize_if_frame

    n_chirps, n_samples, fs, slope = 9, 64, 10e6, 30e12
    bin_delay = fs / (slope * n_samples)  # one range bin of delay
    c = np.arange(n_chirps)
    delay = (np.array([12.3, 25.7])[None, :] + 3.0 * c[:, None] / (n_chirps - 1)) * bin_delay
    kw = dict(carrier_frequency_hz=77e9, slope_hz_per_s=slope, sample_rate_hz=fs, n_samples=n_samples,
              sampling="complex")
    amp, dop = np.ones((1, n_chirps, 2)), np.full((1, n_chirps, 2), 1.5e3)
    exact = synthesize_if(amp, delay[None], dop, **kw)
    frame = synthesize_if_frame(amp, delay[None], dop, reference_chirp=reference, **kw)
    k = n_chirps // 2 if reference is None else reference
    peak = np.abs(exact).max()
    np.testing.assert_allclose(frame[:, k], exact[:, k], rtol=0, atol=1e-9 * peak)
    far = 0 if k > n_chirps // 2 else n_chirps - 1
    assert np.abs(frame[:, far] - exact[:, far]).max() > 1e-3 * peak


@pytest.mark.parametrize("sampling", ["complex", "real"])
def test_sampled_if_in_single_precision_is_the_double_precision_signal(sampling):
    """The `sample` level's reference synthesis in complex64 (a scene's precision:
    float32): complex path amplitudes (a ray tracer's, with their phases) keep their
    phase, a complex ADC gives complex64 samples and a real one float32 (sqrt 2 Re),
    and every sample lies within float32 rounding of the complex128 synthesis: the
    phase, reduced mod 1 cycle before its float32 cast, errs by <= half an ulp of 2 pi
    (2.4e-7 rad), the exponential and the products by about 3 x 2^-24 (1.8e-7), and
    sqrt 2 Re scales a real ADC's: bound 6e-7 of the path amplitude sum (seen: 1.7e-7)."""
    from fmcw_sim._src.core.synthesis import synthesize_if_sampled

    rng = np.random.default_rng(11)
    n_ch, n_chirps, n_paths, n_s = 2, 3, 4, 32
    amp = (rng.uniform(0.5, 1.0, (n_ch, n_chirps, n_s, n_paths))
           * np.exp(2j * np.pi * rng.uniform(size=(n_ch, n_chirps, n_s, n_paths))))
    delay = np.broadcast_to(rng.uniform(0.1e-6, 0.5e-6, (1, 1, 1, n_paths)), amp.shape).copy()
    delay += 1e-12 * np.arange(n_s)[None, None, :, None]  # a delay that changes within the chirp
    kw = dict(carrier_frequency_hz=77e9, slope_hz_per_s=20e12, sample_rate_hz=20e6, sampling=sampling)
    ref = synthesize_if_sampled(amp, delay, dtype=np.complex128, **kw)
    single = synthesize_if_sampled(amp, delay, dtype=np.complex64, **kw)
    assert single.dtype == (np.complex64 if sampling == "complex" else np.float32)
    assert single.shape == ref.shape == (n_ch, n_chirps, n_s)
    bound = 6e-7 * np.abs(amp).sum(axis=-1)
    assert np.all(np.abs(single - ref) <= bound)
    assert np.abs(ref).max() > 1.0  # paths of amplitude 0.5-1 add up: a signal, not zeros


def test_window_response_of_float32_frequencies_is_double_precision():
    """The closed-form windowed DFT at float32 tone frequencies (a float32 scene's path
    table) equals that at the same frequencies widened to float64, to 1e-12 of n: the
    phase pi f (n - 1) of a 256-sample window reaches 800 rad, where float32 errs by
    5e-5 rad."""
    from fmcw_sim._src.core.rd_direct import window_response

    f32 = np.array([0.0123, 0.2501, -0.4377, 0.1, 1.3], np.float32)
    for name in ("rect", "hann"):
        got = window_response(name, 256, f32, 256)
        want = window_response(name, 256, f32.astype(np.float64), 256)
        assert got.dtype == np.complex128
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * 256)


@pytest.mark.parametrize("rv", [0.15, 0.35, 0.5, 0.8, 1.6])
def test_the_pelvis_sways_over_the_stance_leg_and_the_trunk_leans_by_boulics_tilt(rv):
    """Boulic (1990), the trunk: the lateral translation A_L sin(2 pi (t - 0.1)) has its
    extreme at t = 0.35, mid-stance of the right leg (t = 0 is the right heel strike):
    there the pelvis is over the stance leg, displaced towards the right hip by |A_L| H_t,
    at every speed (Boulic's printed slow-walk formula has the opposite sign, which would
    put it over the swinging leg); the translations are continuous across rv = 0.5. The
    upper body leans forward by a_tilt (1 - sin(2 pi (2t - 0.1))) degrees, a_tilt = 2
    above rv = 0.5 and -8 rv^2 + 8 rv below: its angle from the vertical spans
    [0, 2 a_tilt] over a cycle (sampled at 4 000 phases: within 1e-4 deg)."""
    from fmcw_sim._src.core.walker import JOINTS, walker_joints

    height = 1.75
    ht = 0.491 * height
    a_l = 0.032 if rv > 0.5 else -0.128 * rv**2 + 0.128 * rv
    a_tilt = 2.0 if rv > 0.5 else -8 * rv**2 + 8 * rv
    j = walker_joints(height, rv * ht, np.array([0.35]))[0]
    pelvis, r_hip = j[JOINTS.index("pelvis")], j[JOINTS.index("r_hip")]
    assert r_hip[1] < 0 and pelvis[1] == pytest.approx(-a_l * ht, abs=1e-12)
    t = np.linspace(0.0, 1.0, 4001)[:-1]
    j = walker_joints(height, rv * ht, t)
    d = j[:, JOINTS.index("neck")] - j[:, JOINTS.index("pelvis")]
    lean = np.degrees(np.arccos(d[:, 2] / np.linalg.norm(d, axis=-1)))
    assert lean.min() == pytest.approx(0.0, abs=1e-4) and lean.max() == pytest.approx(2 * a_tilt, abs=1e-4)
    if rv == 0.5:  # the slow and fast formulas meet: no jump in the pelvis's path
        below = walker_joints(height, (0.5 - 1e-9) * ht, t)[:, JOINTS.index("pelvis")]
        above = walker_joints(height, (0.5 + 1e-9) * ht, t)[:, JOINTS.index("pelvis")]
        np.testing.assert_allclose(below, above, rtol=0, atol=1e-8)


@pytest.mark.parametrize("speed", [0.0, 0.4, 1.4, 2.6])
def test_gait_cycle_is_boulics(speed):
    """Boulic et al. (1990): leg length H_t = 0.491 H, RV = V / H_t, relative cycle
    length RL_c = 1.346 sqrt(RV), cycle D_c = RL_c / RV, support D_s = 0.752 D_c - 0.143,
    relative support D_s / D_c; standing (V = 0): RV 0 and an infinite cycle and support
    (the flexion curves at RV = 0 do not depend on the relative support)."""
    from fmcw_sim._src.core.walker import gait_cycle

    height = 1.75
    ht = 0.491 * height
    g = gait_cycle(height, speed)
    assert set(g) == {"leg_length_m", "rv", "relative_cycle_length", "cycle_s", "support_s", "relative_support"}
    assert g["leg_length_m"] == pytest.approx(ht, rel=1e-15)
    if speed == 0.0:
        assert g["rv"] == 0.0 and g["relative_cycle_length"] == 0.0
        assert g["cycle_s"] == np.inf and g["support_s"] == np.inf
        return
    rv = speed / ht
    rlc = 1.346 * np.sqrt(rv)
    dc = rlc / rv
    ds = 0.752 * dc - 0.143
    want = {"rv": rv, "relative_cycle_length": rlc, "cycle_s": dc, "support_s": ds, "relative_support": ds / dc}
    for key, value in want.items():
        assert g[key] == pytest.approx(value, rel=1e-12), key


def test_end_on_aspect_survives_rounding_of_unit_vectors():
    """sin psi = |axis . line of sight| for unit vectors is at most 1, but their float64
    dot product can round above it (here 1 + 2^-52 for a vector with itself): it is
    clipped to 1, so the end-on cylinder and barrel (cos psi = sqrt(1 - sin^2 psi) = 0)
    return exactly 0, not NaN."""
    from fmcw_sim._src.core.rcs import barrel_rcs_m2, cylinder_rcs_m2, sin_psi

    v = np.array([0.7696741376445092, 0.0800898974604638, -0.6333935034131261])
    assert v @ v > 1.0  # the rounding this guards against
    assert sin_psi(v, v) == 1.0
    assert cylinder_rcs_m2(v, v, 0.05, 0.4, LAMBDA_77) == 0.0
    assert barrel_rcs_m2(v, v, 0.05, 0.4, LAMBDA_77, np.deg2rad(15.0)) == 0.0


@pytest.mark.parametrize("dtype, real_dtype", [(np.complex64, np.float32), (np.complex128, np.float64)])
def test_a_real_adcs_if_keeps_the_scenes_precision(dtype, real_dtype):
    """A real ADC's IF (sqrt 2 Re of the complex synthesis) stays in the precision the
    scene asked for: float32 from a complex64 synthesis, float64 from complex128 (a
    float64 cube from a float32 scene would double its memory and every FFT's cost)."""
    from fmcw_sim._src.core.synthesis import synthesize_if

    rng = np.random.default_rng(0)
    amp, dop = np.ones((1, 2, 3)), np.zeros((1, 2, 3))
    delay = rng.uniform(0.1e-6, 0.4e-6, (1, 2, 3))
    x = synthesize_if(amp, delay, dop, carrier_frequency_hz=77e9, slope_hz_per_s=20e12, sample_rate_hz=20e6,
                      n_samples=16, sampling="real", dtype=dtype)
    assert x.dtype == real_dtype and x.shape == (1, 2, 16)
