"""What a tracking researcher plugs in: own planners, pymoo Algorithm instances, decision
rules, random filter starts, sweep options, and the errors for misuse."""

import numpy as np
import pytest

from uavobs.estimation import BiasEKF
from uavobs.experiments import cells_for, load_results, make_planner, run_sweep
from uavobs.planners import GridPlanner, ParetoPlanner, Plan
from uavobs.problems import StepProblem
from uavobs.scenario import Scenario
from uavobs.simulation import Run, simulate, streams


class FixedPlanner:
    """A user's planner: always the same control, with a given J-hat."""

    def __init__(self, control, j_hat=1.0):
        self.control, self.j_hat = control, j_hat

    def plan(self, state):
        return Plan(
            control=self.control,  # as given: the loop checks it
            objectives=np.zeros(2),
            j_hat=self.j_hat,
            front_size=1,
            feasible=True,
            front_X=np.zeros((1, 2)),
            front_F=np.zeros((1, 2)),
        )

    def describe(self):
        return {"planner": "fixed"}


def simulate_state(scenario):
    """The first StepState of a run of ``scenario``."""
    return simulate(scenario, GridPlanner(n=2), seed=0, steps=1).state(0)


@pytest.fixture(scope="module")
def paper():
    return Scenario.paper()


def test_own_planner_runs_and_is_recorded(paper):
    run = simulate(paper, FixedPlanner([20.0, 0.1]), seed=0, steps=3)
    np.testing.assert_array_equal(run.controls, [[20.0, 0.1]] * 3)
    assert run.planner == {"planner": "fixed"}


@pytest.mark.parametrize(
    "control, match",
    [
        (
            [1000.0, 10.0],
            r"planner FixedPlanner at step 0: Plan.control \[1000.0, 10.0\] is "
            r"outside the bounds V in \[10, 40\] m/s",
        ),
        ([20.0, -0.5], "outside the bounds"),
        ([np.nan, 0.0], "Plan.control must be 2 finite numbers"),
        ([20.0, 0.0, 1.0], "Plan.control must be 2 finite numbers"),
        (5.0, "Plan.control must be 2 finite numbers"),
        ("fast", "Plan.control must be 2 finite numbers"),
    ],
)
def test_bad_controls_name_the_planner_and_step(paper, control, match):
    with pytest.raises(ValueError, match=match):
        simulate(paper, FixedPlanner(control), seed=0, steps=2)


def test_controls_at_the_bounds_are_accepted(paper):
    lo, hi = paper.xl, paper.xu
    for u in (lo, hi, [lo[0], hi[1]]):
        simulate(paper, FixedPlanner(u), seed=0, steps=1)


def test_a_plan_needs_the_plan_fields(paper):
    class Bad(FixedPlanner):
        def plan(self, state):
            return {"control": [20.0, 0.0]}

    with pytest.raises(TypeError, match="must return a uavobs.planners.Plan .*missing control"):
        simulate(paper, Bad([20.0, 0.0]), seed=0, steps=1)


def test_a_duck_typed_plan_is_enough(paper):
    from types import SimpleNamespace

    class Duck(FixedPlanner):
        def plan(self, state):
            return SimpleNamespace(
                control=[20.0, 0.1], objectives=[0.0, 1.0], j_hat=1.0, front_size=1, feasible=True
            )

    run = simulate(paper, Duck(None), seed=0, steps=2)
    assert np.all(run.n_evals == 0) and np.all(run.controls == [20.0, 0.1])


def test_a_planner_without_j_hat_can_be_summarised_and_saved(paper, tmp_path):
    run = simulate(paper, FixedPlanner([20.0, 0.0], j_hat=float("nan")), seed=0, steps=3)
    s = run.summary()
    assert s["itae_observability"] is None
    assert np.isfinite(s["itae_localization"])
    run.save(tmp_path / "r")
    assert Run.load(tmp_path / "r").summary()["itae_observability"] is None


def test_random_initial_estimate_is_drawn_from_truth_and_p0(paper):
    truth = np.array([*paper.target, paper.bias])
    planner = GridPlanner(n=2)
    starts = np.array(
        [
            simulate(paper, planner, seed=s, steps=1, initial_estimate="random").estimates[0]
            for s in range(300)
        ]
    )
    again = simulate(paper, planner, seed=7, steps=1, initial_estimate="random")
    np.testing.assert_array_equal(again.estimates[0], starts[7])
    assert again.meta["initial_estimate"] == "random"
    z = (starts - truth) / np.sqrt(np.diag(paper.P0))
    # standard normal per component: mean within 4 standard errors, variance near 1
    assert np.all(np.abs(z.mean(axis=0)) < 4 / np.sqrt(len(z)))
    assert np.all(np.abs(z.var(axis=0) - 1) < 0.25)
    fixed = simulate(paper, planner, seed=7, steps=1)
    np.testing.assert_array_equal(fixed.estimates[0], paper.estimate_start)
    assert fixed.meta["initial_estimate"] == "scenario"
    with pytest.raises(ValueError, match="initial_estimate: must be one of"):
        simulate(paper, planner, seed=0, steps=1, initial_estimate="truth")


def test_the_fifth_stream_leaves_the_first_four_as_they_were():
    st = streams(11)
    old = np.random.SeedSequence(11).spawn(4)
    for name, ss in zip(("process", "measurement", "samples", "algorithm"), old, strict=True):
        assert st[name].generate_state(4).tolist() == ss.generate_state(4).tolist()


def test_frame_has_innovations_and_standard_deviations(paper):
    pytest.importorskip("pandas")
    run = simulate(paper, GridPlanner(n=5), seed=0, steps=4)
    df = run.to_frame()
    np.testing.assert_array_equal(df["innovation"], run.innovations)
    np.testing.assert_allclose(df["sigma_x"] ** 2, run.covariances[1:, 0, 0])
    np.testing.assert_allclose(df["sigma_bias"] ** 2, run.covariances[1:, 2, 2])


def test_pareto_planner_takes_a_pymoo_algorithm_instance(paper):
    from pymoo.algorithms.moo.sms import SMSEMOA

    def run():
        planner = ParetoPlanner(SMSEMOA(pop_size=12), "moo1", n_iter=5)
        return simulate(paper, planner, seed=2, steps=2)

    a, b = run(), run()
    np.testing.assert_array_equal(a.controls, b.controls)
    assert np.all(a.n_evals == 12 * 6)
    assert a.planner["algorithm"] == "SMSEMOA"
    assert a.planner["algorithm_class"] == "pymoo.algorithms.moo.sms.SMSEMOA"
    assert a.planner["pop_size"] == 12
    with pytest.raises(ValueError, match="set them on the Algorithm instance SMSEMOA"):
        ParetoPlanner(SMSEMOA(), pop_size=20)
    with pytest.raises(ValueError, match="engine: 'arrays' runs only"):
        ParetoPlanner(SMSEMOA(), engine="arrays")
    used = SMSEMOA(pop_size=12)
    used.setup(ParetoPlanner().problem(simulate_state(paper)), termination=("n_gen", 2))
    with pytest.raises(ValueError, match="already set up for a problem; pass a fresh one"):
        ParetoPlanner(used)


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"pop_size": 0}, ValueError, "pop_size: must be an integer >= 4"),
        ({"n_iter": 0}, ValueError, "n_iter: must be an integer >= 1"),
        ({"n_iter": -1}, ValueError, "n_iter: must be an integer >= 1"),
        ({"decision": "topsis"}, TypeError, "decision: expected a pymoo DecisionMaking"),
        ({"algorithm": 3}, ValueError, "algorithm: must be one of .* or a pymoo Algorithm"),
    ],
)
def test_pareto_planner_rejects_bad_settings_by_name(kwargs, error, match):
    with pytest.raises(error, match=match):
        ParetoPlanner(**kwargs)


def test_grid_planner_rejects_a_decision_without_do():
    with pytest.raises(TypeError, match="decision: expected a pymoo DecisionMaking"):
        GridPlanner(decision=lambda F: 0)


class _Answer:
    """A decision rule whose do(F) returns ``answer(F)``."""

    def __init__(self, answer):
        self.answer = answer

    def do(self, F):
        return self.answer(F)


@pytest.mark.parametrize(
    "answer, match",
    [
        (lambda F: None, r"picked nothing \(None\) on a front of 6 points"),
        (lambda F: np.array([], dtype=int), "picked nothing"),
        (lambda F: -1, r"must return an integer index in \[0, 5\]"),
        (lambda F: len(F), r"must return an integer index in \[0, 5\]"),
        (lambda F: 1.7, "must return an integer index"),
        (lambda F: np.arange(len(F)) == len(F) - 1, "must return an integer index"),
    ],
)
def test_a_decision_rule_must_pick_one_point_of_the_front(paper, answer, match):
    # a negative index, a float and a boolean mask had picked a point silently (a mask of
    # the last point picked the first), None and len(F) failed with no word of the rule
    planner = GridPlanner(n=11, decision=_Answer(answer))
    with pytest.raises(ValueError, match=r"decision: _Answer\.do\(F\) " + match):
        simulate(paper, planner, seed=0, steps=1)


def test_a_decision_rule_may_answer_with_an_integer_array(paper):
    last = simulate(
        paper, GridPlanner(n=11, decision=_Answer(lambda F: len(F) - 1)), seed=0, steps=1
    )
    arr = simulate(
        paper,
        GridPlanner(n=11, decision=_Answer(lambda F: np.array([len(F) - 1, 0]))),
        seed=0,
        steps=1,
    )
    np.testing.assert_array_equal(last.controls, arr.controls)


@pytest.mark.parametrize(
    "description, match",
    [
        ("a planner", r"describe\(\) must return a dict with string keys"),
        ({"planner": "p", 1: "x"}, r"describe\(\) must return a dict with string keys"),
        ({"planner": "p", "s": {1, 2}}, r"describe\(\) is not JSON-able"),
    ],
)
def test_a_planner_description_must_be_a_savable_record(paper, tmp_path, description, match):
    # a str had been recorded, saved, and then refused by Run.load (a sweep recomputed the
    # cell on every run and load_results said to run the sweep); the others failed in save
    class Described(FixedPlanner):
        def describe(self):
            return description

    with pytest.raises(TypeError, match="planner Described: " + match):
        simulate(paper, Described([20.0, 0.0]), seed=0, steps=1)


def test_a_description_of_what_the_first_plan_sets_up_is_taken_after_the_run(paper):
    # review of bef7184: describe() was called before the first step, so a planner that
    # records what its first plan sets up (it ran before the check) failed at once
    class Lazy(FixedPlanner):
        def plan(self, state):
            self.solver = "built at the first plan"
            return super().plan(state)

        def describe(self):
            return {"planner": "lazy", "solver": self.solver}

    run = simulate(paper, Lazy([20.0, 0.0]), seed=0, steps=1)
    assert run.planner == {"planner": "lazy", "solver": "built at the first plan"}

    class Broken(FixedPlanner):
        def describe(self):
            return self.missing  # never describable: the error after the run, as before

    with pytest.raises(AttributeError, match="missing"):
        simulate(paper, Broken([20.0, 0.0]), seed=0, steps=1)


def test_pareto_planner_reads_a_registry_name_as_get_algorithm_does(paper):
    # get_algorithm and the CLI took "NSGA2", the planner (and so a sweep spec) refused it
    planner = ParetoPlanner("NCMOWOA", pop_size=8, n_iter=2)
    assert planner.algorithm == "ncmowoa" and planner.describe()["algorithm"] == "ncmowoa"
    a = simulate(paper, planner, seed=0, steps=2)
    b = simulate(paper, ParetoPlanner("ncmowoa", pop_size=8, n_iter=2), seed=0, steps=2)
    np.testing.assert_array_equal(a.controls, b.controls)


def test_the_record_keeps_the_decision_rules_settings(paper):
    from pymoo.mcdm.pseudo_weights import PseudoWeights

    planner = GridPlanner(n=5, decision=PseudoWeights(np.array([0.3, 0.7])))
    d = simulate(paper, planner, seed=0, steps=1).planner
    assert d["decision"] == "PseudoWeights"
    assert d["decision_settings"]["weights"] == [0.3, 0.7]


def test_sweep_specs_are_checked_before_any_run(paper):
    scenarios = {"paper": paper}
    with pytest.raises(ValueError, match="planner 'p': planner spec: 'nn' not an option"):
        cells_for(scenarios, {"p": {"kind": "grid", "nn": 3}}, [0])
    with pytest.raises(
        ValueError, match="planner 'p': filter: must be one of 'ekf', 'ukf', got 'kf'"
    ):
        cells_for(scenarios, {"p": {"kind": "grid", "filter": "kf"}}, [0])
    with pytest.raises(ValueError, match="planner 'p': initial_estimate: must be one of"):
        cells_for(scenarios, {"p": {"kind": "grid", "initial_estimate": "x"}}, [0])


def test_sweeps_run_the_ukf_from_random_starts(paper, tmp_path):
    spec = {"kind": "grid", "n": 5, "filter": "ukf", "initial_estimate": "random"}
    cells = cells_for({"paper": paper}, {"ukf": spec, "ekf": {"kind": "grid", "n": 5}}, [0], 2)
    run_sweep(cells, tmp_path)
    runs = load_results(cells, tmp_path)
    ukf, ekf = runs["paper__ukf__seed0__steps2"], runs["paper__ekf__seed0__steps2"]
    assert (ukf.meta["filter"], ukf.meta["initial_estimate"]) == ("ukf", "random")
    assert (ekf.meta["filter"], ekf.meta["initial_estimate"]) == ("ekf", "scenario")
    same = simulate(
        paper, GridPlanner(n=5), seed=0, steps=2, filter="ukf", initial_estimate="random"
    )
    np.testing.assert_array_equal(ukf.estimates, same.estimates)


def test_step_problem_takes_model_names_and_names_bad_fields(paper):
    args = dict(position=[0.0, 0.0], heading=0.0, target_estimate=[300.0, 300.0])
    assert StepProblem(paper, objective="moo2", **args).objective == "separation"
    with pytest.raises(ValueError, match="target_estimate: expected 2 finite numbers"):
        StepProblem(paper, **{**args, "target_estimate": 5.0})
    with pytest.raises(ValueError, match="heading: must be one finite number"):
        StepProblem(paper, **{**args, "heading": None})
    with pytest.raises(ValueError, match="heading: must be one finite number"):
        StepProblem(paper, **{**args, "heading": [0.1, 0.2]})
    # a 0-d array is one number
    assert StepProblem(paper, **{**args, "heading": np.array(0.3)}).heading == 0.3


def test_filter_names_a_bad_state_size():
    with pytest.raises(ValueError, match=r"BiasEKF: x must be the 3 numbers"):
        BiasEKF(x=[0.0, 0.0], P=np.eye(3), R=1e-4)
    with pytest.raises(ValueError, match=r"BiasEKF: P must be a 3x3 covariance"):
        BiasEKF(x=[0.0, 0.0, 0.0], P=np.eye(2), R=1e-4)


def test_numpy_integer_population_on_both_engines(paper):
    runs = [
        simulate(paper, ParetoPlanner(pop_size=np.int64(12), n_iter=3, engine=e), seed=0, steps=2)
        for e in ("arrays", "pymoo")
    ]
    np.testing.assert_array_equal(runs[0].controls, runs[1].controls)
    assert np.all(runs[0].n_evals == 12 * 4)


def test_an_instance_keeps_its_own_termination_and_shares_its_callback(paper):
    from pymoo.core.callback import Callback

    from uavobs.algorithms import NCMOWOA

    class Count(Callback):
        def __init__(self):
            super().__init__()
            self.calls = 0

        def notify(self, algorithm):
            self.calls += 1

    cb = Count()
    planner = ParetoPlanner(NCMOWOA(pop_size=12, n_iter=5, callback=cb), "mmd")
    run = simulate(paper, planner, seed=0, steps=2)
    assert np.all(run.n_evals == 12 * 6)  # its n_iter = 5, not the scenario's 30
    assert cb.calls == 2 * 6  # the user's callback saw both steps' generations
    assert run.planner["algorithm_settings"]["n_iter_requested"] == 5
    with pytest.raises(ValueError, match="n_iter: the NCMOWOA instance has its own termination"):
        ParetoPlanner(NCMOWOA(pop_size=12, n_iter=5), n_iter=3)


def test_sweep_fingerprints_tell_instances_and_decision_weights_apart(paper):
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.mcdm.pseudo_weights import PseudoWeights

    def fingerprint(spec):
        return cells_for({"paper": paper}, {"p": spec}, [0], steps=1)[0].fingerprint

    a = fingerprint({"algorithm": NSGA2(pop_size=8), "n_iter": 2})
    assert a == fingerprint({"algorithm": NSGA2(pop_size=8), "n_iter": 2})
    assert a != fingerprint({"algorithm": NSGA2(pop_size=40), "n_iter": 2})
    w = fingerprint({"kind": "grid", "decision": PseudoWeights(np.array([0.3, 0.7]))})
    assert w != fingerprint({"kind": "grid", "decision": PseudoWeights(np.array([0.7, 0.3]))})


def test_a_decision_rule_with_slots_is_recorded(paper):
    class Slotted:
        __slots__ = ("k",)

        def __init__(self):
            self.k = 0

        def do(self, F, **kwargs):
            return self.k

    run = simulate(paper, GridPlanner(n=5, decision=Slotted()), seed=0, steps=1)
    assert run.planner["decision"] == "Slotted"
    assert run.planner["decision_settings"] == {"k": 0}


def test_cli_main_leaves_a_drawing_callers_backend():
    import matplotlib
    import matplotlib.pyplot as plt  # a caller that has drawn

    from uavobs import cli

    # a backend other than Agg: on a headless machine pyplot picks Agg itself, the backend
    # the CLI sets, and the check passed whether or not the CLI kept the caller's
    before = matplotlib.get_backend()
    plt.switch_backend("svg")
    try:
        assert cli.main(["simulate", "--filter", "bogus"]) == 2
        assert matplotlib.get_backend() == "svg"
    finally:
        plt.switch_backend(before)


class KeywordPlanner(FixedPlanner):
    """A user's planner whose constructor takes keywords only through ``**options``."""

    def __init__(self, **options):
        super().__init__(options.get("control", [15.0, 0.0]))
        self.options = options

    def describe(self):
        return {"planner": "keyword", **self.options}


def test_sweeps_run_a_users_planner_class(paper, tmp_path):
    specs = {
        "fixed_cls": {"kind": FixedPlanner, "control": [20.0, 0.1]},
        "fixed_path": {"kind": "test_user_extensions:FixedPlanner", "control": [25.0, -0.1]},
        "kw": {"kind": KeywordPlanner, "control": [30.0, 0.0], "note": "anything"},
    }
    cells = cells_for({"paper": paper}, specs, [0, 1], steps=3)
    run_sweep(cells, tmp_path, jobs=2)  # the class travels to the workers
    runs = load_results(cells, tmp_path)
    want = {"fixed_cls": [20.0, 0.1], "fixed_path": [25.0, -0.1], "kw": [30.0, 0.0]}
    for cell in cells:
        run = runs[cell.key]
        np.testing.assert_array_equal(run.controls, [want[cell.planner_name]] * 3)
        direct = simulate(paper, make_planner(dict(cell.planner)), seed=cell.seed, steps=3)
        np.testing.assert_array_equal(run.positions, direct.positions)
        np.testing.assert_array_equal(run.estimates, direct.estimates)
    assert runs[cells[-1].key].planner == {
        "planner": "keyword",
        "control": [30.0, 0.0],
        "note": "anything",
    }
    # the class enters the fingerprint by its qualified name: another class, another cell
    other = cells_for(
        {"paper": paper},
        {"fixed_cls": {"kind": KeywordPlanner, "control": [20.0, 0.1]}},
        [0],
        steps=3,
    )
    assert other[0].key == cells[0].key and other[0].fingerprint != cells[0].fingerprint
    with pytest.raises(ValueError, match="computed for another scenario, planner"):
        run_sweep(other, tmp_path)


@pytest.mark.parametrize(
    "kind, match",
    [
        ("no_such_module_xyz:Planner", r"planner kind: cannot import 'no_such_module_xyz:Planner'"),
        ("test_user_extensions:NoSuchPlanner", "planner kind: cannot import"),
        ("test_user_extensions:simulate_state", "is not a class"),
        (Plan, r"Plan has no plan or describe method"),
        ("grid planner", "must be pareto, grid, gradient, a planner class or 'module:Class'"),
    ],
)
def test_sweep_planner_kinds_are_checked(paper, kind, match):
    with pytest.raises(ValueError, match=match):
        cells_for({"paper": paper}, {"mine": {"kind": kind}}, [0])


def test_sweep_checks_a_users_planner_options(paper):
    with pytest.raises(
        ValueError,
        match=r"planner 'mine': planner spec: 'colour' not an option "
        r"of the FixedPlanner planner; options: control, ",
    ):
        cells_for({"paper": paper}, {"mine": {"kind": FixedPlanner, "colour": 1}}, [0])


def test_a_describe_that_always_raises_fails_at_the_first_step_not_after_the_run(paper):
    # review of c1d236a: a describe() that raised before the first plan was retried only
    # after the whole run, so one that can never describe (a bug) cost every step of the
    # run (a sweep cell's minutes) before its error, which did not say it was describe()'s
    plans = []

    class Broken(FixedPlanner):
        def plan(self, state):
            plans.append(state.k)
            return super().plan(state)

        def describe(self):
            return self.missing

    with pytest.raises(AttributeError, match="missing") as info:
        simulate(paper, Broken([20.0, 0.0]), seed=0, steps=20)
    assert plans == [0]
    assert any("Broken: describe() raised before the first plan" in n for n in info.value.__notes__)
