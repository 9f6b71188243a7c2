r"""Aspect-dependent RCS of the parts of people and bikes: pure functions on arrays.

Two shapes, both rotationally symmetric about an axis, both functions of the angle
:math:`\psi` between the line of sight and the plane normal to the axis (0: seen
side-on, broadside; 90 deg: end-on), :math:`\sin\psi = |\hat a \cdot \hat l|`:

* :func:`cylinder_rcs_m2`, a straight element (a piece of a metal tube, rim or
  spoke): the physical-optics RCS of a finite perfectly conducting cylinder of
  radius a and length L (Knott, Shaeffer & Tuley, *Radar Cross Section*, 2nd ed.,
  2004, sec. 6.2; Mahafza, *Radar Systems Analysis and Design Using MATLAB*, 3rd
  ed., sec. 11.4.5, whose broadside value is :math:`2\pi a L^2/\lambda`):

  .. math:: \sigma(\psi) = k a L^2 \cos\psi\,\mathrm{sinc}^2(k L \sin\psi),
            \qquad k = 2\pi/\lambda,\ \mathrm{sinc}\,x = \sin x / x.

  A part made of contiguous elements (points spaced L apart along a tube or round a
  rim) is summed coherently by the simulator: the elements' phases build the whole
  part's narrow specular lobe, and each element's own pattern (nulls at
  :math:`\sin\psi = m\lambda / 2L`) cancels the grating lobes of their spacing.

* :func:`barrel_rcs_m2`, a body segment (torso, limbs): not a straight cylinder but a
  surface of revolution whose meridian is curved (taper, muscle, joints, clothing).
  Geometrical optics gives a doubly curved surface the specular RCS
  :math:`\pi R_1 R_2` (principal radii of curvature at the specular point; Knott et
  al., sec. 5.2). With :math:`R_1 = a` and the segment's surface normals spread over
  the meridian as a Gaussian of standard deviation w in :math:`\psi`, so that
  :math:`R_2 = L / (\sqrt{2\pi}\,w)` at broadside:

  .. math:: \sigma(\psi) = \frac{\pi a L}{\sqrt{2\pi}\,w}\, e^{-\sin^2\psi / 2w^2}\cos\psi
            + \frac{\lambda a \cos\psi}{8\pi(\sin^2\psi + w^2)}.

  (The Gaussian is taken in :math:`\sin\psi`, which is :math:`\psi` to within 1 %
  over the lobe, so that with the :math:`\cos\psi` the integral is exact:
  :math:`\int \cdot\, d\psi = \int \cdot\, d\sin\psi`.) The first term integrates
  over :math:`\psi` to :math:`\pi a L\,\mathrm{erf}(1/\sqrt2 w)`, that is
  :math:`\pi a L` to 1e-4 for w < 0.35 rad: what the straight
  cylinder's specular lobe integrates to (:math:`k a L^2 \cdot \pi / kL`) and what
  geometrical optics gives any convex surface of revolution of that radius and length
  (the Gauss map: the aspect integral of :math:`\pi R_1 R_2` is the surface area
  swept). So a part's return over the aspects it passes through scales with its
  thickness and its length, and w only says how the return is spread over aspect.
  The second term is the cylinder's edge return away from the specular direction
  (Mahafza's non-normal-incidence formula :math:`\lambda a \sin\theta /
  (8\pi\cos^2\theta)` with :math:`\theta = 90° - \psi`), kept finite at broadside,
  where it is negligible, by the :math:`w^2`.

Chen's spheroid (:func:`.walker.ellipsoid_rcs_m2`) is the other model: its broadside
value :math:`\pi c^2` does not depend on the radius, so a thin limb seen side-on is as
bright as the torso.
"""

from __future__ import annotations

import numpy as np

from .walker import ellipsoid_rcs_m2


def sin_psi(axis: np.ndarray, line_of_sight: np.ndarray) -> np.ndarray:
    """|sin psi| = |axis . los| for unit vectors (..., 3): 0 broadside, 1 end-on."""
    dot = axis[..., 0] * line_of_sight[..., 0] + axis[..., 1] * line_of_sight[..., 1] \
        + axis[..., 2] * line_of_sight[..., 2]
    return np.minimum(np.abs(dot), 1.0)


def cylinder_rcs_m2(axis: np.ndarray, line_of_sight: np.ndarray, radius_m, length_m, wavelength_m: float
                    ) -> np.ndarray:
    r"""Physical-optics RCS (m^2) of finite conducting cylinders (module docstring).

    Parameters
    ----------
    axis, line_of_sight : ndarray, shape (..., 3)
        Unit vectors (any sign).
    radius_m, length_m : array_like, broadcastable to ``axis.shape[:-1]``
    wavelength_m : float
    """
    return _cylinder(sin_psi(axis, line_of_sight), np.asarray(radius_m, dtype=np.float64),
                     np.asarray(length_m, dtype=np.float64), wavelength_m)


def _cylinder(s: np.ndarray, a: np.ndarray, length: np.ndarray, wavelength_m: float) -> np.ndarray:
    k = 2.0 * np.pi / wavelength_m
    x = (k * length) * s
    tiny = x < 1e-8
    sinc = np.where(tiny, 1.0, np.sin(x) / np.where(tiny, 1.0, x))
    return (k * a * length * length) * np.sqrt(1.0 - s * s) * sinc * sinc


def barrel_rcs_m2(axis: np.ndarray, line_of_sight: np.ndarray, radius_m, length_m, wavelength_m: float,
                  spread_rad: float) -> np.ndarray:
    r"""RCS (m^2) of curved body segments, a Gaussian specular lobe of width ``spread_rad``
    in aspect plus the edge return (module docstring).

    Parameters
    ----------
    axis, line_of_sight : ndarray, shape (..., 3)
        Unit vectors (any sign).
    radius_m, length_m : array_like, broadcastable to ``axis.shape[:-1]``
    wavelength_m : float
    spread_rad : float
        Standard deviation w (rad, > 0) of the segment's surface normals along its meridian.
    """
    return _barrel(sin_psi(axis, line_of_sight), np.asarray(radius_m, dtype=np.float64),
                   np.asarray(length_m, dtype=np.float64), wavelength_m, spread_rad)


def _barrel(s: np.ndarray, a: np.ndarray, length: np.ndarray, wavelength_m: float, w: float) -> np.ndarray:
    if not w > 0:  # here, so that part_rcs_m2's barrels are checked too
        raise ValueError(f"spread_rad must be > 0, got {w!r}")
    s2 = s * s
    lobe = (np.pi / (np.sqrt(2.0 * np.pi) * w)) * (a * length) * np.exp(s2 * (-0.5 / (w * w)))
    edge = (wavelength_m / (8.0 * np.pi)) * a / (s2 + w * w)
    return (lobe + edge) * np.sqrt(1.0 - s2)


# ---------------------------------------------------------------- part shapes
#: shape codes of a target's points (``shape`` in the part models' output)
FIXED, SPHEROID, BARREL, CYLINDER = 0, 1, 2, 3
#: w of :func:`barrel_rcs_m2` for the human body's segments: 15 deg, an interpretation
#: (no measurement of it is at hand): it puts the meridional radius of curvature at
#: broadside, R2 = L / (sqrt(2 pi) w), at 0.5 m for an upper arm, 0.65 m for a shank and
#: 0.77 m for the torso, between a straight cylinder (infinite) and Chen's spheroids
#: (c^2 / a: 0.42 m for the torso). The aspect integral of each segment's return, and
#: so the limb/torso balance over a gait cycle, does not depend on it (module docstring).
BODY_NORMAL_SPREAD_RAD = float(np.deg2rad(15.0))


def part_rcs_m2(shape: np.ndarray, axis: np.ndarray, line_of_sight: np.ndarray, radius_m: np.ndarray,
                length_m: np.ndarray, fixed_m2: np.ndarray, wavelength_m: float,
                spread_rad: float = BODY_NORMAL_SPREAD_RAD) -> np.ndarray:
    """RCS (m^2) of points of mixed shapes, each by its own model.

    Parameters
    ----------
    shape : ndarray of int, shape (n,)
        FIXED (``fixed_m2``), SPHEROID (Chen's, :func:`.walker.ellipsoid_rcs_m2` with
        half length ``length_m / 2``), BARREL or CYLINDER.
    axis, line_of_sight : ndarray, shape (..., n, 3)
    radius_m, length_m, fixed_m2 : ndarray, shape (n,)
    wavelength_m, spread_rad : float

    Returns
    -------
    ndarray, shape (..., n)
    """
    shape = np.asarray(shape)
    out = np.broadcast_to(np.asarray(fixed_m2, dtype=np.float64), axis.shape[:-1]).copy()
    s = sin_psi(axis, line_of_sight)
    for code in (SPHEROID, BARREL, CYLINDER):
        sel = shape == code
        if not sel.any():
            continue
        whole = bool(sel.all())
        si = s if whole else s[..., sel]
        a, length = radius_m[sel], length_m[sel]
        if code == SPHEROID:
            val = ellipsoid_rcs_m2(axis if whole else axis[..., sel, :],
                                   line_of_sight if whole else line_of_sight[..., sel, :], a, length / 2)
        elif code == BARREL:
            val = _barrel(si, a, length, wavelength_m, spread_rad)
        else:
            val = _cylinder(si, a, length, wavelength_m)
        if whole:
            return val
        out[..., sel] = val
    return out
