"""Files and command-line values a careless or unlucky user produces: an unusable --out, a
save interrupted between its two files, a scenario that asks for too many steps, angles
shown in the unit the user wrote, file permissions."""

import dataclasses
import json
import math
import os
import stat

import numpy as np
import pytest

from uavobs import Scenario
from uavobs._io import atomic_write_text
from uavobs.cli import main
from uavobs.experiments import cells_for, run_sweep
from uavobs.planners import GridPlanner
from uavobs.simulation import Run, simulate


@pytest.fixture(scope="module")
def two_runs():
    sc = Scenario.paper()
    planner = GridPlanner(objective="separation", n=7)
    return simulate(sc, planner, seed=0, steps=2), simulate(sc, planner, seed=1, steps=3)


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--steps", "1", "--quiet", "--out", "{file}"],
        ["simulate", "--steps", "1", "--quiet", "--out", "{file}/sub"],
        ["map", "--resolution", "45", "--quiet", "--out", "{file}"],
        ["reproduce", "--seeds", "1", "--quick", "--quiet", "--out", "{file}"],
    ],
)
def test_unusable_out_folder_is_one_line_before_any_work(tmp_path, capsys, argv):
    blocker = tmp_path / "afile"
    blocker.write_text("")
    argv = [a.replace("{file}", str(blocker)) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out: cannot create folder" in err
    assert "Traceback" not in err


def test_empty_out_and_bad_scheduler_and_lists(capsys):
    cases = [
        (["simulate", "--steps", "1", "--out", ""], "--out: must be a folder path"),
        (["reproduce", "--scheduler", "tcp://"], "--scheduler: expected an address"),
        (["map", "--bearing-std", "1,2"], "--bearing-std: expected one number in [1e-06, 30]"),
        (["map", "--resolution", "1,2"], "--resolution: expected one number in [0.1, 45]"),
    ]
    for argv, msg in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and msg in err, err


def test_unreachable_scheduler_is_a_named_error(tmp_path, monkeypatch):
    # patch the name run_sweep imports (dask.distributed.Client), after importing it: a
    # first import of dask.distributed under a patched distributed.Client would keep the
    # fake for every later test
    import dask.distributed

    def refuse(address, *args, **kwargs):
        raise OSError(f"Timed out trying to connect to {address} after 30 s")

    monkeypatch.setattr(dask.distributed, "Client", refuse)
    cells = cells_for({"paper": Scenario.paper()}, {"g": {"kind": "grid", "n": 5}}, [0], steps=1)
    with pytest.raises(ConnectionError, match=r"scheduler: cannot connect to 'tcp://127.0.0.1:1'"):
        run_sweep(cells, tmp_path, scheduler="tcp://127.0.0.1:1")
    # the CLI: the machine, not the input -> one line, exit 1 (it was exit 2, as bad input)
    assert (
        main(
            [
                "reproduce",
                "--quick",
                "--seeds",
                "1",
                "--quiet",
                "--out",
                str(tmp_path / "r"),
                "--scheduler",
                "tcp://127.0.0.1:1",
            ]
        )
        == 1
    )


def test_map_and_reproduce_refuse_a_folder_in_the_way_before_any_work(tmp_path, capsys):
    # a review: both found the clash only after the whole map / all the runs
    out = tmp_path / "m"
    (out / "observability_map.png").mkdir(parents=True)
    assert main(["map", "--resolution", "45", "--samples", "2", "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("uavobs: error: --out: cannot write ") and "a folder has that name" in err
    from uavobs.reproduce import REPORT_FILES, reproduce

    out = tmp_path / "r"
    (out / "table3.csv").mkdir(parents=True)
    with pytest.raises(ValueError, match=r"out_dir: cannot write .*table3.csv: a folder"):
        reproduce(str(out), seeds=1, quick=True, jobs=1)
    assert not (out / "runs").exists()  # refused before the sweep made its folder
    assert "table3.csv" in REPORT_FILES


def test_option_case_does_not_leak_into_file_names(tmp_path, capsys):
    out = tmp_path / "o"
    argv = ["simulate", "--model", "MOO2", "--algorithm", "Grid", "--filter", "EKF"]
    assert main([*argv, "--steps", "1", "--quiet", "--out", str(out)]) == 0
    assert (out / "run_moo2_grid_seed0.json").exists()


def test_save_builds_everything_before_writing(tmp_path, two_runs):
    a, b = two_runs
    base = tmp_path / "r"
    a.save(base)
    before = {p: (base.with_suffix(p)).read_bytes() for p in (".json", ".npz")}
    bad = dataclasses.replace(b, meta={**b.meta, "note": object()})
    with pytest.raises(TypeError, match="cannot be written to JSON"):
        bad.save(base)
    assert {p: (base.with_suffix(p)).read_bytes() for p in (".json", ".npz")} == before
    # numpy values in the metadata are written as plain numbers
    ok = dataclasses.replace(b, meta={**b.meta, "count": np.int64(3), "w": np.float32(0.5)})
    ok.save(base)
    assert Run.load(base).meta["count"] == 3 and Run.load(base).meta["w"] == 0.5


def test_load_rejects_a_json_npz_pair_from_different_saves(tmp_path, two_runs):
    a, b = two_runs
    a.save(tmp_path / "a")
    b.save(tmp_path / "b")
    assert Run.is_complete(tmp_path / "a")
    os.replace(tmp_path / "b.npz", tmp_path / "a.npz")  # as if a save died between its files
    with pytest.raises(ValueError, match=r"a\.npz does not belong to .*a\.json"):
        Run.load(tmp_path / "a")
    assert not Run.is_complete(tmp_path / "a") and not Run.is_complete(tmp_path / "b")


def test_load_names_the_damaged_file(tmp_path, two_runs):
    a, _ = two_runs
    a.save(tmp_path / "a")
    (tmp_path / "a.json").write_text("{not json")
    with pytest.raises(ValueError, match=r"a\.json: not readable as a uavobs run"):
        Run.load(tmp_path / "a")
    (tmp_path / "a.json").write_text("[1, 2]")
    with pytest.raises(ValueError, match=r"a\.json: not a uavobs run"):
        Run.load(tmp_path / "a")
    with pytest.raises(ValueError, match="path: must name the run's files"):
        a.save(str(tmp_path) + os.sep)


def test_old_runs_without_a_checksum_still_load(tmp_path, two_runs):
    a, _ = two_runs
    a.save(tmp_path / "a")
    doc = json.loads((tmp_path / "a.json").read_text())
    del doc["npz_sha256"]
    (tmp_path / "a.json").write_text(json.dumps(doc))
    np.testing.assert_array_equal(
        Run.load(tmp_path / "a").arrays["positions"], a.arrays["positions"]
    )


def test_written_files_follow_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        import importlib

        import uavobs._io as io_mod

        importlib.reload(io_mod)
        io_mod.atomic_write_text(tmp_path / "x.txt", "x")
        assert stat.S_IMODE(os.stat(tmp_path / "x.txt").st_mode) == 0o640
    finally:
        os.umask(old)
        importlib.reload(io_mod)
    atomic_write_text(tmp_path / "y.txt", "y")
    assert stat.S_IMODE(os.stat(tmp_path / "y.txt").st_mode) == 0o666 & ~old


def test_scenario_step_count_and_huge_numbers():
    with pytest.raises(ValueError, match=r"duration / dt: at most 1,000,000 steps"):
        Scenario(dt=0.01, duration=20000.0)
    with pytest.raises(ValueError, match=r"duration / dt"):
        Scenario(dt=5e-324, duration=1e6)
    with pytest.raises(ValueError, match=r"dt: must be finite and in \(0, 60\] s"):
        Scenario(dt=10**400)
    assert Scenario(dt=0.15, duration=150_000.0).n_steps == 1_000_000


def test_scenario_angle_errors_show_the_value_in_degrees(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text("heading_start = 800\n")
    with pytest.raises(
        ValueError, match=r"heading_start: must be in \[-720, 720\] deg, got 800 deg"
    ):
        Scenario.from_toml(p)
    p.write_text("turn_rate_bounds = [20, -20]\n")
    # a turn rate: deg/s, not deg (found by review)
    with pytest.raises(ValueError, match=r"got \(20 deg/s \(= 0.349066 rad/s\), -20 deg/s"):
        Scenario.from_toml(p)
    p.write_bytes(b"dt = 1\n\xff\n")
    with pytest.raises(ValueError, match=r"s\.toml: not UTF-8 text"):
        Scenario.from_toml(p)


def test_scenario_from_dict_takes_what_the_constructor_takes():
    sc = Scenario.paper().replace(bias=0.1)
    assert Scenario.from_dict(dataclasses.asdict(sc), degrees=False) == sc
    assert Scenario.from_dict({"target": np.array([1.0, 2.0])}).target == (1.0, 2.0)


def test_toml_round_trip_of_arbitrary_angles_is_exact_or_within_two_ulps(tmp_path):
    rng = np.random.default_rng(0)
    exact = 0
    for i in range(200):
        sc = Scenario.paper().replace(
            bias=float(rng.uniform(-1.5, 1.5)),
            heading_start=float(rng.uniform(-12, 12)),
            estimate_cov_start=(1.0, 2.0, float(rng.uniform(1e-6, 1.0))),
        )
        p = tmp_path / f"s{i}.toml"
        sc.to_toml(p)
        back = Scenario.from_toml(p)
        exact += back == sc
        for x, y in [(sc.bias, back.bias), (sc.heading_start, back.heading_start)]:
            assert abs(x - y) <= 2 * math.ulp(x)
        assert abs(sc.estimate_cov_start[2] - back.estimate_cov_start[2]) <= 2 * math.ulp(
            sc.estimate_cov_start[2]
        )
    assert exact >= 0.6 * 200  # 3 angles each exact in ~91 % of draws: 0.91^3 = 0.75


def test_bias_error_is_an_angle_difference():
    # truth b = 90 deg, estimate -90 deg: the bearings differ by 180 deg, not 180 + k 360
    sc = Scenario.paper().replace(
        bias=math.radians(89.0), estimate_start=(280.0, 280.0, math.radians(-89.0))
    )
    run = simulate(sc, GridPlanner(objective="separation", n=5), seed=0, steps=1)
    assert run.arrays["bias_error"][0] == pytest.approx(math.radians(178.0))
    assert np.all(run.arrays["bias_error"] <= math.pi)


def test_map_grid_stays_inside_its_extent():
    from uavobs.observability import observability_map

    mp = observability_map(resolution=0.7 * 40, m=5)
    assert mp.xs[-1] <= 90.0 and mp.ys[-1] <= 90.0 and mp.xs[0] == 0.0
    assert len(observability_map(resolution=30.0, m=5).xs) == 4  # 0, 30, 60, 90


def test_state_process_noise_bias_variance_is_in_square_degrees_in_toml(tmp_path):
    sc = Scenario.paper().replace(state_process_noise=(1.0, 1.0, math.radians(1.0) ** 2))
    line = [x for x in sc.to_toml().splitlines() if x.startswith("state_process_noise")][0]
    assert line == "state_process_noise = [1.0, 1.0, 1.0]"
    p = tmp_path / "s.toml"
    p.write_text("state_process_noise = [0, 0, 1]\n")
    assert Scenario.from_toml(p).state_process_noise[2] == pytest.approx(math.radians(1.0) ** 2)


def test_write_set_lands_whole_or_not_at_all(tmp_path, monkeypatch):
    from uavobs._io import atomic_write_files

    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    atomic_write_files({a: "old a", b: "old b"})
    calls = []

    def failing_fsync(fd):
        calls.append(fd)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", failing_fsync)
    with pytest.raises(OSError, match="No space") as info:
        atomic_write_files({a: "new a", b: "new b"})
    assert info.value.errno == 28 and info.value.filename == str(b)  # names the file
    monkeypatch.undo()
    assert (a.read_text(), b.read_text()) == ("old a", "old b")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt"]  # no .tmp left
    (tmp_path / "c.txt").mkdir()
    with pytest.raises(ValueError, match="a folder has that name"):
        atomic_write_files({a: "newer a", tmp_path / "c.txt": "c"})
    assert a.read_text() == "old a"


def test_simulate_refuses_a_run_name_taken_by_a_folder_before_writing(tmp_path, capsys):
    (tmp_path / "run_moo1_grid_seed0_summary.txt").mkdir()
    argv = ["simulate", "--algorithm", "grid", "--steps", "1", "--quiet", "--out", str(tmp_path)]
    assert main(argv) == 2
    assert "a folder has that name" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["run_moo1_grid_seed0_summary.txt"]


def test_out_folder_that_takes_no_files_is_refused_before_work(capsys):
    assert main(["map", "--resolution", "45", "--quiet", "--out", "/proc"]) == 2
    assert "--out: cannot write files in folder '/proc'" in capsys.readouterr().err


def test_scheduler_address_needs_tcp_host_and_port(capsys):
    for bad in ["inproc://x", "tcp://127.0.0.1:99999", "tcp://host", "tls://h:1"]:
        assert main(["reproduce", "--quick", "--scheduler", bad, "--quiet"]) == 2
        assert "port in [1, 65535]" in capsys.readouterr().err


def test_error_rate_range_is_open_at_both_ends(capsys):
    for bad in ["0", "1", "nan"]:
        assert main(["map", "--error-rate", bad]) == 2
        assert "allowed (0, 1)" in capsys.readouterr().err


def test_api_arguments_are_checked_by_name(two_runs):
    from uavobs.simulation import streams

    with pytest.raises(ValueError, match="seed: must be an integer >= 0"):
        streams(-1)
    with pytest.raises(ValueError, match="seed"):
        streams(1.5)
    with pytest.raises(ValueError, match="k: must be an integer in"):
        two_runs[0].state(1.5)
    with pytest.raises(ValueError, match="steps"):
        simulate(Scenario.paper(), GridPlanner(n=5), steps=True)
    with pytest.raises(TypeError, match="progress"):
        simulate(Scenario.paper(), GridPlanner(n=5), steps=1, progress=5)


def test_load_names_a_json_without_its_scenario(tmp_path, two_runs):
    base = tmp_path / "r"
    two_runs[0].save(base)
    doc = json.loads((tmp_path / "r.json").read_text())
    del doc["scenario"]
    (tmp_path / "r.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="no scenario"):
        Run.load(base)


@pytest.mark.parametrize("when", ["writing", "renaming"])
def test_sigterm_during_a_save_leaves_one_whole_set_and_no_temporary_files(tmp_path, when):
    # found by review: only SIGINT was held back during the renames, so a SIGTERM (kill,
    # timeout) after the second rename left the new .json/.npz beside the old summary and
    # figures, and three .tmp files; now SIGTERM is held back there too, and elsewhere it
    # ends the CLI as Ctrl-C does (cleanups run, exit 143)
    import subprocess
    import sys

    out = tmp_path / "o"
    base = ["simulate", "--algorithm", "grid", "--steps", "{n}", "--out", str(out), "--quiet"]
    assert main([a.replace("{n}", "2") for a in base]) == 0
    old = {p.name: p.read_bytes() for p in out.iterdir()}
    assert len(old) == 5
    code = f"""
import os, signal, sys
import uavobs._io as io
when = {when!r}
real_replace, real_fsync, renames, syncs = os.replace, os.fsync, [0], [0]
def replace(src, dst):
    real_replace(src, dst)
    renames[0] += 1
    if when == "renaming" and renames[0] == 2:
        os.kill(os.getpid(), signal.SIGTERM)
def fsync(fd):
    real_fsync(fd)
    syncs[0] += 1
    if when == "writing" and syncs[0] == 3:
        os.kill(os.getpid(), signal.SIGTERM)
io.os.replace, io.os.fsync = replace, fsync
from uavobs.cli import main
sys.exit(main({[a.replace("{n}", "4") for a in base]!r}))
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 143, proc.stderr[-2000:]
    assert proc.stderr.strip().splitlines()[-1] == "uavobs: terminated"
    now = {p.name: p.read_bytes() for p in out.iterdir()}
    assert set(now) == set(old)  # no temporary file left
    if when == "writing":
        assert now == old  # killed before any rename: the old set, untouched
    else:
        assert all(now[k] != old[k] for k in now if k.endswith((".json", ".txt")))
        assert Run.load(out / "run_moo1_grid_seed0").n_steps == 4
        assert "4 steps" in now["run_moo1_grid_seed0_summary.txt"].decode()


def test_a_folder_named_like_an_output_file_is_refused_before_the_run(
    tmp_path, capsys, monkeypatch
):
    # found by review: the clash was found only after every step had been computed
    out = tmp_path / "d"
    (out / "run_moo1_grid_seed0_summary.txt").mkdir(parents=True)
    import uavobs.simulation

    def no_run(*args, **kwargs):  # not a wall-clock bound: the run must not start at all
        raise AssertionError("the run started before the clash was found")

    monkeypatch.setattr(uavobs.simulation, "simulate", no_run)
    argv = ["simulate", "--algorithm", "grid", "--steps", "300", "--out", str(out), "--quiet"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "run_moo1_grid_seed0_summary.txt: a folder has" in err


def test_stale_temporaries_of_the_targets_are_removed_fresh_ones_kept(tmp_path):
    # found by review: a SIGKILL during a report's or the CLI's write left hidden
    # temporaries in --out that nothing removed (a sweep removes only its cells' own)
    import time

    from uavobs import _io

    target = tmp_path / "report.md"
    old = tmp_path / ".report.md.abcd1234.tmp"
    fresh = tmp_path / ".report.md.efgh5678.tmp"
    other = tmp_path / ".table3.csv.abcd1234.tmp"
    for p in (old, fresh, other):
        p.write_bytes(b"partial")
    past = time.time() - _io.STALE_TEMPORARY_S - 60
    for p in (old, other):
        os.utime(p, (past, past))
    _io.atomic_write_files({target: "no cleanup"})
    assert old.exists()  # not asked to (a sweep's saves do not scan their folder)
    _io.atomic_write_files({target: "new"}, remove_stale=True)
    assert target.read_text() == "new"
    assert not old.exists()  # a killed write's, of this target, long ago
    assert fresh.exists()  # may be a live write's
    assert other.exists()  # another target's


def test_a_folder_that_refuses_the_temporary_names_the_target(tmp_path, monkeypatch):
    # found by review: the error named the hidden temporary (root ignores modes, so the
    # refusal is simulated)
    import tempfile

    from uavobs import _io

    def refuse(*args, dir=None, prefix="", suffix="", **kwargs):
        raise PermissionError(13, "Permission denied", os.path.join(dir, prefix + "x" + suffix))

    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    target = tmp_path / "run.json"
    with pytest.raises(PermissionError) as info:
        _io.atomic_write_files({target: "x"})
    assert info.value.filename == str(target)


def test_a_refused_chmod_closes_the_temporary_and_removes_it(tmp_path, monkeypatch):
    # found by the resource review: a file system that refuses chmod (some FUSE and
    # network mounts) left the temporary's descriptor open, one per failed save
    from uavobs import _io

    def refuse(path, mode, **kwargs):
        raise PermissionError(1, "Operation not permitted", path)

    monkeypatch.setattr(os, "chmod", refuse)
    fds = len(os.listdir("/proc/self/fd")) if os.path.isdir("/proc/self/fd") else None
    for _ in range(5):
        with pytest.raises(PermissionError):
            _io.atomic_write_files({tmp_path / "run.json": "x", tmp_path / "run.npz": "y"})
    if fds is not None:
        assert len(os.listdir("/proc/self/fd")) == fds
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_the_folder_is_synced_after_the_renames(tmp_path, monkeypatch):
    import stat

    from uavobs import _io

    synced = []
    real = os.fsync

    def recording(fd):
        synced.append(stat.S_ISDIR(os.fstat(fd).st_mode))
        return real(fd)

    monkeypatch.setattr(os, "fsync", recording)
    _io.atomic_write_files({tmp_path / "a": "1", tmp_path / "b": "2"})
    assert synced == [False, False, True]  # both files, then their folder once


def test_stale_removal_keeps_names_and_links_mkstemp_never_makes(tmp_path):
    # found by review: ".report.md.old-copy.tmp" (a "-", upper case: not tempfile's
    # characters) and a link under a temporary's name were removed as a killed write's
    import time

    from uavobs import _io

    outside = tmp_path / "important.txt"
    outside.write_text("user data")
    past = time.time() - _io.STALE_TEMPORARY_S - 60
    kept = [tmp_path / ".report.md.old-copy.tmp", tmp_path / ".report.md.OLDCOPY1.tmp"]
    for p in kept:
        p.write_text("user data")
        os.utime(p, (past, past))
    link = tmp_path / ".report.md.linkxxxx.tmp"
    link.symlink_to(outside)
    os.utime(link, (past, past), follow_symlinks=False)
    ours = tmp_path / ".report.md.k3_x9abq.tmp"
    ours.write_text("partial")
    os.utime(ours, (past, past))
    _io.atomic_write_files({tmp_path / "report.md": "new"}, remove_stale=True)
    assert all(p.exists() for p in kept) and link.is_symlink()
    assert not ours.exists()


def test_reproduce_names_out_for_a_folder_in_the_way_and_the_lock(tmp_path, capsys):
    # review (CLI): reproduce named the library's out_dir, and a folder at the sweep's lock
    # file was "[Errno 21] Is a directory", exit 1, where a folder in the way is exit 2
    from uavobs.experiments import LOCK_NAME, run_sweep

    out = tmp_path / "r"
    (out / "report.md").mkdir(parents=True)
    argv = ["reproduce", "--quick", "--seeds", "1", "--quiet", "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("uavobs: error: --out: cannot write ") and "report.md" in err
    lock = tmp_path / "l" / "runs" / LOCK_NAME
    lock.mkdir(parents=True)
    assert main([*argv[:-1], str(tmp_path / "l")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("uavobs: error: --out: cannot write ") and LOCK_NAME in err
    assert err.count("\n") == 1
    # the library: the same folder, refused by its parameter's name, before any cell
    with pytest.raises(ValueError, match=r"out_dir: cannot write .*sweep.lock: a folder has"):
        run_sweep([], str(tmp_path / "l" / "runs"))


def _folder_of_length(root, length: int) -> str:
    """A folder under ``root`` whose absolute path is ``length`` bytes long (made)."""
    path = os.path.abspath(root)
    while len(path) < length:
        path = os.path.join(path, "d" * min(200, length - len(path) - 1))
    assert len(path) == length
    os.makedirs(path, exist_ok=True)
    return path


def test_names_and_paths_too_long_for_a_temporary_are_refused_at_the_exact_limit(tmp_path):
    # a review: an --out within ~75 bytes of PATH_MAX passed the up-front checks, and the
    # run then failed at its write with exit 1 ([Errno 36] File name too long)
    from uavobs._io import _TEMPORARY_EXTRA, atomic_write_files, check_not_folders

    name_max = os.pathconf(tmp_path, "PC_NAME_MAX")
    path_max = os.pathconf(tmp_path, "PC_PATH_MAX")
    longest = "n" * (name_max - _TEMPORARY_EXTRA)
    atomic_write_files({tmp_path / longest: "x"})  # the longest name that can be written
    assert (tmp_path / longest).read_text() == "x"
    with pytest.raises(ValueError, match=rf"--out: cannot write .*too long \({name_max + 1} "):
        check_not_folders([tmp_path / (longest + "n")], "--out")
    folder = _folder_of_length(tmp_path, path_max - 1 - _TEMPORARY_EXTRA - len("/f"))
    atomic_write_files({os.path.join(folder, "f"): "y"})  # the longest path
    with pytest.raises(ValueError, match=rf"path is too long \({path_max} bytes"):
        atomic_write_files({os.path.join(folder, "ff"): "z"})
    assert sorted(os.listdir(folder)) == ["f"]


def test_simulate_refuses_an_out_too_long_for_its_files_before_the_run(
    tmp_path, capsys, monkeypatch
):
    import uavobs.simulation

    def no_run(*args, **kwargs):
        raise AssertionError("the run started")

    monkeypatch.setattr(uavobs.simulation, "simulate", no_run)
    out = _folder_of_length(tmp_path, os.pathconf(tmp_path, "PC_PATH_MAX") - 40)
    argv = ["simulate", "--algorithm", "grid", "--steps", "1", "--quiet", "--out", out]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("uavobs: error: --out: cannot write ") and "too long" in err
    assert err.count("\n") == 1 and os.listdir(out) == []


def test_a_write_set_waits_for_another_writer_holding_its_folder(tmp_path):
    # a review: two concurrent simulate runs into one --out could interleave their five files
    import fcntl
    import threading

    from uavobs._io import atomic_write_files

    fd = os.open(tmp_path, os.O_RDONLY | os.O_DIRECTORY)
    fcntl.flock(fd, fcntl.LOCK_EX)  # as another writer's rename phase does
    writer = threading.Thread(
        target=atomic_write_files, args=({tmp_path / "a.json": "a", tmp_path / "a.npz": "b"},)
    )
    writer.start()
    writer.join(0.5)
    assert writer.is_alive() and not (tmp_path / "a.json").exists()
    os.close(fd)  # the other writer is done
    writer.join(10)
    assert not writer.is_alive() and (tmp_path / "a.json").read_text() == "a"
    assert sorted(os.listdir(tmp_path)) == ["a.json", "a.npz"]


def test_save_refuses_an_array_load_could_not_read_back(tmp_path, two_runs):
    # found by review: an array of the caller's own (which load keeps) of object dtype was
    # written with pickle (np.savez's default) and the pair then refused by Run.load; one
    # named "file" failed in numpy ("multiple values for argument 'file'")
    a, _ = two_runs
    extra = {"labels": np.array(["x", None], dtype=object)}
    with pytest.raises(ValueError, match="'labels' has dtype object"):
        dataclasses.replace(a, arrays={**a.arrays, **extra}).save(tmp_path / "o")
    with pytest.raises(ValueError, match="cannot be named 'file'"):
        dataclasses.replace(a, arrays={**a.arrays, "file": np.zeros(2)}).save(tmp_path / "f")
    assert not list(tmp_path.iterdir())  # refused before anything was written
    # an array of the caller's own with a plain dtype (strings too) round-trips
    own = {"tag": np.array(["a", "bc"]), "w": np.arange(3, dtype=np.float32)}
    dataclasses.replace(a, arrays={**a.arrays, **own}).save(tmp_path / "ok")
    back = Run.load(tmp_path / "ok")
    for name, value in own.items():
        assert back.arrays[name].dtype == value.dtype
        np.testing.assert_array_equal(back.arrays[name], value)


def test_a_longdouble_in_the_record_is_a_named_type_error(tmp_path, two_runs):
    # found by review: np.longdouble.item() is the numpy scalar again, so json handed it
    # back to json_value for ever: Run.save (and simulate's describe() check) died with a
    # RecursionError
    a, _ = two_runs
    for value in (np.longdouble(0.5), np.array([1.0], dtype=np.longdouble)):
        run = dataclasses.replace(a, meta={**a.meta, "x": value})
        with pytest.raises(TypeError, match="longdouble value .* cannot be written to JSON"):
            run.save(tmp_path / "r")
    run = dataclasses.replace(a, meta={**a.meta, "f": np.float32(0.1), "n": np.int64(3)})
    run.save(tmp_path / "r")
    meta = Run.load(tmp_path / "r").meta
    assert meta["f"] == float(np.float32(0.1)) and meta["n"] == 3


@pytest.mark.parametrize("kind", ["file", "dangling link"])
def test_reproduce_names_out_for_a_runs_path_that_is_no_folder(tmp_path, capsys, kind):
    # review (CLI, h_cli2): a file named runs in --out was the library's "out_dir: must be a
    # directory" (an option the command line has not), and a link to nothing "[Errno 17]
    # File exists: '.../runs'" with exit 1
    from uavobs.experiments import run_sweep

    out = tmp_path / "r"
    out.mkdir()
    runs = out / "runs"
    if kind == "file":
        runs.write_text("x")
    else:
        runs.symlink_to(tmp_path / "nowhere")
    argv = ["reproduce", "--quick", "--seeds", "1", "--quiet", "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("uavobs: error: --out: cannot create folder ") and "runs" in err
    assert err.count("\n") == 1
    # the library names its parameter, and says what is in the way
    what = "a file" if kind == "file" else "a link to nothing"
    with pytest.raises(ValueError, match=rf"out_dir: must be a directory, .*runs is {what}"):
        run_sweep([], str(runs))


@pytest.mark.parametrize(
    "toml,message",
    [
        ("bias = [1.0]\n", r"bias: expected a number, got a list \[1\.0\]"),
        ("heading_start = [45, 1]\n", r"heading_start: expected a number, got a list \[45, 1\]"),
        ("estimate_start = 10\n", r"estimate_start: expected a list of 3 numbers, got int 10"),
        ("turn_rate_bounds = 20.5\n", r"turn_rate_bounds: expected a list of 2 numbers, got"),
    ],
)
def test_a_list_for_a_number_or_a_number_for_a_list_is_shown_as_written(tmp_path, toml, message):
    # review (h_cli2): the value was converted to radians before the shape check, so the
    # error showed a value never written ("bias: ... got tuple (0.017453292519943295,)",
    # "estimate_start: ... got float 0.17453292519943295" for estimate_start = 10)
    p = tmp_path / "s.toml"
    p.write_text(toml)
    with pytest.raises(ValueError, match=message) as info:
        Scenario.from_toml(p)
    assert "0.01745" not in str(info.value) and "0.1745" not in str(info.value)
    assert "0.3578" not in str(info.value)  # 20.5 deg/s in rad/s


def test_a_scenario_file_with_a_utf8_byte_order_mark_is_read(tmp_path):
    # review (h_cli2): "UTF-8 with BOM" (Notepad's) was "invalid TOML: Invalid statement
    # (at line 1, column 1)" on a line reading "dt = 0.25", nothing wrong to be seen
    p = tmp_path / "s.toml"
    p.write_bytes(b"\xef\xbb\xbfdt = 0.25\n")
    assert Scenario.from_toml(p) == Scenario.paper().replace(dt=0.25)
    p.write_bytes(b"\xef\xbb\xbfdt = 1\n\xff\n")  # still not UTF-8 text after the mark
    with pytest.raises(ValueError, match=r"s\.toml: not UTF-8 text"):
        Scenario.from_toml(p)
