import contextlib
import enum
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
import types

import numpy as np
import pytest

from uavobs import Scenario
from uavobs.experiments import (
    cell_path,
    cells_for,
    load_results,
    make_planner,
    run_cell,
    run_sweep,
)

PLANNERS = {
    "grid_sep": {"kind": "grid", "objective": "separation", "n": 9},
    "grid_mmd": {"kind": "grid", "objective": "mmd", "n": 7},
}


def _cells(seeds=(0, 1, 2), steps=4):
    return cells_for({"paper": Scenario.paper()}, PLANNERS, seeds, steps=steps)


def _same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        for name in ("positions", "estimates", "controls", "j_hat"):
            np.testing.assert_array_equal(a[k].arrays[name], b[k].arrays[name])


@pytest.fixture
def dask_scratch(tmp_path_factory):
    """Scratch folders of a LocalCluster's scheduler and workers under pytest's tmp_path:
    by default dask makes $TMPDIR/dask-scratch-space, which outlives the session."""
    dask = pytest.importorskip("dask")
    with dask.config.set({"temporary-directory": str(tmp_path_factory.mktemp("dask"))}):
        yield


def test_cells_product_and_keys():
    cells = _cells()
    assert len(cells) == 6
    assert len({c.key for c in cells}) == 6
    assert cells[0].key == "paper__grid_sep__seed0__steps4"


def test_make_planner_rejects_unknown_kind():
    with pytest.raises(ValueError, match="planner kind"):
        make_planner({"kind": "magic"})


def test_local_processes_match_in_process(tmp_path):
    cells = _cells(seeds=(0, 1))
    run_sweep(cells, tmp_path / "a", jobs=1)
    run_sweep(cells, tmp_path / "b", jobs=2)
    _same(load_results(cells, tmp_path / "a"), load_results(cells, tmp_path / "b"))


def test_kill_and_resume_recomputes_only_missing(tmp_path):
    out = tmp_path / "sweep"
    cells = _cells(seeds=(0, 1, 2, 3), steps=30)
    script = textwrap.dedent(f"""
        from uavobs import Scenario
        from uavobs.experiments import cells_for, run_sweep
        cells = cells_for({{"paper": Scenario.paper()}}, {PLANNERS!r}, (0, 1, 2, 3), steps=30)
        run_sweep(cells, {str(out)!r}, jobs=1)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline:
        n = len(list(out.glob("[!.]*.json"))) if out.exists() else 0
        if n >= 2:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    # results only: a kill may leave a hidden ".<name>.<random>.tmp" file, never a result
    done_before = {p.name: p.stat().st_mtime_ns for p in out.glob("[!.]*.json")}
    assert 2 <= len(done_before) < len(cells), "the kill must land part-way"
    # nothing half-written under a final name
    for p in out.glob("[!.]*.json"):
        assert os.path.exists(str(p)[:-5] + ".npz")
    assert not [
        p for p in out.iterdir() if p.name.endswith((".json", ".npz")) and p.name.startswith(".")
    ]
    seen = []
    run_sweep(cells, out, jobs=1, progress=lambda d, t: seen.append(d))
    assert seen[0] == len(done_before)  # resumed with the finished cells counted as done
    for name, mtime in done_before.items():
        assert (out / name).stat().st_mtime_ns == mtime  # not recomputed
    assert all(os.path.exists(cell_path(out, c) + ".json") for c in cells)
    fresh = tmp_path / "fresh"
    run_sweep(cells, fresh, jobs=1)
    _same(load_results(cells, out), load_results(cells, fresh))


@pytest.mark.usefixtures("dask_scratch")
def test_dask_local_cluster_same_results(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    cells = _cells(seeds=(0, 1))
    run_sweep(cells, tmp_path / "local", jobs=1)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1")
        run_sweep(cells, tmp_path / "dask", scheduler=cluster.scheduler_address)
    _same(load_results(cells, tmp_path / "local"), load_results(cells, tmp_path / "dask"))


@pytest.mark.usefixtures("dask_scratch")
def test_dask_workers_need_not_see_out_dir(tmp_path):
    distributed = pytest.importorskip("dask.distributed")

    class NoSaving(distributed.WorkerPlugin):  # local, so cloudpickle sends it by value
        """WorkerPlugin: `Run.save` raises in the worker, as where it cannot see out_dir."""

        def setup(self, worker):
            from uavobs.simulation import Run

            def refuse(self, path):
                raise OSError(f"worker cannot write {path}")

            Run.save = refuse

    cells = _cells(seeds=(0, 1))
    with (
        distributed.LocalCluster(
            n_workers=1,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        client.register_plugin(NoSaving(), name="no-saving")
        with pytest.raises(OSError, match="worker cannot write"):  # the plugin does bite
            client.submit(run_cell, cells[0], str(tmp_path / "direct"), pure=False).result()
        run_sweep(cells, tmp_path / "dask", scheduler=cluster.scheduler_address)
    run_sweep(cells, tmp_path / "local", jobs=1)
    _same(load_results(cells, tmp_path / "local"), load_results(cells, tmp_path / "dask"))


def test_cached_cell_of_another_scenario_under_the_same_name_is_refused(tmp_path):
    cells = cells_for({"paper": Scenario.paper()}, {"g": PLANNERS["grid_sep"]}, [0], steps=2)
    run_sweep(cells, tmp_path)
    run_sweep(cells, tmp_path)  # the same cell again: cached, no error
    other = cells_for(
        {"paper": Scenario.paper().replace(r_safe=80.0)}, {"g": PLANNERS["grid_sep"]}, [0], 2
    )
    assert other[0].key == cells[0].key and other[0].fingerprint != cells[0].fingerprint
    with pytest.raises(
        ValueError, match="computed for another scenario, planner, seed or step count"
    ):
        run_sweep(other, tmp_path)


def test_fingerprint_is_the_same_in_another_process():
    # an object value (a decision rule) counts by its type, a numpy number by its value
    from uavobs.decision import TopsisCritic

    spec = {
        "kind": "pareto",
        "decision": TopsisCritic(),
        "algorithm_kwargs": {"spiral_q": np.float64(0.5)},
    }
    cell = cells_for({"paper": Scenario.paper()}, {"g": spec}, [0], steps=2)[0]
    again = {**spec, "decision": TopsisCritic()}
    again = cells_for({"paper": Scenario.paper()}, {"g": again}, [0], 2)[0]
    assert cell.fingerprint == again.fingerprint
    other = {**spec, "algorithm_kwargs": {"spiral_q": np.float64(0.25)}}
    assert cells_for({"paper": Scenario.paper()}, {"g": other}, [0], 2)[0].fingerprint != (
        cell.fingerprint
    )
    script = textwrap.dedent("""
        import numpy as np
        from uavobs import Scenario
        from uavobs.decision import TopsisCritic
        from uavobs.experiments import cells_for
        spec = {"kind": "pareto", "decision": TopsisCritic(),
                "algorithm_kwargs": {"spiral_q": np.float64(0.5)}}
        print(cells_for({"paper": Scenario.paper()}, {"g": spec}, [0], steps=2)[0].fingerprint)
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == cell.fingerprint


_GRID = {"kind": "grid", "objective": "separation", "n": 5}


@pytest.mark.parametrize(
    ("scenarios", "planners", "seeds", "message"),
    [
        # file-name sanitising: "/" and " " become "-"
        (
            {"a/b": "paper", "a-b": "other"},
            {"g": _GRID},
            [0],
            r"scenarios: scenario 'a/b' with planner 'g' and scenario 'a-b' with planner 'g' "
            r"share the cell key and result file stem 'a-b__g__seed0__steps3'",
        ),
        (
            {"p": "paper"},
            {"a b": _GRID, "a-b": _GRID},
            [0],
            r"planners: scenario 'p' with planner 'a b' and scenario 'p' with planner 'a-b' "
            r"share the cell key and result file stem 'p__a-b__seed0__steps3'",
        ),
        # joining with "__": "p_" + "x" and "p" + "_x" both give "p___x"
        (
            {"p_": "paper", "p": "other"},
            {"x": _GRID, "_x": _GRID},
            [0],
            r"scenarios/planners: scenario 'p_' with planner 'x' and scenario 'p' with "
            r"planner '_x' share the cell key and result file stem 'p___x__seed0__steps3'",
        ),
        ({"p": "paper"}, {"g": _GRID}, [0, 1, 0], r"seeds: 0 is given more than once"),
    ],
)
def test_cells_sharing_a_key_are_refused(scenarios, planners, seeds, message):
    scs = {"paper": Scenario.paper(), "other": Scenario.paper().replace(r_safe=80.0)}
    scenarios = {name: scs[which] for name, which in scenarios.items()}
    with pytest.raises(ValueError, match=message):
        cells_for(scenarios, planners, seeds, steps=3)


@pytest.mark.parametrize(
    ("scenarios", "planners", "message"),
    [
        ({"p__x": None}, {"y": _GRID}, r"scenario name 'p__x': must not contain '__'"),
        ({"p": None}, {"x__y": _GRID}, r"planner name 'x__y': must not contain '__'"),
    ],
)
def test_names_holding_the_key_separator_are_refused(scenarios, planners, message):
    # scenario "p__x" + planner "y" and scenario "p" + planner "x__y" would share p__x__y__seed0
    scenarios = {name: Scenario.paper() for name in scenarios}
    with pytest.raises(ValueError, match=message):
        cells_for(scenarios, planners, [0])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"seeds": [0, 1.5]}, r"seeds: must be integers >= 0, got 1\.5"),
        ({"seeds": [True]}, r"seeds: must be integers >= 0, got True"),
        ({"seeds": [-1]}, r"seeds: must be integers >= 0, got -1"),
        ({"seeds": ["1"]}, r"seeds: must be integers >= 0, got '1'"),
        ({"seeds": 3}, r"seeds: must be an iterable of integers >= 0, got 3"),
        ({"steps": 0}, r"steps: must be an integer in \[1, 1000000\] or None, got 0"),
        ({"steps": 2.0}, r"steps: must be an integer in \[1, 1000000\] or None, got 2\.0"),
        ({"steps": True}, r"steps: must be an integer in \[1, 1000000\] or None, got True"),
        ({"steps": 10**7}, r"steps: must be an integer in \[1, 1000000\] or None, got 10000000"),
        ({"scenarios": {"p": {}}}, r"scenario 'p': must be a uavobs Scenario, got dict"),
    ],
)
def test_cells_for_checks_seeds_steps_and_scenarios(kwargs, message):
    args = {"scenarios": {"p": Scenario.paper()}, "planners": {"g": _GRID}, "seeds": [0]}
    with pytest.raises(ValueError, match=message):
        cells_for(**{**args, **kwargs})


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (
            {"algorithm_kwargs": {"n_leader": 2}},
            r"algorithm_kwargs: ncmowoa: unknown option\(s\) n_leader",
        ),
        (
            {"algorithm_kwargs": {"n_leaders": 0}},
            r"algorithm_kwargs: n_leaders: must be an integer >= 1",
        ),
        ({"algorithm": "mopso", "algorithm_kwargs": {"w0": 0.4}}, r"mopso: unknown option\(s\) w0"),
        (
            {"algorithm": "moedo", "algorithm_kwargs": {"variant": "x"}},
            r"algorithm_kwargs: variant",
        ),
    ],
)
def test_cells_for_checks_the_algorithm_options_of_a_pareto_spec(spec, message):
    # "Everything is checked here, so a bad input fails before any run, not in a worker":
    # a misspelt or bad algorithm option was accepted and failed at the first step of every
    # cell; ParetoPlanner itself took it
    with pytest.raises(ValueError, match=message):
        cells_for({"p": Scenario.paper()}, {"x": {"kind": "pareto", **spec}}, [0])
    with pytest.raises(ValueError, match=message):
        make_planner(spec)


def test_cells_for_takes_numpy_integers_and_default_steps():
    cells = cells_for({"p": Scenario.paper()}, {"g": _GRID}, np.arange(2), steps=np.int32(5))
    assert [c.key for c in cells] == ["p__g__seed0__steps5", "p__g__seed1__steps5"]
    assert all(type(c.seed) is int and type(c.steps) is int for c in cells)
    assert cells_for({"p": Scenario.paper()}, {"g": _GRID}, range(1))[0].key == "p__g__seed0"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"jobs": 0}, r"jobs: must be an integer in \[1, 256\], got 0"),
        ({"jobs": 2.0}, r"jobs: must be an integer in \[1, 256\], got 2\.0"),
        ({"jobs": 257}, r"jobs: must be an integer in \[1, 256\], got 257"),
        ({"scheduler": "foo"}, r"scheduler: must be an address host:port or tcp://host:port "),
        ({"scheduler": "tcp://localhost"}, r"scheduler: .* with a port in \[1, 65535\]"),
        ({"scheduler": "localhost:0"}, r"scheduler: .*, got 'localhost:0'"),
        ({"scheduler": "tls://localhost:8786"}, r"scheduler: .*, got 'tls://localhost:8786'"),
    ],
)
def test_run_sweep_checks_jobs_and_scheduler_before_any_work(tmp_path, kwargs, message):
    cells = cells_for({"p": Scenario.paper()}, {"g": _GRID}, [0], steps=1)
    out = tmp_path / "out"
    with pytest.raises(ValueError, match=message):
        run_sweep(cells, out, **kwargs)
    assert not out.exists()  # refused before the output folder is made


def test_run_sweep_refuses_an_output_path_that_is_a_file(tmp_path):
    cells = cells_for({"p": Scenario.paper()}, {"g": _GRID}, [0], steps=1)
    path = tmp_path / "results"
    path.write_text("not a folder")
    with pytest.raises(
        ValueError, match=re.escape(f"out_dir: must be a directory, {path} is a file")
    ):
        run_sweep(cells, path)
    assert path.read_text() == "not a folder"


def test_a_dask_sweep_without_dask_says_how_to_install_it(tmp_path, monkeypatch):
    # a missing optional package: one clear ImportError before any work, and the CLI says it
    # in one line with exit 1 (it printed a ModuleNotFoundError traceback)
    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # import fails
    message = 'scheduler: a dask cluster needs dask.distributed: pip install "uavobs[dask]"'
    with pytest.raises(ImportError, match=re.escape(message)):
        run_sweep(_cells(seeds=(0,)), tmp_path / "out", scheduler="tcp://127.0.0.1:8786")
    assert not (tmp_path / "out").exists()
    argv = ["reproduce", "--quick", "--seeds", "1", "--quiet"]
    argv += ["--scheduler", "tcp://127.0.0.1:8786", "--out", str(tmp_path / "r")]
    code = (
        "import sys; sys.modules['dask.distributed'] = None; from uavobs.cli import main; "
        f"sys.exit(main({argv!r}))"
    )
    err = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert err.returncode == 1, err.stderr
    assert err.stderr.strip().splitlines() == [f"uavobs: error: {message}"]


class BoomPlanner:
    """A planner that fails at step 1 (with an error that pickles, or one that does not)."""

    def __init__(self, unpicklable: bool = False) -> None:
        self.unpicklable = unpicklable

    def plan(self, state):
        from uavobs.planners import GridPlanner

        if state.k == 1:
            raise UnpicklableError("x", "y") if self.unpicklable else RuntimeError("boom")
        return GridPlanner("separation", n=5).plan(state)

    def describe(self):
        return {"planner": "boom"}


class UnpicklableError(Exception):
    def __init__(self, a, b):  # pickle calls it with one argument: cannot rebuild it
        super().__init__(f"{a}/{b}")


@pytest.mark.parametrize("jobs", [1, 2])
def test_an_error_in_a_cell_names_the_cell(tmp_path, jobs):
    good = cells_for({"paper": Scenario.paper()}, {"g": PLANNERS["grid_sep"]}, [0], steps=2)
    bad = cells_for(
        {"paper": Scenario.paper()},
        {
            "boom": {"kind": "test_experiments:BoomPlanner"},
            "odd": {"kind": "test_experiments:BoomPlanner", "unpicklable": True},
        },
        [3],
        steps=3,
    )
    with pytest.raises(RuntimeError) as info:
        run_sweep(good + bad[:1], tmp_path, jobs=jobs)
    assert "boom" in str(info.value)
    assert "in cell paper__boom__seed3__steps3" in info.value.__notes__
    if jobs == 1:  # in order: the good cell was saved before (with workers it may not be)
        assert load_results(good, tmp_path)
    # an error that would not survive the trip back from a worker: its type and message
    # (in this process it is raised as it is; a worker whose pickling was extended, as
    # distributed's tblib does, may send it whole)
    with pytest.raises((RuntimeError, UnpicklableError), match="x/y") as info:
        run_sweep(bad[1:], tmp_path, jobs=jobs)
    if jobs == 1:
        assert type(info.value) is UnpicklableError
    elif type(info.value) is RuntimeError:
        assert str(info.value) == "UnpicklableError: x/y"
    assert info.value.__notes__ == ["in cell paper__odd__seed3__steps3"]


def test_results_of_unknown_origin_are_recomputed_not_reused(tmp_path):
    import json

    cells = cells_for({"paper": Scenario.paper()}, {"g": PLANNERS["grid_sep"]}, [0], steps=2)
    run_sweep(cells, tmp_path)
    base = cell_path(tmp_path, cells[0])
    # another spec under the same names: load_results refuses it as run_sweep does
    other = cells_for(
        {"paper": Scenario.paper()}, {"g": {**PLANNERS["grid_sep"], "n": 5}}, [0], steps=2
    )
    with pytest.raises(ValueError, match="computed for another scenario, planner, seed"):
        load_results(other, tmp_path)
    # no cell fingerprint (a plain Run.save) or a "meta" that is no mapping: not reused
    for meta in (lambda m: m.pop("cell_fingerprint"), None):
        doc = json.loads(open(base + ".json").read())
        if meta is None:
            doc["meta"] = None
        else:
            meta(doc["meta"])
        with open(base + ".json", "w") as fh:
            json.dump(doc, fh)
        with pytest.raises(ValueError, match="not known to be cell"):
            load_results(cells, tmp_path)
        run_sweep(cells, tmp_path)  # recomputed and replaced
        assert load_results(cells, tmp_path)[cells[0].key].meta["cell_fingerprint"]
    # a missing result says what to do
    os.remove(base + ".npz")
    with pytest.raises(FileNotFoundError, match="run run_sweep"):
        load_results(cells, tmp_path)


def test_a_second_sweep_into_the_same_folder_is_refused_and_stale_temporaries_go(tmp_path):
    from uavobs.experiments import _sweep_lock

    cells = cells_for({"paper": Scenario.paper()}, {"g": PLANNERS["grid_sep"]}, [0], steps=2)
    stale = tmp_path / f".{cells[0].key}.npz.abc12345.tmp"  # left by a killed save (tempfile: 8)
    stale.write_bytes(b"half")
    unrelated = tmp_path / ".notes.txt.tmp"
    unrelated.write_text("mine")
    with _sweep_lock(str(tmp_path)):
        with pytest.raises(BlockingIOError, match="another sweep is writing into"):
            run_sweep(cells, tmp_path)
    run_sweep(cells, tmp_path)  # the lock is released: runs, and removes the stale file
    assert not stale.exists() and unrelated.exists()
    assert load_results(cells, tmp_path)


def test_a_file_system_without_locks_runs_the_sweep_unlocked(tmp_path, monkeypatch):
    import errno
    import fcntl

    def no_locks(fd, op):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(fcntl, "flock", no_locks)
    cells = cells_for({"paper": Scenario.paper()}, {"g": PLANNERS["grid_sep"]}, [0], steps=2)
    run_sweep(cells, tmp_path)
    assert load_results(cells, tmp_path)


@pytest.mark.parametrize("jobs", [1, 2])
def test_errors_continue_runs_every_other_cell_then_raises_them_together(tmp_path, jobs):
    paper = {"paper": Scenario.paper()}
    good = cells_for(paper, {"g": PLANNERS["grid_sep"]}, [0, 1], steps=2)
    bad = cells_for(paper, {"boom": {"kind": "test_experiments:BoomPlanner"}}, [3, 4], steps=3)
    cells = [bad[1], good[0], bad[0], good[1]]
    seen = []
    with pytest.raises(ExceptionGroup) as info:
        run_sweep(
            cells, tmp_path, jobs=jobs, errors="continue", progress=lambda d, t: seen.append(d)
        )
    group = info.value
    assert group.message == "2 of 4 cells failed (the others are saved)"
    # in the order of the cells, each naming its own
    assert [e.__notes__ for e in group.exceptions] == [
        ["in cell paper__boom__seed4__steps3"],
        ["in cell paper__boom__seed3__steps3"],
    ]
    assert all(isinstance(e, RuntimeError) and "boom" in str(e) for e in group.exceptions)
    assert seen == [0, 1, 2, 3, 4]  # a failed cell counts as done
    fresh = tmp_path / "fresh"
    run_sweep(good, fresh)
    _same(load_results(good, tmp_path), load_results(good, fresh))
    # started again, only the failed cells run: the good ones' files are not rewritten
    stamps = {c.key: os.stat(cell_path(tmp_path, c) + ".npz").st_mtime_ns for c in good}
    with pytest.raises(ExceptionGroup, match="2 of 4 cells failed"):
        run_sweep(cells, tmp_path, jobs=jobs, errors="continue")
    assert stamps == {c.key: os.stat(cell_path(tmp_path, c) + ".npz").st_mtime_ns for c in good}
    # the default stops at the first error: with one job, the cells after it do not run
    with pytest.raises(RuntimeError, match="boom"):
        run_sweep(cells, tmp_path / "raise", jobs=1)
    assert not (tmp_path / "raise" / (good[0].key + ".json")).exists()


@pytest.mark.parametrize(
    "kwargs,error,message",
    [
        ({"errors": "ignore"}, ValueError, "errors: must be one of 'raise', 'continue', got"),
        ({"worker_timeout": 0}, ValueError, r"worker_timeout: must be a finite number > 0 or inf"),
        ({"worker_timeout": "60"}, TypeError, r"worker_timeout: must be a finite number > 0"),
    ],
)
def test_run_sweep_checks_errors_and_worker_timeout(tmp_path, kwargs, error, message):
    with pytest.raises(error, match=message):
        run_sweep(_cells(seeds=(0,)), tmp_path / "out", **kwargs)
    assert not (tmp_path / "out").exists()


@pytest.mark.usefixtures("dask_scratch")
def test_a_scheduler_without_workers_is_a_timeout_not_a_hang(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(
        n_workers=0, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        import threading

        raised = []

        def sweep():  # in a thread, so that a sweep that waits for ever fails this test
            try:
                run_sweep(
                    _cells(seeds=(0,)),
                    tmp_path,
                    scheduler=cluster.scheduler_address,
                    worker_timeout=0.5,
                )
            except BaseException as exc:
                raised.append(exc)

        t = threading.Thread(target=sweep, daemon=True)
        t.start()
        t.join(30)
        assert not t.is_alive(), "the sweep still waits for a worker after 30 s"
    (exc,) = raised
    assert isinstance(exc, TimeoutError)
    assert re.match(r"scheduler: no worker joined .* within 0.5 s", str(exc))
    assert str(exc).endswith("worker_timeout, on the command line --worker-timeout)")
    assert not any(p.suffix == ".json" for p in tmp_path.iterdir())


def test_cli_keep_going_reports_the_failed_cells_in_one_line(tmp_path, monkeypatch, capsys):
    import uavobs.experiments as ex
    from uavobs.cli import main

    def fail(cell, out_dir):
        if cell.seed == 0:
            raise ArithmeticError(f"diverged in {cell.planner_name}")
        return real(cell, out_dir)

    real = ex.run_cell
    monkeypatch.setattr(ex, "run_cell", fail)
    argv = ["reproduce", "--quick", "--seeds", "1", "--jobs", "1", "--quiet", "--keep-going"]
    assert main([*argv, "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1, err
    n = len(list((tmp_path / "runs").glob("*.json")))
    assert n == 0  # every planner's seed 0 failed, and no report was written
    assert not (tmp_path / "report.md").exists()
    assert re.fullmatch(
        r"uavobs: error: all 10 cells failed; the first: "
        r"diverged in moo1_\w+ \(in cell paper__moo1_\w+__seed0\); and 9 more "
        r"\(ArithmeticError\); run again to redo them",
        err[0],
    ), err[0]


@pytest.mark.parametrize(
    "extra,message",
    [
        (["--worker-timeout", "5"], "--worker-timeout: only with --scheduler"),
        (
            ["--scheduler", "tcp://127.0.0.1:8786", "--worker-timeout", "0"],
            "--worker-timeout: 0 is out of range; allowed (0, 1e+06]",
        ),
    ],
)
def test_cli_checks_worker_timeout(tmp_path, capsys, extra, message):
    from uavobs.cli import main

    assert main(["reproduce", "--quiet", "--out", str(tmp_path), *extra]) == 2
    assert capsys.readouterr().err == f"uavobs: error: {message}\n"


@pytest.mark.usefixtures("dask_scratch")
def test_errors_continue_on_a_dask_cluster(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    paper = {"paper": Scenario.paper()}
    good = cells_for(paper, {"g": PLANNERS["grid_sep"]}, [0], steps=2)
    bad = cells_for(paper, {"boom": {"kind": "test_experiments:BoomPlanner"}}, [3], steps=3)
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        with pytest.raises(ExceptionGroup, match=r"^1 of 2 cells failed") as info:
            run_sweep(bad + good, tmp_path, scheduler=cluster.scheduler_address, errors="continue")
    (error,) = info.value.exceptions
    assert "boom" in str(error) and error.__notes__ == ["in cell paper__boom__seed3__steps3"]
    assert load_results(good, tmp_path)


def _collecting_nsga2():
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.callback import Callback

    class Keep(Callback):  # pymoo's documented pattern: collect every generation's F
        def __init__(self):
            super().__init__()
            self.data["F"] = []

        def notify(self, algorithm):
            self.data["F"].append(algorithm.pop.get("F"))

    return NSGA2(pop_size=8, callback=Keep())


def test_a_spec_holding_a_collecting_callback_resumes_and_stays_small(tmp_path):
    # the callback's run state (pymoo flips is_initialized, data grows) entered the
    # fingerprint after the run: the saved one differed from a fresh sweep's, which then
    # refused the folder; and the run record inlined every generation's F
    paper = {"paper": Scenario.paper().replace(pop_size=8, n_iter=3, mmd_samples=20)}

    def spec():
        return {"kind": "pareto", "algorithm": _collecting_nsga2(), "objective": "moo2"}

    cells = cells_for(paper, {"nsga2": spec()}, [0, 1], steps=3)
    before = [c.fingerprint for c in cells]
    run_sweep(cells, tmp_path)
    assert [c.fingerprint for c in cells] == before
    again = cells_for(paper, {"nsga2": spec()}, [0, 1], steps=3)  # as a new process builds
    assert again == cells and [c.fingerprint for c in again] == before
    stamps = [os.stat(cell_path(tmp_path, c) + ".npz").st_mtime_ns for c in cells]
    run_sweep(again, tmp_path)  # reused, not refused
    assert stamps == [os.stat(cell_path(tmp_path, c) + ".npz").st_mtime_ns for c in cells]
    saved = (tmp_path / (cells[0].key + ".json")).stat().st_size
    assert saved < 20_000, saved
    # the planner's own record leaves the callback's data out, however long it ran
    from uavobs.planners import ParetoPlanner
    from uavobs.simulation import simulate

    planner = ParetoPlanner(_collecting_nsga2(), objective="moo2")
    first = planner.describe()
    simulate(paper["paper"], planner, seed=0, steps=4)
    assert planner._template.callback.data["F"]  # it did collect
    assert planner.describe() == first


def test_a_cell_owns_its_spec_and_is_a_value():
    spec = {"kind": "grid", "objective": "separation", "n": 5}
    nested = {"kind": "gradient", "starts": [0.1, -0.1], "weights": np.array([0.3, 0.7])}
    (cell,) = cells_for({"paper": Scenario.paper()}, {"g": spec}, [0], steps=2)
    (grad,) = cells_for({"paper": Scenario.paper()}, {"h": nested}, [0], steps=2)
    fp = cell.fingerprint
    spec["n"] = 7  # reusing the dict for the next sweep changes no cell built from it
    nested["starts"][0] = 99.0
    nested["weights"][0] = 0.9
    assert cell.fingerprint == fp and dict(cell.planner)["n"] == 5
    assert dict(grad.planner)["starts"] == [0.1, -0.1]
    assert dict(grad.planner)["weights"][0] == 0.3
    import copy
    import pickle

    for twin in (copy.deepcopy(grad), pickle.loads(pickle.dumps(grad))):
        assert twin == grad and hash(twin) == hash(grad) and twin.fingerprint == grad.fingerprint
    assert len({cell, grad, copy.deepcopy(cell)}) == 2
    (other,) = cells_for({"paper": Scenario.paper()}, {"g": spec}, [0], steps=2)
    assert other != cell  # same names, n = 7: another fingerprint


def _workers_marked(mark: str) -> list[int]:
    """Live processes whose environment holds UAVOBS_TEST_MARK=mark (Linux /proc)."""
    pids = []
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/environ", "rb") as fh:
                env = fh.read().split(b"\0")
            with open(f"/proc/{d}/stat") as fh:
                zombie = fh.read().rsplit(")", 1)[1].split()[0] == "Z"
        except OSError:
            continue
        if f"UAVOBS_TEST_MARK={mark}".encode() in env and not zombie:
            pids.append(int(d))
    return pids


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux /proc")
def test_local_workers_end_soon_after_their_sweep_is_killed(tmp_path):
    # killed by a signal it cannot catch, a library sweep left loky's workers computing the
    # cells they held (and writing them into the folder it no longer locked), then idling
    # for 300 s; they now end within a second or so of their parent
    out = tmp_path / "sweep"
    mark = f"{os.getpid()}-{time.time_ns()}"
    script = textwrap.dedent(f"""
        from uavobs import Scenario
        from uavobs.experiments import cells_for, run_sweep
        planners = {{"g": {{"kind": "grid", "objective": "mmd", "n": 15}}}}
        cells = cells_for({{"paper": Scenario.paper()}}, planners, range(8), steps=300)
        run_sweep(cells, {str(out)!r}, jobs=2)
    """)
    env = {**os.environ, "UAVOBS_TEST_MARK": mark}
    proc = subprocess.Popen([sys.executable, "-c", script], env=env, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and len(_workers_marked(mark)) < 3:  # the sweep + 2 workers
        time.sleep(0.1)
    time.sleep(1.0)  # the workers are computing
    assert len(_workers_marked(mark)) >= 3
    proc.kill()  # SIGKILL to the sweep alone, not to its workers
    proc.wait()
    deadline = time.time() + 20
    while time.time() < deadline and _workers_marked(mark):
        time.sleep(0.1)
    left = _workers_marked(mark)
    for pid in left:  # do not leave them to the next test
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)
    assert not left, f"workers {left} outlived their sweep by 20 s"
    n = len(list(out.glob("[!.]*.json")))
    assert n < 8, "the kill must land part-way"


def test_cells_share_one_spec_copy_per_planner_and_fingerprint_as_one_document():
    from pymoo.algorithms.moo.nsga2 import NSGA2

    from uavobs.experiments import MAX_KEY_BYTES

    algo = NSGA2(pop_size=8)
    specs = {
        "g": PLANNERS["grid_sep"],
        "a": {"kind": "pareto", "algorithm": algo, "objective": "moo2"},
        "w": {"kind": "gradient", "weights": np.array([0.3, 0.7]), "starts": [0.1]},
    }
    scenarios = {"paper": Scenario.paper(), "fast": Scenario.paper().replace(dt=1.0)}
    for steps in (None, 3):
        cells = cells_for(scenarios, specs, [0, 7], steps=steps)
        for c in cells:  # the texts composed once give the whole document's digest
            assert c.fingerprint == c._compute_fingerprint()
        a0, a7 = (c for c in cells if c.planner_name == "a" and c.scenario_name == "paper")
        assert a0.planner is a7.planner and dict(a0.planner)["algorithm"] is not algo
        assert len({c.fingerprint for c in cells}) == len(cells)
    # a key longer than a result's temporary file name allows fails here, before any run
    long_ok = "p" * (MAX_KEY_BYTES - len("paper____seed0"))
    (cell,) = cells_for({"paper": Scenario.paper()}, {long_ok: PLANNERS["grid_sep"]}, [0])
    assert len(cell.key) == MAX_KEY_BYTES == 236
    message = r"the cell key \(its result file stem\) is 237 bytes, at most 236"
    with pytest.raises(ValueError, match=message):
        cells_for({"paper": Scenario.paper()}, {long_ok + "p": PLANNERS["grid_sep"]}, [0])
    with pytest.raises(ValueError, match=message):  # the key grows with the seed
        cells_for({"paper": Scenario.paper()}, {long_ok: PLANNERS["grid_sep"]}, [9, 10])


def test_the_longest_key_saves(tmp_path):
    from uavobs.experiments import MAX_KEY_BYTES

    name = "p" * (MAX_KEY_BYTES - len("paper____seed0__steps1"))
    cells = cells_for({"paper": Scenario.paper()}, {name: PLANNERS["grid_sep"]}, [0], steps=1)
    assert len(cells[0].key) == MAX_KEY_BYTES
    run_sweep(cells, tmp_path)
    assert load_results(cells, tmp_path)


def test_errors_kept_for_the_end_hold_no_run(tmp_path):
    # the traceback of a failed cell kept its simulate frame's arrays, planner and filter
    # (6 MiB a 10,000-step cell) until the group was raised
    bad = cells_for(
        {"paper": Scenario.paper()},
        {"boom": {"kind": "test_experiments:BoomPlanner"}},
        [3],
        steps=3,
    )
    with pytest.raises(ExceptionGroup) as info:
        run_sweep(bad, tmp_path, errors="continue")
    (error,) = info.value.exceptions
    names, tb = [], error.__traceback__
    while tb is not None:
        names.append(tb.tb_frame.f_code.co_name)
        if tb.tb_frame.f_code.co_name == "simulate":
            assert tb.tb_frame.f_locals == {}
        tb = tb.tb_next
    assert "simulate" in names and names[-1] == "plan"  # the lines are kept


_IN_PROCESS = """
import multiprocessing as mp, os, sys
from joblib import Parallel, delayed
from uavobs import Scenario
from uavobs.experiments import cells_for, load_results, run_sweep
cells = cells_for({"paper": Scenario.paper()}, {"g": {"kind": "grid", "n": 5}}, [0, 1], steps=2)
out = sys.argv[1]
def sweep(i):
    run_sweep(cells, os.path.join(out, str(i)), jobs=2)
    return len(load_results(cells, os.path.join(out, str(i))))
if __name__ == "__main__":
    where = sys.argv[2]
    if where == "threads":  # joblib runs a nested loky sweep in the calling thread
        done = Parallel(n_jobs=2, backend="threading")(delayed(sweep)(i) for i in range(2))
        assert done == [2, 2]
    elif where == "daemon":  # no child processes there: joblib runs the cells in-process
        p = mp.Process(target=sweep, args=(0,), daemon=True)
        p.start(); p.join(120)
        assert p.exitcode == 0, p.exitcode
        assert sweep(0) == 2
    else:  # JOBLIB_MULTIPROCESSING=0: no loky at all
        assert sweep(0) == 2
    print("survived")
"""


@pytest.mark.parametrize("where", ["threads", "daemon", "no_multiprocessing"])
def test_a_sweep_whose_cells_run_in_its_own_process_is_not_ended_by_the_watch(tmp_path, where):
    # the watch took the sweep's own process for an orphaned worker and ended it (exit 1,
    # no message) wherever joblib ran the cells in the calling process
    script = tmp_path / "in_process.py"
    script.write_text(_IN_PROCESS)
    env = dict(os.environ)
    if where == "no_multiprocessing":
        env["JOBLIB_MULTIPROCESSING"] = "0"
    out = subprocess.run(
        [sys.executable, str(script), str(tmp_path / "out"), where],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert out.returncode == 0 and out.stdout.strip() == "survived", out.stderr[-2000:]


def test_a_callback_that_cannot_be_copied_is_shared_in_this_process(tmp_path):
    import threading

    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.callback import Callback

    class Logged(Callback):  # holds a lock, as a logger or a progress bar does
        def __init__(self):
            super().__init__()
            self.lock, self.n = threading.Lock(), 0

        def notify(self, algorithm):
            with self.lock:
                self.n += 1

    paper = {"paper": Scenario.paper().replace(pop_size=8, n_iter=2, mmd_samples=20)}
    spec = {"kind": "pareto", "algorithm": NSGA2(pop_size=8, callback=Logged())}
    spec["objective"] = "moo2"
    cells = cells_for(paper, {"n": spec}, [0], steps=2)  # refused since the copies came
    fingerprint = cells[0].fingerprint
    run_sweep(cells, tmp_path)
    assert load_results(cells, tmp_path)
    # the algorithm is copied, its callback shared (as ParetoPlanner shares it between steps)
    held = dict(cells[0].planner)["algorithm"]
    assert held is not spec["algorithm"] and held.callback is spec["algorithm"].callback
    assert spec["algorithm"].callback.n > 0
    assert cells[0].fingerprint == fingerprint  # pymoo's run state is not a setting
    # with workers, such a spec is refused before any work, naming the planner
    with pytest.raises(ValueError, match=r"planner 'n': its spec cannot be sent to worker"):
        run_sweep(cells, tmp_path / "two", jobs=2)
    assert not list((tmp_path / "two").glob("*.json"))
    # what cannot be copied outside a callback could not run at all: refused when built
    odd = NSGA2(pop_size=8)
    odd.extra_lock = threading.Lock()
    with pytest.raises(ValueError, match=r"planner 'm': the spec cannot be copied, so it"):
        cells_for(paper, {"m": {"kind": "pareto", "algorithm": odd, "objective": "moo2"}}, [0])


def test_a_cell_takes_a_mapping_spec_and_the_sweep_spares_the_callers_error(tmp_path):
    from uavobs.experiments import Cell

    cell = Cell("paper", Scenario.paper(), "g", {"n": 5, "kind": "grid"}, 0, 2)
    assert cell.planner == (("kind", "grid"), ("n", 5))
    run_sweep([cell], tmp_path / "a")
    bad = cells_for(
        {"paper": Scenario.paper()},
        {"boom": {"kind": "test_experiments:BoomPlanner"}},
        [3],
        steps=3,
    )

    def load_config():
        config = {"key": "value"}  # noqa: F841 - the caller's local, to be kept
        raise KeyError("missing")

    try:
        load_config()
    except KeyError as outer:
        with pytest.raises(ExceptionGroup):
            run_sweep(bad, tmp_path / "b", errors="continue")
        assert outer.__traceback__.tb_next.tb_frame.f_locals == {"config": {"key": "value"}}


def test_read_only_arrays_stay_read_only_in_copies():
    import copy
    import pickle

    from uavobs.decision import TopsisCritic
    from uavobs.problems import StepProblem

    p = StepProblem(Scenario.paper(), [100.0, 50.0], 0.3, [280.0, 280.0], seed=0)
    dm = TopsisCritic(zero_to_one=True, ideal=[0.0, 0.0], nadir=[1.0, 1.0])
    for make in (copy.deepcopy, lambda o: pickle.loads(pickle.dumps(o))):
        q, d, s = make(p), make(dm), make(p.samples)
        for a in (q.position, q.target_estimate, d.ideal, d.nadir, s.position_noise):
            assert not a.flags.writeable


@pytest.mark.usefixtures("dask_scratch")
def test_errors_continue_collects_a_failed_save_on_a_dask_cluster(tmp_path, monkeypatch):
    distributed = pytest.importorskip("dask.distributed")
    from uavobs.simulation import Run

    cells = cells_for({"paper": Scenario.paper()}, {"g": PLANNERS["grid_sep"]}, [0, 1], steps=2)
    real = Run.save

    def save(self, path):  # the client's disk fills up at seed 1's cell
        if "seed1" in os.fspath(path):
            raise OSError(28, "No space left on device")
        return real(self, path)

    monkeypatch.setattr(Run, "save", save)
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        with pytest.raises(ExceptionGroup, match=r"^1 of 2 cells failed") as info:
            run_sweep(cells, tmp_path, scheduler=cluster.scheduler_address, errors="continue")
    (error,) = info.value.exceptions
    assert isinstance(error, OSError) and error.__notes__ == [f"in cell {cells[1].key}"]
    assert load_results(cells[:1], tmp_path)


def test_cli_line_of_one_failed_cell_and_of_a_numerical_failure():
    from numpy.linalg import LinAlgError

    from uavobs.cli import _group_line

    one = LinAlgError("Matrix is not positive definite")
    one.add_note("in cell paper__g__seed0")
    line, code = _group_line(ExceptionGroup("1 of 4 cells failed (the others are saved)", [one]))
    assert code == 1 and line == (
        "1 of 4 cells failed (the others are saved): numerical failure: Matrix is not "
        "positive definite (in cell paper__g__seed0); run again to redo it"
    )
    two = [ValueError("a"), ValueError("b")]
    line, code = _group_line(ExceptionGroup("all 2 cells failed", two))
    assert code == 2 and line == (
        "all 2 cells failed; the first: a; and 1 more (ValueError); fix the input and run "
        "again to redo them"
    )
    assert _group_line(ExceptionGroup("all 1 cells failed", [RuntimeError("bug")])) is None


class CausedPlanner(BoomPlanner):
    """Fails at step 1 with an error raised from another (``raise ... from ...``)."""

    def plan(self, state):
        if state.k == 1:
            try:
                raise KeyError("inner")
            except KeyError as inner:
                raise RuntimeError("outer") from inner
        return super().plan(state)


def test_a_cell_error_keeps_its_cause_and_one_cell_says_so(tmp_path):
    cells = cells_for(
        {"paper": Scenario.paper()},
        {"c": {"kind": "test_experiments:CausedPlanner"}},
        [0],
        steps=3,
    )
    with pytest.raises(RuntimeError, match="outer") as info:
        run_sweep(cells, tmp_path / "a")
    assert isinstance(info.value.__cause__, KeyError)  # "from None" had dropped it
    with pytest.raises(ExceptionGroup, match=r"^the cell failed") as group:
        run_sweep(cells, tmp_path / "b", errors="continue")
    assert isinstance(group.value.exceptions[0].__cause__, KeyError)


class DyingPlanner:
    """A planner whose worker process dies at step 1 (a segfault or an out-of-memory kill,
    as the OS does it: SIGKILL); never run in the test's own process."""

    def __init__(self, parent: int) -> None:
        self.parent = parent

    def plan(self, state):
        from uavobs.planners import GridPlanner

        if state.k == 1 and os.getpid() != self.parent:
            os.kill(os.getpid(), signal.SIGKILL)
        return GridPlanner("separation", n=5).plan(state)

    def describe(self):
        return {"planner": "dying"}


def _dying_cells():
    paper = {"paper": Scenario.paper()}
    good = cells_for(paper, {"g": PLANNERS["grid_sep"]}, [0, 1, 2], steps=2)
    spec = {"kind": "test_experiments:DyingPlanner", "parent": os.getpid()}
    bad = cells_for(paper, {"dying": spec}, [5], steps=3)
    return good, bad


def test_errors_continue_survives_a_dying_worker_and_names_its_cell(tmp_path):
    # found by review: a worker process that died took the whole "continue" sweep with it
    # (loky's TerminatedWorkerError for the pool), the other cells unsaved
    good, bad = _dying_cells()
    cells = [good[0], bad[0], good[1], good[2]]
    with pytest.raises(ExceptionGroup, match=r"^1 of 4 cells failed") as info:
        run_sweep(cells, tmp_path, jobs=2, errors="continue")
    (error,) = info.value.exceptions
    from concurrent.futures import BrokenExecutor

    assert isinstance(error, BrokenExecutor)
    assert error.__notes__ == ["in cell paper__dying__seed5__steps3"]
    fresh = tmp_path / "fresh"
    run_sweep(good, fresh)
    _same(load_results(good, tmp_path), load_results(good, fresh))


def test_a_dying_worker_still_stops_a_raise_sweep_and_the_cli_says_so_in_one_line(tmp_path, capsys):
    from concurrent.futures import BrokenExecutor

    good, bad = _dying_cells()
    with pytest.raises(BrokenExecutor):
        run_sweep([bad[0], *good], tmp_path, jobs=2)
    # the CLI: the machine's trouble, one line and exit 1 (it was a traceback)
    from uavobs import cli

    group = ExceptionGroup("1 of 4 cells failed (the others are saved)", [BrokenExecutor("x")])
    line, code = cli._group_line(group)
    assert code == 1 and line.startswith("1 of 4 cells failed (the others are saved): x")


class SlowSavePlanner:
    """A planner whose first save, in a worker, hangs in fsync (a slow disk), so that it is
    in the middle of its save when a neighbour's worker dies and loky kills the pool."""

    def __init__(self, parent: int, marker: str) -> None:
        self.parent, self.marker = parent, marker

    def plan(self, state):
        from uavobs.planners import GridPlanner

        if state.k == 0 and os.getpid() != self.parent and not os.path.exists(self.marker):
            open(self.marker, "w").close()
            real, saving = os.fsync, self.marker + ".saving"

            def hanging(fd):
                open(saving, "w").close()
                time.sleep(60)
                return real(fd)

            os.fsync = hanging  # this worker's only: loky kills it
        return GridPlanner("separation", n=5).plan(state)

    def describe(self):
        return {"planner": "slow save"}


class DyingWhenPlanner(DyingPlanner):
    """`DyingPlanner` that dies once ``file`` exists (its neighbour is saving)."""

    def __init__(self, parent: int, file: str) -> None:
        super().__init__(parent)
        self.file = file

    def wait_in_worker(self, state) -> bool:
        """At step 1 in a worker, wait (up to 60 s) for ``file``; whether it did."""
        if state.k == 1 and os.getpid() != self.parent:
            deadline = time.time() + 60
            while not os.path.exists(self.file) and time.time() < deadline:
                time.sleep(0.02)
            return True
        return False

    def plan(self, state):
        self.wait_in_worker(state)
        return super().plan(state)


def _saving_neighbour(tmp_path, kind):
    """A cell whose save hangs (`SlowSavePlanner`) and one of ``kind`` (a
    `DyingWhenPlanner`) that acts once the first is saving; and their output folder."""
    marker = str(tmp_path / "marker")
    paper = {"paper": Scenario.paper()}
    spec = {"kind": "test_experiments:SlowSavePlanner", "parent": os.getpid(), "marker": marker}
    innocent = cells_for(paper, {"slow_save": spec}, [0], steps=2)
    spec = {"kind": f"test_experiments:{kind}", "parent": os.getpid()}
    acting = cells_for(paper, {"acting": {**spec, "file": marker + ".saving"}}, [5], steps=3)
    return marker, innocent, acting, tmp_path / "out"


def test_a_dying_worker_leaves_no_temporary_of_a_neighbour_killed_while_saving(tmp_path):
    # found by review: loky SIGKILLs the whole pool; a neighbour cut short in its save
    # left hidden temporaries, and as the recovery then saved that cell, no later sweep
    # (which removes those of the cells it recomputes) ever removed them
    marker, innocent, dying, out = _saving_neighbour(tmp_path, "DyingWhenPlanner")
    with pytest.raises(ExceptionGroup, match=r"^1 of 2 cells failed"):
        run_sweep([*innocent, *dying], out, jobs=2, errors="continue")
    assert os.path.exists(marker + ".saving")  # the neighbour was saving at the death
    assert load_results(innocent, out)  # and saved by the recovery
    assert sorted(p.name for p in out.glob(".*.tmp")) == []


class RaisingWhenPlanner(DyingWhenPlanner):
    """`DyingWhenPlanner` that raises instead of dying once ``file`` exists: a cell's error
    under errors="raise", on which joblib kills the pool (the saving neighbour with it)."""

    def plan(self, state):
        if self.wait_in_worker(state):
            raise RuntimeError("a cell's own error")
        return super().plan(state)


def test_a_raise_sweep_stopped_by_a_cell_error_leaves_no_temporary_of_a_killed_neighbour(
    tmp_path,
):
    # found by the resource review: a cell's error under errors="raise" (the default) makes
    # joblib kill the pool, and a neighbour cut short in its save left its hidden
    # temporaries in the folder (1 of 6 such sweeps of 60 cells) until a sweep into it
    # was started again
    from uavobs.simulation import Run

    marker, innocent, failing, out = _saving_neighbour(tmp_path, "RaisingWhenPlanner")
    with pytest.raises(RuntimeError, match="a cell's own error"):
        run_sweep([*innocent, *failing], out, jobs=2)
    assert os.path.exists(marker + ".saving")  # the neighbour was saving at the error
    assert not Run.is_complete(cell_path(out, innocent[0]))  # and was killed in its save
    assert sorted(p.name for p in out.glob(".*.tmp")) == []


class NappingPlanner:
    """A planner that sleeps at step 1 in a worker and logs when ("start end")."""

    def __init__(self, parent: int, log: str) -> None:
        self.parent, self.log = parent, log

    def plan(self, state):
        from uavobs.planners import GridPlanner

        if state.k == 1 and os.getpid() != self.parent:
            t0 = time.time()
            time.sleep(0.5)
            with open(self.log, "a") as fh:
                fh.write(f"{t0} {time.time()}\n")
        return GridPlanner("separation", n=5).plan(state)

    def describe(self):
        return {"planner": "napping"}


def test_after_a_dying_worker_the_cells_never_sent_still_run_in_parallel(tmp_path):
    # found by review: after one death the rest of the sweep ran one cell at a time (a
    # 40-cell reproduce with --jobs 8 that lost a worker early took 8 times as long)
    log = str(tmp_path / "log")
    paper = {"paper": Scenario.paper()}
    spec = {"kind": "test_experiments:NappingPlanner", "parent": os.getpid(), "log": log}
    napping = cells_for(paper, {"napping": spec}, list(range(10)), steps=2)
    _, bad = _dying_cells()
    with pytest.raises(ExceptionGroup, match=r"^1 of 11 cells failed"):
        run_sweep([bad[0], *napping], tmp_path / "out", jobs=2, errors="continue")
    assert len(load_results(napping, tmp_path / "out")) == 10
    spans = sorted(tuple(map(float, line.split())) for line in open(log))
    assert any(b[0] < a[1] for a, b in zip(spans, spans[1:], strict=False)), spans  # two at once


def test_a_sweep_removes_only_its_cells_own_temporaries(tmp_path):
    # review of 57cce22 (which added a removal on every stopped sweep): the sweep's match
    # took any ".<cell file>.<anything>.tmp", a link and a file of another name included;
    # uavobs._io's own removal takes tempfile's 8 random characters and regular files only
    paper = {"paper": Scenario.paper()}
    (cell,) = cells_for(paper, {"g": {"kind": "grid", "n": 3}}, [0], steps=1)
    out = tmp_path / "out"
    out.mkdir()
    stem = f".{cell.key}.json."
    ours = out / f"{stem}ab_cd123.tmp"
    ours.write_text("cut short")
    kept = [out / f"{stem}my-backup.tmp", out / f"{stem}abcdefghi.tmp", out / f".{cell.key}.tmp"]
    for p in kept:
        p.write_text("not a save's")
    outside = tmp_path / "outside"
    outside.write_text("someone's")
    link = out / f"{stem}zzzzzzzz.tmp"
    link.symlink_to(outside)
    run_sweep([cell], out, jobs=1)
    assert not ours.exists()
    assert all(p.exists() for p in kept) and link.is_symlink()


def test_a_cell_whose_dask_workers_died_is_named(tmp_path, monkeypatch):
    """dask's own KilledWorker (every worker that ran the cell died: a crash, an OOM kill)
    is raised by the future, not in the cell's code: it is named by its cell too."""
    scheduler = pytest.importorskip("distributed.scheduler")
    import uavobs.experiments as ex

    class Future:
        def __init__(self, cell):
            self.cell = cell

        def result(self):
            raise scheduler.KilledWorker(
                f"uavobs-{self.cell.key}-x", types.SimpleNamespace(address="tcp://127.0.0.1:1"), 3
            )

        def release(self):
            pass

    class Client:
        def __init__(self, address):
            pass

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def wait_for_workers(self, n, timeout=None):
            pass

        def map(self, fn, cells, **kwargs):
            return [Future(c) for c in cells]

    monkeypatch.setattr(ex, "_dask_client", lambda: (Client, iter))
    cells = _cells(seeds=(0,), steps=2)
    with pytest.raises(ExceptionGroup) as info:
        run_sweep(cells, tmp_path, scheduler="tcp://127.0.0.1:8786", errors="continue")
    assert [e.__notes__ for e in info.value.exceptions] == [[f"in cell {c.key}"] for c in cells]
    with pytest.raises(scheduler.KilledWorker) as one:
        run_sweep(cells, tmp_path, scheduler="tcp://127.0.0.1:8786")
    assert one.value.__notes__ == [f"in cell {cells[0].key}"]


class _Resolution(enum.Enum):
    COARSE = 5
    FINE = 7


class _ResolutionPlanner:
    """A grid planner whose resolution comes from an enum member, a file or a callable."""

    def __init__(self, resolution=_Resolution.FINE, table=None, rule=None, lut=None):
        from uavobs.planners import GridPlanner

        n = resolution.value
        if table is not None:
            n = int(open(table).read())
        if rule is not None:
            n = rule()
        self._grid = GridPlanner("separation", n=n)

    def plan(self, state):
        return self._grid.plan(state)

    def describe(self):
        return self._grid.describe()


def test_enum_path_and_partial_spec_values_enter_the_fingerprint(tmp_path):
    # their settings are no public attributes: every member of an enum, every path and
    # every partial had one fingerprint, and a sweep reused another value's cached run
    import functools

    def fingerprint(**spec):
        (c,) = cells_for({"p": Scenario.paper()}, {"r": {"kind": _ResolutionPlanner, **spec}}, [0])
        return c.fingerprint

    coarse, fine = _Resolution.COARSE, _Resolution.FINE
    assert fingerprint(resolution=coarse) != fingerprint(resolution=fine)
    (tmp_path / "a").write_text("5")
    (tmp_path / "b").write_text("7")
    assert fingerprint(table=tmp_path / "a") != fingerprint(table=tmp_path / "b")
    # a path and its text are one value
    assert fingerprint(table=tmp_path / "a") == fingerprint(table=str(tmp_path / "a"))
    assert fingerprint(rule=functools.partial(int, "5")) != fingerprint(
        rule=functools.partial(int, "7")
    )
    out = tmp_path / "runs"
    spec = {"kind": _ResolutionPlanner, "resolution": coarse}
    run_sweep(cells_for({"p": Scenario.paper()}, {"r": spec}, [0], steps=1), out)
    fine_cells = cells_for({"p": Scenario.paper()}, {"r": {**spec, "resolution": fine}}, [0], 1)
    with pytest.raises(ValueError, match="computed for another scenario, planner"):
        run_sweep(fine_cells, out)  # the COARSE run is not this cell's
    with pytest.raises(ValueError, match="computed for another scenario, planner"):
        load_results(fine_cells, out)


def test_a_spec_dict_json_cannot_sort_or_write_is_fingerprinted_or_named():
    from uavobs.experiments import Cell

    def cell(lut, name="t"):
        spec = {"kind": _ResolutionPlanner, "lut": lut}
        (c,) = cells_for({"p": Scenario.paper()}, {name: spec}, [0])
        assert c.fingerprint == c._compute_fingerprint()
        assert c.fingerprint == Cell("p", Scenario.paper(), name, spec, 0).fingerprint
        return c

    # keys json cannot sort (str with int) or write (a tuple) were a bare TypeError naming
    # no planner; a dict json writes keeps its fingerprint's text
    assert len({cell(lut).fingerprint for lut in ({1: "a", "b": 2}, {(1, 2): 3}, {(1, 2): 4})}) == 3
    assert '"lut": {"1": 5}' in _planner_text(cell({1: 5}))
    loop: list = []
    loop.append(loop)
    spec = {"kind": _ResolutionPlanner, "lut": loop}
    message = "planner 'loop': its spec cannot be written as the cache fingerprint's JSON"
    with pytest.raises(ValueError, match=message):
        cells_for({"p": Scenario.paper()}, {"loop": spec}, [0])
    with pytest.raises(ValueError, match=message):
        Cell("p", Scenario.paper(), "loop", spec, 0)


def _planner_text(cell):
    from uavobs.experiments import _json_text, _planner_doc

    return _json_text(_planner_doc(cell.planner))


@pytest.mark.parametrize("spec", ["grid", None, 3])
def test_a_planner_spec_that_is_no_mapping_is_named_as_such(spec):
    # review (h_cli2): {"g": "grid"} was "planner 'g': dictionary update sequence element
    # #0 has length 1; 2 is required", {"g": None} "'NoneType' object is not iterable"
    with pytest.raises(ValueError, match=r"planner 'g': planner spec: must be a mapping of"):
        cells_for({"p": Scenario.paper()}, {"g": spec}, [0], steps=1)
    with pytest.raises(TypeError, match=r"planner spec: must be a mapping of planner options"):
        make_planner(spec)
    # a spec's (key, value) pairs are still a spec
    assert make_planner([("kind", "grid"), ("objective", "mmd")]).describe()["n"] > 0


def test_run_sweep_and_load_results_name_what_is_not_a_cell(tmp_path):
    # review (h_cli2): a lone cell was "'Cell' object is not iterable", a list of keys
    # "'str' object has no attribute 'key'"
    cell = cells_for({"p": Scenario.paper()}, {"g": _GRID}, [0], steps=1)[0]
    with pytest.raises(TypeError, match=r"cells: must be a list of Cells .*got Cell: give"):
        run_sweep(cell, tmp_path / "a")
    with pytest.raises(TypeError, match=r"got str 'p__g__seed0__steps1' at index 1"):
        run_sweep([cell, cell.key], tmp_path / "a")
    with pytest.raises(TypeError, match=r"cells: must be a list of Cells"):
        load_results(cell, tmp_path / "a")
    assert not (tmp_path / "a").exists()  # before any work
    assert run_sweep(iter([cell]), tmp_path / "b") == [cell_path(tmp_path / "b", cell)]
