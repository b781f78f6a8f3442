//! `orion-sim mapf`: solve one MovingAI instance with a classical MAPF solver.

use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;

use crate::error::InputError;
use crate::mapf::{solve, Graph, MovingAiMap, Scenario, SolveOptions, Solver};

/// Solve the first k agents of a MovingAI scenario; print SoC, makespan, lower bound and time.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// MovingAI `.map` file.
    #[arg(long)]
    pub map: PathBuf,
    /// MovingAI `.scen` file (row i = agent i).
    #[arg(long)]
    pub scen: PathBuf,
    /// Number of agents (the first k scenario rows).
    #[arg(short = 'k', long = "agents")]
    pub k: usize,
    /// Solver.
    #[arg(long, value_enum, default_value = "eecbs")]
    pub solver: Solver,
    /// Suboptimality bound (EECBS).
    #[arg(long, default_value_t = 1.2)]
    pub w: f64,
    /// Time limit in seconds (results under a binding limit depend on machine speed).
    #[arg(long = "time-limit", default_value_t = 60.0)]
    pub time_limit: f64,
    /// Seed of the solver's random choices.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Agents leave the graph at their goals instead of blocking them.
    #[arg(long)]
    pub no_goal_blocking: bool,
    /// LNS2: keep improving the cost until the time limit.
    #[arg(long)]
    pub anytime: bool,
    /// Write the paths, one line per agent: `Agent i: (row,col)->(row,col)->...`.
    #[arg(long)]
    pub paths: Option<PathBuf>,
}

/// Loads a map and the first `k` agents of a scenario as graph vertices. Bad input (a shared
/// start, an unreachable goal, with `goal_blocking` a shared goal) is an error naming the line.
pub fn load_instance(
    map: &PathBuf,
    scen: &PathBuf,
    k: usize,
    goal_blocking: bool,
) -> anyhow::Result<(Graph, Vec<usize>, Vec<usize>)> {
    let map = MovingAiMap::load(map)?;
    let scen = Scenario::load(scen)?;
    let graph = map.to_graph();
    let (starts, goals) = scen.instance(&map, &graph, k)?;
    if goal_blocking {
        scen.check_goals_apart(k)?;
    }
    Ok((graph, starts, goals))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if !(args.w >= 1.0) {
        return Err(InputError::new("--w", format!("must be at least 1, got {}", args.w)).into());
    }
    if !(args.time_limit > 0.0) || !args.time_limit.is_finite() {
        return Err(InputError::new(
            "--time-limit",
            format!("must be a positive number of seconds, got {}", args.time_limit),
        )
        .into());
    }
    if let Some(p) = &args.paths {
        super::validate::check_output(p)?;
    }
    let (graph, starts, goals) = load_instance(&args.map, &args.scen, args.k, !args.no_goal_blocking)?;
    let opts = SolveOptions {
        solver: args.solver,
        w: args.w,
        time_limit: Some(Duration::try_from_secs_f64(args.time_limit).map_err(|_| {
            crate::error::InputError::new(
                "--time-limit",
                format!("{} s is too long", crate::error::num(args.time_limit)),
            )
        })?),
        seed: args.seed,
        goal_blocking: !args.no_goal_blocking,
        anytime: args.anytime,
    };
    let sol = solve(&graph, &starts, &goals, &opts)?;
    println!("solver: {}", args.solver.name());
    println!("agents: {}", args.k);
    println!("soc: {}", sol.soc);
    println!("makespan: {}", sol.makespan);
    println!("lower_bound: {}", sol.lower_bound);
    if let Some(lb) = sol.solver_lower_bound {
        println!("solver_lower_bound: {lb}");
    }
    if let Some(n) = sol.high_level_nodes {
        println!("high_level_nodes: {n}");
    }
    println!("soc_over_lb: {:.4}", sol.soc as f64 / sol.lower_bound.max(1) as f64);
    println!("time_ms: {:.3}", sol.elapsed.as_secs_f64() * 1e3);
    if let Some(out) = &args.paths {
        let file = std::fs::File::create(out).with_context(|| format!("cannot create {}", out.display()))?;
        let mut w = std::io::BufWriter::new(file);
        for (i, p) in sol.paths.iter().enumerate() {
            let cells: Vec<String> = p
                .iter()
                .map(|&v| {
                    let (r, c) = graph.cell(v).expect("grid vertex");
                    format!("({r},{c})")
                })
                .collect();
            writeln!(w, "Agent {i}: {}->", cells.join("->"))?;
        }
        w.flush()?;
    }
    Ok(())
}
