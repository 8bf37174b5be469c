"""The kind of decision vector uavobs's algorithms move (shared check)."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["check_vector_problem", "check_infills"]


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


def check_infills(owner: str, infills: Any, n_obj: int) -> None:
    """ValueError unless ``infills`` (what ``tell`` received) is a non-empty population whose
    every solution has its ``n_obj`` objective values F (evaluated).

    pymoo's ``tell`` passes anything on: without this, ``tell()`` or unevaluated infills
    failed deep in the first survival with a TypeError or numpy's shape errors.
    """
    if infills is None:
        raise ValueError(f"{owner}.tell needs the evaluated infills: tell(infills=pop)")
    if len(infills) == 0:
        raise ValueError(
            f"infills: {owner}.tell needs the evaluated solutions ask() gave, got none"
        )
    try:  # the usual case in one array (Individual.F read directly: Population.get reads
        # each property twice, which cost NCMOWOA ~3 % of its framework time)
        F = np.array([ind.F for ind in infills], dtype=float)
    except (AttributeError, TypeError, ValueError):  # ragged (some have no F), or no Population
        F = None
    if F is not None and F.shape == (len(infills), n_obj):
        return
    missing = [i for i, ind in enumerate(infills) if ind.F is None or np.size(ind.F) != n_obj]
    if missing:
        raise ValueError(
            f"infills: {owner}.tell needs every solution evaluated (F of n_obj = {n_obj} "
            f"values); {len(missing)} of {len(infills)} have none (the first: {missing[0]}): "
            "evaluate them first, e.g. Evaluator().eval(problem, pop)"
        )
