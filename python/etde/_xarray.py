"""A result as xarray: one Dataset per HDF5 group, in a DataTree.

Dimension names follow the layout's conventions (README / guide "HDF5
layout"): an axis indexed by the delay is ``d`` when it runs d = 0..D and
``d_event`` when it runs d = 1..D (``stability/ratios``, d = 0..D-1, is
``d_ratio``), each with its delay values as coordinate; per-loop datasets
of ``/network`` are along ``loop``; a density and its grid share ``x``
(``x_cut`` for the cut densities); the region's maps are
(``p_event``, ``persistence``) with those coordinates; the rate table's
rows are along ``alpha`` and its Lagrangian points along
``communication_cost``; a merged sweep's axes are the ``/sweep``
coordinates. Any other axis is
``<dataset>_dim<k>``. Strings and flags keep their dtype; ``units`` and
``description`` go to each variable's attrs.
"""

import re
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

_RANGE = re.compile(r"d = (\d+)\.\.(D-1|D|\d+)")


def _delay_dim(desc: str, n: int) -> Optional[Tuple[str, np.ndarray]]:
    m = _RANGE.search(desc or "")
    if not m:
        return None
    start, stop = int(m.group(1)), m.group(2)
    if stop == "D-1":
        return "d_ratio", np.arange(start, start + n)
    return ("d" if start == 0 else "d_event"), np.arange(start, start + n)


def _own_dims(result: Any, group: str, name: str, data: np.ndarray, desc: str) -> List[Optional[str]]:
    """The dims a single run's dataset has by the layout's conventions
    (``None`` where none applies)."""
    leaf = group.split("/")[-1]
    nd = data.ndim
    dims: List[Optional[str]] = [None] * nd
    if nd == 0:
        return dims
    dd = _delay_dim(desc, data.shape[0])
    if dd is not None:
        dims[0] = dd[0]
    if "loop x attempt" in desc and nd == 2:
        return ["loop", "attempt"]
    if "r = 1..R" in desc and nd == 1:
        return ["attempt"]
    if ("per loop" in desc or leaf == "network") and nd == 1 and dims[0] is None:
        dims[0] = "loop"
    if leaf == "majorization" and nd == 2:
        dims = [dims[0] or "d", "radius"]
    if leaf.startswith("d_") and group.startswith("density/") and nd == 1:
        dims[0] = "x_cut" if name in ("phi_event", "phi_nonevent", "x_cut") else "x"
    if group.startswith("region"):
        rows = result._values("region/p_event") if "region/p_event" in result._nodes else None
        cols = result._values("region/persistence") if "region/persistence" in result._nodes else None
        for k, n in enumerate(data.shape):
            if name == "p_event" or (rows is not None and k == nd - 2 and n == len(rows)):
                dims[k] = "p_event"
            elif name == "persistence" or (cols is not None and k == nd - 1 and n == len(cols)):
                dims[k] = "persistence"
            elif name == "rho" or (k == 0 and nd == 3):
                dims[k] = "rho"
    if "trace" in name and nd == 2:
        dims = ["loop", "period"]
    if group == "rate" and nd == 1 and "rate/alpha" in result._nodes \
            and data.shape[0] == len(result._values("rate/alpha")):
        dims = ["alpha"]
    if group == "rate/lagrangian" and nd == 1:
        dims = ["communication_cost"]
    return dims


def _sweep_dims(result: Any) -> List[str]:
    """A merged sweep's dims, in order (zipped axes share the first one's);
    read once per result."""
    cached = getattr(result, "_sweep_dims_cache", None)
    if cached is None:
        cached = result._sweep_dims_cache = _read_sweep_dims(result)
    return cached


def _read_sweep_dims(result: Any) -> List[str]:
    text = result._attrs[""].get("sweep_toml")
    if not text:
        return []
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        try:
            import tomli as tomllib  # type: ignore[no-redef]
        except ImportError:
            return []
    sw = tomllib.loads(text).get("sweep", {})
    zips = [list(z) for z in sw.get("zip", [])]
    dims: List[str] = []
    for key in sw:
        if key == "zip":
            continue
        group = next((z for z in zips if key in z), None)
        if group is None:
            dims.append(key)
        elif group[0] == key or all(k not in dims for k in group):
            dims.append(key)
    return dims


def _dims(result: Any, group: str, name: str, data: np.ndarray, desc: str,
          coords: Dict[str, np.ndarray], inherited: Dict[str, int]) -> List[str]:
    sweep = _sweep_dims(result) if group.split("/")[0] in ("results", "points") else []
    lead = len(sweep) if data.ndim >= len(sweep) and data.shape[: len(sweep)] == tuple(
        len(result._values(f"sweep/{k}")) for k in sweep) else 0
    if sweep and data.ndim == 1 and name in sweep:
        return [name]
    if sweep and data.ndim == 1 and lead == 0:
        # A sweep axis zipped to another, or a dimension scale of the merge.
        for k in sweep:
            if data.shape[0] == len(result._values(f"sweep/{k}")) and "sweep axis" in desc:
                return [k]
        return [name]
    # A merged result: the sweep's dims, then the axes of one point's
    # dataset named as in a single run.
    one = data[(0,) * lead] if lead else data
    own = _own_dims(result, group, name, np.asarray(one), desc)
    dims: List[str] = list(sweep[:lead])
    for k, (dim, n) in enumerate(zip(own, np.shape(one))):
        if dim is None or dim in dims or inherited.get(dim, n) != n:
            dim = f"{name}_dim{k}"
            if inherited.get(dim, n) != n:
                # A parent's axis of that name has another length (DataTree
                # aligns a child with its parents): name it apart.
                dim = f"{group.replace('/', '_')}_{name}_dim{k}"
        if dim in ("d", "d_event", "d_ratio"):
            dd = _delay_dim(desc, n)
            values = dd[1] if dd is not None else np.arange(n)
            if dim in coords and len(coords[dim]) != n:
                dim = f"{name}_dim{k}"
            else:
                coords.setdefault(dim, values)
        dims.append(dim)
    return dims


def _dataset(result: Any, group: str, inherited: Optional[Dict[str, int]] = None) -> Any:
    import xarray as xr

    coords: Dict[str, np.ndarray] = {}
    variables: Dict[str, Any] = {}
    for child in result._children(group):
        path = f"{group}/{child}" if group else child
        if result._nodes[path] is None:
            continue
        data = result._values(path)
        attrs = {k: v for k, v in result._attrs[path].items() if isinstance(v, (str, int, float))}
        data = np.asarray(data)
        desc = attrs.get("description", "")
        dims = _dims(result, group, child, data, desc, coords, inherited or {})
        variables[child] = xr.Variable(dims, data, attrs)
    # Coordinates: a 1-D variable along the dim of its own name (the
    # region's axes, a density's grid, a sweep's axes, the merge's scales).
    for c in list(variables):
        if variables[c].dims == (c,):
            coords[c] = variables.pop(c)
    sizes: Dict[str, int] = {}
    for v in variables.values():
        for dim, n in zip(v.dims, v.shape):
            sizes.setdefault(dim, n)
    for c in list(coords):
        if c not in sizes and not isinstance(coords[c], xr.Variable):
            del coords[c]
    gattrs = {k: v for k, v in result._attrs.get(group, {}).items() if isinstance(v, (str, int, float))}
    return xr.Dataset(variables, coords=coords, attrs=gattrs)


def to_xarray(result: Any, group: Optional[str] = None) -> Any:
    import xarray as xr

    if group is not None:
        g = group.strip("/")
        if g and (g not in result._nodes or result._nodes[g] is not None):
            raise KeyError(f"no group /{g} in this result")
        return _dataset(result, g)
    tree: Dict[str, Any] = {}
    # A child's dimension of a parent's name must have the parent's size
    # (DataTree inherits coordinates); otherwise it is named apart.
    indexed: Dict[str, Dict[str, int]] = {}
    for p, data in result._nodes.items():
        if data is None:
            parent = p.rsplit("/", 1)[0] if "/" in p else ""
            inherited = dict(indexed.get(parent, {})) if p else {}
            ds = _dataset(result, p, inherited)
            inherited.update({k: int(v) for k, v in ds.sizes.items()})
            indexed[p] = inherited
            tree["/" + p] = ds
    return xr.DataTree.from_dict(tree)
