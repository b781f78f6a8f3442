//! Traffic and safety rules between robots in physics mode: the safety field on a robot's own
//! returns, keeping a stopping distance to robots in its path, waiting for crossing traffic of
//! lower id, and the spatial index that keeps every one of these queries local (no work
//! quadratic in the team size).

use crate::robot::Footprint;
use crate::world::{asin_upper, fast_atan2, PointGrid, Pose2, ATAN2_ERR};
use parry2d::query::{cast_shapes, ShapeCastOptions};
use parry2d::shape::{Ball, Cuboid, Shape};
use rapier2d::prelude::{Pose, Vector};

/// Free distance (m) a robot keeps in front of another robot in its path.
pub const STOP_GAP: f64 = 0.3;
/// A robot counts as in another's path when its centre lies within this distance (m) beyond the
/// two footprints of the other's heading line (passing closer than this slows nobody down).
pub const PASS_MARGIN: f64 = 0.05;
/// Crossing traffic: a lower-id robot whose predicted path comes within this distance (m) of
/// the two footprints makes the other wait.
pub const PATH_MARGIN: f64 = 0.2;
/// How far ahead (s) crossing traffic is looked for.
pub const CROSSING_HORIZON: f64 = 2.0;
/// A robot held up this long (s) by a robot that is itself held up by it, or that stands still,
/// gives way: the one with the higher id steps aside to a free neighbouring node.
pub const GIVE_WAY_AFTER: f64 = 2.0;
/// How long (s) a robot that gave way waits on the side node before asking its planner again.
pub const GIVE_WAY_HOLD: f64 = 3.0;
/// Returns closer than this (m) feed a robot's safety field.
pub const SAFETY_RANGE: f64 = 3.0;
/// A return within this distance (m) of a teammate's footprint circle is on that teammate.
pub const TEAMMATE_MARGIN: f64 = 0.15;
/// Under the footprint rule a robot turns only where its bounding disc stays this far (m)
/// from every other footprint.
pub const TURN_MARGIN: f64 = 0.05;
/// Extra radius (m) on every bounded query, so that rounding never decides what is left out.
const QUERY_SLACK: f64 = 1.0;

/// Free distance (m) along the heading of a disc of `radius` at `pose` before it would touch
/// one of `points` (the safety field of a collision monitor; ∞ when none is in its path).
pub fn corridor_free(pose: &Pose2, radius: f64, points: &[(f64, f64)]) -> f64 {
    let dir = (pose.yaw.cos(), pose.yaw.sin());
    let reach = radius + 0.05;
    points.iter().filter_map(|&q| free_along(pose, dir, q, reach, reach)).fold(f64::INFINITY, f64::min)
}

/// How far (m) a disc at `pose` moving along `dir` (cos, sin of the heading) travels before
/// its centre comes within `reach` of `point`, if the point lies ahead within `include` of the
/// heading line. Never less than `|point − pose| − include`.
fn free_along(pose: &Pose2, dir: (f64, f64), point: (f64, f64), reach: f64, include: f64) -> Option<f64> {
    let (dx, dy) = (point.0 - pose.x, point.1 - pose.y);
    let ahead = dx * dir.0 + dy * dir.1;
    let lateral = (dy * dir.0 - dx * dir.1).abs();
    (ahead > 0.0 && lateral < include).then(|| ahead - (reach * reach - lateral.min(reach).powi(2)).sqrt())
}

/// How far (m) footprint `fa` at `a` can move straight along its heading before it comes
/// within `margin` of footprint `fb` standing at `b` (a parry shape cast), looked for up to
/// `max`; when it is within `margin` already, how far before they touch. `None`: never.
fn footprint_free(a: &Pose2, fa: &Footprint, b: &Pose2, fb: &Footprint, margin: f64, max: f64) -> Option<f64> {
    let (pa, sa) = placed(a, fa);
    let (pb, sb) = placed(b, fb);
    let (ga, gb) = (as_shape(&sa), as_shape(&sb));
    let dir = Vector::new(a.yaw.cos() as f32, a.yaw.sin() as f32);
    let cast = |target: f64| {
        let opts = ShapeCastOptions {
            max_time_of_impact: max as f32,
            target_distance: target as f32,
            stop_at_penetration: false,
            compute_impact_geometry_on_penetration: false,
        };
        cast_shapes(&pa, dir, ga, &pb, Vector::ZERO, gb, opts).ok().flatten().map(|h| h.time_of_impact as f64)
    };
    match cast(margin)? {
        t if t > 0.0 => Some(t),
        _ => cast(0.0),
    }
}

/// Distance (m) between footprint `fa` at `a` and `fb` at `b` (0 when they overlap).
fn footprint_distance(a: &Pose2, fa: &Footprint, b: &Pose2, fb: &Footprint) -> f64 {
    let (pa, sa) = placed(a, fa);
    let (pb, sb) = placed(b, fb);
    parry2d::query::distance(&pa, as_shape(&sa), &pb, as_shape(&sb)).map_or(0.0, |d| d.distance as f64)
}

/// A footprint as a parry shape at a base_link pose.
fn placed(p: &Pose2, f: &Footprint) -> (Pose, Result<Cuboid, Ball>) {
    let (offset, shape) = match *f {
        Footprint::Rect { offset, size_x, size_y } => {
            (offset, Ok(Cuboid::new(Vector::new((size_x / 2.0) as f32, (size_y / 2.0) as f32))))
        }
        Footprint::Circle { offset, radius } => (offset, Err(Ball::new(radius as f32))),
    };
    let c = p.compose(&offset);
    (Pose::new(Vector::new(c.x as f32, c.y as f32), c.yaw as f32), shape)
}

fn as_shape(s: &Result<Cuboid, Ball>) -> &dyn Shape {
    match s {
        Ok(c) => c,
        Err(b) => b,
    }
}

/// Distance (m) from `p` to the segment a–b.
pub fn segment_distance(a: (f64, f64), b: (f64, f64), p: (f64, f64)) -> f64 {
    let (ux, uy) = (b.0 - a.0, b.1 - a.1);
    let len2 = ux * ux + uy * uy;
    let t = if len2 > 0.0 { (((p.0 - a.0) * ux + (p.1 - a.1) * uy) / len2).clamp(0.0, 1.0) } else { 0.0 };
    (a.0 + t * ux - p.0).hypot(a.1 + t * uy - p.1)
}

/// The team at one instant (poses, forward speeds, footprint radii) with a spatial index of
/// the robots' centres: the per-robot traffic queries look at nearby robots only, with the same
/// answers as looking at all of them.
pub struct Traffic {
    pub poses: Vec<Pose2>,
    pub speeds: Vec<f64>,
    pub radii: Vec<f64>,
    grid: PointGrid,
    max_radius: f64,
    max_speed: f64,
    /// [`PASS_MARGIN`], or more (see [`Self::with_pass_margin`]).
    pass_margin: f64,
    /// The footprints, when the path rule looks at them instead of their bounding discs
    /// ([`Self::with_footprints`]).
    footprints: Option<Vec<Footprint>>,
    /// Robots that count as their bounding disc in the others' path rule
    /// ([`Self::with_turning`]).
    turning: Option<Vec<bool>>,
}

/// A footprint's bounding disc, centred on base_link.
fn disc(radius: f64) -> Footprint {
    Footprint::Circle { offset: Pose2::default(), radius }
}

impl Traffic {
    pub fn new(poses: Vec<Pose2>, speeds: Vec<f64>, radii: Vec<f64>) -> Self {
        let centres: Vec<(f64, f64)> = poses.iter().map(|p| (p.x, p.y)).collect();
        let max_radius = radii.iter().copied().fold(0.0, f64::max);
        let max_speed = speeds.iter().map(|s| s.abs()).fold(0.0, f64::max);
        // Cells about the size of the widest query around a robot's footprint.
        let grid = PointGrid::new(&centres, (4.0 * max_radius).max(2.0));
        Traffic {
            poses,
            speeds,
            radii,
            grid,
            max_radius,
            max_speed,
            pass_margin: PASS_MARGIN,
            footprints: None,
            turning: None,
        }
    }

    /// The path rule ([`Self::free_ahead`]) against the other robots' footprints (boxes at
    /// their poses) instead of their bounding discs: a robot is in another's path when the
    /// other's bounding disc, moved straight along its heading, would come within the pass
    /// margin of its footprint. A robot on its lane then passes a parked one whose disc would
    /// stop it (a 0.62 m × 0.52 m robot parked 1 m beside the lane, along the aisle: 0.33 m to
    /// spare, their two discs 0.19 m). Turning on the spot is checked too
    /// ([`Self::turn_blocked`]).
    pub fn with_footprints(mut self, footprints: Vec<Footprint>) -> Self {
        assert_eq!(footprints.len(), self.poses.len(), "one footprint per robot");
        self.footprints = Some(footprints);
        self
    }

    /// Under the footprint rule: the robots for which `turning` holds (on their way between
    /// two nodes, so they may turn on the spot where they arrive) count in the others' path
    /// rule as their bounding disc, not their box: a robot following one into a node stops
    /// where the other can still turn out of it.
    pub fn with_turning(mut self, turning: &[bool]) -> Self {
        assert_eq!(turning.len(), self.poses.len(), "one flag per robot");
        self.turning = Some(turning.to_vec());
        self
    }

    /// Counts robots passing closer than `margin` (m) beyond the two footprints as in the path
    /// (at least [`PASS_MARGIN`]).
    pub fn with_pass_margin(mut self, margin: f64) -> Self {
        self.pass_margin = margin.max(PASS_MARGIN);
        self
    }

    pub fn len(&self) -> usize {
        self.poses.len()
    }

    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    /// Whether map point `p` lies on a robot other than `robot` (within its footprint circle
    /// plus [`TEAMMATE_MARGIN`]): a return there is a teammate, not a shelf.
    pub fn on_teammate(&self, robot: usize, p: (f64, f64)) -> bool {
        self.grid.any_within(p, self.max_radius + TEAMMATE_MARGIN, |j| {
            let q = &self.poses[j];
            let r = self.radii[j] + TEAMMATE_MARGIN;
            j != robot && (p.0 - q.x).powi(2) + (p.1 - q.y).powi(2) <= r * r
        })
    }

    /// [`Self::on_teammate`] for the points of one scan, all within `reach` (m) of `centre`
    /// and each on a beam from within `pad` (m) of `centre` (the sweep's sensor path): the
    /// teammates that such a point can lie on are gathered once, each into the bearing bins
    /// (from the sensor) it covers, so that a point on a beam is checked against its bin's
    /// few teammates only ([`TeammateView::on_beam`]). Exact: a point farther out asks
    /// the grid.
    pub fn teammates_seen(&self, robot: usize, centre: (f64, f64), reach: f64, pad: f64) -> TeammateView<'_> {
        let near: Vec<usize> = self
            .grid
            .within(centre, reach + self.max_radius + TEAMMATE_MARGIN + 1e-6)
            .into_iter()
            .filter(|&j| j != robot)
            .collect();
        const BINS: usize = TeammateView::BINS;
        let bin_width = std::f64::consts::TAU / BINS as f64;
        // Each teammate's bins (first, count), then the bins' lists (CSR).
        let spans: Vec<(usize, usize)> = near
            .iter()
            .map(|&j| {
                let q = &self.poses[j];
                let r = self.radii[j] + TEAMMATE_MARGIN;
                let (ex, ey) = (q.x - centre.0, q.y - centre.1);
                let d = (ex * ex + ey * ey).sqrt();
                // Seen from within `pad`, a point within `r` of the teammate lies within
                // asin(r / (d − pad)) of the bearing from that origin to it, which lies within
                // asin(pad / d) of the bearing from `centre`. Both ratios are below 1 here; the
                // asin bounds and the bearing (`fast_atan2`, whose error is added) need no libm
                // call, and give bins that hold the true ones.
                if d <= r + pad + 1e-3 {
                    return (0, BINS);
                }
                let half = asin_upper(r / (d - pad)) + asin_upper(pad / d) + 1e-6 + ATAN2_ERR + bin_width;
                let mid = fast_atan2(ey, ex);
                let first = crate::world::bearing_bin(mid - half, BINS);
                let count = ((2.0 * half) / bin_width).ceil() as usize + 1;
                (first, count.min(BINS))
            })
            .collect();
        let mut start = vec![0u32; BINS + 1];
        let bins_of =
            |(first, count): (usize, usize)| (first..first + count).map(|b| if b >= BINS { b - BINS } else { b });
        for &span in &spans {
            bins_of(span).for_each(|b| start[b + 1] += 1);
        }
        for b in 0..BINS {
            start[b + 1] += start[b];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; start[BINS] as usize];
        for (&j, &span) in near.iter().zip(&spans) {
            for b in bins_of(span) {
                items[fill[b] as usize] = j as u32;
                fill[b] += 1;
            }
        }
        TeammateView { traffic: self, robot, centre, reach, near, start, items }
    }

    /// Free distance (m) along robot `i`'s heading before its footprint would touch another
    /// robot in its path, and that robot; only robots that can limit a speed of `v` with
    /// deceleration `decel` (m/s²) to a stop [`STOP_GAP`] short of them are looked at, so a
    /// larger result than the true one (∞ instead of a far robot) never binds `v`.
    ///
    /// Under the footprint rule ([`Self::with_footprints`]) robot `i`'s own shape is its
    /// bounding disc (what its box sweeps when it turns as it goes) and the others' are their
    /// footprints.
    pub fn free_ahead(&self, i: usize, v: f64, decel: f64) -> (f64, Option<usize>) {
        self.free_ahead_turning(i, v, decel, 0.0)
    }

    /// [`Self::free_ahead`] for a robot that turns by `turn` (rad) over the next moments:
    /// under the footprint rule the way along the heading it turns to is looked at too, and
    /// the nearer limit binds (a robot turning at a junction moves on an arc that its
    /// present heading alone does not cover).
    pub fn free_ahead_turning(&self, i: usize, v: f64, decel: f64, turn: f64) -> (f64, Option<usize>) {
        let yaw = self.poses[i].yaw;
        let reach_max = self.radii[i] + self.max_radius;
        // free ≥ distance − reach − PASS_MARGIN, and free ≥ STOP_GAP + v²/decel cannot bind.
        let horizon = if decel > 0.0 {
            reach_max + self.pass_margin + STOP_GAP + v * v / decel + QUERY_SLACK
        } else {
            f64::INFINITY
        };
        let straight = self.free_along_heading(i, yaw, horizon);
        if self.footprints.is_none() || turn.abs() < 1e-3 {
            return straight;
        }
        let turned = self.free_along_heading(i, yaw + turn, horizon);
        if turned.0 < straight.0 {
            turned
        } else {
            straight
        }
    }

    fn free_along_heading(&self, i: usize, yaw: f64, horizon: f64) -> (f64, Option<usize>) {
        let p = Pose2 { yaw, ..self.poses[i] };
        let (c, s) = (yaw.cos(), yaw.sin());
        let candidates: Box<dyn Iterator<Item = usize>> = if horizon.is_finite() {
            Box::new(self.grid.within((p.x, p.y), horizon).into_iter())
        } else {
            Box::new(0..self.len())
        };
        let mut free = (f64::INFINITY, None);
        for j in candidates {
            if j == i {
                continue;
            }
            let q = &self.poses[j];
            let reach = self.radii[i] + self.radii[j];
            // The discs bound the footprints: a robot out of the disc rule's path is out of
            // the footprint rule's too.
            let Some(mut d) = free_along(&p, (c, s), (q.x, q.y), reach, reach + self.pass_margin) else {
                continue;
            };
            if let Some(fp) = &self.footprints {
                let own = disc(self.radii[i]);
                let turning = self.turning.as_ref().is_some_and(|t| t[j]);
                let other = if turning { disc(self.radii[j]) } else { fp[j] };
                match footprint_free(&p, &own, q, &other, self.pass_margin, horizon.min(1e3)) {
                    Some(f) => d = f,
                    None => continue,
                }
            }
            if d < free.0 {
                free = (d, Some(j));
            }
        }
        free
    }

    /// Under the footprint rule: a robot whose footprint lies within [`TURN_MARGIN`] of the
    /// disc robot `i` sweeps when it turns on the spot (its bounding disc), if any.
    pub fn turn_blocked(&self, i: usize) -> Option<usize> {
        let fp = self.footprints.as_ref()?;
        let p = self.poses[i];
        let own = disc(self.radii[i]);
        let reach = self.radii[i] + self.max_radius + TURN_MARGIN;
        self.grid.within((p.x, p.y), reach).into_iter().filter(|&j| j != i).find(|&j| {
            let q = &self.poses[j];
            footprint_distance(&p, &own, q, &fp[j]) < TURN_MARGIN
        })
    }

    /// A moving lower-id robot that, both moving straight on (robot `i` at speed `v`, the
    /// others at their current speeds), would come within [`PATH_MARGIN`] of robot `i`'s
    /// footprint in the next [`CROSSING_HORIZON`] seconds while closing in.
    pub fn crossing(&self, i: usize, v: f64) -> Option<usize> {
        let p = self.poses[i];
        // Closest approach ≥ distance − relative speed · horizon.
        let horizon =
            self.radii[i] + self.max_radius + PATH_MARGIN + (v.abs() + self.max_speed) * CROSSING_HORIZON + QUERY_SLACK;
        self.grid.within((p.x, p.y), horizon).into_iter().take_while(|&j| j < i).find(|&j| self.crossing_pair(i, j, v))
    }

    /// Whether robot `j` is crossing traffic for robot `i` moving at `v` (see [`Self::crossing`]).
    fn crossing_pair(&self, i: usize, j: usize, v: f64) -> bool {
        // Standing robots are kept clear of by the path rule (`free_ahead`).
        if self.speeds[j].abs() < 0.05 {
            return false;
        }
        let (p, q) = (self.poses[i], self.poses[j]);
        let vi = (v * p.yaw.cos(), v * p.yaw.sin());
        let r = (q.x - p.x, q.y - p.y);
        let u = (self.speeds[j] * q.yaw.cos() - vi.0, self.speeds[j] * q.yaw.sin() - vi.1);
        let (ru, uu) = (r.0 * u.0 + r.1 * u.1, u.0 * u.0 + u.1 * u.1);
        if ru >= 0.0 || uu < 1e-9 {
            return false;
        }
        let t = (-ru / uu).min(CROSSING_HORIZON);
        let closest = ((r.0 + u.0 * t).powi(2) + (r.1 + u.1 * t).powi(2)).sqrt();
        closest < self.radii[i] + self.radii[j] + PATH_MARGIN
    }
}

/// One scan's view of the teammates its returns may lie on ([`Traffic::teammates_seen`]).
pub struct TeammateView<'a> {
    traffic: &'a Traffic,
    robot: usize,
    centre: (f64, f64),
    reach: f64,
    near: Vec<usize>,
    /// Bearing bins (from −π, [`Self::BINS`] over the circle), each with the teammates in
    /// reach that a beam of that bearing may meet: bin `b`'s are `items[start[b]..start[b + 1]]`.
    start: Vec<u32>,
    items: Vec<u32>,
}

impl TeammateView<'_> {
    /// Above this many teammates in reach the grid answers (it looks at fewer per point).
    pub const LIST_MAX: usize = 16;
    /// Bearing bins over the circle.
    const BINS: usize = 1024;

    /// [`Self::holds`] for points on a beam of bearing `bearing` (rad, map frame) from an
    /// origin within the view's `pad` of its centre: the same answer, from the few teammates
    /// of the beam's bearing bin (none for most bearings), however crowded the view. The bin
    /// is looked up once, for any number of points on the beam.
    #[inline]
    pub fn on_beam(&self, bearing: f64) -> impl Fn((f64, f64)) -> bool + '_ {
        let b = crate::world::bearing_bin(bearing, Self::BINS);
        let list = &self.items[self.start[b] as usize..self.start[b + 1] as usize];
        move |p: (f64, f64)| {
            let far = (p.0 - self.centre.0).powi(2) + (p.1 - self.centre.1).powi(2) > self.reach * self.reach;
            if far {
                return self.traffic.on_teammate(self.robot, p);
            }
            let t = self.traffic;
            list.iter().any(|&j| {
                let q = &t.poses[j as usize];
                let r = t.radii[j as usize] + TEAMMATE_MARGIN;
                (p.0 - q.x).powi(2) + (p.1 - q.y).powi(2) <= r * r
            })
        }
    }

    /// Whether `p` lies on a teammate: [`Traffic::on_teammate`], the same answer.
    pub fn holds(&self, p: (f64, f64)) -> bool {
        let far = (p.0 - self.centre.0).powi(2) + (p.1 - self.centre.1).powi(2) > self.reach * self.reach;
        if far || self.near.len() > Self::LIST_MAX {
            return self.traffic.on_teammate(self.robot, p);
        }
        let t = self.traffic;
        self.near.iter().any(|&j| {
            let q = &t.poses[j];
            let r = t.radii[j] + TEAMMATE_MARGIN;
            (p.0 - q.x).powi(2) + (p.1 - q.y).powi(2) <= r * r
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn the_footprint_rule_passes_a_parked_robot_the_disc_rule_stops_for() {
        let amr = Footprint::Rect { offset: Pose2::default(), size_x: 0.62, size_y: 0.52 };
        let r = amr.bounding_radius();
        let team = |parked: Pose2| {
            Traffic::new(vec![Pose2::new(0.0, 0.0, 0.0), parked], vec![1.0, 0.0], vec![r, r]).with_pass_margin(0.2)
        };
        // Parked along the aisle 1 m beside the lane, 3 m ahead.
        let along = Pose2::new(3.0, 1.0, 0.0);
        let (free, by) = team(along).free_ahead(0, 1.0, 1.0);
        assert!((free - 3.0).abs() < 1e-9 && by == Some(1), "the discs (0.19 m apart) stop it abreast: {free}");
        let (free, by) = team(along).with_footprints(vec![amr, amr]).free_ahead(0, 1.0, 1.0);
        assert_eq!((free, by), (f64::INFINITY, None), "disc beside box: 1 − 0.405 − 0.26 = 0.335 m > 0.2 m");
        // Parked across the aisle corner-first (45°): 1 − 0.405 − 0.403 < 0.2, in the path.
        let skew = Pose2::new(3.0, 1.0, std::f64::consts::FRAC_PI_4);
        let (free, by) = team(skew).with_footprints(vec![amr, amr]).free_ahead(0, 1.0, 1.0);
        assert!(free < 3.0 && by == Some(1), "{free}");
        // Head-on: it stops where the disc comes within the margin of the box (3 − 0.31 − 0.405 − 0.2).
        let ahead = Pose2::new(3.0, 0.0, 0.0);
        let (free, _) = team(ahead).with_footprints(vec![amr, amr]).free_ahead(0, 1.0, 1.0);
        assert!((free - (3.0 - 0.31 - r - 0.2)).abs() < 1e-3, "{free}");
        // Turning left at a junction with a robot standing 2 m up the lane it turns into: its
        // present heading is clear, the heading it turns to (0.5 s at 2 rad/s: 1 rad) is not.
        let up = Pose2::new(1.0, 2.0, std::f64::consts::FRAC_PI_2);
        let turning = team(up).with_footprints(vec![amr, amr]);
        assert_eq!(turning.free_ahead(0, 1.0, 1.0).0, f64::INFINITY);
        let (free, by) = turning.free_ahead_turning(0, 1.0, 1.0, 1.0);
        assert!(free < 2.0 && by == Some(1), "{free}");
        let discs = team(up);
        assert_eq!(
            discs.free_ahead_turning(0, 1.0, 1.0, 1.0),
            discs.free_ahead(0, 1.0, 1.0),
            "only under the footprint rule"
        );
        // Turning on the spot: blocked with a robot 0.7 m away, free with one 1.5 m away.
        let near = team(Pose2::new(0.0, 0.7, 0.0)).with_footprints(vec![amr, amr]);
        assert_eq!(near.turn_blocked(0), Some(1));
        let far = team(Pose2::new(0.0, 1.5, 0.0)).with_footprints(vec![amr, amr]);
        assert_eq!(far.turn_blocked(0), None);
        assert_eq!(team(Pose2::new(0.0, 0.7, 0.0)).turn_blocked(0), None, "only under the footprint rule");
    }

    #[test]
    fn a_scans_teammate_view_answers_as_the_grid_does() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (mut agree, mut on) = (0, 0);
        // Sparse teams (the short list answers) and crowds (the grid answers).
        for n in [3usize, 12, 40, 200] {
            let poses: Vec<Pose2> =
                (0..n).map(|_| Pose2::new(rng.random_range(0.0..60.0), rng.random_range(0.0..40.0), 0.0)).collect();
            let radii: Vec<f64> = (0..n).map(|_| rng.random_range(0.2..0.5)).collect();
            let t = Traffic::new(poses.clone(), vec![1.0; n], radii);
            for robot in 0..n.min(10) {
                let centre = (poses[robot].x, poses[robot].y);
                let pad = [0.0, 0.05, 0.3][robot % 3];
                let view = t.teammates_seen(robot, centre, 8.0, pad);
                for _ in 0..400 {
                    // A beam from within `pad` of the centre, towards a teammate's rim or
                    // anywhere, on any branch of the angle; its point in reach or beyond.
                    let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                    let s = rng.random_range(0.0..=pad);
                    let o = (centre.0 + s * a.cos(), centre.1 + s * a.sin());
                    let (bearing, range) = if rng.random_range(0.0..1.0) < 0.5 {
                        let q = poses[rng.random_range(0..n)];
                        let b: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                        let d = rng.random_range(0.0..0.7);
                        let to = (q.x + d * b.cos() - o.0, q.y + d * b.sin() - o.1);
                        (to.1.atan2(to.0), to.0.hypot(to.1) + rng.random_range(-0.05..0.05))
                    } else {
                        (rng.random_range(-std::f64::consts::PI..std::f64::consts::PI), rng.random_range(0.0..12.0))
                    };
                    let bearing = bearing + std::f64::consts::TAU * rng.random_range(-1..=1) as f64;
                    let p = (o.0 + range * bearing.cos(), o.1 + range * bearing.sin());
                    let want = t.on_teammate(robot, p);
                    assert_eq!(view.holds(p), want, "n {n} robot {robot} at {p:?}");
                    assert_eq!(view.on_beam(bearing)(p), want, "n {n} robot {robot} bearing {bearing} at {p:?}");
                    agree += 1;
                    on += want as usize;
                }
            }
        }
        assert!(on > agree / 10, "only {on} of {agree} points on teammates");
    }

    #[test]
    fn safety_field_sees_returns_in_the_path_only() {
        let pose = Pose2::new(0.0, 0.0, 0.0);
        // A return 2 m straight ahead: the 0.4 m disc (+5 cm) touches it after 1.55 m.
        assert!((corridor_free(&pose, 0.4, &[(2.0, 0.0)]) - 1.55).abs() < 1e-12);
        // Off to the side (beyond the disc), behind, or nothing at all: no limit.
        assert_eq!(corridor_free(&pose, 0.4, &[(2.0, 0.5), (-1.0, 0.0)]), f64::INFINITY);
        // Grazing at 0.3 m lateral offset: touch distance √(0.45² − 0.3²) before it.
        let d = corridor_free(&pose, 0.4, &[(2.0, -0.3)]);
        assert!((d - (2.0 - (0.45f64 * 0.45 - 0.09).sqrt())).abs() < 1e-12, "{d}");
        // Heading north: the same return is now to the side.
        assert_eq!(
            corridor_free(&Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2), 0.4, &[(2.0, 0.0)]),
            f64::INFINITY
        );
    }

    /// The indexed queries equal the all-pairs ones on random crowds, whenever the all-pairs
    /// answer could change what the robot does.
    #[test]
    fn indexed_traffic_queries_equal_all_pairs() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for trial in 0..30 {
            let n = 2 + trial * 7;
            let side = 5.0 + trial as f64 * 2.0;
            let poses: Vec<Pose2> = (0..n)
                .map(|_| {
                    Pose2::new(rng.random_range(0.0..side), rng.random_range(0.0..side), rng.random_range(-3.2..3.2))
                })
                .collect();
            let speeds: Vec<f64> = (0..n).map(|_| rng.random_range(-0.2..1.5)).collect();
            let radii: Vec<f64> = (0..n).map(|_| rng.random_range(0.2..0.5)).collect();
            let t = Traffic::new(poses.clone(), speeds.clone(), radii.clone());
            for i in 0..n {
                let v = rng.random_range(0.0..1.5);
                let decel = 1.0;
                // All pairs, as the rules were first written.
                let mut free = (f64::INFINITY, None);
                for j in (0..n).filter(|&j| j != i) {
                    let reach = radii[i] + radii[j];
                    let dir = (poses[i].yaw.cos(), poses[i].yaw.sin());
                    if let Some(d) = free_along(&poses[i], dir, (poses[j].x, poses[j].y), reach, reach + PASS_MARGIN) {
                        if d < free.0 {
                            free = (d, Some(j));
                        }
                    }
                }
                let (f, by) = t.free_ahead(i, v, decel);
                let limit = |f: f64| (decel * (f - STOP_GAP).max(0.0)).sqrt();
                assert_eq!(v.min(limit(f)), v.min(limit(free.0)), "trial {trial} robot {i}");
                if limit(free.0) < 0.05 {
                    assert_eq!(by, free.1);
                }
                let brute = (0..i).find(|&j| t.crossing_pair(i, j, v));
                assert_eq!(t.crossing(i, v), brute, "trial {trial} robot {i}");
                let p = (rng.random_range(0.0..side), rng.random_range(0.0..side));
                let on = (0..n).any(|j| {
                    let r = radii[j] + TEAMMATE_MARGIN;
                    j != i && (p.0 - poses[j].x).powi(2) + (p.1 - poses[j].y).powi(2) <= r * r
                });
                assert_eq!(t.on_teammate(i, p), on);
            }
        }
    }
}
