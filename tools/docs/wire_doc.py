"""rc-wire-doc: print the wire format (keys, interfaces, message layouts) as Markdown.

interfaces/README.md's wire-format section is this output (``rc-wire-doc --update interfaces/README.md``);
tests/tools/docs/test_docs.py keeps them equal.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from rclaser.interfaces import codec
from rclaser.interfaces.idl import field_type
from rclaser.interfaces.idsl import INTERFACES
from rclaser.interfaces.messages import ALL_MESSAGES


def _idl(field: codec._Field) -> str:
    """A field's IDL type as the README shows it (nested structs by their bare name)."""
    return field.nested.__name__ if field.nested is not None else field_type(field)


def wire_markdown() -> str:
    """The Markdown text of the interfaces and messages."""
    out = ["| interface | member | kind | request | reply / payload |", "|---|---|---|---|---|"]
    for iface in INTERFACES.values():
        for meth in iface.methods:
            out.append(f"| {iface.name} | `{meth.name}` | queryable | {meth.request.__name__} "
                       f"| {meth.response.__name__} |")
        for stream, cls in iface.streams:
            out.append(f"| {iface.name} | `{stream}` | publisher | | {cls.__name__} |")
    out.append("")
    out.append("Messages (CDR, little-endian, fields in this order; attachment `<Module>/<Type>@<version>`, a "
               "request's followed by a space and its sender's name, by which a base arbitrates its commanders):")
    out.append("")
    for cls in ALL_MESSAGES:
        fields = "; ".join(f"{_idl(f)} {f.name}" for f in codec._fields(cls))
        out.append(f"- `{cls.WIRE_NAME}@{cls.WIRE_VERSION}`: `struct {cls.__name__} {{ {fields}; }}`"
                   if fields else f"- `{cls.WIRE_NAME}@{cls.WIRE_VERSION}`: `struct {cls.__name__} {{ }}` (empty)")
    return "\n".join(out) + "\n"


BEGIN, END = "<!-- wire-doc:begin -->\n", "<!-- wire-doc:end -->"


def main(argv: Sequence[str] | None = None) -> int:
    """Print the Markdown, or with ``--update interfaces/README.md`` rewrite that file's section."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["--update"] and len(argv) == 2:
        path = Path(argv[1])
        text = path.read_text()
        a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
        path.write_text(text[:a] + wire_markdown() + text[b:])
        return 0
    if argv:
        print("usage: rc-wire-doc [--update interfaces/README.md]", file=sys.stderr)
        return 2
    sys.stdout.write(wire_markdown())
    return 0


if __name__ == "__main__":
    sys.exit(main())
