"""laser-replay: a Laser component that replays a recorded 2D laser log."""
