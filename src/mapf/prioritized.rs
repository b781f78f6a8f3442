//! Prioritized planning: agents plan one after another, each avoiding all earlier paths.

use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::space_time_astar::{Avoid, SearchFailure, SpaceTimeAStar};
use super::{Deadline, Instance, PathTable, Sipp, SolverFailure};

/// Which single-agent planner prioritized planning uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LowLevel {
    SpaceTimeAStar,
    Sipp,
}

/// Plans `order` one agent at a time into `table` (hard reservations). On failure returns the
/// agent that found no path (the table then holds the agents planned before it).
pub fn plan_order(
    inst: &Instance,
    order: &[usize],
    low: LowLevel,
    table: &mut PathTable,
    deadline: &Deadline,
) -> Result<(), (usize, SearchFailure)> {
    for &i in order {
        let found = match low {
            LowLevel::SpaceTimeAStar => SpaceTimeAStar {
                graph: inst.graph,
                h: &inst.h[i],
                table,
                agent: i,
                constraints: None,
                tie_avoid: None,
                avoid: Avoid::Hard,
                deadline,
            }
            .search(inst.starts[i], inst.goals[i]),
            LowLevel::Sipp => Sipp { graph: inst.graph, h: &inst.h[i], table, agent: i, deadline }
                .search(inst.starts[i], inst.goals[i]),
        };
        match found {
            Ok(p) => table.insert(i, &p.path),
            Err(e) => return Err((i, e)),
        }
    }
    Ok(())
}

fn collect(table: &PathTable, k: usize) -> Vec<Vec<usize>> {
    (0..k).map(|i| table.path(i).to_vec()).collect()
}

/// Prioritized planning in agent index order. Incomplete: fails when some agent, given the
/// earlier paths, has no path at all.
pub fn solve_fixed(inst: &Instance, low: LowLevel, deadline: &Deadline) -> Result<Vec<Vec<usize>>, SolverFailure> {
    let k = inst.num_agents();
    let order: Vec<usize> = (0..k).collect();
    let mut table = PathTable::new(inst.graph.num_vertices(), k, inst.goal_blocking);
    match plan_order(inst, &order, low, &mut table, deadline) {
        Ok(()) => Ok(collect(&table, k)),
        Err((_, SearchFailure::Timeout)) => Err(SolverFailure::Timeout),
        Err((i, SearchFailure::NoPath)) => Err(SolverFailure::Failed(format!(
            "agent {i} has no path avoiding the agents planned before it (order 0..{k})"
        ))),
    }
}

/// Prioritized planning with SIPP: index order first, then seeded random orders until one
/// succeeds or the deadline passes (without a deadline it stops after 100 orders).
pub fn solve_restarts(inst: &Instance, seed: u64, deadline: &Deadline) -> Result<Vec<Vec<usize>>, SolverFailure> {
    let k = inst.num_agents();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut order: Vec<usize> = (0..k).collect();
    let mut last_fail = 0;
    for attempt in 0..100usize {
        if attempt > 0 {
            // Move the agent that failed to the front: a cheap, common repair of the order.
            order.shuffle(&mut rng);
            if let Some(pos) = order.iter().position(|&a| a == last_fail) {
                order[..=pos].rotate_right(1);
            }
        }
        let mut table = PathTable::new(inst.graph.num_vertices(), k, inst.goal_blocking);
        match plan_order(inst, &order, LowLevel::Sipp, &mut table, deadline) {
            Ok(()) => return Ok(collect(&table, k)),
            Err((_, SearchFailure::Timeout)) => return Err(SolverFailure::Timeout),
            Err((i, SearchFailure::NoPath)) => last_fail = i,
        }
        if deadline.expired() {
            return Err(SolverFailure::Timeout);
        }
    }
    Err(SolverFailure::Failed("no priority order out of 100 tried gives every agent a path".into()))
}
