"""The ``uavobs`` command line. Bad input prints one line to stderr and exits 2."""

from __future__ import annotations

import argparse
import csv
import io
import math
import os
import re
import sys
import tempfile
from collections.abc import Sequence
from concurrent.futures import BrokenExecutor

from numpy.linalg import LinAlgError

__all__ = ["main"]


class UsageError(Exception):
    """A bad command-line value; printed as one line, exit code 2."""


#: the name endings of the five files `simulate` writes for a run, after its base name
_RUN_FILE_ENDS = (".json", ".npz", "_summary.txt", "_fig11_trajectory.png", "_fig12_estimation.png")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, no usage dump
        if message.endswith("expected one argument"):
            # argparse reads a value starting with "-" (other than a plain negative number
            # such as -1) as an option: say how to pass it, so the range check can answer
            option = message.split(":", 1)[0].removeprefix("argument ").split("/")[-1]
            message += f" (a value starting with '-' is given as {option}=VALUE)"
        raise UsageError(message)


def _interval(lo: float, hi: float, lo_open: bool, hi_open: bool) -> str:
    return f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"


def _float_list(
    name: str, text: str, lo: float, hi: float, lo_open: bool = False, hi_open: bool = False
) -> list[float]:
    allowed = _interval(lo, hi, lo_open, hi_open)
    out = []
    for part in text.split(","):
        try:
            v = float(part)
        except ValueError:
            raise UsageError(
                f"{name}: '{part}' is not a number (allowed: comma-separated numbers in {allowed})"
            ) from None
        if (
            not math.isfinite(v)
            or v < lo
            or v > hi
            or (lo_open and v == lo)
            or (hi_open and v == hi)
        ):
            raise UsageError(f"{name}: {part} is out of range; allowed {allowed}")
        out.append(v)
    return out


def _one_float(
    name: str, text: str, lo: float, hi: float, lo_open: bool = False, hi_open: bool = False
) -> float:
    values = _float_list(name, text, lo, hi, lo_open, hi_open)
    if len(values) != 1:
        raise UsageError(
            f"{name}: expected one number in {_interval(lo, hi, lo_open, hi_open)}, "
            f"got {len(values)} values"
        )
    return values[0]


class _Help(argparse.ArgumentDefaultsHelpFormatter):
    """Help with each option's default, where it has one worth showing."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or action.default is False:
            return action.help
        return super()._get_help_string(action)


def _build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="uavobs", description="Distributional-observability UAV planning.")
    from uavobs import __version__

    p.add_argument("--version", action="version", version=f"uavobs {__version__}")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)
    m = sub.add_parser(
        "map",
        formatter_class=_Help,
        help="Fig. 9/10 observability map (J-hat on a grid)",
    )
    m.add_argument(
        "--process-std",
        default="3",
        help="process-noise std S [m] in [0, 100], one or up to 8 comma-separated values (panels)",
    )
    m.add_argument("--bearing-std", default="0.5", help="bearing-noise std [deg], in [1e-06, 30]")
    m.add_argument("--resolution", default="1", help="grid spacing [m], in [0.1, 45]")
    m.add_argument("--samples", default="100", help="compound-eye samples m, in [2, 2000]")
    m.add_argument("--expansion", default="8", help="measurement expansion λ, in (0, 1e4]")
    m.add_argument(
        "--kernel-width",
        default="1",
        help="Gaussian kernel width β (λ-expanded bearing units, not degrees), in [1e-12, 1e6]",
    )
    m.add_argument("--error-rate", default="0.05", help="error rate a of the MMD test, in (0, 1)")
    m.add_argument("--kernel-bound", default="1", help="kernel bound B, in (0, 1e6]")
    m.add_argument("--seed", default="0", help="seed of the compound-eye samples (int >= 0)")
    m.add_argument("--out", default="out", help="output folder")
    m.add_argument("--quiet", action="store_true", help="no progress bar")

    s = sub.add_parser(
        "simulate",
        formatter_class=_Help,
        help="one closed-loop run (Fig. 8) with Figs. 11-12",
    )
    s.add_argument("--model", default="moo1", help="moo1 (MMD), moo2 (separation), moo3 (Fisher)")
    s.add_argument(
        "--algorithm",
        default="ncmowoa",
        help="ncmowoa, mopso, nsga2, moedo, nsga3, mopso_cd, grid, ipopt, sqp (the gradient "
        "planner with CasADi's SQP first, IPOPT where it fails), or the name of an installed "
        "algorithm plugin (entry-point group uavobs.algorithms)",
    )
    s.add_argument("--seed", default="0", help="master seed (int >= 0)")
    s.add_argument(
        "--filter", default="ekf", help="estimator: ekf (the paper's EKF) or ukf (unscented)"
    )
    s.add_argument(
        "--initial-estimate",
        default="scenario",
        help="filter start: scenario (its estimate_start) or random (drawn per seed from "
        "N(truth, P0))",
    )
    s.add_argument("--scenario", default=None, help="scenario TOML file (angles in degrees)")
    s.add_argument(
        "--steps", default=None, help="number of steps in [1, 1000000] (default duration / dt)"
    )
    s.add_argument("--out", default="out/simulate", help="output folder")
    s.add_argument("--quiet", action="store_true", help="no progress bar")

    r = sub.add_parser(
        "reproduce",
        formatter_class=_Help,
        help="Tables 3 and 5, Figs. 13-15 with Monte Carlo",
    )
    r.add_argument("--seeds", default="10", help="Monte Carlo seeds per planner (1..1000)")
    r.add_argument(
        "--quick",
        action="store_true",
        help="at most 3 seeds (caps --seeds), smaller GD/IGD reference",
    )
    r.add_argument("--jobs", default="2", help="local worker processes (1..256)")
    r.add_argument("--scheduler", default=None, help="dask scheduler address tcp://host:port")
    r.add_argument(
        "--worker-timeout",
        default=None,
        help="with --scheduler: seconds to wait for its first worker, in (0, 1e6] (default 60)",
    )
    r.add_argument(
        "--keep-going",
        action="store_true",
        help="a run that fails does not stop the others; the failures are reported at the "
        "end and no report is written (run again to redo only them)",
    )
    r.add_argument("--out", default="out/reproduce", help="output folder")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _out_dir(path: str) -> str:
    """Create the output folder (or check it) before any work, so a bad --out costs nothing."""
    if not path.strip():
        raise UsageError(f"--out: must be a folder path, got {path!r}")
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out: cannot create folder {path!r}: {exc.strerror}") from None
    # try a file: os.access says yes to root for folders such as /proc that take no files
    try:
        with tempfile.NamedTemporaryFile(dir=path, prefix=".uavobs-probe-"):
            pass
    except OSError as exc:
        raise UsageError(f"--out: cannot write files in folder {path!r}: {exc.strerror}") from None
    return path


def _say(text: str) -> None:
    """Print a result line to stdout. A path given in bytes that are not UTF-8 (held by Python
    as surrogates) cannot be encoded by a strict UTF-8 stdout (a UTF-8 locale, or
    PYTHONIOENCODING=utf-8): such characters are escaped, rather than the UnicodeEncodeError
    (a ValueError) ending a finished command with "error" and exit 2. A reader that has
    gone (``uavobs simulate ... | head -1``) gets no more: its BrokenPipeError (an OSError)
    ended the finished command, its files written, with "error: [Errno 32] Broken pipe"
    and exit 1; the rest of the output now goes to os.devnull (flushed here, so that the
    error is met here and not at the interpreter's exit)."""
    try:
        try:
            print(text, flush=True)
        except UnicodeEncodeError:
            enc = getattr(sys.stdout, "encoding", None) or "utf-8"
            print(text.encode(enc, "backslashreplace").decode(enc), flush=True)
    except BrokenPipeError:
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            os.close(devnull)
        except (AttributeError, OSError, ValueError):  # a stdout without a descriptor
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115  (for the rest of the process)


def _int(name: str, text: str, lo: int, hi: int) -> int:
    try:
        v = int(text)
    except ValueError:
        raise UsageError(f"{name}: '{text}' is not an integer (allowed: [{lo}, {hi}])") from None
    if not lo <= v <= hi:
        raise UsageError(f"{name}: {v} is out of range; allowed [{lo}, {hi}]")
    return v


def _cmd_map(a: argparse.Namespace) -> int:
    import numpy as np
    from tqdm import tqdm

    from uavobs._io import atomic_write_files, check_not_folders
    from uavobs.observability import MIN_KERNEL_WIDTH, observability_map
    from uavobs.plots import plot_observability_maps, png_bytes

    stds = _float_list("--process-std", a.process_std, 0.0, 100.0)
    # the scenario's own floor (its square must not underflow in radians)
    bstd = _one_float("--bearing-std", a.bearing_std, 1e-6, 30.0)
    res = _one_float("--resolution", a.resolution, 0.1, 45.0)
    m = _int("--samples", a.samples, 2, 2000)
    seed = _int("--seed", a.seed, 0, 2**63 - 1)
    lam = _one_float("--expansion", a.expansion, 0.0, 1e4, lo_open=True)
    beta = _one_float("--kernel-width", a.kernel_width, MIN_KERNEL_WIDTH, 1e6)
    rate = _one_float("--error-rate", a.error_rate, 0.0, 1.0, lo_open=True, hi_open=True)
    bound = _one_float("--kernel-bound", a.kernel_bound, 0.0, 1e6, lo_open=True)
    if len(stds) > 8:
        raise UsageError(f"--process-std: at most 8 values, got {len(stds)}")
    _out_dir(a.out)
    csv_path = os.path.join(a.out, "observability_map.csv")
    png_path = os.path.join(a.out, "observability_map.png")
    check_not_folders([csv_path, png_path], "--out")  # before the map, not after it
    maps = []
    bar = tqdm(total=None, desc="map", unit="cell", disable=a.quiet or not sys.stderr.isatty())
    for s in stds:

        def progress(done: int, total: int, _bar=bar) -> None:
            if _bar.total is None or _bar.total < total * len(stds):
                _bar.total = total * len(stds)
            _bar.update(done - getattr(_bar, "_last", 0))
            _bar._last = 0 if done == total else done

        maps.append(
            observability_map(
                process_std=s,
                bearing_std=math.radians(bstd),
                resolution=res,
                m=m,
                expansion=lam,
                beta=beta,
                error_rate=rate,
                kernel_bound=bound,
                rng=np.random.default_rng(seed),
                progress=progress,
            )
        )
    bar.close()
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["x", "y", "J", "process_std", "bearing_std"])
    for mp in maps:
        gx, gy = np.meshgrid(mp.xs, mp.ys)
        for x, y, j in zip(gx.ravel(), gy.ravel(), mp.J.ravel(), strict=True):
            w.writerow([f"{x:g}", f"{y:g}", f"{j:.6g}", f"{mp.process_std:g}", f"{bstd:g}"])
    png = png_bytes(plot_observability_maps(maps), dpi=120)
    atomic_write_files({csv_path: buf.getvalue(), png_path: png}, remove_stale=True)
    for mp in maps:
        _say(
            f"process std {mp.process_std:g} m, bearing std {bstd:g} deg: "
            f"unobservable {mp.unobservable.mean() * 100:.1f} % of {mp.J.size} cells"
        )
    _say(f"wrote {csv_path} and {png_path}")
    return 0


def _load_scenario(path: str | None):
    from uavobs.scenario import Scenario

    if path is None:
        return Scenario.paper()
    return Scenario.from_toml(path)


def _planner(model: str, algorithm: str):
    from uavobs.algorithms.registry import ALGORITHMS
    from uavobs.planners import MODEL_OBJECTIVE, GridPlanner, ParetoPlanner

    model = model.lower()
    if model not in MODEL_OBJECTIVE:
        raise UsageError(f"--model: must be one of {', '.join(MODEL_OBJECTIVE)}, got {model!r}")
    algorithm = algorithm.lower()
    if algorithm == "grid":
        return GridPlanner(objective=model, n=61)
    if algorithm in ("ipopt", "sqp"):
        from uavobs.planners import GradientPlanner

        return GradientPlanner(objective=model, solver=algorithm)
    if algorithm not in ALGORITHMS:
        raise UsageError(
            f"--algorithm: must be one of {', '.join([*ALGORITHMS, 'grid', 'ipopt', 'sqp'])}"
            f", got {algorithm!r}"
        )
    return ParetoPlanner(algorithm=algorithm, objective=model)


def _cmd_simulate(a: argparse.Namespace) -> int:
    from tqdm import tqdm

    from uavobs._io import atomic_write_files, check_not_folders
    from uavobs.plots import plot_estimation, plot_trajectory_and_turn_rate, png_bytes
    from uavobs.simulation import FILTERS, INITIAL_ESTIMATES, simulate

    seed = _int("--seed", a.seed, 0, 2**63 - 1)
    a.filter, a.model, a.algorithm = a.filter.lower(), a.model.lower(), a.algorithm.lower()
    if a.filter not in FILTERS:
        raise UsageError(f"--filter: must be {' or '.join(FILTERS)}, got {a.filter!r}")
    initial = a.initial_estimate.lower()
    if initial not in INITIAL_ESTIMATES:
        raise UsageError(
            f"--initial-estimate: must be {' or '.join(INITIAL_ESTIMATES)}, "
            f"got {a.initial_estimate!r}"
        )
    sc = _load_scenario(a.scenario)
    steps = None if a.steps is None else _int("--steps", a.steps, 1, 1_000_000)
    planner = _planner(a.model, a.algorithm)
    _out_dir(a.out)
    suffix = ("" if a.filter == "ekf" else f"_{a.filter}") + (
        "" if initial == "scenario" else "_random_start"
    )
    base = os.path.join(a.out, f"run_{a.model}_{a.algorithm}_seed{seed}{suffix}")
    # the five files' names, checked before the run rather than after it
    check_not_folders([base + end for end in _RUN_FILE_ENDS], "--out")
    total = steps or sc.n_steps
    bar = tqdm(
        total=total,
        desc=f"{a.model}/{a.algorithm}",
        unit="step",
        disable=a.quiet or not sys.stderr.isatty(),
    )
    run = simulate(
        sc,
        planner,
        seed=seed,
        steps=steps,
        progress=lambda done, tot: bar.update(1),
        filter=a.filter,
        initial_estimate=initial,
    )
    bar.close()
    # every file of the run carries its name, so runs of other models, algorithms, seeds or
    # filters sharing --out never overwrite each other; the five files land as one set
    files = run.files(base)
    files[f"{base}_fig11_trajectory.png"] = png_bytes(plot_trajectory_and_turn_rate(run))
    from uavobs.pcrlb import BoundUndefined, pcrlb_localization

    try:
        pcrlb = pcrlb_localization(run)
    except BoundUndefined as exc:  # the run is fine; its figure is drawn without the bound
        pcrlb = None
        print(f"uavobs: note: {exc}; Fig. 12 is drawn without it", file=sys.stderr)
    files[f"{base}_fig12_estimation.png"] = png_bytes(plot_estimation(run, pcrlb=pcrlb))
    s = run.summary()
    text = "\n".join(
        [
            f"model {a.model}, algorithm {a.algorithm}, seed {seed}, {run.n_steps} steps, "
            + ("" if a.filter == "ekf" else f"filter {a.filter}, ")
            + ("" if initial == "scenario" else "initial estimate drawn from N(truth, P0), ")
            + f"{s['mean_step_time_s'] * 1e3:.1f} ms/step",
            f"final localization error {s['final_localization_error_m']:.3f} m, final bias "
            f"error {s['final_bias_error_deg']:.4f} deg ({s['final_bias_error_rad']:.2e} rad)",
            f"ITAE/1e3: localization {s['itae_localization'] / 1e3:.3f}, bias "
            f"{s['itae_bias_deg'] / 1e3:.3f} (deg) = {s['itae_bias_rad'] / 1e3:.4f} (rad), "
            "observability "
            + (
                f"{s['itae_observability'] / 1e3:.3f}"
                if s["itae_observability"] is not None
                else "n/a (a step's J-hat is not finite)"
            ),
        ]
    )
    files[f"{base}_summary.txt"] = (text + "\n").encode("utf-8")
    atomic_write_files(files, remove_stale=True)
    _say(text)
    _say(f"wrote {base}{', '.join(_RUN_FILE_ENDS)}")
    return 0


def _cmd_reproduce(a: argparse.Namespace) -> int:
    from tqdm import tqdm

    from uavobs._io import check_not_folders
    from uavobs.experiments import LOCK_NAME, WORKER_TIMEOUT
    from uavobs.reproduce import REPORT_FILES, reproduce

    seeds = _int("--seeds", a.seeds, 1, 1000)
    jobs = _int("--jobs", a.jobs, 1, 256)
    if a.scheduler is not None:
        # tcp only: a tls:// scheduler needs a security configuration this CLI cannot take
        m = re.fullmatch(r"tcp://(\[[0-9A-Fa-f:.]+\]|[^\s/:\[\]]+):(\d+)", a.scheduler)
        if m is None or not 1 <= int(m.group(2)) <= 65535:
            raise UsageError(
                "--scheduler: expected an address tcp://host:port with a port in "
                f"[1, 65535], got {a.scheduler!r}"
            )
    worker_timeout = WORKER_TIMEOUT
    if a.worker_timeout is not None:
        if a.scheduler is None:
            raise UsageError("--worker-timeout: only with --scheduler")
        worker_timeout = _one_float("--worker-timeout", a.worker_timeout, 0.0, 1e6, lo_open=True)
    _out_dir(a.out)
    # the sweep's folder too: a file (or a link to nothing) named runs was the library's
    # "out_dir: ..." or "[Errno 17] File exists" (exit 1), naming no option
    _out_dir(os.path.join(a.out, "runs"))
    # named by the option here, before any work (the library names its parameter, out_dir):
    # the report's files and the lock of the sweep into its runs folder
    in_out = [os.path.join(a.out, n) for n in REPORT_FILES]
    check_not_folders([*in_out, os.path.join(a.out, "runs", LOCK_NAME)], "--out")
    show = not a.quiet and sys.stderr.isatty()
    bars: dict[str, tqdm] = {}
    units = {"runs": "run", "front quality": "step", "local optima": "model"}

    def phase(name: str, done: int, total: int) -> None:
        # one bar per phase, closed when its phase is done (or the next one starts), so a
        # finished bar is not redrawn under the log lines that follow
        if name not in bars:
            for b in bars.values():
                b.close()
            bars[name] = tqdm(total=total, desc=name, unit=units.get(name, "it"), disable=not show)
        bar = bars[name]  # a closed bar is disabled: updating it draws nothing
        bar.total = total
        bar.n = done
        bar.refresh()
        if total and done >= total:
            bar.close()

    def progress(done: int, total: int) -> None:
        phase("runs", done, total)

    def log(msg: str) -> None:
        if not a.quiet:
            tqdm.write(msg, file=sys.stderr)

    res = reproduce(
        a.out,
        seeds=seeds,
        quick=a.quick,
        jobs=jobs,
        scheduler=a.scheduler,
        progress=progress,
        log=log,
        phase_progress=phase,
        errors="continue" if a.keep_going else "raise",
        worker_timeout=worker_timeout,
    )
    for b in bars.values():
        b.close()
    _say("\n".join(res["claims"]))
    _say(f"wrote {os.path.join(a.out, 'report.md')}, tables (CSV) and figures in {a.out}")
    return 0


class _Terminated(BaseException):
    """SIGTERM, raised in the main thread so that cleanups (temporary files) run."""


def _raise_terminated(signum: int, frame: object) -> None:
    raise _Terminated


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``uavobs``; returns the exit code."""
    import signal
    import threading

    # SIGTERM (kill, timeout, a cluster's pre-emption) ends the run as Ctrl-C does: the
    # writers' cleanups run, then exit 143; the handler is the caller's again on return
    main_thread = threading.current_thread() is threading.main_thread()
    if main_thread:
        old_term = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        return _main(argv)
    except _Terminated:
        print("uavobs: terminated", file=sys.stderr)
        return 143
    finally:
        if main_thread:
            # None: the old handler was not set from Python, i.e. the default one
            signal.signal(signal.SIGTERM, signal.SIG_DFL if old_term is None else old_term)


def _message(exc: BaseException) -> str:
    """The error's text on one line, with its notes (e.g. the sweep cell it happened in)."""
    said = str(exc) or ("out of memory" if isinstance(exc, MemoryError) else type(exc).__name__)
    text = " ".join([said, *(f"({n})" for n in getattr(exc, "__notes__", ()))])
    return " ".join(text.split())


_INPUT_ERRORS = (UsageError, ValueError)
# BrokenExecutor: a local worker process died (a crash, an out-of-memory kill); MemoryError:
# the same shortage where the allocation fails instead (a ulimit, no overcommit, jobs=1)
_MACHINE_ERRORS = (OSError, ArithmeticError, ImportError, BrokenExecutor, MemoryError)


def _machine_errors() -> tuple[type[BaseException], ...]:
    """`_MACHINE_ERRORS` and, where dask.distributed is loaded (a ``--scheduler`` run), its
    KilledWorker: the workers that ran a cell died (a crash, an out-of-memory kill), the
    cluster's counterpart of a local pool's BrokenExecutor. Looked up, not imported: the
    command line does not load dask for a local run."""
    killed = getattr(sys.modules.get("distributed.scheduler"), "KilledWorker", None)
    if isinstance(killed, type) and issubclass(killed, BaseException):
        return (*_MACHINE_ERRORS, killed)
    return _MACHINE_ERRORS


def _group_line(group: BaseExceptionGroup) -> tuple[str, int] | None:
    """One line and the exit code for the cells a ``--keep-going`` sweep lost: exit 2 if all
    were bad input, 1 if each was bad input, the machine or a numerical failure; None (a
    traceback) if any was something else, a bug."""
    errs = list(group.exceptions)
    # LinAlgError: a ValueError from numpy 2 on, an Exception before
    if not all(isinstance(e, (*_INPUT_ERRORS, *_machine_errors(), LinAlgError)) for e in errs):
        return None
    bad_input = all(isinstance(e, _INPUT_ERRORS) and not isinstance(e, LinAlgError) for e in errs)

    def text(e: BaseException) -> str:  # as the single error's line says it
        return ("numerical failure: " if isinstance(e, LinAlgError) else "") + _message(e)

    # a bad value fails again until it is fixed; the machine's trouble may pass
    them = "it" if len(errs) == 1 else "them"
    after = (
        f"fix the input and run again to redo {them}" if bad_input else f"run again to redo {them}"
    )
    if len(errs) == 1:
        line = f"{group.message}: {text(errs[0])}; {after}"
    else:
        kinds = ", ".join(sorted({type(e).__name__ for e in errs[1:]}))
        line = (
            f"{group.message}; the first: {text(errs[0])}; and {len(errs) - 1} more "
            f"({kinds}); {after}"
        )
    return line, 2 if bad_input else 1


def _main(argv: Sequence[str] | None) -> int:
    parser = _build_parser()
    try:
        a = parser.parse_args(argv)
        if "matplotlib.pyplot" not in sys.modules:
            import matplotlib

            # the figures are files: no window on any machine; a caller that has drawn
            # already (a notebook calling main) keeps its own backend
            matplotlib.use("Agg")
        if a.command is None:
            raise UsageError("a command is required: map, simulate, reproduce")
        if a.command == "map":
            return _cmd_map(a)
        if a.command == "simulate":
            return _cmd_simulate(a)
        if a.command == "reproduce":
            return _cmd_reproduce(a)
        raise UsageError(f"unknown command {a.command!r}")
    except LinAlgError as exc:  # a ValueError to numpy, but a numerical failure, not input
        print(f"uavobs: error: numerical failure: {_message(exc)}", file=sys.stderr)
        return 1
    except (UsageError, ValueError) as exc:  # bad input; anything else is a bug: traceback
        print(f"uavobs: error: {_message(exc)}", file=sys.stderr)
        return 2
    # the machine, not the input (a full disk, a vanished folder, an optional package that is
    # missing), or a numerical failure of the run (FilterDivergence)
    except _machine_errors() as exc:  # ImportError: an optional package; BrokenExecutor: a worker
        print(f"uavobs: error: {_message(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("uavobs: interrupted", file=sys.stderr)
        return 130
    except ExceptionGroup as group:  # reproduce --keep-going: the cells that failed
        line = _group_line(group)
        if line is None:
            raise
        print(f"uavobs: error: {line[0]}", file=sys.stderr)
        return line[1]


if __name__ == "__main__":
    sys.exit(main())
