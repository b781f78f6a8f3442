//! Generated pallet-rack warehouses for robustness tests: [`WarehouseParams`] →
//! [`warehouse_layout`] → [`Layout`] → [`warehouse_toml`] (a world file in the format of
//! [`super::load_world`]). Pure functions: the same parameters give the same bytes.
//!
//! Conventions. The floor is `[0, width] × [0, height]`, closed by walls. A free **dock
//! strip** `y ∈ [0, dock_depth]` runs along the south wall (y = 0); the docks (`dock_0`, …)
//! are start areas inside it, evenly spaced along x. The racks fill the rest of the floor:
//!
//! - **Rows** run along x by default ([`RowAxis::X`]; [`RowAxis::Y`] turns them to run along
//!   y, the dock strip staying on the south wall so that the aisles open onto it). A row is a
//!   back-to-back **double row** (two racks of `rack_depth`, touching, each with one picking
//!   face) unless `double` is false (single-deep rows, each rack with two faces).
//! - Rows are packed across from the first edge (the dock strip for rows along x, the west
//!   perimeter aisle for rows along y), separated by aisles of exactly `aisle` metres. What
//!   does not fill a whole further row goes to the far **perimeter aisle** (at least `aisle`
//!   wide, against the north wall for rows along x, the east wall for rows along y).
//! - Along the rows, **end aisles** of at least `aisle` lie between the row ends and the walls
//!   (for rows along y the south end opens onto the dock strip instead). `cross_aisles` cross
//!   aisles of exactly `aisle`, evenly spaced, cut every row into equal **runs**.
//! - A run is a whole number of **bays** of `bay` metres (the end aisles take what is left
//!   over, split evenly), written as one `[[shelf_rows]]` entry per run (`[[shelves]]` when a
//!   run holds one bay); `bay = 0` makes each run one rectangle filling the span (to the
//!   micrometre).
//!
//! Lengths are taken to the micrometre and laid out in integer micrometres, so every edge is
//! an exact decimal in the file and every aisle is exactly as wide as asked.
//!
//! The prior is `[prior] mode = "derive"`: the truth with `moved` racks shifted, `added`
//! phantom racks and `removed` racks missing, drawn from `seed` (see [`super::perturb`]).

use super::{Bounds, Rect, StartArea};
use crate::error::{num, InputError, InputResult};

/// Largest floor side (m).
pub const MAX_SIDE: f64 = 2000.0;
/// Most cross aisles.
pub const MAX_CROSS_AISLES: usize = 100;
/// Most racks (bays) one generated layout may hold.
pub const MAX_RACKS: usize = 10_000;
/// Most moved, added or removed racks in the derived prior (each).
pub const MAX_PRIOR_CHANGES: usize = 1_000;
/// Shortest run between cross aisles (m).
pub const MIN_RUN: f64 = 0.5;
/// Shallowest dock strip (m): docks keep 1 m from the wall and from the racks.
pub const MIN_DOCK_DEPTH: f64 = 3.0;

/// Which world axis the rack rows run along.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RowAxis {
    X,
    Y,
}

impl RowAxis {
    pub fn name(self) -> &'static str {
        match self {
            RowAxis::X => "x",
            RowAxis::Y => "y",
        }
    }
    fn other(self) -> RowAxis {
        match self {
            RowAxis::X => RowAxis::Y,
            RowAxis::Y => RowAxis::X,
        }
    }
}

/// What to generate. Lengths in metres.
#[derive(Clone, Debug, PartialEq)]
pub struct WarehouseParams {
    /// Floor extent along x.
    pub width: f64,
    /// Floor extent along y.
    pub height: f64,
    /// Width of every aisle between rows and of every cross aisle; the least width of the end
    /// and perimeter aisles.
    pub aisle: f64,
    /// Depth of one rack (across the row).
    pub rack_depth: f64,
    /// Back-to-back double rows (true) or single-deep rows.
    pub double: bool,
    /// Cross aisles cutting every row, evenly spaced.
    pub cross_aisles: usize,
    /// Bay length along the row; 0: one rectangle per run.
    pub bay: f64,
    /// Depth of the free dock strip along the south wall.
    pub dock_depth: f64,
    /// Number of docks; `None`: one per 8 m of the south wall (at least one).
    pub docks: Option<usize>,
    pub rows_along: RowAxis,
    /// Seed of the derived prior.
    pub seed: u64,
    pub moved: usize,
    pub added: usize,
    pub removed: usize,
    /// The world's `name`; `None`: the loader names it after the file.
    pub name: Option<String>,
}

impl Default for WarehouseParams {
    fn default() -> Self {
        WarehouseParams {
            width: 48.0,
            height: 36.0,
            aisle: 3.2,
            rack_depth: 1.05,
            double: true,
            cross_aisles: 1,
            bay: 2.7,
            dock_depth: 6.0,
            docks: None,
            rows_along: RowAxis::X,
            seed: 1,
            moved: 2,
            added: 1,
            removed: 1,
            name: None,
        }
    }
}

/// What an aisle is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AisleKind {
    /// Between two adjacent rack rows, exactly `aisle` wide (picking faces on both sides).
    Picking,
    /// Cutting every row, exactly `aisle` wide.
    Cross,
    /// Between the row ends and a wall, at least `aisle` wide.
    End,
    /// Along the rows, between the outermost row and a wall, at least `aisle` wide.
    Perimeter,
    /// The free strip along the south wall that holds the docks.
    Dock,
}

impl AisleKind {
    fn label(self) -> &'static str {
        match self {
            AisleKind::Picking => "between rack rows",
            AisleKind::Cross => "cross aisles",
            AisleKind::End => "end aisles",
            AisleKind::Perimeter => "perimeter aisle",
            AisleKind::Dock => "dock strip",
        }
    }
}

/// A free rectangle of floor: an aisle, a cross aisle, an end or perimeter aisle, the dock strip.
#[derive(Clone, Debug, PartialEq)]
pub struct Aisle {
    pub kind: AisleKind,
    /// The axis the aisle runs along.
    pub runs_along: RowAxis,
    /// The centre line: its y (runs along x) or its x (runs along y).
    pub centre: f64,
    /// Extent across its run direction.
    pub width: f64,
    /// Corners of the free rectangle (x, y).
    pub min: [f64; 2],
    pub max: [f64; 2],
}

impl Aisle {
    /// The point at fraction `t ∈ [0, 1]` along the centre line.
    pub fn point(&self, t: f64) -> (f64, f64) {
        match self.runs_along {
            RowAxis::X => (self.min[0] + t * (self.max[0] - self.min[0]), self.centre),
            RowAxis::Y => (self.centre, self.min[1] + t * (self.max[1] - self.min[1])),
        }
    }
    pub fn rect(&self) -> Rect {
        Rect::from_min_max(self.min[0], self.min[1], self.max[0], self.max[1])
    }
}

/// One world-file entry: a run of `count` equal bays, the first centred at `origin`.
#[derive(Clone, Debug, PartialEq)]
pub struct RackRun {
    pub origin: [f64; 2],
    pub step: [f64; 2],
    pub count: usize,
    pub size: [f64; 2],
}

/// A dock: a start area in the dock strip.
#[derive(Clone, Debug, PartialEq)]
pub struct Dock {
    pub name: String,
    pub min: [f64; 2],
    pub max: [f64; 2],
}

impl Dock {
    /// The start area the world file's `[[start_areas]]` entry loads as.
    pub fn start_area(&self) -> StartArea {
        StartArea {
            name: self.name.clone(),
            rect: Rect::from_min_max(self.min[0], self.min[1], self.max[0], self.max[1]),
        }
    }
}

/// A generated warehouse, in world coordinates (m).
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// The parameters it was made from (`docks` filled in).
    pub params: WarehouseParams,
    pub bounds: Bounds,
    /// Every rack (bay), in the order of the world file's shelf list.
    pub racks: Vec<Rect>,
    /// The racks grouped as the file writes them: one entry per run of each rack row.
    pub runs: Vec<RackRun>,
    /// Across-row extent `[lo, hi]` of every rack row (one rack deep), ascending.
    pub rows: Vec<[f64; 2]>,
    /// Along-row extent `[lo, hi]` of the runs (the same in every row), ascending.
    pub run_spans: Vec<[f64; 2]>,
    /// Bays per run (1 when `bay` is 0).
    pub bays_per_run: usize,
    /// Length of every run (m).
    pub run_length: f64,
    /// Every free strip: picking aisles, cross aisles, end and perimeter aisles, dock strip.
    pub aisles: Vec<Aisle>,
    /// The docks (start areas `dock_0`, …), west to east.
    pub docks: Vec<Dock>,
    /// Across-row coordinate (y for rows along x) of every rack face on free floor, ascending.
    pub picking_faces: Vec<f64>,
}

/// Centre lines of the aisles between adjacent rack rows (y for rows along x, x for rows along
/// y), ascending: each aisle is exactly `aisle` wide and runs the length of the rows.
pub fn aisle_centres(layout: &Layout) -> Vec<f64> {
    centres_of(layout, AisleKind::Picking)
}

/// Centre lines of the cross aisles (x for rows along x, y for rows along y), ascending.
pub fn cross_aisle_centres(layout: &Layout) -> Vec<f64> {
    centres_of(layout, AisleKind::Cross)
}

fn centres_of(layout: &Layout, kind: AisleKind) -> Vec<f64> {
    layout.aisles.iter().filter(|a| a.kind == kind).map(|a| a.centre).collect()
}

/// Metres to integer micrometres (inputs are validated finite and at most [`MAX_SIDE`]).
fn um(v: f64) -> i64 {
    (v * 1e6).round() as i64
}

/// Micrometres to metres: the nearest double to the exact decimal, so it prints as that decimal.
fn m(v: i64) -> f64 {
    v as f64 / 1e6
}

/// The centre of `[lo, hi]` (µm) in metres.
fn mid(lo: i64, hi: i64) -> f64 {
    (lo + hi) as f64 / 2e6
}

fn err(flag: &str, message: impl Into<String>) -> InputError {
    InputError::new(flag, message.into())
}

fn check_params(p: &WarehouseParams) -> InputResult<()> {
    for (what, v) in [("width", p.width), ("height", p.height)] {
        if !(v.is_finite() && v > 0.0 && v <= MAX_SIDE) {
            return Err(err("--size", format!("the {what} must be positive and at most {MAX_SIDE} m, got {}", num(v))));
        }
    }
    let short = p.width.min(p.height);
    if !(p.aisle.is_finite() && p.aisle > 0.5 && p.aisle < short) {
        return Err(err(
            "--aisle",
            format!(
                "must be more than 0.5 m and less than the floor's shorter side ({} m), got {}",
                num(short),
                num(p.aisle)
            ),
        ));
    }
    if !(p.rack_depth.is_finite() && p.rack_depth > 0.1 && p.rack_depth < short) {
        return Err(err(
            "--rack-depth",
            format!(
                "must be more than 0.1 m and less than the floor's shorter side ({} m), got {}",
                num(short),
                num(p.rack_depth)
            ),
        ));
    }
    if p.cross_aisles > MAX_CROSS_AISLES {
        return Err(err("--cross-aisles", format!("at most {MAX_CROSS_AISLES}, got {}", p.cross_aisles)));
    }
    if !(p.bay.is_finite() && (p.bay == 0.0 || (0.5..=MAX_SIDE).contains(&p.bay))) {
        return Err(err(
            "--bay",
            format!("must be 0 (one rack per run) or between 0.5 and {MAX_SIDE} m, got {}", num(p.bay)),
        ));
    }
    if !(p.dock_depth.is_finite() && p.dock_depth >= MIN_DOCK_DEPTH && p.dock_depth < p.height) {
        return Err(err(
            "--dock-depth",
            format!(
                "must be at least {MIN_DOCK_DEPTH} m and less than the floor's height ({} m), got {}",
                num(p.height),
                num(p.dock_depth)
            ),
        ));
    }
    if let Some(n) = p.docks {
        let most = (p.width / 2.0).floor() as usize;
        if n == 0 || n > most {
            return Err(err("--docks", format!("between 1 and {most} (2 m of wall per dock), got {n}")));
        }
    }
    for (flag, v) in [("--moved", p.moved), ("--added", p.added), ("--removed", p.removed)] {
        if v > MAX_PRIOR_CHANGES {
            return Err(err(flag, format!("at most {MAX_PRIOR_CHANGES}, got {v}")));
        }
    }
    if let Some(name) = &p.name {
        if name.is_empty() || name.chars().any(|c| c.is_control()) {
            return Err(err("--name", "must be non-empty, without control characters"));
        }
    }
    Ok(())
}

/// A box in the layout's own frame: `u` along the rows, `v` across them (µm).
#[derive(Clone, Copy)]
struct LocalBox {
    u: [i64; 2],
    v: [i64; 2],
}

/// Lays out the warehouse. Bad parameters, or parameters with no room for a rack, give an
/// [`InputError`] naming the flag (`--aisle`, `--rack-depth`, …).
pub fn warehouse_layout(params: &WarehouseParams) -> InputResult<Layout> {
    check_params(params)?;
    let p = params;
    let (w, h) = (um(p.width), um(p.height));
    let a = um(p.aisle);
    let d = um(p.rack_depth);
    let dock = um(p.dock_depth);
    let k = p.cross_aisles as i64;
    let per_row = if p.double { 2 } else { 1 };
    let block = per_row * d;
    // Local frame: u along the rows, v across. The low end of u (rows along y) or of v (rows
    // along x) is the dock strip's edge; every other side keeps an aisle from its wall.
    let (u_len, u_lo, v_lo, v_hi) = match p.rows_along {
        RowAxis::X => (w, a, dock, h - a),
        RowAxis::Y => (h, dock, a, w - a),
    };
    let u_hi = u_len - a;
    let v_span = v_hi - v_lo;
    let across = match p.rows_along {
        RowAxis::X => format!(
            "{} m less the {} m dock strip (--dock-depth) and a {} m perimeter aisle (--aisle)",
            num(p.height),
            num(p.dock_depth),
            num(p.aisle)
        ),
        RowAxis::Y => format!("{} m less two {} m perimeter aisles (--aisle)", num(p.width), num(p.aisle)),
    };
    if v_span < block {
        let flag = if v_span <= 0 { "--aisle" } else { "--rack-depth" };
        return Err(err(
            flag,
            format!(
                "no rack row fits: {across} leaves {} m across the rows, and a {} row needs {} m (--rack-depth {})",
                num(m(v_span.max(0))),
                if p.double { "double" } else { "single" },
                num(m(block)),
                num(p.rack_depth)
            ),
        ));
    }
    let n_blocks = (v_span + a) / (block + a);
    let runs = k + 1;
    let u_span = u_hi - u_lo;
    let free_len = u_span - k * a;
    if free_len < runs * um(MIN_RUN) {
        let flag = if k > 0 { "--cross-aisles" } else { "--aisle" };
        return Err(err(
            flag,
            format!(
                "no rack run fits: the rows' {} m span less {} cross aisle(s) of {} m leaves {} m for {} run(s) of at least {MIN_RUN} m",
                num(m(u_span)),
                k,
                num(p.aisle),
                num(m(free_len.max(0))),
                runs
            ),
        ));
    }
    let bay = um(p.bay);
    let (run_len, bays) = if bay > 0 {
        let n = free_len / (runs * bay);
        if n == 0 {
            return Err(err(
                "--bay",
                format!(
                    "a {} m bay does not fit in a run of {} m (use a shorter --bay, or 0)",
                    num(p.bay),
                    num(m(free_len / runs))
                ),
            ));
        }
        (n * bay, n)
    } else {
        (free_len / runs, 1)
    };
    let n_racks =
        (n_blocks as u64).saturating_mul(per_row as u64).saturating_mul(runs as u64).saturating_mul(bays as u64);
    if n_racks > MAX_RACKS as u64 {
        let one_per_run = n_blocks as u64 * per_row as u64 * runs as u64;
        let flag = if bay > 0 && one_per_run <= MAX_RACKS as u64 { "--bay" } else { "--size" };
        return Err(err(
            flag,
            format!(
                "the layout would hold {n_racks} racks, above the limit of {MAX_RACKS} (use longer bays, --bay 0 for one rack per run, wider aisles or a smaller floor)"
            ),
        ));
    }
    let n_racks = n_racks as usize;
    if p.moved + p.removed > n_racks {
        return Err(err(
            "--moved",
            format!("{} racks to move plus {} to remove (--removed), but the layout has {n_racks}", p.moved, p.removed),
        ));
    }
    // Whole bays leave a remainder, split between the two end aisles; one rack per run leaves
    // less than a micrometre per run, given to the far end.
    let slack = u_span - (runs * run_len + k * a);
    let u_start = if bay > 0 { u_lo + slack / 2 } else { u_lo };
    let run_spans_um: Vec<[i64; 2]> = (0..runs)
        .map(|j| {
            let lo = u_start + j * (run_len + a);
            [lo, lo + run_len]
        })
        .collect();
    let u_end = run_spans_um[runs as usize - 1][1];
    let mut rows_um: Vec<[i64; 2]> = Vec::new();
    let mut blocks_um: Vec<[i64; 2]> = Vec::new();
    for b in 0..n_blocks {
        let lo = v_lo + b * (block + a);
        blocks_um.push([lo, lo + block]);
        for r in 0..per_row {
            rows_um.push([lo + r * d, lo + (r + 1) * d]);
        }
    }
    let v_end = blocks_um[blocks_um.len() - 1][1];

    let axis = p.rows_along;
    // Local (u, v) → world corners (x0, y0, x1, y1), in µm.
    let world = |bx: LocalBox| -> [i64; 4] {
        match axis {
            RowAxis::X => [bx.u[0], bx.v[0], bx.u[1], bx.v[1]],
            RowAxis::Y => [bx.v[0], bx.u[0], bx.v[1], bx.u[1]],
        }
    };
    let rect_of = |c: [i64; 4]| Rect::new(mid(c[0], c[2]), mid(c[1], c[3]), 0.0, m(c[2] - c[0]), m(c[3] - c[1]));

    let mut racks = Vec::with_capacity(n_racks);
    let mut run_entries = Vec::new();
    let unit = if bay > 0 { bay } else { run_len };
    for row in &rows_um {
        for span in &run_spans_um {
            let first = world(LocalBox { u: [span[0], span[0] + unit], v: *row });
            let step = match axis {
                RowAxis::X => [m(unit), 0.0],
                RowAxis::Y => [0.0, m(unit)],
            };
            run_entries.push(RackRun {
                origin: [mid(first[0], first[2]), mid(first[1], first[3])],
                step: if bays > 1 { step } else { [0.0, 0.0] },
                count: bays as usize,
                size: [m(first[2] - first[0]), m(first[3] - first[1])],
            });
            for i in 0..bays {
                let lo = span[0] + i * unit;
                racks.push(rect_of(world(LocalBox { u: [lo, lo + unit], v: *row })));
            }
        }
    }

    // Free strips.
    let mut aisles = Vec::new();
    let mut strip = |kind: AisleKind, runs_along: RowAxis, bx: LocalBox| {
        let c = world(bx);
        let (centre, width) = match runs_along {
            RowAxis::X => (mid(c[1], c[3]), m(c[3] - c[1])),
            RowAxis::Y => (mid(c[0], c[2]), m(c[2] - c[0])),
        };
        aisles.push(Aisle { kind, runs_along, centre, width, min: [m(c[0]), m(c[1])], max: [m(c[2]), m(c[3])] });
    };
    let across_axis = axis.other();
    for pair in blocks_um.windows(2) {
        strip(AisleKind::Picking, axis, LocalBox { u: [u_start, u_end], v: [pair[0][1], pair[1][0]] });
    }
    for pair in run_spans_um.windows(2) {
        strip(AisleKind::Cross, across_axis, LocalBox { u: [pair[0][1], pair[1][0]], v: [v_lo, v_end] });
    }
    if axis == RowAxis::X {
        strip(AisleKind::End, across_axis, LocalBox { u: [0, u_start], v: [v_lo, v_end] });
    }
    strip(AisleKind::End, across_axis, LocalBox { u: [u_end, u_len], v: [v_lo, v_end] });
    if axis == RowAxis::Y {
        strip(AisleKind::Perimeter, axis, LocalBox { u: [u_start, u_end], v: [0, v_lo] });
    }
    let v_len = match axis {
        RowAxis::X => h,
        RowAxis::Y => w,
    };
    strip(AisleKind::Perimeter, axis, LocalBox { u: [u_start, u_end], v: [v_end, v_len] });
    aisles.push(Aisle {
        kind: AisleKind::Dock,
        runs_along: RowAxis::X,
        centre: mid(0, dock),
        width: m(dock),
        min: [0.0, 0.0],
        max: [p.width, m(dock)],
    });
    aisles.sort_by(|x, y| (x.kind as u8).cmp(&(y.kind as u8)).then(x.centre.total_cmp(&y.centre)));

    // Docks: equal slots along the south wall, each area centred in its slot, 1 m from the
    // wall and from the dock strip's edge.
    let n_docks = p.docks.unwrap_or(((p.width / 8.0).floor() as usize).max(1)) as i64;
    let slot = w / n_docks;
    let dock_w = if slot >= 2_000_000 { (4_000_000).min(slot - 1_000_000) } else { slot / 2 };
    let docks = (0..n_docks)
        .map(|i| {
            let x0 = (2 * i + 1) * w / (2 * n_docks) - dock_w / 2;
            Dock { name: format!("dock_{i}"), min: [m(x0), m(1_000_000)], max: [m(x0 + dock_w), m(dock - 1_000_000)] }
        })
        .collect();

    // Every block edge faces free floor (the dock strip, an aisle or the perimeter aisle).
    let faces: Vec<f64> = blocks_um.iter().flat_map(|bl| [m(bl[0]), m(bl[1])]).collect();

    let mut params = p.clone();
    params.docks = Some(n_docks as usize);
    Ok(Layout {
        params,
        bounds: Bounds { min_x: 0.0, min_y: 0.0, max_x: p.width, max_y: p.height },
        racks,
        runs: run_entries,
        rows: rows_um.iter().map(|r| [m(r[0]), m(r[1])]).collect(),
        run_spans: run_spans_um.iter().map(|r| [m(r[0]), m(r[1])]).collect(),
        bays_per_run: bays as usize,
        run_length: m(run_len),
        aisles,
        docks,
        picking_faces: faces,
    })
}

/// A number as TOML writes it: the shortest decimal that reads back, with a decimal point.
fn f(v: f64) -> String {
    let s = g(v);
    if s.contains('.') {
        s
    } else {
        format!("{s}.0")
    }
}

/// A number for prose and commands: the shortest decimal, no trailing `.0`.
fn g(v: f64) -> String {
    format!("{}", if v == 0.0 { 0.0 } else { v })
}

fn list(vs: &[f64]) -> String {
    vs.iter().map(|v| g(*v)).collect::<Vec<_>>().join(", ")
}

/// Quotes a word for a POSIX shell when it needs it.
fn shell_word(s: &str) -> String {
    let plain = !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "_./-+=:,@%".contains(c));
    if plain {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// The command that makes this layout, with every flag spelled out (`out`: the `-o` file).
pub fn command_line(p: &WarehouseParams, out: &str) -> String {
    let mut c = format!(
        "orion-sim generate warehouse --size {}x{} --aisle {} --rack-depth {}",
        g(p.width),
        g(p.height),
        g(p.aisle),
        g(p.rack_depth)
    );
    if !p.double {
        c.push_str(" --single");
    }
    c.push_str(&format!(" --cross-aisles {} --bay {} --dock-depth {}", p.cross_aisles, g(p.bay), g(p.dock_depth)));
    if let Some(n) = p.docks {
        c.push_str(&format!(" --docks {n}"));
    }
    c.push_str(&format!(
        " --rows-along {} --seed {} --moved {} --added {} --removed {}",
        p.rows_along.name(),
        p.seed,
        p.moved,
        p.added,
        p.removed
    ));
    if let Some(n) = &p.name {
        c.push_str(&format!(" --name {}", shell_word(n)));
    }
    c.push_str(&format!(" -o {}", shell_word(out)));
    c
}

/// The world file of `layout`; `command` (one line) is written at the top as the command
/// that generated it.
pub fn warehouse_toml(layout: &Layout, command: &str) -> String {
    let p = &layout.params;
    let axis = p.rows_along;
    let (along, across) = (axis.name(), axis.other().name());
    let mut t = String::new();
    let mut line = |s: String| {
        t.push_str(&s);
        t.push('\n');
    };
    line("# Generated by:".into());
    line(format!("#   {}", command.replace(['\n', '\r'], " ")));
    line("#".into());
    line(format!(
        "# A {} m x {} m pallet-rack warehouse. Units: metres, frame `map` (x east, y north).",
        g(p.width),
        g(p.height)
    ));
    let n_rows = layout.rows.len();
    let row_text = if p.double {
        format!("{} back-to-back double rows ({} rack rows of {} m)", n_rows / 2, n_rows, g(p.rack_depth))
    } else {
        format!("{} single rack rows of {} m", n_rows, g(p.rack_depth))
    };
    let run_len = layout.run_length;
    let bay_text = match layout.bays_per_run {
        _ if p.bay == 0.0 => format!("one rack of {} m", g(run_len)),
        1 => format!("one bay of {} m", g(p.bay)),
        n => format!("{n} bays of {} m ({} m)", g(p.bay), g(run_len)),
    };
    line(format!("# Rows run along {along}: {row_text};"));
    line(format!(
        "# {} cross aisle(s) cut every row into {} run(s) of {bay_text}.",
        p.cross_aisles,
        layout.run_spans.len()
    ));
    if let (Some(first), Some(last)) = (layout.docks.first(), layout.docks.last()) {
        line(format!(
            "# Docks {}..{} (start areas) in the dock strip y 0-{} along the south wall.",
            first.name,
            last.name,
            g(p.dock_depth)
        ));
    }
    line("# Aisle centre lines (put targets here); widths in m, spans along each aisle:".into());
    for kind in [AisleKind::Picking, AisleKind::Cross, AisleKind::End, AisleKind::Perimeter, AisleKind::Dock] {
        let these: Vec<&Aisle> = layout.aisles.iter().filter(|a| a.kind == kind).collect();
        let Some(first) = these.first() else { continue };
        let (c_axis, s_axis, s) = match first.runs_along {
            RowAxis::X => ("y", "x", [first.min[0], first.max[0]]),
            RowAxis::Y => ("x", "y", [first.min[1], first.max[1]]),
        };
        let widths: Vec<f64> = these.iter().map(|a| a.width).collect();
        let same = widths.iter().all(|w| (w - widths[0]).abs() < 1e-9);
        let width_text = if same { g(widths[0]) } else { list(&widths) };
        let centres: Vec<f64> = these.iter().map(|a| a.centre).collect();
        line(format!(
            "#   {} ({width_text} wide, {s_axis} {}-{}): {c_axis} = {}",
            kind.label(),
            g(s[0]),
            g(s[1]),
            list(&centres)
        ));
    }
    line(format!("# Picking faces (rack faces on free floor, {across} = const): {}", list(&layout.picking_faces)));
    line(format!(
        "# Run spans along {along}: {}",
        layout.run_spans.iter().map(|r| format!("{}-{}", g(r[0]), g(r[1]))).collect::<Vec<_>>().join(", ")
    ));
    line(format!(
        "# Prior: the truth with {} rack(s) moved, {} added and {} removed, drawn from seed {}.",
        p.moved, p.added, p.removed, p.seed
    ));
    if let Some(name) = &p.name {
        line(format!("name = {}", toml::Value::String(name.clone())));
    }
    line("walls = true".into());
    line(String::new());
    line("[bounds]".into());
    line("min = [0.0, 0.0]".into());
    line(format!("max = [{}, {}]", f(p.width), f(p.height)));
    let pair = |v: [f64; 2]| format!("[{}, {}]", f(v[0]), f(v[1]));
    for r in &layout.runs {
        line(String::new());
        if r.count == 1 {
            line("[[shelves]]".into());
            line(format!("center = {}", pair(r.origin)));
            line(format!("size = {}", pair(r.size)));
        } else {
            line("[[shelf_rows]]".into());
            line(format!("origin = {}", pair(r.origin)));
            line(format!("step = {}", pair(r.step)));
            line(format!("count = {}", r.count));
            line(format!("size = {}", pair(r.size)));
        }
    }
    for dock in &layout.docks {
        line(String::new());
        line("[[start_areas]]".into());
        line(format!("name = {}", toml::Value::String(dock.name.clone())));
        line(format!("min = {}", pair(dock.min)));
        line(format!("max = {}", pair(dock.max)));
    }
    line(String::new());
    line("[prior]".into());
    line("mode = \"derive\"".into());
    line(format!("seed = {}", p.seed));
    line(format!("moved = {}", p.moved));
    line(format!("added = {}", p.added));
    line(format!("removed = {}", p.removed));
    line("max_shift = 2.0".into());
    line("min_gap = 0.6".into());
    t
}
