//! Physics mode's team-level traffic (scenario `flow = true`): the lane lattice kept for the
//! belief, each robot's lane state, and one PIBT decision round ([`crate::episode::flow`]) for
//! the robots that stand on their lane node, which then gives them their waypoints instead of
//! the planner.

use super::*;

/// Under team-level traffic a robot held up this long (s) on its way between two lane nodes
/// turns back to the node it came from.
const FLOW_REVERSE_AFTER: f64 = 5.0;

/// `flow` for `robots` robots on belief maps like `m` stays within
/// [`crate::limits::MAX_FLOW_FIELD_ENTRIES`] (lane nodes × robots), else the error naming `path`.
pub(super) fn flow_size_ok(path: &std::path::Path, m: &crate::mapping::BeliefMaps, robots: usize) -> InputResult<()> {
    let side = |cells: usize| cells as f64 * m.cell_size / crate::episode::flow::LANE_SPACING + 1.0;
    let lanes = side(m.width()) * side(m.height());
    if lanes * robots as f64 > crate::limits::MAX_FLOW_FIELD_ENTRIES {
        return Err(InputError::new(
            path,
            format!(
                "flow: up to {lanes:.0} lane nodes × {robots} robots is above the limit of {:.0} (lane nodes × robots)",
                crate::limits::MAX_FLOW_FIELD_ENTRIES
            ),
        ));
    }
    Ok(())
}

impl PhysicsEpisode {
    /// Team-level traffic for dense fleets: the robots that stand still are given their next
    /// lane node by one PIBT step per decision round on the belief's lane lattice (see
    /// [`crate::episode::flow`]) instead of by the planner; robots parked on their targets may be pushed
    /// aside and come back (their first arrival counts). Call [`Self::check_flow_size`] first
    /// for input of unknown size.
    pub fn set_flow(&mut self, on: bool) {
        self.flow = None;
        if on {
            self.rebuild_lanes();
            // Each robot starts by driving to a lane node of its own: the nearest one no robot
            // before it took.
            let mut taken = rustc_hash::FxHashSet::default();
            for i in 0..self.n_robots() {
                self.robots[i].lane.0 = (i32::MIN, i32::MIN);
                let target = self.flow.as_ref().expect("built").nearest(self.robots[i].target);
                self.take_lane_node(i, &mut taken, target);
            }
        }
    }

    /// Refuses `flow` where its lane lattice and distance fields would not fit
    /// ([`crate::limits::MAX_FLOW_FIELD_ENTRIES`]).
    pub fn check_flow_size(&self) -> InputResult<()> {
        flow_size_ok(&self.scenario.scenario.path, &self.belief.maps, self.n_robots())
    }

    /// Whether the straight way from `p` to a point is clear for the graph's clearance on the
    /// belief.
    fn reaches(&self, p: Pose2) -> impl Fn((f64, f64)) -> bool + '_ {
        let m = &self.belief.maps;
        let c = self.belief.combined.clearance();
        move |q| segment_clear(m, &m.combined, (p.x, p.y), q, Blocks::OccupiedFalseNegative, c)
    }

    /// The way from `p` to `q`: straight where it is clear for the graph's clearance on the
    /// belief, else [`Self::grid_route`].
    fn route(&self, p: Pose2, q: (f64, f64)) -> ((f64, f64), std::collections::VecDeque<(f64, f64)>) {
        if self.reaches(p)(q) {
            (q, Default::default())
        } else {
            self.grid_route((p.x, p.y), q)
        }
    }

    /// Under team-level traffic: robot `i` takes the lane node nearest to it that is not in
    /// `taken` and that it reaches in a straight line (else the nearest free one), with target
    /// node `target`, and heads for it.
    fn take_lane_node(&mut self, i: usize, taken: &mut rustc_hash::FxHashSet<NodeKey>, target: Option<NodeKey>) {
        let p = self.sim.pose(self.robots[i].handle);
        let flow = self.flow.as_ref().expect("flow mode");
        let here = flow.nearest_free((p.x, p.y), taken, self.reaches(p)).unwrap_or(self.robots[i].lane.0);
        taken.insert(here);
        let target = target.unwrap_or(here);
        let waypoint = flow.pos(here).unwrap_or((p.x, p.y));
        let r = &mut self.robots[i];
        r.lane = (here, here, target);
        r.waypoint = waypoint;
        r.approach.clear();
    }

    fn rebuild_lanes(&mut self) {
        let g = &self.belief.combined;
        self.flow_built_for = (g.len(), g.edge_count());
        self.flow = Some(match &self.flow {
            Some(old) => old.relaned(&self.belief.maps, g.clearance()),
            None => crate::episode::flow::FlowGraph::lanes(&self.belief.maps, g.clearance()),
        });
    }

    /// Decision round under team-level traffic: one PIBT step for the robots that stand on
    /// their lane node (waiting, or parked on their target's).
    ///
    /// A robot's lane state is `(from, to, target)`. It holds `from` and `to` until it stands
    /// on `to` (within the waypoint tolerance), when `from` becomes `to`: no robot is granted a
    /// node another robot holds, except the node a pushed robot leaves (PIBT's chains), which
    /// its follower enters behind it. A robot standing on its target's node drives to the
    /// target itself and back to park on the node, holding the nodes around the target
    /// meanwhile. One held up for [`FLOW_REVERSE_AFTER`] on its way between two nodes turns
    /// back to `from` (of two that hold each other up, the one of lower priority). Robots that
    /// gave up (`allow_unreachable`) keep their node and are not moved.
    pub(super) fn decide_flow(&mut self, t: f64) {
        self.rounds += 1;
        let c = self.clock();
        self.update_nodes();
        self.belief.refresh_structure();
        self.charge(c, |p| &mut p.absorb);
        let c = self.clock();
        let g = &self.belief.combined;
        if self.flow_built_for != (g.len(), g.edge_count()) {
            // The belief changed: the lanes follow. A robot heading for a node that moved (a
            // node is fitted anew) heads for where it stands now; robots whose nodes are gone
            // take the nearest free ones.
            let old_to: Vec<Option<(f64, f64)>> =
                self.robots.iter().map(|r| self.flow.as_ref().and_then(|f| f.pos(r.lane.1))).collect();
            self.rebuild_lanes();
            let flow = self.flow.as_ref().expect("built");
            for (r, old) in self.robots.iter_mut().zip(old_to) {
                if let (Some(old), Some(new)) = (old, flow.pos(r.lane.1)) {
                    if r.waypoint == old && r.approach.is_empty() {
                        r.waypoint = new;
                    }
                }
            }
            let mut taken: rustc_hash::FxHashSet<NodeKey> = Default::default();
            for r in &self.robots {
                taken.extend([r.lane.0, r.lane.1].into_iter().filter(|&k| flow.pos(k).is_some()));
            }
            for i in 0..self.n_robots() {
                let flow = self.flow.as_ref().expect("built");
                let (from, to, target) = self.robots[i].lane;
                let target = flow.nearest(self.robots[i].target).unwrap_or(target);
                if flow.pos(from).is_some() && flow.pos(to).is_some() {
                    self.robots[i].lane.2 = target;
                } else {
                    self.take_lane_node(i, &mut taken, Some(target));
                }
            }
        }
        let mut flow = self.flow.take().expect("flow mode");
        let tol = self.scenario.scenario.waypoint_tolerance;
        let n = self.n_robots();
        // PIBT's priority: time since the start for robots that have not arrived (so their
        // order stays fixed and the first of them is sure to get through; a fixed fraction per
        // robot breaks ties), below zero for those that have (they only park).
        let priority: Vec<f64> = (0..n)
            .map(|i| {
                let tie = (i as f64 * 0.618_033_988_749_895).fract();
                if self.robots[i].arrival.is_some() {
                    -2.0 + tie
                } else {
                    t + tie
                }
            })
            .collect();
        let mut still = vec![false; n];
        for i in 0..n {
            if self.robots[i].given_up.is_some() {
                continue;
            }
            let p = self.sim.pose(self.robots[i].handle);
            let (from, to, target) = self.robots[i].lane;
            let to_pos = flow.pos(to).unwrap_or((p.x, p.y));
            let on_to = (p.x - to_pos.0).hypot(p.y - to_pos.1) <= tol;
            let r = &self.robots[i];
            if r.arrival.is_some() && r.waypoint == r.target {
                // Arrived: back to park on the node.
                let (w, rest) = self.route(p, to_pos);
                let r = &mut self.robots[i];
                (r.waypoint, r.approach) = (w, rest);
                r.decided_at = t;
            }
            let r = &self.robots[i];
            let parked_at = r.waypoint == to_pos && r.approach.is_empty();
            if on_to && parked_at && to == target && r.arrival.is_none() {
                // On its target's node: to the target itself, holding the node.
                let (w, rest) = self.route(p, r.target);
                let r = &mut self.robots[i];
                (r.waypoint, r.approach) = (w, rest);
                r.lane.0 = to;
                r.decided_at = t;
                continue;
            }
            let r = &mut self.robots[i];
            if on_to && parked_at {
                r.lane.0 = to;
                still[i] = true;
                if to == target && r.arrival.is_some() {
                    r.done = true;
                }
            } else if from != to {
                if let Some((since, j)) = r.held {
                    let mutual = matches!(self.robots[j].held, Some((_, k)) if k == i);
                    let yields = !mutual || priority[i] < priority[j] || self.robots[j].lane.0 == self.robots[j].lane.1;
                    if t - since >= FLOW_REVERSE_AFTER && yields {
                        let r = &mut self.robots[i];
                        r.lane = (to, from, target);
                        r.waypoint = flow.pos(from).unwrap_or(to_pos);
                        r.held = Some((t, j));
                        r.decided_at = t;
                        self.give_ways += 1;
                    }
                }
            }
        }
        let agents: Vec<crate::episode::flow::FlowAgent> = (0..n)
            .map(|i| {
                let (node, heading, target) = self.robots[i].lane;
                let heading = if still[i] { node } else { heading };
                // On its way between its target's node and the target: the nodes at least as
                // near to the target as that node stay clear of others.
                let moves = !still[i] && self.robots[i].given_up.is_none();
                let holds = if moves && node == target && heading == target {
                    let goal = self.robots[i].target;
                    let q = flow.pos(target).unwrap_or(goal);
                    flow.nodes_within(goal, (q.0 - goal.0).hypot(q.1 - goal.1) + 1e-6)
                } else {
                    Vec::new()
                };
                crate::episode::flow::FlowAgent { node, heading, still: still[i], target, priority: priority[i], holds }
            })
            .collect();
        let next = crate::episode::flow::flow_step(&mut flow, &agents);
        for i in 0..n {
            if !still[i] {
                continue;
            }
            let k = next[i];
            let from = self.robots[i].lane.0;
            self.robots[i].decided_at = t;
            if k == from {
                continue;
            }
            // Pushed aside, or on its way: it comes back to park when the way is free.
            self.robots[i].done = false;
            self.robots[i].lane.1 = k;
            self.robots[i].approach.clear();
            let p = self.sim.pose(self.robots[i].handle);
            self.robots[i].waypoint = flow.pos(k).unwrap_or((p.x, p.y));
            self.robots[i].decisions += 1;
        }
        self.flow = Some(flow);
        self.charge(c, |p| &mut p.planner);
    }
}
