"""Environments drawn per place: a dataset config's ``environment`` given as distributions.

::

    environment:
      ground: {material: {choice: [concrete, asphalt]}, scattering_coefficient: {uniform: [0.0, 0.3]}}
      walls:                        # building fronts along the street
        count: {min: 0, max: 2}
        side: both                  # left (+y), right (-y) or both (each wall draws one)
        distance_m: {uniform: [3.0, 9.0]}     # from the radar's line of sight (x axis) to the wall
        along_m: {uniform: [2.0, 14.0]}       # the wall's centre, ahead of the radar
        yaw_deg: {uniform: [-10.0, 10.0]}     # 0: parallel to the line of sight
        length_m: {uniform: [6.0, 20.0]}
        height_m: {uniform: [2.5, 6.0]}
        material: {choice: [concrete, glass]}
      cars:                         # parked along a kerb, in a row with drawn gaps
        count: {min: 0, max: 4}
        side: both
        kerb_m: {uniform: [2.0, 3.5]}         # from the line of sight to the cars' near side
        start_m: {uniform: [0.5, 4.0]}        # the first car's rear, ahead of the radar
        gap_m: {uniform: [0.5, 4.0]}
        length_m: {uniform: [3.8, 4.9]}
        width_m: {uniform: [1.7, 1.9]}
        height_m: {uniform: [1.4, 1.7]}
        material: metal
        meshes: cars/               # optional: each car a PLY/OBJ file of this folder
        units: mm                   #   in these units (required with meshes)
      poles:                        # posts, lamp posts, bollards: upright cylinders
        count: {min: 0, max: 3}
        side: both
        distance_m: {uniform: [1.5, 4.0]}
        along_m: {uniform: [1.0, 15.0]}
        radius_m: {uniform: [0.04, 0.12]}
        height_m: {uniform: [1.0, 5.0]}
        material: metal
      radar: {height_m: {uniform: [0.5, 1.5]}, pitch_deg: {uniform: [-5.0, 5.0]}}
    sequences_per_place: 10         # a top-level key: sequences that share one drawn place

The street runs along the radar's line of sight (+x from the radar; left is +y). Place p
(sequences ``p * sequences_per_place`` onwards) is drawn from ``SeedSequence([seed, p, 2])``,
a stream of its own, so the same seed gives the same places and adding an environment
changes no target or front end; each sequence's stored scene holds its place as a plain
``environment`` (ground, walls, boxes, cylinders, meshes) and its radar's height and pitch.

A draw that cannot be: an object over the radar (within ``clearance_m`` of it) or two
objects through each other (a car through a wall, a pole in a car; walls may meet) is drawn
again, each object at most ``max_redraws`` times; then the place fails with an error naming
the distribution and what it kept hitting, never a hang.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, Field, StrictInt, model_validator

from .distributions import _FROZEN, Dist, NameChoice, NameDist, Normal, Uniform, draw, draw_name, names_of, support
from .environment import MAX_OBJECTS, CustomMaterial, load_mesh_file
from .errors import ConfigError, FieldValueError
from .types import Number

Side = Literal["left", "right", "both"]


class CountRange(BaseModel):
    """Objects of a kind per place: a uniform integer in [min, max]."""

    model_config = _FROZEN
    min: StrictInt = Field(default=0, ge=0, le=MAX_OBJECTS)
    max: StrictInt = Field(default=1, ge=0, le=MAX_OBJECTS)

    @model_validator(mode="after")
    def _order(self):
        if self.max < self.min:
            raise FieldValueError("max", f"must be >= min = {self.min}")
        return self


class GroundDist(BaseModel):
    model_config = _FROZEN
    material: NameDist = "concrete"
    scattering_coefficient: Dist = 0.0
    height_m: Dist = 0.0
    thickness_m: Number = Field(default=1.0, gt=0.0, le=100.0)


class WallsDist(BaseModel):
    model_config = _FROZEN
    count: CountRange = CountRange()
    side: Side = "both"
    distance_m: Dist
    along_m: Dist = Uniform(uniform=(2.0, 14.0))
    yaw_deg: Dist = 0.0
    length_m: Dist
    height_m: Dist
    material: NameDist = "concrete"
    thickness_m: Dist = 0.2
    scattering_coefficient: Dist = 0.0


class CarsDist(BaseModel):
    model_config = _FROZEN
    count: CountRange = CountRange()
    side: Side = "both"
    kerb_m: Dist
    start_m: Dist = Uniform(uniform=(0.5, 4.0))
    gap_m: Dist = Uniform(uniform=(0.5, 4.0))
    length_m: Dist = Uniform(uniform=(3.8, 4.9))
    width_m: Dist = Uniform(uniform=(1.7, 1.9))
    height_m: Dist = Uniform(uniform=(1.4, 1.7))
    yaw_deg: Dist = 0.0
    material: NameDist = "metal"
    scattering_coefficient: Dist = 0.0
    meshes: str | None = None
    units: Literal["m", "cm", "mm", "in", "ft"] | None = None

    @model_validator(mode="after")
    def _units(self):
        if self.meshes is not None and self.units is None:
            raise FieldValueError("units", "required with meshes: the length unit of the files' coordinates "
                                  "(m, cm, mm, in, ft)")
        return self


class PolesDist(BaseModel):
    model_config = _FROZEN
    count: CountRange = CountRange()
    side: Side = "both"
    distance_m: Dist
    along_m: Dist = Uniform(uniform=(1.0, 15.0))
    radius_m: Dist = 0.06
    height_m: Dist = 3.0
    material: NameDist = "metal"
    scattering_coefficient: Dist = 0.0


class RadarPlaceDist(BaseModel):
    model_config = _FROZEN
    height_m: Dist | None = None
    pitch_deg: Dist | None = None


class EnvironmentDist(BaseModel):
    """A place drawn per ``sequences_per_place`` sequences (see the module docstring).

    Attributes
    ----------
    ground : GroundDist, optional
        ``material`` (a name or ``{choice: [...]}``), ``scattering_coefficient``,
        ``height_m`` (distributions), ``thickness_m``.
    walls, cars, poles : optional
        Each with ``count: {min, max}``, ``side`` and its distributions.
    radar : RadarPlaceDist, optional
        ``height_m`` above the ground and ``pitch_deg`` of the radar.
    materials : dict of str to CustomMaterial
        Materials the choices may name, beside the built-in ones.
    clearance_m : float
        No object within this distance (m) of the radar, in plan.
    max_redraws : int
        Draws per object before the place fails.
    """

    model_config = _FROZEN
    ground: GroundDist | None = None
    walls: WallsDist | None = None
    cars: CarsDist | None = None
    poles: PolesDist | None = None
    radar: RadarPlaceDist | None = None
    materials: dict[str, CustomMaterial] = {}
    clearance_m: Number = Field(default=0.5, ge=0.0, le=100.0)
    max_redraws: StrictInt = Field(default=50, ge=1, le=10_000)

    # ------------------------------------------------------------------ checks at load
    def check(self, carrier_hz: float, base_dir: str) -> None:
        """Every name a material at the carrier, every length positive, every count within the limit."""
        from .materials import material_properties

        for kind in ("ground", "walls", "cars", "poles"):
            d = getattr(self, kind)
            if d is None:
                continue
            for name in names_of(d.material):
                try:
                    material_properties(name, carrier_hz, self.materials)
                except (KeyError, ValueError) as exc:
                    raise FieldValueError(f"environment.{kind}.material", str(exc.args[0])) from None
            for field in ("scattering_coefficient",):
                lo, hi = support(getattr(d, field))
                if lo < 0 or hi > 1:
                    raise FieldValueError(f"environment.{kind}.{field}", f"draws can reach [{lo:g}, {hi:g}]; a "
                                          "scattering coefficient lies in [0, 1]")
        positive = {"walls": ("distance_m", "length_m", "height_m", "thickness_m"),
                    "cars": ("kerb_m", "length_m", "width_m", "height_m", "gap_m"),
                    "poles": ("distance_m", "radius_m", "height_m")}
        for kind, fields in positive.items():
            d = getattr(self, kind)
            for field in fields if d is not None else ():
                lo, hi = support(getattr(d, field))
                zero_ok = field in ("gap_m", "distance_m", "kerb_m")
                if (lo < 0 if zero_ok else lo <= 0) or not math.isfinite(hi):
                    need = ">= 0" if zero_ok else "> 0"
                    raise FieldValueError(f"environment.{kind}.{field}", f"draws can reach [{lo:g}, {hi:g}]; it "
                                          f"must be {need} and bounded (a normal needs clip: [lo, hi])")
        if self.cars is not None and self.cars.meshes is not None:
            files = self.car_files(base_dir)
            if not files:
                raise FieldValueError("environment.cars.meshes", f"{self.cars.meshes!r} holds no .ply or .obj file")
            for f in files:  # a file in another unit than `units` says makes a car of kilometres or millimetres
                lo_c, hi_c = _mesh_bounds(f, self.cars.units)
                length = float(np.max(hi_c - lo_c))
                if not CAR_LENGTH_M[0] <= length <= CAR_LENGTH_M[1]:
                    raise FieldValueError("environment.cars.units", f"{f.name} is {length:.4g} m long in "
                                          f"{self.cars.units!r}: a car or van is {CAR_LENGTH_M[0]:g}-"
                                          f"{CAR_LENGTH_M[1]:g} m; give the unit its coordinates are in")
        if self.radar is not None and self.radar.height_m is not None:
            lo, hi = support(self.radar.height_m)
            if lo <= 0 or not math.isfinite(hi):
                raise FieldValueError("environment.radar.height_m", f"draws can reach [{lo:g}, {hi:g}]; the radar "
                                      "stands above the ground (> 0) at a bounded height")
        if self.radar is not None and self.radar.pitch_deg is not None:
            lo, hi = support(self.radar.pitch_deg)
            if lo < -60 or hi > 60:
                raise FieldValueError("environment.radar.pitch_deg", f"draws can reach [{lo:g}, {hi:g}]; a pitch "
                                      "lies in [-60, 60] deg")

    def car_files(self, base_dir: str) -> list[Path]:
        """The car meshes' files, sorted (the draw picks among them by index)."""
        folder = Path(self.cars.meshes)
        if not folder.is_absolute():
            folder = Path(base_dir) / folder
        if not folder.is_dir():
            raise FieldValueError("environment.cars.meshes", f"{str(folder)!r} is not a folder")
        return sorted(p for p in folder.iterdir() if p.suffix.lower() in (".ply", ".obj"))

    @property
    def is_constant(self) -> bool:
        """True when every place is the same (no distribution draws more than one value)."""
        return not _varies(self)

    # ------------------------------------------------------------------ drawing
    def draw_place(self, seed: int, place: int, radar_position, base_dir: str) -> tuple[dict, dict]:
        """Place ``place``: (a plain environment as a scene's ``environment`` block, the
        radar fields it sets: ``position_m`` and ``pitch_deg``).

        Raises
        ------
        ConfigError
            An object that found no free spot in ``max_redraws`` draws.
        """
        rng = np.random.default_rng(np.random.SeedSequence([seed, place, 2]))
        x0, y0, z0 = (float(v) for v in radar_position)
        radar: dict = {}
        ground_z = 0.0
        env: dict = {}
        if self.ground is not None:
            g = self.ground
            ground_z = draw(g.height_m, rng)
            env["ground"] = {"height_m": ground_z, "material": draw_name(g.material, rng),
                             "scattering_coefficient": draw(g.scattering_coefficient, rng),
                             "thickness_m": g.thickness_m}
        if self.radar is not None:
            if self.radar.height_m is not None:
                z0 = ground_z + draw(self.radar.height_m, rng)
                radar["position_m"] = [x0, y0, z0]
            if self.radar.pitch_deg is not None:
                radar["pitch_deg"] = draw(self.radar.pitch_deg, rng)
        layout = _Layout((x0, y0), self.clearance_m)
        if self.walls is not None:
            env["walls"] = self._walls(rng, layout, x0, y0, ground_z, place)
        if self.cars is not None:
            env.update(self._cars(rng, layout, x0, y0, ground_z, place, base_dir))
        if self.poles is not None:
            env["cylinders"] = self._poles(rng, layout, x0, y0, ground_z, place)
        if self.materials:
            env["materials"] = {k: v.model_dump() for k, v in self.materials.items()}
        return env, radar

    def _placed(self, kind: str, index: int, place: int, layout: _Layout, attempt) -> dict:
        """Call ``attempt()`` -> (footprint, object) until the footprint is free, at most
        ``max_redraws`` times."""
        hits: dict[str, int] = {}
        for _ in range(self.max_redraws):
            foot, obj = attempt()
            clash = layout.clash(foot, kind)
            if clash is None:
                layout.add(foot, kind)
                return obj
            hits[clash] = hits.get(clash, 0) + 1
        what = ", ".join(f"{n} x {k}" for k, n in sorted(hits.items(), key=lambda kv: -kv[1]))
        raise ConfigError(f"environment.{kind}", f"place {place}: no draw of {kind}[{index}] in {self.max_redraws} "
                          f"fits (it hit {what}); widen the {kind}' distances, lower count.max or raise max_redraws")

    def _walls(self, rng, layout, x0, y0, gz, place) -> list[dict]:
        d = self.walls
        out = []
        for i in range(int(rng.integers(d.count.min, d.count.max + 1))):
            def attempt():
                sign = _side(d.side, rng)
                dist, along = draw(d.distance_m, rng), draw(d.along_m, rng)
                yaw, length, height = draw(d.yaw_deg, rng), draw(d.length_m, rng), draw(d.height_m, rng)
                thick = draw(d.thickness_m, rng)
                centre = (x0 + along, y0 + sign * dist)
                obj = {"position_m": [centre[0], centre[1], gz + height / 2.0], "size_m": [length, height],
                       "orientation_deg": [yaw, 0.0, 0.0], "material": draw_name(d.material, rng),
                       "thickness_m": thick, "scattering_coefficient": draw(d.scattering_coefficient, rng)}
                return _Rect(centre, length / 2.0, thick / 2.0, yaw), obj
            out.append(self._placed("walls", i, place, layout, attempt))
        return out

    def _cars(self, rng, layout, x0, y0, gz, place, base_dir) -> dict:
        d = self.cars
        files = self.car_files(base_dir) if d.meshes is not None else []
        cursor = {+1: None, -1: None}  # the next free x on each side of the street
        boxes, meshes = [], []
        for i in range(int(rng.integers(d.count.min, d.count.max + 1))):
            def attempt():
                sign = _side(d.side, rng)
                kerb, yaw = draw(d.kerb_m, rng), draw(d.yaw_deg, rng)
                start = cursor[sign] if cursor[sign] is not None else x0 + draw(d.start_m, rng)
                rear = start + (draw(d.gap_m, rng) if cursor[sign] is not None else 0.0)
                material = draw_name(d.material, rng)
                scat = draw(d.scattering_coefficient, rng)
                if files:
                    f = files[int(rng.integers(len(files)))]
                    lo, hi = _mesh_bounds(f, d.units)
                    length, width, height = (hi - lo)
                else:
                    length, width, height = draw(d.length_m, rng), draw(d.width_m, rng), draw(d.height_m, rng)
                centre = (rear + length / 2.0, y0 + sign * (kerb + width / 2.0))
                if files:
                    # the file's footprint centre onto the slot, its lowest point onto the ground
                    mid = (lo + hi) / 2.0
                    c, s_ = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
                    off = (c * mid[0] - s_ * mid[1], s_ * mid[0] + c * mid[1])
                    obj = ("mesh", {"file": str(f), "units": d.units,
                                    "position_m": [centre[0] - off[0], centre[1] - off[1], gz - lo[2]],
                                    "orientation_deg": [yaw, 0.0, 0.0], "material": material,
                                    "scattering_coefficient": scat})
                else:
                    obj = ("box", {"position_m": [centre[0], centre[1], gz + height / 2.0],
                                   "size_m": [length, width, height], "orientation_deg": [yaw, 0.0, 0.0],
                                   "material": material, "scattering_coefficient": scat})
                return _Rect(centre, length / 2.0, width / 2.0, yaw), (sign, rear + length, obj)
            sign, end, (what, obj) = self._placed("cars", i, place, layout, attempt)
            cursor[sign] = end
            (meshes if what == "mesh" else boxes).append(obj)
        out = {}
        if boxes:
            out["boxes"] = boxes
        if meshes:
            out["meshes"] = meshes
        return out

    def _poles(self, rng, layout, x0, y0, gz, place) -> list[dict]:
        d = self.poles
        out = []
        for i in range(int(rng.integers(d.count.min, d.count.max + 1))):
            def attempt():
                sign = _side(d.side, rng)
                dist, along, r = draw(d.distance_m, rng), draw(d.along_m, rng), draw(d.radius_m, rng)
                centre = (x0 + along, y0 + sign * dist)
                obj = {"position_m": [centre[0], centre[1], gz], "radius_m": r, "height_m": draw(d.height_m, rng),
                       "material": draw_name(d.material, rng),
                       "scattering_coefficient": draw(d.scattering_coefficient, rng)}
                return _Disc(centre, r), obj
            out.append(self._placed("poles", i, place, layout, attempt))
        return out


def _side(side: str, rng: np.random.Generator) -> int:
    """+1 (left, +y) or -1 (right); ``both`` draws one (a draw is made whatever the side, so
    that changing the side changes nothing else of the place)."""
    u = rng.random()
    return {"left": 1, "right": -1}.get(side, 1 if u < 0.5 else -1)


#: the longest side a car mesh may have (m): a microcar to a long van or a small lorry
CAR_LENGTH_M = (1.5, 15.0)


def _mesh_bounds(path: Path, units: str) -> tuple[np.ndarray, np.ndarray]:
    """(lowest, highest) corner of a mesh file's bounding box, in metres."""
    from .environment import UNITS_M

    verts, _ = load_mesh_file(path)
    v = verts * UNITS_M[units]
    return v.min(axis=0), v.max(axis=0)


def _varies(model: Any) -> bool:
    """Whether any distribution inside ``model`` can draw more than one value."""
    if isinstance(model, Uniform):
        return model.uniform[1] > model.uniform[0]
    if isinstance(model, Normal):
        lo, hi = support(model)
        return model.normal[1] > 0 and hi > lo
    if isinstance(model, NameChoice):
        return len(set(model.choice)) > 1
    if isinstance(model, CountRange):
        return model.max > model.min
    if isinstance(model, BaseModel):
        if isinstance(model, (WallsDist, CarsDist, PolesDist)):
            if model.count.max == 0:
                return False
            if model.side == "both":
                return True
        if isinstance(model, CarsDist) and model.meshes is not None:
            return True  # several files, or at least one of unknown variety
        return any(_varies(getattr(model, k)) for k in type(model).model_fields)
    return False


# ------------------------------------------------------------------ footprints in plan
class _Rect:
    """An oriented rectangle in plan: centre, half length (along its yaw), half width."""

    def __init__(self, centre, half_u: float, half_v: float, yaw_deg: float):
        self.c = np.asarray(centre, dtype=float)
        a = math.radians(yaw_deg)
        self.u = np.array([math.cos(a), math.sin(a)])
        self.v = np.array([-math.sin(a), math.cos(a)])
        self.h = (half_u, half_v)

    def corners(self) -> np.ndarray:
        hu, hv = self.h[0] * self.u, self.h[1] * self.v
        return self.c + np.array([hu + hv, hu - hv, -hu - hv, -hu + hv])

    def distance_to(self, p) -> float:
        """Distance from point p to the rectangle (0 inside)."""
        d = np.asarray(p, dtype=float) - self.c
        du = max(abs(float(d @ self.u)) - self.h[0], 0.0)
        dv = max(abs(float(d @ self.v)) - self.h[1], 0.0)
        return math.hypot(du, dv)


class _Disc:
    def __init__(self, centre, r: float):
        self.c, self.r = np.asarray(centre, dtype=float), r


def _overlap(a, b) -> bool:
    """Whether two footprints (rectangles or discs) intersect."""
    if isinstance(a, _Disc) and isinstance(b, _Disc):
        return float(np.hypot(*(a.c - b.c))) < a.r + b.r
    if isinstance(a, _Disc):
        a, b = b, a
    if isinstance(b, _Disc):
        return a.distance_to(b.c) < b.r
    for axis in (a.u, a.v, b.u, b.v):  # separating axis theorem
        pa, pb = a.corners() @ axis, b.corners() @ axis
        if pa.max() <= pb.min() or pb.max() <= pa.min():
            return False
    return True


class _Layout:
    """The footprints placed so far, and the radar's keep-out disc."""

    def __init__(self, radar_xy, clearance: float):
        self.radar = _Disc(radar_xy, clearance)
        self.items: list[tuple[str, object]] = []

    def clash(self, foot, kind: str) -> str | None:
        """What ``foot`` would hit: ``"the radar"``, another kind's name, or None."""
        if _overlap(foot, self.radar) or (isinstance(foot, _Rect) and foot.distance_to(self.radar.c) == 0.0):
            return "the radar"
        for k, other in self.items:
            if kind == "walls" and k == "walls":
                continue  # walls may meet (corners)
            if _overlap(foot, other):
                return k
        return None

    def add(self, foot, kind: str) -> None:
        self.items.append((kind, foot))


def environment_tag(value: Any) -> str | None:
    """``environment`` of a dataset config: ``plain`` (one environment for every sequence,
    as a scene's) or ``drawn`` (an `EnvironmentDist`)."""
    if isinstance(value, EnvironmentDist):
        return "drawn"
    if not isinstance(value, dict):
        return "plain"
    given = {k for k, v in value.items() if v is not None}
    if given & {"cars", "poles", "radar", "clearance_m", "max_redraws"} or isinstance(value.get("walls"), dict):
        return "drawn"
    g = value.get("ground")
    if isinstance(g, dict) and any(isinstance(v, dict) for v in g.values()):
        return "drawn"
    return "plain"
