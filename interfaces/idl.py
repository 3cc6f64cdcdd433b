"""Each wire message's CDR layout as OMG IDL text: the schema of a recorded channel (MCAP ``omgidl``),
from the same field table as ``rc-wire-doc`` and the codec (``codec._fields``).

A message ``RoboCompLaser/TLaserData`` is ``module RoboCompLaser { struct TLaserData { ... }; };`` with
the structs it nests defined before it; its schema name is ``RoboCompLaser::TLaserData``.
"""

from __future__ import annotations

from . import codec
from .fields import IDL_NAMES


def type_name(cls: type) -> str:
    """``Module::Type`` of a message class (IDL's scoped name)."""
    return cls.WIRE_NAME.replace("/", "::")


def field_type(field: codec._Field) -> str:
    """The IDL type of one field: a nested struct's scoped name, ``sequence<T>`` or a primitive."""
    if field.nested is not None:
        return type_name(field.nested)
    if field.idl.endswith("[]"):
        return f"sequence<{IDL_NAMES[field.idl[:-2]]}>"
    return IDL_NAMES[field.idl]


def _structs(cls: type, seen: list[type]) -> None:
    for f in codec._fields(cls):
        if f.nested is not None and f.nested not in seen:
            _structs(f.nested, seen)
    if cls not in seen:
        seen.append(cls)


def idl_text(cls: type) -> str:
    """The OMG IDL of ``cls`` and of every struct it nests (dependencies first)."""
    order: list[type] = []
    _structs(cls, order)
    blocks = []
    for c in order:
        module, name = c.WIRE_NAME.split("/")
        members = "".join(f"    {field_type(f)} {f.name};\n" for f in codec._fields(c))
        blocks.append(f"module {module} {{\n  struct {name} {{\n{members}  }};\n}};\n")
    return "\n".join(blocks)
