"""The distribution's metadata: every package that the code imports is declared in pyproject.toml."""

import ast
import re
import sys
from importlib.metadata import packages_distributions

import pytest

from conftest import ROOT

tomllib = pytest.importorskip("tomllib", reason="tomllib is Python 3.11's; the package supports 3.10")


def _imported_top_level_modules() -> set[str]:
    """Top-level names of the absolute imports in src/ankle_kin, at any depth of a function."""
    names = set()
    for path in (ROOT / "src" / "ankle_kin").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names - set(sys.stdlib_module_names) - {"ankle_kin"}


def _declared() -> set[str]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    requirements = project["dependencies"] + [r for extra in project["optional-dependencies"].values() for r in extra]
    names = set()
    for r in requirements:  # "dask[distributed]>=2024.1": dask, and distributed through its extra
        m = re.match(r"([A-Za-z0-9_.-]+)(?:\[([^\]]*)\])?", r)
        assert m is not None, r
        parts = [m.group(1), *(m.group(2) or "").split(",")]
        names |= {n.strip().lower().replace("_", "-") for n in parts if n.strip()}
    return names


def test_every_imported_package_is_declared():
    """(rich, imported by the CLI's progress bar, was not.)"""
    providers = packages_distributions()  # import name -> the installed distributions that provide it
    missing = {}
    for name in sorted(_imported_top_level_modules()):
        dists = {d.lower().replace("_", "-") for d in providers.get(name, [name])}
        if not dists & _declared():
            missing[name] = sorted(dists)
    assert not missing, f"imported but not declared in pyproject.toml: {missing}"
