"""Distributions of the dataset configs: a number (a constant), ``{uniform: [lo, hi]}``,
``{normal: [mean, std], clip: [lo, hi]}``; integers and names as ``{choice: [...]}``; and
the check that a distribution's support lies inside the field it feeds."""

from __future__ import annotations

import math
from typing import Annotated, Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Discriminator, Field, StrictInt, StrictStr, Tag, model_validator

from .errors import FieldValueError
from .types import Number

_FROZEN = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class Uniform(BaseModel):
    model_config = _FROZEN
    uniform: tuple[Number, Number]

    @model_validator(mode="after")
    def _order(self):
        if self.uniform[1] < self.uniform[0]:
            raise FieldValueError("uniform", f"needs [lo, hi] with lo <= hi, got {list(self.uniform)}")
        return self

    def sample(self, rng: np.random.Generator) -> float:
        """One draw from [lo, hi]."""
        return float(rng.uniform(*self.uniform))


class Normal(BaseModel):
    model_config = _FROZEN
    normal: tuple[Number, Number]
    clip: tuple[Number, Number] | None = None

    @model_validator(mode="after")
    def _std(self):
        if self.normal[1] < 0:
            raise FieldValueError("normal", f"needs [mean, std] with std >= 0, got {list(self.normal)}")
        if self.clip is not None and self.clip[1] < self.clip[0]:
            raise FieldValueError("clip", f"needs [lo, hi] with lo <= hi, got {list(self.clip)}")
        return self

    def sample(self, rng: np.random.Generator) -> float:
        """One draw from the normal distribution, clipped to ``clip`` if given."""
        x = float(rng.normal(*self.normal))
        return float(np.clip(x, *self.clip)) if self.clip else x


def _dist_tag(value: Any) -> str | None:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return "dist-number"
    if isinstance(value, (Uniform, Normal)):
        return "dist-uniform" if isinstance(value, Uniform) else "dist-normal"
    if isinstance(value, dict) and "uniform" in value:
        return "dist-uniform"
    if isinstance(value, dict) and "normal" in value:
        return "dist-normal"
    return None


#: a number, {uniform: [lo, hi]} or {normal: [mean, std], clip: [lo, hi]}
Dist = Annotated[
    Annotated[Number, Tag("dist-number")] | Annotated[Uniform, Tag("dist-uniform")]
    | Annotated[Normal, Tag("dist-normal")],
    Discriminator(_dist_tag, custom_error_type="distribution",
                  custom_error_message="must be a number, {uniform: [lo, hi]} or "
                                       "{normal: [mean, std], clip: [lo, hi]}"),
]
_DIST_TAGS = frozenset({"dist-number", "dist-uniform", "dist-normal", "int-number", "int-choice", "name",
                        "name-choice"})


def draw(d: Dist, rng: np.random.Generator) -> float:
    """One value of a distribution (a number is a constant)."""
    return float(d) if isinstance(d, (int, float)) else d.sample(rng)


def support(d: Dist) -> tuple[float, float]:
    """The interval a distribution's draws can take: a number's value, a uniform's
    bounds, a normal's clip (or the mean when std is 0; else unbounded)."""
    if isinstance(d, (int, float)):
        return float(d), float(d)
    if isinstance(d, Uniform):
        return d.uniform
    if d.clip is not None:
        return d.clip
    return (d.normal[0], d.normal[0]) if d.normal[1] == 0 else (-math.inf, math.inf)


def _field_limits(model, name: str) -> tuple[float, float, bool, bool]:
    """(lo, hi, lo_open, hi_open) of a target model's numeric field, from its Field constraints."""
    lo, hi, lo_open, hi_open = -math.inf, math.inf, False, False
    for m in model.model_fields[name].metadata:
        if getattr(m, "ge", None) is not None:
            lo = m.ge
        if getattr(m, "gt", None) is not None:
            lo, lo_open = m.gt, True
        if getattr(m, "le", None) is not None:
            hi = m.le
        if getattr(m, "lt", None) is not None:
            hi, hi_open = m.lt, True
    return lo, hi, lo_open, hi_open


def _check_feeds(key: str, d: Dist, model, name: str, what: str) -> None:
    """A distribution's support must lie inside the field of the scene it feeds."""
    lo, hi = support(d)
    f_lo, f_hi, lo_open, hi_open = _field_limits(model, name)
    low_bad = lo < f_lo or (lo_open and lo <= f_lo)
    high_bad = hi > f_hi or (hi_open and hi >= f_hi)
    if low_bad or high_bad:
        allowed = f"{'(' if lo_open else '['}{f_lo:g}, {f_hi:g}{')' if hi_open else ']'}"
        hint = " (a normal without clip reaches any value: add clip: [lo, hi])" if math.isinf(lo) or math.isinf(hi) \
            else ""
        raise FieldValueError(key, f"draws can reach [{lo:g}, {hi:g}] but a {what}'s {name} must lie in "
                              f"{allowed}{hint}")


class IntChoice(BaseModel):
    """One of a list of integers, each equally likely: ``{choice: [8, 10, 12]}``."""

    model_config = _FROZEN
    choice: tuple[StrictInt, ...] = Field(min_length=1)


def _int_tag(value: Any) -> str | None:
    if isinstance(value, int) and not isinstance(value, bool):
        return "int-number"
    if isinstance(value, (dict, IntChoice)):
        return "int-choice"
    return None


#: an integer, or {choice: [integers]}
IntDist = Annotated[
    Annotated[StrictInt, Tag("int-number")] | Annotated[IntChoice, Tag("int-choice")],
    Discriminator(_int_tag, custom_error_type="int_distribution",
                  custom_error_message="must be an integer or {choice: [integers, ...]}"),
]


def draw_int(d: int | IntChoice, rng: np.random.Generator) -> int:
    """One value of an integer distribution (an integer is a constant)."""
    return int(d) if isinstance(d, int) else int(d.choice[int(rng.integers(len(d.choice)))])


class NameChoice(BaseModel):
    """One of a list of names, each equally likely: ``{choice: [concrete, asphalt]}``."""

    model_config = _FROZEN
    choice: tuple[StrictStr, ...] = Field(min_length=1)


def _name_tag(value: Any) -> str | None:
    if isinstance(value, str):
        return "name"
    if isinstance(value, (dict, NameChoice)):
        return "name-choice"
    return None


#: a name, or {choice: [names]}
NameDist = Annotated[
    Annotated[StrictStr, Tag("name")] | Annotated[NameChoice, Tag("name-choice")],
    Discriminator(_name_tag, custom_error_type="name_distribution",
                  custom_error_message="must be a name or {choice: [names, ...]}"),
]


def draw_name(d: str | NameChoice, rng: np.random.Generator) -> str:
    """One value of a name distribution (a name is a constant)."""
    return d if isinstance(d, str) else d.choice[int(rng.integers(len(d.choice)))]


def names_of(d: str | NameChoice) -> tuple[str, ...]:
    """Every name a name distribution can draw."""
    return (d,) if isinstance(d, str) else d.choice
