use super::belief::{approximate_target, TeamBelief};
use super::conflicts::{resolve, ConflictRules, Request};
use crate::control::{TrackerParams, WaypointTracker};
use crate::error::{InputError, InputResult};
use crate::graph::{key_of_coords, node_cell, node_coords, GtGraph, NodeKey};
use crate::mapping::{Beam, EvidenceParams, ScanMapper, TeamMaps};
use crate::observe::Observation;
use crate::physics::{PhysicsSim, RobotHandle};
use crate::planner::{Planner, TeamView};
use crate::scenario::LoadedScenario;
use crate::sensor::{BeamReturn, LaserScan, LidarUnit};
use crate::world::{rasterize, Pose2};
use serde::Serialize;

/// Free distance (m) between footprints below which a robot yields to a higher-priority one
/// ahead of it.
const YIELD_GAP: f64 = 1.0;

/// Obstacle inflation radius of the physics-mode belief maps (m).
const INFLATION_M: f64 = 0.0;
/// A robot that reached its waypoint asks again at most this often (s), so that a planner
/// answer of "wait here" does not trigger a decision at every physics step.
const MIN_DECISION_INTERVAL: f64 = 0.5;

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
    pub explored_rate: f64,
    pub robots: Vec<RobotResult>,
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
    pub handles: Vec<RobotHandle>,
    pub lidars: Vec<LidarUnit>,
    trackers: Vec<WaypointTracker>,
    pub belief: TeamBelief,
    mapper: ScanMapper,
    /// The lattice node each robot stands on (for the graph pipeline).
    pub nodes: Vec<NodeKey>,
    pub waypoints: Vec<(f64, f64)>,
    waypoint_nodes: Vec<NodeKey>,
    decided_at: Vec<f64>,
    pub target_pos: Vec<(f64, f64)>,
    pub done: Vec<bool>,
    arrival: Vec<Option<f64>>,
    odometry: Vec<f64>,
    last_pose: Vec<Pose2>,
    decisions: Vec<usize>,
    /// The option each robot carries between decisions (ORION).
    prev_option: Vec<u8>,
    radii: Vec<f64>,
    conflicts: ConflictRules,
    /// Number of planner consultations (team decision rounds).
    pub rounds: usize,
}

impl PhysicsEpisode {
    pub fn new(scenario: LoadedScenario) -> InputResult<Self> {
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
        let range = scenario.models.iter().map(|m| sc.lidar_config(m).range_max).fold(0.0, f64::max);
        let range_cells = (range / res).round().max(1.0) as i64;
        let nearest_key = |x: f64, y: f64| ((x / 4.0).round() as i32, (y / 4.0).round() as i32);
        let start0 = sc.robots[0].start;
        let mut belief = TeamBelief::new(maps, node_coords(nearest_key(start0.x, start0.y)), range_cells);
        // Edges must leave room for the widest footprint on both sides of the line.
        let half_width = scenario.models.iter().map(|m| m.footprint.bounding_radius()).fold(0.0, f64::max);
        belief.combined = crate::graph::CombinedGraph::from_prior_with_clearance(&belief.maps, half_width);
        let gt = GtGraph::new(&belief.maps);
        let prior_order = belief.combined.ordered();
        let mut targets = Vec::with_capacity(n);
        let mut target_pos = Vec::with_capacity(n);
        for (i, r) in sc.robots.iter().enumerate() {
            let Some(t) = r.target else {
                return Err(InputError::new(
                    &sc.path,
                    format!("robots[{i}].target: a run needs a target for every robot"),
                ));
            };
            let Some(k) = approximate_target(&prior_order, &gt, t) else {
                return Err(InputError::new(&sc.path, format!("robots[{i}].target: no free lattice node near {t:?}")));
            };
            targets.push(k);
            target_pos.push(t);
        }
        belief.set_targets(targets);
        let mut sim = PhysicsSim::new(&scenario.world, sc.physics_config());
        let mut handles = Vec::new();
        let mut lidars = Vec::new();
        let mut trackers = Vec::new();
        let mut radii = Vec::new();
        for (i, (r, m)) in sc.robots.iter().zip(&scenario.models).enumerate() {
            handles.push(sim.add_robot(m, r.start));
            lidars.push(LidarUnit::new(sc.lidar_config(m), sc.lidar_noise(m), sc.seed, i, 0.0, r.start));
            trackers.push(WaypointTracker::new(TrackerParams::for_drive(&m.drive, sc.waypoint_tolerance)));
            radii.push(m.footprint.bounding_radius());
        }
        let mapper = ScanMapper::new(&belief.maps, EvidenceParams::default(), inflation);
        let starts: Vec<Pose2> = sc.robots.iter().map(|r| r.start).collect();
        let mut run = PhysicsEpisode {
            sim,
            handles,
            lidars,
            trackers,
            belief,
            mapper,
            nodes: vec![(0, 0); n],
            waypoints: starts.iter().map(|p| (p.x, p.y)).collect(),
            waypoint_nodes: vec![(0, 0); n],
            decided_at: vec![f64::NEG_INFINITY; n],
            target_pos,
            done: vec![false; n],
            arrival: vec![None; n],
            odometry: vec![0.0; n],
            last_pose: starts,
            decisions: vec![0; n],
            prev_option: vec![0; n],
            radii,
            conflicts: ConflictRules::default(),
            rounds: 0,
            scenario,
        };
        run.update_nodes();
        run.waypoint_nodes = run.nodes.clone();
        Ok(run)
    }

    pub fn n_robots(&self) -> usize {
        self.handles.len()
    }

    /// Each robot's node: the nearest lattice node of the combined graph around it, preferring
    /// nodes observed free.
    fn update_nodes(&mut self) {
        for i in 0..self.n_robots() {
            let p = self.sim.pose(self.handles[i]);
            let base = ((p.x / 4.0).round() as i32, (p.y / 4.0).round() as i32);
            let mut best: Option<(bool, f64, NodeKey)> = None;
            for dx in -1..=1 {
                for dy in -1..=1 {
                    let k = (base.0 + dx, base.1 + dy);
                    if !self.belief.combined.contains(k) {
                        continue;
                    }
                    let (x, y) = node_coords(k);
                    let cand = (!self.belief.current.is_free(k), (x - p.x).powi(2) + (y - p.y).powi(2), k);
                    if best.is_none_or(|b| (cand.0, cand.1) < (b.0, b.1)) {
                        best = Some(cand);
                    }
                }
            }
            if let Some((_, _, k)) = best {
                self.nodes[i] = k;
            }
        }
    }

    /// Beams of a scan in map coordinates; returns that land on a teammate (whose position the
    /// team knows) carry no obstacle evidence, so robots are not mapped as shelves.
    fn beams(&self, robot: usize, scan: &LaserScan) -> Vec<Beam> {
        let others: Vec<(f64, f64, f64)> = (0..self.n_robots())
            .filter(|&j| j != robot)
            .map(|j| {
                let p = self.sim.pose(self.handles[j]);
                (p.x, p.y, self.radii[j] + 0.15)
            })
            .collect();
        let mut out = Vec::with_capacity(scan.ranges.len());
        for i in 0..scan.ranges.len() {
            let o = scan.beam_origin(i);
            let (range, hit) = match scan.beam(i) {
                BeamReturn::Hit(r) => (r, true),
                BeamReturn::NoReturn => (scan.range_max, false),
                BeamReturn::TooClose | BeamReturn::Invalid => continue,
            };
            // A return lies on the obstacle's surface; 2 cm further in it falls inside the
            // obstacle's cell even when the surface is exactly a cell border.
            let end = scan.point(i, if hit { range + 0.02 } else { range });
            let on_robot = hit && others.iter().any(|&(x, y, r)| (end.0 - x).powi(2) + (end.1 - y).powi(2) <= r * r);
            out.push(Beam { origin: (o.x, o.y), end, hit: hit && !on_robot });
        }
        out
    }

    fn all_done(&self) -> bool {
        self.done.iter().all(|&d| d)
    }

    pub fn is_finished(&self) -> bool {
        self.all_done() || self.sim.time() >= self.scenario.scenario.time_limit
    }

    /// One physics step: scans that are due, decisions for robots that need one, tracking,
    /// integration, arrival checks. Returns the scans taken (for recording).
    pub fn step(&mut self, planner: &mut dyn Planner) -> anyhow::Result<(Vec<(usize, LaserScan)>, bool)> {
        let n = self.n_robots();
        let t = self.sim.time();
        // Sensing.
        let mut scans = Vec::new();
        if self.lidars.iter().any(|l| l.due(t)) {
            self.sim.sync_queries();
            for i in 0..n {
                if self.lidars[i].due(t) {
                    let s = self.lidars[i].scan(&self.sim, self.handles[i]);
                    let beams = self.beams(i, &s);
                    self.mapper.integrate(&mut self.belief.maps, &beams);
                    scans.push((i, s));
                }
            }
        }
        // Decisions.
        let timeout = self.scenario.scenario.decision_timeout;
        let mut need = Vec::new();
        for i in 0..n {
            if self.done[i] {
                continue;
            }
            let p = self.sim.pose(self.handles[i]);
            let reached = (p.x - self.waypoints[i].0).hypot(p.y - self.waypoints[i].1)
                <= self.scenario.scenario.waypoint_tolerance;
            let since = t - self.decided_at[i];
            if (reached && since >= MIN_DECISION_INTERVAL) || since >= timeout {
                need.push(i);
            }
        }
        let decided = !need.is_empty();
        if decided {
            self.decide(planner, &need, t)?;
        }
        // Control and integration. A robot yields (stops, may still turn) to a lower-index robot
        // close ahead of it; the strict priority order rules out waiting cycles.
        let poses: Vec<Pose2> = self.handles.iter().map(|&h| self.sim.pose(h)).collect();
        for i in 0..n {
            let pose = poses[i];
            let cmd = if self.done[i] { None } else { Some(self.trackers[i].command(&pose, self.waypoints[i])) };
            let (mut v, w) = cmd.map(|c| (c.v, c.omega)).unwrap_or((0.0, 0.0));
            let yields = (0..i).any(|j| {
                let (dx, dy) = (poses[j].x - pose.x, poses[j].y - pose.y);
                let d = dx.hypot(dy);
                let ahead = (dx * pose.yaw.cos() + dy * pose.yaw.sin()) > 0.5 * d;
                d < self.radii[i] + self.radii[j] + YIELD_GAP && ahead
            });
            if yields && v > 0.0 {
                v = 0.0;
            }
            self.sim.set_command(self.handles[i], v, w);
        }
        self.sim.step();
        let now = self.sim.time();
        for i in 0..n {
            let p = self.sim.pose(self.handles[i]);
            self.odometry[i] += (p.x - self.last_pose[i].x).hypot(p.y - self.last_pose[i].y);
            self.last_pose[i] = p;
            let (tx, ty) = self.target_pos[i];
            if !self.done[i] && (p.x - tx).hypot(p.y - ty) <= self.scenario.scenario.waypoint_tolerance {
                self.done[i] = true;
                self.arrival[i] = Some(now);
            }
        }
        Ok((scans, decided))
    }

    /// Refreshes the belief (combined map, node deletion, graphs) and asks the planner for the
    /// robots in `need`; resolves plan-level conflicts against the others' committed waypoints.
    fn decide(&mut self, planner: &mut dyn Planner, need: &[usize], t: f64) -> anyhow::Result<()> {
        self.rounds += 1;
        self.update_nodes();
        let cells: Vec<(i64, i64)> = self.nodes.iter().map(|&k| node_cell(&self.belief.maps, k)).collect();
        self.belief.absorb_observations(&cells);
        self.belief.update_finding();
        self.belief.update_graphs(&self.nodes);
        self.update_nodes();
        let n = self.n_robots();
        let observations: Vec<Option<Observation>> = if planner.needs_observations() {
            (0..n)
                .map(|a| need.contains(&a).then(|| self.belief.observe(&self.nodes, a, self.prev_option[a]).obs))
                .collect()
        } else {
            vec![None; n]
        };
        let reached: Vec<bool> = self.done.clone();
        let view = TeamView {
            maps: &self.belief.maps,
            combined: &self.belief.combined,
            current: &self.belief.current,
            positions: &self.nodes,
            targets: &self.belief.targets,
            reached: &reached,
            done: &self.done,
            observations: &observations,
        };
        let decisions = planner.decide(&view, need)?;
        // Requests: new decisions for `need`, committed waypoints for the others (first in order).
        let mut requests: Vec<Request> = (0..n).map(|i| node_coords(self.waypoint_nodes[i])).collect();
        let mut dists = vec![0.0; n];
        for (&i, d) in need.iter().zip(&decisions) {
            requests[i] = node_coords(d.next);
            dists[i] = 1.0
                + (node_coords(d.next).0 - node_coords(self.nodes[i]).0)
                    .hypot(node_coords(d.next).1 - node_coords(self.nodes[i]).1);
        }
        for i in 0..n {
            if self.done[i] {
                requests[i] = node_coords(self.nodes[i]);
            }
        }
        let order = self.belief.combined.ordered();
        let (resolved, _) = resolve(&self.belief.combined, &order, &self.nodes, &requests, &dists, self.conflicts);
        for &i in need {
            let k = key_of_coords(resolved[i].0, resolved[i].1).unwrap_or(self.nodes[i]);
            self.waypoint_nodes[i] = k;
            self.waypoints[i] = if k == self.belief.targets[i] { self.target_pos[i] } else { node_coords(k) };
            self.decided_at[i] = t;
            self.decisions[i] += 1;
        }
        for (&i, d) in need.iter().zip(&decisions) {
            self.prev_option[i] = d.option;
        }
        Ok(())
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
                let c = self.sim.contact_stats(self.handles[i]);
                RobotResult {
                    name: sc.robots[i].name.clone(),
                    odometry_distance: self.odometry[i],
                    arrival_time: self.arrival[i],
                    success: self.arrival[i].is_some(),
                    shelf_contacts: c.static_contacts,
                    robot_contacts: c.robot_contacts,
                    min_clearance: self.sim.min_clearance(self.handles[i]),
                    decisions: self.decisions[i],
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
            explored_rate: self.belief.maps.explored_rate(),
            robots,
        }
    }
}
