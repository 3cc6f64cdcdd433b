"""A component's public face: the few names its package exports to tools and to the tests of other parts.

A component's modules are its own; what a tool or another part needs of it is exported by the component's package
(``from rclaser.components.laserrgbd import CameraProjector``), never imported from its modules
(``tests/packaging/test_component_faces.py`` enforces it). Each name is imported from its module on first use
(PEP 562's module ``__getattr__``), so importing a component's package stays cheap (no numba, no runtime) and its
``__init__`` never imports the worker that imports the package's modules.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping


def lazy_face(package: str, face: Mapping[str, str]) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for the package named ``package``: each name of ``face`` (name -> the package's
    module defining it, e.g. ``{"ScanSpec": "fusion"}``) imported from that module when first asked for, then kept
    as the package's attribute."""

    def getattr_(name: str) -> object:
        module = face.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{module}"), name)
        setattr(sys.modules[package], name, value)
        return value

    def dir_() -> list[str]:
        return sorted({*vars(sys.modules[package]), *face})

    return getattr_, dir_
