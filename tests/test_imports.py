"""DESIGN §2: the arrows between packages point one way only.

labdata ──┐
          ├──► validation ──► reports (+ CLI)
model   ──┘

The test parses every module of the installed packages (ast, not import) and fails on an
import that points the wrong way; model may import only numpy, numba and the standard
library.
"""

from __future__ import annotations

import ast
import importlib
import pkgutil
import sys
from pathlib import Path

import pytest

PACKAGES = ("labdata", "model", "validation", "reports")
#: package -> project packages it may import
ALLOWED = {
    "labdata": {"labdata"},
    "model": {"model"},
    "validation": {"validation", "labdata", "model"},
    "reports": {"reports", "validation", "labdata", "model"},
}
#: third-party imports model may use (it knows nothing of pandas, pint, files or config)
MODEL_THIRD_PARTY = {"numpy", "numba"}


def _modules():
    for pkg in PACKAGES:
        mod = importlib.import_module(pkg)
        yield pkg, pkg, Path(mod.__file__)
        for info in pkgutil.walk_packages(mod.__path__, prefix=pkg + "."):
            spec = importlib.util.find_spec(info.name)
            yield pkg, info.name, Path(spec.origin)


def _imports(path: Path, modname: str):
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name.split(".")[0], node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: stays inside the package
                yield modname.split(".")[0], node.lineno
            elif node.module:
                yield node.module.split(".")[0], node.lineno


MODULES = list(_modules())


def test_all_packages_found():
    names = {m for _, m, _ in MODULES}
    assert {"model.solver", "model.kernels.stepper", "labdata.units", "reports.cli"} <= names


@pytest.mark.parametrize("pkg,modname,path", MODULES, ids=[m for _, m, _ in MODULES])
def test_dependency_direction(pkg, modname, path):
    stdlib = sys.stdlib_module_names
    bad = []
    for top, line in _imports(path, modname):
        if top in PACKAGES and top not in ALLOWED[pkg]:
            bad.append(f"{path.name}:{line} imports {top}")
        if pkg == "model" and top not in PACKAGES and top not in stdlib \
                and top not in MODEL_THIRD_PARTY and top != "__future__":
            bad.append(f"{path.name}:{line} imports {top} (model uses numpy and numba only)")
    assert not bad, f"{modname}: " + "; ".join(bad)


def test_the_checker_catches_a_wrong_arrow(tmp_path):
    """The walker must see an offending import (so the test above can fail)."""
    f = tmp_path / "bad.py"
    f.write_text("import pandas\nfrom reports.cli import main\nfrom . import x\n")
    assert list(_imports(f, "model.bad")) == [("pandas", 1), ("reports", 2), ("model", 3)]


def test_tests_run_against_the_installed_package():
    """In CI the project is pip-installed (not editable): the modules come from site-packages."""
    import os

    import model

    if os.environ.get("CI") != "true":
        pytest.skip("only checked in CI, where the package is installed non-editable")
    assert "site-packages" in model.__file__, model.__file__
