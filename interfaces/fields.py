"""Field types of the wire messages: a Python type annotated with its CDR/IDL type.

A message dataclass field annotated ``Float32 = Annotated[float, "float32"]`` travels as
an IDL ``float``; array types (``"float32[]"``, ``"uint8[]"``) travel as CDR sequences
and are numpy arrays in Python, decoded with ``numpy.frombuffer``.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np

Bool = Annotated[bool, "bool"]
UInt8 = Annotated[int, "uint8"]
Int32 = Annotated[int, "int32"]
UInt32 = Annotated[int, "uint32"]
Int64 = Annotated[int, "int64"]
UInt64 = Annotated[int, "uint64"]
Float32 = Annotated[float, "float32"]
Float64 = Annotated[float, "float64"]
String = Annotated[str, "string"]

UInt8Array = Annotated[np.ndarray, "uint8[]"]
UInt16Array = Annotated[np.ndarray, "uint16[]"]
Float32Array = Annotated[np.ndarray, "float32[]"]
Float64Array = Annotated[np.ndarray, "float64[]"]
UInt64Array = Annotated[np.ndarray, "uint64[]"]
StringList = Annotated[list, "string[]"]
BoolArray = Annotated[np.ndarray, "bool[]"]

#: numpy dtype of each primitive array element type (little-endian, as CDR-LE).
ARRAY_DTYPES: dict[str, np.dtype] = {
    "uint8": np.dtype("u1"),
    "uint16": np.dtype("<u2"),
    "float32": np.dtype("<f4"),
    "float64": np.dtype("<f8"),
    "uint64": np.dtype("<u8"),
    "bool": np.dtype("bool"),
}

#: IDL spelling of each primitive, for the README's type listing.
IDL_NAMES: dict[str, str] = {
    "bool": "boolean",
    "uint8": "octet",
    "uint16": "unsigned short",
    "int32": "long",
    "uint32": "unsigned long",
    "int64": "long long",
    "uint64": "unsigned long long",
    "float32": "float",
    "float64": "double",
    "string": "string",
}
