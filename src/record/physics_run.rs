//! Records a physics-mode run: the glue between [`crate::episode::StepView`] and the
//! [`Recorder`]. Odometry is what a robot with perfect wheel encoders would report: its pose
//! relative to its start (frame `robot_i/odom`), with `map → odom` the start pose.

use super::{
    inputs::{GridView, LidarParams, MapTopic, OdomSample, RobotStreams, RobotTf, ShelfBox},
    occupancy_from_codes, secs_to_ns, RateLimiter, RecordInfo, RecordSummary, Recorder, RecorderOptions,
};
use crate::episode::{PhysicsEpisode, StepView};
use crate::graph::{dijkstra, node_coords};
use crate::map::MapInfo;
use crate::world::Pose2;
use std::path::Path;

/// Map topics are published when they changed, at most this often (Hz).
const MAP_RATE_HZ: f64 = 1.0;

/// `a⁻¹ ∘ b` for planar poses.
fn relative(a: Pose2, b: Pose2) -> Pose2 {
    let (s, c) = a.yaw.sin_cos();
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    Pose2 { x: c * dx + s * dy, y: -s * dx + c * dy, yaw: crate::world::wrap_angle(b.yaw - a.yaw) }
}

/// Writes a physics run into an MCAP file (or a rosbag2 folder) as it goes.
pub struct PhysicsRecorder {
    rec: Recorder,
    starts: Vec<Pose2>,
    waypoints: Vec<(f64, f64)>,
    maps_rate: [RateLimiter; 2],
    last_combined_changes: u64,
    buf: Vec<i8>,
}

impl PhysicsRecorder {
    pub fn create(path: &Path, ep: &PhysicsEpisode, scenario_text: String) -> anyhow::Result<Self> {
        let sc = &ep.scenario.scenario;
        let robots: Vec<RobotStreams> = sc
            .robots
            .iter()
            .zip(&ep.scenario.models)
            .map(|(r, m)| {
                let cfg = sc.lidar_config(m);
                let noise = sc.lidar_noise(m);
                let beams = cfg.samples.max(1);
                let inc = if beams > 1 { (cfg.angle_max - cfg.angle_min) / (beams - 1) as f64 } else { 0.0 };
                let scan_time = 1.0 / cfg.rate_hz;
                RobotStreams {
                    name: r.name.clone(),
                    lidar: LidarParams {
                        angle_min: cfg.angle_min as f32,
                        angle_increment: inc as f32,
                        beams,
                        time_increment: if noise.motion_distortion { (scan_time / beams as f64) as f32 } else { 0.0 },
                        scan_time: scan_time as f32,
                        range_min: cfg.range_min as f32,
                        range_max: cfg.range_max as f32,
                    },
                    laser_mount: cfg.mount,
                }
            })
            .collect();
        let world_hash = {
            let mut h: u64 = 0xcbf29ce484222325;
            for r in ep.scenario.world.truth().chain(ep.scenario.world.prior.iter()) {
                for v in [r.cx, r.cy, r.yaw, r.size_x, r.size_y] {
                    for b in v.to_bits().to_le_bytes() {
                        h ^= b as u64;
                        h = h.wrapping_mul(0x100000001b3);
                    }
                }
            }
            format!("{h:016x}")
        };
        let mut extra = std::collections::BTreeMap::new();
        extra.insert("planner".to_string(), sc.planner.name.clone());
        extra.insert("world".to_string(), ep.scenario.world.name.clone());
        let info = RecordInfo {
            scenario: scenario_text,
            seed: sc.seed,
            world_hash,
            crate_version: env!("CARGO_PKG_VERSION").to_string(),
            extra,
        };
        let mut rec = Recorder::create(path, &robots, &info, &RecorderOptions::default())?;
        rec.tf_static(0)?;
        let world = &ep.scenario.world;
        let shelves: Vec<ShelfBox> = world
            .truth()
            .map(|r| ShelfBox {
                center: Pose2::new(r.cx, r.cy, r.yaw),
                size_x: r.size_x,
                size_y: r.size_y,
                height: 2.0,
            })
            .collect();
        rec.shelves(0, &shelves)?;
        let res = sc.map_resolution;
        let mut buf = Vec::new();
        for (topic, map) in [(MapTopic::Prior, world.prior_map(res)), (MapTopic::Truth, world.truth_map(res))] {
            publish(&mut rec, topic, 0, &map, &mut buf)?;
        }
        let starts = sc.robots.iter().map(|r| r.start).collect();
        Ok(PhysicsRecorder {
            rec,
            starts,
            waypoints: vec![(f64::NAN, f64::NAN); sc.robots.len()],
            maps_rate: [RateLimiter::from_hz(MAP_RATE_HZ), RateLimiter::from_hz(MAP_RATE_HZ)],
            last_combined_changes: u64::MAX,
            buf,
        })
    }

    /// Records the state after one physics step.
    pub fn record(&mut self, v: &StepView) -> anyhow::Result<()> {
        let ep = v.run;
        let t = secs_to_ns(ep.sim.time());
        self.rec.clock(t)?;
        let mut tfs = Vec::with_capacity(ep.n_robots());
        for i in 0..ep.n_robots() {
            let pose = ep.sim.pose(ep.robots[i].handle);
            let odom = relative(self.starts[i], pose);
            let (vel, w) = ep.sim.velocity(ep.robots[i].handle);
            let sample = OdomSample { pose: odom, v: vel, w, pose_var: [1e-6, 1e-6, 1e-6], twist_var: [1e-6, 1e-6] };
            self.rec.odom(i, t, &sample)?;
            self.rec.ground_truth(i, t, pose)?;
            tfs.push(RobotTf { map_to_odom: self.starts[i], odom_to_base: odom });
        }
        self.rec.tf(t, &tfs)?;
        for (i, scan) in v.scans {
            self.rec.scan(*i, secs_to_ns(scan.stamp), &scan.ranges, &[])?;
        }
        if v.decided {
            for i in 0..ep.n_robots() {
                if ep.robots[i].waypoint != self.waypoints[i] {
                    self.waypoints[i] = ep.robots[i].waypoint;
                    self.rec.way_point(i, t, ep.robots[i].waypoint.0, ep.robots[i].waypoint.1)?;
                    let order = ep.belief.combined.ordered();
                    let tree = dijkstra(&order, ep.robots[i].node, |k| ep.belief.combined.neighbors(k));
                    let mut pts: Vec<(f64, f64)> = vec![ep.robots[i].waypoint];
                    pts.extend(tree.path_to(ep.belief.targets[i]).into_iter().map(node_coords));
                    pts.push(ep.robots[i].target);
                    self.rec.plan(i, t, &pts)?;
                }
            }
        }
        let changes = ep.belief.maps.change_count();
        let changed = changes != self.last_combined_changes;
        for (k, topic) in [MapTopic::Current, MapTopic::Combined].into_iter().enumerate() {
            if self.maps_rate[k].should_publish(t, changed) {
                let m = &ep.belief.maps;
                let grid = if topic == MapTopic::Current { &m.current } else { &m.combined };
                let info = MapInfo {
                    grid: grid.clone(),
                    origin_x: m.origin_x - m.cell_size / 2.0,
                    origin_y: m.origin_y - m.cell_size / 2.0,
                    cell_size: m.cell_size,
                };
                publish(&mut self.rec, topic, t, &info, &mut self.buf)?;
            }
        }
        self.last_combined_changes = changes;
        Ok(())
    }

    pub fn finish(self) -> anyhow::Result<RecordSummary> {
        Ok(self.rec.finish()?)
    }
}

fn publish(rec: &mut Recorder, topic: MapTopic, t: u64, map: &MapInfo, buf: &mut Vec<i8>) -> anyhow::Result<()> {
    occupancy_from_codes(map, buf);
    let view = GridView {
        width: map.grid.width as u32,
        height: map.grid.height as u32,
        resolution: map.cell_size as f32,
        origin_x: map.origin_x,
        origin_y: map.origin_y,
        data: buf,
    };
    rec.map(topic, t, &view)?;
    Ok(())
}
