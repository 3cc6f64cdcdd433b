"""rclaser package."""
