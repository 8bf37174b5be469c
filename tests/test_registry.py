import sys

import numpy as np
import pytest
from pymoo.optimize import minimize

from uavobs.algorithms import ALGORITHMS, PAPER_ALGORITHMS, default_termination, get_algorithm
from uavobs.algorithms.registry import plugin_source
from uavobs.problems import StepProblem

# the built-in names: ALGORITHMS also holds the plugins installed where the tests run (the
# README's own example, say), which these tests neither know nor should fail on; the tests'
# own plugin is named selftest_algo, not the README's myalgo, so that the two do not collide
BUILT_IN = tuple(a for a in ALGORITHMS if plugin_source(a) is None)


def test_registry_names():
    assert set(BUILT_IN) == {"ncmowoa", "mopso", "nsga2", "moedo", "nsga3", "mopso_cd"}
    assert PAPER_ALGORITHMS == ("ncmowoa", "mopso", "nsga2", "moedo", "nsga3")
    assert default_termination() == ("n_gen", 31)


def test_paper_settings():
    nsga2 = get_algorithm("nsga2")
    assert nsga2.pop_size == 50
    assert nsga2.mating.crossover.prob.value == pytest.approx(0.9)
    assert nsga2.mating.mutation.prob_var.value == pytest.approx(0.1)
    nsga3 = get_algorithm("nsga3")
    assert len(nsga3.ref_dirs) == 50
    mopso = get_algorithm("mopso")
    assert (mopso.w, mopso.c1, mopso.c2) == (0.45, 1.2, 1.2)
    assert get_algorithm("ncmowoa", pop_size=20).pop_size == 20


def test_bad_names():
    with pytest.raises(ValueError, match="algorithm: must be one of"):
        get_algorithm("woa")
    with pytest.raises(ValueError, match="pop_size"):
        get_algorithm("nsga2", pop_size=1)


@pytest.mark.parametrize("name", sorted(BUILT_IN))
def test_a_termination_override_is_kept(name):
    # pymoo's NSGA2 constructor (so NSGA3 and MOPSO_CD too) replaces a termination given to
    # it by its default; the registry keeps the user's (it once ran nsga2 for 1000
    # generations here)
    from pymoo.problems import get_problem

    problem = get_problem("zdt1", n_var=4)
    res = minimize(problem, get_algorithm(name, pop_size=12, termination=("n_gen", 4)), seed=1)
    assert res.algorithm.n_gen - 1 == 4
    # the same run as the termination given to minimize
    same = minimize(problem, get_algorithm(name, pop_size=12), ("n_gen", 4), seed=1)
    assert res.algorithm.evaluator.n_eval == same.algorithm.evaluator.n_eval
    np.testing.assert_array_equal(res.F, same.F)


@pytest.mark.parametrize("name", sorted(BUILT_IN))
def test_the_default_termination_is_the_papers_30_iterations(name):
    # the "30 generations by default": minimize without a termination runs Tp = 30
    from pymoo.problems import get_problem

    problem = get_problem("zdt1", n_var=4)
    res = minimize(problem, get_algorithm(name), seed=1)
    assert res.algorithm.n_gen - 1 == 31  # pymoo's counter: the initial population + 30
    # 50 per generation; pymoo's MOPSO_CD evaluates twice the population in its first
    assert res.algorithm.evaluator.n_eval == (1600 if name == "mopso_cd" else 1550)
    same = minimize(problem, get_algorithm(name), default_termination(), seed=1)
    np.testing.assert_array_equal(res.F, same.F)
    if name == "nsga2":  # termination=None: pymoo's own default, a convergence test
        run = minimize(problem, get_algorithm(name, termination=None), seed=1)
        assert type(run.algorithm.termination).__name__ == "DefaultMultiObjectiveTermination"
    elif name == "ncmowoa":
        with pytest.raises(ValueError, match="does not give one"):
            minimize(problem, get_algorithm(name, termination=None), seed=1)


@pytest.mark.parametrize(
    "name, key, value",
    [(n, "eliminate_duplicates", "false") for n in ("nsga2", "nsga3", "ncmowoa")]
    + [(n, "verbose", 1) for n in ("nsga2", "nsga3", "mopso_cd", "ncmowoa")],
)
def test_boolean_options_of_pymoo_algorithms_are_checked_too(name, key, value):
    # (MOPSO_CD takes no eliminate_duplicates)
    with pytest.raises(ValueError, match=f"{key}: must be true or false"):
        get_algorithm(name, **{key: value})


def test_nsga3_with_fewer_directions_than_objectives_is_a_clear_error():
    from pymoo.problems import get_problem

    problem = get_problem("dtlz2", n_var=9, n_obj=5)
    with pytest.raises(ValueError, match=r"n_ref_dirs: .* objectives \(5\), got 4"):
        minimize(problem, get_algorithm("nsga3", pop_size=4), ("n_gen", 2), seed=1)
    res = minimize(problem, get_algorithm("nsga3", pop_size=5), ("n_gen", 2), seed=1)
    assert res.F.shape[1] == 5


@pytest.mark.parametrize("name", sorted(BUILT_IN))
@pytest.mark.parametrize("objective", ["mmd", "separation"])
def test_every_algorithm_solves_a_step_problem(scenario, name, objective):
    pr = StepProblem(
        scenario,
        np.array([150.0, 120.0]),
        0.6,
        np.array([280.0, 280.0]),
        objective=objective,
        seed=4,
    )
    res = minimize(pr, get_algorithm(name), default_termination(), seed=2)
    assert res.X is not None and len(res.X) >= 1
    X = np.atleast_2d(res.X)
    assert np.all(X >= pr.xl - 1e-12) and np.all(X <= pr.xu + 1e-12)
    G = np.atleast_2d(res.G)
    if name != "mopso_cd":  # pymoo's MOPSO-CD ignores constraints (kept for reference only)
        assert np.all(G <= 0), f"{name} returned infeasible controls"
    F = np.atleast_2d(res.F)
    assert np.all(np.isfinite(F))
    # the returned F is the problem's own evaluation of the returned X
    np.testing.assert_allclose(F, pr.evaluate(X, return_values_of=["F"]), rtol=1e-12)


@pytest.mark.parametrize("name", sorted(BUILT_IN))
def test_every_algorithm_through_the_planner_gives_a_feasible_control(scenario, name):
    from conftest import step_state

    from uavobs.planners import ParetoPlanner

    state = step_state(scenario)
    plan = ParetoPlanner(name, "moo1").plan(state)
    pr = state.problem("mmd")
    G = pr.evaluate(plan.control[None, :], return_values_of=["G"])
    assert plan.feasible and G[0, 0] <= 0
    assert np.all(plan.control >= pr.xl) and np.all(plan.control <= pr.xu)
    assert plan.n_evals == 50 * 31 or name == "mopso_cd"


def test_iterations_from_termination_shared_rule():
    from pymoo.core.termination import TerminateIfAll, TerminateIfAny
    from pymoo.termination.default import DefaultMultiObjectiveTermination
    from pymoo.termination.max_eval import MaximumFunctionCallTermination as E
    from pymoo.termination.max_gen import MaximumGenerationTermination as G

    from uavobs.algorithms._termination import iterations_from_termination as it

    assert it(G(31), 50) == 30
    assert it(E(25000), 100) == 249 and it(E(1001), 100) == 10
    assert it(TerminateIfAny(G(40), E(1000)), 100) == 9
    assert it(TerminateIfAll(G(40), E(1000)), 100) == 39
    # a member without a count (a time limit) leaves an "all" horizon unknown, not that of
    # the counted members; "any" still stops by the counted ones
    from pymoo.termination.max_time import TimeBasedTermination as T

    assert it(TerminateIfAll(G(5), T(0.5)), 50) is None
    assert it(TerminateIfAny(G(5), T(0.5)), 50) == 4
    assert it(DefaultMultiObjectiveTermination(), 50) is None
    assert it(None, 50) is None


def test_evaluation_budget_horizon_with_uneven_batches():
    """("n_eval", E) gives the exact number of iterations run, also when the initial
    sampling has another size than pop_size (uneven batches); even batches keep the rule."""
    from pymoo.termination.max_eval import MaximumFunctionCallTermination as E

    from uavobs.algorithms._termination import iterations_from_termination as it

    # (iterations done, evaluations done, next batch, later batches, doubling)
    assert it(E(2010), 50, (0, 50, 50, 50, False)) == it(E(2010), 50) == 40
    assert it(E(2010), 50, (0, 50, 50, 50, True)) == 40
    assert it(E(2010), 50, (0, 80, 80, 50, False)) == 38  # 80 + 80 + 37 * 50 >= 2010
    assert it(E(2010), 50, (0, 80, 80, 50, True)) == 38
    assert it(E(2010), 50, (0, 30, 30, 30, False)) == 66  # a swarm of 30 stays 30
    # a population of 3 that doubles: 3 + 3 + 6 + 12 + 24 + 48 = 96, then 50 per iteration
    assert it(E(2010), 50, (0, 3, 3, 50, True)) == 5 + 39
    assert it(E(2010), 50, (7, 2010, 50, 50, False)) == 7  # the budget is spent


@pytest.mark.parametrize(
    "name, overrides",
    [
        ("ncmowoa", {}),
        ("moedo", {}),
        ("moedo", {"variant": "matlab"}),
        ("mopso", {}),
    ],
)
@pytest.mark.parametrize("n_init", [3, 5, 12, 33])
@pytest.mark.parametrize("budget", [500, 517])
def test_schedule_ends_with_the_budget_after_an_uneven_start(name, overrides, n_init, budget):
    from pymoo.core.callback import Callback
    from pymoo.problems import get_problem

    class Horizons(Callback):
        def __init__(self):
            super().__init__()
            self.seen = []

        def notify(self, algorithm):
            if algorithm.n_iter >= 2:  # after each iteration (generation 1 is the start)
                self.seen.append(algorithm.max_iter)

    sampling = np.random.default_rng(0).random((n_init, 4))
    algorithm = get_algorithm(name, pop_size=20, sampling=sampling, **overrides)
    cb = Horizons()
    res = minimize(get_problem("zdt1", n_var=4), algorithm, ("n_eval", budget), seed=1, callback=cb)
    # the horizon every schedule used is the number of iterations that ran
    assert cb.seen and set(cb.seen) == {len(cb.seen)}
    if name == "ncmowoa":
        from uavobs.algorithms.ncmowoa import a_schedule

        assert res.algorithm.a == pytest.approx(a_schedule(len(cb.seen) - 1, len(cb.seen)))


@pytest.mark.parametrize("name", ["ncmowoa", "mopso", "moedo"])
def test_ask_and_tell_with_own_evaluator_keeps_the_even_batch_horizon(name):
    """An Evaluator of the caller's counts nothing on the algorithm's: Tp stays
    ceil(E / pop_size) - 1, as before the exact rule."""
    from pymoo.core.evaluator import Evaluator
    from pymoo.problems import get_problem

    problem = get_problem("zdt1", n_var=4)
    algorithm = get_algorithm(name, pop_size=20)
    algorithm.setup(problem, termination=("n_eval", 200), seed=1)
    evaluator, seen = Evaluator(), []
    for _ in range(9):
        pop = algorithm.ask()
        evaluator.eval(problem, pop)
        algorithm.tell(infills=pop)
        seen.append(algorithm.max_iter)
    assert set(seen) == {9}


def test_mopso_cd_is_reproducible_from_its_seed():
    from pymoo.problems import get_problem

    runs = [
        minimize(
            get_problem("zdt1"), get_algorithm("mopso_cd", pop_size=100), ("n_eval", 6000), seed=3
        ).F
        for _ in range(2)
    ]
    np.testing.assert_array_equal(runs[0], runs[1])
    assert len(runs[0]) > 100


# --- algorithm plugins (entry-point group uavobs.algorithms) ---------------------------

_PLUGIN_MODULE = '''
from pymoo.algorithms.moo.nsga2 import NSGA2

BUILT = []


def build(pop_size, tag="none", **kw):
    """A plugin's builder: its own option (tag) and its class's (NSGA2's)."""
    BUILT.append(tag)
    algo = NSGA2(pop_size=pop_size, **kw)
    algo.plugin_tag = tag
    return algo


def not_an_algorithm(pop_size, **kw):
    return "an algorithm"


def build_strict(pop_size, tag="none"):
    """A builder that takes its own option only (no **kw)."""
    BUILT.append(tag)
    return NSGA2(pop_size=pop_size)


def build_fails(pop_size, **kw):
    """A builder whose own code fails on an option it does not know."""
    if "bad" in kw:
        raise KeyError("bad")
    return NSGA2(pop_size=pop_size, **kw)


def build_class_per_call(pop_size, **kw):
    return type("PerCall", (NSGA2,), {})(pop_size=pop_size, **kw)


def build_needs(pop_size, *, level, **kw):
    """A builder with an option of its own that has no default."""
    algo = NSGA2(pop_size=pop_size, **kw)
    algo.plugin_level = level
    return algo
'''


def _plugin_dist(root, entries, name="uavobs_testplugin", version="1.2"):
    """A distribution on ``root`` (a folder for sys.path) declaring ``entries``."""
    root.mkdir(parents=True, exist_ok=True)
    (root / f"{name}.py").write_text(_PLUGIN_MODULE, encoding="utf-8")
    info = root / f"{name}-{version}.dist-info"
    info.mkdir()
    dist = name.replace("_", "-")
    (info / "METADATA").write_text(
        f"Metadata-Version: 2.1\nName: {dist}\nVersion: {version}\n", encoding="utf-8"
    )
    lines = "".join(f"{k} = {v}\n" for k, v in entries.items())
    (info / "entry_points.txt").write_text(f"[uavobs.algorithms]\n{lines}", encoding="utf-8")
    return root


@pytest.fixture
def plugins(tmp_path, monkeypatch):
    """Add a test distribution's plugins to the registry; the registry as it was after."""
    import importlib

    from uavobs.algorithms import registry

    saved, saved_plugins = dict(registry.ALGORITHMS), dict(registry._PLUGINS)

    def add(entries, name="uavobs_testplugin", site="site"):
        monkeypatch.syspath_prepend(str(_plugin_dist(tmp_path / site, entries, name)))
        importlib.invalidate_caches()
        return registry._add_plugins()

    yield add
    registry.ALGORITHMS.clear()
    registry.ALGORITHMS.update(saved)
    registry._PLUGINS.clear()
    registry._PLUGINS.update(saved_plugins)
    registry._parameters.cache_clear()
    sys.modules.pop("uavobs_testplugin", None)
    sys.modules.pop("uavobs_otherplugin", None)


def test_an_installed_plugin_is_a_registry_name_with_its_own_options(plugins):
    from uavobs.algorithms.registry import plugin_source

    assert plugins({"selftest_algo": "uavobs_testplugin:build"}) == ["selftest_algo"]
    assert list(ALGORITHMS)[-1] == "selftest_algo"
    algo = get_algorithm("SelfTest_Algo", pop_size=12, tag="t1", eliminate_duplicates=False)
    assert type(algo).__name__ == "NSGA2" and algo.pop_size == 12
    assert algo.plugin_tag == "t1" and algo.termination == default_termination()
    with pytest.raises(ValueError, match="selftest_algo: unknown option.*tagg"):
        get_algorithm("selftest_algo", tagg="t1")
    assert plugin_source("selftest_algo") == {
        "entry_point": "uavobs_testplugin:build",
        "distribution": "uavobs-testplugin",
        "version": "1.2",
    }
    assert plugin_source("nsga2") is None


def test_a_plugin_runs_the_closed_loop_and_is_recorded(plugins, scenario):
    from uavobs.planners import ParetoPlanner
    from uavobs.simulation import simulate

    plugins({"selftest_algo": "uavobs_testplugin:build"})
    run = simulate(scenario, ParetoPlanner("selftest_algo", pop_size=8, n_iter=2), seed=0, steps=2)
    assert run.planner["algorithm"] == "selftest_algo"
    assert run.planner["algorithm_plugin"]["distribution"] == "uavobs-testplugin"
    assert "algorithm_plugin" not in ParetoPlanner("nsga2").describe()


def test_a_taken_or_malformed_plugin_name_is_left_out_with_a_warning(plugins):
    entries = {
        "nsga2": "uavobs_testplugin:build",
        "grid": "uavobs_testplugin:build",
        "My-Algo": "uavobs_testplugin:build",
        "ok_one": "uavobs_testplugin:build",
    }
    with pytest.warns(RuntimeWarning) as record:
        assert plugins(entries) == ["ok_one"]
    said = sorted(str(w.message) for w in record)
    assert len(said) == 3
    assert "'My-Algo'" in said[0] and "not a lower-case identifier" in said[0]
    assert "'grid'" in said[1] and "built-in name" in said[1]
    assert "'nsga2'" in said[2] and "built-in name" in said[2]
    assert ALGORITHMS["nsga2"].__module__ == "uavobs.algorithms.registry"


def test_the_cli_planner_names_are_taken(plugins):
    # found by review: "sqp" became a CLI planner name (--algorithm sqp) and was reserved,
    # but no test said so; a plugin of that name would shadow or be shadowed by it
    with pytest.warns(RuntimeWarning) as record:
        assert plugins({n: "uavobs_testplugin:build" for n in ("grid", "ipopt", "sqp")}) == []
    said = sorted(str(w.message) for w in record)
    assert len(said) == 3
    for name, msg in zip(("grid", "ipopt", "sqp"), said, strict=True):
        assert f"'{name}'" in msg and "built-in name" in msg
    assert "sqp" not in ALGORITHMS


def test_a_plugin_that_does_not_load_or_build_says_which(plugins):
    plugins(
        {"gone": "uavobs_no_such_module:build", "notalgo": "uavobs_testplugin:not_an_algorithm"}
    )
    with pytest.raises(ImportError, match=r"algorithm 'gone': cannot load its plugin 'uavobs_no"):
        get_algorithm("gone")
    with pytest.raises(TypeError, match="algorithm 'notalgo': .* returned a str, not a pymoo"):
        get_algorithm("notalgo")


def _simulate_with_plugin(tmp_path, site):
    """``uavobs simulate --algorithm selftest_algo`` (2 steps) in a fresh process with ``site`` on
    its path; the run's .json record and the environment it ran in."""
    import json
    import os
    import subprocess
    from pathlib import Path

    env = dict(os.environ)
    root = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([str(site), root, env.get("PYTHONPATH", "")])
    out = tmp_path / "cli"
    cmd = [sys.executable, "-m", "uavobs", "simulate", "--algorithm", "selftest_algo"]
    cmd += ["--steps", "2", "--out", str(out), "--quiet"]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads((out / "run_moo1_selftest_algo_seed0.json").read_text(encoding="utf-8")), env


def test_a_plugin_reaches_the_cli_and_a_sweeps_workers(tmp_path, scenario):
    # a fresh process finds it by itself: the command line and loky's workers
    import subprocess

    site = _plugin_dist(tmp_path / "site", {"selftest_algo": "uavobs_testplugin:build"})
    record, env = _simulate_with_plugin(tmp_path, site)
    assert record["planner"]["algorithm_plugin"]["version"] == "1.2"
    sweep = f"""
from uavobs import Scenario
from uavobs.experiments import cells_for, load_results, run_sweep
spec = {{"kind": "pareto", "algorithm": "selftest_algo", "pop_size": 8, "n_iter": 2,
         "algorithm_kwargs": {{"tag": "swept"}}}}
cells = cells_for({{"s": Scenario.paper()}}, {{"p": spec}}, seeds=[0, 1], steps=2)
run_sweep(cells, {str(tmp_path / "sweep")!r}, jobs=2)
runs = load_results(cells, {str(tmp_path / "sweep")!r})
print(sorted(r.planner["algorithm_kwargs"]["tag"] for r in runs.values()))
"""
    done = subprocess.run(
        [sys.executable, "-c", sweep], env=env, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "['swept', 'swept']"


def _pip_can_build_here():
    """Why pip cannot build a setuptools project offline in this environment, or None."""
    import importlib.util
    from importlib.metadata import PackageNotFoundError, version

    if importlib.util.find_spec("pip") is None:
        return "no pip in this environment"
    try:
        release = tuple(int(p) for p in version("setuptools").split(".")[:2])
    except (PackageNotFoundError, ValueError):
        return "no setuptools release to build with"
    if release < (61, 0):
        return f"setuptools {version('setuptools')} does not read [project] tables (61+)"
    # bdist_wheel is setuptools' own from 70.1 on; before, it comes with `wheel`, whose
    # copy is deprecated (a FutureWarning in 0.48: "will be removed"): ask for the command
    # itself, not for the package
    if release < (70, 1) and not _bdist_wheel_importable():
        return f"setuptools {version('setuptools')} builds wheels only with `wheel`'s bdist_wheel"
    return None


def _bdist_wheel_importable():
    # in a fresh process: setuptools' distutils shim refuses to load after the standard
    # library's distutils (which this test process may have imported)
    import subprocess

    probe = (
        "import warnings; warnings.simplefilter('ignore'); "
        "from setuptools.dist import Distribution; "
        "Distribution().get_command_class('bdist_wheel')"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, timeout=120)
    return done.returncode == 0


def test_a_plugin_pip_installs_from_the_readmes_declaration(tmp_path):
    # the plugin tests above write the .dist-info folders by hand; here setuptools builds
    # one from the README's own TOML block and pip installs it (offline: no index, no build
    # isolation), and a fresh process finds the name, runs it and records its source
    import re
    import subprocess
    from pathlib import Path

    why = _pip_can_build_here()
    if why:
        pytest.skip(why)
    root = Path(__file__).resolve().parents[1]
    readme = (root / "README.md").read_text(encoding="utf-8")
    found = re.search(
        r'```toml\n(\[project\.entry-points\."uavobs\.algorithms"\]\n.*?)```', readme, re.S
    )
    assert found, "README: no TOML block declaring the uavobs.algorithms entry point"
    declared = found.group(1)
    assert re.search(r'^myalgo = "mypackage\.module:build"', declared, re.M), declared
    project = tmp_path / "project"
    (project / "mypackage").mkdir(parents=True)
    (project / "pyproject.toml").write_text(
        '[build-system]\nrequires = ["setuptools>=61"]\nbuild-backend = "setuptools.build_meta"\n\n'
        '[project]\nname = "uavobs-readme-plugin"\nversion = "0.3"\n\n'
        # under the tests' own name: the README's myalgo may be installed where they run
        f"{declared.replace('myalgo = ', 'selftest_algo = ', 1)}\n"
        '[tool.setuptools]\npackages = ["mypackage"]\n',
        encoding="utf-8",
    )
    (project / "mypackage" / "__init__.py").write_text("", encoding="utf-8")
    (project / "mypackage" / "module.py").write_text(_PLUGIN_MODULE, encoding="utf-8")
    site = tmp_path / "site"
    # --isolated: no pip configuration or PIP_* variable of the machine (PIP_USER=1, which
    # some CI images set, is refused with --target)
    pip = [sys.executable, "-m", "pip", "install", "--isolated", "--quiet"]
    pip += ["--disable-pip-version-check"]
    pip += ["--no-deps", "--no-index", "--no-build-isolation", "--target", str(site)]
    done = subprocess.run(
        [*pip, str(project)], capture_output=True, text=True, timeout=300, cwd=tmp_path
    )
    assert done.returncode == 0, done.stdout + done.stderr
    (info,) = site.glob("uavobs_readme_plugin-0.3.dist-info")
    assert "[uavobs.algorithms]" in (info / "entry_points.txt").read_text(encoding="utf-8")
    record, env = _simulate_with_plugin(tmp_path, site)
    assert record["planner"]["algorithm"] == "selftest_algo"
    assert record["planner"]["algorithm_plugin"] == {
        "entry_point": "mypackage.module:build",
        "distribution": "uavobs-readme-plugin",
        "version": "0.3",
    }
    probe = "from uavobs.algorithms import get_algorithm as g;"
    probe += " a = g('selftest_algo', pop_size=8, tag='t');"
    probe += " print(type(a).__name__, a.pop_size, a.plugin_tag)"
    done = subprocess.run(
        [sys.executable, "-c", probe], env=env, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["NSGA2", "8", "t"]


def test_a_name_two_plugins_declare_is_taken_by_neither(plugins, tmp_path, monkeypatch):
    # review of 9a54a10: the plugin whose entry point sorted first took the name, so that
    # installing a second distribution changed what "selftest_algo" ran (with a warning only)
    first = {"selftest_algo": "uavobs_testplugin:build", "mine": "uavobs_testplugin:build"}
    monkeypatch.syspath_prepend(str(_plugin_dist(tmp_path / "site1", first)))
    with pytest.warns(RuntimeWarning) as record:
        added = plugins(
            {"selftest_algo": "uavobs_otherplugin:build"}, "uavobs_otherplugin", "site2"
        )
    assert added == ["mine"] and "selftest_algo" not in ALGORITHMS
    said = sorted(str(w.message) for w in record)
    assert len(said) == 2 and all("'selftest_algo'" in m and "also declared" in m for m in said)
    with pytest.raises(ValueError, match="algorithm: must be one of"):
        get_algorithm("selftest_algo")


def test_a_plugin_builder_may_need_an_option_of_its_own(plugins):
    # review of 9a54a10: the options were checked on an algorithm built without any, so a
    # builder with a required option failed on every call (TypeError: missing 'level')
    plugins({"needs": "uavobs_testplugin:build_needs"})
    algo = get_algorithm("needs", pop_size=8, level=3, eliminate_duplicates=True)
    assert algo.plugin_level == 3 and algo.pop_size == 8
    assert algo.termination == default_termination()
    with pytest.raises(ValueError, match="needs: unknown option.*levle"):
        get_algorithm("needs", level=3, levle=4)
    with pytest.raises(ValueError, match="eliminate_duplicates: must be true or false"):
        get_algorithm("needs", level=3, eliminate_duplicates="yes")


def test_unreadable_entry_points_leave_the_registry_importable(tmp_path, monkeypatch):
    # review of 9a54a10: a malformed entry_points.txt of any installed distribution made
    # importing the registry (and so the CLI, the planners, a sweep's workers) fail
    import importlib

    from uavobs.algorithms import registry

    info = tmp_path / "uavobs_broken-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: uavobs-broken\nVersion: 1.0\n", encoding="utf-8"
    )
    (info / "entry_points.txt").write_text("[console_scripts]\nno equals sign\n", "utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.invalidate_caches()
    saved = dict(registry.ALGORITHMS)
    with pytest.warns(RuntimeWarning, match="algorithm plugins not read"):
        assert registry._add_plugins() == []
    assert registry.ALGORITHMS == saved


def test_a_cell_naming_a_plugin_is_fingerprinted_with_the_plugin(plugins, tmp_path):
    # review of 9a54a10: the fingerprint held the name only, so a sweep started again after
    # the plugin was upgraded (or another distribution's took the name) reused the results
    # of the old one as this cell's, and load_results mixed the two
    from importlib.metadata import PathDistribution

    from uavobs import Scenario
    from uavobs.algorithms import registry
    from uavobs.experiments import _fingerprint, _json_text, cells_for, run_sweep

    plugins({"selftest_algo": "uavobs_testplugin:build"})
    paper = {"paper": Scenario.paper()}
    spec = {"kind": "pareto", "algorithm": "selftest_algo", "pop_size": 8, "n_iter": 1}
    (cell,) = cells_for(paper, {"p": spec}, [0], steps=1)
    out = tmp_path / "out"
    run_sweep([cell], out)
    upgraded = _plugin_dist(
        tmp_path / "new", {"selftest_algo": "uavobs_testplugin:build"}, version="1.3"
    )
    (ep,) = PathDistribution(upgraded / "uavobs_testplugin-1.3.dist-info").entry_points
    registry._PLUGINS["selftest_algo"] = ep  # the plugins fixture restores the registry
    (again,) = cells_for(paper, {"p": spec}, [0], steps=1)
    assert again.fingerprint != cell.fingerprint
    assert again.fingerprint == type(again)(*(getattr(again, f) for f in _FIELDS)).fingerprint
    with pytest.raises(ValueError, match="computed for another scenario, planner"):
        run_sweep([again], out)
    # a built-in name's fingerprint is what it was before plugins (saved sweeps still match)
    builtin = {"kind": "pareto", "algorithm": "nsga2"}
    (c,) = cells_for(paper, {"p": builtin}, [0], steps=1)
    sc_text = _json_text(Scenario.paper().to_dict(degrees=False))
    assert c.fingerprint == _fingerprint(sc_text, _json_text(builtin), 0, 1)


_FIELDS = ("scenario_name", "scenario", "planner_name", "planner", "seed", "steps")


def test_a_plugin_sent_where_it_is_not_installed_says_so():
    # a pickled registry entry reaching a worker (a dask one, say) without the plugin
    import pickle

    from uavobs.algorithms.registry import _Plugin

    entry = pickle.loads(pickle.dumps(_Plugin("not_installed_here")))
    with pytest.raises(ImportError, match="'not_installed_here': no installed plugin of that"):
        entry(20)


def test_a_plugin_option_a_builder_cannot_take_is_named_before_it_runs(plugins):
    # review of c1d236a: plugin options were checked only after building, so a builder
    # without **options ran into Python's "build_strict() got an unexpected keyword
    # argument" (no algorithm named, no options listed), and one whose own code failed on
    # the option gave its bare error
    plugins({"strict": "uavobs_testplugin:build_strict", "fails": "uavobs_testplugin:build_fails"})
    with pytest.raises(ValueError, match=r"strict: unknown option\(s\) tagg; options are tag, ter"):
        get_algorithm("strict", tagg="t1")
    assert sys.modules["uavobs_testplugin"].BUILT == []  # the builder was not called with it
    assert get_algorithm("strict", tag="t2", termination=("n_gen", 3)).termination == ("n_gen", 3)
    with pytest.raises(KeyError) as info:
        get_algorithm("fails", bad=1)
    assert any("algorithm 'fails': its plugin" in n and "bad" in n for n in info.value.__notes__)


def test_the_plugin_options_cache_is_bounded(plugins):
    # review of c1d236a: _parameters was an unbounded functools.cache keyed on the class
    # built, so a plugin that builds a class per call kept every class for ever
    from uavobs.algorithms import registry

    plugins({"percall": "uavobs_testplugin:build_class_per_call"})
    registry._parameters.cache_clear()
    for _ in range(80):
        get_algorithm("percall", pop_size=8, eliminate_duplicates=True)
    assert registry._parameters.cache_info().currsize <= 64


def test_a_plugin_named_by_a_pareto_kind_of_any_form_is_in_the_fingerprint(plugins):
    # review of c1d236a: only kind "pareto" and a ParetoPlanner class counted, so a spec
    # with kind "uavobs.planners:ParetoPlanner" (the form for workers that import the
    # class, as for a subclass of one's own) was fingerprinted without the plugin
    from uavobs.experiments import _planner_doc
    from uavobs.planners import ParetoPlanner

    plugins({"selftest_algo": "uavobs_testplugin:build"})
    for kind in ("pareto", ParetoPlanner, "uavobs.planners:ParetoPlanner"):
        doc = _planner_doc((("kind", kind), ("algorithm", "selftest_algo")))
        assert doc["algorithm_plugin"]["entry_point"] == "uavobs_testplugin:build", kind
    for kind in ("grid", "uavobs.planners:GridPlanner", "no_such_module:X"):
        assert "algorithm_plugin" not in _planner_doc(
            (("kind", kind), ("algorithm", "selftest_algo"))
        )
    builtin = (("kind", "uavobs.planners:ParetoPlanner"), ("algorithm", "nsga2"))
    assert _planner_doc(builtin) == dict(builtin)


@pytest.mark.parametrize("name", ["ncmowoa", "mopso", "moedo"])
def test_explicit_n_iter_sets_the_registry_termination_as_the_class_does(name):
    # review: get_algorithm(name, n_iter=4) ran the paper's 30 iterations, 26 of them with
    # the schedule at its end (a = 0, no mutation, d = 0), where NCMOWOA(n_iter=4) runs 4
    from pymoo.problems import get_problem

    from uavobs.algorithms import MOEDO, MOPSO, NCMOWOA

    problem = get_problem("zdt1", n_var=4)
    res = minimize(problem, get_algorithm(name, pop_size=10, n_iter=4), seed=1)
    cls = {"ncmowoa": NCMOWOA, "mopso": MOPSO, "moedo": MOEDO}[name]
    own = minimize(problem, cls(pop_size=10, n_iter=4), seed=1)
    assert res.algorithm.evaluator.n_eval == own.algorithm.evaluator.n_eval == 50
    np.testing.assert_array_equal(res.F, own.F)
    # a termination given with it, or to minimize, still wins
    # termination=None with n_iter: as the class reads it (no termination), not pymoo's
    # default test, which ran its 1000-generation cap (10,000 evaluations) past Tp = 4
    none = get_algorithm(name, pop_size=10, n_iter=4, termination=None)
    assert minimize(problem, none, seed=1).algorithm.evaluator.n_eval == 50
    own_none = cls(pop_size=10, n_iter=4, termination=None)
    assert minimize(problem, own_none, seed=1).algorithm.evaluator.n_eval == 50
    longer = get_algorithm(name, pop_size=10, n_iter=4, termination=("n_gen", 7))
    assert minimize(problem, longer, seed=1).algorithm.evaluator.n_eval == 70
    assert (
        minimize(
            problem, get_algorithm(name, pop_size=10, n_iter=4), ("n_gen", 3), seed=1
        ).algorithm.evaluator.n_eval
        == 30
    )
