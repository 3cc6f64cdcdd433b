"""camerargbd-replay: a CameraRGBDSimple component replaying recorded depth frames."""
