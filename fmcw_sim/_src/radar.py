"""Radar configuration: a frozen, validated description of one FMCW radar.

All fields are SI with the unit in the name. Derived quantities are properties,
computed from the fields and never stored (NOTES.md §2 gives the formulas).

Timing model
------------
Each of the ``n_tx`` transmitters sends one chirp per *chirp interval*
``chirp_interval_s`` (time-division multiplexing, TDM: transmitter ``k`` starts
``k * chirp_interval_s / n_tx`` after transmitter 0). The Doppler FFT therefore
samples slow time at ``chirp_interval_s``, and
``v_max = wavelength / (4 * chirp_interval_s)``. The ADC window lasts
``samples_per_chirp / sample_rate_hz`` and must fit in one TDM slot. During the
window the frequency sweeps ``bandwidth_hz``, centred on ``carrier_frequency_hz``.
"""

from __future__ import annotations

import json
import math
import warnings
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, StrictInt, ValidationError, model_validator
from scipy import constants

from .errors import ConfigError, FieldValueError, from_pydantic
from .types import Number, Position

WINDOWS = ("hann", "hamming", "blackman", "rect")

# Half-width of the window's mainlobe (first null) in FFT bins: rect 1, Hann and
# Hamming 2, Blackman 3 (Harris, "On the use of windows...", Proc. IEEE 1978, Table I).
MAINLOBE_HALF_WIDTH_BINS = {"rect": 1.0, "hann": 2.0, "hamming": 2.0, "blackman": 3.0}


#: the Gaussian pattern's fields, which only it takes
_WIDTHS = ("azimuth_beamwidth_deg", "elevation_beamwidth_deg")


class RadarConfig(BaseModel):
    """An FMCW radar, frozen and validated.

    Attributes
    ----------
    carrier_frequency_hz : float
        Centre frequency of the sweep during the ADC window (Hz): the window runs
        from ``carrier - bandwidth / 2`` to ``carrier + bandwidth / 2``. Doppler
        processing measures phase at this frequency, so it sets the wavelength.
    bandwidth_hz : float
        Frequency swept *during the ADC window* (Hz); sets the range bin c / (2 B).
    sample_rate_hz : float
        ADC sample rate (Hz).
    samples_per_chirp : int
        ADC samples per chirp.
    sampling : {"real", "complex"}
        Real ADC (positive range bins only: ``samples_per_chirp // 2`` bins) or
        complex (I/Q) ADC (``samples_per_chirp`` bins).
    chirp_interval_s : float
        Chirp repetition interval of one transmitter (s): the slow-time sample period.
    chirps_per_frame : int
        Chirps per transmitter per frame: the Doppler FFT length.
    frame_rate_hz : float
        Frames per second.
    tx_power_dbm : float
        Transmit power (dBm).
    antenna_gain_dbi : float
        Gain of each of the transmit and receive antennas (dBi), isotropic over angle.
    noise_figure_db : float
        Receiver noise figure (dB), against T0 = 290 K.
    n_rx : int
        Receive channels, a uniform linear array along +y with half-wavelength spacing.
    n_tx : int
        Transmitters in TDM, spaced ``n_rx`` half wavelengths along +y (the usual
        virtual-array layout). Channels are ``n_tx * n_rx`` virtual channels.
    range_bins : int
        Range bins the RD map keeps (from range 0).
    window : {"hann", "hamming", "blackman", "rect"}
        Window applied in both range and Doppler.
    position_m : (3,) float
        Phase centre of the array (m); boresight is +x (tilted by ``pitch_deg``), z is up.
    antenna_pattern : {"isotropic", "gaussian"}
        ``isotropic``: the peak gain in every direction; ``gaussian``: a main lobe of
        the given full -3 dB beamwidths about boresight.
    azimuth_beamwidth_deg, elevation_beamwidth_deg : float, optional
        Full -3 dB beamwidths (degrees) of the ``gaussian`` pattern (required with it,
        refused without).
    pitch_deg : float
        Tilt of the boresight about y (degrees, positive up, in [-60, 60]); the pattern
        follows it.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    # hard limits: far outside any real radar, they only keep the arithmetic finite;
    # plausible unit mistakes inside them warn at load (_UNIT_HINTS)
    carrier_frequency_hz: Number = Field(ge=1.0, le=1e13)
    bandwidth_hz: Number = Field(ge=1.0, le=1e12)
    sample_rate_hz: Number = Field(ge=1.0, le=1e11)
    samples_per_chirp: StrictInt = Field(ge=2, le=1 << 20)
    sampling: Literal["real", "complex"]
    chirp_interval_s: Number = Field(ge=1e-12, le=1e3)
    chirps_per_frame: StrictInt = Field(ge=1, le=1 << 16)
    frame_rate_hz: Number = Field(ge=1e-6, le=1e6)
    tx_power_dbm: Number = Field(ge=-100.0, le=100.0)
    antenna_gain_dbi: Number = Field(ge=-50.0, le=60.0)
    noise_figure_db: Number = Field(ge=0.0, le=60.0)
    n_rx: StrictInt = Field(default=1, ge=1, le=256)
    n_tx: StrictInt = Field(default=1, ge=1, le=64)
    range_bins: StrictInt = Field(ge=1)
    window: Literal["hann", "hamming", "blackman", "rect"] = "hann"
    position_m: Position = (0.0, 0.0, 1.0)
    #: ``isotropic`` (the peak gain in every direction) or ``gaussian`` (a main lobe of the
    #: given full -3 dB beamwidths about boresight +x; fmcw_sim._src.core.antenna)
    antenna_pattern: Literal["isotropic", "gaussian"] = "isotropic"
    azimuth_beamwidth_deg: Number | None = Field(default=None, gt=0.0, le=360.0)
    elevation_beamwidth_deg: Number | None = Field(default=None, gt=0.0, le=360.0)
    #: boresight tilted from +x by this angle about y (degrees; positive up): the antenna
    #: pattern follows it (the array stays along y, so the channels' geometry does not change)
    pitch_deg: Number = Field(default=0.0, ge=-60.0, le=60.0)

    @model_validator(mode="after")
    def _pattern(self) -> RadarConfig:
        widths = {k: getattr(self, k) for k in _WIDTHS}
        if self.antenna_pattern == "gaussian":
            for name, v in widths.items():
                if v is None:
                    raise FieldValueError(name, "required with antenna_pattern: gaussian (full -3 dB width, deg)")
        else:
            for name, v in widths.items():
                if v is not None:
                    raise FieldValueError(name, "applies to antenna_pattern: gaussian only")
        return self

    def pattern_gain(self, directions: np.ndarray) -> np.ndarray | None:
        """One-way power gain relative to the peak toward ``directions`` (..., 3) from the
        radar; None for an isotropic pattern (every direction has the peak gain).

        Parameters
        ----------
        directions : ndarray, shape (..., 3)
            Vectors from the radar (any length; boresight is +x, z up).

        Returns
        -------
        ndarray, shape (...), or None
            Linear gain in (0, 1] of the Gaussian main lobe.
        """
        if self.antenna_pattern == "isotropic":
            return None
        from .core.antenna import gaussian_pattern

        if self.pitch_deg:  # into the antenna's frame: boresight (cos p, 0, sin p) -> +x
            p = math.radians(self.pitch_deg)
            d = np.asarray(directions, dtype=float)
            x, z = d[..., 0], d[..., 2]
            directions = np.stack([math.cos(p) * x + math.sin(p) * z, d[..., 1], -math.sin(p) * x + math.cos(p) * z],
                                  axis=-1)
        return gaussian_pattern(directions, azimuth_beamwidth_deg=self.azimuth_beamwidth_deg,
                                elevation_beamwidth_deg=self.elevation_beamwidth_deg)

    @property
    def pattern_directivity(self) -> float:
        """Directivity (linear) of the antenna pattern: 1 for ``isotropic``; the peak gain
        a lossless antenna of this pattern would have (compare ``antenna_gain_dbi``)."""
        if self.antenna_pattern == "isotropic":
            return 1.0
        from .core.antenna import gaussian_directivity

        return gaussian_directivity(azimuth_beamwidth_deg=self.azimuth_beamwidth_deg,
                                    elevation_beamwidth_deg=self.elevation_beamwidth_deg)

    @model_validator(mode="after")
    def _consistent(self) -> RadarConfig:
        if self.adc_duration_s > self.chirp_interval_s / self.n_tx * (1 + 1e-12):
            raise FieldValueError(
                "chirp_interval_s",
                f"samples_per_chirp / sample_rate_hz = {self.adc_duration_s * 1e6:.3f} us "
                f"(the ADC window) must not exceed chirp_interval_s / n_tx = "
                f"{self.chirp_interval_s / self.n_tx * 1e6:.3f} us"
            )
        if self.active_frame_duration_s > self.frame_period_s * (1 + 1e-12):
            raise FieldValueError(
                "frame_rate_hz",
                f"chirps_per_frame * chirp_interval_s = {self.active_frame_duration_s * 1e3:.3f} ms "
                f"must fit in the frame period 1 / frame_rate_hz = {self.frame_period_s * 1e3:.3f} ms"
            )
        if self.range_bins > self.n_range_fft_bins:
            raise FieldValueError(
                "range_bins",
                f"range_bins = {self.range_bins} exceeds the {self.n_range_fft_bins} range bins "
                f"that {self.sampling} sampling of {self.samples_per_chirp} samples gives"
            )
        return self

    # ------------------------------------------------------------------ derived
    @property
    def wavelength_m(self) -> float:
        """Carrier wavelength c / f_c (m)."""
        return constants.c / self.carrier_frequency_hz

    @property
    def adc_duration_s(self) -> float:
        """ADC window T_adc = N_samples / f_s (s)."""
        return self.samples_per_chirp / self.sample_rate_hz

    @property
    def slope_hz_per_s(self) -> float:
        """Chirp slope S = B / T_adc (Hz/s)."""
        return self.bandwidth_hz / self.adc_duration_s

    @property
    def range_resolution_m(self) -> float:
        """Range bin c / (2 B) (m)."""
        return constants.c / (2.0 * self.bandwidth_hz)

    @property
    def n_range_fft_bins(self) -> int:
        """Unambiguous range bins: N_samples // 2 (real ADC) or N_samples (complex)."""
        return self.samples_per_chirp // 2 if self.sampling == "real" else self.samples_per_chirp

    @property
    def max_range_m(self) -> float:
        """Unambiguous range: f_s c / (2 S) complex, half that real (m)."""
        full = self.sample_rate_hz * constants.c / (2.0 * self.slope_hz_per_s)
        return full / 2.0 if self.sampling == "real" else full

    @property
    def map_max_range_m(self) -> float:
        """Range covered by the cropped RD map, range_bins * range bin (m)."""
        return self.range_bins * self.range_resolution_m

    @property
    def max_velocity_mps(self) -> float:
        """Unambiguous radial velocity lambda / (4 T_c) (m/s)."""
        return self.wavelength_m / (4.0 * self.chirp_interval_s)

    @property
    def velocity_resolution_mps(self) -> float:
        """Velocity bin lambda / (2 N_chirps T_c) (m/s)."""
        return self.wavelength_m / (2.0 * self.chirps_per_frame * self.chirp_interval_s)

    @property
    def frame_period_s(self) -> float:
        """1 / frame_rate_hz (s)."""
        return 1.0 / self.frame_rate_hz

    @property
    def active_frame_duration_s(self) -> float:
        """Time the chirps of one frame take, N_chirps T_c (s)."""
        return self.chirps_per_frame * self.chirp_interval_s

    @property
    def n_channels(self) -> int:
        """Virtual channels n_tx * n_rx."""
        return self.n_tx * self.n_rx

    @property
    def n_doppler(self) -> int:
        """Doppler bins of the RD map (= chirps_per_frame)."""
        return self.chirps_per_frame

    @property
    def tx_power_w(self) -> float:
        """Transmit power in W, from ``tx_power_dbm``: ``10^((P_dBm - 30) / 10)``."""
        return 10.0 ** ((self.tx_power_dbm - 30.0) / 10.0)

    @property
    def antenna_gain_linear(self) -> float:
        """Antenna gain as a power ratio, from ``antenna_gain_dbi``: ``10^(G_dBi / 10)``."""
        return 10.0 ** (self.antenna_gain_dbi / 10.0)

    @property
    def noise_power_w(self) -> float:
        """Thermal noise power per ADC sample, k T0 F B_n (W).

        B_n = f_s for complex sampling (I and Q each carry half) and f_s / 2 for a
        real ADC, whose Nyquist band is f_s / 2 wide.
        """
        bn = self.sample_rate_hz if self.sampling == "complex" else self.sample_rate_hz / 2.0
        return constants.k * 290.0 * 10.0 ** (self.noise_figure_db / 10.0) * bn

    @property
    def range_axis_m(self) -> np.ndarray:
        """Range of each kept bin, shape (range_bins,) (m)."""
        return np.arange(self.range_bins) * self.range_resolution_m

    @property
    def velocity_axis_mps(self) -> np.ndarray:
        """Radial velocity of each Doppler bin after fftshift, shape (n_doppler,) (m/s).

        Index 0 is -v_max, index n_doppler // 2 is zero; positive is receding.
        """
        n = self.chirps_per_frame
        return (np.arange(n) - n // 2) * self.velocity_resolution_mps

    def antenna_positions_m(self) -> tuple[np.ndarray, np.ndarray]:
        """Transmit and receive phase centres.

        Returns
        -------
        tx_m : ndarray, shape (n_tx, 3)
        rx_m : ndarray, shape (n_rx, 3)
            Receivers at half-wavelength spacing along +y, transmitters at ``n_rx``
            half wavelengths, both centred on ``position_m``.
        """
        half = self.wavelength_m / 2.0
        centre = np.asarray(self.position_m, dtype=float)
        ry = (np.arange(self.n_rx) - (self.n_rx - 1) / 2.0) * half
        ty = (np.arange(self.n_tx) - (self.n_tx - 1) / 2.0) * half * self.n_rx
        rx = np.zeros((self.n_rx, 3)) + centre
        rx[:, 1] += ry
        tx = np.zeros((self.n_tx, 3)) + centre
        tx[:, 1] += ty
        return tx, rx

    def derived(self) -> dict[str, float]:
        """Derived quantities by name, for reports and ``fmcw-sim info``."""
        return {
            "wavelength_m": self.wavelength_m,
            "adc_duration_s": self.adc_duration_s,
            "slope_hz_per_s": self.slope_hz_per_s,
            "range_resolution_m": self.range_resolution_m,
            "max_range_m": self.max_range_m,
            "map_max_range_m": self.map_max_range_m,
            "velocity_resolution_mps": self.velocity_resolution_mps,
            "max_velocity_mps": self.max_velocity_mps,
            "active_frame_duration_s": self.active_frame_duration_s,
            "frame_period_s": self.frame_period_s,
            "noise_power_dbm": 10.0 * math.log10(self.noise_power_w) + 30.0,
            "n_channels": self.n_channels,
            "antenna_directivity_dbi": 10.0 * math.log10(self.pattern_directivity),
        }

    def to_json(self) -> str:
        """The radar as JSON text (keys sorted) that `fmcw_sim.radar_from_dict` reads back.

        Returns
        -------
        str
            Every field, the preset's values included; the datasets store it as their
            ``radar_json`` attribute.
        """
        return json.dumps(self.model_dump(mode="json"), sort_keys=True)


# Presets -----------------------------------------------------------------------
# tef810x-paper: NOTES.md §1, the consistent reading of the paper's NXP TEF810X set-up:
# 0.1 m bins (B = 1.5 GHz swept in the ADC window), real ADC 512 samples at 5.12 Msps
# (100 us window), T_c = 146 us => v_max = 6.67 m/s, 128 x 128 map, 20 frames/s.
# Power, gain and noise figure are not in the paper: typical TEF810X data-sheet
# figures (12 dBm per TX, NF 12 dB) and a 10 dBi patch array are assumed.
# openradar-xwr: the TI xWR board of ../shared/data/openradar (README there):
# 77.42 GHz start, 60 MHz/us, complex 2.5 Msps, 128 samples (B = 3.072 GHz,
# 4.88 cm bins), 2 TX TDM with 184 us repetition per TX, 4 RX, 128 chirp loops.
# The ADC start time is not documented; taking the ADC window to open at the ramp
# start puts the sampled sweep's centre at 77.42 + 3.072 / 2 = 78.956 GHz.
# Frame rate, power, gain and NF are not documented: 10 frames/s, 12 dBm, 9 dBi and
# 15 dB (xWR1443 data sheet) are assumed.
#
# Antenna patterns: neither source names its antenna (the paper gives none, the
# openradar README only the chip class), so no datasheet beamwidth is known. Both
# presets take a Gaussian main lobe (core.antenna) whose directivity equals their peak
# gain, i.e. a lossless antenna, with equal azimuth and elevation widths: 63.8 deg for
# 10 dBi and 72.8 deg for 9 dBi (core.antenna.gaussian_directivity; tests/test_antenna.py).
# An isotropic pattern at a gain above 0 dBi would radiate more power than it is fed and
# keep the full gain toward the ground under the radar. ``antenna_pattern: isotropic``
# (or other widths) in a scene overrides this.
PRESETS: dict[str, dict[str, Any]] = {
    "tef810x-paper": dict(
        carrier_frequency_hz=77e9,
        bandwidth_hz=1.5e9,
        sample_rate_hz=5.12e6,
        samples_per_chirp=512,
        sampling="real",
        chirp_interval_s=146e-6,
        chirps_per_frame=128,
        frame_rate_hz=20.0,
        tx_power_dbm=12.0,
        antenna_gain_dbi=10.0,
        noise_figure_db=12.0,
        n_rx=1,
        n_tx=1,
        range_bins=128,
        window="hann",
        antenna_pattern="gaussian",
        azimuth_beamwidth_deg=63.8,
        elevation_beamwidth_deg=63.8,
    ),
    "openradar-xwr": dict(
        carrier_frequency_hz=78.956e9,
        bandwidth_hz=3.072e9,
        sample_rate_hz=2.5e6,
        samples_per_chirp=128,
        sampling="complex",
        chirp_interval_s=184e-6,
        chirps_per_frame=128,
        frame_rate_hz=10.0,
        tx_power_dbm=12.0,
        antenna_gain_dbi=9.0,
        noise_figure_db=15.0,
        n_rx=4,
        n_tx=2,
        range_bins=128,
        window="hann",
        antenna_pattern="gaussian",
        azimuth_beamwidth_deg=72.8,
        elevation_beamwidth_deg=72.8,
    ),
}
"""The radar presets by name: the fields of a `RadarConfig` (`load_preset` builds one).

* ``tef810x-paper``: the NXP TEF810X set-up of de Oliveira & Bekooij (RadarConf 2020):
  77 GHz, B = 1.5 GHz swept in the ADC window (0.1 m bins), real ADC of 512 samples at
  5.12 Msps, T_c = 146 us (v_max = 6.67 m/s), 128 x 128 maps, 20 frames/s. Power (12 dBm
  per TX), gain (10 dBi) and noise figure (12 dB) are assumed data-sheet figures.
* ``openradar-xwr``: the TI xWR board of the OpenRadar captures: 77.42 GHz start,
  60 MHz/us, complex 2.5 Msps, 128 samples (B = 3.072 GHz, 4.88 cm bins), 2 TX in TDM,
  4 RX, 128 chirp loops; frame rate, power, gain and noise figure assumed (xWR1443 data
  sheet).

Both take a Gaussian main lobe whose directivity equals their peak gain (a lossless
antenna); a scene's ``antenna_pattern: isotropic`` overrides it.
"""

# (field, lower, upper, likely mistake) for load-time warnings about units.
_UNIT_HINTS = (
    ("carrier_frequency_hz", 1e9, 1e12, "given in GHz? the field is in Hz"),
    ("bandwidth_hz", 1e6, 1e11, "given in MHz or GHz? the field is in Hz"),
    ("sample_rate_hz", 1e4, 1e10, "given in Msps? the field is in Hz"),
    ("chirp_interval_s", 1e-7, 1e-2, "given in us? the field is in s"),
    ("tx_power_dbm", -30.0, 40.0, "given in W or mW? the field is in dBm"),
    ("noise_figure_db", 0.0, 40.0, "given as a linear factor? the field is in dB"),
)


def radar_from_dict(data: Any, *, prefix: str = "radar") -> RadarConfig:
    """Build a RadarConfig from a mapping, resolving an optional ``preset`` key.

    Any field given beside ``preset`` overrides the preset's value.

    Parameters
    ----------
    data : dict
        Fields of `RadarConfig` (units in their names: ``bandwidth_hz``,
        ``chirp_interval_s``, ...), optionally ``preset``.
    prefix : str
        The field path errors start with (``"radar"``: ``radar.bandwidth_hz``).

    Returns
    -------
    RadarConfig

    Raises
    ------
    ConfigError
        Naming the field (``radar.bandwidth_hz``) and what is allowed.
    """
    if not isinstance(data, dict):
        raise ConfigError(prefix, f"must be a mapping of radar fields or {{preset: NAME}}, got {type(data).__name__}")
    data = dict(data)
    merged: dict[str, Any] = {}
    if "preset" in data:
        name = data.pop("preset")
        if not isinstance(name, str) or name not in PRESETS:
            raise ConfigError(f"{prefix}.preset", f"unknown preset {name!r}; allowed: {', '.join(PRESETS)}")
        merged.update(PRESETS[name])
        if data.get("antenna_pattern", merged.get("antenna_pattern")) != "gaussian":
            # a scene that asks for another pattern drops the preset's widths (its own stay, and are refused)
            for k in _WIDTHS:
                merged.pop(k, None)
    merged.update(data)
    try:
        radar = RadarConfig.model_validate(merged)
    except ValidationError as exc:
        raise from_pydantic(exc, prefix) from None
    for name, lo, hi, hint in _UNIT_HINTS:
        value = getattr(radar, name)
        if not lo <= value <= hi:
            warnings.warn(f"{prefix}.{name} = {value:g} is outside the usual {lo:g} .. {hi:g}: {hint}", stacklevel=2)
    return radar


def load_preset(name: str, **overrides: Any) -> RadarConfig:
    """A preset radar, optionally with fields overridden.

    Parameters
    ----------
    name : str
        A key of `PRESETS` (``"tef810x-paper"``, ``"openradar-xwr"``).
    **overrides
        Fields of `RadarConfig` replacing the preset's (for example
        ``chirps_per_frame=64``).

    Returns
    -------
    RadarConfig

    Raises
    ------
    ConfigError
        An unknown preset name or an override that is not allowed."""
    return radar_from_dict({"preset": name, **overrides})
