"""Write a loaded model back to XML, changing only the updated numeric attributes.

The main file's text is patched: each updated attribute's value is replaced in place (an absent one
is appended to its start tag), and a transform inserted since loading (``InnerModel.insert_transform``)
is written as a start tag before the node it wraps and an end tag after it; every other byte of the
file (comments, spacing, attribute order and text, line ends) stays as it was. Updated values are
written with ``repr(float)``. A revolute joint's current angle is written to its ``home`` attribute
(the attribute this reader initialises the angle from), a prismatic joint's position to ``position``.

Should the text not be patchable (an element not found where lxml placed it: never seen), the lxml
tree kept from loading is serialised instead: same XML content, but lxml re-serialises start tags
(spacing between attributes and before ``/>`` normalised).

``<include>`` elements are written back unchanged (their ``path`` text too, so save next to the
original file or keep the included files reachable). Saving refuses, with ``InnerModelError``, when
a node that came from an included file has been updated: its new values could not be stored without
editing the included file or silently moving them into the main file.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from pathlib import Path
from xml.sax.saxutils import quoteattr

from .errors import InnerModelError
from .nodes import Node
from .reader import Document

_ATTR = r"""\s+[\w:.-]+\s*=\s*(?:"[^"]*"|'[^']*')"""


def updated_attributes(node: Node) -> dict[str, float]:
    """Attribute name -> value to write for the values updated on ``node``."""
    out: dict[str, float] = {}
    for name in node.modified:
        if node.type == "joint" and name == "angle":
            out["home"] = float(node.values["angle"])
        else:
            out[name] = float(node.values[name])
    return out


def save(document: Document, nodes: Iterable[Node], path: str | Path) -> None:
    """Write ``document`` to ``path`` with the updated values of ``nodes`` (and its inserted transforms)."""
    nodes = list(nodes)
    for node in nodes:
        if node.modified and node.path != document.path:
            raise InnerModelError(
                f"node '{node.id}' was updated but comes from an included file; "
                "include elements are saved unchanged, so its new values cannot be written",
                path=node.path, line=node.line)
    for node in nodes:
        for name, value in updated_attributes(node).items():
            text = repr(value)
            node.element.set(name, text)
            node.attrs[name] = text
    encoding = document.tree.docinfo.encoding or "utf-8"
    patched = _patched(document, nodes, encoding)
    if patched is not None:
        Path(path).write_bytes(patched)
    else:
        document.tree.write(str(path), encoding=encoding, xml_declaration=document.xml_declaration)


class _Unpatchable(Exception):
    pass


def _patched(document: Document, nodes: list[Node], encoding: str) -> bytes | None:
    """The main file's bytes with the updates and insertions applied; None if it cannot be patched."""
    if not document.source:
        return None
    try:
        text = document.source.decode(encoding)
    except (UnicodeDecodeError, LookupError):
        return None
    starts = [0] + [m.end() for m in re.finditer("\n", text)]
    by_id = {n.id: n for n in nodes}
    inserted = dict(document.inserted)  # new id -> the id it wraps
    wrapped = {below: new for new, below in document.inserted}
    edits: list[tuple[int, int, str]] = []
    try:
        for node in nodes:
            if node.path != document.path or node.id in inserted:
                continue
            values = updated_attributes(node)
            new_parent = wrapped.get(node.id)
            if not values and new_parent is None:
                continue
            s, e = _start_tag(text, starts, node)
            if values:
                edits.append((s, e, _set_attributes(text[s:e], values)))
            if new_parent is not None:
                if new_parent in wrapped:
                    raise _Unpatchable  # a transform inserted above an inserted one
                parent = by_id[new_parent]
                attrs = {"id": parent.id, **{k: repr(v) for k, v in updated_attributes(parent).items()}}
                opening = "<transform " + " ".join(f"{k}={quoteattr(v)}" for k, v in attrs.items()) + ">"
                edits.append((s, s, opening))
                end = _element_end(text, node.element.tag, s, e)
                edits.append((end, end, "</transform>"))
    except _Unpatchable:
        return None
    for s, e, new in sorted(edits, key=lambda x: (x[0], x[1]), reverse=True):
        text = text[:s] + new + text[e:]
    return text.encode(encoding)


def _start_tag(text: str, starts: list[int], node: Node) -> tuple[int, int]:
    """(start, end) offsets of ``node``'s start tag, searched from its source line."""
    line = node.element.sourceline or 1
    if line - 1 >= len(starts):
        raise _Unpatchable
    pattern = re.compile(rf"<{re.escape(node.element.tag)}((?:{_ATTR})*)\s*/?>")
    for m in pattern.finditer(text, starts[line - 1]):
        ids = re.search(r"""\sid\s*=\s*(?:"([^"]*)"|'([^']*)')""", m.group(1))
        if ids and (ids.group(1) if ids.group(1) is not None else ids.group(2)) == node.id:
            return m.start(), m.end()
        break  # the first such tag from its line must be it
    raise _Unpatchable


def _set_attributes(tag: str, values: dict[str, float]) -> str:
    """A start tag's text with each attribute of ``values`` set (replaced in place, or appended)."""
    for name, value in values.items():
        pattern = re.compile(rf"""(\s{re.escape(name)}\s*=\s*)(?:"[^"]*"|'[^']*')""")
        if pattern.search(tag):
            tag = pattern.sub(lambda m, v=value: m.group(1) + f'"{v!r}"', tag, count=1)
        else:
            cut = len(tag) - (2 if tag.endswith("/>") else 1)
            while cut > 0 and tag[cut - 1].isspace():
                cut -= 1
            tag = tag[:cut] + f' {name}="{value!r}"' + tag[cut:]
    return tag


def _element_end(text: str, tag: str, start: int, tag_end: int) -> int:
    """Offset just past the element whose start tag is text[start:tag_end]."""
    if text[start:tag_end].endswith("/>"):
        return tag_end
    depth = 1
    token = re.compile(rf"<!--.*?-->|<{re.escape(tag)}(?:{_ATTR})*\s*(/?)>|</{re.escape(tag)}\s*>", re.S)
    for m in token.finditer(text, tag_end):
        s = m.group(0)
        if s.startswith("<!--") or (m.group(1) == "/"):
            continue
        depth += -1 if s.startswith("</") else 1
        if depth == 0:
            return m.end()
    raise _Unpatchable
