"""Control of a run from Python: Ctrl-C (SIGINT) stops a long simulate with
KeyboardInterrupt within a second and leaves no temporary file; the GIL is
released while the engine runs; several Python threads calling at once get
the same bits as one call alone; progress callables receive the events and
an exception raised in one stops the run and propagates.
"""

import json
import os
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

import etde
from conftest import assert_same_datasets, result_datasets

# About 40 s of simulation on 2 cores (0.2 s per 10^5 periods x 40
# replications measured): far longer than the 1 s before the signal.
LONG = {"simulate.periods": 5_000_000, "simulate.traces": 0}

_SCRIPT = textwrap.dedent("""
    import json, os, signal, sys, threading, time
    import etde

    threads = json.loads(sys.argv[1])
    with_progress = sys.argv[2] == "1"
    out = {}
    sent = {}

    def fire():
        sent["t"] = time.perf_counter()
        os.kill(os.getpid(), signal.SIGINT)

    def watchdog():  # the interrupt did not work: report and stop the process
        time.sleep(12)
        print(json.dumps({"outcome": "stuck", "since_signal": time.perf_counter() - sent.get("t", 0)}), flush=True)
        os._exit(3)

    events = []
    threading.Thread(target=watchdog, daemon=True).start()
    threading.Timer(1.0, fire).start()
    t0 = time.perf_counter()
    try:
        etde.simulate(overrides=%(long)r, threads=threads, progress=events.append if with_progress else False)
        out["outcome"] = "finished"
    except KeyboardInterrupt:
        t1 = time.perf_counter()
        out["outcome"] = "interrupted"
        out["latency"] = t1 - sent["t"]
        out["elapsed"] = t1 - t0
    out["events"] = len(events)
    # The engine is usable again after an interrupt.
    r = etde.evolve()
    out["after"] = bool(r.evolution.p_event.size > 0)
    print(json.dumps(out), flush=True)
""") % {"long": LONG}


def _interrupt(tmp_path: Path, threads, progress: bool) -> dict:
    work = tmp_path / "cwd"
    tmpdir = tmp_path / "tmp"
    work.mkdir()
    tmpdir.mkdir()
    script = tmp_path / "interrupt.py"
    script.write_text(_SCRIPT, encoding="utf-8")
    # This interpreter and its etde (the installed wheel or the develop build).
    env = dict(os.environ, TMPDIR=str(tmpdir))
    p = subprocess.run([sys.executable, str(script), json.dumps(threads), "1" if progress else "0"], cwd=work,
                       env=env, capture_output=True, text=True, timeout=60)
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    assert lines, f"no report (exit {p.returncode}): {p.stdout} {p.stderr}"
    out = json.loads(lines[-1])
    out["left_in_cwd"] = sorted(os.listdir(work))
    out["left_in_tmp"] = sorted(os.listdir(tmpdir))
    out["returncode"] = p.returncode
    return out


LATENCIES = []


@pytest.mark.parametrize("threads,progress", [(None, False), (1, False), (2, True)],
                         ids=["all-threads", "one-thread", "two-threads-progress"])
def test_ctrl_c_interrupts_simulate_within_a_second(tmp_path, threads, progress):
    out = _interrupt(tmp_path, threads, progress)
    assert out["outcome"] == "interrupted", out
    LATENCIES.append(out["latency"])
    assert out["latency"] < 1.0, f"KeyboardInterrupt {out['latency']:.3f} s after SIGINT"
    assert out["elapsed"] < 5.0, out  # the job itself runs ~40 s: it was really stopped
    assert out["left_in_cwd"] == [], f"files left in the working directory: {out['left_in_cwd']}"
    assert out["left_in_tmp"] == [], f"temporary files left: {out['left_in_tmp']}"
    assert out["after"] is True and out["returncode"] == 0
    if progress:
        assert out["events"] > 0
    print(f"interrupt latency {out['latency'] * 1000:.0f} ms (threads={threads}, progress={progress})")


# -- threads -------------------------------------------------------------------------

def test_four_threads_agree_bit_for_bit():
    """4 Python threads call etde.thresholds at once (threads=1, 2, None, 1),
    twice over, behind a barrier: every result equals one call alone."""
    over = {"system.A": 1.4, "thresholds.delays": 40}
    ref = result_datasets(etde.thresholds(overrides=over, threads=1))
    settings = [1, 2, None, 1]
    barrier = threading.Barrier(len(settings))
    results, errors = {}, []

    def work(k, th):
        try:
            for rnd in range(2):
                barrier.wait(timeout=30)
                results[(k, rnd)] = etde.thresholds(overrides=over, threads=th)
        except BaseException as e:  # reported below
            errors.append(e)

    ts = [threading.Thread(target=work, args=(k, th)) for k, th in enumerate(settings)]
    for t in ts:
        t.start()
    for t in ts:
        t.join(timeout=120)
    assert not errors, errors
    assert len(results) == 8
    for key, r in results.items():
        assert_same_datasets(result_datasets(r), ref, f"thread {key[0]} (threads={settings[key[0]]}) round {key[1]}")


def test_threads_setting_never_changes_bits():
    over = {"simulate.periods": 3000, "simulate.replications": 6}
    a = etde.simulate(overrides=over, threads=1)
    b = etde.simulate(overrides=over, threads=2)
    c = etde.simulate(overrides=over)
    assert_same_datasets(result_datasets(a), result_datasets(b), "simulate threads=1 vs 2")
    assert_same_datasets(result_datasets(a), result_datasets(c), "simulate threads=1 vs None")


def test_gil_is_released_while_the_engine_runs():
    """While a ~1 s simulate runs in another thread, the main thread keeps
    running Python (with the GIL held by the engine it would not)."""
    over = {"simulate.periods": 100_000, "simulate.traces": 0, "simulate.replications": 20}
    done = threading.Event()
    t = threading.Thread(target=lambda: (etde.simulate(overrides=over, threads=1), done.set()))
    ticks = 0
    t0 = time.perf_counter()
    t.start()
    while t.is_alive():
        ticks += 1
        time.sleep(0.001)
    elapsed = time.perf_counter() - t0
    t.join()
    assert done.is_set()
    # At least one tick per 10 ms of engine time (a held GIL gives ~1 in all).
    assert ticks >= max(5, int(elapsed / 0.01)), f"{ticks} ticks in {elapsed:.2f} s"


# -- progress ------------------------------------------------------------------------

def test_progress_callable_receives_events():
    events = []
    over = {"simulate.periods": 3000, "simulate.replications": 5}
    r = etde.simulate(overrides=over, progress=events.append)
    assert events, "no progress event"
    for e in events:
        assert set(e) >= {"what", "done", "total", "kind", "unit"}, e
        assert isinstance(e["what"], str) and isinstance(e["done"], int)
        if e["total"] is not None:
            assert 0 <= e["done"] <= e["total"], e
    reps = [e for e in events if e["unit"] == "replications"]
    assert reps and reps[-1]["done"] == reps[-1]["total"] == 5
    assert sorted(e["done"] for e in reps) == [e["done"] for e in reps]
    # Progress never changes the result.
    assert_same_datasets(result_datasets(r), result_datasets(etde.simulate(overrides=over)), "progress vs none")


def test_progress_true_runs(capsys):
    r = etde.thresholds(progress=True)
    capsys.readouterr()
    assert_same_datasets(result_datasets(r), result_datasets(etde.thresholds()), "progress=True vs False")


class _Stop(Exception):
    pass


def test_progress_exception_propagates_and_stops():
    calls = []

    def cb(e):
        calls.append(e)
        raise _Stop("stop here")

    full = []
    etde.thresholds(progress=full.append)
    with pytest.raises(_Stop, match="stop here"):
        etde.thresholds(progress=cb)
    # Workers running side by side may each deliver one event before the
    # stop is seen; the run does not go on to its end.
    assert 1 <= len(calls) <= 2 < len(full), f"{len(calls)} calls after the raise (a full run makes {len(full)})"


def test_progress_exception_stops_a_long_simulation():
    """Raised in the middle of a ~20 s simulation (at its first replication
    event, ~0.3 s in): the call returns within a second, not at the end."""
    long = {"simulate.periods": 1_000_000, "simulate.replications": 200, "simulate.traces": 0}
    t = {}

    def cb(e):
        if e["unit"] == "replications":
            t["raised"] = time.perf_counter()
            raise _Stop("enough")

    t0 = time.perf_counter()
    with pytest.raises(_Stop):
        etde.simulate(overrides=long, progress=cb)
    end = time.perf_counter()
    assert "raised" in t
    assert end - t["raised"] < 1.0, f"{end - t['raised']:.2f} s from the raise to the return"
    assert end - t0 < 8.0
