"""The shared library layer: pure cores the components have in common (no Zenoh, no console script).

- ``camera``: the pinhole camera model and back-projection (every camera, real or simulated)
- ``pose``: planar poses of a base in the InnerModel ground plane (x, z mm; alpha rad)
- ``odometry``: a history of base poses by time, interpolated
- ``scan``: beam angles and scan helpers
- ``jit``: the compiled-kernel decorator (numba, disk-cached)
- ``depthfiles``: depth and colour image files and their intrinsics JSON, read and checked
- ``servants``: the Laser and CameraRGBDSimple servants every driver and fuser shares
- ``world``: simulator worlds (model, YAML, BARN), the depth caster, the top-down picture
- ``groundtruth``: simulated sensors following the simulator's ground truth
- ``robot``: the small robot interface a navigation core is written against (MRPT style)
- ``scene3d``: drawing worlds, robots, clouds and scans in a viser scene
"""
