"""The optional extras: which third-party packages only some parts need, and the one line a part says when its
extra is missing (``pip install rclaser`` is the core: every component runs on it but these parts).

``EXTRAS`` and ``NEEDS`` are the single table of it: pyproject.toml's ``[project.optional-dependencies]`` name the
same distributions (tests/packaging/test_extras.py checks it, and that every other part imports and runs with each
extra's modules unimportable). A part is a console script, or a console script and the subcommand that needs the
extra (``rc-deploy certs``); its entry point calls ``require_or_exit(part)`` before it imports the extra's modules,
which are imported where they are used, never at a module's top.
"""

from __future__ import annotations

import importlib
import sys

#: extra -> {distribution (as pyproject.toml names it): the top-level module it installs}
EXTRAS: dict[str, dict[str, str]] = {
    "oakd": {"depthai": "depthai"},
    "serial": {"pyserial": "serial"},
    "viewer": {"viser": "viser"},
    "calibration": {"viser": "viser"},
    "recording": {"mcap": "mcap", "foxglove-sdk": "foxglove"},
    "secure": {"cryptography": "cryptography"},
}

#: part (a console script, or one and its subcommand) -> the extra it needs; every other part needs the core only
NEEDS: dict[str, str] = {
    "camerargbd-depthai": "oakd",  # a real device and --list (DeviceId = fake needs none)
    "differentialrobot-serial": "serial",
    "sim-viewer": "viewer",
    "rc-docs-pictures": "viewer",  # it runs sim-viewer (and needs the dev extra's playwright)
    "rc-calibrate": "calibration",  # the panel (--auto needs none)
    "rc-bench calibrate": "calibration",
    "rc-record": "recording",
    "rc-play": "recording",
    "rc-import-rgbd": "recording",
    "rc-bench record": "recording",
    "rc-deploy certs": "secure",
}


class MissingExtra(ImportError):
    """A module of the extra a part needs cannot be imported; ``str()`` is the one line that says what to
    install."""


def missing_module(extra: str) -> str | None:
    """The first module of ``extra`` that cannot be imported, or None when all import."""
    for module in EXTRAS[extra].values():
        try:
            importlib.import_module(module)
        except ImportError:
            return module
    return None


def require(part: str) -> None:
    """Import the modules of the extra ``part`` needs (``NEEDS``); MissingExtra naming the part, the extra, the pip
    command and the missing module."""
    extra = NEEDS[part]
    module = missing_module(extra)
    if module is not None:
        raise MissingExtra(f"{part} needs the '{extra}' extra: pip install 'rclaser[{extra}]' "
                           f"(missing module {module})", name=module)


def require_or_exit(part: str) -> None:
    """``require(part)`` for an entry point: when the extra is missing, its one line on stderr and exit status 2
    (SystemExit), not a traceback."""
    try:
        require(part)
    except MissingExtra as exc:
        print(exc, file=sys.stderr)
        raise SystemExit(2) from None
