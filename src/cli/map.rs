//! `orion-sim map FILE`: loads a map (ROS map_server YAML, an ORION prior PNG, or a world
//! TOML, including `[gazebo]` worlds) and prints what was understood: size, resolution,
//! origin, cell counts and agent markers; for a world, its obstacles and, for an SDF import,
//! every model's height range and whether the height band kept it. `--png` draws a world's
//! truth, prior and their difference.

use crate::error::InputError;
use crate::map::{codes, load_map_server, load_orion_pair, MapInfo};
use crate::world::{gazebo_import, load_world};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A map_server .yaml, or an ORION .png (its ground truth may be given with --truth).
    pub file: PathBuf,
    /// Ground truth of an ORION prior (defaults to the file itself).
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// A world TOML only: draw truth and prior to this PNG (black: in both; blue: only in the
    /// truth, i.e. the prior misses it; red: only in the prior, i.e. no longer there).
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Cell size of the drawing and of the printed cell counts (m), for worlds that are not
    /// grids already.
    #[arg(long, default_value_t = 0.05)]
    pub resolution: f64,
    /// A world TOML only: compare its truth with this map_server map of the same place (a
    /// SLAM map): IoU of occupied and of free cells over the map's known cells.
    #[arg(long)]
    pub compare: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let ext = args.file.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    if let Some(p) = &args.png {
        if ext != "toml" {
            return Err(InputError::new(p, "--png draws world files (.toml) only").into());
        }
        crate::cli::validate::check_output(p)?;
    }
    if ext != "toml" && args.compare.is_some() {
        return Err(InputError::new(&args.file, "--compare takes a world file (.toml)").into());
    }
    if ext == "toml" {
        return world(&args);
    }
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

/// A world file: what was built, and the drawing.
fn world(args: &Args) -> anyhow::Result<()> {
    if !(args.resolution.is_finite() && (0.005..=1.0).contains(&args.resolution)) {
        return Err(InputError::new(
            &args.file,
            format!("--resolution: must be within 0.005..=1 m, got {}", args.resolution),
        )
        .into());
    }
    let w = load_world(&args.file)?;
    let b = &w.bounds;
    println!(
        "{}: world \"{}\", {:.2} m × {:.2} m ([{:.2}, {:.2}]–[{:.2}, {:.2}]); {} obstacle rectangles in the truth, {} in the prior",
        args.file.display(),
        w.name,
        b.width(),
        b.height(),
        b.min_x,
        b.min_y,
        b.max_x,
        b.max_y,
        w.truth().count(),
        w.prior.len()
    );
    for n in &w.notes {
        println!("warning: {n}");
    }
    let (truth, prior) = match gazebo_import(&args.file)? {
        Some(imp) => {
            println!(
                "SDF import: height band [{}, {}] m, {} m cells",
                imp.spec.band[0], imp.spec.band[1], imp.spec.resolution
            );
            for (label, scene) in [("truth", Some(&imp.truth_scene)), ("prior", imp.prior_scene.as_ref())] {
                let Some(scene) = scene else { continue };
                // One line per model: collisions, height range, kept or not.
                let mut models: Vec<(String, usize, f64, f64)> = Vec::new();
                for s in &scene.solids {
                    let (lo, hi) = s.z_range();
                    match models.iter_mut().find(|m| m.0 == s.model) {
                        Some(m) => {
                            m.1 += 1;
                            m.2 = m.2.min(lo);
                            m.3 = m.3.max(hi);
                        }
                        None => models.push((s.model.clone(), 1, lo, hi)),
                    }
                }
                println!("{label}: {} models with collisions", models.len());
                for (name, n, lo, hi) in models {
                    let kept = hi >= imp.spec.band[0] && lo <= imp.spec.band[1];
                    println!(
                        "  {name}: {n} collision(s), z {lo:.2}–{hi:.2} m: {}",
                        if kept { "obstacle" } else { "outside the height band (ignored)" }
                    );
                }
            }
            (imp.truth, imp.prior)
        }
        None => (w.truth_map(args.resolution), w.prior_map(args.resolution)),
    };
    let occ = |m: &MapInfo| m.grid.count(codes::OCCUPIED);
    let both = (0..truth.grid.height)
        .flat_map(|r| (0..truth.grid.width).map(move |c| (c, r)))
        .filter(|&(c, r)| truth.grid.get(c, r) == codes::OCCUPIED && prior.grid.get(c, r) == codes::OCCUPIED)
        .count();
    println!(
        "cells at {} m: {} × {}; occupied: truth {}, prior {}; only in the truth {}, only in the prior {}",
        truth.cell_size,
        truth.grid.width,
        truth.grid.height,
        occ(&truth),
        occ(&prior),
        occ(&truth) - both,
        occ(&prior) - both
    );
    if let Some(m) = &args.compare {
        let reference = load_map_server(m)?;
        let a = crate::map::compare(&truth, &reference, 1);
        let ((dx, dy), b) = crate::map::compare_registered(&truth, &reference, 1, 6);
        for (label, a) in [("as given".to_string(), a), (format!("best shift ({dx:+.2}, {dy:+.2}) m"), b)] {
            println!(
                "against {} ({label}): {} known cells; IoU occupied {:.3} (within {} cell: {:.3}), free {:.3}",
                m.display(),
                a.cells,
                a.occupied_iou,
                a.tolerance_cells,
                a.occupied_iou_tolerant,
                a.free_iou
            );
        }
    }
    if let Some(p) = &args.png {
        write_difference_png(p, &truth, &prior)?;
        println!("wrote {}", p.display());
    }
    Ok(())
}

/// Truth and prior in one RGB image, north up (row 0 of the image is the largest y).
fn write_difference_png(path: &std::path::Path, truth: &MapInfo, prior: &MapInfo) -> anyhow::Result<()> {
    let (w, h) = (truth.grid.width, truth.grid.height);
    let mut px = Vec::with_capacity(w * h * 3);
    for r in (0..h).rev() {
        for c in 0..w {
            let t = truth.grid.get(c, r) == codes::OCCUPIED;
            let p = prior.grid.get(c, r) == codes::OCCUPIED;
            px.extend_from_slice(match (t, p) {
                (true, true) => &[0, 0, 0],
                (true, false) => &[30, 90, 230],
                (false, true) => &[230, 40, 40],
                (false, false) => &[255, 255, 255],
            });
        }
    }
    let f = std::fs::File::create(path).map_err(|e| InputError::new(path, format!("cannot write: {e}")))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(f), w as u32, h as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header()?.write_image_data(&px)?;
    Ok(())
}
