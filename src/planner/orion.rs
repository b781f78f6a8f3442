use super::traits::{Decision, Planner, StageRules, TeamView};
use crate::graph::key_of_coords;
use crate::nn::PolicyNet;
use std::sync::Arc;

/// The ORION policy: observation → PolicyNet → next waypoint (argmax), with each agent's
/// option carried between steps by the episode (termination when the logit > 0 flips it;
/// scripted moves reset it to 0). All agents of a step go through one `forward_batch`.
#[derive(Clone, Debug)]
pub struct OrionPlanner {
    net: Arc<PolicyNet>,
    rules: StageRules,
}

impl OrionPlanner {
    pub fn new(net: Arc<PolicyNet>) -> Self {
        OrionPlanner { net, rules: StageRules::ReferenceDualStage }
    }

    /// The "w/o dual-stage" ablation: the network decides until arrival, an agent is finished
    /// on reaching its target, and there are no scripted moves.
    pub fn single_stage(net: Arc<PolicyNet>) -> Self {
        OrionPlanner { net, rules: StageRules::SingleStage }
    }
}

impl Planner for OrionPlanner {
    fn name(&self) -> &str {
        "orion"
    }
    fn rules(&self) -> StageRules {
        self.rules
    }
    fn needs_observations(&self) -> bool {
        true
    }
    fn decide(&mut self, view: &TeamView, agents: &[usize]) -> anyhow::Result<Vec<Decision>> {
        let obs: Vec<_> = agents
            .iter()
            .map(|&a| view.observations[a].as_ref().ok_or_else(|| anyhow::anyhow!("no observation for agent {a}")))
            .collect::<anyhow::Result<_>>()?;
        let outs = self.net.forward_batch(&obs);
        agents
            .iter()
            .zip(obs.iter().zip(outs))
            .map(|(&a, (o, out))| {
                let p = o.nodes[out.next_node_index];
                let next = key_of_coords(p[0], p[1])
                    .ok_or_else(|| anyhow::anyhow!("agent {a}: network chose a non-lattice point {p:?}"))?;
                Ok(Decision {
                    next,
                    option: out.option,
                    logp: Some(out.logp),
                    termination_logit: Some(out.termination_logit),
                })
            })
            .collect()
    }
}
