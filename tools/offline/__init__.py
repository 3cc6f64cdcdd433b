"""Offline processing of recorded files: laserrgbd-fuse (laserrgbd's fusion on depth PNGs, no bus)."""
