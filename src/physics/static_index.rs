//! The fixed colliders of a scene on a uniform grid (for gathering the ones near a point).

use rapier2d::parry::bounding_volume::Aabb;
use rapier2d::prelude::{ColliderHandle, ColliderSet};

/// A box as `[min x, min y, max x, max y]` (m).
pub fn box_of(a: &Aabb) -> [f64; 4] {
    [a.mins.x as f64, a.mins.y as f64, a.maxs.x as f64, a.maxs.y as f64]
}

/// The fixed colliders of a scene on a uniform grid, with their boxes, for gathering the ones
/// near a sensor without walking the broad phase's tree. A collider sits in the one cell
/// holding its box's centre; boxes larger than a cell (walls, merged grid obstacles) are kept
/// apart and always considered.
pub struct StaticIndex {
    cell: f64,
    origin: (f64, f64),
    cols: usize,
    rows: usize,
    start: Vec<u32>,
    items: Vec<(ColliderHandle, [f64; 4])>,
    large: Vec<(ColliderHandle, [f64; 4])>,
    /// Largest half-diagonal of a gridded box (m).
    slack: f64,
}

impl StaticIndex {
    /// Indexes every collider of `colliders` attached to no rigid body (the fixed ones).
    pub fn new(colliders: &ColliderSet, cell: f64) -> Self {
        let mut small = Vec::new();
        let mut large = Vec::new();
        let (mut lo, mut hi) = ((f64::INFINITY, f64::INFINITY), (f64::NEG_INFINITY, f64::NEG_INFINITY));
        for (h, co) in colliders.iter() {
            if co.parent().is_some() {
                continue;
            }
            let b = box_of(&co.compute_aabb());
            if b[2] - b[0] > cell || b[3] - b[1] > cell {
                large.push((h, b));
            } else {
                lo = (lo.0.min(b[0]), lo.1.min(b[1]));
                hi = (hi.0.max(b[2]), hi.1.max(b[3]));
                small.push((h, b));
            }
        }
        if small.is_empty() {
            lo = (0.0, 0.0);
            hi = (0.0, 0.0);
        }
        let cols = (((hi.0 - lo.0) / cell).floor() as usize + 1).max(1);
        let rows = (((hi.1 - lo.1) / cell).floor() as usize + 1).max(1);
        let cell_of = |b: &[f64; 4]| {
            let c = ((((b[0] + b[2]) / 2.0 - lo.0) / cell).floor().max(0.0) as usize).min(cols - 1);
            let r = ((((b[1] + b[3]) / 2.0 - lo.1) / cell).floor().max(0.0) as usize).min(rows - 1);
            r * cols + c
        };
        let mut count = vec![0u32; cols * rows + 1];
        let mut slack: f64 = 0.0;
        for (_, b) in &small {
            count[cell_of(b) + 1] += 1;
            slack = slack.max(0.5 * (b[2] - b[0]).hypot(b[3] - b[1]));
        }
        for i in 0..cols * rows {
            count[i + 1] += count[i];
        }
        let start = count.clone();
        let mut fill = count;
        let mut items = vec![(ColliderHandle::invalid(), [0.0; 4]); small.len()];
        for &(h, b) in &small {
            let k = cell_of(&b);
            items[fill[k] as usize] = (h, b);
            fill[k] += 1;
        }
        StaticIndex { cell, origin: lo, cols, rows, start, items, large, slack }
    }

    /// Every indexed collider whose box may come within `radius` of `center` (a superset).
    pub fn near(&self, center: (f64, f64), radius: f64) -> impl Iterator<Item = (ColliderHandle, [f64; 4])> + '_ {
        let r = radius + self.slack + self.cell;
        let span = |v: f64, o: f64, n: usize| {
            let a = ((v - r - o) / self.cell).floor().max(0.0) as usize;
            let b = ((v + r - o) / self.cell).floor();
            let b = if b < 0.0 { None } else { Some((b as usize).min(n - 1)) };
            b.filter(|&b| a <= b).map(|b| (a, b))
        };
        let cols = span(center.0, self.origin.0, self.cols);
        let rows = span(center.1, self.origin.1, self.rows);
        let cells = match (cols, rows) {
            (Some((c0, c1)), Some((r0, r1))) => Some((c0, c1, r0, r1)),
            _ => None,
        };
        let gridded = cells.into_iter().flat_map(move |(c0, c1, r0, r1)| {
            (r0..=r1).flat_map(move |r| {
                let (a, b) = (self.start[r * self.cols + c0] as usize, self.start[r * self.cols + c1 + 1] as usize);
                self.items[a..b].iter().copied()
            })
        });
        self.large.iter().copied().chain(gridded)
    }
}
