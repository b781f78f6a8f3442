/// Most cells any grid may have (map files, MovingAI maps, rasterised worlds): 10^8 cells is
/// 100 MB of codes, a 1 km × 1 km site at 10 cm.
pub use crate::limits::MAX_GRID_CELLS;

/// The reference's internal cell codes (orion-reference.md §2).
pub mod codes {
    /// Observed or believed free.
    pub const FREE: u8 = 255;
    /// Obstacle.
    pub const OCCUPIED: u8 = 1;
    /// Not observed (current map only).
    pub const UNKNOWN: u8 = 127;
    /// Prior says free; the cell is occluded and unverified (combined map only).
    pub const FALSE_POSITIVE: u8 = 210;
    /// Prior says obstacle; the cell is occluded and unverified (combined map only).
    pub const FALSE_NEGATIVE: u8 = 90;
}

/// A row-major grid of cell codes. Cell (col = x, row = y); row index grows with world y.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Grid {
    /// Number of columns (x extent).
    pub width: usize,
    /// Number of rows (y extent).
    pub height: usize,
    /// `width * height` codes, row-major: index = row * width + col.
    pub data: Vec<u8>,
}

impl Grid {
    /// A grid filled with one value.
    pub fn filled(width: usize, height: usize, value: u8) -> Self {
        Grid { width, height, data: vec![value; width * height] }
    }

    #[inline]
    pub fn in_bounds(&self, col: i64, row: i64) -> bool {
        col >= 0 && row >= 0 && (col as usize) < self.width && (row as usize) < self.height
    }

    /// The code at (col, row). Panics when out of bounds: callers check with `in_bounds`.
    #[inline]
    pub fn get(&self, col: usize, row: usize) -> u8 {
        self.data[row * self.width + col]
    }

    #[inline]
    pub fn set(&mut self, col: usize, row: usize, value: u8) {
        self.data[row * self.width + col] = value;
    }

    /// How many cells hold `value`.
    pub fn count(&self, value: u8) -> usize {
        self.data.iter().filter(|&&v| v == value).count()
    }
}

/// A grid placed in the world: world = cell · cell_size + origin (origin = world coordinates of
/// cell (0, 0)), in metres.
#[derive(Clone, Debug, PartialEq)]
pub struct MapInfo {
    pub grid: Grid,
    pub origin_x: f64,
    pub origin_y: f64,
    pub cell_size: f64,
}
