"""rc-estop: the software emergency stop of a robot's bases (the simulator, differentialrobot-serial).

    rc-estop [--robot NAME] [--connect EP] [--reason TEXT]     engage
    rc-estop --release [--robot NAME] [--connect EP]          release

Latched by each base until released; a release resumes nothing. Not a replacement for a hardware
emergency stop: it needs the bus. Exit status: 0 when at least one base confirmed, 1 when none did (no
base found, or none answered), 2 no Zenoh session. The manual: deploy/README.md, "Operating the robot".
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

from rclaser.components.runtime import ProxyUnavailable, RemoteError
from rclaser.components.runtime.proxies import EmergencyStopPrx
from rclaser.components.runtime.session import SessionError
from rclaser.interfaces import codec, keys
from rclaser.interfaces import messages as m
from rclaser.interfaces.idsl import EMERGENCY_STOP, ESTOP_COMPONENT

from ..bus import add_session_args, discover, open_tool_session, remote


def main(argv: Sequence[str] | None = None) -> int:
    """Engage (or --release) the emergency stop of every base on the bus."""
    parser = argparse.ArgumentParser(prog="rc-estop", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--release", action="store_true", help="release it instead")
    parser.add_argument("--reason", default="", help="why (logged by every base)")
    parser.add_argument("--wait", type=float, default=0.5, help="seconds to let discovery settle (0.5)")
    parser.add_argument("--timeout", type=float, default=3.0,
                        help="with no base found after --wait, seconds more to look for one (3)")
    add_session_args(parser)
    args = parser.parse_args(argv)
    engaged = not args.release
    msg = m.TEmergencyStop(engaged=engaged, reason=args.reason or ("rc-estop" if engaged else "rc-estop --release"))
    try:
        session = open_tool_session(args)
    except SessionError as exc:
        print(f"rc-estop: {exc}", file=sys.stderr)
        return 2
    confirmed, failed = [], []
    with session:
        payload, attachment = codec.encode(msg, sender="rc-estop")
        key = keys.member_key(ESTOP_COMPONENT, EMERGENCY_STOP.name, "pushEmergencyStop")
        for _ in range(3):  # the stream first: every base obeys it, whatever its name
            session.put(key, payload, attachment=attachment)
            time.sleep(0.05)
        time.sleep(args.wait)
        give_up = time.monotonic() + max(args.timeout, 0.0)
        while True:  # a loaded machine or a slow link discovers late: look again before saying nobody heard
            bases = sorted({p.component for p in discover(session) if p.interface == EMERGENCY_STOP.name})
            if bases or time.monotonic() >= give_up:
                break
            time.sleep(0.2)
        for base in bases:
            try:
                remote(session, EmergencyStopPrx, base, timeout_s=1.0, sender="rc-estop").setEmergencyStop(
                    engaged, msg.reason)
                confirmed.append(base)
            except (ProxyUnavailable, RemoteError) as exc:
                failed.append(f"{base} ({exc})")
    what = "ENGAGED" if engaged else "released"
    if confirmed:
        print(f"rc-estop: emergency stop {what} on {', '.join(confirmed)}")
    if failed:
        print(f"rc-estop: no confirmation from {', '.join(failed)}", file=sys.stderr)
    if not confirmed:
        print(f"rc-estop: no base confirmed (bases found: {', '.join(bases) or 'none'}; robot "
              f"{args.robot or '(no namespace)'}): the stream was published, but nothing says it was heard",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
