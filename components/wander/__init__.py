"""wander: a scripted reactive wander that drives a DifferentialRobot from a Laser scan.

Its public face (``components/lib/face.py``, imported on first use): its pure core (a scan into clearances,
clearances into a command), for the runtime and lockstep tests. Tools and other parts' tests import these from this
package, never from its modules (``tests/packaging/test_component_faces.py``).
"""

from rclaser.components.lib.face import lazy_face

_FACE = {
    "WanderCore": "core",
    "clearance": "core",
    "wander_command": "core",
}
__all__ = sorted(_FACE)
__getattr__, __dir__ = lazy_face(__name__, _FACE)
