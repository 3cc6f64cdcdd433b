"""``python -m rclaser.components.camerargbd_depthai CONF``."""

import sys

from .worker import main

sys.exit(main())
