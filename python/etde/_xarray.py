"""A result as xarray: one Dataset per HDF5 group, in a DataTree.

Dimension names follow the layout's conventions (README / guide "HDF5
layout"): an axis indexed by the delay is ``d`` when it runs d = 0..D and
``d_event`` when it runs d = 1..D (``stability/ratios``, d = 0..D-1, is
``d_ratio``), each with its delay values as coordinate; per-loop datasets
of ``/network`` are along ``loop``; a density and its grid share ``x``
(``x_cut`` for the cut densities); the region's maps are
(``p_event``, ``persistence``) with those coordinates; a merged sweep's
axes are the ``/sweep`` coordinates. Any other axis is
``<dataset>_dim<k>``. Strings and flags keep their dtype; ``units`` and
``description`` go to each variable's attrs.
"""

import re
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

_RANGE = re.compile(r"d = (\d)\.\.(D(?:-1)?)")


def _delay_dim(desc: str, n: int) -> Optional[Tuple[str, np.ndarray]]:
    m = _RANGE.search(desc or "")
    if not m:
        return None
    start, stop = m.group(1), m.group(2)
    if start == "0" and stop == "D":
        return "d", np.arange(n)
    if start == "1" and stop == "D":
        return "d_event", np.arange(1, n + 1)
    if start == "0" and stop == "D-1":
        return "d_ratio", np.arange(n)
    return None


def _dims(result: Any, group: str, name: str, data: np.ndarray, desc: str,
          coords: Dict[str, np.ndarray]) -> List[str]:
    dims: List[str] = []
    for k, n in enumerate(data.shape):
        dim = None
        if k == 0:
            dd = _delay_dim(desc, n)
            if dd is not None and (dd[0] not in coords or len(coords[dd[0]]) == n):
                dim = dd[0]
                coords.setdefault(dim, dd[1])
        if dim is None and group.split("/")[-1] == "network" and data.ndim == 1:
            dim = "loop"
        if dim is None and group.startswith("density/") and data.ndim == 1:
            dim = "x_cut" if name in ("phi_event", "phi_nonevent", "x_cut") else "x"
        if dim is None and group.startswith("region"):
            rows = result._values("region/p_event") if "region/p_event" in result._nodes else None
            cols = result._values("region/persistence") if "region/persistence" in result._nodes else None
            if name == "p_event" or (rows is not None and k == data.ndim - 2 and n == len(rows)):
                dim = "p_event"
            elif name == "persistence" or (cols is not None and k == data.ndim - 1 and n == len(cols)):
                dim = "persistence"
            elif name in ("rho",) or (k == 0 and data.ndim == 3):
                dim = "rho"
        if dim is None:
            dim = f"{name}_dim{k}"
        dims.append(dim)
    return dims


def _dataset(result: Any, group: str) -> Any:
    import xarray as xr

    coords: Dict[str, np.ndarray] = {}
    variables: Dict[str, Any] = {}
    for child in result._children(group):
        path = f"{group}/{child}" if group else child
        if result._nodes[path] is None:
            continue
        data = result._values(path)
        attrs = {k: v for k, v in result._attrs[path].items() if isinstance(v, (str, int, float))}
        if isinstance(data, list):
            data = np.array(data, dtype=object)
        desc = attrs.get("description", "")
        dims = _dims(result, group, child, data, desc, coords)
        variables[child] = xr.Variable(dims, data, attrs)
    # The region's and the density's own coordinates.
    for c in ("p_event", "persistence", "x", "x_cut", "rho"):
        if c in variables and variables[c].dims == (c,):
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
    tree = {}
    for p, data in result._nodes.items():
        if data is None:
            tree["/" + p] = _dataset(result, p)
    return xr.DataTree.from_dict(tree)
