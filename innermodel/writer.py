"""Write a loaded model back to XML, changing only the updated numeric attributes.

The lxml tree of the main file is kept from loading, so comments, element
order, attribute order and untouched attribute text survive.  Updated values
are written with ``repr(float)``.  A revolute joint's current angle is
written to its ``home`` attribute (the attribute this reader initialises the
angle from), a prismatic joint's position to ``position``.

lxml re-serialises start tags, so spacing *between* attributes and before
``/>`` is normalised and a literal ``>`` in text becomes ``&gt;`` (same XML
content); attribute values themselves are written back unchanged.

``<include>`` elements are written back unchanged (their ``path`` text too,
so save next to the original file or keep the included files reachable).
Saving refuses, with ``InnerModelError``, when a node that came from an
included file has been updated: its new values could not be stored without
editing the included file or silently moving them into the main file.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from .errors import InnerModelError
from .nodes import Node
from .reader import Document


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
    """Write ``document`` to ``path`` with the updated values of ``nodes``."""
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
    document.tree.write(str(path), encoding=encoding, xml_declaration=document.xml_declaration)
