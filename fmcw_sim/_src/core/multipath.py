r"""Specular multipath by the image method: flat reflectors, finite rectangles, up to two
bounces, Fresnel coefficients of slabs, and visibility against boxes, cylinders and walls.
Pure numpy.

A leg from the radar at R to a point P via reflectors i then j is the straight line from
P to R's image :math:`R_{ij} = M_j(M_i(R))` (each :math:`M` a mirror in a reflector's
plane), unfolded: its length is :math:`|P - R_{ij}|`, its rate :math:`v \cdot (P -
R_{ij}) / |P - R_{ij}|`, and it exists when each crossing of the unfolded line with a
plane lies inside that reflector's rectangle and no leg segment passes through an
occluder (Balanis, *Advanced Engineering Electromagnetics*, 2nd ed., sec. 7.4, images;
the radar form of the two-ray model: Skolnik, *Radar Handbook*, 3rd ed., ch. 26).

The reflection coefficient of a reflector is that of a dielectric slab of its thickness
(ITU-R P.2040-3, sec. 3, single-layer slab), which for a thick or lossy slab is the
half-space Fresnel coefficient (Rappaport, *Wireless Communications*, 2nd ed., eqs.
4.24-4.25), with the polarisation split into the components normal to (TE) and in (TM)
the plane of incidence.
"""

from __future__ import annotations

import numpy as np

#: rectangles: a reflector is (centre c, unit axes u and v in its plane, unit normal n,
#: half sizes hu and hv); arrays of shape (S, 3) and (S,)


def mirror(points: np.ndarray, centre: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """``points`` (..., 3) mirrored in the plane through ``centre`` with unit ``normal``."""
    d = np.sum((points - centre) * normal, axis=-1, keepdims=True)
    return points - 2.0 * d * normal


def plane_crossing(a: np.ndarray, b: np.ndarray, centre: np.ndarray, normal: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Where segments a -> b (..., 3) cross a plane: (point (..., 3), t (...)) with t in
    [0, 1] inside the segment (nan where the segment is parallel to the plane)."""
    da = np.sum((a - centre) * normal, axis=-1)
    db = np.sum((b - centre) * normal, axis=-1)
    den = da - db
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(den != 0.0, da / np.where(den != 0.0, den, 1.0), np.nan)
    return a + t[..., None] * (b - a), t


def in_rectangle(x: np.ndarray, centre, u, v, hu, hv, margin: float = 1e-9) -> np.ndarray:
    """Whether points x (..., 3), on a reflector's plane, lie inside its rectangle."""
    d = x - centre
    return (np.abs(np.sum(d * u, axis=-1)) <= hu + margin) & (np.abs(np.sum(d * v, axis=-1)) <= hv + margin)


def segments_blocked_by_boxes(a: np.ndarray, b: np.ndarray, centres: np.ndarray, rotations: np.ndarray,
                              halves: np.ndarray, eps: float = 1e-3) -> np.ndarray:
    """Whether segments a -> b (m, 3) pass through any of the oriented boxes (centres (k, 3),
    rotations (k, 3, 3) whose columns are the box axes, half sizes (k, 3)): the slab test
    in each box's frame, the segment's first and last ``eps`` metres left out (its ends lie
    on surfaces). Returns (m,) bool."""
    if len(centres) == 0 or len(a) == 0:
        return np.zeros(len(a), bool)
    seg = b - a
    length = np.linalg.norm(seg, axis=-1)
    # into each box's frame: (m, k, 3)
    a_l = np.einsum("kji,mkj->mki", rotations, a[:, None, :] - centres[None])
    d_l = np.einsum("kji,mj->mki", rotations, seg)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d_l
        t1 = (-halves[None] - a_l) * inv
        t2 = (halves[None] - a_l) * inv
    lo = np.where(np.isnan(t1), -np.inf, np.minimum(t1, t2))
    hi = np.where(np.isnan(t2), np.inf, np.maximum(t1, t2))
    # parallel to a slab: inside it or never
    par = d_l == 0.0
    outside = par & (np.abs(a_l) > halves[None])
    lo = np.where(par, -np.inf, lo)
    hi = np.where(par, np.inf, hi)
    t_in, t_out = lo.max(axis=-1), hi.min(axis=-1)
    trim = (eps / np.maximum(length, eps))[:, None]
    hit = (t_in < t_out) & (t_out > trim) & (t_in < 1.0 - trim) & ~outside.any(axis=-1)
    return hit.any(axis=-1)


def segments_blocked_by_rectangles(a: np.ndarray, b: np.ndarray, centres: np.ndarray, normals: np.ndarray,
                                   u: np.ndarray, v: np.ndarray, hu: np.ndarray, hv: np.ndarray,
                                   eps: float = 1e-3) -> np.ndarray:
    """Whether segments a -> b (m, 3) pass through any of the rectangles (walls of no
    thickness: centres, unit normals and in-plane axes (k, 3), half sizes (k,)): a crossing
    from one side of the plane to the other inside the rectangle, the segment's first and
    last ``eps`` metres left out. A segment that ends on a wall is not blocked by it at any
    incidence, however grazing (a thin box would hold its end inside for a long stretch); one
    lying in the plane is not blocked. Returns (m,) bool."""
    if len(centres) == 0 or len(a) == 0:
        return np.zeros(len(a), bool)
    seg = b - a
    length = np.linalg.norm(seg, axis=-1)
    da = np.einsum("mkj,kj->mk", a[:, None, :] - centres[None], normals)
    db = np.einsum("mkj,kj->mk", b[:, None, :] - centres[None], normals)
    across = da * db < 0.0
    t = da / np.where(across, da - db, 1.0)
    x = a[:, None, :] + t[..., None] * seg[:, None, :] - centres[None]
    inside = ((np.abs(np.einsum("mkj,kj->mk", x, u)) <= hu[None])
              & (np.abs(np.einsum("mkj,kj->mk", x, v)) <= hv[None]))
    trim = (eps / np.maximum(length, eps))[:, None]
    return (across & inside & (t > trim) & (t < 1.0 - trim)).any(axis=-1)


def segments_blocked_by_cylinders(a: np.ndarray, b: np.ndarray, bases: np.ndarray, radii: np.ndarray,
                                  heights: np.ndarray, eps: float = 1e-3) -> np.ndarray:
    """Whether segments a -> b (m, 3) pass through any upright cylinder (base centres (k, 3),
    radii (k,), heights (k,)); ends trimmed by ``eps`` metres. Returns (m,) bool."""
    if len(bases) == 0 or len(a) == 0:
        return np.zeros(len(a), bool)
    seg = b - a
    length = np.linalg.norm(seg, axis=-1)
    p = a[:, None, :2] - bases[None, :, :2]  # (m, k, 2)
    d = np.broadcast_to(seg[:, None, :2], p.shape)
    qa = np.sum(d * d, axis=-1)
    qb = 2.0 * np.sum(p * d, axis=-1)
    qc = np.sum(p * p, axis=-1) - radii[None] ** 2
    disc = qb * qb - 4.0 * qa * qc
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.sqrt(np.maximum(disc, 0.0))
        t1 = np.where(qa > 0, (-qb - root) / (2.0 * qa), -np.inf)
        t2 = np.where(qa > 0, (-qb + root) / (2.0 * qa), np.inf)
    inside_xy = (disc >= 0) | (qa == 0) & (qc <= 0)
    vertical = qa == 0
    t1 = np.where(vertical, np.where(qc <= 0, -np.inf, np.inf), t1)
    t2 = np.where(vertical, np.where(qc <= 0, np.inf, -np.inf), t2)
    # the z slab of each cylinder
    za = a[:, None, 2] - bases[None, :, 2]
    dz = np.broadcast_to(seg[:, None, 2], za.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        z1 = np.where(dz != 0, -za / dz, np.where((za >= 0) & (za <= heights[None]), -np.inf, np.inf))
        z2 = np.where(dz != 0, (heights[None] - za) / dz, np.where((za >= 0) & (za <= heights[None]), np.inf, -np.inf))
    t_in = np.maximum(t1, np.minimum(z1, z2))
    t_out = np.minimum(t2, np.maximum(z1, z2))
    trim = (eps / np.maximum(length, eps))[:, None]
    hit = inside_xy & (t_in < t_out) & (t_out > trim) & (t_in < 1.0 - trim)
    return hit.any(axis=-1)


def slab_reflection(eps: complex, cos_i: np.ndarray, *, thickness_m: float, wavelength_m: float,
                    polarization: str) -> np.ndarray:
    r"""Reflection coefficient of a slab of relative permittivity ``eps`` (complex, loss
    included) and ``thickness_m`` in free space, for incidence at ``cos_i`` (cosine of the
    angle from the normal), ``polarization`` "TE" (field normal to the plane of incidence)
    or "TM" (in it). ITU-R P.2040-3 eqs. (37)-(40): with the half-space coefficient
    :math:`R'` and :math:`q = 2\pi d/\lambda \sqrt{\epsilon - \sin^2\theta}`,
    :math:`R = R'(1 - e^{-j2q}) / (1 - R'^2 e^{-j2q})`; an infinitely thick (or lossy)
    slab gives :math:`R'`. The sign convention is that of `fresnel_half_space`."""
    r1 = fresnel_half_space(eps, cos_i, polarization)
    sin2 = 1.0 - np.asarray(cos_i, dtype=float) ** 2
    q = 2.0 * np.pi * thickness_m / wavelength_m * np.sqrt(eps - sin2 + 0j)
    if np.isinf(thickness_m):
        return r1
    e = np.exp(-2j * q)
    return r1 * (1.0 - e) / (1.0 - r1 * r1 * e)


def fresnel_half_space(eps: complex, cos_i: np.ndarray, polarization: str) -> np.ndarray:
    """Half-space Fresnel coefficient at incidence ``cos_i`` from the normal: TE
    :math:`(\\cos\\theta - \\sqrt{\\epsilon - \\sin^2\\theta}) / (\\cos\\theta + \\sqrt{\\cdot})`; TM
    :math:`(\\epsilon\\cos\\theta - \\sqrt{\\cdot}) / (\\epsilon\\cos\\theta + \\sqrt{\\cdot})`
    (`fmcw_sim._src.materials.fresnel_reflection`'s H and V with the grazing angle's sine
    written as the incidence's cosine)."""
    c = np.asarray(cos_i, dtype=float)
    root = np.sqrt(eps - (1.0 - c * c) + 0j)
    if polarization == "TE":
        return (c - root) / (c + root)
    if polarization == "TM":
        return (eps * c - root) / (eps * c + root)
    raise ValueError(f"polarization must be 'TE' or 'TM', got {polarization!r}")


def te_share(k_in: np.ndarray, normal: np.ndarray, e_pol: np.ndarray) -> np.ndarray:
    """The share of the incident power in the TE component (field normal to the plane of
    incidence) for rays along ``k_in`` (..., 3) hitting a plane of ``normal`` (3,), with
    the antenna's field along ``e_pol`` (3,) (projected normal to the ray). 1 for a
    vertical field on a vertical wall, 0 for it on the ground; at normal incidence (no
    plane of incidence) 1."""
    k = k_in / np.linalg.norm(k_in, axis=-1, keepdims=True)
    s = np.cross(k, normal)
    ns = np.linalg.norm(s, axis=-1)
    e = e_pol - np.sum(e_pol * k, axis=-1, keepdims=True) * k
    ne = np.linalg.norm(e, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.sum(e * s, axis=-1) / (ns * ne)
    return np.where((ns < 1e-12) | (ne < 1e-12), 1.0, c * c)
