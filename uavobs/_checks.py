"""Parameter checks shared by public constructors (algorithms, the observability model): the
message names the parameter and its allowed range."""

from __future__ import annotations

import math
import numbers
from typing import Any, Literal, overload

import numpy as np

__all__ = [
    "check_array",
    "check_bool",
    "check_generator",
    "check_int",
    "check_real",
    "is_integer",
]


def is_integer(value: Any) -> bool:
    """A Python or numpy integer, not a bool (numpy's bool is no ``numbers.Integral``) nor a
    numpy timedelta64 (an np.integer, but a duration with a unit of its own)."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool | np.timedelta64)


@overload
def check_int(name: str, value: Any, minimum: int, allow_none: Literal[False] = False) -> int: ...
@overload
def check_int(name: str, value: Any, minimum: int, allow_none: bool) -> int | None: ...
def check_int(name: str, value: Any, minimum: int, allow_none: bool = False) -> int | None:
    """Return ``value`` as an int >= ``minimum`` (or None when allowed), else raise.

    Python and numpy integers are accepted; bools, floats (even 50.0) and strings are not,
    so a value that would be silently truncated is refused.
    """
    if value is None and allow_none:
        return None
    none = " or None" if allow_none else ""
    if not is_integer(value):
        raise TypeError(f"{name}: must be an integer >= {minimum}{none}, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name}: must be an integer >= {minimum}{none}, got {value!r}")
    return int(value)


def check_real(
    name: str,
    value: Any,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
    allow_inf: bool = False,
) -> float:
    """Return ``value`` as a finite float in [low, high] ((low, high] when ``low_open``);
    ``allow_inf`` also takes +inf (where it means "no limit")."""
    if math.isinf(low) and math.isinf(high):
        allowed = "a finite number"
    elif math.isinf(high):
        allowed = f"a finite number {'>' if low_open else '>='} {low:g}"
    else:
        allowed = f"a number in {'(' if low_open else '['}{low:g}, {high:g}]"
    if allow_inf:
        allowed += " or inf"
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        value = value[()]  # a 0-d array of a number: that number
    if isinstance(value, bool | np.bool_ | np.timedelta64) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name}: must be {allowed}, got {value!r}")
    v = float(value)
    if allow_inf and v == math.inf:
        return v
    if not math.isfinite(v) or v < low or v > high or (low_open and v == low):
        raise ValueError(f"{name}: must be {allowed}, got {value!r}")
    return v


def check_array(
    name: str, value: Any, shape: tuple[int, ...], what: str, reshape: bool = False
) -> np.ndarray:
    """Return ``value`` as a finite float array of ``shape``, else raise naming ``name``.

    ``what`` says what is expected, e.g. "a finite (x, y) position [m]". Values that are no
    real numbers (strings, even numeric ones, bools, complex, objects) raise TypeError; a
    wrong shape or a non-finite value ValueError; numpy's own messages would name no field.
    ``reshape``: any array of as many numbers is taken, reshaped to ``shape``.
    """
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):  # ragged nested sequences
        raise TypeError(f"{name}: must be {what}, got {value!r}") from None
    if raw.dtype.kind not in "iuf":
        raise TypeError(f"{name}: must be {what}, got {value!r}")
    arr = raw.astype(float)
    if reshape and arr.size == math.prod(shape):
        arr = arr.reshape(shape)
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be {what}, got {value!r}")
    return arr


def check_generator(name: str, value: Any) -> np.random.Generator | np.random.RandomState:
    """Return ``value`` if it is a numpy random generator (a ``Generator``, or the legacy
    ``RandomState``, which draws the same way here), else raise TypeError."""
    if not isinstance(value, np.random.Generator | np.random.RandomState):
        raise TypeError(
            f"{name}: must be a numpy.random.Generator (numpy.random.default_rng(seed)), "
            f"got {type(value).__name__}"
        )
    return value


def check_bool(name: str, value: Any) -> bool:
    """Return ``value`` as a bool; only True/False (Python or numpy) pass, so a string such
    as "false" or an object is refused rather than read by its truth value."""
    if not isinstance(value, bool | np.bool_):
        raise TypeError(f"{name}: must be True or False, got {value!r}")
    return bool(value)
