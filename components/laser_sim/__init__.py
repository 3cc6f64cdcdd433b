"""laser_sim."""
