"""Python object hygiene of the public API: pickling, copies, repr and equality (a review
of how multiprocessing, dask and notebook users handle the objects)."""

import copy
import pickle
import re

import numpy as np
import pytest
from pymoo.optimize import minimize
from pymoo.problems import get_problem

from uavobs import Scenario, simulate
from uavobs.algorithms import MOEDO, MOPSO, NCMOWOA, get_algorithm
from uavobs.decision import TopsisCritic
from uavobs.gradient import GradientPlanner
from uavobs.planners import GridPlanner, ParetoPlanner
from uavobs.problems import StepProblem


def test_the_registry_nsga3_pickles_plainly_and_runs_the_same():
    # pymoo 0.6.2's tournament comparison of NSGA-III is a local function (its
    # default_random_state decorator): plain pickle, and so multiprocessing, refused it
    problem = get_problem("zdt1")
    algo = get_algorithm("nsga3", pop_size=20)
    twin = pickle.loads(pickle.dumps(algo))
    a = minimize(problem, algo, ("n_gen", 8), seed=1)
    b = minimize(problem, twin, ("n_gen", 8), seed=1)
    np.testing.assert_array_equal(a.F, b.F)
    # the same draws as pymoo's own NSGA-III with the registry's settings
    from pymoo.algorithms.moo.nsga3 import NSGA3
    from pymoo.operators.mutation.pm import PM

    from uavobs.algorithms._nsga3 import reference_directions

    own = NSGA3(
        pop_size=20,
        ref_dirs=reference_directions(2, 20),
        mutation=PM(prob=1.0, prob_var=0.1, eta=20),
    )
    np.testing.assert_array_equal(minimize(problem, own, ("n_gen", 8), seed=1).F, a.F)
    mid = get_algorithm("nsga3", pop_size=20)
    mid.setup(problem, termination=("n_gen", 8), seed=1)
    for _ in range(3):
        mid.next()
    rest = pickle.loads(pickle.dumps(mid))
    while rest.has_next():
        rest.next()
    np.testing.assert_array_equal(rest.result().F, a.F)


def test_reprs_name_the_settings_without_memory_addresses():
    sc = Scenario.paper()
    problem = StepProblem(sc, [100.0, 50.0], 0.3, [280.0, 280.0], seed=0)
    cases = {
        NCMOWOA(): "NCMOWOA()",
        NCMOWOA(pop_size=20, spiral_q=0.5): "NCMOWOA(pop_size=20, spiral_q=0.5)",
        MOEDO(variant="matlab"): "MOEDO(variant='matlab')",
        TopsisCritic(): "TopsisCritic()",
        GridPlanner(
            "moo2", n=21
        ): "GridPlanner(objective='separation', n=21, decision=TopsisCritic())",
        ParetoPlanner("mopso", objective="moo2"): (
            "ParetoPlanner(algorithm='mopso', objective='separation', decision=TopsisCritic())"
        ),
    }
    for obj, text in cases.items():
        assert repr(obj) == text
    for obj in (
        MOPSO(w=0.3),
        GradientPlanner("moo1", starts=(0.1,)),
        problem,
        problem.observability,
        get_algorithm("nsga3"),
        get_algorithm("mopso_cd"),
    ):
        text = repr(obj)
        assert len(text) < 600 and not re.search(r"0x[0-9a-f]{6,}", text), text
    assert repr(MOPSO(w=0.3)).startswith("MOPSO(w=0.3")
    assert "heading=0.3" in repr(problem)
    assert repr(get_algorithm("nsga3", pop_size=30)) == "RegistryNSGA3(n_ref_dirs=30, pop_size=30)"


def test_value_objects_holding_arrays_compare_by_identity_without_raising():
    sc = Scenario.paper()
    run = simulate(sc, GridPlanner("moo2", n=5), seed=0, steps=3)
    state = run.state(1)
    plan = GridPlanner("moo2", n=5).plan(state)
    for obj in (run, state, plan, state.problem("moo2").samples):
        twin = copy.deepcopy(obj)
        assert obj == obj and obj != twin  # raised "truth value of an array is ambiguous"
    assert len({state, copy.copy(state)}) == 2  # hashable (frozen), by identity


def test_gradient_starts_take_a_numpy_vector():
    assert GradientPlanner(starts=np.array([0.1, -0.1])).starts == (0.1, -0.1)
    with pytest.raises(ValueError, match="starts: must be an integer in"):
        GradientPlanner(starts=np.array([[0.1]]))
