//! The MCAP writer of a run, in the ROS 2 profile: every channel is registered once at
//! creation (stable ids), messages are CDR-encoded into one reused buffer, and all times are
//! sim time in nanoseconds.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};
use serde::Serialize;

use super::error::RecordError;
use super::info::{bag_metadata_yaml, RecordInfo, TopicCount, METADATA_NAME};
use super::inputs::{GridView, MapTopic, OdomSample, Pose2, RobotStreams, RobotTf, ShelfBox};
use super::msg::{
    Clock, ColorRGBA, Covariance, Header, LaserScan, MapMetaData, Marker, MarkerArray, OccupancyGrid, Odometry,
    Path as PathMsg, Point, PointStamped, Pose, PoseStamped, RosMessage, TFMessage, Time, Transform, TransformStamped,
    Twist, Vector3,
};
use super::qos::Qos;
use super::schema::{full_definition, schema_name};
use crate::error::InputError;
use crate::map::MapInfo;

/// The frame all world-fixed data is expressed in (REP-105).
pub const MAP_FRAME: &str = "map";

/// The MCAP header's library string: fixed, so that equal runs give equal bytes.
pub const LIBRARY: &str = concat!("orion-sim ", env!("CARGO_PKG_VERSION"));

/// Writer settings.
#[derive(Clone, Debug)]
pub struct RecorderOptions {
    /// Uncompressed bytes after which a chunk is closed and written out. A process that is
    /// killed loses at most the open chunk, so this bounds the loss; smaller chunks compress
    /// a little worse.
    pub chunk_size: u64,
    /// zstd level (0: zstd's default, 3).
    pub zstd_level: u32,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        RecorderOptions { chunk_size: 512 * 1024, zstd_level: 0 }
    }
}

/// What [`Recorder::finish`] reports.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordSummary {
    /// The `.mcap` file written.
    pub mcap_path: PathBuf,
    /// `metadata.yaml`, when the recording is a bag directory.
    pub metadata_yaml: Option<PathBuf>,
    pub message_count: u64,
    pub chunk_count: u32,
    /// Bytes of CDR payload written (before compression).
    pub payload_bytes: u64,
    /// Size of the finished file.
    pub file_bytes: u64,
    /// (topic, messages) in channel-id order.
    pub topics: Vec<(String, u64)>,
}

struct Channel {
    id: u16,
    topic: String,
    type_name: &'static str,
    qos: Qos,
    sequence: u32,
}

/// The writer, the reused encode buffer and the per-channel counters.
struct Sink {
    writer: Writer<BufWriter<File>>,
    buf: Vec<u8>,
    channels: Vec<Channel>,
    counts: Vec<u64>,
    payload_bytes: u64,
    bounds: Option<(u64, u64)>,
}

impl Sink {
    fn add_channel<M: RosMessage>(&mut self, topic: String, qos: Qos) -> Result<usize, RecordError> {
        let schema_id =
            self.writer.add_schema(&schema_name(M::TYPE), "ros2msg", full_definition(M::TYPE).as_bytes())?;
        let mut metadata = std::collections::BTreeMap::new();
        metadata.insert("offered_qos_profiles".to_string(), qos.yaml(0));
        let id = self.writer.add_channel(schema_id, &topic, "cdr", &metadata)?;
        self.channels.push(Channel { id, topic, type_name: M::TYPE, qos, sequence: 0 });
        self.counts.push(0);
        Ok(self.channels.len() - 1)
    }

    fn write<M: Serialize>(&mut self, ch: usize, t_ns: u64, msg: &M) -> Result<(), RecordError> {
        self.buf.clear();
        cdr::serialize_into::<_, _, _, cdr::CdrLe>(&mut self.buf, msg, cdr::Infinite)?;
        let channel = &mut self.channels[ch];
        channel.sequence = channel.sequence.wrapping_add(1);
        let header =
            MessageHeader { channel_id: channel.id, sequence: channel.sequence, log_time: t_ns, publish_time: t_ns };
        self.writer.write_to_known_channel(&header, &self.buf)?;
        self.counts[ch] += 1;
        self.payload_bytes += self.buf.len() as u64;
        self.bounds = Some(match self.bounds {
            None => (t_ns, t_ns),
            Some((a, b)) => (a.min(t_ns), b.max(t_ns)),
        });
        Ok(())
    }
}

/// One robot's channels, frame names and reused messages.
struct RobotState {
    streams: RobotStreams,
    odom_frame: String,
    base_frame: String,
    laser_frame: String,
    scan_ch: usize,
    odom_ch: usize,
    truth_ch: usize,
    way_point_ch: usize,
    plan_ch: usize,
    scan: LaserScan,
    odom: Odometry,
    truth: PoseStamped,
    way_point: PointStamped,
    plan: PathMsg,
}

/// Records one run into an MCAP file that rosbag2, rosbags, Foxglove and the `mcap` readers
/// open as ROS 2 data.
///
/// Topics: `/clock`, `/tf`, `/tf_static`, `/map/{prior,truth,current,combined}`, `/shelves`,
/// and per robot `/NAME/{scan,odom,ground_truth_pose,way_point,plan}`. Frames: `map`, and per
/// robot `NAME/odom → NAME/base_link → NAME/laser` (REP-105 with a per-robot prefix).
///
/// A path ending in `.mcap` gives that single file (rosbags and `ros2 bag` open a bare MCAP
/// file; the bag metadata travels inside it as the `rosbag2` Metadata record). Any other path
/// is a rosbag2 bag directory: `PATH/NAME_0.mcap` plus `PATH/metadata.yaml`.
pub struct Recorder {
    sink: Sink,
    mcap_path: PathBuf,
    bag_dir: Option<PathBuf>,
    info: RecordInfo,
    robots: Vec<RobotState>,
    clock_ch: usize,
    tf_ch: usize,
    tf_static_ch: usize,
    shelves_ch: usize,
    map_ch: [usize; 4],
    tf: TFMessage,
    map: OccupancyGrid,
    shelves: MarkerArray,
}

/// A ROS name token: a letter, then letters, digits or underscores.
pub fn is_ros_name_token(n: &str) -> bool {
    n.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Robot names become topic namespaces and frame prefixes: each must be a ROS name token
/// (a letter, then letters, digits or underscores) and unique, or two robots would share
/// channels.
fn validate_names(robots: &[RobotStreams]) -> Result<(), RecordError> {
    let mut seen = std::collections::HashSet::new();
    for r in robots {
        let n = &r.name;
        if !is_ros_name_token(n) {
            return Err(RecordError::RobotName { name: n.clone(), why: "not a ROS name token" });
        }
        if !seen.insert(n.as_str()) {
            return Err(RecordError::RobotName { name: n.clone(), why: "used twice" });
        }
    }
    Ok(())
}

fn pose_of(p: Pose2) -> Pose {
    Pose::planar(p.x, p.y, p.yaw)
}

/// Checks a recording path before anything runs: a `.mcap` path must not be a folder; any
/// other path is a bag folder, which must be new, empty, or an earlier recording (only
/// `metadata.yaml` and `.mcap` files in it), so that recording never mixes into a folder of
/// other files.
pub fn check_record_path(path: &Path) -> Result<(), InputError> {
    let is_file = path.extension().is_some_and(|e| e == "mcap");
    if is_file {
        if path.is_dir() {
            return Err(InputError::new(path, "is a folder; a .mcap file path or a bag folder is expected"));
        }
        return Ok(());
    }
    if path.exists() && !path.is_dir() {
        return Err(InputError::new(
            path,
            "is a file, not a bag folder (a path ending in .mcap records one MCAP file)",
        ));
    }
    let Ok(entries) = std::fs::read_dir(path) else { return Ok(()) };
    for e in entries.flatten() {
        let name = e.file_name();
        let name = name.to_string_lossy();
        let recording =
            e.file_type().is_ok_and(|t| t.is_file()) && (name == "metadata.yaml" || name.ends_with(".mcap"));
        if !recording {
            return Err(InputError::new(
                path,
                format!(
                    "holds `{name}`, which is not part of a recording: record into a new or empty folder, \
                     an earlier recording, or FILE.mcap"
                ),
            ));
        }
    }
    Ok(())
}

impl Recorder {
    /// Creates the file (or bag directory), writes the header, the `orion-sim` Metadata
    /// record and `/tf_static` (at t = 0), and registers every channel.
    pub fn create(
        path: &Path,
        robots: &[RobotStreams],
        info: &RecordInfo,
        options: &RecorderOptions,
    ) -> Result<Recorder, RecordError> {
        validate_names(robots)?;
        check_record_path(path)?;
        let is_file = path.extension().is_some_and(|e| e == "mcap");
        let (mcap_path, bag_dir) = if is_file {
            (path.to_path_buf(), None)
        } else {
            std::fs::create_dir_all(path).map_err(|e| InputError::new(path, e.to_string()))?;
            let name =
                path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "recording".to_string());
            (path.join(format!("{name}_0.mcap")), Some(path.to_path_buf()))
        };
        let file = File::create(&mcap_path).map_err(|e| InputError::new(&mcap_path, e.to_string()))?;
        let writer = WriteOptions::new()
            .profile("ros2")
            .library(LIBRARY)
            .compression(Some(Compression::Zstd))
            .compression_level(options.zstd_level)
            // One thread: the output is then a pure function of the input, and compression
            // does not compete with the simulation for cores.
            .compression_threads(0)
            .chunk_size(Some(options.chunk_size))
            // Buffer each chunk and write it whole: the file then only ever ends in complete
            // records plus at most one partial write, which stream readers stop at cleanly.
            .disable_seeking(true)
            .create(BufWriter::new(file))?;
        let mut sink = Sink {
            writer,
            buf: Vec::with_capacity(64 * 1024),
            channels: Vec::new(),
            counts: Vec::new(),
            payload_bytes: 0,
            bounds: None,
        };
        sink.writer.write_metadata(&Metadata { name: METADATA_NAME.to_string(), metadata: info.to_map() })?;

        let clock_ch = sink.add_channel::<Clock>("/clock".into(), Qos::Reliable)?;
        let tf_ch = sink.add_channel::<TFMessage>("/tf".into(), Qos::Tf)?;
        let tf_static_ch = sink.add_channel::<TFMessage>("/tf_static".into(), Qos::Latched)?;
        let mut map_ch = [0; 4];
        for m in MapTopic::ALL {
            map_ch[m.index()] = sink.add_channel::<OccupancyGrid>(m.topic().into(), Qos::Latched)?;
        }
        let shelves_ch = sink.add_channel::<MarkerArray>("/shelves".into(), Qos::Latched)?;

        let mut states = Vec::with_capacity(robots.len());
        for r in robots {
            let ns = &r.name;
            let odom_frame = format!("{ns}/odom");
            let base_frame = format!("{ns}/base_link");
            let laser_frame = format!("{ns}/laser");
            let scan_ch = sink.add_channel::<LaserScan>(format!("/{ns}/scan"), Qos::SensorData)?;
            let odom_ch = sink.add_channel::<Odometry>(format!("/{ns}/odom"), Qos::Reliable)?;
            let truth_ch = sink.add_channel::<PoseStamped>(format!("/{ns}/ground_truth_pose"), Qos::Reliable)?;
            let way_point_ch = sink.add_channel::<PointStamped>(format!("/{ns}/way_point"), Qos::Reliable)?;
            let plan_ch = sink.add_channel::<PathMsg>(format!("/{ns}/plan"), Qos::Reliable)?;
            let l = &r.lidar;
            let scan = LaserScan {
                header: Header::new(0, laser_frame.clone()),
                angle_min: l.angle_min,
                angle_max: l.angle_max(),
                angle_increment: l.angle_increment,
                time_increment: l.time_increment,
                scan_time: l.scan_time,
                range_min: l.range_min,
                range_max: l.range_max,
                ranges: Vec::with_capacity(l.beams),
                intensities: Vec::new(),
            };
            let odom = Odometry {
                header: Header::new(0, odom_frame.clone()),
                child_frame_id: base_frame.clone(),
                ..Default::default()
            };
            states.push(RobotState {
                streams: r.clone(),
                truth: PoseStamped { header: Header::new(0, MAP_FRAME), ..Default::default() },
                way_point: PointStamped { header: Header::new(0, MAP_FRAME), ..Default::default() },
                plan: PathMsg { header: Header::new(0, MAP_FRAME), poses: Vec::new() },
                odom_frame,
                base_frame,
                laser_frame,
                scan_ch,
                odom_ch,
                truth_ch,
                way_point_ch,
                plan_ch,
                scan,
                odom,
            });
        }

        let mut rec = Recorder {
            sink,
            mcap_path,
            bag_dir,
            info: info.clone(),
            robots: states,
            clock_ch,
            tf_ch,
            tf_static_ch,
            shelves_ch,
            map_ch,
            tf: TFMessage::default(),
            map: OccupancyGrid::default(),
            shelves: MarkerArray::default(),
        };
        rec.tf_static(0)?;
        Ok(rec)
    }

    /// The `.mcap` file being written.
    pub fn mcap_path(&self) -> &Path {
        &self.mcap_path
    }

    /// Number of robots the recording was created for.
    pub fn robot_count(&self) -> usize {
        self.robots.len()
    }

    fn robot(&mut self, robot: usize) -> Result<&mut RobotState, RecordError> {
        let count = self.robots.len();
        self.robots.get_mut(robot).ok_or(RecordError::NoSuchRobot { robot, count })
    }

    /// `/clock` at `t_ns`.
    pub fn clock(&mut self, t_ns: u64) -> Result<(), RecordError> {
        let msg = Clock { clock: Time::from_ns(t_ns) };
        self.sink.write(self.clock_ch, t_ns, &msg)
    }

    /// `/NAME/scan`: `ranges` has one value per beam (REP-117: `f32::INFINITY` where a beam
    /// has no return); `intensities` is empty or one per beam.
    pub fn scan(&mut self, robot: usize, t_ns: u64, ranges: &[f32], intensities: &[f32]) -> Result<(), RecordError> {
        let r = self.robot(robot)?;
        let expected = r.streams.lidar.beams;
        if ranges.len() != expected {
            return Err(RecordError::ScanLength { robot, got: ranges.len(), expected });
        }
        if !intensities.is_empty() && intensities.len() != expected {
            return Err(RecordError::IntensityLength { robot, got: intensities.len(), expected });
        }
        r.scan.header.stamp = Time::from_ns(t_ns);
        r.scan.ranges.clear();
        r.scan.ranges.extend_from_slice(ranges);
        r.scan.intensities.clear();
        r.scan.intensities.extend_from_slice(intensities);
        let ch = r.scan_ch;
        self.sink.write(ch, t_ns, &self.robots[robot].scan)
    }

    /// `/NAME/odom`: pose in `NAME/odom`, twist in `NAME/base_link`.
    pub fn odom(&mut self, robot: usize, t_ns: u64, s: &OdomSample) -> Result<(), RecordError> {
        let r = self.robot(robot)?;
        let m = &mut r.odom;
        m.header.stamp = Time::from_ns(t_ns);
        m.pose.pose = pose_of(s.pose);
        m.pose.covariance = Covariance::diagonal([s.pose_var[0], s.pose_var[1], 0.0, 0.0, 0.0, s.pose_var[2]]);
        m.twist.twist =
            Twist { linear: Vector3 { x: s.v, y: 0.0, z: 0.0 }, angular: Vector3 { x: 0.0, y: 0.0, z: s.w } };
        m.twist.covariance = Covariance::diagonal([s.twist_var[0], 0.0, 0.0, 0.0, 0.0, s.twist_var[1]]);
        let ch = r.odom_ch;
        self.sink.write(ch, t_ns, &self.robots[robot].odom)
    }

    /// `/NAME/ground_truth_pose`: the simulator's true pose in `map`.
    pub fn ground_truth(&mut self, robot: usize, t_ns: u64, pose: Pose2) -> Result<(), RecordError> {
        let r = self.robot(robot)?;
        r.truth.header.stamp = Time::from_ns(t_ns);
        r.truth.pose = pose_of(pose);
        let ch = r.truth_ch;
        self.sink.write(ch, t_ns, &self.robots[robot].truth)
    }

    /// `/NAME/way_point`: the waypoint the planner chose, in `map`.
    pub fn way_point(&mut self, robot: usize, t_ns: u64, x: f64, y: f64) -> Result<(), RecordError> {
        let r = self.robot(robot)?;
        r.way_point.header.stamp = Time::from_ns(t_ns);
        r.way_point.point = Point { x, y, z: 0.0 };
        let ch = r.way_point_ch;
        self.sink.write(ch, t_ns, &self.robots[robot].way_point)
    }

    /// `/NAME/plan`: the planned path through `points` (map frame); each pose faces the next
    /// point, the last keeps the heading of the final segment.
    pub fn plan(&mut self, robot: usize, t_ns: u64, points: &[(f64, f64)]) -> Result<(), RecordError> {
        let r = self.robot(robot)?;
        let stamp = Time::from_ns(t_ns);
        r.plan.header.stamp = stamp;
        r.plan.poses.clear();
        let mut yaw = 0.0;
        for (i, &(x, y)) in points.iter().enumerate() {
            if let Some(&(nx, ny)) = points.get(i + 1) {
                if nx != x || ny != y {
                    yaw = (ny - y).atan2(nx - x);
                }
            }
            r.plan.poses.push(PoseStamped {
                header: Header { stamp, frame_id: MAP_FRAME.to_string() },
                pose: Pose::planar(x, y, yaw),
            });
        }
        let ch = r.plan_ch;
        self.sink.write(ch, t_ns, &self.robots[robot].plan)
    }

    /// `/tf`: for every robot (in order) `map → NAME/odom` and `NAME/odom → NAME/base_link`.
    pub fn tf(&mut self, t_ns: u64, links: &[RobotTf]) -> Result<(), RecordError> {
        if links.len() != self.robots.len() {
            return Err(RecordError::TfCount { got: links.len(), expected: self.robots.len() });
        }
        let stamp = Time::from_ns(t_ns);
        let need = 2 * links.len();
        if self.tf.transforms.len() != need {
            self.tf.transforms.clear();
            for r in &self.robots {
                for (parent, child) in [(MAP_FRAME, &r.odom_frame), (r.odom_frame.as_str(), &r.base_frame)] {
                    self.tf.transforms.push(TransformStamped {
                        header: Header { stamp, frame_id: parent.to_string() },
                        child_frame_id: child.clone(),
                        transform: Transform::default(),
                    });
                }
            }
        }
        for (i, l) in links.iter().enumerate() {
            for (k, p) in [l.map_to_odom, l.odom_to_base].into_iter().enumerate() {
                let t = &mut self.tf.transforms[2 * i + k];
                t.header.stamp = stamp;
                t.transform = Transform::planar(p.x, p.y, p.yaw);
            }
        }
        self.sink.write(self.tf_ch, t_ns, &self.tf)
    }

    /// `/tf_static`: `NAME/base_link → NAME/laser` for every robot. [`Recorder::create`]
    /// publishes it at t = 0; call again only if a mount changes.
    pub fn tf_static(&mut self, t_ns: u64) -> Result<(), RecordError> {
        let stamp = Time::from_ns(t_ns);
        let msg = TFMessage {
            transforms: self
                .robots
                .iter()
                .map(|r| {
                    let m = r.streams.laser_mount;
                    TransformStamped {
                        header: Header { stamp, frame_id: r.base_frame.clone() },
                        child_frame_id: r.laser_frame.clone(),
                        transform: Transform::planar(m.x, m.y, m.yaw),
                    }
                })
                .collect(),
        };
        self.sink.write(self.tf_static_ch, t_ns, &msg)
    }

    /// `/map/...` from a grid already in ROS values. The caller decides when a map changed
    /// (see [`super::RateLimiter`]).
    pub fn map(&mut self, topic: MapTopic, t_ns: u64, grid: &GridView<'_>) -> Result<(), RecordError> {
        let cells = grid.width as usize * grid.height as usize;
        if grid.data.len() != cells {
            return Err(RecordError::GridSize {
                topic: topic.topic(),
                width: grid.width,
                height: grid.height,
                len: grid.data.len(),
            });
        }
        self.set_map_info(t_ns, grid.width, grid.height, grid.resolution, grid.origin_x, grid.origin_y);
        self.map.data.clear();
        self.map.data.extend_from_slice(grid.data);
        self.sink.write(self.map_ch[topic.index()], t_ns, &self.map)
    }

    /// `/map/...` from a grid of reference cell codes ([`super::ros_occupancy`] maps them).
    pub fn map_codes(&mut self, topic: MapTopic, t_ns: u64, map: &MapInfo) -> Result<(), RecordError> {
        let g = &map.grid;
        if g.data.len() != g.width * g.height {
            return Err(RecordError::GridSize {
                topic: topic.topic(),
                width: g.width as u32,
                height: g.height as u32,
                len: g.data.len(),
            });
        }
        self.set_map_info(t_ns, g.width as u32, g.height as u32, map.cell_size as f32, map.origin_x, map.origin_y);
        super::inputs::occupancy_from_codes(map, &mut self.map.data);
        self.sink.write(self.map_ch[topic.index()], t_ns, &self.map)
    }

    fn set_map_info(&mut self, t_ns: u64, width: u32, height: u32, res: f32, ox: f64, oy: f64) {
        self.map.header = Header { stamp: Time::from_ns(t_ns), frame_id: MAP_FRAME.to_string() };
        self.map.info = MapMetaData {
            map_load_time: Time::from_ns(t_ns),
            resolution: res,
            width,
            height,
            origin: Pose::planar(ox, oy, 0.0),
        };
    }

    /// `/shelves`: a DELETEALL marker (so removed or moved shelves disappear), then one CUBE
    /// per shelf (namespace `shelves`, id = index, standing on the floor).
    pub fn shelves(&mut self, t_ns: u64, shelves: &[ShelfBox]) -> Result<(), RecordError> {
        let header = Header { stamp: Time::from_ns(t_ns), frame_id: MAP_FRAME.to_string() };
        let markers = &mut self.shelves.markers;
        markers.clear();
        markers.push(Marker {
            header: header.clone(),
            ns: "shelves".into(),
            action: Marker::DELETEALL,
            ..Default::default()
        });
        for (i, s) in shelves.iter().enumerate() {
            let mut pose = pose_of(s.center);
            pose.position.z = 0.5 * s.height;
            markers.push(Marker {
                header: header.clone(),
                ns: "shelves".into(),
                id: i as i32,
                r#type: Marker::CUBE,
                action: Marker::ADD,
                pose,
                scale: Vector3 { x: s.size_x, y: s.size_y, z: s.height },
                color: ColorRGBA { r: 0.55, g: 0.35, b: 0.15, a: 1.0 },
                ..Default::default()
            });
        }
        self.sink.write(self.shelves_ch, t_ns, &self.shelves)
    }

    /// Messages written so far (all channels).
    pub fn message_count(&self) -> u64 {
        self.sink.counts.iter().sum()
    }

    /// Writes the `rosbag2` Metadata record, the summary (Statistics, indexes) and the footer;
    /// for a bag directory also `metadata.yaml`.
    pub fn finish(mut self) -> Result<RecordSummary, RecordError> {
        let file_name = self.mcap_path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let topics: Vec<TopicCount<'_>> = self
            .sink
            .channels
            .iter()
            .zip(&self.sink.counts)
            .map(|(c, &count)| TopicCount { topic: &c.topic, schema_name: schema_name(c.type_name), qos: c.qos, count })
            .collect();
        let inner = bag_metadata_yaml(&file_name, self.sink.bounds, &topics, &self.info, 0);
        let nested = bag_metadata_yaml(&file_name, self.sink.bounds, &topics, &self.info, 2);
        let summary_topics: Vec<(String, u64)> = topics.iter().map(|t| (t.topic.to_string(), t.count)).collect();
        drop(topics);
        let mut rosbag2 = std::collections::BTreeMap::new();
        rosbag2.insert("serialized_metadata".to_string(), inner);
        rosbag2.insert("ROS_DISTRO".to_string(), "jazzy".to_string());
        self.sink.writer.write_metadata(&Metadata { name: "rosbag2".into(), metadata: rosbag2 })?;
        let summary = self.sink.writer.finish()?;
        let stats = summary.stats.unwrap_or_default();
        let metadata_yaml = match &self.bag_dir {
            Some(dir) => {
                let p = dir.join("metadata.yaml");
                let mut f = File::create(&p)?;
                f.write_all(format!("rosbag2_bagfile_information:\n{nested}").as_bytes())?;
                Some(p)
            }
            None => None,
        };
        let file_bytes = std::fs::metadata(&self.mcap_path)?.len();
        Ok(RecordSummary {
            mcap_path: self.mcap_path.clone(),
            metadata_yaml,
            message_count: stats.message_count,
            chunk_count: stats.chunk_count,
            payload_bytes: self.sink.payload_bytes,
            file_bytes,
            topics: summary_topics,
        })
    }
}
