"""Fidelity levels: how exactly a frame is synthesised, from cheapest to reference.

=============  ======================================================  ==========================================
level          approximation                                           breaks when
=============  ======================================================  ==========================================
``rd-direct``  no IF cube: each scatterer's range and velocity are      a scatterer migrates across range bins or
               frozen at mid-frame and its windowed range and           changes velocity by a bin within one frame
               Doppler responses are written straight into the map      (limbs, wheels, accelerating targets)
``frame``      IF cube; beat frequency of each scatterer constant over  a scatterer migrates by a sizeable part of a
               the frame, exact per-chirp phase and amplitude           range bin within the frame (fast targets)
``chirp``      stop-and-hop: exact position at every chirp start, the   never in practice: the neglected range
               Doppler term inside each chirp                           migration inside one chirp is ~1e-3 bin
``sample``     position at every ADC sample: range migration and        (the reference)
               Doppler change inside the chirp, residual video phase
``auto``       the cheapest level whose *predicted* error meets the
               scene's ``tolerance_db`` (see :func:`predict_errors`)
=============  ======================================================  ==========================================

``precision: float32`` runs the synthesis and FFTs in single precision (phases are
always formed in float64 first); errors stay near 1e-4 dB on the target region.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import constants

from .core.processing import power_db, range_doppler_spectrum
from .core.rd_direct import rd_direct_spectrum, spectral_noise
from .core.synthesis import (if_lowpass, sweep_start_hz, synthesize_if, synthesize_if_frame,
                             synthesize_if_sampled, thermal_noise)
from .scene import Scene

#: levels in order of cost (cheapest first); ``auto`` resolves to one of them
LEVELS = ("rd-direct", "frame", "chirp", "sample")
CUBE_LEVELS = ("frame", "chirp", "sample", "raytrace")

#: elements (channels x chirps x samples x paths) per block of the sample-level synthesis
_SAMPLE_BLOCK = 1 << 21


def _dtype(scene: Scene):
    return np.complex64 if scene.precision == "float32" else np.complex128


def _radar_kw(radar) -> dict:
    return dict(carrier_frequency_hz=radar.carrier_frequency_hz, slope_hz_per_s=radar.slope_hz_per_s,
                sample_rate_hz=radar.sample_rate_hz, sampling=radar.sampling)


def frame_cube(scene: Scene, frame: int, level: str, backend) -> np.ndarray:
    """Noise-free IF cube (n_channels, n_chirps, n_samples) of one frame at a cube level."""
    from .render import chirp_offsets_s

    radar = scene.radar
    t0 = frame * radar.frame_period_s
    kw = _radar_kw(radar)
    if level == "chirp":
        p, _ = backend.paths(scene, t0)
        x = synthesize_if(p.amplitude, p.delay_s, p.doppler_hz, n_samples=radar.samples_per_chirp, **kw)
    elif level == "raytrace":  # ray-traced target paths stop-and-hop per chirp, static paths once
        p, _ = backend.paths(scene, t0, include_static=False)
        x = synthesize_if(p.amplitude, p.delay_s, p.doppler_hz, n_samples=radar.samples_per_chirp, **kw)
        x += backend.static_cube(scene)
    elif level == "frame":
        p, _ = backend.paths(scene, t0)
        x = synthesize_if_frame(p.amplitude, p.delay_s, p.doppler_hz, n_samples=radar.samples_per_chirp,
                                dtype=_dtype(scene), **kw)
    elif level == "sample":
        n_tx, n_ch = radar.n_tx, radar.n_channels
        n_c, n_s = radar.chirps_per_frame, radar.samples_per_chirp
        dt = chirp_offsets_s(radar)  # (n_tx, n_chirps)
        ts = np.arange(n_s) / radar.sample_rate_hz
        x = None
        block = n_c
        c0 = 0
        while c0 < n_c:
            sl = slice(c0, min(c0 + block, n_c))
            offs = (dt[:, sl, None] + ts).reshape(n_tx, -1)  # (n_tx, chirps_in_block * n_samples)
            p, _ = backend.paths(scene, t0, offs, with_velocity=False)
            nb = sl.stop - sl.start
            shape = (n_ch, nb, n_s, p.n_paths)  # (n_ch, chirps, samples, paths)
            part = synthesize_if_sampled(p.amplitude.reshape(shape), p.delay_s.reshape(shape), **kw)
            if x is None:
                x = np.zeros((n_ch, n_c, n_s), dtype=part.dtype)
                block = max(1, _SAMPLE_BLOCK // max(1, n_ch * n_s * p.n_paths))
            x[:, sl] = part
            c0 = sl.stop
    else:
        raise ValueError(f"{level!r} is not a cube level ({', '.join(CUBE_LEVELS)})")
    if scene.precision == "float32":
        x = x.astype(np.float32 if radar.sampling == "real" else np.complex64)
    return x


def rd_direct_spectra(scene: Scene, frame: int, backend, label_paths=None) -> np.ndarray:
    """Noise-free normalised RD spectrum (n_channels, n_doppler, range_bins), level ``rd-direct``.

    ``label_paths`` (paths at the label chirps, which include the middle chirp) saves
    evaluating the kinematics again.
    """
    from .render import label_mid_index

    radar = scene.radar
    n_c = radar.chirps_per_frame
    ref = n_c // 2
    if label_paths is not None:
        i = label_mid_index(radar)
        tau, fd, a = label_paths.delay_s[:, i], label_paths.doppler_hz[:, i], label_paths.amplitude[:, i]
    else:
        k = np.arange(radar.n_tx)[:, None] * (radar.chirp_interval_s / radar.n_tx)
        p, _ = backend.paths(scene, frame * radar.frame_period_s, ref * radar.chirp_interval_s + k)
        tau, fd, a = p.delay_s[:, 0], p.doppler_hz[:, 0], p.amplitude[:, 0]  # (n_ch, n_paths)
    f0 = sweep_start_hz(radar.carrier_frequency_hz, radar.slope_hz_per_s, radar.samples_per_chirp,
                        radar.sample_rate_hz)
    taudot = -fd / radar.carrier_frequency_hz
    a = if_lowpass(a, tau, slope_hz_per_s=radar.slope_hz_per_s, sample_rate_hz=radar.sample_rate_hz,
                   sampling=radar.sampling)
    # the phase at each chirp's centre advances at the sweep's centre frequency f_c
    mu = radar.carrier_frequency_hz * taudot * radar.chirp_interval_s  # cycles per chirp
    nu = (radar.slope_hz_per_s * tau + f0 * taudot) / radar.sample_rate_hz  # cycles per sample
    phase0 = f0 * tau - 0.5 * radar.slope_hz_per_s * tau * tau - mu * ref
    return rd_direct_spectrum(a, phase0, mu, nu, window_name=radar.window, n_chirps=n_c,
                              n_samples=radar.samples_per_chirp, range_bins=radar.range_bins,
                              sampling=radar.sampling, dtype=_dtype(scene))


def frame_cubes(scene: Scene, frame: int, level: str, *, sequence: int = 0, backend=None
                ) -> tuple[np.ndarray, np.ndarray | None]:
    """Noise-free IF cube of one frame at a cube level and its thermal noise (None
    when the scene has none), drawn from the frame's own stream (seed, sequence, frame)."""
    from .render import backend_for, frame_rng

    radar = scene.radar
    cube = frame_cube(scene, frame, level, backend or backend_for(scene))
    if not scene.noise.thermal:
        return cube, None
    noise = thermal_noise(cube.shape, noise_power_w=radar.noise_power_w, sampling=radar.sampling,
                          rng=frame_rng(scene.seed, sequence, frame))
    return cube, noise.astype(cube.dtype)


@dataclass(frozen=True)
class FrameSignals:
    """Noise-free and noisy RD spectra of one frame, and the noisy cube when one exists."""

    spec_clean: np.ndarray
    spec_noisy: np.ndarray
    cube_noisy: np.ndarray | None


def frame_signals(scene: Scene, frame: int, level: str, *, sequence: int = 0, backend=None,
                  label_paths=None) -> FrameSignals:
    """Synthesise one frame at ``level`` (not ``auto``): spectra (n_ch, n_doppler, range_bins).

    ``label_paths``: the frame's paths at the label chirps, if already computed.
    """
    from .render import backend_for, frame_rng

    radar = scene.radar
    backend = backend or backend_for(scene)
    kw = dict(window_name=radar.window, sampling=radar.sampling, range_bins=radar.range_bins)
    if level == "rd-direct":
        clean = rd_direct_spectra(scene, frame, backend, label_paths)
        noisy = clean
        if scene.noise.thermal:
            noisy = clean + spectral_noise(clean.shape, noise_power_w=radar.noise_power_w,
                                           n_chirps=radar.chirps_per_frame, n_samples=radar.samples_per_chirp,
                                           rng=frame_rng(scene.seed, sequence, frame), dtype=clean.dtype, **kw)
        return FrameSignals(clean, noisy, None)
    cube, noise = frame_cubes(scene, frame, level, sequence=sequence, backend=backend)
    spec_clean = range_doppler_spectrum(cube, **kw)
    if noise is None:
        return FrameSignals(spec_clean, spec_clean, cube)
    return FrameSignals(spec_clean, spec_clean + range_doppler_spectrum(noise, **kw), cube + noise)


# ------------------------------------------------------------------------ auto
# Error model: mean |dB error| on the target region against ``sample`` as a function
# of what each approximation neglects, fitted on point targets (single scatterers
# swept in speed 0.3-6 m/s and acceleration 2-50 m/s^2 on the paper preset) so that
# every measured point lies below the curve, then checked on the pedestrian and
# cyclist scenes of benchmarks/fidelity_tradeoff.py:
#   range migration m (bins per frame):  0.60 m^2 + 0.25 m^4   (frame, rd-direct)
#   Doppler drift d (bins per frame):    0.07 d^0.8 (frame: its beat frequency keeps
#                                        the mid-frame Doppler term),
#                                        0.12 d^2 + 0.09 d^4 (rd-direct)
#   quadratic phase inside a chirp q = S (2 v / c) T_adc^2 (cycles): 15 q + 0.005 (chirp)
MIGRATION_DB = (0.60, 0.25)
DRIFT_FRAME_DB = (0.07, 0.8)
DRIFT_RD_DB = (0.12, 0.09)
CHIRP_DB = (15.0, 0.005)
#: floor for float32 (rounding of complex64 products and FFTs)
FLOAT32_DB = 0.002


@dataclass(frozen=True)
class Prediction:
    """Predicted error of each level against ``sample`` and the scene figures behind it."""

    errors_db: dict[str, float]
    migration_bins: float  # worst target's
    drift_bins: float
    chirp_phase_cycles: float

    def pick(self, tolerance_db: float) -> tuple[str, str]:
        """The cheapest level within tolerance, and why."""
        for level in LEVELS:
            if self.errors_db[level] <= tolerance_db:
                cheaper = [f"{lv} {self.errors_db[lv]:.2f} dB" for lv in LEVELS[:LEVELS.index(level)]]
                why = (f"predicted error {self.errors_db[level]:.3f} dB <= tolerance {tolerance_db:g} dB "
                       f"(range migration {self.migration_bins:.2f} bins, Doppler drift {self.drift_bins:.2f} "
                       f"bins per frame)")
                if cheaper:
                    why += "; cheaper levels predicted over tolerance: " + ", ".join(cheaper)
                return level, why
        return "sample", "every approximation is predicted over tolerance: the reference"


def _level_errors(mig: float, drift: float, q: float) -> dict[str, float]:
    migration = MIGRATION_DB[0] * mig**2 + MIGRATION_DB[1] * mig**4
    return {
        "rd-direct": migration + DRIFT_RD_DB[0] * drift**2 + DRIFT_RD_DB[1] * drift**4,
        "frame": migration + DRIFT_FRAME_DB[0] * drift ** DRIFT_FRAME_DB[1],
        "chirp": CHIRP_DB[0] * q + CHIRP_DB[1],
        "sample": 0.0,
    }


def predict_errors(scene: Scene, *, n_frames: int = 5, relevance_db: float = 20.0) -> Prediction:
    """Predict each level's mean error on the target region from the scene's motion.

    For up to ``n_frames`` frames spread over the scene, every scatterer's range and
    radial velocity at the first and last chirp give its range migration and Doppler
    drift in bins over the frame. Per target they are combined as a power-weighted
    RMS over its scatterers within ``relevance_db`` of its strongest one (the region
    the error is measured on) and turned into errors by the model above; targets are
    averaged weighted by their number of relevant scatterers (their share of the
    region), and the worst frame counts. Only kinematics at two instants per frame
    are evaluated, never a synthesis.
    """
    from .render import AnalyticBackend

    radar = scene.radar
    backend = AnalyticBackend()
    last = (radar.chirps_per_frame - 1) * radar.chirp_interval_s
    frames = np.unique(np.linspace(0, scene.frames - 1, min(n_frames, scene.frames)).round().astype(int))
    worst = dict.fromkeys(LEVELS, 0.0)
    mig_all = drift_all = q_all = 0.0
    for f in frames if scene.targets else []:
        p, owners = backend.paths(scene, f * radar.frame_period_s, np.tile([0.0, last], (radar.n_tx, 1)))
        per_target, weights = [], []
        for sl in owners:
            pw = p.amplitude[0, :, sl].max(axis=0) ** 2  # (n_paths,)
            if pw.size == 0 or pw.max() == 0:
                continue
            w = np.where(pw >= pw.max() * 10 ** (-relevance_db / 10), pw, 0.0)
            r = p.delay_s[0, :, sl] * constants.c / 2.0  # (2, n_paths)
            v = -p.doppler_hz[0, :, sl] * radar.wavelength_m / 2.0
            m = np.abs(r[1] - r[0]) / radar.range_resolution_m
            d = np.abs(v[1] - v[0]) / radar.velocity_resolution_mps
            mig = float(np.sqrt(np.sum(w * m * m) / w.sum()))
            drift = float(np.sqrt(np.sum(w * d * d) / w.sum()))
            vr = float(np.sqrt(np.sum(w * v[0] ** 2) / w.sum()))
            q = radar.slope_hz_per_s * 2.0 * vr / constants.c * radar.adc_duration_s**2
            per_target.append(_level_errors(mig, drift, q))
            weights.append(float(np.count_nonzero(w)))
            mig_all, drift_all, q_all = max(mig_all, mig), max(drift_all, drift), max(q_all, q)
        if per_target:
            wsum = sum(weights)
            for level in LEVELS:
                mean = sum(wt * e[level] for wt, e in zip(weights, per_target)) / wsum
                worst[level] = max(worst[level], mean)
    f32 = FLOAT32_DB if scene.precision == "float32" else 0.0
    return Prediction({lv: e + f32 for lv, e in worst.items()}, mig_all, drift_all, q_all)


def resolve_level(scene: Scene) -> tuple[str, str]:
    """The level a scene renders at, and why (``auto`` asks :func:`predict_errors`)."""
    if scene.fidelity == "raytrace":
        env = scene.environment
        return "raytrace", ("set in the scene" if env is None or env.is_empty else "the scene has an environment")
    if scene.fidelity != "auto":
        return scene.fidelity, "set in the scene"
    return predict_errors(scene).pick(scene.tolerance_db)


def clean_map_db(scene: Scene, frame: int, level: str, backend=None) -> np.ndarray:
    """Noise-free RD map (dBm) of one frame at a level, float64: for comparisons."""
    return power_db(frame_signals(scene.with_overrides(noise={"thermal": False}), frame, level,
                                  backend=backend).spec_clean.astype(np.complex128))
