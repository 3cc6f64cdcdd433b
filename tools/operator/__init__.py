"""What an operator runs beside a robot: rc-status (what is alive), rc-teleop (drive), rc-estop (stop the bases)."""
