"""The type stubs of the native module name what the module has (no more, no less)."""

from __future__ import annotations

import ast
import pathlib

import ksph
from ksph import _ksph

STUB = pathlib.Path(ksph.__file__).with_name("_ksph.pyi")


def test_the_stubs_match_the_native_module():
    tree = ast.parse(STUB.read_text())
    top, classes = set(), {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            classes[node.name] = {n.name for n in node.body if isinstance(n, (ast.FunctionDef, ast.AnnAssign)) and hasattr(n, "name")}
        elif isinstance(node, ast.AnnAssign):
            top.add(node.target.id)
        elif isinstance(node, ast.FunctionDef):
            top.add(node.name)
    public = {n for n in dir(_ksph) if not n.startswith("_")}
    assert public == top | set(classes)
    for name, members in classes.items():
        cls = getattr(_ksph, name)
        have = {n for n in dir(cls) if not n.startswith("_")} | ({"__init__"} if "__init__" in members else set())
        have |= {"__len__"} if "__len__" in members and hasattr(cls, "__len__") else set()
        assert members == have, name


def test_the_package_is_typed():
    assert pathlib.Path(ksph.__file__).with_name("py.typed").is_file()
