"""``to_xarray()``: a DataTree (one node per HDF5 group) whose variables hold
the result's arrays bit for bit, along named dimensions (d, d_event, x,
loop, p_event, persistence, sweep axes) with delay / grid coordinates, and
``units`` / ``description`` in attrs; it round-trips through netCDF
(h5netcdf) with ``DataTree.to_netcdf`` + ``open_datatree`` and per group
with ``Dataset.to_netcdf(group=)`` + ``open_dataset(group=)``.
"""

import numpy as np
import pytest

import etde
from conftest import DATA, same_bits

xr = pytest.importorskip("xarray", reason="xarray is needed for to_xarray")
pytest.importorskip("h5netcdf", reason="h5netcdf is needed for the netCDF round trip")

CASES = {
    "evolve": lambda: etde.evolve(DATA / "stable_plant.toml"),
    "evolve_order2": lambda: etde.evolve(DATA / "order2_example.toml", overrides={"output.densities": [1]}),
    "majorize": lambda: etde.majorize(),
    "region": lambda: etde.region(overrides={"region.p_event_points": 7, "region.persistence_points": 5}),
    "simulate": lambda: etde.simulate(overrides={"simulate.periods": 2000, "simulate.replications": 4}),
    "thresholds": lambda: etde.thresholds(),
    "thresholds_coupled": lambda: etde.thresholds(DATA / "threshold_coupled.toml"),
    "rate": lambda: etde.rate(),
    "design": lambda: etde.design(overrides={
        "design.variables": {"policy.p_event": [0.6, 0.9], "network.persistence": [0.3, 0.5]},
        "design.scan": 3, "design.starts": 1, "design.max_iters": 4}),
}


def test_every_command_has_a_case():
    """Every command's result goes through to_xarray (issue 29.3: rate's
    did not)."""
    cases = {k.split("_")[0] for k in CASES}
    missing = [c["name"] for c in etde.commands() if c["name"] not in cases]
    assert not missing, f"no to_xarray case for {missing}"


@pytest.fixture(scope="module")
def results():
    return {k: f() for k, f in CASES.items()}


def _group_var(path: str):
    g, _, name = path.rpartition("/")
    return g, name


def _tree(r, case):
    return r.to_xarray()


def _check_tree_matches(tree, r, what):
    """Every dataset of r is a variable (or coordinate) of its group's node,
    with the same bits and its units/description."""
    n = 0
    for path in r.datasets():
        g, name = _group_var(path)
        node = tree["/" + g] if g else tree
        ds = node.to_dataset(inherit=False) if hasattr(node, "to_dataset") else node.ds
        assert name in ds.variables, f"{what}: /{path} not in the tree"
        v = ds.variables[name]
        want = r[path]
        got = v.values
        if isinstance(want, list):
            assert [str(x) for x in np.ravel(got)] == [str(x) for x in want], f"{what}: /{path}"
        else:
            assert same_bits(got, want), f"{what}: /{path} {got.dtype}{got.shape} vs {want.dtype}{want.shape}"
        info = r.info(path)
        for key in ("units", "description"):
            if key in info:
                assert v.attrs.get(key) == info[key], f"{what}: /{path} attrs[{key!r}]"
        n += 1
    return n


@pytest.mark.parametrize("case", list(CASES))
def test_tree_holds_every_dataset(results, case):
    r = results[case]
    tree = _tree(r, case)
    assert isinstance(tree, xr.DataTree)
    assert tree.attrs.get("command") == r.command and tree.attrs.get("job_toml") == r.job
    assert _check_tree_matches(tree, r, case) == len(r.datasets())


@pytest.mark.parametrize("case", list(CASES))
def test_netcdf_roundtrip_tree(results, case, tmp_path):
    r = results[case]
    tree = _tree(r, case)
    p = tmp_path / f"{case}.nc"
    tree.to_netcdf(p, engine="h5netcdf")
    back = xr.open_datatree(p, engine="h5netcdf")
    try:
        assert _check_tree_matches(back, r, f"{case} via netCDF") == len(r.datasets())
        for node in tree.subtree:
            bnode = back[node.path] if node.path != "/" else back
            for name, v in node.to_dataset(inherit=False).variables.items():
                assert bnode.to_dataset(inherit=False).variables[name].dims == v.dims, f"{node.path}/{name}"
    finally:
        back.close()


@pytest.mark.parametrize("case,group", [("evolve", "evolution"), ("evolve", "markov"), ("majorize", "majorization"),
                                        ("region", "region"), ("simulate", "simulation"),
                                        ("evolve", "density/d_1"), ("thresholds", "thresholds")])
def test_netcdf_roundtrip_dataset(results, case, group, tmp_path):
    r = results[case]
    ds = r.to_xarray(group)
    assert isinstance(ds, xr.Dataset)
    p = tmp_path / "g.nc"
    ds.to_netcdf(p, engine="h5netcdf", group=group)
    with xr.open_dataset(p, engine="h5netcdf", group=group) as back:
        back.load()
        assert set(back.variables) == set(ds.variables)
        for name, v in ds.variables.items():
            b = back.variables[name]
            assert b.dims == v.dims, name
            assert same_bits(b.values, v.values), name
            assert b.attrs.get("units") == v.attrs.get("units"), name


def test_named_dims_evolve(results):
    r = results["evolve"]
    ev = r.to_xarray("evolution")
    D = len(r.thresholds.delta)
    assert ev["p_event"].dims == ("d_event",)
    assert ev["variance_predicted"].dims == ("d",)
    assert ev["d_event"].values.tolist() == list(range(1, D + 1))
    assert ev["d"].values.tolist() == list(range(0, D + 1))
    mk = r.to_xarray("markov")
    assert mk["pi_idle"].dims == ("d",)
    # Coordinates select by delay: pi(I, d = 0) is the reliability.
    assert mk["pi_idle"].sel(d=0).item() == r.markov.pi_idle[0]
    assert ev["p_event"].sel(d_event=1).item() == r.evolution.p_event[0]
    dens = r.to_xarray("density/d_1")
    assert dens["phi"].dims == ("x",) and "x" in dens.coords
    assert same_bits(dens["x"].values, r["density/d_1/x"])
    assert r.to_xarray("network")["reliability"].dims == ("loop",)
    assert ev["p_event"].attrs["units"] == r.units("evolution/p_event")


def test_named_dims_region(results):
    r = results["region"]
    ds = r.to_xarray("region")
    assert ds["stable"].dims == ("p_event", "persistence")
    assert ds["stable"].shape == (7, 5)
    assert same_bits(ds["p_event"].values, r["region/p_event"])
    assert same_bits(ds["persistence"].values, r["region/persistence"])
    assert ds["stable"].dtype == np.uint8
    # Selecting a cell by its coordinates gives the array's cell.
    pe, pa = r["region/p_event"][3], r["region/persistence"][2]
    assert ds["reliability"].sel(p_event=pe, persistence=pa).item() == r["region/reliability"][3, 2]


def test_named_dims_majorize_radius(results):
    ds = results["majorize"].to_xarray("majorization")
    assert ds["cdf"].dims == ("d", "grid_point")
    assert ds["radius"].dims == ds["cdf"].dims


@pytest.mark.parametrize("case", sorted(CASES))
def test_every_group_of_a_saved_file_opens_in_xarray(results, case, tmp_path):
    """The file itself carries the dimensions (HDF5 dimension scales):
    xarray's h5netcdf engine opens every group, with no phony dimension,
    and sees the dims that to_xarray gives."""
    r = results[case]
    p = tmp_path / f"{case}.h5"
    r.save(p)
    groups = [""] + [k for k, v in r._nodes.items() if v is None and k]
    for g in groups:
        with xr.open_dataset(p, engine="h5netcdf", group=g or None) as ds:
            mine = r.to_xarray(g)
            for name, v in ds.variables.items():
                assert v.dims == mine.variables[name].dims, (g, name)


def test_named_dims_simulate(results):
    ds = results["simulate"].to_xarray("simulation")
    assert ds["p_event"].dims == ("d_event",)
    assert ds["reliability"].dims == ("loop",)


@pytest.fixture(scope="module")
def merged(tmp_path_factory):
    """A 2 x 3 thresholds sweep, run and merged by etde.sweep."""
    d = tmp_path_factory.mktemp("xr_sweep")
    text = (f'command = "thresholds"\nbase = "{(DATA / "threshold_example.toml").as_posix()}"\n[sweep]\n'
            '"system.A" = [1.2, 1.4]\n"policy.p_event" = [0.6, 0.7, 0.85]\n')
    return etde.sweep(text, d / "out", threads=2), d / "out" / "merged.h5"


def test_merged_sweep_dims(merged):
    r, _ = merged
    ds = r.to_xarray("results/thresholds")
    assert ds["delta"].dims == ("system.A", "policy.p_event", "d_event")
    assert ds["system.A"].values.tolist() == [1.2, 1.4]
    assert ds["d_event"].values.tolist() == list(range(1, 13))


def test_text_datasets_keep_shape(merged):
    r, _ = merged
    assert np.shape(r["points/job"]) == (2, 3)


def test_merged_sweep_roundtrip(merged, tmp_path):
    r, path = merged
    tree = r.to_xarray()
    ds = tree["/results/thresholds"].to_dataset()
    assert ds["delta"].dims[:2] == ("system.A", "policy.p_event")
    assert ds["system.A"].values.tolist() == [1.2, 1.4]
    assert ds["policy.p_event"].values.tolist() == [0.6, 0.7, 0.85]
    assert same_bits(ds["delta"].values, r["results/thresholds/delta"])
    one = etde.thresholds(DATA / "threshold_example.toml", overrides={"system.A": 1.4, "policy.p_event": 0.7})
    assert same_bits(ds["delta"].sel({"system.A": 1.4, "policy.p_event": 0.7}).values, one.thresholds.delta)
    p = tmp_path / "merged.nc"
    tree.to_netcdf(p, engine="h5netcdf")
    with xr.open_dataset(p, engine="h5netcdf", group="results/thresholds") as back:
        assert back["delta"].dims == ds["delta"].dims
        assert same_bits(back["delta"].values, ds["delta"].values)
        assert back["delta"].attrs.get("units") == r.units("results/thresholds/delta")


def test_merged_sweep_group_dataset(merged):
    """The /sweep group alone converts (its axes are coordinates)."""
    r, _ = merged
    ds = r.to_xarray("sweep")
    assert ds["system.A"].values.tolist() == [1.2, 1.4]
