"""``python -m rclaser.components.camerargbd_replay CONF``."""

import sys

from .worker import main

sys.exit(main())
