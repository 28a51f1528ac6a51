"""A result as xarray: one Dataset per HDF5 group, in a DataTree.

Dimension names are the file's HDF5 dimension scales (what netCDF readers
see), which etde writes from its schema (README / guide "HDF5 layout",
table "Dimensions"): ``d`` for an axis running d = 0..D, ``d_event`` for
d = 1..D, ``loop``, ``attempt``, a density's grid ``x``, the region's
(``p_event``, ``persistence``), a merged sweep's job keys, … Datasets of a
group that share an axis share its dimension and coordinate. An axis with
no scale (a file from an older etde) is ``<dataset>_dim<k>``. Strings and
flags keep their dtype; ``units`` and ``description`` go to each
variable's attrs.
"""

from typing import Any, Dict, List, Optional

import numpy as np


def _dims(result: Any, path: str, name: str, data: np.ndarray, inherited: Dict[str, int]) -> List[str]:
    stored = result._dims.get(path) or []
    dims: List[str] = []
    for k, n in enumerate(np.shape(data)):
        dim = stored[k] if k < len(stored) and stored[k] else f"{name}_dim{k}"
        if inherited.get(dim, n) != n or dim in dims:
            # A parent's axis of that name has another length (DataTree
            # aligns a child with its parents): name it apart.
            dim = f"{path.replace('/', '_')}_dim{k}"
        dims.append(dim)
    return dims


def _dataset(result: Any, group: str, inherited: Optional[Dict[str, int]] = None) -> Any:
    import xarray as xr

    variables: Dict[str, Any] = {}
    for child in result._children(group):
        path = f"{group}/{child}" if group else child
        if result._nodes[path] is None:
            continue
        data = np.asarray(result._values(path))
        attrs = {k: v for k, v in result._attrs[path].items() if isinstance(v, (str, int, float))}
        variables[child] = xr.Variable(_dims(result, path, child, data, inherited or {}), data, attrs)
    # Coordinates: the 1-D variables along the dimension of their own name
    # (the scales); any other 1-D variable on a scale's axis (a sweep's
    # zipped key) is an auxiliary coordinate.
    coords: Dict[str, Any] = {}
    for c in list(variables):
        if variables[c].dims == (c,):
            coords[c] = variables.pop(c)
    for c in list(variables):
        v = variables[c]
        if v.ndim == 1 and v.dims[0] in coords and "sweep axis" in str(v.attrs.get("description", "")):
            coords[c] = variables.pop(c)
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
