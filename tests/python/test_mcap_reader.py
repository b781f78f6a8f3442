"""The recorder's files through the Python `mcap` reader and `mcap-ros2-support` decoder."""

import math
from collections import defaultdict

import numpy as np
import pytest
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.records import Channel, Message, Metadata, Schema
from mcap_ros2.decoder import DecoderFactory
from ruamel.yaml import YAML

from conftest import MAP_TOPICS, map_cell, odom_pose, scan_range, yaw_of


@pytest.fixture(scope="module")
def decoded(demo_dir):
    by_topic = defaultdict(list)
    with open(demo_dir / "demo.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, msg in reader.iter_decoded_messages():
            by_topic[channel.topic].append((message.log_time, msg))
    return by_topic


def test_header_summary_and_channels(demo_dir, params):
    with open(demo_dir / "demo.mcap", "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        assert header.profile == "ros2"
        assert header.library == f"orion-sim {params['crate_version']}"
        summary = reader.get_summary()
        assert summary.statistics is not None, "rosbag2 needs the Statistics record"
        assert summary.statistics.message_count == params["message_count"]
        assert len(summary.channels) == 8 + 5 * params["robots"]
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            schema = summary.schemas[channel.schema_id]
            assert schema.encoding == "ros2msg"
            assert "/msg/" in schema.name
            assert "offered_qos_profiles" in channel.metadata
        topics = {c.topic for c in summary.channels.values()}
        assert {"/clock", "/tf", "/tf_static", "/shelves", *MAP_TOPICS} <= topics
        assert "/robot_2/ground_truth_pose" in topics
        assert summary.chunk_indexes and all(c.compression == "zstd" for c in summary.chunk_indexes)


def test_laser_scans(decoded, params):
    n = params["beams"]
    for i in range(params["robots"]):
        scans = decoded[f"/robot_{i}/scan"]
        assert len(scans) == math.ceil(params["ticks"] / params["scan_every"])
        for s, (t, scan) in enumerate(scans):
            assert t == s * params["scan_every"] * params["tick_ns"]
            assert scan.header.frame_id == f"robot_{i}/laser"
            assert scan.header.stamp.sec * 10**9 + scan.header.stamp.nanosec == t
            assert scan.angle_min == pytest.approx(-math.pi, abs=1e-6)
            assert scan.angle_increment == pytest.approx(2 * math.pi / n, rel=1e-6)
            assert scan.angle_max == pytest.approx(scan.angle_min + (n - 1) * scan.angle_increment, abs=1e-5)
            assert scan.range_max == 12.0
            ranges = np.asarray(scan.ranges, dtype=np.float32)
            want = np.array([scan_range(i, s, j) for j in range(n)], dtype=np.float32)
            assert ranges.shape == (n,)
            np.testing.assert_array_equal(ranges, want)
            assert np.isposinf(ranges).sum() == np.isposinf(want).sum() > 0


def test_odometry_and_ground_truth(decoded, params):
    for i in range(params["robots"]):
        odom = decoded[f"/robot_{i}/odom"]
        truth = decoded[f"/robot_{i}/ground_truth_pose"]
        assert len(odom) == len(truth) == params["ticks"]
        for k in (0, 1, params["ticks"] - 1):
            o = odom[k][1]
            x, y, yaw = odom_pose(i, k)
            assert o.header.frame_id == f"robot_{i}/odom"
            assert o.child_frame_id == f"robot_{i}/base_link"
            assert o.pose.pose.position.x == x
            assert o.pose.pose.position.y == y
            assert yaw_of(o.pose.pose.orientation) == pytest.approx(yaw, abs=1e-12)
            assert len(o.pose.covariance) == 36
            assert o.pose.covariance[0] == 0.01 and o.pose.covariance[35] == 0.001
            assert o.twist.twist.linear.x == 0.5 and o.twist.twist.angular.z == 0.05
            g = truth[k][1]
            assert g.header.frame_id == "map"
            assert g.pose.position.x == pytest.approx(x + 0.05 * i)
            assert g.pose.position.y == pytest.approx(y - 0.05 * i)


def test_maps(decoded, params):
    w, h = params["map_width"], params["map_height"]
    for n, topic in enumerate(MAP_TOPICS):
        grids = decoded[topic]
        assert len(grids) == math.ceil(params["ticks"] / params["map_every"])
        for m, (_, g) in enumerate(grids):
            assert (g.info.width, g.info.height) == (w, h)
            assert g.info.resolution == pytest.approx(0.1)
            assert (g.info.origin.position.x, g.info.origin.position.y) == (-1.0, -2.0)
            assert g.header.frame_id == "map"
            data = np.frombuffer(bytes(g.data), dtype=np.int8) if isinstance(g.data, (bytes, bytearray)) else np.asarray(g.data, dtype=np.int8)
            want = np.array([map_cell(n, c, m) for c in range(w * h)], dtype=np.int8)
            np.testing.assert_array_equal(data, want)


def test_tf_frames(decoded, params):
    tf = decoded["/tf"]
    assert len(tf) == params["ticks"]
    pairs = [(t.header.frame_id, t.child_frame_id) for t in tf[0][1].transforms]
    want = []
    for i in range(params["robots"]):
        want += [("map", f"robot_{i}/odom"), (f"robot_{i}/odom", f"robot_{i}/base_link")]
    assert pairs == want
    k = 10
    base = tf[k][1].transforms[3]  # robot_1 odom -> base_link
    x, y, yaw = odom_pose(1, k)
    assert (base.transform.translation.x, base.transform.translation.y) == (x, y)
    assert yaw_of(base.transform.rotation) == pytest.approx(yaw, abs=1e-12)
    static = decoded["/tf_static"]
    assert len(static) == 1
    assert [(t.header.frame_id, t.child_frame_id) for t in static[0][1].transforms] == [
        (f"robot_{i}/base_link", f"robot_{i}/laser") for i in range(params["robots"])
    ]


def test_shelf_markers(decoded, params):
    shelves = decoded["/shelves"]
    assert len(shelves) == 1
    markers = shelves[0][1].markers
    assert len(markers) == params["shelves"] + 1
    assert markers[0].action == 3  # DELETEALL
    for q, m in enumerate(markers[1:]):
        assert m.type == 1 and m.action == 0  # CUBE, ADD
        assert m.id == q and m.ns == "shelves"
        assert (m.pose.position.x, m.pose.position.y, m.pose.position.z) == pytest.approx((2.0 * q, 3.0, 1.0))
        assert (m.scale.x, m.scale.y, m.scale.z) == (1.0, 0.5, 2.0)


def test_way_points_plans_and_clock(decoded, params):
    wp = decoded["/robot_0/way_point"]
    x, y, _ = odom_pose(0, params["scan_every"])
    assert (wp[1][1].point.x, wp[1][1].point.y) == (x + 1.0, y)
    plan = decoded["/robot_1/plan"][1][1]
    x, y, _ = odom_pose(1, params["map_every"])
    assert [(p.pose.position.x, p.pose.position.y) for p in plan.poses] == [(x, y), (x + 1, y), (x + 1, y + 1)]
    clock = decoded["/clock"]
    assert len(clock) == params["ticks"]
    c = clock[-1][1].clock
    assert c.sec * 10**9 + c.nanosec == (params["ticks"] - 1) * params["tick_ns"]


def test_metadata_records(demo_dir, params):
    with open(demo_dir / "demo.mcap", "rb") as f:
        meta = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    ours = meta["orion-sim"]
    assert ours["seed"] == str(params["seed"])
    assert ours["world_hash"] == params["world_hash"]
    assert ours["crate_version"] == params["crate_version"]
    assert f"robots = {params['robots']}" in ours["scenario"]
    bag = YAML(typ="safe").load(meta["rosbag2"]["serialized_metadata"])
    assert bag["version"] == 9 and bag["storage_identifier"] == "mcap"
    assert bag["message_count"] == params["message_count"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in bag["topics_with_message_count"]}
    assert counts == {t: n for t, n in params["topics"]}
    assert meta["rosbag2"]["ROS_DISTRO"] == "jazzy"


def test_killed_recording_streams_up_to_the_torn_tail(demo_dir):
    """The non-seeking reader gets every message of the completed chunks of a file whose
    writer was SIGKILLed, then stops at the torn tail (or the end of the data)."""
    path = demo_dir / "killed.mcap"
    data = path.read_bytes()
    assert data[-8:] != b"\x89MCAP0\r\n", "a killed recording has no footer"
    schemas, channels, clocks, names = {}, {}, [], []
    decoders = {}
    factory = DecoderFactory()
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Metadata):
                    names.append(record.name)
                elif isinstance(record, Message):
                    ch = channels[record.channel_id]
                    if ch.topic == "/clock":
                        dec = decoders.setdefault(ch.id, factory.decoder_for("cdr", schemas[ch.schema_id]))
                        clocks.append(dec(record.data))
        except (McapError, EOFError, ValueError):
            pass  # the torn tail
    assert "orion-sim" in names
    assert len(clocks) > 20
    ticks = [c.clock.sec * 10**9 + c.clock.nanosec for c in clocks]
    assert ticks == [k * 20_000_000 for k in range(len(ticks))], "contiguous from t = 0"
