"""No import cycle among the project's own modules (innermodel, rclaser.interfaces.*, rclaser.components.*,
rclaser.tools.*), whether or not an import inside a function holds it open today.

The graph: a node per module, named from its path by pyproject's ``package-dir`` (``interfaces/`` is
``rclaser.interfaces``, ...; a package is its ``__init__.py``). An edge per import statement anywhere in a file --
at module level and inside functions, classes, ``if``/``try``/``with`` blocks alike -- except under
``if TYPE_CHECKING:`` (never run). Dynamic imports (``importlib.import_module``) are not seen. The rules:

* ``import a.b.c`` and ``from a.b.c import name``: an edge to ``a.b.c``; relative imports are resolved against
  the importing module's package.
* ``from a.b import name`` where ``a.b.name`` is a module of the project: an edge to that submodule (what runs is
  its code), not to ``a.b``; any other name (or ``*``): an edge to ``a.b``.
* Importing ``a.b.c`` also runs the ``__init__`` of ``a`` and ``a.b``: an edge to each of those packages too, but
  for the importing module's own package and its ancestors, which Python has begun initialising before the module
  runs at all (an edge to them would put every package re-exporting a submodule in a "cycle" with it). A name read
  from one's own package (``from . import name``, not a submodule) is an edge all the same: the package may not
  have defined it yet.

A cycle is a strongly connected component of two modules or more, or a module importing itself (Tarjan's
algorithm); each is reported as a chain ``a -> b -> a`` with the file and line of every edge. An import naming the
project's namespace that resolves to no module (a name left behind by a move) fails too: it is an edge the cycle check
cannot see.
"""

from __future__ import annotations

import ast
import functools
import tomllib
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Edge:
    """``source`` imports ``target`` at ``path``:``line``."""

    source: str
    target: str
    path: Path
    line: int


def package_dirs(repo: Path) -> dict[str, Path]:
    """pyproject's ``package-dir``: module prefix -> folder."""
    mapping = tomllib.loads((repo / "pyproject.toml").read_text())["tool"]["setuptools"]["package-dir"]
    return {prefix: repo / folder for prefix, folder in mapping.items()}


def modules_of(roots: dict[str, Path]) -> dict[str, Path]:
    """Every module under the roots: dotted name -> file (a package: its ``__init__.py``)."""
    out = {}
    for prefix, folder in roots.items():
        for path in sorted(folder.rglob("*.py")):
            rel = path.relative_to(folder).with_suffix("").parts
            if any(part.startswith(".") or part == "__pycache__" for part in rel):
                continue
            parts = rel[:-1] if rel[-1] == "__init__" else rel
            out[".".join([prefix, *parts])] = path
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


#: what an import statement can be inside of (expressions cannot hold one)
_BLOCKS = (ast.stmt, ast.excepthandler, ast.match_case)


def _import_nodes(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    """Every import statement of a tree, at any depth, but those under ``if TYPE_CHECKING:``."""
    out, todo = [], [tree]
    while todo:
        node = todo.pop()
        if isinstance(node, ast.Import | ast.ImportFrom):
            out.append(node)
        elif isinstance(node, ast.If) and _is_type_checking(node.test):
            todo.extend(node.orelse)
        else:
            todo.extend(c for c in ast.iter_child_nodes(node) if isinstance(c, _BLOCKS))
    return out


def _ancestors(name: str) -> list[str]:
    parts = name.split(".")
    return [".".join(parts[:k]) for k in range(1, len(parts))]


def _package_of(source: str, path: Path) -> str:
    return source if path.name == "__init__.py" else source.rpartition(".")[0]


@functools.cache
def _parsed(path: Path) -> ast.Module:
    """A file's syntax tree, parsed once per test run (the project's files are read by three tests)."""
    return ast.parse(path.read_text(), filename=str(path))


def imports_of(modules: dict[str, Path]) -> list[Edge]:
    """Every import statement of every module, its target resolved (relative levels; a submodule named by
    ``from ... import``), whether the target is a project module or not."""
    out = []
    for source, path in modules.items():
        package = _package_of(source, path)
        for node in _import_nodes(_parsed(path)):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            else:
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join([*up, *([node.module] if node.module else [])])
                subs = [f"{base}.{alias.name}" for alias in node.names]
                targets = [sub if sub in modules else base for sub in subs]
            out += [Edge(source, target, path, node.lineno) for target in dict.fromkeys(targets)]
    return out


def edges_of(modules: dict[str, Path]) -> list[Edge]:
    """Every import of one project module by another, by the rules of this file's docstring."""
    edges = []
    for imp in imports_of(modules):
        own = {*_ancestors(imp.source), _package_of(imp.source, imp.path)}
        implied = [a for a in _ancestors(imp.target) if a not in own]
        edges += [Edge(imp.source, t, imp.path, imp.line) for t in dict.fromkeys([*implied, imp.target])
                  if t in modules]
    return edges


def strongly_connected(nodes: list[str], succ: dict[str, list[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components of the graph ``succ`` (node -> successors)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in succ.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            out.append(sorted(component))

    for v in nodes:
        if v not in index:
            visit(v)
    return out


def cycles(roots: dict[str, Path], repo: Path) -> list[str]:
    """Each import cycle among the modules under ``roots``, as ``a -> b -> a`` with each edge's file:line
    (relative to ``repo``): the shortest cycle through the first module of each strongly connected component."""
    modules = modules_of(roots)
    first: dict[tuple[str, str], Edge] = {}
    for e in sorted(edges_of(modules), key=lambda e: e.line):
        first.setdefault((e.source, e.target), e)
    succ: dict[str, list[str]] = {}
    for s, t in first:
        succ.setdefault(s, []).append(t)
    out = []
    for component in strongly_connected(sorted(modules), succ):
        start = component[0]
        if len(component) == 1 and (start, start) not in first:
            continue
        inside = set(component)
        came: dict[str, str] = {}
        todo = deque([start])
        while todo:  # breadth first from start, inside the component, until an edge leads back to it
            v = todo.popleft()
            if start in succ.get(v, ()):
                break
            for w in succ.get(v, ()):
                if w in inside and w not in came and w != start:
                    came[w] = v
                    todo.append(w)
        chain = [v]
        while chain[-1] != start:
            chain.append(came[chain[-1]])
        chain = [*reversed(chain), start]
        steps = [f"{a} -> {b} ({first[a, b].path.relative_to(repo)}:{first[a, b].line})"
                 for a, b in zip(chain, chain[1:], strict=False)]
        out.append(" -> ".join(chain) + "\n    " + "\n    ".join(steps)
                   + (f"\n    (all {len(component)} modules: {', '.join(component)})" if len(component) > 2 else ""))
    return out


@pytest.mark.slow  # parsing every file of the project: about a second
def test_the_projects_modules_import_no_cycle():
    found = cycles(package_dirs(REPO), REPO)
    assert not found, "import cycles:\n" + "\n".join(found)


@pytest.mark.slow
def test_every_import_of_the_projects_names_resolves_to_one_of_its_modules():
    """An import naming the project's namespace that resolves to no module (a stale name after a move) is an edge
    the cycle check cannot see: it fails here, named, rather than hiding a cycle."""
    roots = package_dirs(REPO)
    modules = modules_of(roots)
    stale = [f"{imp.path.relative_to(REPO)}:{imp.line}: {imp.target}" for imp in imports_of(modules)
             if imp.target not in modules and any(imp.target == p or imp.target.startswith(p + ".") for p in roots)]
    assert not stale, "imports of no module of the project:\n" + "\n".join(stale)


@pytest.mark.slow
def test_the_graph_sees_the_project():
    """The checker is looking at the project: every root is there, and the imports are seen -- at module level,
    inside a method (a depth frame's codec), and from every root."""
    modules = modules_of(package_dirs(REPO))
    assert {"innermodel", "rclaser.interfaces", "rclaser.components", "rclaser.tools"} <= set(modules)
    edges = edges_of(modules)
    pairs = {(e.source, e.target) for e in edges}
    assert ("rclaser.components.runtime.api", "rclaser.components.runtime.conf") in pairs
    assert ("rclaser.interfaces.messages.camera_rgbd", "rclaser.interfaces.depthcodec") in pairs
    for root in ("innermodel.", "rclaser.interfaces.", "rclaser.components.", "rclaser.tools."):
        assert any(e.source.startswith(root) for e in edges), root


def _package(tmp_path: Path, files: dict[str, str]) -> dict[str, Path]:
    for rel, text in files.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    return {"pkg": tmp_path / "pkg"}


def test_the_checker_fails_on_a_cycle_held_open_by_an_import_inside_a_function(tmp_path):
    roots = _package(tmp_path, {
        "pkg/__init__.py": "",
        "pkg/a.py": "from . import b\n\nX = 1\n",
        "pkg/b.py": "def f():\n    if True:\n        from .a import X\n    return X\n",
        "pkg/c.py": "from typing import TYPE_CHECKING\n\nif TYPE_CHECKING:\n    from .d import Y\n",
        "pkg/d.py": "import pkg.c\n",
    })
    found = cycles(roots, tmp_path)
    assert len(found) == 1, found  # a <-> b; c -> d only under TYPE_CHECKING: no cycle
    assert found[0].startswith("pkg.a -> pkg.b -> pkg.a\n"), found[0]
    assert "pkg.a -> pkg.b (pkg/a.py:1)" in found[0] and "pkg.b -> pkg.a (pkg/b.py:3)" in found[0], found[0]


def test_the_checker_follows_submodules_packages_and_relative_levels(tmp_path):
    roots = _package(tmp_path, {
        "pkg/__init__.py": "from .sub import helper\n",
        "pkg/sub/__init__.py": "from .helper import f\n",
        "pkg/sub/helper.py": "def f():\n    from ..top import g\n    return g\n",
        "pkg/top.py": "from pkg.sub import helper\n\ndef g():\n    return helper\n",
        "pkg/own.py": "import pkg.sub.helper\n",
        "pkg/selfish.py": "def f():\n    import pkg.selfish\n",
    })
    modules = modules_of(roots)
    pairs = {(e.source, e.target) for e in edges_of(modules)}
    assert ("pkg.top", "pkg.sub.helper") in pairs  # from pkg.sub import helper: the submodule ...
    assert ("pkg.top", "pkg.sub") in pairs  # ... and its package's __init__, which runs first
    assert ("pkg.sub.helper", "pkg.top") in pairs  # two levels up, from inside a function
    assert ("pkg.own", "pkg") not in pairs and ("pkg.own", "pkg.sub") in pairs  # its own package: already running
    found = cycles(roots, tmp_path)
    assert len(found) == 2, found
    assert any(c.startswith("pkg.selfish -> pkg.selfish\n") for c in found), found
    loop = next(c for c in found if not c.startswith("pkg.selfish"))
    assert loop.startswith("pkg.sub -> pkg.sub.helper -> pkg.top -> pkg.sub\n"), loop
    assert "(all 3 modules: pkg.sub, pkg.sub.helper, pkg.top)" in loop, loop
