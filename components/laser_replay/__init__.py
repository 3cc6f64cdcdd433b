"""laser-replay: a Laser component that replays a recorded 2D laser log.

Its public face (``components/lib/face.py``, imported on first use): the log's reader (MRPT ``.scans.jsonl``), for
the tests that fuse a recorded laser. Tools and other parts' tests import it from this package, never from its
modules (``tests/packaging/test_component_faces.py``).
"""

from rclaser.components.lib.face import lazy_face

_FACE = {"read_laser_log": "log"}
__all__ = sorted(_FACE)
__getattr__, __dir__ = lazy_face(__name__, _FACE)
