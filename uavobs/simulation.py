"""The closed loop of the paper's Fig. 8 (section 4.3) and its record, ``Run``.

For k = 0..K-1: build the step problem from (p_k, theta_{k-1}, x-hat, P) -> planner ->
u_k -> move with process noise -> measure Z_{k+1} from the true target -> EKF update ->
record. theta_{k-1} is the paper's name (eq. 1) for the heading before u_k; the record
stores it as ``Run.headings[k]``, index k being the state's. One master seed spawns
independent streams for the process noise, the measurement noise, the planner's
compound-eye samples and the algorithm, so that changing the planner does not change the
noise the UAV meets.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import time
import zipfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypedDict

import numpy as np

from uavobs._checks import is_integer
from uavobs._io import atomic_write_files
from uavobs._itae import itae
from uavobs.dynamics import step as move
from uavobs.estimation import BiasEKF, BiasUKF, FilterDivergence, nees
from uavobs.planners import Planner, StepState
from uavobs.scenario import Scenario
from uavobs.sensing import measure_bearing, wrap

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["simulate", "Run", "RunSummary", "RUN_FORMAT", "streams", "INITIAL_ESTIMATES"]

RUN_FORMAT = "uavobs.run/1"


class RunSummary(TypedDict):
    """What `Run.summary` returns (a plain dict at run time): final errors and ITAE values."""

    final_localization_error_m: float
    final_bias_error_rad: float
    final_bias_error_deg: float
    itae_localization: float
    itae_bias_rad: float
    itae_bias_deg: float
    itae_observability: float | None  # None when a step's J-hat is not finite
    mean_step_time_s: float
    infeasible_steps: int


FILTERS: dict[str, type[BiasEKF]] = {"ekf": BiasEKF, "ukf": BiasUKF}
"""Estimators ``simulate(filter=...)`` accepts: the paper's EKF and the unscented variant."""

# Arrays of a Run: name -> (description, unit). State series have K + 1 rows (index 0 is
# the initial state), per-step decision series K rows.
ARRAYS: dict[str, tuple[str, str]] = {
    "time": ("time of each state, t_k = k dt", "s"),
    "positions": ("executed UAV positions p_k", "m"),
    "headings": (
        "heading of state k, before control u_k (the paper's theta_{k-1}); index 0 = initial",
        "rad",
    ),
    "estimates": ("EKF estimates [x_T1, x_T2, b]", "m, m, rad"),
    "covariances": ("EKF covariances", "m², rad²"),
    "localization_error": ("||x-hat_T - x_T||", "m"),
    "bias_error": ("|wrap(b-hat - b)|", "rad"),
    "nees": ("normalised estimation error squared", "-"),
    "controls": ("chosen controls u_k = (V, turn rate)", "m/s, rad/s"),
    "measurements": ("bearing Z_{k+1} after step k", "rad"),
    "innovations": ("wrapped EKF innovation after step k", "rad"),
    "nis": ("normalised innovation squared after step k", "-"),
    "f1": ("chosen control's f1 = (||x-hat - p+|| - r_safe)²", "m²"),
    "f2": ("chosen control's f2 (J-hat, 1/sigma² or -log det)", "-"),
    "j_hat": ("chosen control's J-hat (for every model)", "-"),
    "front_size": ("size of the first front the control was picked from", "-"),
    "feasible": ("whether the chosen control satisfied the barrier", "-"),
    "n_evals": ("objective evaluations spent on the step", "-"),
    "step_time": ("wall time of the planner on the step", "s"),
    "solver_failures": ("failed solver calls on the step (gradient planners; 0 otherwise)", "-"),
    "fallbacks": ("whether the planner fell back to a recovery path on the step", "-"),
}


def streams(seed: int) -> dict[str, np.random.SeedSequence]:
    """The independent streams of one master ``seed`` (SeedSequence.spawn): process and
    measurement noise, the compound-eye samples, the algorithms' seeds and the initial
    estimate (``simulate(initial_estimate="random")``). Spawned children depend only on
    their index, so the fifth stream left the first four as they were."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed: must be an integer >= 0, got {seed!r}")
    ss = np.random.SeedSequence(int(seed))
    proc, meas, samp, algo, init = ss.spawn(5)
    return {
        "process": proc,
        "measurement": meas,
        "samples": samp,
        "algorithm": algo,
        "initial": init,
    }


def step_seed(samples: np.random.SeedSequence, k: int) -> np.random.SeedSequence:
    """``samples.spawn(K)[k]`` for a stream that has spawned nothing yet (as `streams` gives
    it), made alone: the seed of step k's compound-eye samples. Spawning all K to use one
    cost O(K) per step state (0.84 s at K = 100,000) and K objects held during a run."""
    return np.random.SeedSequence(
        samples.entropy,
        spawn_key=(*samples.spawn_key, samples.n_children_spawned + int(k)),
        pool_size=samples.pool_size,
    )


INITIAL_ESTIMATES = ("scenario", "random")
"""``simulate``'s initial estimates: the scenario's ``estimate_start`` (the paper's fixed
start), or one drawn per seed from N(truth, P0), the set-up of a NEES Monte Carlo test."""


def check_run_options(**options: Any) -> None:
    """ValueError naming the option unless ``filter`` is one of `FILTERS` and
    ``initial_estimate`` one of `INITIAL_ESTIMATES` (those given; the check ``simulate``
    and sweep specs share)."""
    allowed = {"filter": tuple(FILTERS), "initial_estimate": INITIAL_ESTIMATES}
    for name, value in options.items():
        if value not in allowed[name]:
            raise ValueError(
                f"{name}: must be one of {', '.join(map(repr, allowed[name]))}, got {value!r}"
            )


_PLAN_FIELDS = ("control", "objectives", "j_hat", "front_size", "feasible")
"""What the loop reads of a plan; ``n_evals`` (0) and ``info`` ({}) may be left out."""


def _checked_plan(plan: Any, scenario: Scenario, k: int, planner: Any) -> np.ndarray:
    """``plan.control`` as a (2,) float array once the plan is checked, or an error naming
    the planner and step: the plan has the `_PLAN_FIELDS`, its control is finite and inside
    the scenario's bounds (the speed limits and the turn-rate limit of eq. 3; the closed
    loop does not clip), its objectives are 2 numbers and its J-hat one (NaN allowed),
    ``front_size`` an integer >= 1, ``feasible`` a bool, ``n_evals`` (if given) an integer
    >= 0 and ``info`` (if given) a dict whose ``solver_failures`` is an integer >= 0."""
    who = f"planner {type(planner).__name__} at step {k}"
    missing = [f for f in _PLAN_FIELDS if not hasattr(plan, f)]
    if missing:
        raise TypeError(
            f"{who}: plan() must return a uavobs.planners.Plan (or an object with its "
            f"fields); missing {', '.join(missing)} in {plan!r}"
        )
    try:
        u = np.asarray(plan.control, dtype=float)
    except (TypeError, ValueError):
        u = np.full(0, np.nan)
    if u.shape != (2,) or not np.all(np.isfinite(u)):
        raise ValueError(
            f"{who}: Plan.control must be 2 finite numbers (V [m/s], turn rate [rad/s]), "
            f"got {plan.control!r}"
        )
    lo, hi = scenario.xl, scenario.xu
    slack = 1e-9 * np.maximum(1.0, np.abs(hi - lo))
    if np.any(u < lo - slack) or np.any(u > hi + slack):
        raise ValueError(
            f"{who}: Plan.control {u.tolist()} is outside the bounds V in "
            f"[{lo[0]:g}, {hi[0]:g}] m/s, turn rate in [{lo[1]:g}, {hi[1]:g}] rad/s"
        )
    if (
        np.shape(plan.objectives) != (2,)
        or np.ndim(plan.j_hat) != 0
        or not _real_array(plan.objectives)
        or not _real_array(plan.j_hat)
    ):
        raise ValueError(
            f"{who}: Plan.objectives must be 2 numbers (f1, f2) and Plan.j_hat one number "
            f"(NaN where not computed), got {plan.objectives!r} and {plan.j_hat!r}"
        )
    # what the record stores as integers and bools: refused, not truncated (2.5 -> 2) or
    # read by truth value ("no" -> True), and not left to numpy's errors, which name nothing
    if not is_integer(plan.front_size) or plan.front_size < 1:
        raise ValueError(
            f"{who}: Plan.front_size must be an integer >= 1 (the size of the front the "
            f"control was picked from), got {plan.front_size!r}"
        )
    if not isinstance(plan.feasible, bool | np.bool_):
        raise ValueError(
            f"{who}: Plan.feasible must be True or False (whether the control meets the "
            f"barrier g >= 0), got {plan.feasible!r}"
        )
    n_evals = getattr(plan, "n_evals", 0)
    if not is_integer(n_evals) or n_evals < 0:
        raise ValueError(f"{who}: Plan.n_evals must be an integer >= 0, got {n_evals!r}")
    info = getattr(plan, "info", None)
    if info is not None and not isinstance(info, Mapping):
        raise ValueError(f"{who}: Plan.info must be a dict (or None), got {info!r}")
    failures = (info or {}).get("solver_failures", 0)
    if not is_integer(failures) or failures < 0:
        raise ValueError(
            f"{who}: Plan.info['solver_failures'] must be an integer >= 0, got {failures!r}"
        )
    return u


def _real_array(value: Any) -> bool:
    """True when ``value`` is a real number or an array of them (NaN and inf included; not
    strings, None, bools or complex numbers, which the record's float arrays would turn
    into an error naming nothing, or silently into NaN or 0/1)."""
    try:
        a = np.asarray(value)
    except (TypeError, ValueError):
        return False
    return a.dtype.kind in "iuf"


@dataclass(eq=False)  # == is identity: fields hold arrays (== raised)
class Run:
    """One closed-loop run: per-step arrays under plain names, plus its metadata.

    Each array is an attribute (``run.localization_error``) and an entry of ``run.arrays``;
    `ARRAYS` gives every name with its description and unit (also in the saved .json).
    State series (``time``, ``positions``, ``headings``, ``estimates``, ``covariances``,
    ``localization_error``, ``bias_error``, ``nees``) have K + 1 rows, index 0 the start;
    step series (``controls``, ``measurements``, ``innovations``, ``nis``, ``f1``, ``f2``,
    ``j_hat``, ``front_size``, ``feasible``, ``n_evals``, ``step_time``,
    ``solver_failures``, ``fallbacks``) have K. ``planner`` is the planner's
    ``describe()``, ``meta`` the run options (and a sweep cell's names).
    """

    scenario: Scenario
    seed: int
    planner: dict[str, Any]
    arrays: dict[str, np.ndarray] = field(repr=False)
    meta: dict[str, Any] = field(default_factory=dict)

    def __getattr__(self, name: str) -> np.ndarray:
        arrays = self.__dict__.get("arrays")
        if arrays is not None and name in arrays:
            return arrays[name]
        if arrays is None or name.startswith("__"):
            raise AttributeError(name)  # pickle's and copy's probes, and a half-built Run
        raise AttributeError(f"Run has no array or attribute {name!r}; arrays: {', '.join(arrays)}")

    @property
    def n_steps(self) -> int:
        """Number of executed steps K."""
        return len(self.arrays["controls"])

    def state(self, k: int) -> StepState:
        """The planner's view at step k of this run (same seeds), to re-solve that step."""
        K = self.n_steps
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or not 0 <= k < K:
            raise ValueError(f"k: must be an integer in [0, {K - 1}], got {k!r}")
        st = streams(self.seed)
        algo_seeds = np.random.default_rng(st["algorithm"]).integers(0, 2**31 - 1, size=K)
        a = self.arrays
        return StepState(
            scenario=self.scenario,
            k=k,
            position=a["positions"][k].copy(),
            heading=float(a["headings"][k]),
            estimate=a["estimates"][k].copy(),
            covariance=a["covariances"][k].copy(),
            samples_seed=step_seed(st["samples"], k),
            algorithm_seed=int(algo_seeds[k]),
        )

    def summary(self) -> RunSummary:
        """Final errors and ITAE values (ITAE with t_k = k dt over the K + 1 states);
        ``itae_observability`` is None when a step's ``j_hat`` is not finite (a planner that
        does not compute J-hat reports NaN)."""
        dt = self.scenario.dt
        le, be = self.arrays["localization_error"], self.arrays["bias_error"]
        j = self.arrays["j_hat"]
        return {
            "final_localization_error_m": float(le[-1]),
            "final_bias_error_rad": float(be[-1]),
            "final_bias_error_deg": float(math.degrees(be[-1])),
            "itae_localization": itae(le, dt),
            "itae_bias_rad": itae(be, dt),
            "itae_bias_deg": itae(np.degrees(be), dt),
            # J-hat belongs to step k's move, t_{k+1} = (k + 1) dt; None when the planner
            # reported no J-hat (NaN) on some step
            "itae_observability": itae(j, dt, t0=dt) if np.all(np.isfinite(j)) else None,
            "mean_step_time_s": float(np.mean(self.arrays["step_time"])),
            "infeasible_steps": int(np.sum(~self.arrays["feasible"].astype(bool))),
        }

    # ---------------------------------------------------------------- persistence
    def _json(self) -> dict[str, Any]:
        return {
            "format": RUN_FORMAT,
            "seed": self.seed,
            "planner": self.planner,
            "scenario": self.scenario.to_dict(degrees=False),
            "meta": self.meta,
            "summary": self.summary(),
            "arrays": {
                k: {"description": d, "unit": u} for k, (d, u) in ARRAYS.items() if k in self.arrays
            },
        }

    def save(self, path: str | os.PathLike) -> tuple[str, str]:
        """Write ``path.json`` (metadata) and ``path.npz`` (arrays), each atomically.

        No pickle: the arrays are plain numeric and ``load`` reads them with
        ``allow_pickle=False``. Both files are built in memory and written as one set
        (`uavobs._io.atomic_write_files`: both land, or neither changes), and the .json
        records the SHA-256 of the .npz, so ``load`` recognises a .json whose arrays were
        replaced by another save. Returns the two paths.
        """
        base = _run_base(path)
        atomic_write_files(self.files(base))
        return base + ".json", base + ".npz"

    def files(self, path: str | os.PathLike) -> dict[str, bytes]:
        """The bytes `save` writes, by file name: ``{path.npz: ..., path.json: ...}`` (for a
        caller that writes them together with other files, `uavobs._io.atomic_write_files`)."""
        base = _run_base(path)
        arrays = _savable_arrays(self.arrays)
        buf = io.BytesIO()
        # (numpy's stubs let a ** mapping fill allow_pickle; `_savable_arrays` refuses the name)
        np.savez_compressed(buf, **arrays)  # type: ignore[arg-type]
        data = buf.getvalue()
        doc = self._json()
        doc["npz_sha256"] = hashlib.sha256(data).hexdigest()
        text = json.dumps(doc, indent=1, sort_keys=True, default=json_value)
        return {base + ".npz": data, base + ".json": text.encode("utf-8")}

    @classmethod
    def load(cls, path: str | os.PathLike) -> Run:
        """Read a run written by ``save`` (give the base path or either file); a ValueError
        naming the file when it is not a whole, well-formed run (an array missing, or of
        another type or shape than a run of its step count has, a field of the wrong type)."""
        base = _run_base(path)
        return _run_from(base, *_read_run_files(base))

    @staticmethod
    def saved_metadata(path: str | os.PathLike) -> dict[str, Any] | None:
        """The .json document of a complete saved run (both files, from the same save), or
        None when either file is missing, unreadable or from another save."""
        try:
            return _read_run_files(_run_base(path))[0]
        except (OSError, ValueError):
            return None

    @staticmethod
    def is_complete(path: str | os.PathLike) -> bool:
        """True when ``path.json`` and ``path.npz`` exist and belong to the same save."""
        return Run.saved_metadata(path) is not None

    def to_frame(self) -> pd.DataFrame:
        """A pandas DataFrame with one row per executed step k = 1..K (state after step k).

        Needs pandas (``pip install "uavobs[pandas]"``).
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError(
                'Run.to_frame needs pandas: pip install "uavobs[pandas]" (or pandas)'
            ) from None

        a = self.arrays
        return pd.DataFrame(
            {
                "k": np.arange(1, self.n_steps + 1),
                "t": a["time"][1:],
                "x": a["positions"][1:, 0],
                "y": a["positions"][1:, 1],
                "heading": a["headings"][1:],
                "speed": a["controls"][:, 0],
                "turn_rate": a["controls"][:, 1],
                "est_x": a["estimates"][1:, 0],
                "est_y": a["estimates"][1:, 1],
                "est_bias": a["estimates"][1:, 2],
                "sigma_x": np.sqrt(a["covariances"][1:, 0, 0]),
                "sigma_y": np.sqrt(a["covariances"][1:, 1, 1]),
                "sigma_bias": np.sqrt(a["covariances"][1:, 2, 2]),
                "localization_error": a["localization_error"][1:],
                "bias_error": a["bias_error"][1:],
                "measurement": a["measurements"],
                "innovation": a["innovations"],
                "f1": a["f1"],
                "f2": a["f2"],
                "j_hat": a["j_hat"],
                "front_size": a["front_size"],
                "nees": a["nees"][1:],
                "nis": a["nis"],
                "step_time": a["step_time"],
            }
        )


# names np.savez_compressed takes as its own arguments: an array so named is not an array
_SAVEZ_ARGUMENTS = ("file", "allow_pickle")


def _savable_arrays(arrays: dict[str, Any]) -> dict[str, np.ndarray]:
    """``arrays`` as `Run.files` writes them; ValueError naming an array that `Run.load`
    could not read back: one of object dtype (np.savez pickles it, and ``load`` reads with
    ``allow_pickle=False``), or named as one of np.savez's own arguments (``file``, which
    raised numpy's "got multiple values for argument 'file'", or ``allow_pickle``)."""
    out = {}
    for name, value in arrays.items():
        if not isinstance(name, str) or name in _SAVEZ_ARGUMENTS:
            raise ValueError(
                f"Run.save: an array cannot be named {name!r} (names are strings other "
                f"than {', '.join(map(repr, _SAVEZ_ARGUMENTS))})"
            )
        a = np.asanyarray(value)
        if a.dtype.hasobject:
            raise ValueError(
                f"Run.save: array {name!r} has dtype {a.dtype}, which only pickle can write "
                "and Run.load does not read (no pickle); give it a numeric, bool or string dtype"
            )
        out[name] = a
    return out


def _run_base(path: str | os.PathLike) -> str:
    """The base path of a run's two files (``x``, ``x.json`` or ``x.npz`` -> ``x``)."""
    base = os.fspath(path)
    for suffix in (".json", ".npz"):
        if base.endswith(suffix):
            base = base[: -len(suffix)]
    if not os.path.basename(base):
        raise ValueError(f"path: must name the run's files (a base name), got {os.fspath(path)!r}")
    return base


# the shape of each array of a Run after its first axis, which has K + 1 rows for the state
# series and K for the step series (K = len(controls))
_STATE_SHAPES: dict[str, tuple[int, ...]] = {
    "time": (),
    "positions": (2,),
    "headings": (),
    "estimates": (3,),
    "covariances": (3, 3),
    "localization_error": (),
    "bias_error": (),
    "nees": (),
}
_STEP_SHAPES: dict[str, tuple[int, ...]] = {
    k: ((2,) if k == "controls" else ()) for k in ARRAYS if k not in _STATE_SHAPES
}
_OPTIONAL_ARRAYS = ("solver_failures", "fallbacks")  # not in runs saved before 0778953


def _run_from(base: str, meta: dict[str, Any], data: bytes) -> Run:
    """The `Run` of the checked .json document ``meta`` and the .npz bytes ``data``
    (`_read_run_files`); ValueError naming the file for anything a run cannot be."""
    import zlib

    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise ValueError(f"{base}.npz: not readable as a uavobs run ({exc})") from None
    missing = [k for k in ARRAYS if k not in arrays and k not in _OPTIONAL_ARRAYS]
    if missing:
        raise ValueError(f"{base}.npz: not a complete uavobs run (no {', '.join(missing)})")
    c = arrays["controls"]
    K = c.shape[0] if c.ndim == 2 else 0
    for name, a in arrays.items():
        if name in _STATE_SHAPES:
            want = (K + 1, *_STATE_SHAPES[name])
        elif name in _STEP_SHAPES:
            want = (K, *_STEP_SHAPES[name])
        else:
            continue  # an array of the caller's own
        if a.dtype.kind not in "biuf" or a.shape != want or (name == "controls" and K < 1):
            raise ValueError(
                f"{base}.npz: {name} is a {a.dtype} array of shape {a.shape}; a run of "
                f"{c.shape[0] if c.ndim else 0} steps (the rows of controls) has a numeric "
                f"one of shape {want}"
            )
    seed = meta["seed"]
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"{base}.json: seed must be an integer >= 0, got {seed!r}")
    extra = meta.get("meta")
    extra = {} if extra is None else extra  # no "meta", or null: none recorded
    for name, value in (("planner", meta["planner"]), ("meta", extra)):
        if not isinstance(value, dict):
            raise ValueError(f"{base}.json: {name} must be a mapping, got {type(value).__name__}")
    try:
        sc = Scenario.from_dict(meta["scenario"], degrees=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{base}.json: {exc}") from None
    return Run(scenario=sc, seed=seed, planner=meta["planner"], arrays=arrays, meta=extra)


def _read_regular(path: str) -> bytes:
    """The bytes of ``path``; ValueError unless it is a regular file (a FIFO under a result's
    name blocked the read for ever, a link to a device such as /dev/zero never ended it)."""
    import stat

    # O_BINARY: on Windows os.open opens in text mode (CR LF read as LF, Ctrl-Z ends the
    # read); O_NONBLOCK (POSIX): a FIFO opens at once instead of waiting for a writer
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    fd = os.open(path, flags)
    try:  # checked on the descriptor, before fdopen (which refuses a folder by fd number)
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise ValueError(f"{path}: not a regular file, so not a saved run")
        fh = os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
    with fh:
        return fh.read()


def _read_run_files(base: str) -> tuple[dict[str, Any], bytes]:
    """Read and check ``base.json`` and the bytes of ``base.npz``; ValueError if they differ."""
    text = _read_regular(base + ".json")
    try:
        meta = json.loads(text.decode("utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as exc:
        raise ValueError(f"{base}.json: not readable as a uavobs run ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != RUN_FORMAT:
        found = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
        raise ValueError(f"{base}.json: not a uavobs run (format {found!r})")
    missing = [k for k in ("scenario", "seed", "planner") if k not in meta]
    if missing:
        raise ValueError(f"{base}.json: not a complete uavobs run (no {', '.join(missing)})")
    data = _read_regular(base + ".npz")
    digest = meta.get("npz_sha256")  # absent in runs saved before it was recorded
    if digest is not None and hashlib.sha256(data).hexdigest() != digest:
        raise ValueError(
            f"{base}.npz does not belong to {base}.json (their save was interrupted or "
            "another save replaced one of them)"
        )
    return meta, data


def json_value(obj: Any) -> Any:
    """JSON form of numpy scalars and arrays in a run's metadata (``json.dumps(default=)``);
    TypeError for anything else."""
    if isinstance(obj, np.generic):
        value = obj.item()
        # np.longdouble / np.clongdouble: item() gives the numpy scalar back, which json
        # handed to this function again, for ever (a RecursionError out of Run.save)
        if not isinstance(value, np.generic):
            return value
    elif isinstance(obj, np.ndarray):
        return obj.tolist()
    # numpy's own name for the type: np.longdouble is "float128" before numpy 2, "longdouble"
    # from 2 on, so named here as numpy 2 does, whatever the version
    if isinstance(obj, np.longdouble | np.clongdouble):
        name = "longdouble" if isinstance(obj, np.longdouble) else "clongdouble"
    else:
        name = type(obj).__name__
    raise TypeError(f"Run.save: {name} value {obj!r} cannot be written to JSON")


def _description(planner: Planner) -> dict[str, Any]:
    """``planner.describe()``, checked by `_checked_description`."""
    return _checked_description(planner, planner.describe())


def _description_after_first_plan(planner: Planner) -> None:
    """`_description` of a planner whose ``describe()`` raised before its first plan; its
    error, if it raises again, says so (it would raise after the run too)."""
    try:
        d = planner.describe()
    except Exception as exc:
        exc.add_note(
            f"planner {type(planner).__name__}: describe() raised before the first plan "
            "and after it (the run record could not be written)"
        )
        raise
    _checked_description(planner, d)


def _checked_description(planner: Planner, d: Any) -> dict[str, Any]:
    """``d``, ``planner``'s ``describe()``, checked to be what ``Run.save`` writes and
    ``Run.load`` reads: a dict with string keys and JSON values (a TypeError naming the
    planner; a string or an int key had been saved and then refused by ``load``, or failed
    in ``save``)."""
    name = type(planner).__name__
    if not isinstance(d, dict) or not all(isinstance(k, str) for k in d):
        raise TypeError(
            f"planner {name}: describe() must return a dict with string keys (the run "
            f"record), got {d!r}"
        )
    try:
        json.dumps(d, sort_keys=True, default=json_value)  # as Run.save writes it
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"planner {name}: describe() is not JSON-able for the run record: {exc}"
        ) from None
    return d


def simulate(
    scenario: Scenario,
    planner: Planner,
    seed: int = 0,
    steps: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    filter: str = "ekf",  # noqa: A002 (the user-facing name)
    initial_estimate: str = "scenario",
) -> Run:
    """Run the closed loop of Fig. 8 for ``steps`` (default K = duration / dt) steps.

    ``progress(done, total)`` is called after each step. ``filter`` is the estimator:
    "ekf" (the paper's, `BiasEKF`) or "ukf" (`BiasUKF`); it is recorded in
    ``Run.meta["filter"]``. ``initial_estimate`` (`INITIAL_ESTIMATES`): "scenario" starts
    the filter at ``scenario.estimate_start``; "random" draws the start from N(truth, P0)
    with the seed's own stream, so the initial error differs from seed to seed (recorded
    in ``Run.meta["initial_estimate"]``; the start is ``estimates[0]``; the first heading
    stays `Scenario.initial_heading`, which with ``heading_start=None`` points at
    ``scenario.estimate_start``, not at the random draw). Each plan's control
    must be finite and within the scenario's bounds, and its other fields of their types
    (`_checked_plan`; a ValueError naming the planner, the step and the field). Returns a
    ``Run``.
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario: expected a Scenario, got {type(scenario).__name__}")
    if not isinstance(planner, Planner):
        raise TypeError("planner: expected an object with plan(state) and describe()")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed: must be an integer >= 0, got {seed!r}")
    check_run_options(filter=filter, initial_estimate=initial_estimate)
    if progress is not None and not callable(progress):
        raise TypeError(f"progress: expected a callable progress(done, total), got {progress!r}")
    K = scenario.n_steps if steps is None else steps
    if isinstance(K, bool) or not (isinstance(K, int | np.integer) and 1 <= K <= 1_000_000):
        raise ValueError(f"steps: must be an integer in [1, 1000000], got {steps!r}")
    K = int(K)
    # a record that could not be saved or loaded fails before the run; a describe() that
    # raises before the first plan (one that describes what its first plan sets up) is
    # checked after that plan (not after the whole run: one that always raises fails at
    # the first step), and taken after the run
    try:
        first = planner.describe()
    except Exception:
        described = False
    else:
        _checked_description(planner, first)
        described = True
    st = streams(int(seed))
    rng_proc = np.random.default_rng(st["process"])
    rng_meas = np.random.default_rng(st["measurement"])
    algo_seeds = np.random.default_rng(st["algorithm"]).integers(0, 2**31 - 1, size=K)

    x_true = np.array([*scenario.target, scenario.bias])
    x0 = np.array(scenario.estimate_start, dtype=float)
    if initial_estimate == "random":
        draw = np.random.default_rng(st["initial"]).standard_normal(3)
        x0 = x_true + np.linalg.cholesky(scenario.P0) @ draw
    ekf = FILTERS[filter](
        x=x0,
        P=scenario.P0,
        R=scenario.R,
        Qx=np.diag(scenario.state_process_noise),
    )
    pstd = np.array(scenario.process_noise_std)

    pos = np.empty((K + 1, 2))
    head = np.empty(K + 1)
    est = np.empty((K + 1, 3))
    cov = np.empty((K + 1, 3, 3))
    ctrl = np.empty((K, 2))
    meas, innov, nis_ = np.empty(K), np.empty(K), np.empty(K)
    f1, f2, jh = np.empty(K), np.empty(K), np.empty(K)
    fsize, nev = np.empty(K, dtype=np.int64), np.empty(K, dtype=np.int64)
    fails, fallbacks = np.zeros(K, dtype=np.int64), np.zeros(K, dtype=bool)
    feas = np.empty(K, dtype=bool)
    times = np.empty(K)
    pos[0] = scenario.uav_start
    head[0] = scenario.initial_heading
    est[0], cov[0] = ekf.x, ekf.P
    for k in range(K):
        state = StepState(
            scenario=scenario,
            k=k,
            position=pos[k].copy(),
            heading=float(head[k]),
            estimate=ekf.x.copy(),
            covariance=ekf.P.copy(),
            samples_seed=step_seed(st["samples"], k),
            algorithm_seed=int(algo_seeds[k]),
        )
        t0 = time.perf_counter()
        plan = planner.plan(state)
        times[k] = time.perf_counter() - t0
        if not described:
            _description_after_first_plan(planner)
            described = True
        u = _checked_plan(plan, scenario, k, planner)
        pos[k + 1], head[k + 1] = move(pos[k], head[k], u, scenario.dt, pstd, rng_proc)
        # one position: a float (measure_bearing's array-or-float return, narrowed)
        z = float(
            measure_bearing(
                pos[k + 1], scenario.target, scenario.bias, scenario.bearing_noise_std, rng_meas
            )
        )
        try:
            y, S = ekf.step(z, pos[k + 1])
        except FilterDivergence as exc:
            raise FilterDivergence(f"step {k}: {exc}") from None
        est[k + 1], cov[k + 1] = ekf.x, ekf.P
        ctrl[k], meas[k], innov[k], nis_[k] = u, z, y, y * y / S
        f1[k], f2[k], jh[k] = plan.objectives[0], plan.objectives[1], plan.j_hat
        info = getattr(plan, "info", None) or {}
        fsize[k], nev[k], feas[k] = plan.front_size, getattr(plan, "n_evals", 0), plan.feasible
        fails[k] = int(info.get("solver_failures", 0))
        fallbacks[k] = info.get("fallback") is not None
        if progress is not None:
            progress(k + 1, K)
    err = est - x_true
    # the bias enters only through a bearing, so its error is an angle difference: wrapped
    err[:, 2] = wrap(err[:, 2])
    arrays = {
        "time": scenario.dt * np.arange(K + 1),
        "positions": pos,
        "headings": head,
        "estimates": est,
        "covariances": cov,
        "localization_error": np.hypot(err[:, 0], err[:, 1]),
        "bias_error": np.abs(err[:, 2]),
        "nees": np.array([nees(err[i], cov[i]) for i in range(K + 1)]),
        "controls": ctrl,
        "measurements": meas,
        "innovations": innov,
        "nis": nis_,
        "f1": f1,
        "f2": f2,
        "j_hat": jh,
        "front_size": fsize,
        "feasible": feas,
        "n_evals": nev,
        "step_time": times,
        "solver_failures": fails,
        "fallbacks": fallbacks,
    }
    from uavobs import __version__

    return Run(
        scenario=scenario,
        seed=int(seed),
        planner=_description(planner),
        arrays=arrays,
        meta={
            "uavobs_version": __version__,
            "steps": K,
            "filter": filter,
            "initial_estimate": initial_estimate,
        },
    )
