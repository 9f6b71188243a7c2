"""Multipath at the analytic levels: the image method through a scene's environment.

``backend: analytic`` with an environment of planes and boxes (ground, walls, boxes,
cylinders; meshes need the ray tracer) adds, to each scatterer's direct path, every
specular path with up to two bounces in all (one on each leg, or two on one leg), each
reflector a finite rectangle with its material's slab coefficient
(`fmcw_sim._src.core.multipath`), visibility tested against boxes, cylinders and walls;
and the environment's own static returns: every reflector's specular return to the radar
(first order) and every pair's (second order: wall-ground dihedrals, corners), and the
diffuse clutter of rough surfaces (``scattering_coefficient`` S > 0) as static point
scatterers drawn on them: Lambertian, radar cross-section :math:`4 S^2 |\\Gamma|^2
\\cos^2\\theta\\, dA` per element of area dA at incidence theta from the normal (the
energy fraction S^2 of Sionna RT's diffuse model), the specular paths' amplitudes scaled
by :math:`\\sqrt{1 - S^2}`.

Which paths exist is decided once per frame at its middle chirp (a path's reflection
points move with its scatterer; a frame's motion moves them by centimetres), as the ray
tracer's re-tracing interval does; delays, Dopplers and amplitudes follow the scatterers
at every instant from the static images of the radar.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import constants

from .core.multipath import (in_rectangle, mirror, plane_crossing, segments_blocked_by_boxes,
                             segments_blocked_by_cylinders, segments_blocked_by_rectangles, slab_reflection,
                             te_share)
from .core.paths import Paths
from .environment import Environment, rotation_matrix
from .materials import material_properties

#: two consecutive reflection points closer than this (m) are one point on two faces'
#: common edge: a 90-degree corner's monostatic double bounce meets both faces there, a
#: singular case that geometric optics does not give (nor does the ray tracer)
_EDGE_MARGIN_M = 1e-3
#: the most diffuse clutter points drawn on one surface
MAX_CLUTTER_POINTS = 4096


@dataclass(frozen=True)
class Reflectors:
    """The environment's flat reflectors (rectangles), each row one: centre, in-plane unit
    axes u and v, unit normal n, half sizes, permittivity at the carrier, slab thickness
    (inf: a half-space), scattering coefficient, whether it reflects on both sides (walls)."""

    centre: np.ndarray
    u: np.ndarray
    v: np.ndarray
    n: np.ndarray
    hu: np.ndarray
    hv: np.ndarray
    eps: np.ndarray
    thickness: np.ndarray
    scattering: np.ndarray
    two_sided: np.ndarray
    name: tuple[str, ...]

    @property
    def count(self) -> int:
        """Number of reflectors."""
        return len(self.hu)


@dataclass(frozen=True)
class Occluders:
    """What blocks a ray: oriented boxes, walls (rectangles of no thickness: a segment that
    ends on one is not blocked by it at any incidence) and upright cylinders."""

    box_centres: np.ndarray
    box_rotations: np.ndarray
    box_halves: np.ndarray
    cyl_bases: np.ndarray
    cyl_radii: np.ndarray
    cyl_heights: np.ndarray
    wall_rotations: np.ndarray
    wall_centres: np.ndarray
    wall_halves: np.ndarray

    def blocked(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Whether segments a -> b (m, 3) are blocked."""
        r = self.wall_rotations
        walls = segments_blocked_by_rectangles(a, b, self.wall_centres, r[:, :, 1], r[:, :, 0], r[:, :, 2],
                                               self.wall_halves[:, 0], self.wall_halves[:, 1])
        return (walls | segments_blocked_by_boxes(a, b, self.box_centres, self.box_rotations, self.box_halves)
                | segments_blocked_by_cylinders(a, b, self.cyl_bases, self.cyl_radii, self.cyl_heights))


def build_environment(env: Environment, radar_pos: np.ndarray, carrier_hz: float, max_range_m: float
                      ) -> tuple[Reflectors, Occluders]:
    """The reflectors and occluders of an environment, for a radar at ``radar_pos``."""
    rows: list[tuple] = []

    def eps_of(material):
        return material_properties(material, carrier_hz, env.materials).complex_permittivity(carrier_hz)

    if env.ground is not None:
        g = env.ground
        size = g.size_m or max(50.0, 4.0 * max_range_m)
        c = np.array([radar_pos[0], radar_pos[1], g.height_m])
        rows.append((c, [1, 0, 0], [0, 1, 0], [0, 0, 1], size / 2, size / 2, eps_of(g.material), g.thickness_m,
                     g.scattering_coefficient, False, "ground"))
    boxes_c, boxes_r, boxes_h = [], [], []
    walls_c, walls_r, walls_h = [], [], []
    for i, w in enumerate(env.walls):
        r = rotation_matrix(w.orientation_deg)
        rows.append((np.asarray(w.position_m, float), r[:, 0], r[:, 2], r[:, 1], w.size_m[0] / 2, w.size_m[1] / 2,
                     eps_of(w.material), w.thickness_m, w.scattering_coefficient, True, f"walls[{i}]"))
        walls_c.append(w.position_m)
        walls_r.append(r)
        walls_h.append([w.size_m[0] / 2, w.size_m[1] / 2])
    for i, b in enumerate(env.boxes):
        r = rotation_matrix(b.orientation_deg)
        h = np.asarray(b.size_m, float) / 2
        e = eps_of(b.material)
        for axis in range(3):
            o1, o2 = [k for k in range(3) if k != axis]
            for sign in (1.0, -1.0):
                rows.append((np.asarray(b.position_m, float) + sign * h[axis] * r[:, axis], r[:, o1], r[:, o2],
                             sign * r[:, axis], h[o1], h[o2], e, math.inf, b.scattering_coefficient, False,
                             f"boxes[{i}]"))
        boxes_c.append(b.position_m)
        boxes_r.append(r)
        boxes_h.append(h)
    cyl_b, cyl_r, cyl_h = [], [], []
    for i, c in enumerate(env.cylinders):
        base = np.asarray(c.position_m, float)
        to_radar = np.array([radar_pos[0] - base[0], radar_pos[1] - base[1], 0.0])
        dist = np.linalg.norm(to_radar)
        nrm = to_radar / dist if dist > 0 else np.array([1.0, 0.0, 0.0])
        apothem = c.radius_m * math.cos(math.pi / c.sections)
        half_w = c.radius_m * math.sin(math.pi / c.sections)
        centre = base + apothem * nrm + [0.0, 0.0, c.height_m / 2]
        side = np.cross([0.0, 0.0, 1.0], nrm)
        rows.append((centre, side, [0, 0, 1], nrm, half_w, c.height_m / 2, eps_of(c.material), math.inf,
                     c.scattering_coefficient, False, f"cylinders[{i}]"))
        cyl_b.append(base)
        cyl_r.append(apothem * (1.0 - 1e-6))  # the radar-facing face lies on this radius
        cyl_h.append(c.height_m)
    if rows:
        cols = list(zip(*rows))
        refl = Reflectors(*(np.asarray(x, dtype=float) for x in cols[:6]), np.asarray(cols[6], complex),
                          np.asarray(cols[7], float), np.asarray(cols[8], float), np.asarray(cols[9], bool),
                          tuple(cols[10]))
    else:
        z3 = np.zeros((0, 3))
        refl = Reflectors(z3, z3, z3, z3, np.zeros(0), np.zeros(0), np.zeros(0, complex), np.zeros(0),
                          np.zeros(0), np.zeros(0, bool), ())
    occ = Occluders(np.asarray(boxes_c, float).reshape(-1, 3), np.asarray(boxes_r, float).reshape(-1, 3, 3),
                    np.asarray(boxes_h, float).reshape(-1, 3), np.asarray(cyl_b, float).reshape(-1, 3),
                    np.asarray(cyl_r, float), np.asarray(cyl_h, float), np.asarray(walls_r, float).reshape(-1, 3, 3),
                    np.asarray(walls_c, float).reshape(-1, 3), np.asarray(walls_h, float).reshape(-1, 2))
    return refl, occ


def _polarization_vector(pol: str) -> np.ndarray:
    return np.array([0.0, 0.0, 1.0]) if pol == "V" else np.array([0.0, 1.0, 0.0])


def reflection_coefficient(refl: Reflectors, i: int, k_in: np.ndarray, wavelength_m: float, pol: str) -> np.ndarray:
    """Reflector i's coefficient for rays along ``k_in`` (..., 3): the slab's TE and TM
    coefficients weighted by the field's power share in each, times sqrt(1 - S^2)."""
    k = k_in / np.linalg.norm(k_in, axis=-1, keepdims=True)
    cos_i = np.abs(np.sum(k * refl.n[i], axis=-1))
    te = te_share(k, refl.n[i], _polarization_vector(pol))
    kw = dict(thickness_m=float(refl.thickness[i]), wavelength_m=wavelength_m)
    r_te = slab_reflection(complex(refl.eps[i]), cos_i, polarization="TE", **kw)
    r_tm = slab_reflection(complex(refl.eps[i]), cos_i, polarization="TM", **kw)
    return (te * r_te + (1.0 - te) * r_tm) * math.sqrt(max(0.0, 1.0 - refl.scattering[i] ** 2))


# ------------------------------------------------------------------ legs
@dataclass(frozen=True)
class LegType:
    """A leg from the radar to a point: the reflectors hit in order (empty: direct) and the
    radar's image it unfolds to."""

    order: tuple[int, ...]
    image: np.ndarray


def _corners(refl: Reflectors, i: int) -> np.ndarray:
    hu, hv = refl.hu[i] * refl.u[i], refl.hv[i] * refl.v[i]
    return refl.centre[i] + np.array([hu + hv, hu - hv, -hu + hv, -hu - hv])


def _faces_part_of(refl: Reflectors, i: int, j: int) -> bool:
    """Whether any part of rectangle j lies on reflector i's reflecting side."""
    d = (_corners(refl, j) - refl.centre[i]) @ refl.n[i]
    return bool(np.any(np.abs(d) > 1e-9)) if refl.two_sided[i] else bool(np.any(d > 1e-9))


def leg_types(refl: Reflectors, radar_pos: np.ndarray, max_bounces: int = 2) -> list[LegType]:
    """Every leg with 1..max_bounces reflections (consecutive reflectors distinct) that can
    exist for some end point: the radar in front of its first reflector (a box face seen
    from behind reflects nothing), and each reflector of a pair with part of the other in
    front of it (a ray between them leaves one's front and meets the other's)."""
    out = []
    sees = [bool(_same_side(refl, i, radar_pos[None], radar_pos[None])[0]) for i in range(refl.count)]
    for i in range(refl.count):
        if not sees[i]:
            continue
        img = mirror(radar_pos, refl.centre[i], refl.n[i])
        out.append(LegType((i,), img))
        if max_bounces >= 2:
            for j in range(refl.count):
                if j != i and _faces_part_of(refl, i, j) and _faces_part_of(refl, j, i):
                    out.append(LegType((i, j), mirror(img, refl.centre[j], refl.n[j])))
    return out


def _same_side(refl: Reflectors, i: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Both points in front of reflector i (or on either side of a two-sided one, the same side)."""
    da = np.sum((a - refl.centre[i]) * refl.n[i], axis=-1)
    db = np.sum((b - refl.centre[i]) * refl.n[i], axis=-1)
    same = da * db > 0
    return same if refl.two_sided[i] else same & (da > 0) & (db > 0)


def leg_vertices(refl: Reflectors, leg: LegType, radar_pos: np.ndarray, p: np.ndarray
                 ) -> tuple[np.ndarray, list[np.ndarray]]:
    """For points p (m, 3): whether the leg radar -> reflectors -> p exists geometrically
    (every crossing inside its rectangle, within its segment, from the reflecting side),
    and its vertices [radar, q1, (q2), p]."""
    if len(leg.order) == 1:
        (i,) = leg.order
        q, t = plane_crossing(p, np.broadcast_to(leg.image, p.shape), refl.centre[i], refl.n[i])
        ok = (t > 0) & (t < 1) & in_rectangle(q, refl.centre[i], refl.u[i], refl.v[i], refl.hu[i], refl.hv[i])
        ok &= _same_side(refl, i, np.broadcast_to(radar_pos, p.shape), p)
        return ok, [np.broadcast_to(radar_pos, p.shape), q, p]
    i, j = leg.order
    img_i = mirror(radar_pos, refl.centre[i], refl.n[i])
    q2, t2 = plane_crossing(p, np.broadcast_to(leg.image, p.shape), refl.centre[j], refl.n[j])
    q1, t1 = plane_crossing(q2, np.broadcast_to(img_i, p.shape), refl.centre[i], refl.n[i])
    ok = (t2 > 0) & (t2 < 1) & (t1 > 0) & (t1 < 1)
    ok &= in_rectangle(q2, refl.centre[j], refl.u[j], refl.v[j], refl.hu[j], refl.hv[j])
    ok &= in_rectangle(q1, refl.centre[i], refl.u[i], refl.v[i], refl.hu[i], refl.hv[i])
    ok &= _same_side(refl, i, np.broadcast_to(radar_pos, p.shape), q2)
    ok &= _same_side(refl, j, q1, p)
    ok &= np.linalg.norm(q2 - q1, axis=-1) > _EDGE_MARGIN_M
    return ok, [np.broadcast_to(radar_pos, p.shape), q1, q2, p]


def legs_may_exist(refl: Reflectors, legs: list[LegType], radar_pos: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(len(legs), m) bool: a necessary condition for `leg_vertices`'s, every leg at once
    (the same tests, broadcast over legs, with looser margins so that no leg that exists is
    missed). In a street most leg types reach none of a frame's scatterers: the exact
    per-leg geometry then runs only for the few that may."""
    out = np.zeros((len(legs), len(p)), bool)
    loose = 1e-6

    def same_side(i, a, b):
        da = np.sum((a - refl.centre[i][:, None]) * refl.n[i][:, None], axis=-1)
        db = np.sum((b - refl.centre[i][:, None]) * refl.n[i][:, None], axis=-1)
        front = (da > -loose) & (db > -loose)
        return np.where(refl.two_sided[i][:, None], (da * db > -loose) | front, front)

    def inside(q, i):
        return in_rectangle(q, refl.centre[i][:, None], refl.u[i][:, None], refl.v[i][:, None],
                            refl.hu[i][:, None], refl.hv[i][:, None], margin=loose)

    with np.errstate(invalid="ignore"):
        for n_b in (1, 2):
            sel = [k for k, leg in enumerate(legs) if len(leg.order) == n_b]
            if not sel:
                continue
            image = np.stack([legs[k].image for k in sel])[:, None]  # (L, 1, 3)
            last = np.array([legs[k].order[-1] for k in sel])
            q, t = plane_crossing(p[None], image, refl.centre[last][:, None], refl.n[last][:, None])
            ok = (t > -loose) & (t < 1 + loose) & inside(q, last)
            if n_b == 1:
                ok &= same_side(last, radar_pos[None, None], p[None])
            else:  # q is the second bounce; the first lies on the way from the radar's first image
                first = np.array([legs[k].order[0] for k in sel])
                img_i = mirror(radar_pos[None], refl.centre[first], refl.n[first])[:, None]
                q1, t1 = plane_crossing(q, img_i, refl.centre[first][:, None], refl.n[first][:, None])
                ok &= (t1 > -loose) & (t1 < 1 + loose) & inside(q1, first)
                ok &= same_side(first, radar_pos[None, None], q) & same_side(last, q1, p[None])
            out[sel] = ok
    return out


def _visible(occ: Occluders, vertices: list[np.ndarray], ok: np.ndarray) -> np.ndarray:
    """``ok`` where no segment between consecutive vertices is blocked."""
    out = ok.copy()
    idx = np.flatnonzero(out)
    for a, b in zip(vertices[:-1], vertices[1:]):
        if idx.size == 0:
            break
        bad = occ.blocked(a[idx], b[idx])
        out[idx[bad]] = False
        idx = idx[~bad]
    return out


def _co_pol(k: np.ndarray, pol: np.ndarray) -> np.ndarray:
    """The antenna's field direction for rays along k (m, 3): its polarisation vector
    projected normal to the ray, normalised (a V field along the ray's theta direction)."""
    e = pol - np.sum(pol * k, axis=-1, keepdims=True) * k
    n = np.linalg.norm(e, axis=-1, keepdims=True)
    return np.where(n > 1e-12, e / np.maximum(n, 1e-12), 0.0)


def leg_coefficient(refl: Reflectors, leg: LegType, vertices: list[np.ndarray], wavelength_m: float, pol: str
                    ) -> np.ndarray:
    """The leg's field coefficient (m,): the antenna's field followed through each bounce as
    a vector, split at each into its TE part (along s = k_in x n) and its TM part (along
    s x k_in before, s x k_out after: the ITU-R P.2040 basis, in which the two coefficients
    agree at normal incidence), each scaled by its slab coefficient and sqrt(1 - S^2); at the
    end, its projection on the antenna's field direction for the last segment. A vertical
    field on the ground is TM, on a vertical wall TE; a ray that meets a wall from above
    (after a ground bounce) is split between the two."""
    e_pol = _polarization_vector(pol)
    k = [None] * (len(vertices) - 1)
    for s in range(len(vertices) - 1):
        d = vertices[s + 1] - vertices[s]
        k[s] = d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-15)
    field = _co_pol(k[0], e_pol)
    for b, i in enumerate(leg.order):
        k_in, k_out, n = k[b], k[b + 1], refl.n[i]
        s = np.cross(k_in, n)
        ns = np.linalg.norm(s, axis=-1, keepdims=True)
        other = np.cross(k_in, np.array([0.0, 0.0, 1.0]) if abs(n[2]) < 0.9 else np.array([1.0, 0.0, 0.0]))
        s = np.where(ns > 1e-9, s / np.maximum(ns, 1e-15), other / np.linalg.norm(other, axis=-1, keepdims=True))
        p_in, p_out = np.cross(s, k_in), np.cross(s, k_out)
        cos_i = np.abs(np.sum(k_in * n, axis=-1))
        kw = dict(thickness_m=float(refl.thickness[i]), wavelength_m=wavelength_m)
        r_te = slab_reflection(complex(refl.eps[i]), cos_i, polarization="TE", **kw)
        r_tm = slab_reflection(complex(refl.eps[i]), cos_i, polarization="TM", **kw)
        rough = math.sqrt(max(0.0, 1.0 - refl.scattering[i] ** 2))
        e_s = np.sum(field * s, axis=-1, keepdims=True)
        e_p = np.sum(field * p_in, axis=-1, keepdims=True)
        field = rough * (r_te[..., None] * e_s * s + r_tm[..., None] * e_p * p_out)
    return np.sum(field * _co_pol(k[-1], e_pol), axis=-1)


@lru_cache(maxsize=8)
def _cached(env_json: str, radar_pos: tuple, carrier_hz: float, max_range_m: float, base_dir: str):
    env = Environment.model_validate_json(env_json)
    refl, occ = build_environment(env, np.asarray(radar_pos), carrier_hz, max_range_m)
    return refl, occ, leg_types(refl, np.asarray(radar_pos))


def scene_geometry(scene):
    """(reflectors, occluders, leg types) of a scene's environment, cached per environment."""
    r = scene.radar
    return _cached(scene.environment.model_dump_json(), tuple(float(x) for x in r.position_m),
                   r.carrier_frequency_hz, r.max_range_m, scene.base_dir)


# ------------------------------------------------------------------ target paths
def direct_visible(scene, points: np.ndarray) -> np.ndarray:
    """Whether the direct line from the radar to each point (n, 3) is free (n,) bool."""
    _, occ, _ = scene_geometry(scene)
    radar_pos = np.asarray(scene.radar.position_m, float)
    return _visible(occ, [np.broadcast_to(radar_pos, points.shape), points], np.ones(len(points), bool))


def multipath_paths(scene, positions: np.ndarray, velocities: np.ndarray, rcs: np.ndarray, ref: int
                    ) -> tuple[Paths, np.ndarray]:
    """The reflected paths of scatterers at ``positions`` (n_tx, n_t, n, 3), with
    ``velocities`` and ``rcs`` (n_tx, n_t, n), which paths exist decided at column ``ref``.

    Each path: a transmit leg and a receive leg (one of them reflected at least, two
    bounces at most in all), amplitude :math:`\\sqrt{P_t} G \\lambda \\sqrt{\\sigma}
    / ((4\\pi)^{3/2} d_1 d_2)` times the legs' coefficients and the pattern's field toward
    each leg's first vertex, delay :math:`(d_1 + d_2)/c`, Doppler :math:`-(\\dot d_1 +
    \\dot d_2)/\\lambda`, the virtual channels' offsets along the legs' end directions.
    """
    radar = scene.radar
    refl, occ, legs = scene_geometry(scene)
    n_tx, n_t, n = positions.shape[:3]
    radar_pos = np.asarray(radar.position_m, float)
    lam, pol = radar.wavelength_m, scene.raytrace.polarization
    p_ref = positions[0, ref]  # (n, 3)
    # which legs reach each scatterer (direct: unless blocked)
    direct_ok = _visible(occ, [np.broadcast_to(radar_pos, p_ref.shape), p_ref], np.ones(n, bool))
    found = [(None, direct_ok, None)]
    first = {None: _unit(p_ref - radar_pos)}  # each leg's direction from the radar to its first vertex
    may = legs_may_exist(refl, legs, radar_pos, p_ref).any(axis=1) if legs else np.zeros(0, bool)
    for leg in (leg for leg, m in zip(legs, may) if m):
        ok, verts = leg_vertices(refl, leg, radar_pos, p_ref)
        ok = _visible(occ, verts, ok)
        if ok.any():
            found.append((leg, ok, leg_coefficient(refl, leg, verts, lam, pol)))
            first[leg.order] = _unit(verts[1] - radar_pos)
    tx, rx = radar.antenna_positions_m()
    d_tx, d_rx = tx - radar_pos, rx - radar_pos
    scale = math.sqrt(radar.tx_power_w) * radar.antenna_gain_linear * lam / (4.0 * math.pi) ** 1.5
    amps, taus, fds = [], [], []
    for a_i, (leg_a, ok_a, coef_a) in enumerate(found):
        for leg_b, ok_b, coef_b in found[a_i:]:
            bounces = len(leg_a.order if leg_a else ()) + len(leg_b.order if leg_b else ())
            if bounces == 0 or bounces > 2:
                continue
            both = np.flatnonzero(ok_a & ok_b)
            if both.size == 0:
                continue
            pairs = [(leg_a, coef_a, leg_b, coef_b, 1.0)]
            if leg_a is not leg_b:  # the reverse pair (transmit via b, receive via a) is another path
                if radar.n_channels == 1:  # the same delay, Doppler, amplitude (reciprocity): one of twice it
                    pairs = [(leg_a, coef_a, leg_b, coef_b, 2.0)]
                else:  # the virtual channels see the two along different directions
                    pairs.append((leg_b, coef_b, leg_a, coef_a, 1.0))
            for l_tx, c_tx, l_rx, c_rx, weight in pairs:
                ct = None if c_tx is None else c_tx[both]
                cr = None if c_rx is None else c_rx[both]
                dep = first[None if l_tx is None else l_tx.order][both]
                arr = first[None if l_rx is None else l_rx.order][both]
                a, tau, fd = _pair(scene, positions[:, :, both], velocities[:, :, both], rcs[:, :, both],
                                   l_tx, ct, l_rx, cr, radar_pos, dep, arr, d_tx, d_rx, scale)
                amps.append(a * weight)
                taus.append(tau)
                fds.append(fd)
    reached = np.zeros(n, bool)
    for leg, ok, _ in found[1:]:
        reached |= ok & direct_ok  # a reflected leg with a direct one
    for a_i, (leg_a, ok_a, _) in enumerate(found[1:]):
        for leg_b, ok_b, _ in found[1 + a_i:]:
            if len(leg_a.order) + len(leg_b.order) <= 2:
                reached |= ok_a & ok_b
    if not amps:
        z = np.zeros((radar.n_channels, n_t, 0))
        return Paths(z.astype(complex), z, z), reached
    return (Paths(np.concatenate(amps, axis=-1), np.concatenate(taus, axis=-1), np.concatenate(fds, axis=-1)),
            reached)


def _leg_geometry(leg, pos, vel, radar_pos):
    """Length (n_tx, n_t, m), its rate, and the direction from the radar toward the leg's
    first vertex (unit, at each instant)."""
    origin = radar_pos if leg is None else leg.image
    d = pos - origin
    length = np.linalg.norm(d, axis=-1)
    rate = np.sum(vel * d, axis=-1) / np.maximum(length, 1e-12)
    return length, rate


def _unit(d: np.ndarray) -> np.ndarray:
    return d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)


def _pair(scene, pos, vel, rcs, l_tx, c_tx, l_rx, c_rx, radar_pos, dep, arr, d_tx, d_rx, scale):
    """One (transmit leg, receive leg) path of every scatterer given: amplitude, delay and
    Doppler per virtual channel; ``dep``, ``arr`` the legs' directions at the radar (m, 3)."""
    radar = scene.radar
    d1, r1 = _leg_geometry(l_tx, pos, vel, radar_pos)
    d2, r2 = _leg_geometry(l_rx, pos, vel, radar_pos)
    lam = radar.wavelength_m
    floor = lam  # the far-field equation's distance clamp, as point_scatterer_paths's
    amp = scale * np.sqrt(np.maximum(rcs, 0.0)) / (np.maximum(d1, floor) * np.maximum(d2, floor))
    coef = (1.0 if c_tx is None else c_tx) * (1.0 if c_rx is None else c_rx)
    amp = amp * coef
    g_dep, g_arr = radar.pattern_gain(dep), radar.pattern_gain(arr)
    if g_dep is not None:
        amp = amp * np.sqrt(g_dep * g_arr)
    tau = (d1 + d2) / constants.c
    fd = -(r1 + r2) / lam
    off_tx = -(d_tx @ dep.T) / constants.c  # (n_tx, m)
    off_rx = -(d_rx @ arr.T) / constants.c  # (n_rx, m)
    n_rx = d_rx.shape[0]
    tau_ch = (tau[:, None] + off_tx[:, None, None, :] + off_rx[None, :, None, :]).reshape(-1, *tau.shape[1:])
    amp_ch = np.repeat(amp, n_rx, axis=0)
    fd_ch = np.repeat(fd, n_rx, axis=0)
    return amp_ch, tau_ch, fd_ch


# ------------------------------------------------------------------ the environment's own returns
_STATIC_PATHS: dict[str, Paths] = {}


def _static_key(scene) -> str:
    return "|".join((scene.environment.model_dump_json(), scene.radar.to_json(), str(scene.seed),
                     scene.raytrace.model_dump_json(), scene.base_dir))


def static_paths(scene) -> Paths:
    """The environment's static returns (n_channels, 1, n): each reflector's and each
    pair's specular return to the radar, and the diffuse clutter of rough surfaces
    (computed once per environment, radar and seed)."""
    key = _static_key(scene)
    if key not in _STATIC_PATHS:
        if len(_STATIC_PATHS) >= 8:
            _STATIC_PATHS.pop(next(iter(_STATIC_PATHS)))
        _STATIC_PATHS[key] = _static_paths(scene)
    return _STATIC_PATHS[key]


def _static_paths(scene) -> Paths:
    radar = scene.radar
    refl, occ, legs = scene_geometry(scene)
    radar_pos = np.asarray(radar.position_m, float)
    lam, pol = radar.wavelength_m, scene.raytrace.polarization
    tx, rx = radar.antenna_positions_m()
    d_tx, d_rx = tx - radar_pos, rx - radar_pos
    amp_scale = math.sqrt(radar.tx_power_w) * radar.antenna_gain_linear * lam / (4.0 * math.pi)
    a_list, l_list, dep_list, arr_list = [], [], [], []
    one = radar_pos[None]
    for leg in legs if scene.raytrace.clutter else ():
        # a monostatic specular chain: radar -> reflectors -> the radar itself
        ok, verts = leg_vertices(refl, leg, radar_pos, one)
        ok = _visible(occ, verts, ok)
        if not ok[0]:
            continue
        coef = leg_coefficient(refl, leg, verts, lam, pol)[0]
        length = float(np.linalg.norm(one[0] - leg.image))
        a_list.append(amp_scale * coef / max(length, lam))
        l_list.append(length)
        dep_list.append(verts[1][0] - radar_pos)
        arr_list.append(verts[-2][0] - radar_pos)
    clutter = diffuse_points(scene, refl, occ) if scene.raytrace.clutter and scene.raytrace.clutter_diffuse else None
    if clutter is not None:
        pts, sigma = clutter
        d = pts - radar_pos
        dist = np.linalg.norm(d, axis=-1)
        amp_pt = (math.sqrt(radar.tx_power_w) * radar.antenna_gain_linear * lam / (4.0 * math.pi) ** 1.5
                  * np.sqrt(sigma) / np.maximum(dist, lam) ** 2)
        a_list.extend(amp_pt)
        l_list.extend(2.0 * dist)
        dep_list.extend(d)
        arr_list.extend(d)
    n_ch = radar.n_channels
    if not a_list:
        z = np.zeros((n_ch, 1, 0))
        return Paths(z.astype(complex), z, z)
    a = np.asarray(a_list, complex)
    length = np.asarray(l_list)
    dep = np.asarray(dep_list)
    arr = np.asarray(arr_list)
    g_dep, g_arr = radar.pattern_gain(dep), radar.pattern_gain(arr)
    if g_dep is not None:
        a = a * np.sqrt(g_dep * g_arr)
    dep_u = dep / np.linalg.norm(dep, axis=-1, keepdims=True)
    arr_u = arr / np.linalg.norm(arr, axis=-1, keepdims=True)
    tau = length / constants.c
    off_tx = -(d_tx @ dep_u.T) / constants.c
    off_rx = -(d_rx @ arr_u.T) / constants.c
    tau_ch = (tau[None, None] + off_tx[:, None] + off_rx[None]).reshape(n_ch, 1, -1)
    return Paths(np.broadcast_to(a, (n_ch, 1, a.size)).copy(), tau_ch, np.zeros_like(tau_ch))


def diffuse_points(scene, refl: Reflectors, occ: Occluders):
    """Static point scatterers on the rough reflectors (S > 0) within the radar's range:
    positions (m, 3) and cross-sections (m,), drawn from the scene's seed (the same place,
    the same clutter). A grid of cells of about a range resolution (coarser where the
    surface in range would need more than `MAX_CLUTTER_POINTS`), one point jittered in each,
    of cross-section :math:`4 S^2 |\\Gamma|^2 \\cos^2\\theta\\, dA` (Lambertian, monostatic),
    its phase set by its jittered delay; points the radar cannot see are left out."""
    radar = scene.radar
    radar_pos = np.asarray(radar.position_m, float)
    rough = np.flatnonzero(refl.scattering > 0)
    if rough.size == 0:
        return None
    rng = np.random.default_rng(np.random.SeedSequence([scene.seed, 3]))
    r_max = radar.max_range_m
    pts, sig = [], []
    lam, pol = radar.wavelength_m, scene.raytrace.polarization
    for i in rough:
        c, u, v, hu, hv = refl.centre[i], refl.u[i], refl.v[i], refl.hu[i], refl.hv[i]
        # the part of the rectangle within r_max of the radar, in (u, v)
        off = radar_pos - c
        pu, pv = float(off @ u), float(off @ v)
        dn = float(off @ refl.n[i])
        reach = math.sqrt(max(r_max * r_max - dn * dn, 0.0))
        if reach == 0.0:
            continue
        u0, u1 = max(-hu, pu - reach), min(hu, pu + reach)
        v0, v1 = max(-hv, pv - reach), min(hv, pv + reach)
        if u1 <= u0 or v1 <= v0:
            continue
        area = (u1 - u0) * (v1 - v0)
        cell = max(radar.range_resolution_m, math.sqrt(area / MAX_CLUTTER_POINTS))
        nu, nv = max(1, int(math.ceil((u1 - u0) / cell))), max(1, int(math.ceil((v1 - v0) / cell)))
        du, dv = (u1 - u0) / nu, (v1 - v0) / nv
        gu = u0 + (np.arange(nu)[:, None] + rng.random((nu, nv))) * du
        gv = v0 + (np.arange(nv)[None, :] + rng.random((nu, nv))) * dv
        x = c + gu.reshape(-1, 1) * u + gv.reshape(-1, 1) * v
        d = x - radar_pos
        dist = np.linalg.norm(d, axis=-1)
        keep = (dist <= r_max) & (np.abs(d @ refl.n[i]) > 1e-9)
        if not refl.two_sided[i]:
            keep &= (-(d @ refl.n[i])) > 0  # seen from the front
        x, d, dist = x[keep], d[keep], dist[keep]
        if x.size == 0:
            continue
        cos_t = np.abs(d @ refl.n[i]) / dist
        gamma = reflection_coefficient(refl, i, d, lam, pol) / math.sqrt(max(1e-12, 1.0 - refl.scattering[i] ** 2))
        sigma = 4.0 * refl.scattering[i] ** 2 * np.abs(gamma) ** 2 * cos_t ** 2 * du * dv
        seen = ~occ.blocked(np.broadcast_to(radar_pos, x.shape), x)
        pts.append(x[seen])
        sig.append(sigma[seen])
    if not pts:
        return None
    return np.concatenate(pts), np.concatenate(sig)


_STATIC_CUBES: dict[str, np.ndarray] = {}


def static_cube(scene) -> np.ndarray:
    """IF samples (n_channels, 1, n_samples) of `static_paths`, synthesised once per scene."""
    from .core.synthesis import synthesize_if

    radar = scene.radar
    key = _static_key(scene) + scene.precision
    if key not in _STATIC_CUBES:
        if len(_STATIC_CUBES) >= 4:
            _STATIC_CUBES.pop(next(iter(_STATIC_CUBES)))
        p = static_paths(scene)
        _STATIC_CUBES[key] = synthesize_if(p.amplitude, p.delay_s, p.doppler_hz, n_samples=radar.samples_per_chirp,
                                           carrier_frequency_hz=radar.carrier_frequency_hz,
                                           slope_hz_per_s=radar.slope_hz_per_s, sample_rate_hz=radar.sample_rate_hz,
                                           sampling=radar.sampling)
    return _STATIC_CUBES[key]
