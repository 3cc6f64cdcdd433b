"""The wire-format section of interfaces/README.md is the one the code prints; the README names what it must."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path
from urllib.parse import unquote

from rclaser.tools.docs.wire_doc import wire_markdown

ROOT = Path(__file__).resolve().parents[3]
README = (ROOT / "README.md").read_text()
WIRE = (ROOT / "interfaces" / "README.md").read_text()


def test_readme_wire_format_matches_the_code():
    begin, end = "<!-- wire-doc:begin -->\n", "<!-- wire-doc:end -->"
    section = WIRE[WIRE.index(begin) + len(begin): WIRE.index(end)]
    assert section == wire_markdown(), "run `rc-wire-doc --update interfaces/README.md`"


def test_readme_names_the_two_commands_and_every_console_script():
    import tomllib

    assert "bash deploy/main" in README and "bash deploy/test" in README
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    for name in scripts["scripts"]:
        assert name in README, name


# ---------------------------------------------------------------- relative links in the Markdown files

_FENCE = re.compile(r"^ {0,3}(```|~~~).*?^ {0,3}\1[^\n]*$", re.S | re.M)
_CODE = re.compile(r"(`+)(?:(?!\1).)+?\1", re.S)
_LINK = re.compile(r"\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*<?([^()\s<>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_HEADING = re.compile(r"^ {0,3}#{1,6}[ \t]+(.+?)[ \t#]*$", re.M)
#: (file, link) broken today in files being changed elsewhere; delete an entry once its link is fixed
KNOWN_BROKEN = {
}


def _markdown_files() -> list[Path]:
    """The tracked .md files (every .md outside .venv when git cannot say)."""
    try:
        out = subprocess.run(["git", "ls-files", "-z", "*.md"], cwd=ROOT, capture_output=True, check=True).stdout
        names = [n for n in out.decode().split("\0") if n]
    except (OSError, subprocess.CalledProcessError):
        names = []
    if not names:
        names = [str(p.relative_to(ROOT)) for p in ROOT.rglob("*.md") if ".venv" not in p.parts]
    return [ROOT / n for n in sorted(names) if (ROOT / n).is_file()]


def _prose(text: str) -> str:
    """The text without fenced code blocks and code spans (links are not links there)."""
    return _CODE.sub("", _FENCE.sub("", text))


def github_slug(heading: str) -> str:
    """A heading's anchor as GitHub makes it: the rendered text lower-cased, punctuation dropped (but
    '-' and '_'), each space a '-'."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)       # a link's text stays
    text = re.sub(r"<[^>]+>", "", text).replace("\\", "").lower()
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    """The heading anchors of a Markdown file, duplicates numbered as GitHub numbers them."""
    seen: dict[str, int] = {}
    out = set()
    for match in _HEADING.finditer(_FENCE.sub("", path.read_text())):
        slug = github_slug(match.group(1))
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def test_github_slug():
    assert github_slug("The safety rule (`safety.py`, every command)") == "the-safety-rule-safetypy-every-command"
    assert github_slug("Engine: the project's own caster, by measurement") == \
        "engine-the-projects-own-caster-by-measurement"
    assert github_slug("VFH\\* (`vfhstar.py`)") == "vfh-vfhstarpy"
    assert github_slug("Offline: laserrgbd-fuse") == "offline-laserrgbd-fuse"
    assert github_slug("a — b") == "a--b"


def test_every_relative_link_in_the_markdown_files_resolves():
    """Every relative link of every tracked .md file names an existing file or folder, and an anchor
    (``#x``, in this file or in another .md) a heading whose GitHub anchor is ``x``."""
    files = _markdown_files()
    assert files
    broken = []
    for md in files:
        for match in _LINK.finditer(_prose(md.read_text())):
            target = match.group(1)
            if re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", target) or target.startswith("/"):
                continue                                            # a URL (https:, mailto:) or absolute
            path_part, _, anchor = target.partition("#")
            dest = (md.parent / unquote(path_part)).resolve() if path_part else md
            where = f"{md.relative_to(ROOT)}: ({target})"
            if (str(md.relative_to(ROOT)), target) in KNOWN_BROKEN:
                continue
            if not dest.exists():
                broken.append(f"{where}: no such file")
            elif anchor and dest.suffix == ".md" and unquote(anchor) not in _anchors(dest):
                broken.append(f"{where}: no heading with the anchor #{anchor}")
    assert not broken, "broken links:\n" + "\n".join(broken)


def test_the_readme_draws_the_system_from_the_deployment_files():
    """The README's picture of the processes is rc-architecture's of deploy/sim/robot.yaml and
    deploy/gualzru/robot.yaml, and it shows the data flow camera -> laserrgbd -> navigator -> base, and the two
    laptops."""
    from rclaser.components.runtime.deployment import load_deployment
    from rclaser.tools.docs import architecture

    assert architecture.main(["--check", str(ROOT / "README.md")]) == 0, "run rc-architecture --write README.md"
    edges = {(a, b): label for a, b, label in architecture.edges_of(load_deployment(ROOT / "deploy/sim/robot.yaml"))}
    assert edges[("camera-front", "laserrgbd")] == "RGBD"
    assert edges[("laserrgbd", "navigator")] == "Laser"
    assert edges[("navigator", "simulator")] == "DifferentialRobot"
    assert edges[("simulator", "laserrgbd")] == "odometry"
    text = architecture.render([ROOT / "deploy/gualzru/robot.yaml"])
    assert "subgraph gualzru_laptop1" in text and "subgraph gualzru_laptop2" in text
    assert "gualzru_laserrgbd_1 -->|Laser| gualzru_laserrgbd" in text  # hierarchical fusion: scans cross the link
