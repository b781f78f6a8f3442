//! The static description of a warehouse: what is really there and what the prior map believes.

use super::{merge_occupied, rasterize, PerturbationReport, Pose2, Rect};
use crate::map::{codes, MapInfo};

/// The rectangular floor area, in metres (world frame `map`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Bounds {
    pub min_x: f64,
    pub min_y: f64,
    pub max_x: f64,
    pub max_y: f64,
}

impl Bounds {
    pub fn width(&self) -> f64 {
        self.max_x - self.min_x
    }
    pub fn height(&self) -> f64 {
        self.max_y - self.min_y
    }
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.min_x && x <= self.max_x && y >= self.min_y && y <= self.max_y
    }
}

/// A named area where robots start (axis-aligned). Scenarios place robots inside these.
#[derive(Clone, Debug, PartialEq)]
pub struct StartArea {
    pub name: String,
    pub rect: Rect,
}

/// A warehouse: bounds, the ground-truth obstacles and the prior map's obstacles.
///
/// This is static model data (MuJoCo's `mjModel` role): physics, sensing and mapping read it
/// and never change it. The truth is what colliders are built from; the prior is only ever
/// rasterised into the prior map handed to the planner.
#[derive(Clone, Debug, PartialEq)]
pub struct World {
    pub name: String,
    pub bounds: Bounds,
    /// Whether the bounds are closed by walls (colliders just outside the bounds).
    pub walls: bool,
    /// Shelves that are really there.
    pub shelves: Vec<Rect>,
    /// Free-standing obstacles that are really there (pallets, carts). Not in the prior unless
    /// the world file lists them there.
    pub obstacles: Vec<Rect>,
    /// What the prior map believes is there.
    pub prior: Vec<Rect>,
    pub start_areas: Vec<StartArea>,
    /// What the seeded perturbation did when the prior was derived from the truth.
    pub prior_changes: Option<PerturbationReport>,
    /// What the loader wants the user to know (e.g. an SDF model that is not static).
    pub notes: Vec<String>,
}

/// Thickness of boundary walls, in metres.
pub const WALL_THICKNESS: f64 = 0.2;

impl World {
    /// Every ground-truth obstacle: shelves then free-standing obstacles.
    pub fn truth(&self) -> impl Iterator<Item = &Rect> {
        self.shelves.iter().chain(self.obstacles.iter())
    }

    /// The boundary walls as rectangles lying just outside the bounds (empty when `walls` is
    /// false), so they never cover a cell inside the bounds.
    pub fn wall_rects(&self) -> Vec<Rect> {
        if !self.walls {
            return Vec::new();
        }
        let b = &self.bounds;
        let t = WALL_THICKNESS;
        vec![
            Rect::from_min_max(b.min_x - t, b.min_y - t, b.max_x + t, b.min_y),
            Rect::from_min_max(b.min_x - t, b.max_y, b.max_x + t, b.max_y + t),
            Rect::from_min_max(b.min_x - t, b.min_y, b.min_x, b.max_y),
            Rect::from_min_max(b.max_x, b.min_y, b.max_x + t, b.max_y),
        ]
    }

    /// The ground-truth occupancy grid at `cell_size` (shelves and obstacles).
    pub fn truth_map(&self, cell_size: f64) -> MapInfo {
        rasterize(self.truth(), &self.bounds, cell_size)
    }

    /// The prior occupancy grid at `cell_size`.
    pub fn prior_map(&self, cell_size: f64) -> MapInfo {
        rasterize(self.prior.iter(), &self.bounds, cell_size)
    }

    /// Whether a disc of `radius` at (x, y) is inside the bounds and clear of every
    /// ground-truth obstacle.
    pub fn is_clear(&self, x: f64, y: f64, radius: f64) -> bool {
        let b = &self.bounds;
        if x - radius < b.min_x || x + radius > b.max_x || y - radius < b.min_y || y + radius > b.max_y {
            return false;
        }
        self.truth().all(|r| {
            // A rectangle whose centre lies farther along an axis than the radius plus
            // (size_x + size_y) / 2 (at least its half-diagonal) is clear of the disc without
            // its exact distance; the 1 µm margin keeps the verdict the exact distance's.
            let reach = radius + 0.5 * (r.size_x.abs() + r.size_y.abs()) + 1e-6;
            (x - r.cx).abs() > reach || (y - r.cy).abs() > reach || r.distance_to_point(x, y) > radius
        })
    }

    /// Whether a robot footprint at `pose` lies inside the bounds and clear of every
    /// ground-truth obstacle: the exact oriented rectangle, or the circle.
    pub fn footprint_clear(&self, fp: &crate::robot::Footprint, pose: &Pose2) -> bool {
        match *fp {
            crate::robot::Footprint::Circle { offset, radius } => {
                let c = pose.compose(&offset);
                self.is_clear(c.x, c.y, radius)
            }
            crate::robot::Footprint::Rect { offset, size_x, size_y } => {
                let c = pose.compose(&offset);
                let r = Rect::new(c.x, c.y, c.yaw, size_x, size_y);
                let b = &self.bounds;
                r.corners().iter().all(|&(x, y)| x >= b.min_x && x <= b.max_x && y >= b.min_y && y <= b.max_y)
                    && !self.truth().any(|o| o.overlaps(&r, 0.0))
            }
        }
    }

    /// Builds a world from a ground-truth grid and a prior grid (ORION PNG pairs, map_server
    /// maps). Occupied cells ([`codes::OCCUPIED`]) become axis-aligned rectangles merged greedily
    /// (see [`merge_occupied`]); every other code is floor. The bounds are the truth grid's
    /// extent; there are no extra walls (such maps carry their own border).
    pub fn from_grids(truth: &MapInfo, prior: &MapInfo) -> World {
        let bounds = Bounds {
            min_x: truth.origin_x,
            min_y: truth.origin_y,
            max_x: truth.origin_x + truth.grid.width as f64 * truth.cell_size,
            max_y: truth.origin_y + truth.grid.height as f64 * truth.cell_size,
        };
        World {
            name: "grid".into(),
            bounds,
            walls: false,
            shelves: merge_occupied(truth, codes::OCCUPIED),
            obstacles: Vec::new(),
            prior: merge_occupied(prior, codes::OCCUPIED),
            start_areas: Vec::new(),
            prior_changes: None,
            notes: Vec::new(),
        }
    }
}
