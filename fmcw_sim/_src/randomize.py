"""Randomised datasets: a config of distributions -> one scene per sequence.

Config (YAML, validated like scenes; unknown keys are errors)::

    radar: {preset: tef810x-paper}
    frames: 5                 # per sequence
    n_sequences: 100
    seed: 0
    objects: {min: 0, max: 2}                     # objects per sequence, uniform integer
    class_mix: {pedestrian: 0.5, cyclist: 0.5}    # relative weights
    start_range_m: {uniform: [2.0, 11.0]}         # from the radar, on the ground
    azimuth_deg: {uniform: [-30.0, 30.0]}         # bearing of the start point from boresight
    heading: {towards: 0.5, spread_deg: 15.0}     # P(towards the radar); Gaussian spread
    pedestrian:
      height_m: {normal: [1.72, 0.09], clip: [1.5, 2.0]}
      speed_mps: {uniform: [0.7, 1.8]}
      arms_still: 0.1                             # probability of still arms
    cyclist:
      speed_mps: {uniform: [2.0, 6.0]}
      rider_height_m: {normal: [1.75, 0.08], clip: [1.55, 2.0]}
      wheel_radius_m: 0.34
      n_spokes: 32
      gear_ratio: {uniform: [1.8, 3.2]}
      coasting: 0.2                               # probability of coasting
    noise: {thermal: true}
    fidelity: chirp           # or rd-direct, frame, sample, auto (resolved per sequence)
    backend: auto             # analytic | raytrace | auto (the ray tracer when there is an environment)
    environment: {ground: {material: concrete}}   # optional: every sequence in it (ray traced)
    raytrace: {retrace_every_chirps: 128}         # optional: settings of the ray tracer
    front_end:                # optional: the receiver drawn per sequence (FrontEndDist)
      noise_figure_db: {uniform: [8.0, 30.0]}
      adc: {probability: 0.8, bits: {choice: [8, 10, 12, 14]}, full_scale_dbm: {uniform: [-35.0, -10.0]}}
      leakage: {probability: 0.8, power_dbm: {uniform: [-70.0, -30.0]}, range_m: {uniform: [0.0, 0.15]}}

A distribution is a number (constant), ``{uniform: [lo, hi]}`` or
``{normal: [mean, std], clip: [lo, hi]}``. Sequence s draws from
``SeedSequence([seed, s])``: the same seed gives the same dataset, and any
sequence can be re-created alone. Its front end draws from a stream of its own
(``SeedSequence([seed, s, 1])``), so that adding ``front_end`` to a config changes no
target of it.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Discriminator, Field, StrictInt, Tag, ValidationError, model_validator

from .core.walker import MAX_RELATIVE_VELOCITY, leg_length_m
from .distributions import (_DIST_TAGS, _FROZEN, Dist, IntChoice, IntDist, Normal, Uniform,  # noqa: F401
                            _check_feeds, draw, draw_int, support)
from .errors import FieldValueError, from_pydantic
from .radar import RadarConfig
from .environment import Environment
from .places import EnvironmentDist, environment_tag
from .scene import (BackendChoice, Fidelity, ImpairmentsConfig, NoiseConfig, RaytraceConfig, Scene, environment_keys,
                    migrate_fidelity, scene_from_dict, split_radar)
from .types import Number


class _Maybe(BaseModel):
    model_config = _FROZEN
    #: chance that a sequence's front end has this impairment at all
    probability: Number = Field(default=1.0, ge=0.0, le=1.0)


class AdcDist(_Maybe):
    bits: IntDist
    full_scale_dbm: Dist


class LeakageDist(_Maybe):
    power_dbm: Dist
    range_m: Dist = 0.05


class DcOffsetDist(_Maybe):
    level_dbm: Dist


class IqImbalanceDist(_Maybe):
    gain_db: Dist = 0.0
    phase_deg: Dist = 0.0


class PhaseNoiseDist(_Maybe):
    dbc_hz_at_100khz: Dist = -90.0
    slope_db_per_decade: Dist = -20.0
    floor_dbc_hz: Dist = -150.0


class FrontEndDist(BaseModel):
    """The receiver front end drawn per sequence, so that one dataset spans the noise regimes
    of many radars (issue 31): a number is a constant, a distribution is drawn per sequence,
    and each impairment is present with its ``probability``.

    Attributes
    ----------
    noise_figure_db : distribution, optional
        Replaces the radar's noise figure (dB), in [0, 60].
    azimuth_beamwidth_deg, elevation_beamwidth_deg : distribution, optional
        Replace the Gaussian antenna pattern's full -3 dB beamwidths (the radar must have
        ``antenna_pattern: gaussian``).
    adc : {probability, bits, full_scale_dbm}, optional
        ADC quantisation: ``bits`` an integer or ``{choice: [...]}``.
    leakage : {probability, power_dbm, range_m}, optional
    dc_offset : {probability, level_dbm}, optional
    iq_imbalance : {probability, gain_db, phase_deg}, optional
        Complex sampling only.
    phase_noise : {probability, dbc_hz_at_100khz, slope_db_per_decade, floor_dbc_hz}, optional
    """

    model_config = _FROZEN
    noise_figure_db: Dist | None = None
    azimuth_beamwidth_deg: Dist | None = None
    elevation_beamwidth_deg: Dist | None = None
    adc: AdcDist | None = None
    leakage: LeakageDist | None = None
    dc_offset: DcOffsetDist | None = None
    iq_imbalance: IqImbalanceDist | None = None
    phase_noise: PhaseNoiseDist | None = None

    @property
    def impairments(self) -> tuple[str, ...]:
        """The impairments a sequence can draw (those given with a probability above 0)."""
        return tuple(n for n in ("adc", "leakage", "dc_offset", "iq_imbalance", "phase_noise")
                     if getattr(self, n) is not None and getattr(self, n).probability > 0)

    def check(self, radar: RadarConfig, fidelity: str) -> None:
        """Every draw within the field it feeds, and the radar and level able to take it (at load)."""
        from .scene import (AdcConfig, IqImbalanceConfig, LeakageConfig, PhaseNoiseConfig)

        if self.noise_figure_db is not None:
            _check_feeds("front_end.noise_figure_db", self.noise_figure_db, RadarConfig, "noise_figure_db", "radar")
        for name in ("azimuth_beamwidth_deg", "elevation_beamwidth_deg"):
            d = getattr(self, name)
            if d is None:
                continue
            if radar.antenna_pattern != "gaussian":
                raise FieldValueError(f"front_end.{name}", "draws a beamwidth of the Gaussian antenna pattern: give "
                                      "the radar antenna_pattern: gaussian (and its beamwidths)")
            _check_feeds(f"front_end.{name}", d, RadarConfig, name, "radar")
        if self.adc is not None:
            bits = (self.adc.bits,) if isinstance(self.adc.bits, int) else self.adc.bits.choice
            if min(bits) < 1 or max(bits) > 32:
                raise FieldValueError("front_end.adc.bits", f"draws {list(bits)} but an ADC's bits must lie in [1, 32]")
            _check_feeds("front_end.adc.full_scale_dbm", self.adc.full_scale_dbm, AdcConfig, "full_scale_dbm", "ADC")
        if self.leakage is not None:
            for name in ("power_dbm", "range_m"):
                _check_feeds(f"front_end.leakage.{name}", getattr(self.leakage, name), LeakageConfig, name,
                             "leakage")
        if self.dc_offset is not None:
            lo, hi = support(self.dc_offset.level_dbm)
            if lo < -300.0 or hi > 60.0:
                raise FieldValueError("front_end.dc_offset.level_dbm", f"draws can reach [{lo:g}, {hi:g}] but a DC "
                                      "offset's power must lie in [-300, 60] dBm")
        if self.iq_imbalance is not None:
            for name in ("gain_db", "phase_deg"):
                _check_feeds(f"front_end.iq_imbalance.{name}", getattr(self.iq_imbalance, name), IqImbalanceConfig,
                             name, "IQ imbalance")
            if self.iq_imbalance.probability > 0 and radar.sampling != "complex":
                raise FieldValueError("front_end.iq_imbalance", f"needs complex (I/Q) sampling; the radar samples "
                                      f"{radar.sampling}")
        if self.phase_noise is not None:
            for name in ("dbc_hz_at_100khz", "slope_db_per_decade", "floor_dbc_hz"):
                _check_feeds(f"front_end.phase_noise.{name}", getattr(self.phase_noise, name), PhaseNoiseConfig,
                             name, "phase noise")
            if support(self.phase_noise.floor_dbc_hz)[1] > support(self.phase_noise.dbc_hz_at_100khz)[0]:
                raise FieldValueError("front_end.phase_noise.floor_dbc_hz", "draws can lie above the level at "
                                      "100 kHz: a floor lies below the close-in noise (make the ranges disjoint)")
        if "adc" in self.impairments and fidelity == "rd-direct":
            self._check_rd_direct_adc(radar)
        if "phase_noise" in self.impairments and fidelity == "rd-direct":
            raise FieldValueError("front_end.phase_noise", "acts on IF samples, which rd-direct does not make (it "
                                  "models the ADC, leakage, DC offset and IQ imbalance in the map): use frame, "
                                  "chirp or sample, or give phase_noise probability 0")

    def _check_rd_direct_adc(self, radar: RadarConfig) -> None:
        """At ``rd-direct`` every drawable ADC must be one its map model holds for
        (`fmcw_sim._src.scene.rd_direct_adc_problem`): checked at the worst corner of the
        supports (the lowest noise figure, fewest bits, highest full scale, strongest
        leakage and DC offset)."""
        from .scene import rd_direct_adc_problem

        noise_w = radar.noise_power_w
        if self.noise_figure_db is not None:
            noise_w *= 10.0 ** ((support(self.noise_figure_db)[0] - radar.noise_figure_db) / 10.0)
        bits = (self.adc.bits,) if isinstance(self.adc.bits, int) else self.adc.bits.choice
        leak = None if self.leakage is None or self.leakage.probability == 0 else support(self.leakage.power_dbm)[1]
        dc = None if self.dc_offset is None or self.dc_offset.probability == 0 else support(self.dc_offset.level_dbm)[1]
        why = rd_direct_adc_problem(noise_w, radar.sampling, thermal=True, bits=min(bits),
                                    full_scale_dbm=support(self.adc.full_scale_dbm)[1], leakage_dbm=leak,
                                    dc_offset_dbm=dc)
        if why:
            raise FieldValueError("front_end.adc", "at rd-direct every draw must be an ADC the map model holds for; "
                                  f"at the corner of the ranges given (fewest bits, highest full scale, lowest "
                                  f"noise figure, strongest leakage and DC) {why}")

    def draw(self, rng: np.random.Generator) -> tuple[dict, dict]:
        """One front end: (radar fields that replace the radar's, impairments as a scene's
        ``impairments`` block). Draws in a fixed order, only for the fields given."""
        radar: dict = {}
        for name in ("noise_figure_db", "azimuth_beamwidth_deg", "elevation_beamwidth_deg"):
            d = getattr(self, name)
            if d is not None:
                radar[name] = draw(d, rng)
        imp: dict = {}
        if self.adc is not None and rng.random() < self.adc.probability:
            imp["adc"] = {"bits": draw_int(self.adc.bits, rng), "full_scale_dbm": draw(self.adc.full_scale_dbm, rng)}
        if self.leakage is not None and rng.random() < self.leakage.probability:
            imp["leakage"] = {"power_dbm": draw(self.leakage.power_dbm, rng),
                              "range_m": draw(self.leakage.range_m, rng)}
        if self.dc_offset is not None and rng.random() < self.dc_offset.probability:
            imp["dc_offset_dbm"] = draw(self.dc_offset.level_dbm, rng)
        if self.iq_imbalance is not None and rng.random() < self.iq_imbalance.probability:
            imp["iq_imbalance"] = {"gain_db": draw(self.iq_imbalance.gain_db, rng),
                                   "phase_deg": draw(self.iq_imbalance.phase_deg, rng)}
        if self.phase_noise is not None and rng.random() < self.phase_noise.probability:
            pn = self.phase_noise
            imp["phase_noise"] = {"dbc_hz_at_100khz": draw(pn.dbc_hz_at_100khz, rng),
                                  "slope_db_per_decade": draw(pn.slope_db_per_decade, rng),
                                  "floor_dbc_hz": draw(pn.floor_dbc_hz, rng)}
        return radar, imp


class Count(BaseModel):
    model_config = _FROZEN
    min: StrictInt = Field(default=0, ge=0, le=20)
    max: StrictInt = Field(default=2, ge=0, le=20)

    @model_validator(mode="after")
    def _order(self):
        if self.max < self.min:
            raise FieldValueError("max", f"must be >= min = {self.min}")
        return self


class Heading(BaseModel):
    model_config = _FROZEN
    towards: Number = Field(default=0.5, ge=0.0, le=1.0)
    spread_deg: Number = Field(default=15.0, ge=0.0, le=180.0)


class PedestrianDist(BaseModel):
    model_config = _FROZEN
    height_m: Dist = Normal(normal=(1.72, 0.09), clip=(1.5, 2.0))
    speed_mps: Dist = Uniform(uniform=(0.7, 1.8))
    arms_still: Number = Field(default=0.1, ge=0.0, le=1.0)
    points_per_segment: StrictInt = Field(default=1, ge=1, le=64)
    rcs_model: Literal["calibrated", "physical-optics", "chen-ellipsoid"] = "calibrated"


class CyclistDist(BaseModel):
    model_config = _FROZEN
    speed_mps: Dist = Uniform(uniform=(2.0, 6.0))
    rider_height_m: Dist = Normal(normal=(1.75, 0.08), clip=(1.55, 2.0))
    wheel_radius_m: Dist = 0.34
    n_spokes: StrictInt = Field(default=32, ge=1, le=72)
    gear_ratio: Dist = Uniform(uniform=(1.8, 3.2))
    coasting: Number = Field(default=0.2, ge=0.0, le=1.0)
    rcs_model: Literal["calibrated", "physical-optics", "chen-ellipsoid"] = "calibrated"


#: a dataset config's ``environment``: one for every sequence, or distributions drawn per place
DrawnOrPlain = Annotated[
    Annotated[Environment, Tag("plain")] | Annotated[EnvironmentDist, Tag("drawn")],
    Discriminator(environment_tag),
]


class DatasetConfig(BaseModel):
    """A validated randomised-dataset config: distributions -> one scene per sequence.

    Sequence s is ``sequence_scene(s)``, drawn from ``SeedSequence([seed, s])``. A
    distribution is a number (constant), ``{uniform: [lo, hi]}`` or ``{normal: [mean,
    std], clip: [lo, hi]}``.

    Attributes
    ----------
    radar : RadarConfig
    frames : int
        Frames per sequence.
    n_sequences : int
        Sequences of the dataset.
    seed : int
        Seeds every sequence's draw and noise.
    objects : Count
        ``{min, max}``: objects per sequence, a uniform integer in 0..20.
    class_mix : dict
        Relative weights of ``pedestrian`` and ``cyclist``.
    start_range_m : distribution
        Start range from the radar on the ground (m).
    azimuth_deg : distribution
        Bearing of the start point from boresight (degrees).
    heading : Heading
        ``towards``: probability of moving towards the radar; ``spread_deg``: Gaussian
        spread of the heading about the radial line (degrees).
    pedestrian : PedestrianDist
        ``height_m``, ``speed_mps``, ``arms_still`` (probability), ``points_per_segment``,
        ``rcs_model``.
    cyclist : CyclistDist
        ``speed_mps``, ``rider_height_m``, ``wheel_radius_m``, ``n_spokes``,
        ``gear_ratio``, ``coasting`` (probability), ``rcs_model``.
    noise, impairments, fidelity, backend, tolerance_db, precision, environment, raytrace
        As a `Scene`'s, for every sequence (``fidelity: auto`` is resolved per sequence).
    base_dir : str
        Folder that relative mesh paths are resolved against (the config file's).
    """

    model_config = ConfigDict(frozen=True, extra="forbid", arbitrary_types_allowed=True)
    radar: RadarConfig
    frames: StrictInt = Field(default=5, ge=1, le=100_000)
    n_sequences: StrictInt = Field(default=100, ge=1, le=10_000_000)
    seed: StrictInt = Field(default=0, ge=0, le=2**63 - 1)
    objects: Count = Count()
    class_mix: dict[Literal["pedestrian", "cyclist"], Number] = {"pedestrian": 0.5, "cyclist": 0.5}
    start_range_m: Dist = Uniform(uniform=(2.0, 11.0))
    azimuth_deg: Dist = Uniform(uniform=(-30.0, 30.0))
    heading: Heading = Heading()
    pedestrian: PedestrianDist = PedestrianDist()
    cyclist: CyclistDist = CyclistDist()
    noise: NoiseConfig = NoiseConfig()
    impairments: ImpairmentsConfig | None = None
    front_end: FrontEndDist | None = None
    fidelity: Fidelity = "chirp"
    backend: BackendChoice = "auto"
    tolerance_db: Number = Field(default=0.5, gt=0.0, le=60.0)
    precision: Literal["float64", "float32"] = "float64"
    environment: DrawnOrPlain | None = None
    sequences_per_place: StrictInt = Field(default=1, ge=1, le=10_000_000)
    raytrace: RaytraceConfig = RaytraceConfig()
    #: folder that relative mesh paths are resolved against (the config file's)
    base_dir: str = "."

    @model_validator(mode="after")
    def _mix(self):
        w = list(self.class_mix.values())
        if not w or min(w) < 0 or sum(w) <= 0:
            raise FieldValueError("class_mix", f"weights must be >= 0 with a positive sum, got {self.class_mix}")
        return self

    @model_validator(mode="after")
    def _supports(self):
        """Every distribution, checked against the field it feeds, at load (not mid-run)."""
        from .targets import MAX_CADENCE_RPM, CyclistTarget, PedestrianTarget
        from .types import ANGLE_LIMIT_DEG

        for name in ("height_m", "speed_mps"):
            _check_feeds(f"pedestrian.{name}", getattr(self.pedestrian, name), PedestrianTarget, name, "pedestrian")
        for name in ("speed_mps", "rider_height_m", "wheel_radius_m", "gear_ratio"):
            _check_feeds(f"cyclist.{name}", getattr(self.cyclist, name), CyclistTarget, name, "cyclist")
        r_lo, r_hi = support(self.start_range_m)
        if r_lo < 0 or r_hi >= self.radar.max_range_m:
            raise FieldValueError("start_range_m", f"draws can reach [{r_lo:g}, {r_hi:g}] m but a start must lie in "
                                  f"[0, {self.radar.max_range_m:.3f}) m, the radar's unambiguous range")
        a_lo, a_hi = support(self.azimuth_deg)
        if max(abs(a_lo), abs(a_hi)) > ANGLE_LIMIT_DEG:
            raise FieldValueError("azimuth_deg", f"draws can reach [{a_lo:g}, {a_hi:g}] deg; allowed within "
                                  f"+-{ANGLE_LIMIT_DEG:g}")
        if isinstance(self.environment, EnvironmentDist):
            self.environment.check(self.radar.carrier_frequency_hz, self.base_dir)
        elif self.sequences_per_place != 1:
            raise FieldValueError("sequences_per_place", "groups sequences in one drawn place, and this config draws "
                                  "no environment (give environment as distributions: walls: {count: ...}, cars, "
                                  "poles, ground: {material: {choice: [...]}})")
        if self.front_end is not None:
            self.front_end.check(self.radar, self.fidelity)
            if self.front_end.impairments and self.impairments is not None and self.impairments.any:
                raise FieldValueError("front_end", "draws impairments per sequence; give them there or in "
                                      "impairments (the same for every sequence), not in both")
        if self.cyclist.coasting < 1 and self.class_mix.get("cyclist", 0) > 0:
            v = support(self.cyclist.speed_mps)[1]
            r, g = support(self.cyclist.wheel_radius_m)[0], support(self.cyclist.gear_ratio)[0]
            rpm = 60.0 * v / (2.0 * math.pi * r * g)
            if rpm > MAX_CADENCE_RPM:
                raise FieldValueError("cyclist.gear_ratio", f"with speeds up to {v:g} m/s and wheels from {r:g} m, "
                                      f"gear ratios from {g:g} pedal at up to {rpm:.3g} rpm, past a rider's "
                                      f"{MAX_CADENCE_RPM:g} rpm (raise the lowest gear ratio or lower the speeds)")
        return self

    def to_yaml(self) -> str:
        """The config as YAML text that `fmcw_sim.dataset_config_from_dict` reads back.

        Returns
        -------
        str
            The fields in their declared order, in JSON-compatible types.
        """
        return yaml.safe_dump(self.model_dump(mode="json"), sort_keys=False)

    def with_overrides(self, **changes: Any) -> DatasetConfig:
        """A new, re-validated config with top-level keys replaced (None leaves a key as it is).

        Parameters
        ----------
        **changes
            Top-level keys and their new values (``n_sequences=100``, ``seed=3``).

        Returns
        -------
        DatasetConfig

        Raises
        ------
        ConfigError
            A value that is not allowed.
        """
        return with_overrides(self, **changes)

    def place_of(self, s: int) -> int:
        """The place of sequence s: ``s // sequences_per_place``.

        Parameters
        ----------
        s : int
            Sequence index.

        Returns
        -------
        int
        """
        return s // self.sequences_per_place

    @property
    def n_places(self) -> int:
        """Distinct places the config gives: one per ``sequences_per_place`` sequences when
        its environment is drawn (and can differ), else 1 (0 with no environment)."""
        if self.environment is None:
            return 0
        if isinstance(self.environment, EnvironmentDist) and not self.environment.is_constant:
            return -(-self.n_sequences // self.sequences_per_place)
        return 1

    def sequence_scene(self, s: int) -> Scene:
        """The scene of sequence s, drawn from ``SeedSequence([seed, s])``.

        Parameters
        ----------
        s : int
            Sequence index; the same s always gives the same scene, whatever the
            number of sequences or workers.

        Returns
        -------
        Scene
        """
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, s]))
        radar = self.radar
        x0, y0, _ = radar.position_m
        names = list(self.class_mix)
        p = np.asarray([self.class_mix[n] for n in names], dtype=float)
        p /= p.sum()
        targets = []
        for _ in range(int(rng.integers(self.objects.min, self.objects.max + 1))):
            cls = names[int(rng.choice(len(names), p=p))]
            r = draw(self.start_range_m, rng)
            az = np.deg2rad(draw(self.azimuth_deg, rng))
            towards = rng.random() < self.heading.towards
            heading = np.rad2deg(az) + (180.0 if towards else 0.0) + rng.normal(0.0, self.heading.spread_deg)
            pos = [x0 + r * np.cos(az), y0 + r * np.sin(az), 0.0]
            if cls == "pedestrian":
                d = self.pedestrian
                h = draw(d.height_m, rng)
                v = min(max(draw(d.speed_mps, rng), 0.0), 0.999 * MAX_RELATIVE_VELOCITY * leg_length_m(h))
                targets.append({"type": "pedestrian", "position_m": pos, "heading_deg": float(heading % 360),
                                "speed_mps": v, "height_m": h, "gait_phase": float(rng.random()),
                                "arms": "still" if rng.random() < d.arms_still else "swing",
                                "points_per_segment": d.points_per_segment, "rcs_model": d.rcs_model})
            else:
                d = self.cyclist
                targets.append({"type": "cyclist", "position_m": pos, "heading_deg": float(heading % 360),
                                "speed_mps": max(draw(d.speed_mps, rng), 0.0),
                                "rider_height_m": draw(d.rider_height_m, rng),
                                "wheel_radius_m": draw(d.wheel_radius_m, rng), "n_spokes": d.n_spokes,
                                "gear_ratio": draw(d.gear_ratio, rng), "coasting": bool(rng.random() < d.coasting),
                                "crank_phase_deg": float(rng.uniform(0, 360)),
                                "wheel_phase_deg": float(rng.uniform(0, 360)), "rcs_model": d.rcs_model})
        radar_doc = radar.model_dump(mode="json")
        env_doc = None
        if isinstance(self.environment, EnvironmentDist):
            env_doc, radar_fields = self.environment.draw_place(self.seed, self.place_of(s), radar.position_m,
                                                                self.base_dir)
            radar_doc.update(radar_fields)
        elif self.environment is not None:
            env_doc = self.environment.model_dump(mode="json")
        impairments = None if self.impairments is None else self.impairments.model_dump(mode="json")
        if self.front_end is not None:
            fields, drawn = self.front_end.draw(np.random.default_rng(np.random.SeedSequence([self.seed, s, 1])))
            radar_doc.update(fields)
            if drawn:
                impairments = drawn
        doc = {"radar": radar_doc, "frames": self.frames, "seed": self.seed,
               "targets": targets, "noise": self.noise.model_dump(), "fidelity": self.fidelity, "backend": self.backend,
               "tolerance_db": self.tolerance_db, "precision": self.precision,
               "raytrace": self.raytrace.model_dump(mode="json"), "base_dir": self.base_dir}
        if env_doc is not None:
            doc["environment"] = env_doc
        if impairments is not None:
            doc["impairments"] = impairments
        return scene_from_dict(doc)


#: places drawn at load (beyond the first, which is built into a scene): an impossible layout
#: fails there, not in the middle of a render
_PLACES_CHECKED_AT_LOAD = 16


def dataset_config_from_dict(data: Any, *, base_dir=None) -> DatasetConfig:
    """Validate a dataset config given as plain data; errors name the field path.

    An environment is checked as a scene's is (materials at the carrier, mesh files and
    units, the fidelity).

    Parameters
    ----------
    data : dict
        The config's keys (``radar``, ``frames``, ``n_sequences``, ``seed``,
        ``objects``, ``class_mix``, ``start_range_m``, ...), as in a dataset config file.
    base_dir : str or Path, optional
        Where relative mesh files are looked for (default: the working directory).

    Returns
    -------
    DatasetConfig
        The validated config; ``config.sequence_scene(s)`` draws sequence s.

    Raises
    ------
    ConfigError
        A field that is missing or not allowed, naming its path and the allowed range."""
    radar, data = split_radar(data, "dataset config")
    data = migrate_fidelity(environment_keys(data, base_dir))
    try:
        config = DatasetConfig.model_validate({"radar": radar, **data})
    except ValidationError as exc:
        raise from_pydantic(exc, tags=_DIST_TAGS | {"plain", "drawn"}) from None
    if config.environment is not None:
        config.model_copy(update={"objects": Count(min=0, max=0)}).sequence_scene(0)  # raises ConfigError
    if isinstance(config.environment, EnvironmentDist):
        # an impossible layout fails here, not in the middle of a render
        for p in range(1, min(config.n_places, _PLACES_CHECKED_AT_LOAD)):
            config.environment.draw_place(config.seed, p, config.radar.position_m, config.base_dir)
    return config


def load_dataset_config(path) -> DatasetConfig:
    """Read and validate a dataset config YAML file.

    Parameters
    ----------
    path : str or Path
        The YAML file (see `dataset_config_from_dict` for its keys); relative
        mesh files are looked for beside it.

    Returns
    -------
    DatasetConfig

    Raises
    ------
    ConfigError
        The file cannot be read or is not YAML, or a field is not allowed."""
    from pathlib import Path

    from .scene import parse_yaml, read_text_limited

    path = Path(path)
    return dataset_config_from_dict(parse_yaml(read_text_limited(path, "config file"), source=str(path)),
                                    base_dir=path.parent)


def with_overrides(config: DatasetConfig, **changes) -> DatasetConfig:
    """A re-validated copy with top-level keys replaced (None leaves a key as it is)."""
    d = config.model_dump(mode="json")
    d.update({k: v for k, v in changes.items() if v is not None})
    return dataset_config_from_dict(d)
