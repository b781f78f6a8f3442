//! Seeded prior-map generator: the prior is the truth with some shelves moved, added, removed.

use super::{Bounds, Rect};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// How the prior map differs from the truth. All counts are upper bounds: a move or an addition
/// that finds no collision-free spot after [`Perturbation::MAX_TRIES`] draws is skipped and
/// reported in [`PerturbationReport`].
#[derive(Clone, Debug, PartialEq)]
pub struct Perturbation {
    pub seed: u64,
    /// Shelves whose prior position is shifted.
    pub moved: usize,
    /// Shelves the prior believes exist but the truth lacks.
    pub added: usize,
    /// Real shelves missing from the prior.
    pub removed: usize,
    /// Largest shift of a moved shelf along x and along y (m).
    pub max_shift: f64,
    /// Minimum gap kept between a moved or added shelf and any other (m).
    pub min_gap: f64,
}

/// What [`perturb`] actually did (indices refer to the truth shelf list).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct PerturbationReport {
    pub moved: Vec<usize>,
    pub removed: Vec<usize>,
    pub added: usize,
}

impl Perturbation {
    pub const MAX_TRIES: usize = 200;
}

/// Derives a prior shelf list from the truth. Deterministic in `p.seed`: the draws come from a
/// ChaCha8 stream seeded with it and nothing else. Moved and added shelves stay inside the
/// bounds, keep `min_gap` from every other shelf and stay out of `keep_clear` (start areas).
pub fn perturb(
    truth: &[Rect],
    bounds: &Bounds,
    keep_clear: &[Rect],
    p: &Perturbation,
) -> (Vec<Rect>, PerturbationReport) {
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
    let n = truth.len();
    let mut order: Vec<usize> = (0..n).collect();
    // Fisher–Yates: the first `removed` are removed, the next `moved` are moved.
    for i in (1..n).rev() {
        let j = rng.random_range(0..=i);
        order.swap(i, j);
    }
    let n_removed = p.removed.min(n);
    let n_moved = p.moved.min(n - n_removed);
    let mut removed: Vec<usize> = order[..n_removed].to_vec();
    removed.sort_unstable();
    let to_move: Vec<usize> = order[n_removed..n_removed + n_moved].to_vec();

    let mut prior: Vec<Option<Rect>> = truth.iter().map(|r| Some(*r)).collect();
    for &i in &removed {
        prior[i] = None;
    }
    let fits = |cand: &Rect, prior: &[Option<Rect>], skip: Option<usize>, extra: &[Rect]| {
        let (x0, y0, x1, y1) = cand.aabb();
        if x0 < bounds.min_x || y0 < bounds.min_y || x1 > bounds.max_x || y1 > bounds.max_y {
            return false;
        }
        let grown = cand.inflated(p.min_gap);
        let others = prior.iter().enumerate().filter(|(k, _)| Some(*k) != skip).filter_map(|(_, r)| r.as_ref());
        !others.chain(extra.iter()).chain(keep_clear.iter()).any(|o| grown.overlaps(o, 0.0))
    };
    let mut report = PerturbationReport { removed, ..Default::default() };
    let mut moved = Vec::new();
    for &i in &to_move {
        let base = truth[i];
        for _ in 0..Perturbation::MAX_TRIES {
            let dx = rng.random_range(-p.max_shift..=p.max_shift);
            let dy = rng.random_range(-p.max_shift..=p.max_shift);
            if dx.hypot(dy) < 0.25 * p.max_shift {
                continue; // too small to be a real discrepancy at map resolution
            }
            let cand = Rect { cx: base.cx + dx, cy: base.cy + dy, ..base };
            if fits(&cand, &prior, Some(i), &[]) {
                prior[i] = Some(cand);
                moved.push(i);
                break;
            }
        }
    }
    moved.sort_unstable();
    report.moved = moved;
    let mut added = Vec::new();
    if n > 0 {
        for _ in 0..p.added {
            for _ in 0..Perturbation::MAX_TRIES {
                let template = truth[rng.random_range(0..n)];
                let cx = rng.random_range(bounds.min_x..=bounds.max_x);
                let cy = rng.random_range(bounds.min_y..=bounds.max_y);
                let cand = Rect { cx, cy, ..template };
                if fits(&cand, &prior, None, &added) {
                    added.push(cand);
                    break;
                }
            }
        }
    }
    report.added = added.len();
    let mut out: Vec<Rect> = prior.into_iter().flatten().collect();
    out.extend(added);
    (out, report)
}
