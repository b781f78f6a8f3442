//! From a LiDAR scan to map evidence: the beams in map coordinates (with returns on known
//! teammates filtered and optional beam thinning), and the nearby returns a robot's safety
//! field reads.

use super::Beam;
use crate::sensor::{BeamReturn, LaserScan};

/// The range (m) from which beam `i` clears free space when beams are thinned (see
/// `MappingSettings::thin_beams`): 0 for every 8th beam; for the others the range at which
/// the beams of the next sparser set (every 8th, 4th or 2nd) are one cell apart.
pub fn clear_from(i: usize, increment: f64, cell: f64) -> f64 {
    let rank = if i == 0 { 3 } else { i.trailing_zeros().min(3) };
    if rank >= 3 || increment <= 0.0 {
        0.0
    } else {
        cell / ((1u32 << (rank + 1)) as f64 * increment)
    }
}

/// Beams of a scan in map coordinates. Returns for which `on_teammate` holds (a point on a
/// robot whose position the team knows) carry no obstacle evidence, so robots are not mapped
/// as shelves. `thin`: beams other than every 8th start clearing at [`clear_from`] (`cell`:
/// the map's cell size).
pub fn scan_beams(scan: &LaserScan, on_teammate: impl Fn((f64, f64)) -> bool, thin: bool, cell: f64) -> Vec<Beam> {
    let inc = scan.angle_increment.abs();
    let mut out = Vec::with_capacity(scan.ranges.len());
    for i in 0..scan.ranges.len() {
        let (range, hit) = match scan.beam(i) {
            BeamReturn::Hit(r) => (r, true),
            BeamReturn::NoReturn => (scan.range_max, false),
            BeamReturn::TooClose | BeamReturn::Invalid => continue,
        };
        let o = scan.beam_origin(i);
        let (sin, cos) = (o.yaw + scan.angle(i)).sin_cos();
        let at = |r: f64| (o.x + r * cos, o.y + r * sin);
        // A return lies on the obstacle's surface; 2 cm further in it falls inside the
        // obstacle's cell even when the surface is exactly a cell border.
        let end = at(if hit { range + 0.02 } else { range });
        let hit = hit && !on_teammate(end);
        let from = if thin { clear_from(i, inc, cell) } else { 0.0 };
        if from > 0.0 {
            // Thinned: the free space before `from` is cleared by the sparser beams.
            if range > from {
                out.push(Beam { origin: at(from), end, hit });
            } else if hit {
                out.push(Beam { origin: end, end, hit: true });
            }
        } else {
            out.push(Beam { origin: (o.x, o.y), end, hit });
        }
    }
    out
}

/// The map-frame points of a scan's returns closer than `range` (m) for which `on_teammate`
/// does not hold (teammates are kept apart by their known positions instead).
pub fn near_returns(scan: &LaserScan, range: f64, on_teammate: impl Fn((f64, f64)) -> bool) -> Vec<(f64, f64)> {
    (0..scan.ranges.len())
        .filter_map(|b| match scan.beam(b) {
            BeamReturn::Hit(r) if r < range => Some(scan.point(b, r)),
            _ => None,
        })
        .filter(|&p| !on_teammate(p))
        .collect()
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
