"""rc-calibrate: the calibration panel (viser) and the automatic calibration of RGBD camera poses.

Pure cores (no Zenoh, no viser): ``mounts`` (which InnerModel node a camera's pose is edited on, and
the pose math), ``floor`` (RANSAC floor fit, levelling), ``icp`` (planar point-to-plane ICP),
``auto`` (the automatic steps over several cameras), ``preview`` (each camera's cloud and the scan,
projected exactly as laserrgbd projects them). Shells: ``frames`` (offline files or the live bus),
``panel`` (the viser page), ``cli`` (the command).
"""
