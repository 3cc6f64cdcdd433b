"""``python -m rclaser.components.camerargbd_sim CONF``."""

import sys

from .worker import main

sys.exit(main())
