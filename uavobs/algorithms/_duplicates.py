"""The ``eliminate_duplicates`` option of our algorithms, checked against pymoo's objects.

Kept beside the algorithms (not in `uavobs._checks`, which the model modules import) so that
nothing below the algorithm layer imports pymoo."""

from __future__ import annotations

from typing import Any

from pymoo.core.duplicate import DefaultDuplicateElimination, NoDuplicateElimination, default_attr

from uavobs._checks import check_bool

__all__ = ["check_eliminate_duplicates"]


def check_eliminate_duplicates(value: Any) -> bool:
    """``eliminate_duplicates`` of our algorithms, which drop exact copies of a decision vector:
    True/False, or pymoo's objects that mean the same, ``NoDuplicateElimination()`` (False)
    and ``DefaultDuplicateElimination()`` at its default epsilon 1e-16 (True). A tolerance
    or a custom comparison is refused, not rounded to one of the two."""
    if type(value) is NoDuplicateElimination:
        return False
    if (
        type(value) is DefaultDuplicateElimination
        and value.epsilon == 1e-16
        and value.func is default_attr
    ):
        return True
    try:
        return check_bool("eliminate_duplicates", value)
    except TypeError:
        got = repr(value)
        if hasattr(value, "func"):  # a DuplicateElimination: its class and tolerance, no address
            eps = getattr(value, "epsilon", None)
            got = f"{type(value).__name__}({'' if eps is None else f'epsilon={eps!r}'})"
        raise TypeError(
            "eliminate_duplicates: must be True or False (or pymoo's NoDuplicateElimination() "
            "or DefaultDuplicateElimination() at its default epsilon); this algorithm drops "
            f"exact copies only, got {got}"
        ) from None
