r"""Receiver front-end impairments on IF samples. Pure numpy.

Each acts on a cube of IF samples in sqrt(W) (``|x|^2`` is power, as the synthesis makes it).

* ADC quantisation and clipping, :func:`quantize`: a mid-rise quantiser of ``bits``
  bits over [-A_fs, A_fs) per real channel (I and Q for complex sampling). Its noise is
  uniform, power :math:`\Delta^2 / 12` per real channel with :math:`\Delta = 2 A_fs /
  2^{bits}` (Bennett 1948), so a full-scale sine has SQNR 6.02 bits + 1.76 dB.
* IQ imbalance, :func:`iq_imbalance`: the Q branch has gain ``g`` and phase error
  ``phi`` against I: :math:`y = K_1 x + K_2 x^*` with :math:`K_1 = (1 + g e^{-j\phi})/2`,
  :math:`K_2 = (1 - g e^{j\phi})/2`; a tone at +f gets an image at -f weaker by the
  image-rejection ratio :math:`|K_1|^2/|K_2|^2` (Razavi, RF Microelectronics, 2nd ed.,
  sec. 4.2.3).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.fft


def full_scale_amplitude(full_scale_dbm: float) -> float:
    """Peak amplitude (sqrt(W)) of a full-scale real sine of power ``full_scale_dbm``."""
    return float(np.sqrt(2.0 * 10.0 ** ((full_scale_dbm - 30.0) / 10.0)))


def quantize(x: np.ndarray, *, bits: int, full_scale: float) -> np.ndarray:
    """Quantise and clip each real channel to ``bits`` bits over [-full_scale, full_scale)."""
    step = 2.0 * full_scale / 2**bits
    lo, hi = -(2 ** (bits - 1)), 2 ** (bits - 1) - 1

    def q(v):
        return (np.clip(np.floor(v / step), lo, hi) + 0.5) * step  # mid-rise: levels at (k + 1/2) step

    if np.iscomplexobj(x):
        return (q(x.real) + 1j * q(x.imag)).astype(x.dtype)
    return q(x).astype(x.dtype)


_ERF = np.frompyfunc(math.erf, 1, 1)
#: cells of the quantiser summed exactly; a finer quantiser (relative to the input's spread)
#: has the error Delta^2 / 12 inside its range to within exp(-2 pi^2 (sigma / Delta)^2)
_MAX_CELLS = 1 << 16


def _gauss_moments(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass, first and second moment of the standard normal over [lo, hi] (inf allowed)."""
    def cdf(z):
        return 0.5 * (1.0 + np.asarray(_ERF(np.asarray(z, np.float64) / math.sqrt(2.0)), np.float64))

    def pdf_z(z):  # z phi(z), 0 at +-inf
        z = np.asarray(z, np.float64)
        with np.errstate(invalid="ignore"):
            out = z * np.exp(-0.5 * z * z) / math.sqrt(2.0 * math.pi)
        return np.where(np.isfinite(z), out, 0.0)

    def pdf(z):
        return np.exp(-0.5 * np.asarray(z, np.float64) ** 2) / math.sqrt(2.0 * math.pi)

    mass = cdf(hi) - cdf(lo)
    return mass, pdf(lo) - pdf(hi), mass + pdf_z(lo) - pdf_z(hi)


def quantization_error_power(sigma: float, *, bits: int, full_scale: float) -> float:
    r"""Mean squared error of :func:`quantize` (one real channel) for a zero-mean Gaussian
    input of standard deviation ``sigma``, clipping included: :math:`\sum_k \int_{\text{cell }k}
    (c_k - x)^2 \phi_\sigma(x)\,dx` with :math:`c_k = (k + 1/2)\Delta`, the end cells open
    to +-infinity. In closed form per cell (the normal's mass and first two moments).

    Bennett's :math:`\Delta^2/12` is its limit for :math:`\Delta \ll \sigma \ll A_{fs}`; an
    input below a step reads :math:`\Delta^2/4 - \Delta\sigma\sqrt{2/\pi} + \sigma^2` (the
    mid-rise quantiser outputs +-Delta/2), an input past full scale adds its clipped tails.
    """
    step = full_scale / 2 ** (bits - 1)  # 2 A / 2^bits, as quantize's
    lo, hi = -(2 ** (bits - 1)), 2 ** (bits - 1) - 1
    if sigma <= 0.0:
        return step * step / 4.0
    span = 12.0 * sigma / step
    k0, k1 = max(lo, math.floor(-span) - 1), min(hi, math.ceil(span) + 1)
    if k1 - k0 + 1 > _MAX_CELLS:  # fine cells: Delta^2 / 12 inside, the clipped tails exactly
        inner = step * step / 12.0 * float(_gauss_moments((lo + 1) * step / sigma, hi * step / sigma)[0])
        k = np.array([lo, hi])
        a = np.array([-np.inf, hi * step]) / sigma
        b = np.array([(lo + 1) * step, np.inf]) / sigma  # the two end cells, open to +-inf
    else:
        k = np.arange(k0, k1 + 1)
        a, b = k * step / sigma, (k + 1) * step / sigma
        if k0 == lo:
            a[0] = -np.inf
        if k1 == hi:
            b[-1] = np.inf
        inner = 0.0
    c = (k + 0.5) * step
    m0, m1, m2 = _gauss_moments(a, b)
    return float(inner + np.sum(c * c * m0 - 2.0 * c * sigma * m1 + sigma * sigma * m2))


def iq_imbalance(x: np.ndarray, *, gain_db: float, phase_deg: float) -> np.ndarray:
    """Complex samples with the Q branch's gain and phase error (see the module docstring)."""
    g = 10.0 ** (gain_db / 20.0)
    phi = np.deg2rad(phase_deg)
    k1 = (1.0 + g * np.exp(-1j * phi)) / 2.0
    k2 = (1.0 - g * np.exp(1j * phi)) / 2.0
    return (k1 * x + k2 * np.conj(x)).astype(x.dtype)


def image_rejection_db(gain_db: float, phase_deg: float) -> float:
    """The image-rejection ratio |K1|^2 / |K2|^2 of :func:`iq_imbalance`, in dB."""
    g = 10.0 ** (gain_db / 20.0)
    phi = np.deg2rad(phase_deg)
    k1 = (1.0 + g * np.exp(-1j * phi)) / 2.0
    k2 = (1.0 - g * np.exp(1j * phi)) / 2.0
    return float(10.0 * np.log10(abs(k1) ** 2 / abs(k2) ** 2)) if abs(k2) > 0 else float("inf")


# ------------------------------------------------------------------ phase noise
def phase_noise_psd(f_hz: np.ndarray, *, dbc_hz_at_100khz: float, slope_db_per_decade: float,
                    floor_dbc_hz: float) -> np.ndarray:
    """Single-sideband phase noise L(f) in dBc/Hz: a power law through L(100 kHz) with the
    given slope, down to a white floor: max(L100k + slope log10(f / 100 kHz), floor)."""
    f = np.maximum(np.asarray(f_hz, dtype=np.float64), 1e-12)
    return np.maximum(dbc_hz_at_100khz + slope_db_per_decade * np.log10(f / 1e5), floor_dbc_hz)


def phase_noise_spectrum(n: int, fs_hz: float, rng: np.random.Generator, **psd) -> tuple[np.ndarray, np.ndarray]:
    r"""Random one-sided spectrum (rfft bins) of an LO phase process of ``n`` samples at ``fs_hz``.

    For small angles the phase's one-sided PSD is :math:`S_\phi(f) = 2 \cdot 10^{L(f)/10}`
    rad^2/Hz. Bin k carries a complex Gaussian of variance :math:`S_\phi(f_k) \Delta f N^2 / 2`
    so that :math:`\phi = \mathrm{irfft}(X)` has :math:`\mathrm{Var}\,\phi = \sum_k S_\phi(f_k)\Delta f`
    (bins 1 .. N/2 - 1; the constant phase is irrelevant). Returns (X, f_k).
    """
    f = np.fft.rfftfreq(n, 1.0 / fs_hz)
    s_phi = 2.0 * 10.0 ** (phase_noise_psd(f, **psd) / 10.0)
    sigma = n * np.sqrt(s_phi * fs_hz / n) / 2.0
    x = (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)) * sigma
    x[0] = 0.0
    if n % 2 == 0:
        x[-1] = 0.0
    return x, f


def residual_phase_variance(delay_s: np.ndarray, *, fs_hz: float, n: int, dbc_hz_at_100khz: float,
                            slope_db_per_decade: float, floor_dbc_hz: float) -> np.ndarray:
    r"""Expected variance (rad^2) of :func:`residual_phase` for each delay:
    :math:`\int S_\phi(f)\, 4 \sin^2(\pi f \tau)\, df` over the bins that
    :func:`phase_noise_spectrum` draws (f_s / n to f_s / 2), :math:`S_\phi = 2 \cdot 10^{L/10}`.
    A log-spaced quadrature (2048 points): the integrand is smooth in log f."""
    tau = np.asarray(delay_s, dtype=np.float64).reshape(-1, 1)
    f = np.geomspace(fs_hz / n, fs_hz / 2.0, 2048)
    s_phi = 2.0 * 10.0 ** (phase_noise_psd(f, dbc_hz_at_100khz=dbc_hz_at_100khz,
                                           slope_db_per_decade=slope_db_per_decade, floor_dbc_hz=floor_dbc_hz) / 10.0)
    return np.trapezoid(s_phi * 4.0 * np.sin(np.pi * f * tau) ** 2, f, axis=-1)


def residual_phase(spectrum: np.ndarray, f_hz: np.ndarray, n: int, delay_s: np.ndarray, *,
                   single: bool = False) -> np.ndarray:
    r"""The dechirped signal's phase noise :math:`\phi(t) - \phi(t - \tau)` for each delay:
    the LO's phase, filtered by :math:`1 - e^{-j 2\pi f \tau}` (the range-correlation effect:
    its PSD is :math:`S_\phi(f)\, 4 \sin^2(\pi f \tau)`). Shape (len(delay_s), n).

    ``single``: in float32 (relative error ~1e-7; four times faster), for sums that are
    carried in complex64 anyway."""
    tau = np.asarray(delay_s, dtype=np.float64).reshape(-1, 1)
    if not single:
        return np.fft.irfft(spectrum[None, :] * (1.0 - np.exp(-2j * np.pi * f_hz[None, :] * tau)), n=n, axis=-1)
    theta = (2.0 * np.pi * f_hz[None, :] * tau).astype(np.float32)
    half = np.sin(0.5 * theta)
    filt = spectrum.astype(np.complex64)[None, :] * (2.0 * half * half + 1j * np.sin(theta))  # 1 - e^{-j theta}
    return scipy.fft.irfft(filt, n=n, axis=-1)
