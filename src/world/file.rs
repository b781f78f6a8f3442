//! The TOML world format (see `worlds/*.toml`) and its validation.
//!
//! ```toml
//! name = "warehouse"
//! walls = true                       # close the bounds with walls (default true)
//! [bounds]
//! min = [0.0, 0.0]                   # m
//! max = [70.0, 60.0]
//! [[shelves]]                        # one shelf: centre, size along its own x/y, yaw (rad)
//! center = [10.0, 5.0]
//! size = [1.8, 2.0]
//! yaw = 0.0                          # optional, default 0
//! [[shelf_rows]]                     # `count` equal shelves, centres `origin + k·step`
//! origin = [5.0, 10.0]
//! step = [2.0, 0.0]
//! count = 12
//! size = [1.8, 2.0]
//! [[obstacles]]                      # free-standing obstacles: like shelves, not in the prior
//! center = [30.0, 30.0]
//! size = [1.2, 1.0]
//! [[start_areas]]
//! name = "dock_a"
//! min = [1.0, 1.0]
//! max = [6.0, 6.0]
//! [prior]                            # omitted: the prior equals the truth
//! mode = "derive"                    # "derive" (seeded perturbation) or "list"
//! seed = 7
//! moved = 4
//! added = 3
//! removed = 5
//! max_shift = 2.0                    # m, default 2.0
//! min_gap = 0.6                      # m, default 0.6
//! # mode = "list" takes [[prior.shelves]] / [[prior.shelf_rows]] / [[prior.obstacles]]
//! ```
//!
//! A world can instead come from occupancy grids (no `bounds`, shelves, obstacles, start areas
//! or `[prior]` then): occupied cells are merged into rectangles, one collider each.
//!
//! ```toml
//! name = "orion_test_img_0"
//! [grid]
//! format = "orion"                   # an ORION PNG pair ("orion") or ROS map_server YAMLs
//! truth = "orion/maps_GT_test_new_3/img_0.png"      # relative to this file
//! prior = "orion/maps_priori_test_new_3/img_0.png"  # map_server: optional, default the truth
//! ```
//! A world can also come from Gazebo SDF worlds (no `bounds`, shelves, obstacles, start
//! areas or `[prior]` then either): every collision's part inside the height band is
//! rasterised (see [`super::sdf`]) and the occupied cells become rectangles, as for `[grid]`.
//!
//! ```toml
//! name = "aws_small_warehouse"
//! [gazebo]
//! truth = "gazebo/no_roof_small_warehouse.world"  # relative to this file
//! prior = "gazebo/small_warehouse_before.world"   # optional, default the truth
//! model_path = ["gazebo/models"]                  # then GZ_SIM_RESOURCE_PATH, GAZEBO_MODEL_PATH
//! height_band = [0.05, 2.0]                       # m, default [0.05, 2.0]
//! resolution = 0.05                               # m, default 0.05
//! ```
//!
//! An ORION pair keeps the reference's frame (agent 0's start marker at (0, 0), cell centres
//! on multiples of 0.4 m), so the 4 m node lattice lies where graph mode puts it.

use super::{perturb, Bounds, Perturbation, Rect, StartArea, World};
use crate::error::{InputError, InputResult};
use crate::map::MapInfo;
use serde::Deserialize;
use std::path::Path;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WorldFile {
    name: Option<String>,
    walls: Option<bool>,
    bounds: Option<BoundsFile>,
    grid: Option<GridFile>,
    gazebo: Option<GazeboFile>,
    #[serde(default)]
    shelves: Vec<RectFile>,
    #[serde(default)]
    shelf_rows: Vec<RowFile>,
    #[serde(default)]
    obstacles: Vec<RectFile>,
    #[serde(default)]
    start_areas: Vec<AreaFile>,
    prior: Option<PriorFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GridFile {
    format: String,
    truth: String,
    prior: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GazeboFile {
    truth: String,
    prior: Option<String>,
    #[serde(default)]
    model_path: Vec<String>,
    height_band: Option<[f64; 2]>,
    resolution: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BoundsFile {
    min: [f64; 2],
    max: [f64; 2],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RectFile {
    center: [f64; 2],
    size: [f64; 2],
    #[serde(default)]
    yaw: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RowFile {
    origin: [f64; 2],
    step: [f64; 2],
    count: usize,
    size: [f64; 2],
    #[serde(default)]
    yaw: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AreaFile {
    name: String,
    min: [f64; 2],
    max: [f64; 2],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PriorFile {
    mode: String,
    seed: Option<u64>,
    moved: Option<usize>,
    added: Option<usize>,
    removed: Option<usize>,
    max_shift: Option<f64>,
    min_gap: Option<f64>,
    #[serde(default)]
    shelves: Vec<RectFile>,
    #[serde(default)]
    shelf_rows: Vec<RowFile>,
    #[serde(default)]
    obstacles: Vec<RectFile>,
}

/// Most shelves a derived prior may add.
pub use crate::limits::MAX_PRIOR_ADDED;
/// Most shelves (and obstacles) one world may hold.
pub use crate::limits::MAX_SHELVES;

/// Turns a TOML parse error into one line naming the file, the line and the offending text.
pub(crate) fn toml_error(path: &Path, text: &str, err: &toml::de::Error) -> InputError {
    let msg = err.message().trim().replace('\n', " ");
    match err.span() {
        Some(span) => {
            let line_no = text[..span.start.min(text.len())].matches('\n').count() + 1;
            let line = text.lines().nth(line_no - 1).unwrap_or("").trim();
            InputError::new(path, format!("line {line_no} (`{line}`): {msg}"))
        }
        None => InputError::new(path, msg),
    }
}

/// Reads and validates a world file. Errors name the file and the field, e.g.
/// `worlds/x.toml: shelves[2].size: must be positive`.
pub fn load_world(path: &Path) -> InputResult<World> {
    let text =
        std::fs::read_to_string(path).map_err(|e| InputError::new(path, format!("cannot read world file: {e}")))?;
    parse_world(path, &text)
}

impl World {
    /// Parses a world from TOML text; `path` is used in error messages only.
    pub fn from_toml(path: &Path, text: &str) -> InputResult<World> {
        parse_world(path, text)
    }
}

fn rect_of(path: &Path, field: &str, r: &RectFile) -> InputResult<Rect> {
    check_finite(path, &format!("{field}.center"), &r.center)?;
    check_size(path, &format!("{field}.size"), &r.size)?;
    if !r.yaw.is_finite() {
        return Err(InputError::new(path, format!("{field}.yaw: must be a finite number (radians)")));
    }
    Ok(Rect::new(r.center[0], r.center[1], r.yaw, r.size[0], r.size[1]))
}

fn check_finite(path: &Path, field: &str, v: &[f64]) -> InputResult<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(InputError::new(path, format!("{field}: must be finite numbers")))
    }
}

fn check_size(path: &Path, field: &str, v: &[f64; 2]) -> InputResult<()> {
    if v.iter().all(|x| x.is_finite() && *x > 0.0) {
        Ok(())
    } else {
        Err(InputError::new(path, format!("{field}: must be positive (metres), got {v:?}")))
    }
}

fn expand(
    path: &Path,
    prefix: &str,
    singles: &[RectFile],
    rows: &[RowFile],
    bounds: &Bounds,
) -> InputResult<Vec<Rect>> {
    let mut out = Vec::new();
    for (i, r) in singles.iter().enumerate() {
        let field = format!("{prefix}shelves[{i}]");
        let rect = rect_of(path, &field, r)?;
        check_inside(path, &field, &rect, bounds)?;
        out.push(rect);
    }
    for (i, row) in rows.iter().enumerate() {
        let field = format!("{prefix}shelf_rows[{i}]");
        check_finite(path, &format!("{field}.origin"), &row.origin)?;
        check_finite(path, &format!("{field}.step"), &row.step)?;
        check_size(path, &format!("{field}.size"), &row.size)?;
        if row.count == 0 {
            return Err(InputError::new(path, format!("{field}.count: must be at least 1")));
        }
        if row.count > MAX_SHELVES || out.len() + row.count > MAX_SHELVES {
            return Err(InputError::new(
                path,
                format!("{field}.count: {} shelves would exceed the limit of {MAX_SHELVES} per world", row.count),
            ));
        }
        for k in 0..row.count {
            let rect = Rect::new(
                row.origin[0] + k as f64 * row.step[0],
                row.origin[1] + k as f64 * row.step[1],
                row.yaw,
                row.size[0],
                row.size[1],
            );
            check_inside(path, &format!("{field} (shelf {k})"), &rect, bounds)?;
            out.push(rect);
        }
    }
    Ok(out)
}

fn check_inside(path: &Path, field: &str, rect: &Rect, b: &Bounds) -> InputResult<()> {
    let (x0, y0, x1, y1) = rect.aabb();
    let tol = 1e-9;
    if x0 < b.min_x - tol || y0 < b.min_y - tol || x1 > b.max_x + tol || y1 > b.max_y + tol {
        // Millimetres, or the exponent form for absurd values (1e300 is not 301 digits).
        let f = |v: f64| if v.abs() < 1e7 { format!("{v:.3}") } else { crate::error::num(v) };
        return Err(InputError::new(
            path,
            format!("{field}: extends outside the bounds (its box is [{}, {}]–[{}, {}])", f(x0), f(y0), f(x1), f(y1)),
        ));
    }
    Ok(())
}

fn world_name(path: &Path, name: &Option<String>) -> String {
    name.clone().unwrap_or_else(|| path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default())
}

/// Which of the hand-drawn world's fields `f` sets (not allowed with `[grid]`/`[gazebo]`).
fn drawn_fields(f: &WorldFile) -> Option<&'static str> {
    let given = [
        ("bounds", f.bounds.is_some()),
        ("shelves", !f.shelves.is_empty()),
        ("shelf_rows", !f.shelf_rows.is_empty()),
        ("obstacles", !f.obstacles.is_empty()),
        ("start_areas", !f.start_areas.is_empty()),
        ("prior", f.prior.is_some()),
        ("walls", f.walls.is_some()),
    ];
    given.iter().find(|(_, g)| *g).map(|(k, _)| *k)
}

/// The grids of a `[gazebo]` world, with what the import found.
pub struct GazeboImport {
    pub truth: MapInfo,
    pub prior: MapInfo,
    pub truth_scene: super::sdf::SdfScene,
    pub prior_scene: Option<super::sdf::SdfScene>,
    pub spec: super::sdf::FootprintSpec,
}

/// Imports the SDF files of a `[gazebo]` table (paths relative to the world file `path`).
fn import_gazebo(path: &Path, g: &GazeboFile) -> InputResult<GazeboImport> {
    use super::sdf;
    let base = path.parent().unwrap_or(Path::new("."));
    let band = g.height_band.unwrap_or(sdf::DEFAULT_BAND);
    if !(band[0].is_finite() && band[1].is_finite() && band[0] < band[1] && band[1] - band[0] <= 100.0) {
        return Err(InputError::new(
            path,
            format!("gazebo.height_band: need finite z_min < z_max at most 100 m apart, got {band:?}"),
        ));
    }
    let resolution = g.resolution.unwrap_or(0.05);
    if !(resolution.is_finite() && (0.01..=1.0).contains(&resolution)) {
        return Err(InputError::new(path, format!("gazebo.resolution: must be within 0.01..=1 m, got {resolution}")));
    }
    let dirs: Vec<std::path::PathBuf> = g.model_path.iter().map(|d| base.join(d)).collect();
    for (i, d) in dirs.iter().enumerate() {
        if !d.is_dir() {
            return Err(InputError::new(path, format!("gazebo.model_path[{i}]: {} is not a folder", d.display())));
        }
    }
    let search = sdf::model_search_path(&dirs);
    let truth_scene = sdf::load_sdf_world(&base.join(&g.truth), &search)?;
    let prior_scene = match &g.prior {
        Some(p) => Some(sdf::load_sdf_world(&base.join(p), &search)?),
        None => None,
    };
    let mut scenes = vec![&truth_scene];
    if let Some(p) = &prior_scene {
        scenes.push(p);
    }
    let extent = sdf::footprint_extent(&scenes, band).ok_or_else(|| {
        InputError::new(
            path,
            format!(
                "gazebo.truth: no collision geometry lies inside the height band {band:?} m (nothing to drive around)"
            ),
        )
    })?;
    let frame = sdf::grid_frame(extent, resolution, path)?;
    let spec = sdf::FootprintSpec { band, resolution };
    let truth = sdf::footprint_grid(&truth_scene, &spec, &frame);
    let prior = match &prior_scene {
        Some(p) => sdf::footprint_grid(p, &spec, &frame),
        None => truth.clone(),
    };
    Ok(GazeboImport { truth, prior, truth_scene, prior_scene, spec })
}

/// The import behind a `[gazebo]` world file (for `orion-sim map`); `None` for other worlds.
pub fn gazebo_import(path: &Path) -> InputResult<Option<GazeboImport>> {
    let text =
        std::fs::read_to_string(path).map_err(|e| InputError::new(path, format!("cannot read world file: {e}")))?;
    let f: WorldFile = toml::from_str(&text).map_err(|e| toml_error(path, &text, &e))?;
    match &f.gazebo {
        Some(g) => import_gazebo(path, g).map(Some),
        None => Ok(None),
    }
}

fn gazebo_world(path: &Path, f: &WorldFile, g: &GazeboFile) -> InputResult<World> {
    if let Some(k) = drawn_fields(f) {
        return Err(InputError::new(path, format!("{k}: not allowed with [gazebo] (the SDF files define the world)")));
    }
    if f.grid.is_some() {
        return Err(InputError::new(path, "grid: a world takes [grid] or [gazebo], not both"));
    }
    let imp = import_gazebo(path, g)?;
    let mut w = World::from_grids(&imp.truth, &imp.prior);
    w.name = world_name(path, &f.name);
    w.notes = imp.truth_scene.warnings.clone();
    if let Some(p) = &imp.prior_scene {
        w.notes.extend(p.warnings.iter().cloned());
    }
    Ok(w)
}

/// A world from occupancy grids (the `[grid]` table).
fn grid_world(path: &Path, f: &WorldFile, g: &GridFile) -> InputResult<World> {
    if let Some(k) = drawn_fields(f) {
        return Err(InputError::new(path, format!("{k}: not allowed with [grid] (the grids define the world)")));
    }
    let rel = |p: &str| path.parent().unwrap_or(Path::new(".")).join(p);
    let (truth, prior) = match g.format.as_str() {
        "orion" => {
            let Some(prior) = &g.prior else {
                return Err(InputError::new(path, "grid.prior: required for format \"orion\" (the outdated PNG)"));
            };
            let pair = crate::map::load_orion_pair(&rel(prior), &rel(&g.truth), 0)?;
            // The pair's origin is the centre of cell (0, 0); MapInfo's is its corner.
            let half = pair.cell_size / 2.0;
            let info = |grid: crate::map::Grid| MapInfo {
                grid,
                origin_x: pair.origin.0 - half,
                origin_y: pair.origin.1 - half,
                cell_size: pair.cell_size,
            };
            (info(pair.truth.clone()), info(pair.prior.clone()))
        }
        "map_server" => {
            let truth = crate::map::load_map_server(&rel(&g.truth))?;
            let prior = match &g.prior {
                Some(p) => crate::map::load_map_server(&rel(p))?,
                None => truth.clone(),
            };
            let same = truth.grid.width == prior.grid.width
                && truth.grid.height == prior.grid.height
                && truth.cell_size == prior.cell_size
                && truth.origin_x == prior.origin_x
                && truth.origin_y == prior.origin_y;
            if !same {
                return Err(InputError::new(path, "grid.prior: size, resolution or origin differs from grid.truth"));
            }
            (truth, prior)
        }
        other => {
            return Err(InputError::new(
                path,
                format!("grid.format: expected \"orion\" or \"map_server\", got \"{other}\""),
            ))
        }
    };
    let mut w = World::from_grids(&truth, &prior);
    w.name = world_name(path, &f.name);
    Ok(w)
}

fn parse_world(path: &Path, text: &str) -> InputResult<World> {
    let f: WorldFile = toml::from_str(text).map_err(|e| toml_error(path, text, &e))?;
    if let Some(g) = &f.gazebo {
        return gazebo_world(path, &f, g);
    }
    if let Some(g) = &f.grid {
        return grid_world(path, &f, g);
    }
    let Some(fb) = &f.bounds else {
        return Err(InputError::new(path, "bounds: required (or a [grid] or [gazebo] table)"));
    };
    check_finite(path, "bounds.min", &fb.min)?;
    check_finite(path, "bounds.max", &fb.max)?;
    if fb.max[0] <= fb.min[0] || fb.max[1] <= fb.min[1] {
        return Err(InputError::new(path, "bounds: max must be greater than min on both axes"));
    }
    let bounds = Bounds { min_x: fb.min[0], min_y: fb.min[1], max_x: fb.max[0], max_y: fb.max[1] };
    let shelves = expand(path, "", &f.shelves, &f.shelf_rows, &bounds)?;
    let mut obstacles = Vec::new();
    for (i, r) in f.obstacles.iter().enumerate() {
        let field = format!("obstacles[{i}]");
        let rect = rect_of(path, &field, r)?;
        check_inside(path, &field, &rect, &bounds)?;
        obstacles.push(rect);
    }
    let mut start_areas = Vec::new();
    for (i, a) in f.start_areas.iter().enumerate() {
        let field = format!("start_areas[{i}]");
        check_finite(path, &format!("{field}.min"), &a.min)?;
        check_finite(path, &format!("{field}.max"), &a.max)?;
        if a.max[0] <= a.min[0] || a.max[1] <= a.min[1] {
            return Err(InputError::new(path, format!("{field}: max must be greater than min")));
        }
        let rect = Rect::from_min_max(a.min[0], a.min[1], a.max[0], a.max[1]);
        check_inside(path, &field, &rect, &bounds)?;
        start_areas.push(StartArea { name: a.name.clone(), rect });
    }
    let mut prior_changes = None;
    let prior = match &f.prior {
        None => shelves.clone(),
        Some(p) => match p.mode.as_str() {
            "derive" => {
                if !p.shelves.is_empty() || !p.shelf_rows.is_empty() || !p.obstacles.is_empty() {
                    return Err(InputError::new(
                        path,
                        "prior: mode \"derive\" takes no shelf lists (use mode = \"list\")",
                    ));
                }
                let seed =
                    p.seed.ok_or_else(|| InputError::new(path, "prior.seed: required when mode = \"derive\""))?;
                let pert = Perturbation {
                    seed,
                    moved: p.moved.unwrap_or(0),
                    added: p.added.unwrap_or(0),
                    removed: p.removed.unwrap_or(0),
                    max_shift: p.max_shift.unwrap_or(2.0),
                    min_gap: p.min_gap.unwrap_or(0.6),
                };
                if !(pert.max_shift.is_finite() && pert.max_shift > 0.0) {
                    return Err(InputError::new(path, "prior.max_shift: must be positive (metres)"));
                }
                if !(pert.min_gap.is_finite() && pert.min_gap >= 0.0) {
                    return Err(InputError::new(path, "prior.min_gap: must be zero or positive (metres)"));
                }
                // Each added shelf is placed by up to MAX_TRIES draws checked against all others.
                if pert.added > MAX_PRIOR_ADDED {
                    return Err(InputError::new(
                        path,
                        format!("prior.added: {} is above the limit of {MAX_PRIOR_ADDED}", pert.added),
                    ));
                }
                if pert.moved.saturating_add(pert.removed) > shelves.len() {
                    return Err(InputError::new(
                        path,
                        format!(
                            "prior: moved + removed = {} exceeds the {} shelves",
                            pert.moved.saturating_add(pert.removed),
                            shelves.len()
                        ),
                    ));
                }
                let keep: Vec<Rect> = start_areas.iter().map(|a| a.rect).collect();
                let (prior, report) = perturb(&shelves, &bounds, &keep, &pert);
                prior_changes = Some(report);
                prior
            }
            "list" => {
                if p.seed.is_some() || p.moved.is_some() || p.added.is_some() || p.removed.is_some() {
                    return Err(InputError::new(
                        path,
                        "prior: mode \"list\" takes no perturbation counts (use mode = \"derive\")",
                    ));
                }
                let mut v = expand(path, "prior.", &p.shelves, &p.shelf_rows, &bounds)?;
                for (i, r) in p.obstacles.iter().enumerate() {
                    let field = format!("prior.obstacles[{i}]");
                    let rect = rect_of(path, &field, r)?;
                    check_inside(path, &field, &rect, &bounds)?;
                    v.push(rect);
                }
                v
            }
            other => {
                return Err(InputError::new(
                    path,
                    format!("prior.mode: expected \"derive\" or \"list\", got \"{other}\""),
                ));
            }
        },
    };
    let name = f
        .name
        .clone()
        .unwrap_or_else(|| path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default());
    Ok(World {
        name,
        bounds,
        walls: f.walls.unwrap_or(true),
        shelves,
        obstacles,
        prior,
        start_areas,
        prior_changes,
        notes: Vec::new(),
    })
}
