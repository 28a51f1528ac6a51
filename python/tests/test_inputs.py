"""Job inputs: a dict, a TOML string, a str path and a pathlib.Path give the
same bits; ``overrides`` is a batch point (checked against ``etde batch`` +
``etde merge`` of the CLI, point by point); ``etde.sweep`` writes the same
merged file as the CLI; bad inputs raise JobError / OSError / TypeError /
ValueError with the key, the value and what is allowed.
"""

import re
from pathlib import Path

import numpy as np
import pytest

import etde
from conftest import (DATA, assert_same_datasets, is_runtime, load_toml, read_h5, result_datasets, run_cli,
                      same_bits, text_list, why_different)

THRESHOLDS = DATA / "threshold_example.toml"
STABLE = DATA / "stable_plant.toml"


# -- the four ways to give a job -------------------------------------------------

@pytest.mark.parametrize("command,example", [("thresholds", THRESHOLDS), ("evolve", STABLE),
                                             ("simulate", DATA / "simulate_example.toml")])
def test_dict_string_path_agree(command, example):
    fn = getattr(etde, command)
    over = {"simulate.periods": 3000, "simulate.replications": 4} if command == "simulate" else None
    text = example.read_text(encoding="utf-8")
    as_dict = load_toml(text)
    by_path = fn(example, overrides=over)
    by_str = fn(str(example), overrides=over)
    by_text = fn(text, overrides=over)
    by_dict = fn(as_dict, overrides=over)
    ref = result_datasets(by_path)
    assert len(ref) > 5
    for name, r in (("str path", by_str), ("TOML string", by_text), ("dict", by_dict)):
        assert_same_datasets(result_datasets(r), ref, f"{command}: {name} vs pathlib.Path")
        assert r.command == command
    if over is None:
        # The file's own text is the job recorded, as the CLI records it.
        assert by_path.job == text and by_str.job == text and by_text.job == text
    # A dict's job text is TOML that reads back as the same dict.
    if over is None:
        assert load_toml(by_dict.job) == as_dict


def test_default_job_is_the_documented_example():
    """job=None runs the command's built-in default, which for thresholds is
    data/threshold_example.toml (README)."""
    assert_same_datasets(result_datasets(etde.thresholds()), result_datasets(etde.thresholds(THRESHOLDS)),
                         "thresholds(): default vs data/threshold_example.toml")


def test_overrides_equal_edited_dict():
    """overrides={"system.A": 1.3} is the same job as the dict with A = 1.3."""
    d = load_toml(THRESHOLDS.read_text(encoding="utf-8"))
    d["system"]["A"] = 1.3
    d["policy"]["p_event"] = 0.6
    a = etde.thresholds(THRESHOLDS, overrides={"system.A": 1.3, "policy.p_event": 0.6})
    b = etde.thresholds(d)
    assert_same_datasets(result_datasets(a), result_datasets(b), "overrides vs edited dict")
    c = etde.thresholds(THRESHOLDS)
    assert not same_bits(a.thresholds.delta, c.thresholds.delta), "the overrides changed nothing"


# -- overrides are batch points ------------------------------------------------

SWEEP_AXES = {"system.A": [1.2, 1.4], "policy.p_event": [0.6, 0.85]}


def _sweep_text(base: Path) -> str:
    return (f'command = "thresholds"\nbase = "{base.as_posix()}"\n\n[sweep]\n'
            '"system.A" = [1.2, 1.4]\n"policy.p_event" = [0.6, 0.85]\n\n[batch]\npoints_per_file = 2\n')


@pytest.fixture(scope="module")
def cli_merged(cli, tmp_path_factory):
    """A 2 x 2 thresholds sweep run by `etde batch` and `etde merge`."""
    d = tmp_path_factory.mktemp("cli_sweep")
    sweep = d / "sweep.toml"
    sweep.write_text(_sweep_text(THRESHOLDS), encoding="utf-8")
    p = run_cli(cli, "batch", sweep, "-q", "-o", d / "out", "--threads", 2, cwd=d)
    assert p.returncode == 0, p.stderr
    p = run_cli(cli, "merge", d / "out", "-q", cwd=d)
    assert p.returncode == 0, p.stderr
    merged = d / "out" / "merged.h5"
    assert merged.is_file()
    return sweep, merged


def test_merged_layout(cli_merged):
    _, merged = cli_merged
    data, attrs = read_h5(merged)
    assert attrs[""]["batch_command"] == "thresholds"
    for k, v in SWEEP_AXES.items():
        assert data[f"sweep/{k}"].tolist() == v
    assert data["points/status"].shape == (2, 2) and (data["points/status"] == 0).all()
    assert data["results/thresholds/delta"].shape[:2] == (2, 2)


def test_overrides_equal_batch_points(cli_merged):
    """Each point of the CLI's merged sweep equals etde.thresholds with that
    point's values as overrides: every result dataset, at [i, j], bit for bit
    (the merge keeps integer and flag types where every point has every
    value, and widens them to float64, exactly, where it must fill NaN);
    the point's resolved job is the result's job text."""
    _, merged = cli_merged
    data, _ = read_h5(merged)
    a_values, p_values = data["sweep/system.A"], data["sweep/policy.p_event"]
    jobs = np.asarray(text_list(data["points/job"]), dtype=object).reshape(data["points/job"].shape)
    compared = 0
    for i, a in enumerate(a_values):
        for j, pe in enumerate(p_values):
            r = etde.thresholds(THRESHOLDS, overrides={"system.A": float(a), "policy.p_event": float(pe)})
            assert r.job == jobs[i, j], f"point ({a}, {pe}): job text differs"
            for path in r.datasets():
                m = f"results/{path}"
                assert m in data, f"{m} missing from the merged file"
                ours = np.asarray(r[path])
                if r.dims(path) == (path.rsplit("/", 1)[-1],) and data[m].ndim == ours.ndim:
                    # An index dimension scale: the merged group's scale of
                    # that name, not stacked along the sweep (as long as
                    # the longest point's axis).
                    assert same_bits(ours, data[m][: len(ours)]), f"{path}: the merged scale differs"
                    continue
                theirs = np.asarray(data[m][i, j])
                if ours.dtype != theirs.dtype:
                    ours, theirs = ours.astype(np.float64), theirs.astype(np.float64)
                if theirs.shape != ours.shape:  # padded with NaN to the longest point
                    theirs = theirs[tuple(slice(0, n) for n in ours.shape)]
                assert same_bits(ours, theirs), f"point ({a}, {pe}) {path}: {why_different(ours, theirs)}"
                compared += 1
    assert compared >= 4 * 40


def _merged_without_runtime(path: Path):
    data, attrs = read_h5(path)
    return {p: v for p, v in data.items() if not is_runtime(p)}, attrs


@pytest.mark.parametrize("given", ["path", "text", "dict"])
def test_sweep_equals_cli_batch_merge(cli_merged, tmp_path, given):
    """etde.sweep gives the merged file of `etde batch` + `etde merge`."""
    sweep, merged = cli_merged
    text = _sweep_text(THRESHOLDS)
    arg = {"path": sweep, "text": text, "dict": load_toml(text)}[given]
    r = etde.sweep(arg, tmp_path / "out", threads=2)
    ours_file = tmp_path / "out" / "merged.h5"
    assert ours_file.is_file()
    d1, a1 = _merged_without_runtime(ours_file)
    d2, a2 = _merged_without_runtime(merged)
    assert_same_datasets(d1, d2, f"etde.sweep({given}) vs CLI batch+merge")
    for key in ("batch_command", "command", "sweep_toml", "etde_version"):
        assert a1[""].get(key) == a2[""].get(key), f"root attribute {key}"
    # The returned result is the merged file read back.
    assert_same_datasets({p: r[p] for p in r.datasets()}, read_h5(ours_file)[0], "sweep result vs its file")
    assert r.attrs["batch_command"] == "thresholds"


def test_sweep_resumes(cli_merged, tmp_path):
    """A second etde.sweep into the same folder reruns nothing and gives the
    same merged datasets."""
    sweep, _ = cli_merged
    etde.sweep(sweep, tmp_path / "out", threads=1)
    first, _ = _merged_without_runtime(tmp_path / "out" / "merged.h5")
    parts = sorted(p.name for p in (tmp_path / "out").iterdir())
    etde.sweep(sweep, tmp_path / "out", threads=1)
    again, _ = _merged_without_runtime(tmp_path / "out" / "merged.h5")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == parts
    assert_same_datasets(first, again, "resumed sweep")


def test_sweep_example_lists_its_points(cli):
    """The repository's sweep example is a valid sweep for the CLI (45 points)."""
    p = run_cli(cli, "batch", DATA / "sweep_example.toml", "--list")
    assert p.returncode == 0, p.stderr
    assert "45" in p.stdout + p.stderr


# -- bad inputs --------------------------------------------------------------------

def _job_error(fn, *a, **k) -> etde.JobError:
    with pytest.raises(etde.JobError) as ei:
        fn(*a, **k)
    e = ei.value
    assert isinstance(e, ValueError)
    return e


@pytest.mark.parametrize("command,job,overrides,key,value,expected_words", [
    ("thresholds", None, {"system.A": float("nan")}, "system.A", "NaN", "finite"),
    ("thresholds", None, {"system.A": float("inf")}, "system.A", None, "finite"),
    ("thresholds", None, {"system.noise_cov": 0.0}, "system.noise_cov", "0", "> 0"),
    ("thresholds", None, {"system.noise_cov": -1.0}, "system.noise_cov", "-1", "> 0"),
    ("thresholds", None, {"network.persistence": 1.5}, "network.persistence", "1.5", "(0, 1]"),
    ("thresholds", None, {"network.persistence": 0.0}, "network.persistence", "0", "(0, 1]"),
    ("evolve", STABLE, {"network.delivery": 2.0}, "network.delivery", "2", "(0, 1]"),
    ("evolve", DATA / "majorization_example.toml", {"network.busy": 1.0}, "network.busy", "1", "[0, 1)"),
    ("thresholds", None, {"policy.p_event": 1.5}, "policy.p_event", "1.5", "(0, 1)"),
    ("thresholds", None, {"policy.p_event": -0.1}, "policy.p_event", "-0.1", "(0, 1)"),
    ("evolve", DATA / "order2_example.toml", {"system.A": [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]}, "system.A", None,
     "square"),
    ("evolve", STABLE, {"thresholds.values": [0.3, -1.0]}, "thresholds.values", None, "> 0"),
])
def test_bad_values(command, job, overrides, key, value, expected_words):
    e = _job_error(getattr(etde, command), job, overrides=overrides)
    # An element of a list is named by its 1-based index, as in dotted
    # override keys: thresholds.values.2.
    assert e.key == key or re.fullmatch(re.escape(key) + r"\.[1-9][0-9]*", e.key or ""), f"key {e.key!r}: {e}"
    if value is not None:
        assert e.value == value, f"value {e.value!r}: {e}"
    assert e.value is not None and str(e.value).strip()
    assert e.expected and expected_words in e.expected, f"expected {e.expected!r}"
    assert key in str(e)


def test_bad_value_same_as_cli(cli, tmp_path):
    """The CLI says the same for the same job (exit 2, the key and the range)."""
    text, _ = etde._api.job_text("evolve", STABLE, {"system.noise_cov": -1.0})
    f = tmp_path / "bad.toml"
    f.write_text(text, encoding="utf-8")
    p = run_cli(cli, "evolve", f, "-o", tmp_path / "x.h5", cwd=tmp_path)
    assert p.returncode == 2
    e = _job_error(etde.evolve, f)
    assert str(e) in p.stderr and e.key in p.stderr and e.expected in p.stderr
    assert not (tmp_path / "x.h5").exists()


def test_missing_section_names_it():
    e = _job_error(etde.evolve, {"system": {"A": 2.0, "noise_cov": 1.0}})
    assert e.key == "network"
    assert "persistence" in e.expected


def test_malformed_toml():
    e = _job_error(etde.evolve, "[system\nA = 1.0\n")
    assert "TOML" in str(e) or "toml" in str(e)


@pytest.mark.parametrize("how", ["overrides", "dict"])
def test_unknown_key_names_it(how):
    if how == "overrides":
        e = _job_error(etde.thresholds, overrides={"system.bogus": 1})
    else:
        d = load_toml(THRESHOLDS.read_text(encoding="utf-8"))
        d["system"]["bogus"] = 2
        e = _job_error(etde.thresholds, d)
    assert e.key == "system.bogus"
    assert e.value is not None and "bogus" in e.value
    assert e.expected and "noise_cov" in e.expected


def test_unknown_key_is_a_job_error():
    """Even before PB2 is fixed: an unknown key is refused as a JobError that
    names the key in its message."""
    e = _job_error(etde.thresholds, overrides={"system.bogus": 1})
    assert "bogus" in str(e)


def test_wrong_type_names_key():
    e = _job_error(etde.evolve, overrides={"system.A": "abc"})
    assert e.key == "system.A"


def test_wrong_type_has_value_and_expected():
    e = _job_error(etde.evolve, overrides={"system.A": "abc"})
    assert e.value is not None and "abc" in e.value
    assert e.expected and "number" in e.expected


def test_missing_file(tmp_path):
    with pytest.raises(OSError):
        etde.evolve(tmp_path / "no_such_job.toml")
    with pytest.raises(FileNotFoundError):
        etde.evolve(str(tmp_path / "no_such_job.toml"))
    with pytest.raises(OSError):
        etde.open(tmp_path / "no_such.h5")


@pytest.mark.parametrize("kwargs", [{"job": 3}, {"job": 2.5}, {"job": [("system.A", 1.0)]}, {"overrides": [1]},
                                    {"overrides": "system.A=1"}, {"progress": 3}])
def test_wrong_types(kwargs):
    with pytest.raises(TypeError):
        etde.evolve(**kwargs)


def test_sweep_wrong_type(tmp_path):
    with pytest.raises(TypeError):
        etde.sweep(3, tmp_path / "out")


@pytest.mark.parametrize("threads", [0, -1, 4097, 10**5, 10**9, 2**70])
def test_threads_must_be_positive(threads, tmp_path):
    with pytest.raises(ValueError):
        etde.evolve(threads=threads)
    with pytest.raises(ValueError):
        etde.thresholds(threads=threads)
    with pytest.raises(ValueError):
        etde.sweep(DATA / "sweep_example.toml", tmp_path / "out", threads=threads)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("threads", [4097, 10**9])
def test_too_many_threads_is_the_clis_error(threads):
    """The CLI's limit [1, 4096], raised before any pool starts (it used to
    hang on 10**9 while the pool spawned its threads)."""
    with pytest.raises(etde.JobError) as e:
        etde.simulate(threads=threads)
    assert e.value.key == "threads" and "[1, 4096]" in str(e.value), str(e.value)


# -- numerical limits ------------------------------------------------------------

def test_numerical_limit_is_numerical_error(cli, tmp_path):
    """A grid over numerics.max_points: the CLI exits 1 (failed, not bad
    input) and Python raises etde.NumericalError (a RuntimeError, not a
    JobError) with the same message."""
    over = {"numerics.max_points": 64}
    with pytest.raises(etde.NumericalError) as ei:
        etde.evolve(DATA / "majorization_example.toml", overrides=over)
    e = ei.value
    assert isinstance(e, RuntimeError) and not isinstance(e, etde.JobError)
    assert "numerics.max_points" in str(e)
    # Issue 30.4: the key that sets the limit, what the grid needs and the
    # key's value, as fields a caller can act on.
    assert e.key == "numerics.max_points" and e.limit == 64.0 and e.needed > 64.0, (e.key, e.needed, e.limit)
    text, _ = etde._api.job_text("evolve", DATA / "majorization_example.toml", over)
    f = tmp_path / "j.toml"
    f.write_text(text, encoding="utf-8")
    p = run_cli(cli, "evolve", f, "-o", tmp_path / "x.h5", cwd=tmp_path)
    assert p.returncode == 1, p.stderr
    assert str(e) in p.stderr
    assert not (tmp_path / "x.h5").exists()


def test_sweep_counts_its_failed_points(cli, tmp_path):
    """Issue 30.4: etde.sweep returns the failed-point count that the CLI
    turns into exit 3 (it used to be discarded): a two-point sweep whose
    first point hits numerics.max_points."""
    base = (DATA / "majorization_example.toml").as_posix()
    text = f'command = "evolve"\nbase = "{base}"\n[sweep]\n"numerics.max_points" = [64, 4194304]\n'
    r = etde.sweep(text, tmp_path / "out")
    assert r.failed == 1
    assert list(np.asarray(r["points/status"]).ravel()) == [1, 0]
    assert "numerics.max_points" in text_list(r["points/error"])[0]
    ok = etde.sweep(DATA / "sweep_example.toml", tmp_path / "ok", threads=2)
    assert ok.failed == 0
    assert etde.evolve().failed is None
    f = tmp_path / "s.toml"
    f.write_text(text, encoding="utf-8")
    p = run_cli(cli, "batch", "-q", f, "-o", tmp_path / "cli_out", cwd=tmp_path)
    assert p.returncode == 3, p.stderr


def test_out_of_range_limit_is_job_error():
    """numerics.max_memory outside [2^20, 2^60] is bad input, naming the key."""
    e = _job_error(etde.evolve, overrides={"numerics.max_memory": 1000})
    assert e.key == "numerics.max_memory"
    assert e.expected


def test_save_refuses_the_jobs_own_input(tmp_path):
    """Issue 29.5: ``r.save(job_file)`` overwrote the job file; the CLI's
    ``-o job.toml`` is refused, so is this, and the file is left as it was."""
    job = tmp_path / "job.toml"
    job.write_text((DATA / "stable_plant.toml").read_text())
    before = job.read_bytes()
    r = etde.evolve(job)
    with pytest.raises(etde.JobError) as e:
        r.save(job)
    assert "input" in str(e.value), str(e.value)
    assert job.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["job.toml"]
    # Another name is fine.
    r.save(tmp_path / "out.h5")
    assert (tmp_path / "out.h5").exists()


@pytest.mark.parametrize("index", [0, 1.5, None, ("evolution", "thresholds")])
def test_a_result_is_indexed_by_paths(index):
    """Issue 29.8: ``r[0]`` raised AttributeError ("'int' object has no
    attribute 'strip'"); a TypeError says what indexes a result."""
    r = etde.evolve(DATA / "stable_plant.toml")
    with pytest.raises(TypeError, match="indexed by"):
        r[index]
    with pytest.raises(TypeError, match="indexed by"):
        r["evolution"][index]


def test_reading_a_missing_file_says_read():
    """Issue 29.8: ``etde.open('missing.h5')`` said "cannot write output"."""
    with pytest.raises(FileNotFoundError) as e:
        etde.open("no-such-file-here.h5")
    assert "cannot read" in str(e.value) and "write" not in str(e.value), str(e.value)


def test_numpy_integers_are_thread_counts():
    """A numpy integer is an integer (it has __index__); a bool is not."""
    r = etde.evolve(DATA / "stable_plant.toml", threads=np.int64(1))
    assert r.datasets()
    with pytest.raises(TypeError):
        etde.evolve(threads=True)
