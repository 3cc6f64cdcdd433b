"""``python -m rclaser.components.laserrgbd CONF``."""

import sys

from .worker import main

sys.exit(main())
