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
        // Where the markers are in the pair's frame (the frame a `[grid]` world uses), for
        // writing scenarios on ORION maps.
        let at = |(c, r): (i64, i64)| (p.origin.0 + c as f64 * p.cell_size, p.origin.1 + r as f64 * p.cell_size);
        let centre = |cells: &[(i64, i64)]| {
            let n = cells.len().max(1) as f64;
            let (sx, sy) = cells.iter().fold((0.0, 0.0), |(a, b), &c| (a + at(c).0, b + at(c).1));
            (sx / n, sy / n)
        };
        for i in 0..p.n_markers() {
            let s = at(p.start_markers[i][10]);
            let sc = centre(&p.start_markers[i]);
            let t = at(p.target_cells[i]);
            println!(
                "agent {i}: start marker cell ({:.1}, {:.1}), start square centre ({:.1}, {:.1}); target ({:.1}, {:.1})",
                s.0, s.1, sc.0, sc.1, t.0, t.1
            );
        }
    }
    Ok(())
}
