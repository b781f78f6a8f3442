//! From a LiDAR scan to map evidence: the beams in map coordinates (with returns on known
//! teammates filtered and optional beam thinning), and the nearby returns a robot's safety
//! field reads.

use super::Beam;
use crate::sensor::{BeamReturn, LaserScan};

/// The range (m) from which beam `i` clears free space when beams are thinned (see
/// `MappingSettings::thin_beams`): 0 for every 8th beam; for the others the range at which
/// the beams of the next sparser set (every 8th, 4th or 2nd) are one cell apart.
pub fn clear_from(i: usize, increment: f64, cell: f64) -> f64 {
    clear_from_rank(thin_rank(i), increment, cell)
}

/// Which thinning set beam `i` belongs to: 3 for every 8th beam, else how many times 2 divides
/// `i` (0 for odd beams).
#[inline]
fn thin_rank(i: usize) -> usize {
    if i == 0 {
        3
    } else {
        i.trailing_zeros().min(3) as usize
    }
}

/// [`clear_from`] for the beams of one thinning set.
fn clear_from_rank(rank: usize, increment: f64, cell: f64) -> f64 {
    if rank >= 3 || increment <= 0.0 {
        0.0
    } else {
        cell / ((1u32 << (rank + 1)) as f64 * increment)
    }
}

/// The evidence of one scan, in one pass (each beam's direction computed once, for the beams
/// that need it):
/// - when `map` is `Some((thin, cell))`, its beams in map coordinates. Returns for which
///   `on_teammate` holds (a point on a robot whose position the team knows; `on_teammate` is
///   given the beam's bearing in the map, once per beam, and gives the test of that beam's
///   points) carry no obstacle evidence, so robots are not mapped as shelves. `thin`: beams
///   other than every 8th start clearing at [`clear_from`] (`cell`: the map's cell size);
/// - the map-frame points of its returns closer than `range` (m) for which `on_teammate` does
///   not hold, which the safety field reads (teammates are kept apart by their known
///   positions instead).
pub fn scan_evidence<T: Fn((f64, f64)) -> bool>(
    scan: &LaserScan,
    on_teammate: impl Fn(f64) -> T,
    map: Option<(bool, f64)>,
    range: f64,
) -> (Option<Vec<Beam>>, Vec<(f64, f64)>) {
    let inc = scan.angle_increment.abs();
    let n = scan.ranges.len();
    let mut beams = map.map(|_| Vec::with_capacity(n));
    let mut near = Vec::new();
    // Consecutive beams' bearings differ by a constant step (the sweep's increment plus its
    // share of the turn): directions are rotated from the last one computed, recomputed
    // exactly every 32 beams and after any skipped beam.
    let origins = scan.origins();
    let step = scan.angle_increment + if n > 1 { origins.turn() / (n - 1) as f64 } else { 0.0 };
    let (step_sin, step_cos) = step.sin_cos();
    let mut dir: Option<(f64, f64)> = None;
    // `clear_from` of each thinning set, worked out once per scan.
    let from_of_rank: [f64; 4] = std::array::from_fn(|rank| match map {
        Some((true, cell)) => clear_from_rank(rank, inc, cell),
        _ => 0.0,
    });
    for i in 0..n {
        // A scan that is not mapped gives only its near returns: any beam that does not read
        // closer than `range` (NaN, ±inf and far returns alike) is passed over before it is
        // decoded.
        if beams.is_none() && !((scan.ranges[i] as f64) < range) {
            dir = None;
            continue;
        }
        let (r, hit) = match scan.beam(i) {
            BeamReturn::Hit(r) => (r, true),
            BeamReturn::NoReturn => (scan.range_max, false),
            BeamReturn::TooClose | BeamReturn::Invalid => {
                dir = None;
                continue;
            }
        };
        let is_near = hit && r < range;
        if beams.is_none() && !is_near {
            dir = None;
            continue;
        }
        let o = origins.at(i);
        let bearing = o.yaw + scan.angle(i);
        let (sin, cos) = match dir {
            Some((s0, c0)) if i % 32 != 0 => (s0 * step_cos + c0 * step_sin, c0 * step_cos - s0 * step_sin),
            _ => bearing.sin_cos(),
        };
        dir = Some((sin, cos));
        let at = |d: f64| (o.x + d * cos, o.y + d * sin);
        // The beam's teammate test, looked up only for a beam with a return to test.
        let teammate = hit.then(|| on_teammate(bearing));
        let on_teammate = |p| teammate.as_ref().is_some_and(|t| t(p));
        if is_near {
            let p = at(r);
            if !on_teammate(p) {
                near.push(p);
            }
        }
        let (Some(out), Some((thin, cell))) = (beams.as_mut(), map) else { continue };
        // A return lies on the obstacle's surface; 2 cm further in it falls inside the
        // obstacle's cell even when the surface is exactly a cell border.
        let end = at(if hit { r + 0.02 } else { r });
        let hit = hit && !on_teammate(end);
        let from = if thin { from_of_rank[thin_rank(i)] } else { 0.0 };
        debug_assert_eq!(from, if thin { clear_from(i, inc, cell) } else { 0.0 });
        if from > 0.0 {
            // Thinned: the free space before `from` is cleared by the sparser beams.
            if r > from {
                out.push(Beam { origin: at(from), end, hit });
            } else if hit {
                out.push(Beam { origin: end, end, hit: true });
            }
        } else {
            out.push(Beam { origin: (o.x, o.y), end, hit });
        }
    }
    (beams, near)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinned_beams_start_clearing_where_the_sparser_set_is_a_cell_apart() {
        let inc = std::f64::consts::TAU / 720.0;
        assert_eq!(clear_from(0, inc, 0.4), 0.0);
        assert_eq!(clear_from(8, inc, 0.4), 0.0);
        // Every 4th (not 8th): the every-8th beams are 8·inc·d apart, one cell at d = 0.4/(8·inc).
        assert!((clear_from(4, inc, 0.4) - 0.4 / (8.0 * inc)).abs() < 1e-12);
        assert!((clear_from(2, inc, 0.4) - 0.4 / (4.0 * inc)).abs() < 1e-12);
        assert!((clear_from(7, inc, 0.4) - 0.4 / (2.0 * inc)).abs() < 1e-12);
        assert!(clear_from(7, inc, 0.4) > 20.0, "odd beams of a 720-beam sweep clear nothing within 20 m");
    }
}
