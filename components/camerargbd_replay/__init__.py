"""camerargbd-replay: a CameraRGBDSimple component replaying recorded depth frames.

Its public face (``components/lib/face.py``, imported on first use): the worker class, for lockstep runs. Tools and
other parts' tests import it from this package, never from its modules
(``tests/packaging/test_component_faces.py``).
"""

from rclaser.components.lib.face import lazy_face

_FACE = {"CameraRGBDReplay": "worker"}
__all__ = sorted(_FACE)
__getattr__, __dir__ = lazy_face(__name__, _FACE)
