"""The type stubs (`slipc/__init__.pyi`) describe the package as it is: every public name is
declared, every public method of the classes exists at run time, and `py.typed` ships."""

from __future__ import annotations

import ast
from pathlib import Path

import slipc


def _stub():
    path = Path(slipc.__file__).with_name("__init__.pyi")
    assert path.is_file() and path.with_name("py.typed").is_file()
    return ast.parse(path.read_text())


def test_every_public_name_is_in_the_stubs():
    tree = _stub()
    declared = set()
    for node in tree.body:
        if isinstance(node, (ast.ClassDef, ast.FunctionDef)):
            declared.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            declared.add(node.target.id)
    assert set(slipc.__all__) - declared == set()


def test_stubbed_methods_exist():
    for node in _stub().body:
        if not isinstance(node, ast.ClassDef):
            continue
        cls = getattr(slipc, node.name)
        for item in node.body:
            if isinstance(item, ast.FunctionDef) and not item.name.startswith("_"):
                assert hasattr(cls, item.name), f"{node.name}.{item.name}"


def test_every_public_method_is_stubbed():
    # The other direction: a method added to a class at run time and forgotten in the stubs
    # (as DeclaredProblem.synergies once was) is an error a type checker would report.
    for node in _stub().body:
        if not isinstance(node, ast.ClassDef):
            continue
        cls = getattr(slipc, node.name)
        stubbed = {item.name for item in node.body if isinstance(item, ast.FunctionDef)}
        stubbed |= {item.target.id for item in node.body if isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name)}
        public = {k for k in vars(cls) if not k.startswith("_")}
        assert public - stubbed == set(), node.name
