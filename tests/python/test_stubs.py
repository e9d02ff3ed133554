# The type stubs (apps/python/bumpless.pyi, copied next to the module in the build tree and
# installed with it) against the compiled module (issue 13: "type stubs for editors"). Without a
# type checker on the machine (Debian's mypy is not a dependency), the stubs are parsed with `ast`
# and compared name by name, both ways:
#  - every function, class, method, field and enum member the stubs declare exists in the module;
#  - every public name of the module, and every public attribute of its classes, is in the stubs;
#  - every keyword a stub function declares is a parameter of the bound function (pybind11 puts
#    the signature in the first line of the docstring), and the other way round.
# A binding renamed, added or removed without its stub makes one of these fail.
import ast
import enum
import inspect
import pathlib
import re

import bumpless
import pytest

STUB = pathlib.Path(bumpless.__file__).with_name("bumpless.pyi")

# Attributes every pybind11 class or Python enum has, which no stub lists.
_IMPLICIT = {"name", "value"}


def _stub_tree():
    assert STUB.is_file(), f"{STUB}: the stubs are not next to the module"
    return ast.parse(STUB.read_text(), filename=str(STUB))


def _public(name):
    return not name.startswith("_")


def _stub_members(cls_node):
    """Names declared in a stub class: fields (annotated or assigned) and methods."""
    names = set()
    for node in cls_node.body:
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
        elif isinstance(node, ast.Assign):
            names.update(t.id for t in node.targets if isinstance(t, ast.Name))
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            names.add(node.name)
    return names


def _stub_top_level():
    functions, classes, variables = {}, {}, set()
    for node in _stub_tree().body:
        if isinstance(node, ast.FunctionDef):
            functions[node.name] = node
        elif isinstance(node, ast.ClassDef):
            classes[node.name] = node
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            variables.add(node.target.id)
    return functions, classes, variables


def _stub_parameters(fn_node):
    a = fn_node.args
    return {p.arg for p in a.posonlyargs + a.args + a.kwonlyargs if p.arg != "self"}


def _bound_parameters(fn):
    """Parameter names of a pybind11 function, from the signature line(s) of its docstring."""
    doc = fn.__doc__ or ""
    names = None
    for line in doc.splitlines():
        m = re.match(rf"^(?:\d+\. )?{re.escape(fn.__name__)}\((.*)\) -> ", line)
        if m:
            names = names or set()
            depth, start, text = 0, 0, m.group(1)
            parts = []
            for i, c in enumerate(text):
                if c in "([{":
                    depth += 1
                elif c in ")]}":
                    depth -= 1
                elif c == "," and depth == 0:
                    parts.append(text[start:i])
                    start = i + 1
            parts.append(text[start:])
            for p in parts:
                p = p.strip().lstrip("*")
                if p and p != "self":
                    names.add(re.split(r"[:=\s]", p, maxsplit=1)[0])
    return names


def _module_public():
    return {n for n in dir(bumpless) if _public(n) and not inspect.ismodule(getattr(bumpless, n))}


def _class_public(cls):
    names = set()
    for n in dir(cls):
        if not _public(n) or n in _IMPLICIT:
            continue
        # What every pybind11 object or Python enum brings with it is not part of the API.
        if issubclass(cls, enum.Enum) and n in dir(enum.Enum):
            continue
        if issubclass(cls, BaseException) and hasattr(BaseException, n):
            continue
        names.add(n)
    return names


def test_every_stub_name_exists_in_the_module():
    functions, classes, variables = _stub_top_level()
    missing = sorted(n for n in list(functions) + list(classes) + list(variables)
                     if not hasattr(bumpless, n))
    assert missing == [], f"declared in {STUB.name} but not in the module: {missing}"
    for name, node in classes.items():
        cls = getattr(bumpless, name)
        if issubclass(cls, BaseException):
            # An exception's fields are set on each instance when it is raised (test_scenario.py
            # checks FieldError's).
            continue
        absent = sorted(m for m in _stub_members(node)
                        if m != "__init__" and not hasattr(cls, m))
        assert absent == [], f"{name}: declared in the stubs but not bound: {absent}"


def test_every_public_name_of_the_module_is_in_the_stubs():
    functions, classes, variables = _stub_top_level()
    declared = set(functions) | set(classes) | variables
    undeclared = sorted(_module_public() - declared)
    assert undeclared == [], f"bound but missing from {STUB.name}: {undeclared}"
    for name, node in classes.items():
        cls = getattr(bumpless, name)
        if not isinstance(cls, type):
            continue
        # FieldError's attributes are set on each instance; the stubs list them as fields.
        undeclared = sorted(_class_public(cls) - _stub_members(node))
        assert undeclared == [], f"{name}: bound but missing from its stub: {undeclared}"


def test_function_keywords_match_the_bound_signatures():
    functions, _, _ = _stub_top_level()
    checked = 0
    for name, node in functions.items():
        bound = _bound_parameters(getattr(bumpless, name))
        assert bound is not None, f"{name}: no pybind11 signature in its docstring"
        assert _stub_parameters(node) == bound, (
            f"{name}: stub parameters {sorted(_stub_parameters(node))} "
            f"!= bound {sorted(bound)}")
        checked += 1
    assert checked >= 10


def test_the_checker_finds_a_stub_that_drifted(tmp_path, monkeypatch):
    # The comparison has teeth: a stub with a renamed keyword and an invented class fails.
    text = STUB.read_text()
    assert "def simulate(scenario: Scenario, *, seed:" in text
    drifted = text.replace("def simulate(scenario: Scenario, *, seed:",
                           "def simulate(scenario: Scenario, *, sead:")
    drifted += "\nclass NotBound:\n    x: float\n"
    fake = tmp_path / "bumpless.pyi"
    fake.write_text(drifted)
    monkeypatch.setattr(__import__(__name__), "STUB", fake)
    with pytest.raises(AssertionError, match="NotBound"):
        test_every_stub_name_exists_in_the_module()
    with pytest.raises(AssertionError, match="simulate"):
        test_function_keywords_match_the_bound_signatures()
