//! The belief imitation expert: its choices cost what the optimistic planner's choices cost
//! under the optimistic metric, and it reads nothing but the belief (it is built from the
//! targets alone).

mod nn_common;

use orion_sim::episode::{EpisodeConfig, GraphEpisode};
use orion_sim::graph::{key_of_coords, node_coords, NodeKey};
use orion_sim::map::load_orion_pair;
use orion_sim::planner::{optimistic_distances, Decision, OptimisticPlanner, Planner, StageRules, TeamView};
use orion_sim::train::Expert;

fn len(a: NodeKey, b: NodeKey) -> f64 {
    let (p, q) = (node_coords(a), node_coords(b));
    ((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt()
}

/// Drives the episode with the belief expert; at each decision of an agent still heading for
/// its own target (no teammate parked), compares the expert's move with the optimistic
/// planner's under the optimistic metric.
struct Compare {
    expert: Expert,
    compared: usize,
    mismatches: Vec<String>,
}

impl Planner for Compare {
    fn name(&self) -> &str {
        "compare"
    }
    fn rules(&self) -> StageRules {
        StageRules::ReferenceDualStage
    }
    fn needs_observations(&self) -> bool {
        true
    }
    fn decide(&mut self, view: &TeamView, agents: &[usize]) -> anyhow::Result<Vec<Decision>> {
        let mut out = Vec::new();
        for &a in agents {
            let obs = view.observations[a].as_ref().unwrap();
            let (slot, option) = self.expert.choose(a, obs, view);
            let p = obs.nodes[obs.current_edge[slot]];
            let mine = key_of_coords(p[0], p[1]).unwrap();
            if !view.reached[a] && !view.done.iter().any(|&d| d) {
                let theirs = OptimisticPlanner.decide(view, &[a])?[0].next;
                let table = optimistic_distances(view, view.targets[a], &[]);
                let from = view.positions[a];
                let cost = |k: NodeKey| len(from, k) + table.get(&k).copied().unwrap_or(f64::INFINITY);
                if table.contains_key(&theirs) {
                    self.compared += 1;
                    if (cost(mine) - cost(theirs)).abs() > 1e-9 {
                        self.mismatches.push(format!(
                            "agent {a} at {from:?}: expert {mine:?} costs {}, optimistic {theirs:?} costs {}",
                            cost(mine),
                            cost(theirs)
                        ));
                    }
                }
            }
            out.push(Decision { next: mine, option, logp: None, termination_logit: None });
        }
        Ok(out)
    }
}

#[test]
fn belief_expert_moves_as_the_optimistic_planner_does() {
    let maps = nn_common::orion_maps();
    let mut total = 0;
    let mut solved = 0;
    for img in ["img_2990", "img_2991", "img_2995"] {
        let pair = load_orion_pair(
            &maps.join("maps_priori").join(format!("{img}.png")),
            &maps.join("maps_GT").join(format!("{img}.png")),
            3,
        )
        .unwrap();
        let mut ep = GraphEpisode::new(&pair, 3, EpisodeConfig { max_steps: 128, ..Default::default() }).unwrap();
        let mut cmp = Compare { expert: Expert::belief(&ep.belief.targets), compared: 0, mismatches: Vec::new() };
        let r = ep.run(&mut cmp).unwrap();
        assert!(cmp.mismatches.is_empty(), "{img}: {:#?}", cmp.mismatches);
        assert!(cmp.compared >= 10, "{img}: only {} decisions compared", cmp.compared);
        total += cmp.compared;
        solved += r.success as usize;
    }
    eprintln!("{total} decisions compared, {solved} of 3 episodes solved by the expert");
    assert!(solved >= 2, "the belief expert solved {solved} of 3 episodes");
}
