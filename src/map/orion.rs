//! ORION PNG map pairs (orion-reference.md §1): 8-bit grey PNGs, 2×2 min-pooled to 0.4 m cells,
//! start/target markers read from the pooled prior before thresholding.

use super::grid::{codes, Grid};
use super::pyfloat::round1;
use crate::error::{InputError, InputResult};
use std::path::{Path, PathBuf};

/// Metres per pooled cell.
pub const ORION_CELL_SIZE: f64 = 0.4;

/// A loaded prior / ground-truth pair with the marker cells of every agent.
#[derive(Clone, Debug)]
pub struct OrionPair {
    pub prior_path: PathBuf,
    pub truth_path: PathBuf,
    /// Thresholded prior map (FREE / OCCUPIED).
    pub prior: Grid,
    /// Thresholded ground truth (FREE / OCCUPIED).
    pub truth: Grid,
    /// World coordinates of cell (0, 0): agent 0's start is world (0, 0).
    pub origin: (f64, f64),
    /// Per agent i: the cells (col, row) of start marker 208+i, in row-major order.
    pub start_markers: Vec<Vec<(i64, i64)>>,
    /// Per agent i: the raw target cell (col, row): the 11th cell of marker 50+i.
    pub target_cells: Vec<(i64, i64)>,
    pub cell_size: f64,
}

impl OrionPair {
    /// How many agents the markers support.
    pub fn n_markers(&self) -> usize {
        self.start_markers.len().min(self.target_cells.len())
    }

    /// File stem of the pair (e.g. `img_7`).
    pub fn name(&self) -> String {
        self.truth_path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
    }
}

/// Reads an 8-bit greyscale PNG: (width, height, row-major pixels).
pub fn read_grey_png(path: &Path) -> InputResult<(usize, usize, Vec<u8>)> {
    let file = std::fs::File::open(path).map_err(|e| InputError::new(path, format!("cannot open: {e}")))?;
    let decoder = png::Decoder::new(std::io::BufReader::new(file));
    let mut reader = decoder.read_info().map_err(|e| InputError::new(path, format!("not a readable PNG: {e}")))?;
    let (color, depth) = reader.output_color_type();
    if color != png::ColorType::Grayscale || depth != png::BitDepth::Eight {
        return Err(InputError::new(
            path,
            format!("expected an 8-bit greyscale PNG, found {color:?} with {depth:?} bits"),
        ));
    }
    let size = reader.output_buffer_size().ok_or_else(|| InputError::new(path, "PNG too large"))?;
    let mut buf = vec![0u8; size];
    let info = reader.next_frame(&mut buf).map_err(|e| InputError::new(path, format!("corrupt PNG data: {e}")))?;
    let (w, h) = (info.width as usize, info.height as usize);
    let stride = info.line_size;
    let mut data = Vec::with_capacity(w * h);
    for r in 0..h {
        data.extend_from_slice(&buf[r * stride..r * stride + w]);
    }
    Ok((w, h, data))
}

/// Writes a grid as an 8-bit greyscale PNG (pixel (row, col) = cell [col, row]).
pub fn write_grey_png(path: &Path, grid: &Grid) -> anyhow::Result<()> {
    let file = std::fs::File::create(path)?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), grid.width as u32, grid.height as u32);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header()?;
    writer.write_image_data(&grid.data)?;
    writer.finish()?;
    Ok(())
}

/// 2×2 min-pooling; odd sizes are padded with 0 at the end, as skimage's block_reduce does.
fn min_pool(w: usize, h: usize, px: &[u8]) -> Grid {
    let (pw, ph) = (w.div_ceil(2), h.div_ceil(2));
    let mut out = Grid::filled(pw, ph, 0);
    for r in 0..ph {
        for c in 0..pw {
            let mut m = u8::MAX;
            for (dr, dc) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                let (rr, cc) = (2 * r + dr, 2 * c + dc);
                let v = if rr < h && cc < w { px[rr * w + cc] } else { 0 };
                m = m.min(v);
            }
            out.set(c, r, m);
        }
    }
    out
}

fn threshold(pooled: &Grid) -> Grid {
    let data = pooled
        .data
        .iter()
        .map(|&v| if v > 150 || (50..=80).contains(&v) { codes::FREE } else { codes::OCCUPIED })
        .collect();
    Grid { width: pooled.width, height: pooled.height, data }
}

/// Cells equal to `value`, row-major (numpy `nonzero` order), as (col, row).
fn cells_with(g: &Grid, value: u8) -> Vec<(i64, i64)> {
    let mut out = Vec::new();
    for r in 0..g.height {
        for c in 0..g.width {
            if g.get(c, r) == value {
                out.push((c as i64, r as i64));
            }
        }
    }
    out
}

/// Loads a prior/ground-truth pair exactly as the reference does. `min_agents` is checked
/// against the markers of the prior (an error names the file and the missing marker).
pub fn load_orion_pair(prior_path: &Path, truth_path: &Path, min_agents: usize) -> InputResult<OrionPair> {
    let (pw, ph, ppx) = read_grey_png(prior_path)?;
    let (tw, th, tpx) = read_grey_png(truth_path)?;
    if (pw, ph) != (tw, th) {
        return Err(InputError::new(
            truth_path,
            format!("size {tw}×{th} differs from the prior {} ({pw}×{ph})", prior_path.display()),
        ));
    }
    let pooled_prior = min_pool(pw, ph, &ppx);
    let pooled_truth = min_pool(tw, th, &tpx);

    let mut start_markers = Vec::new();
    let mut target_cells = Vec::new();
    for i in 0..30u8 {
        let starts = cells_with(&pooled_prior, 208 + i);
        let targets = cells_with(&pooled_prior, 50 + i);
        if starts.len() <= 10 || targets.len() <= 10 {
            break;
        }
        start_markers.push(starts);
        target_cells.push(targets[10]);
    }
    let n = start_markers.len();
    if n == 0 {
        return Err(InputError::new(
            prior_path,
            "no agent markers: expected a start square of value 208 and a target square of value 50",
        ));
    }
    if min_agents > n {
        return Err(InputError::new(
            prior_path,
            format!(
                "markers for {n} agents only (start values 208..{}, target values 50..{}), {min_agents} requested",
                207 + n,
                49 + n
            ),
        ));
    }
    let start0 = start_markers[0][10];
    let origin = (-round1(start0.0 as f64 * ORION_CELL_SIZE), -round1(start0.1 as f64 * ORION_CELL_SIZE));
    Ok(OrionPair {
        prior_path: prior_path.to_path_buf(),
        truth_path: truth_path.to_path_buf(),
        prior: threshold(&pooled_prior),
        truth: threshold(&pooled_truth),
        origin,
        start_markers,
        target_cells,
        cell_size: ORION_CELL_SIZE,
    })
}
