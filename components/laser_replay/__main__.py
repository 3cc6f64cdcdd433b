"""``python -m rclaser.components.laser_replay CONF``."""

import sys

from .worker import main

sys.exit(main())
