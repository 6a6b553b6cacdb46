"""The package's modules import each other in one direction only, and only at module level."""

from __future__ import annotations

import ast
import importlib
from importlib import resources

import pytest

#: Each module may import only the ones before it.
LAYERS = (
    "protocol",
    "selectors",
    "selector_policy",
    "scenarios",
    "calibration",
    "loading",
    "evaluate",
    "grid",
    "demo",
    "cli",
)


def _imports(module: str) -> tuple[set[str], set[str]]:
    """(module-level, function-level) imports of other policy_selector modules."""
    source = (resources.files("policy_selector") / f"{module}.py").read_text()
    tree = ast.parse(source)
    top_level = set(tree.body)
    at_top, inside = set(), set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("policy_selector."):
            name = node.module.split(".")[1]
            (at_top if node in top_level else inside).add(name)
    return at_top, inside


def test_every_module_is_in_the_layer_list() -> None:
    modules = {
        entry.name.removesuffix(".py")
        for entry in resources.files("policy_selector").iterdir()
        if entry.name.endswith(".py") and entry.name != "__init__.py"
    }
    assert modules == set(LAYERS)


@pytest.mark.parametrize("module", LAYERS)
def test_imports_point_only_to_earlier_layers(module: str) -> None:
    at_top, inside = _imports(module)
    assert not inside, f"{module} hides imports of {sorted(inside)} inside functions"
    later = {m for m in at_top if LAYERS.index(m) >= LAYERS.index(module)}
    assert not later, f"{module} imports {sorted(later)}, which are not below it"


@pytest.mark.parametrize("module", LAYERS)
def test_each_module_imports_on_its_own(module: str) -> None:
    importlib.import_module(f"policy_selector.{module}")
