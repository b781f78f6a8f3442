//! The imitation experts and the DAgger rollout planner that mixes an expert with the learner.
//!
//! Two experts (`[dagger] expert` in the training config):
//! - `truth` (**privileged**: it reads the ground-truth graph, taken from
//!   [`crate::episode::GraphEpisode::privileged_gt`] when the episode is built): the next node
//!   of a ground-truth shortest path.
//! - `belief`: the `optimistic` planner's rule on the team's belief (combined-graph edges at
//!   their length, edges only the freespace assumption allows at twice it; moves along
//!   combined-graph edges). It reads no ground truth, so every label is a function of what the
//!   learner itself observes.
//!
//! An expert never feeds an observation: it only labels the learner's observations and, with
//! probability β, executes its own choice. Planners and observation builders stay on the
//! belief side of `TeamView`.

use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rustc_hash::FxHashMap as HashMap;

use super::net::Sample;
use crate::graph::{key_of_coords, node_cell, node_coords, DijkstraResult, GtGraph, NodeKey, UNREACHED};
use crate::map::codes;
use crate::nn::PolicyNet;
use crate::observe::Observation;
use crate::planner::{optimistic_distances, Decision, Planner, StageRules, TeamView};

/// Option labels of the expert: 0 while heading for the own target, 1 after arrival (helping
/// to verify teammates' targets). The reference's scripted moves reset to 0 as well.
pub const OPTION_NAVIGATE: u8 = 0;
pub const OPTION_COOPERATE: u8 = 1;

/// Which expert labels the DAgger rollouts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ExpertKind {
    /// Privileged: ground-truth shortest paths.
    #[default]
    Truth,
    /// The optimistic planner's metric on the belief.
    Belief,
}

enum Metric {
    /// Ground-truth distance tables to every agent's target (privileged).
    Truth(Vec<DijkstraResult>),
    /// Optimistic distances on the belief, computed at each decision.
    Belief,
}

/// An imitation expert for one episode.
pub struct Expert {
    metric: Metric,
    targets: Vec<NodeKey>,
}

fn unverified(view: &TeamView, target: NodeKey) -> bool {
    let (c, r) = node_cell(view.maps, target);
    view.maps.current.get(c as usize, r as usize) != codes::FREE
}

impl Expert {
    /// The privileged expert: it holds the ground-truth distances to each target.
    pub fn truth(gt: &GtGraph, targets: &[NodeKey]) -> Expert {
        Expert {
            metric: Metric::Truth(targets.iter().map(|&t| gt.distances_from(t)).collect()),
            targets: targets.to_vec(),
        }
    }

    /// The belief expert: the optimistic planner's metric; it reads no ground truth.
    pub fn belief(targets: &[NodeKey]) -> Expert {
        Expert { metric: Metric::Belief, targets: targets.to_vec() }
    }

    /// Distances from every node to target `j` under this expert's metric.
    fn table(&self, j: usize, view: &TeamView) -> Table<'_> {
        match &self.metric {
            Metric::Truth(t) => Table::Truth(&t[j]),
            Metric::Belief => Table::Belief(optimistic_distances(view, self.targets[j], &[])),
        }
    }

    /// The target agent `a` should make for, the option label and the distance table to it:
    /// its own target before arrival; after arrival the unverified teammate target nearest
    /// under the metric, or its own target again once every target is verified.
    fn goal(&self, a: usize, view: &TeamView) -> (usize, u8, Table<'_>) {
        if !view.reached[a] {
            return (a, OPTION_NAVIGATE, self.table(a, view));
        }
        let here = view.positions[a];
        let mut best: Option<(f64, usize, Table)> = None;
        for j in (0..self.targets.len()).filter(|&j| j != a && unverified(view, self.targets[j])) {
            let t = self.table(j, view);
            let d = t.dist(here);
            if best.as_ref().is_none_or(|(b, _, _)| d < *b) {
                best = Some((d, j, t));
            }
        }
        match best {
            Some((_, j, t)) => (j, OPTION_COOPERATE, t),
            None => (a, OPTION_COOPERATE, self.table(a, view)),
        }
    }

    /// The expert's slot of `obs.current_edge` and its option: the listed neighbour that
    /// minimises the step length plus its distance to the goal under the metric.
    /// - truth: slots whose node is not free in the truth cost ∞; ties go to the first slot.
    /// - belief: only combined-graph neighbours other than the own node are moves, as for
    ///   the optimistic planner; ties go to the longer step (slot order carries no meaning for a
    ///   permutation-equivariant network, a longer step does).
    ///
    /// When no slot has a finite cost, the neighbour nearest the goal (Euclidean).
    pub fn choose(&self, a: usize, obs: &Observation, view: &TeamView) -> (usize, u8) {
        let (g, option, table) = self.goal(a, view);
        let here = obs.nodes[obs.current_index];
        let here_key = view.positions[a];
        let belief_moves = match table {
            Table::Belief(_) => Some(view.combined.neighbors(here_key).unwrap_or(&[])),
            Table::Truth(_) => None,
        };
        let goal = node_coords(self.targets[g]);
        let mut best: Option<(f64, f64, usize)> = None;
        let mut best_euclid: Option<(f64, usize)> = None;
        for (slot, &j) in obs.current_edge.iter().enumerate() {
            if obs.edge_padding_mask[slot] != 0 {
                continue;
            }
            let p = obs.nodes[j];
            let step = ((p[0] - here[0]).powi(2) + (p[1] - here[1]).powi(2)).sqrt();
            let e = ((p[0] - goal.0).powi(2) + (p[1] - goal.1).powi(2)).sqrt();
            if best_euclid.is_none_or(|(b, _)| e < b) {
                best_euclid = Some((e, slot));
            }
            let Some(k) = key_of_coords(p[0], p[1]) else { continue };
            if let Some(moves) = belief_moves {
                if k == here_key || !moves.contains(&k) {
                    continue;
                }
            }
            let rest = table.dist(k);
            if rest >= UNREACHED {
                continue;
            }
            let c = step + rest;
            let better = match best {
                None => true,
                Some((b, bstep, _)) => {
                    c < b - 1e-9 || (belief_moves.is_some() && (c - b).abs() <= 1e-9 && step > bstep + 1e-9)
                }
            };
            if better {
                best = Some((c, step, slot));
            }
        }
        let slot = best.map(|(_, _, s)| s).or(best_euclid.map(|(_, s)| s)).unwrap_or(0);
        (slot, option)
    }
}

/// A distance table under an expert's metric.
enum Table<'a> {
    Truth(&'a DijkstraResult),
    Belief(HashMap<NodeKey, f64>),
}

impl Table<'_> {
    fn dist(&self, k: NodeKey) -> f64 {
        match self {
            Table::Truth(t) => t.dist_to(k),
            Table::Belief(m) => m.get(&k).copied().unwrap_or(UNREACHED),
        }
    }
}

/// Rollout statistics of one planner.
#[derive(Clone, Copy, Debug, Default)]
pub struct MixStats {
    pub decisions: usize,
    pub expert_executed: usize,
    /// Learner's argmax slot equals the expert's.
    pub agree: usize,
    pub learner_evaluated: usize,
}

/// DAgger's rollout policy: at each policy decision the expert labels the observation; the
/// expert's choice is executed with probability β, else the learner's (argmax, or a sample
/// from its distribution when `sample`). Every labelled observation is kept.
pub struct MixPlanner {
    net: Option<Arc<PolicyNet>>,
    expert: Expert,
    beta: f64,
    sample: bool,
    rng: rand_chacha::ChaCha8Rng,
    /// The network ablation: the learner reads, and the samples keep, transformed inputs.
    pub ablation: crate::planner::Ablation,
    pub samples: Vec<Sample>,
    pub stats: MixStats,
}

impl MixPlanner {
    /// `net` may be `None` only when `beta` is 1 (pure expert).
    pub fn new(net: Option<Arc<PolicyNet>>, expert: Expert, beta: f64, sample: bool, seed: u64) -> MixPlanner {
        MixPlanner {
            net,
            expert,
            beta,
            sample,
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(seed),
            ablation: Default::default(),
            samples: Vec::new(),
            stats: MixStats::default(),
        }
    }
}

pub(super) fn sample_slot(logp: &[f32], u: f64) -> usize {
    let mut acc = 0f64;
    for (i, &l) in logp.iter().enumerate() {
        acc += (l as f64).exp();
        if u < acc {
            return i;
        }
    }
    logp.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).map(|(i, _)| i).unwrap_or(0)
}

impl Planner for MixPlanner {
    fn name(&self) -> &str {
        "dagger"
    }
    fn rules(&self) -> StageRules {
        StageRules::ReferenceDualStage
    }
    fn needs_observations(&self) -> bool {
        true
    }
    fn decide(&mut self, view: &TeamView, agents: &[usize]) -> anyhow::Result<Vec<Decision>> {
        let mut out = Vec::with_capacity(agents.len());
        for &a in agents {
            let raw = view.observations[a].as_ref().ok_or_else(|| anyhow::anyhow!("no observation for agent {a}"))?;
            let (e_slot, mut e_opt) = self.expert.choose(a, raw, view);
            let ablated;
            let obs = if self.ablation.is_none() {
                raw
            } else {
                ablated = self.ablation.applied(raw);
                &ablated
            };
            if self.ablation.without_option {
                e_opt = 0;
            }
            let use_expert = self.beta >= 1.0 || self.rng.random::<f64>() < self.beta;
            let u: f64 = self.rng.random();
            let (slot, option) = if use_expert && self.beta >= 1.0 {
                (e_slot, e_opt)
            } else {
                let net = self.net.as_ref().ok_or_else(|| anyhow::anyhow!("learner network missing"))?;
                let o = net.try_forward(obs)?;
                self.stats.learner_evaluated += 1;
                if o.action_index == e_slot {
                    self.stats.agree += 1;
                }
                if use_expert {
                    (e_slot, e_opt)
                } else if self.sample {
                    (sample_slot(&o.logp, u), o.option)
                } else {
                    (o.action_index, o.option)
                }
            };
            self.stats.decisions += 1;
            if use_expert {
                self.stats.expert_executed += 1;
            }
            self.samples.push(Sample { obs: obs.clone(), action: e_slot, option: e_opt });
            let p = obs.nodes[obs.current_edge[slot]];
            let next = key_of_coords(p[0], p[1]).ok_or_else(|| anyhow::anyhow!("slot {slot} is not a lattice node"))?;
            let option = if self.ablation.without_option { 0 } else { option };
            out.push(Decision { next, option, logp: None, termination_logit: None });
        }
        Ok(out)
    }
}
