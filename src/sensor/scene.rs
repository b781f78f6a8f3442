//! What a LiDAR sweep casts its beams into: the rapier scene query, or the same colliders
//! pre-sorted by bearing around the sensor for one sweep.

use crate::physics::{PhysicsSim, Prim, RobotHandle, StaticIndex};
use crate::world::{asin_upper, fast_atan2, ATAN2_ERR};
use parry2d::query::RayCast;
use rapier2d::prelude::{Collider, ColliderSet, QueryPipeline, Ray, Vector};
use std::f64::consts::{PI, TAU};

/// One sweep's rays as parallel arrays: origins and unit directions in `f32` (the values the
/// casts read) and each ray's direction angle (rad, any branch), which the caller knows; one
/// entry per ray in each.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SweepRays {
    pub ox: Vec<f32>,
    pub oy: Vec<f32>,
    /// Unit directions (x, y).
    pub dir: Vec<[f32; 2]>,
    pub bearings: Vec<f64>,
}

impl SweepRays {
    pub fn len(&self) -> usize {
        self.ox.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ox.is_empty()
    }

    /// Ray `i` as parry casts it.
    #[inline]
    pub fn ray(&self, i: usize) -> Ray {
        Ray::new(Vector::new(self.ox[i], self.oy[i]), Vector::new(self.dir[i][0], self.dir[i][1]))
    }
}

/// A scene that answers, for every beam of a sweep, "how far along this ray is the first
/// surface, if closer than `max`". Both implementations run parry's ray cast of each
/// collider's own shape at its own pose (or, for boxes at rotation exactly zero, the same
/// arithmetic on the same values), so they return the same value for the same ray.
pub trait RayScene {
    /// Per ray of `rays`, the distance of the first hit, or `max` where nothing is hit closer
    /// than `max`.
    fn cast_sweep(&self, rays: &SweepRays, max: f32) -> Vec<f32>;
}

/// The rapier query pipeline: its bounding-volume tree is walked for every ray.
impl RayScene for QueryPipeline<'_> {
    fn cast_sweep(&self, rays: &SweepRays, max: f32) -> Vec<f32> {
        (0..rays.len()).map(|i| self.cast_ray(&rays.ray(i), max, true).map_or(max, |(_, toi)| toi.min(max))).collect()
    }
}

/// The colliders around one sensor position, each with the bearings it covers as seen from
/// anywhere within `pad` of that position (a sweep's beams start on the short path the sensor
/// travels during the sweep), nearest first. A sweep is cast as a polar z-buffer
/// ([`RayScene::cast_sweep`]): the beams are binned by bearing, and each collider, nearest
/// first, is cast only along the beams of its bearing bins whose best hit so far is farther
/// than the collider's nearest point, so occluded shapes cost one comparison per beam. Built
/// once per sweep ([`BinnedScene::for_robot_in`]: the fixed colliders and every robot but the
/// scanning one); exact, not approximate: every collider whose shape a ray can hit within
/// range covers that ray's bin.
pub struct BinnedScene<'a> {
    /// Nearest first: the shape, a lower bound on its distance from any beam origin, and the
    /// bearings it may cover (`None`: any).
    colliders: Vec<(Part<'a>, f32, Option<(f64, f64)>)>,
    bins: usize,
}

/// A collider's shape at its pose, copied into the scene (contiguous, no pointer chasing into
/// the collider set; the fixed colliders' shapes are copied once, into the static index).
/// Boxes at rotation exactly zero (shelves, walls) are cast by the slab test parry runs for
/// them, on the same values; other boxes and discs (robots) by parry's functions without
/// dynamic dispatch; anything else through the collider's shape.
#[derive(Clone, Copy)]
enum Part<'a> {
    Prim(Prim),
    Other(&'a Collider),
}

/// How far from the sensor position a [`StaticView`] is found, beyond the spread of the sweep
/// it is found for (m): a robot that stands or creeps keeps its view for several sweeps.
pub const VIEW_SLACK: f64 = 0.05;

/// The fixed colliders a LiDAR saw in a sweep, kept for the next ones: each as its shape, a
/// lower bound on its distance from any point within `pad` of `anchor`, and the bearings it
/// may cover from there (`None`: any), nearest first; found in the static index `key.0` for
/// the range `key.1`. It serves any later sweep whose beam origins lie within `pad` of
/// `anchor` (its own spread plus its distance from `anchor`): its bounds and intervals hold
/// for every origin within `pad` of `anchor`, which is all [`BinnedScene`] needs of them.
#[derive(Clone, Debug, Default)]
pub struct StaticView {
    key: Option<(u64, f64)>,
    anchor: (f64, f64),
    pad: f64,
    entries: Vec<(Prim, f32, Option<(f64, f64)>)>,
}

impl StaticView {
    /// Whether this view serves a sweep from `center` with origins spread `pad` (m).
    fn covers(&self, index: u64, range: f64, center: (f64, f64), pad: f64) -> bool {
        self.key == Some((index, range)) && (center.0 - self.anchor.0).hypot(center.1 - self.anchor.1) + pad <= self.pad
    }

    /// Finds the view again: the colliders of `index` (every one with its shape copied out)
    /// within `range` of a point within `pad` of `center`.
    fn refresh(&mut self, index: &StaticIndex, center: (f64, f64), pad: f64, range: f64) {
        let mut found: Vec<(Prim, f64, Option<(f64, f64)>)> = Vec::with_capacity(self.entries.len());
        index.for_each_near(center, range + pad, |&(_, b, prim)| {
            if let Some(prim) = prim {
                let f = BinnedScene::found(Part::Prim(prim), b, center, pad, range);
                found.extend(f.map(|(_, d, span)| (prim, d, span)));
            }
        });
        found.sort_unstable_by(|a, b| a.1.total_cmp(&b.1));
        self.entries.clear();
        self.entries.extend(found.into_iter().map(|(prim, d, span)| (prim, d as f32, span)));
        (self.key, self.anchor, self.pad) = (Some((index.id(), range)), center, pad);
    }
}

/// One beam of a sweep as the slab test reads it: origin, direction and the direction's
/// reciprocals (`1.0 / d`, as parry computes them per cast).
#[derive(Clone, Copy)]
struct Beam {
    o: [f32; 2],
    d: [f32; 2],
    inv: [f32; 2],
}

impl Part<'_> {
    /// Beam `i` of `lanes` against this shape, with `max` as the farthest hit that counts.
    #[inline]
    fn cast(&self, lanes: &Lanes, i: usize, max: f32) -> Option<f32> {
        match self {
            Part::Prim(Prim::Aligned { center, half }) => aligned_cast(center, half, &lanes.beam(i), max),
            Part::Prim(Prim::Cuboid(c, pose)) => c.cast_ray(pose, &lanes.rays.ray(i), max, true),
            Part::Prim(Prim::Ball(b, pose)) => b.cast_ray(pose, &lanes.rays.ray(i), max, true),
            Part::Other(co) => co.shape().cast_ray(co.position(), &lanes.rays.ray(i), max, true),
        }
    }
}

/// Parry's solid ray cast of a cuboid at a pose of zero rotation, step for step: the ray in
/// the box frame is `(o − center, d)` (the identity rotation changes no bit of a non-zero
/// coordinate, and a zero one only in sign, which no step below reads), then the slab test
/// of `Aabb::cast_local_ray` over `[−half, half]`.
#[inline]
fn aligned_cast(center: &[f32; 2], half: &[f32; 2], beam: &Beam, max: f32) -> Option<f32> {
    let mut tmin: f32 = 0.0;
    let mut tmax: f32 = max;
    for i in 0..2 {
        if beam.d[i] == 0.0 {
            let o = beam.o[i] - center[i];
            if o < -half[i] || o > half[i] {
                return None;
            }
        } else {
            let (near, far) = slab(beam.o[i], beam.inv[i], center[i], half[i]);
            tmin = tmin.max(near);
            tmax = tmax.min(far);
            if tmin > tmax {
                return None;
            }
        }
    }
    Some(tmin)
}

/// One axis of the slab test for a direction component with reciprocal `inv` (non-zero): the
/// ray parameters where it enters and leaves `[c − h, c + h]`, nearer first, computed in the
/// box frame (`o − c`) as parry does.
#[inline(always)]
fn slab(o: f32, inv: f32, c: f32, h: f32) -> (f32, f32) {
    let o = o - c;
    let near = (-h - o) * inv;
    let far = (h - o) * inv;
    if near > far {
        (far, near)
    } else {
        (near, far)
    }
}

/// A collider in range: its shape, a lower bound on its distance from any beam origin of the
/// sweep, and the bearings it may cover (`None`: any).
type Found<'a> = (Part<'a>, f64, Option<(f64, f64)>);

/// Angular slack added to every interval (rad): covers float rounding of the bearings.
const ANGLE_EPS: f64 = 1e-4;

impl<'a> BinnedScene<'a> {
    /// The colliders a LiDAR of `robot` can see, binned for one sweep: the fixed ones from the
    /// simulation's static index, every other robot's footprint at its current pose. Casts
    /// give what [`PhysicsSim::query_excluding`] gives. The fixed colliders are taken from
    /// `view` when it covers this sweep (found from a point near enough, for origins spread at least this far; see
    /// [`StaticView`]), else found again into `view`, from `center` with [`VIEW_SLACK`] to
    /// spare. The same ranges: a sweep's ranges do not depend on the order of the colliders,
    /// nor on how wide their bearing intervals are, as long as each holds its true bearings.
    pub fn for_robot_in(
        sim: &'a PhysicsSim,
        robot: RobotHandle,
        center: (f64, f64),
        pad: f64,
        range: f64,
        bins: usize,
        view: &mut StaticView,
    ) -> Self {
        let index = sim.static_index();
        let others = sim.other_robots_near(robot, center, range + pad + 1e-3);
        if !index.all_copied() {
            return Self::build_indexed(index, sim.colliders(), others, center, pad, range, bins);
        }
        if !view.covers(index.id(), range, center, pad) {
            view.refresh(index, center, pad + VIEW_SLACK, range);
        }
        let mut movers: Vec<Found<'a>> = others
            .filter_map(|(co, prim, b)| Self::found(prim.map_or(Part::Other(co), Part::Prim), b, center, pad, range))
            .collect();
        movers.sort_unstable_by(|a, b| a.1.total_cmp(&b.1));
        // Both lists nearest first: merged, nearest first.
        let mut colliders = Vec::with_capacity(view.entries.len() + movers.len());
        let mut fixed = view.entries.iter().peekable();
        for (part, d, span) in movers {
            let d = d as f32;
            while let Some(&&(prim, fd, fspan)) = fixed.peek() {
                if fd > d {
                    break;
                }
                colliders.push((Part::Prim(prim), fd, fspan));
                fixed.next();
            }
            colliders.push((part, d, span));
        }
        colliders.extend(fixed.map(|&(prim, d, span)| (Part::Prim(prim), d, span)));
        BinnedScene { colliders, bins: bins.max(1) }
    }

    /// The scene from a [`StaticIndex`] of the fixed colliders (their boxes computed once) plus
    /// the moving colliders `others` (the robots other than the scanning one), each with its
    /// shape as copied out ([`Prim::of`]) and its box. `center`: a
    /// sensor position; `pad`: how far any beam origin of the sweep may lie from it (m);
    /// `range`: the largest range that matters (m); `bins`: bearing bins over the circle.
    pub fn build_indexed(
        index: &'a StaticIndex,
        colliders: &'a ColliderSet,
        others: impl Iterator<Item = (&'a Collider, Option<Prim>, [f64; 4])>,
        center: (f64, f64),
        pad: f64,
        range: f64,
        bins: usize,
    ) -> Self {
        // In any order: the scene sorts them by distance, and a beam keeps the least.
        let mut found: Vec<Found<'a>> = Vec::new();
        index.for_each_near(center, range + pad, |&(h, b, prim)| {
            let part = match prim {
                Some(p) => Some(Part::Prim(p)),
                None => colliders.get(h).map(Part::Other),
            };
            found.extend(part.and_then(|part| Self::found(part, b, center, pad, range)));
        });
        found.extend(
            others.filter_map(|(co, prim, b)| {
                Self::found(prim.map_or(Part::Other(co), Part::Prim), b, center, pad, range)
            }),
        );
        // Nearest first (the order of equal distances does not matter: a beam keeps the
        // least distance of any collider it hits). Sorted as (distance, index) pairs rather
        // than moving the shapes.
        let mut order: Vec<(f64, u32)> = found.iter().enumerate().map(|(i, f)| (f.1, i as u32)).collect();
        order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let colliders = order
            .into_iter()
            .map(|(_, i)| {
                let (part, d, span) = found[i as usize];
                (part, d as f32, span)
            })
            .collect();
        BinnedScene { colliders, bins: bins.max(1) }
    }

    /// A collider with box `[x0, y0, x1, y1]`, if it may lie within `range` of a beam origin
    /// (within `pad` of `center`): its shape, a lower bound on its distance, and its bearings.
    fn found(
        part: Part<'a>,
        [x0, y0, x1, y1]: [f64; 4],
        center: (f64, f64),
        pad: f64,
        range: f64,
    ) -> Option<Found<'a>> {
        let dx = (x0 - center.0).max(0.0).max(center.0 - x1);
        let dy = (y0 - center.1).max(0.0).max(center.1 - y1);
        let dist = (dx * dx + dy * dy).sqrt();
        let dmin = dist - pad - 1e-3;
        if dmin > range {
            return None;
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
            // `a` then `b` counter-clockwise, less than π apart. The bearings come from
            // `fast_atan2` (within ATAN2_ERR); the interval is widened by that too.
            let lo = fast_atan2(a.1 - py, a.0 - px);
            let d = fast_atan2(b.1 - py, b.0 - px) - lo;
            let width = if d < 0.0 { d + TAU } else { d };
            // A shift of the origin by up to `pad` at distance `dist` turns a bearing by at
            // most asin(pad/dist) (pad/dist < 1 here).
            let widen = if pad > 0.0 { asin_upper(pad / dist) } else { 0.0 } + ANGLE_EPS + ATAN2_ERR;
            (width + 2.0 * widen < PI).then_some((lo - widen, lo + width + widen))
        };
        Some((part, dmin.max(0.0), span))
    }
}

impl RayScene for BinnedScene<'_> {
    fn cast_sweep(&self, rays: &SweepRays, max: f32) -> Vec<f32> {
        let n = rays.len();
        let lanes = Lanes::of(rays);
        let mut best = vec![max; n];
        if let Some((b0, step)) = linear_bearings(&rays.bearings) {
            // Bearings b0 + i·step (no angular jitter): a collider's beams are index ranges,
            // one per turn of the circle its bearing interval can be shifted by into the
            // sweep, widened by two beams against rounding.
            let b_end = b0 + (n - 1) as f64 * step;
            // Boxes at rotation zero are cast over whole index ranges at once (a loop the
            // compiler vectorises) when no beam direction has a zero component (parry's
            // slab test then takes no special case).
            let whole_ranges = !rays.dir.iter().any(|d| d[0] == 0.0 || d[1] == 0.0);
            for (part, dmin, span) in &self.colliders {
                // Beam by beam: parry's cast of the shape, where the box may lie nearer than
                // the best hit so far.
                let each = |range: std::ops::RangeInclusive<usize>, best: &mut [f32]| {
                    range.for_each(|i| {
                        if *dmin < best[i] {
                            if let Some(toi) = part.cast(&lanes, i, best[i]) {
                                best[i] = best[i].min(toi);
                            }
                        }
                    })
                };
                let run = |range: std::ops::RangeInclusive<usize>, best: &mut [f32]| match part {
                    // Occluded along the whole range (every beam's best hit is no farther than
                    // the box can be): the cast would change nothing.
                    Part::Prim(Prim::Aligned { .. } | Prim::Cuboid(..)) if farthest(&best[range.clone()]) <= *dmin => {}
                    Part::Prim(Prim::Aligned { center, half }) if whole_ranges => {
                        lanes.cast_aligned(center, half, range, best)
                    }
                    // Rotated boxes (robots): the same in each box's own frame, beam by beam
                    // where a beam runs exactly along one of its axes.
                    Part::Prim(Prim::Cuboid(c, pose)) => {
                        let half = [c.half_extents.x, c.half_extents.y];
                        if !lanes.cast_rotated(&half, pose, range.clone(), best) {
                            each(range, best)
                        }
                    }
                    _ => each(range, best),
                };
                let Some((lo, hi)) = *span else {
                    run(0..=n - 1, &mut best);
                    continue;
                };
                let k0 = ((b0 - hi) / TAU).ceil() as i64 - 1;
                let k1 = ((b_end - lo) / TAU).floor() as i64 + 1;
                for k in k0..=k1 {
                    let shift = k as f64 * TAU;
                    let first = ((lo + shift - b0) / step).floor() - 2.0;
                    let last = ((hi + shift - b0) / step).ceil() + 2.0;
                    if last < 0.0 || first > (n - 1) as f64 {
                        continue;
                    }
                    let (first, last) = (first.max(0.0) as usize, (last as usize).min(n - 1));
                    run(first..=last, &mut best);
                }
            }
            return best;
        }
        let mut cast = |part: &Part, dmin: f32, i: usize| {
            if dmin < best[i] {
                if let Some(toi) = part.cast(&lanes, i, best[i]) {
                    best[i] = best[i].min(toi);
                }
            }
        };
        // Jittered bearings: the beams by bearing bin (CSR: bin `b` holds
        // `order[start[b]..start[b + 1]]`), each collider cast along the bins its interval
        // covers.
        let bins = self.bins;
        let bin_of: Vec<u32> = rays.bearings.iter().map(|&a| crate::world::bearing_bin(a, bins) as u32).collect();
        let mut start = vec![0u32; bins + 1];
        for &b in &bin_of {
            start[b as usize + 1] += 1;
        }
        for b in 0..bins {
            start[b + 1] += start[b];
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; n];
        for (i, &b) in bin_of.iter().enumerate() {
            order[fill[b as usize] as usize] = i as u32;
            fill[b as usize] += 1;
        }
        for (part, dmin, span) in &self.colliders {
            let (b0, count) = match *span {
                None => (0, bins),
                Some((lo, hi)) => {
                    let count = ((hi - lo) / TAU * bins as f64).ceil() as usize + 2;
                    (crate::world::bearing_bin(lo, bins), count.min(bins))
                }
            };
            let first = b0..(b0 + count).min(bins);
            let second = 0..(b0 + count).saturating_sub(bins);
            for b in first.chain(second) {
                for &i in &order[start[b] as usize..start[b + 1] as usize] {
                    cast(part, *dmin, i as usize);
                }
            }
        }
        best
    }
}

/// A sweep's beams as the casts read them: the rays' parallel arrays and their directions'
/// reciprocals (`1.0 / d`, as parry computes them per cast), for casts over ranges of
/// consecutive beams.
struct Lanes<'r> {
    rays: &'r SweepRays,
    ix: Vec<f32>,
    iy: Vec<f32>,
}

impl<'r> Lanes<'r> {
    fn of(rays: &'r SweepRays) -> Self {
        Lanes {
            rays,
            ix: rays.dir.iter().map(|d| 1.0 / d[0]).collect(),
            iy: rays.dir.iter().map(|d| 1.0 / d[1]).collect(),
        }
    }

    /// Beam `i` as the scalar slab test reads it.
    #[inline]
    fn beam(&self, i: usize) -> Beam {
        let r = self.rays;
        Beam { o: [r.ox[i], r.oy[i]], d: r.dir[i], inv: [self.ix[i], self.iy[i]] }
    }

    /// [`aligned_cast`] of one box along beams `range`, each with its best hit so far as the
    /// maximum, keeping the nearer hit; for beams whose direction has no zero component.
    /// Without branches: parry's slab test returns no hit as soon as `tmin > tmax`, and since
    /// `tmin` only grows and `tmax` only shrinks that is the same as testing once at the end;
    /// a hit at `tmin ≤ tmax ≤ best` replaces `best`. The same operations on the same values
    /// as [`aligned_cast`], so the same bits.
    #[inline(never)]
    fn cast_aligned(
        &self,
        center: &[f32; 2],
        half: &[f32; 2],
        range: std::ops::RangeInclusive<usize>,
        best: &mut [f32],
    ) {
        let (a, b) = (*range.start(), *range.end() + 1);
        let (ox, oy) = (&self.rays.ox[a..b], &self.rays.oy[a..b]);
        let (ix, iy, best) = (&self.ix[a..b], &self.iy[a..b], &mut best[a..b]);
        for i in 0..best.len() {
            let (nx, fx) = slab(ox[i], ix[i], center[0], half[0]);
            let (ny, fy) = slab(oy[i], iy[i], center[1], half[1]);
            let tmin = 0.0f32.max(nx).max(ny);
            let tmax = best[i].min(fx).min(fy);
            if tmin <= tmax {
                best[i] = tmin;
            }
        }
    }
}

impl Lanes<'_> {
    /// Parry's solid ray cast of a cuboid with half extents `half` at `pose` along beams
    /// `range`, each with its best hit so far as the maximum, keeping the nearer hit; `false`
    /// (and nothing cast) when a beam's direction in the box frame has a zero component, which
    /// parry's slab test takes as a special case. Step for step as parry: the ray in the box
    /// frame (`Ray::inverse_transform_by`: origin `R⁻¹(o − t)`, direction `R⁻¹d`, with
    /// `R⁻¹v = (re·x + im·y, −im·x + re·y)`), then `Aabb::cast_local_ray` over `[−half, half]`,
    /// without branches as in [`Self::cast_aligned`]; the same bits.
    #[inline(never)]
    fn cast_rotated(
        &self,
        half: &[f32; 2],
        pose: &parry2d::math::Pose,
        range: std::ops::RangeInclusive<usize>,
        best: &mut [f32],
    ) -> bool {
        let (a, b) = (*range.start(), *range.end() + 1);
        let (re, im) = (pose.rotation.re, pose.rotation.im);
        let (tx, ty) = (pose.translation.x, pose.translation.y);
        let local_dir = |d: &[f32; 2]| (re * d[0] + im * d[1], -im * d[0] + re * d[1]);
        let dirs = &self.rays.dir[a..b];
        if dirs.iter().any(|d| {
            let (x, y) = local_dir(d);
            x == 0.0 || y == 0.0
        }) {
            return false;
        }
        let (ox, oy, best) = (&self.rays.ox[a..b], &self.rays.oy[a..b], &mut best[a..b]);
        for i in 0..best.len() {
            let (px, py) = (ox[i] - tx, oy[i] - ty);
            let (lx, ly) = (re * px + im * py, -im * px + re * py);
            let (dx, dy) = local_dir(&dirs[i]);
            let (nx, fx) = slab(lx, 1.0 / dx, 0.0, half[0]);
            let (ny, fy) = slab(ly, 1.0 / dy, 0.0, half[1]);
            let tmin = 0.0f32.max(nx).max(ny);
            let tmax = best[i].min(fx).min(fy);
            if tmin <= tmax {
                best[i] = tmin;
            }
        }
        true
    }
}

/// The largest of `v` (`f32::MIN` when empty); a reduction the compiler vectorises.
#[inline]
fn farthest(v: &[f32]) -> f32 {
    v.iter().fold(f32::MIN, |m, &b| if b > m { b } else { m })
}

/// `(b0, step)` when bearing `i` is `b0 + i·step` within 1e-9 rad for every beam (a sweep
/// without angular jitter, motion distortion included), with `step > 0`.
fn linear_bearings(bearings: &[f64]) -> Option<(f64, f64)> {
    let n = bearings.len();
    if n < 2 {
        return None;
    }
    let b0 = bearings[0];
    let step = (bearings[n - 1] - b0) / (n - 1) as f64;
    let linear = step > 1e-6 && bearings.iter().enumerate().all(|(i, &a)| (a - (b0 + i as f64 * step)).abs() < 1e-9);
    linear.then_some((b0, step))
}
