"""``python -m rclaser.components.navigator CONF``."""

import sys

from .worker import main

sys.exit(main())
