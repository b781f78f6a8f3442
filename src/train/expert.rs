//! The imitation expert (**privileged**: it reads the ground-truth graph) and the DAgger
//! rollout planner that mixes it with the learner.
//!
//! The expert never feeds an observation: it only labels the learner's observations and,
//! with probability β, executes its own choice. Planners and observation builders stay on
//! the belief side of `TeamView`; the expert holds its ground-truth distances itself, taken
//! from [`crate::episode::GraphEpisode::privileged_gt`] when the episode is built.

use std::sync::Arc;

use rand::{RngExt, SeedableRng};

use super::net::Sample;
use crate::graph::{key_of_coords, node_cell, node_coords, DijkstraResult, GtGraph, NodeKey, UNREACHED};
use crate::map::codes;
use crate::nn::PolicyNet;
use crate::observe::Observation;
use crate::planner::{Decision, Planner, StageRules, TeamView};

/// Option labels of the expert: 0 while heading for the own target, 1 after arrival (helping
/// to verify teammates' targets). The reference's scripted moves reset to 0 as well.
pub const OPTION_NAVIGATE: u8 = 0;
pub const OPTION_COOPERATE: u8 = 1;

/// Ground-truth distance tables to every agent's target.
pub struct Expert {
    to_target: Vec<DijkstraResult>,
    targets: Vec<NodeKey>,
}

impl Expert {
    pub fn new(gt: &GtGraph, targets: &[NodeKey]) -> Expert {
        Expert { to_target: targets.iter().map(|&t| gt.distances_from(t)).collect(), targets: targets.to_vec() }
    }

    /// The node agent `a` should make for and the option label: its own target before arrival;
    /// after arrival the unverified teammate target nearest by ground truth, or its own
    /// target again once every target is verified.
    fn goal(&self, a: usize, view: &TeamView) -> (usize, u8) {
        if !view.reached[a] {
            return (a, OPTION_NAVIGATE);
        }
        let here = view.positions[a];
        let unverified = |j: usize| {
            let (c, r) = node_cell(view.maps, self.targets[j]);
            view.maps.current.get(c as usize, r as usize) != codes::FREE
        };
        let best = (0..self.targets.len())
            .filter(|&j| j != a && unverified(j))
            .min_by(|&i, &j| self.to_target[i].dist_to(here).total_cmp(&self.to_target[j].dist_to(here)));
        match best {
            Some(j) => (j, OPTION_COOPERATE),
            None => (a, OPTION_COOPERATE),
        }
    }

    /// The expert's slot of `obs.current_edge`: the listed neighbour that minimises the step
    /// length plus its ground-truth distance to the goal (so the next node of a ground-truth
    /// shortest path whenever the belief graph links it). Slots whose node is not free in the
    /// truth cost ∞; when all do, the neighbour nearest the goal (Euclidean). Ties: first slot.
    pub fn choose(&self, a: usize, obs: &Observation, view: &TeamView) -> (usize, u8) {
        let (g, option) = self.goal(a, view);
        let table = &self.to_target[g];
        let here = obs.nodes[obs.current_index];
        let goal = node_coords(self.targets[g]);
        let mut best: Option<(f64, usize)> = None;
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
            let rest = key_of_coords(p[0], p[1]).map(|k| table.dist_to(k)).unwrap_or(UNREACHED);
            if rest >= UNREACHED {
                continue;
            }
            let c = step + rest;
            if best.is_none_or(|(b, _)| c < b - 1e-9) {
                best = Some((c, slot));
            }
        }
        let slot = best.or(best_euclid).map(|(_, s)| s).unwrap_or(0);
        (slot, option)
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
            samples: Vec::new(),
            stats: MixStats::default(),
        }
    }
}

fn sample_slot(logp: &[f32], u: f64) -> usize {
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
            let obs = view.observations[a].as_ref().ok_or_else(|| anyhow::anyhow!("no observation for agent {a}"))?;
            let (e_slot, e_opt) = self.expert.choose(a, obs, view);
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
            out.push(Decision { next, option, logp: None, termination_logit: None });
        }
        Ok(out)
    }
}
