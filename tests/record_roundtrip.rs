//! The recorder's messages survive CDR and MCAP: every message type round-trips through the
//! `cdr` crate with the ROS 2 encapsulation; the byte layout matches XCDR1 alignment rules
//! computed by hand; a synthetic recording reads back through the `mcap` reader with the
//! values the generator wrote; two equal runs give equal bytes.

use std::collections::BTreeMap;
use std::path::Path as FsPath;
use std::path::PathBuf;

use orion_sim::record::msg::*;
use orion_sim::record::synthetic::SyntheticLoad;
use orion_sim::record::{
    schema, LidarParams, Pose2, RecordError, RecordInfo, Recorder, RecorderOptions, RobotStreams, METADATA_NAME,
};
use serde::de::DeserializeOwned;
use serde::Serialize;

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("orion_record_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn encode<T: Serialize>(m: &T) -> Vec<u8> {
    cdr::serialize::<_, _, cdr::CdrLe>(m, cdr::Infinite).unwrap()
}

fn roundtrip<T: Serialize + DeserializeOwned + PartialEq + std::fmt::Debug>(m: T) {
    let bytes = encode(&m);
    assert_eq!(&bytes[..4], &[0, 1, 0, 0], "CDR little-endian encapsulation header");
    let back: T = cdr::deserialize(&bytes).unwrap();
    assert_eq!(back, m);
}

fn header(sec: i32, frame: &str) -> Header {
    Header { stamp: Time { sec, nanosec: 123_456_789 }, frame_id: frame.into() }
}

fn marker(id: i32) -> Marker {
    Marker {
        header: header(3, "map"),
        ns: "shelves".into(),
        id,
        r#type: Marker::CUBE,
        action: Marker::ADD,
        pose: Pose::planar(1.0, 2.0, 0.3),
        scale: Vector3 { x: 1.0, y: 0.5, z: 2.0 },
        color: ColorRGBA { r: 0.5, g: 0.25, b: 0.125, a: 1.0 },
        lifetime: Duration { sec: 1, nanosec: 2 },
        frame_locked: true,
        points: vec![Point { x: 1.0, y: 2.0, z: 3.0 }],
        colors: vec![ColorRGBA { r: 1.0, g: 0.0, b: 0.0, a: 0.5 }],
        texture_resource: "t".into(),
        texture: CompressedImage { header: header(1, "cam"), format: "png".into(), data: vec![1, 2, 3] },
        uv_coordinates: vec![UVCoordinate { u: 0.25, v: 0.75 }],
        text: "shelf".into(),
        mesh_resource: String::new(),
        mesh_file: MeshFile { filename: "m.stl".into(), data: vec![9; 5] },
        mesh_use_embedded_materials: true,
    }
}

#[test]
fn every_message_type_round_trips_through_cdr() {
    roundtrip(Time { sec: 7, nanosec: 8 });
    roundtrip(Duration { sec: -1, nanosec: 5 });
    roundtrip(header(1, "robot_0/laser"));
    roundtrip(ColorRGBA { r: 0.1, g: 0.2, b: 0.3, a: 0.4 });
    roundtrip(Point { x: 1.0, y: -2.0, z: 3.5 });
    roundtrip(Vector3 { x: 1.0, y: -2.0, z: 3.5 });
    roundtrip(Quaternion::from_yaw(0.7));
    roundtrip(Pose::planar(1.0, 2.0, -0.4));
    let mut cov = [0.0; 36];
    for (i, c) in cov.iter_mut().enumerate() {
        *c = i as f64 * 0.5;
    }
    let twist = Twist { linear: Vector3 { x: 0.5, y: 0.0, z: 0.0 }, angular: Vector3 { x: 0.0, y: 0.0, z: 0.1 } };
    roundtrip(twist);
    roundtrip(PoseWithCovariance { pose: Pose::planar(1.0, 2.0, 3.0), covariance: Covariance(cov) });
    roundtrip(TwistWithCovariance { twist, covariance: Covariance(cov) });
    roundtrip(PoseStamped { header: header(2, "map"), pose: Pose::planar(4.0, 5.0, 6.0) });
    roundtrip(PointStamped { header: header(2, "map"), point: Point { x: 1.0, y: 2.0, z: 0.0 } });
    roundtrip(Transform::planar(1.0, 2.0, 0.5));
    let ts = TransformStamped {
        header: header(4, "map"),
        child_frame_id: "robot_0/odom".into(),
        transform: Transform::planar(1.0, 2.0, 0.5),
    };
    roundtrip(ts.clone());
    roundtrip(LaserScan {
        header: header(5, "robot_0/laser"),
        angle_min: -3.0,
        angle_max: 3.0,
        angle_increment: 0.01,
        time_increment: 0.0,
        scan_time: 0.1,
        range_min: 0.1,
        range_max: 12.0,
        ranges: vec![1.0, f32::INFINITY, 2.5, f32::NEG_INFINITY],
        intensities: vec![0.0, 1.0, 2.0, 3.0],
    });
    roundtrip(CompressedImage { header: header(1, "c"), format: "jpeg".into(), data: vec![0, 255] });
    roundtrip(Odometry {
        header: header(6, "robot_0/odom"),
        child_frame_id: "robot_0/base_link".into(),
        pose: PoseWithCovariance { pose: Pose::planar(1.0, 2.0, 3.0), covariance: Covariance(cov) },
        twist: TwistWithCovariance { twist, covariance: Covariance(cov) },
    });
    roundtrip(Path {
        header: header(7, "map"),
        poses: vec![
            PoseStamped { header: header(7, "map"), pose: Pose::planar(0.0, 0.0, 0.0) },
            PoseStamped { header: header(7, "map"), pose: Pose::planar(1.0, 0.0, 0.0) },
        ],
    });
    let info = MapMetaData {
        map_load_time: Time { sec: 1, nanosec: 0 },
        resolution: 0.05,
        width: 3,
        height: 2,
        origin: Pose::planar(-1.0, -2.0, 0.0),
    };
    roundtrip(info.clone());
    roundtrip(OccupancyGrid { header: header(8, "map"), info, data: vec![-1, 0, 100, 0, -1, 50] });
    roundtrip(TFMessage { transforms: vec![ts.clone(), ts] });
    roundtrip(Clock { clock: Time { sec: 9, nanosec: 10 } });
    roundtrip(UVCoordinate { u: 1.0, v: 2.0 });
    roundtrip(MeshFile { filename: "a".into(), data: vec![1] });
    roundtrip(marker(0));
    roundtrip(MarkerArray { markers: vec![marker(0), marker(1)] });
}

/// The XCDR1 layout of a `PointStamped` computed by hand: after the 4-byte encapsulation
/// header, i32 sec, u32 nanosec, u32 string length (with NUL), the bytes, the NUL, padding to
/// a multiple of 8 from the start of the payload, then three f64.
#[test]
fn point_stamped_byte_layout_follows_cdr_alignment() {
    let m = PointStamped { header: header(2, "map"), point: Point { x: 1.5, y: -2.0, z: 0.25 } };
    let bytes = encode(&m);
    let mut want = vec![0u8, 1, 0, 0];
    want.extend_from_slice(&2i32.to_le_bytes());
    want.extend_from_slice(&123_456_789u32.to_le_bytes());
    want.extend_from_slice(&4u32.to_le_bytes());
    want.extend_from_slice(b"map\0");
    // payload offset is now 16: already 8-aligned.
    for v in [1.5f64, -2.0, 0.25] {
        want.extend_from_slice(&v.to_le_bytes());
    }
    assert_eq!(bytes, want);

    // A 5-byte frame ("odom" + NUL) ends the string at payload offset 17: pad to 24.
    let m = PointStamped { header: header(2, "odom"), point: Point { x: 1.0, y: 0.0, z: 0.0 } };
    let bytes = encode(&m);
    assert_eq!(bytes.len(), 4 + 24 + 24);
    assert_eq!(&bytes[4 + 17..4 + 24], &[0; 7]);
    assert_eq!(&bytes[4 + 24..4 + 32], &1.0f64.to_le_bytes());
}

fn read(path: &FsPath) -> Vec<u8> {
    std::fs::read(path).unwrap()
}

/// Every message of a file, decoded per topic.
struct Decoded {
    by_topic: BTreeMap<String, Vec<(u64, Vec<u8>)>>,
}

fn decode_all(bytes: &[u8]) -> Decoded {
    let mut by_topic: BTreeMap<String, Vec<(u64, Vec<u8>)>> = BTreeMap::new();
    for m in mcap::MessageStream::new(bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.channel.message_encoding, "cdr");
        let schema = m.channel.schema.as_ref().expect("every channel has a schema");
        assert_eq!(schema.encoding, "ros2msg");
        assert_eq!(m.log_time, m.publish_time);
        by_topic.entry(m.channel.topic.clone()).or_default().push((m.log_time, m.data.into_owned()));
    }
    Decoded { by_topic }
}

impl Decoded {
    fn msgs<T: DeserializeOwned>(&self, topic: &str) -> Vec<(u64, T)> {
        self.by_topic
            .get(topic)
            .unwrap_or_else(|| panic!("no messages on {topic}"))
            .iter()
            .map(|(t, d)| (*t, cdr::deserialize(d).unwrap()))
            .collect()
    }
}

#[test]
fn synthetic_recording_reads_back_with_the_values_written() {
    let dir = tmp_dir("readback");
    let load = SyntheticLoad::small();
    let path = dir.join("run.mcap");
    let summary = load.record(&path, &RecorderOptions::default()).unwrap();
    let bytes = read(&path);

    // Header: ros2 profile, fixed library string.
    let mut records = mcap::read::LinearReader::new(&bytes).unwrap();
    match records.next().unwrap().unwrap() {
        mcap::records::Record::Header(h) => {
            assert_eq!(h.profile, "ros2");
            assert_eq!(h.library, orion_sim::record::LIBRARY);
        }
        other => panic!("first record is {other:?}"),
    }
    let mut metadata = BTreeMap::new();
    for r in records {
        if let mcap::records::Record::Metadata(m) = r.unwrap() {
            metadata.insert(m.name.clone(), m.metadata);
        }
    }
    let ours = &metadata[METADATA_NAME];
    assert_eq!(ours["seed"], "42");
    assert_eq!(ours["world_hash"], "synthetic-0001");
    assert_eq!(ours["crate_version"], env!("CARGO_PKG_VERSION"));
    assert!(ours["scenario"].contains("robots = 3"));
    let bag = &metadata["rosbag2"];
    assert!(bag["serialized_metadata"].contains("storage_identifier: mcap"));

    // Summary: Statistics present and consistent with what the generator sent.
    let s = mcap::Summary::read(&bytes).unwrap().expect("summary section");
    let stats = s.stats.expect("Statistics record");
    let robots = load.robots as u64;
    let ticks = load.ticks;
    let scans = ticks.div_ceil(load.scan_every);
    let maps = ticks.div_ceil(load.map_every);
    // clock + tf per tick, tf_static once, shelves once, 4 maps per map tick; per robot:
    // odom + truth per tick, scan + way_point per scan tick, plan per map tick.
    let expected = 2 * ticks + 2 + 4 * maps + robots * (2 * ticks + 2 * scans + maps);
    assert_eq!(stats.message_count, expected);
    assert_eq!(summary.message_count, expected);
    assert!(stats.chunk_count >= 1);
    assert_eq!(stats.channel_count as usize, 8 + 5 * load.robots);
    assert_eq!(stats.message_start_time, 0);
    assert_eq!(stats.message_end_time, (ticks - 1) * load.tick_ns());
    for ch in s.channels.values() {
        let schema = ch.schema.as_ref().unwrap();
        assert!(schema.name.contains("/msg/"), "{}", schema.name);
        let text = std::str::from_utf8(&schema.data).unwrap();
        let ty = schema.name.replace("/msg/", "/");
        assert_eq!(text, schema::full_definition(&ty));
        assert!(ch.metadata.contains_key("offered_qos_profiles"));
    }

    let d = decode_all(&bytes);
    let scans0: Vec<(u64, LaserScan)> = d.msgs("/robot_1/scan");
    assert_eq!(scans0.len() as u64, scans);
    let lidar = load.lidar();
    for (s_idx, (t, scan)) in scans0.iter().enumerate() {
        assert_eq!(*t, s_idx as u64 * load.scan_every * load.tick_ns());
        assert_eq!(Time::from_ns(*t), scan.header.stamp);
        assert_eq!(scan.header.frame_id, "robot_1/laser");
        assert_eq!(scan.angle_min, lidar.angle_min);
        assert_eq!(scan.angle_increment, lidar.angle_increment);
        assert_eq!(scan.ranges.len(), load.beams);
        for (j, r) in scan.ranges.iter().enumerate() {
            let want = SyntheticLoad::range(1, s_idx as u64, j);
            assert_eq!(r.to_bits(), want.to_bits(), "scan {s_idx} beam {j}");
        }
        assert!(scan.ranges.iter().any(|r| r.is_infinite() && *r > 0.0));
    }

    let odom: Vec<(u64, Odometry)> = d.msgs("/robot_2/odom");
    assert_eq!(odom.len() as u64, ticks);
    for (k, (_, o)) in odom.iter().enumerate() {
        let p = SyntheticLoad::odom_pose(2, k as u64);
        assert_eq!(o.header.frame_id, "robot_2/odom");
        assert_eq!(o.child_frame_id, "robot_2/base_link");
        assert_eq!(o.pose.pose.position.x, p.x);
        assert_eq!(o.pose.pose.position.y, p.y);
        assert!((o.pose.pose.orientation.yaw() - p.yaw).abs() < 1e-12);
        assert_eq!(o.pose.covariance.0[0], 0.01);
        assert_eq!(o.pose.covariance.0[35], 0.001);
        assert_eq!(o.twist.twist.linear.x, 0.5);
        assert_eq!(o.twist.covariance.0[35], 0.002);
    }

    let truth: Vec<(u64, PoseStamped)> = d.msgs("/robot_2/ground_truth_pose");
    let p = SyntheticLoad::odom_pose(2, 10);
    assert_eq!(truth[10].1.header.frame_id, "map");
    assert_eq!(truth[10].1.pose.position.x, p.x + 0.1);

    let tf: Vec<(u64, TFMessage)> = d.msgs("/tf");
    assert_eq!(tf.len() as u64, ticks);
    let frames: Vec<(&str, &str)> =
        tf[0].1.transforms.iter().map(|t| (t.header.frame_id.as_str(), t.child_frame_id.as_str())).collect();
    assert_eq!(
        frames,
        [
            ("map", "robot_0/odom"),
            ("robot_0/odom", "robot_0/base_link"),
            ("map", "robot_1/odom"),
            ("robot_1/odom", "robot_1/base_link"),
            ("map", "robot_2/odom"),
            ("robot_2/odom", "robot_2/base_link"),
        ]
    );
    let st: Vec<(u64, TFMessage)> = d.msgs("/tf_static");
    assert_eq!(st.len(), 1);
    assert_eq!(st[0].1.transforms[2].header.frame_id, "robot_2/base_link");
    assert_eq!(st[0].1.transforms[2].child_frame_id, "robot_2/laser");
    assert_eq!(st[0].1.transforms[2].transform.translation.x, 0.1);

    for (n, topic) in ["/map/prior", "/map/truth", "/map/current", "/map/combined"].iter().enumerate() {
        let maps_n: Vec<(u64, OccupancyGrid)> = d.msgs(topic);
        assert_eq!(maps_n.len() as u64, maps);
        for (m, (_, g)) in maps_n.iter().enumerate() {
            assert_eq!((g.info.width, g.info.height), (load.map_width, load.map_height));
            assert_eq!(g.info.resolution, 0.1);
            assert_eq!((g.info.origin.position.x, g.info.origin.position.y), (-1.0, -2.0));
            assert_eq!(g.header.frame_id, "map");
            for (c, v) in g.data.iter().enumerate() {
                assert_eq!(*v, SyntheticLoad::map_cell(n, c, m as u64));
            }
        }
    }

    let shelves: Vec<(u64, MarkerArray)> = d.msgs("/shelves");
    assert_eq!(shelves.len(), 1);
    let markers = &shelves[0].1.markers;
    assert_eq!(markers.len(), 1 + load.shelves);
    assert_eq!(markers[0].action, Marker::DELETEALL);
    for (q, m) in markers[1..].iter().enumerate() {
        let s = SyntheticLoad::shelf(q);
        assert_eq!(m.r#type, Marker::CUBE);
        assert_eq!(m.id, q as i32);
        assert_eq!(m.pose.position.x, s.center.x);
        assert_eq!(m.pose.position.z, 1.0);
        assert_eq!(m.scale.z, 2.0);
    }

    let wp: Vec<(u64, PointStamped)> = d.msgs("/robot_0/way_point");
    assert_eq!(wp[1].1.point.x, SyntheticLoad::odom_pose(0, load.scan_every).x + 1.0);
    let plans: Vec<(u64, Path)> = d.msgs("/robot_0/plan");
    assert_eq!(plans[0].1.poses.len(), 3);
    assert!((plans[0].1.poses[1].pose.orientation.yaw() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    let clock: Vec<(u64, Clock)> = d.msgs("/clock");
    assert_eq!(clock[7].1.clock, Time::from_ns(7 * load.tick_ns()));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn equal_runs_give_byte_identical_files() {
    let dir = tmp_dir("determinism");
    let load = SyntheticLoad::small();
    let opts = RecorderOptions { chunk_size: 32 * 1024, ..Default::default() };
    // Same file name in two directories: the name is part of the bag metadata.
    for sub in ["a", "b", "c"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
    }
    load.record(&dir.join("a/run.mcap"), &opts).unwrap();
    load.record(&dir.join("b/run.mcap"), &opts).unwrap();
    let (a, b) = (read(&dir.join("a/run.mcap")), read(&dir.join("b/run.mcap")));
    assert!(a.len() > 10_000);
    assert!(a == b, "two runs with the same inputs differ");
    // And the comparison can fail: one tick less changes the file.
    let mut other = load.clone();
    other.ticks -= 1;
    other.record(&dir.join("c/run.mcap"), &opts).unwrap();
    assert!(read(&dir.join("c/run.mcap")) != a);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bag_directory_layout_has_metadata_yaml_and_numbered_file() {
    let dir = tmp_dir("bagdir");
    let bag = dir.join("runbag");
    let summary = SyntheticLoad::small().record(&bag, &RecorderOptions::default()).unwrap();
    assert_eq!(summary.mcap_path, bag.join("runbag_0.mcap"));
    let yaml = std::fs::read_to_string(bag.join("metadata.yaml")).unwrap();
    assert!(yaml.starts_with("rosbag2_bagfile_information:\n  version: 9\n"));
    assert!(yaml.contains("  relative_file_paths:\n    - \"runbag_0.mcap\"\n"));
    assert!(yaml.contains(&format!("  message_count: {}\n", summary.message_count)));
    let scan_count = summary.topics.iter().find(|(t, _)| t == "/robot_0/scan").unwrap().1;
    assert!(yaml.contains("name: \"/robot_0/scan\"\n        type: \"sensor_msgs/msg/LaserScan\"\n"));
    assert_eq!(scan_count, 20);
    let _ = std::fs::remove_dir_all(&dir);
}

fn one_robot() -> Vec<RobotStreams> {
    vec![RobotStreams {
        name: "robot_0".into(),
        lidar: LidarParams {
            angle_min: 0.0,
            angle_increment: 0.1,
            beams: 4,
            time_increment: 0.0,
            scan_time: 0.1,
            range_min: 0.1,
            range_max: 10.0,
        },
        laser_mount: Pose2::default(),
    }]
}

#[test]
fn misuse_is_an_error_not_a_panic() {
    let dir = tmp_dir("misuse");
    let mut rec =
        Recorder::create(&dir.join("x.mcap"), &one_robot(), &RecordInfo::default(), &RecorderOptions::default())
            .unwrap();
    assert!(matches!(rec.scan(0, 0, &[1.0; 3], &[]), Err(RecordError::ScanLength { got: 3, expected: 4, .. })));
    assert!(matches!(rec.scan(0, 0, &[1.0; 4], &[1.0]), Err(RecordError::IntensityLength { .. })));
    assert!(matches!(rec.odom(1, 0, &Default::default()), Err(RecordError::NoSuchRobot { robot: 1, count: 1 })));
    assert!(matches!(rec.tf(0, &[]), Err(RecordError::TfCount { got: 0, expected: 1 })));
    rec.scan(0, 5, &[1.0; 4], &[]).unwrap();
    let s = rec.finish().unwrap();
    assert_eq!(s.message_count, 2, "tf_static + one scan");

    let mut two = one_robot();
    two.push(two[0].clone());
    let opts = RecorderOptions::default();
    let info = RecordInfo::default();
    assert!(matches!(
        Recorder::create(&dir.join("y.mcap"), &two, &info, &opts),
        Err(RecordError::RobotName { why: "used twice", .. })
    ));
    two[1].name = "robot 1".into();
    assert!(matches!(
        Recorder::create(&dir.join("y.mcap"), &two, &info, &opts),
        Err(RecordError::RobotName { why: "not a ROS name token", .. })
    ));

    // An output path in a missing directory is bad input: the error chain holds InputError.
    let bad = dir.join("no/such/dir/x.mcap");
    let err = match Recorder::create(&bad, &one_robot(), &RecordInfo::default(), &RecorderOptions::default()) {
        Err(e) => e,
        Ok(_) => panic!("created a file in a missing directory"),
    };
    let err = anyhow::Error::from(err);
    assert!(err.chain().any(|e| e.downcast_ref::<orion_sim::error::InputError>().is_some()));
    let shown = format!("{err:#}");
    assert!(shown.contains("no/such/dir/x.mcap"), "{shown}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn reference_code_maps_become_ros_occupancy() {
    use orion_sim::map::{codes, Grid, MapInfo};
    use orion_sim::record::MapTopic;
    let dir = tmp_dir("codes");
    let path = dir.join("codes.mcap");
    let mut rec = Recorder::create(&path, &one_robot(), &RecordInfo::default(), &RecorderOptions::default()).unwrap();
    let mut grid = Grid::filled(3, 2, codes::FREE);
    grid.set(1, 0, codes::OCCUPIED);
    grid.set(2, 0, codes::UNKNOWN);
    grid.set(0, 1, codes::FALSE_POSITIVE);
    grid.set(1, 1, codes::FALSE_NEGATIVE);
    grid.set(2, 1, 17); // not a reference code
    let map = MapInfo { grid, origin_x: 0.5, origin_y: -1.5, cell_size: 0.25 };
    rec.map_codes(MapTopic::Combined, 2_500_000_000, &map).unwrap();
    let bad = MapInfo { grid: Grid { width: 3, height: 2, data: vec![0; 5] }, ..map.clone() };
    assert!(matches!(rec.map_codes(MapTopic::Current, 0, &bad), Err(RecordError::GridSize { len: 5, .. })));
    rec.finish().unwrap();
    let d = decode_all(&read(&path));
    let grids: Vec<(u64, OccupancyGrid)> = d.msgs("/map/combined");
    assert_eq!(grids.len(), 1);
    let (t, g) = &grids[0];
    assert_eq!(*t, 2_500_000_000);
    assert_eq!(g.header.stamp, Time { sec: 2, nanosec: 500_000_000 });
    assert_eq!((g.info.width, g.info.height, g.info.resolution), (3, 2, 0.25));
    assert_eq!((g.info.origin.position.x, g.info.origin.position.y), (0.5, -1.5));
    assert_eq!(g.data, vec![0, 100, -1, 25, 75, -1]);
    assert!(!d.by_topic.contains_key("/map/current"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn quaternion_yaw_and_time_conversions_invert() {
    for yaw in [-3.1, -1.0, 0.0, 0.5, 3.1] {
        assert!((Quaternion::from_yaw(yaw).yaw() - yaw).abs() < 1e-12);
    }
    let q = Quaternion::from_yaw(std::f64::consts::FRAC_PI_2);
    assert!((q.z - 0.5f64.sqrt()).abs() < 1e-15 && (q.w - 0.5f64.sqrt()).abs() < 1e-15);
    for ns in [0u64, 1, 999_999_999, 1_000_000_000, 123_456_789_012] {
        assert_eq!(Time::from_ns(ns).to_ns(), ns);
    }
    assert_eq!(Time::from_ns(1_500_000_000), Time { sec: 1, nanosec: 500_000_000 });
    assert_eq!(orion_sim::record::secs_to_ns(1.25), 1_250_000_000);
    assert_eq!(orion_sim::record::secs_to_ns(-1.0), 0);
}
