"""The wire-format section of interfaces/README.md is the one the code prints; the README names what it must."""

from __future__ import annotations

from pathlib import Path

from rclaser.tools.wire_doc import wire_markdown

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
WIRE = (ROOT / "interfaces" / "README.md").read_text()


def test_readme_wire_format_matches_the_code():
    begin, end = "<!-- wire-doc:begin -->\n", "<!-- wire-doc:end -->"
    section = WIRE[WIRE.index(begin) + len(begin): WIRE.index(end)]
    assert section == wire_markdown(), "run `rc-wire-doc --update interfaces/README.md`"


def test_readme_names_the_two_commands_and_every_console_script():
    import tomllib

    assert "bash deploy/main" in README and "bash deploy/test" in README
    scripts = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"]
    for name in scripts["scripts"]:
        assert name in README, name
