"""rc-experiment: the whole simulated robot in lockstep towards random goals, and BARN's benchmark on it."""
