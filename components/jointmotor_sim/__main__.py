"""``python -m rclaser.components.jointmotor_sim CONF``."""

import sys

from .worker import main

sys.exit(main())
