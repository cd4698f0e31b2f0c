"""The package: versions agree, and the hand-written stubs match the compiled module."""

from __future__ import annotations

import ast
import inspect
import tomllib
from pathlib import Path

import covray
from covray import _native

REPO = Path(__file__).resolve().parents[2]
STUBS = Path(covray.__file__).with_name("_native.pyi")


def test_versions_agree_with_the_cargo_workspace():
    cargo = tomllib.loads((REPO / "Cargo.toml").read_text())
    assert covray.__version__ == _native.__version__ == cargo["workspace"]["package"]["version"]


def test_public_api_is_reexported():
    for name in covray.__all__:
        assert hasattr(covray, name), name
    assert covray.Scene is _native.Scene
    assert issubclass(covray.SceneError, ValueError)
    assert issubclass(covray.FileError, OSError)
    assert issubclass(covray.RenderError, RuntimeError)
    assert issubclass(covray.InternalError, RuntimeError)
    assert covray.SceneError.__module__ == "covray"
    assert covray.render.__doc__
    assert covray.Scene.from_dict.__doc__


def stub_tree() -> ast.Module:
    return ast.parse(STUBS.read_text())


def params(fn: ast.FunctionDef) -> list[tuple[str, bool]]:
    a = fn.args
    names = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs]
    n_defaults = len(a.defaults) + len([d for d in a.kw_defaults if d is not None])
    has_default = [False] * (len(names) - n_defaults) + [True] * n_defaults
    return [(n, d) for n, d in zip(names, has_default, strict=True) if n not in {"self", "cls"}]


def runtime_params(obj: object) -> list[tuple[str, bool]]:
    sig = inspect.signature(obj)  # type: ignore[arg-type]
    return [
        (p.name, p.default is not inspect.Parameter.empty)
        for p in sig.parameters.values()
        if p.name != "self"
    ]


def test_stubs_name_exactly_the_modules_contents():
    tree = stub_tree()
    stub_names = set()
    for node in tree.body:
        if isinstance(node, ast.ClassDef | ast.FunctionDef):
            stub_names.add(node.name)
        elif (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and ast.unparse(node.annotation) != "TypeAlias"  # stub-only aliases
        ):
            stub_names.add(node.target.id)
    module_names = {n for n in dir(_native) if not n.startswith("__")} | {"__version__"}
    assert stub_names == module_names


def test_stub_signatures_match_the_module():
    for node in stub_tree().body:
        if isinstance(node, ast.FunctionDef):
            assert params(node) == runtime_params(getattr(_native, node.name)), node.name
        elif isinstance(node, ast.ClassDef) and not issubclass(getattr(_native, node.name), BaseException):
            cls = getattr(_native, node.name)
            members = {n.name: n for n in node.body if isinstance(n, ast.FunctionDef)}
            runtime = {n for n in vars(cls) if not n.startswith("__") or n in {"__getitem__"}}
            if "__new__" in vars(cls):
                runtime.add("__init__")
            assert set(members) == runtime, node.name
            for name, fn in members.items():
                is_property = any(isinstance(d, ast.Name) and d.id == "property" for d in fn.decorator_list)
                attr = inspect.getattr_static(cls, "__new__" if name == "__init__" else name)
                assert is_property == (type(attr).__name__ == "getset_descriptor"), f"{node.name}.{name}"
                if not is_property and name != "__getitem__":
                    target = cls if name == "__init__" else getattr(cls, name)
                    assert params(fn) == runtime_params(target), f"{node.name}.{name}"
