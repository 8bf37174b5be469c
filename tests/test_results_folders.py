"""Results folders as received or as a disk leaves them: cells sharing a key, keys differing
only in case, result files that agree but are no run, special files, a folder in the way,
and what load_results and reproduce say of them."""

import hashlib
import io
import json
import os
import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from uavobs import Scenario
from uavobs.experiments import LOCK_NAME, _done, cell_path, cells_for, load_results, run_sweep
from uavobs.reproduce import reproduce
from uavobs.simulation import Run

# run_sweep checks the keys of the cells it is given, not only cells_for: two cells_for
# lists joined may hold two different cells under one key (their results would share one
# file, the second written over the first) or the same cell twice.


def _two_lists():
    sc = Scenario.paper()
    a = cells_for(
        {"paper": sc}, {"g": {"kind": "grid", "objective": "separation", "n": 3}}, [0], steps=1
    )
    b = cells_for({"paper": sc}, {"g": {"kind": "grid", "objective": "mmd", "n": 3}}, [0], steps=1)
    return a, b


def test_different_cells_sharing_a_key_are_refused_before_any_work(tmp_path):
    a, b = _two_lists()
    with pytest.raises(
        ValueError, match=r"cells: two different cells share the key .*paper__g__seed0"
    ):
        run_sweep(a + b, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_a_repeated_cell_is_run_once(tmp_path):
    sc = Scenario.paper()
    a = cells_for(
        {"paper": sc}, {"g": {"kind": "grid", "objective": "separation", "n": 3}}, [0], steps=1
    )
    totals = []
    paths = run_sweep(a + a, tmp_path, progress=lambda done, total: totals.append(total))
    assert set(totals) == {1} and len(paths) == 2 and paths[0] == paths[1]
    assert Run.load(paths[0]).meta["cell_fingerprint"] == a[0].fingerprint
    assert list(load_results(a, tmp_path)) == [a[0].key]


# Cell keys that differ only in case name one file on a case-insensitive file system
# (macOS and Windows by default): the second cell's result would replace the first's, and
# the sweep could then never complete (each resume finds the other cell's fingerprint).


SPEC = {"kind": "grid", "objective": "separation", "n": 3}


@pytest.mark.parametrize(
    "scenarios, planners, field",
    [
        (["Paper", "paper"], ["g"], "scenarios"),
        (["paper"], ["MOO1", "moo1"], "planners"),
    ],
)
def test_keys_differing_only_in_case_are_refused(scenarios, planners, field):
    sc = Scenario.paper()
    with pytest.raises(ValueError, match=rf"^{field}: .*differs only in case"):
        cells_for({n: sc for n in scenarios}, {n: SPEC for n in planners}, [0])


# A result whose two files agree (the .json's digest matches its .npz) can still be no
# run: a colleague's script re-saved it without an array, with an array cut short, a seed
# that is no integer, a broken scenario. Run.load names the file and what is wrong, and the
# resume check (`_done`) calls such a result of this cell not done, so the sweep recomputes
# it instead of reporting it done for ever while every load of it fails.


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    cells = cells_for(
        {"paper": Scenario.paper()},
        {"g": {"kind": "grid", "objective": "separation", "n": 3}},
        [0],
        steps=2,
    )
    run_sweep(cells, d)
    base = cell_path(d, cells[0])
    return cells, d, {e: open(base + e, "rb").read() for e in (".json", ".npz")}


def _rewrite(base, arrays=None, doc_edit=None):
    """Write the run back as a consistent pair (the digest recomputed)."""
    doc = json.loads(open(base + ".json").read())
    if arrays is not None:
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        open(base + ".npz", "wb").write(buf.getvalue())
    if doc_edit is not None:
        doc_edit(doc)
    doc["npz_sha256"] = hashlib.sha256(open(base + ".npz", "rb").read()).hexdigest()
    open(base + ".json", "w").write(json.dumps(doc))


def _drop(name):
    return lambda a: {k: v for k, v in a.items() if k != name}


def _cut(name):
    return lambda a: {**a, name: a[name][:1]}


def _as_text(name):
    return lambda a: {**a, name: a[name].astype("U8")}


def _set(key, value):
    return lambda doc: doc.__setitem__(key, value)


def _scenario(key, value):
    return lambda doc: doc["scenario"].__setitem__(key, value)


@pytest.mark.parametrize(
    "arrays, doc_edit, message",
    [
        (_drop("controls"), None, r"\.npz: not a complete uavobs run \(no controls\)"),
        (_drop("covariances"), None, r"\.npz: not a complete uavobs run \(no covariances\)"),
        (
            _cut("localization_error"),
            None,
            r"\.npz: localization_error is a float64 array of shape \(1,\)",
        ),
        (_as_text("bias_error"), None, r"\.npz: bias_error is a <U8 array"),
        (None, _set("seed", "zero"), r"\.json: seed must be an integer >= 0, got 'zero'"),
        (None, _set("meta", [1]), r"\.json: meta must be a mapping"),
        (None, _scenario("dt", "fast"), r"\.json: dt: expected a number"),
    ],
)
def test_a_consistent_pair_that_is_no_run_is_named_and_recomputed(saved, arrays, doc_edit, message):
    cells, d, original = saved
    base = cell_path(d, cells[0])
    try:
        with np.load(base + ".npz") as z:
            a = {k: z[k] for k in z.files}
        _rewrite(base, None if arrays is None else arrays(a), doc_edit)
        with pytest.raises(ValueError, match=message):
            Run.load(base)
        assert not _done(str(d), cells[0])
        run_sweep(cells, d)  # recomputed, not reported done
        assert load_results(cells, d)[cells[0].key].n_steps == 2
    finally:
        for e, data in original.items():
            open(base + e, "wb").write(data)


def test_a_deeply_nested_json_is_unreadable_not_a_recursion_error(saved):
    cells, d, original = saved
    base = cell_path(d, cells[0])
    try:
        open(base + ".json", "w").write("[" * 100_000 + "]" * 100_000)
        assert not _done(str(d), cells[0])
        assert Run.saved_metadata(base) is None
        with pytest.raises(ValueError, match=r"\.json: not readable as a uavobs run"):
            Run.load(base)
    finally:
        for e, data in original.items():
            open(base + e, "wb").write(data)


# load_results says why a result present on disk is not usable (a file it may not read,
# a damaged .npz, a pair from two saves) instead of only "no complete result".


def _sweep(tmp_path):
    cells = cells_for(
        {"paper": Scenario.paper()},
        {"g": {"kind": "grid", "objective": "separation", "n": 3}},
        [0, 1],
        steps=1,
    )
    run_sweep(cells, tmp_path)
    return cells, cell_path(tmp_path, cells[0])


def test_a_damaged_npz_is_named_with_its_reason(tmp_path):
    cells, base = _sweep(tmp_path)
    data = open(base + ".npz", "rb").read()
    open(base + ".npz", "wb").write(data[: len(data) // 2])
    with pytest.raises(
        FileNotFoundError, match=r"no complete result of cell .*npz does not belong to"
    ):
        load_results(cells, tmp_path)


def test_an_unreadable_json_is_named_with_its_reason(tmp_path, monkeypatch):
    import builtins

    cells, base = _sweep(tmp_path)
    real_open = builtins.open

    def denying_open(file, *args, **kwargs):  # root reads files whatever their mode
        if os.fspath(file) == base + ".json":
            raise PermissionError(13, "Permission denied", os.fspath(file))
        return real_open(file, *args, **kwargs)

    real_os_open = os.open

    def denying_os_open(file, *args, **kwargs):
        if os.fspath(file) == base + ".json":
            raise PermissionError(13, "Permission denied", os.fspath(file))
        return real_os_open(file, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", denying_open)
    monkeypatch.setattr(os, "open", denying_os_open)
    with pytest.raises(FileNotFoundError, match=r"no complete result of cell .*Permission denied"):
        load_results(cells, tmp_path)


def test_a_missing_result_still_says_what_to_do(tmp_path):
    cells, base = _sweep(tmp_path)
    os.remove(base + ".json")
    with pytest.raises(FileNotFoundError, match=r"no complete result of cell \S+; run run_sweep"):
        load_results(cells, tmp_path)


# A received results folder may hold special files under the names a sweep reads: a FIFO
# named like a result hung the resume check for ever, a link to /dev/zero read until memory
# ran out, and a lock file that is a symbolic link was followed (the sweep created the file
# it points to, anywhere the user may write). Each is now a one-line error or, for a
# result, not done (recomputed, the special file replaced).


def _cells():
    return cells_for(
        {"paper": Scenario.paper()},
        {"g": {"kind": "grid", "objective": "separation", "n": 3}},
        [0],
        steps=1,
    )


@pytest.mark.parametrize("kind", ["fifo", "devzero"])
def test_a_special_file_under_a_result_name_is_not_read(tmp_path, kind):
    # in a child process with a time and memory limit: the old code blocks or fills memory
    code = textwrap.dedent(
        f"""
        import os, resource, sys
        resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))
        from uavobs import Scenario
        from uavobs.experiments import cell_path, cells_for, load_results, run_sweep
        from uavobs.simulation import Run
        spec = {{"kind": "grid", "objective": "separation", "n": 3}}
        cells = cells_for({{"paper": Scenario.paper()}}, {{"g": spec}}, [0], steps=1)
        d = {str(tmp_path)!r}
        run_sweep(cells, d)
        base = cell_path(d, cells[0])
        if {kind!r} == "fifo":
            os.remove(base + ".json"); os.mkfifo(base + ".json")
        else:
            os.remove(base + ".npz"); os.symlink("/dev/zero", base + ".npz")
        assert Run.saved_metadata(base) is None
        try:
            Run.load(base)
        except ValueError as exc:
            assert "not a regular file" in str(exc), exc
        else:
            raise AssertionError("loaded")
        run_sweep(cells, d)  # recomputed: the special file replaced by the result
        assert load_results(cells, d)
        print("ok")
        """
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    try:
        r = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, env=env
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"{kind}: the sweep hung on a special file")
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr[-2000:]


def test_a_lock_file_that_is_a_link_is_refused_and_not_followed(tmp_path):
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    target = elsewhere / "created-by-the-sweep"
    (out / LOCK_NAME).symlink_to(target)
    with pytest.raises(ValueError, match=r"out_dir: .*is a symbolic link"):
        run_sweep(_cells(), out)
    assert not target.exists()


def test_a_lock_file_that_is_a_fifo_is_refused(tmp_path):
    os.mkfifo(tmp_path / LOCK_NAME)
    with pytest.raises(ValueError, match=r"out_dir: .*not a regular file"):
        run_sweep(_cells(), tmp_path)


def test_the_lock_still_locks_and_runs(tmp_path):
    from uavobs.experiments import _sweep_lock

    cells = _cells()
    with _sweep_lock(str(tmp_path)):
        with pytest.raises(BlockingIOError, match="another sweep is writing"):
            run_sweep(cells, tmp_path)
    run_sweep(cells, tmp_path)
    assert Run.is_complete(cell_path(tmp_path, cells[0]))


# The report's last line counts the runs computed in the invocation: a cached run that the
# sweep does not reuse (no cell fingerprint, e.g. a plain Run.save or a colleague's older
# save) is recomputed, and was counted as reused.


def test_a_recomputed_run_is_counted_as_computed(tmp_path):
    sc = Scenario.paper().replace(duration=1.0)  # 2 steps
    reproduce(str(tmp_path), seeds=1, quick=True, jobs=1, scenario=sc)
    path = tmp_path / "runs" / "paper__moo3_ipopt__seed0.json"
    doc = json.loads(path.read_text())
    del doc["meta"]["cell_fingerprint"]
    path.write_text(json.dumps(doc))
    res = reproduce(str(tmp_path), seeds=1, quick=True, jobs=1, scenario=sc)
    assert "cell_fingerprint" in json.loads(path.read_text())["meta"]  # it was recomputed
    last = res["report"].strip().splitlines()[-1]
    assert re.search(r"; 1 of 10 closed-loop runs computed in this invocation", last), last


# A folder named like a cell's result is refused before any work (README: "A folder in the
# way of an output file is refused before any work, by every command"); it was refused only
# when that cell's run was saved, after every cell before it had run, and the cell itself.


@pytest.mark.parametrize("ext", [".json", ".npz"])
def test_a_folder_in_the_way_of_a_result_is_refused_before_any_run(tmp_path, ext):
    spec = {"kind": "grid", "objective": "separation", "n": 3}
    cells = cells_for({"paper": Scenario.paper()}, {"g": spec}, [0, 1, 2], steps=1)
    os.mkdir(cell_path(tmp_path, cells[-1]) + ext)
    with pytest.raises(ValueError, match=rf"out_dir: cannot write .*seed2__steps1\{ext}: a folder"):
        run_sweep(cells, tmp_path)
    assert not [
        n for n in os.listdir(tmp_path) if n.endswith((".json", ".npz")) and "seed2" not in n
    ]


# found by review of the checks above


def test_results_are_read_in_binary_mode_where_os_open_has_text_mode(tmp_path, monkeypatch):
    # found by review: os.open opens in text mode on Windows unless given O_BINARY (CR LF
    # read as LF, Ctrl-Z ends the read): every .npz failed its digest there. A stand-in
    # O_BINARY bit, removed before the real os.open, tells whether the reader asks for it
    cells = _cells()
    run_sweep(cells, tmp_path)
    fake = 1 << 28
    monkeypatch.setattr(os, "O_BINARY", fake, raising=False)
    real_open, asked = os.open, []

    def recording_open(path, flags, *args, **kwargs):
        asked.append(flags)
        return real_open(path, flags & ~fake, *args, **kwargs)

    monkeypatch.setattr(os, "open", recording_open)
    Run.load(cell_path(tmp_path, cells[0]))
    assert asked and all(f & fake for f in asked)


def test_a_folder_under_a_result_name_is_named_not_a_file_descriptor(tmp_path):
    # found by review: os.fdopen of a folder raised IsADirectoryError naming the descriptor
    # ("Is a directory: 3") before the regular-file check ran
    cells = _cells()
    run_sweep(cells, tmp_path)
    base = cell_path(tmp_path, cells[0])
    os.remove(base + ".npz")
    os.mkdir(base + ".npz")
    with pytest.raises(ValueError, match=re.escape(base + ".npz") + ": not a regular file"):
        Run.load(base)
    with pytest.raises(FileNotFoundError, match="not a regular file"):
        load_results(cells, tmp_path)


@pytest.mark.parametrize("controls", [np.float64(1.0), np.zeros((2, 2, 2))])
def test_controls_of_another_rank_are_no_run_not_a_type_error(tmp_path, controls):
    # found by review: the message took len() of a 0-d controls array (TypeError), which
    # escaped Run.load, the resume check and load_results
    cells = _cells()
    run_sweep(cells, tmp_path)
    base = cell_path(tmp_path, cells[0])
    with np.load(base + ".npz") as z:
        a = {k: z[k] for k in z.files}
    _rewrite(base, {**a, "controls": controls})
    with pytest.raises(ValueError, match=r"\.npz: .* is a float64 array"):
        Run.load(base)
    assert not _done(str(tmp_path), cells[0])
    run_sweep(cells, tmp_path)  # recomputed
    assert load_results(cells, tmp_path)[cells[0].key].n_steps == 1


def test_two_lists_with_keys_differing_only_in_case_are_refused_by_run_sweep(tmp_path):
    # found by review: cells_for refuses them within one call, run_sweep did not when two
    # cells_for lists were joined (one file on macOS and Windows, the second over the first)
    sc = Scenario.paper()
    spec = {"g": {"kind": "grid", "objective": "separation", "n": 3}}
    a = cells_for({"paper": sc}, spec, [0], steps=1)
    b = cells_for({"Paper": sc}, spec, [0], steps=1)
    with pytest.raises(ValueError, match="differ only in case"):
        run_sweep(a + b, tmp_path / "out")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "edit",
    [
        lambda d: d["scenario"].__setitem__("r_safe", 999.0),
        lambda d: d.__setitem__("seed", 7),
    ],
    ids=["scenario", "seed"],
)
def test_an_edited_json_that_kept_its_fingerprint_is_not_the_cells_run(tmp_path, edit):
    """The fingerprint is what the .json says of itself: a .json whose scenario or seed was
    edited kept it, and load_results returned the edited run as the cell's (r_safe 999 for
    a cell of the paper's 50). It is recomputed by a sweep, refused by load_results."""
    cells = cells_for({"paper": Scenario.paper()}, {"g": {"kind": "grid", "n": 5}}, [0], steps=2)
    run_sweep(cells, tmp_path)
    path = cell_path(tmp_path, cells[0]) + ".json"
    with open(path) as fh:
        doc = json.load(fh)
    edit(doc)
    with open(path, "w") as fh:
        json.dump(doc, fh)
    assert not _done(str(tmp_path), cells[0])
    with pytest.raises(ValueError, match="another scenario, seed or step count"):
        load_results(cells, tmp_path)
    run_sweep(cells, tmp_path)  # recomputed
    run = load_results(cells, tmp_path)[cells[0].key]
    assert run.scenario == Scenario.paper() and run.seed == 0
