"""Target models: validated scene entries that produce point scatterers over time.

A target yields, for absolute times ``t0_s + dt_s``, scatterer positions, velocities
and RCS. ``t0_s`` is the frame's start and ``dt_s`` the (small) chirp offsets inside
it, so models can keep their own state at the frame origin exactly (no large-time
round-off in long sequences).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .types import Number, Vec3

#: class names of labels, in class_id order (stable across all datasets)
CLASSES: tuple[str, ...] = ("point", "pedestrian", "cyclist")


@dataclass(frozen=True)
class Scatterers:
    """Point scatterers of one target at a grid of times.

    Attributes
    ----------
    positions_m : ndarray, shape (*time_shape, n_scatterers, 3)
    velocities_mps : ndarray, shape (*time_shape, n_scatterers, 3)
    rcs_m2 : ndarray, shape broadcastable to (*time_shape, n_scatterers)
    """

    positions_m: np.ndarray
    velocities_mps: np.ndarray
    rcs_m2: np.ndarray

    @property
    def n(self) -> int:
        return self.positions_m.shape[-2]


class PointTarget(BaseModel):
    """A point scatterer moving at constant velocity.

    Keys: ``position_m`` at t = 0 (m; boresight +x, z up), ``velocity_mps`` (m/s),
    ``rcs_dbsm`` (dBsm, 10 log10 of m^2).
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    type: Literal["point"] = "point"
    position_m: Vec3
    velocity_mps: Vec3 = (0.0, 0.0, 0.0)
    rcs_dbsm: Number = Field(default=0.0, ge=-200.0, le=100.0)

    @property
    def class_name(self) -> str:
        return "point"

    def position_at(self, t_s: float | np.ndarray) -> np.ndarray:
        """Position at absolute time(s), shape (*t.shape, 3)."""
        t = np.asarray(t_s, dtype=np.float64)[..., None]
        return np.asarray(self.position_m) + np.asarray(self.velocity_mps) * t

    def scatterers(self, t0_s: float, dt_s: np.ndarray) -> Scatterers:
        """One scatterer at times t0_s + dt_s; shapes (*dt_s.shape, 1, 3)."""
        # position at the frame origin first, then small offsets: exact in float64
        p0 = self.position_at(t0_s)
        v = np.asarray(self.velocity_mps, dtype=np.float64)
        dt = np.asarray(dt_s, dtype=np.float64)[..., None, None]
        pos = p0 + v * dt  # (*time, 1, 3)
        vel = np.broadcast_to(v, pos.shape)
        return Scatterers(pos, vel, np.full((1,), 10.0 ** (self.rcs_dbsm / 10.0)))


def point_batch_scatterers(targets: list[PointTarget], t0_s: float, dt_s: np.ndarray) -> Scatterers:
    """All point targets at once (one scatterer each, in the given order).

    Shapes (*dt_s.shape, n_targets, 3): one vectorised evaluation instead of a Python
    loop over targets.
    """
    p = np.array([t.position_m for t in targets], dtype=np.float64).reshape(-1, 3)
    v = np.array([t.velocity_mps for t in targets], dtype=np.float64).reshape(-1, 3)
    p0 = p + v * t0_s  # positions at the frame origin
    dt = np.asarray(dt_s, dtype=np.float64)[..., None, None]
    pos = p0 + v * dt  # (*time, n_targets, 3)
    rcs = 10.0 ** (np.array([t.rcs_dbsm for t in targets], dtype=np.float64) / 10.0)
    return Scatterers(pos, np.broadcast_to(v, pos.shape), rcs)


Target = PointTarget
