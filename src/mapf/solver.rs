//! The single entry point: pick a solver by name, get collision-free paths or a clear failure.

use std::time::Duration;

use super::{validate, Cost, Deadline, Graph, Instance};

/// The available MAPF solvers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Solver {
    /// Prioritized planning (agents in index order) with space-time A*.
    Astar,
    /// Prioritized planning (agents in index order) with SIPP.
    Sipp,
    /// Prioritized planning with SIPP and seeded random restarts of the order until the limit.
    Pp,
    /// PIBT (Okumura et al. 2019): one-step priority inheritance, run until all are at goals.
    Pibt,
    /// EECBS (Li, Ruml, Koenig 2021): bounded-suboptimal CBS with explicit estimation search.
    Eecbs,
    /// MAPF-LNS2 (Li et al. 2022): PP start, collision-repair LNS with adaptive destroy choice.
    Lns2,
}

impl Solver {
    pub fn name(self) -> &'static str {
        match self {
            Solver::Astar => "astar",
            Solver::Sipp => "sipp",
            Solver::Pp => "pp",
            Solver::Pibt => "pibt",
            Solver::Eecbs => "eecbs",
            Solver::Lns2 => "lns2",
        }
    }
}

/// Options shared by all solvers.
#[derive(Clone, Debug)]
pub struct SolveOptions {
    pub solver: Solver,
    /// Suboptimality bound of EECBS (and of its focal low level).
    pub w: f64,
    /// Wall-clock limit; `None` = unlimited (every solver still terminates, see [`MapfError`]).
    pub time_limit: Option<Duration>,
    /// Seed of every random choice (ChaCha8 streams).
    pub seed: u64,
    /// Agents keep blocking their goals after arrival (MovingAI convention). Off: they leave.
    pub goal_blocking: bool,
    /// LNS2: after the first collision-free solution, keep improving the cost until the limit.
    pub anytime: bool,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            solver: Solver::Eecbs,
            w: 1.2,
            time_limit: Some(Duration::from_secs(60)),
            seed: 0,
            goal_blocking: true,
            anytime: false,
        }
    }
}

/// A validated solution.
#[derive(Clone, Debug)]
pub struct Solution {
    /// One path per agent: vertex ids per timestep, from its start to its last arrival at its goal.
    pub paths: Vec<Vec<usize>>,
    /// Sum of costs, recomputed by the validator.
    pub soc: Cost,
    /// Largest last-arrival time (steps).
    pub makespan: usize,
    /// Sum of single-agent shortest-path costs.
    pub lower_bound: Cost,
    /// The solver's own proven lower bound on the optimal SoC, where it has one (EECBS).
    pub solver_lower_bound: Option<Cost>,
    /// High-level (constraint tree) nodes generated, for EECBS.
    pub high_level_nodes: Option<usize>,
    /// Wall time spent in the solver.
    pub elapsed: Duration,
}

impl Solution {
    /// Each agent's vertex at the next timestep (its start when it is already at its goal):
    /// what a per-step replanning planner executes before planning again.
    pub fn next_vertices(&self) -> Vec<usize> {
        self.paths.iter().map(|p| p.get(1).copied().unwrap_or(p[0])).collect()
    }
}

/// Why no solution came back.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MapfError {
    #[error("invalid MAPF instance: {0}")]
    InvalidInstance(String),
    /// Some agents cannot reach their goals at all (no path in the graph).
    #[error("goal unreachable for agents {agents:?}")]
    Unreachable { agents: Vec<usize> },
    /// The time limit passed before a solution was found.
    #[error("{solver} found no solution within the time limit of {limit_s:.3} s")]
    TimeLimit { solver: &'static str, limit_s: f64 },
    /// The solver gave up (search space exhausted, step cap reached); the instance may still be solvable.
    #[error("{solver} failed: {reason}")]
    Failed { solver: &'static str, reason: String },
    /// A solver returned an invalid solution (a bug; reported rather than hidden).
    #[error("{solver} returned an invalid solution: {reason}")]
    Invalid { solver: &'static str, reason: String },
}

/// Solves a MAPF instance on `graph`: agent `i` goes from `starts[i]` to `goals[i]` (vertex ids).
/// The returned paths are checked by the independent validator before they are returned.
///
/// This is the function the CLI and the per-step replanning planner call. It never hangs: with
/// a time limit it returns [`MapfError::TimeLimit`]; without one, every search space is finite.
pub fn solve(graph: &Graph, starts: &[usize], goals: &[usize], opts: &SolveOptions) -> Result<Solution, MapfError> {
    let deadline = Deadline::after(opts.time_limit);
    let inst = Instance::new(graph, starts, goals, opts.goal_blocking)?;
    let timeout = || MapfError::TimeLimit {
        solver: opts.solver.name(),
        limit_s: opts.time_limit.map_or(f64::INFINITY, |d| d.as_secs_f64()),
    };
    let mut solver_lb = None;
    let mut high_level_nodes = None;
    let paths = match opts.solver {
        Solver::Astar => super::prioritized::solve_fixed(&inst, super::LowLevel::SpaceTimeAStar, &deadline),
        Solver::Sipp => super::prioritized::solve_fixed(&inst, super::LowLevel::Sipp, &deadline),
        Solver::Pp => super::prioritized::solve_restarts(&inst, opts.seed, &deadline),
        Solver::Pibt => super::pibt::solve(&inst, opts.seed, &deadline),
        Solver::Eecbs => super::eecbs::solve(&inst, opts.w, &deadline).map(|(p, lb, nodes)| {
            solver_lb = Some(lb);
            high_level_nodes = Some(nodes);
            p
        }),
        Solver::Lns2 => super::lns2::solve(&inst, opts.seed, opts.anytime, &deadline),
    };
    let paths = match paths {
        Ok(p) => p,
        Err(super::SolverFailure::Timeout) => return Err(timeout()),
        Err(super::SolverFailure::Failed(reason)) => {
            return Err(MapfError::Failed { solver: opts.solver.name(), reason })
        }
    };
    let elapsed = deadline.elapsed();
    let stats = validate(graph, starts, goals, &paths, opts.goal_blocking)
        .map_err(|e| MapfError::Invalid { solver: opts.solver.name(), reason: e.to_string() })?;
    Ok(Solution {
        paths,
        soc: stats.soc,
        makespan: stats.makespan,
        lower_bound: inst.lower_bound(),
        solver_lower_bound: solver_lb,
        high_level_nodes,
        elapsed,
    })
}

/// What a solver module reports when it has no solution.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SolverFailure {
    Timeout,
    Failed(String),
}
