"""jointmotor_sim."""
