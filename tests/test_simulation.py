import math

import numpy as np
import pytest
from conftest import FixedPlanner

from uavobs import Scenario
from uavobs.planners import GridPlanner, ParetoPlanner, StepState
from uavobs.simulation import Run, simulate, streams


def test_loop_bookkeeping_by_hand(scenario):
    run = simulate(scenario, FixedPlanner([20.0, 0.1]), seed=3, steps=5)
    st = streams(3)
    proc = np.random.default_rng(st["process"])
    p, th = np.array(scenario.uav_start), scenario.initial_heading
    for k in range(5):
        th = th + 0.1 * scenario.dt
        p = p + 20.0 * scenario.dt * np.array([math.cos(th), math.sin(th)])
        p = p + proc.standard_normal(2) * np.array(scenario.process_noise_std)
        np.testing.assert_allclose(run.positions[k + 1], p)
        assert run.headings[k + 1] == pytest.approx(th)
    assert run.positions.shape == (6, 2) and run.controls.shape == (5, 2)
    assert run.localization_error[0] == pytest.approx(math.hypot(20, 20))
    assert run.bias_error[0] == pytest.approx(math.radians(5))
    np.testing.assert_allclose(run.time, np.arange(6) * 0.5)


def test_noise_independent_of_planner(scenario):
    a = simulate(scenario, FixedPlanner([20.0, 0.1]), seed=7, steps=4)
    b = simulate(scenario, FixedPlanner([30.0, -0.2]), seed=7, steps=4)

    # the same process-noise draws: the difference from the nominal motion is identical
    def noise(run):
        out = []
        for k in range(4):
            u = run.controls[k]
            th = run.headings[k] + u[1] * scenario.dt
            nominal = run.positions[k] + u[0] * scenario.dt * np.array([np.cos(th), np.sin(th)])
            out.append(run.positions[k + 1] - nominal)
        return np.array(out)

    np.testing.assert_allclose(noise(a), noise(b))

    # and the same measurement-noise draws
    def meas_noise(run):
        from uavobs.sensing import bearing, wrap

        return wrap(run.measurements - bearing(run.positions[1:], scenario.target) - scenario.bias)

    np.testing.assert_allclose(meas_noise(a), meas_noise(b), atol=1e-12)


def test_grid_planner_run_deterministic_and_saves(tmp_path, scenario):
    planner = GridPlanner(objective="separation", n=11)
    r1 = simulate(scenario, planner, seed=1, steps=6)
    r2 = simulate(scenario, planner, seed=1, steps=6)
    np.testing.assert_array_equal(r1.positions, r2.positions)
    json_path, npz_path = r1.save(tmp_path / "run")
    r3 = Run.load(tmp_path / "run")
    for k in r1.arrays:
        np.testing.assert_array_equal(r1.arrays[k], r3.arrays[k])
    assert r3.scenario == scenario and r3.seed == 1
    assert r3.planner["planner"] == "grid"
    assert not list(tmp_path.glob("*.tmp"))
    np.load(npz_path, allow_pickle=False).close()
    df = r1.to_frame()
    assert len(df) == 6 and {"localization_error", "j_hat", "turn_rate"} <= set(df.columns)


def test_summary_itae(scenario):
    run = simulate(scenario, FixedPlanner([20.0, 0.1]), seed=0, steps=3)
    s = run.summary()
    le = run.localization_error
    assert s["itae_localization"] == pytest.approx(sum(k * 0.5 * le[k] * 0.5 for k in range(4)))
    assert s["itae_observability"] == pytest.approx(
        sum((k + 1) * 0.5 * 3.0 * 0.5 for k in range(3))
    )


def test_pareto_planner_nsga2_steps_feasible_within_bounds(scenario):
    run = simulate(scenario, ParetoPlanner("nsga2", "moo1"), seed=0, steps=5)
    assert np.all(run.controls >= scenario.xl) and np.all(run.controls <= scenario.xu)
    assert run.feasible.all()
    assert np.all(np.isfinite(run.j_hat)) and np.all(run.front_size >= 1)
    assert np.all(run.n_evals == 50 * 31)


def test_bad_inputs(scenario):
    with pytest.raises(ValueError, match="seed"):
        simulate(scenario, FixedPlanner([20, 0]), seed=-1)
    with pytest.raises(ValueError, match="steps"):
        simulate(scenario, FixedPlanner([20, 0]), seed=0, steps=0)
    with pytest.raises(TypeError, match="planner"):
        simulate(scenario, object(), seed=0)
    with pytest.raises(ValueError, match="algorithm"):
        ParetoPlanner("nope")
    with pytest.raises(ValueError, match="objective"):
        ParetoPlanner("nsga2", "moo9")
    with pytest.raises(TypeError, match="scenario"):
        simulate({}, FixedPlanner([20, 0]))


def test_paper_scenario_type():
    assert isinstance(Scenario.paper(), Scenario)


def test_run_state_reproduces_the_step_problem(scenario):
    run = simulate(scenario, GridPlanner(objective="mmd", n=9), seed=5, steps=4)
    st = run.state(2)
    plan = GridPlanner(objective="mmd", n=9).plan(st)
    np.testing.assert_array_equal(plan.control, run.controls[2])
    assert plan.j_hat == run.j_hat[2]
    with pytest.raises(ValueError, match="k: must be an integer in"):
        run.state(4)


def test_top_level_names():
    import uavobs

    assert uavobs.simulate is simulate and uavobs.Run is Run
    with pytest.raises(AttributeError):
        uavobs.nope  # noqa: B018


def test_filter_choice(scenario, tmp_path):
    ekf = simulate(scenario, FixedPlanner([20.0, 0.1]), seed=2, steps=40)
    ukf = simulate(scenario, FixedPlanner([20.0, 0.1]), seed=2, steps=40, filter="ukf")
    assert ekf.meta["filter"] == "ekf" and ukf.meta["filter"] == "ukf"
    # same trajectory and bearings (the planner ignores the estimate), different estimator
    np.testing.assert_array_equal(ekf.positions, ukf.positions)
    np.testing.assert_array_equal(ekf.measurements, ukf.measurements)
    assert not np.array_equal(ekf.estimates, ukf.estimates)
    assert np.all(np.isfinite(ukf.estimates)) and np.all(np.isfinite(ukf.nees))
    assert abs(ukf.localization_error[-1] - ekf.localization_error[-1]) < 1.0
    ukf.save(tmp_path / "u")
    assert Run.load(tmp_path / "u").meta["filter"] == "ukf"
    with pytest.raises(ValueError, match="filter: must be one of 'ekf', 'ukf', got 'kf'"):
        simulate(scenario, FixedPlanner([20.0, 0.1]), seed=2, steps=3, filter="kf")


@pytest.mark.parametrize("engine", ["pymoo", "arrays"])
def test_scenario_spiral_q_reaches_ncmowoa(scenario, engine):
    """Scenario.spiral_q (and the TOML's spiral_q) is NCMOWOA's q unless the planner's
    algorithm_kwargs set it."""
    from conftest import step_state

    state = step_state(scenario.replace(spiral_q=5.0))
    assert ParetoPlanner().options(state.scenario) == {"spiral_q": 5.0}
    assert ParetoPlanner("nsga2").options(state.scenario) == {}

    def front(planner, st):
        return planner._solve(st.problem("mmd"), st.algorithm_seed, st.scenario).F

    q5 = front(ParetoPlanner(engine=engine), state)
    q5_by_kwargs = front(
        ParetoPlanner(engine=engine, algorithm_kwargs={"spiral_q": 5.0}),
        StepState(**{**state.__dict__, "scenario": scenario}),
    )
    q1 = front(ParetoPlanner(engine=engine, algorithm_kwargs={"spiral_q": 1.0}), state)
    np.testing.assert_array_equal(q5, q5_by_kwargs)
    assert not np.array_equal(q5, q1)


def test_step_seeds_are_the_spawned_children_made_alone():
    from uavobs.simulation import step_seed, streams

    spawned = streams(11)["samples"].spawn(40)
    samples = streams(11)["samples"]
    for k in (0, 1, 17, 39):
        np.testing.assert_array_equal(
            step_seed(samples, k).generate_state(8), spawned[k].generate_state(8)
        )
    assert samples.n_children_spawned == 0


def test_a_missing_array_names_the_runs_arrays(scenario):
    run = simulate(scenario, GridPlanner(n=3), seed=0, steps=1)
    with pytest.raises(AttributeError, match=r"no array or attribute 'objectives'; arrays: time, "):
        _ = run.objectives
    assert not hasattr(run, "objectives")


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        # found by review: a TypeError at the first step ("get_algorithm() got multiple
        # values for keyword argument 'pop_size'"), and two options silently replaced by the
        # planner's own (the step's algorithm seed; the termination from n_iter)
        ({"pop_size": 10}, ValueError, r"algorithm_kwargs: pop_size is set by the planner"),
        ({"seed": 3}, ValueError, r"algorithm_kwargs: seed is set by the planner, from the step"),
        (
            {"termination": ("n_gen", 1)},
            ValueError,
            r"algorithm_kwargs: termination is set by the planner, from the planner's n_iter",
        ),
        ({1: 2}, TypeError, r"algorithm_kwargs: option names must be strings, got 1"),
    ],
)
def test_pareto_planner_refuses_options_it_sets_itself(kwargs, error, message):
    for algorithm in ("ncmowoa", "nsga2"):
        with pytest.raises(error, match=message):
            ParetoPlanner(algorithm, "moo2", algorithm_kwargs=kwargs)


def test_pareto_planner_algorithm_kwargs_must_be_a_dict():
    # was "TypeError: 'int' object is not iterable"
    with pytest.raises(TypeError, match=r"algorithm_kwargs: expected a dict of the algorithm's"):
        ParetoPlanner("nsga2", algorithm_kwargs=5)


@pytest.mark.parametrize("objective", [["mmd"], {"moo1": 1}])
def test_planners_refuse_an_objective_that_is_no_string(objective):
    # was "TypeError: unhashable type: 'list'" (resolve_objective's dict lookup)
    from uavobs.gradient import GradientPlanner

    for make in (GridPlanner, ParetoPlanner, GradientPlanner):
        kw = {"objective": objective}
        with pytest.raises(ValueError, match=r"objective: must be one of mmd, separation"):
            make(**kw)


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("feasible", "no", r"Plan.feasible must be True or False"),  # was recorded True
        ("feasible", None, r"Plan.feasible must be True or False"),  # was recorded False
        ("front_size", 2.5, r"Plan.front_size must be an integer >= 1"),  # was truncated to 2
        ("front_size", -3, r"Plan.front_size must be an integer >= 1"),  # was recorded
        ("front_size", None, r"Plan.front_size must be an integer >= 1"),  # numpy's TypeError
        ("n_evals", 1.7, r"Plan.n_evals must be an integer >= 0"),  # was truncated to 1
        ("j_hat", None, r"Plan.j_hat one number"),  # was silently NaN
        ("j_hat", "x", r"Plan.j_hat one number"),  # numpy's ValueError, naming nothing
        ("objectives", ["a", "b"], r"Plan.objectives must be 2 numbers"),
        ("info", [1], r"Plan.info must be a dict"),  # AttributeError 'list' ... 'get'
        ("info", {"solver_failures": "x"}, r"Plan.info\['solver_failures'\] must be an int"),
    ],
)
def test_a_malformed_plan_is_refused_by_field_not_recorded(scenario, field, value, match):
    class Odd(FixedPlanner):
        def plan(self, state):
            plan = super().plan(state)
            setattr(plan, field, value)
            return plan

    with pytest.raises(ValueError, match=r"planner Odd at step 0: .*" + match):
        simulate(scenario, Odd([20.0, 0.1]), seed=0, steps=2)


def test_a_plan_of_numpy_scalars_and_nan_is_recorded(scenario):
    class Numpy(FixedPlanner):
        def plan(self, state):
            plan = super().plan(state)
            plan.front_size, plan.feasible, plan.n_evals = np.int64(3), np.False_, np.int32(7)
            plan.j_hat, plan.objectives = np.float64("nan"), np.array([np.nan, np.inf])
            plan.info = {"solver_failures": np.int64(2)}
            return plan

    run = simulate(scenario, Numpy([20.0, 0.1]), seed=0, steps=2)
    assert run.front_size.tolist() == [3, 3] and run.feasible.tolist() == [False, False]
    assert run.n_evals.tolist() == [7, 7] and run.solver_failures.tolist() == [2, 2]
    assert np.all(np.isnan(run.j_hat)) and run.summary()["infeasible_steps"] == 2
