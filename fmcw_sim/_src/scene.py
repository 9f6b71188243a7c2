"""Scene files: the one place YAML is parsed and validated.

A scene names a radar (a preset with optional overrides, or every field), the number
of frames, a seed, the targets, the noise, the backend (what computes the paths:
``analytic``, free space or an environment of planes, boxes and cylinders by the image
method, or ``raytrace`` through any ``environment``; ``auto`` picks the ray tracer where
the image method cannot serve) and the fidelity level (how
finely time is sampled)::

    radar: {preset: tef810x-paper, position_m: [0, 0, 1]}
    frames: 5
    seed: 7
    targets:
      - type: point
        position_m: [6.05, 0.0, 1.0]
        velocity_mps: [-2.5, 0.0, 0.0]
        rcs_dbsm: 0.0
    noise: {thermal: true}

Unknown keys anywhere are errors naming their path; so are wrong types (a string
for a number), NaN or infinite values, and out-of-range values.
"""

from __future__ import annotations

import math
import os
import re
import warnings
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, StrictBool, StrictInt, ValidationError, model_validator

from .types import Number

from .errors import ConfigError, FieldValueError, from_pydantic
from .radar import RadarConfig, radar_from_dict
from .environment import MAX_IMAGE_REFLECTORS, Environment, mesh_world
from .materials import material_properties
from .targets import TARGET_TYPES, PointTarget, Target

#: fidelity levels (see fmcw_sim._src.fidelity), cheapest first, and ``auto``
FIDELITIES = ("rd-direct", "frame", "chirp", "sample", "auto")
#: backends (what computes the paths), and ``auto``
BACKEND_CHOICES = ("auto", "analytic", "raytrace")
Fidelity = Literal["rd-direct", "frame", "chirp", "sample", "auto"]
BackendChoice = Literal["auto", "analytic", "raytrace"]


class RaytraceConfig(BaseModel):
    """Settings of ``backend: raytrace`` (Sionna RT), all optional.

    ``retrace_every_chirps``: paths are traced again every this many chirps (each trace
    at the middle chirp of its block); in between, each path keeps its geometry and
    only its length follows the scatterer (see ``extrapolation``). Else, with
    ``retrace_wavelengths``: the most chirps over which no part moves more than that
    many wavelengths. Default (neither): the most chirps whose predicted
    extrapolation error stays within a quarter of the scene's ``tolerance_db``
    (``fmcw_sim._src.raytrace.backend.retrace_choice``).
    ``extrapolation``: ``kinematic`` moves each path's length with the scatterer's
    true displacement projected on the path's directions at the scatterer;
    ``doppler`` keeps each path's Doppler from the trace (constant rate).
    ``max_depth``: interactions per path including the scattering on the target
    (1: direct paths only; 3: up to two bounces, e.g. one on each leg). ``samples_per_point``: rays
    launched from each scattering point. ``polarization`` of the radar's antennas.
    ``clutter``: also trace the static environment's returns (radar -> surfaces ->
    radar) with ``clutter_max_depth`` bounces, ``clutter_samples`` rays; with
    ``clutter_diffuse`` also the diffuse returns of surfaces whose
    ``scattering_coefficient`` is above 0 (ground clutter at every range; phases
    fixed per scene by its seed). ``device``: ``auto`` uses CUDA when
    Dr.Jit finds a GPU, else the CPU (LLVM).
    """

    model_config = ConfigDict(frozen=True, extra="forbid")
    retrace_every_chirps: StrictInt | None = Field(default=None, ge=1, le=100_000)
    retrace_wavelengths: Number | None = Field(default=None, gt=0.0, le=1e6)
    extrapolation: Literal["kinematic", "doppler"] = "kinematic"
    max_depth: StrictInt = Field(default=3, ge=1, le=8)
    samples_per_point: StrictInt = Field(default=10_000, ge=100, le=100_000_000)
    polarization: Literal["V", "H"] = "V"
    clutter: StrictBool = True
    clutter_max_depth: StrictInt = Field(default=2, ge=1, le=8)
    clutter_samples: StrictInt = Field(default=200_000, ge=1000, le=100_000_000)
    clutter_diffuse: StrictBool = False
    device: Literal["auto", "cpu", "cuda"] = "auto"


class AdcConfig(BaseModel):
    """ADC quantisation and clipping: ``bits`` per real channel, ``full_scale_dbm`` the
    power of a full-scale real sine at the ADC input (the same reference as the maps)."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    bits: StrictInt = Field(ge=1, le=32)
    full_scale_dbm: Number = Field(ge=-200.0, le=60.0)


class IqImbalanceConfig(BaseModel):
    """Q branch against I: gain error (dB) and phase error (degrees); complex sampling only."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    gain_db: Number = Field(default=0.0, ge=-20.0, le=20.0)
    phase_deg: Number = Field(default=0.0, ge=-45.0, le=45.0)


class LeakageConfig(BaseModel):
    """TX-to-RX leakage: a static return of ``power_dbm`` at the delay of ``range_m``."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    power_dbm: Number = Field(ge=-300.0, le=60.0)
    range_m: Number = Field(default=0.05, ge=0.0, le=100.0)


class PhaseNoiseConfig(BaseModel):
    """LO phase noise L(f) = max(dbc_hz_at_100khz + slope_db_per_decade log10(f / 100 kHz),
    floor_dbc_hz), single-sideband dBc/Hz. A PSD falls with offset (slope <= 0) to its floor."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    dbc_hz_at_100khz: Number = Field(default=-90.0, ge=-200.0, le=-40.0)
    slope_db_per_decade: Number = Field(default=-20.0, ge=-60.0, le=0.0)
    floor_dbc_hz: Number = Field(default=-150.0, ge=-200.0, le=-40.0)

    @model_validator(mode="after")
    def _floor(self):
        if self.floor_dbc_hz > self.dbc_hz_at_100khz:
            raise FieldValueError("floor_dbc_hz", f"{self.floor_dbc_hz:g} dBc/Hz is above the level at 100 kHz "
                                  f"({self.dbc_hz_at_100khz:g}): a floor lies below the close-in noise")
        return self


class ImpairmentsConfig(BaseModel):
    """Receiver front-end impairments, each off unless given; applied to the noisy IF
    samples (the clean maps stay the targets' own) at the cube levels (``frame``,
    ``chirp``, ``sample``). ``rd-direct``, which makes no IF samples, models them in the
    map (leakage and DC as the tones they are, IQ imbalance's images, the ADC's error as
    white noise of its power; `fmcw_sim._src.fidelity.rd_direct_impaired`), all but
    phase noise. ``dc_offset_dbm``: power of a constant added to every sample (for
    complex sampling split equally between I and Q)."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    adc: AdcConfig | None = None
    iq_imbalance: IqImbalanceConfig | None = None
    dc_offset_dbm: Number | None = Field(default=None, ge=-300.0, le=60.0)
    leakage: LeakageConfig | None = None
    phase_noise: PhaseNoiseConfig | None = None

    @property
    def any(self) -> bool:
        """Whether any impairment is set."""
        return any(v is not None for v in (self.adc, self.iq_imbalance, self.dc_offset_dbm, self.leakage,
                                           self.phase_noise))


class NoiseConfig(BaseModel):
    """Noise of the maps. ``thermal``: k T0 F B_n receiver noise added to the IF samples.
    ``empty_maps``: a dataset of empty maps (measured or simulated, the project's
    format; relative to the scene file) whose maps are added in power to the clean
    ones (needs ``thermal: false``). ``empty_maps_draw``: ``pixels`` (default, the
    paper's noise step: every pixel from a random one of the file's maps, drawn anew
    each frame) or ``map`` (one whole empty map per frame, keeping its texture).
    ``empty_maps_offset_db``: dB that turn those maps into dBm, required when they are
    in ``dB re 1 ADC code^2``."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    thermal: StrictBool = True
    empty_maps: str | None = None
    empty_maps_draw: Literal["pixels", "map"] = "pixels"
    empty_maps_offset_db: Number | None = Field(default=None, ge=-400.0, le=400.0)


class Scene(BaseModel):
    """A validated scene. Build with `load_scene` or `scene_from_dict`.

    Frozen: `with_overrides` makes a changed copy.

    Attributes
    ----------
    radar : RadarConfig
        The radar (a ``preset`` name and overrides in a scene file).
    frames : int
        Frames to render, 1..10 000 000; frame f starts at ``f / radar.frame_rate_hz`` s.
    seed : int
        Seeds the thermal noise per (seed, sequence, frame).
    fidelity : {"rd-direct", "frame", "chirp", "sample", "auto"}
        How finely time is sampled; ``auto`` picks the cheapest level predicted within
        ``tolerance_db``.
    backend : {"auto", "analytic", "raytrace"}
        ``auto``: the ray tracer when there is an environment, else free space.
    tolerance_db : float
        Error budget in dB on the target region, for ``fidelity: auto`` and the
        re-tracing interval.
    precision : {"float64", "float32"}
        Floating-point precision of the synthesis.
    targets : tuple of PointTarget, PedestrianTarget or CyclistTarget
        The movers (``type: point | pedestrian | cyclist``).
    noise : NoiseConfig
        ``thermal`` receiver noise (kT0 F B), or ``empty_maps`` drawn from a dataset.
    impairments : ImpairmentsConfig, optional
        Front-end impairments (ADC, IQ imbalance, leakage, phase noise, DC offset).
    environment : Environment, optional
        Static surroundings for the ray tracer.
    raytrace : RaytraceConfig
        Settings of ``backend: raytrace``.
    base_dir : str
        Folder that relative mesh paths are resolved against (the scene file's).
    """

    model_config = ConfigDict(frozen=True, extra="forbid", arbitrary_types_allowed=True)

    radar: RadarConfig
    frames: StrictInt = Field(ge=1, le=10_000_000)
    seed: StrictInt = Field(default=0, ge=0, le=2**63 - 1)
    fidelity: Fidelity = "chirp"
    backend: BackendChoice = "auto"
    #: error budget (dB on the target region) for ``fidelity: auto`` and the re-tracing interval
    tolerance_db: Number = Field(default=0.5, gt=0.0, le=60.0)
    precision: Literal["float64", "float32"] = "float64"
    targets: tuple[Target, ...] = ()
    noise: NoiseConfig = NoiseConfig()
    impairments: ImpairmentsConfig | None = None
    environment: Environment | None = None
    raytrace: RaytraceConfig = RaytraceConfig()
    #: folder that relative mesh paths are resolved against (the scene file's)
    base_dir: str = "."

    def to_dict(self) -> dict[str, Any]:
        """Plain data (radar fully expanded) that `scene_from_dict` accepts."""
        d = self.model_dump(mode="json")
        if d.get("environment") is None:
            d.pop("environment", None)
        if d.get("impairments") is None:
            d.pop("impairments", None)
        return d

    def to_yaml(self) -> str:
        """The scene as YAML text that `fmcw_sim.scene_from_yaml` reads back.

        Returns
        -------
        str
            `to_dict` dumped in field order.
        """
        return yaml.safe_dump(self.to_dict(), sort_keys=False)

    def with_overrides(self, **changes: Any) -> Scene:
        """A new, re-validated scene with top-level keys replaced (``frames=10``).

        Parameters
        ----------
        **changes
            Top-level keys and their new values; None leaves a key as it is.

        Returns
        -------
        Scene

        Raises
        ------
        ConfigError
            A value that is not allowed.
        """
        d = self.to_dict()
        d.update({k: v for k, v in changes.items() if v is not None})
        return scene_from_dict(d)


# --------------------------------------------------------------------------- YAML
class _Loader(yaml.SafeLoader):
    """SafeLoader that reads ``77e9`` as a float (YAML 1.1 wants ``77.0e9``) and
    rejects duplicate keys."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def _construct_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen: set[Any] = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if not isinstance(key, (str, int, float, bool)) and key is not None:
            raise yaml.constructor.ConstructorError(
                None, None, f"keys must be plain names, got {type(key).__name__}", key_node.start_mark
            )
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", key_node.start_mark
            )
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


# ------------------------------------------------------------------ input limits
def _limit(name: str, default: int) -> int:
    """A limit on input size, raised with the environment variable ``name``."""
    raw = os.environ.get(name)
    if raw is None:
        return default
    try:
        value = int(raw)
    except ValueError:
        raise ConfigError(name, f"environment variable must be a whole number, got {raw!r}") from None
    if value < 1:
        raise ConfigError(name, f"environment variable must be >= 1, got {value}")
    return value


#: limits on a scene or config file, each raised by its environment variable:
#: size (FMCW_SIM_MAX_FILE_BYTES), values after YAML aliases are expanded
#: (FMCW_SIM_MAX_YAML_VALUES), nesting (FMCW_SIM_MAX_YAML_DEPTH), targets (FMCW_SIM_MAX_TARGETS)
MAX_FILE_BYTES, MAX_YAML_VALUES, MAX_YAML_DEPTH, MAX_TARGETS = 10 << 20, 1_000_000, 64, 10_000


def max_targets() -> int:
    """The largest number of targets a scene may have (``FMCW_SIM_MAX_TARGETS`` or the default)."""
    return _limit("FMCW_SIM_MAX_TARGETS", MAX_TARGETS)


def read_text_limited(path: Path, what: str) -> str:
    """A scene or config file's text, refused past FMCW_SIM_MAX_FILE_BYTES (10 MiB)."""
    limit = _limit("FMCW_SIM_MAX_FILE_BYTES", MAX_FILE_BYTES)
    try:
        size = path.stat().st_size
        if size > limit:
            raise ConfigError("", f"{what} {str(path)!r} is {size} bytes, over the limit of {limit} "
                              "(set FMCW_SIM_MAX_FILE_BYTES to raise it)")
        return path.read_text()
    except FileNotFoundError:
        raise ConfigError("", f"{what} {str(path)!r} does not exist") from None
    except (IsADirectoryError, UnicodeDecodeError, PermissionError) as exc:
        raise ConfigError("", f"{what} {str(path)!r} cannot be read: {exc.__class__.__name__}") from None


def _check_node_graph(node, source: str) -> None:
    """Refuse a YAML document whose aliases expand past FMCW_SIM_MAX_YAML_VALUES values or
    that nests deeper than FMCW_SIM_MAX_YAML_DEPTH, before it is constructed (a
    "billion laughs" is a few hundred bytes that expand to 10^9 values)."""
    max_values = _limit("FMCW_SIM_MAX_YAML_VALUES", MAX_YAML_VALUES)
    max_depth = _limit("FMCW_SIM_MAX_YAML_DEPTH", MAX_YAML_DEPTH)
    sizes: dict[int, int] = {}
    stack = [(node, 1, False)]
    while stack:  # iterative post-order: expanded size of every node once (aliases share nodes)
        n, depth, children_done = stack.pop()
        if depth > max_depth:
            raise ConfigError("", f"{source}: nested more than {max_depth} levels deep "
                              "(set FMCW_SIM_MAX_YAML_DEPTH to raise it)")
        if id(n) in sizes:
            continue
        kids = []
        if isinstance(n, yaml.MappingNode):
            kids = [x for kv in n.value for x in kv]
        elif isinstance(n, yaml.SequenceNode):
            kids = list(n.value)
        if children_done or not kids:
            total = 1 + sum(sizes[id(k)] for k in kids)
            if total > max_values:
                raise ConfigError("", f"{source}: expands to more than {max_values} values (YAML aliases?) "
                                  "(set FMCW_SIM_MAX_YAML_VALUES to raise it)")
            sizes[id(n)] = total
        else:
            stack.append((n, depth, True))
            stack.extend((k, depth + 1, False) for k in kids if id(k) not in sizes)


def parse_yaml(text: str, *, source: str = "<string>") -> Any:
    """Parse YAML text with this project's loader; errors become ConfigError, and so do
    documents past the input limits (see MAX_FILE_BYTES and its neighbours)."""
    limit = _limit("FMCW_SIM_MAX_FILE_BYTES", MAX_FILE_BYTES)
    if len(text) > limit:
        raise ConfigError("", f"{source}: {len(text)} characters, over the limit of {limit} "
                          "(set FMCW_SIM_MAX_FILE_BYTES to raise it)")
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_node_graph(node, source)
        return loader.construct_document(node)
    except RecursionError:
        raise ConfigError("", f"{source}: nested too deeply to read (more than "
                          f"{_limit('FMCW_SIM_MAX_YAML_DEPTH', MAX_YAML_DEPTH)} levels are refused)") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError("", f"{source}: not valid YAML{where}: {problem}") from None
    finally:
        loader.dispose()


# ----------------------------------------------------------------------- loading
def split_radar(data: Any, what: str) -> tuple[RadarConfig, dict]:
    """Check that a document is a mapping with a ``radar`` section; build the radar.

    Returns the radar and the rest of the document (a copy without ``radar``).
    """
    if not isinstance(data, dict):
        raise ConfigError("", f"a {what} must be a mapping of keys, got {type(data).__name__}")
    data = dict(data)
    if "radar" not in data:
        raise ConfigError("radar", "required field is missing (give {preset: NAME} or every radar field)")
    return radar_from_dict(data.pop("radar"), prefix="radar"), data


def environment_keys(data: dict, base_dir: str | Path | None) -> dict:
    """Shared by scenes and dataset configs: record where relative mesh paths start, and
    treat an empty ``environment`` as none. ``data`` is the copy ``split_radar`` made."""
    if base_dir is not None:
        data["base_dir"] = str(base_dir)
    if data.get("environment") in ({}, None):
        data.pop("environment", None)
    return data


def migrate_fidelity(data: dict) -> dict:
    """``fidelity: raytrace`` (before backends and levels were two keys) means
    ``backend: raytrace`` at ``fidelity: chirp``: rewrite it so, with a FutureWarning
    that says what to write. ``data`` is a copy the caller owns."""
    if data.get("fidelity") != "raytrace":
        return data
    backend = data.get("backend", "auto")
    if backend == "analytic":
        raise ConfigError("fidelity", "'raytrace' is not a fidelity level, and backend: analytic contradicts it; "
                          "write backend: raytrace with a level (rd-direct, frame, chirp, sample, auto)")
    warnings.warn("fidelity: raytrace is deprecated; write backend: raytrace and fidelity: chirp (what it "
                  "rendered), or fidelity: auto to let the error budget pick the level", FutureWarning, stacklevel=3)
    data["fidelity"], data["backend"] = "chirp", "raytrace"
    return data


def scene_from_dict(data: Any, *, base_dir: str | Path | None = None) -> Scene:
    """Validate a scene given as plain data (the dict a scene YAML file parses to).

    Parameters
    ----------
    data : dict
        The scene's keys (``radar``, ``frames``, ``targets``, ...), as in a scene file.
    base_dir : str or Path, optional
        Where relative mesh files are looked for (default: the document's own
        ``base_dir`` key, else the working directory).

    Returns
    -------
    Scene
        The validated, frozen scene.

    Raises
    ------
    ConfigError
        Naming the field path (``targets[0].rcs_dbsm``) and what is allowed.
    """
    radar, data = split_radar(data, "scene")
    data = migrate_fidelity(environment_keys(data, base_dir))
    targets = data.get("targets")
    if targets is None:
        data.pop("targets", None)
    elif not isinstance(targets, list):
        raise ConfigError("targets", f"must be a list of targets, got {type(targets).__name__}")
    elif len(targets) > max_targets():
        raise ConfigError("targets", f"{len(targets)} targets, over the limit of {max_targets()} "
                          "(set FMCW_SIM_MAX_TARGETS to raise it)")
    try:
        scene = Scene.model_validate({"radar": radar, **data})
    except ValidationError as exc:
        raise from_pydantic(exc, tags=frozenset(TARGET_TYPES)) from None
    _check_targets_against_radar(scene)
    scene = _check_environment(scene)
    _check_noise(scene)
    _check_impairments(scene)
    return scene


#: ``rd-direct`` models an ADC's error as white noise only where the thermal noise dithers the
#: quantiser: its standard deviation per real channel at least this many steps (Widrow's
#: condition; measured by benchmarks/front_end_floor.py: floors within 0.3 dB of ``frame``)
RD_DIRECT_MIN_DITHER_STEPS = 0.5


def rd_direct_adc_problem(noise_power_w: float, sampling: str, *, thermal: bool, bits: int, full_scale_dbm: float,
                          leakage_dbm: float | None = None, dc_offset_dbm: float | None = None) -> str | None:
    """Why ``rd-direct`` cannot stand in for an ADC (None when it can).

    Its model, white error noise of the power a Gaussian input gives, holds when the thermal
    noise dithers the quantiser (sigma >= `RD_DIRECT_MIN_DITHER_STEPS` steps) and the static
    tones (leakage, DC offset) with the noise stay below full scale. A coarser step's error
    follows the signal: with a target or leakage in view it goes into the tones' harmonics,
    not the floor (``frame``'s floor then lies up to 10 dB below the white model's), and a
    clipping ADC compresses everything; both need IF samples.
    """
    from .core.impairments import full_scale_amplitude

    amp = full_scale_amplitude(full_scale_dbm)
    step = 2.0 * amp / 2**bits
    sigma = math.sqrt(noise_power_w if sampling == "real" else noise_power_w / 2.0) if thermal else 0.0
    if sigma < RD_DIRECT_MIN_DITHER_STEPS * step:
        if not thermal:
            return "needs thermal noise to dither the quantiser at rd-direct (noise.thermal is false); use frame"
        max_fs = 10.0 * math.log10((sigma / RD_DIRECT_MIN_DITHER_STEPS) ** 2 * 4.0**bits / 8.0) + 30.0
        return (f"the thermal noise ({20.0 * math.log10(sigma / step):+.1f} dB re one step of {bits} bits at "
                f"{full_scale_dbm:g} dBm) does not dither the quantiser: its error then follows the signal (the "
                "tones' harmonics, not a floor) and needs IF samples; rd-direct takes a step of at most "
                f"{1 / RD_DIRECT_MIN_DITHER_STEPS:g} sigma (full_scale_dbm <= {max_fs:.1f} at {bits} bits, or more "
                "bits); or use frame")
    peak = 0.0
    if leakage_dbm is not None:
        p = 10.0 ** ((leakage_dbm - 30.0) / 10.0)
        peak += math.sqrt(2.0 * p if sampling == "real" else p)
    if dc_offset_dbm is not None:
        p = 10.0 ** ((dc_offset_dbm - 30.0) / 10.0)
        peak += math.sqrt(p if sampling == "real" else p / 2.0)
    if peak + 4.0 * sigma > amp:
        return (f"the leakage and DC offset with the noise reach the ADC's full scale ({full_scale_dbm:g} dBm): it "
                "clips, and clipping's harmonics and compression need IF samples; use frame")
    return None


def _check_impairments(scene: Scene) -> None:
    imp = scene.impairments
    if imp is None or not imp.any:
        return
    if imp.iq_imbalance is not None and scene.radar.sampling != "complex":
        raise ConfigError("impairments.iq_imbalance", "needs complex (I/Q) sampling; the radar samples "
                          f"{scene.radar.sampling!r}")
    if scene.fidelity == "rd-direct" and imp.phase_noise is not None:
        raise ConfigError("impairments.phase_noise", "needs IF samples, which rd-direct does not make (its ADC, "
                          "leakage, DC offset and IQ imbalance are modelled in the map); use frame, chirp, sample "
                          "or auto (which then picks among those)")
    if scene.fidelity == "rd-direct" and imp.adc is not None:
        why = rd_direct_adc_problem_of(scene)
        if why:
            raise ConfigError("impairments.adc", why)


def rd_direct_adc_problem_of(scene: Scene) -> str | None:
    """`rd_direct_adc_problem` for a scene's radar, noise and impairments (None without an ADC)."""
    imp = scene.impairments
    if imp is None or imp.adc is None:
        return None
    return rd_direct_adc_problem(scene.radar.noise_power_w, scene.radar.sampling, thermal=scene.noise.thermal,
                                 bits=imp.adc.bits, full_scale_dbm=imp.adc.full_scale_dbm,
                                 leakage_dbm=None if imp.leakage is None else imp.leakage.power_dbm,
                                 dc_offset_dbm=imp.dc_offset_dbm)
    if scene.noise.empty_maps is not None:
        raise ConfigError("impairments", "act on IF samples; noise.empty_maps adds measured maps, which hold the "
                          "receiver's own impairments already")


def _check_noise(scene: Scene) -> None:
    """Empty-map noise: replaces the thermal noise; the file must be a dataset whose maps
    match the radar's and whose unit converts to dBm."""
    n = scene.noise
    if n.empty_maps is None:
        if n.empty_maps_offset_db is not None:
            raise ConfigError("noise.empty_maps_offset_db", "applies to noise.empty_maps, which is not given")
        return
    if n.thermal:
        raise ConfigError("noise.thermal", "must be false with noise.empty_maps: the measured maps already hold "
                          "the receiver's noise")
    from .noise import empty_maps

    empty_maps(str(empty_maps_path(scene)), (scene.radar.n_doppler, scene.radar.range_bins), n.empty_maps_offset_db)


def empty_maps_path(scene: Scene) -> Path:
    """The scene's ``noise.empty_maps``, relative to the scene file's folder."""
    p = Path(scene.noise.empty_maps)
    return p if p.is_absolute() else Path(scene.base_dir) / p


def _check_environment(scene: Scene) -> Scene:
    """Materials defined at the carrier, mesh files readable with plausible units; an
    environment needs the ray tracer (``backend: auto`` takes it)."""
    env = scene.environment
    if env is None or env.is_empty:
        return scene
    if scene.backend == "analytic" and env.meshes:
        raise ConfigError("backend", "'analytic' renders an environment of planes, boxes and cylinders by the "
                          "image method; environment.meshes need backend: raytrace (or auto)")
    if scene.backend == "analytic" and env.n_reflectors > MAX_IMAGE_REFLECTORS:
        raise ConfigError("environment", f"has {env.n_reflectors} flat reflectors (the ground, walls, 6 faces a "
                          f"box, a face a cylinder); the image method takes at most {MAX_IMAGE_REFLECTORS} (its "
                          "second order enumerates every pair); use backend: raytrace (or auto)")
    f_hz = scene.radar.carrier_frequency_hz
    for field, obj in env.surfaces():
        try:
            material_properties(obj.material, f_hz, env.materials)
        except (KeyError, ValueError) as exc:
            raise ConfigError(f"{field}.material", str(exc.args[0])) from None
        if field.startswith("environment.meshes"):
            try:
                mesh_world(obj, Path(scene.base_dir))
            except ValueError as exc:
                what = "units" if "units" in str(exc) and "plausible" in str(exc) else "file"
                raise ConfigError(f"{field}.{what}", str(exc)) from None
    return scene


def scene_from_yaml(text: str, *, base_dir: str | Path | None = None, source: str = "<string>") -> Scene:
    """Validate a scene given as YAML text (a dataset's ``scene_yaml`` or ``sequence_scenes`` entry).

    Parameters
    ----------
    text : str
        The scene as YAML.
    base_dir : str or Path, optional
        Where relative mesh files are looked for.
    source : str
        A name for the text in error messages (a file name, ``"<string>"``).

    Returns
    -------
    Scene

    Raises
    ------
    ConfigError
        Not YAML, or a field is not allowed (naming its path)."""
    return scene_from_dict(parse_yaml(text, source=source), base_dir=base_dir)


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene YAML file.

    Parameters
    ----------
    path : str or Path
        The YAML file (the keys of `Scene`: ``radar``, ``frames``, ``targets``,
        ``fidelity``, ``noise``, ``environment``, ...). Relative mesh files are looked
        for beside it.

    Returns
    -------
    Scene
        The validated, frozen scene.

    Raises
    ------
    ConfigError
        The file cannot be read, is too large, is not YAML, or a field is not allowed;
        the message names the field path (``targets[0].rcs_dbsm``) and the allowed
        range.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> import fmcw_sim as fs
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "street.yaml"
    >>> _ = path.write_text('''
    ... radar: {preset: tef810x-paper}
    ... frames: 4
    ... targets:
    ...   - {type: point, position_m: [8.0, 0.0, 1.0], velocity_mps: [-2.0, 0.0, 0.0], rcs_dbsm: 10}
    ...   - {type: pedestrian, position_m: [6.0, 1.0, 0.0], heading_deg: 180, speed_mps: 1.2}
    ... ''')
    >>> scene = fs.load_scene(path)
    >>> scene.frames, [t.class_name for t in scene.targets]
    (4, ['point', 'pedestrian'])
    >>> round(scene.radar.range_resolution_m, 3)   # c / (2 B), m
    0.1
    """
    path = Path(path)
    text = read_text_limited(path, "scene file")
    return scene_from_dict(parse_yaml(text, source=str(path)), base_dir=path.parent)


def _sequence_end_s(scene: Scene) -> float:
    radar = scene.radar
    return (scene.frames - 1) * radar.frame_period_s + radar.active_frame_duration_s


def _closest_range_m(target: PointTarget, origin: np.ndarray, t_end_s: float) -> float:
    """Smallest distance to ``origin`` over 0 <= t <= t_end (closed form, linear motion)."""
    d0 = np.asarray(target.position_m, dtype=float) - origin
    v = np.asarray(target.velocity_mps, dtype=float)
    vv = float(v @ v)
    t = 0.0 if vv == 0 else min(max(-float(d0 @ v) / vv, 0.0), t_end_s)
    return float(np.linalg.norm(d0 + v * t))


def _check_targets_against_radar(scene: Scene) -> None:
    """A target that never comes within the unambiguous range is an error (a unit
    mistake, most likely); one that is out of it only part of the time is not."""
    radar = scene.radar
    origin = np.asarray(radar.position_m)
    t_end = _sequence_end_s(scene)
    for i, target in enumerate(scene.targets):
        if isinstance(target, PointTarget):
            r = _closest_range_m(target, origin, t_end)
        else:  # the reference point, sampled over the scene
            t = np.linspace(0.0, t_end, min(2000, scene.frames + 1))
            ground, _ = target.ground_track(t)
            r = float(np.min(np.linalg.norm(ground - origin, axis=-1)))
        if r >= radar.max_range_m:
            raise ConfigError(
                f"targets[{i}].position_m",
                f"the target stays at least {r:.3f} m from the radar during the scene, beyond its "
                f"unambiguous range (allowed: within {radar.max_range_m:.3f} m at some time)",
            )


def scene_warnings(scene: Scene) -> list[str]:
    """Advice about a valid scene: targets outside the map or past +-v_max.

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    list of str
        One sentence per finding (empty when there is nothing to say); ``fmcw-sim
        render`` prints them, a library caller decides."""
    radar = scene.radar
    out = []
    origin = np.asarray(radar.position_m)
    t_mid = (radar.chirps_per_frame // 2) * radar.chirp_interval_s
    for i, target in enumerate(scene.targets):
        p, v = target.reference_state(t_mid)
        d = p - origin
        r = float(np.linalg.norm(d))
        vr = float(np.dot(d, v) / r) if r > 0 else 0.0
        if r >= radar.map_max_range_m:
            out.append(
                f"targets[{i}]: range {r:.2f} m is outside the map (0 .. {radar.map_max_range_m:.2f} m); "
                "it is rendered but cropped away"
            )
        p_end, _ = target.reference_state(_sequence_end_s(scene))
        r_end = float(np.linalg.norm(p_end - origin))
        if max(r, r_end) >= radar.max_range_m:
            out.append(
                f"targets[{i}]: is beyond the unambiguous range {radar.max_range_m:.2f} m during part of the "
                "scene (the IF low-pass removes it there)"
            )
        if r_end >= radar.map_max_range_m > r:
            out.append(f"targets[{i}]: leaves the map (range {r_end:.2f} m) before the last frame")
        if abs(vr) >= radar.max_velocity_mps:
            wraps = math.floor((vr + radar.max_velocity_mps) / (2 * radar.max_velocity_mps))
            alias = vr - 2 * radar.max_velocity_mps * wraps
            out.append(
                f"targets[{i}]: radial velocity {vr:+.2f} m/s is past the unambiguous "
                f"+-{radar.max_velocity_mps:.2f} m/s; it aliases to {alias:+.2f} m/s"
            )
        elif not isinstance(target, PointTarget) and max_part_speed(target) >= radar.max_velocity_mps:
            out.append(
                f"targets[{i}]: {target.class_name} parts (limbs, wheel tops) reach up to "
                f"{max_part_speed(target):.1f} m/s, past +-{radar.max_velocity_mps:.2f} m/s: they alias "
                "(wrapped, as a real FFT does)"
            )
    return out


def max_part_speed(target) -> float:
    """Upper bound on the speed of any part: 2 v for a wheel top, 4 V for a foot."""
    return 2.0 * target.speed_mps if target.class_name == "cyclist" else 4.0 * target.speed_mps


def load_radar(spec: str | Path) -> RadarConfig:
    """A radar from a preset name or a YAML file of radar fields (``preset:`` allowed).

    Parameters
    ----------
    spec : str or Path
        A key of `PRESETS`, or the path of a YAML file of `RadarConfig`
        fields.

    Returns
    -------
    RadarConfig

    Raises
    ------
    ConfigError
        Neither a preset nor a readable file of valid fields."""
    from .radar import PRESETS

    if str(spec) in PRESETS:
        return radar_from_dict({"preset": str(spec)})
    path = Path(spec)
    if not path.is_file():
        raise ConfigError("radar", f"{str(spec)!r} is neither a preset ({', '.join(PRESETS)}) nor an existing file")
    data = parse_yaml(read_text_limited(path, "radar file"), source=str(path))
    if isinstance(data, dict) and set(data) == {"radar"}:
        data = data["radar"]
    return radar_from_dict(data, prefix="radar")
