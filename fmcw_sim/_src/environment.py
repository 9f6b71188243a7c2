"""The ``environment`` section of a scene: ground, walls, boxes, meshes and materials.

::

    environment:
      ground: {height_m: 0.0, material: concrete}
      walls:
        - {position_m: [6, 2, 1.25], size_m: [12, 2.5], orientation_deg: [0, 0, 0], material: concrete}
      boxes:
        - {position_m: [5, 0, 0.5], size_m: [0.5, 2, 1], material: metal}
      cylinders:
        - {position_m: [4, -2, 0], radius_m: 0.05, height_m: 3, material: metal}
      meshes:
        - {file: car.ply, units: mm, position_m: [8, -2, 0], material: metal}
      materials:
        wet_asphalt: {relative_permittivity: 5.0, conductivity_s_per_m: 2.0}

Geometry (metres, degrees; the scene's x-y-z frame with z up):

* ``ground``: the plane z = ``height_m``, a square of side ``size_m`` centred under the
  radar. Reflection uses the material as a slab of ``thickness_m`` (default 1 m, which
  for any lossy ground is the half-space Fresnel coefficient).
* ``walls``: flat rectangles (Sionna RT's slab model: one surface whose reflection
  includes the internal bounces of a slab ``thickness_m`` thick). ``size_m`` is
  [length, height]; unrotated, a wall runs along x and faces +-y; ``position_m`` is
  its centre.
* ``boxes``: closed cuboids, ``size_m`` [x, y, z] before rotation, ``position_m`` the
  centre; they reflect on every face and shadow what is behind them.
* ``cylinders``: upright closed cylinders (posts, poles): ``position_m`` the centre of
  the base, ``radius_m``, ``height_m``, ``sections`` faces around (default 16).
* ``meshes``: PLY / OBJ files read with trimesh. ``units`` is required (m, cm, mm,
  in, ft); the file's coordinates are scaled by it, then rotated and moved.

``orientation_deg`` is [yaw, pitch, roll]: rotations about z, y and x, applied in
that order as in Sionna RT. ``scattering_coefficient`` S (0-1, default 0) of any
surface sends the fraction S^2 of the reflected energy into a Lambertian lobe
(Sionna RT's diffuse model); it only matters with ``raytrace.clutter_diffuse``.

Validated without importing the ray tracer.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, StrictStr

from .types import Angles, Number, Position, Vec3

#: mesh units and their length in metres
UNITS_M = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}
#: a mesh whose largest extent, in metres, falls outside this range has the wrong units
MESH_EXTENT_M = (0.01, 2000.0)
#: the most walls, boxes, cylinders or meshes an environment holds, each (the ray tracer
#: builds one Sionna object per entry; a street needs tens)
MAX_OBJECTS = 500
#: the most flat reflectors the image method takes (its second order enumerates every
#: ordered pair: 128 reflectors are 16 256 legs; a drawn street has about 30)
MAX_IMAGE_REFLECTORS = 128


class _Strict(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class CustomMaterial(_Strict):
    """A material given by its electrical properties (constant over frequency)."""

    relative_permittivity: Number = Field(ge=1.0, le=1000.0)
    conductivity_s_per_m: Number = Field(ge=0.0, le=1e8)


class Ground(_Strict):
    height_m: Number = 0.0
    material: StrictStr
    scattering_coefficient: Number = Field(default=0.0, ge=0.0, le=1.0)
    size_m: Number | None = Field(default=None, gt=0.0, le=20_000.0)
    thickness_m: Number = Field(default=1.0, gt=0.0, le=100.0)


class Wall(_Strict):
    position_m: Position
    size_m: tuple[Number, Number] = Field(description="[length, height]")
    orientation_deg: Angles = (0.0, 0.0, 0.0)
    material: StrictStr
    thickness_m: Number = Field(default=0.2, gt=0.0, le=100.0)
    scattering_coefficient: Number = Field(default=0.0, ge=0.0, le=1.0)

    def model_post_init(self, _ctx) -> None:
        """Refuse a wall of zero or negative size."""
        if min(self.size_m) <= 0:
            raise ValueError("size_m must be positive")


class Box(_Strict):
    position_m: Position
    size_m: Vec3
    orientation_deg: Angles = (0.0, 0.0, 0.0)
    material: StrictStr
    scattering_coefficient: Number = Field(default=0.0, ge=0.0, le=1.0)


class Cylinder(_Strict):
    """An upright circular cylinder (a post, a pole, a bollard): ``position_m`` is the centre
    of its base, closed top and bottom, ``sections`` flat faces around."""

    position_m: Position
    radius_m: Number = Field(gt=0.0, le=100.0)
    height_m: Number = Field(gt=0.0, le=1000.0)
    material: StrictStr
    scattering_coefficient: Number = Field(default=0.0, ge=0.0, le=1.0)
    sections: int = Field(default=16, ge=3, le=256)


class MeshObject(_Strict):
    file: StrictStr
    units: Literal["m", "cm", "mm", "in", "ft"]
    position_m: Position = (0.0, 0.0, 0.0)
    orientation_deg: Angles = (0.0, 0.0, 0.0)
    material: StrictStr
    scattering_coefficient: Number = Field(default=0.0, ge=0.0, le=1.0)


class Environment(_Strict):
    """The static surroundings of a scene that the ray tracer sees (``environment:``).

    Attributes
    ----------
    ground : Ground, optional
        The plane z = ``height_m`` (m) of one material.
    walls : tuple of Wall
        Flat rectangles: ``position_m`` (m), ``size_m`` [length, height] (m),
        ``orientation_deg`` [yaw, pitch, roll] (degrees), material.
    boxes : tuple of Box
        Closed cuboids: ``size_m`` [x, y, z] (m) before rotation, ``position_m`` (m).
    cylinders : tuple of Cylinder
        Upright closed cylinders: ``position_m`` the base's centre, ``radius_m``, ``height_m``.
    meshes : tuple of MeshObject
        PLY / OBJ files read with trimesh, scaled from their ``units`` to m.
    materials : dict of str to CustomMaterial
        Materials the scene defines by name (relative permittivity, conductivity in
        S/m), beside the built-in ITU ones.

    Notes
    -----
    ``backend: raytrace`` renders every environment (Sionna RT); ``backend: analytic``
    renders one of planes, boxes and cylinders by the image method (`fmcw_sim._src.images`:
    specular paths of up to two bounces, static returns, diffuse clutter) and refuses
    meshes.
    """

    ground: Ground | None = None
    walls: tuple[Wall, ...] = Field(default=(), max_length=MAX_OBJECTS)
    boxes: tuple[Box, ...] = Field(default=(), max_length=MAX_OBJECTS)
    cylinders: tuple[Cylinder, ...] = Field(default=(), max_length=MAX_OBJECTS)
    meshes: tuple[MeshObject, ...] = Field(default=(), max_length=MAX_OBJECTS)
    materials: dict[StrictStr, CustomMaterial] = {}

    @property
    def n_reflectors(self) -> int:
        """Flat reflectors the image method sees: the ground, each wall, each box's six faces,
        each cylinder's face toward the radar."""
        return (self.ground is not None) + len(self.walls) + 6 * len(self.boxes) + len(self.cylinders)

    @property
    def is_empty(self) -> bool:
        """True when there is no ground, wall, box, cylinder or mesh."""
        return self.ground is None and not (self.walls or self.boxes or self.cylinders or self.meshes)

    def surfaces(self):
        """(field path, object) of every surface, in a fixed order."""
        out = []
        if self.ground is not None:
            out.append(("environment.ground", self.ground))
        for name in ("walls", "boxes", "cylinders", "meshes"):
            out.extend((f"environment.{name}[{i}]", o) for i, o in enumerate(getattr(self, name)))
        return out


def rotation_matrix(orientation_deg) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), Sionna RT's convention for (alpha, beta, gamma)."""
    a, b, g = np.radians(np.asarray(orientation_deg, dtype=float))
    rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    rx = np.array([[1, 0, 0], [0, np.cos(g), -np.sin(g)], [0, np.sin(g), np.cos(g)]])
    return rz @ ry @ rx


def cylinder_mesh(c: Cylinder, facing=None) -> tuple[np.ndarray, np.ndarray]:
    """A closed prism of ``c.sections`` faces standing on ``c.position_m``: (vertices, faces),
    its faces outward.

    ``facing`` (x, y): turn the prism so that one face's normal points there in plan. A
    round pole always has a specular point toward a monostatic radar; a faceted one has one
    only where a face looks straight at it, so the ray tracer turns a face to the radar.
    """
    n = c.sections
    turn = 0.0
    if facing is not None:  # face k's normal is at angle (2k + 1) pi / n; put face 0's at the bearing
        turn = math.atan2(facing[1] - c.position_m[1], facing[0] - c.position_m[0]) - math.pi / n
    a = 2.0 * np.pi * np.arange(n) / n + turn
    ring = np.stack([c.radius_m * np.cos(a), c.radius_m * np.sin(a), np.zeros(n)], axis=1)
    base = np.asarray(c.position_m, dtype=float)
    verts = np.concatenate([ring + base, ring + base + [0.0, 0.0, c.height_m],
                            [base, base + [0.0, 0.0, c.height_m]]])
    i = np.arange(n)
    j = (i + 1) % n
    sides = np.concatenate([np.stack([i, j, n + j], 1), np.stack([i, n + j, n + i], 1)])
    bottom = np.stack([np.full(n, 2 * n), j, i], 1)
    top = np.stack([np.full(n, 2 * n + 1), n + i, n + j], 1)
    return verts, np.concatenate([sides, bottom, top])


def rectangle(centre, size_u: float, size_v: float, u, v) -> tuple[np.ndarray, np.ndarray]:
    """Two triangles spanning ``centre +- size_u/2 u +- size_v/2 v``: (vertices, faces)."""
    c, u, v = (np.asarray(x, dtype=float) for x in (centre, u, v))
    hu, hv = 0.5 * size_u * u, 0.5 * size_v * v
    verts = np.array([c - hu - hv, c + hu - hv, c + hu + hv, c - hu + hv])
    return verts, np.array([[0, 1, 2], [0, 2, 3]])


def load_mesh_file(path: Path):
    """Read a mesh with trimesh; (vertices (n, 3) in file units, faces (m, 3)).

    Raises ValueError naming what is wrong (missing, not a mesh, no triangles).
    """
    import trimesh

    if not path.is_file():
        raise ValueError(f"mesh file {str(path)!r} does not exist")
    if path.suffix.lower() not in (".ply", ".obj"):
        raise ValueError(f"mesh file {str(path)!r} must be a .ply or .obj file")
    try:
        mesh = trimesh.load(str(path), force="mesh")
    except Exception as exc:  # trimesh raises many types for garbage input
        raise ValueError(f"{str(path)!r} is not a readable {path.suffix} mesh "
                         f"({exc.__class__.__name__}: {exc})") from None
    faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))))
    verts = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=float)
    if faces.ndim != 2 or len(faces) == 0 or len(verts) < 3:
        raise ValueError(f"{str(path)!r} contains no triangles (is it a point cloud or an empty file?)")
    if not np.all(np.isfinite(verts)):
        raise ValueError(f"{str(path)!r} has non-finite vertex coordinates")
    return verts, faces


def mesh_world(obj: MeshObject, base_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    """A mesh object's vertices in scene metres, after units, rotation and position.

    Raises ValueError when the file is unusable or its size in the stated units is
    absurd (largest extent outside ``MESH_EXTENT_M``): a mesh drawn in mm but declared
    in m would otherwise become a kilometre-sized object.
    """
    path = Path(obj.file)
    if not path.is_absolute():
        path = base_dir / path
    verts, faces = load_mesh_file(path)
    verts = verts * UNITS_M[obj.units]
    extent = float(np.max(verts.max(0) - verts.min(0)))
    lo, hi = MESH_EXTENT_M
    if not lo <= extent <= hi:
        raw = extent / UNITS_M[obj.units]
        fits = [u for u, s in UNITS_M.items() if lo <= raw * s <= hi]
        raise ValueError(
            f"with units {obj.units!r} the mesh is {extent:.4g} m across, outside the plausible "
            f"{lo:g}-{hi:g} m; check the units (the file is {raw:.4g} units across"
            + (f"; units that fit: {', '.join(fits)})" if fits else ")")
        )
    verts = verts @ rotation_matrix(obj.orientation_deg).T + np.asarray(obj.position_m)
    return verts, faces
