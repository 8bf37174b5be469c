import math
import os

import numpy as np
import pytest

from uavobs import Scenario


def test_paper_defaults_in_radians():
    s = Scenario.paper()
    assert s.n_steps == 300
    assert s.bias == pytest.approx(math.radians(5))
    assert s.turn_rate_bounds == pytest.approx((math.radians(-20), math.radians(20)))
    assert s.bearing_noise_std == pytest.approx(math.radians(0.5))
    assert s.estimate_start[2] == pytest.approx(math.radians(10))
    assert s.estimate_cov_start == pytest.approx((225.0, 225.0, 0.01))
    np.testing.assert_allclose(s.Q, np.diag([25.0, 25.0]))
    assert s.R == pytest.approx(math.radians(0.5) ** 2)
    np.testing.assert_allclose(s.xl, [10.0, math.radians(-20)])
    np.testing.assert_allclose(s.xu, [40.0, math.radians(20)])
    # [I-2]: heading toward the initial estimate (280, 280) from (20, 20) is 45 deg
    assert s.initial_heading == pytest.approx(math.pi / 4)
    assert (s.pop_size, s.n_iter, s.mmd_samples, s.expansion) == (50, 30, 100, 8.0)


def test_toml_round_trip(tmp_path):
    s = Scenario.paper().replace(bias=math.radians(3.0), heading_start=math.radians(30))
    path = tmp_path / "s.toml"
    text = s.to_toml(path)
    assert "bias = 3.0" in text
    assert "heading_start = 30.0" in text or "heading_start = 29.99999" in text
    s2 = Scenario.from_toml(path)
    for name in s.__dataclass_fields__:
        a, b = getattr(s, name), getattr(s2, name)
        assert np.allclose(a, b, rtol=1e-12, atol=0), name


def test_toml_degree_conversion_of_variance(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("estimate_cov_start = [100.0, 100.0, 4.0]\nturn_rate_bounds = [-10, 10]\n")
    s = Scenario.from_toml(path)
    assert s.estimate_cov_start[2] == pytest.approx(math.radians(2.0) ** 2)
    assert s.turn_rate_bounds[1] == pytest.approx(math.radians(10))


def test_frozen(scenario):
    with pytest.raises(AttributeError):
        scenario.dt = 1.0


BAD_FIELDS = [
    ("dt", 0.0),
    ("dt", -1.0),
    ("dt", float("nan")),
    ("dt", "0.5"),
    ("dt", True),
    ("duration", 0.1),
    ("duration", float("inf")),
    ("process_noise_std", (-1.0, 5.0)),
    ("process_noise_std", (5.0,)),
    ("process_noise_std", "55"),
    ("process_noise_std", (float("nan"), 1.0)),
    ("r_safe", -5.0),
    ("target", (1.0, 2.0, 3.0)),
    ("uav_start", (0.0, float("nan"))),
    ("bias", 2.0),
    ("speed_bounds", (40.0, 10.0)),
    ("speed_bounds", (-1.0, 10.0)),
    ("turn_rate_bounds", (0.3, -0.3)),
    ("bearing_noise_std", 0.0),
    ("bearing_noise_std", -0.01),
    ("estimate_start", (1.0, 2.0)),
    ("target", {1.0: 2.0, 3.0: 4.0}),  # once read as its keys (1, 3)
    ("target", {300.0, 200.0}),  # a set has no order
    ("estimate_cov_start", (1.0, 1.0, 0.0)),
    ("estimate_cov_start", (1.0, -1.0, 1.0)),
    ("pop_size", 2),
    ("pop_size", 10.5),
    ("n_iter", 0),
    ("spiral_q", 0.0),
    ("cbf_delta", -0.1),
    ("kernel_width", 0.0),
    ("kernel_width", 1e-170),  # beta² underflows: once a ZeroDivisionError in the loop
    ("error_rate", 1.0),
    ("error_rate", 0.0),
    ("kernel_bound", -1.0),
    ("mmd_samples", 1),
    ("expansion", 0.0),
    ("heading_start", float("nan")),
    ("state_process_noise", (0.0, 0.0, -1.0)),
]


@pytest.mark.parametrize("name,value", BAD_FIELDS)
def test_bad_field_names_the_field(name, value):
    with pytest.raises((ValueError, TypeError)) as exc:
        Scenario(**{name: value})
    assert str(exc.value).startswith(name)


def test_bad_field_message_gives_range():
    with pytest.raises(ValueError, match=r"dt: must be in \(0, 60\] s"):
        Scenario(dt=-1)
    with pytest.raises(ValueError, match=r"speed_bounds: lower bound must be < upper bound"):
        Scenario(speed_bounds=(40, 10))


def test_rejected_angle_is_not_shown_rounded_into_its_range():
    # six digits would show 90.00000000000001 deg as "90 deg", which the range allows
    with pytest.raises(
        ValueError, match=r"got 90\.00000000000001 deg \(= 1\.5707963267948968 rad\)"
    ):
        Scenario.from_dict({"bias": 90.00000000000001}, degrees=True)
    with pytest.raises(ValueError, match=r"got -360\.00000000000006 deg/s"):
        Scenario.from_dict({"turn_rate_bounds": [-360.00000000000006, 1]}, degrees=True)
    with pytest.raises(ValueError, match=r"got 95 deg \(= 1\.65806 rad\)$"):  # six digits
        Scenario.from_dict({"bias": 95}, degrees=True)


@pytest.mark.parametrize(
    "text,match",
    [
        ("dt = 0.5\nfoo = 1\n", "unknown key\\(s\\) foo"),
        ("dt = \n", "invalid TOML"),
        ("dt = [1, 2\n", "invalid TOML"),
        ("dt = 'half'\n", "dt: expected a number"),
        ("target = [1, 'x']\n", "target: expected a list of numbers"),
        ("bias = 120\n", "bias: must be in \\[-90, 90\\] deg"),
        ("[table]\nx = 1\n", "unknown key\\(s\\) table"),
        ("mmd_samples = 1.5\n", "mmd_samples"),
        ("bearing_noise_std = 0\n", "bearing_noise_std: must be in \\[1e-6, 30\\] deg"),
        ("dt = nan\n", "dt: must be finite"),
        ("bias = 1" + "0" * 400 + "\n", "bias: must be finite"),
        ("turn_rate_bounds = [-1, 1" + "0" * 400 + "]\n", "turn_rate_bounds: must be finite"),
        ("bearing_noise_std = 1e-300\n", "bearing_noise_std: must be in"),
        ("[scenario]\ndt = 1\n[other]\nx = 1\n", "only table.*other"),
    ],
)
def test_bad_toml(tmp_path, text, match):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises((ValueError, TypeError), match=match):
        Scenario.from_toml(path)


def test_missing_toml_file(tmp_path):
    with pytest.raises(ValueError, match="cannot read"):
        Scenario.from_toml(tmp_path / "nope.toml")


def test_shipped_example_is_the_paper_scenario():
    from pathlib import Path

    root = Path(__file__).parent.parent / "examples"
    assert Scenario.from_toml(root / "paper.toml") == Scenario.paper()
    assert Scenario.from_toml(root / "low_noise_short.toml").n_steps == 120


def test_from_toml_reads_only_a_bounded_regular_file(tmp_path):
    with pytest.raises(ValueError, match="not a regular file"):
        Scenario.from_toml("/dev/zero")
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match="not a regular file"):
        Scenario.from_toml(fifo)  # would block in open() without a writer
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * 1_000_001 + "\n")
    with pytest.raises(ValueError, match="more than the 1000000"):
        Scenario.from_toml(big)
    with pytest.raises(TypeError, match="path: expected a file path"):
        Scenario.from_toml(None)


def test_replace_rejects_unknown_fields_by_name():
    with pytest.raises(ValueError, match="unknown field\\(s\\) bogus"):
        Scenario.paper().replace(bogus=1)


def test_the_step_limit_is_on_the_rounded_count_and_says_it():
    """n_steps is round(duration / dt): 1e6 / 0.9999999 is 1,000,000 steps, allowed (it was
    refused, as '= 1e+06', the limit itself); 1,000,001 steps is refused and shown so."""
    assert Scenario(duration=1e6, dt=0.9999999).n_steps == 1_000_000
    with pytest.raises(ValueError, match=r"= 1000001 steps$"):
        Scenario(duration=1e6, dt=0.999999)
    with pytest.raises(ValueError, match=r"= inf steps$"):
        Scenario(duration=1e6, dt=5e-324)


@pytest.mark.parametrize("field", ["dt", "pop_size", "target"])
def test_a_numpy_timedelta_is_refused_by_name(field):
    """np.timedelta64 is an np.integer, but a duration with its own unit: timedelta64(1) was
    taken as dt = 1 s (whatever its unit), timedelta64(30, 'ms') failed in float() with a
    TypeError naming no field."""
    value = np.timedelta64(30, "ms")
    value = (value, 1.0) if field == "target" else value
    with pytest.raises(TypeError, match=rf"^{field}(\[0\])?: expected "):
        Scenario.paper().replace(**{field: value})
    with pytest.raises(TypeError, match=r"^dt: expected a number"):
        Scenario.paper().replace(dt=np.timedelta64(1))
