"""Benchmark of the Python package beside the engine and the CLI, in one run.

1. Overhead of a call: `etde.evolve()` (the default job: validate, run,
   build the result's arrays) against the engine alone on the same job
   (`etde._etde.engine_seconds`: validate + run in Rust, nothing written),
   alternated in one process.
2. Whole process: `python -c "import etde; etde.thresholds()"` against
   `etde thresholds -o out.h5` (the CLI also writes its HDF5 file), with
   the interpreter alone (`python -c pass`) and `import etde` beside them,
   the four commands alternated.
3. What a running interpreter (a notebook, a script) pays: `import etde;
   etde.thresholds()` timed inside a fresh interpreter (first import,
   first call), against the CLI process plus reading its file back with
   h5py (the round trip the package saves), alternated with 2.

Child interpreters run without PYTHONDONTWRITEBYTECODE, so that they use
the bytecode pip compiled at install time, as a user's would.

Usage: python benches/python.py [--calls 60] [--processes 15] [--etde target/release/etde]
Prints a markdown table (medians, with the 10th–90th percentile range).
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, max(0, round(q * (len(xs) - 1))))]


def row(name, xs, unit=1e3):
    return f"| {name} | {statistics.median(xs) * unit:.2f} | {pct(xs, 0.1) * unit:.2f} – {pct(xs, 0.9) * unit:.2f} |"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--calls", type=int, default=60)
    ap.add_argument("--processes", type=int, default=15)
    ap.add_argument("--etde", default=os.path.join(os.path.dirname(__file__), "..", "target", "release", "etde"))
    a = ap.parse_args()
    import etde
    from etde import _etde

    text = next(c for c in etde.commands() if c["name"] == "evolve")["default_text"]
    etde.evolve()
    _etde.engine_seconds("evolve", text, 3)
    engine, call = [], []
    for _ in range(a.calls):
        engine.append(_etde.engine_seconds("evolve", text, 1)[0])
        t0 = time.perf_counter()
        etde.evolve()
        call.append(time.perf_counter() - t0)
    diffs = [c - e for c, e in zip(call, engine)]
    py, cli, bare, imp, inside, trip = [], [], [], [], [], []
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    timed = ("import time; t = time.perf_counter(); import etde; etde.thresholds(); "
             "print(time.perf_counter() - t)")
    try:
        import h5py
    except ImportError:
        h5py = None
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "t.h5")
        run = lambda cmd, **kw: subprocess.run(cmd, check=True, cwd=d, env=env, **kw)  # noqa: E731
        for _ in range(a.processes):
            t0 = time.perf_counter()
            run([sys.executable, "-c", "import etde; etde.thresholds()"])
            py.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            run([a.etde, "thresholds", "-o", out], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            cli.append(time.perf_counter() - t0)
            if h5py is not None:
                with h5py.File(out, "r") as f:
                    f.visititems(lambda _, o: o[()] if isinstance(o, h5py.Dataset) else None)
                trip.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            run([sys.executable, "-c", "pass"])
            bare.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            run([sys.executable, "-c", "import etde"])
            imp.append(time.perf_counter() - t0)
            got = run([sys.executable, "-c", timed], capture_output=True, text=True)
            inside.append(float(got.stdout))
    print(f"etde {etde.__version__}, Python {sys.version.split()[0]}, {os.cpu_count()} cores")
    print("| what | median (ms) | 10–90 % (ms) |\n|---|---|---|")
    print(row(f"engine alone, default evolve job ({a.calls} runs)", engine))
    print(row("`etde.evolve()` (same job)", call))
    print(row("call − engine, paired", diffs))
    print(row(f"process: `python -c \"import etde; etde.thresholds()\"` ({a.processes} runs)", py))
    print(row("process: `etde thresholds -o t.h5`", cli))
    print(row("process: `python -c pass` (the interpreter alone)", bare))
    print(row("process: `python -c \"import etde\"`", imp))
    print(row("in a fresh interpreter: `import etde; etde.thresholds()`", inside))
    if trip:
        print(row("process `etde thresholds -o t.h5`, then its file read back (h5py)", trip))


if __name__ == "__main__":
    main()
