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
