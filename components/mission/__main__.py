"""``python -m rclaser.components.mission CONF``."""

import sys

from .worker import main

sys.exit(main())
