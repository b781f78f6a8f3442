//! A synthetic run with closed-form values, for the recorder's tests, the demo example and the
//! throughput benchmark. Every value is a simple function of (robot, tick) so that an
//! independent reader (the Python tests) can recompute what was written.
//!
//! Schedule: one tick every `1 / odom_hz` s (t_ns = k · tick_ns, tick_ns = round(1e9 /
//! odom_hz)). Every tick: `/clock`, `/tf`, and per robot `odom` and `ground_truth_pose`.
//! Every `scan_every` ticks: per robot `scan` and `way_point`. Every `map_every` ticks: the four
//! maps and per robot `plan`. At tick 0: `/shelves`. `/tf_static` comes from
//! [`Recorder::create`].
//!
//! Values, robot i, tick k, s = k / scan_every (scan number), m = k / map_every (map number):
//! - odom pose (x, y, yaw) = (1 + i + 0.01 k, 2 + 0.5 i, 0.1 i + 0.001 k), v = 0.5, w = 0.05,
//!   pose variances (0.01, 0.01, 0.001), twist variances (0.001, 0.002);
//! - map → odom = (0.05 i, -0.05 i, 0); ground truth = odom pose shifted by that;
//! - LiDAR: angle_min = -π, increment = 2π / beams, range 0.1 … 12 m;
//!   range[j] = +inf if (j + s + i) % 7 == 0, else 0.5 + 0.01 j + 0.1 i + 0.001 (s % 100)
//!   (computed in f64, stored as f32);
//! - way_point = (odom x + 1, odom y); plan = [(x, y), (x + 1, y), (x + 1, y + 1)];
//! - map cell c of map topic n (prior 0, truth 1, current 2, combined 3) =
//!   [-1, 0, 100][(c + n + m) % 3]; resolution 0.1, origin (-1, -2);
//! - shelf q: centre (2 q, 3, 0.1 q), 1.0 × 0.5 m, 2 m high.

use std::f64::consts::PI;
use std::path::Path;
use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{
    GridView, LidarParams, MapTopic, OdomSample, Pose2, RecordError, RecordInfo, RecordSummary, Recorder,
    RecorderOptions, RobotStreams, RobotTf, ShelfBox,
};

/// Sizes and rates of a synthetic run.
#[derive(Clone, Debug, PartialEq)]
pub struct SyntheticLoad {
    pub robots: usize,
    /// Number of ticks to run (`u64::MAX`: until the process is stopped).
    pub ticks: u64,
    pub beams: usize,
    pub odom_hz: f64,
    pub scan_every: u64,
    pub map_every: u64,
    pub map_width: u32,
    pub map_height: u32,
    pub shelves: usize,
    /// Uniform noise of this width (m) added to every finite range, from a ChaCha8 stream
    /// seeded with 42. Zero in the test loads (whose values are exact closed forms); the
    /// benchmark uses it to make scans as hard to compress as real ones.
    pub range_noise: f32,
}

impl SyntheticLoad {
    /// The load the recorder is sized for: 10 robots, 720-beam scans at 10 Hz, odometry (and
    /// tf, clock, ground truth) at 50 Hz, four 400 × 250 maps at 1 Hz, for 60 s of sim time.
    pub fn typical() -> Self {
        SyntheticLoad {
            robots: 10,
            ticks: 3000,
            beams: 720,
            odom_hz: 50.0,
            scan_every: 5,
            map_every: 50,
            map_width: 400,
            map_height: 250,
            shelves: 40,
            range_noise: 0.0,
        }
    }

    /// A small run for tests: 3 robots, 360 beams, 2 s of sim time, 40 × 25 maps.
    pub fn small() -> Self {
        SyntheticLoad {
            robots: 3,
            ticks: 100,
            beams: 360,
            odom_hz: 50.0,
            scan_every: 5,
            map_every: 50,
            map_width: 40,
            map_height: 25,
            shelves: 4,
            range_noise: 0.0,
        }
    }

    pub fn tick_ns(&self) -> u64 {
        (1e9 / self.odom_hz).round() as u64
    }

    pub fn lidar(&self) -> LidarParams {
        LidarParams {
            angle_min: -PI as f32,
            angle_increment: (2.0 * PI / self.beams as f64) as f32,
            beams: self.beams,
            time_increment: 0.0,
            scan_time: (self.scan_every as f64 / self.odom_hz) as f32,
            range_min: 0.1,
            range_max: 12.0,
        }
    }

    pub fn robot_streams(&self) -> Vec<RobotStreams> {
        (0..self.robots)
            .map(|i| RobotStreams {
                name: format!("robot_{i}"),
                lidar: self.lidar(),
                laser_mount: Pose2::new(0.1, 0.0, 0.0),
            })
            .collect()
    }

    pub fn info(&self) -> RecordInfo {
        let mut info = RecordInfo {
            scenario: format!(
                "# synthetic recorder load\nrobots = {}\nbeams = {}\nticks = {}\n",
                self.robots, self.beams, self.ticks
            ),
            seed: 42,
            world_hash: "synthetic-0001".into(),
            crate_version: env!("CARGO_PKG_VERSION").into(),
            ..Default::default()
        };
        info.extra.insert("generator".into(), "record::synthetic".into());
        info
    }

    pub fn odom_pose(i: usize, k: u64) -> Pose2 {
        Pose2::new(1.0 + i as f64 + 0.01 * k as f64, 2.0 + 0.5 * i as f64, 0.1 * i as f64 + 0.001 * k as f64)
    }

    pub fn map_to_odom(i: usize) -> Pose2 {
        Pose2::new(0.05 * i as f64, -0.05 * i as f64, 0.0)
    }

    pub fn range(i: usize, s: u64, j: usize) -> f32 {
        if (j as u64 + s + i as u64).is_multiple_of(7) {
            f32::INFINITY
        } else {
            (0.5 + 0.01 * j as f64 + 0.1 * i as f64 + 0.001 * (s % 100) as f64) as f32
        }
    }

    pub fn map_cell(topic: usize, c: usize, m: u64) -> i8 {
        [-1, 0, 100][((c as u64 + topic as u64 + m) % 3) as usize]
    }

    pub fn shelf(q: usize) -> ShelfBox {
        ShelfBox { center: Pose2::new(2.0 * q as f64, 3.0, 0.1 * q as f64), size_x: 1.0, size_y: 0.5, height: 2.0 }
    }

    /// Writes the run into `rec` (created with [`SyntheticLoad::robot_streams`]). `on_tick` runs
    /// after every tick (the crash test uses it to signal progress).
    pub fn drive(&self, rec: &mut Recorder, mut on_tick: impl FnMut(u64)) -> Result<(), RecordError> {
        let tick_ns = self.tick_ns();
        let shelves: Vec<ShelfBox> = (0..self.shelves).map(Self::shelf).collect();
        let mut ranges = vec![0.0f32; self.beams];
        let cells = self.map_width as usize * self.map_height as usize;
        let mut grid = vec![0i8; cells];
        let mut links = vec![RobotTf::default(); self.robots];
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let mut k = 0u64;
        while k < self.ticks {
            let t = k * tick_ns;
            rec.clock(t)?;
            if k == 0 {
                rec.shelves(t, &shelves)?;
            }
            for (i, link) in links.iter_mut().enumerate() {
                let p = Self::odom_pose(i, k);
                let d = Self::map_to_odom(i);
                *link = RobotTf { map_to_odom: d, odom_to_base: p };
                let sample =
                    OdomSample { pose: p, v: 0.5, w: 0.05, pose_var: [0.01, 0.01, 0.001], twist_var: [0.001, 0.002] };
                rec.odom(i, t, &sample)?;
                rec.ground_truth(i, t, Pose2::new(p.x + d.x, p.y + d.y, p.yaw))?;
                if k.is_multiple_of(self.scan_every) {
                    let s = k / self.scan_every;
                    for (j, r) in ranges.iter_mut().enumerate() {
                        *r = Self::range(i, s, j);
                        if self.range_noise > 0.0 && r.is_finite() {
                            *r += self.range_noise * (rng.random::<f32>() - 0.5);
                        }
                    }
                    rec.scan(i, t, &ranges, &[])?;
                    rec.way_point(i, t, p.x + 1.0, p.y)?;
                }
            }
            rec.tf(t, &links)?;
            if k.is_multiple_of(self.map_every) {
                let m = k / self.map_every;
                for (n, topic) in MapTopic::ALL.into_iter().enumerate() {
                    for (c, v) in grid.iter_mut().enumerate() {
                        *v = Self::map_cell(n, c, m);
                    }
                    let view = GridView {
                        width: self.map_width,
                        height: self.map_height,
                        resolution: 0.1,
                        origin_x: -1.0,
                        origin_y: -2.0,
                        data: &grid,
                    };
                    rec.map(topic, t, &view)?;
                }
                for i in 0..self.robots {
                    let p = Self::odom_pose(i, k);
                    rec.plan(i, t, &[(p.x, p.y), (p.x + 1.0, p.y), (p.x + 1.0, p.y + 1.0)])?;
                }
            }
            on_tick(k);
            k += 1;
        }
        Ok(())
    }

    /// Creates a recording at `path`, drives the whole run and finishes it.
    pub fn record(&self, path: &Path, options: &RecorderOptions) -> Result<RecordSummary, RecordError> {
        let mut rec = Recorder::create(path, &self.robot_streams(), &self.info(), options)?;
        self.drive(&mut rec, |_| {})?;
        rec.finish()
    }
}

/// Writes the reader-test set into `dir` (which must exist): `demo.mcap` (single file),
/// `demo_bag/` (bag directory) and `demo.json` (the parameters the readers recompute the
/// values from). Returns the parameters.
pub fn write_demo_set(dir: &Path) -> Result<serde_json::Value, RecordError> {
    let load = SyntheticLoad::small();
    let opts = RecorderOptions::default();
    let file = load.record(&dir.join("demo.mcap"), &opts)?;
    load.record(&dir.join("demo_bag"), &opts)?;
    let info = load.info();
    let params = serde_json::json!({
        "robots": load.robots,
        "ticks": load.ticks,
        "beams": load.beams,
        "odom_hz": load.odom_hz,
        "tick_ns": load.tick_ns(),
        "scan_every": load.scan_every,
        "map_every": load.map_every,
        "map_width": load.map_width,
        "map_height": load.map_height,
        "shelves": load.shelves,
        "seed": info.seed,
        "world_hash": info.world_hash,
        "crate_version": info.crate_version,
        "message_count": file.message_count,
        "topics": file.topics,
    });
    let text = serde_json::to_string_pretty(&params).unwrap_or_default();
    std::fs::write(dir.join("demo.json"), text)?;
    Ok(params)
}

/// Throughput of one recorded run.
#[derive(Clone, Debug)]
pub struct BenchReport {
    pub summary: RecordSummary,
    /// Sim seconds recorded.
    pub sim_seconds: f64,
    /// Wall-clock seconds spent creating, writing and finishing.
    pub wall_seconds: f64,
}

impl BenchReport {
    pub fn messages_per_second(&self) -> f64 {
        self.summary.message_count as f64 / self.wall_seconds
    }
    /// CDR payload megabytes (10^6) per wall second, before compression.
    pub fn payload_mb_per_second(&self) -> f64 {
        self.summary.payload_bytes as f64 / 1e6 / self.wall_seconds
    }
    /// File megabytes per wall second, after compression.
    pub fn file_mb_per_second(&self) -> f64 {
        self.summary.file_bytes as f64 / 1e6 / self.wall_seconds
    }
    /// Sim seconds recorded per wall second (how much faster than real time the recorder
    /// alone could go).
    pub fn real_time_factor(&self) -> f64 {
        self.sim_seconds / self.wall_seconds
    }
}

/// Records `load` into `path` and times it. Benchmark only: the wall clock measures the
/// recorder, it never enters the recorded data.
pub fn bench(load: &SyntheticLoad, path: &Path, options: &RecorderOptions) -> Result<BenchReport, RecordError> {
    let start = Instant::now();
    let summary = load.record(path, options)?;
    let wall_seconds = start.elapsed().as_secs_f64();
    Ok(BenchReport { summary, sim_seconds: load.ticks as f64 / load.odom_hz, wall_seconds })
}
