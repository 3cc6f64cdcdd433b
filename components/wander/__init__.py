"""wander."""
