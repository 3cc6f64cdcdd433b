"""``python -m rclaser.components.sim_viewer CONF``."""

import sys

from .worker import main

sys.exit(main())
