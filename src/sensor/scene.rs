//! What a LiDAR sweep casts its beams into: the rapier scene query, or the same colliders
//! pre-sorted by bearing around the sensor for one sweep.

use rapier2d::parry::bounding_volume::Aabb;
use rapier2d::parry::query::RayCast;
use rapier2d::parry::shape::{Ball, Cuboid};
use rapier2d::prelude::{Collider, ColliderHandle, ColliderSet, Pose, QueryPipeline, Ray};
use std::f64::consts::{PI, TAU};

/// A scene that answers "how far along this ray is the first surface, if closer than `max`".
/// Both implementations run parry's ray cast of each collider's own shape at its own pose, so
/// they return the same value for the same ray.
pub trait RayScene {
    /// `bearing`: the ray's direction as an angle (rad, any branch), which the caller knows.
    fn cast(&self, ray: &Ray, bearing: f64, max: f32) -> Option<f32>;
}

/// The rapier query pipeline: its bounding-volume tree is walked for every ray.
impl RayScene for QueryPipeline<'_> {
    fn cast(&self, ray: &Ray, _bearing: f64, max: f32) -> Option<f32> {
        self.cast_ray(ray, max, true).map(|(_, toi)| toi)
    }
}

/// The colliders around one sensor position, binned by the bearings they cover as seen from
/// anywhere within `pad` of that position (a sweep's beams start on the short path the sensor
/// travels during the sweep). A ray looks only at the colliders of its bearing bin, nearest
/// first, and stops once the next one cannot be closer than its best hit. Built once per
/// sweep ([`crate::physics::PhysicsSim::binned_scene`]: the fixed colliders and every robot but
/// the scanning one); exact, not approximate: every collider whose shape a ray can hit within
/// range is in that ray's bin.
pub struct BinnedScene<'a> {
    colliders: Vec<(Part<'a>, f32)>,
    /// CSR: the colliders of bin `b` are `items[start[b]..start[b + 1]]`, nearest first.
    start: Vec<u32>,
    items: Vec<u32>,
    bins: usize,
}

/// A collider's shape at its pose; boxes and discs (shelves, walls, robots) are cast without
/// dynamic dispatch (the same parry functions the dispatch would reach).
enum Part<'a> {
    Cuboid(&'a Cuboid, &'a Pose),
    Ball(&'a Ball, &'a Pose),
    Other(&'a Collider),
}

impl Part<'_> {
    #[inline]
    fn cast(&self, ray: &Ray, max: f32) -> Option<f32> {
        match self {
            Part::Cuboid(c, pose) => c.cast_ray(pose, ray, max, true),
            Part::Ball(b, pose) => b.cast_ray(pose, ray, max, true),
            Part::Other(co) => co.shape().cast_ray(co.position(), ray, max, true),
        }
    }
}

/// A collider in range: the collider, a lower bound on its distance from any beam origin of the
/// sweep, and the bearings it may cover (`None`: any).
type Found<'a> = (&'a Collider, f64, Option<(f64, f64)>);

/// Angular slack added to every interval (rad): covers float rounding of the bearings.
const ANGLE_EPS: f64 = 1e-4;

impl<'a> BinnedScene<'a> {
    /// The scene from a [`StaticIndex`] of the fixed colliders (their boxes computed once) plus
    /// the moving colliders `others` (the robots other than the scanning one). `center`: a
    /// sensor position; `pad`: how far any beam origin of the sweep may lie from it (m);
    /// `range`: the largest range that matters (m); `bins`: bearing bins over the circle.
    pub fn build_indexed(
        index: &'a StaticIndex,
        colliders: &'a ColliderSet,
        others: impl Iterator<Item = &'a Collider>,
        center: (f64, f64),
        pad: f64,
        range: f64,
        bins: usize,
    ) -> Self {
        let near = index.near(center, range + pad).filter_map(|(h, b)| colliders.get(h).map(|co| (co, b)));
        let moving = others.map(|co| (co, box_of(&co.compute_aabb())));
        Self::from_colliders(near.chain(moving), center, pad, range, bins)
    }

    fn from_colliders(
        colliders: impl Iterator<Item = (&'a Collider, [f64; 4])>,
        center: (f64, f64),
        pad: f64,
        range: f64,
        bins: usize,
    ) -> Self {
        let bins = bins.max(1);
        let mut found: Vec<Found<'a>> = Vec::new();
        for (co, [x0, y0, x1, y1]) in colliders {
            let dx = (x0 - center.0).max(0.0).max(center.0 - x1);
            let dy = (y0 - center.1).max(0.0).max(center.1 - y1);
            let dist = (dx * dx + dy * dy).sqrt();
            let dmin = dist - pad - 1e-3;
            if dmin > range {
                continue;
            }
            // Seen from within `pad` of the centre (or from inside the box) it may cover any
            // bearing; otherwise the bearings between its two silhouette corners, widened by
            // what a `pad` shift of the origin changes.
            let span = if dist <= pad + 1e-3 {
                None
            } else {
                let (px, py) = center;
                let col = if px < x0 {
                    0
                } else if px > x1 {
                    2
                } else {
                    1
                };
                let row = if py < y0 {
                    0
                } else if py > y1 {
                    2
                } else {
                    1
                };
                let (a, b) = match (col, row) {
                    (0, 0) => ((x1, y0), (x0, y1)),
                    (1, 0) => ((x1, y0), (x0, y0)),
                    (2, 0) => ((x1, y1), (x0, y0)),
                    (0, 1) => ((x0, y0), (x0, y1)),
                    (2, 1) => ((x1, y1), (x1, y0)),
                    (0, 2) => ((x0, y0), (x1, y1)),
                    (1, 2) => ((x0, y1), (x1, y1)),
                    _ => ((x0, y1), (x1, y0)),
                };
                // `a` then `b` counter-clockwise, less than π apart.
                let lo = (a.1 - py).atan2(a.0 - px);
                let width = wrap((b.1 - py).atan2(b.0 - px) - lo).rem_euclid(TAU);
                let widen = (pad / dist).min(1.0).asin() + ANGLE_EPS;
                (width + 2.0 * widen < PI).then_some((lo - widen, lo + width + widen))
            };
            found.push((co, dmin.max(0.0), span));
        }
        found.sort_unstable_by(|a, b| a.1.total_cmp(&b.1));
        let bin_of = |a: f64| bin_index(a, bins);
        let bin_range = |span: Option<(f64, f64)>| -> (usize, usize) {
            match span {
                None => (0, bins),
                Some((lo, hi)) => {
                    let b0 = bin_of(lo);
                    let n = ((hi - lo) / TAU * bins as f64).ceil() as usize + 2;
                    (b0, n.min(bins))
                }
            }
        };
        // A span as at most two runs of bins, split where it wraps past the last bin.
        let runs = |span: Option<(f64, f64)>| {
            let (b0, n) = bin_range(span);
            let first = b0..(b0 + n).min(bins);
            let second = 0..(b0 + n).saturating_sub(bins);
            first.chain(second)
        };
        let mut count = vec![0u32; bins + 1];
        for &(_, _, span) in &found {
            for b in runs(span) {
                count[b] += 1;
            }
        }
        let mut start = vec![0u32; bins + 1];
        for b in 0..bins {
            start[b + 1] = start[b] + count[b];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; start[bins] as usize];
        for (i, &(_, _, span)) in found.iter().enumerate() {
            for b in runs(span) {
                items[fill[b] as usize] = i as u32;
                fill[b] += 1;
            }
        }
        let colliders = found
            .into_iter()
            .map(|(co, d, _)| {
                let part = if let Some(c) = co.shape().as_cuboid() {
                    Part::Cuboid(c, co.position())
                } else if let Some(b) = co.shape().as_ball() {
                    Part::Ball(b, co.position())
                } else {
                    Part::Other(co)
                };
                (part, d as f32)
            })
            .collect();
        BinnedScene { colliders, start, items, bins }
    }
}

fn box_of(a: &Aabb) -> [f64; 4] {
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

/// The bin of a bearing (rad, any branch) among `bins` equal bins starting at −π.
#[inline]
fn bin_index(a: f64, bins: usize) -> usize {
    // Bearings of a sweep lie within a few turns of 0: shift them positive, truncate, and
    // fold back by subtraction (no floor or integer division on the hot path).
    let u = (a + 7.0 * PI) * (bins as f64 / TAU);
    if !(0.0..16.0 * bins as f64).contains(&u) {
        let t = ((a + PI) * (bins as f64 / TAU)).floor() as i64;
        return t.rem_euclid(bins as i64) as usize;
    }
    let mut t = u as usize;
    while t >= bins {
        t -= bins;
    }
    t
}

fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(TAU) - PI
}

impl RayScene for BinnedScene<'_> {
    fn cast(&self, ray: &Ray, bearing: f64, max: f32) -> Option<f32> {
        let b = bin_index(bearing, self.bins);
        let mut best = max;
        for &i in &self.items[self.start[b] as usize..self.start[b + 1] as usize] {
            let (part, dmin) = &self.colliders[i as usize];
            if *dmin >= best {
                break;
            }
            if let Some(toi) = part.cast(ray, best) {
                best = best.min(toi);
            }
        }
        (best < max).then_some(best)
    }
}
