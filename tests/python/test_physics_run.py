"""A recorded physics run (scenarios/office_rehearsal.toml, 20 s) read with the `mcap` reader
plus `mcap-ros2-support` and with rosbags' AnyReader, checked against what the simulation
produced: physics.mcap and the simulated values in physics.json, written by
`orion-sim testkit physics-run` (tests/record_python.rs runs it into ORION_RECORD_DEMO_DIR;
without that variable conftest.py runs it). Missing files are a failure, not a skip.
"""

import json
import math
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


@pytest.fixture(scope="module")
def physics_mcap(demo_dir) -> Path:
    missing = [n for n in ("physics.mcap", "physics.json") if not (demo_dir / n).is_file()]
    if missing:
        pytest.fail(
            f"{demo_dir} lacks {' and '.join(missing)}: the recorded physics run is written by "
            "`orion-sim testkit physics-run DIR --scenario scenarios/office_rehearsal.toml` "
            "(run this suite through `cargo test --test record_python`, or leave ORION_RECORD_DEMO_DIR unset)",
            pytrace=False,
        )
    return demo_dir / "physics.mcap"


@pytest.fixture(scope="module")
def run(physics_mcap):
    d = physics_mcap.parent
    side = json.loads((d / "physics.json").read_text())
    msgs = {}
    with open(d / "physics.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        for schema, channel, message, ros in reader.iter_decoded_messages():
            msgs.setdefault(channel.topic, []).append((message.log_time, ros))
    return side, msgs


def test_scan_ranges_and_angles_equal_the_simulated_scan(run):
    side, msgs = run
    scans = msgs["/robot_0/scan"]
    assert len(scans) >= 3
    by_time = {t: m for t, m in scans}
    for want in side["scans_robot0"]:
        m = by_time[want["stamp_ns"]]
        assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == want["stamp_ns"]
        assert len(m.ranges) == len(want["ranges"])
        for got, w in zip(m.ranges, want["ranges"]):
            if w is None:
                assert math.isinf(got) and got > 0  # REP-117: +inf = no return
            else:
                assert got == pytest.approx(w, abs=1e-6)
        assert m.angle_min == pytest.approx(want["angle_min"], abs=1e-6)
        assert m.angle_increment == pytest.approx(want["angle_increment"], abs=1e-6)
        assert m.range_max == pytest.approx(want["range_max"], abs=1e-5)


def test_odometry_and_ground_truth_equal_the_simulated_pose(run):
    side, msgs = run
    odom = dict(msgs["/robot_1/odom"])
    gt = dict(msgs["/robot_1/ground_truth_pose"])
    sx, sy, syaw = side["starts"][1]
    for p in side["poses_robot1"]:
        g = gt[p["t_ns"]].pose
        assert g.position.x == pytest.approx(p["x"], abs=1e-6)
        assert g.position.y == pytest.approx(p["y"], abs=1e-6)
        assert 2 * math.atan2(g.orientation.z, g.orientation.w) == pytest.approx(p["yaw"], abs=1e-6)
        # Odometry: the pose relative to the start (frame robot_1/odom).
        o = odom[p["t_ns"]].pose.pose
        dx, dy = p["x"] - sx, p["y"] - sy
        ex = math.cos(syaw) * dx + math.sin(syaw) * dy
        ey = -math.sin(syaw) * dx + math.cos(syaw) * dy
        assert o.position.x == pytest.approx(ex, abs=1e-6)
        assert o.position.y == pytest.approx(ey, abs=1e-6)
        assert odom[p["t_ns"]].header.frame_id == "robot_1/odom"


def test_maps_have_the_scenario_geometry(run):
    side, msgs = run
    want = side["map"]
    for topic in ["/map/prior", "/map/truth", "/map/current", "/map/combined"]:
        _, m = msgs[topic][-1]
        assert (m.info.width, m.info.height) == (want["width"], want["height"])
        assert m.info.resolution == pytest.approx(want["resolution"], abs=1e-6)
        assert m.info.origin.position.x == pytest.approx(want["origin_x"], abs=1e-6)
        assert m.info.origin.position.y == pytest.approx(want["origin_y"], abs=1e-6)
        assert len(m.data) == want["width"] * want["height"]
    # The current map fills in as the robots scan.
    first = sum(1 for v in msgs["/map/current"][0][1].data if v >= 0)
    last = sum(1 for v in msgs["/map/current"][-1][1].data if v >= 0)
    assert last > first >= 0


def test_tf_clock_and_shelves(run):
    side, msgs = run
    frames = {(t.header.frame_id, t.child_frame_id) for _, m in msgs["/tf"][:1] for t in m.transforms}
    for i in range(side["robots"]):
        assert ("map", f"robot_{i}/odom") in frames
        assert (f"robot_{i}/odom", f"robot_{i}/base_link") in frames
    static = {(t.header.frame_id, t.child_frame_id) for _, m in msgs["/tf_static"] for t in m.transforms}
    assert any(c.endswith("laser") or c.endswith("laser_link") for _, c in static)
    clocks = [m.clock.sec * 10**9 + m.clock.nanosec for _, m in msgs["/clock"]]
    assert clocks == sorted(clocks) and clocks[-1] == pytest.approx(20e9, abs=0.03e9)
    markers = [mk for mk in msgs["/shelves"][0][1].markers if mk.action != 3]
    assert len(markers) == side["shelves"]


def test_rosbags_anyreader_opens_the_run(run, physics_mcap):
    from rosbags.highlevel import AnyReader

    side, _ = run
    with AnyReader([physics_mcap]) as reader:
        conns = [c for c in reader.connections if c.topic == "/robot_0/scan"]
        assert conns and conns[0].msgtype == "sensor_msgs/msg/LaserScan"
        stamps = []
        for conn, t, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            stamps.append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
        assert side["scans_robot0"][0]["stamp_ns"] in stamps
