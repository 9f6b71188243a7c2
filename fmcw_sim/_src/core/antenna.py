r"""Antenna power patterns relative to the peak gain (one way). Pure numpy.

The radar looks along +x with z up. A direction's azimuth is ``atan2(y, x)``, its
elevation ``atan2(z, hypot(x, y))``. The ``gaussian`` pattern is separable,

.. math:: g(\mathrm{az}, \mathrm{el}) = \exp\!\left(-4 \ln 2 \left[\frac{\mathrm{az}^2}{\theta_{az}^2}
          + \frac{\mathrm{el}^2}{\theta_{el}^2}\right]\right)

with :math:`\theta` the full -3 dB beamwidths: the usual main-lobe model of a patch
array (Balanis, *Antenna Theory*, 4th ed., sec. 2.5: the half-power beamwidth
defines the Gaussian main lobe), with no sidelobes. Behind the radar it keeps
falling (a back lobe far below any return that matters).
"""

from __future__ import annotations

import math

import numpy as np


def direction_angles(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(azimuth, elevation) in radians of directions ``d`` (..., 3)."""
    d = np.asarray(d, dtype=np.float64)
    return np.arctan2(d[..., 1], d[..., 0]), np.arctan2(d[..., 2], np.hypot(d[..., 0], d[..., 1]))


def gaussian_pattern(d: np.ndarray, *, azimuth_beamwidth_deg: float, elevation_beamwidth_deg: float) -> np.ndarray:
    """One-way power gain (<= 1, 1 on boresight +x) toward directions ``d`` (..., 3)."""
    az, el = direction_angles(d)
    a, e = math.radians(azimuth_beamwidth_deg), math.radians(elevation_beamwidth_deg)
    return np.exp(-4.0 * math.log(2.0) * ((az / a) ** 2 + (el / e) ** 2))
