"""Packaging: every package folder is installed, every console script imports."""

from __future__ import annotations

import importlib
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())


def test_every_package_folder_is_listed_in_pyproject():
    setuptools = PYPROJECT["tool"]["setuptools"]
    mapping = setuptools["package-dir"]
    listed = set(setuptools["packages"])
    found = set()
    for top, prefix in ((v, k) for k, v in mapping.items()):
        for init in (REPO / top).rglob("__init__.py"):
            rel = init.parent.relative_to(REPO / top)
            found.add(".".join([prefix, *rel.parts]))
    assert found == listed


def test_every_console_script_resolves():
    for name, target in PYPROJECT["project"]["scripts"].items():
        module, func = target.split(":")
        assert callable(getattr(importlib.import_module(module), func)), name


def test_generic_names_are_under_the_project_namespace():
    import rclaser.components
    import rclaser.interfaces
    import rclaser.tools

    assert Path(rclaser.interfaces.__file__).parent == REPO / "interfaces"
    assert Path(rclaser.components.__file__).parent == REPO / "components"
    assert Path(rclaser.tools.__file__).parent == REPO / "tools"
