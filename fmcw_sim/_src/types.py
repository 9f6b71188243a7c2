"""Field types shared by the validated configs."""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import AfterValidator, BeforeValidator

#: bounds that keep the kinematics finite and exact in float64 over any scene: far past
#: any radar's range (the unambiguous range of a 77 GHz radar is a few hundred metres),
#: orbital speeds, a thousand g, a million degrees of phase
POSITION_LIMIT_M = 1e5
VELOCITY_LIMIT_MPS = 1e4
ACCELERATION_LIMIT_MPS2 = 1e4
ANGLE_LIMIT_DEG = 1e6


def _number(value: Any) -> float:
    """A real number given as a YAML int or float; never a string or a bool."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError("must be a number")
    try:
        out = float(value)
    except OverflowError:
        raise ValueError("number is too large") from None
    if not math.isfinite(out):
        raise ValueError("must be a finite number (no NaN or infinity)")
    return out


def _vec3(value: Any) -> Any:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ValueError(f"must be a list of 3 numbers [x, y, z], got {value!r}")
    return tuple(value)


#: a finite real number (float; ints accepted, strings and bools refused)
Number = Annotated[float, BeforeValidator(_number)]
#: three finite numbers [x, y, z]
Vec3 = Annotated[tuple[Number, Number, Number], BeforeValidator(_vec3)]


def _within(limit: float, unit: str):
    def check(value):
        if any(abs(x) > limit for x in value):
            raise ValueError(f"each component must be within +-{limit:g} {unit}")
        return value
    return AfterValidator(check)


#: a position (m), each component within +-POSITION_LIMIT_M
Position = Annotated[Vec3, _within(POSITION_LIMIT_M, "m")]
#: a velocity (m/s), each component within +-VELOCITY_LIMIT_MPS
Velocity = Annotated[Vec3, _within(VELOCITY_LIMIT_MPS, "m/s")]
#: an acceleration (m/s^2), each component within +-ACCELERATION_LIMIT_MPS2
Acceleration = Annotated[Vec3, _within(ACCELERATION_LIMIT_MPS2, "m/s^2")]
#: three angles (deg), each within +-ANGLE_LIMIT_DEG
Angles = Annotated[Vec3, _within(ANGLE_LIMIT_DEG, "deg")]
