use crate::graph::{
    global_frontiers, node_cell, node_coords, window_frontiers, CombinedGraph, CurrentGraph, NodeKey, Window,
};
use crate::map::codes;
use crate::mapping::TeamMaps;
use crate::observe::{build_observation, BuiltObservation, ObsInput};
use rustc_hash::FxHashSet as HashSet;

/// The team's shared belief and everything derived from it: maps, combined and current graphs,
/// target verification. Graph mode and physics mode both drive this one object; only how
/// cells get observed differs (reference ray walk vs LiDAR evidence).
pub struct TeamBelief {
    pub maps: TeamMaps,
    pub combined: CombinedGraph,
    pub current: CurrentGraph,
    /// Approximate target (node) of every agent.
    pub targets: Vec<NodeKey>,
    /// Fixed per agent: the 3 targets nearest its own (own first).
    pub collaboration: Vec<Vec<usize>>,
    /// Per target: its cell has been observed FREE.
    pub finding: Vec<bool>,
    target_cells: Vec<(i64, i64)>,
    /// Sensor range in cells (the belief-mask rays).
    pub range_cells: i64,
    /// Tie-breaking of the guidepost searches.
    pub ties: crate::graph::TieBreak,
}

fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
}

/// The 3 targets nearest to agent i's target (own first).
pub fn collaboration_lists(targets: &[NodeKey]) -> Vec<Vec<usize>> {
    targets
        .iter()
        .map(|&t| {
            let tc = node_coords(t);
            let mut idx: Vec<usize> = (0..targets.len()).collect();
            idx.sort_by(|&a, &b| dist(node_coords(targets[a]), tc).total_cmp(&dist(node_coords(targets[b]), tc)));
            idx.truncate(3);
            idx
        })
        .collect()
}

/// The node an agent actually aims for: the node of the initial prior graph nearest to the
/// raw target that is also a ground-truth node (ties: node order).
pub fn approximate_target(prior_order: &[NodeKey], gt: &crate::graph::GtGraph, raw: (f64, f64)) -> Option<NodeKey> {
    let mut cands: Vec<(f64, usize)> =
        prior_order.iter().enumerate().map(|(j, &k)| (dist(node_coords(k), raw), j)).collect();
    cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    cands.into_iter().map(|(_, j)| prior_order[j]).find(|&k| gt.contains(k))
}

impl TeamBelief {
    /// The prior graph and the reset current graph (built on the all-unknown current map,
    /// from the component containing `start`), before any sensing.
    pub fn new(maps: TeamMaps, start: (f64, f64), range_cells: i64) -> Self {
        let combined = CombinedGraph::from_prior(&maps);
        let current = CurrentGraph::initial(&maps, start);
        Self::with_graphs(maps, combined, current, range_cells)
    }

    /// A belief over graphs built by the caller (physics mode: nodes fitted to the
    /// building, the current graph keeping its outer ring).
    pub fn with_graphs(maps: TeamMaps, combined: CombinedGraph, current: CurrentGraph, range_cells: i64) -> Self {
        TeamBelief {
            maps,
            combined,
            current,
            targets: Vec::new(),
            collaboration: Vec::new(),
            finding: Vec::new(),
            target_cells: Vec::new(),
            range_cells,
            ties: Default::default(),
        }
    }

    /// Fixes the targets: marks them verified in the combined graph, derives the
    /// collaboration lists.
    pub fn set_targets(&mut self, targets: Vec<NodeKey>) {
        self.combined.set_targets_confident(&targets);
        self.target_cells = targets.iter().map(|&t| node_cell(&self.maps, t)).collect();
        self.collaboration = collaboration_lists(&targets);
        self.finding = vec![false; targets.len()];
        self.targets = targets;
    }

    /// Marks targets whose cell is now observed FREE as verified.
    pub fn update_finding(&mut self) {
        for (i, &(c, r)) in self.target_cells.iter().enumerate() {
            if !self.finding[i] && self.maps.current.get(c as usize, r as usize) == codes::FREE {
                self.finding[i] = true;
            }
        }
    }

    /// After a round of sensing: combined-map update from every agent cell, then deletion of
    /// the nodes whose cells changed (they are re-created, verified, by `update_graphs`).
    pub fn absorb_observations(&mut self, agent_cells: &[(i64, i64)]) {
        self.maps.update_combined(agent_cells, self.range_cells);
        self.delete_changed();
    }

    /// Deletes the nodes of both graphs whose cells changed since the last call.
    pub fn delete_changed(&mut self) {
        let changed: HashSet<u32> = self.maps.take_changed().into_iter().collect();
        self.combined.delete_changed(&self.maps, &changed);
        self.current.delete_changed(&self.maps, &changed);
    }

    /// The lean refresh for planners that read only the combined graph's nodes and edges
    /// (greedy, the MAPF replanners; physics mode): the current map's cells changed since the
    /// last refresh go into the combined map, and the combined graph is brought up to date
    /// around them ([`CombinedGraph::refresh_around`]). Cost grows with the change, not with
    /// the map or the team. No belief-mask shadows, frontier utilities or current graph are
    /// kept: planners that need observations use [`Self::absorb_observations`] and
    /// [`Self::update_graphs`].
    pub fn refresh_structure(&mut self) {
        let observed = self.maps.take_changed();
        // The combined graph reads only the combined map: cells that did not change there
        // leave it as it is.
        let changed = self.maps.absorb_cells(&observed);
        self.combined.refresh_around(&self.maps, &changed);
    }

    /// Every agent's graph update (update_posteriori_graph, update_current_graph, visited), in
    /// id order, from the agents' nodes.
    pub fn update_graphs(&mut self, positions: &[NodeKey]) {
        let global = global_frontiers(&self.maps);
        for (a, &p) in positions.iter().enumerate() {
            let loc = node_coords(p);
            let window = Window::around(&self.maps, loc);
            let frontiers = window_frontiers(&self.maps, &window);
            self.combined.update_window(&self.maps, loc, &window, &frontiers, &global);
            self.current.update_window(&self.maps, loc, &window);
            self.combined.set_visited(p, a);
        }
    }

    /// The observation agent `a` reads.
    pub fn observe(&self, positions: &[NodeKey], a: usize, prev_option: u8) -> BuiltObservation {
        build_observation(&ObsInput {
            maps: &self.maps,
            combined: &self.combined,
            current: &self.current,
            positions,
            targets: &self.targets,
            finding: &self.finding,
            collaboration: &self.collaboration[a],
            agent: a,
            prev_option,
            ties: self.ties,
        })
    }
}
