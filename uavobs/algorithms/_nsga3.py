"""pymoo's NSGA-III whose reference directions follow the problem's number of objectives."""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from pymoo.algorithms.moo.nsga3 import NSGA3, ReferenceDirectionSurvival
from pymoo.core.problem import Problem
from pymoo.util.ref_dirs import get_reference_directions

__all__ = ["RegistryNSGA3", "reference_directions", "comp_by_cv_then_random"]


def comp_by_cv_then_random(pop, P, random_state=None, **kwargs):
    """pymoo's NSGA-III tournament comparison (``nsga3.comp_by_cv_then_random``), called
    through a module-level function: pymoo 0.6.2's ``default_random_state`` decorator
    returns a local function, which plain ``pickle`` (and so multiprocessing) cannot send.
    The same function, the same draws."""
    from pymoo.algorithms.moo import nsga3

    return nsga3.comp_by_cv_then_random(pop, P, random_state=random_state, **kwargs)


def reference_directions(n_obj: int, n_dirs: int) -> np.ndarray:
    """``n_dirs`` directions: Das-Dennis for 2 objectives (Table 4), Riesz energy above.

    The Riesz-energy directions (seed 1, so always the same) are computed once per
    (n_obj, n_dirs) in a process and copied out: pymoo's optimisation of them takes
    0.5-5 s, which would otherwise be paid at every setup of a Monte Carlo run.
    """
    if n_obj == 2:
        return get_reference_directions("das-dennis", 2, n_partitions=n_dirs - 1)
    return _energy_directions(int(n_obj), int(n_dirs)).copy()


@functools.lru_cache(maxsize=32)
def _energy_directions(n_obj: int, n_dirs: int) -> np.ndarray:
    return get_reference_directions("energy", n_obj, n_dirs, seed=1)


class RegistryNSGA3(NSGA3):
    """NSGA-III built before the problem is known (``get_algorithm("nsga3")``).

    It starts with the 2-objective directions of the paper's step problems; at setup, on a
    problem with another number of objectives, it draws ``n_ref_dirs`` directions for that
    number instead (and the matching survival), so ``minimize(problem,
    get_algorithm("nsga3"), ...)`` runs on any problem. Nothing else differs from NSGA3.
    """

    ref_dirs: np.ndarray  # set by NSGA3.__init__ (declared for type checkers: pymoo is untyped)

    def __init__(self, n_ref_dirs: int = 50, **kwargs: Any) -> None:
        self.n_ref_dirs = int(n_ref_dirs)
        super().__init__(ref_dirs=reference_directions(2, self.n_ref_dirs), **kwargs)

    def __repr__(self) -> str:
        return f"RegistryNSGA3(n_ref_dirs={self.n_ref_dirs}, pop_size={self.pop_size})"

    def _setup(self, problem: Problem, **kwargs: Any) -> None:
        self._match_directions(problem)
        super()._setup(problem, **kwargs)

    def _initialize_infill(self):
        # again here for wrappers that replace _setup without calling it (pymoo's
        # AdaptiveEpsilonConstraintHandling); a no-op once the directions match
        self._match_directions(self.problem)
        return super()._initialize_infill()

    def _match_directions(self, problem: Problem) -> None:
        if self.n_ref_dirs < problem.n_obj:
            # pymoo's energy directions fail deep inside for fewer directions than objectives
            raise ValueError(
                f"n_ref_dirs: NSGA-III needs at least as many reference directions as "
                f"objectives ({problem.n_obj}), got {self.n_ref_dirs} (the registry's default "
                "is min(50, pop_size))"
            )
        if self.ref_dirs.shape[1] != problem.n_obj:
            self.ref_dirs = reference_directions(problem.n_obj, self.n_ref_dirs)
            self.survival = ReferenceDirectionSurvival(self.ref_dirs)
