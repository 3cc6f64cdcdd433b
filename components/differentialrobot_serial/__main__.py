"""``python -m rclaser.components.differentialrobot_serial CONF``."""

import sys

from .worker import main

sys.exit(main())
