"""The optional extras, offline (no pip): pyproject.toml's extras are the table of components/lib/extras.py; with an
extra's modules unimportable every console script's module still imports (those that need the extra too: they
must reach their entry point to say so), and each part that needs the extra exits 2 with the one line naming it."""

from __future__ import annotations

import importlib.metadata
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from rclaser.components.lib.extras import EXTRAS, NEEDS, require

REPO = Path(__file__).resolve().parents[2]
PROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
SCRIPTS = PROJECT["scripts"]
OPTIONAL = PROJECT["optional-dependencies"]
#: the extras that are not a part's: every one of them, and the tests' packages
NOT_A_PART = {"all", "dev"}

#: how each part that needs an extra is started here: it says so before it reads its arguments' files or touches
#: the bus (the files named need not exist), except camerargbd-depthai's real device, found by its .conf's check
PROBES = {
    "camerargbd-depthai": [["--list"], ["deploy/gualzru/conf/cam-front.conf",
                                        "--set", "InnerModelPath=deploy/gualzru/innermodel.xml"]],
    "differentialrobot-serial": [["--help"]],
    "sim-viewer": [["--help"]],
    "rc-docs-pictures": [["--help"]],
    "rc-calibrate": [["absent.conf"]],
    "rc-bench calibrate": [["calibrate"]],
    "rc-record": [["--help"]],
    "rc-play": [["--help"]],
    "rc-import-rgbd": [["--help"]],
    "rc-bench record": [["record"]],
    "rc-deploy certs": [["certs", "absent.yaml"]],
}

#: run first in each subprocess: a finder that makes the named top-level modules unimportable, as if their
#: distributions were not installed
BLOCKER = """
import importlib.abc, sys
BLOCKED = {blocked!r}
class Blocked(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in BLOCKED:
            raise ModuleNotFoundError(f"No module named {{name!r}} (blocked)", name=name)
        return None
assert not BLOCKED & set(sys.modules), "imported before the finder"
sys.meta_path.insert(0, Blocked())
"""


def name_of(requirement: str) -> str:
    """The distribution a requirement names, normalised (PEP 503)."""
    return re.sub(r"[-_.]+", "-", re.match(r"[A-Za-z0-9._-]+", requirement).group(0)).lower()


def run_blocked(extra: str, code: str) -> subprocess.CompletedProcess:
    blocked = set(EXTRAS[extra].values())
    return subprocess.run([sys.executable, "-c", BLOCKER.format(blocked=blocked) + code], cwd=REPO,
                          capture_output=True, text=True, timeout=180)


def test_pyproject_extras_are_the_table():
    assert set(OPTIONAL) == set(EXTRAS) | NOT_A_PART
    for extra, distributions in EXTRAS.items():
        assert {name_of(r) for r in OPTIONAL[extra]} == set(distributions), extra
    everything = re.fullmatch(r"rclaser\[([a-z0-9,]+)\]", OPTIONAL["all"][0])
    assert len(OPTIONAL["all"]) == 1 and everything, OPTIONAL["all"]
    assert set(everything.group(1).split(",")) == set(EXTRAS)
    core = {name_of(r) for r in PROJECT["dependencies"]}
    for extra, distributions in EXTRAS.items():
        assert not core & set(distributions), f"{extra}: also in the core dependencies"
    assert set(NEEDS.values()) == set(EXTRAS), "an extra no part needs, or a part needing an unknown one"
    assert {part.split()[0] for part in NEEDS} <= set(SCRIPTS)
    assert set(PROBES) == set(NEEDS)


@pytest.mark.slow  # imports every extra's modules: over half a second
def test_each_module_is_its_distributions_and_every_part_has_its_extra_here():
    provided = importlib.metadata.packages_distributions()
    for extra, distributions in EXTRAS.items():
        for distribution, module in distributions.items():
            assert distribution in {name_of(d) for d in provided.get(module, [])}, (extra, module)
    for part in NEEDS:  # the tests' environment installs every extra (deploy/env.sh: .[all,dev])
        require(part)


@pytest.mark.slow
@pytest.mark.parametrize("extra", sorted(EXTRAS))
def test_every_console_script_imports_without_the_extra(extra):
    modules = sorted({target.split(":")[0] for target in SCRIPTS.values()})
    code = (f"import importlib\nfor name in {modules!r}:\n    importlib.import_module(name)\n"
            f"print(sorted(set(sys.modules) & BLOCKED))")
    done = run_blocked(extra, code)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.strip() == "[]"


@pytest.mark.slow
@pytest.mark.parametrize("part", sorted(NEEDS))
def test_a_part_without_its_extra_says_so_in_one_line(part):
    extra = NEEDS[part]
    script = part.split()[0]
    module, func = SCRIPTS[script].split(":")
    line = f"needs the '{extra}' extra: pip install 'rclaser[{extra}]' (missing module "
    for argv in PROBES[part]:
        code = (f"import importlib\nsys.argv = {[script, *argv]!r}\n"
                f"sys.exit(getattr(importlib.import_module({module!r}), {func!r})())")
        done = run_blocked(extra, code)
        assert done.returncode == 2, (argv, done.stdout, done.stderr[-3000:])
        assert "Traceback" not in done.stderr, done.stderr[-3000:]
        lines = [x for x in done.stderr.splitlines() if line in x]
        assert len(lines) == 1 and f"{part} {line}" in lines[0], (argv, done.stderr[-3000:])
