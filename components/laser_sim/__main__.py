"""``python -m rclaser.components.laser_sim CONF``."""

import sys

from .worker import main

sys.exit(main())
