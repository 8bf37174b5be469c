import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from uavobs import Scenario
from uavobs.experiments import cell_path, cells_for, load_results, make_planner, run_sweep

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


def test_cached_cell_of_another_scenario_under_the_same_name_is_refused(tmp_path):
    cells = cells_for({"paper": Scenario.paper()}, {"g": PLANNERS["grid_sep"]}, [0], steps=2)
    run_sweep(cells, tmp_path)
    run_sweep(cells, tmp_path)  # the same cell again: cached, no error
    other = cells_for(
        {"paper": Scenario.paper().replace(r_safe=80.0)}, {"g": PLANNERS["grid_sep"]}, [0], 2
    )
    assert other[0].key == cells[0].key and other[0].fingerprint != cells[0].fingerprint
    with pytest.raises(ValueError, match="computed for another scenario, planner or step count"):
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
