"""The analytic renderer against closed forms, on every preset.

Formulas (NOTES.md §2; M. A. Richards, *Fundamentals of Radar Signal Processing*,
2nd ed., ch. 2 and 4; A. G. Stove, IEE Proc. F 139(5), 1992):

- beat frequency f_b = 2 S R / c, plus the Doppler term 2 v / lambda in the IF,
  appears at range-FFT bin f_IF * N_samples / f_s; range bin c / (2 B)
- Doppler bin n_doppler / 2 + v / dv with dv = lambda / (2 N_chirps T_c),
  v_max = lambda / (4 T_c); velocities alias modulo 2 v_max
- radar equation P_r = P_t G^2 lambda^2 sigma / ((4 pi)^3 R^4) (Skolnik, Radar
  Handbook, eq. 1.1); noise k T0 F B_n; SNR after the 2-D FFT gains
  N_samples N_chirps divided by each window's equivalent noise bandwidth
  (Harris, Proc. IEEE 66(1), 1978, Table I: 1.5 bins for Hann)
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import constants

import fmcw_sim as fs
from fmcw_sim import noise_gain

from conftest import on_boresight, peak, point_scene


def expected_bins(radar: fs.RadarConfig, range_m: float, v_mps: float) -> tuple[float, float]:
    """(doppler index, range bin) where a target at (R, v) peaks, before wrapping."""
    # the Doppler term of the IF is at the sweep's start frequency f_c - B / 2
    f0 = radar.carrier_frequency_hz - radar.bandwidth_hz / 2
    f_if = 2 * radar.slope_hz_per_s * range_m / constants.c + 2 * v_mps * f0 / constants.c
    range_bin = f_if * radar.samples_per_chirp / radar.sample_rate_hz
    doppler = radar.n_doppler // 2 + v_mps / radar.velocity_resolution_mps
    return doppler, range_bin


@pytest.mark.parametrize("range_frac, v_frac", [
    (0.20, 0.10), (0.37, -0.31), (0.55, 0.55), (0.81, -0.77), (0.43, 0.0),
])
def test_point_target_peaks_at_closed_form_bins(preset, range_frac, v_frac):
    radar = fs.load_preset(preset)
    # fractional bins on purpose: + 0.3 and + 0.4 of a bin off the grid
    r = (round(range_frac * radar.range_bins) + 0.3) * radar.range_resolution_m
    v = (round(v_frac * radar.n_doppler / 2) + 0.4) * radar.velocity_resolution_mps
    scene = point_scene(preset, [on_boresight(radar, r, v)])
    rd = fs.render_frame(scene, 0).rd_clean_db
    got_d, got_r = peak(rd)
    exp_d, exp_r = expected_bins(radar, r, v)
    assert got_r == pytest.approx(exp_r, abs=0.1)
    assert got_d == pytest.approx(exp_d, abs=0.1)


def test_snr_matches_radar_equation(preset):
    radar = fs.load_preset(preset)
    k_r, k_d = 40, 3
    v = k_d * radar.velocity_resolution_mps
    # put the IF frequency (beat + Doppler term) exactly on bin k_r
    f_if = k_r * radar.sample_rate_hz / radar.samples_per_chirp
    f0 = radar.carrier_frequency_hz - radar.bandwidth_hz / 2
    r = (f_if - 2 * v * f0 / constants.c) * constants.c / (2 * radar.slope_hz_per_s)
    rcs_dbsm = -10.0
    scene = point_scene(preset, [on_boresight(radar, r, v, rcs_dbsm=rcs_dbsm)], thermal=True, frames=4)
    signal_w = 10 ** ((fs.render_frame(scene, 0).rd_clean_db.max() - 30) / 10)
    # noise: mean linear power over all bins away from the target, 4 frames
    noise = []
    for f in range(scene.frames):
        rd = fs.render_frame(scene, f).rd_db
        mask = np.ones(rd.shape, bool)
        mask[:, max(0, k_r - 6):k_r + 7] = False
        noise.append(10 ** ((rd[mask] - 30) / 10))
    noise_w = np.mean(np.concatenate(noise))
    snr_db = 10 * np.log10(signal_w / noise_w)

    lam = radar.wavelength_m
    p_r = radar.tx_power_w * radar.antenna_gain_linear**2 * lam**2 * 10 ** (rcs_dbsm / 10) / ((4 * np.pi) ** 3 * r**4)
    k_t0_f = constants.k * 290.0 * 10 ** (radar.noise_figure_db / 10)
    # per-sample SNR P_r / (k T0 F f_s) (I/Q or, for a real ADC, the one-sided band),
    # times the coherent gain N_samples * N_chirps of the 2-D FFT, over the windows' ENBW
    m, n = radar.samples_per_chirp, radar.chirps_per_frame
    expected = p_r / (k_t0_f * radar.sample_rate_hz) * m * n
    expected /= noise_gain(radar.window, m) * noise_gain(radar.window, n)
    assert snr_db == pytest.approx(10 * np.log10(expected), abs=1.0)
    # and the map reads the received power itself for a bin-centred target
    assert 10 * np.log10(signal_w) == pytest.approx(10 * np.log10(p_r), abs=0.1)


def test_power_falls_40_db_per_decade(preset):
    radar = fs.load_preset(preset)
    near, far = (6, 60) if radar.range_bins < 200 and radar.map_max_range_m < 8 else (10, 100)
    peaks = []
    for k in (near, far):
        scene = point_scene(preset, [on_boresight(radar, k * radar.range_resolution_m)])
        peaks.append(fs.render_frame(scene, 0).rd_clean_db.max())
    assert peaks[0] - peaks[1] == pytest.approx(40.0, abs=0.1)


@pytest.mark.parametrize("factor", [1.2, -1.2, 1.5, 3.3])
def test_velocity_past_vmax_aliases_like_an_fft(preset, factor):
    radar = fs.load_preset(preset)
    v = factor * radar.max_velocity_mps
    r = 0.4 * radar.map_max_range_m
    scene = point_scene(preset, [on_boresight(radar, r, v)])
    got_d, got_r = peak(fs.render_frame(scene, 0).rd_clean_db)
    exp_d, exp_r = expected_bins(radar, r, v)
    n = radar.n_doppler
    # at 3.3 v_max the target migrates through ~8 range bins in one frame, which smears
    # (and biases) the Doppler peak at any one range bin: a looser bound there
    tol = 0.1 if abs(factor) < 2 else 0.25
    assert got_d == pytest.approx(exp_d % n, abs=tol)
    # 1.2 v_max shows at -0.8 v_max
    aliased_v = radar.velocity_axis_mps[0] + got_d * radar.velocity_resolution_mps
    wrapped = v - 2 * radar.max_velocity_mps * np.round(v / (2 * radar.max_velocity_mps))
    assert aliased_v == pytest.approx(wrapped, abs=tol * radar.velocity_resolution_mps)
    assert got_r == pytest.approx(exp_r, abs=tol)


@pytest.mark.parametrize("range_m", [0.0, 1e-4, 0.02])
def test_range_near_zero_is_finite(preset, range_m):
    radar = fs.load_preset(preset)
    scene = point_scene(preset, [on_boresight(radar, range_m)], thermal=True)
    frame = fs.render_frame(scene, 0)
    assert np.isfinite(frame.rd_db).all() and np.isfinite(frame.rd_clean_db).all()
    _, got_r = peak(frame.rd_clean_db)
    assert got_r < 1.0
    # one box from range bin 0; a complex ADC's spectrum is circular, and where the map
    # keeps all of it (xwr: 128 of 128 bins) the Hann mainlobe (+-2 bins about a beat
    # under 0.5 bin) also wraps onto the last bin: a second box there
    rows = sorted((int(b[6]), int(b[7])) for b in frame.boxes)
    assert rows[0][0] == 0
    wraps = radar.sampling == "complex" and radar.range_bins == radar.samples_per_chirp
    assert rows[1:] == ([(radar.range_bins - 1, radar.range_bins - 1)] if wraps else [])


def test_two_targets_two_bins_apart_are_resolved(preset):
    """With a Hann window two equal tones 2 bins apart add at the midpoint bin with
    amplitude |cos(dphi / 2)| of a peak (its periodic DFT is 0.5 at 0 and -0.25 at
    +-1 bin): in quadrature the dip is 3.01 dB; the peaks stay on their bins."""
    radar = fs.load_preset(preset)
    k = 30
    lam = radar.wavelength_m
    r1 = k * radar.range_resolution_m
    r2 = r1 + 2 * radar.range_resolution_m
    # nudge r2 (by less than lambda / 4, a hundredth of a bin) for a carrier phase difference of pi / 2
    dphi = (4 * np.pi * (r2 - r1) / lam) % (2 * np.pi)
    r2 += ((np.pi / 2 - dphi) % (2 * np.pi)) * lam / (4 * np.pi)
    # equal received power: compensate the R^4 law with the RCS
    rcs2 = 40 * np.log10(r2 / r1)
    scene = point_scene(preset, [on_boresight(radar, r1), on_boresight(radar, r2, rcs_dbsm=rcs2)])
    rd = fs.render_frame(scene, 0).rd_clean_db
    row = rd[radar.n_doppler // 2]
    assert np.argmax(row[k - 3:k + 6]) in (3, 5)
    dip = min(row[k], row[k + 2]) - row[k + 1]
    assert dip == pytest.approx(10 * np.log10(2), abs=0.3)


def test_no_targets_renders_noise_only(preset):
    radar = fs.load_preset(preset)
    scene = point_scene(preset, [], thermal=True)
    frame = fs.render_frame(scene, 0)
    assert len(frame.boxes) == 0 and len(frame.targets) == 0
    # clean map: nothing but the floor
    assert np.all(frame.rd_clean_db == frame.rd_clean_db.flat[0])
    # noisy map: mean power per bin = k T0 F B_n * ENBW_r * ENBW_d / (M N), doubled for
    # a real ADC's one-sided spectrum (see fmcw_sim._src.core.processing)
    m, n = radar.samples_per_chirp, radar.chirps_per_frame
    expect = radar.noise_power_w * noise_gain(radar.window, m) * noise_gain(radar.window, n) / (m * n)
    if radar.sampling == "real":
        expect *= 2
    mean = np.mean(10 ** ((frame.rd_db.astype(float) - 30) / 10))
    assert 10 * np.log10(mean) == pytest.approx(10 * np.log10(expect), abs=0.2)
    assert np.isfinite(frame.rd_db).all()


def test_box_holds_the_peak_and_the_truth(preset):
    radar = fs.load_preset(preset)
    r, v = 0.5 * radar.map_max_range_m, -0.3 * radar.max_velocity_mps
    scene = point_scene(preset, [on_boresight(radar, r, v)])
    frame = fs.render_frame(scene, 0)
    (box,) = frame.boxes
    d, rr = np.unravel_index(np.argmax(frame.rd_clean_db), frame.rd_clean_db.shape)
    assert box[4] <= d <= box[5] and box[6] <= rr <= box[7]
    # Hann mainlobe: +-2 bins (first nulls), so the box is 3 or 4 bins wide
    assert 3 <= box[5] - box[4] + 1 <= 4
    (row,) = frame.targets
    assert row[4] == pytest.approx(r, abs=1e-9) and row[5] == pytest.approx(v, abs=1e-9)


def test_box_wraps_at_vmax():
    radar = fs.load_preset("tef810x-paper")
    v = radar.max_velocity_mps - 0.5 * radar.velocity_resolution_mps
    scene = point_scene("tef810x-paper", [on_boresight(radar, 5.0, v)])
    boxes = fs.render_frame(scene, 0).boxes
    assert len(boxes) == 2
    assert {(b[4], b[5]) for b in boxes} == {(0, 1), (radar.n_doppler - 2, radar.n_doppler - 1)}
