"""navigator: R-ORM and VFH* local navigation (RoboComp TrajectoryRobot2D)."""
