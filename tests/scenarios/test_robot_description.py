"""The robot description in data.mcap: the URDF on /robot_description and /tf as its frame tree
(issue 18, what Foxglove's 3D panel needs to draw the robot). Read with the mcap package; the
transforms are checked against the URDF's kinematics and the soles' contact with the floor."""

import json
import xml.etree.ElementTree as ET
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
import pytest
from mcap.reader import make_reader
from scipy.spatial.transform import Rotation

import robots
from scenarios import catalog, schema
from scenarios.runlog.frames import world_poses
from scenarios.runner import run

pytestmark = pytest.mark.slow  # a MuJoCo closed loop


@pytest.fixture(scope="module")
def walk_log(tmp_path_factory):
    out = tmp_path_factory.mktemp("urdf") / "walk"
    run(schema.override(catalog.load("walk"), {"duration": 1.0, "record.rerun": False}), out,
        quiet=True)
    topics: dict[str, list] = {}
    schemas = {}
    with open(out / "data.mcap", "rb") as fh:
        for sch, channel, message in make_reader(fh).iter_messages(
                topics=["/robot_description", "/tf", "/supports"]):
            topics.setdefault(channel.topic, []).append(json.loads(message.data))
            schemas[channel.topic] = sch.name
    return topics, schemas


def urdf_tree(text: str) -> dict[str, dict]:
    """child link -> {parent, type, xyz, rpy, axis} of each URDF joint, parsed here."""
    out = {}
    for j in ET.fromstring(text).findall("joint"):
        origin, axis = j.find("origin"), j.find("axis")
        out[j.find("child").get("link")] = {
            "parent": j.find("parent").get("link"), "type": j.get("type"),
            "xyz": np.array([float(v) for v in origin.get("xyz", "0 0 0").split()]),
            "rpy": np.array([float(v) for v in origin.get("rpy", "0 0 0").split()]),
            "axis": np.array([float(v) for v in (axis.get("xyz") if axis is not None
                                                 else "1 0 0").split()])}
    return out


def test_the_urdf_is_on_robot_description_with_meshes_a_viewer_can_open(walk_log):
    topics, schemas = walk_log
    (description,) = topics["/robot_description"]
    assert schemas["/robot_description"] == "std_msgs/String"  # what Foxglove's layer reads
    root = ET.fromstring(description["data"])
    meshes = [m.get("filename") for m in root.iter("mesh")]
    assert meshes and all(urlparse(m).scheme == "file" for m in meshes)
    assert all(Path(urlparse(m).path).exists() for m in meshes)


def test_tf_is_the_urdfs_frame_tree_with_its_link_names(walk_log):
    topics, _ = walk_log
    tree = urdf_tree(topics["/robot_description"][0]["data"])
    links = set(tree) | {j["parent"] for j in tree.values()}
    (root,) = links - set(tree)
    edges = {(tf["parent_frame_id"], tf["child_frame_id"]) for tf in topics["/tf"]}
    assert edges == {("world", root)} | {(j["parent"], c) for c, j in tree.items()}
    times = {}
    for tf in topics["/tf"]:
        times.setdefault(tf["child_frame_id"], set()).add(
            tf["timestamp"]["sec"] + 1e-9 * tf["timestamp"]["nsec"])
    samples = times[root]
    assert len(samples) >= 20 and min(samples) == 0.0
    for child, joint in tree.items():  # fixed joints once, at t = 0; moving ones every sample
        assert times[child] == ({0.0} if joint["type"] == "fixed" else samples), child


def test_each_transform_is_its_joints_origin_turned_about_its_axis(walk_log):
    topics, _ = walk_log
    tree = urdf_tree(topics["/robot_description"][0]["data"])
    angles = []
    for tf in topics["/tf"]:
        joint = tree.get(tf["child_frame_id"])
        if joint is None:
            continue
        xyz = np.array([tf["translation"][k] for k in "xyz"])
        rot = Rotation.from_quat([tf["rotation"][k] for k in "xyzw"])
        assert xyz == pytest.approx(joint["xyz"], abs=1e-6)  # revolute: no translation
        turn = Rotation.from_euler("xyz", joint["rpy"]).inv() * rot
        rotvec = turn.as_rotvec()
        angle = float(rotvec @ joint["axis"])
        assert rotvec == pytest.approx(angle * joint["axis"], abs=1e-6)  # about the axis only
        if joint["type"] == "fixed":
            assert angle == pytest.approx(0.0, abs=1e-9)
        angles.append(abs(angle))
    assert max(angles) > 0.3  # the knees are bent: a real check of the angles


def test_composed_the_tree_puts_each_sole_on_the_floor_where_the_supports_are(walk_log):
    topics, _ = walk_log
    poses = world_poses(topics["/tf"])
    rect = robots.load("talos").sole_rectangles
    nominal = topics["/supports"][0]["nominal"]  # at t = 0: both feet, from MuJoCo's sites
    centres = sorted(np.mean(np.array(p), axis=0).tolist() for p in nominal)
    found = []
    for side in ("left", "right"):
        t, pos, quat = poses[f"{side}_sole_link"]
        assert t[0] == 0.0
        assert pos[0, 2] == pytest.approx(0.0, abs=2e-3)  # pressed into the floor, not above
        centre = pos[0] + Rotation.from_quat(quat[0]).apply([*rect[side].centre, 0.0])
        found.append(centre[:2].tolist())
    assert np.array(sorted(found)) == pytest.approx(np.array(centres), abs=1e-4)
