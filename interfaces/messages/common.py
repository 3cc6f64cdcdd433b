"""RoboCompCommon: the header of every streamed message, and ``Empty`` (IDSL ``void``)."""

from __future__ import annotations

from dataclasses import dataclass

from ..fields import Int64, String, UInt32
from .registry import message


@message("RoboCompCommon")
@dataclass(kw_only=True)
class THeader:
    """Stamp of every streamed message.

    stampNs: capture time, ns since the Unix epoch, on the capturing host's clock.
    seq: per-stream sequence number, +1 per message (gaps = losses).
    nodeId: InnerModel node id of the sensor (frame of the data), '' if none.
    """

    stampNs: Int64 = 0
    seq: UInt32 = 0
    nodeId: String = ""


@message("RoboCompCommon")
@dataclass(kw_only=True)
class Empty:
    """No arguments / no result (IDSL ``void``)."""
