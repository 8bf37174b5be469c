import csv
import types

import pytest

from uavobs import cli
from uavobs.cli import main


@pytest.mark.parametrize(
    "argv,field",
    [
        (["map", "--process-std", "x"], "--process-std"),
        (["map", "--process-std", "-1"], "--process-std"),
        (["map", "--process-std", "nan"], "--process-std"),
        (["map", "--bearing-std", "0"], "--bearing-std"),
        (["map", "--bearing-std", "45"], "--bearing-std"),
        (["map", "--resolution", "0"], "--resolution"),
        (["map", "--resolution", "abc"], "--resolution"),
        (["map", "--samples", "1"], "--samples"),
        (["map", "--samples", "2.5"], "--samples"),
        (["map", "--seed", "-3"], "--seed"),
        (["map", "--expansion", "0"], "--expansion"),
        (["map", "--kernel-width", "-1"], "--kernel-width"),
        (["map", "--kernel-width", "1e-160"], "--kernel-width"),
        (["map", "--error-rate", "1"], "--error-rate"),
        (["map", "--error-rate", "0"], "--error-rate"),
        (["map", "--kernel-bound", "x"], "--kernel-bound"),
        (["map", "--bogus"], "unrecognized arguments"),
        (["nonsense"], "invalid choice"),
        ([], "a command is required"),
    ],
)
def test_bad_cli_values_one_line_exit_2(argv, field, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert field in err
    assert "Traceback" not in err


def test_map_writes_csv_and_png(tmp_path, capsys):
    out = tmp_path / "o"
    rc = main(["map", "--process-std", "3,5", "--resolution", "10", "--out", str(out), "--quiet"])
    assert rc == 0
    rows = list(csv.DictReader(open(out / "observability_map.csv")))
    assert list(rows[0]) == ["x", "y", "J", "process_std", "bearing_std"]
    assert len(rows) == 2 * 10 * 10
    assert {r["process_std"] for r in rows} == {"3", "5"}
    png = (out / "observability_map.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert "unobservable" in capsys.readouterr().out
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]


def test_map_takes_the_observability_parameters(tmp_path):
    """[I-5]: λ, β, a and B reach the map, as observability_map computes it."""
    import math

    import numpy as np

    from uavobs.observability import observability_map

    out = tmp_path / "o"
    argv = ["map", "--resolution", "30", "--samples", "20", "--out", str(out), "--quiet"]
    argv += ["--expansion", "4", "--kernel-width", "2", "--error-rate", "0.1"]
    argv += ["--kernel-bound", "1.5"]
    assert main(argv) == 0
    J = [float(r["J"]) for r in csv.DictReader(open(out / "observability_map.csv"))]
    mp = observability_map(
        resolution=30,
        process_std=3.0,
        bearing_std=math.radians(0.5),
        m=20,
        expansion=4,
        beta=2,
        error_rate=0.1,
        kernel_bound=1.5,
        rng=np.random.default_rng(0),
    )
    np.testing.assert_allclose(J, mp.J.ravel(), rtol=1e-5)
    default = observability_map(resolution=30, m=20, rng=np.random.default_rng(0))
    assert not np.allclose(J, default.J.ravel(), rtol=1e-3)


@pytest.mark.parametrize(
    "argv,field",
    [
        (["simulate", "--model", "moo7"], "--model"),
        (["simulate", "--algorithm", "woa"], "--algorithm"),
        (["simulate", "--seed", "x"], "--seed"),
        (["simulate", "--steps", "0"], "--steps"),
        (["simulate", "--filter", "kf", "--steps", "2"], "--filter: must be ekf or ukf"),
        (["simulate", "--scenario", "/nonexistent.toml"], "cannot read"),
        (["reproduce", "--seeds", "0"], "--seeds"),
        (["reproduce", "--jobs", "-2"], "--jobs"),
        (["reproduce", "--scheduler", "localhost:8786"], "--scheduler"),
    ],
)
def test_bad_simulate_reproduce_values(argv, field, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and field in err and "Traceback" not in err


def test_bad_scenario_file_one_line(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text("dt = -1\n")
    assert main(["simulate", "--scenario", str(p), "--steps", "2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "dt: must be in" in err


def test_simulate_writes_run_summary_and_figures(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text("duration = 3.0\n")
    out = tmp_path / "sim"
    rc = main(
        [
            "simulate",
            "--model",
            "moo2",
            "--algorithm",
            "ncmowoa",
            "--seed",
            "1",
            "--scenario",
            str(p),
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "final localization error" in text and "ITAE/1e3" in text
    from uavobs.simulation import Run

    run = Run.load(out / "run_moo2_ncmowoa_seed1")
    assert run.n_steps == 6 and run.planner["objective"] == "separation"
    for f in ("fig11_trajectory.png", "fig12_estimation.png", "summary.txt"):
        assert (out / f"run_moo2_ncmowoa_seed1_{f}").stat().st_size > 0


def test_simulate_summary_when_j_hat_is_not_finite(tmp_path, capsys, monkeypatch):
    # a run whose J-hat is not finite has no observability ITAE (None): the summary line
    # once crashed formatting it
    from uavobs.simulation import Run

    real = Run.summary

    def summary(self):
        return {**real(self), "itae_observability": None}

    monkeypatch.setattr(Run, "summary", summary)
    out = tmp_path / "sim"
    argv = ["simulate", "--algorithm", "grid", "--steps", "2", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    assert "observability n/a (a step's J-hat is not finite)" in capsys.readouterr().out


def test_a_filter_divergence_is_one_line_and_exit_1(tmp_path, capsys):
    p = tmp_path / "tiny_noise.toml"
    p.write_text("bearing_noise_std = 1e-06\nestimate_cov_start = [1e12, 1e12, 1e12]\n")
    argv = ["simulate", "--scenario", str(p), "--steps", "3", "--quiet", "--out"]
    assert main([*argv, str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("uavobs: error: step ")
    assert "BiasEKF: the covariance P is no longer numerically positive definite" in err
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_a_run_whose_bound_is_not_computable_is_written_with_a_note(tmp_path, capsys, monkeypatch):
    # found by review: the PCRLB's LinAlgError after a finished run was reported as bad
    # input ("uavobs: error: Singular matrix", exit 2) and the run was not written
    import numpy as np

    import uavobs.pcrlb

    # the default bound is the static truth's, computable wherever the run finishes; the
    # filter-model bound (the EKF's Qx, as the default was before) is not, for this run
    real = uavobs.pcrlb.pcrlb_localization
    monkeypatch.setattr(
        uavobs.pcrlb,
        "pcrlb_localization",
        lambda run: real(run, Qx=np.diag(run.scenario.state_process_noise)),
    )
    p = tmp_path / "la.toml"
    p.write_text("bearing_noise_std = 1e-6\nstate_process_noise = [1e6, 1e6, 3282806350.0]\n")
    out = tmp_path / "o"
    argv = ["simulate", "--algorithm", "grid", "--model", "moo2", "--steps", "3", "--seed"]
    assert main([*argv, "40", "--scenario", str(p), "--out", str(out), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("uavobs: note: PCRLB: J_")
    assert "Fig. 12 is drawn without it" in err
    assert len(list(out.iterdir())) == 5


def test_a_linalg_error_is_a_numerical_failure_exit_1(tmp_path, capsys, monkeypatch):
    # numpy's LinAlgError is a ValueError, which the CLI took for bad input (exit 2)
    import numpy as np

    import uavobs.simulation

    def fail(*args, **kwargs):
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setattr(uavobs.simulation, "nees", fail)
    argv = ["simulate", "--algorithm", "grid", "--steps", "2", "--quiet", "--out"]
    assert main([*argv, str(tmp_path / "o")]) == 1
    assert capsys.readouterr().err == "uavobs: error: numerical failure: Singular matrix\n"


def test_simulate_with_the_unscented_filter(tmp_path, capsys):
    out = tmp_path / "sim"
    argv = ["simulate", "--algorithm", "grid", "--steps", "4", "--out", str(out), "--quiet"]
    assert main(argv + ["--filter", "ukf"]) == 0
    assert "filter ukf" in capsys.readouterr().out
    from uavobs.simulation import Run

    run = Run.load(out / "run_moo1_grid_seed0_ukf")
    assert run.meta["filter"] == "ukf" and run.n_steps == 4
    assert not (out / "run_moo1_grid_seed0.json").exists()


def test_simulate_with_the_sqp_gradient_planner(tmp_path, capsys):
    out = tmp_path / "sim"
    argv = ["simulate", "--algorithm", "SQP", "--model", "moo2", "--steps", "3", "--quiet"]
    assert main([*argv, "--out", str(out)]) == 0
    from uavobs.simulation import Run

    run = Run.load(out / "run_moo2_sqp_seed0")
    assert run.planner["planner"] == "gradient" and run.planner["solver"] == "sqp"
    assert run.n_steps == 3 and run.feasible.all()
    assert main(["simulate", "--algorithm", "newton", "--steps", "1"]) == 2
    assert "grid, ipopt, sqp, got 'newton'" in capsys.readouterr().err


def test_runs_sharing_an_output_folder_keep_their_own_figures(tmp_path, capsys):
    out = tmp_path / "sim"
    argv = ["simulate", "--algorithm", "grid", "--steps", "2", "--out", str(out), "--quiet"]
    assert main(argv) == 0 and main([*argv, "--filter", "ukf"]) == 0
    names = sorted(p.name for p in out.iterdir())
    for tag in ("run_moo1_grid_seed0", "run_moo1_grid_seed0_ukf"):
        for f in (
            ".json",
            ".npz",
            "_summary.txt",
            "_fig11_trajectory.png",
            "_fig12_estimation.png",
        ):
            assert tag + f in names
    assert len(names) == 10


def test_version(capsys):
    import uavobs

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"uavobs {uavobs.__version__}"


def test_python_dash_m_and_the_negative_value_hint():
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-m", "uavobs", "map", "--bearing-std", "-inf"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2
    assert out.stderr == (
        "uavobs: error: argument --bearing-std: expected one argument (a value starting "
        "with '-' is given as --bearing-std=VALUE)\n"
    )
    assert main(["map", "--bearing-std=-inf"]) == 2


def test_error_line_carries_the_notes_on_one_line():
    exc = RuntimeError("boom\nsecond line")
    exc.add_note("in cell paper__g__seed0")
    assert cli._message(exc) == "boom second line (in cell paper__g__seed0)"
    assert cli._message(ValueError("plain")) == "plain"


def test_out_of_memory_is_the_machine_in_one_line(monkeypatch, capsys):
    # found by review: an out-of-memory kill of a worker was one line and exit 1, but the
    # same shortage as a MemoryError (a ulimit, no overcommit, --jobs 1) was a traceback
    def short(a):
        raise MemoryError()

    monkeypatch.setattr(cli, "_cmd_map", short)
    assert main(["map"]) == 1
    err = capsys.readouterr().err
    assert err == "uavobs: error: out of memory\n"
    one = MemoryError("Unable to allocate 16.0 GiB for an array")
    one.add_note("in cell paper__g__seed0")
    group = ExceptionGroup("1 of 2 cells failed (the others are saved)", [one])
    line, code = cli._group_line(group)
    assert code == 1 and "16.0 GiB" in line and "(in cell paper__g__seed0)" in line


@pytest.mark.parametrize("keep_going", [False, True])
def test_dead_dask_workers_are_one_line_exit_1(tmp_path, monkeypatch, capsys, keep_going):
    """A cell whose dask workers all died (KilledWorker) is the machine's trouble, as a dead
    local worker is: one line, exit 1, not a traceback (with and without --keep-going)."""
    scheduler = pytest.importorskip("distributed.scheduler")
    import uavobs.reproduce

    def reproduce(*args, **kwargs):
        exc = scheduler.KilledWorker(
            "uavobs-paper__moo1_mopso__seed0-x",
            types.SimpleNamespace(address="tcp://127.0.0.1:1"),
            3,
        )
        exc.add_note("in cell paper__moo1_mopso__seed0")
        if keep_going:
            raise ExceptionGroup("1 of 30 cells failed (the others are saved)", [exc])
        raise exc

    monkeypatch.setattr(uavobs.reproduce, "reproduce", reproduce)
    argv = ["reproduce", "--scheduler", "tcp://127.0.0.1:8786", "--out", str(tmp_path), "--quiet"]
    assert main(argv + ["--keep-going"] * keep_going) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("uavobs: error: ")
    assert "(in cell paper__moo1_mopso__seed0)" in err


def test_an_out_path_of_non_utf8_bytes_does_not_fail_a_finished_command(tmp_path, monkeypatch):
    """A folder name in bytes that are not UTF-8 reaches Python as surrogates, which a strict
    UTF-8 stdout (a UTF-8 locale) cannot print: the "wrote ..." line escapes them, instead of
    a UnicodeEncodeError (a ValueError) turning the finished map into "error", exit 2."""
    import io
    import os
    import sys

    out = os.path.join(str(tmp_path), "bad\udcffname")
    buf = io.BytesIO()
    monkeypatch.setattr(sys, "stdout", io.TextIOWrapper(buf, encoding="utf-8", errors="strict"))
    argv = ["map", "--resolution", "45", "--samples", "2", "--quiet", "--out", out]
    assert main(argv) == 0
    sys.stdout.flush()
    assert "bad\\udcffname" in buf.getvalue().decode("utf-8")
    assert os.path.isfile(os.path.join(out, "observability_map.csv"))


def test_a_reader_that_goes_away_does_not_fail_a_finished_command(tmp_path):
    # review (h_cli2): `uavobs simulate ... | head -1` ended the finished run, its files
    # written, with "uavobs: error: [Errno 32] Broken pipe" and exit 1 (or, the output
    # flushed at exit, Python's "Exception ignored ... BrokenPipeError" and exit 120)
    import os
    import subprocess
    import sys

    out = tmp_path / "o"
    argv = ["simulate", "--algorithm", "grid", "--steps", "2", "--out", str(out), "--quiet"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    p = subprocess.Popen(
        [sys.executable, "-m", "uavobs", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
    )
    p.stdout.close()  # the reader is gone before the first line
    err = p.stderr.read()
    assert p.wait() == 0, err
    assert err == b""
    assert (out / "run_moo1_grid_seed0_summary.txt").is_file()
