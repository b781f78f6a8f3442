//! One robot's LiDAR during a run: its settings, its random stream and its sweep timing.

use super::{scan, LaserScan, LidarConfig, LidarNoise, Sweep};
use crate::physics::{PhysicsSim, RobotHandle};
use crate::world::Pose2;
use rand_chacha::ChaCha8Rng;

/// The dynamic state of one mounted LiDAR: when the next sweep ends, where the robot was when
/// the last one ended, and the robot's own noise stream (`stream_rng(seed, index, "lidar")`).
#[derive(Clone, Debug)]
pub struct LidarUnit {
    pub config: LidarConfig,
    pub noise: LidarNoise,
    rng: ChaCha8Rng,
    last_pose: Pose2,
    next_time: f64,
    /// The fixed colliders of the last sweep's scene, kept while the sensor stands or creeps.
    view: super::StaticView,
}

impl LidarUnit {
    /// A LiDAR whose first sweep starts at `start_time` with the robot at `start_pose`.
    pub fn new(
        config: LidarConfig,
        noise: LidarNoise,
        seed: u64,
        robot_index: usize,
        start_time: f64,
        start_pose: Pose2,
    ) -> Self {
        let next_time = start_time + config.scan_time();
        LidarUnit {
            rng: super::stream_rng(seed, robot_index as u64, "lidar"),
            config,
            noise,
            last_pose: start_pose,
            next_time,
            view: super::StaticView::default(),
        }
    }

    /// Whether the current sweep has ended by `time` (s).
    pub fn due(&self, time: f64) -> bool {
        time + 1e-9 >= self.next_time
    }

    /// Sim time at which the current sweep ends.
    pub fn next_time(&self) -> f64 {
        self.next_time
    }

    /// Casts the sweep that ends now (`sim.time()`) and schedules the next one. Call
    /// `sim.sync_queries()` once before scanning a batch of robots. The beams are cast into a
    /// [`super::BinnedScene`] of the colliders in range, built for this sweep; the ranges are those
    /// the rapier query pipeline gives ([`Self::scan_with_pipeline`]), bit for bit.
    pub fn scan(&mut self, sim: &PhysicsSim, robot: RobotHandle) -> LaserScan {
        self.scan_impl(sim, robot, true)
    }

    /// [`Self::scan`] with every beam cast through the rapier query pipeline's tree (the
    /// reference the binned scene is tested against, and the benchmark's baseline).
    pub fn scan_with_pipeline(&mut self, sim: &PhysicsSim, robot: RobotHandle) -> LaserScan {
        self.scan_impl(sim, robot, false)
    }

    fn scan_impl(&mut self, sim: &PhysicsSim, robot: RobotHandle, binned: bool) -> LaserScan {
        let now = sim.pose(robot);
        let sweep = Sweep { end_time: sim.time(), base_start: self.last_pose, base_end: now };
        let view = binned.then_some(&mut self.view);
        let s = cast_sweep(sim, robot, &self.config, &self.noise, &sweep, &mut self.rng, view);
        self.last_pose = now;
        self.next_time += self.config.scan_time();
        s
    }
}

/// Casts one sweep of `robot`'s LiDAR: into the per-sweep binned scene with the fixed
/// colliders kept in `view` across sweeps ([`super::BinnedScene::for_robot_in`]; a new view
/// finds them afresh), one bearing bin per two beams, or through the rapier query pipeline
/// when `view` is `None`; the same ranges either way. Call `sim.sync_queries()` first.
pub fn cast_sweep(
    sim: &PhysicsSim,
    robot: RobotHandle,
    cfg: &LidarConfig,
    noise: &LidarNoise,
    sweep: &Sweep,
    rng: &mut impl rand::Rng,
    view: Option<&mut super::StaticView>,
) -> LaserScan {
    match view {
        Some(view) => {
            let (center, pad) = sweep.origin_spread(cfg, noise);
            let scene = super::BinnedScene::for_robot_in(sim, robot, center, pad, cfg.range_max, scene_bins(cfg), view);
            scan(cfg, noise, &scene, sweep, rng)
        }
        None => scan(cfg, noise, &sim.query_excluding(robot), sweep, rng),
    }
}

/// The binned scene's bearing bins: one per two beams.
fn scene_bins(cfg: &LidarConfig) -> usize {
    (cfg.samples / 2).clamp(64, 1440)
}
