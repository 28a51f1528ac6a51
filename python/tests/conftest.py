"""Shared helpers of the Python suite: the repository's paths, the CLI
binary, running it, reading its HDF5 files and comparing arrays bit for bit.

The CLI is ``$ETDE_BIN`` if set, else ``target/release/etde`` of the
repository; tests that need it skip (with the path in the reason) when it
is missing. Every test writes only in its own ``tmp_path``.
"""

import os
import subprocess
from pathlib import Path
from typing import Any, Dict, Iterable, Optional, Tuple

import numpy as np
import pytest

TESTS = Path(__file__).resolve().parent
REPO = TESTS.parents[1]
DATA = REPO / "data"
EXAMPLES = sorted(DATA.glob("*.toml"))

# Datasets whose value is a run-time measurement, not a result: left out of
# every bit-for-bit comparison.
RUNTIME_NAMES = {"seconds", "wall_s"}

# HDF5 dimension-scale bookkeeping (object references): not user attributes.
H5_BOOKKEEPING = {"DIMENSION_LIST", "REFERENCE_LIST", "CLASS", "NAME", "_Netcdf4Dimid", "_Netcdf4Coordinates"}


def load_toml(text: str) -> dict:
    """TOML text as a dict (tomllib, Python >= 3.11, else tomli; skips the
    test when neither is there)."""
    try:
        import tomllib as toml
    except ImportError:  # Python < 3.11
        toml = pytest.importorskip("tomli", reason="tomllib (Python >= 3.11) or tomli is needed to read TOML")
    return toml.loads(text)


def etde_bin() -> Path:
    return Path(os.environ.get("ETDE_BIN", REPO / "target" / "release" / "etde"))


@pytest.fixture(scope="session")
def cli() -> Path:
    """The etde CLI binary (skips when it is not built)."""
    b = etde_bin()
    if not b.is_file():
        pytest.skip(f"the etde CLI is not built at {b} (cargo build --release, or set ETDE_BIN)")
    return b


def run_cli(binary: Path, *args: Any, cwd: Optional[Path] = None, timeout: float = 120) -> subprocess.CompletedProcess:
    """``etde ARGS`` with output captured; never raises on a non-zero exit."""
    return subprocess.run([str(binary), *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    """A fresh temporary directory for one test's files."""
    return tmp_path


def is_runtime(path: str) -> bool:
    return path.rsplit("/", 1)[-1] in RUNTIME_NAMES


def _plain(v: Any) -> Any:
    """An attribute or text value as a comparable Python value."""
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.ndarray):
        if v.dtype.kind in "OSU":
            return [_plain(x) for x in v.ravel().tolist()]
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    return v


def read_h5(path: Path) -> Tuple[Dict[str, np.ndarray], Dict[str, Dict[str, Any]]]:
    """Every dataset of an HDF5 file (path without leading '/' -> array as
    stored) and the attributes of every object ('' is the root), with the
    dimension-scale bookkeeping left out."""
    h5py = pytest.importorskip("h5py", reason="h5py is needed to read the CLI's HDF5 files")
    data: Dict[str, np.ndarray] = {}
    attrs: Dict[str, Dict[str, Any]] = {}
    with h5py.File(path, "r") as f:
        attrs[""] = {k: _plain(v) for k, v in f.attrs.items() if k not in H5_BOOKKEEPING}

        def visit(name: str, obj: Any) -> None:
            attrs[name] = {k: _plain(v) for k, v in obj.attrs.items() if k not in H5_BOOKKEEPING}
            if isinstance(obj, h5py.Dataset):
                data[name] = obj[()]

        f.visititems(visit)
    return data, attrs


def text_list(a: Any) -> Optional[list]:
    """A text dataset (h5py bytes/object array, or the list a result holds)
    as a flat list of str; None when ``a`` is not text."""
    if isinstance(a, (list, tuple)):
        return [_plain(x) for x in np.asarray(a, dtype=object).ravel().tolist()]
    if isinstance(a, (bytes, str)):
        return [_plain(a)]
    if isinstance(a, np.ndarray) and a.dtype.kind in "OSU":
        return [_plain(x) for x in a.ravel().tolist()]
    return None


def same_bits(a: Any, b: Any) -> bool:
    """True when two datasets hold the same bits: same dtype and shape and
    equal raw bytes for numbers (so -0.0 != 0.0 and NaN == NaN of the same
    payload), equal strings for text."""
    ta, tb = text_list(a), text_list(b)
    if ta is not None or tb is not None:
        return ta == tb
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype != b.dtype or a.shape != b.shape:
        return False
    return np.ascontiguousarray(a).tobytes() == np.ascontiguousarray(b).tobytes()


def why_different(a: Any, b: Any) -> str:
    ta, tb = text_list(a), text_list(b)
    if ta is not None or tb is not None:
        return f"text {str(ta)[:120]} != {str(tb)[:120]}"
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype != b.dtype or a.shape != b.shape:
        return f"dtype/shape {a.dtype}{a.shape} != {b.dtype}{b.shape}"
    if a.dtype.kind == "f":
        bad = ~((a == b) | (np.isnan(a) & np.isnan(b)))
        return f"{int(bad.sum())} of {a.size} values differ (max |diff| {np.nanmax(np.abs(a - b)):.3e})"
    return f"{int((a != b).sum())} of {a.size} values differ"


def assert_same_datasets(ours: Dict[str, Any], theirs: Dict[str, Any], what: str,
                         skip: Iterable[str] = ()) -> int:
    """Both dicts of datasets have the same paths (run-time ones left out)
    and bit-identical values; returns the number of datasets compared."""
    skip = set(skip)
    a = {p for p in ours if not is_runtime(p) and p not in skip}
    b = {p for p in theirs if not is_runtime(p) and p not in skip}
    assert a == b, f"{what}: dataset paths differ: only in the first {sorted(a - b)}, only in the second {sorted(b - a)}"
    bad = [f"{p}: {why_different(ours[p], theirs[p])}" for p in sorted(a) if not same_bits(ours[p], theirs[p])]
    assert not bad, f"{what}: {len(bad)} datasets differ:\n  " + "\n  ".join(bad[:20])
    return len(a)


def result_datasets(r: Any) -> Dict[str, Any]:
    """A result's datasets by path."""
    return {p: r[p] for p in r.datasets()}


def write_job(command: str, example: Path, overrides: Optional[dict], dest: Path) -> Path:
    """The example job with ``overrides`` applied (as a batch point applies
    its axes) written to ``dest``; the example itself when no overrides."""
    if not overrides:
        return example
    import etde

    text, _ = etde._api.job_text(command, example, overrides)
    dest.write_text(text, encoding="utf-8")
    return dest
