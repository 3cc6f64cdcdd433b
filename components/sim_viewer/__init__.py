"""sim_viewer."""
