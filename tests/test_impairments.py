"""Front-end impairments, each against its closed form; all off unless a scene asks."""

from __future__ import annotations

import numpy as np
import pytest

import fmcw_sim as fs
from fmcw_sim._src.core.impairments import (full_scale_amplitude, image_rejection_db, iq_imbalance,
                                            phase_noise_psd, phase_noise_spectrum, quantize, residual_phase)


def scene(preset="tef810x-paper", targets=(), thermal=False, **imp):
    return fs.scene_from_dict({"radar": {"preset": preset}, "frames": 1, "fidelity": "chirp",
                               "noise": {"thermal": thermal}, "targets": list(targets), "impairments": imp})


@pytest.mark.parametrize("preset", ["tef810x-paper", "openradar-xwr"])
def test_dc_offset_reads_its_power_at_zero_range_and_zero_doppler(preset):
    """A constant d at every sample: range bin 0, zero Doppler. A real ADC's one-sided
    spectrum counts a tone once at +f (scaled by sqrt 2 for its -f half); DC has no
    other half, so it reads 2 d^2: +3.01 dB. Complex sampling reads |d|^2."""
    f = fs.render_frame(scene(preset, dc_offset_dbm=-60.0), 0)
    radar = fs.load_preset(preset)
    expected = -60.0 + (10 * np.log10(2) if radar.sampling == "real" else 0.0)
    assert f.rd_db[radar.n_doppler // 2, 0] == pytest.approx(expected, abs=1e-6)
    assert (f.rd_clean_db <= fs.db.MAP_FLOOR_DB).all()  # clean maps stay the targets' own


@pytest.mark.parametrize("preset", ["tef810x-paper", "openradar-xwr"])
def test_leakage_is_a_static_return_of_its_power_at_its_range(preset):
    """TX-to-RX leakage at exactly one range bin (delay 1/B: beat f_s/N) reads its power there."""
    radar = fs.load_preset(preset)
    f = fs.render_frame(scene(preset, leakage={"power_dbm": -50.0, "range_m": radar.range_resolution_m}), 0)
    assert f.rd_db[radar.n_doppler // 2, 1] == pytest.approx(-50.0, abs=1e-3)
    assert np.unravel_index(np.argmax(f.rd_db), f.rd_db.shape) == (radar.n_doppler // 2, 1)


def test_quantisation_noise_is_delta_squared_over_twelve():
    """Bennett 1948: uniform error of variance Delta^2/12 when the signal spans many steps."""
    rng = np.random.default_rng(1)
    a_fs = 1.0
    x = rng.normal(0.0, 0.1, 400_000)
    for bits in (8, 10, 12):
        step = 2 * a_fs / 2**bits
        err = quantize(x, bits=bits, full_scale=a_fs) - x
        assert np.var(err) == pytest.approx(step**2 / 12, rel=0.02)


def test_full_scale_sine_sqnr_and_clipping():
    """SQNR of a full-scale sine: 6.02 N + 1.76 dB; past full scale the output clips."""
    n = np.arange(1 << 16)
    for bits in (8, 12):
        x = np.sin(2 * np.pi * 0.1234567 * n + 0.3)
        e = quantize(x, bits=bits, full_scale=1.0) - x
        sqnr = 10 * np.log10(np.mean(x**2) / np.mean(e**2))
        assert sqnr == pytest.approx(6.02 * bits + 1.76, abs=0.3)
    big = quantize(3.0 * np.sin(2 * np.pi * 0.01 * n), bits=8, full_scale=1.0)
    assert big.max() == pytest.approx(1.0 - 2.0 / 2**8 / 2) and big.min() == pytest.approx(-1.0 + 2.0 / 2**8 / 2)
    assert full_scale_amplitude(0.0) == pytest.approx(np.sqrt(2e-3))  # 0 dBm sine: peak sqrt(2 P)


@pytest.mark.parametrize("gain_db, phase_deg", [(0.5, 0.0), (0.0, 3.0), (1.0, 5.0)])
def test_iq_imbalance_image_at_the_rejection_ratio(gain_db, phase_deg):
    """A tone at +f gets an image at -f; IRR = (1 + 2 g cos phi + g^2) / (1 - 2 g cos phi + g^2)
    (Razavi, RF Microelectronics, eq. 4.47)."""
    g, phi = 10 ** (gain_db / 20), np.deg2rad(phase_deg)
    irr = 10 * np.log10((1 + 2 * g * np.cos(phi) + g * g) / (1 - 2 * g * np.cos(phi) + g * g))
    assert image_rejection_db(gain_db, phase_deg) == pytest.approx(irr, abs=1e-9)
    n = 256
    x = np.exp(2j * np.pi * 20 * np.arange(n) / n)
    spec = np.abs(np.fft.fft(iq_imbalance(x, gain_db=gain_db, phase_deg=phase_deg))) ** 2
    assert 10 * np.log10(spec[20] / spec[n - 20]) == pytest.approx(irr, abs=1e-6)


def test_impairments_are_off_unless_asked_and_auto_skips_rd_direct():
    plain = fs.scene_from_dict({"radar": {"preset": "tef810x-paper"}, "frames": 1})
    assert plain.impairments is None and "impairments" not in plain.to_dict()
    still = fs.scene_from_dict({"radar": {"preset": "tef810x-paper"}, "frames": 1, "fidelity": "auto",
                                "targets": [{"type": "point", "position_m": [6.0, 0.0, 1.0]}],
                                "impairments": {"dc_offset_dbm": -80.0}})
    assert fs.predict_errors(still).pick(0.5)[0] == "rd-direct"
    assert fs.resolve(still).level == "rd-direct"  # a DC offset is a tone rd-direct writes itself
    for imp, why in (({"phase_noise": {"dbc_hz_at_100khz": -90.0}}, "phase noise acts on IF samples"),
                     ({"adc": {"bits": 8, "full_scale_dbm": -10.0}}, "the thermal noise")):
        res = fs.resolve(still.with_overrides(impairments=imp))
        assert res.level == "frame" and f"(rd-direct skipped: {why}" in res.level_reason


@pytest.mark.parametrize("imp, extra, field", [
    ({"adc": {"bits": 0, "full_scale_dbm": 0.0}}, {}, "impairments.adc.bits"),
    ({"adc": {"bits": 12}}, {}, "impairments.adc.full_scale_dbm"),
    ({"iq_imbalance": {"gain_db": 1.0}}, {}, "impairments.iq_imbalance"),  # tef810x-paper samples real
    ({"iq_imbalance": {"phase_deg": 90.0}}, {"radar": {"preset": "openradar-xwr"}},
     "impairments.iq_imbalance.phase_deg"),
    ({"leakage": {"power_dbm": -40.0, "range_m": -1.0}}, {}, "impairments.leakage.range_m"),
    ({"dc_offset_dbm": float("nan")}, {}, "impairments.dc_offset_dbm"),
    ({"phase_noise": {"dbc_hz_at_100khz": -90.0}}, {"fidelity": "rd-direct"}, "impairments.phase_noise"),
    ({"adc": {"bits": 8, "full_scale_dbm": -10.0}}, {"fidelity": "rd-direct"}, "impairments.adc"),
    ({"phase_noise": {"slope_db_per_decade": 10.0}}, {}, "impairments.phase_noise.slope_db_per_decade"),
    ({"phase_noise": {"dbc_hz_at_100khz": -90.0, "floor_dbc_hz": -80.0}}, {}, "impairments.phase_noise.floor_dbc_hz"),
    ({"phase_noise": {"dbc_hz_at_100khz": 0.0}}, {}, "impairments.phase_noise.dbc_hz_at_100khz"),
])
def test_bad_impairments_name_the_field(imp, extra, field):
    doc = {"radar": {"preset": "tef810x-paper"}, "frames": 1, "impairments": imp, **extra}
    with pytest.raises(fs.ConfigError) as info:
        fs.scene_from_dict(doc)
    assert info.value.field == field


PN = dict(dbc_hz_at_100khz=-80.0, slope_db_per_decade=-20.0, floor_dbc_hz=-130.0)


def test_phase_noise_process_has_its_psd_and_range_correlation():
    """Var(phi) = integral of S_phi = 2 L(f); the dechirped residual phi(t) - phi(t - tau)
    has PSD S_phi(f) 4 sin^2(pi f tau) (the range-correlation effect: Budge & Burt, IEEE
    Trans. AES 29(2), 1993). Checked over 300 realisations to 5 %."""
    n, fs = 1 << 14, 5.12e6
    rng = np.random.default_rng(3)
    f = np.fft.rfftfreq(n, 1 / fs)[1:n // 2]
    s_phi = 2 * 10 ** (phase_noise_psd(f, **PN) / 10)
    df = fs / n
    for tau in (20e-9, 80e-9):
        phis, res = [], []
        for _ in range(300):
            x, fk = phase_noise_spectrum(n, fs, rng, **PN)
            phis.append(np.var(np.fft.irfft(x, n=n)))
            res.append(np.var(residual_phase(x, fk, n, np.array([tau]))[0]))
        assert np.mean(phis) == pytest.approx(np.sum(s_phi) * df, rel=0.05)
        assert np.mean(res) == pytest.approx(np.sum(s_phi * 4 * np.sin(np.pi * f * tau) ** 2) * df, rel=0.05)


def test_phase_noise_keeps_power_and_grows_with_range():
    """A unit-modulus phase keeps a return's power; what it spreads out of the target's
    box grows with the delay as 4 sin^2(pi f tau) ~ tau^2 (+12 dB from 2 m to 8 m)."""
    def spread(r):
        sc = scene(targets=[{"type": "point", "position_m": [r, 0.0, 1.0], "rcs_dbsm": 10.0}],
                   phase_noise={"dbc_hz_at_100khz": -70.0, "floor_dbc_hz": -200.0, "slope_db_per_decade": -20.0})
        f = fs.render_frame(sc, 0)
        clean, noisy = 10 ** (f.rd_clean_db / 10.0), 10 ** (f.rd_db / 10.0)
        assert noisy.sum() == pytest.approx(clean.sum(), rel=2e-3)
        mask = fs.boxes.box_mask(f.boxes, f.rd_db.shape, dilate=2)
        return 10 * np.log10(np.clip(noisy - clean, 0, None)[~mask].sum() / noisy[mask].sum())
    assert spread(8.0) - spread(2.0) == pytest.approx(20 * np.log10(4.0), abs=3.0)


@pytest.mark.parametrize("preset", ["tef810x-paper", "openradar-xwr"])
def test_phase_noise_with_nothing_in_view_adds_nothing(preset):
    """An empty scene has no path for the LO's phase to modulate: the noisy map is the
    thermal one alone, drawn as without phase noise (a drawn front end with phase noise
    and a sequence of 0 objects once raised here)."""
    pn = {"dbc_hz_at_100khz": -80.0}
    with_pn = fs.render_frame(scene(preset, thermal=True, phase_noise=pn), 0)
    plain = fs.render_frame(fs.scene_from_dict({"radar": {"preset": preset}, "frames": 1, "fidelity": "chirp"}), 0)
    np.testing.assert_array_equal(with_pn.rd_db, plain.rd_db)


def test_phase_noise_of_a_later_frame_follows_the_target_there():
    """Frame k's phase noise acts on the paths at t = k T_f: a point leaving 2 m at
    4 m/s is at 2 + 4 k T_f in frame k (4.0 m in frame 10 of the paper preset,
    T_f = 50 ms), and what the noise spreads out of its box grows as tau^2 (+6.0 dB
    from 2 m; the test above). Each frame draws its own phase process, so the levels
    agree to the 3 dB of that test."""
    radar = fs.load_preset("tef810x-paper")
    k, v, r0 = 10, 4.0, 2.0
    sc = fs.scene_from_dict({"radar": {"preset": "tef810x-paper"}, "frames": k + 1, "fidelity": "chirp",
                             "noise": {"thermal": False},
                             "targets": [{"type": "point", "position_m": [r0, 0.0, 1.0], "velocity_mps": [v, 0.0, 0.0],
                                          "rcs_dbsm": 10.0}],
                             "impairments": {"phase_noise": {"dbc_hz_at_100khz": -70.0, "floor_dbc_hz": -200.0,
                                                             "slope_db_per_decade": -20.0}}})

    def spread(frame):
        f = fs.render_frame(sc, frame)
        clean, noisy = 10 ** (f.rd_clean_db / 10.0), 10 ** (f.rd_db / 10.0)
        mask = fs.boxes.box_mask(f.boxes, f.rd_db.shape, dilate=2)
        return 10 * np.log10(np.clip(noisy - clean, 0, None)[~mask].sum() / noisy[mask].sum())

    r_k = r0 + v * k * radar.frame_period_s
    assert spread(k) - spread(0) == pytest.approx(20 * np.log10(r_k / r0), abs=3.0)


@pytest.mark.parametrize("preset", ["tef810x-paper", "openradar-xwr"])
def test_thermal_and_phase_noise_add_each_from_its_own_stream(preset):
    """The noisy IF cube is clean + thermal noise + the phase-noise term
    sum_p x_p (exp(j dphi_p) - 1): two independent processes, each drawn from its own
    stream (seed, sequence, frame), so the cube with both is the sum of the cubes with
    one each, sample by sample (to float64 rounding), whichever the preset."""
    pn = {"dbc_hz_at_100khz": -70.0, "floor_dbc_hz": -200.0, "slope_db_per_decade": -20.0}
    target = {"type": "point", "position_m": [4.0, 0.3, 1.0], "velocity_mps": [1.0, 0.0, 0.0], "rcs_dbsm": 10.0}

    def cubes(thermal, phase_noise):
        sc = fs.scene_from_dict({"radar": {"preset": preset}, "frames": 1, "fidelity": "chirp", "seed": 5,
                                 "noise": {"thermal": thermal}, "targets": [target],
                                 "impairments": {"phase_noise": pn} if phase_noise else {}})
        return fs.render_cubes(sc, 0)

    clean, both = cubes(True, True)
    _, thermal = cubes(True, False)
    _, phase = cubes(False, True)
    scale = np.abs(clean).max()
    assert np.abs(phase - clean).max() > 1e-4 * scale and np.abs(thermal - clean).max() > 0  # both act
    np.testing.assert_allclose(both - clean, (thermal - clean) + (phase - clean), rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize("gain_db, phase_deg", [(0.5, 0.0), (0.0, 3.0), (1.0, -5.0), (-0.7, 8.0)])
def test_iq_imbalance_is_a_q_branch_with_gain_and_lagging_phase(gain_db, phase_deg):
    """Sample by sample: a tone cos(wt) + j sin(wt) comes out as cos(wt) + j g sin(wt - phi),
    the Q branch's gain g and phase error phi against I (the module's model; Razavi, RF
    Microelectronics, 2nd ed., sec. 4.2.3). The image power alone (the test above) cannot
    tell phi from -phi or the image's sign; this can, to 1e-12."""
    g, phi = 10 ** (gain_db / 20), np.deg2rad(phase_deg)
    wt = 2 * np.pi * 0.137 * np.arange(97)
    x = np.exp(1j * wt)
    want = np.cos(wt) + 1j * g * np.sin(wt - phi)
    np.testing.assert_allclose(iq_imbalance(x, gain_db=gain_db, phase_deg=phase_deg), want, rtol=0, atol=1e-12)
    assert iq_imbalance(x.astype(np.complex64), gain_db=gain_db, phase_deg=phase_deg).dtype == np.complex64


def test_a_perfect_iq_receiver_has_infinite_image_rejection_and_no_warning():
    """g = 1, phi = 0: K2 = 0 exactly, so the rejection is infinite (not a division by zero)."""
    assert image_rejection_db(0.0, 0.0) == float("inf")
    x = np.exp(2j * np.pi * 0.1 * np.arange(16))
    np.testing.assert_array_equal(iq_imbalance(x, gain_db=0.0, phase_deg=0.0), x)


@pytest.mark.parametrize("preset", ["tef810x-paper", "openradar-xwr"])
def test_leakage_is_the_if_of_a_static_return_at_its_range(preset):
    """TX-to-RX leakage is a static return at its range (its phase set by the delay, as
    any return's): its IF cube is a positive multiple of a stationary point target's
    at the same range along boresight (one channel, so that both have the same delay),
    sample by sample, to 1e-5 of the fit. A leakage added with the opposite sign would
    be the negative multiple, and it would add to the DC offset or a near target with
    the wrong phase."""
    radar = fs.load_preset(preset)
    r = 4 * radar.range_resolution_m
    one = {"preset": preset, "n_tx": 1, "n_rx": 1, "position_m": [0.0, 0.0, 1.0], "antenna_pattern": "isotropic"}

    def cube(targets, **imp):
        sc = fs.scene_from_dict({"radar": one, "frames": 1, "fidelity": "chirp", "noise": {"thermal": False},
                                 "targets": targets, "impairments": imp})
        return fs.render_frame(sc, 0, with_adc=True).adc.astype(np.complex128).ravel()

    leak = cube([], leakage={"power_dbm": -50.0, "range_m": r})
    point = cube([{"type": "point", "position_m": [r, 0.0, 1.0]}])
    k = np.vdot(point, leak) / np.vdot(point, point)
    assert abs(k.imag) < 1e-5 * abs(k) and k.real > 0
    assert np.abs(leak - k * point).max() < 1e-5 * np.abs(leak).max()


@pytest.mark.parametrize("radar_cfg", [{"preset": "tef810x-paper"}, {"preset": "openradar-xwr"},
                                       {"preset": "tef810x-paper", "bandwidth_hz": 2.5e7}],
                         ids=["tef810x", "xwr-mimo", "narrow-sweep"])
@pytest.mark.parametrize("n_moving", [3, 80])
def test_static_paths_phase_noise_from_delay_nodes_is_the_direct_sum(radar_cfg, n_moving):
    """A street's thousand static returns share one evaluation of the LO's modulation,
    interpolated between Chebyshev nodes of delay: against every path's term evaluated on
    its own, the summed term's error power stays below 1e-6 of its own power (-60 dB),
    with a few moving paths (evaluated directly) and with many (their modulation from delay
    nodes too, each path's IF at every chirp). The narrow sweep's IF band holds delays of
    up to 52 samples, more than one run of nodes can interpolate: split into several."""
    from fmcw_sim._src.core.paths import Paths
    from fmcw_sim._src.fidelity import _delay_groups, _phase_noise_direct, phase_noise_delta

    sc = fs.scene_from_dict({"radar": radar_cfg, "frames": 1, "fidelity": "chirp", "noise": {"thermal": False},
                             "targets": [], "impairments": {"phase_noise": {"dbc_hz_at_100khz": -80.0}}})
    radar = sc.radar
    rng = np.random.default_rng(3)
    n_ch, n_c, n_static = radar.n_channels, radar.chirps_per_frame, 300
    tau_max = 0.45 * radar.sample_rate_hz / radar.slope_hz_per_s  # within the IF band
    tau = np.concatenate([rng.uniform(0.05, 1.0, n_static), rng.uniform(0.1, 0.9, n_moving)]) * tau_max
    amp = rng.uniform(1e-6, 1e-4, tau.size)
    fd = np.concatenate([np.zeros(n_static), rng.uniform(-500.0, 500.0, n_moving)])
    drift = np.zeros((n_c, tau.size))
    drift[:, n_static:] = -fd[n_static:] / radar.carrier_frequency_hz * radar.chirp_interval_s * np.arange(n_c)[:, None]
    shape = (n_ch, n_c, tau.size)
    paths = Paths(np.broadcast_to(amp, shape).copy(), np.broadcast_to(tau + drift, shape).copy(),
                  np.broadcast_to(fd, shape).copy())
    got = phase_noise_delta(sc, paths, np.random.default_rng(9))
    # the reference: every path directly, the same phase process (drawn from the same stream)
    from fmcw_sim._src.core.impairments import phase_noise_spectrum
    from fmcw_sim._src.core.synthesis import sweep_start_hz
    from fmcw_sim._src.timing import chirp_offsets_s

    fsr, n_s = radar.sample_rate_hz, radar.samples_per_chirp
    idx = np.rint(chirp_offsets_s(radar) * fsr).astype(np.int64)[..., None] + np.arange(n_s)
    n = 1 << int(np.ceil(np.log2(idx.max() + 1)))
    pn = sc.impairments.phase_noise
    spectrum, f = phase_noise_spectrum(n, fsr, np.random.default_rng(9), dbc_hz_at_100khz=pn.dbc_hz_at_100khz,
                                       slope_db_per_decade=pn.slope_db_per_decade, floor_dbc_hz=pn.floor_dbc_hz)
    f0 = sweep_start_hz(radar.carrier_frequency_hz, radar.slope_hz_per_s, n_s, fsr)
    t, d = paths.delay_s, paths.doppler_hz
    nu = (radar.slope_hz_per_s * t - d * (f0 / radar.carrier_frequency_hz)) / fsr
    phase0 = f0 * t - 0.5 * radar.slope_hz_per_s * t * t
    ref = _phase_noise_direct(spectrum, f, n, idx, np.arange(n_ch) // radar.n_rx, paths.amplitude, t, phase0, nu,
                              n_c)
    ref = np.sqrt(2.0) * ref.real if radar.sampling == "real" else ref
    err = np.sum(np.abs(got - ref) ** 2) / np.sum(np.abs(ref) ** 2)
    assert err < 1e-6, err
    groups = len(_delay_groups(tau, radar.sample_rate_hz))
    assert groups > 1 if "bandwidth_hz" in radar_cfg else groups == 1
