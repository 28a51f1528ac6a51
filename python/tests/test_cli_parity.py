"""The Python calls and the CLI run the same code: for every command and
every data/*.toml example, either both refuse the job (the CLI with exit 2,
Python with etde.JobError naming the same key) or the Python result's
datasets equal the CLI's HDF5 file bit for bit (same paths, dtypes, shapes
and bytes; run-time datasets such as simulation/seconds left out), with the
same attributes; ``r.save(p)`` writes that same file.

The reference is the CLI binary's own HDF5 file, read with h5py. Examples
that take seconds run shrunk (SHRINK): the shrunk job is written to a file
and BOTH sides run that file, so the comparison is still like for like.
"""

from pathlib import Path

import numpy as np
import pytest

import etde
from conftest import (EXAMPLES, assert_same_datasets, read_h5, result_datasets, run_cli, write_job)

h5py = pytest.importorskip("h5py", reason="h5py is needed to read the CLI's HDF5 files")

COMMANDS = [c["name"] for c in etde.commands()]

_DESIGN = {
    # The full boxes reach uncertified corners whose exact-model fixed points
    # are slow; a box around the optimum and a short search cost ~0.2 s.
    "design.variables": {"policy.p_event": [0.6, 0.9], "network.persistence": [0.3, 0.5]},
    "design.scan": 3, "design.starts": 1, "design.max_iters": 4,
}
_SIM = {"simulate": {"periods": 2000, "warmup": 100, "replications": 4, "seed": 3}}

# (command, example stem) -> overrides that make the job fast.
SHRINK = {
    ("evolve", "order2_example"): {"output.densities": [1]},
    ("majorize", "order2_example"): {"output.densities": [1]},
    ("design", "design_example"): _DESIGN,
    ("design", "simulate_example"): _DESIGN,
    ("design", "threshold_example"): _DESIGN,
    # Under the coupled model every evaluation is a coupled fixed point:
    # the full search (358 evaluations) takes over a minute; a short one in
    # a box around its optimum (p_event 0.45, persistence 0.254) seconds.
    ("design", "threshold_coupled"): {
        **_DESIGN,
        "design.variables": {"policy.p_event": [0.45, 0.6], "network.persistence": [0.2, 0.3]},
    },
}

# Flag runs of the commands that have flags: (command, example, overrides, flags).
FLAG_CASES = [
    ("design", "design_example", {**_DESIGN, **_SIM}, ["verify"]),
    ("design", "design_example", {**_DESIGN, **_SIM}, ["calibrate"]),
]

PAIRS = [(c, e) for c in COMMANDS for e in EXAMPLES]


def _call(command, job, overrides=None, flags=()):
    kw = {f: True for f in flags}
    return getattr(etde, command)(job, overrides=overrides, **kw)


def _compare_to_cli(r, cli_file: Path, what: str) -> int:
    data, attrs = read_h5(cli_file)
    n = assert_same_datasets(result_datasets(r), data, what)
    root = attrs[""]
    assert r.attrs["command"] == root["command"], what
    assert r.attrs["job_toml"] == root["job_toml"], what
    assert r.command == root["command"] and r.job == root["job_toml"], what
    assert dict(r.attrs) == root, f"{what}: root attributes differ"
    bad = [p for p in attrs if p and r.info(p) != attrs[p]]
    assert not bad, f"{what}: attributes differ at {bad[:10]}: {[(r.info(p), attrs[p]) for p in bad[:2]]}"
    return n


def _save_matches(r, cli_file: Path, tmp: Path, what: str) -> None:
    saved = r.save(tmp / "saved.h5")
    assert Path(saved).is_file()
    d1, a1 = read_h5(Path(saved))
    d2, a2 = read_h5(cli_file)
    assert_same_datasets(d1, d2, f"{what}: save()")
    assert a1 == a2, f"{what}: save() attributes differ at {[p for p in a2 if a1.get(p) != a2[p]][:10]}"


@pytest.mark.parametrize("command,example", PAIRS, ids=[f"{c}-{e.stem}" for c, e in PAIRS])
def test_python_equals_cli(cli, tmp_path, command, example):
    shrink = SHRINK.get((command, example.stem))
    job = write_job(command, example, shrink, tmp_path / f"{example.stem}-shrunk.toml")
    out = tmp_path / "cli.h5"
    p = run_cli(cli, command, job, "-q", "-o", out, cwd=tmp_path)
    what = f"etde {command} {example.name}" + (f" (shrunk: {shrink})" if shrink else "")
    if p.returncode != 0:
        assert p.returncode == 2, f"{what}: CLI exit {p.returncode}, not a refusal: {p.stderr}"
        assert not out.exists(), f"{what}: a refused job left an output file"
        try:
            _call(command, job)
        except etde.JobError as err:
            e = err
        else:
            pytest.fail(f"{what}: the CLI refuses it (exit 2: {p.stderr.strip()}) but Python ran it")
        assert isinstance(e, ValueError)
        # The same refusal: the key the CLI names, the Python message in the CLI's.
        if e.key is not None:
            assert f"`{e.key}" in p.stderr, f"{what}: Python key {e.key!r} not in the CLI's error {p.stderr!r}"
        assert str(e).strip() and str(e).strip() in p.stderr, f"{what}: {str(e)!r} vs CLI {p.stderr!r}"
        return
    assert out.is_file(), f"{what}: CLI exit 0 without {out}"
    r = _call(command, job)
    n = _compare_to_cli(r, out, what)
    assert n > 0
    _save_matches(r, out, tmp_path, what)
    # etde.open reads the CLI's file back as the same result.
    _compare_to_cli(etde.open(out), out, f"{what}: etde.open")
    if shrink:
        # The example with the same overrides as a dict: the same result.
        r2 = _call(command, example, shrink)
        assert_same_datasets(result_datasets(r2), result_datasets(r), f"{what}: overrides vs shrunk file")


@pytest.mark.parametrize("command,example,overrides,flags", FLAG_CASES,
                         ids=[f"{c}-{e}-{'-'.join(f)}" for c, e, _, f in FLAG_CASES])
def test_flags_equal_cli(cli, tmp_path, command, example, overrides, flags):
    job = write_job(command, Path(f"{EXAMPLES[0].parent}/{example}.toml"), overrides, tmp_path / "job.toml")
    out = tmp_path / "cli.h5"
    p = run_cli(cli, command, job, "-q", "-o", out, *[f"--{f}" for f in flags], cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    r = _call(command, job, flags=flags)
    what = f"etde {command} --{' --'.join(flags)} {example}"
    _compare_to_cli(r, out, what)
    group = f"design/{flags[0]}"
    assert any(d.startswith(group + "/") for d in r.datasets()), f"{what}: no {group}/* in the result"
    _save_matches(r, out, tmp_path, what)


def test_jupyter_reprs():
    r = etde.thresholds()
    html = r._repr_html_()
    assert html.startswith("<pre>") and "network: M = 5" in html
    f = r.figure()
    assert f._repr_png_()[:4] == b"\x89PNG"


def test_every_pair_was_decided():
    """Sanity of the matrix itself: every command and example is in it, and
    the shrunk pairs exist."""
    assert set(COMMANDS) == {"evolve", "thresholds", "majorize", "region", "design", "simulate", "rate"}
    assert len(EXAMPLES) >= 10
    stems = {e.stem for e in EXAMPLES}
    assert all(s in stems for _, s in SHRINK)


def test_default_job_equals_cli(cli, tmp_path):
    """job=None is the command's built-in default, as `etde <command>` with
    no file: checked for thresholds and evolve (fast)."""
    for command in ("thresholds", "evolve"):
        out = tmp_path / f"{command}.h5"
        p = run_cli(cli, command, "-q", "-o", out, cwd=tmp_path)
        assert p.returncode == 0, p.stderr
        _compare_to_cli(_call(command, None), out, f"etde {command} (default job)")


def test_repr_is_cli_table(cli, tmp_path):
    """repr(r) is the table the CLI prints on stdout for the same job."""
    ex = Path(EXAMPLES[0].parent / "threshold_example.toml")
    p = run_cli(cli, "thresholds", ex, "-o", tmp_path / "t.h5", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    r = etde.thresholds(ex)
    table = repr(r).strip()
    assert table and table in p.stdout, f"repr:\n{table}\nCLI stdout:\n{p.stdout}"


def test_figure_png_svg():
    """r.figure(name) gives a PNG and an SVG (the figures of --plot)."""
    r = etde.evolve()
    assert r.figures, "evolve's default job draws figures with --plot"
    f = r.figure(r.figures[0])
    assert f.png[:8] == b"\x89PNG\r\n\x1a\n"
    assert "<svg" in f.svg
    assert f._repr_png_() == f.png
    with pytest.raises(KeyError):
        r.figure("no such figure")
    # dpi scales the PNG (the SVG is vector); out of range is refused.
    import struct

    size = lambda png: struct.unpack(">II", png[16:24])  # noqa: E731
    big = r.figure(r.figures[0], dpi=192)
    assert size(big.png) == tuple(2 * v for v in size(f.png))
    assert big.svg == f.svg
    with pytest.raises(ValueError, match="dpi"):
        r.figure(r.figures[0], dpi=10)


def test_figure_as_matplotlib():
    """Figure.to_matplotlib(): the same drawing as a matplotlib Figure of the PNG's size."""
    pytest.importorskip("matplotlib")
    import struct

    f = etde.thresholds().figure("thresholds")
    m = f.to_matplotlib()
    w, h = struct.unpack(">II", f.png[16:24])
    assert tuple(round(v) for v in m.get_size_inches() * m.dpi) == (w, h)
    assert len(m.axes) == 1 and m.axes[0].images


@pytest.mark.parametrize("command", ["evolve", "thresholds", "majorize", "region", "simulate"])
def test_figures_equal_cli_plot(cli, tmp_path, command):
    """r.figure(name) is byte for byte the PNG and SVG that `--plot` writes
    (default jobs; design is left out for its run time)."""
    p = run_cli(cli, command, "-q", "--plot", "-o", tmp_path / "x.h5", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    r = _call(command, None)
    drawn = sorted(f.name[2:-4] for f in tmp_path.glob("x_*.png"))
    assert drawn and sorted(r.figures) == drawn, f"CLI drew {drawn}, Python offers {r.figures}"
    for name in r.figures:
        f = r.figure(name)
        assert f.png == (tmp_path / f"x_{name}.png").read_bytes(), f"{command} {name}.png"
        assert f.svg == (tmp_path / f"x_{name}.svg").read_text(encoding="utf-8"), f"{command} {name}.svg"


def test_scalars_are_0d_and_flags_uint8():
    r = etde.thresholds()
    assert r["markov/tail_mass"].shape == () and r["markov/tail_mass"].dtype == np.float64
    assert r.stability.certified.dtype == np.uint8
    assert r["network/fixed_point_iterations"].dtype == np.uint64
    assert np.array_equal(r.thresholds.delta, r["/thresholds/delta"])
    with pytest.raises(KeyError):
        r["thresholds/no_such"]
    with pytest.raises(AttributeError):
        r.thresholds.no_such


def test_save_writes_the_csv_like_the_cli(cli, tmp_path):
    """`etde thresholds -o x.h5` writes x.csv beside it; r.save writes the same pair."""
    ex = EXAMPLES[0].parent / "threshold_example.toml"
    (tmp_path / "cli").mkdir()
    (tmp_path / "py").mkdir()
    p = run_cli(cli, "thresholds", ex, "-q", "-o", tmp_path / "cli" / "x.h5", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "cli" / "x.csv").is_file()
    etde.thresholds(ex).save(tmp_path / "py" / "x.h5")
    assert (tmp_path / "py" / "x.csv").read_bytes() == (tmp_path / "cli" / "x.csv").read_bytes()


def test_python_m_etde_is_the_command_line(cli, tmp_path):
    """``python -m etde …`` runs the binary's command line in-process: the
    same help, the same exit codes, and the same file bit for bit."""
    import subprocess
    import sys

    def run(*args):
        return subprocess.run([sys.executable, "-m", "etde", *args], cwd=tmp_path, capture_output=True,
                              text=True, timeout=120)

    h = run("--help")
    assert h.returncode == 0, h.stderr
    for c in COMMANDS + ["batch", "merge", "completions", "manpage"]:
        assert c in h.stdout, c
    v = run("--version")
    assert v.returncode == 0 and v.stdout.startswith(f"etde {etde.__version__} (commit "), v.stdout
    bad = run("evolve", "-q", "--threads", "0", "-o", "bad.h5")
    assert bad.returncode == 2 and "--threads" in bad.stderr, bad.stderr
    assert not (tmp_path / "bad.h5").exists()
    usage = run("no-such-command")
    assert usage.returncode == 2, usage.stderr
    job = next(p for p in EXAMPLES if p.name == "majorization_example.toml")
    ok = run("evolve", str(job), "-q", "--threads", "1", "-o", "py.h5")
    assert ok.returncode == 0, ok.stderr
    ref = run_cli(cli, "evolve", job, "-q", "--threads", "1", "-o", tmp_path / "cli.h5")
    assert ref.returncode == 0, ref.stderr
    d1, a1 = read_h5(tmp_path / "py.h5")
    d2, a2 = read_h5(tmp_path / "cli.h5")
    assert_same_datasets(d1, d2, "python -m etde evolve")
    assert a1 == a2
