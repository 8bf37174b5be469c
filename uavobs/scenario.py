"""Scenario: the paper's Table 1/2 parameters, validated, with TOML load/save.

Internal units are metres, seconds and radians. TOML files (and the CLI) give angles in
degrees; the conversion happens here and nowhere else.
"""

from __future__ import annotations

import dataclasses
import math
import os
import stat
import tomllib
from dataclasses import dataclass
from typing import Any

import numpy as np

from uavobs._io import atomic_write_text

__all__ = ["Scenario", "ANGLE_FIELDS", "MAX_STEPS"]

MAX_SCENARIO_BYTES = 1_000_000
"""Largest scenario TOML file `Scenario.from_toml` reads [bytes]."""

MAX_STEPS = 1_000_000
"""Largest number of closed-loop steps round(duration / dt) a scenario may ask for."""

#: smallest kernel width beta [rad] taken: far below it beta² underflows (the kernel's
#: -1/(2 beta²) overflows near 1e-154), and already at 1e-6 rad every cross-kernel value of
#: distinct bearings is 0, so J-hat carries no information
MIN_KERNEL_WIDTH = 1e-12

# Field -> which components are angles in TOML (degrees there, radians inside).
# "all" means every component; an int tuple lists the angular components; for
# ``estimate_cov_start`` and ``state_process_noise`` the third component is a variance of
# the bias (deg^2 in TOML, rad^2 inside).
ANGLE_FIELDS: dict[str, Any] = {
    "heading_start": "all",
    "bias": "all",
    "turn_rate_bounds": "all",
    "bearing_noise_std": "all",
    "estimate_start": (2,),
}
_VARIANCE_ANGLE_FIELDS: dict[str, tuple[int, ...]] = {
    "estimate_cov_start": (2,),
    "state_process_noise": (2,),
}


def _is_number(v: Any) -> bool:
    # numpy's timedelta64 is an np.integer, but a duration with a unit of its own (30 ms),
    # not a number of the field's unit: refused by name, not converted or failing in float()
    return isinstance(v, int | float | np.integer | np.floating) and not isinstance(
        v, bool | np.timedelta64
    )


def _check_real(
    name: str,
    v: Any,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    rng: str = "",
    angle: bool = False,
    per_second: bool = False,
) -> float:
    """Check a real field; ``angle``: the value is in radians and ``rng`` in degrees, so a
    rejected value is shown in both units."""
    if not _is_number(v):
        raise TypeError(
            f"{name}: expected a number{rng and ' in ' + rng}, got {type(v).__name__} {v!r}"
        )
    try:
        v = float(v)
    except OverflowError:  # an int too large for a float
        raise ValueError(f"{name}: must be finite{rng and ' and in ' + rng}, got {v}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name}: must be finite{rng and ' and in ' + rng}, got {v}")

    def inside(x: float) -> bool:
        return not (
            (lo is not None and (x < lo or (lo_open and x == lo)))
            or (hi is not None and (x > hi or (hi_open and x == hi)))
        )

    if not inside(v):
        shown = f"{v}"
        if angle:
            # six digits, unless they round the value into the range (90.00000000000001 deg
            # would be shown as an allowed 90 deg): then every digit
            rounds_in = inside(float(f"{v:.6g}")) or inside(
                math.radians(float(f"{math.degrees(v):.6g}"))
            )
            shown = _show_angle(v, per_second, shortest=rounds_in)
        raise ValueError(f"{name}: must be in {rng}, got {shown}")
    return v


MIN_VARIANCE = 1e-12
"""Smallest initial variance [m² or rad²] of ``estimate_cov_start``: far below any prior that
matters (1 µm, 1 µrad), and far enough from underflow that the initial NEES stays finite
for every allowed error (a variance of 1e-306 gave NEES = inf at the first step)."""


def _check_variance(name: str, v: Any, lo: float, hi: float, bias: bool) -> float:
    """A variance field [m², or rad² for the bias (``bias``)]: the bias's range and a rejected
    value are shown in rad² and in deg², the unit of TOML files and the CLI."""

    def g(x: float) -> str:  # 1e12 and 1e-09, not 1e+12 and 1e+06
        mant, _, exp = f"{x:.6g}".partition("e")
        return f"{mant}e{int(exp)}" if exp else mant

    if not bias:
        return _check_real(name, v, lo, hi, rng=f"[{g(lo)}, {g(hi)}] m²")

    def inward(x: float, up: bool) -> str:  # six digits, rounded into the range
        if x == 0.0:
            return "0"
        scale = 10.0 ** (math.floor(math.log10(abs(x))) - 5)
        return g((math.ceil(x / scale) if up else math.floor(x / scale)) * scale)

    d2 = math.degrees(math.degrees(1.0))
    rng = f"[{g(lo)}, {g(hi)}] rad² (= [{inward(lo * d2, True)}, {inward(hi * d2, False)}] deg²)"
    try:
        return _check_real(name, v, lo, hi, rng=rng)
    except ValueError:
        if not (_is_number(v) and math.isfinite(float(v))):
            raise
        x = float(v)
        # six digits, unless they round the value into the range: then every digit
        rad2, deg2 = (repr(x), repr(x * d2)) if lo <= float(g(x)) <= hi else (g(x), g(x * d2))
        raise ValueError(f"{name}: must be in {rng}, got {rad2} rad² (= {deg2} deg²)") from None


def _show_angle(v: float, per_second: bool = False, shortest: bool = False) -> str:
    """An angle (or, ``per_second``, a turn rate) given in radians, as the user may have
    written it in either unit: to six significant digits, or (``shortest``) every digit
    that tells the value apart."""
    rate = "/s" if per_second else ""
    if shortest:
        return f"{math.degrees(v)!r} deg{rate} (= {v!r} rad{rate})"
    return f"{math.degrees(v):.6g} deg{rate} (= {v:.6g} rad{rate})"


def _check_int(name: str, v: Any, lo: int, hi: int) -> int:
    if not _is_number(v) or not isinstance(v, int | np.integer):
        if _is_number(v) and float(v).is_integer():
            v = int(v)
        else:
            raise TypeError(
                f"{name}: expected an integer in [{lo}, {hi}], got {type(v).__name__} {v!r}"
            )
    v = int(v)
    if not lo <= v <= hi:
        raise ValueError(f"{name}: must be an integer in [{lo}, {hi}], got {v}")
    return v


def _check_vec(name: str, v: Any, n: int) -> tuple:
    # an ordered sequence only: a dict would give its keys, a set an arbitrary order
    if isinstance(v, str | bytes | dict | set | frozenset) or not hasattr(v, "__len__"):
        raise TypeError(f"{name}: expected a sequence of {n} numbers, got {type(v).__name__} {v!r}")
    if len(v) != n:
        raise ValueError(f"{name}: expected {n} numbers, got {len(v)}")
    return tuple(v)


@dataclass(frozen=True)
class Scenario:
    """The paper's scenario (Tables 1 and 2); angles in radians, lengths in metres.

    Every field is validated on construction; a bad value raises ``ValueError`` (or
    ``TypeError`` for a wrong type) naming the field and its allowed range.
    """

    dt: float = 0.5
    """Sampling time [s]."""
    duration: float = 150.0
    """Simulated time [s]; the number of steps is ``round(duration / dt)``."""
    process_noise_std: tuple[float, float] = (5.0, 5.0)
    """Std of the position process noise per axis [m]; Q = diag(std²) [I-1]."""
    r_safe: float = 50.0
    """Safe distance to the target [m]."""
    target: tuple[float, float] = (300.0, 300.0)
    """True (stationary) target position [m]; used by the simulation only."""
    uav_start: tuple[float, float] = (20.0, 20.0)
    """Initial UAV position [m]."""
    heading_start: float | None = None
    """Initial heading [rad]; None = bearing from uav_start to the initial estimate [I-2]."""
    bias: float = math.radians(5.0)
    """Constant bearing bias b [rad]."""
    speed_bounds: tuple[float, float] = (10.0, 40.0)
    """Bounds of u1 = V [m/s]."""
    turn_rate_bounds: tuple[float, float] = (math.radians(-20.0), math.radians(20.0))
    """Bounds of u2 = turn rate [rad/s]."""
    bearing_noise_std: float = math.radians(0.5)
    """Bearing noise std [rad]; R = std² [I-3]."""
    estimate_start: tuple[float, float, float] = (280.0, 280.0, math.radians(10.0))
    """Initial estimate [x_T1 m, x_T2 m, b rad]."""
    estimate_cov_start: tuple[float, float, float] = (15.0**2, 15.0**2, 0.1**2)
    """Diagonal of the initial covariance [m², m², rad²]; the 0.1 is radians [I-4]."""
    state_process_noise: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Diagonal of the EKF's own state process noise [m², m², rad²] (0 = static model);
    like ``estimate_cov_start``, the bias variance is in deg² in TOML files."""
    pop_size: int = 50
    """Population N of every metaheuristic."""
    n_iter: int = 30
    """Iterations Tp of every metaheuristic (generations after the initial population)."""
    spiral_q: float = 1.0
    """Spiral constant q of the whale optimizer."""
    cbf_delta: float = 0.12
    """δ of the barrier constraint (eq. 30)."""
    kernel_width: float = 1.0
    """Gaussian kernel width β (Table 1), in units of the λ-expanded bearing samples (radians
    times ``expansion``): not an angle field, so a TOML file gives it as is, not in degrees."""
    error_rate: float = 0.05
    """Acceptable error rate a of the MMD test (Table 1)."""
    kernel_bound: float = 1.0
    """Kernel bound B (Table 1)."""
    mmd_samples: int = 100
    """Compound-eye samples m per point (Table 1)."""
    expansion: float = 8.0
    """Measurement expansion λ applied to the bearing samples (Table 1) [I-5]."""

    def __post_init__(self) -> None:
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731  (frozen dataclass)
        set_("dt", _check_real("dt", self.dt, 0, 60, lo_open=True, rng="(0, 60] s"))
        set_(
            "duration",
            _check_real("duration", self.duration, 0, 1e6, lo_open=True, rng="(0, 1e6] s"),
        )
        if self.duration < self.dt:
            raise ValueError(f"duration: must be >= dt ({self.dt}), got {self.duration}")
        # the step count is round(duration / dt) (`n_steps`): checked as such, and shown
        # with enough digits (1,000,001 steps is not "1e+06")
        ratio = self.duration / self.dt
        if not math.isfinite(ratio) or round(ratio) > MAX_STEPS:
            raise ValueError(
                f"duration / dt: at most {MAX_STEPS:,} steps, got duration {self.duration} s "
                f"/ dt {self.dt} s = {ratio:.10g} steps"
            )
        pn = _check_vec("process_noise_std", self.process_noise_std, 2)
        set_(
            "process_noise_std",
            tuple(
                _check_real(f"process_noise_std[{i}]", v, 0, 1e4, rng="[0, 1e4] m")
                for i, v in enumerate(pn)
            ),
        )
        set_("r_safe", _check_real("r_safe", self.r_safe, 0, 1e7, rng="[0, 1e7] m"))
        for name in ("target", "uav_start"):
            vec = _check_vec(name, getattr(self, name), 2)
            set_(
                name,
                tuple(
                    _check_real(f"{name}[{i}]", v, -1e7, 1e7, rng="[-1e7, 1e7] m")
                    for i, v in enumerate(vec)
                ),
            )
        if self.heading_start is not None:
            set_(
                "heading_start",
                _check_real(
                    "heading_start",
                    self.heading_start,
                    -4 * math.pi,
                    4 * math.pi,
                    rng="[-720, 720] deg",
                    angle=True,
                ),
            )
        set_(
            "bias",
            _check_real(
                "bias", self.bias, -math.pi / 2, math.pi / 2, rng="[-90, 90] deg", angle=True
            ),
        )
        sb = _check_vec("speed_bounds", self.speed_bounds, 2)
        sb = tuple(
            _check_real(f"speed_bounds[{i}]", v, 0, 1e4, rng="[0, 1e4] m/s")
            for i, v in enumerate(sb)
        )
        if not sb[0] < sb[1]:
            raise ValueError(f"speed_bounds: lower bound must be < upper bound, got {sb}")
        set_("speed_bounds", sb)
        tb = _check_vec("turn_rate_bounds", self.turn_rate_bounds, 2)
        tb = tuple(
            _check_real(
                f"turn_rate_bounds[{i}]",
                v,
                -2 * math.pi,
                2 * math.pi,
                rng="[-360, 360] deg/s",
                angle=True,
                per_second=True,
            )
            for i, v in enumerate(tb)
        )
        if not tb[0] < tb[1]:
            raise ValueError(
                "turn_rate_bounds: lower bound must be < upper bound, got "
                f"({_show_angle(tb[0], True)}, {_show_angle(tb[1], True)})"
            )
        set_("turn_rate_bounds", tb)
        set_(
            "bearing_noise_std",
            _check_real(
                "bearing_noise_std",
                self.bearing_noise_std,
                # a positive floor: the EKF needs R = std² > 0, which a std below ~1e-154
                # rad would underflow to 0
                math.radians(1e-6),
                math.radians(30),
                rng="[1e-6, 30] deg",
                angle=True,
            ),
        )
        es = _check_vec("estimate_start", self.estimate_start, 3)
        set_(
            "estimate_start",
            (
                _check_real("estimate_start[0]", es[0], -1e7, 1e7, rng="[-1e7, 1e7] m"),
                _check_real("estimate_start[1]", es[1], -1e7, 1e7, rng="[-1e7, 1e7] m"),
                _check_real(
                    "estimate_start[2]",
                    es[2],
                    -math.pi / 2,
                    math.pi / 2,
                    rng="[-90, 90] deg",
                    angle=True,
                ),
            ),
        )
        ec = _check_vec("estimate_cov_start", self.estimate_cov_start, 3)
        set_(
            "estimate_cov_start",
            tuple(
                _check_variance(f"estimate_cov_start[{i}]", v, MIN_VARIANCE, 1e12, i == 2)
                for i, v in enumerate(ec)
            ),
        )
        sp = _check_vec("state_process_noise", self.state_process_noise, 3)
        set_(
            "state_process_noise",
            tuple(
                _check_variance(f"state_process_noise[{i}]", v, 0.0, 1e6, i == 2)
                for i, v in enumerate(sp)
            ),
        )
        set_("pop_size", _check_int("pop_size", self.pop_size, 4, 100_000))
        set_("n_iter", _check_int("n_iter", self.n_iter, 1, 1_000_000))
        set_(
            "spiral_q", _check_real("spiral_q", self.spiral_q, 0, 100, lo_open=True, rng="(0, 100]")
        )
        set_("cbf_delta", _check_real("cbf_delta", self.cbf_delta, 0, 1e3, rng="[0, 1e3] 1/s"))
        set_(
            "kernel_width",
            _check_real(
                "kernel_width",
                self.kernel_width,
                MIN_KERNEL_WIDTH,
                1e6,
                rng="[1e-12, 1e6] (λ-scaled rad, not converted from degrees)",
            ),
        )
        set_(
            "error_rate",
            _check_real(
                "error_rate", self.error_rate, 0, 1, lo_open=True, hi_open=True, rng="(0, 1)"
            ),
        )
        set_(
            "kernel_bound",
            _check_real("kernel_bound", self.kernel_bound, 0, 1e6, lo_open=True, rng="(0, 1e6]"),
        )
        set_("mmd_samples", _check_int("mmd_samples", self.mmd_samples, 2, 100_000))
        set_(
            "expansion",
            _check_real("expansion", self.expansion, 0, 1e4, lo_open=True, rng="(0, 1e4]"),
        )

    # ------------------------------------------------------------------ derived values
    @classmethod
    def paper(cls) -> Scenario:
        """The paper's Table 1/2 scenario."""
        return cls()

    @property
    def n_steps(self) -> int:
        """Number of closed-loop steps K = round(duration / dt)."""
        return int(round(self.duration / self.dt))

    @property
    def Q(self) -> np.ndarray:
        """Process-noise covariance diag(std²) [m²]."""
        return np.diag(np.square(self.process_noise_std))

    @property
    def R(self) -> float:
        """Bearing-noise variance [rad²]."""
        return self.bearing_noise_std**2

    @property
    def P0(self) -> np.ndarray:
        """Initial EKF covariance [m², m², rad²]."""
        return np.diag(self.estimate_cov_start)

    @property
    def xl(self) -> np.ndarray:
        """Lower bounds of the control (V, turn rate)."""
        return np.array([self.speed_bounds[0], self.turn_rate_bounds[0]])

    @property
    def xu(self) -> np.ndarray:
        """Upper bounds of the control (V, turn rate)."""
        return np.array([self.speed_bounds[1], self.turn_rate_bounds[1]])

    @property
    def initial_heading(self) -> float:
        """heading_start, or the bearing from uav_start to the initial estimate [I-2]."""
        if self.heading_start is not None:
            return self.heading_start
        dx = self.estimate_start[0] - self.uav_start[0]
        dy = self.estimate_start[1] - self.uav_start[1]
        return math.atan2(dy, dx)

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (validated again); unknown names are rejected."""
        _reject_unknown(changes, "field(s)")
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------------------ TOML
    def to_dict(self, degrees: bool = True) -> dict[str, Any]:
        """Fields as plain Python values; angles in degrees if ``degrees``."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if v is None:
                continue
            if isinstance(v, tuple):
                v = list(v)
            if degrees:
                v = _convert(f.name, v, _degrees_exact)
            out[f.name] = v
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any], degrees: bool = True) -> Scenario:
        """Build from a mapping of field names; angles in degrees if ``degrees``.

        Unknown keys are rejected by name.
        """
        if not isinstance(data, dict):
            raise TypeError(f"scenario: expected a table of fields, got {type(data).__name__}")
        _reject_unknown(data, "key(s)")
        kwargs: dict[str, Any] = {}
        for k, v in data.items():
            if isinstance(v, np.ndarray):
                v = v.tolist()
            if isinstance(v, tuple):
                v = list(v)
            if isinstance(v, list):
                if not all(_is_number(e) for e in v):
                    raise TypeError(f"{k}: expected a list of numbers, got {v!r}")
            elif not _is_number(v) and v is not None:
                raise TypeError(
                    f"{k}: expected a number or a list of numbers, got {type(v).__name__} {v!r}"
                )
            # a list for a number, or a number for a list, named as given: converted to
            # radians first, the error showed a value never written (bias = [1.0] as
            # "got tuple (0.017453292519943295,)", estimate_start = 10 as "got float 0.174")
            size = _VECTOR_SIZES.get(k)
            if size is None and isinstance(v, list):
                raise TypeError(f"{k}: expected a number, got a list {v!r}")
            if size is not None and _is_number(v):
                raise TypeError(
                    f"{k}: expected a list of {size} numbers, got {type(v).__name__} {v!r}"
                )
            if degrees:
                try:
                    v = _convert(k, v, math.radians)
                except OverflowError:  # an int too large for a float, in an angle field
                    raise ValueError(
                        f"{k}: must be finite, got a number too large for a float"
                    ) from None
            kwargs[k] = tuple(v) if isinstance(v, list) else v
        return cls(**kwargs)

    @classmethod
    def from_toml(cls, path: str | os.PathLike) -> Scenario:
        """Load a scenario from a TOML file (keys = field names, angles in degrees)."""
        if not isinstance(path, str | os.PathLike):
            raise TypeError(f"path: expected a file path, got {type(path).__name__} {path!r}")
        try:
            # a regular file of bounded size: /dev/zero would be read without end and a
            # FIFO without a writer would block in open()
            st = os.stat(path)
            if not stat.S_ISREG(st.st_mode):
                raise ValueError(f"scenario file {os.fspath(path)}: not a regular file")
            if st.st_size > MAX_SCENARIO_BYTES:
                raise ValueError(
                    f"scenario file {os.fspath(path)}: {st.st_size} bytes, more than the "
                    f"{MAX_SCENARIO_BYTES} a scenario may have"
                )
            with open(path, "rb") as fh:
                text = fh.read(MAX_SCENARIO_BYTES + 1)
            if len(text) > MAX_SCENARIO_BYTES:
                raise ValueError(
                    f"scenario file {os.fspath(path)}: more than the {MAX_SCENARIO_BYTES} "
                    "bytes a scenario may have"
                )
            # utf-8-sig: a byte-order mark (Notepad's "UTF-8 with BOM") was "Invalid
            # statement (at line 1, column 1)", on a line that shows nothing wrong
            data = tomllib.loads(text.decode("utf-8-sig"))
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"scenario file {os.fspath(path)}: invalid TOML: {exc}") from None
        except UnicodeDecodeError as exc:
            raise ValueError(
                f"scenario file {os.fspath(path)}: not UTF-8 text (byte {exc.start})"
            ) from None
        except OSError as exc:
            raise ValueError(
                f"scenario file {os.fspath(path)}: cannot read: {exc.strerror}"
            ) from None
        if isinstance(data.get("scenario"), dict):
            others = sorted(set(data) - {"scenario"})
            if others:
                raise ValueError(
                    f"scenario file {os.fspath(path)}: a [scenario] table must be the only "
                    f"table or key, also found {', '.join(others)}"
                )
            data = data["scenario"]
        try:
            return cls.from_dict(data, degrees=True)
        except TypeError as exc:  # a wrong type in a file is a bad value of that file
            raise ValueError(str(exc)) from None

    def to_toml(self, path: str | os.PathLike | None = None) -> str:
        """TOML text of this scenario (angles in degrees); written atomically if ``path``.

        ``from_toml`` of the file gives this scenario back exactly where a degree value
        converts back to the radian value bit for bit (the paper's values, and about 91 % of
        arbitrary angles); otherwise the angle read back differs by one or two ulps (at most
        4e-16 relative), since not every float is the radian image of a float degree value.
        """
        lines = ["# uavobs scenario; angles in degrees, lengths in metres, times in seconds"]
        for k, v in self.to_dict(degrees=True).items():
            if isinstance(v, list):
                lines.append(f"{k} = [{', '.join(_fmt(e) for e in v)}]")
            else:
                lines.append(f"{k} = {_fmt(v)}")
        text = "\n".join(lines) + "\n"
        if path is not None:
            atomic_write_text(path, text)
        return text


#: the number of components of each vector field (the others are numbers)
_VECTOR_SIZES: dict[str, int] = {
    f.name: len(f.default) for f in dataclasses.fields(Scenario) if isinstance(f.default, tuple)
}


def _reject_unknown(names: Any, what: str) -> None:
    """ValueError naming the entries of ``names`` that are not Scenario fields."""
    fields = {f.name for f in dataclasses.fields(Scenario)}
    unknown = sorted(set(names) - fields)
    if unknown:
        raise ValueError(
            f"scenario: unknown {what} {', '.join(unknown)}; allowed are "
            f"{', '.join(sorted(fields))}"
        )


def _fmt(v: Any) -> str:
    if isinstance(v, int) and not isinstance(v, bool):
        return str(v)
    return repr(float(v))


def _exact_preimage(v: float, forward, back) -> float:
    """forward(v), moved by at most 8 ulps so that back() of it gives v back exactly.

    Degrees and radians do not convert exactly in floating point, so a scenario written to
    TOML and read again would differ by an ulp; the nearest value that converts back is
    written instead (the plain conversion when none within 8 ulps does).
    """
    d = forward(v)
    down = up = d
    for _ in range(8):
        if back(down) == v:
            return down
        if back(up) == v:
            return up
        down, up = math.nextafter(down, -math.inf), math.nextafter(up, math.inf)
    return d


def _degrees_exact(v: float) -> float:
    """degrees(v), chosen so that radians() of it is v again where a float allows."""
    return _exact_preimage(v, math.degrees, math.radians)


def _convert(name: str, v: Any, fn) -> Any:
    if v is None:
        return v
    if name in ANGLE_FIELDS:
        which = ANGLE_FIELDS[name]
        if isinstance(v, list | tuple):
            v = list(v)
            idx = range(len(v)) if which == "all" else which
            for i in idx:
                if i < len(v) and _is_number(v[i]):
                    v[i] = fn(v[i])
            return v
        return fn(v) if _is_number(v) else v
    if name in _VARIANCE_ANGLE_FIELDS and isinstance(v, list | tuple):
        v = list(v)
        for i in _VARIANCE_ANGLE_FIELDS[name]:
            if i < len(v) and _is_number(v[i]):
                v[i] = _variance(v[i], fn)  # variance: the factor applies twice
        return v
    return v


def _variance(v: float, fn) -> float:
    """A variance's conversion (the factor twice); to degrees², exact back as `_degrees_exact`."""
    if fn is not _degrees_exact:
        return fn(fn(v))
    return _exact_preimage(
        v, lambda x: math.degrees(math.degrees(x)), lambda x: math.radians(math.radians(x))
    )
