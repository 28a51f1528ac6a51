"""One function per registered command, ``sweep`` and ``open``.

Every call goes through the command registry of the Rust crate (the same
validation, run and HDF5 writer as ``etde <command>`` on the command line),
so a Python result and the CLI's file for the same job hold the same bits.
"""

from __future__ import annotations

import os

from . import _etde
from ._errors import JobError, name_the_key
from ._progress import sink
from ._result import Result

# `typing` costs ~10 ms at import: only type checkers read it.
TYPE_CHECKING = False
if TYPE_CHECKING:
    from collections.abc import Mapping
    from typing import Any, Dict, List, Optional, Union

    Job = Union[None, str, "os.PathLike[str]", Mapping]


def _is_mapping(x: object) -> bool:
    # Duck-typed (collections.abc costs ~6 ms at import): a dict or
    # anything with keys() and items().
    return isinstance(x, dict) or (hasattr(x, "keys") and hasattr(x, "items") and hasattr(x, "__getitem__"))

__all__ = ["evolve", "thresholds", "majorize", "region", "design", "simulate", "sweep", "open", "commands", "run", "rate"]


def commands() -> List[Dict[str, Any]]:
    """The registered commands: ``name``, ``about``, ``default_job``,
    ``default_text``, ``flags`` and ``batch`` (whether a sweep may name it)."""
    return _etde.commands()


def _looks_like_path(s: str) -> bool:
    # A TOML job has a key = value or a [table]; a path has neither.
    return "\n" not in s and "=" not in s and not s.lstrip().startswith("[")


def job_text(command: str, job: Job = None, overrides: Optional[Mapping] = None) -> "tuple[str, Optional[str]]":
    """The TOML text of ``job`` for ``command`` with ``overrides`` applied
    (as a batch point applies its axes) and the job file's path, if any."""
    if overrides is not None and not _is_mapping(overrides):
        raise TypeError("overrides: give a dict of dotted job keys, e.g. {'system.A': 1.3}")
    path = None
    if isinstance(job, os.PathLike) or (isinstance(job, str) and _looks_like_path(job)):
        path = os.fspath(job)
        job = _etde.read_job(path)
    elif job is not None and not (isinstance(job, str) or _is_mapping(job)):
        raise TypeError(f"job: give None, a dict of job keys, a TOML string or a path, not {type(job).__name__}")
    if job is not None and not isinstance(job, str):
        job = dict(job)
    try:
        return _etde.job_text(command, job, dict(overrides) if overrides else None), path
    except JobError as e:
        raise name_the_key(e, job if isinstance(job, str) else "") from None


def _run(command: str, job: Job, overrides: Optional[Mapping], threads: Optional[int], progress: Any,
         flags: List[str]) -> Result:
    text, path = job_text(command, job, overrides)
    cb, close = sink(progress)
    try:
        run = _etde.run(command, text, path, flags, threads, cb)
    except JobError as e:
        raise name_the_key(e, text) from None
    finally:
        close()
    return Result._of_run(run)


def run(command: str, job: Job = None, *, overrides: Optional[Mapping] = None, threads: Optional[int] = None,
        progress: Any = False, **flags: bool) -> Result:
    """Run any registered command by name (``etde.commands()`` lists them;
    ``flags`` are its boolean options, e.g. ``verify=True`` for ``design``).

    >>> etde.run("evolve").command
    'evolve'
    """
    names = {c["name"]: c for c in _etde.commands()}
    if command not in names:
        raise ValueError(f"no command {command!r} (the commands: {', '.join(names)})")
    unknown = [f for f in flags if f not in names[command]["flags"]]
    if unknown:
        raise TypeError(f"{command} has no option {unknown[0]!r} (its options: {list(names[command]['flags'])})")
    return _run(command, job, overrides, threads, progress, [f for f, on in flags.items() if on])


def evolve(job: Job = None, *, overrides: Optional[Mapping] = None, threads: Optional[int] = None,
           progress: Any = False) -> Result:
    """Density evolution for given thresholds (``etde evolve``).

    ``job`` is ``None`` (the built-in default), a dict of job keys, a TOML
    string or a path; ``overrides`` sets dotted keys as a sweep does;
    ``threads`` (``None``: all cores) never changes a result's bits.

    >>> r = etde.evolve()
    >>> r["thresholds/delta"].shape == r.evolution.p_event.shape
    True
    >>> bool(abs(r.markov.pi_idle.sum() + r.markov.tail_mass - 1) < 1e-12)
    True
    """
    return _run("evolve", job, overrides, threads, progress, [])


def thresholds(job: Job = None, *, overrides: Optional[Mapping] = None, threads: Optional[int] = None,
               progress: Any = False) -> Result:
    """Thresholds Δ_d that hit the policy's target event probabilities
    (``etde thresholds``).

    >>> r = etde.thresholds(overrides={"policy.p_event": 0.5})
    >>> bool(abs(r.thresholds.p_event[0] - 0.5) < 1e-9)
    True
    """
    return _run("thresholds", job, overrides, threads, progress, [])


def majorize(job: Job = None, *, overrides: Optional[Mapping] = None, threads: Optional[int] = None,
             progress: Any = False) -> Result:
    """Each density's radial CDF against its majorizing Gaussian bound
    (``etde majorize``).

    >>> r = etde.majorize()
    >>> r.majorization.cdf.shape == r.majorization.cdf_bound.shape
    True
    """
    return _run("majorize", job, overrides, threads, progress, [])


def region(job: Job = None, *, overrides: Optional[Mapping] = None, threads: Optional[int] = None,
           progress: Any = False) -> Result:
    """The stability region over event probability × persistence
    (``etde region``).

    >>> r = etde.region(overrides={"region.p_event_points": 5, "region.persistence_points": 4})
    >>> r.region.stable.shape
    (5, 4)
    """
    return _run("region", job, overrides, threads, progress, [])


def design(job: Job = None, *, overrides: Optional[Mapping] = None, threads: Optional[int] = None,
           progress: Any = False, verify: bool = False, calibrate: bool = False) -> Result:
    """Joint design of policies and network parameters (``etde design``);
    ``verify`` and ``calibrate`` are the CLI's ``--verify`` and
    ``--calibrate``."""
    flags = [f for f, on in (("verify", verify), ("calibrate", calibrate)) if on]
    return _run("design", job, overrides, threads, progress, flags)


def simulate(job: Job = None, *, overrides: Optional[Mapping] = None, threads: Optional[int] = None,
             progress: Any = False) -> Result:
    """Monte Carlo of the real network (``etde simulate``); Ctrl-C stops it
    within a second.

    >>> r = etde.simulate(overrides={"simulate.periods": 2000, "simulate.replications": 4})
    >>> r.simulation.reliability.shape  # one per loop of the 5-loop network
    (5,)
    """
    return _run("simulate", job, overrides, threads, progress, [])


def rate(job: Job = None, *, overrides: Optional[Mapping] = None, threads: Optional[int] = None,
         progress: Any = False) -> Result:
    """The remote-estimation table (``etde rate``): the constant threshold
    k(α) for each rate α, with the rate N and the distortion before and
    after the update, and the optimal Lagrangian points.

    >>> r = etde.rate({"system": {"A": 1.0, "noise_cov": 1.0}, "network": {"delivery": 1.0},
    ...                "rates": {"values": [0.1, 0.5]}})
    >>> bool(r["rate/delta"][0] > r["rate/delta"][1])
    True
    """
    return _run("rate", job, overrides, threads, progress, [])


def sweep(sweep: Union[str, "os.PathLike[str]", Mapping], out_dir: Union[str, "os.PathLike[str]"], *,
          threads: int = 1, progress: Any = False) -> Result:
    """Run a sweep locally into the batch folder ``out_dir`` (resumable,
    as ``etde batch``), merge it into ``out_dir/merged.h5`` (as
    ``etde merge``) and return the merged result.

    ``sweep`` is a sweep file's path, its TOML text or a dict of its keys
    (``command``, ``base`` or ``job``, ``sweep``, ``batch``); a relative
    ``base`` is taken from the sweep file's folder (else the current one).

    A point that fails does not stop the sweep (as on the command line,
    where ``etde batch`` then exits 3): the result's ``failed`` is the
    number of failed points (0 when every point ran), each listed in
    ``points/status`` (1) and ``points/error``, its results NaN.
    """
    origin = "."
    if _is_mapping(sweep):
        text = _etde.job_text("evolve", dict(sweep), None)
    elif isinstance(sweep, os.PathLike) or (isinstance(sweep, str) and _looks_like_path(sweep)):
        path = os.fspath(sweep)
        origin = os.path.dirname(path) or "."
        text = _etde.read_job(path)
    elif isinstance(sweep, str):
        text = sweep
    else:
        raise TypeError(f"sweep: give a path, a TOML string or a dict, not {type(sweep).__name__}")
    cb, close = sink(progress)
    try:
        merged, failed = _etde.sweep(text, origin, os.fspath(out_dir), threads, cb)
    finally:
        close()
    result = open(merged)
    result.failed = int(failed)
    return result


def open(path: Union[str, "os.PathLike[str]"]) -> Result:  # noqa: A001 (the documented name)
    """Read any etde HDF5 file (a run's file or a merged sweep) as a result.

    >>> r = etde.evolve()
    >>> import tempfile, os
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = r.save(os.path.join(d, "out.h5"))
    ...     back = etde.open(p)
    ...     same = bool((back.evolution.p_event == r.evolution.p_event).all())
    >>> same
    True
    """
    p = os.fspath(path)
    return Result._of_file(_etde.read(p), p)
