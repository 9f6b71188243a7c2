"""Fidelity levels: how finely a frame samples the scatterers' motion in time.

The level is independent of the backend that computes the paths (``analytic`` or
``raytrace``): every level asks the backend for paths at its own instants.

=============  ======================================================  ==========================================
level          approximation                                           breaks when
=============  ======================================================  ==========================================
``rd-direct``  no IF cube: each path's range and velocity are frozen    a scatterer migrates across range bins or
               at mid-frame and its windowed range and Doppler          changes velocity by a bin within one frame
               responses are written straight into the map              (limbs, wheels, accelerating targets)
``frame``      IF cube; beat frequency of each path constant over the   a scatterer migrates by a sizeable part of a
               frame, exact per-chirp phase and amplitude               range bin within the frame (fast targets)
``chirp``      stop-and-hop: exact paths at every chirp start, the      never in practice: the neglected range
               Doppler term inside each chirp                           migration inside one chirp is ~1e-3 bin
``sample``     paths at every ADC sample: range migration and           (the reference)
               Doppler change inside the chirp, residual video phase
``auto``       the cheapest level whose *predicted* error meets the
               scene's ``tolerance_db`` (see :func:`predict_errors`)
=============  ======================================================  ==========================================

Paths that do not change with time (the environment's own returns in a ray-traced
scene) are synthesised once per scene at the cube levels (``Backend.static_cube``)
and enter ``rd-direct`` as zero-Doppler paths.

``precision: float32``: every level computes its phasors, products and sums in
complex64, with the phases formed and reduced modulo one cycle in float64 first (a
delay of 60 ns at 77 GHz is 4600 cycles, which float32 could not place); the FFTs
and maps then run in single precision. The ray tracer's own coefficients are float32
whatever the precision. The docs' fidelity evidence page gives what float32 costs and errs.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy import constants

from .backend import Backend, PathSet
from .core.paths import Paths
from .core.impairments import (full_scale_amplitude, iq_imbalance, phase_noise_spectrum, quantization_error_power,
                               quantize, residual_phase, residual_phase_variance)
from .core.processing import power_db, range_doppler_spectrum
from .core.rd_direct import rd_direct_spectrum, spectral_noise
from .core.synthesis import (if_lowpass, sweep_start_hz, synthesize_if, synthesize_if_frame,
                             synthesize_if_sampled, thermal_noise)
from .resolution import backend_for
from .scene import Scene
from .timing import chirp_offsets_s, frame_rng, label_mid_index, mid_chirp_offsets_s, phase_noise_rng

CUBE_LEVELS = ("frame", "chirp", "sample")

#: elements (channels x chirps x samples x paths) per block of the sample-level synthesis
_SAMPLE_BLOCK = 1 << 21


def _dtype(scene: Scene):
    return np.complex64 if scene.precision == "float32" else np.complex128


def _radar_kw(radar) -> dict:
    return dict(carrier_frequency_hz=radar.carrier_frequency_hz, slope_hz_per_s=radar.slope_hz_per_s,
                sample_rate_hz=radar.sample_rate_hz, sampling=radar.sampling)


def frame_cube(scene: Scene, frame: int, level: str, backend: Backend) -> tuple[np.ndarray, frozenset | None]:
    """Noise-free IF cube (n_channels, n_chirps, n_samples) of one frame at a cube level,
    and the targets the backend's paths reached (None: all)."""
    x, visible, _ = _frame_cube(scene, frame, level, backend)
    return x, visible


def _frame_cube(scene: Scene, frame: int, level: str, backend: Backend):
    """`frame_cube`, and the moving paths at the chirp starts when the level asked for
    exactly those (chirp, frame; None at sample), for the phase-noise step to reuse."""
    radar = scene.radar
    at_chirps = None
    t0 = frame * radar.frame_period_s
    kw = _radar_kw(radar)
    if level == "chirp":
        ps = backend.paths(scene, t0, include_static=False)
        p = ps.paths
        x = synthesize_if(p.amplitude, p.delay_s, p.doppler_hz, n_samples=radar.samples_per_chirp,
                          dtype=_dtype(scene), **kw)
        visible, at_chirps = ps.visible, p
    elif level == "frame":
        ps = backend.paths(scene, t0, include_static=False)
        p = ps.paths
        x = synthesize_if_frame(p.amplitude, p.delay_s, p.doppler_hz, n_samples=radar.samples_per_chirp,
                                dtype=_dtype(scene), **kw)
        visible, at_chirps = ps.visible, p
    elif level == "sample":
        n_tx, n_ch = radar.n_tx, radar.n_channels
        n_c, n_s = radar.chirps_per_frame, radar.samples_per_chirp
        dt = chirp_offsets_s(radar)  # (n_tx, n_chirps)
        ts = np.arange(n_s) / radar.sample_rate_hz
        x = None
        visible = None
        block = 1  # a first chirp tells how many paths there are, hence the block that fits
        c0 = 0
        while c0 < n_c:
            sl = slice(c0, min(c0 + block, n_c))
            offs = (dt[:, sl, None] + ts).reshape(n_tx, -1)  # (n_tx, chirps_in_block * n_samples)
            # positions per sample, the targets' RCS per chirp (see PedestrianTarget.scatterers)
            ps = backend.paths(scene, t0, offs, with_velocity=False, include_static=False, rcs_hold=n_s)
            p = ps.paths
            if ps.visible is not None:
                visible = ps.visible if visible is None else visible | ps.visible
            nb = sl.stop - sl.start
            shape = (n_ch, nb, n_s, p.n_paths)  # (n_ch, chirps, samples, paths)
            part = synthesize_if_sampled(p.amplitude.reshape(shape), p.delay_s.reshape(shape), dtype=_dtype(scene),
                                         **kw)
            if x is None:
                x = np.zeros((n_ch, n_c, n_s), dtype=part.dtype)
                block = max(1, _SAMPLE_BLOCK // max(1, n_ch * n_s * p.n_paths))
            x[:, sl] = part
            c0 = sl.stop
    else:
        raise ValueError(f"{level!r} is not a cube level ({', '.join(CUBE_LEVELS)})")
    static = backend.static_cube(scene)  # static paths: the same beat signal at every chirp
    if static is not None:
        x = x + static.astype(x.dtype, copy=False)
    if scene.precision == "float32":
        x = x.astype(np.float32 if radar.sampling == "real" else np.complex64)
    return x, visible, at_chirps


def rd_direct_spectra(scene: Scene, frame: int, backend: Backend, label_paths: PathSet | None = None
                      ) -> tuple[np.ndarray, frozenset | None]:
    """Noise-free normalised RD spectrum (n_channels, n_doppler, range_bins), level
    ``rd-direct``, and the targets the paths reached (None: all).

    ``label_paths`` (the analytic backend's paths at the label chirps, which include
    the middle chirp) saves evaluating the kinematics again.
    """
    tones, visible = rd_direct_tones(scene, frame, backend, label_paths)
    static = backend.static_cube(scene)
    spec = _tone_spectrum(scene, tones)
    return (spec if static is None else spec + static_spectrum(scene, static)), visible


def static_spectrum(scene: Scene, cube: np.ndarray) -> np.ndarray:
    """The RD spectrum of the static paths' IF samples (n_channels, 1, n_samples), the same at
    every chirp: what rd-direct adds for them (exact: they do not move), one FFT a frame
    instead of every static path's window response."""
    radar = scene.radar
    tiled = np.broadcast_to(cube, (cube.shape[0], radar.chirps_per_frame, cube.shape[-1]))
    return range_doppler_spectrum(tiled, window_name=radar.window, sampling=radar.sampling,
                                  range_bins=radar.range_bins).astype(_dtype(scene))


@dataclass(frozen=True)
class Tones:
    """Frame-constant complex tones of the IF signal (what ``rd-direct`` writes into the map):
    per channel and tone, amplitude (sqrt(W), after the IF low-pass) and the phase at sample 0
    of chirp 0, the advance per chirp and per sample (cycles). Shapes (n_channels, n_tones)."""

    amplitude: np.ndarray
    phase0: np.ndarray
    mu: np.ndarray
    nu: np.ndarray

    def conj(self) -> Tones:
        """The complex conjugate of the signal: every tone mirrored."""
        return Tones(np.conj(self.amplitude), -self.phase0, -self.mu, -self.nu)

    def __add__(self, other: Tones) -> Tones:
        return Tones(*(np.concatenate([a, b], axis=1) for a, b in
                       zip((self.amplitude, self.phase0, self.mu, self.nu),
                           (other.amplitude, other.phase0, other.mu, other.nu))))


def _tones_of(radar, tau: np.ndarray, fd: np.ndarray, a: np.ndarray) -> Tones:
    """The tones of paths at delay ``tau`` and Doppler ``fd`` held over the frame (mid-chirp values)."""
    f0 = sweep_start_hz(radar.carrier_frequency_hz, radar.slope_hz_per_s, radar.samples_per_chirp,
                        radar.sample_rate_hz)
    taudot = -fd / radar.carrier_frequency_hz
    a = if_lowpass(a, tau, slope_hz_per_s=radar.slope_hz_per_s, sample_rate_hz=radar.sample_rate_hz,
                   sampling=radar.sampling)
    # the phase at each chirp's centre advances at the sweep's centre frequency f_c
    mu = radar.carrier_frequency_hz * taudot * radar.chirp_interval_s  # cycles per chirp
    nu = (radar.slope_hz_per_s * tau + f0 * taudot) / radar.sample_rate_hz  # cycles per sample
    phase0 = f0 * tau - 0.5 * radar.slope_hz_per_s * tau * tau - mu * (radar.chirps_per_frame // 2)
    return Tones(a, phase0, mu, nu)


def rd_direct_tones(scene: Scene, frame: int, backend: Backend, label_paths: PathSet | None = None
                    ) -> tuple[Tones, frozenset | None]:
    """Every path of one frame as a frame-constant tone (its range and velocity at the middle
    chirp), and the targets the paths reached (None: all)."""
    radar = scene.radar
    if label_paths is not None:
        i = label_mid_index(radar)
        lp = label_paths.paths
        tau, fd, a = lp.delay_s[:, i], lp.doppler_hz[:, i], lp.amplitude[:, i]
        visible = label_paths.visible
    else:  # every moving path at the middle chirp (the static ones: `static_spectrum`)
        ps = backend.paths(scene, frame * radar.frame_period_s, mid_chirp_offsets_s(radar), include_static=False)
        p = ps.paths
        tau, fd, a = p.delay_s[:, 0], p.doppler_hz[:, 0], p.amplitude[:, 0]  # (n_ch, n_paths)
        visible = ps.visible
    return _tones_of(radar, tau, fd, a), visible


def _tone_spectrum(scene: Scene, t: Tones) -> np.ndarray:
    radar = scene.radar
    return rd_direct_spectrum(t.amplitude, t.phase0, t.mu, t.nu, window_name=radar.window,
                              n_chirps=radar.chirps_per_frame, n_samples=radar.samples_per_chirp,
                              range_bins=radar.range_bins, sampling=radar.sampling, dtype=_dtype(scene))


def front_end_tones(scene: Scene) -> Tones | None:
    """TX-to-RX leakage and the DC offset as the tones `impair` adds to the IF samples
    (leakage: a static return of its power at its range; DC: a constant of its power per
    sample, split equally between I and Q for complex sampling); None when there is neither."""
    imp, radar = scene.impairments, scene.radar
    n_ch = radar.n_channels
    out = None
    if imp.leakage is not None:
        tau = np.full((n_ch, 1), 2.0 * imp.leakage.range_m / constants.c)
        amp = np.full((n_ch, 1), np.sqrt(10.0 ** ((imp.leakage.power_dbm - 30.0) / 10.0)))
        out = _tones_of(radar, tau, np.zeros_like(tau), amp)
    if imp.dc_offset_dbm is not None:
        c = np.sqrt(10.0 ** ((imp.dc_offset_dbm - 30.0) / 10.0))
        # real: sqrt(2) Re(a) = c; complex: a = c (1 + j) / sqrt(2)
        a = c / np.sqrt(2.0) if radar.sampling == "real" else c * (1.0 + 1.0j) / np.sqrt(2.0)
        zero = np.zeros((n_ch, 1))
        dc = Tones(np.full((n_ch, 1), a), zero, zero, zero)
        out = dc if out is None else out + dc
    return out


def rd_direct_impaired(scene: Scene, clean: np.ndarray, tones: Tones, rng: np.random.Generator,
                       static: np.ndarray | None = None) -> np.ndarray:
    r"""The noisy spectrum of an ``rd-direct`` frame through the scene's front end, without IF samples.

    Leakage and the DC offset enter as the tones they are (`front_end_tones`); IQ imbalance
    is linear, :math:`K_1 x + K_2 x^*`, so every tone gets its image and the thermal noise
    the power :math:`(|K_1|^2 + |K_2|^2) N`; the ADC's error enters as white noise of the
    power :func:`quantization_error_power` gives for a Gaussian input of the signal's power
    per real channel (thermal noise, every tone, leakage and DC: Bennett's
    :math:`\Delta^2/12` once the input spans several steps, up to :math:`\Delta^2/4` below one,
    clipped tails above full scale). What this leaves out: the clipping's harmonics and the
    targets' compression under it, the quantiser's spurs when the input is a pure tone
    below the thermal floor's step, and phase noise (refused at ``rd-direct``). The error
    against ``frame`` with the same front end is measured by ``benchmarks/front_end_floor.py``.
    """
    imp, radar = scene.impairments, scene.radar
    extra = front_end_tones(scene)
    all_tones = tones if extra is None else tones + extra
    noisy = clean if extra is None else clean + _tone_spectrum(scene, extra)
    noise_w = radar.noise_power_w if scene.noise.thermal else 0.0
    if imp.iq_imbalance is not None:
        g = 10.0 ** (imp.iq_imbalance.gain_db / 20.0)
        phi = np.deg2rad(imp.iq_imbalance.phase_deg)
        k1, k2 = (1.0 + g * np.exp(-1j * phi)) / 2.0, (1.0 - g * np.exp(1j * phi)) / 2.0
        noisy = k1 * noisy + k2 * _tone_spectrum(scene, all_tones.conj())
        if static is not None:  # the static returns' image
            noisy = noisy + k2 * static_spectrum(scene, np.conj(static))
        noise_w *= abs(k1) ** 2 + abs(k2) ** 2
        all_tones = Tones(np.concatenate([k1 * all_tones.amplitude, k2 * np.conj(all_tones.amplitude)], axis=1),
                          *(np.concatenate([x, -x], axis=1) for x in (all_tones.phase0, all_tones.mu, all_tones.nu)))
    if imp.adc is not None:
        # power per sample of the input: tones' powers add (incoherently over the chirp), mean over channels
        p_in = noise_w + float(np.mean(np.sum(np.abs(all_tones.amplitude) ** 2, axis=1)))
        if static is not None:  # the static returns' power per sample
            p_in += float(np.mean(np.abs(static) ** 2))
        per_channel = p_in if radar.sampling == "real" else p_in / 2.0  # I and Q each
        full = full_scale_amplitude(imp.adc.full_scale_dbm)
        peak = float(np.max(np.sum(np.abs(all_tones.amplitude), axis=1))) * (np.sqrt(2.0) if radar.sampling == "real"
                                                                            else 1.0)
        if peak > full:
            warnings.warn(f"rd-direct: the IF signal's tones reach {20 * np.log10(peak / full):+.1f} dB re the ADC's "
                          f"full scale ({imp.adc.full_scale_dbm:g} dBm): the ADC clips, whose harmonics and "
                          "compression rd-direct does not model (it adds the clipped power as noise); render this "
                          "scene at frame",
                          RuntimeWarning, stacklevel=2)
        q = quantization_error_power(np.sqrt(per_channel), bits=imp.adc.bits, full_scale=full)
        noise_w += q if radar.sampling == "real" else 2.0 * q
    if noise_w > 0.0:
        noisy = noisy + spectral_noise(clean.shape, noise_power_w=noise_w, n_chirps=radar.chirps_per_frame,
                                       n_samples=radar.samples_per_chirp, rng=rng, dtype=clean.dtype,
                                       window_name=radar.window, sampling=radar.sampling, range_bins=radar.range_bins)
    return noisy


def frame_cubes(scene: Scene, frame: int, level: str, *, sequence: int = 0, backend: Backend
                ) -> tuple[np.ndarray, np.ndarray | None, frozenset | None]:
    """Noise-free IF cube of one frame at a cube level, its thermal noise (None when
    the scene has none) drawn from the frame's own stream (seed, sequence, frame), and
    the targets the paths reached (None: all)."""
    radar = scene.radar
    cube, visible, at_chirps = _frame_cube(scene, frame, level, backend)
    noise = None
    if scene.noise.thermal:
        noise = thermal_noise(cube.shape, noise_power_w=radar.noise_power_w, sampling=radar.sampling,
                              rng=frame_rng(scene.seed, sequence, frame)).astype(cube.dtype)
    imp = scene.impairments
    if imp is not None and imp.phase_noise is not None:  # noise too: it is added to the noisy cube only
        paths = _every_path(scene, frame, backend, at_chirps)
        pn = phase_noise_delta(scene, paths, phase_noise_rng(scene.seed, sequence, frame)).astype(cube.dtype)
        noise = pn if noise is None else noise + pn
    return cube, noise, visible


def _every_path(scene: Scene, frame: int, backend: Backend, moving: Paths | None) -> Paths:
    """Every path of a frame at the chirp starts, static ones included: the moving paths the
    cube was made from (traced once) and the backend's static paths."""
    radar = scene.radar
    static_of = getattr(backend, "static_paths", None)
    if static_of is None:  # a backend without the accessor: ask for everything again
        return backend.paths(scene, frame * radar.frame_period_s).paths
    if moving is None:
        moving = backend.paths(scene, frame * radar.frame_period_s, include_static=False).paths
    static = static_of(scene)
    if static is None or static.n_paths == 0:
        return moving
    n_c = moving.delay_s.shape[1]
    rep = Paths(*(np.repeat(x, n_c, axis=1) for x in (static.amplitude, static.delay_s, static.doppler_hz)))
    return Paths.concatenate([moving, rep], radar.n_channels, n_c)


#: paths per block of the phase-noise evaluation (bounds memory at ~16 x the frame's samples)
_PN_BLOCK = 16
#: the weakest paths are left out of the phase-noise step while the sum of their terms'
#: RMS amplitudes, squared, stays below this fraction of the thermal noise power per sample
#: (their sidebands then add at most 0.1 % to the noise floor: 0.004 dB)
PN_NEGLIGIBLE_FRACTION = 1e-3


def phase_noise_delta(scene: Scene, paths, rng: np.random.Generator) -> np.ndarray:
    r"""What LO phase noise adds to a frame's IF cube: :math:`\sum_p x_p(t)(e^{j\Delta\phi_p(t)} - 1)`
    with :math:`\Delta\phi_p = \phi(t) - \phi(t - \tau_p)`, one phase process over the
    whole frame (chirps share it: slow-time decorrelation spreads Doppler too) and
    each path's delay at the middle chirp (range correlation: a near return keeps
    almost none of it). Each moving path's term is evaluated directly.

    Static paths (the environment's own returns: the same amplitude, delay and zero
    Doppler at every chirp; a ray-traced street has a thousand of them) share one
    evaluation: :math:`e^{j\Delta\phi(t, \tau)} - 1` is smooth in :math:`\tau` (the phase
    process is band-limited to :math:`f_s/2` and every delay lies within a few samples), so it
    is interpolated between Chebyshev nodes of delay (`_pn_nodes`), and the sum over static
    paths becomes a sum over nodes of :math:`M_k(t) \cdot \sum_p w_k(\tau_p) x_p(t)`, whose
    inner sum does not depend on the chirp. ``tests/test_impairments.py`` holds it to the
    direct sum (1e-6 of the term's power).

    Returns (n_channels, n_chirps, n_samples), real for real sampling.
    """
    radar, cfg = scene.radar, scene.impairments.phase_noise
    fs, n_s, n_c = radar.sample_rate_hz, radar.samples_per_chirp, radar.chirps_per_frame
    if paths.delay_s.shape[-1] == 0:  # nothing in view and no static return: the LO modulates nothing
        shape = (radar.n_channels, n_c, n_s)
        return np.zeros(shape) if radar.sampling == "real" else np.zeros(shape, np.complex128)
    dt = chirp_offsets_s(radar)  # (n_tx, n_chirps)
    idx = np.rint(dt * fs).astype(np.int64)[..., None] + np.arange(n_s)  # grid index of every sample
    n = 1 << int(np.ceil(np.log2(idx.max() + 1)))
    spectrum, f = phase_noise_spectrum(n, fs, rng, dbc_hz_at_100khz=cfg.dbc_hz_at_100khz,
                                       slope_db_per_decade=cfg.slope_db_per_decade, floor_dbc_hz=cfg.floor_dbc_hz)
    f0 = sweep_start_hz(radar.carrier_frequency_hz, radar.slope_hz_per_s, n_s, fs)
    a = if_lowpass(paths.amplitude, paths.delay_s, slope_hz_per_s=radar.slope_hz_per_s, sample_rate_hz=fs,
                   sampling=radar.sampling)
    tau, fd = paths.delay_s, paths.doppler_hz  # (n_ch, n_chirps, n_paths)
    if scene.noise.thermal:  # leave out the paths whose sidebands stay far below the thermal floor
        keep = ~negligible_phase_noise(a, tau[0, n_c // 2], radar.noise_power_w, fs_hz=fs, n=n, cfg=cfg)
        if not keep.all():
            a, tau, fd = a[..., keep], tau[..., keep], fd[..., keep]
    nu = (radar.slope_hz_per_s * tau - fd * (f0 / radar.carrier_frequency_hz)) / fs
    phase0 = f0 * tau - 0.5 * radar.slope_hz_per_s * tau * tau
    tx_of_channel = np.arange(tau.shape[0]) // radar.n_rx
    static = (np.all(fd == 0.0, axis=(0, 1)) & np.all(tau == tau[:, :1], axis=(0, 1))
              & np.all(a == a[:, :1], axis=(0, 1)))
    out = np.zeros(tau.shape[:2] + (n_s,), np.complex128)
    moving = ~static if static.sum() > _PN_NODES_MIN_PATHS else np.ones_like(static)
    if moving.any():
        args = (spectrum, f, n, idx, tx_of_channel, a[..., moving], tau[..., moving], phase0[..., moving],
                nu[..., moving], n_c)
        t_mid = tau[0, n_c // 2, moving]
        nodes = sum(_pn_node_count(float(t_mid[g].min()), float(t_mid[g].max()), fs)
                    for g in _delay_groups(t_mid, fs))
        out += _phase_noise_moving(*args, fs) if moving.sum() > 2 * nodes else _phase_noise_direct(*args)
    if not moving.all():
        out += _phase_noise_static(spectrum, f, n, idx, tx_of_channel, a[:, 0, ~moving], tau[:, 0, ~moving],
                                   phase0[:, 0, ~moving], nu[:, 0, ~moving], fs)
    return np.sqrt(2.0) * out.real if radar.sampling == "real" else out


#: with more static paths than this, they share the node evaluation of `_phase_noise_static`
_PN_NODES_MIN_PATHS = 32
#: Chebyshev nodes per run of delays at most (`_delay_groups` splits wider spreads)
_PN_MAX_NODES = 64
#: elements of one block of path signals in the node sums (complex64: 32 MB)
_PN_BLOCK_ELEMENTS = 1 << 22


def _phase_noise_direct(spectrum, f, n, idx, tx_of_channel, a, tau, phase0, nu, n_c) -> np.ndarray:
    """Each path's phase-noise term evaluated on its own, ``_PN_BLOCK`` paths at a time."""
    n_s = idx.shape[-1]
    m = np.arange(n_s)
    out = np.zeros(tau.shape[:2] + (n_s,), np.complex128)
    for lo in range(0, tau.shape[-1], _PN_BLOCK):
        sl = slice(lo, lo + _PN_BLOCK)
        dphi = residual_phase(spectrum, f, n, tau[0, n_c // 2, sl])  # (block, n)
        mod = np.exp(1j * dphi[:, idx]) - 1.0  # (block, n_tx, n_chirps, n_samples)
        x = a[..., sl, None] * np.exp(2j * np.pi * np.mod(phase0[..., sl, None] + nu[..., sl, None] * m, 1.0))
        out += np.einsum("cnps,pcns->cns", x, mod[:, tx_of_channel])
    return out


def _path_signals(a: np.ndarray, phase0: np.ndarray, nu: np.ndarray, n_s: int) -> np.ndarray:
    r""":math:`a_p e^{j 2\pi (\phi_p + \nu_p m)}` for m < n_s, complex64: arrays (..., p) ->
    (..., p, n_s). The exponential over m is factored, m = R q + r: one exponential per
    coarse step q and one per fine step r instead of one per sample (the phase is reduced
    mod 1 in float64 first, so the product errs ~1e-7, far inside the term's tolerance)."""
    r_len = max(1, int(np.ceil(np.sqrt(n_s))))
    q = np.arange(-(-n_s // r_len)) * r_len
    coarse = a[..., None] * np.exp(2j * np.pi * np.mod(phase0[..., None] + nu[..., None] * q, 1.0))
    fine = np.exp(2j * np.pi * np.mod(nu[..., None] * np.arange(r_len), 1.0)).astype(np.complex64)
    x = coarse.astype(np.complex64)[..., :, None] * fine[..., None, :]
    return x.reshape(x.shape[:-2] + (-1,))[..., :n_s]


def _node_modulation(spectrum, f, n, idx, nodes) -> np.ndarray:
    r""":math:`e^{j\Delta\phi(t, \tau_k)} - 1` at every sample of the frame, for each delay
    node: (K, n_tx, n_chirps, n_samples), complex64."""
    dphi = residual_phase(spectrum, f, n, nodes, single=True)[:, idx]
    half = np.sin(0.5 * dphi)
    return (-2.0 * half * half + 1j * np.sin(dphi)).astype(np.complex64)  # e^{j x} - 1 without cancellation


def _by_transmitter(y: np.ndarray, mod: np.ndarray) -> np.ndarray:
    """sum_k y[ch, ..., k, s] mod[k, tx(ch), ..., s] with channels transmitter-major
    (channel = tx * n_rx + rx): y (n_ch, n_chirps or 1, K, n_s), mod (K, n_tx, n_chirps, n_s)."""
    n_tx = mod.shape[1]
    yt = y.reshape((n_tx, y.shape[0] // n_tx) + y.shape[1:])
    out = np.einsum("trnks,ktns->trns", yt, mod) if y.shape[1] == mod.shape[2] else \
        np.einsum("trks,ktns->trns", yt[:, :, 0], mod)
    return out.reshape((y.shape[0],) + out.shape[2:])


def _phase_noise_moving(spectrum, f, n, idx, tx_of_channel, a, tau, phase0, nu, n_c, fs_hz) -> np.ndarray:
    """`_phase_noise_direct` with the modulation interpolated between delay nodes (as for the
    static paths, `_phase_noise_static`): each path's IF is still evaluated at every chirp,
    the LO's modulation once per node instead of once per path. Both use the path's delay at
    mid-frame for the modulation, as the direct sum does."""
    n_ch, n_s = tau.shape[0], idx.shape[-1]
    t_mid = tau[0, n_c // 2]
    out = np.zeros((n_ch, n_c, n_s), np.complex128)
    block = max(1, _PN_BLOCK_ELEMENTS // (n_ch * n_c * n_s))
    for group in _delay_groups(t_mid, fs_hz):
        nodes = _pn_nodes(float(t_mid[group].min()), float(t_mid[group].max()), fs_hz)
        w = _lagrange_weights(nodes, t_mid[group]).T.astype(np.complex64)  # (K, paths)
        y = np.zeros((n_ch, n_c, nodes.size, n_s), np.complex64)
        for lo in range(0, group.size, block):
            sl = group[lo:lo + block]
            y += np.matmul(w[:, lo:lo + block], _path_signals(a[..., sl], phase0[..., sl], nu[..., sl], n_s))
        out += _by_transmitter(y, _node_modulation(spectrum, f, n, idx, nodes))
    return out


def _pn_node_count(lo: float, hi: float, fs_hz: float) -> int:
    """Chebyshev nodes that interpolate e^{j 2 pi f tau} at every f up to f_s / 2 over
    [lo, hi] to ~1e-7: the interval's half-width in radians at f_s / 2, q, takes about
    2q + 10 nodes."""
    q = np.pi * fs_hz * (hi - lo) / 2.0
    return int(max(4, np.ceil(2.0 * q + 10.0)))


def _pn_nodes(lo: float, hi: float, fs_hz: float) -> np.ndarray:
    """Chebyshev nodes of delay over [lo, hi] (`_pn_node_count` of them; at most
    ``_PN_MAX_NODES``, which `_delay_groups` guarantees)."""
    k = _pn_node_count(lo, hi, fs_hz)
    if k > _PN_MAX_NODES:
        raise ValueError(f"delays over {hi - lo:.3g} s need {k} nodes (at most {_PN_MAX_NODES}): split them")
    return (lo + hi) / 2.0 + (hi - lo) / 2.0 * np.cos(np.pi * (2 * np.arange(k) + 1) / (2 * k))


def _delay_groups(t: np.ndarray, fs_hz: float) -> list[np.ndarray]:
    """Indices of the delays t in runs narrow enough for at most ``_PN_MAX_NODES`` nodes
    each (a radar whose IF band holds delays of many samples: a narrow sweep sampled fast)."""
    width = (_PN_MAX_NODES - 11) / (np.pi * fs_hz)
    order = np.argsort(t, kind="stable")
    ts = t[order]
    groups, start = [], 0
    while start < ts.size:
        stop = int(np.searchsorted(ts, ts[start] + width, side="right"))
        groups.append(order[start:stop])
        start = stop
    return groups


def _lagrange_weights(nodes: np.ndarray, x: np.ndarray) -> np.ndarray:
    """w[p, k] with sum_k w[p, k] g(nodes[k]) the polynomial interpolant of g at x[p]
    (barycentric form; exact at the nodes). Coordinates are scaled to the nodes' half-span
    first (the weights are scale-free): a product of 63 differences of microseconds would
    underflow."""
    mid, half = (nodes.max() + nodes.min()) / 2.0, (nodes.max() - nodes.min()) / 2.0 or 1.0
    nodes, x = (nodes - mid) / half, (x - mid) / half
    diff = nodes[:, None] - nodes[None, :]
    np.fill_diagonal(diff, 1.0)
    bary = 1.0 / np.prod(diff, axis=1)  # barycentric weights
    d = x[:, None] - nodes[None, :]
    hit = d == 0.0
    d = np.where(hit, 1.0, d)
    w = bary[None, :] / d
    w /= w.sum(axis=1, keepdims=True)
    rows = hit.any(axis=1)
    w[rows] = hit[rows].astype(float)
    return w


def _phase_noise_static(spectrum, f, n, idx, tx_of_channel, a, tau, phase0, nu, fs_hz) -> np.ndarray:
    """The summed phase-noise term of paths that are the same at every chirp: arrays
    (n_ch, n_paths); the modulation interpolated between delay nodes (see `phase_noise_delta`)."""
    n_ch, n_s = tau.shape[0], idx.shape[-1]
    t_mid = tau[0]
    out = np.zeros((n_ch,) + idx.shape[1:], np.complex128)
    block = max(1, _PN_BLOCK_ELEMENTS // (n_ch * n_s))
    for group in _delay_groups(t_mid, fs_hz):
        nodes = _pn_nodes(float(t_mid[group].min()), float(t_mid[group].max()), fs_hz)
        w = _lagrange_weights(nodes, t_mid[group]).T.astype(np.complex64)  # (K, paths)
        y = np.zeros((n_ch, nodes.size, n_s), np.complex64)  # the same at every chirp
        for lo in range(0, group.size, block):
            sl = group[lo:lo + block]
            y += np.matmul(w[:, lo:lo + block], _path_signals(a[:, sl], phase0[:, sl], nu[:, sl], n_s))
        out += _by_transmitter(y[:, None], _node_modulation(spectrum, f, n, idx, nodes))
    return out


def negligible_phase_noise(amplitude: np.ndarray, delay_s: np.ndarray, noise_power_w: float, *, fs_hz: float, n: int,
                           cfg) -> np.ndarray:
    r"""Paths whose phase-noise terms may be left out (bool, per path).

    Path p's term :math:`x_p (e^{j\Delta\phi_p} - 1)` has RMS amplitude at most
    :math:`|a_p| \sigma_p` (:math:`|e^{j\theta} - 1| \le |\theta|`, :math:`\sigma_p^2` from
    :func:`residual_phase_variance` at its delay). The terms share one LO, so their sum's
    RMS is at most the sum of theirs: the weakest paths are left out while
    :math:`(\sum |a_p| \sigma_p)^2 \le` ``PN_NEGLIGIBLE_FRACTION`` times the thermal noise
    power per sample. At short delays the residual phase is nearly white over the IF band
    (range correlation: :math:`4 \sin^2(\pi f \tau) S_\phi(f)` with :math:`S_\phi \propto f^{-2}`),
    so what is left out spreads over the map like the thermal noise it stays 30 dB below.
    """
    def variance(tau):
        return residual_phase_variance(tau, fs_hz=fs_hz, n=n, dbc_hz_at_100khz=cfg.dbc_hz_at_100khz,
                                       slope_db_per_decade=cfg.slope_db_per_decade, floor_dbc_hz=cfg.floor_dbc_hz)

    delay_s = np.asarray(delay_s, np.float64)
    var = np.empty(delay_s.size)
    for g in _delay_groups(delay_s, fs_hz):  # smooth in delay as the modulation is: from its nodes
        nodes = _pn_nodes(float(delay_s[g].min()), float(delay_s[g].max()), fs_hz)
        t = delay_s[g]
        var[g] = variance(t) if t.size <= nodes.size else _lagrange_weights(nodes, t) @ variance(nodes)
    rms = np.sqrt(np.maximum(var, 0.0))
    w = np.abs(amplitude).reshape(-1, amplitude.shape[-1]).max(axis=0) * rms
    order = np.argsort(w, kind="stable")
    n_skip = int(np.searchsorted(np.cumsum(w[order]) ** 2, PN_NEGLIGIBLE_FRACTION * noise_power_w, side="right"))
    out = np.zeros(w.size, bool)
    out[order[:n_skip]] = True
    return out


@dataclass(frozen=True)
class FrameSignals:
    """Noise-free and noisy RD spectra of one frame, the noisy cube when one exists,
    and the targets that the backend's paths reached (None: all)."""

    spec_clean: np.ndarray
    spec_noisy: np.ndarray
    cube_noisy: np.ndarray | None
    visible: frozenset | None = None


def frame_signals(scene: Scene, frame: int, level: str, *, sequence: int = 0, backend: Backend,
                  label_paths: PathSet | None = None) -> FrameSignals:
    """Synthesise one frame at ``level`` (not ``auto``): spectra (n_ch, n_doppler, range_bins).

    ``label_paths``: the analytic backend's paths of this frame at the label chirps,
    when ``backend`` is that backend and they are already computed.
    """
    radar = scene.radar
    kw = dict(window_name=radar.window, sampling=radar.sampling, range_bins=radar.range_bins)
    if level == "rd-direct":
        tones, visible = rd_direct_tones(scene, frame, backend, label_paths)
        static = backend.static_cube(scene)
        clean = _tone_spectrum(scene, tones)
        if static is not None:
            clean = clean + static_spectrum(scene, static)
        noisy = clean
        if scene.impairments is not None and scene.impairments.any:
            noisy = rd_direct_impaired(scene, clean, tones, frame_rng(scene.seed, sequence, frame), static=static)
        elif scene.noise.thermal:
            noisy = clean + spectral_noise(clean.shape, noise_power_w=radar.noise_power_w,
                                           n_chirps=radar.chirps_per_frame, n_samples=radar.samples_per_chirp,
                                           rng=frame_rng(scene.seed, sequence, frame), dtype=clean.dtype, **kw)
        return FrameSignals(clean, noisy, None, visible)
    cube, noise, visible = frame_cubes(scene, frame, level, sequence=sequence, backend=backend)
    spec_clean = range_doppler_spectrum(cube, **kw)
    if scene.impairments is not None and scene.impairments.any:  # nonlinear: the noisy cube's own spectrum
        noisy = impair(scene, cube if noise is None else cube + noise)
        return FrameSignals(spec_clean, range_doppler_spectrum(noisy, **kw), noisy, visible)
    if noise is None:
        return FrameSignals(spec_clean, spec_clean, cube, visible)
    return FrameSignals(spec_clean, spec_clean + range_doppler_spectrum(noise, **kw), cube + noise, visible)


def impair(scene: Scene, x: np.ndarray) -> np.ndarray:
    """The scene's front-end impairments on noisy IF samples, in signal order: TX-to-RX
    leakage and DC offset add at the mixer, IQ imbalance in the analogue I/Q paths, the
    ADC quantises and clips last."""
    imp, radar = scene.impairments, scene.radar
    if imp.leakage is not None:
        n_ch, n_s = radar.n_channels, radar.samples_per_chirp
        tau = 2.0 * imp.leakage.range_m / constants.c
        amp = np.full((n_ch, 1, 1), np.sqrt(10.0 ** ((imp.leakage.power_dbm - 30.0) / 10.0)))
        x = x + synthesize_if(amp, np.full_like(amp, tau), np.zeros_like(amp), n_samples=n_s,
                              **_radar_kw(radar)).astype(x.dtype)
    if imp.dc_offset_dbm is not None:
        p = 10.0 ** ((imp.dc_offset_dbm - 30.0) / 10.0)
        x = x + (np.sqrt(p) if radar.sampling == "real" else np.sqrt(p / 2.0) * (1 + 1j)).astype(x.dtype)
    if imp.iq_imbalance is not None:
        x = iq_imbalance(x, gain_db=imp.iq_imbalance.gain_db, phase_deg=imp.iq_imbalance.phase_deg)
    if imp.adc is not None:
        x = quantize(x, bits=imp.adc.bits, full_scale=full_scale_amplitude(imp.adc.full_scale_dbm))
    return x


def clean_map_db(scene: Scene, frame: int, level: str, backend: Backend | None = None) -> np.ndarray:
    """Noise-free RD map (dBm) of one frame at a level, float64: for comparisons.

    Parameters
    ----------
    scene : Scene
    frame : int
        Frame index.
    level : {"rd-direct", "frame", "chirp", "sample"}
        The fidelity level.
    backend : Backend, optional
        Default: the scene's (`backend_for`).

    Returns
    -------
    ndarray of float64, shape (n_doppler, range_bins)
        The clean map in dBm, Doppler fftshifted.
    """
    quiet = scene.with_overrides(noise={"thermal": False})
    return power_db(frame_signals(quiet, frame, level, backend=backend or backend_for(quiet)
                                  ).spec_clean.astype(np.complex128))
