"""camerargbd-depthai: a CameraRGBDSimple driver for Luxonis OAK-D cameras (depthai v3)."""
