use crate::graph::{CombinedGraph, CurrentGraph, NodeKey};
use crate::mapping::BeliefMaps;
use crate::observe::Observation;

/// Which episode rules a planner runs under.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StageRules {
    /// The ORION reference's dual stage: after arrival an agent must leave and come back;
    /// scripted ground-truth moves for rapid convergence and the back trick (§9).
    ReferenceDualStage,
    /// An agent is finished when it reaches its target (classical baselines).
    SingleStage,
}

/// Everything a planner may read when it decides: the team's belief, never the ground truth.
///
/// The boundary is a type: `maps` is a [`BeliefMaps`], which holds no truth, and the privileged
/// accessor lives on [`crate::mapping::TeamMaps`] only. A planner reads the belief:
///
/// ```
/// use orion_sim::planner::TeamView;
/// fn known_cells(view: &TeamView) -> usize {
///     view.maps.current.data.iter().filter(|&&c| c != orion_sim::map::codes::UNKNOWN).count()
/// }
/// ```
///
/// but cannot name the ground truth, neither as a field:
///
/// ```compile_fail
/// use orion_sim::planner::TeamView;
/// fn peek(view: &TeamView) -> usize {
///     view.maps.truth.data.len()
/// }
/// ```
///
/// nor through the privileged accessor:
///
/// ```compile_fail
/// use orion_sim::planner::TeamView;
/// fn peek(view: &TeamView) -> usize {
///     view.maps.privileged_truth().data.len()
/// }
/// ```
pub struct TeamView<'a> {
    pub maps: &'a BeliefMaps,
    pub combined: &'a CombinedGraph,
    pub current: &'a CurrentGraph,
    /// Node of every agent.
    pub positions: &'a [NodeKey],
    /// Approximate target node of every agent.
    pub targets: &'a [NodeKey],
    pub reached: &'a [bool],
    pub done: &'a [bool],
    /// Observation of every agent when the planner asked for them (`needs_observations`).
    pub observations: &'a [Option<Observation>],
}

/// A planner's choice for one agent.
#[derive(Clone, Debug, PartialEq)]
pub struct Decision {
    /// Next waypoint (a lattice node; the agent's own node means "wait").
    pub next: NodeKey,
    /// The option the agent carries to its next decision (ORION); 0 otherwise.
    pub option: u8,
    /// Network outputs, when the planner is a network (for records and parity checks).
    pub logp: Option<Vec<f32>>,
    pub termination_logit: Option<f32>,
}

impl Decision {
    pub fn goto(next: NodeKey) -> Self {
        Decision { next, option: 0, logp: None, termination_logit: None }
    }
}

/// A planner chooses next waypoints for a set of agents of one team. All agents of a decision
/// step are passed together, so that team planners (MAPF) plan jointly and networks batch.
/// Physics mode calls it with the subset of robots that reached their waypoint.
pub trait Planner: Send {
    fn name(&self) -> &str;
    fn rules(&self) -> StageRules;
    /// Whether the episode must build observations before `decide`.
    fn needs_observations(&self) -> bool {
        false
    }
    /// Decisions for `agents` (ascending ids), in the same order.
    fn decide(&mut self, view: &TeamView, agents: &[usize]) -> anyhow::Result<Vec<Decision>>;
}
