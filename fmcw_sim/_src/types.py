"""Field types shared by the validated configs."""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import BeforeValidator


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
