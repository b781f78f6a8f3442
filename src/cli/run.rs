//! `orion-sim run SCENARIO`: a headless physics-mode run; prints per-robot odometry distance,
//! arrival time, success, contacts and minimum clearance, and the team makespan.

use crate::episode::PhysicsEpisode;
use crate::planner::PlannerSpec;
use crate::record::PhysicsRecorder;
use crate::scenario::Scenario;
use crate::validate::{Monitor, MonitorSettings};
use crate::viz::RunPicture;
use anyhow::Context;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenario file (TOML), e.g. scenarios/warehouse_3robots.toml.
    pub scenario: PathBuf,
    /// Write the result as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Override the scenario's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override the scenario's sim-time limit (s).
    #[arg(long)]
    pub time_limit: Option<f64>,
    /// Record the run: FILE.mcap (one MCAP file, ROS 2 profile) or DIR (a rosbag2 bag folder).
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Draw the run (.png or .svg): the world with the prior's differences, every robot's path,
    /// contacts, standstills and deadlocks, and the team's final belief.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Exit with code 1 (after writing every output) unless every robot arrived.
    #[arg(long)]
    pub require_arrival: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let mut loaded = Scenario::load_all(&args.scenario)?;
    if let Some(s) = args.seed {
        loaded.scenario.seed = s;
    }
    if let Some(t) = args.time_limit {
        if !(t.is_finite() && t > 0.0 && t <= crate::scenario::MAX_TIME_LIMIT_S) {
            return Err(crate::error::InputError::new(
                "--time-limit",
                format!(
                    "must be a positive number of seconds up to {}, got {}",
                    crate::scenario::MAX_TIME_LIMIT_S,
                    crate::error::num(t)
                ),
            )
            .into());
        }
        loaded.scenario.time_limit = t;
    }
    let spec = PlannerSpec::new(&loaded.scenario.planner.name, loaded.scenario.planner.weights.as_deref())
        .map_err(|e| crate::error::InputError::new(&args.scenario, format!("planner: {}", e.message)))?;
    let mut planner = spec.build();
    if let Some(p) = &args.plot {
        crate::viz::check_image_path(p)?;
        super::validate::check_output(p)?;
    }
    if let Some(p) = &args.json {
        super::validate::check_output(p)?;
    }
    if let Some(p) = &args.record {
        crate::record::check_record_path(p)?;
    }
    // Which defaults (and scenario values) each robot runs with.
    for (r, m) in loaded.scenario.robots.iter().zip(&loaded.models) {
        eprintln!("{}", m.provenance_line(&r.name));
    }
    let time_limit = loaded.scenario.time_limit;
    let started = std::time::Instant::now();
    let mut ep = PhysicsEpisode::new(loaded)?;
    for n in &ep.scenario.world.notes {
        eprintln!("warning: {n}");
    }
    {
        let g = &ep.belief.combined;
        eprintln!(
            "graph: {} nodes ({} fitted off the 4 m lattice), {} edges, clearance {:.2} m",
            g.len(),
            g.fitted_count(),
            g.edge_count(),
            g.clearance()
        );
    }
    let mut monitor = args.plot.as_ref().map(|_| Monitor::new(MonitorSettings::default(), ep.n_robots()));
    let result = match &args.record {
        Some(path) => {
            let text = std::fs::read_to_string(&args.scenario).unwrap_or_default();
            let mut rec = PhysicsRecorder::create(path, &ep, text)?;
            let r = ep.run(planner.as_mut(), |v| {
                if let Some(m) = monitor.as_mut() {
                    m.observe(v);
                }
                rec.record(v)
            })?;
            let summary = rec.finish()?;
            eprintln!("recorded {} messages to {}", summary.message_count, path.display());
            r
        }
        None => ep.run(planner.as_mut(), |v| {
            if let Some(m) = monitor.as_mut() {
                m.observe(v);
            }
            Ok(())
        })?,
    };
    if let (Some(p), Some(m)) = (&args.plot, monitor) {
        let (k, traces) = m.finish(&result, time_limit);
        let title = format!("{} · {} · seed {}", result.scenario, result.planner, result.seed);
        crate::viz::save(&RunPicture::of(&ep, title, traces, k.events), p)?;
        eprintln!("drew {}", p.display());
    }
    let wall = started.elapsed().as_secs_f64();
    println!(
        "{} · planner {} · seed {} · {:.1} s sim in {:.2} s wall ({:.0}× real time)",
        result.scenario,
        result.planner,
        result.seed,
        result.sim_time,
        wall,
        result.sim_time / wall.max(1e-9)
    );
    println!("| robot | odometry (m) | arrival (s) | success | shelf contacts | robot contacts | min clearance (m) | decisions |");
    println!("|---|---|---|---|---|---|---|---|");
    for r in &result.robots {
        println!(
            "| {} | {:.2} | {} | {} | {} | {} | {:.3} | {} |",
            r.name,
            r.odometry_distance,
            r.arrival_time.map(|t| format!("{t:.2}")).unwrap_or_else(|| "–".into()),
            r.success,
            r.shelf_contacts,
            r.robot_contacts,
            r.min_clearance,
            r.decisions
        );
    }
    for c in result.contacts.iter().take(20) {
        println!(
            "contact: t {:.2} s, {} touched {} at ({:.2}, {:.2})",
            c.time, result.robots[c.robot].name, c.with, c.x, c.y
        );
    }
    if result.contacts.len() > 20 {
        println!("… {} contacts in all (see --json)", result.contacts.len());
    }
    match result.makespan {
        Some(m) => println!("team makespan {m:.2} s · explored {:.1} %", result.explored_rate * 100.0),
        None => println!(
            "not every robot arrived within {:.0} s · explored {:.1} %",
            result.sim_time,
            result.explored_rate * 100.0
        ),
    }
    if let Some(p) = &args.json {
        std::fs::write(p, serde_json::to_string_pretty(&result)?)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    if args.require_arrival && result.makespan.is_none() {
        let missing: Vec<&str> = result.robots.iter().filter(|r| !r.success).map(|r| r.name.as_str()).collect();
        return Err(crate::error::ResultFailed(format!(
            "{}: {} of {} robots did not arrive ({})",
            result.scenario,
            missing.len(),
            result.robots.len(),
            missing.join(", ")
        ))
        .into());
    }
    Ok(())
}
