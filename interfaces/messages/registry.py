"""The registry of wire messages: ``@message(module, version=N)`` names a dataclass ``<Module>/<Type>`` on the
wire (the Zenoh attachment ``<Module>/<Type>@<N>``); the codec derives its CDR layout from its field annotations."""

from __future__ import annotations

import numpy as np

#: wire name -> message class, filled by @message.
REGISTRY: dict[str, type] = {}


def message(module: str, *, version: int = 1):  # noqa: ANN201 - class decorator
    """Register a dataclass as the wire message ``<module>/<ClassName>`` at ``version``."""

    def register(cls: type) -> type:
        cls.WIRE_NAME = f"{module}/{cls.__name__}"
        cls.WIRE_VERSION = version
        if cls.WIRE_NAME in REGISTRY:
            raise TypeError(f"message {cls.WIRE_NAME} declared twice")
        REGISTRY[cls.WIRE_NAME] = cls
        return cls

    return register


def f32(n: int = 0) -> np.ndarray:
    """A (n,) float32 zero column (a field's default)."""
    return np.zeros(n, np.float32)


def u8(n: int = 0) -> np.ndarray:
    """A (n,) uint8 zero column (a field's default)."""
    return np.zeros(n, np.uint8)
