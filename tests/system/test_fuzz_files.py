"""Fuzzing every file the components and tools read: ``.conf`` files, InnerModel XML, world YAML.

Random text and mutations of the shipped files (every ``deploy/conf/*.conf`` checked against its component's
keys, the InnerModel files of ``../shared/data/innermodel`` and ``deploy/innermodel``, the shipped worlds) either
load or raise the loader's own error -- ``ConfigError``, ``InnerModelError``, ``WorldError`` -- whose message
names the file and, where the fault is on a line, that line; never another exception, and never a hang (each
load, and a world's goals and people, within DEADLINE_S). Then the tools on a few crafted bad files, as real
processes: exit status 2 and a one-line error naming the file and line, no traceback.

The examples are the same on every run (hypothesis derandomized, no example database), in CI too.
``RCLASER_FUZZ_EXAMPLES=N`` runs N examples per property instead (by hand, for a longer hunt), e.g.
``RCLASER_FUZZ_EXAMPLES=2000 .venv/bin/python -m pytest -q tests/test_fuzz_files.py``.
"""

from __future__ import annotations

import contextlib
import math
import os
import random
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from helpers import REPO, SHARED, shared
from innermodel import InnerModel, InnerModelError
from rclaser.components.lib.world import WorldError, check_world, load_world
from rclaser.components.lib.world.loader import WORLDS_DIR
from rclaser.components.runtime.component_conf import config_of
from rclaser.components.runtime.conf import ConfigError, load_conf, parse_conf_text
from rclaser.components.runtime.deployment import DeploymentError, load_deployment, worker_class

EXAMPLES = int(os.environ.get("RCLASER_FUZZ_EXAMPLES", "0"))
#: the longest one load (or a world's goals and people) may take, s
DEADLINE_S = 5.0
CONF_DIR = REPO / "deploy" / "conf"
#: each shipped .conf's component (a test keeps this complete)
CONF_COMMANDS = {
    "calibrate-laserrgbd": "laserrgbd", "camerargbd-replay-five-people": "camerargbd-replay",
    "camerargbd-replay-office": "camerargbd-replay", "laser-replay": "laser-replay", "laserrgbd": "laserrgbd",
    "overlap-laserrgbd": "laserrgbd", "sim-camera-front": "camerargbd-sim", "sim-camera-left": "camerargbd-sim",
    "sim-camera-right": "camerargbd-sim", "sim-laserrgbd": "laserrgbd", "sim-mission": "mission",
    "sim-navigator": "navigator", "sim-ros2-bridge": "ros2-bridge", "sim-simulator": "simulator",
    "sim-viewer": "sim-viewer", "sim-wander": "wander", "barn-navigator": "navigator",
}
INNERMODELS = sorted([*(SHARED / "data" / "innermodel").glob("*.xml"), *(REPO / "deploy" / "innermodel").glob("*.xml")])
WORLDS = sorted(WORLDS_DIR.glob("*.yaml"))
#: values that replace a number, a word or a list in a mutated file
BAD_VALUES = ("nan", "NaN", "inf", "-inf", "1e400", "-1e400", "-1", "0", "99999999999999999999", "1e308", "",
              "x", "true", "é", "1,2,3", "0x10", " ", "#", "=", "../no/such/file.xml", "\t")
ID = {"ids": lambda p: p.stem}


def fuzz(default: int):  # noqa: ANN201 - a hypothesis settings decorator
    """The settings of one property: ``default`` examples (RCLASER_FUZZ_EXAMPLES overrides), derandomized, no
    database, no deadline (DEADLINE_S bounds each load instead)."""
    return settings(max_examples=EXAMPLES or default, derandomize=True, database=None, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.function_scoped_fixture], print_blob=False)


@contextlib.contextmanager
def deadline(what: str, seconds: float = DEADLINE_S):
    """Fail (instead of hanging) when the block runs longer than ``seconds``."""

    def expired(_signum, _frame):
        raise TimeoutError(f"{what} took more than {seconds} s")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


#: what ends a line: in a .conf and XML '\n' (a '\r' before it is part of it), in YAML also '\r' alone, NEL, U+2028/9
LINE_ENDS = {"conf": re.compile("\n"), "xml": re.compile("\n"), "yaml": re.compile("\r\n|[\r\n\x85\u2028\u2029]")}


def assert_located(exc: Exception, path: str, text: str | None = None, *, kind: str = "conf") -> None:
    """``exc``'s message starts with ``path`` (``path:line:`` when it has a line, a line of the file)."""
    message = str(exc)
    assert message.startswith(path), message
    line = getattr(exc, "line", None)
    if line is not None:
        assert message.startswith(f"{path}:{line}"), message
        if text is not None:
            assert 1 <= line <= len(LINE_ENDS[kind].findall(text)) + 1, message


def mutate_lines(text: str, rng: random.Random) -> str:
    """``text`` with one line dropped, doubled, cut short or garbled, a value (after '=', or a word or number)
    replaced by a bad one, or a garbage line inserted."""
    lines = text.splitlines()
    i = rng.randrange(len(lines))
    kind = rng.choice(("drop", "double", "cut", "value", "value", "value", "word", "insert", "noeq"))
    if kind == "drop":
        del lines[i]
    elif kind == "double":
        lines.insert(i, lines[i])
    elif kind == "cut":
        lines[i] = lines[i][: rng.randint(0, len(lines[i]))]
    elif kind == "value" and "=" in lines[i]:
        lines[i] = lines[i].split("=", 1)[0] + "= " + rng.choice(BAD_VALUES)
    elif kind == "word":
        words = re.split(r"([\s=,\"<>/]+)", lines[i])
        j = rng.randrange(len(words))
        words[j] = rng.choice(BAD_VALUES)
        lines[i] = "".join(words)
    elif kind == "noeq":
        lines[i] = lines[i].replace("=", " ")
    else:
        lines.insert(i, rng.choice(("garbage", "= 3", "Key =", "a b = c", "\x00", "Ice.Warn = 1", "K\u00e9y = v")))
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- .conf


def test_every_shipped_conf_has_its_component():
    assert {p.stem for p in CONF_DIR.glob("*.conf")} == set(CONF_COMMANDS)


def check_conf(text: str, path: Path, command: str | None) -> None:
    """Parse ``text`` as the .conf at ``path`` and resolve it for ``command``: a Config or a ConfigError naming
    the file and, for a key of the file, that key's line."""
    conf = None
    with deadline(f"{path.name}"):
        try:
            conf = parse_conf_text(text, path=str(path))
            if command is not None:
                config_of(worker_class(command), conf)
        except ConfigError as exc:
            assert_located(exc, exc.path or str(path), text)
            entry = conf.entries.get(exc.key) if conf is not None and exc.key else None
            if entry is not None and exc.path == str(path):
                assert exc.line == entry.line, (str(exc), entry)


@pytest.mark.slow
@fuzz(150)
@given(st.text(max_size=200))
def test_random_conf_text(text):
    check_conf(text, CONF_DIR / "random.conf", None)


@fuzz(40)
@given(st.binary(max_size=120))
def test_conf_files_of_random_bytes(tmp_path, data):
    """Bytes that are not UTF-8 are a ConfigError with the line of the first bad byte."""
    path = tmp_path / "bytes.conf"
    path.write_bytes(data)
    try:
        load_conf(path)
    except ConfigError as exc:
        assert_located(exc, str(path), data.decode("latin-1"))


@pytest.mark.parametrize("conf", sorted(CONF_DIR.glob("*.conf")), **ID)
def test_mutated_shipped_confs(conf):
    command = CONF_COMMANDS[conf.stem]
    text = conf.read_text()
    check_conf(text, conf, command)  # the file as shipped resolves

    @fuzz(12)
    @given(st.randoms(use_true_random=False))
    def run(rng):
        for _ in range(3):
            check_conf(mutate_lines(text, rng), conf, command)

    run()


# ----------------------------------------------------------------------------- InnerModel XML


def load_model(path: Path, text: str | None = None) -> InnerModel | None:
    """Load ``path``: the model, or None for an InnerModelError naming the file (and a line of it)."""
    with deadline(f"InnerModel {path.name}"):
        try:
            im = InnerModel.load(path)
        except InnerModelError as exc:
            assert exc.path is not None, str(exc)
            assert_located(exc, exc.path, text if exc.path == str(path) else None, kind="xml")
            return None
    assert len(im) >= 1 and im.ids()[0] == "root"
    return im


def mutate_xml(text: str, rng: random.Random) -> str:
    """``text`` cut short, an attribute's value replaced (NaN, inf, huge, text), an attribute renamed, a closing
    tag dropped, an element doubled, an unknown tag, an include of a missing file or of itself, or a line
    mutated as ``mutate_lines`` does."""
    kind = rng.choice(("cut", "value", "value", "rename", "close", "double", "tag", "include", "lines"))
    if kind == "cut":
        return text[: rng.randrange(len(text))]
    if kind == "value":
        values = list(re.finditer(r'="([^"]*)"', text))
        if values:
            v = rng.choice(values)
            return text[: v.start(1)] + rng.choice(BAD_VALUES + ("1e39", "-0", "1e-400", "3,4", "NaN,1")) + \
                text[v.end(1):]
    if kind == "rename":
        names = list(re.finditer(r"\s(\w+)=", text))
        if names:
            n = rng.choice(names)
            return text[: n.start(1)] + rng.choice(("ID", "tx ", "bogus", "t-x", "id id")) + text[n.end(1):]
    if kind == "close":
        closes = list(re.finditer(r"</\w+>", text))
        if closes:
            c = rng.choice(closes)
            return text[: c.start()] + text[c.end():]
    if kind == "double":
        elems = list(re.finditer(r"<(\w+)\s[^>]*/>", text))
        if elems:
            e = rng.choice(elems)
            return text[: e.end()] + e.group(0) + text[e.end():]
    if kind in ("tag", "include"):
        at = text.find(">", text.lower().find("<innermodel")) + 1
        if at > 0:
            extra = rng.choice(('<bogus id="b"/>', '<transform id="t"><mesh id="m"/></transform>',
                                "<transform>", '<include path="missing.xml"/>', '<include path="mutated.xml"/>',
                                '<include path="."/>', "<include/>", '<innerModel/>', "<!-- -->", "&bogus;"))
            return text[:at] + extra + text[at:]
    return mutate_lines(text, rng)


def test_the_real_innermodels_load_and_the_broken_one_is_refused():
    shared("data", "innermodel", "broken_ursus.xml")  # the broken one: skips, naming it, without ../shared
    broken = [p for p in INNERMODELS if load_model(p, p.read_text()) is None]
    assert [p.name for p in broken] == ["broken_ursus.xml"], broken


@pytest.mark.parametrize("xml", INNERMODELS, **ID)
def test_mutated_innermodels(xml, tmp_path):
    text = xml.read_text()

    @fuzz(20)
    @given(st.randoms(use_true_random=False))
    def run(rng):
        bad = mutate_xml(text, rng)
        path = tmp_path / "mutated.xml"
        path.write_text(bad)
        load_model(path, bad)

    run()


@pytest.mark.parametrize("depth", [100, 300, 3000, 100_000])
def test_deeply_nested_innermodels(tmp_path, depth):
    """Transforms nested ``depth`` deep: loads, or a located InnerModelError (libxml2's depth limit); no
    RecursionError."""
    body = "".join(f'<transform id="t{i}">' for i in range(depth)) + "</transform>" * depth
    path = tmp_path / "deep.xml"
    path.write_text(f"<innerModel>{body}</innerModel>\n")
    im = load_model(path)
    if im is not None:
        assert len(im) == depth + 1


def test_includes_of_missing_recursive_and_bad_files(tmp_path):
    (tmp_path / "garbage.xml").write_bytes(b"\xff\xfe<innerModel>")
    (tmp_path / "loop.xml").write_text('<innerModel><include path="loop.xml"/></innerModel>')
    (tmp_path / "dir").mkdir()
    for target in ("missing.xml", "loop.xml", "garbage.xml", "dir", "", "/dev/null"):
        path = tmp_path / "main.xml"
        path.write_text(f'<innerModel>\n  <include path="{target}"/>\n</innerModel>\n')
        assert load_model(path) is None, target


# ----------------------------------------------------------------------------- world YAML


def world_paths(data: object, prefix: tuple = ()) -> list[tuple]:
    """The path (keys and indices) of every value in a parsed world, containers included."""
    out = [prefix]
    if isinstance(data, dict):
        for k, v in data.items():
            out += world_paths(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out += world_paths(v, (*prefix, i))
    return out


WORLD_VALUES = (math.nan, math.inf, -math.inf, -1, 0, -1e-9, 10**9, 10**30, 1e308, "x", "", None, True, [], {},
                [1, 2], {"type": "box"}, 2.5, -5000)


def mutate_world(data: object, rng: random.Random) -> object:
    """A copy of the parsed world with a value replaced (wrong type, negative, NaN, inf, huge counts), a key
    removed or an unknown one added."""
    import copy

    data = copy.deepcopy(data)
    path = rng.choice(world_paths(data))
    if not path:
        return rng.choice(WORLD_VALUES)
    *parents, last = path
    holder = data
    for p in parents:
        holder = holder[p]
    kind = rng.choice(("value", "value", "value", "drop", "add"))
    if kind == "drop":
        del holder[last]
    elif kind == "add" and isinstance(holder, dict):
        holder[rng.choice(("bogus", "count", "type", 3))] = rng.choice(WORLD_VALUES)
    else:
        holder[last] = rng.choice(WORLD_VALUES)
    return data


def check_world_file(path: Path, text: str) -> None:
    """Load the world at ``path``, then draw its goals and place its people: each within DEADLINE_S, a World or
    a WorldError naming the file (and a line of it when it has one)."""
    with deadline(f"world {path.name}"):
        try:
            world = load_world(path)
            check_world(world)
        except WorldError as exc:
            assert_located(exc, str(path), text, kind="yaml")


@pytest.mark.parametrize("world", WORLDS, **ID)
def test_mutated_worlds(world, tmp_path):
    data = yaml.safe_load(world.read_text())
    path = tmp_path / f"{world.stem}.yaml"

    @fuzz(25)
    @given(st.randoms(use_true_random=False))
    def run(rng):
        text = yaml.safe_dump(mutate_world(data, rng), sort_keys=False)
        path.write_text(text)
        check_world_file(path, text)

    run()


@pytest.mark.parametrize("world", WORLDS, **ID)
def test_worlds_mutated_as_text(world, tmp_path):
    text = world.read_text()
    path = tmp_path / f"{world.stem}.yaml"

    @fuzz(15)
    @given(st.randoms(use_true_random=False))
    def run(rng):
        bad = mutate_lines(text, rng) if rng.random() < 0.7 else text[: rng.randrange(len(text))]
        path.write_text(bad)
        check_world_file(path, bad)

    run()


@pytest.mark.parametrize("text", [
    "", "3", "- a\n- b\n", "arena: [", "arena: {width: 5000, depth: 5000}\nrobot: {x: 0, z: 0}\n" * 2,
    "[" * 800 + "]" * 800, "a: &a [*a]", "\t- bad indent", "\xff",
    "arena: {width: 5000, depth: 5000}\nrobot: {x: 0, z: 0}\npeople: {count: 1000000000}\n",
    "arena: {width: 5000, depth: 5000}\nrobot: {x: 0, z: 0}\ngoals: {count: 1000000000}\n",
    "arena: {width: 5000, depth: 5000}\nrobot: {x: 0, z: 0}\ngoals: {count: 1000000000, min_distance: 1e9}\n",
    "arena: {width: 1e300, depth: 1e300}\nrobot: {x: 0, z: 0}\ngoals: {count: 3}\n",
    "arena: {width: 1" + "0" * 400 + ", depth: 5000}\nrobot: {x: 0, z: 0}\n",
    "arena: {width: 5000, depth: 5000}\nrobot: {x: 0, z: 0}\nshapes: [{type: [box], x: 0}]\n",
    "arena: {width: 5000, depth: 5000}\nrobot: {x: 0, z: 0}\nshapes: [{type: cylinder, x: 0, z: 0, radius: 1e308, "
    "height: 1}]\ngoals: {count: 1}\n",
    "arena: {width: 5000, depth: 5000}\nrobot: {x: 0, z: 0}\nshapes: [{type: wall, points: [[0, 0], [0, 0]]}]\n",
], ids=lambda t: repr(t[:24]))
def test_crafted_worlds(tmp_path, text):
    """Non-mapping YAML, YAML nested 800 deep, a self-referencing alias, 10^9 people or goals, an arena of
    1e300 mm or of a 400-digit number, a shape type that is a list, an obstacle covering everything, a wall of zero
    length: a World (whose goals and people are placed in time) or a WorldError."""
    path = tmp_path / "crafted.yaml"
    path.write_text(text)
    check_world_file(path, text)


@fuzz(60)
@given(st.text(max_size=300))
def test_random_world_text(tmp_path, text):
    path = tmp_path / "random.yaml"
    path.write_text(text)
    check_world_file(path, text)


def test_a_schema_error_names_the_line_of_its_key(tmp_path):
    path = tmp_path / "w.yaml"
    path.write_text("arena: {width: 5000, depth: 5000}\nrobot: {x: 0, z: 0}\nshapes:\n"
                    "  - {type: box, x: 0, z: 1500, width: 1400, depth: 200, height: 800}\n"
                    "  - {type: box, x: 0, z: 1500, width: -3, depth: 200, height: 800}\n")
    with pytest.raises(WorldError, match=re.escape(f"{path}:5: shapes[1].width: must be > 0, got -3")):
        load_world(path)


@pytest.mark.parametrize("text", ["", "- a", "components: " + "[" * 800 + "]" * 800, "components: &c [*c]",
                                  "components: [3]", "components: [{command: [x]}]", "hosts: {a: 3}\ncomponents: []",
                                  "components:\n  - command: laserrgbd\n    conf: [\n", "\xff"],
                         ids=lambda t: repr(t[:24]))
def test_crafted_deployments(tmp_path, text):
    """rc-deploy's and rc-launch's file: a DeploymentError naming the file, never another error."""
    path = tmp_path / "dep.yaml"
    path.write_text(text)
    with pytest.raises(DeploymentError, match=re.escape(str(path))):
        load_deployment(path)


# ----------------------------------------------------------------------------- the tools, as processes


def run_tool(*args: str) -> subprocess.CompletedProcess:
    """Run a console script of this environment; its result."""
    exe = Path(sys.executable).with_name(args[0])
    return subprocess.run([str(exe), *args[1:]], capture_output=True, text=True, timeout=60,
                          env=dict(os.environ, PYTHONWARNINGS="ignore"))


def assert_exit_2(result: subprocess.CompletedProcess, location: str) -> None:
    """Exit status 2, one line on stderr naming ``location`` (file:line), no traceback."""
    err = result.stderr.strip()
    assert result.returncode == 2, (result.returncode, err)
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    assert location in err, err


@pytest.mark.slow
def test_the_tools_exit_2_naming_file_and_line(tmp_path):
    """A component, laserrgbd-fuse, simulator --check, rc-experiment and rc-deploy up on crafted bad files."""
    conf = tmp_path / "laserrgbd.conf"
    conf.write_text((CONF_DIR / "laserrgbd.conf").read_text().replace("LaserSize = 360", "LaserSize = nan"))
    line = next(i for i, t in enumerate(conf.read_text().splitlines(), 1) if t.startswith("LaserSize"))
    conf.write_text(conf.read_text().replace("../innermodel/", str(REPO / "deploy" / "innermodel") + "/"))
    assert_exit_2(run_tool("laserrgbd", str(conf)), f"{conf}:{line}")

    xml = tmp_path / "robot.xml"
    xml.write_text((REPO / "deploy" / "innermodel" / "robot3cams.xml").read_text().replace('tx="', 'tx="nan', 1))
    xml_line = next(i for i, t in enumerate(xml.read_text().splitlines(), 1) if 'tx="nan' in t)
    fuse = tmp_path / "fuse.conf"
    fuse.write_text((CONF_DIR / "laserrgbd.conf").read_text().replace("../innermodel/robot3cams.xml", str(xml)))
    assert_exit_2(run_tool("laserrgbd-fuse", str(fuse), "--frame", str(tmp_path / "none.png")), f"{xml}:{xml_line}")

    world = tmp_path / "world.yaml"
    world.write_text("arena: {width: 5000, depth: 5000}\nrobot: {x: 0, z: 0}\n"
                     "people: {count: 1000000000}\n")
    assert_exit_2(run_tool("simulator", "--check", str(world)), f"{world}:3")
    assert_exit_2(run_tool("rc-experiment", str(world), "--goals", "1", "--quiet"), f"{world}:3")

    dep = tmp_path / "deploy.yaml"
    dep.write_text("components:\n  - command: laserrgbd\n    conf: [\n")
    assert_exit_2(run_tool("rc-deploy", "up", str(dep)), f"{dep}:")
