//! The fixed colliders of a scene on a uniform grid (for gathering the ones near a point).

use crate::world::PointGrid;
use parry2d::bounding_volume::Aabb;
use rapier2d::prelude::{ColliderHandle, ColliderSet};

/// A box as `[min x, min y, max x, max y]` (m).
pub fn box_of(a: &Aabb) -> [f64; 4] {
    [a.mins.x as f64, a.mins.y as f64, a.maxs.x as f64, a.maxs.y as f64]
}

/// The fixed colliders of a scene on a uniform grid, with their boxes, for gathering the ones
/// near a sensor without walking the broad phase's tree. A collider sits in the one cell
/// holding its box's centre ([`PointGrid`]); boxes larger than a cell (walls, merged grid
/// obstacles) are kept apart and always considered.
pub struct StaticIndex {
    /// The gridded boxes' centres.
    grid: PointGrid,
    items: Vec<(ColliderHandle, [f64; 4])>,
    large: Vec<(ColliderHandle, [f64; 4])>,
    /// Largest half-diagonal of a gridded box (m).
    slack: f64,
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
                large.push((h, b));
            } else {
                items.push((h, b));
            }
        }
        let centres: Vec<(f64, f64)> = items.iter().map(|(_, b)| ((b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0)).collect();
        let slack = items.iter().map(|(_, b)| 0.5 * (b[2] - b[0]).hypot(b[3] - b[1])).fold(0.0, f64::max);
        StaticIndex { grid: PointGrid::new(&centres, cell), items, large, slack }
    }

    /// Every indexed collider whose box may come within `radius` of `center` (a superset).
    pub fn near(&self, center: (f64, f64), radius: f64) -> impl Iterator<Item = (ColliderHandle, [f64; 4])> + '_ {
        let gridded = self.grid.within(center, radius + self.slack + 1e-6).into_iter().map(|i| self.items[i]);
        self.large.iter().copied().chain(gridded)
    }
}
