"""laserrgbd: the fused virtual laser from RGBD cameras (the paper's core)."""
