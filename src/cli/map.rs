//! `orion-sim map FILE`: loads a map (ROS map_server YAML, or an ORION prior PNG) and prints
//! what was understood: size, resolution, origin, cell counts and agent markers.

use crate::map::{codes, load_map_server, load_orion_pair};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A map_server .yaml, or an ORION .png (its ground truth may be given with --truth).
    pub file: PathBuf,
    /// Ground truth of an ORION prior (defaults to the file itself).
    #[arg(long)]
    pub truth: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let ext = args.file.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    if ext == "yaml" || ext == "yml" {
        let m = load_map_server(&args.file)?;
        let g = &m.grid;
        println!(
            "{}: {}×{} cells at {} m, origin ({}, {}); free {}, occupied {}, unknown {}",
            args.file.display(),
            g.width,
            g.height,
            m.cell_size,
            m.origin_x,
            m.origin_y,
            g.count(codes::FREE),
            g.count(codes::OCCUPIED),
            g.count(codes::UNKNOWN)
        );
    } else {
        let truth = args.truth.clone().unwrap_or_else(|| args.file.clone());
        let p = load_orion_pair(&args.file, &truth, 1)?;
        println!(
            "{}: {} rows × {} cols at {} m, origin ({}, {}); free {}, occupied {}; markers for {} agents",
            args.file.display(),
            p.prior.height,
            p.prior.width,
            p.cell_size,
            p.origin.0,
            p.origin.1,
            p.prior.count(codes::FREE),
            p.prior.count(codes::OCCUPIED),
            p.n_markers()
        );
    }
    Ok(())
}
