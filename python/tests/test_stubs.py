"""The typed stubs (hexsweep/__init__.pyi) say what the package does: every
function and Simulator method of the API has a stub with the same
parameters, in the same order, and backend/precision are Literals."""

import ast
import inspect
from pathlib import Path

import hexsweep

STUBS = Path(hexsweep.__file__).with_name("__init__.pyi")


def _stubbed():
    """name -> parameter names of each stub (the last of an overload)."""
    tree = ast.parse(STUBS.read_text())
    out = {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            out[node.name] = node
        elif isinstance(node, ast.ClassDef) and node.name == "Simulator":
            for f in node.body:
                if isinstance(f, ast.FunctionDef):
                    out[f"Simulator.{f.name}"] = f
    return out


def _params(f: ast.FunctionDef):
    a = f.args
    names = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs]
    if a.vararg:
        names.append("*" + a.vararg.arg)
    if a.kwarg:
        names.append("**" + a.kwarg.arg)
    return [n for n in names if n != "self"]


def _real(obj):
    out = []
    for p in inspect.signature(obj).parameters.values():
        if p.name == "self":
            continue
        prefix = {p.VAR_POSITIONAL: "*", p.VAR_KEYWORD: "**"}.get(p.kind, "")
        out.append(prefix + p.name)
    return out


def test_every_function_of_the_api_has_a_stub_with_its_parameters():
    stubs = _stubbed()
    checked = 0
    for name in hexsweep.__all__:
        obj = getattr(hexsweep, name)
        if inspect.isfunction(obj):
            assert name in stubs, f"{name} has no stub"
            assert _params(stubs[name]) == _real(obj), name
            checked += 1
    for name, obj in vars(hexsweep.Simulator).items():
        if inspect.isfunction(obj) and not name.startswith("_"):
            key = f"Simulator.{name}"
            assert key in stubs, f"{key} has no stub"
            assert _params(stubs[key]) == _real(obj), key
            checked += 1
    assert checked >= 15, checked


def test_backend_and_precision_are_literals():
    text = STUBS.read_text()
    assert 'Backend = Literal["auto", "cpu", "gpu", "reference"]' in text
    assert 'Precision = Literal["f32", "f64"]' in text
    assert "backend: str = ..." not in text and "precision: str = ..." not in text
