"""The portable wheel (``./dev.sh wheel``: HDF5 compiled into the
extension) from a fresh venv with no library path: ``import etde`` loads no
shared HDF5 library (read from ``/proc/self/maps``), and the package runs
and writes its HDF5 file. ``./dev.sh portable`` (CI) runs this with
``ETDE_PORTABLE=1``; elsewhere it skips (a development wheel links the
system HDF5)."""

import os

import pytest

portable = pytest.mark.skipif(os.environ.get("ETDE_PORTABLE") != "1", reason="not the portable wheel (ETDE_PORTABLE=1)")


def _hdf5_maps():
    """Shared HDF5 libraries of the system mapped into this process (h5py's
    own bundled copy, under site-packages, is not the system's)."""
    with open("/proc/self/maps") as f:
        paths = {line.split()[-1] for line in f if "/" in line}
    return sorted(p for p in paths if "libhdf5" in p and p.startswith(("/usr/", "/lib")))


@portable
def test_import_loads_no_shared_hdf5():
    import etde  # noqa: F401

    assert "site-packages" in etde.__file__, etde.__file__
    r = etde.thresholds()
    assert r["thresholds/delta"].shape[0] >= 1
    assert _hdf5_maps() == [], _hdf5_maps()


@portable
def test_the_wheel_writes_and_reads_its_file(tmp_path):
    import etde

    r = etde.evolve()
    out = tmp_path / "e.h5"
    r.save(str(out))
    back = etde.open(str(out))
    assert back.attrs["command"] == "evolve"
    assert _hdf5_maps() == [], _hdf5_maps()


@portable
def test_python_m_etde_runs_in_process(tmp_path, monkeypatch):
    import etde.__main__ as cli

    monkeypatch.setattr("sys.argv", ["etde", "thresholds", "-q", "-o", str(tmp_path / "t.h5")])
    assert cli.main() == 0
    assert (tmp_path / "t.h5").exists()
    assert _hdf5_maps() == []
