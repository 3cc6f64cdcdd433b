"""Recordings in MCAP: rc-record (the bus into a file), rc-play (back onto the bus), rc-import-rgbd (depth PNGs)."""
