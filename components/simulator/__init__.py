"""The simulator: worlds, a simulated differential base, simulated RGBD cameras (groundwork)."""
