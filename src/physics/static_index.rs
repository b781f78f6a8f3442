//! The fixed colliders of a scene on a uniform grid (for gathering the ones near a point).

use crate::world::PointGrid;
use parry2d::bounding_volume::Aabb;
use parry2d::shape::{Ball, Cuboid};
use rapier2d::prelude::{Collider, ColliderHandle, ColliderSet, Pose};

/// A box as `[min x, min y, max x, max y]` (m).
pub fn box_of(a: &Aabb) -> [f64; 4] {
    [a.mins.x as f64, a.mins.y as f64, a.maxs.x as f64, a.maxs.y as f64]
}

/// A collider's shape at its pose, copied out of the collider set (no pointer chasing into it
/// when a sensor casts against it): boxes at rotation exactly zero (shelves, walls) as centre
/// and half extents, other boxes and discs with their poses. `None` from [`Prim::of`]: any
/// other shape, which is cast through the collider itself.
#[derive(Clone, Copy, Debug)]
pub enum Prim {
    Aligned { center: [f32; 2], half: [f32; 2] },
    Cuboid(Cuboid, Pose),
    Ball(Ball, Pose),
}

impl Prim {
    pub fn of(co: &Collider) -> Option<Prim> {
        let pose = co.position();
        if let Some(c) = co.shape().as_cuboid() {
            Some(if pose.rotation.re == 1.0 && pose.rotation.im == 0.0 {
                Prim::Aligned {
                    center: [pose.translation.x, pose.translation.y],
                    half: [c.half_extents.x, c.half_extents.y],
                }
            } else {
                Prim::Cuboid(*c, *pose)
            })
        } else {
            co.shape().as_ball().map(|b| Prim::Ball(*b, *pose))
        }
    }
}

/// One fixed collider of a [`StaticIndex`]: its handle, its box and its shape as copied
/// ([`Prim::of`]).
pub type Fixed = (ColliderHandle, [f64; 4], Option<Prim>);

/// The fixed colliders of a scene on a uniform grid, with their boxes, for gathering the ones
/// near a sensor without walking the broad phase's tree. A collider sits in the one cell
/// holding its box's centre ([`PointGrid`]); boxes larger than a cell (walls, merged grid
/// obstacles) are kept apart and always considered.
pub struct StaticIndex {
    /// The gridded boxes' centres.
    grid: PointGrid,
    items: Vec<Fixed>,
    large: Vec<Fixed>,
    /// Largest half-diagonal of a gridded box (m).
    slack: f64,
    /// Tells this index from every other one built in the process (for views of it kept
    /// across sweeps).
    id: u64,
    /// Whether every indexed collider's shape is copied out ([`Prim::of`] is `Some`).
    all_copied: bool,
}

impl StaticIndex {
    /// Indexes every collider of `colliders` attached to no rigid body (the fixed ones).
    pub fn new(colliders: &ColliderSet, cell: f64) -> Self {
        let (mut items, mut large) = (Vec::new(), Vec::new());
        for (h, co) in colliders.iter() {
            if co.parent().is_some() {
                continue;
            }
            let b = box_of(&co.compute_aabb());
            if b[2] - b[0] > cell || b[3] - b[1] > cell {
                large.push((h, b, Prim::of(co)));
            } else {
                items.push((h, b, Prim::of(co)));
            }
        }
        let centres: Vec<(f64, f64)> =
            items.iter().map(|(_, b, _)| ((b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0)).collect();
        let slack = items.iter().map(|(_, b, _)| 0.5 * (b[2] - b[0]).hypot(b[3] - b[1])).fold(0.0, f64::max);
        static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let id = NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let all_copied = items.iter().chain(&large).all(|f| f.2.is_some());
        StaticIndex { grid: PointGrid::new(&centres, cell), items, large, slack, id, all_copied }
    }

    /// This index's identity: no other index built in the process has it.
    pub fn id(&self) -> u64 {
        self.id
    }

    /// Whether every indexed collider's shape is copied out ([`Prim::of`] is `Some`), so that
    /// the colliders near a point can be kept without references into the collider set.
    pub fn all_copied(&self) -> bool {
        self.all_copied
    }

    /// Every indexed collider whose box may come within `radius` of `center` (a superset),
    /// given to `f` in no particular order.
    pub fn for_each_near(&self, center: (f64, f64), radius: f64, mut f: impl FnMut(&Fixed)) {
        self.large.iter().for_each(&mut f);
        self.grid.any_within(center, radius + self.slack + 1e-6, |i| {
            f(&self.items[i]);
            false
        });
    }
}
