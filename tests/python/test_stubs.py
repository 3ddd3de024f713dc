"""The type stubs shipped beside the module describe what it really exports, and every
public name has a docstring."""

import ast
import os

import pytest

pytest.importorskip("numpy")
pcso = pytest.importorskip("pcso")
from pcso import _pcso  # noqa: E402

STUB_ALIASES = {"ArrayLike", "Vec3", "Radii", "QueryResult", "BakeReport"}


def stub_tree(name):
    path = os.path.join(os.path.dirname(pcso.__file__), name)
    with open(path) as f:
        return ast.parse(f.read())


def public(names):
    return {n for n in names if not n.startswith("_")}


def test_the_stubs_name_every_export_and_only_those():
    tree = stub_tree("_pcso.pyi")
    stubbed, members = set(), {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            stubbed.add(node.name)
        elif isinstance(node, (ast.AnnAssign, ast.Assign)):
            target = node.target if isinstance(node, ast.AnnAssign) else node.targets[0]
            stubbed.add(target.id)
        if isinstance(node, ast.ClassDef):
            members[node.name] = public(
                n.name for n in node.body if isinstance(n, ast.FunctionDef))
    assert public(stubbed) - STUB_ALIASES == public(dir(_pcso))
    for cls, methods in members.items():
        exported = public(n for n in dir(getattr(_pcso, cls)) if n not in dir(Exception))
        assert methods == exported, cls
    package = {a.asname for node in stub_tree("__init__.pyi").body
               if isinstance(node, ast.ImportFrom) for a in node.names}
    assert package == set(pcso.__all__) | {"__version__"}


def test_everything_has_a_docstring():
    for name in public(dir(_pcso)):
        obj = getattr(_pcso, name)
        if callable(obj):
            assert obj.__doc__, name
        if isinstance(obj, type):
            for member in public(dir(obj)) - public(dir(Exception)):
                assert getattr(obj, member).__doc__, f"{name}.{member}"
