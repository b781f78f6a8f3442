use super::belief::{approximate_target, TeamBelief};
use super::conflicts::{resolve_to_nodes, ConflictRules, Request};
use crate::control::traffic::{
    corridor_free, segment_distance, Traffic, GIVE_WAY_AFTER, GIVE_WAY_HOLD, PATH_MARGIN, SAFETY_RANGE, STOP_GAP,
};
use crate::control::{TrackerParams, WaypointTracker};
use crate::error::{InputError, InputResult};
use crate::graph::{node_cell, node_coords, segment_clear, Blocks, GtGraph, NodeKey};
use crate::map::codes;
use crate::mapping::{scan_evidence, EvidenceParams, ScanMapper, TeamMaps};
use crate::observe::Observation;
use crate::physics::{ContactOther, PhysicsSim, RobotHandle};
use crate::planner::{Planner, TeamView};
use crate::scenario::LoadedScenario;
use crate::sensor::{LaserScan, LidarUnit};
use crate::world::{rasterize, Pose2};
use rayon::prelude::*;
use serde::Serialize;

mod lanes;
use lanes::flow_size_ok;

/// Free space kept beyond the widest footprint by physics-mode nodes and edges (m): covers the
/// 0.4 m rasterisation of shelf faces and the tracker's deviation from the straight line.
const CLEARANCE_MARGIN: f64 = 0.3;

/// Under team-level traffic a robot counts another as in its path when its bounding disc,
/// moved along its heading (or the heading it turns to), would pass closer than this (m) to
/// the other's footprint (the lanes leave 2 m between robots; a parked robot stands 1 m from
/// the lanes beside it).
const FLOW_PASS_MARGIN: f64 = 0.15;

/// Under the footprint rule a robot turning faster than this (rad/s) must clear the robots
/// around it by its bounding disc ([`Traffic::turn_blocked`]).
const TURNING_RATE: f64 = 0.05;
/// Under the footprint rule the path rule also looks along the heading a turning robot reaches
/// this many seconds on (s).
const TURN_LOOKAHEAD: f64 = 0.5;
/// Obstacle inflation radius of the physics-mode belief maps (m).
const INFLATION_M: f64 = 0.0;
/// A robot that reached its waypoint asks again at most this often (s), so that a planner
/// answer of "wait here" does not trigger a decision at every physics step.
const MIN_DECISION_INTERVAL: f64 = 0.5;

/// Under `allow_unreachable`: seconds between checks whether a robot's target is still
/// reachable on the team's observations (see [`crate::graph::optimistically_reachable`]) …
const REACH_CHECK_EVERY: f64 = 1.0;
/// … and how long a target must stay proved unreachable before the robot gives up.
const UNREACHABLE_FOR: f64 = 5.0;
/// Under `allow_unreachable`: a robot that stays within [`STALL_MOVE`] of one spot with the
/// same waypoint this long gives up too ("stalled").
const STALL_AFTER: f64 = 30.0;
const STALL_MOVE: f64 = 0.25;

/// Per-robot outcome of a physics run.
#[derive(Clone, Debug, Serialize)]
pub struct RobotResult {
    pub name: String,
    /// Path length of base_link (m), what wheel odometry integrates.
    pub odometry_distance: f64,
    /// Sim time of arrival within the waypoint tolerance of the target (s).
    pub arrival_time: Option<f64>,
    pub success: bool,
    pub shelf_contacts: u64,
    pub robot_contacts: u64,
    /// Smallest footprint distance to any shelf, obstacle or robot seen during the run (m).
    pub min_clearance: f64,
    pub decisions: usize,
    /// Why the robot stopped short of its target, when it gave up (only under the scenario's
    /// `allow_unreachable`): "proved unreachable" or "stalled".
    #[serde(skip_serializing_if = "Option::is_none")]
    pub given_up: Option<String>,
}

/// The start of one contact, where the robot was then.
#[derive(Clone, Debug, Serialize)]
pub struct ContactRecord {
    /// Sim time (s).
    pub time: f64,
    pub robot: usize,
    /// What was touched: `shelf N`, `obstacle N`, `wall N` or `robot N` (indices into the
    /// world's lists and the scenario's robots).
    pub with: String,
    /// base_link position of `robot` at that time (m).
    pub x: f64,
    pub y: f64,
}

/// Outcome of a physics run.
#[derive(Clone, Debug, Serialize)]
pub struct PhysicsResult {
    pub scenario: String,
    pub planner: String,
    pub seed: u64,
    pub sim_time: f64,
    pub success: bool,
    /// Latest arrival time over robots (s); None unless all arrived.
    pub makespan: Option<f64>,
    /// Share of the ground truth's free cells that the team's map shows free
    /// (`TeamMaps::observed_free_fraction`, at most 1).
    pub explored_rate: f64,
    pub robots: Vec<RobotResult>,
    /// Every contact start, in time order.
    pub contacts: Vec<ContactRecord>,
}

/// Where the wall time of a run went (s), accumulated over steps when profiling is on
/// ([`PhysicsEpisode::set_profiling`]). Measurement only: nothing in the run reads it.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct StepProfile {
    /// Casting LiDAR sweeps (including the scene-query refresh before them).
    pub lidar: f64,
    /// Turning scans into map evidence (and the safety field's points).
    pub mapping: f64,
    /// Belief refresh (combined map, graphs) and planner calls: the sum of the four parts
    /// below plus the decision bookkeeping around them (waypoint checks, conflict resolution).
    pub decide: f64,
    /// Part of `decide`: changed cells into the combined map, node deletion (or the lean
    /// `refresh_structure`).
    pub absorb: f64,
    /// Part of `decide`: every agent's graph update (line of sight, observability, clearance,
    /// frontiers, current graph).
    pub graphs: f64,
    /// Part of `decide`: building the observations of the deciding agents.
    pub observe: f64,
    /// Part of `decide`: the planner call (the network forward for ORION), or under `flow` the
    /// PIBT step.
    pub planner: f64,
    /// Trackers, yielding and the rapier step with contact and clearance bookkeeping.
    pub physics: f64,
}

/// What a recorder or a viewer sees after each physics step.
pub struct StepView<'a> {
    pub run: &'a PhysicsEpisode,
    /// Scans completed in this step: (robot, scan).
    pub scans: &'a [(usize, LaserScan)],
    /// Whether the planner was consulted (maps and graphs refreshed) in this step.
    pub decided: bool,
}

/// A physics-mode run: rapier2d bodies driven by waypoint trackers, LiDAR scans mapped into the
/// same [`TeamBelief`] as graph mode, and the same planners choosing the next waypoint. A robot
/// asks for a waypoint when it reached its current one or after the decision timeout; it is
/// finished when it is within the waypoint tolerance of its target (the reference's scripted
/// dual-stage moves are graph-mode only).
pub struct PhysicsEpisode {
    pub scenario: LoadedScenario,
    pub sim: PhysicsSim,
    /// Per robot, in scenario order.
    pub robots: Vec<RobotState>,
    pub belief: TeamBelief,
    mapper: ScanMapper,
    conflicts: ConflictRules,
    /// Number of planner consultations (team decision rounds).
    pub rounds: usize,
    /// Number of give-way manoeuvres (deadlock breaking between robots).
    pub give_ways: usize,
    /// Number of scans that went into the map (all robots).
    pub mapped_scans: usize,
    profile: Option<StepProfile>,
    /// Cast every beam through the rapier query pipeline instead of the per-sweep binned scene
    /// (same ranges; the benchmark's baseline).
    pipeline_lidar: bool,
    contacts: Vec<ContactRecord>,
    next_reach_check: f64,
    /// Team-level traffic (see [`Self::set_flow`]): the lane lattice the PIBT steps run on,
    /// and the combined graph's (node, edge) count it was built for.
    flow: Option<super::flow::FlowGraph>,
    flow_built_for: (usize, usize),
}

/// What a physics run keeps per robot.
pub struct RobotState {
    pub handle: RobotHandle,
    pub lidar: LidarUnit,
    tracker: WaypointTracker,
    /// The lattice node the robot stands on (for the graph pipeline).
    pub node: NodeKey,
    /// Where the robot is heading now, and the node that stands for it.
    pub waypoint: (f64, f64),
    waypoint_node: NodeKey,
    /// The waypoints after the current one on the last stretch to the target, when no
    /// straight line reaches the target from its node (see [`crate::graph::grid_path`]).
    approach: std::collections::VecDeque<(f64, f64)>,
    decided_at: f64,
    /// The returns of its latest scan within [`SAFETY_RANGE`] (map frame).
    near_returns: Vec<(f64, f64)>,
    /// Pose and time of its last scan that went into the map.
    mapped: (Pose2, f64),
    /// Team-level traffic: its lane node, the lane node it heads for, its target's lane node.
    lane: (NodeKey, NodeKey, NodeKey),
    /// Since when, and by whom, it has been held up (see [`GIVE_WAY_AFTER`]).
    held: Option<(f64, usize)>,
    /// No planner decision before this time (it is giving way).
    hold_until: f64,
    /// The raw target point.
    pub target: (f64, f64),
    pub done: bool,
    arrival: Option<f64>,
    odometry: f64,
    last_pose: Pose2,
    decisions: usize,
    /// The option it carries between decisions (ORION).
    prev_option: u8,
    /// Bounding radius of the footprint (m).
    radius: f64,
    /// Radius of the largest disc inside the footprint (m).
    inscribed: f64,
    /// Why it gave up (`allow_unreachable` only), since when its target has been proved
    /// unreachable, and where (with which waypoint) it has stood still since when.
    given_up: Option<&'static str>,
    unreachable_since: Option<f64>,
    stall: (f64, (f64, f64), (f64, f64)),
}

/// The node a robot heads for to reach the raw target `t` (placement, so it may read the
/// truth): among the nodes standing within 2 node spacings of `t`, nearest first (ties by
/// node order), the first whose way to `t` passes `reaches` on the ground truth.
fn node_reaching(
    g: &crate::graph::CombinedGraph,
    maps: &crate::mapping::TeamMaps,
    order: &[NodeKey],
    t: (f64, f64),
    reaches: impl Fn(&crate::map::Grid, (f64, f64)) -> bool,
) -> Option<NodeKey> {
    let mut cands: Vec<(f64, usize)> = order
        .iter()
        .enumerate()
        .map(|(j, &k)| {
            let p = g.pos(k);
            ((p.0 - t.0).hypot(p.1 - t.1), j)
        })
        .filter(|c| c.0 <= 2.0 * crate::graph::NODE_RESOLUTION)
        .collect();
    cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let truth = maps.privileged_truth();
    cands.into_iter().map(|(_, j)| order[j]).find(|&k| reaches(truth, g.pos(k)))
}

/// The nearest node whose straight leg to `t` is clear for the graph's clearance.
fn target_node(
    g: &crate::graph::CombinedGraph,
    maps: &crate::mapping::TeamMaps,
    order: &[NodeKey],
    t: (f64, f64),
) -> Option<NodeKey> {
    let c = g.clearance();
    node_reaching(g, maps, order, t, |truth, p| segment_clear(maps, truth, p, t, Blocks::OccupiedFalseNegative, c))
}

/// The nearest node from which a path for the body leads to `t` (when no straight leg does).
fn approach_node(
    g: &crate::graph::CombinedGraph,
    maps: &crate::mapping::TeamMaps,
    order: &[NodeKey],
    t: (f64, f64),
) -> Option<NodeKey> {
    let c = g.clearance();
    node_reaching(g, maps, order, t, |truth, p| crate::graph::grid_path(maps, truth, p, t, c).is_some())
}

impl PhysicsEpisode {
    pub fn new(mut scenario: LoadedScenario) -> InputResult<Self> {
        scenario.scenario.jitter_starts(&scenario.world, &scenario.models)?;
        let sc = &scenario.scenario;
        let res = sc.map_resolution;
        // Obstacle inflation of the belief maps (configuration space). Off: with the reference's
        // fixed 4 m lattice, inflating by the footprint removes every node of aisles narrower
        // than about 4 m plus the footprint, and the shipped warehouse has 3 m aisles.
        let inflation = INFLATION_M;
        let world = &scenario.world;
        let truth =
            rasterize(world.truth().map(|r| r.inflated(inflation)).collect::<Vec<_>>().iter(), &world.bounds, res);
        let prior =
            rasterize(world.prior.iter().map(|r| r.inflated(inflation)).collect::<Vec<_>>().iter(), &world.bounds, res);
        // Rasterised grids put the origin at the corner of cell (0, 0); the belief addresses
        // cells by their centres.
        let maps = TeamMaps::new(truth.grid, prior.grid, truth.origin_x + res / 2.0, truth.origin_y + res / 2.0, res);
        let n = sc.robots.len();
        if sc.flow {
            flow_size_ok(&sc.path, &maps, n)?;
        }
        let range = scenario.models.iter().map(|m| sc.lidar_config(m).range_max).fold(0.0, f64::max);
        let range_cells = (range / res).round().max(1.0) as i64;
        let nearest_key = |x: f64, y: f64| ((x / 4.0).round() as i32, (y / 4.0).round() as i32);
        let start0 = sc.robots[0].start;
        // Nodes and edges must leave room for the widest footprint (plus a margin) all round.
        let half_width =
            scenario.models.iter().map(|m| m.footprint.bounding_radius()).fold(0.0, f64::max) + CLEARANCE_MARGIN;
        let combined = crate::graph::CombinedGraph::from_prior_with_clearance(&maps, half_width);
        let current =
            crate::graph::CurrentGraph::initial_with_ring(&maps, node_coords(nearest_key(start0.x, start0.y)));
        let mut belief = TeamBelief::with_graphs(maps, combined, current, range_cells);
        let gt = GtGraph::new(&belief.maps);
        let mut targets = Vec::with_capacity(n);
        let mut target_pos = Vec::with_capacity(n);
        for (i, r) in sc.robots.iter().enumerate() {
            let Some(t) = r.target else {
                return Err(InputError::new(
                    &sc.path,
                    format!("robots[{i}].target: a run needs a target for every robot"),
                ));
            };
            // A node with a clear final leg; else the target's own cell holds its node where
            // the target is (when a body fits there and the node keeps an edge); else the
            // reference's approximation.
            let order = belief.combined.ordered();
            let Some(k) = target_node(&belief.combined, &belief.maps, &order, t)
                .or_else(|| approach_node(&belief.combined, &belief.maps, &order, t))
                .or_else(|| belief.combined.pin(&belief.maps, t))
                .or_else(|| approximate_target(&belief.combined.ordered(), &gt, t))
            else {
                return Err(InputError::new(&sc.path, format!("robots[{i}].target: no free lattice node near {t:?}")));
            };
            targets.push(k);
            target_pos.push(t);
        }
        belief.set_targets(targets);
        let mut sim = PhysicsSim::new(&scenario.world, sc.physics_config());
        let mut robots = Vec::with_capacity(n);
        for (i, ((r, m), target)) in sc.robots.iter().zip(&scenario.models).zip(target_pos).enumerate() {
            let p = r.start;
            robots.push(RobotState {
                handle: sim.add_robot(m, p),
                lidar: LidarUnit::new(sc.lidar_config(m), sc.lidar_noise(m), sc.seed, i, 0.0, p),
                tracker: WaypointTracker::new(TrackerParams::for_drive(&m.drive, sc.waypoint_tolerance)),
                node: (0, 0),
                waypoint: (p.x, p.y),
                waypoint_node: (0, 0),
                approach: Default::default(),
                decided_at: f64::NEG_INFINITY,
                near_returns: Vec::new(),
                mapped: (p, f64::NEG_INFINITY),
                lane: ((0, 0), (0, 0), (0, 0)),
                held: None,
                hold_until: f64::NEG_INFINITY,
                target,
                done: false,
                arrival: None,
                odometry: 0.0,
                last_pose: p,
                decisions: 0,
                prev_option: 0,
                radius: m.footprint.bounding_radius(),
                inscribed: match m.footprint {
                    crate::robot::Footprint::Rect { size_x, size_y, .. } => 0.5 * size_x.min(size_y),
                    crate::robot::Footprint::Circle { radius, .. } => radius,
                },
                given_up: None,
                unreachable_since: None,
                stall: (0.0, (p.x, p.y), (p.x, p.y)),
            });
        }
        let mapper = ScanMapper::new(&belief.maps, EvidenceParams::default(), inflation);
        let mut run = PhysicsEpisode {
            sim,
            robots,
            belief,
            mapper,
            conflicts: ConflictRules::default(),
            rounds: 0,
            give_ways: 0,
            mapped_scans: 0,
            profile: None,
            pipeline_lidar: false,
            contacts: Vec::new(),
            next_reach_check: REACH_CHECK_EVERY,
            flow: None,
            flow_built_for: (0, 0),
            scenario,
        };
        run.update_nodes();
        for r in &mut run.robots {
            r.waypoint_node = r.node;
        }
        if run.scenario.scenario.flow {
            run.set_flow(true);
        }
        Ok(run)
    }

    /// Turns wall-time accounting per phase on (see [`StepProfile`]).
    pub fn set_profiling(&mut self, on: bool) {
        self.profile = on.then(StepProfile::default);
    }

    /// Casts LiDAR beams through the rapier query pipeline's tree instead of the binned scene
    /// (identical ranges, slower: the benchmark baseline).
    pub fn set_pipeline_lidar(&mut self, on: bool) {
        self.pipeline_lidar = on;
    }

    /// The way from `p` to `q` along a path on the belief grid for the graph's clearance: its
    /// first waypoint and the waypoints after it (`q` alone when there is no such path).
    fn grid_route(&self, p: (f64, f64), q: (f64, f64)) -> ((f64, f64), std::collections::VecDeque<(f64, f64)>) {
        let m = &self.belief.maps;
        match crate::graph::grid_path(m, &m.combined, p, q, self.belief.combined.clearance()) {
            Some(path) => {
                let mut path: std::collections::VecDeque<_> = path.into_iter().collect();
                (path.pop_front().unwrap_or(q), path)
            }
            None => (q, Default::default()),
        }
    }

    pub fn profile(&self) -> Option<StepProfile> {
        self.profile
    }

    fn clock(&self) -> Option<std::time::Instant> {
        self.profile.map(|_| std::time::Instant::now())
    }

    fn charge(&mut self, since: Option<std::time::Instant>, slot: fn(&mut StepProfile) -> &mut f64) {
        if let (Some(p), Some(t)) = (self.profile.as_mut(), since) {
            *slot(p) += t.elapsed().as_secs_f64();
        }
    }

    /// Every robot's node, in robot order.
    pub fn nodes(&self) -> Vec<NodeKey> {
        self.robots.iter().map(|r| r.node).collect()
    }

    pub fn n_robots(&self) -> usize {
        self.robots.len()
    }

    /// Each robot's node: the nearest lattice node of the combined graph around it, preferring
    /// nodes observed free.
    fn update_nodes(&mut self) {
        for i in 0..self.n_robots() {
            let p = self.sim.pose(self.robots[i].handle);
            let base = ((p.x / 4.0).round() as i32, (p.y / 4.0).round() as i32);
            let mut best: Option<(bool, f64, NodeKey)> = None;
            for dx in -1..=1 {
                for dy in -1..=1 {
                    let k = (base.0 + dx, base.1 + dy);
                    if !self.belief.combined.contains(k) {
                        continue;
                    }
                    let (x, y) = self.belief.combined.pos(k);
                    let (c, r) = self.belief.maps.cell_of(x, y);
                    let observed_free = self.belief.maps.current.get(c as usize, r as usize) == codes::FREE;
                    let cand = (!observed_free, (x - p.x).powi(2) + (y - p.y).powi(2), k);
                    if best.is_none_or(|b| (cand.0, cand.1) < (b.0, b.1)) {
                        best = Some(cand);
                    }
                }
            }
            if let Some((_, _, k)) = best {
                self.robots[i].node = k;
            }
        }
    }

    /// Deadlock breaking between robots that hold each other up: after [`GIVE_WAY_AFTER`], a
    /// robot held up by a robot that is held up by it (the higher id of the two moves) or by
    /// one standing still (finished, or waiting) steps aside to a neighbouring node of the
    /// combined graph that no robot stands on or is heading for and whose straight way passes
    /// the other robot at a distance, the one most directly away from it, and stays there
    /// [`GIVE_WAY_HOLD`] before asking its planner again.
    fn give_way(&mut self, t: f64, poses: &[Pose2]) {
        // How many robots stand on or head for each node (built at the first robot that may
        // step aside; kept up to date as robots pick side nodes).
        let mut claims: rustc_hash::FxHashMap<NodeKey, usize> = Default::default();
        let mut counted = false;
        for i in 0..self.n_robots() {
            let Some((since, j)) = self.robots[i].held else { continue };
            if t - since < GIVE_WAY_AFTER || t < self.robots[i].hold_until {
                continue;
            }
            let mutual = matches!(self.robots[j].held, Some((_, k)) if k == i);
            let (vj, _) = self.sim.velocity(self.robots[j].handle);
            let still = self.robots[j].done || vj.abs() < 0.05;
            if !((mutual && i > j) || (!mutual && still)) {
                continue;
            }
            if !counted {
                counted = true;
                for k in 0..self.n_robots() {
                    *claims.entry(self.robots[k].node).or_insert(0) += 1;
                    *claims.entry(self.robots[k].waypoint_node).or_insert(0) += 1;
                }
            }
            let taken = |k: &NodeKey| {
                let own = (self.robots[i].node == *k) as usize + (self.robots[i].waypoint_node == *k) as usize;
                claims.get(k).is_some_and(|&c| c > own)
            };
            let (px, py) = (poses[j].x, poses[j].y);
            let here = (poses[i].x, poses[i].y);
            let away = (here.0 - px, here.1 - py);
            let away_len = away.0.hypot(away.1).max(1e-9);
            let keep = self.robots[i].radius + self.robots[j].radius + PATH_MARGIN;
            let clearance = self.belief.combined.clearance();
            // Candidates: free neighbour nodes reachable in a straight line that passes the
            // other robot at a distance; the one most directly away from it wins.
            let g = &self.belief.combined;
            let score = |k: NodeKey| {
                let (x, y) = g.pos(k);
                let (dx, dy) = (x - here.0, y - here.1);
                (dx * away.0 + dy * away.1) / (dx.hypot(dy).max(1e-9) * away_len)
            };
            let pick = self
                .belief
                .combined
                .neighbors(self.robots[i].node)
                .unwrap_or(&[])
                .iter()
                .copied()
                .filter(|k| !taken(k))
                .filter(|&k| segment_distance(here, g.pos(k), (px, py)) >= keep)
                .filter(|&k| {
                    let m = &self.belief.maps;
                    segment_clear(m, &m.combined, here, g.pos(k), Blocks::OccupiedFalseNegative, clearance)
                })
                .max_by(|&a, &b| score(a).total_cmp(&score(b)).then(b.cmp(&a)));
            if let Some(k) = pick {
                if let Some(c) = claims.get_mut(&self.robots[i].waypoint_node) {
                    *c -= 1;
                }
                *claims.entry(k).or_insert(0) += 1;
                self.robots[i].waypoint_node = k;
                self.robots[i].waypoint = self.belief.combined.pos(k);
                self.robots[i].decided_at = t;
                self.robots[i].hold_until = t + GIVE_WAY_HOLD;
                self.robots[i].held = None;
                self.give_ways += 1;
            }
        }
    }

    /// Whether robot `i`'s scan ending at `t` goes into the map (see `MappingSettings`).
    fn map_due(&self, i: usize, t: f64) -> bool {
        let m = &self.scenario.scenario.mapping;
        let (p0, t0) = self.robots[i].mapped;
        let p = self.sim.pose(self.robots[i].handle);
        t - t0 >= m.max_interval
            || (p.x - p0.x).hypot(p.y - p0.y) >= m.min_travel
            || crate::world::wrap_angle(p.yaw - p0.yaw).abs() >= m.min_turn
    }

    fn all_done(&self) -> bool {
        // Under team-level traffic a robot that arrived may still be on its way to park.
        let flow = self.flow.is_some();
        self.robots.iter().all(|r| r.done || (flow && r.arrival.is_some()))
    }

    pub fn is_finished(&self) -> bool {
        self.all_done() || self.sim.time() >= self.scenario.scenario.time_limit
    }

    /// One physics step: scans that are due, decisions for robots that need one, tracking,
    /// integration, arrival checks. Returns the scans taken (for recording).
    pub fn step(&mut self, planner: &mut dyn Planner) -> anyhow::Result<(Vec<(usize, LaserScan)>, bool)> {
        let n = self.n_robots();
        let t = self.sim.time();
        // The team as it stands during this step (nothing moves before `sim.step`).
        let traffic = Traffic::new(
            self.robots.iter().map(|r| self.sim.pose(r.handle)).collect(),
            self.robots.iter().map(|r| self.sim.velocity(r.handle).0).collect(),
            self.robots.iter().map(|r| r.radius).collect(),
        );
        // Under team-level traffic: the footprint rule with its wider pass margin.
        let traffic = if self.flow.is_some() {
            // Robots between two lane nodes, or between their target's node and the target
            // (or on their way to that node first).
            let transit: Vec<bool> = self
                .robots
                .iter()
                .map(|r| {
                    let (from, to, target) = r.lane;
                    from != to || (from == target && !r.done)
                })
                .collect();
            traffic
                .with_pass_margin(FLOW_PASS_MARGIN)
                .with_footprints(self.scenario.models.iter().map(|m| m.footprint).collect())
                .with_turning(&transit)
        } else {
            traffic
        };
        // Sensing: the due sweeps, then their map evidence. Sweeps and the conversion of scans
        // to beams run in parallel over robots (each sweep draws from its own robot's noise
        // stream); the evidence goes into the map one scan after the other, in robot order, so
        // results do not depend on the thread count.
        let mut scans = Vec::new();
        if self.robots.iter().any(|r| r.lidar.due(t)) {
            let c = self.clock();
            self.sim.sync_queries();
            let (sim, pipeline) = (&self.sim, self.pipeline_lidar);
            scans = self
                .robots
                .par_iter_mut()
                .enumerate()
                .filter(|(_, r)| r.lidar.due(t))
                .map(|(i, r)| {
                    let s =
                        if pipeline { r.lidar.scan_with_pipeline(sim, r.handle) } else { r.lidar.scan(sim, r.handle) };
                    (i, s)
                })
                .collect();
            self.charge(c, |p| &mut p.lidar);
            let c = self.clock();
            let thin = self.scenario.scenario.mapping.thin_beams;
            let cell = self.belief.maps.cell_size;
            let due: Vec<bool> = scans.iter().map(|(i, _)| self.map_due(*i, t)).collect();
            let evidence: Vec<_> = scans
                .par_iter()
                .zip(due)
                .map(|((i, s), due)| {
                    // Every point of the scan lies within its range (+ 2 cm) of the sensor's
                    // path during the sweep.
                    let end = (s.sensor_pose_end.x, s.sensor_pose_end.y);
                    let pad = (s.sensor_pose.x - end.0).hypot(s.sensor_pose.y - end.1);
                    let view = traffic.teammates_seen(*i, end, s.range_max + 0.05 + pad, pad);
                    scan_evidence(s, |bearing| view.on_beam(bearing), due.then_some((thin, cell)), SAFETY_RANGE)
                })
                .collect();
            for ((i, _), (beams, near)) in scans.iter().zip(evidence) {
                if let Some(beams) = beams {
                    self.mapper.integrate(&mut self.belief.maps, &beams);
                    self.robots[*i].mapped = (self.sim.pose(self.robots[*i].handle), t);
                    self.mapped_scans += 1;
                }
                self.robots[*i].near_returns = near;
            }
            self.charge(c, |p| &mut p.mapping);
        }
        let c = self.clock();
        // A robot whose straight way to its waypoint now crosses a mapped obstacle asks again.
        if !scans.is_empty() {
            let clearance = self.belief.combined.clearance();
            for i in 0..n {
                if self.robots[i].done || t < self.robots[i].hold_until {
                    continue;
                }
                let p = self.sim.pose(self.robots[i].handle);
                let m = &self.belief.maps;
                if !segment_clear(m, &m.current, (p.x, p.y), self.robots[i].waypoint, Blocks::Occupied, clearance) {
                    self.robots[i].decided_at = f64::NEG_INFINITY;
                }
            }
        }
        // Decisions.
        let timeout = self.scenario.scenario.decision_timeout;
        let mut need = Vec::new();
        for i in 0..n {
            if self.robots[i].done {
                continue;
            }
            let p = self.sim.pose(self.robots[i].handle);
            let reached = (p.x - self.robots[i].waypoint.0).hypot(p.y - self.robots[i].waypoint.1)
                <= self.scenario.scenario.waypoint_tolerance;
            let since = t - self.robots[i].decided_at;
            if t < self.robots[i].hold_until {
                continue;
            }
            // On the last stretch to the target, the next waypoint needs no decision.
            if reached && since < timeout {
                if let Some(next) = self.robots[i].approach.pop_front() {
                    self.robots[i].waypoint = next;
                    self.robots[i].decided_at = t;
                    continue;
                }
            }
            if (reached && since >= MIN_DECISION_INTERVAL) || since >= timeout {
                need.push(i);
            }
        }
        let decided = !need.is_empty();
        if decided {
            if self.flow.is_some() {
                self.decide_flow(t);
            } else {
                self.decide(planner, &need, t)?;
            }
        }
        self.charge(c, |p| &mut p.decide);
        let c = self.clock();
        // Control and integration. A robot slows so that it can stop STOP_GAP short of any
        // robot in its path (the corridor of its footprint width along its heading) and of its
        // own scan's returns there; it waits for crossing traffic of lower id; robots that hold
        // each other up are sorted out by `give_way`.
        let poses = &traffic.poses;
        for i in 0..n {
            let pose = poses[i];
            let cmd = if self.robots[i].done {
                None
            } else {
                Some(self.robots[i].tracker.command(&pose, self.robots[i].waypoint))
            };
            let (mut v, mut w) = cmd.map(|c| (c.v, c.omega)).unwrap_or((0.0, 0.0));
            let mut blocker = None;
            // Under the footprint rule (flow) a robot turns only where its corners clear the
            // robots around it.
            if w.abs() > TURNING_RATE {
                if let Some(j) = traffic.turn_blocked(i) {
                    (v, w) = (0.0, 0.0);
                    blocker = Some(j);
                }
            }
            if v > 0.0 {
                let decel = self.robots[i].tracker.params.max_decel;
                let (free, by) = traffic.free_ahead_turning(i, v, decel, w * TURN_LOOKAHEAD);
                // Half the braking budget: the other robot may be closing in too.
                let limit = (decel * (free - STOP_GAP).max(0.0)).sqrt();
                // The safety field: returns of the robot's own latest scan in its path.
                let seen = corridor_free(&pose, self.robots[i].radius, &self.robots[i].near_returns);
                v = v.min((2.0 * decel * (seen - STOP_GAP).max(0.0)).sqrt());
                if limit < 0.05 {
                    blocker = by;
                }
                v = v.min(limit);
                // Crossing traffic: give way to a lower id whose path comes close to ours.
                if let Some(j) = traffic.crossing(i, v) {
                    v = 0.0;
                    blocker = Some(j);
                }
            }
            self.robots[i].held = match (blocker, self.robots[i].held) {
                (Some(j), Some((since, k))) if k == j => Some((since, j)),
                (Some(j), _) => Some((t, j)),
                (None, _) => None,
            };
            self.sim.set_command(self.robots[i].handle, v, w);
        }
        // Under team-level traffic the PIBT steps move robots out of each other's way.
        if self.flow.is_none() {
            self.give_way(t, poses);
        }
        self.sim.step();
        let now = self.sim.time();
        for e in self.sim.drain_contact_events() {
            let p = self.sim.pose(self.robots[e.robot].handle);
            let with = match e.other {
                ContactOther::Shelf(k) => format!("shelf {k}"),
                ContactOther::Obstacle(k) => format!("obstacle {k}"),
                ContactOther::Wall(k) => format!("wall {k}"),
                ContactOther::Robot(k) => format!("robot {k}"),
            };
            self.contacts.push(ContactRecord { time: e.time, robot: e.robot, with, x: p.x, y: p.y });
        }
        for i in 0..n {
            let p = self.sim.pose(self.robots[i].handle);
            self.robots[i].odometry += (p.x - self.robots[i].last_pose.x).hypot(p.y - self.robots[i].last_pose.y);
            self.robots[i].last_pose = p;
            let (tx, ty) = self.robots[i].target;
            if !self.robots[i].done && (p.x - tx).hypot(p.y - ty) <= self.scenario.scenario.waypoint_tolerance {
                if self.flow.is_none() {
                    self.robots[i].done = true;
                    self.robots[i].arrival.get_or_insert(now);
                } else if self.robots[i].arrival.is_none() {
                    // Under team-level traffic it parks on its target's lane node next.
                    self.robots[i].arrival = Some(now);
                    self.robots[i].decided_at = f64::NEG_INFINITY;
                }
            }
        }
        if self.scenario.scenario.allow_unreachable && now >= self.next_reach_check {
            self.next_reach_check = now + REACH_CHECK_EVERY;
            self.check_give_up(now);
        }
        self.charge(c, |p| &mut p.physics);
        Ok((scans, decided))
    }

    /// Under `allow_unreachable`, the run ends by itself: a robot gives up when the team's
    /// observations prove that no way for its footprint reaches its target (for
    /// [`UNREACHABLE_FOR`] seconds in a row), or when it has stood still with the same waypoint
    /// for [`STALL_AFTER`] seconds. A robot that gave up is finished without success.
    fn check_give_up(&mut self, now: f64) {
        let mut passable: Vec<(f64, Vec<bool>)> = Vec::new();
        for i in 0..self.n_robots() {
            if self.robots[i].done {
                continue;
            }
            let r = self.robots[i].inscribed;
            if !passable.iter().any(|(q, _)| *q == r) {
                passable.push((r, crate::graph::optimistic_passable(&self.belief.maps, r)));
            }
            let pass = &passable.iter().find(|(q, _)| *q == r).expect("computed above").1;
            let p = self.sim.pose(self.robots[i].handle);
            if crate::graph::optimistically_reachable(&self.belief.maps, pass, (p.x, p.y), self.robots[i].target) {
                self.robots[i].unreachable_since = None;
            } else {
                let since = *self.robots[i].unreachable_since.get_or_insert(now);
                if now - since >= UNREACHABLE_FOR {
                    self.robots[i].given_up = Some("proved unreachable");
                    self.robots[i].done = true;
                    continue;
                }
            }
            let (since, at, wp) = self.robots[i].stall;
            if (p.x - at.0).hypot(p.y - at.1) > STALL_MOVE || wp != self.robots[i].waypoint {
                self.robots[i].stall = (now, (p.x, p.y), self.robots[i].waypoint);
            } else if now - since >= STALL_AFTER {
                self.robots[i].given_up = Some("stalled");
                self.robots[i].done = true;
            }
        }
    }

    /// Refreshes the belief (combined map, node deletion, graphs) and asks the planner for the
    /// robots in `need`; resolves plan-level conflicts against the others' committed waypoints.
    fn decide(&mut self, planner: &mut dyn Planner, need: &[usize], t: f64) -> anyhow::Result<()> {
        self.rounds += 1;
        let c = self.clock();
        self.update_nodes();
        if planner.needs_observations() {
            let cells: Vec<(i64, i64)> = self.robots.iter().map(|r| node_cell(&self.belief.maps, r.node)).collect();
            self.belief.absorb_observations(&cells);
            self.charge(c, |p| &mut p.absorb);
            let c = self.clock();
            self.belief.update_graphs(&self.nodes());
            self.update_nodes();
            self.charge(c, |p| &mut p.graphs);
        } else {
            self.belief.refresh_structure();
            self.charge(c, |p| &mut p.absorb);
        }
        let c = self.clock();
        self.belief.update_finding();
        let n = self.n_robots();
        let nodes = self.nodes();
        let observations: Vec<Option<Observation>> = if planner.needs_observations() {
            (0..n)
                .map(|a| need.contains(&a).then(|| self.belief.observe(&nodes, a, self.robots[a].prev_option).obs))
                .collect()
        } else {
            vec![None; n]
        };
        self.charge(c, |p| &mut p.observe);
        let done: Vec<bool> = self.robots.iter().map(|r| r.done).collect();
        let view = TeamView {
            maps: &self.belief.maps,
            combined: &self.belief.combined,
            current: &self.belief.current,
            positions: &nodes,
            targets: &self.belief.targets,
            reached: &done,
            done: &done,
            observations: &observations,
        };
        let c = self.clock();
        let decisions = planner.decide(&view, need)?;
        self.charge(c, |p| &mut p.planner);
        // Requests: new decisions for `need`, committed waypoints for the others (first in order).
        let mut requests: Vec<Request> = (0..n).map(|i| node_coords(self.robots[i].waypoint_node)).collect();
        let mut dists = vec![0.0; n];
        for (&i, d) in need.iter().zip(&decisions) {
            requests[i] = node_coords(d.next);
            dists[i] = 1.0
                + (node_coords(d.next).0 - node_coords(self.robots[i].node).0)
                    .hypot(node_coords(d.next).1 - node_coords(self.robots[i].node).1);
        }
        for i in 0..n {
            if self.robots[i].done {
                requests[i] = node_coords(self.robots[i].node);
            }
        }
        let resolved = resolve_to_nodes(&self.belief.combined, &nodes, &requests, &dists, self.conflicts).nodes;
        for &i in need {
            self.commit(i, resolved[i], t);
        }
        for (&i, d) in need.iter().zip(&decisions) {
            self.robots[i].prev_option = d.option;
        }
        Ok(())
    }

    /// Commits robot `i` to node `k` at time `t`: its waypoint (the node, or on the last stretch
    /// the target itself or the way there).
    fn commit(&mut self, i: usize, k: NodeKey, t: f64) {
        self.robots[i].waypoint_node = k;
        // The target's node may stand metres from the target (a fitted node with a clear
        // final leg): the robot heads for the target itself only from that node, or when
        // the straight way there is clear on the belief.
        // From the target's node, a target no straight line reaches is approached along a
        // path on the belief grid.
        self.robots[i].approach.clear();
        self.robots[i].waypoint = if k == self.belief.targets[i] {
            let p = self.sim.pose(self.robots[i].handle);
            let m = &self.belief.maps;
            let c = self.belief.combined.clearance();
            let goal = self.robots[i].target;
            if segment_clear(m, &m.combined, (p.x, p.y), goal, Blocks::OccupiedFalseNegative, c) {
                goal
            } else if self.robots[i].node == k {
                let (w, rest) = self.grid_route((p.x, p.y), goal);
                self.robots[i].approach = rest;
                w
            } else {
                self.belief.combined.pos(k)
            }
        } else {
            self.belief.combined.pos(k)
        };
        self.robots[i].decided_at = t;
        self.robots[i].decisions += 1;
    }

    /// Runs to the end; `on_step` sees the state after every physics step.
    pub fn run(
        &mut self,
        planner: &mut dyn Planner,
        mut on_step: impl FnMut(&StepView) -> anyhow::Result<()>,
    ) -> anyhow::Result<PhysicsResult> {
        while !self.is_finished() {
            let (scans, decided) = self.step(planner)?;
            on_step(&StepView { run: self, scans: &scans, decided })?;
        }
        Ok(self.result(planner.name()))
    }

    pub fn result(&self, planner: &str) -> PhysicsResult {
        let sc = &self.scenario.scenario;
        let robots: Vec<RobotResult> = (0..self.n_robots())
            .map(|i| {
                let c = self.sim.contact_stats(self.robots[i].handle);
                RobotResult {
                    name: sc.robots[i].name.clone(),
                    odometry_distance: self.robots[i].odometry,
                    arrival_time: self.robots[i].arrival,
                    success: self.robots[i].arrival.is_some(),
                    shelf_contacts: c.static_contacts,
                    robot_contacts: c.robot_contacts,
                    min_clearance: self.sim.min_clearance(self.robots[i].handle),
                    decisions: self.robots[i].decisions,
                    given_up: self.robots[i].given_up.map(str::to_owned),
                }
            })
            .collect();
        let success = robots.iter().all(|r| r.success);
        PhysicsResult {
            scenario: sc.name.clone(),
            planner: planner.to_string(),
            seed: sc.seed,
            sim_time: self.sim.time(),
            success,
            makespan: if success { robots.iter().filter_map(|r| r.arrival_time).reduce(f64::max) } else { None },
            explored_rate: self.belief.maps.observed_free_fraction(),
            robots,
            contacts: self.contacts.clone(),
        }
    }
}
