"""The README stays true: its Python API block runs, its demo output is what `simulate`
prints, and its CLI synopsis lists every option of every command."""

import re
from pathlib import Path

import pytest
from conftest import same_tie_order

from uavobs import cli

README = (Path(__file__).parent.parent / "README.md").read_text(encoding="utf-8")


def _block(after: str, lang: str = "") -> str:
    """The first fenced block (```lang) after the heading or text ``after``."""
    start = README.index(after)
    m = re.search(rf"^```{lang}\n(.*?)^```", README[start:], flags=re.S | re.M)
    assert m, f"no ```{lang} block after {after!r}"
    return m.group(1)


def test_python_api_block_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code = _block("## Python API", "python")
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)  # noqa: S102 (the README's own code)
    # `print(run.summary()[...], run.localization_error[-1])`: the same number twice
    first, second = capsys.readouterr().out.split()
    assert float(first) == float(second)
    assert (tmp_path / "out" / "run0.json").is_file() and (tmp_path / "out" / "run0.npz").is_file()
    assert len(namespace["df"]) == namespace["run"].n_steps
    assert namespace["run3"].meta["filter"] == "ukf"
    assert namespace["run4"].meta["initial_estimate"] == "random"
    assert namespace["run4"].planner["algorithm"] == "SMSEMOA"


@same_tie_order
def test_demo_output_is_what_simulate_prints(tmp_path, capsys):
    start = README.index("$ uavobs simulate --model moo1")
    lines = README[start : README.index("```", start)].strip().splitlines()
    command = lines[0].removeprefix("$ uavobs ").split()
    out_dir = command[command.index("--out") + 1]
    command[command.index("--out") + 1] = str(tmp_path / out_dir)
    assert cli.main([*command, "--quiet"]) == 0
    printed = capsys.readouterr().out.replace(str(tmp_path / out_dir), out_dir).splitlines()
    # the wall time per step is this machine's, not the README's
    ms = re.compile(r"[0-9.]+ ms/step")
    assert [ms.sub("ms/step", s) for s in printed] == [ms.sub("ms/step", s) for s in lines[1:]]


def _options(parser) -> set[str]:
    return {o for a in parser._actions for o in a.option_strings if o not in ("-h", "--help")}


@pytest.mark.parametrize("command", ["simulate", "reproduce", "map"])
def test_cli_synopsis_lists_every_option(command):
    synopsis = _block("## Command line")
    parser = cli._build_parser()
    sub = next(a for a in parser._actions if hasattr(a, "choices") and a.choices)
    text = synopsis[synopsis.index(f"uavobs {command}") :]
    following = [f"uavobs {c}" for c in ("simulate", "reproduce", "map") if c != command]
    ends = [text.index(f, 1) for f in following if f in text[1:]]
    text = text[: min(ends)] if ends else text
    listed = set(re.findall(r"--[a-z][a-z-]*", text))
    assert listed == _options(sub.choices[command])


def _signature_default(obj, name):
    import inspect

    return inspect.signature(obj).parameters[name].default


@pytest.mark.parametrize(
    ("phrase", "where", "name", "value"),
    [
        (
            "(range ≤ `constant_rtol` = 1e-12",
            "uavobs.decision:TopsisCritic",
            "constant_rtol",
            1e-12,
        ),
        (
            '`simulate(..., filter="ukf")` uses it (default `"ekf"`)',
            "uavobs:simulate",
            "filter",
            "ekf",
        ),
        ("(`--worker-timeout`, default 60)", "uavobs.experiments:run_sweep", "worker_timeout", 60),
        ("(`--worker-timeout`, default 60)", "uavobs.reproduce:reproduce", "worker_timeout", 60),
        (
            "(not the paper's NCESS, default False)",
            "uavobs.algorithms:NCMOWOA",
            "eliminate_duplicates",
            False,
        ),
        (
            "(`leader_feasibility_first=True`;",
            "uavobs.algorithms:NCMOWOA",
            "leader_feasibility_first",
            True,
        ),
        ("Table 2/4 settings: population 50", "uavobs.algorithms:get_algorithm", "pop_size", 50),
        ('`MOEDO(variant="matlab")` runs', "uavobs.algorithms:MOEDO", "variant", "paper"),
        ("`grid_reference_front` (401 × 401", "uavobs.metrics:grid_reference_front", "n", 401),
        (
            "λ, β, a and B default to Table 1's 8",
            "uavobs.observability:observability_map",
            "expansion",
            8,
        ),
        (
            "λ, β, a and B default to Table 1's 8, 1",
            "uavobs.observability:observability_map",
            "beta",
            1,
        ),
        (
            "a and B default to Table 1's 8, 1, 0.05",
            "uavobs.observability:observability_map",
            "error_rate",
            0.05,
        ),
        (
            "B default to Table 1's 8, 1, 0.05, 1)",
            "uavobs.observability:observability_map",
            "kernel_bound",
            1,
        ),
    ],
)
def test_the_defaults_the_readme_states_are_the_signatures(phrase, where, name, value):
    import importlib

    assert phrase in " ".join(README.split()), phrase
    module, attr = where.split(":")
    assert _signature_default(getattr(importlib.import_module(module), attr), name) == value


def test_the_readme_lists_the_run_arrays_and_the_planner_protocol_fields():
    import dataclasses

    from uavobs.planners import Plan, StepState
    from uavobs.simulation import ARRAYS

    def listed(start: str, end: str) -> list[str]:
        a = README.index(start)
        return re.findall(r"`(\w+)`", README[a + len(start) : README.index(end, a)])

    assert listed("A `Run`'s arrays are listed", "(K steps)") == list(ARRAYS)
    state = listed("`state` is a `StepState`:", "step's `StepProblem`")
    assert state == [f.name for f in dataclasses.fields(StepState)]
    plan = listed("A `Plan` (or any object with its fields) holds", "The loop does not clip")
    assert [n for n in plan if n != "itae_observability"] == [
        f.name for f in dataclasses.fields(Plan)
    ]
    from uavobs.algorithms.registry import ALGORITHMS, plugin_source

    start = README.index("`get_algorithm(name)` for `") + len("`get_algorithm(name)` for `")
    names = README[start : README.index("`", start)].split(", ")
    assert names == [a for a in ALGORITHMS if plugin_source(a) is None], names
