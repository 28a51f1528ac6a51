"""Result objects: every dataset of a command's HDF5 layout as a numpy
array under its HDF5 path, with the attributes, the printed table, the
figures, ``to_xarray`` and ``save``."""

from __future__ import annotations

import os

TYPE_CHECKING = False
if TYPE_CHECKING:
    from typing import Any, Dict, Iterator, List, Optional


__all__ = ["Result", "Group", "Figure"]

_LAZY = object()


class Figure:
    """A figure of ``--plot``: ``png`` (bytes) and ``svg`` (text); shown
    inline in Jupyter."""

    def __init__(self, name: str, png: bytes, svg: str) -> None:
        self.name = name
        self.png = png
        self.svg = svg

    def _repr_png_(self) -> bytes:
        return self.png

    def to_matplotlib(self) -> Any:
        """The same drawing as a ``matplotlib.figure.Figure`` (the PNG at its
        own size, no axes): for notebooks and scripts that collect
        matplotlib figures (``savefig``, ``PdfPages``). Needs matplotlib
        (``pip install etde[plot]``)."""
        import io
        import struct

        try:
            import matplotlib.figure
            import matplotlib.image
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Figure.to_matplotlib needs matplotlib (pip install etde[plot])") from e
        width, height = struct.unpack(">II", self.png[16:24])
        dpi = 100.0
        fig = matplotlib.figure.Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
        ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
        ax.imshow(matplotlib.image.imread(io.BytesIO(self.png), format="png"))
        ax.set_axis_off()
        return fig

    def save(self, path: "str | os.PathLike[str]") -> str:
        """Write the PNG (``.png``) or the SVG (``.svg``) to ``path``."""
        p = os.fspath(path)
        data = self.svg.encode() if p.endswith(".svg") else self.png
        _write_atomic(p, data)
        return p

    def __repr__(self) -> str:
        return f"<etde.Figure {self.name!r}: {len(self.png)} bytes of PNG>"


def _write_atomic(path: str, data: bytes) -> None:
    import tempfile

    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".etde-", suffix=".tmp", dir=d)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


class Group:
    """A group of a result: its datasets and subgroups by attribute
    (``r.evolution.p_event``) or by name (``g["p_event"]``)."""

    def __init__(self, result: "Result", path: str) -> None:
        self._result = result
        self._path = path

    def _child(self, name: str) -> str:
        return f"{self._path}/{name}" if self._path else name

    def __getitem__(self, name: str) -> Any:
        if not isinstance(name, str):
            raise TypeError(f"a group is indexed by the name of a dataset or group in it (a str), "
                            f"not {type(name).__name__}")
        return self._result[self._child(name)]

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return self[name]
        except KeyError:
            raise AttributeError(f"{self._path or 'the result'} has no dataset or group {name!r} "
                                 f"(it has: {', '.join(self.keys())})") from None

    def __contains__(self, name: str) -> bool:
        return self._child(name) in self._result._nodes

    def keys(self) -> List[str]:
        """The names of the datasets and groups directly inside."""
        return self._result._children(self._path)

    def __iter__(self) -> Iterator[str]:
        return iter(self.keys())

    def __dir__(self) -> List[str]:
        return sorted(set(super().__dir__()) | set(self.keys()))

    @property
    def attrs(self) -> Dict[str, Any]:
        """The group's attributes."""
        return dict(self._result._attrs[self._path])

    def __repr__(self) -> str:
        return f"<etde.Group /{self._path}: {', '.join(self.keys())}>"


class Result(Group):
    """One run's result (or a file read back with ``etde.open``).

    ``r["evolution/p_event"]`` and ``r.evolution.p_event`` are the dataset
    ``/evolution/p_event`` of the command's HDF5 file as a numpy array (its
    stored dtype: float64, uint8 flags, uint64 counts; a 0-d array for a
    scalar); ``r.info(path)`` has its ``units`` and ``description``;
    ``r.attrs`` the file's root attributes (``job_toml``, ``etde_version``…).
    """

    def __init__(self, nodes: list, *, run: Any = None, path: Optional[str] = None) -> None:
        super().__init__(self, "")
        # path -> values (None: a group; _LAZY: a run's dataset not yet asked for)
        self._nodes: Dict[str, Any] = {}
        self._attrs: Dict[str, Dict[str, Any]] = {}
        # path -> the dimension names of a dataset's axes (its HDF5
        # dimension scales; "" for an axis with none)
        self._dims: Dict[str, List[str]] = {}
        for p, data, attrs, dims in nodes:
            self._nodes[p] = data
            self._attrs[p] = attrs
            self._dims[p] = list(dims)
        self._run = run
        self._file = path
        #: Points of ``etde.sweep`` that failed (``None`` for other results).
        self.failed: Optional[int] = None

    @classmethod
    def _of_run(cls, run: Any) -> "Result":
        # The arrays are made on first access (most runs are read in part).
        return cls([(p, _LAZY if is_ds else None, a, d) for p, is_ds, a, d in run.index()], run=run)

    def _values(self, p: str) -> Any:
        data = self._nodes[p]
        if data is _LAZY:
            data = self._nodes[p] = self._run.array(p)
        return data

    @classmethod
    def _of_file(cls, nodes: list, path: str) -> "Result":
        return cls(nodes, path=path)

    # -- access -------------------------------------------------------
    def _children(self, group: str) -> List[str]:
        prefix = f"{group}/" if group else ""
        out = []
        for p in self._nodes:
            if p and p.startswith(prefix) and "/" not in p[len(prefix):]:
                out.append(p[len(prefix):])
        return out

    def __getitem__(self, path: str) -> Any:
        if not isinstance(path, str):
            raise TypeError(f"a result is indexed by a dataset's or group's path (a str such as "
                            f"'evolution/thresholds'), not {type(path).__name__}")
        p = path.strip("/")
        if p not in self._nodes:
            raise KeyError(f"no dataset or group /{p} in this result")
        data = self._values(p)
        return Group(self, p) if data is None else data

    def __contains__(self, path: str) -> bool:
        return path.strip("/") in self._nodes

    def datasets(self) -> List[str]:
        """Every dataset's path (no leading ``/``), in file order."""
        return [p for p, d in self._nodes.items() if d is not None]

    def dims(self, path: str) -> "tuple[str, ...]":
        """The dimension names of a dataset's axes (the file's HDF5
        dimension scales: ``("d_event",)`` for ``thresholds/delta``; a
        dimension scale's own name for a scale; ``()`` for a scalar)."""
        p = path.strip("/")
        if p not in self._nodes or self._nodes[p] is None:
            raise KeyError(f"no dataset /{p} in this result")
        return tuple(self._dims.get(p) or ())

    def info(self, path: str) -> Dict[str, Any]:
        """The attributes of a dataset or group (``units``, ``description``)."""
        p = path.strip("/")
        if p not in self._attrs:
            raise KeyError(f"no dataset or group /{p} in this result")
        return dict(self._attrs[p])

    def units(self, path: str) -> str:
        """The ``units`` attribute of the dataset ``path``."""
        return self.info(path).get("units", "")

    @property
    def command(self) -> Optional[str]:
        """The command that made it (``None`` for a merged sweep)."""
        return self._attrs[""].get("command")

    @property
    def job(self) -> Optional[str]:
        """The job's TOML text (``None`` for a merged sweep)."""
        return self._attrs[""].get("job_toml")

    # -- outputs ------------------------------------------------------
    def save(self, path: "str | os.PathLike[str]") -> str:
        """Write the file the CLI writes for this job (a run), or a copy of
        the file (a result read with ``etde.open``), under a temporary name
        renamed when complete; the extra files the CLI writes beside it
        (the thresholds table's ``.csv``) come too. Returns the path."""
        p = os.fspath(path)
        if self._run is not None:
            return os.fspath(self._run.save(p))
        with open(self._file, "rb") as f:  # noqa: PTH123
            _write_atomic(p, f.read())
        return p

    @property
    def figures(self) -> List[str]:
        """The names of the figures ``figure`` can draw."""
        return list(self._run.figures) if self._run is not None else []

    def figure(self, name: Optional[str] = None, dpi: int = 96) -> Figure:
        """The figure ``name`` (the first when ``None``) that ``--plot`` draws,
        its PNG at ``dpi`` pixels per inch (48 to 1200; ``--dpi``)."""
        if self._run is None:
            raise ValueError("figures are drawn from a run; rerun the job (etde.<command>(r.job)) to draw them")
        names = self.figures
        if not names:
            raise ValueError(f"this job has no figure: {self._run.figure_error or 'none is defined'}")
        name = names[0] if name is None else name
        if name not in names:
            raise KeyError(f"no figure {name!r}: this run draws {names}")
        import tempfile

        with tempfile.TemporaryDirectory(prefix="etde-figure-") as d:
            png, svg = os.path.join(d, "f.png"), os.path.join(d, "f.svg")
            self._run.figure(names.index(name), png, svg, int(dpi))
            with open(png, "rb") as f:  # noqa: PTH123
                png_bytes = f.read()
            with open(svg, encoding="utf-8") as f:  # noqa: PTH123
                svg_text = f.read()
        return Figure(name, png_bytes, svg_text)

    def to_xarray(self, group: Optional[str] = None) -> Any:
        """The result as an ``xarray.DataTree`` (one node per HDF5 group,
        named dimensions, ``units`` and ``description`` in attrs), or the
        ``xarray.Dataset`` of one ``group``."""
        from ._xarray import to_xarray

        return to_xarray(self, group)

    # -- display ------------------------------------------------------
    def table(self) -> str:
        """The table the CLI prints for this run."""
        if self._run is None:
            return self._summary()
        return self._run.table()

    def _summary(self) -> str:
        groups = [k for k in self.keys() if self._nodes[k] is None]
        src = self._file or "a run"
        return f"<etde.Result of {self.command or 'a sweep'} from {src}: groups {', '.join(groups)}>"

    def __repr__(self) -> str:
        return self.table() if self._run is not None else self._summary()

    def _repr_html_(self) -> str:
        import html

        return f"<pre>{html.escape(repr(self))}</pre>"
