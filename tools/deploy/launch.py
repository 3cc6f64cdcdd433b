"""rc-launch: start the components of a one-host deployment file as processes, show their state, stop them.

    rc-launch deploy/sim/robot.yaml [--seconds N] [--router tcp/127.0.0.1:PORT]

The same as ``rc-deploy up FILE --console`` (see ``rc-deploy up --help``). Ctrl-C (or SIGTERM, or
--seconds) stops the components in reverse start order. Exit status: 0 if every component stopped
cleanly, 1 if one failed, 2 for a bad file or a router that cannot listen (its address already in use:
another robot running?). The manual: tools/README.md, "rc-launch"; the file format: deploy/README.md.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from .cli import main as deploy_main


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point: ``rc-deploy up FILE --console``."""
    args = list(sys.argv[1:] if argv is None else argv)
    if any(a in ("-h", "--help") for a in args):
        print(__doc__)
        return 0
    return deploy_main(["up", *args, "--console"], prog="rc-launch")


if __name__ == "__main__":
    sys.exit(main())
