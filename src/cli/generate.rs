//! `orion-sim generate <what>`: generated worlds. `generate warehouse` writes a pallet-rack
//! warehouse (see [`crate::world::generate`] for the layout conventions) as a world TOML whose
//! header holds the command and the aisle centre lines.

use crate::error::{InputError, InputResult};
use crate::world::generate::{command_line, warehouse_layout, warehouse_toml, RowAxis, WarehouseParams};
use crate::world::World;
use clap::Subcommand;
use std::path::PathBuf;

/// What to generate.
#[derive(Subcommand, Debug)]
pub enum What {
    /// A pallet-rack warehouse: rack rows, aisles of an exact width, cross aisles, a dock strip
    /// with docks (start areas) on the south wall, and a seeded out-of-date prior.
    Warehouse(WarehouseArgs),
}

// Numbers are taken as text (negative ones too) and parsed here, so that a bad value gives one
// line naming the flag.
#[derive(clap::Args, Debug)]
pub struct WarehouseArgs {
    /// Floor size WIDTHxHEIGHT in metres (x by y), e.g. 48x36; at most 2000 m a side.
    #[arg(long, allow_hyphen_values = true)]
    pub size: String,
    /// Width of the aisles between rack rows and of the cross aisles (m), exactly; end and
    /// perimeter aisles are at least this wide. More than 0.5 m.
    #[arg(long, default_value = "3.2", allow_hyphen_values = true)]
    pub aisle: String,
    /// Depth of one rack (m), more than 0.1 m.
    #[arg(long, default_value = "1.05", allow_hyphen_values = true)]
    pub rack_depth: String,
    /// Single-deep rows instead of back-to-back double rows.
    #[arg(long)]
    pub single: bool,
    /// Cross aisles cutting every row, evenly spaced (at most 100).
    #[arg(long, default_value = "1", allow_hyphen_values = true)]
    pub cross_aisles: String,
    /// Bay length along a row (m): each run is a whole number of bays; 0: one rack per run.
    #[arg(long, default_value = "2.7", allow_hyphen_values = true)]
    pub bay: String,
    /// Depth of the free dock strip along the south wall (m), at least 3 m.
    #[arg(long, default_value = "6", allow_hyphen_values = true)]
    pub dock_depth: String,
    /// Number of docks (start areas dock_0, …) in the dock strip [default: one per 8 m of wall].
    #[arg(long, allow_hyphen_values = true)]
    pub docks: Option<String>,
    /// Axis the rack rows run along: x or y (the dock strip stays on the south wall).
    #[arg(long, default_value = "x", allow_hyphen_values = true)]
    pub rows_along: String,
    /// Seed of the derived (out-of-date) prior.
    #[arg(long, default_value = "1", allow_hyphen_values = true)]
    pub seed: String,
    /// Racks the prior has at a shifted position.
    #[arg(long, default_value = "2", allow_hyphen_values = true)]
    pub moved: String,
    /// Racks the prior believes in that are not there.
    #[arg(long, default_value = "1", allow_hyphen_values = true)]
    pub added: String,
    /// Real racks missing from the prior.
    #[arg(long, default_value = "1", allow_hyphen_values = true)]
    pub removed: String,
    /// The world's name [default: the loader names it after the file].
    #[arg(long)]
    pub name: Option<String>,
    /// The world TOML to write.
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
}

pub fn run(what: What) -> anyhow::Result<()> {
    match what {
        What::Warehouse(args) => warehouse(args),
    }
}

fn metres(flag: &str, s: &str) -> InputResult<f64> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(InputError::new(flag, format!("expected a length in metres, got `{s}`"))),
    }
}

fn count(flag: &str, s: &str) -> InputResult<usize> {
    s.trim()
        .parse::<usize>()
        .map_err(|_| InputError::new(flag, format!("expected a whole number (0 or more), got `{s}`")))
}

fn size(s: &str) -> InputResult<(f64, f64)> {
    let bad = || InputError::new("--size", format!("expected WIDTHxHEIGHT in metres, e.g. 48x36, got `{s}`"));
    let (w, h) = s.split_once(['x', 'X', '×']).ok_or_else(bad)?;
    let w: f64 = w.trim().parse().map_err(|_| bad())?;
    let h: f64 = h.trim().parse().map_err(|_| bad())?;
    Ok((w, h))
}

/// The parameters the flags ask for (each checked for its form; ranges are checked by the layout).
pub fn params(a: &WarehouseArgs) -> InputResult<WarehouseParams> {
    let (width, height) = size(&a.size)?;
    let rows_along = match a.rows_along.trim() {
        "x" | "X" => RowAxis::X,
        "y" | "Y" => RowAxis::Y,
        other => return Err(InputError::new("--rows-along", format!("expected x or y, got `{other}`"))),
    };
    let seed = a
        .seed
        .trim()
        .parse::<u64>()
        .map_err(|_| InputError::new("--seed", format!("expected a whole number, got `{}`", a.seed)))?;
    Ok(WarehouseParams {
        width,
        height,
        aisle: metres("--aisle", &a.aisle)?,
        rack_depth: metres("--rack-depth", &a.rack_depth)?,
        double: !a.single,
        cross_aisles: count("--cross-aisles", &a.cross_aisles)?,
        bay: metres("--bay", &a.bay)?,
        dock_depth: metres("--dock-depth", &a.dock_depth)?,
        docks: a.docks.as_deref().map(|s| count("--docks", s)).transpose()?,
        rows_along,
        seed,
        moved: count("--moved", &a.moved)?,
        added: count("--added", &a.added)?,
        removed: count("--removed", &a.removed)?,
        name: a.name.clone(),
    })
}

fn warehouse(args: WarehouseArgs) -> anyhow::Result<()> {
    let p = params(&args)?;
    let out = args.out.to_string_lossy().into_owned();
    if out.chars().any(|c| c.is_control()) {
        return Err(InputError::new("-o", "the path holds a control character").into());
    }
    crate::cli::validate::check_output(&args.out)?;
    let layout = warehouse_layout(&p)?;
    let text = warehouse_toml(&layout, &command_line(&layout.params, &out));
    // The file must load as written; the load also runs the prior's perturbation.
    let world =
        World::from_toml(&args.out, &text).map_err(|e| anyhow::anyhow!("generated world does not load: {e}"))?;
    std::fs::write(&args.out, &text).map_err(|e| InputError::new(&args.out, format!("cannot write: {e}")))?;
    let axis = p.rows_along;
    let across = match axis {
        RowAxis::X => "y",
        RowAxis::Y => "x",
    };
    let centres = crate::world::aisle_centres(&layout);
    let cross = crate::world::cross_aisle_centres(&layout);
    let show = |v: &[f64]| v.iter().map(|c| format!("{c}")).collect::<Vec<_>>().join(", ");
    println!(
        "wrote {}: {} m x {} m, {} racks in {} rows along {}, {} aisles of {} m ({across} = {}), {} cross aisle(s) ({} = {}), {} docks",
        args.out.display(),
        p.width,
        p.height,
        layout.racks.len(),
        layout.rows.len(),
        axis.name(),
        centres.len(),
        p.aisle,
        show(&centres),
        cross.len(),
        axis.name(),
        show(&cross),
        layout.docks.len()
    );
    if let Some(r) = &world.prior_changes {
        println!("prior (seed {}): {} moved, {} added, {} removed", p.seed, r.moved.len(), r.added, r.removed.len());
        if r.moved.len() < p.moved || r.added < p.added {
            eprintln!(
                "warning: no free spot for {} of the moved and {} of the added racks (try another --seed)",
                p.moved - r.moved.len(),
                p.added - r.added
            );
        }
    }
    Ok(())
}
