"""Parse RoboComp InnerModel XML files (with includes) into ``Node`` objects.

Validation follows RoboComp's InnerModelReader: the root tag must be
``innerModel`` (any case), tags are matched case-insensitively, attribute
names must be in the tag's table (``nodes.SCHEMA``), only container tags may
have child elements, ids are unique and ``root`` is the root element's id.
Unlike RoboComp (whose ``toFloat`` silently yields 0), a value that is not a
number where one is expected is an error.  ``<include path="..."/>`` inserts
the nodes of the included file's root at that place; ``path`` is relative to
the including file.
"""

from __future__ import annotations

import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lxml import etree

from .errors import InnerModelError
from .nodes import (
    AXIS,
    CONTAINER_TYPES,
    ENGINE,
    FLOAT,
    FLOATS,
    ID,
    INT,
    RENDER,
    SCHEMA,
    Node,
    node_class,
)

ROOT_ID = "root"

_FLOAT_RE = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")
_INT_RE = re.compile(r"^[+-]?\d+$")


@dataclass
class Document:
    """A parsed main file: its lxml tree and the nodes (document order, includes expanded)."""

    path: str
    tree: Any
    xml_declaration: bool
    nodes: list[Node]
    #: the main file's bytes as read (the writer patches them, so untouched text stays byte for byte)
    source: bytes = b""
    #: transforms inserted since loading: (new id, id of the node it wraps), in insertion order
    inserted: list[tuple[str, str]] = field(default_factory=list)


def parse_float(text: str) -> float | None:
    """Float value of ``text`` (surrounding blanks allowed), or None if it is not a finite number
    (``inf``, ``nan`` and ``1e400`` are not: a transform must never become NaN)."""
    t = text.strip()
    if not _FLOAT_RE.match(t):
        return None
    v = float(t)
    return v if math.isfinite(v) else None


def _convert(kind: str, name: str, text: str, tag: str, path: str, line: int) -> Any:
    def bad(expected: str) -> InnerModelError:
        return InnerModelError(f'<{tag}> attribute {name}="{text}" is not {expected}', path=path, line=line)

    if kind == FLOAT:
        v = parse_float(text)
        if v is None:
            raise bad("a finite number")
        return v
    if kind == INT:
        if not _INT_RE.match(text.strip()):
            raise bad("an integer")
        return int(text.strip())
    if kind == FLOATS:
        parts = text.split(",")
        vals = [parse_float(p) for p in parts]
        if not 1 <= len(parts) <= 3 or any(v is None for v in vals):
            raise bad("1 to 3 comma-separated finite numbers")
        return tuple(vals)
    if kind == AXIS:
        if text not in ("x", "y", "z"):
            raise bad('an axis ("x", "y" or "z")')
        return text
    if kind == RENDER:
        if text.lower() not in ("normal", "wireframe"):
            raise bad('a render mode ("normal" or "wireframe")')
        return text.lower()
    if kind == ENGINE:
        if text not in ("static", "bullet"):
            raise bad('a physics engine ("static" or "bullet")')
        return text
    if kind == ID:
        if not text:
            raise bad("a non-empty id")
        return text
    return text


def _clamp(value: float, lo: float, hi: float) -> float:
    if value > hi:
        return hi
    if value < lo:
        return lo
    return value


def _parse_file(path: Path, display: str) -> tuple[Any, bool, bytes]:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InnerModelError(f"cannot read file: {exc.strerror or exc}", path=display) from exc
    parser = etree.XMLParser(remove_comments=False, remove_blank_text=False,
                             resolve_entities=False, no_network=True)
    try:
        tree = etree.parse(io.BytesIO(data), parser)
    except etree.XMLSyntaxError as exc:
        line = exc.position[0] if exc.position else exc.lineno
        raise InnerModelError(f"malformed XML: {exc.msg}", path=display, line=line) from exc
    declared = data.lstrip(b"\xef\xbb\xbf").lstrip().startswith(b"<?xml")
    root = tree.getroot()
    if root.tag.lower() != "innermodel":
        raise InnerModelError(f"root tag must be <innerModel>, found <{root.tag}>",
                              path=display, line=root.sourceline)
    return tree, declared, data


class _Reader:
    def __init__(self) -> None:
        self.nodes: list[Node] = []
        self.by_id: dict[str, Node] = {}
        self.stack: list[Path] = []

    def add(self, node: Node, parent: Node | None) -> None:
        prior = self.by_id.get(node.id)
        if prior is not None:
            raise InnerModelError(
                f"duplicate id '{node.id}' (first defined at {prior.path}:{prior.line})",
                path=node.path, line=node.line)
        self.by_id[node.id] = node
        self.nodes.append(node)
        if parent is not None:
            node.parent_id = parent.id
            parent.children_ids.append(node.id)

    def element_node(self, elem: Any, tag: str, display: str) -> Node | None:
        line = elem.sourceline
        schema = SCHEMA[tag]
        for name in elem.attrib:
            if name not in schema:
                raise InnerModelError(f"'{name}' is not a valid <{elem.tag}> attribute",
                                      path=display, line=line)
        attrs = {str(k): str(v) for k, v in elem.attrib.items()}
        values: dict[str, Any] = {}
        for name, text in attrs.items():
            values[name] = _convert(schema[name][0], name, text, elem.tag, display, line)
        for name, (kind, default) in schema.items():
            if name not in values:
                if kind == ID or default is None:
                    raise InnerModelError(f"<{elem.tag}> requires a '{name}' attribute",
                                          path=display, line=line)
                values[name] = default
        if tag == "include":
            return None
        if tag == "joint":
            values["angle"] = _clamp(values["home"], values["min"], values["max"])
        elif tag == "prismaticjoint":
            values["position"] = _clamp(values["position"], values["min"], values["max"])
        cls = node_class(tag)
        return cls(id=values["id"], type=tag, line=line, path=display, attrs=attrs,
                   values=values, element=elem)

    def walk(self, elem: Any, parent: Node, display: str, base: Path) -> None:
        for child in elem:
            if not isinstance(child.tag, str):
                continue  # comments, processing instructions
            tag = child.tag.lower()
            if tag == "innermodel":
                raise InnerModelError("<innerModel> can only be the root tag",
                                      path=display, line=child.sourceline)
            if tag not in SCHEMA:
                raise InnerModelError(f"<{child.tag}> is not a valid tag name",
                                      path=display, line=child.sourceline)
            if tag not in CONTAINER_TYPES:
                sub = next((c for c in child if isinstance(c.tag, str)), None)
                if sub is not None:
                    raise InnerModelError(f"<{child.tag}> may not have child elements (found <{sub.tag}>)",
                                          path=display, line=sub.sourceline)
            node = self.element_node(child, tag, display)
            if node is None:
                self.include(child, parent, display, base)
                continue
            self.add(node, parent)
            self.walk(child, node, display, base)

    def include(self, elem: Any, parent: Node, display: str, base: Path) -> None:
        target = (base / elem.get("path")).resolve()
        if not target.is_file():
            raise InnerModelError(f"included file '{elem.get('path')}' not found (looked for {target})",
                                  path=display, line=elem.sourceline)
        if target in self.stack:
            raise InnerModelError(f"recursive include of '{elem.get('path')}'",
                                  path=display, line=elem.sourceline)
        self.stack.append(target)
        tree, _, _ = _parse_file(target, str(target))
        self.walk(tree.getroot(), parent, str(target), target.parent)
        self.stack.pop()


def read(path: str | Path) -> Document:
    """Parse ``path`` and its includes; raise ``InnerModelError`` on any problem."""
    p = Path(path)
    display = str(path)
    tree, declared, data = _parse_file(p, display)
    reader = _Reader()
    reader.stack.append(p.resolve())
    root_elem = tree.getroot()
    for name in root_elem.attrib:
        raise InnerModelError(f"'{name}' is not a valid <{root_elem.tag}> attribute",
                              path=display, line=root_elem.sourceline)
    root = Node(id=ROOT_ID, type="innermodel", line=root_elem.sourceline, path=display,
                attrs={}, values={"id": ROOT_ID}, element=root_elem)
    reader.add(root, None)
    reader.walk(root_elem, root, display, p.resolve().parent)
    return Document(path=display, tree=tree, xml_declaration=declared, nodes=reader.nodes, source=data)
