"""The package's docstring examples run (doctest, on the installed package's
modules), every public name has a docstring, and the type stubs
(python/etde/__init__.pyi, with py.typed) declare every name of
``etde.__all__``.
"""

import ast
import doctest
import importlib
import inspect
import pkgutil
from pathlib import Path

import pytest

import etde

PKG_DIR = Path(etde.__file__).resolve().parent
MODULES = ["etde"] + sorted(f"etde.{m.name}" for m in pkgutil.iter_modules([str(PKG_DIR)])
                            if not m.name.startswith("_etde"))


@pytest.mark.parametrize("name", MODULES)
def test_doctests(name, tmp_path, monkeypatch):
    """doctest.testmod on each module, with ``etde`` in the examples' globals
    (run in a temporary directory: examples must write nowhere else)."""
    monkeypatch.chdir(tmp_path)
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, extraglobs={"etde": etde}, optionflags=doctest.ELLIPSIS, verbose=False,
                          report=True)
    assert res.failed == 0, f"{res.failed} of {res.attempted} doctest examples failed in {name}"
    assert list(tmp_path.iterdir()) == [], "a doctest left files in the working directory"


def test_doctests_exist():
    """The public calls carry runnable examples (at least one per command
    function but design, which takes seconds)."""
    finder = doctest.DocTestFinder()
    with_examples = set()
    for name in MODULES:
        for t in finder.find(importlib.import_module(name)):
            if t.examples:
                with_examples.add(t.name.rsplit(".", 1)[-1])
    for fn in ("evolve", "thresholds", "majorize", "region", "simulate", "open"):
        assert fn in with_examples, f"etde.{fn} has no doctest example"


def _public_callables():
    for name in etde.__all__:
        obj = getattr(etde, name)
        if inspect.isfunction(obj):
            yield name, obj
        elif inspect.isclass(obj):
            yield name, obj
            for mname, m in vars(obj).items():
                if mname.startswith("_"):
                    continue
                f = m.fget if isinstance(m, property) else getattr(m, "__func__", m)
                if callable(f) or isinstance(m, property):
                    yield f"{name}.{mname}", f


def test_every_public_name_has_a_docstring():
    missing = [n for n, obj in _public_callables() if not (inspect.getdoc(obj) or "").strip()]
    assert not missing, f"no docstring: {missing}"


def test_all_names_exist():
    for name in etde.__all__:
        assert hasattr(etde, name), name
    assert isinstance(etde.__version__, str) and etde.__version__


def test_py_typed_marker():
    assert (PKG_DIR / "py.typed").is_file()


def _stub_names(path: Path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            names |= {t.id for t in node.targets if isinstance(t, ast.Name)}
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
        elif isinstance(node, ast.ImportFrom):
            # `from ._x import name as name` re-exports
            names |= {a.asname or a.name for a in node.names}
    return names


def test_stubs_list_every_public_name():
    stub = PKG_DIR / "__init__.pyi"
    if not stub.is_file():
        pytest.skip(f"{stub} is not written yet")
    names = _stub_names(stub)
    missing = sorted(set(etde.__all__) - names)
    assert not missing, f"{stub.name} does not declare {missing}"


def test_stub_signatures_match():
    """The stubs' command functions take the same keyword arguments as the
    package's."""
    stub = PKG_DIR / "__init__.pyi"
    if not stub.is_file():
        pytest.skip(f"{stub} is not written yet")
    tree = ast.parse(stub.read_text(encoding="utf-8"))
    funcs = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    for name in ("evolve", "thresholds", "majorize", "region", "design", "simulate", "sweep", "open"):
        if name not in funcs:
            continue  # reported by test_stubs_list_every_public_name
        a = funcs[name].args
        stub_params = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs]
        real = list(inspect.signature(getattr(etde, name)).parameters)
        assert stub_params == real, f"{name}: stub {stub_params} vs package {real}"


def test_installed_package_is_tested():
    """Under ./dev.sh test (ETDE_EXPECT_INSTALLED=1) the suite imports the
    installed wheel, not the source tree."""
    import os

    from conftest import REPO

    if os.environ.get("ETDE_EXPECT_INSTALLED") != "1":
        pytest.skip("ETDE_EXPECT_INSTALLED is not set (a develop build is fine)")
    assert not Path(etde.__file__).resolve().is_relative_to(REPO / "python"), etde.__file__
