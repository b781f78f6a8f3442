//! The full physics-mode loop benchmark (`orion-sim bench loop`): LiDAR, mapping, belief
//! refresh, planner decisions, tracking and rapier, as `orion-sim run` runs them, on one thread.

use super::bench_physics::thread_cpu_time;
use crate::episode::{PhysicsEpisode, StepProfile};
use crate::error::InputError;
use crate::planner::PlannerSpec;
use crate::scenario::{RobotSpec, Scenario};
use crate::sensor::stream_rng;
use crate::validate::{Monitor, MonitorSettings};
use crate::viz::RunPicture;
use crate::world::Pose2;
use rand::seq::SliceRandom;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct LoopArgs {
    /// Scenario to run (its world, robot model, rates, noise and planner).
    #[arg(long, default_value = "scenarios/warehouse_10robots.toml")]
    pub scenario: PathBuf,
    /// Run in this world instead of the scenario's (robots are then always generated).
    #[arg(long)]
    pub world: Option<PathBuf>,
    /// Robot counts, comma-separated. A count equal to the scenario's robots runs the scenario
    /// as written; any other count places that many robots of its first URDF on free lattice
    /// points (seeded), each with another free lattice point as target; a world with fewer
    /// free points than the count is refused (exit 2).
    #[arg(long, value_delimiter = ',', default_value = "10,100")]
    pub robots: Vec<usize>,
    /// Simulated seconds per measurement (a run also ends when every robot has arrived).
    #[arg(long, default_value_t = 60.0)]
    pub seconds: f64,
    /// Also run each count with every beam cast through rapier's query pipeline (the baseline
    /// of the binned per-sweep scene; identical ranges).
    #[arg(long)]
    pub pipeline_baseline: bool,
    /// Seed for generated placements.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Thread counts, comma-separated: each count runs on a pool of that many threads (sweeps
    /// and scan conversion in parallel over robots; results identical at any count). With one
    /// thread RTF is over the bench thread's CPU time, with more over the process's.
    #[arg(long, value_delimiter = ',', default_value = "1", value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub threads: Vec<u16>,
    /// Draw the last measured run (.png or .svg): every robot's path, contacts, standstills and
    /// deadlocks, as `run --plot` does. The run's timings then include the drawing's bookkeeping.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Team-level traffic: robots that stand still take their next node from one PIBT step per
    /// decision round (priority inheritance on the belief's 2 m lane lattice) instead of from the
    /// planner, so that dense fleets flow.
    #[arg(long)]
    pub flow: bool,
}

struct Measured {
    sim: f64,
    wall: f64,
    cpu: Option<f64>,
    profile: StepProfile,
    arrived: usize,
    contacts: (usize, usize),
    give_ways: usize,
    rounds: usize,
    /// Resident memory (MB) at the end of the run, the episode still alive.
    rss_mb: Option<f64>,
}

/// CPU time (s) of every thread of the process.
fn process_cpu_time() -> Option<f64> {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    (rc == 0).then(|| ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
}

/// Resident set size (MB) from /proc/self/status.
fn resident_mb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// `base` with `n` robots of its first model (the scenario as written when `n` is its own
/// count and `own_world` is false): starts and targets on free 4 m lattice points of its world,
/// shuffled by `seed`, no robot's target its own start. A world with fewer free points than
/// `n` is an input error (naming the world file), never a run with fewer robots.
pub fn scenario_with(
    base: &crate::scenario::LoadedScenario,
    n: usize,
    seed: u64,
    own_world: bool,
) -> Result<crate::scenario::LoadedScenario, InputError> {
    if n == base.scenario.robots.len() && !own_world {
        return Ok(base.clone());
    }
    let mut l = base.clone();
    let model = base.models[0].clone();
    let radius = model.footprint.bounding_radius();
    let b = l.world.bounds;
    let mut points: Vec<(f64, f64)> = Vec::new();
    let mut x = (b.min_x / 4.0).ceil() * 4.0;
    while x <= b.max_x {
        let mut y = (b.min_y / 4.0).ceil() * 4.0;
        while y <= b.max_y {
            if l.world.is_clear(x, y, radius + 0.6) {
                points.push((x, y));
            }
            y += 4.0;
        }
        x += 4.0;
    }
    if n > points.len() {
        return Err(InputError::new(
            &base.scenario.world,
            format!(
                "--robots {n}: the world has {} free start points (4 m lattice points with {:.2} m clear around them), \
                 fewer than the robots asked for; use a larger world (`orion-sim generate warehouse --size`) or fewer robots",
                points.len(),
                radius + 0.6
            ),
        ));
    }
    let mut rng = stream_rng(seed, 0, "bench-loop");
    let mut starts = points.clone();
    starts.shuffle(&mut rng);
    let mut targets = points;
    targets.shuffle(&mut rng);
    l.scenario.robots = (0..n)
        .map(|i| {
            let s = starts[i];
            // A target that is not the robot's own start.
            let t = targets[(i..i + targets.len()).map(|k| k % targets.len()).find(|&k| targets[k] != s).unwrap_or(i)];
            RobotSpec {
                name: format!("robot_{i}"),
                start: Pose2::new(s.0, s.1, 0.0),
                target: Some(t),
                ..base.scenario.robots[0].clone()
            }
        })
        .collect();
    l.models = vec![model; n];
    Ok(l)
}

fn measure(
    l: crate::scenario::LoadedScenario,
    seconds: f64,
    pipeline: bool,
    threads: usize,
    plot: Option<&std::path::Path>,
    flow: bool,
) -> anyhow::Result<Measured> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.max(1)).build()?;
    pool.install(|| measure_on_pool(l, seconds, pipeline, threads, plot, flow))
}

fn measure_on_pool(
    l: crate::scenario::LoadedScenario,
    seconds: f64,
    pipeline: bool,
    threads: usize,
    plot: Option<&std::path::Path>,
    flow: bool,
) -> anyhow::Result<Measured> {
    let cpu_time = if threads <= 1 { thread_cpu_time } else { process_cpu_time };
    let spec = PlannerSpec::new(&l.scenario.planner.name, l.scenario.planner.weights.as_deref())
        .map_err(|e| anyhow::anyhow!("planner: {}", e.message))?;
    let mut planner = spec.build();
    let mut ep = PhysicsEpisode::new(l)?;
    let mut monitor = plot.map(|_| Monitor::new(MonitorSettings::default(), ep.n_robots()));
    ep.set_profiling(true);
    if flow {
        ep.check_flow_size()?;
        ep.set_flow(true);
    }
    ep.set_pipeline_lidar(pipeline);
    let cpu0 = cpu_time();
    let t0 = Instant::now();
    while !ep.is_finished() && ep.sim.time() < seconds {
        let (scans, decided) = ep.step(planner.as_mut())?;
        if let Some(m) = monitor.as_mut() {
            m.observe(&crate::episode::StepView { run: &ep, scans: &scans, decided });
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    let cpu = cpu_time().zip(cpu0).map(|(a, b)| a - b);
    let rss_mb = resident_mb();
    let r = ep.result(planner.name());
    if let (Some(p), Some(m)) = (plot, monitor) {
        let (k, traces) = m.finish(&r, seconds.min(ep.scenario.scenario.time_limit));
        let title = format!("bench loop · {} robots · {} · seed {}", ep.n_robots(), r.planner, r.seed);
        crate::viz::save(&RunPicture::of(&ep, title, traces, k.events), p)?;
        eprintln!("drew {}", p.display());
    }
    Ok(Measured {
        sim: ep.sim.time(),
        wall,
        cpu,
        profile: ep.profile().unwrap_or_default(),
        arrived: r.robots.iter().filter(|r| r.success).count(),
        contacts: (
            r.contacts.iter().filter(|c| !c.with.starts_with("robot")).count(),
            r.contacts.iter().filter(|c| c.with.starts_with("robot")).count(),
        ),
        give_ways: ep.give_ways,
        rounds: ep.rounds,
        rss_mb,
    })
}

pub fn run_loop(args: LoopArgs) -> anyhow::Result<()> {
    if let Some(p) = &args.plot {
        crate::viz::check_image_path(p)?;
        super::validate::check_output(p)?;
    }
    let mut base = Scenario::load_all(&args.scenario)?;
    if let Some(w) = &args.world {
        base.world = crate::world::load_world(w)?;
        base.scenario.world = w.clone();
    }
    // Every count is checked against the world before anything runs.
    for &n in &args.robots {
        scenario_with(&base, n, args.seed, args.world.is_some())?;
    }
    let s = &base.scenario;
    let lidar = s.lidar_config(&base.models[0]);
    println!(
        "bench loop: {} (world {}, planner {}), {} beams at {} Hz, physics at {} Hz, mapping on, up to {} s sim per run",
        s.name, base.world.name, s.planner.name, lidar.samples, lidar.rate_hz, s.physics_hz, args.seconds
    );
    println!(
        "RTF = simulated s / CPU s (1 thread: the bench thread's; more: the process's), RTF_wall = simulated s / wall s; per-phase columns: wall ms per simulated s; rss_MB: resident memory at the end of the run"
    );
    println!(
        "decide_ms = absorb (changed cells, node deletion) + graphs (graph updates) + obs (observations) + plan (planner / network) + the bookkeeping around them"
    );
    println!(
        "{:>6} {:>7} {:>9} {:>7} {:>8} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8} {:>9} {:>13} {:>7} {:>7}",
        "robots",
        "threads",
        "lidar",
        "sim_s",
        "cpu_s",
        "RTF",
        "RTF_wall",
        "lidar_ms",
        "map_ms",
        "decide_ms",
        "absorb_ms",
        "graphs_ms",
        "obs_ms",
        "plan_ms",
        "phys_ms",
        "rounds",
        "arrived",
        "static/robot",
        "giveway",
        "rss_MB"
    );
    let runs = args.robots.len() * args.threads.len() * if args.pipeline_baseline { 2 } else { 1 };
    let mut run_no = 0;
    for &n in &args.robots {
        let variants: &[bool] = if args.pipeline_baseline { &[true, false] } else { &[false] };
        for (&pipeline, threads) in variants.iter().flat_map(|p| args.threads.iter().map(move |&t| (p, t as usize))) {
            run_no += 1;
            let plot = args.plot.as_deref().filter(|_| run_no == runs);
            let l = scenario_with(&base, n, args.seed, args.world.is_some())?;
            let m = measure(l, args.seconds, pipeline, threads, plot, args.flow)?;
            let per = |x: f64| x / m.sim * 1e3;
            let cpu = m.cpu.unwrap_or(m.wall);
            println!(
                "{:>6} {:>7} {:>9} {:>7.1} {:>8.3} {:>8.1} {:>9.1} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>8} {:>9} {:>13} {:>7} {:>7}",
                n,
                threads,
                if pipeline { "pipeline" } else { "binned" },
                m.sim,
                cpu,
                m.sim / cpu,
                m.sim / m.wall,
                per(m.profile.lidar),
                per(m.profile.mapping),
                per(m.profile.decide),
                per(m.profile.absorb),
                per(m.profile.graphs),
                per(m.profile.observe),
                per(m.profile.planner),
                per(m.profile.physics),
                m.rounds,
                format!("{}/{}", m.arrived, n),
                format!("{}/{}", m.contacts.0, m.contacts.1),
                m.give_ways,
                m.rss_mb.map(|r| format!("{r:.0}")).unwrap_or_else(|| "-".into())
            );
        }
    }
    Ok(())
}
