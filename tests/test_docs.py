"""The README's wire-format section is the one the code prints."""

from __future__ import annotations

from pathlib import Path

from rclaser.tools.wire_doc import wire_markdown

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def test_readme_wire_format_matches_the_code():
    begin, end = "<!-- wire-doc:begin -->\n", "<!-- wire-doc:end -->"
    section = README[README.index(begin) + len(begin): README.index(end)]
    assert section == wire_markdown(), "run `rc-wire-doc` and paste its output into the README"


def test_readme_names_the_two_commands_and_every_console_script():
    import tomllib

    assert "bash deploy/main" in README and "bash deploy/test" in README
    scripts = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"]
    for name in scripts["scripts"]:
        assert name in README, name
