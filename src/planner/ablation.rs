//! The paper's network ablations, as input transforms shared by training and inference:
//! - **w/o option**: the network never sees an option (`prev_option` is always 0); a run
//!   trained so also keeps both option embeddings at 0 and drops the termination loss, so its
//!   termination head decides nothing;
//! - **w/o current**: the current-graph encoder is fed the combined graph (features and
//!   edges), so the current graph's information never reaches the network;
//! - **w/o combined**: the combined-graph encoder is fed the current graph instead, so the
//!   prior map's information reaches the network only through the move slots.
//!
//! The action space is unchanged in every variant: the slots are still the combined graph's
//! neighbours of the agent's node. A policy trained with an ablation (`[ablation]` in the
//! training config) is evaluated with the same one (`eval --ablation …`); "w/o dual-stage" is
//! the evaluation switch `--single-stage`.

use super::traits::{Decision, Planner, StageRules, TeamView};
use crate::observe::Observation;

/// Which ablations apply (all false: the full network).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ablation {
    pub without_option: bool,
    pub without_current: bool,
    pub without_combined: bool,
}

/// The names `--ablation` takes.
pub const ABLATION_NAMES: [&str; 3] = ["without-option", "without-current", "without-combined"];

impl Ablation {
    pub fn is_none(&self) -> bool {
        *self == Ablation::default()
    }

    /// From a comma-separated list of [`ABLATION_NAMES`] ("none" or "" for none).
    pub fn parse(list: &str) -> Result<Ablation, String> {
        let mut a = Ablation::default();
        for name in list.split(',').map(str::trim).filter(|s| !s.is_empty() && *s != "none") {
            match name {
                "without-option" => a.without_option = true,
                "without-current" => a.without_current = true,
                "without-combined" => a.without_combined = true,
                other => return Err(format!("unknown ablation `{other}` (available: {})", ABLATION_NAMES.join(", "))),
            }
        }
        a.check()?;
        Ok(a)
    }

    /// Both graphs removed leaves the network nothing to read.
    pub fn check(&self) -> Result<(), String> {
        if self.without_current && self.without_combined {
            return Err("without-current and without-combined together leave the network no graph".into());
        }
        Ok(())
    }

    /// "without-option+without-current", or "none".
    pub fn label(&self) -> String {
        let on = [self.without_option, self.without_current, self.without_combined];
        let v: Vec<&str> = ABLATION_NAMES.iter().zip(on).filter(|(_, b)| *b).map(|(n, _)| *n).collect();
        if v.is_empty() {
            "none".into()
        } else {
            v.join("+")
        }
    }

    /// The network input under this ablation.
    pub fn apply(&self, obs: &mut Observation) {
        if self.without_option {
            obs.prev_option = 0;
        }
        if self.without_current {
            obs.navi_node_inputs = obs.node_inputs.clone();
            obs.navi_adj = obs.edge_adj.clone();
        } else if self.without_combined {
            obs.node_inputs = obs.navi_node_inputs.clone();
            obs.edge_adj = obs.navi_adj.clone();
        }
    }

    /// A transformed copy.
    pub fn applied(&self, obs: &Observation) -> Observation {
        let mut o = obs.clone();
        self.apply(&mut o);
        o
    }
}

/// A planner whose observations pass through an ablation first; under w/o option, the option
/// it carries is always 0.
pub struct AblatedPlanner {
    inner: Box<dyn Planner>,
    ablation: Ablation,
    name: String,
}

impl AblatedPlanner {
    pub fn new(inner: Box<dyn Planner>, ablation: Ablation) -> Self {
        let name = format!("{}-{}", inner.name(), ablation.label());
        AblatedPlanner { inner, ablation, name }
    }
}

impl Planner for AblatedPlanner {
    fn name(&self) -> &str {
        &self.name
    }
    fn rules(&self) -> StageRules {
        self.inner.rules()
    }
    fn needs_observations(&self) -> bool {
        self.inner.needs_observations()
    }
    fn decide(&mut self, view: &TeamView, agents: &[usize]) -> anyhow::Result<Vec<Decision>> {
        let obs: Vec<Option<Observation>> =
            view.observations.iter().map(|o| o.as_ref().map(|o| self.ablation.applied(o))).collect();
        let v = TeamView { observations: &obs, ..*view };
        let mut out = self.inner.decide(&v, agents)?;
        if self.ablation.without_option {
            for d in &mut out {
                d.option = 0;
            }
        }
        Ok(out)
    }
}
