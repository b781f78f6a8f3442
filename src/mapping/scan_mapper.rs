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
#[derive(Clone, Debug)]
pub struct ScanMapper {
    pub params: EvidenceParams,
    logodds: Vec<f32>,
}

impl ScanMapper {
    pub fn new(maps: &TeamMaps, params: EvidenceParams) -> Self {
        ScanMapper { params, logodds: vec![0.0; maps.width() * maps.height()] }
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
                    maps.observe_cell(idx, codes::OCCUPIED);
                } else if l < p.free_below {
                    maps.observe_cell(idx, codes::FREE);
                }
                if end {
                    break;
                }
            }
        }
    }
}
