r"""Antenna power patterns relative to the peak gain (one way). Pure numpy.

The radar looks along +x with z up. A direction's azimuth is ``atan2(y, x)``, its
elevation ``atan2(z, hypot(x, y))``. The ``gaussian`` pattern is separable,

.. math:: g(\mathrm{az}, \mathrm{el}) = \exp\!\left(-4 \ln 2 \left[\frac{\mathrm{az}^2}{\theta_{az}^2}
          + \frac{\mathrm{el}^2}{\theta_{el}^2}\right]\right)

with :math:`\theta` the full -3 dB beamwidths: the usual main-lobe model of a patch
array (Balanis, *Antenna Theory*, 4th ed., sec. 2.5: the half-power beamwidth
defines the Gaussian main lobe), with no sidelobes. Behind the radar it keeps
falling (a back lobe far below any return that matters).

:func:`gaussian_directivity` is the pattern's directivity, 4 pi over its integral
over the sphere: the largest peak gain a lossless antenna of that pattern can have.
An isotropic pattern with a peak gain above 0 dBi radiates more than it is fed; the
presets therefore carry a Gaussian main lobe whose directivity is their stated gain.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import erf


def direction_angles(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(azimuth, elevation) in radians of directions ``d`` (..., 3)."""
    d = np.asarray(d, dtype=np.float64)
    return np.arctan2(d[..., 1], d[..., 0]), np.arctan2(d[..., 2], np.hypot(d[..., 0], d[..., 1]))


def gaussian_pattern(d: np.ndarray, *, azimuth_beamwidth_deg: float, elevation_beamwidth_deg: float) -> np.ndarray:
    """One-way power gain (<= 1, 1 on boresight +x) toward directions ``d`` (..., 3)."""
    az, el = direction_angles(d)
    a, e = math.radians(azimuth_beamwidth_deg), math.radians(elevation_beamwidth_deg)
    return np.exp(-4.0 * math.log(2.0) * ((az / a) ** 2 + (el / e) ** 2))


def gaussian_directivity(*, azimuth_beamwidth_deg: float, elevation_beamwidth_deg: float) -> float:
    r"""Directivity (linear, peak over mean of the sphere) of :func:`gaussian_pattern`.

    The pattern is separable in azimuth and elevation and the solid angle element is
    :math:`\cos(\mathrm{el})\,d\mathrm{az}\,d\mathrm{el}`, so
    :math:`D = 4\pi / (I_{az} I_{el})` with
    :math:`I_{az} = \int_{-\pi}^{\pi} e^{-b_a x^2} dx = \sqrt{\pi/b_a}\,\mathrm{erf}(\pi\sqrt{b_a})` and
    :math:`I_{el} = \int_{-\pi/2}^{\pi/2} e^{-b_e y^2}\cos y\, dy
    = \sqrt{\pi/b_e}\, e^{-1/(4 b_e)}\,\mathrm{Re}\,\mathrm{erf}(\tfrac{\pi}{2}\sqrt{b_e} + \tfrac{i}{2\sqrt{b_e}})`,
    :math:`b = 4\ln 2/\theta^2`. Narrow beams tend to :math:`16 \ln 2 / (\theta_{az}\theta_{el})`
    (Balanis, *Antenna Theory*, 4th ed., sec. 2.7, the Gaussian-beam approximation).
    """
    if not azimuth_beamwidth_deg > 0 or not elevation_beamwidth_deg > 0:
        raise ValueError("beamwidths must be > 0 deg")
    ba = 4.0 * math.log(2.0) / math.radians(azimuth_beamwidth_deg) ** 2
    be = 4.0 * math.log(2.0) / math.radians(elevation_beamwidth_deg) ** 2
    i_az = math.sqrt(math.pi / ba) * math.erf(math.pi * math.sqrt(ba))
    z = complex(0.5 * math.pi * math.sqrt(be), 0.5 / math.sqrt(be))
    i_el = math.sqrt(math.pi / be) * math.exp(-0.25 / be) * float(np.real(erf(z)))
    return 4.0 * math.pi / (i_az * i_el)
