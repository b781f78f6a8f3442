use super::belief::{approximate_target, TeamBelief};
use super::conflicts::{resolve_to_nodes, ConflictRules, Request};
use crate::error::{InputError, InputResult};
use crate::graph::{key_of_coords, los_clear, node_cell, node_coords, Blocks, GtGraph, NodeKey};
use crate::map::OrionPair;
use crate::mapping::{TeamMaps, SENSOR_RANGE_M};
use crate::observe::{BuiltObservation, Observation};
use crate::planner::{Decision, Planner, StageRules, TeamView};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use serde::Serialize;
use std::collections::VecDeque;

/// Sensing positions per move (the reference's NUM_SIM_STEPS).
const SENSING_POINTS_PER_MOVE: usize = 10;

/// Episode settings. Defaults follow the reference (128 steps) except the conflict rules
/// (see [`ConflictRules`]).
#[derive(Clone, Copy, Debug)]
pub struct EpisodeConfig {
    pub max_steps: usize,
    pub conflicts: ConflictRules,
    /// Seed of the one random draw of an episode (the execution order of arrived agents).
    pub seed: u64,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        EpisodeConfig { max_steps: 128, conflicts: ConflictRules::default(), seed: 0 }
    }
}

/// How an agent's move is produced at a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DecisionKind {
    Policy,
    RapidConvergence,
    BackTrick,
    Done,
}

/// Per-step record (positions before the step's moves and what was decided).
#[derive(Clone, Debug, Serialize)]
pub struct StepRecord {
    pub positions: Vec<[f64; 2]>,
    pub kinds: Vec<DecisionKind>,
    pub requested: Vec<[f64; 2]>,
    pub resolved: Vec<[f64; 2]>,
    pub execution_order: Vec<usize>,
    pub logp: Vec<Option<Vec<f32>>>,
    pub termination_logit: Vec<Option<f32>>,
    pub option: Vec<u8>,
}

/// Metrics of a finished episode (orion-reference.md §10). Read back from `eval`'s episodes
/// log, so unknown fields are refused.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeResult {
    pub map: String,
    pub agents: usize,
    pub planner: String,
    pub max_dist: f64,
    pub mean_dist: f64,
    pub min_dist: f64,
    /// 0-based index of the step at which the last agent finished (0 when failed).
    pub steps: usize,
    pub success: bool,
    pub explored_rate: f64,
    pub dist: Vec<f64>,
    /// Positions of all agents after k steps (k = 0: start).
    pub trajectory: Vec<Vec<[f64; 2]>>,
    /// Number of steps at which conflict resolution changed some request.
    pub conflicts_resolved: usize,
}

/// A graph-mode episode: the constant description (targets, collaboration lists, GT graph)
/// and the dynamic team state.
pub struct GraphEpisode {
    pub name: String,
    pub config: EpisodeConfig,
    /// The shared belief (maps, graphs, targets, verification), as in physics mode.
    pub belief: TeamBelief,
    gt: GtGraph,
    /// Raw target positions (the marker cells' coordinates).
    pub target_raw: Vec<(f64, f64)>,
    pub positions: Vec<NodeKey>,
    cells: Vec<(i64, i64)>,
    pub reached: Vec<bool>,
    pub done: Vec<bool>,
    pub prev_option: Vec<u8>,
    pub rapid: Vec<bool>,
    pub back_trick: Vec<bool>,
    rapid_path: Vec<VecDeque<NodeKey>>,
    back_path: Vec<VecDeque<NodeKey>>,
    pub travel: Vec<f64>,
    pub explored_rate: f64,
    pub step_index: usize,
    pub finished_at: Option<usize>,
    pub trajectory: Vec<Vec<[f64; 2]>>,
    pub records: Vec<StepRecord>,
    /// (target, agent) for every target first verified during the last step, by the agent
    /// whose sensing verified it (the training rewards' discovery term).
    pub found_last_step: Vec<(usize, usize)>,
    conflicts_resolved: usize,
    rng: rand_chacha::ChaCha8Rng,
}

fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
}

impl GraphEpisode {
    /// Resets an episode on an ORION map pair with `n_agents` agents (§1.4, §3, §4).
    pub fn new(pair: &OrionPair, n_agents: usize, config: EpisodeConfig) -> InputResult<Self> {
        if n_agents == 0 {
            return Err(InputError::new(&pair.prior_path, "at least one agent is needed"));
        }
        if n_agents > crate::limits::MAX_GRAPH_AGENTS {
            return Err(InputError::new(
                &pair.prior_path,
                format!("at most {} agents are supported in graph mode", crate::limits::MAX_GRAPH_AGENTS),
            ));
        }
        if pair.n_markers() < n_agents {
            return Err(InputError::new(
                &pair.prior_path,
                format!("markers for {} agents only, {n_agents} requested", pair.n_markers()),
            ));
        }
        let maps = TeamMaps::new(pair.truth.clone(), pair.prior.clone(), pair.origin.0, pair.origin.1, pair.cell_size);
        let range_cells = (SENSOR_RANGE_M / maps.cell_size).round_ties_even() as i64;
        let mut belief = TeamBelief::new(maps, (0.0, 0.0), range_cells);
        let gt = GtGraph::new(&belief.maps);
        let prior_order = belief.combined.ordered();
        let (maps, combined) = (&mut belief.maps, &belief.combined);

        // Starts: agent 0 at (0, 0); others at the first marker cell that is a node of both the
        // initial prior graph and the ground-truth graph.
        let mut positions = vec![(0, 0)];
        for i in 1..n_agents {
            let found = pair.start_markers[i].iter().find_map(|&(c, r)| {
                let (x, y) = maps.coords_of(c, r);
                key_of_coords(x, y).filter(|&k| combined.contains(k) && gt.contains(k))
            });
            match found {
                Some(k) => positions.push(k),
                None => {
                    return Err(InputError::new(
                        &pair.prior_path,
                        format!("start marker {} of agent {i} contains no lattice node free in both maps", 208 + i),
                    ))
                }
            }
        }
        if !combined.contains((0, 0)) || !gt.contains((0, 0)) {
            return Err(InputError::new(&pair.prior_path, "agent 0's start (marker 208) is not free in both maps"));
        }
        let cells: Vec<(i64, i64)> = positions.iter().map(|&k| node_cell(maps, k)).collect();
        for &c in &cells {
            maps.sense_reference(c, range_cells);
        }
        maps.update_combined(&cells, range_cells);

        // Approximate targets: the nearest initial prior node that is also a GT node.
        let mut targets = Vec::new();
        let mut target_raw = Vec::new();
        for i in 0..n_agents {
            let (c, r) = pair.target_cells[i];
            let raw = maps.coords_of(c, r);
            let Some(t) = approximate_target(&prior_order, &gt, raw) else {
                return Err(InputError::new(&pair.truth_path, format!("no ground-truth node for target of agent {i}")));
            };
            targets.push(t);
            target_raw.push(raw);
        }
        belief.set_targets(targets);
        belief.delete_changed();

        let mut ep = GraphEpisode {
            name: pair.name(),
            config,
            belief,
            gt,
            target_raw,
            cells,
            reached: vec![false; n_agents],
            done: vec![false; n_agents],
            prev_option: vec![0; n_agents],
            rapid: vec![false; n_agents],
            back_trick: vec![false; n_agents],
            rapid_path: vec![VecDeque::new(); n_agents],
            back_path: vec![VecDeque::new(); n_agents],
            travel: vec![0.0; n_agents],
            explored_rate: 0.0,
            step_index: 0,
            finished_at: None,
            trajectory: Vec::new(),
            records: Vec::new(),
            found_last_step: Vec::new(),
            conflicts_resolved: 0,
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(config.seed),
            positions,
        };
        ep.update_graphs();
        ep.trajectory.push(ep.position_coords());
        Ok(ep)
    }

    /// **Privileged**: the ground-truth graph. Only the imitation expert and the training
    /// critic read it (`crate::train`); planners and observations never do.
    pub fn privileged_gt(&self) -> &GtGraph {
        &self.gt
    }

    pub fn n_agents(&self) -> usize {
        self.positions.len()
    }

    pub fn position_coords(&self) -> Vec<[f64; 2]> {
        self.positions.iter().map(|&k| [node_coords(k).0, node_coords(k).1]).collect()
    }

    pub fn is_finished(&self) -> bool {
        self.done.iter().all(|&d| d) || self.step_index >= self.config.max_steps
    }

    fn update_graphs(&mut self) {
        self.belief.update_graphs(&self.positions);
    }

    /// The observation agent `a` reads at the current decision step.
    pub fn observe(&self, a: usize) -> BuiltObservation {
        self.belief.observe(&self.positions, a, self.prev_option[a])
    }

    /// Moves agent `a` to `next`, sensing at the 10 intermediate cells.
    fn move_agent(&mut self, a: usize, next: NodeKey) {
        let cur = self.cells[a];
        let nc = node_cell(&self.belief.maps, next);
        for q in 1..=SENSING_POINTS_PER_MOVE {
            let t = q as f64 / SENSING_POINTS_PER_MOVE as f64;
            let c = (
                (cur.0 as f64 + (nc.0 - cur.0) as f64 * t).round_ties_even() as i64,
                (cur.1 as f64 + (nc.1 - cur.1) as f64 * t).round_ties_even() as i64,
            );
            self.belief.maps.sense_reference(c, self.belief.range_cells);
        }
        self.positions[a] = next;
        self.cells[a] = nc;
        let before = self.belief.finding.clone();
        self.belief.update_finding();
        for (j, (&b, &f)) in before.iter().zip(&self.belief.finding).enumerate() {
            if f && !b {
                self.found_last_step.push((j, a));
            }
        }
    }

    /// Own target within sensor range and visible both ways on the current map.
    fn target_in_sight(&self, a: usize) -> bool {
        let (p, t) = (node_coords(self.positions[a]), node_coords(self.belief.targets[a]));
        if dist(p, t) >= SENSOR_RANGE_M {
            return false;
        }
        let maps = &self.belief.maps;
        let (pc, tc) = (self.cells[a], node_cell(maps, self.belief.targets[a]));
        los_clear(&maps.current, pc, tc, Blocks::OccupiedUnknown)
            && los_clear(&maps.current, tc, pc, Blocks::OccupiedUnknown)
    }

    /// One decision step: decisions, conflict resolution, moves, map and graph updates.
    pub fn step(&mut self, planner: &mut dyn Planner) -> anyhow::Result<()> {
        let n = self.n_agents();
        let rules = planner.rules();
        let dual = rules == StageRules::ReferenceDualStage;
        let found_signal = self.belief.collaboration[n - 1].iter().all(|&j| self.belief.finding[j]);

        // Which agents the planner decides for.
        let mut kinds = vec![DecisionKind::Policy; n];
        for a in 0..n {
            kinds[a] = if self.done[a] {
                DecisionKind::Done
            } else if dual && !self.reached[a] && self.rapid[a] {
                DecisionKind::RapidConvergence
            } else if dual && self.reached[a] && self.back_trick[a] {
                DecisionKind::BackTrick
            } else {
                DecisionKind::Policy
            };
        }
        let policy_agents: Vec<usize> = (0..n).filter(|&a| kinds[a] == DecisionKind::Policy).collect();
        let observations: Vec<Option<Observation>> = if planner.needs_observations() {
            (0..n).map(|a| policy_agents.contains(&a).then(|| self.observe(a).obs)).collect()
        } else {
            vec![None; n]
        };
        let decisions: Vec<Decision> = if policy_agents.is_empty() {
            Vec::new()
        } else {
            let view = TeamView {
                maps: &self.belief.maps,
                combined: &self.belief.combined,
                current: &self.belief.current,
                positions: &self.positions,
                targets: &self.belief.targets,
                reached: &self.reached,
                done: &self.done,
                observations: &observations,
            };
            planner.decide(&view, &policy_agents)?
        };
        anyhow::ensure!(
            decisions.len() == policy_agents.len(),
            "planner {} returned {} decisions for {} agents",
            planner.name(),
            decisions.len(),
            policy_agents.len()
        );

        let mut requests: Vec<Request> = vec![(0.0, 0.0); n];
        let mut dists = vec![0.0; n];
        let mut logp = vec![None; n];
        let mut term = vec![None; n];
        let mut di = 0;
        for a in 0..n {
            let here = node_coords(self.positions[a]);
            let next: NodeKey = match kinds[a] {
                DecisionKind::Done => {
                    self.prev_option[a] = 0;
                    requests[a] = if self.config.conflicts.parked_agents_block { here } else { self.target_raw[a] };
                    dists[a] = 0.0;
                    continue;
                }
                DecisionKind::RapidConvergence => {
                    self.prev_option[a] = 0;
                    self.rapid_path[a].pop_front().unwrap_or(self.positions[a])
                }
                DecisionKind::BackTrick => {
                    self.prev_option[a] = 0;
                    self.back_path[a].pop_front().unwrap_or(self.positions[a])
                }
                DecisionKind::Policy => {
                    let d = &decisions[di];
                    di += 1;
                    self.prev_option[a] = d.option;
                    logp[a] = d.logp.clone();
                    term[a] = d.termination_logit;
                    d.next
                }
            };
            let nc = node_coords(next);
            requests[a] = nc;
            let onto_target_counts_zero = kinds[a] != DecisionKind::Policy || self.reached[a];
            dists[a] = if next == self.belief.targets[a] && onto_target_counts_zero { 0.0 } else { dist(nc, here) };
            if dual && self.reached[a] && !self.done[a] {
                if self.belief.finding.iter().all(|&f| f) {
                    self.back_trick[a] = true;
                }
                if self.back_trick[a] && self.back_path[a].is_empty() {
                    self.back_path[a] = self.gt.path(next, self.belief.targets[a]).into();
                }
            }
        }

        let resolved =
            resolve_to_nodes(&self.belief.combined, &self.positions, &requests, &dists, self.config.conflicts);
        let changed = resolved.changed;
        if changed > 0 {
            self.conflicts_resolved += 1;
        }

        // Execution order: not-arrived agents by id, then arrived ones (shuffled when exactly two).
        let mut exec: Vec<usize> = (0..n).filter(|&a| !self.reached[a]).collect();
        let mut arrived: Vec<usize> = (0..n).filter(|&a| self.reached[a]).collect();
        if arrived.len() == 2 {
            arrived.shuffle(&mut self.rng);
        }
        exec.extend(arrived);
        let positions_before = self.position_coords();
        self.found_last_step.clear();
        let mut arrive_list = Vec::new();
        let mut executed = Vec::new();
        for &a in &exec {
            if self.done[a] {
                continue;
            }
            executed.push(a);
            let next = resolved.nodes[a];
            self.travel[a] += dist(node_coords(self.positions[a]), node_coords(next));
            self.move_agent(a, next);
            if !self.reached[a] {
                if dual && !self.rapid[a] && self.target_in_sight(a) {
                    let path = self.gt.path(self.positions[a], self.belief.targets[a]);
                    if !path.is_empty() {
                        self.rapid[a] = true;
                        self.rapid_path[a] = path.into();
                    }
                }
                if next == self.belief.targets[a] {
                    self.reached[a] = true;
                    arrive_list.push(a);
                    if !dual {
                        self.done[a] = true;
                    }
                }
            } else if next == self.belief.targets[a] {
                self.done[a] = true;
            }
        }
        if dual && found_signal {
            for &a in &arrive_list {
                self.done[a] = true;
            }
        }

        self.belief.absorb_observations(&self.cells);
        self.explored_rate = self.belief.maps.explored_rate();
        self.update_graphs();

        self.records.push(StepRecord {
            positions: positions_before,
            kinds,
            requested: requests.iter().map(|p| [p.0, p.1]).collect(),
            resolved: resolved.at.iter().map(|p| [p.0, p.1]).collect(),
            execution_order: executed,
            logp,
            termination_logit: term,
            option: self.prev_option.clone(),
        });
        if self.done.iter().all(|&d| d) && self.finished_at.is_none() {
            self.finished_at = Some(self.step_index);
        }
        self.step_index += 1;
        self.trajectory.push(self.position_coords());
        Ok(())
    }

    /// Runs to the end and returns the metrics.
    pub fn run(&mut self, planner: &mut dyn Planner) -> anyhow::Result<EpisodeResult> {
        while !self.is_finished() {
            self.step(planner)?;
        }
        Ok(self.result(planner.name()))
    }

    pub fn result(&self, planner: &str) -> EpisodeResult {
        let n = self.n_agents() as f64;
        let success = self.finished_at.is_some();
        EpisodeResult {
            map: self.name.clone(),
            agents: self.n_agents(),
            planner: planner.to_string(),
            max_dist: self.travel.iter().copied().fold(f64::MIN, f64::max),
            mean_dist: self.travel.iter().sum::<f64>() / n,
            min_dist: self.travel.iter().copied().fold(f64::MAX, f64::min),
            steps: self.finished_at.unwrap_or(0),
            success,
            explored_rate: self.explored_rate,
            dist: self.travel.clone(),
            trajectory: self.trajectory.clone(),
            conflicts_resolved: self.conflicts_resolved,
        }
    }
}
