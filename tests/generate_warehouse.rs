//! `generate warehouse`: the layout is checked geometrically on the loaded world (aisle
//! widths, bounds, overlaps, cross aisles, docks, aisle centres in free space), the prior's
//! perturbation counts, determinism, the shipped world, and bad flags.

use orion_sim::world::generate::{command_line, AisleKind, Layout, RowAxis};
use orion_sim::world::{
    aisle_centres, cross_aisle_centres, load_world, warehouse_layout, warehouse_toml, Rect, WarehouseParams, World,
};
use std::path::{Path, PathBuf};
use std::process::Command;

const TOL: f64 = 1e-6;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_orion-sim"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("orion-sim-genwh-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Lays out, writes and loads the world through the file format.
fn generate(p: &WarehouseParams, file: &Path) -> (Layout, World, String) {
    let layout = warehouse_layout(p).unwrap();
    let text = warehouse_toml(&layout, &command_line(&layout.params, &file.display().to_string()));
    std::fs::write(file, &text).unwrap();
    (layout, load_world(file).unwrap(), text)
}

/// The extent of a rectangle across the rows and along them.
fn across(r: &Rect, axis: RowAxis) -> [f64; 2] {
    let (x0, y0, x1, y1) = r.aabb();
    match axis {
        RowAxis::X => [y0, y1],
        RowAxis::Y => [x0, x1],
    }
}

fn along(r: &Rect, axis: RowAxis) -> [f64; 2] {
    let (x0, y0, x1, y1) = r.aabb();
    match axis {
        RowAxis::X => [x0, x1],
        RowAxis::Y => [y0, y1],
    }
}

/// A point given along-row and across-row coordinates.
fn point(axis: RowAxis, u: f64, v: f64) -> (f64, f64) {
    match axis {
        RowAxis::X => (u, v),
        RowAxis::Y => (v, u),
    }
}

/// Every geometric promise of the layout, measured on the loaded world.
fn check_layout(p: &WarehouseParams, layout: &Layout, w: &World) {
    let axis = p.rows_along;
    let a = p.aisle;
    assert_eq!(w.shelves.len(), layout.racks.len());
    assert!(w.walls);
    assert_eq!((w.bounds.max_x, w.bounds.max_y), (p.width, p.height));
    for (s, r) in w.shelves.iter().zip(&layout.racks) {
        let (p0, p1) = (s.aabb(), r.aabb());
        assert!((p0.0 - p1.0).abs() < TOL && (p0.3 - p1.3).abs() < TOL, "{s:?} vs {r:?}");
    }

    // Inside the bounds, an aisle from every wall, the dock strip from the south wall.
    for s in &w.shelves {
        let (x0, y0, x1, y1) = s.aabb();
        assert!(x0 >= a - TOL && x1 <= p.width - a + TOL, "{s:?} too close to the east/west walls");
        assert!(y0 >= p.dock_depth - TOL && y1 <= p.height - a + TOL, "{s:?} in the dock strip or at the north wall");
    }
    // No two racks overlap.
    for (i, r) in w.shelves.iter().enumerate() {
        for o in &w.shelves[i + 1..] {
            assert!(!r.overlaps(o, TOL), "{r:?} overlaps {o:?}");
        }
    }

    // Rack rows: the distinct across-row intervals; neighbours touch (back to back) or leave
    // exactly one aisle.
    let mut rows: Vec<[f64; 2]> = Vec::new();
    for s in &w.shelves {
        let iv = across(s, axis);
        if !rows.iter().any(|r| (r[0] - iv[0]).abs() < TOL && (r[1] - iv[1]).abs() < TOL) {
            rows.push(iv);
        }
    }
    rows.sort_by(|x, y| x[0].total_cmp(&y[0]));
    assert_eq!(rows.len(), layout.rows.len());
    let mut gaps = Vec::new();
    for (k, pair) in rows.windows(2).enumerate() {
        let gap = pair[1][0] - pair[0][1];
        if p.double && k % 2 == 0 {
            assert!(gap.abs() < TOL, "rows {k} and {} should be back to back, gap {gap}", k + 1);
        } else {
            assert!((gap - a).abs() < TOL, "aisle between rows {k} and {}: {gap} m, asked {a}", k + 1);
            gaps.push((pair[0][1] + pair[1][0]) / 2.0);
        }
    }
    let centres = aisle_centres(layout);
    assert!(!centres.is_empty());
    assert_eq!(centres.len(), gaps.len());
    for (c, g) in centres.iter().zip(&gaps) {
        assert!((c - g).abs() < TOL, "aisle centre {c} vs measured {g}");
    }
    // No rack reaches into an aisle anywhere along it.
    for c in &centres {
        for s in &w.shelves {
            let iv = across(s, axis);
            assert!(iv[1] <= c - a / 2.0 + TOL || iv[0] >= c + a / 2.0 - TOL, "{s:?} reaches into the aisle at {c}");
        }
    }

    // Cross aisles cut every row into K + 1 runs, exactly one aisle apart.
    let cross = cross_aisle_centres(layout);
    assert_eq!(cross.len(), p.cross_aisles);
    for row in &rows {
        let mut spans: Vec<[f64; 2]> =
            w.shelves.iter().filter(|s| (across(s, axis)[0] - row[0]).abs() < TOL).map(|s| along(s, axis)).collect();
        spans.sort_by(|x, y| x[0].total_cmp(&y[0]));
        let mut runs: Vec<[f64; 2]> = vec![spans[0]];
        for s in &spans[1..] {
            let last = runs.last_mut().unwrap();
            if s[0] - last[1] < TOL {
                assert!(s[0] - last[1] > -TOL, "bays overlap in row {row:?}");
                last[1] = s[1];
            } else {
                runs.push(*s);
            }
        }
        assert_eq!(runs.len(), p.cross_aisles + 1, "row {row:?}: runs {runs:?}");
        for (j, pair) in runs.windows(2).enumerate() {
            assert!((pair[1][0] - pair[0][1] - a).abs() < TOL, "cross aisle {j} in row {row:?}: {runs:?}");
            assert!(((pair[1][0] + pair[0][1]) / 2.0 - cross[j]).abs() < TOL);
        }
        // The runs are equal (cross aisles evenly spaced) and the end aisles equal.
        let len0 = runs[0][1] - runs[0][0];
        assert!(runs.iter().all(|r| (r[1] - r[0] - len0).abs() < TOL), "{runs:?}");
        if p.bay > 0.0 {
            let bays = len0 / p.bay;
            assert!((bays - bays.round()).abs() < TOL, "a run of {len0} m is not a whole number of {} m bays", p.bay);
        }
    }

    // Docks: named start areas in the dock strip, free of racks in the truth and in the prior.
    assert_eq!(w.start_areas.len(), layout.docks.len());
    assert!(!w.start_areas.is_empty());
    for (i, d) in w.start_areas.iter().enumerate() {
        assert_eq!(d.name, format!("dock_{i}"));
        let (_, _, _, y1) = d.rect.aabb();
        assert!(y1 <= p.dock_depth);
        for s in w.shelves.iter().chain(&w.prior) {
            assert!(!s.overlaps(&d.rect, 0.0), "{s:?} is in {}", d.name);
        }
        let (cx, cy) = (d.rect.cx, d.rect.cy);
        assert!(w.is_clear(cx, cy, 0.5), "{} centre", d.name);
    }

    // Aisle centre lines lie in free space along their length.
    let (u_lo, u_hi) = (layout.run_spans[0][0], layout.run_spans.last().unwrap()[1]);
    for c in &centres {
        for i in 0..=20 {
            let (x, y) = point(axis, u_lo + (u_hi - u_lo) * i as f64 / 20.0, *c);
            assert!(w.is_clear(x, y, 0.5), "aisle centre {c}: ({x}, {y}) not clear");
        }
    }
    for aisle in &layout.aisles {
        assert!(aisle.width >= a - TOL || aisle.kind == AisleKind::Dock, "{aisle:?}");
        for i in 0..12 {
            let (x, y) = aisle.point((i as f64 + 0.5) / 12.0);
            assert!(w.is_clear(x, y, 0.5), "{:?} at ({x}, {y})", aisle.kind);
        }
    }
    // The picking faces are rack edges on free floor.
    for face in &layout.picking_faces {
        let n = w.shelves.iter().filter(|s| across(s, axis).iter().any(|e| (e - face).abs() < TOL)).count();
        assert!(n > 0, "no rack at the face {face}");
    }

    // The prior is out of date by exactly the requested counts.
    let ch = w.prior_changes.as_ref().expect("derived prior");
    assert_eq!((ch.moved.len(), ch.added, ch.removed.len()), (p.moved, p.added, p.removed), "{ch:?}");
    assert_eq!(w.prior.len(), w.shelves.len() - p.removed + p.added);
    let not_in_truth = w.prior.iter().filter(|r| !w.shelves.contains(r)).count();
    assert_eq!(not_in_truth, p.moved + p.added);
}

#[test]
fn aisles_are_exactly_as_wide_as_asked() {
    let d = tmp("widths");
    for (aisle, seed) in [(2.4, 3), (3.2, 7), (4.0, 11)] {
        let p = WarehouseParams { aisle, seed, cross_aisles: 1, ..Default::default() };
        let (layout, world, _) = generate(&p, &d.join(format!("w{aisle}.toml")));
        check_layout(&p, &layout, &world);
        // Not aligned to the 4 m lattice: the first rack face is on the dock strip's edge.
        assert_eq!(layout.rows[0][0], p.dock_depth);
    }
}

#[test]
fn rows_along_y_and_other_shapes() {
    let d = tmp("shapes");
    let cases = [
        WarehouseParams { rows_along: RowAxis::Y, seed: 5, ..Default::default() },
        WarehouseParams { double: false, bay: 0.0, cross_aisles: 2, aisle: 2.8, seed: 2, ..Default::default() },
        WarehouseParams {
            width: 61.5,
            height: 40.3,
            aisle: 3.7,
            rack_depth: 1.2,
            cross_aisles: 3,
            rows_along: RowAxis::Y,
            dock_depth: 8.0,
            docks: Some(4),
            seed: 9,
            moved: 4,
            added: 2,
            removed: 3,
            ..Default::default()
        },
    ];
    for (i, p) in cases.iter().enumerate() {
        let (layout, world, _) = generate(p, &d.join(format!("w{i}.toml")));
        check_layout(p, &layout, &world);
        assert_eq!(world.start_areas.len(), p.docks.unwrap_or(6));
    }
}

#[test]
fn same_seed_same_bytes_other_seed_other_prior() {
    let d = tmp("seeds");
    let out = d.join("w.toml");
    let args = |seed: &str| {
        let mut c = bin();
        c.args(["generate", "warehouse", "--size", "48x36", "--aisle", "3.2", "--rack-depth", "1.05"])
            .args(["--cross-aisles", "1", "--seed", seed, "-o"])
            .arg(&out);
        c
    };
    let mut bytes = Vec::new();
    for seed in ["4", "4", "5"] {
        let o = args(seed).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(stdout.contains("y = 9.7, 15, 20.3, 25.6") && stdout.contains("x = 24"), "{stdout}");
        bytes.push((std::fs::read(&out).unwrap(), load_world(&out).unwrap()));
    }
    assert_eq!(bytes[0].0, bytes[1].0, "same seed, same bytes");
    // The library writes what the CLI writes.
    let p = WarehouseParams { seed: 4, ..Default::default() };
    let layout = warehouse_layout(&p).unwrap();
    let text = warehouse_toml(&layout, &command_line(&layout.params, &out.display().to_string()));
    assert_eq!(text.as_bytes(), &bytes[0].0[..]);
    // Another seed: the same truth, another prior.
    assert_eq!(bytes[0].1.shelves, bytes[2].1.shelves);
    assert_ne!(bytes[0].1.prior, bytes[2].1.prior);
    // The header holds the command and the aisle centres.
    let head: Vec<&str> = text.lines().take_while(|l| l.starts_with('#')).collect();
    assert!(head[1].starts_with("#   orion-sim generate warehouse --size 48x36 --aisle 3.2 --rack-depth 1.05"));
    assert!(head.iter().any(|l| l.contains("between rack rows") && l.ends_with("y = 9.7, 15, 20.3, 25.6")), "{head:?}");
}

#[test]
fn shipped_world_is_what_its_command_makes() {
    let rel = "worlds/rack_warehouse_48x36.toml";
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(rel);
    let text = std::fs::read_to_string(&path).unwrap();
    let p = WarehouseParams { seed: 7, ..Default::default() };
    let layout = warehouse_layout(&p).unwrap();
    let command = command_line(&layout.params, rel);
    assert_eq!(text.lines().nth(1).unwrap(), format!("#   {command}"));
    assert!(text == warehouse_toml(&layout, &command), "regenerate {rel} with the command in its header");
    let world = load_world(&path).unwrap();
    check_layout(&p, &layout, &world);
    assert_eq!(aisle_centres(&layout), vec![9.7, 15.0, 20.3, 25.6]);
    assert_eq!(cross_aisle_centres(&layout), vec![24.0]);
}

/// Runs, expects exit 2 and one stderr line containing every needle.
fn expect_input_error(extra: &[&str], needles: &[&str]) {
    let d = tmp("bad");
    let mut c = bin();
    c.args(["generate", "warehouse"]);
    if !extra.contains(&"--size") {
        c.args(["--size", "48x36"]);
    }
    c.args(extra);
    if !extra.contains(&"-o") {
        c.arg("-o").arg(d.join("w.toml"));
    }
    let out = c.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{extra:?}: {err}");
    assert_eq!(err.trim().lines().count(), 1, "{extra:?}: one line expected: {err}");
    for n in needles {
        assert!(err.contains(n), "{extra:?}: `{n}` missing in: {err}");
    }
    assert!(!d.join("w.toml").exists(), "{extra:?}: nothing is written on bad input");
}

#[test]
fn bad_flags_exit_2_with_one_line_naming_the_flag() {
    for size in ["48", "48x", "0x36", "-4x36", "2001x36", "nanx36", "axb"] {
        expect_input_error(&["--size", size], &["--size"]);
    }
    for aisle in ["0.5", "0.2", "36", "50", "inf", "three"] {
        expect_input_error(&["--aisle", aisle], &["--aisle"]);
    }
    for depth in ["0.1", "0.05", "-1", "40"] {
        expect_input_error(&["--rack-depth", depth], &["--rack-depth"]);
    }
    expect_input_error(&["--cross-aisles", "101"], &["--cross-aisles", "at most 100"]);
    expect_input_error(&["--cross-aisles", "-1"], &["--cross-aisles"]);
    expect_input_error(&["--bay", "0.3"], &["--bay"]);
    expect_input_error(&["--dock-depth", "2"], &["--dock-depth"]);
    expect_input_error(&["--docks", "0"], &["--docks"]);
    expect_input_error(&["--rows-along", "z"], &["--rows-along", "x or y"]);
    expect_input_error(&["--seed", "-3"], &["--seed"]);
    expect_input_error(&["--moved", "5000"], &["--moved", "at most 1000"]);
    expect_input_error(&["--moved", "200", "--removed", "100"], &["--moved", "140"]);
    // Layouts with no room for a rack name the flag that leaves none.
    expect_input_error(&["--size", "12x10"], &["--rack-depth", "no rack row fits"]);
    expect_input_error(&["--size", "12x8"], &["--aisle", "no rack row fits"]);
    expect_input_error(&["--size", "14x36", "--cross-aisles", "3"], &["--cross-aisles", "no rack run fits"]);
    expect_input_error(&["--size", "48x36", "--bay", "30"], &["--bay", "does not fit"]);
    expect_input_error(&["--size", "2000x2000"], &["--bay", "limit of 10000"]);
    expect_input_error(
        &["--size", "2000x2000", "--bay", "0", "--aisle", "0.6", "--rack-depth", "0.11", "--cross-aisles", "5"],
        &["--size", "limit of 10000"],
    );
    // The output is checked before anything is generated.
    let d = tmp("badout");
    let missing = d.join("no/such/folder/w.toml");
    expect_input_error(&["-o", missing.to_str().unwrap()], &["w.toml", "cannot write"]);
    expect_input_error(&["-o", d.to_str().unwrap()], &["folder"]);
}
