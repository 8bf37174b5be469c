import importlib.util
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from uavobs import Scenario

# Hypothesis keeps its example database and caches in ./.hypothesis of whatever folder
# pytest runs in; keep them in the repository's (git-ignored) one, wherever it starts
os.environ.setdefault(
    "HYPOTHESIS_STORAGE_DIRECTORY", str(Path(__file__).resolve().parents[1] / ".hypothesis")
)


@pytest.fixture
def scenario() -> Scenario:
    return Scenario.paper()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def quicksort_tie_order() -> str:
    """A digest of the order numpy's quicksort gives ties in, on arrays the size of the
    algorithms' populations. It depends on the CPU (numpy >= 2.0 sorts with AVX2 where
    there is one, and with AVX-512 elsewhere) and on numpy's version; the crowding
    distances of pymoo and of `uavobs.algorithms._survival` break ties in that order, so
    per-seed results follow it."""
    import hashlib

    rng = np.random.default_rng(12345)
    h = hashlib.sha256()
    for n in (8, 17, 50, 100, 150, 200, 1000):
        for levels in (2, 5, 20):
            h.update(rng.integers(0, levels, n).astype(float).argsort(kind="quicksort").tobytes())
    return h.hexdigest()[:16]


REFERENCE_TIE_ORDER = "affea2f401679868"
"""`quicksort_tie_order` where the pinned per-seed numbers (tests/data/reference_loop.npz, the
README's demo output) were made: numpy 2.x on an AVX2 CPU without AVX-512."""

same_tie_order = pytest.mark.skipif(
    # UAVOBS_REQUIRE_TIE_ORDER=1 (a CI meant to check the pinned numbers): run them anyway
    quicksort_tie_order() != REFERENCE_TIE_ORDER
    and os.environ.get("UAVOBS_REQUIRE_TIE_ORDER") != "1",
    reason=(
        f"numpy {np.__version__} orders quicksort ties differently on this CPU (digest "
        f"{quicksort_tie_order()}, not {REFERENCE_TIE_ORDER}): per-seed numbers differ from "
        "the pinned ones (README, Known gaps)"
    ),
)
"""For tests that compare per-seed numbers of an evolutionary run with numbers stored on the
reference machine."""


def step_state(scenario: Scenario, position=(150.0, 120.0), heading: float = 0.6, covariance=None):
    """A `StepState` at step 0 with estimate (280, 280, 0.1), P0 unless given, fixed seeds."""
    from uavobs.planners import StepState

    return StepState(
        scenario=scenario,
        k=0,
        position=np.array(position, dtype=float),
        heading=heading,
        estimate=np.array([280.0, 280.0, 0.1]),
        covariance=scenario.P0 if covariance is None else covariance,
        samples_seed=np.random.SeedSequence(4),
        algorithm_seed=2,
    )


class FixedPlanner:
    """Always the same control; for checking the loop's bookkeeping by hand."""

    def __init__(self, u):
        self.u = np.asarray(u, dtype=float)

    def describe(self):
        return {"planner": "fixed", "u": self.u.tolist()}

    def plan(self, state):
        from uavobs.planners import Plan

        return Plan(
            control=self.u,
            objectives=np.array([1.0, 2.0]),
            j_hat=3.0,
            front_size=1,
            feasible=True,
            front_X=self.u[None],
            front_F=np.array([[1.0, 2.0]]),
        )


def load_benchmark(stem: str) -> Iterator[ModuleType]:
    """Yield benchmarks/<stem>.py loaded as a module (benchmarks/ is not a package); for a
    module-scoped fixture, which removes it from sys.modules afterwards."""
    path = BENCHMARKS / f"{stem}.py"
    spec = importlib.util.spec_from_file_location(f"uavobs_benchmark_{stem}", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    yield mod
    sys.modules.pop(spec.name, None)
