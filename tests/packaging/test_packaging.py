"""Packaging and layering: every package folder is installed, every console script imports, and the
layering rule holds (a component imports only the runtime, interfaces, innermodel and the library
layer -- never another component; Zenoh stays inside the runtime's transport and the tools)."""

from __future__ import annotations

import ast
import importlib
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())
COMPONENTS = REPO / "components"
#: the shared folders of components/: the generic runtime and the library layer
SHARED = {"runtime", "lib"}
#: the only modules of components/ that may import zenoh: the live runtime's transport and its session configs
ZENOH_MODULES = {"runtime/zenoh_runtime.py", "runtime/session.py", "runtime/main.py"}


def component_folders() -> list[Path]:
    return sorted(p for p in COMPONENTS.iterdir() if p.is_dir() and (p / "__init__.py").exists()
                  and p.name not in SHARED)


def imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every import in a file, relative imports resolved against its package."""
    rel = path.relative_to(REPO).with_suffix("").parts
    package = ["rclaser", *rel[:-1]] if rel[0] in ("components", "tools", "interfaces") else list(rel[:-1])
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                out.append((node.lineno, ".".join([*base, node.module] if node.module else base)))
            else:
                out.append((node.lineno, node.module or ""))
    return out


def test_every_package_folder_is_listed_in_pyproject():
    setuptools = PYPROJECT["tool"]["setuptools"]
    mapping = setuptools["package-dir"]
    listed = set(setuptools["packages"])
    found = set(setuptools.get("package-data", {}))  # data folders are listed too (setuptools wants them)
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


def test_each_component_has_its_own_folder_named_after_its_console_script():
    scripts = PYPROJECT["project"]["scripts"]
    by_folder = {}
    for name, target in scripts.items():
        parts = target.split(":")[0].split(".")
        if parts[:2] == ["rclaser", "components"]:
            assert parts[2] not in SHARED, f"{name}: a shared folder has no console script"
            by_folder.setdefault(parts[2], []).append(name)
    for folder in component_folders():
        assert by_folder.get(folder.name) == [folder.name.replace("_", "-")], folder.name
        assert (folder / "worker.py").exists() and (folder / "__main__.py").exists(), folder.name
        module = importlib.import_module(f"rclaser.components.{folder.name}.worker")
        assert module.WORKER.NAME == folder.name.replace("_", "-"), folder.name
    for shared in SHARED:
        assert not (COMPONENTS / shared / "__main__.py").exists() and not (COMPONENTS / shared / "worker.py").exists()


def test_no_component_imports_another_and_zenoh_stays_in_the_runtime():
    names = {p.name for p in component_folders()}
    problems = []
    for path in COMPONENTS.rglob("*.py"):
        rel = path.relative_to(COMPONENTS)
        own = rel.parts[0]
        for line, module in imports(path):
            parts = module.split(".")
            where = f"components/{rel}:{line} imports {module}"
            if parts[:2] == ["rclaser", "components"] and len(parts) > 2:
                target = parts[2]
                if own in names and target in names and target != own:
                    problems.append(f"{where}: a component imports another component")
                if own in SHARED and target in names:
                    problems.append(f"{where}: the shared layer imports a component")
                if own == "runtime" and target == "lib":
                    problems.append(f"{where}: the runtime imports the library layer")
            if parts[0] == "rclaser" and parts[1:2] == ["tools"]:
                problems.append(f"{where}: a component imports a tool")
            if parts[0] == "zenoh" and rel.as_posix() not in ZENOH_MODULES:
                problems.append(f"{where}: Zenoh is imported outside the runtime's transport")
    assert not problems, "\n".join(problems)


def test_the_runtime_contract_does_not_import_zenoh():
    import subprocess
    import sys

    code = ("import sys, rclaser.components.runtime.api, rclaser.components.runtime.local, "
            "rclaser.components.runtime.lockstep; print('zenoh' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "False", out.stderr
