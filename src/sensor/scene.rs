//! What a LiDAR sweep casts its beams into: the rapier scene query, or the same colliders
//! pre-sorted by bearing around the sensor for one sweep.

use crate::physics::{box_of, PhysicsSim, RobotHandle, StaticIndex};
use parry2d::query::RayCast;
use parry2d::shape::{Ball, Cuboid};
use rapier2d::prelude::{Collider, ColliderSet, Pose, QueryPipeline, Ray};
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
/// sweep ([`BinnedScene::for_robot`]: the fixed colliders and every robot but the scanning
/// one); exact, not approximate: every collider whose shape a ray can hit within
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
    /// The colliders a LiDAR of `robot` can see, binned for one sweep: the fixed ones from the
    /// simulation's static index, every other robot's footprint at its current pose. Casts
    /// give what [`PhysicsSim::query_excluding`] gives.
    pub fn for_robot(
        sim: &'a PhysicsSim,
        robot: RobotHandle,
        center: (f64, f64),
        pad: f64,
        range: f64,
        bins: usize,
    ) -> Self {
        let colliders = sim.colliders();
        let others = sim.other_robot_colliders(robot, center, range + pad + 1e-3);
        Self::build_indexed(sim.static_index(), colliders, others, center, pad, range, bins)
    }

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
