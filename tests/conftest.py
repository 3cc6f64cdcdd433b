"""pytest configuration: the helpers live in ``helpers.py`` (``from helpers import ...``).

The test run's state folder is its own (``XDG_STATE_HOME``, inherited by every component a test
starts): a base's latched emergency stop, rc-deploy's logs and state files never touch the user's."""

import os
import tempfile

os.environ["XDG_STATE_HOME"] = tempfile.mkdtemp(prefix="rclaser-test-state-")
