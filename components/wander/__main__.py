"""``python -m rclaser.components.wander CONF``."""

import sys

from .worker import main

sys.exit(main())
