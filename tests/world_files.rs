//! World TOML parsing and errors, the seeded prior generator, grid → rectangles, rasterisation.

use orion_sim::map::{codes, Grid, MapInfo};
use orion_sim::world::{load_world, merge_occupied, perturb, rasterize, Bounds, Perturbation, Rect, World};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

fn world_path(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("worlds").join(name)
}

#[test]
fn warehouse_parses_with_rows_aisles_docks_and_a_different_prior() {
    let w = load_world(&world_path("warehouse_70x60.toml")).unwrap();
    assert_eq!(w.name, "warehouse_70x60");
    assert_eq!((w.bounds.width(), w.bounds.height()), (70.0, 60.0));
    assert_eq!(w.shelves.len(), 5 * 2 * 24);
    assert_eq!(w.obstacles.len(), 3);
    assert_eq!(w.start_areas.len(), 3);
    let ch = w.prior_changes.as_ref().unwrap();
    assert_eq!(ch.removed.len(), 10);
    assert!(ch.moved.len() >= 4, "moved {}", ch.moved.len());
    assert!(ch.added >= 3, "added {}", ch.added);
    assert_eq!(w.prior.len(), w.shelves.len() - ch.removed.len() + ch.added);
    // Maps differ, and the truth map has the shelves (not the start areas).
    let t = w.truth_map(0.4);
    let p = w.prior_map(0.4);
    assert_eq!((t.grid.width, t.grid.height), (175, 150));
    let diff = t.grid.data.iter().zip(&p.grid.data).filter(|(a, b)| a != b).count();
    assert!(diff > 100, "prior and truth differ in {diff} cells");
    for a in &w.start_areas {
        assert!(w.shelves.iter().all(|s| !s.overlaps(&a.rect, 0.0)), "start area {} is blocked", a.name);
        assert!(w.prior.iter().all(|s| !s.overlaps(&a.rect, 0.0)), "prior blocks start area {}", a.name);
    }
}

#[test]
fn office_parses_with_a_different_prior() {
    let w = load_world(&world_path("office_30x10.toml")).unwrap();
    assert_eq!((w.bounds.width(), w.bounds.height()), (30.0, 10.0));
    let ch = w.prior_changes.as_ref().unwrap();
    assert_eq!(ch.removed.len(), 2);
    assert!(!ch.moved.is_empty() || ch.added > 0);
    assert_ne!(w.prior, w.shelves);
}

fn parse(text: &str) -> Result<World, String> {
    World::from_toml(Path::new("worlds/t.toml"), text).map_err(|e| e.to_string())
}

const BASE: &str = "[bounds]\nmin = [0.0, 0.0]\nmax = [10.0, 10.0]\n";

#[test]
fn bad_worlds_name_the_file_and_the_field() {
    let e = parse(&format!("{BASE}[[shelves]]\ncenter = [5.0, 5.0]\nsize = [1.0, -2.0]\n")).unwrap_err();
    assert!(e.starts_with("worlds/t.toml: shelves[0].size: must be positive"), "{e}");
    let e = parse(&format!("{BASE}[[shelves]]\ncenter = [9.8, 5.0]\nsize = [1.0, 1.0]\n")).unwrap_err();
    assert!(e.starts_with("worlds/t.toml: shelves[0]: extends outside the bounds"), "{e}");
    let e =
        parse(&format!("{BASE}[[shelf_rows]]\norigin = [1.0, 1.0]\nstep = [2.0, 0.0]\ncount = 6\nsize = [1.0, 1.0]\n"))
            .unwrap_err();
    assert!(e.contains("shelf_rows[0] (shelf 5): extends outside the bounds"), "{e}");
    let e = parse("[bounds]\nmin = [0.0, 0.0]\nmax = [0.0, 10.0]\n").unwrap_err();
    assert!(e.contains("bounds: max must be greater than min"), "{e}");
    let e = parse(&format!("{BASE}[prior]\nmode = \"guess\"\n")).unwrap_err();
    assert!(e.contains("prior.mode: expected \"derive\" or \"list\""), "{e}");
    let e = parse(&format!("{BASE}[prior]\nmode = \"derive\"\nmoved = 1\n")).unwrap_err();
    assert!(e.contains("prior.seed: required"), "{e}");
    let e =
        parse(&format!("{BASE}[[shelves]]\ncenter = [5.0, 5.0]\nsize = [1.0, 1.0]\ncolour = \"red\"\n")).unwrap_err();
    assert!(e.starts_with("worlds/t.toml: line 7") && e.contains("unknown field `colour`"), "{e}");
    let e = parse("[bounds]\nmin = [0.0, 0.0]\nmax = \"far\"\n").unwrap_err();
    assert!(e.starts_with("worlds/t.toml: line 3 (`max = \"far\"`)"), "{e}");
    let e = load_world(Path::new("worlds/missing.toml")).unwrap_err().to_string();
    assert!(e.starts_with("worlds/missing.toml: cannot read world file"), "{e}");
}

#[test]
fn absurd_worlds_are_refused_before_they_are_built() {
    let t0 = std::time::Instant::now();
    let e = parse(&format!(
        "{BASE}[[shelf_rows]]\norigin = [1.0, 1.0]\nstep = [0.0, 0.0]\ncount = 1000000000\nsize = [1.0, 1.0]\n"
    ))
    .unwrap_err();
    assert!(e.contains("shelf_rows[0].count: 1000000000 shelves would exceed the limit of 100000"), "{e}");
    let e = parse(&format!(
        "{BASE}[[shelves]]\ncenter = [5.0, 5.0]\nsize = [1.0, 1.0]\n[prior]\nmode = \"derive\"\nseed = 1\nadded = 1000000000\n"
    ))
    .unwrap_err();
    assert!(e.contains("prior.added: 1000000000 is above the limit of 1000"), "{e}");
    let e = parse(&format!(
        "{BASE}[[shelves]]\ncenter = [5.0, 5.0]\nsize = [1.0, 1.0]\n[prior]\nmode = \"list\"\n[[prior.obstacles]]\ncenter = [50.0, 5.0]\nsize = [1.0, 1.0]\n"
    ))
    .unwrap_err();
    assert!(e.contains("prior.obstacles[0]: extends outside the bounds"), "{e}");
    assert!(t0.elapsed().as_secs() < 5, "refused at once");
}

#[test]
fn prior_list_mode_and_default_prior() {
    let w = parse(&format!(
        "{BASE}[[shelves]]\ncenter = [5.0, 5.0]\nsize = [1.0, 1.0]\n[prior]\nmode = \"list\"\n[[prior.shelves]]\ncenter = [2.0, 2.0]\nsize = [1.0, 1.0]\n"
    ))
    .unwrap();
    assert_eq!(w.prior, vec![Rect::new(2.0, 2.0, 0.0, 1.0, 1.0)]);
    let w = parse(&format!("{BASE}[[shelves]]\ncenter = [5.0, 5.0]\nsize = [1.0, 1.0]\n")).unwrap();
    assert_eq!(w.prior, w.shelves, "no [prior]: the prior is the truth");
}

fn grid_of_shelves(n: usize) -> Vec<Rect> {
    (0..n).map(|k| Rect::new(5.0 + (k % 8) as f64 * 4.0, 5.0 + (k / 8) as f64 * 5.0, 0.0, 2.0, 2.0)).collect()
}

#[test]
fn perturbation_is_seeded_and_deterministic() {
    let truth = grid_of_shelves(40);
    let b = Bounds { min_x: 0.0, min_y: 0.0, max_x: 40.0, max_y: 30.0 };
    let p = Perturbation { seed: 11, moved: 5, added: 4, removed: 6, max_shift: 1.5, min_gap: 0.3 };
    let (a, ra) = perturb(&truth, &b, &[], &p);
    let (a2, ra2) = perturb(&truth, &b, &[], &p);
    assert_eq!(a, a2);
    assert_eq!(ra, ra2);
    let (c, _) = perturb(&truth, &b, &[], &Perturbation { seed: 12, ..p.clone() });
    assert_ne!(a, c, "another seed gives another prior");
    assert_eq!(ra.removed.len(), 6);
    assert_eq!(ra.moved.len(), 5);
    assert_eq!(ra.added, 4);
    assert_eq!(a.len(), 40 - 6 + 4);
    // Removed shelves are gone, moved ones shifted, others untouched; nothing overlaps.
    for (i, s) in truth.iter().enumerate() {
        let present = a.contains(s);
        if ra.removed.contains(&i) || ra.moved.contains(&i) {
            assert!(!present, "shelf {i} should have changed");
        } else {
            assert!(present, "shelf {i} should be unchanged");
        }
    }
    for (i, x) in a.iter().enumerate() {
        for y in &a[i + 1..] {
            assert!(!x.inflated(0.3 - 1e-9).overlaps(y, 0.0), "{x:?} and {y:?} too close");
        }
        let (x0, y0, x1, y1) = x.aabb();
        assert!(x0 >= 0.0 && y0 >= 0.0 && x1 <= 40.0 && y1 <= 30.0);
    }
}

fn random_map(seed: u64, w: usize, h: usize, p: f64) -> MapInfo {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut g = Grid::filled(w, h, codes::FREE);
    for v in g.data.iter_mut() {
        let u: f64 = rng.random();
        *v = if u < p {
            codes::OCCUPIED
        } else if u < p + 0.05 {
            codes::UNKNOWN
        } else {
            codes::FREE
        };
    }
    // Add a few solid blocks, like shelves.
    for k in 0..5 {
        let (c0, r0) = (3 + k * 7, 2 + k * 3);
        for r in r0..(r0 + 4).min(h) {
            for c in c0..(c0 + 5).min(w) {
                g.set(c, r, codes::OCCUPIED);
            }
        }
    }
    MapInfo { grid: g, origin_x: -3.2, origin_y: 1.6, cell_size: 0.4 }
}

#[test]
fn merged_rectangles_cover_exactly_the_occupied_cells() {
    for seed in 0..5 {
        let m = random_map(seed, 47, 31, 0.2);
        let rects = merge_occupied(&m, codes::OCCUPIED);
        // Independent check by cell centres: each occupied centre is in exactly one rectangle,
        // each other centre in none.
        for r in 0..m.grid.height {
            for c in 0..m.grid.width {
                let x = m.origin_x + (c as f64 + 0.5) * m.cell_size;
                let y = m.origin_y + (r as f64 + 0.5) * m.cell_size;
                let n = rects.iter().filter(|q| q.contains(x, y)).count();
                let want = (m.grid.get(c, r) == codes::OCCUPIED) as usize;
                assert_eq!(n, want, "seed {seed} cell ({c}, {r})");
            }
        }
        let occupied = m.grid.count(codes::OCCUPIED);
        assert!(rects.len() < occupied, "{} rectangles for {occupied} cells", rects.len());
        // The rasteriser maps them back onto the same cells.
        let b = Bounds {
            min_x: m.origin_x,
            min_y: m.origin_y,
            max_x: m.origin_x + m.grid.width as f64 * 0.4,
            max_y: m.origin_y + m.grid.height as f64 * 0.4,
        };
        let back = rasterize(rects.iter(), &b, 0.4);
        for (a, b) in m.grid.data.iter().zip(&back.grid.data) {
            assert_eq!(*a == codes::OCCUPIED, *b == codes::OCCUPIED);
        }
    }
}

#[test]
fn a_solid_block_merges_into_one_rectangle() {
    let mut g = Grid::filled(10, 8, codes::FREE);
    for r in 2..6 {
        for c in 3..9 {
            g.set(c, r, codes::OCCUPIED);
        }
    }
    let m = MapInfo { grid: g, origin_x: 0.0, origin_y: 0.0, cell_size: 0.5 };
    let rects = merge_occupied(&m, codes::OCCUPIED);
    assert_eq!(rects, vec![Rect::from_min_max(1.5, 1.0, 4.5, 3.0)]);
    let w = World::from_grids(&m, &m);
    assert_eq!(w.shelves.len(), 1);
    assert_eq!(w.bounds, Bounds { min_x: 0.0, min_y: 0.0, max_x: 5.0, max_y: 4.0 });
    assert!(!w.walls);
}

#[test]
fn rasteriser_marks_overlapped_cells_including_rotated_and_thin_rects() {
    let b = Bounds { min_x: 0.0, min_y: 0.0, max_x: 4.0, max_y: 4.0 };
    // A thin wall between cell centres still shows up.
    let thin = Rect::new(1.0, 2.0, 0.0, 0.05, 4.0);
    let m = rasterize([thin].iter(), &b, 0.4);
    let col_hits: Vec<usize> = (0..10).filter(|&c| m.grid.get(c, 3) == codes::OCCUPIED).collect();
    assert_eq!(col_hits, vec![2], "x = 1.0 ± 0.025 lies in column 2 only");
    // A 45° square: independent check by sampling points inside each cell.
    let rot = Rect::new(2.0, 2.0, std::f64::consts::FRAC_PI_4, 1.0, 1.0);
    let m = rasterize([rot].iter(), &b, 0.4);
    for r in 0..10 {
        for c in 0..10 {
            let mut any = false;
            for i in 1..20 {
                for j in 1..20 {
                    let x = (c as f64 + i as f64 / 20.0) * 0.4;
                    let y = (r as f64 + j as f64 / 20.0) * 0.4;
                    any |= rot.contains(x, y);
                }
            }
            if any {
                assert_eq!(m.grid.get(c, r), codes::OCCUPIED, "cell ({c}, {r})");
            }
        }
    }
    let n = m.grid.count(codes::OCCUPIED);
    assert!((9..=16).contains(&n), "{n} cells for a 1 m² diamond");
}

#[test]
fn orion_pair_world_loads_in_the_pairs_frame_with_merged_colliders() {
    let w = load_world(&world_path("orion_test_img_0.toml")).unwrap();
    assert_eq!(w.name, "orion_test_img_0");
    // 413 × 375 cells of 0.4 m; cell (0, 0)'s centre at the pair's origin (-9.2, -10).
    assert!((w.bounds.min_x - -9.4).abs() < 1e-9 && (w.bounds.min_y - -10.2).abs() < 1e-9, "{:?}", w.bounds);
    assert!((w.bounds.width() - 165.2).abs() < 1e-9 && (w.bounds.height() - 150.0).abs() < 1e-9);
    assert!(!w.walls);
    // Occupied cells merged: far fewer rectangles than the 93k occupied cells of the prior.
    assert!(w.shelves.len() > 50 && w.shelves.len() < 5000, "{} rectangles", w.shelves.len());
    assert_ne!(w.prior, w.shelves, "the outdated prior differs from the truth");
    // Agent 0's start square is free in the truth, its surroundings hold walls.
    assert!(w.is_clear(-1.8, 2.4, 0.3));
}

#[test]
fn grid_worlds_reject_mixed_or_unknown_definitions() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("worlds");
    let grid = "[grid]\nformat = \"orion\"\ntruth = \"orion/maps_GT_test_new_3/img_0.png\"\nprior = \"orion/maps_priori_test_new_3/img_0.png\"\n";
    let e = World::from_toml(&dir.join("g.toml"), &format!("{BASE}{grid}")).unwrap_err().to_string();
    assert!(e.ends_with("g.toml: bounds: not allowed with [grid] (the grids define the world)"), "{e}");
    let e = World::from_toml(&dir.join("g.toml"), &grid.replace("orion\"\n", "gazebo\"\n")).unwrap_err().to_string();
    assert!(e.contains("grid.format: expected \"orion\" or \"map_server\", got \"gazebo\""), "{e}");
    let e = World::from_toml(
        &dir.join("g.toml"),
        "[grid]\nformat = \"orion\"\ntruth = \"orion/maps_GT_test_new_3/img_0.png\"\n",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("grid.prior: required for format \"orion\""), "{e}");
    let e = World::from_toml(&dir.join("g.toml"), &grid.replace("img_0.png\"\nprior", "missing.png\"\nprior"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.png"), "{e}");
    let e = World::from_toml(&dir.join("g.toml"), "name = \"x\"\n").unwrap_err().to_string();
    assert!(e.contains("bounds: required (or a [grid] or [gazebo] table)"), "{e}");
}

#[test]
fn map_server_world_merges_occupied_pixels_into_rectangles() {
    let dir = std::env::temp_dir().join(format!("orion_sim_msworld_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // 20 × 10 pixels at 0.5 m, all free but a 4 × 2 black block (rows counted from the top).
    let (w, h) = (20usize, 10usize);
    let mut px = vec![255u8; w * h];
    for r in 2..4 {
        for c in 5..9 {
            px[r * w + c] = 0;
        }
    }
    let mut pgm = format!("P5\n{w} {h}\n255\n").into_bytes();
    pgm.extend(&px);
    std::fs::write(dir.join("m.pgm"), pgm).unwrap();
    std::fs::write(
        dir.join("m.yaml"),
        "image: m.pgm\nresolution: 0.5\norigin: [-1.0, 2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
    )
    .unwrap();
    std::fs::write(dir.join("w.toml"), "[grid]\nformat = \"map_server\"\ntruth = \"m.yaml\"\n").unwrap();
    let world = load_world(&dir.join("w.toml")).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(world.name, "w");
    assert_eq!(world.bounds, Bounds { min_x: -1.0, min_y: 2.0, max_x: 9.0, max_y: 7.0 });
    // Image rows 2..4 from the top are map rows 6..8 from the bottom: y in [5, 6]; x in [1.5, 3.5].
    assert_eq!(world.shelves, vec![Rect::from_min_max(1.5, 5.0, 3.5, 6.0)]);
    assert_eq!(world.prior, world.shelves, "no prior given: the prior is the truth");
}
