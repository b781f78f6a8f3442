use super::team_maps::BeliefMaps;
use crate::map::{codes, ExitWalk, GridWalk};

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

/// One cell's log-odds evidence and confirmed state (0 unknown, 1 free, 2 occupied).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Evidence {
    logodds: f32,
    state: u8,
}

/// One beam in map coordinates: sensor origin, direction end point, and whether it hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Beam {
    pub origin: (f64, f64),
    /// Where the beam ended (the hit point, or the point at maximum range).
    pub end: (f64, f64),
    /// The end is an obstacle return (false: no return within range, or a return filtered as
    /// a known robot). Beams without a return stop clearing at confirmed obstacles.
    pub hit: bool,
}

/// Physics mode's mapping: LiDAR beams → hit/miss evidence per cell → the *same* current map
/// (and, through `BeliefMaps::update_combined`, the same combined map) as graph mode. Evidence
/// with thresholds rather than first-return overwrite, so noise does not punch holes in walls.
///
/// The map it writes is a configuration-space map: a confirmed obstacle cell marks every cell
/// within `inflation` metres OCCUPIED (as a ROS costmap's inflation layer does), so that lattice
/// edges the graphs accept are wide enough for the robots' footprints. Evidence itself is kept
/// per real cell; a cell is FREE when it is confirmed free and no confirmed obstacle is near.
#[derive(Clone, Debug)]
pub struct ScanMapper {
    pub params: EvidenceParams,
    /// Each real cell's evidence and confirmed state, side by side (a beam's walk reads and
    /// writes both).
    cells: Vec<Evidence>,
    /// Confirmed obstacle cells within the inflation radius of each cell.
    near_obstacles: Vec<u16>,
    disc: Vec<(i64, i64)>,
}

impl ScanMapper {
    /// `inflation`: obstacle inflation radius in metres (0: none).
    pub fn new(maps: &BeliefMaps, params: EvidenceParams, inflation: f64) -> Self {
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
        ScanMapper { params, cells: vec![Evidence::default(); n], near_obstacles: vec![0; n], disc }
    }

    fn write(&self, maps: &mut BeliefMaps, idx: usize) {
        if self.near_obstacles[idx] > 0 {
            maps.observe_cell(idx, codes::OCCUPIED);
        } else if self.cells[idx].state == 1 {
            maps.observe_cell(idx, codes::FREE);
        }
    }

    #[inline(never)]
    fn change_state(&mut self, maps: &mut BeliefMaps, idx: usize, new: u8) {
        let old = self.cells[idx].state;
        self.cells[idx].state = new;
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
    pub fn integrate(&mut self, maps: &mut BeliefMaps, beams: &[Beam]) {
        let (w, h) = (maps.width(), maps.height());
        let miss = self.params.miss;
        for b in beams {
            // Every cell a beam passes takes a miss; its end cell a hit when it is a return.
            let at_end = if b.hit { self.params.hit } else { miss };
            let (x1, y1) = maps.cell_of(b.end.0, b.end.1);
            if b.origin == b.end {
                // A return whose free space other beams clear (beam thinning): its one cell.
                if x1 >= 0 && y1 >= 0 && (x1 as usize) < w && (y1 as usize) < h {
                    self.visit(maps, y1 as usize * w + x1 as usize, at_end, b.hit);
                }
                continue;
            }
            let (x0, y0) = maps.cell_of(b.origin.0, b.origin.1);
            match GridWalk::new(x0, y0, x1, y1, w, h) {
                // The cells before the end in a counted walk, then the end.
                Some(walk) => {
                    if let Some(end) = walk.until_end(|idx| self.visit(maps, idx, miss, b.hit)) {
                        self.visit(maps, end, at_end, b.hit);
                    }
                }
                // An end off the grid: the cells up to the grid's edge, each a miss. (A start off
                // the grid walks no cell at all.)
                None => {
                    if let Some(walk) = ExitWalk::new(x0, y0, x1, y1, w, h) {
                        walk.until_exit(|idx| self.visit(maps, idx, miss, b.hit));
                    }
                }
            }
        }
    }

    /// Adds `delta` to a cell's evidence on a beam's way (`hit`: the beam ends in a return),
    /// moving its state across the thresholds; false when the beam stops before this cell.
    #[inline(always)]
    fn visit(&mut self, maps: &mut BeliefMaps, idx: usize, delta: f32, hit: bool) -> bool {
        let p = self.params;
        // A beam without a return says "nothing within range"; where it meets a confirmed
        // obstacle that is contradicted (a dropout reads the same), so it clears nothing from
        // there on.
        let cell = &mut self.cells[idx];
        if !hit && cell.state == 2 {
            return false;
        }
        let l = (cell.logodds + delta).clamp(-p.clamp, p.clamp);
        cell.logodds = l;
        let new = if l > p.occupied_above {
            2
        } else if l < p.free_below {
            1
        } else {
            cell.state
        };
        if new != cell.state {
            self.change_state(maps, idx, new);
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::Grid;

    fn maps() -> BeliefMaps {
        BeliefMaps::new(Grid::filled(50, 10, codes::FREE), 0.2, 0.2, 0.4)
    }

    #[test]
    fn a_beam_that_is_only_its_end_gives_evidence_to_that_cell_alone() {
        let mut m = maps();
        let mut mapper = ScanMapper::new(&m, EvidenceParams::default(), 0.0);
        let at = (6.02, 1.0);
        let one = Beam { origin: at, end: at, hit: true };
        mapper.integrate(&mut m, &[one]);
        let (c, r) = m.cell_of(at.0, at.1);
        assert_eq!(m.current.get(c as usize, r as usize), codes::UNKNOWN, "one return is not yet an obstacle");
        mapper.integrate(&mut m, &[one]);
        assert_eq!(m.current.get(c as usize, r as usize), codes::OCCUPIED);
        let others = (0..m.width() * m.height()).filter(|&i| m.current.data[i] != codes::UNKNOWN).count();
        assert_eq!(others, 1, "only the end cell was written");
        // The same evidence as a walk whose two ends share that cell.
        let mut walked = maps();
        let mut mapper2 = ScanMapper::new(&walked, EvidenceParams::default(), 0.0);
        let same_cell = Beam { origin: (6.05, 1.03), end: at, hit: true };
        mapper2.integrate(&mut walked, &[same_cell, same_cell]);
        assert_eq!(walked.current.data, m.current.data);
        assert_eq!(mapper2.cells, mapper.cells);
        // Off the map: nothing.
        let off = Beam { origin: (-3.0, 1.0), end: (-3.0, 1.0), hit: true };
        mapper.integrate(&mut m, &[off, off]);
        assert_eq!(m.current.data, walked.current.data);
    }

    #[test]
    fn a_beam_that_leaves_the_map_clears_the_cells_up_to_its_edge_and_nothing_else() {
        // 50 × 10 cells of 0.4 m: the map ends at x = 19.8 m.
        let mut m = maps();
        let mut mapper = ScanMapper::new(&m, EvidenceParams::default(), 0.0);
        let out = Beam { origin: (1.0, 2.0), end: (30.02, 2.0), hit: true };
        mapper.integrate(&mut m, &[out, out]);
        let (c0, r) = m.cell_of(1.0, 2.0);
        for c in 0..m.width() {
            let want = if c >= c0 as usize { codes::FREE } else { codes::UNKNOWN };
            assert_eq!(m.current.get(c, r as usize), want, "cell {c}: a return off the map marks no obstacle");
        }
        let written = (0..m.width() * m.height()).filter(|&i| m.current.data[i] != codes::UNKNOWN).count();
        assert_eq!(written, m.width() - c0 as usize, "only the beam's row, from its origin to the edge");
        // A beam from off the map walks nothing.
        let outside = Beam { origin: (-3.0, 2.0), end: (5.0, 3.0), hit: true };
        let before = m.current.data.clone();
        mapper.integrate(&mut m, &[outside, outside]);
        assert_eq!(m.current.data, before);
    }

    #[test]
    fn two_hits_make_an_obstacle_and_dropouts_do_not_clear_it() {
        let mut m = maps();
        let mut mapper = ScanMapper::new(&m, EvidenceParams::default(), 0.0);
        // A wall face at x = 10 m (cell 25): two returns confirm it, the cells before it are free.
        let hit = Beam { origin: (1.0, 2.0), end: (10.02, 2.0), hit: true };
        mapper.integrate(&mut m, &[hit, hit]);
        let (wc, wr) = m.cell_of(10.02, 2.0);
        assert_eq!(m.current.get(wc as usize, wr as usize), codes::OCCUPIED);
        let (fc, fr) = m.cell_of(5.0, 2.0);
        assert_eq!(m.current.get(fc as usize, fr as usize), codes::FREE);
        // Many beams without a return (dropouts read as +inf) along the same line.
        let none = Beam { origin: (1.0, 2.0), end: (19.0, 2.0), hit: false };
        mapper.integrate(&mut m, &vec![none; 50]);
        assert_eq!(m.current.get(wc as usize, wr as usize), codes::OCCUPIED, "a dropout cleared a confirmed wall");
        let (bc, br) = m.cell_of(15.0, 2.0);
        assert_eq!(m.current.get(bc as usize, br as usize), codes::UNKNOWN, "space behind the wall stays unknown");
        // A single spurious return in free space does not make an obstacle.
        let spur = Beam { origin: (1.0, 3.4), end: (4.02, 3.4), hit: true };
        mapper.integrate(&mut m, &[spur]);
        let (sc, sr) = m.cell_of(4.02, 3.4);
        assert_ne!(m.current.get(sc as usize, sr as usize), codes::OCCUPIED);
    }
}
