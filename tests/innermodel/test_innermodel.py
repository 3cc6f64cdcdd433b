"""Tests for the innermodel package (RoboComp InnerModel reader/writer)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from helpers import shared
from innermodel import InnerModel, InnerModelError


def data_file(name: str) -> Path:
    """A RoboComp sample file of ../shared/data/innermodel (the test skips, naming it, where it is absent)."""
    return shared("data", "innermodel", name)


def write(tmp_path: Path, text: str, name: str = "model.xml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# Independent reference maths: Rodrigues' formula about a unit axis.
def rodrigues(axis: tuple[float, float, float], angle: float) -> np.ndarray:
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]], dtype=float)
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def reference_pose(tx, ty, tz, rx, ry, rz) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = rodrigues((1, 0, 0), rx) @ rodrigues((0, 1, 0), ry) @ rodrigues((0, 0, 1), rz)
    m[:3, 3] = (tx, ty, tz)
    return m


def ry_apply(a: float, p: tuple[float, float, float]) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    x, y, z = p
    return np.array([c * x + s * z, y, -s * x + c * z])


# ---------------------------------------------------------------- real files
def test_autonomylab2_loads():
    im = InnerModel.load(data_file("autonomyLab2.xml"))
    assert [n.id for n in im.nodes_of_type("rgbd")] == ["camera1", "camera2", "camera3"]
    cam = im.node("camera1")
    assert (cam.width, cam.height, cam.focal) == (640.0, 480.0, 333.0)
    assert cam.type == "rgbd" and cam.ifconfig == "40000,50000" and cam.line == 175
    assert im.parent_id("world") == "root" and im.parent_id("root") is None
    assert im.node("muro6").size == (240.0, 1900.0, 9.0)
    assert im.node("tableA_mesh").scale == (800.0, 20.0, 1820.0)
    assert "person" not in im  # commented out in the file
    # tableA: tx=1274 ty=760 tz=3167 ry=-0.05; tableA_reachPos: tx=100 tz=-1300
    expected = np.array([1274.0, 760.0, 3167.0]) + ry_apply(-0.05, (100.0, 0.0, -1300.0))
    np.testing.assert_allclose(im.translation("world", "tableA_reachPos"), expected, atol=1e-9)
    # april: tx=3672 tz=-2018 rx=1.57075 rz=-1.57075, cameras are identity frames on it
    np.testing.assert_allclose(im.translation("world", "camera2"), [3672.0, 0.0, -2018.0], atol=1e-9)
    c, s = math.cos(1.57075), math.sin(1.57075)
    rx = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    rz = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])  # Rz(-1.57075)
    np.testing.assert_allclose(im.rotation_matrix("world", "camera2"), rx @ rz, atol=1e-12)


def test_shelly_loads():
    im = InnerModel.load(data_file("shelly.xml"))
    assert im.node("root").type == "innermodel"
    joints = im.nodes_of_type("joint")
    assert [j.id for j in joints][:3] == ["head_yaw_joint", "head_pitch_joint", "armY"]
    yaw = im.node("head_yaw_joint")
    assert (yaw.axis, yaw.min, yaw.max, yaw.angle, yaw.port) == ("y", -1.0, 1.0, 0.0, 10068)
    (laser,) = im.nodes_of_type("laser")
    assert (laser.id, laser.min, laser.max, laser.measures) == ("laser", 100.0, 30000.0, 100)
    assert laser.angle == pytest.approx(4.199999809)
    assert [n.id for n in im.nodes_of_type("rgbd")] == ["rgbdHuman", "rgbd"]
    assert im.node("rgbd").focal == 523.5
    assert im.children_ids("tableA") == ["bluemug", "tableA_reachPos", "tableAC"]
    # rgbd: base_bodypost (0,1388,55) + head_rot_tilt_pose (0,74,0) + (0,50,0) + (0,0,10)
    np.testing.assert_allclose(im.translation("world", "rgbd"), [0.0, 1512.0, 65.0], atol=1e-9)
    # bluemug: tableA (1400,800,3180, ry=-1.570700049) then (-1000,110,-600)
    expected = np.array([1400.0, 800.0, 3180.0]) + ry_apply(-1.570700049, (-1000.0, 110.0, -600.0))
    np.testing.assert_allclose(im.translation("world", "bluemug"), expected, atol=1e-9)


def test_simpleworld_loads():
    im = InnerModel.load(data_file("simpleworld.xml"))
    assert im.node("base").type == "differentialrobot"
    assert im.node("laserPose").type == "translation"
    assert [n.id for n in im.nodes_of_type("imu")] == ["imu"]
    assert im.node("imu").port == 10010
    assert im.node("ddR").normal == (1.0, 0.0, 0.0) and im.node("ddR").point == (2500.0, 200.0, 0.0)
    assert im.node("sensorL").size == (100.0, 100.0, 1.0)
    np.testing.assert_allclose(im.translation("world", "rgbd"), [0.0, 210.0, 200.0], atol=1e-12)
    np.testing.assert_allclose(im.translation("base", "laser"), [0.0, 140.0, 200.0], atol=1e-12)
    # target01: tx=2480 ty=350 ry=-pi/2; a point 100 mm ahead (Z) of the tag
    p = im.transform("world", np.array([0.0, 0.0, 100.0]), "target01")
    np.testing.assert_allclose(p, [2380.0, 350.0, 0.0], atol=1e-9)


def test_broken_ursus_rejected_at_line_29():
    path = data_file("broken_ursus.xml")
    with pytest.raises(InnerModelError) as info:
        InnerModel.load(path)
    err = info.value
    assert err.line == 29
    assert err.path == str(path)
    assert str(err).startswith(f"{path}:29: ")
    assert 'ry="@ERROR"' in str(err)


# -------------------------------------------------------------------- errors
GOOD_HEAD = "<innerModel>\n<transform id=\"world\">\n"
GOOD_TAIL = "</transform>\n</innerModel>\n"


@pytest.mark.parametrize(
    ("body", "line", "words"),
    [
        ('<transform id="a" tx="1"/>\n<transform id="a"/>\n', 4, ["duplicate id 'a'", ":3)"]),
        ('<transform id="a" colour="red"/>\n', 3, ["'colour'", "<transform>"]),
        ('<box id="b"/>\n', 3, ["<box>"]),
        ('<transform id="c" ty="0@ERROR"/>\n', 3, ['ty="0@ERROR"']),
        ('<laser id="l" measures="10.5"/>\n', 3, ['measures="10.5"']),
        ('<mesh id="m" scale="1,2,3,4"/>\n', 3, ["scale"]),
        ('<joint id="j" axis="w"/>\n', 3, ['axis="w"']),
        ('<transform tx="1"/>\n', 3, ["'id'"]),
        ('<include path="nowhere.xml"/>\n', 3, ["nowhere.xml"]),
        ('<mesh id="m">\n<transform id="t"/>\n</mesh>\n', 4, ["may not have child"]),
        ('<transform id="root"/>\n', 3, ["duplicate id 'root'"]),
    ],
)
def test_file_errors_name_file_and_line(tmp_path, body, line, words):
    path = write(tmp_path, GOOD_HEAD + body + GOOD_TAIL)
    with pytest.raises(InnerModelError) as info:
        InnerModel.load(path)
    err = info.value
    assert (err.path, err.line) == (str(path), line)
    assert str(err).startswith(f"{path}:{line}: ")
    for word in words:
        assert word in str(err)


def test_malformed_xml(tmp_path):
    path = write(tmp_path, GOOD_HEAD + '<transform id="a">\n<transform id="b"/>\n' + GOOD_TAIL)
    with pytest.raises(InnerModelError) as info:
        InnerModel.load(path)
    assert info.value.path == str(path) and info.value.line == 6
    assert str(info.value).startswith(f"{path}:6: malformed XML")


def test_wrong_root_and_missing_file(tmp_path):
    path = write(tmp_path, "<world>\n</world>\n")
    with pytest.raises(InnerModelError, match="root tag"):
        InnerModel.load(path)
    with pytest.raises(InnerModelError) as info:
        InnerModel.load(tmp_path / "absent.xml")
    assert info.value.line is None and "absent.xml" in str(info.value)


def test_unknown_ids_and_wrong_updates(tmp_path):
    body = '<translation id="t" ty="5"/><rgbd id="cam"/>\n'
    im = InnerModel.load(write(tmp_path, GOOD_HEAD + body + GOOD_TAIL))
    for call in (lambda: im.node("nope"), lambda: im.transformation_matrix("world", "nope"),
                 lambda: im.update_joint("nope", 0.0), lambda: im.parent_id("nope")):
        with pytest.raises(InnerModelError) as info:
            call()
        assert info.value.line is None and "'nope'" in str(info.value)
    with pytest.raises(InnerModelError, match="no rx"):
        im.update_transform("t", rx=1.0)
    with pytest.raises(InnerModelError, match="rgbd"):
        im.update_transform("cam", tx=1.0)
    with pytest.raises(InnerModelError, match="not a <joint>"):
        im.update_joint("t", 1.0)


def test_comments_case_and_include(tmp_path):
    (tmp_path / "parts").mkdir()
    write(tmp_path, '<innermodel>\n<!-- part -->\n<transform id="arm" tx="10">\n<laser id="l2"/>\n'
                    '</transform>\n</innermodel>\n', "parts/arm.xml")
    path = write(tmp_path, '<InnerModel>\n<!-- top -->\n<Transform id="world" ty="100">\n'
                           '<include path="parts/arm.xml"/>\n<transform id="after"/>\n'
                           '</Transform>\n</InnerModel>\n')
    im = InnerModel.load(path)
    assert im.ids() == ["root", "world", "arm", "l2", "after"]
    assert im.children_ids("world") == ["arm", "after"]
    arm = im.node("arm")
    assert arm.path == str((tmp_path / "parts" / "arm.xml").resolve()) and arm.line == 3
    np.testing.assert_allclose(im.translation("root", "l2"), [10.0, 100.0, 0.0])
    # an updated included node cannot be saved silently
    im.update_transform("world", tz=1.0)
    im.save(tmp_path / "ok.xml")
    im.update_transform("arm", tx=20.0)
    with pytest.raises(InnerModelError, match="included file") as info:
        im.save(tmp_path / "bad.xml")
    assert info.value.line == 3


def test_include_errors_in_included_file(tmp_path):
    write(tmp_path, '<innerModel>\n<transform id="x" rx="a"/>\n</innerModel>\n', "inc.xml")
    write(tmp_path, '<innerModel>\n<include path="main.xml"/>\n</innerModel>\n', "loop.xml")
    path = write(tmp_path, GOOD_HEAD + '<include path="inc.xml"/>\n' + GOOD_TAIL)
    with pytest.raises(InnerModelError) as info:
        InnerModel.load(path)
    assert info.value.path.endswith("inc.xml") and info.value.line == 2
    loop = write(tmp_path, '<innerModel>\n<include path="loop.xml"/>\n</innerModel>\n', "main.xml")
    with pytest.raises(InnerModelError, match="recursive include"):
        InnerModel.load(loop)


# ---------------------------------------------------------------- transforms
def chain_model(tmp_path: Path, poses: list[tuple[float, ...]], name: str = "chain.xml") -> InnerModel:
    names = ("tx", "ty", "tz", "rx", "ry", "rz")
    opening = "".join(
        f'<transform id="n{i}" ' + " ".join(f'{k}="{v!r}"' for k, v in zip(names, p, strict=True)) + ">\n"
        for i, p in enumerate(poses))
    closing = "</transform>\n" * len(poses)
    return InnerModel.load(write(tmp_path, f"<innerModel>\n{opening}{closing}</innerModel>\n", name))


@pytest.mark.parametrize(
    ("pose", "point", "expected"),
    [
        ((0, 0, 0, math.pi / 2, 0, 0), (0, 1, 0), (0, 0, 1)),   # Rx: Y -> Z
        ((0, 0, 0, 0, math.pi / 2, 0), (0, 0, 1), (1, 0, 0)),   # Ry: Z -> X
        ((0, 0, 0, 0, 0, math.pi / 2), (1, 0, 0), (0, 1, 0)),   # Rz: X -> Y
        ((10, 20, 30, 0, 0, math.pi / 2), (1, 2, 3), (8, 21, 33)),
        # order Rx @ Ry: Ry(90) x -> -z, then Rx(90) -z -> y (Ry @ Rx would give -z)
        ((0, 0, 0, math.pi / 2, math.pi / 2, 0), (1, 0, 0), (0, 1, 0)),
    ],
)
def test_hand_computed_rotations(tmp_path, pose, point, expected):
    im = chain_model(tmp_path, [pose])
    np.testing.assert_allclose(im.transform("root", np.array(point, float), "n0"), expected, atol=1e-12)


def test_siblings_through_common_ancestor_and_inverse(tmp_path):
    path = write(tmp_path, '<innerModel>\n<transform id="base" tx="100">\n'
                           '<transform id="left" tx="-50" rz="1.5707963267948966"/>\n'
                           '<transform id="right" tz="30" ry="3.141592653589793"/>\n'
                           '</transform>\n</innerModel>\n')
    im = InnerModel.load(path)
    # origin of right, seen from left: right origin in base = (0,0,30); left: R_z(90)^T ((0,0,30)-(-50,0,0))
    np.testing.assert_allclose(im.translation("left", "right"), [0.0, -50.0, 30.0], atol=1e-9)
    np.testing.assert_allclose(im.transform("left", np.zeros((2, 3)), "right"), [[0, -50, 30]] * 2, atol=1e-9)
    for a, b in (("left", "right"), ("root", "right"), ("left", "base")):
        np.testing.assert_allclose(im.transformation_matrix(a, b) @ im.transformation_matrix(b, a),
                                   np.eye(4), atol=1e-12)
    np.testing.assert_array_equal(im.transformation_matrix("left", "left"), np.eye(4))
    assert im.transform("root", np.array([1, 2, 3]), "base").dtype == np.float64


def test_random_chains_against_reference(tmp_path):
    rng = np.random.default_rng(1234)
    for trial in range(20):
        poses = [tuple(float(v) for v in np.concatenate([rng.uniform(-2000, 2000, 3),
                                                          rng.uniform(-math.pi, math.pi, 3)]))
                 for _ in range(5)]
        im = chain_model(tmp_path, poses, f"chain{trial}.xml")
        reference = np.eye(4)
        for p in poses:
            reference = reference @ reference_pose(*p)
        np.testing.assert_allclose(im.transformation_matrix("root", "n4"), reference, atol=1e-9)
        inverse = np.linalg.inv(reference)
        np.testing.assert_allclose(im.transformation_matrix("n4", "root"), inverse, atol=1e-9)
        mid = reference_pose(*poses[2]) @ reference_pose(*poses[3]) @ reference_pose(*poses[4])
        np.testing.assert_allclose(im.transformation_matrix("n1", "n4"), mid, atol=1e-9)
        pts = rng.uniform(-1000, 1000, (7, 3))
        m = im.transformation_matrix("n0", "n3")
        out = im.transform("n0", pts, "n3")
        assert out.shape == (7, 3)
        np.testing.assert_allclose(out, pts @ m[:3, :3].T + m[:3, 3], atol=1e-9)
        np.testing.assert_allclose(im.transform("n0", pts[0], "n3"), out[0], atol=1e-9)
    with pytest.raises(ValueError):
        im.transform("n0", np.zeros((3, 2)), "n3")


# -------------------------------------------------------------------- joints
def test_joint_update_changes_chain_and_is_clamped():
    im = InnerModel.load(data_file("shelly.xml"))
    assert im.update_joint("head_yaw_joint", 0.5) == 0.5
    # rgbd relative to base_bodypost: Ry(0.5) @ (0, 74+50, 10)
    expected = ry_apply(0.5, (0.0, 124.0, 10.0))
    np.testing.assert_allclose(im.translation("base_bodypost", "rgbd"), expected, atol=1e-9)
    assert im.update_joint("head_yaw_joint", 3.0) == 1.0
    assert im.node("head_yaw_joint").angle == 1.0
    assert im.update_joint("armX1", 0.7) == 0.0   # max="0"
    assert im.update_joint("armX1", -5) == -2.0   # min="-2"


def test_joint_follows_setangle_and_prismatic(tmp_path):
    path = write(tmp_path, '<innerModel>\n'
                           '<joint id="j" axis="x" home="2" min="-1" max="1.5" tx="100" rz="1">\n'
                           '<prismaticjoint id="p" axis="y" position="30" offset="5" min="0" max="20">\n'
                           '<transform id="tip"/>\n</prismaticjoint>\n</joint>\n</innerModel>\n')
    im = InnerModel.load(path)
    j = im.node("j")
    assert j.angle == 1.5  # home clamped to max
    # setAngle semantics: pure rotation about the axis, the joint's tx/rz attributes do not contribute
    expected = np.eye(4)
    expected[:3, :3] = rodrigues((1, 0, 0), 1.5)
    np.testing.assert_allclose(im.transformation_matrix("root", "j"), expected, atol=1e-12)
    assert im.node("p").position == 20.0
    np.testing.assert_allclose(im.translation("j", "tip"), [0.0, 25.0, 0.0])
    assert im.update_prismatic("p", -3.0) == 0.0
    np.testing.assert_allclose(im.translation("j", "tip"), [0.0, 5.0, 0.0])
    with pytest.raises(InnerModelError, match="update_prismatic"):
        im.update_joint("p", 1.0)


def test_cache_invalidated_on_update():
    im = InnerModel.load(data_file("simpleworld.xml"))
    before = im.transformation_matrix("world", "rgbd")
    assert ("world", "rgbd") in im._chains and "base" in im._local
    before[0, 0] = 99.0  # returned copies never alter the cache
    assert im.transformation_matrix("world", "rgbd")[0, 0] == 1.0
    im.update_transform("base", tx=1000.0, ry=math.pi / 2)
    assert ("world", "rgbd") not in im._chains and "base" not in im._local
    after = im.transformation_matrix("world", "rgbd")
    np.testing.assert_allclose(after[:3, 3], [1000.0 + 200.0, 210.0, 0.0], atol=1e-9)
    im.update_transform("base", tx=None, tz=5.0)  # None keeps tx
    assert im.node("base").tx == 1000.0 and im.node("base").tz == 5.0


# ------------------------------------------------------------------- saving
def all_matrices(im: InnerModel) -> dict[str, np.ndarray]:
    return {i: im.transformation_matrix("root", i) for i in im.ids()}


def test_save_round_trip(tmp_path):
    src = data_file("simpleworld.xml")
    im = InnerModel.load(src)
    im.update_transform("base", tx=123.456, ry=0.1 + 0.2)
    im.update_transform("laserPose", ty=150.0)
    im.update_transform("caja1", rz=-0.25)  # attribute absent in the file: appended
    out = tmp_path / "saved.xml"
    im.save(out)
    text = out.read_text()
    assert "<!--OBSTACLES-->" in text and "<!-- <axes id=\"axis\" length=\"1000\"/>" in text
    assert 'tx="123.456"' in text and f'ry="{0.1 + 0.2!r}"' in text
    again = InnerModel.load(out)
    assert again.ids() == im.ids()
    for i in im.ids():
        assert again.node(i).type == im.node(i).type
        assert again.parent_id(i) == im.parent_id(i)
    ref = all_matrices(im)
    for i, m in all_matrices(again).items():
        np.testing.assert_allclose(m, ref[i], atol=1e-9)
    # everything else untouched: same attribute names, order and text except the updated ones
    changed = {("base", "tx"), ("base", "ry"), ("laserPose", "ty"), ("caja1", "rz")}
    old = etree.parse(str(src)).getroot().iter()
    new = etree.parse(str(out)).getroot().iter()
    for a, b in zip(old, new, strict=True):
        assert a.tag == b.tag
        if not isinstance(a.tag, str):
            assert a.text == b.text  # comment
            continue
        appended = {"base": ["tx", "ry"], "caja1": ["rz"]}  # absent in the file: appended in update order
        keys = list(a.attrib) + appended.get(a.get("id"), [])
        assert list(b.attrib) == keys
        for k in a.attrib:
            if (a.get("id"), k) not in changed:
                assert b.get(k) == a.get(k)


def test_save_joint_angles_round_trip(tmp_path):
    im = InnerModel.load(data_file("shelly.xml"))
    im.update_joint("head_pitch_joint", -0.3)
    im.update_joint("wristX", 9.0)
    im.update_transform("robot", tx=500.0, rz=0.25)
    out = tmp_path / "shelly_saved.xml"
    im.save(out)
    again = InnerModel.load(out)
    assert again.node("head_pitch_joint").angle == -0.3
    assert again.node("wristX").angle == pytest.approx(1.700000048)
    ref = all_matrices(im)
    for i, m in all_matrices(again).items():
        np.testing.assert_allclose(m, ref[i], atol=1e-9)
