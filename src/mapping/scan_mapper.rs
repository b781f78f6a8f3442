use super::team_maps::TeamMaps;
use crate::map::{codes, RayWalk};

/// Evidence parameters of the scan mapper (log-odds).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EvidenceParams {
    /// Added to a cell where a beam ends on an obstacle.
    pub hit: f32,
    /// Added to every cell a beam passes through.
    pub miss: f32,
    /// A cell becomes OCCUPIED above this, FREE below `free_below`, else stays as it was.
    pub occupied_above: f32,
    pub free_below: f32,
    /// Evidence is clamped to ±clamp so that the map can follow change.
    pub clamp: f32,
}

impl Default for EvidenceParams {
    /// Two consistent hits make an obstacle, two misses make free space; a single spurious
    /// return or a single dropout changes nothing.
    fn default() -> Self {
        EvidenceParams { hit: 0.85, miss: -0.45, occupied_above: 1.2, free_below: -0.8, clamp: 4.0 }
    }
}

/// One beam in map coordinates: sensor origin, direction end point, and whether it hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Beam {
    pub origin: (f64, f64),
    /// Where the beam ended (the hit point, or the point at maximum range).
    pub end: (f64, f64),
    /// The end is an obstacle return (false: no return within range, or a return filtered as
    /// a known robot).
    pub hit: bool,
}

/// Physics mode's mapping: LiDAR beams → hit/miss evidence per cell → the *same* current map
/// (and, through `TeamMaps::update_combined`, the same combined map) as graph mode. Evidence
/// with thresholds rather than first-return overwrite, so noise does not punch holes in walls.
///
/// The map it writes is a configuration-space map: a confirmed obstacle cell marks every cell
/// within `inflation` metres OCCUPIED (as a ROS costmap's inflation layer does), so that lattice
/// edges the graphs accept are wide enough for the robots' footprints. Evidence itself is kept
/// per real cell; a cell is FREE when it is confirmed free and no confirmed obstacle is near.
#[derive(Clone, Debug)]
pub struct ScanMapper {
    pub params: EvidenceParams,
    logodds: Vec<f32>,
    /// Confirmed state of each real cell: 0 unknown, 1 free, 2 occupied.
    state: Vec<u8>,
    /// Confirmed obstacle cells within the inflation radius of each cell.
    near_obstacles: Vec<u16>,
    disc: Vec<(i64, i64)>,
}

impl ScanMapper {
    /// `inflation`: obstacle inflation radius in metres (0: none).
    pub fn new(maps: &TeamMaps, params: EvidenceParams, inflation: f64) -> Self {
        let n = maps.width() * maps.height();
        let r = (inflation / maps.cell_size).ceil() as i64;
        let lim = inflation / maps.cell_size + 0.5;
        let mut disc = Vec::new();
        for dx in -r..=r {
            for dy in -r..=r {
                if ((dx * dx + dy * dy) as f64).sqrt() <= lim {
                    disc.push((dx, dy));
                }
            }
        }
        if disc.is_empty() {
            disc.push((0, 0));
        }
        ScanMapper { params, logodds: vec![0.0; n], state: vec![0; n], near_obstacles: vec![0; n], disc }
    }

    fn write(&self, maps: &mut TeamMaps, idx: usize) {
        if self.near_obstacles[idx] > 0 {
            maps.observe_cell(idx, codes::OCCUPIED);
        } else if self.state[idx] == 1 {
            maps.observe_cell(idx, codes::FREE);
        }
    }

    fn set_state(&mut self, maps: &mut TeamMaps, idx: usize, new: u8) {
        let old = self.state[idx];
        if old == new {
            return;
        }
        self.state[idx] = new;
        let (w, h) = (maps.width() as i64, maps.height() as i64);
        let (c, r) = ((idx as i64) % w, (idx as i64) / w);
        if old == 2 || new == 2 {
            for &(dx, dy) in &self.disc {
                let (cc, rr) = (c + dx, r + dy);
                if cc < 0 || rr < 0 || cc >= w || rr >= h {
                    continue;
                }
                let j = (rr * w + cc) as usize;
                if new == 2 {
                    self.near_obstacles[j] += 1;
                } else {
                    self.near_obstacles[j] -= 1;
                }
                self.write(maps, j);
            }
        }
        self.write(maps, idx);
    }

    /// Integrates beams; cells crossing a threshold are written to `maps.current`.
    pub fn integrate(&mut self, maps: &mut TeamMaps, beams: &[Beam]) {
        let (w, h) = (maps.width(), maps.height());
        let p = self.params;
        for b in beams {
            let (x0, y0) = maps.cell_of(b.origin.0, b.origin.1);
            let (x1, y1) = maps.cell_of(b.end.0, b.end.1);
            for (x, y, end) in RayWalk::new(x0, y0, x1, y1, w, h) {
                let idx = y as usize * w + x as usize;
                let delta = if end && b.hit { p.hit } else { p.miss };
                let l = (self.logodds[idx] + delta).clamp(-p.clamp, p.clamp);
                self.logodds[idx] = l;
                if l > p.occupied_above {
                    self.set_state(maps, idx, 2);
                } else if l < p.free_below {
                    self.set_state(maps, idx, 1);
                }
                if end {
                    break;
                }
            }
        }
    }
}
