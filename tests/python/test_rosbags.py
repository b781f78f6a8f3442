"""The recorder's files through rosbags' AnyReader: as a bare .mcap file and as a rosbag2 bag
directory. The embedded `ros2msg` definitions must give the same field layout as the ROS 2
Jazzy interfaces that rosbags ships."""

import math
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from conftest import MAP_TOPICS, map_cell, odom_pose, scan_range, yaw_of

TYPES = {
    "/clock": "rosgraph_msgs/msg/Clock",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/shelves": "visualization_msgs/msg/MarkerArray",
    **{t: "nav_msgs/msg/OccupancyGrid" for t in MAP_TOPICS},
}
ROBOT_TYPES = {
    "scan": "sensor_msgs/msg/LaserScan",
    "odom": "nav_msgs/msg/Odometry",
    "ground_truth_pose": "geometry_msgs/msg/PoseStamped",
    "way_point": "geometry_msgs/msg/PointStamped",
    "plan": "nav_msgs/msg/Path",
}


@pytest.fixture(params=["file", "bag_dir"])
def bag_path(request, demo_dir) -> Path:
    return demo_dir / ("demo.mcap" if request.param == "file" else "demo_bag")


def test_topics_types_and_counts(bag_path, params):
    with AnyReader([bag_path]) as reader:
        want = dict(TYPES)
        for i in range(params["robots"]):
            want.update({f"/robot_{i}/{k}": v for k, v in ROBOT_TYPES.items()})
        assert {c.topic: c.msgtype for c in reader.connections} == want
        assert reader.message_count == params["message_count"]
        assert {c.topic: c.msgcount for c in reader.connections} == {t: n for t, n in params["topics"]}
        assert reader.duration == (params["ticks"] - 1) * params["tick_ns"] + 1


def test_embedded_definitions_match_ros2_jazzy(demo_dir):
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([demo_dir / "demo.mcap"]) as reader:
        ours = reader.typestore.fielddefs
        assert len(ours) >= 20
        for name, (consts, fields) in ours.items():
            want_consts, want_fields = jazzy.fielddefs[name]
            assert fields == want_fields, name
            assert sorted(consts) == sorted(want_consts), name


def test_decoded_values(bag_path, params):
    n = params["beams"]
    with AnyReader([bag_path]) as reader:
        conns = {c.topic: c for c in reader.connections}
        scans = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages([conns["/robot_2/scan"]])]
        assert len(scans) == math.ceil(params["ticks"] / params["scan_every"])
        for s, scan in enumerate(scans):
            want = np.array([scan_range(2, s, j) for j in range(n)], dtype=np.float32)
            np.testing.assert_array_equal(scan.ranges, want)
            assert scan.ranges.dtype == np.float32
        assert np.isposinf(scans[0].ranges).any()

        odom = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages([conns["/robot_1/odom"]])]
        x, y, yaw = odom_pose(1, 42)
        assert (odom[42].pose.pose.position.x, odom[42].pose.pose.position.y) == (x, y)
        assert yaw_of(odom[42].pose.pose.orientation) == pytest.approx(yaw, abs=1e-12)
        assert odom[42].pose.covariance.shape == (36,)

        for idx, topic in enumerate(MAP_TOPICS):
            grids = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages([conns[topic]])]
            g = grids[-1]
            m = len(grids) - 1
            assert (g.info.width, g.info.height) == (params["map_width"], params["map_height"])
            assert g.info.resolution == pytest.approx(0.1)
            assert (g.info.origin.position.x, g.info.origin.position.y) == (-1.0, -2.0)
            want = np.array([map_cell(idx, c, m) for c in range(g.info.width * g.info.height)], dtype=np.int8)
            np.testing.assert_array_equal(g.data, want)

        tf = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages([conns["/tf"]])]
        frames = {(t.header.frame_id, t.child_frame_id) for t in tf[0].transforms}
        assert ("map", "robot_0/odom") in frames and ("robot_2/odom", "robot_2/base_link") in frames

        (shelves,) = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages([conns["/shelves"]])]
        assert len(shelves.markers) == params["shelves"] + 1
        assert [m.type for m in shelves.markers[1:]] == [1] * params["shelves"]


def test_offered_qos(demo_dir):
    with AnyReader([demo_dir / "demo.mcap"]) as reader:
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    assert qos["/tf_static"][0].durability.name == "TRANSIENT_LOCAL"
    assert qos["/map/prior"][0].durability.name == "TRANSIENT_LOCAL"
    assert qos["/robot_0/scan"][0].reliability.name == "BEST_EFFORT"
    assert qos["/tf"][0].depth == 100
