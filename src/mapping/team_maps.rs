use crate::map::{codes, round1, round_half_even, Grid, RayWalk};

/// Sensor range of the reference (metres).
pub const SENSOR_RANGE_M: f64 = 20.0;

/// (cos, sin) of the reference's 720 ray angles: 0 rad upward in steps of 0.5°, accumulated by
/// repeated addition exactly as the reference does, while the angle is below 2π.
fn ray_directions() -> &'static [(f64, f64)] {
    static DIRS: std::sync::OnceLock<Vec<(f64, f64)>> = std::sync::OnceLock::new();
    DIRS.get_or_init(|| {
        let inc = 0.5 / 180.0 * std::f64::consts::PI;
        let mut angle = 0.0f64;
        let mut v = Vec::with_capacity(720);
        while angle < 2.0 * std::f64::consts::PI {
            v.push((angle.cos(), angle.sin()));
            angle += inc;
        }
        v
    })
}

/// The fan of the reference rays of `range_cells` for a pass from `cell`, where it walks the
/// same rays as [`RayWalk`]s from there would.
fn fan_at(range_cells: i64, cell: (i64, i64)) -> Option<&'static crate::map::RayFan> {
    let fan = crate::map::ray_fan("reference-720", ray_directions(), range_cells)?;
    fan.valid_at(ray_directions(), range_cells, cell.0, cell.1).then_some(fan)
}

/// The team's belief ("perfect communication"): the prior, the current and combined maps, the
/// belief mask, their geometry, and the bookkeeping of which cells changed since the graphs last
/// looked (the reference's "increase mask"). Holds no ground truth: this is what planners
/// ([`crate::planner::TeamView`]) and the observation builder ([`crate::observe::ObsInput`])
/// read, so they cannot name the truth at all. [`TeamMaps`] adds the truth behind a privileged
/// accessor and dereferences to this.
#[derive(Clone, Debug)]
pub struct BeliefMaps {
    /// The prior map (FREE / OCCUPIED).
    pub prior: Grid,
    /// Observed cells only (FREE / OCCUPIED / UNKNOWN).
    pub current: Grid,
    /// The combined map ("robot belief"): prior overwritten by observations plus shadow marks.
    pub combined: Grid,
    /// The persistent belief mask (127 untouched, 255 seen, 1 shadow).
    pub mask: Grid,
    pub origin_x: f64,
    pub origin_y: f64,
    pub cell_size: f64,
    /// Cells of `current` whose value changed since `take_changed`.
    changed: Vec<u32>,
    changed_flag: Vec<bool>,
    changes: u64,
}

impl BeliefMaps {
    /// The belief before any observation: combined = prior, current and mask all unknown.
    pub fn new(prior: Grid, origin_x: f64, origin_y: f64, cell_size: f64) -> Self {
        let (w, h) = (prior.width, prior.height);
        BeliefMaps {
            combined: prior.clone(),
            prior,
            current: Grid::filled(w, h, codes::UNKNOWN),
            mask: Grid::filled(w, h, codes::UNKNOWN),
            origin_x,
            origin_y,
            cell_size,
            changed: Vec::new(),
            changed_flag: vec![false; w * h],
            changes: 0,
        }
    }

    pub fn width(&self) -> usize {
        self.current.width
    }
    pub fn height(&self) -> usize {
        self.current.height
    }

    /// World → cell (round half to even, as the reference).
    #[inline]
    pub fn cell_of(&self, x: f64, y: f64) -> (i64, i64) {
        (
            round_half_even((x - self.origin_x) / self.cell_size) as i64,
            round_half_even((y - self.origin_y) / self.cell_size) as i64,
        )
    }

    /// Cell → world, rounded to 0.1 m.
    #[inline]
    pub fn coords_of(&self, col: i64, row: i64) -> (f64, f64) {
        (round1(col as f64 * self.cell_size + self.origin_x), round1(row as f64 * self.cell_size + self.origin_y))
    }

    /// Writes one observed value into the current map, recording the change.
    #[inline]
    pub fn observe_cell(&mut self, idx: usize, value: u8) {
        if self.current.data[idx] != value {
            self.current.data[idx] = value;
            self.changes += 1;
            if !self.changed_flag[idx] {
                self.changed_flag[idx] = true;
                self.changed.push(idx as u32);
            }
        }
    }

    /// Belief-mask rays from `cell` over the current map (§3.3).
    fn mask_rays(&mut self, cell: (i64, i64), range_cells: i64) {
        let (w, h) = (self.width(), self.height());
        if let Some(fan) = fan_at(range_cells, cell) {
            // The walks below over the fan's tree: a ray stops where unknown follows free,
            // and writes every cell it goes on past. `kinds[d]`: the cell kind at depth d on
            // the current root path.
            let mut kinds: Vec<u8> = vec![0; range_cells.max(0) as usize * 2 + 2];
            fan.pass(cell, w, h, |i, idx| {
                let k = self.current.data[idx];
                let d = fan.depth[i] as usize;
                if d > 0 && kinds[d - 1] == codes::FREE && k == codes::UNKNOWN {
                    return false;
                }
                if fan.through[i] {
                    self.mask.data[idx] = if k == codes::UNKNOWN { 1 } else { 255 };
                }
                kinds[d] = k;
                true
            });
            return;
        }
        self.mask_rays_walks(cell, range_cells);
    }

    /// [`Self::mask_rays`] ray by ray.
    fn mask_rays_walks(&mut self, cell: (i64, i64), range_cells: i64) {
        let (w, h) = (self.width(), self.height());
        let (x0, y0) = cell;
        for &(c, s) in ray_directions() {
            let x1 = round_half_even(x0 as f64 + c * range_cells as f64) as i64;
            let y1 = round_half_even(y0 as f64 + s * range_cells as f64) as i64;
            let mut old: Option<u8> = None;
            for (x, y, end) in RayWalk::new(x0, y0, x1, y1, w, h) {
                let idx = y as usize * w + x as usize;
                let k = self.current.data[idx];
                if old == Some(codes::FREE) && k == codes::UNKNOWN {
                    break;
                }
                if end {
                    break;
                }
                if k == codes::OCCUPIED {
                    self.mask.data[idx] = 255;
                } else if k == codes::UNKNOWN {
                    self.mask.data[idx] = 1;
                } else {
                    self.mask.data[idx] = 255;
                }
                old = Some(k);
            }
        }
    }

    /// Rebuilds the combined map after a step: belief-mask rays from every agent cell, then
    /// observed cells overwrite the prior and unobserved shadow cells become FN (prior
    /// obstacle) or FP (prior free).
    pub fn update_combined(&mut self, agent_cells: &[(i64, i64)], range_cells: i64) {
        for &c in agent_cells {
            self.mask_rays(c, range_cells);
        }
        let (current, mask) = (&self.current.data, &self.mask.data);
        // One select per cell, no branches: the compiler vectorises the pass.
        for ((b, &cur), &m) in self.combined.data.iter_mut().zip(current).zip(mask) {
            let shadow = if *b == codes::OCCUPIED || *b == codes::FALSE_NEGATIVE {
                codes::FALSE_NEGATIVE
            } else {
                codes::FALSE_POSITIVE
            };
            let unobserved = if m == 1 { shadow } else { *b };
            *b = if cur != codes::UNKNOWN { cur } else { unobserved };
        }
    }

    /// Copies the given cells of `current` that are known into `combined` (the lean refresh of
    /// physics mode: no belief-mask shadows, so no FN/FP marks are made). Returns the cells
    /// whose `combined` value changed, in the given order: a cell observed as the prior had
    /// it (most of a known building) changes nothing that reads `combined`.
    pub fn absorb_cells(&mut self, cells: &[u32]) -> Vec<u32> {
        let mut changed = Vec::new();
        for &i in cells {
            let cur = self.current.data[i as usize];
            if cur != codes::UNKNOWN && self.combined.data[i as usize] != cur {
                self.combined.data[i as usize] = cur;
                changed.push(i);
            }
        }
        changed
    }

    /// How many cell changes the current map has seen (monotonic; tells recorders when the
    /// maps changed).
    pub fn change_count(&self) -> u64 {
        self.changes
    }

    /// The cells of `current` that changed since the last call (the increase mask).
    pub fn take_changed(&mut self) -> Vec<u32> {
        for &i in &self.changed {
            self.changed_flag[i as usize] = false;
        }
        std::mem::take(&mut self.changed)
    }
}

/// The maps one team shares: the belief ([`BeliefMaps`], reached through `Deref`, so
/// `maps.current`, `maps.cell_of(..)` etc. read the belief) plus the ground truth, which is
/// private. Only privileged code reads the truth, through [`TeamMaps::privileged_truth`] or the
/// methods here that use it (the graph-mode sensor and the explored-rate metrics).
///
/// ```
/// use orion_sim::map::{codes, Grid};
/// use orion_sim::mapping::{BeliefMaps, TeamMaps};
///
/// let truth = Grid::filled(4, 3, codes::FREE);
/// let maps = TeamMaps::new(truth.clone(), truth, 0.2, 0.2, 0.4);
/// assert_eq!(maps.privileged_truth().count(codes::FREE), 12);
/// // Belief-only code takes `&BeliefMaps`; a `&TeamMaps` coerces to it.
/// fn unknown_cells(belief: &BeliefMaps) -> usize {
///     belief.current.count(codes::UNKNOWN)
/// }
/// assert_eq!(unknown_cells(&maps), 12);
/// ```
#[derive(Clone, Debug)]
pub struct TeamMaps {
    belief: BeliefMaps,
    /// Ground truth (FREE / OCCUPIED); see [`TeamMaps::privileged_truth`].
    truth: Grid,
    truth_free: usize,
}

impl std::ops::Deref for TeamMaps {
    type Target = BeliefMaps;
    fn deref(&self) -> &BeliefMaps {
        &self.belief
    }
}

impl std::ops::DerefMut for TeamMaps {
    fn deref_mut(&mut self) -> &mut BeliefMaps {
        &mut self.belief
    }
}

impl TeamMaps {
    /// Panics if the truth and the prior differ in size.
    pub fn new(truth: Grid, prior: Grid, origin_x: f64, origin_y: f64, cell_size: f64) -> Self {
        assert_eq!((truth.width, truth.height), (prior.width, prior.height), "truth and prior sizes differ");
        let truth_free = truth.count(codes::FREE);
        TeamMaps { belief: BeliefMaps::new(prior, origin_x, origin_y, cell_size), truth, truth_free }
    }

    /// The team's belief, the only part planners and observations may read.
    pub fn belief(&self) -> &BeliefMaps {
        &self.belief
    }

    /// **Privileged**: the ground truth (FREE / OCCUPIED). Its readers are the graph-mode
    /// sensor ([`Self::sense_reference`]), the metrics ([`Self::explored_rate`],
    /// [`Self::observed_free_fraction`], the `observe` CLI's free-cell count), the ground-truth
    /// graph [`crate::graph::GtGraph`] (the reference's scripted moves, start and target
    /// placement, metrics) and, through it, the training code. Never planners or the observation
    /// builder: they get a [`BeliefMaps`], which has no truth.
    pub fn privileged_truth(&self) -> &Grid {
        &self.truth
    }

    /// The reference sensor at `cell`: 720 rays of `range_cells`, each writing free cells and
    /// the first obstacle from the ground truth, never the exact end cell (§3.2).
    pub fn sense_reference(&mut self, cell: (i64, i64), range_cells: i64) {
        let (w, h) = (self.width(), self.height());
        if let Some(fan) = fan_at(range_cells, cell) {
            // The same cells as the walks below, each tree node once: a cell is observed when
            // some ray goes on past it, and nothing beyond the first obstacle is walked.
            fan.pass(cell, w, h, |i, idx| {
                let k = self.truth.data[idx];
                if fan.through[i] {
                    self.belief.observe_cell(idx, k);
                }
                k != codes::OCCUPIED
            });
            return;
        }
        self.sense_reference_walks(cell, range_cells);
    }

    /// [`Self::sense_reference`] ray by ray.
    fn sense_reference_walks(&mut self, cell: (i64, i64), range_cells: i64) {
        let (w, h) = (self.width(), self.height());
        let (x0, y0) = cell;
        for &(c, s) in ray_directions() {
            let x1 = round_half_even(x0 as f64 + c * range_cells as f64) as i64;
            let y1 = round_half_even(y0 as f64 + s * range_cells as f64) as i64;
            let mut hits = 0;
            for (x, y, end) in RayWalk::new(x0, y0, x1, y1, w, h) {
                let idx = y as usize * w + x as usize;
                let k = self.truth.data[idx];
                if k == codes::OCCUPIED {
                    hits += 1;
                    if hits >= 2 {
                        break;
                    }
                } else if hits > 0 {
                    break;
                }
                if end {
                    break;
                }
                self.belief.observe_cell(idx, k);
            }
        }
    }

    /// (#cells FREE in both the current map and the ground truth) / (#ground-truth cells FREE):
    /// the share of the free space that has been seen free, at most 1. (`explored_rate` counts
    /// every current FREE cell, as the reference does; a LiDAR also frees cells that the
    /// rasterised truth marks occupied because a shelf covers part of them.)
    pub fn observed_free_fraction(&self) -> f64 {
        if self.truth_free == 0 {
            return 0.0;
        }
        let both = self
            .current
            .data
            .iter()
            .zip(&self.truth.data)
            .filter(|&(&c, &t)| c == codes::FREE && t == codes::FREE)
            .count();
        both as f64 / self.truth_free as f64
    }

    /// (#current-map cells FREE) / (#ground-truth cells FREE).
    pub fn explored_rate(&self) -> f64 {
        if self.truth_free == 0 {
            return 0.0;
        }
        self.current.count(codes::FREE) as f64 / self.truth_free as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::Grid;

    /// Random shelves: rectangles of OCCUPIED on FREE.
    fn shelves(w: usize, h: usize, rng: &mut impl rand::Rng) -> Grid {
        use rand::RngExt;
        let mut g = Grid::filled(w, h, codes::FREE);
        for _ in 0..(w * h / 400) {
            let (x, y) = (rng.random_range(0..w), rng.random_range(0..h));
            let (sw, sh) = (rng.random_range(1..12), rng.random_range(1..4));
            for yy in y..(y + sh).min(h) {
                for xx in x..(x + sw).min(w) {
                    g.set(xx, yy, codes::OCCUPIED);
                }
            }
        }
        g
    }

    #[test]
    fn fan_passes_touch_exactly_the_cells_of_the_ray_walks() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for (w, h, range) in [(160usize, 120usize, 50i64), (90, 200, 17), (60, 60, 100)] {
            let truth = shelves(w, h, &mut rng);
            let prior = shelves(w, h, &mut rng);
            let mut fan = TeamMaps::new(truth.clone(), prior.clone(), 0.0, 0.0, 0.4);
            let mut walks = TeamMaps::new(truth, prior, 0.0, 0.0, 0.4);
            for step in 0..40 {
                // Anywhere, borders included (rays leave the map there).
                let cell = (rng.random_range(0..w as i64), rng.random_range(0..h as i64));
                fan.sense_reference(cell, range);
                walks.sense_reference_walks(cell, range);
                assert_eq!(fan.current.data, walks.current.data, "{w}x{h} range {range} step {step}");
                assert_eq!(fan.change_count(), walks.change_count());
                let (mut a, mut b) = (fan.belief.take_changed(), walks.belief.take_changed());
                a.sort_unstable();
                b.sort_unstable();
                assert_eq!(a, b);
                fan.belief.mask_rays(cell, range);
                walks.belief.mask_rays_walks(cell, range);
                assert_eq!(fan.mask.data, walks.mask.data, "mask {w}x{h} range {range} step {step}");
            }
            assert!(fan.current.count(codes::FREE) > w * h / 4, "the rays saw too little");
        }
    }

    #[test]
    fn observed_free_fraction_counts_only_truly_free_cells() {
        // 10 × 1 cells: the truth has 8 free, 2 occupied (cells 8, 9).
        let mut truth = Grid::filled(10, 1, codes::FREE);
        truth.set(8, 0, codes::OCCUPIED);
        truth.set(9, 0, codes::OCCUPIED);
        let mut m = TeamMaps::new(truth.clone(), truth, 0.2, 0.2, 0.4);
        // Seen free: 4 truly free cells and one the truth calls occupied.
        for i in [0, 1, 2, 3, 8] {
            m.observe_cell(i, codes::FREE);
        }
        assert!((m.observed_free_fraction() - 4.0 / 8.0).abs() < 1e-12);
        assert!((m.explored_rate() - 5.0 / 8.0).abs() < 1e-12, "the reference's rate counts all five");
    }
}
