//! `orion-sim bench graph`: time per graph-mode decision step (3 agents on test map img_0,
//! the full observation pipeline for every agent, no network), against the reference's ≈16 s.

use crate::episode::{EpisodeConfig, GraphEpisode};
use crate::map::load_orion_pair;
use crate::planner::GreedyPlanner;
use std::path::PathBuf;
use std::time::Instant;

/// The reference implementation's time per decision step (3 agents, test map), seconds.
pub const REFERENCE_SECONDS_PER_STEP: f64 = 16.0;

#[derive(clap::Args, Debug)]
pub struct GraphArgs {
    /// Prior map (default: the shipped worlds/orion img_0).
    #[arg(long)]
    pub prior: Option<PathBuf>,
    #[arg(long)]
    pub truth: Option<PathBuf>,
    #[arg(long, default_value_t = 3)]
    pub agents: usize,
    /// Decision steps to time.
    #[arg(long, default_value_t = 40)]
    pub steps: usize,
}

pub fn run_graph(args: GraphArgs) -> anyhow::Result<()> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("worlds/orion");
    let prior = args.prior.unwrap_or_else(|| root.join("maps_priori_test_new_3/img_0.png"));
    let truth = args.truth.unwrap_or_else(|| root.join("maps_GT_test_new_3/img_0.png"));
    let pair = load_orion_pair(&prior, &truth, args.agents)?;
    let t0 = Instant::now();
    let mut ep = GraphEpisode::new(&pair, args.agents, EpisodeConfig::default())?;
    let reset = t0.elapsed().as_secs_f64();
    let mut planner = GreedyPlanner;
    let (mut t_step, mut t_obs, mut steps) = (0.0, 0.0, 0usize);
    while steps < args.steps && !ep.is_finished() {
        // Observation pipeline for every agent (what a network planner reads) …
        let t = Instant::now();
        let mut nodes = 0;
        for a in 0..ep.n_agents() {
            nodes += std::hint::black_box(ep.observe(a)).obs.n_nodes();
        }
        t_obs += t.elapsed().as_secs_f64();
        std::hint::black_box(nodes);
        // … then the environment step (moves, sensing, maps, graphs).
        let t = Instant::now();
        ep.step(&mut planner)?;
        t_step += t.elapsed().as_secs_f64();
        steps += 1;
    }
    let per_step = (t_step + t_obs) / steps.max(1) as f64;
    println!("graph-mode decision step, {} agents on {} ({} steps timed)", args.agents, pair.name(), steps);
    println!("  reset                      {:8.2} ms", reset * 1e3);
    println!("  observations (all agents)  {:8.2} ms/step", t_obs / steps.max(1) as f64 * 1e3);
    println!("  environment step           {:8.2} ms/step", t_step / steps.max(1) as f64 * 1e3);
    println!("  total                      {:8.2} ms/step", per_step * 1e3);
    println!(
        "  vs reference ≈{REFERENCE_SECONDS_PER_STEP} s/step: {:.0}× faster",
        REFERENCE_SECONDS_PER_STEP / per_step
    );
    Ok(())
}
