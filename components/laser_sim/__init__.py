"""laser-sim: a simulated 2D laser (an InnerModel ``laser`` node) as a Laser component.

Its public face (``components/lib/face.py``, imported on first use): the worker class, for lockstep runs that add a
laser (rc-experiment --sensor laser). Tools and other parts' tests import it from this package, never from its
modules (``tests/packaging/test_component_faces.py``).
"""

from rclaser.components.lib.face import lazy_face

_FACE = {"LaserSim": "worker"}
__all__ = sorted(_FACE)
__getattr__, __dir__ = lazy_face(__name__, _FACE)
