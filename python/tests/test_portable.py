"""The portable wheel (``./dev.sh wheel``: HDF5 compiled into the
extension) from a fresh venv with no library path: ``import etde`` maps no
HDF5 library but h5py's bundled one (read from ``/proc/self/maps``), and the package runs
and writes its HDF5 file. ``./dev.sh portable`` (CI) runs this with
``ETDE_PORTABLE=1``; elsewhere it skips (a development wheel links the
system HDF5)."""

import os

import pytest

portable = pytest.mark.skipif(os.environ.get("ETDE_PORTABLE") != "1", reason="not the portable wheel (ETDE_PORTABLE=1)")


def _hdf5_maps():
    """HDF5 libraries mapped into this process other than h5py's own
    bundled copy (which the suite's file readers load): a system, spack or
    conda libhdf5 anywhere is one."""
    with open("/proc/self/maps") as f:
        paths = {line.split()[-1] for line in f if "/" in line}
    return sorted(p for p in paths if "libhdf5" in p and "h5py" not in p)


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
