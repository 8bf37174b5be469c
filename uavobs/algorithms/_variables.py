"""The kind of decision vector uavobs's algorithms move (shared check)."""

from __future__ import annotations

from typing import Any

__all__ = ["check_vector_problem"]


def check_vector_problem(owner: str, problem: Any) -> None:
    """TypeError for a mixed-variable problem (pymoo's ``Problem(vars={...})``).

    NCMOWOA, MOPSO and MOEDO move real vectors (``Real`` variables, or integers through a
    ``RoundingRepair``); a dictionary of ``Real``/``Integer``/``Choice``/``Binary``
    variables has no such arithmetic, and pymoo's sampling would fail on it with a
    TypeError about comparing dicts.
    """
    variables = getattr(problem, "vars", None)
    if variables:
        from pymoo.core.variable import Real

        bounds = (getattr(problem, "xl", None), getattr(problem, "xu", None))
        if all(isinstance(v, Real) for v in dict(variables).values()) and not any(
            isinstance(b, dict) for b in bounds
        ):
            return  # real variables with bound vectors: a real-vector problem that names them
        kinds = sorted({type(v).__name__ for v in dict(variables).values()})
        raise TypeError(
            f"{owner}: the problem has mixed variables ({', '.join(kinds)}: Problem(vars=...)), "
            "and this algorithm moves real vectors of n_var numbers within xl/xu; use pymoo's "
            "MixedVariableGA, or give the problem n_var, xl, xu (integers: RoundingRepair())"
        )


def sampling_setting(initialization: Any, default: Any) -> Any:
    """The ``sampling`` an algorithm was built with, for its repr: ``default`` (the
    constructor's own default, None or pymoo's ``FloatRandomSampling()``) when the
    initialization holds a plain ``FloatRandomSampling``, else what it holds (a sampling
    object, an array or a Population)."""
    from pymoo.core.population import Population
    from pymoo.operators.sampling.rnd import FloatRandomSampling

    sampling = getattr(initialization, "sampling", None)
    if type(sampling) is FloatRandomSampling:
        return default
    if isinstance(sampling, Population):
        # numpy's repr of a Population lists its Individuals by memory address: a repr
        # that would differ between an algorithm and its deep copy
        return _Described(f"<Population of {len(sampling)}>")
    return sampling


class _Described:
    """A setting shown in a repr by a fixed text."""

    def __init__(self, text: str) -> None:
        self.text = text

    def __repr__(self) -> str:
        return self.text
