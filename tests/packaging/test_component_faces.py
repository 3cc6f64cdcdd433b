"""A component's modules are its own. From outside ``components/<name>/`` (the tools, the library layer, the other
components, the tests of other parts) only the package's public face is imported, ``from rclaser.components.<name>
import X`` with X in its ``__all__`` (``components/lib/face.py``), never ``rclaser.components.<name>.<module>``
nor ``from rclaser.components.<name> import <module>``. A component's own tests (``tests/components/<name>/``)
may import its modules. The runtime and the library layer are not components. Only ``import`` and ``from ...
import`` statements count, at any depth (inside functions too): a console script's worker reached by its entry
point (``worker_class``, ``python -m``) is not an import. The few files that must reach a component's modules are
named in ALLOWED, each with its reason."""

from __future__ import annotations

import ast
import importlib
import re
import subprocess
import sys
from pathlib import Path, PurePosixPath

import pytest

REPO = Path(__file__).resolve().parents[2]
COMPONENTS = REPO / "components"
#: the shared folders of components/: not components
SHARED = {"runtime", "lib"}
#: the folders whose files are checked
CHECKED = ("tools", "components", "tests")
#: (file, component) -> why that file may import that component's modules. Keep it short; a new entry needs a reason
#: that no face can serve.
ALLOWED = {
    ("tools/devices/base_emulator.py", "differentialrobot_serial"):
        "the device's side of the driver's own wire: the Create 2 Open Interface (create2) and the line protocol",
    ("tests/system/test_secure_bus.py", "ros2_bridge"):
        "a ROS 2 node's side of the bridge, by the bridge's own ROS encoding (convert) and rmw_zenoh keys (rmw)",
}
#: what every file that might import a component's module holds (a component's name after ``rclaser.components.``,
#: or a relative import going up): the others are not parsed, which keeps this test in the fast set
MIGHT = re.compile(r"rclaser\.components\.(?!lib\b|runtime\b)\w|from\s+\.\.")


def component_names() -> set[str]:
    return {p.name for p in COMPONENTS.iterdir() if (p / "__init__.py").exists() and p.name not in SHARED}


def owner(rel: PurePosixPath) -> str | None:
    """The component whose modules a file may import: its own folder's, or its tests' folder's."""
    parts = rel.parts
    if parts[0] == "components" and len(parts) > 2:
        return parts[1]
    if parts[:2] == ("tests", "components") and len(parts) > 3:
        return parts[2]
    return None


def private_imports(path: Path, *, rel: PurePosixPath, names: set[str]) -> list[tuple[int, str, str]]:
    """(line, component, module) of each import in ``path`` (laid out at ``rel`` in the repository) of a module of a
    component other than the file's own: ``import``/``from`` of ``rclaser.components.<name>.<module>`` (relative
    imports resolved), and ``from rclaser.components.<name> import <module>``."""
    package = ["rclaser", *rel.parts[:-1]] if rel.parts[0] in ("components", "tools") else []
    own = owner(rel)
    text = path.read_text()
    if not MIGHT.search(text) and rel.parent != PurePosixPath("components"):  # components/: ``from .x`` is one
        return []
    found = []
    for node in ast.walk(ast.parse(text, filename=str(path))):
        if isinstance(node, ast.Import):
            modules = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join([*package[: len(package) - node.level + 1], *([node.module] if node.module else [])])
            modules = [base, *(f"{base}.{alias.name}" for alias in node.names)]
        else:
            continue
        for module in modules:
            parts = module.split(".")
            if parts[:2] != ["rclaser", "components"] or len(parts) < 4 or parts[2] not in names or parts[2] == own:
                continue
            folder = COMPONENTS.joinpath(*parts[2:])
            if isinstance(node, ast.Import) or module == base or folder.with_suffix(".py").exists() \
                    or (folder / "__init__.py").exists():
                found.append((node.lineno, parts[2], module))
    return found


def checked_files() -> list[Path]:
    return sorted(p for top in CHECKED for p in (REPO / top).rglob("*.py")
                  if ".venv" not in p.parts and "__pycache__" not in p.parts)


def test_no_module_imports_another_components_modules():
    names = component_names()
    problems, allowed_used = [], set()
    for path in checked_files():
        rel = PurePosixPath(path.relative_to(REPO).as_posix())
        for line, name, module in private_imports(path, rel=rel, names=names):
            if (str(rel), name) in ALLOWED:
                allowed_used.add((str(rel), name))
                continue
            problems.append(f"{rel}:{line} imports {module}: import it from rclaser.components.{name} "
                            f"(its __all__; add it there if tools need it)")
    assert not problems, "\n".join(problems)
    assert allowed_used == set(ALLOWED), f"allow-list entries no longer needed: {set(ALLOWED) - allowed_used}"


def test_the_checker_reports_a_new_private_import(tmp_path):
    """The checker itself: every form of a private import is reported, at its line, from a tool; the face is not;
    the component's own folder and its tests' folder may import its modules, not another's."""
    source = tmp_path / "new_tool.py"
    source.write_text("import os\n"
                      "from rclaser.components.laserrgbd.fusion import ScanSpec\n"
                      "from rclaser.components.laserrgbd import LaserRGBD, ScanSpec\n"
                      "\n"
                      "def f():\n"
                      "    import rclaser.components.navigator.core\n"
                      "    from rclaser.components.laserrgbd import fusion\n"
                      "    from rclaser.components.lib.pose import compose\n"
                      "    from rclaser.components.runtime.lockstep import Lockstep\n")
    names = component_names()
    from_tool = private_imports(source, rel=PurePosixPath("tools/bench/new_tool.py"), names=names)
    assert from_tool == [(2, "laserrgbd", "rclaser.components.laserrgbd.fusion"),
                         (6, "navigator", "rclaser.components.navigator.core"),
                         (7, "laserrgbd", "rclaser.components.laserrgbd.fusion")]
    for own in ("components/laserrgbd/new_module.py", "tests/components/laserrgbd/test_new.py"):
        assert private_imports(source, rel=PurePosixPath(own), names=names) == [
            (6, "navigator", "rclaser.components.navigator.core")], own
    relative = tmp_path / "rel.py"
    relative.write_text("from ..laserrgbd.fusion import ScanSpec\nfrom ..laserrgbd import ScanSpec\n")
    assert private_imports(relative, rel=PurePosixPath("components/wander/rel.py"), names=names) == [
        (1, "laserrgbd", "rclaser.components.laserrgbd.fusion")]


@pytest.mark.slow
def test_each_face_exports_what_it_lists():
    """Every name of every component's ``__all__`` resolves (a typo in a face fails here, not in a tool; this
    imports every worker, hence slow)."""
    for name in sorted(component_names()):
        package = importlib.import_module(f"rclaser.components.{name}")
        for exported in getattr(package, "__all__", []):
            assert getattr(package, exported) is not None, f"{name}.{exported}"


def test_importing_a_face_is_cheap():
    """Importing laserrgbd's package alone loads none of its modules (no numba): the face is read on first use."""
    code = ("import sys, rclaser.components.laserrgbd as p; "
            "print(sorted(m for m in sys.modules if m.startswith(p.__name__ + '.')), 'numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "[] False", out.stdout + out.stderr
