//! The physics + LiDAR real-time-factor benchmark (`orion-sim bench physics`).

use crate::control::{TrackerParams, WaypointTracker};
use crate::physics::{PhysicsConfig, PhysicsSim, RobotHandle};
use crate::robot::load_robot;
use crate::sensor::{cast_sweep, stream_rng, LidarConfig, LidarNoise, StaticView, Sweep};
use crate::world::{load_world, Pose2, World};
use rand::RngExt;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct PhysicsArgs {
    /// Robot counts to measure, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "10,100")]
    pub robots: Vec<usize>,
    /// LiDAR beams per sweep.
    #[arg(long, default_value_t = 720)]
    pub beams: usize,
    /// LiDAR sweeps per second.
    #[arg(long, default_value_t = 10.0)]
    pub lidar_hz: f64,
    /// Physics steps per second of sim time.
    #[arg(long, default_value_t = 50.0)]
    pub physics_hz: f64,
    /// Simulated seconds per measurement.
    #[arg(long, default_value_t = 60.0)]
    pub seconds: f64,
    /// World file.
    #[arg(long, default_value = "worlds/warehouse_70x60.toml")]
    pub world: PathBuf,
    /// Robot URDF.
    #[arg(long, default_value = "robots/amr.urdf")]
    pub urdf: PathBuf,
    /// Seed for placements, targets and noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Exact ranges instead of the URDF noise + 1 % dropout + motion distortion.
    #[arg(long)]
    pub no_noise: bool,
    /// Also measure each count with every beam cast through rapier's query pipeline tree (the
    /// baseline of the per-sweep binned scene that runs use; identical ranges).
    #[arg(long)]
    pub pipeline_baseline: bool,
}

fn free_point(world: &World, rng: &mut impl rand::Rng, radius: f64, taken: &[Pose2], gap: f64) -> Pose2 {
    let b = world.bounds;
    loop {
        let x = rng.random_range(b.min_x..b.max_x);
        let y = rng.random_range(b.min_y..b.max_y);
        if world.is_clear(x, y, radius) && taken.iter().all(|p| (p.x - x).hypot(p.y - y) > gap) {
            return Pose2::new(x, y, rng.random_range(-std::f64::consts::PI..std::f64::consts::PI));
        }
    }
}

pub fn run_physics(args: PhysicsArgs) -> anyhow::Result<()> {
    let world = load_world(&args.world)?;
    let model = load_robot(&args.urdf)?;
    println!(
        "bench physics: world {} ({} shelves), robot {}, {} beams at {} Hz, physics at {} Hz, {} s sim per run, 1 thread",
        world.name,
        world.shelves.len(),
        model.name,
        args.beams,
        args.lidar_hz,
        args.physics_hz,
        args.seconds
    );
    println!("RTF = simulated s / wall s; RTF_cpu = simulated s / CPU s of the bench thread (robust on a shared machine); phys_RTF, step_us, scanset_ms (incl. sync_ms, the scene-query refresh) and Mrays/s are wall-time splits");
    println!(
        "{:>6} {:>9} {:>8} {:>9} {:>8} {:>8} {:>8} {:>9} {:>10} {:>11} {:>8} {:>9} {:>9} {:>9}",
        "robots",
        "lidar",
        "steps",
        "wall_s",
        "RTF",
        "cpu_s",
        "RTF_cpu",
        "phys_RTF",
        "step_us",
        "scanset_ms",
        "sync_ms",
        "Mrays/s",
        "contacts",
        "arrivals"
    );
    let variants: &[bool] = if args.pipeline_baseline { &[true, false] } else { &[false] };
    for &n in &args.robots {
        for &pipeline in variants {
            let r = run_one(&world, &model, &args, n, pipeline);
            println!(
                "{:>6} {:>9} {:>8} {:>9.3} {:>8.1} {:>8} {:>8} {:>9.1} {:>10.1} {:>11.3} {:>8.3} {:>9.2} {:>9} {:>9}",
                n,
                if pipeline { "pipeline" } else { "binned" },
                r.steps,
                r.wall,
                args.seconds / r.wall,
                r.cpu.map_or("-".into(), |c| format!("{c:.3}")),
                r.cpu.map_or("-".into(), |c| format!("{:.1}", args.seconds / c)),
                args.seconds / r.physics_wall,
                r.physics_wall / r.steps as f64 * 1e6,
                r.lidar_wall / r.scan_sets as f64 * 1e3,
                r.sync_wall / r.scan_sets as f64 * 1e3,
                r.rays as f64 / (r.lidar_wall - r.sync_wall) / 1e6,
                r.contacts,
                r.arrivals
            );
        }
    }
    Ok(())
}

/// CPU time of the calling thread (s), from `/proc/thread-self/schedstat` (Linux); `None`
/// elsewhere. On a shared machine wall time overstates the cost; CPU time does not.
pub(crate) fn thread_cpu_time() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

struct BenchResult {
    steps: u64,
    scan_sets: u64,
    rays: u64,
    wall: f64,
    cpu: Option<f64>,
    physics_wall: f64,
    lidar_wall: f64,
    sync_wall: f64,
    contacts: u64,
    arrivals: u64,
}

fn run_one(
    world: &World,
    model: &crate::robot::RobotModel,
    args: &PhysicsArgs,
    n: usize,
    pipeline: bool,
) -> BenchResult {
    let mut rng = stream_rng(args.seed, 0, "bench");
    let radius = model.footprint.bounding_radius();
    let mut starts = Vec::new();
    for _ in 0..n {
        let p = free_point(world, &mut rng, radius + 0.05, &starts, 2.0 * radius + 0.1);
        starts.push(p);
    }
    let config = PhysicsConfig { dt: 1.0 / args.physics_hz, ..PhysicsConfig::default() };
    let mut sim = PhysicsSim::new(world, config);
    let handles: Vec<RobotHandle> = starts.iter().map(|p| sim.add_robot(model, *p)).collect();
    let tracker = WaypointTracker::new(TrackerParams::for_drive(&model.drive, 0.5));
    let mut targets: Vec<Pose2> = (0..n).map(|_| free_point(world, &mut rng, 0.3, &[], 0.0)).collect();
    let mut lidar = LidarConfig::from_spec(&model.lidar);
    lidar.samples = args.beams;
    lidar.rate_hz = args.lidar_hz;
    let noise = if args.no_noise {
        LidarNoise::none()
    } else {
        LidarNoise { dropout: 0.01, motion_distortion: true, ..LidarNoise::from_spec(&model.lidar) }
    };
    let mut lidar_rngs: Vec<_> = (0..n).map(|i| stream_rng(args.seed, i as u64, "lidar")).collect();
    let mut last_scan_pose: Vec<Pose2> = starts.clone();
    let steps_per_scan = (args.physics_hz / args.lidar_hz).round().max(1.0) as u64;
    let total_steps = (args.seconds * args.physics_hz).round() as u64;
    let (mut physics_wall, mut lidar_wall, mut sync_wall) = (0.0, 0.0, 0.0);
    let (mut scan_sets, mut rays, mut arrivals) = (0u64, 0u64, 0u64);
    let mut checksum = 0.0f64;
    let cpu0 = thread_cpu_time();
    let t0 = Instant::now();
    for _ in 0..total_steps {
        let tp = Instant::now();
        for (i, &h) in handles.iter().enumerate() {
            let c = tracker.command(&sim.pose(h), (targets[i].x, targets[i].y));
            if c.arrived {
                arrivals += 1;
                targets[i] = free_point(world, &mut rng, 0.3, &[], 0.0);
            }
            sim.set_command(h, c.v, c.omega);
        }
        sim.step();
        physics_wall += tp.elapsed().as_secs_f64();
        if sim.steps().is_multiple_of(steps_per_scan) {
            let tl = Instant::now();
            sim.sync_queries();
            sync_wall += tl.elapsed().as_secs_f64();
            for (i, &h) in handles.iter().enumerate() {
                let now = sim.pose(h);
                let sweep = Sweep { end_time: sim.time(), base_start: last_scan_pose[i], base_end: now };
                // A new view per sweep: the binned scene built whole each time.
                let mut view = StaticView::default();
                let s =
                    cast_sweep(&sim, h, &lidar, &noise, &sweep, &mut lidar_rngs[i], (!pipeline).then_some(&mut view));
                checksum += s.ranges.iter().filter(|r| r.is_finite()).map(|&r| r as f64).sum::<f64>();
                rays += s.ranges.len() as u64;
                last_scan_pose[i] = now;
            }
            scan_sets += 1;
            lidar_wall += tl.elapsed().as_secs_f64();
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    let cpu = thread_cpu_time().zip(cpu0).map(|(a, b)| a - b);
    std::hint::black_box(checksum);
    let contacts = handles.iter().map(|&h| sim.contact_stats(h).total()).sum();
    BenchResult {
        steps: total_steps,
        scan_sets,
        rays,
        wall,
        cpu,
        physics_wall,
        lidar_wall,
        sync_wall,
        contacts,
        arrivals,
    }
}
