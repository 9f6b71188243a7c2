"""Error types shared by the package.

Every user-facing error names the offending field by its path in the scene or
config (``targets[1].rcs_dbsm``) and says what is allowed, in one line.
"""

from __future__ import annotations

from typing import Any


class FmcwSimError(Exception):
    """Base class of all errors raised for bad user input."""


class ConfigError(FmcwSimError, ValueError):
    """A scene, radar configuration or CLI argument is invalid.

    Parameters
    ----------
    field : str
        Path of the offending field, e.g. ``"radar.bandwidth_hz"`` or
        ``"targets[0].position_m"``. Empty when the whole document is at fault.
    message : str
        What is wrong and what is allowed.
    """

    def __init__(self, field: str, message: str):
        self.field = field
        self.message = _short(message)
        super().__init__(f"{field}: {self.message}" if field else self.message)


#: the longest message an error carries (a few lines); longer ones are cut with a note
MAX_MESSAGE_CHARS = 400


def _short(text: str) -> str:
    text = str(text)
    return text if len(text) <= MAX_MESSAGE_CHARS else text[:MAX_MESSAGE_CHARS] + f"... ({len(text)} characters)"


class FieldValueError(ValueError):
    """Raised inside a model validator for a cross-field rule, naming the field to blame."""

    def __init__(self, field: str, message: str):
        self.field = field
        super().__init__(message)


class DatasetError(FmcwSimError, OSError):
    """A dataset file is missing, corrupt, or not in this project's layout."""


def format_loc(loc: tuple[Any, ...], prefix: str = "") -> str:
    """Turn a pydantic error location into ``a.b[2].c``.

    Discriminated-union tags (the ``type`` value pydantic inserts into the
    location, e.g. ``'point'``) are dropped: users never wrote them as keys.
    """
    out = prefix
    for item in loc:
        if isinstance(item, int):
            out += f"[{item}]"
        elif isinstance(item, str) and (item.startswith("function-") or item == "[key]"):
            continue
        else:
            out += f".{item}" if out else str(item)
    return out


def from_pydantic(exc: Any, prefix: str = "", tags: frozenset[str] = frozenset()) -> ConfigError:
    """Convert the first error of a pydantic ``ValidationError`` to a ConfigError.

    Parameters
    ----------
    exc : pydantic.ValidationError
    prefix : str
        Path of the validated object inside the scene (``"radar"``).
    tags : frozenset of str
        Discriminator values to drop from locations.
    """
    err = exc.errors(include_url=False)[0]
    loc = tuple(x for x in err["loc"] if not (isinstance(x, str) and x in tags))
    cause = (err.get("ctx") or {}).get("error")
    if isinstance(cause, FieldValueError):
        loc = loc + (cause.field,)
    kind = err.get("type", "")
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        ctx = err.get("ctx") or {}
        name = ctx.get("discriminator", "type").strip("'")
        field = format_loc(loc + (name,), prefix)
        if kind == "union_tag_not_found":
            return ConfigError(field, f"required field is missing (allowed: {ctx.get('expected_tags', '')})")
        return ConfigError(field, f"unknown value {ctx.get('tag')!r} (allowed: {ctx.get('expected_tags', '')})")
    field = format_loc(loc, prefix)
    msg = err["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    if kind == "extra_forbidden":
        msg = "unknown key (not allowed here)"
    elif kind == "missing":
        msg = "required field is missing"
    inp = err.get("input")
    if kind not in ("missing", "extra_forbidden") and not isinstance(inp, (dict, list)):
        got = repr(inp)
        msg += f" (got {got if len(got) <= 80 else got[:80] + '...'})"
    return ConfigError(field, msg)
