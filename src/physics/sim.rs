//! The rapier2d world of one physics-mode run: the dynamic state (MuJoCo's `mjData` role).

use super::{actuate, ContactEvent, ContactOther, ContactStats, WheelState};
use crate::robot::{DriveSpec, Footprint, RobotModel};
use crate::world::{Pose2, Rect, World};
use parry2d::bounding_volume::{Aabb, BoundingVolume};
use parry2d::query;
use rapier2d::prelude::{
    ColliderBuilder, ColliderHandle, PhysicsWorld, Pose, QueryFilter, QueryPipeline, RigidBodyBuilder, RigidBodyHandle,
    Vector,
};
use std::collections::BTreeSet;

/// Physics settings. The defaults are the ones physics mode runs with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhysicsConfig {
    /// Step length (s). Default 1/50 s (50 Hz sim time, the required minimum rate).
    pub dt: f64,
    /// Two shapes closer than this count as touching (m). Default 0.01.
    pub contact_distance: f64,
    /// Clearance is searched up to this distance; farther is reported as this value (m).
    /// Default 2 m: enough for near-miss metrics, and it bounds the per-step query cost.
    pub clearance_range: f64,
    /// Friction between robots and everything else.
    pub friction: f64,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        PhysicsConfig { dt: 1.0 / 50.0, contact_distance: 0.01, clearance_range: 2.0, friction: 0.3 }
    }
}

/// A robot in a [`PhysicsSim`], by insertion order (0, 1, 2…).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RobotHandle(pub usize);

struct RobotBody {
    body: RigidBodyHandle,
    collider: ColliderHandle,
    drive: DriveSpec,
    wheels: WheelState,
    command: (f64, f64),
    stats: ContactStats,
    clearance: f64,
    min_clearance: f64,
}

// Collider tags in `user_data`: kind in the high 64 bits, index in the low 64.
const TAG_SHELF: u128 = 1;
const TAG_OBSTACLE: u128 = 2;
const TAG_WALL: u128 = 3;
const TAG_ROBOT: u128 = 4;

fn tag(kind: u128, index: usize) -> u128 {
    (kind << 64) | index as u128
}

fn untag(data: u128) -> Option<ContactOther> {
    let i = (data & u64::MAX as u128) as usize;
    match data >> 64 {
        TAG_SHELF => Some(ContactOther::Shelf(i)),
        TAG_OBSTACLE => Some(ContactOther::Obstacle(i)),
        TAG_WALL => Some(ContactOther::Wall(i)),
        TAG_ROBOT => Some(ContactOther::Robot(i)),
        _ => None,
    }
}

fn rect_collider(r: &Rect, user_data: u128) -> ColliderBuilder {
    ColliderBuilder::cuboid((r.size_x / 2.0) as f32, (r.size_y / 2.0) as f32)
        .position(Pose::new(Vector::new(r.cx as f32, r.cy as f32), r.yaw as f32))
        .user_data(user_data)
}

/// The physics state: a rapier2d world holding the ground-truth obstacles of a [`World`] as
/// fixed colliders and each robot as a dynamic body with its footprint collider.
///
/// Each [`PhysicsSim::step`]: the diff-drive model turns each robot's command into a body
/// velocity (see [`actuate`]); rapier integrates and resolves contacts; then contacts are read
/// from the narrow phase (every contact start is counted and logged, never dropped) and each
/// robot's clearance is measured with parry distance queries against the colliders near it.
pub struct PhysicsSim {
    /// The rapier state. Public for scene queries; change bodies only through this type.
    pub rapier: PhysicsWorld,
    config: PhysicsConfig,
    robots: Vec<RobotBody>,
    touching: BTreeSet<(usize, ContactOther)>,
    events: Vec<ContactEvent>,
    time: f64,
    steps: u64,
    queries_fresh: bool,
    /// The fixed colliders on a grid, for per-sweep LiDAR scenes.
    statics: super::StaticIndex,
    /// The robots' collider boxes and shapes at one step (rebuilt by [`Self::sync_queries`]).
    robot_grid: Option<RobotGrid>,
}

/// The robots' colliders at one step, for sensor scenes: box centres on a grid, the largest
/// half-diagonal of a box, and per robot its box and its shape copied out.
struct RobotGrid {
    grid: crate::world::PointGrid,
    half: f64,
    step: u64,
    boxes: Vec<[f64; 4]>,
    prims: Vec<Option<super::Prim>>,
}

impl PhysicsSim {
    /// Builds the fixed colliders of the world's ground truth (shelves, obstacles, walls).
    pub fn new(world: &World, config: PhysicsConfig) -> Self {
        let mut rapier = PhysicsWorld::new();
        rapier.gravity = Vector::ZERO;
        rapier.integration_parameters.dt = config.dt as f32;
        for (i, r) in world.shelves.iter().enumerate() {
            rapier.insert_collider(rect_collider(r, tag(TAG_SHELF, i)), None);
        }
        for (i, r) in world.obstacles.iter().enumerate() {
            rapier.insert_collider(rect_collider(r, tag(TAG_OBSTACLE, i)), None);
        }
        for (i, r) in world.wall_rects().iter().enumerate() {
            rapier.insert_collider(rect_collider(r, tag(TAG_WALL, i)), None);
        }
        let statics = super::StaticIndex::new(&rapier.colliders, 4.0);
        PhysicsSim {
            statics,
            robot_grid: None,
            rapier,
            config,
            robots: Vec::new(),
            touching: BTreeSet::new(),
            events: Vec::new(),
            time: 0.0,
            steps: 0,
            queries_fresh: false,
        }
    }

    pub fn config(&self) -> &PhysicsConfig {
        &self.config
    }

    /// Adds a robot of `model` at `pose` (base_link in `map`), at rest.
    pub fn add_robot(&mut self, model: &RobotModel, pose: Pose2) -> RobotHandle {
        let index = self.robots.len();
        let body = RigidBodyBuilder::dynamic()
            .pose(Pose::new(Vector::new(pose.x as f32, pose.y as f32), pose.yaw as f32))
            .linear_damping(0.0)
            .angular_damping(0.0);
        let shape = match model.footprint {
            Footprint::Rect { offset, size_x, size_y } => {
                ColliderBuilder::cuboid((size_x / 2.0) as f32, (size_y / 2.0) as f32)
                    .position(Pose::new(Vector::new(offset.x as f32, offset.y as f32), offset.yaw as f32))
            }
            Footprint::Circle { offset, radius } => ColliderBuilder::ball(radius as f32)
                .position(Pose::new(Vector::new(offset.x as f32, offset.y as f32), 0.0)),
        };
        let collider =
            shape.mass(model.mass as f32).friction(self.config.friction as f32).user_data(tag(TAG_ROBOT, index));
        let (body, collider) = self.rapier.insert(body, collider);
        self.robots.push(RobotBody {
            body,
            collider,
            drive: model.drive,
            wheels: WheelState::default(),
            command: (0.0, 0.0),
            stats: ContactStats::default(),
            clearance: f64::INFINITY,
            min_clearance: f64::INFINITY,
        });
        self.queries_fresh = false;
        RobotHandle(index)
    }

    pub fn robot_count(&self) -> usize {
        self.robots.len()
    }

    /// Sets the (v, ω) command a robot's drive tracks from the next step on.
    pub fn set_command(&mut self, robot: RobotHandle, v: f64, omega: f64) {
        self.robots[robot.0].command = (v, omega);
    }

    /// Simulation time (s): steps × dt.
    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The robot's base_link pose in `map`.
    pub fn pose(&self, robot: RobotHandle) -> Pose2 {
        let p = self.rapier.bodies[self.robots[robot.0].body].position();
        Pose2::new(p.translation.x as f64, p.translation.y as f64, p.rotation.angle() as f64)
    }

    /// Moves a robot (teleport), keeping its wheel state.
    pub fn set_pose(&mut self, robot: RobotHandle, pose: Pose2) {
        let b = &mut self.rapier.bodies[self.robots[robot.0].body];
        b.set_position(Pose::new(Vector::new(pose.x as f32, pose.y as f32), pose.yaw as f32), true);
        self.queries_fresh = false;
    }

    /// The body's actual velocity `(v along heading, ω)` after the last step (differs from the
    /// wheel velocity when a contact holds the robot back).
    pub fn velocity(&self, robot: RobotHandle) -> (f64, f64) {
        let b = &self.rapier.bodies[self.robots[robot.0].body];
        let yaw = b.rotation().angle();
        let lv = b.linvel();
        ((lv.x * yaw.cos() + lv.y * yaw.sin()) as f64, b.angvel() as f64)
    }

    /// The drive's wheel rim speeds.
    pub fn wheels(&self, robot: RobotHandle) -> WheelState {
        self.robots[robot.0].wheels
    }

    pub fn contact_stats(&self, robot: RobotHandle) -> ContactStats {
        self.robots[robot.0].stats
    }

    /// Contact starts since the last call, in detection order.
    pub fn drain_contact_events(&mut self) -> Vec<ContactEvent> {
        std::mem::take(&mut self.events)
    }

    /// Distance from the robot's footprint to the nearest shelf, obstacle, wall or robot after
    /// the last step (capped at `clearance_range`; 0 when touching or overlapping).
    pub fn clearance(&self, robot: RobotHandle) -> f64 {
        self.robots[robot.0].clearance
    }

    /// Smallest [`Self::clearance`] seen over all steps so far.
    pub fn min_clearance(&self, robot: RobotHandle) -> f64 {
        self.robots[robot.0].min_clearance
    }

    /// The rigid body of a robot (to exclude it from its own sensor rays).
    pub fn body(&self, robot: RobotHandle) -> RigidBodyHandle {
        self.robots[robot.0].body
    }

    /// Brings the scene-query structures up to the current poses. Stepping leaves the broad
    /// phase at the poses from the start of the step; sensors call this before casting.
    pub fn sync_queries(&mut self) {
        if !self.queries_fresh {
            self.rapier.detect_collisions(&(), &());
            self.queries_fresh = true;
        }
        if self.robot_grid.as_ref().is_none_or(|g| g.step != self.steps || g.boxes.len() != self.robots.len()) {
            let colliders = &self.rapier.colliders;
            let boxes: Vec<[f64; 4]> =
                self.robots.iter().map(|r| super::box_of(&colliders[r.collider].compute_aabb())).collect();
            let prims = self.robots.iter().map(|r| super::Prim::of(&colliders[r.collider])).collect();
            let centres: Vec<(f64, f64)> = boxes.iter().map(|b| ((b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0)).collect();
            let half = boxes.iter().map(|b| 0.5 * (b[2] - b[0]).hypot(b[3] - b[1])).fold(0.0, f64::max);
            let grid = crate::world::PointGrid::new(&centres, (4.0 * half).max(2.0));
            self.robot_grid = Some(RobotGrid { grid, half, step: self.steps, boxes, prims });
        }
    }

    /// A scene query that sees everything but `robot` itself. Call [`Self::sync_queries`]
    /// first for exact results against moving robots.
    pub fn query_excluding(&self, robot: RobotHandle) -> QueryPipeline<'_> {
        self.rapier.query_pipeline_with_filter(QueryFilter::default().exclude_rigid_body(self.robots[robot.0].body))
    }

    /// Every collider of the scene.
    pub fn colliders(&self) -> &rapier2d::prelude::ColliderSet {
        &self.rapier.colliders
    }

    /// The fixed colliders on a grid.
    pub fn static_index(&self) -> &super::StaticIndex {
        &self.statics
    }

    /// The colliders of every robot but `robot` whose box may come within `radius` of
    /// `center` (a superset), at their current poses, each with its shape copied out
    /// ([`super::Prim::of`]) and its box: through the robot grid when it is current
    /// ([`Self::sync_queries`] since the last step, which also took the shapes and boxes),
    /// else all of them, their shapes and boxes taken now.
    pub fn other_robots_near(
        &self,
        robot: RobotHandle,
        center: (f64, f64),
        radius: f64,
    ) -> impl Iterator<Item = (&rapier2d::prelude::Collider, Option<super::Prim>, [f64; 4])> + '_ {
        let me = self.robots[robot.0].collider;
        let colliders = &self.rapier.colliders;
        let grid = self.robot_grid.as_ref().filter(|g| g.step == self.steps && g.boxes.len() == self.robots.len());
        let near: Vec<usize> = match grid {
            Some(g) => g.grid.within(center, radius + g.half + 1e-3),
            None => (0..self.robots.len()).collect(),
        };
        near.into_iter().filter(move |&i| self.robots[i].collider != me).map(move |i| {
            let co = &colliders[self.robots[i].collider];
            match grid {
                Some(g) => (co, g.prims[i], g.boxes[i]),
                None => (co, super::Prim::of(co), super::box_of(&co.compute_aabb())),
            }
        })
    }

    /// Advances by one step of `config.dt`.
    pub fn step(&mut self) {
        let dt = self.config.dt;
        for r in &mut self.robots {
            let (v, w) = actuate(&r.drive, &mut r.wheels, r.command.0, r.command.1, dt);
            let b = &mut self.rapier.bodies[r.body];
            let yaw = b.rotation().angle();
            b.set_linvel(Vector::new((v * yaw.cos() as f64) as f32, (v * yaw.sin() as f64) as f32), true);
            b.set_angvel(w as f32, true);
        }
        self.rapier.step();
        self.steps += 1;
        self.time = self.steps as f64 * dt;
        self.queries_fresh = false;
        self.update_contacts();
        self.update_clearance();
    }

    fn update_contacts(&mut self) {
        let mut now = BTreeSet::new();
        let eps = self.config.contact_distance as f32;
        // Candidates are the narrow phase's pairs for the robot's collider; a pair touches when
        // its shapes, at the poses reached by this step, are within `contact_distance`. (The
        // pair's own contact points describe the poses at the start of the step, before the
        // solver stopped the approach, so they lag by one step's travel.)
        for (i, r) in self.robots.iter().enumerate() {
            let me = &self.rapier.colliders[r.collider];
            for pair in self.rapier.narrow_phase.contact_pairs_with(r.collider) {
                if !pair.has_any_active_contact() {
                    continue;
                }
                let other = if pair.collider1 == r.collider { pair.collider2 } else { pair.collider1 };
                let Some(co) = self.rapier.colliders.get(other) else {
                    continue;
                };
                let Some(kind) = untag(co.user_data) else {
                    continue;
                };
                let touching = query::distance(me.position(), me.shape(), co.position(), co.shape())
                    .map_or(true, |d| d.distance <= eps);
                if touching {
                    now.insert((i, kind));
                }
            }
        }
        let mut in_contact = vec![false; self.robots.len()];
        for &(i, _) in &now {
            in_contact[i] = true;
        }
        for (r, c) in self.robots.iter_mut().zip(in_contact) {
            r.stats.steps_in_contact += c as u64;
        }
        for &(i, other) in now.difference(&self.touching) {
            let r = &mut self.robots[i].stats;
            match other {
                ContactOther::Robot(_) => r.robot_contacts += 1,
                _ => r.static_contacts += 1,
            }
            self.events.push(ContactEvent { time: self.time, robot: i, other });
        }
        self.touching = now;
    }

    fn update_clearance(&mut self) {
        let range = self.config.clearance_range as f32;
        for i in 0..self.robots.len() {
            let (body, collider) = (self.robots[i].body, self.robots[i].collider);
            let co = &self.rapier.colliders[collider];
            let (pos, shape) = (*co.position(), co.shape());
            let own: Aabb = shape.compute_aabb(&pos);
            let q = self.rapier.query_pipeline_with_filter(QueryFilter::default().exclude_rigid_body(body));
            // The candidates by the gap between their boxes and the robot's, a lower bound on
            // their distance: once a gap exceeds the least distance so far by more than any
            // rounding of the distances (1 cm), neither it nor any later one can lower it, and
            // the search stops there with the same result.
            let mut near: Vec<(f32, &rapier2d::prelude::Collider)> = q
                .intersect_aabb_conservative(own.loosened(range))
                .map(|(_, other)| (aabb_gap(&own, &other.compute_aabb()), other))
                .collect();
            near.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
            let mut best = range;
            for (gap, other) in near {
                if gap > best + CLEARANCE_SKIP_MARGIN {
                    break;
                }
                if let Ok(d) = query::distance(&pos, shape, other.position(), other.shape()) {
                    best = best.min(d.distance.max(0.0));
                }
            }
            let r = &mut self.robots[i];
            r.clearance = best as f64;
            r.min_clearance = r.min_clearance.min(best as f64);
        }
    }
}

/// How far a box gap must exceed the least distance found before [`PhysicsSim`]'s clearance
/// search passes over the rest (m): far more than the rounding of a shape distance in `f32`
/// at warehouse coordinates (≈1e-4 m at 1 km).
const CLEARANCE_SKIP_MARGIN: f32 = 0.01;

/// The distance between two boxes (0 when they overlap).
fn aabb_gap(a: &Aabb, b: &Aabb) -> f32 {
    let dx = (b.mins.x - a.maxs.x).max(a.mins.x - b.maxs.x).max(0.0);
    let dy = (b.mins.y - a.maxs.y).max(a.mins.y - b.maxs.y).max(0.0);
    (dx * dx + dy * dy).sqrt()
}
