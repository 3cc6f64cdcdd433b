"""rc-coverage: what a sensor layout sees around the robot, from its InnerModel (figures and a picture)."""
