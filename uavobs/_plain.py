"""A JSON-able, process-independent description of a settings object (an Algorithm instance,
a decision rule, a termination): for run records and sweep fingerprints."""

from __future__ import annotations

import enum
import functools
import hashlib
import inspect
import math
import numbers
import os
from typing import Any

import numpy as np

__all__ = ["plain", "settings_repr"]

_ARRAY_INLINE = 10_000  # larger numeric arrays are described by their SHA-256


def plain(obj: Any, depth: int = 4, _seen: frozenset[int] = frozenset()) -> Any:
    """``obj`` as plain JSON values that do not depend on the process.

    Numbers, strings and None stay (a non-finite float as its repr); numpy scalars become
    Python numbers; numeric arrays lists (or, above 10,000 entries, their dtype, shape and
    SHA-256); lists, tuples and dicts are walked; functions and classes are named; an enum
    member by its class and name, a path (``os.PathLike``) by its text, a
    ``functools.partial`` by its function, arguments and keywords (their settings are not
    public attributes, so all members of an enum, all paths and all partials would describe
    alike); any other object becomes ``{"<class>": module.qualname, attribute: ...}`` over
    its public attributes (``__dict__`` or ``__slots__``), ``depth`` levels deep and without
    cycles, so two instances with the same settings describe alike and no memory address
    enters; a pymoo ``Callback`` without its run state (``data``, ``is_initialized``).
    """
    if obj is None or isinstance(obj, bool | int | str):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else repr(obj)
    if isinstance(obj, np.generic):
        return plain(obj.item(), depth, _seen)
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind not in "biuf":
            return f"<array {obj.dtype} {list(obj.shape)}>"
        if obj.size <= _ARRAY_INLINE:
            return plain(obj.tolist(), depth + 2, _seen)
        digest = hashlib.sha256(np.ascontiguousarray(obj).tobytes()).hexdigest()
        return f"<array {obj.dtype} {list(obj.shape)} sha256 {digest}>"
    if isinstance(obj, list | tuple):
        return [plain(v, depth, _seen) for v in obj]
    if isinstance(obj, dict):
        return {
            str(k): plain(v, depth, _seen)
            for k, v in sorted(obj.items(), key=lambda kv: str(kv[0]))
        }
    if isinstance(obj, set | frozenset):
        return sorted(str(plain(v, depth, _seen)) for v in obj)
    if inspect.isroutine(obj) or inspect.isclass(obj):
        return f"<{getattr(obj, '__module__', '?')}.{getattr(obj, '__qualname__', repr(obj))}>"
    name = f"{type(obj).__module__}.{type(obj).__qualname__}"
    # settings kept where the public-attribute walk below does not see them: an enum
    # member's name is private (``_name_``), a path's text is in private slots, and a
    # partial's function and arguments are not in its ``__dict__``
    if isinstance(obj, enum.Enum):
        return f"<{name}.{obj.name}>"
    if isinstance(obj, os.PathLike):
        path = os.fspath(obj)
        return os.fsdecode(path) if isinstance(path, bytes) else path
    if isinstance(obj, functools.partial):
        return {
            "<class>": name,
            "func": plain(obj.func, depth, _seen),
            "args": plain(list(obj.args), depth, _seen),
            "keywords": plain(dict(obj.keywords), depth, _seen),
        }
    if depth <= 0 or id(obj) in _seen:
        return f"<{name}>"
    if hasattr(obj, "__dict__"):
        attrs = dict(vars(obj))
    else:
        slots = []
        for cls in type(obj).__mro__:
            names = getattr(cls, "__slots__", ())
            slots += [names] if isinstance(names, str) else list(names)
        attrs = {s: getattr(obj, s) for s in slots if hasattr(obj, s)}
    seen = _seen | {id(obj)}
    out: dict[str, Any] = {"<class>": name}
    skip = _CALLBACK_RUN_STATE if _is_pymoo_callback(obj) else ()
    for key, value in sorted(attrs.items()):
        if not key.startswith("_") and key not in skip:
            out[key] = plain(value, depth - 1, seen)
    return out


_CALLBACK_RUN_STATE = ("data", "is_initialized")
"""What pymoo's ``Callback`` keeps of a run, not of its settings: what it collects (every
generation, unbounded) and the flag its first use flips."""


def _is_pymoo_callback(obj: Any) -> bool:
    # by name: this module loads no pymoo
    return any(
        c.__module__ == "pymoo.core.callback" and c.__name__ == "Callback"
        for c in type(obj).__mro__
    )


def _same_value(a: Any, b: Any) -> bool:
    """``a == b`` for a setting and its default, never raising (arrays, odd __eq__)."""
    if a is b:
        return True
    if type(a) is not type(b) and not (
        isinstance(a, numbers.Real | tuple | list) and isinstance(b, numbers.Real | tuple | list)
    ):
        return False
    try:
        if isinstance(a, np.ndarray):
            return bool(np.array_equal(a, b))
        if type(a).__eq__ is object.__eq__ and hasattr(a, "__dict__"):
            # an object compared by identity (a pymoo Sampling): alike when its class and
            # public settings are (a deep copy of the default is still the default)
            return plain(a) == plain(b)
        return bool(a == b)
    except Exception:
        return False


def _short_repr(value: Any, limit: int = 120) -> str:
    """``repr(value)``; an object without a repr of its own as ``<Class>`` (no memory
    address), anything longer than ``limit`` characters cut with "..."."""
    if type(value).__repr__ is object.__repr__:
        return f"<{type(value).__name__}>"
    text = " ".join(repr(value).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def settings_repr(
    obj: Any, skip: tuple[str, ...] = (), values: dict[str, Any] | None = None
) -> str:
    """``Class(name=value, ...)`` over the constructor's parameters that ``obj`` keeps as
    attributes of the same name, leaving out those at their default (and ``skip``).

    ``values`` gives the setting of a parameter that ``obj`` keeps under another name (or
    whose attribute of that name is something else, such as pymoo's generation counter
    ``n_iter``); a value that is an object of the default's class with the same public
    settings (`plain`) counts as the default."""
    parts = []
    given = {} if values is None else values
    for name, p in inspect.signature(type(obj).__init__).parameters.items():
        if name == "self" or name in skip or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        if name in given:
            value = given[name]
        elif hasattr(obj, name):
            value = getattr(obj, name)
        else:
            continue
        if p.default is not p.empty and _same_value(value, p.default):
            continue
        if p.default is None and isinstance(value, dict | list | tuple) and not value:
            continue  # None stored as an empty container
        parts.append(f"{name}={_short_repr(value)}")
    return f"{type(obj).__name__}({', '.join(parts)})"
