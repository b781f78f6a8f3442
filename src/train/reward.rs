//! The option-critic stage's rewards (orion-reference.md §11.2), per agent per step.
//!
//! **Privileged**: the terms read the ground truth (distances on the ground-truth graph,
//! visibility on the true map); only training computes them.
//!
//! Our reading of the spec where it leaves room:
//! - *progress* uses the 5×5 ground-truth graph distance to the own target (the reference's
//!   "A*" length), before and after the move;
//! - *optimal-path nodes* of an agent are the lattice nodes on any shortest path to its target
//!   on the 3×3 ground-truth graph (the 5×5 graph restricted to the 8 nearest neighbours),
//!   recomputed from every agent's location at every step;
//! - *visible* means within 20 m and a clear line (OCCUPIED or UNKNOWN block) on the true map
//!   in either direction;
//! - the *team term* counts, over the agents not yet arrived, their optimal-path nodes that
//!   were not FREE on the current map before the step and are now; an agent's own newly seen
//!   nodes already paid in its exploration term are not counted again for it;
//! - "useful exploration" of an arrived agent: after one of its moves, some teammate not yet
//!   arrived still has an unobserved optimal-path node within 50 cells that it sees;
//! - the discovery bonus goes to the agent whose sensing first verified a teammate's target,
//!   when that teammate's next location is more than 20 m from it or has no clear line to it
//!   on the current map.

use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

use crate::episode::GraphEpisode;
use crate::graph::{dijkstra, los_clear, node_cell, node_coords, Blocks, DijkstraResult, GtGraph, NodeKey, UNREACHED};
use crate::map::codes;
use crate::mapping::SENSOR_RANGE_M;

/// Reward constants (§11.2).
pub const STEP_COST: f64 = -0.4;
pub const PROGRESS_SCALE: f64 = 32.0;
pub const NODES_SCALE: f64 = 20.0;
pub const DISCOVERY_BONUS: f64 = 10.0;
pub const RAPID_BONUS: f64 = 20.0;
pub const RETURN_BONUS: f64 = 20.0;
pub const FINISH_BONUS: f64 = 25.0;
/// Radius (cells) of "useful exploration" around an arrived agent.
pub const USEFUL_RADIUS_CELLS: f64 = 50.0;

/// One agent's reward at one step, by term.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RewardTerms {
    pub step: f64,
    pub progress: f64,
    pub exploration: f64,
    pub discovery: f64,
    pub rapid: f64,
    pub return_bonus: f64,
    pub team: f64,
    pub finish: f64,
}

impl RewardTerms {
    pub fn total(&self) -> f64 {
        self.step
            + self.progress
            + self.exploration
            + self.discovery
            + self.rapid
            + self.return_bonus
            + self.team
            + self.finish
    }
}

/// What happened to one agent during a step, in the counts the reward is made of.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepFacts {
    /// The agent had not reached its target before the step.
    pub pre_arrival: bool,
    /// Ground-truth distances to the own target before and after the move (pre-arrival).
    pub dist_before: f64,
    pub dist_after: f64,
    /// Own optimal-path nodes newly visible from the new location.
    pub new_path_nodes: usize,
    /// Teammate targets this agent verified first, under the bonus's condition.
    pub discoveries: usize,
    /// Rapid convergence began at this step.
    pub rapid_started: bool,
    /// Post-arrival: stepped back onto the own target after useful exploration.
    pub returned_useful: bool,
    /// Team term: unarrived agents' optimal-path nodes newly observed FREE.
    pub team_nodes: usize,
    /// Every agent is done after this step (and was not before).
    pub all_done: bool,
}

/// The reward of one agent from its step facts (§11.2's numbers).
pub fn reward(f: &StepFacts) -> RewardTerms {
    let mut r = RewardTerms { step: STEP_COST, ..Default::default() };
    if f.pre_arrival {
        if f.dist_before < UNREACHED && f.dist_after < UNREACHED {
            r.progress = (f.dist_before - f.dist_after) / PROGRESS_SCALE;
        }
        r.exploration = f.new_path_nodes as f64 / NODES_SCALE;
        if f.rapid_started {
            r.rapid = RAPID_BONUS;
        }
    } else if f.returned_useful {
        r.return_bonus = RETURN_BONUS;
    }
    r.discovery = DISCOVERY_BONUS * f.discoveries as f64;
    r.team = f.team_nodes as f64 / NODES_SCALE;
    if f.all_done {
        r.finish = FINISH_BONUS;
    }
    r
}

/// The state of an episode before a step, for [`RewardTracker::after`].
pub struct PreStep {
    positions: Vec<NodeKey>,
    reached: Vec<bool>,
    done: Vec<bool>,
    rapid: Vec<bool>,
    /// Per agent not yet arrived: its optimal-path nodes from the pre-move location.
    paths: Vec<Vec<NodeKey>>,
    /// Per agent not yet arrived: those of its path nodes not FREE on the current map.
    unobserved: Vec<Vec<NodeKey>>,
}

/// Per-episode reward bookkeeping: ground-truth tables and the useful-exploration flags.
pub struct RewardTracker {
    /// 3×3 ground-truth adjacency (each list contains the node itself).
    gt3: HashMap<NodeKey, Vec<NodeKey>>,
    order: Vec<NodeKey>,
    /// 3×3 distances from each agent's target.
    to_target3: Vec<DijkstraResult>,
    /// 5×5 distances from each agent's target.
    to_target5: Vec<DijkstraResult>,
    useful: Vec<bool>,
}

fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
}

impl RewardTracker {
    pub fn new(ep: &GraphEpisode) -> RewardTracker {
        let gt: &GtGraph = ep.privileged_gt();
        let order = gt.ordered();
        let gt3: HashMap<NodeKey, Vec<NodeKey>> = order
            .iter()
            .map(|&k| {
                let nb = gt.neighbors(k).unwrap_or(&[]);
                (k, nb.iter().copied().filter(|o| (o.0 - k.0).abs() <= 1 && (o.1 - k.1).abs() <= 1).collect())
            })
            .collect();
        let to_target3 =
            ep.belief.targets.iter().map(|&t| dijkstra(&order, t, |k| gt3.get(&k).map(|v| v.as_slice()))).collect();
        let to_target5 = ep.belief.targets.iter().map(|&t| gt.distances_from(t)).collect();
        RewardTracker { gt3, order, to_target3, to_target5, useful: vec![false; ep.n_agents()] }
    }

    /// Nodes on any shortest 3×3 ground-truth path from `from` to agent `a`'s target.
    pub fn optimal_path_nodes(&self, a: usize, from: NodeKey) -> Vec<NodeKey> {
        let to_t = &self.to_target3[a];
        let total = to_t.dist_to(from);
        if total >= UNREACHED {
            return Vec::new();
        }
        let from_s = dijkstra(&self.order, from, |k| self.gt3.get(&k).map(|v| v.as_slice()));
        let mut v: Vec<NodeKey> = self
            .order
            .iter()
            .copied()
            .filter(|&k| {
                let (a, b) = (from_s.dist_to(k), to_t.dist_to(k));
                a < UNREACHED && b < UNREACHED && a + b <= total + 1e-6
            })
            .collect();
        v.sort_unstable();
        v
    }

    pub fn before(&self, ep: &GraphEpisode) -> PreStep {
        let n = ep.n_agents();
        let mut paths = vec![Vec::new(); n];
        let mut unobserved = vec![Vec::new(); n];
        for a in 0..n {
            if !ep.reached[a] && !ep.done[a] {
                paths[a] = self.optimal_path_nodes(a, ep.positions[a]);
                unobserved[a] = paths[a].iter().copied().filter(|&k| !observed_free(ep, k)).collect();
            }
        }
        PreStep {
            positions: ep.positions.clone(),
            reached: ep.reached.clone(),
            done: ep.done.clone(),
            rapid: ep.rapid.clone(),
            paths,
            unobserved,
        }
    }

    /// The rewards of the step just taken (`None` for agents that were done before it).
    pub fn after(&mut self, ep: &GraphEpisode, pre: &PreStep) -> Vec<Option<RewardTerms>> {
        let n = ep.n_agents();
        let all_done = ep.done.iter().all(|&d| d) && !pre.done.iter().all(|&d| d);
        let resolved: Vec<(f64, f64)> = match ep.records.last() {
            Some(r) => r.resolved.iter().map(|p| (p[0], p[1])).collect(),
            None => ep.positions.iter().map(|&k| node_coords(k)).collect(),
        };
        // Newly observed path nodes of every agent not yet arrived before the step.
        let newly: Vec<HashSet<NodeKey>> =
            (0..n).map(|j| pre.unobserved[j].iter().copied().filter(|&k| observed_free(ep, k)).collect()).collect();
        let mut out = vec![None; n];
        for a in 0..n {
            if pre.done[a] {
                continue;
            }
            let mut f = StepFacts { pre_arrival: !pre.reached[a], all_done, ..Default::default() };
            let mut seen = HashSet::default();
            if f.pre_arrival {
                f.dist_before = self.to_target5[a].dist_to(pre.positions[a]);
                f.dist_after = self.to_target5[a].dist_to(ep.positions[a]);
                for &k in &pre.paths[a] {
                    if visible(ep, ep.positions[a], k) && !visible(ep, pre.positions[a], k) {
                        seen.insert(k);
                    }
                }
                f.new_path_nodes = seen.len();
                f.rapid_started = ep.rapid[a] && !pre.rapid[a];
            } else {
                f.returned_useful = ep.done[a] && self.useful[a];
            }
            for &(j, finder) in &ep.found_last_step {
                if finder != a || j == a {
                    continue;
                }
                let t = ep.belief.targets[j];
                let (tx, ty) = node_coords(t);
                let next = resolved.get(j).copied().unwrap_or(node_coords(ep.positions[j]));
                let far = dist(next, (tx, ty)) > SENSOR_RANGE_M;
                let maps = &ep.belief.maps;
                let nc = maps.cell_of(next.0, next.1);
                let blocked = !los_clear(&maps.current, nc, node_cell(maps, t), Blocks::OccupiedUnknown);
                if far || blocked {
                    f.discoveries += 1;
                }
            }
            f.team_nodes = (0..n)
                .filter(|&j| !pre.reached[j] && !pre.done[j])
                .map(|j| newly[j].iter().filter(|k| j != a || !seen.contains(k)).count())
                .sum();
            out[a] = Some(reward(&f));
        }
        // Useful exploration of arrived agents, judged after their moves.
        for a in 0..n {
            if !ep.reached[a] || ep.done[a] || self.useful[a] {
                continue;
            }
            let here = ep.positions[a];
            let radius = USEFUL_RADIUS_CELLS * ep.belief.maps.cell_size;
            self.useful[a] = (0..n).filter(|&j| j != a && !ep.reached[j] && !ep.done[j]).any(|j| {
                pre.paths[j].iter().any(|&k| {
                    !observed_free(ep, k) && dist(node_coords(k), node_coords(here)) <= radius && visible(ep, here, k)
                })
            });
        }
        out
    }
}

/// The node's cell is FREE on the current map.
fn observed_free(ep: &GraphEpisode, k: NodeKey) -> bool {
    let maps = &ep.belief.maps;
    let (c, r) = node_cell(maps, k);
    maps.current.in_bounds(c, r) && maps.current.get(c as usize, r as usize) == codes::FREE
}

/// Within sensor range and a clear line on the true map, either way (privileged).
fn visible(ep: &GraphEpisode, from: NodeKey, k: NodeKey) -> bool {
    if dist(node_coords(from), node_coords(k)) > SENSOR_RANGE_M {
        return false;
    }
    let maps = &ep.belief.maps;
    let truth = maps.privileged_truth();
    let (a, b) = (node_cell(maps, from), node_cell(maps, k));
    los_clear(truth, a, b, Blocks::OccupiedUnknown) || los_clear(truth, b, a, Blocks::OccupiedUnknown)
}
