"""The iteration horizon Tp that a pymoo termination implies (shared by our algorithms)."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any

from pymoo.core.termination import TerminateIfAll, TerminateIfAny
from pymoo.termination.collection import TerminationCollection
from pymoo.termination.max_eval import MaximumFunctionCallTermination
from pymoo.termination.max_gen import MaximumGenerationTermination
from pymoo.util.misc import termination_from_tuple

__all__ = [
    "iterations_from_termination",
    "resolve_iterations",
    "current_horizon",
    "describe_termination",
    "default_termination_for",
    "check_algorithm_kwargs",
]


def iterations_from_termination(
    termination: Any,
    pop_size: int,
    progress: tuple[int, int, int, int, bool] | None = None,
) -> int | None:
    """Number of iterations Tp after the initial population a termination implies, or None.

    pymoo counts the initial population as generation 1, so ``("n_gen", G)`` gives G - 1 and
    ``("n_eval", E)`` gives ceil(E / pop_size) - 1. Explicit collections are searched:
    ``TerminateIfAny`` (and ``TerminationCollection``) takes the tightest counted limit and
    leaves out members without a count (a time limit, a convergence test, a
    ``RobustTermination``), which may still end the run first; ``TerminateIfAll`` takes the
    loosest (None when one of its members has no count). pymoo's
    default termination (a convergence test with a safety cap) gives None on purpose: an
    algorithm whose schedule depends on Tp then asks for it instead of assuming the cap.

    ``progress = (iterations_done, n_eval_done, next_batch, later_batch, doubling)``, known
    once the initial population is evaluated, makes ``("n_eval", E)`` exact where batches are
    uneven (an initial sampling of another size than ``pop_size``): the iterations done,
    plus as many more as the batches take to spend the rest of the budget, the next one of
    ``next_batch`` evaluations and each later one of ``later_batch``, or, with ``doubling``
    (a population that grows to ``later_batch`` by keeping parents and offspring), twice
    the one before it up to ``later_batch``; just the iterations done when the budget is
    spent. With even batches of ``pop_size`` it equals the rule above. A tuple is read as
    pymoo reads one (``termination_from_tuple``), so ``("n_gen", G)`` itself gives G - 1.
    """
    if isinstance(termination, tuple):  # as minimize and Algorithm.setup read it
        try:
            termination = termination_from_tuple(termination)
        except Exception as exc:  # pymoo's "Termination not found." is a bare Exception
            raise ValueError(f"termination: {exc} (got {termination!r})") from None
    if isinstance(termination, MaximumGenerationTermination):
        g = termination.n_max_gen
        if g is None or not math.isfinite(g):
            return None
        if g <= 0:  # pymoo divides by it: 0 is a ZeroDivisionError at the first update
            raise ValueError(f"termination: n_gen must be > 0, got {g}")
        return max(int(math.ceil(g)) - 1, 0)
    if isinstance(termination, MaximumFunctionCallTermination):
        e = termination.n_max_evals
        if e is None or not math.isfinite(e):
            return None
        if e <= 0:  # as n_gen
            raise ValueError(f"termination: n_eval must be > 0, got {e}")
        if progress is None:
            return max(int(math.ceil(e / pop_size)) - 1, 0)
        done, n_eval, batch, later, doubling = progress
        rest = e - n_eval
        if rest <= 0:
            return done
        done, rest = done + 1, rest - batch
        batch = min(later, 2 * max(batch, 1)) if doubling else later
        while rest > 0 and batch < later:  # a growing population: at most log2(later) more
            done, rest = done + 1, rest - batch
            batch = min(later, 2 * batch)
        return done + max(int(math.ceil(rest / later)), 0)
    if isinstance(termination, TerminateIfAny | TerminateIfAll):
        members = termination.criteria
    elif isinstance(termination, TerminationCollection):
        members = termination.terminations
    else:
        return None
    counts = [iterations_from_termination(m, pop_size, progress) for m in members]
    found = [v for v in counts if v is not None]
    if isinstance(termination, TerminateIfAll):
        # all must hold: one member without a count (a time limit, a convergence test)
        # leaves the horizon unknown
        return None if not found or len(found) < len(counts) else max(found)
    return min(found) if found else None


def resolve_iterations(
    explicit: int | None,
    termination: Any,
    pop_size: int,
    missing: str,
    progress: tuple[int, int, int, int, bool] | None = None,
) -> int:
    """Tp from an explicit ``n_iter``, else the termination; ``ValueError(missing)`` if neither.

    The one rule NCMOWOA, MOPSO and MOEDO use for their iteration schedules (``progress``
    as in `iterations_from_termination`).
    """
    if explicit is not None:
        return int(explicit)
    found = iterations_from_termination(termination, pop_size, progress)
    if found is None:
        raise ValueError(missing)
    return found


def current_horizon(
    algorithm: Any,
    explicit: int | None,
    missing: Callable[[], str],
    next_batch: int | None = None,
    later_batch: int | None = None,
    doubling: bool = False,
) -> int:
    """Tp of ``algorithm``, kept in ``algorithm.max_iter`` and resolved again (`resolve_iterations`)
    whenever ``algorithm.termination`` is another object than the one it was resolved for.

    pymoo's recipe for extending a checkpointed run assigns a new ``algorithm.termination``
    and calls ``minimize`` again without a new setup; the schedule then follows the new
    limit instead of staying at the old one (which would run the extra generations with the
    schedule already at its end). Pickling keeps the identity, so a resumed checkpoint with
    its own termination keeps its Tp. ``missing()`` builds the error message, only when
    Tp is resolved (this runs every generation).

    Called at setup without ``next_batch``, it checks that there is a Tp and assumes even
    batches of ``pop_size``. Called from an infill with ``next_batch`` (the number of
    evaluations that infill asks for), ``later_batch`` (those of each later one, default
    ``pop_size``) and ``doubling`` (the population grows to ``later_batch`` by doubling),
    it resolves Tp once more from what the algorithm's evaluator has counted
    (`iterations_from_termination`'s ``progress``), so an evaluation budget is exact after
    an initial population of another size; with even batches the answer is the same. While
    that evaluator has counted nothing (ask-and-tell with the caller's own ``Evaluator``,
    whose count no pymoo termination sees either, or an initial population that came
    evaluated) it keeps the even-batch rule.
    """
    stale = algorithm.termination is not getattr(algorithm, "_horizon_termination", None)
    exact = next_batch is not None and not getattr(algorithm, "_horizon_exact", False)
    if algorithm.max_iter is None or stale or exact:
        progress = None
        if next_batch is not None and algorithm.evaluator.n_eval > 0:
            later = algorithm.pop_size if later_batch is None else later_batch
            progress = (
                algorithm.n_iter - 2,
                algorithm.evaluator.n_eval,
                int(next_batch),
                int(later),
                bool(doubling),
            )
        algorithm.max_iter = resolve_iterations(
            explicit, algorithm.termination, algorithm.pop_size, missing(), progress
        )
        algorithm._horizon_termination = algorithm.termination
        algorithm._horizon_exact = progress is not None
    return algorithm.max_iter


def describe_termination(termination: Any) -> str:
    """A short name of ``termination`` for error messages."""
    name = type(termination).__name__
    if name.startswith("Default"):
        return (
            f"{name} (pymoo's default when none is given: a convergence test, whose "
            "safety cap is not a horizon)"
        )
    return name


def default_termination_for(n_iter: int | None, kwargs: dict[str, Any]) -> dict[str, Any]:
    """``kwargs`` with ``termination=("n_gen", Tp + 1)`` when an explicit ``n_iter`` = Tp is
    given and no termination is: such a run stops after Tp iterations (shared rule)."""
    if n_iter is not None and kwargs.get("termination") is None:
        kwargs["termination"] = MaximumGenerationTermination(int(n_iter) + 1)
    return kwargs


@functools.cache
def _algorithm_keywords() -> frozenset[str]:
    """The keywords of pymoo's ``Algorithm.__init__`` (read once: the planners build an
    algorithm for every step)."""
    import inspect

    from pymoo.core.algorithm import Algorithm

    return frozenset(
        p.name
        for p in inspect.signature(Algorithm.__init__).parameters.values()
        if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) and p.name != "self"
    )


def check_algorithm_kwargs(owner: str, kwargs: dict[str, Any]) -> None:
    """TypeError naming any keyword pymoo's ``Algorithm.__init__`` does not take: it
    swallows unknown ones in ``**kwargs``, so a misspelt option would be silently ignored."""
    known = _algorithm_keywords()
    unknown = sorted(set(kwargs) - known)
    if unknown:
        raise TypeError(
            f"{owner}: unexpected keyword argument(s) {', '.join(unknown)}; besides its own "
            f"options it takes pymoo's {', '.join(sorted(known))}"
        )
