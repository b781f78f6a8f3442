//! LiDAR ranges against analytic geometry, noise statistics, seeding, encodings, distortion.

use orion_sim::physics::{PhysicsConfig, PhysicsSim, RobotHandle};
use orion_sim::robot::{load_robot, RobotModel};
use orion_sim::sensor::{scan, stream_rng, LaserScan, LidarConfig, LidarNoise, NoHit, Sweep};
use orion_sim::world::{Bounds, Pose2, Rect, World};
use std::path::Path;

fn model(name: &str) -> RobotModel {
    load_robot(&Path::new(env!("CARGO_MANIFEST_DIR")).join("robots").join(name)).unwrap()
}

fn world(shelves: Vec<Rect>) -> World {
    World {
        name: "t".into(),
        bounds: Bounds { min_x: -30.0, min_y: -30.0, max_x: 30.0, max_y: 30.0 },
        walls: false,
        prior: shelves.clone(),
        shelves,
        obstacles: vec![],
        start_areas: vec![],
        prior_changes: None,
        notes: vec![],
    }
}

/// Independent reference: distance along a ray to an oriented rectangle (slab method in the
/// rectangle's frame), if hit from outside.
fn ray_rect(o: (f64, f64), th: f64, r: &Rect) -> Option<f64> {
    let (s, c) = r.yaw.sin_cos();
    let (dx, dy) = (o.0 - r.cx, o.1 - r.cy);
    let (ox, oy) = (c * dx + s * dy, -s * dx + c * dy);
    let (ux, uy) = (c * th.cos() + s * th.sin(), -s * th.cos() + c * th.sin());
    let (hx, hy) = (r.size_x / 2.0, r.size_y / 2.0);
    let mut t0 = f64::NEG_INFINITY;
    let mut t1 = f64::INFINITY;
    for (p, u, h) in [(ox, ux, hx), (oy, uy, hy)] {
        if u.abs() < 1e-15 {
            if p.abs() > h {
                return None;
            }
        } else {
            let a = (-h - p) / u;
            let b = (h - p) / u;
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
    }
    (t1 >= t0 && t0 >= 0.0).then_some(t0)
}

fn ray_circle(o: (f64, f64), th: f64, c: (f64, f64), rad: f64) -> Option<f64> {
    let (dx, dy) = (o.0 - c.0, o.1 - c.1);
    let (ux, uy) = (th.cos(), th.sin());
    let b = dx * ux + dy * uy;
    let disc = b * b - (dx * dx + dy * dy - rad * rad);
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t >= 0.0).then_some(t)
}

fn setup(shelves: Vec<Rect>, robots: &[(RobotModel, Pose2)]) -> (PhysicsSim, Vec<RobotHandle>) {
    let mut sim = PhysicsSim::new(&world(shelves), PhysicsConfig::default());
    let hs = robots.iter().map(|(m, p)| sim.add_robot(m, *p)).collect();
    sim.sync_queries();
    (sim, hs)
}

fn take(sim: &PhysicsSim, r: RobotHandle, cfg: &LidarConfig, noise: &LidarNoise, seed: u64) -> LaserScan {
    let p = sim.pose(r);
    let mut rng = stream_rng(seed, r.0 as u64, "lidar");
    scan(cfg, noise, &sim.query_excluding(r), &Sweep { end_time: 1.0, base_start: p, base_end: p }, &mut rng)
}

#[test]
fn exact_ranges_to_a_shelf_face_and_another_robot() {
    let amr = model("amr.urdf");
    let indoor = model("indoor.urdf");
    let shelf = Rect::new(6.0, 0.5, 0.2, 2.0, 3.0);
    let me = Pose2::new(1.0, 0.3, 0.25);
    let other = Pose2::new(2.5, 3.0, 0.0); // round robot, r = 0.18 m
    let (sim, hs) = setup(vec![shelf], &[(amr.clone(), me), (indoor.clone(), other)]);
    let cfg = LidarConfig::from_spec(&amr.lidar);
    let s = take(&sim, hs[0], &cfg, &LidarNoise::none(), 1);
    assert_eq!(s.ranges.len(), 720);
    assert_eq!(s.frame_id, "laser_link");
    let laser = sim.pose(hs[0]).compose(&amr.lidar.pose);
    assert!((me.x - sim.pose(hs[0]).x).abs() < 1e-6);
    assert!((s.sensor_pose.x - laser.x).abs() < 1e-12 && (s.sensor_pose.y - laser.y).abs() < 1e-12);
    let (mut hits_shelf, mut hits_robot, mut misses) = (0, 0, 0);
    for (i, &r) in s.ranges.iter().enumerate() {
        let th = laser.yaw + s.angle(i);
        let a = ray_rect((laser.x, laser.y), th, &shelf);
        let b = ray_circle((laser.x, laser.y), th, (other.x, other.y), 0.18);
        let want = match (a, b) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (x, None) | (None, x) => x,
        };
        match want {
            Some(d) if d <= 20.0 => {
                assert!((r as f64 - d).abs() < 1e-4, "beam {i}: {r} vs {d}");
                if a == Some(d) {
                    hits_shelf += 1
                } else {
                    hits_robot += 1
                }
            }
            _ => {
                assert_eq!(r, f32::INFINITY, "beam {i}: no hit expected, got {r}");
                misses += 1;
            }
        }
    }
    assert!(hits_shelf > 20 && hits_robot > 3 && misses > 300, "{hits_shelf} {hits_robot} {misses}");
    // The other robot sees the AMR's box but never itself.
    let cfg2 = LidarConfig::from_spec(&indoor.lidar);
    let s2 = take(&sim, hs[1], &cfg2, &LidarNoise::none(), 1);
    assert!(s2.ranges.iter().all(|r| *r >= 0.12), "no too-close returns from its own body");
    assert!(s2.ranges.iter().filter(|r| r.is_finite()).count() > 5);
}

#[test]
fn beam_straight_at_a_face() {
    // A beam exactly perpendicular to a face: range = gap between laser and face.
    let amr = model("amr.urdf");
    let (sim, hs) = setup(vec![Rect::new(5.5, 0.0, 0.0, 1.0, 4.0)], &[(amr.clone(), Pose2::new(0.0, 0.0, 0.0))]);
    let mut cfg = LidarConfig::from_spec(&amr.lidar);
    cfg.samples = 181;
    cfg.angle_min = -std::f64::consts::FRAC_PI_2;
    cfg.angle_max = std::f64::consts::FRAC_PI_2;
    let s = take(&sim, hs[0], &cfg, &LidarNoise::none(), 1);
    assert!((s.angle(90)).abs() < 1e-12);
    assert!((s.ranges[90] as f64 - (5.0 - 0.2)).abs() < 1e-4, "{}", s.ranges[90]);
    assert!((s.ranges[100] as f64 - 4.8 / (10f64.to_radians()).cos()).abs() < 1e-4);
}

/// A robot inside a closed square room; exact ranges are the reference for noise statistics.
fn room() -> (PhysicsSim, RobotHandle, LidarConfig, Vec<f64>) {
    let amr = model("amr.urdf");
    let walls = vec![
        Rect::new(0.0, 6.5, 0.0, 14.0, 1.0),
        Rect::new(0.0, -6.5, 0.0, 14.0, 1.0),
        Rect::new(6.5, 0.0, 0.0, 1.0, 14.0),
        Rect::new(-6.5, 0.0, 0.0, 1.0, 14.0),
    ];
    let (sim, hs) = setup(walls, &[(amr.clone(), Pose2::new(0.5, -0.7, 0.1))]);
    let cfg = LidarConfig::from_spec(&amr.lidar);
    let exact: Vec<f64> = take(&sim, hs[0], &cfg, &LidarNoise::none(), 0).ranges.iter().map(|&r| r as f64).collect();
    assert!(exact.iter().all(|r| r.is_finite() && *r > 0.5));
    (sim, hs[0], cfg, exact)
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt())
}

#[test]
fn gaussian_and_proportional_noise_statistics() {
    let (sim, r, cfg, exact) = room();
    let noise = LidarNoise { gaussian_sigma: 0.03, bias: 0.01, ..LidarNoise::none() };
    let mut res = Vec::new();
    for seed in 0..10 {
        let s = take(&sim, r, &cfg, &noise, seed);
        res.extend(s.ranges.iter().zip(&exact).map(|(&a, &b)| a as f64 - b));
    }
    let (m, sd) = mean_std(&res);
    // 7,200 samples: the mean's standard error is 0.00035, the σ estimate's about 0.8 %.
    assert!((m - 0.01).abs() < 0.0015, "bias {m}");
    assert!((sd - 0.03).abs() < 0.03 * 0.04, "σ {sd}");

    let noise = LidarNoise { proportional: 0.02, ..LidarNoise::none() };
    let mut rel = Vec::new();
    for seed in 0..10 {
        let s = take(&sim, r, &cfg, &noise, seed);
        rel.extend(s.ranges.iter().zip(&exact).map(|(&a, &b)| (a as f64 - b) / b));
    }
    let (m, sd) = mean_std(&rel);
    assert!(m.abs() < 0.001, "{m}");
    assert!((sd - 0.02).abs() < 0.02 * 0.04, "relative σ {sd}");
}

#[test]
fn dropout_and_spurious_rates() {
    let (sim, r, cfg, exact) = room();
    let noise = LidarNoise { dropout: 0.1, spurious: 0.05, ..LidarNoise::none() };
    let (mut n, mut dropped, mut short) = (0usize, 0usize, 0usize);
    for seed in 100..120 {
        let s = take(&sim, r, &cfg, &noise, seed);
        for (&a, &b) in s.ranges.iter().zip(&exact) {
            n += 1;
            if a == f32::INFINITY {
                dropped += 1;
            } else if (a as f64 - b).abs() > 1e-4 {
                // A spurious return: uniform below the true range, or below range_max when the
                // beam was also dropped.
                short += 1;
                assert!(a as f64 >= cfg.range_min && a as f64 <= cfg.range_max);
            }
        }
    }
    // Dropout (p = 0.1) and spurious returns (p = 0.05) are drawn independently; a spurious
    // return also replaces a dropped beam, so P(inf) = 0.1·0.95 and P(spurious) = 0.05.
    let pd = dropped as f64 / n as f64;
    let ps = short as f64 / n as f64;
    let sd = |p: f64| (p * (1.0 - p) / n as f64).sqrt();
    assert!((pd - 0.095).abs() < 4.0 * sd(0.095), "dropout rate {pd}");
    assert!((ps - 0.05).abs() < 4.0 * sd(0.05), "spurious rate {ps}");
}

#[test]
fn angular_jitter_moves_the_hit_point() {
    // Facing a flat wall at distance D: range D/cos(θ+δ) → δ recovered from the range.
    let amr = model("amr.urdf");
    let (sim, hs) = setup(vec![Rect::new(10.5, 0.0, 0.0, 1.0, 60.0)], &[(amr.clone(), Pose2::new(-0.2, 0.0, 0.0))]);
    let mut cfg = LidarConfig::from_spec(&amr.lidar);
    cfg.samples = 201;
    cfg.angle_min = 0.3;
    cfg.angle_max = 1.0;
    let noise = LidarNoise { angular_sigma: 0.01, ..LidarNoise::none() };
    let mut deltas = Vec::new();
    for seed in 0..20 {
        let s = take(&sim, hs[0], &cfg, &noise, seed);
        for (i, &r) in s.ranges.iter().enumerate() {
            deltas.push((10.0 / r as f64).acos() - s.angle(i));
        }
    }
    let (m, sd) = mean_std(&deltas);
    assert!(m.abs() < 0.001, "{m}");
    assert!((sd - 0.01).abs() < 0.0006, "angular σ {sd}");
}

#[test]
fn same_seed_same_noise_other_seed_other_noise() {
    let (sim, r, cfg, _) = room();
    let noise = LidarNoise { gaussian_sigma: 0.02, dropout: 0.02, angular_sigma: 0.002, ..LidarNoise::none() };
    let a = take(&sim, r, &cfg, &noise, 42);
    let b = take(&sim, r, &cfg, &noise, 42);
    let c = take(&sim, r, &cfg, &noise, 43);
    let bits = |s: &LaserScan| s.ranges.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a), bits(&b));
    assert_ne!(bits(&a), bits(&c));
    // Streams differ per robot index and per purpose too.
    use rand::RngExt;
    let x: u64 = stream_rng(42, 0, "lidar").random();
    assert_ne!(x, stream_rng(42, 1, "lidar").random::<u64>());
    assert_ne!(x, stream_rng(42, 0, "odom").random::<u64>());
    assert_eq!(x, stream_rng(42, 0, "lidar").random::<u64>());
}

#[test]
fn no_hit_encodings() {
    let amr = model("amr.urdf");
    let (sim, hs) = setup(vec![Rect::new(0.3, 0.0, 0.0, 0.1, 0.4)], &[(amr.clone(), Pose2::new(0.0, 0.0, 0.0))]);
    // The thin rect's face 0.25 m ahead of base_link is 0.05 m ahead of the laser: too close.
    let mut cfg = LidarConfig::from_spec(&amr.lidar);
    cfg.samples = 3;
    cfg.angle_min = -0.0;
    cfg.angle_max = std::f64::consts::PI; // beams at 0, π/2, π
    let enc = |no_hit| take(&sim, hs[0], &cfg, &LidarNoise { no_hit, ..LidarNoise::none() }, 0).ranges;
    let r = enc(NoHit::Inf);
    assert_eq!(r[0], f32::NEG_INFINITY, "REP-117: closer than range_min is -inf");
    assert_eq!(r[1], f32::INFINITY, "REP-117: no return is +inf");
    let r = enc(NoHit::Nan);
    assert!(r[0].is_nan() && r[1].is_nan());
    let r = enc(NoHit::MaxRange);
    assert_eq!(r[0], 0.0);
    assert_eq!(r[1], 20.0);
}

#[test]
fn motion_distortion_interpolates_the_pose_across_the_sweep() {
    let amr = model("amr.urdf");
    let wall = Rect::new(8.5, 0.0, 0.0, 1.0, 40.0); // face at x = 8
    let (sim, hs) = setup(vec![wall], &[(amr.clone(), Pose2::new(0.0, 0.0, 0.0))]);
    let cfg = LidarConfig::from_spec(&amr.lidar);
    let start = Pose2::new(0.0, 0.0, 0.0);
    let end = Pose2::new(0.2, 0.0, 0.1); // 2 m/s and 1 rad/s over the 0.1 s sweep
    let noise = LidarNoise { motion_distortion: true, ..LidarNoise::none() };
    let mut rng = stream_rng(0, 0, "lidar");
    let s = scan(
        &cfg,
        &noise,
        &sim.query_excluding(hs[0]),
        &Sweep { end_time: 5.0, base_start: start, base_end: end },
        &mut rng,
    );
    let n = cfg.samples as f64;
    assert!((s.time_increment - 0.1 / n).abs() < 1e-15);
    assert!((s.stamp - (5.0 - 0.1 + 0.1 / n)).abs() < 1e-12);
    assert!((s.scan_time - 0.1).abs() < 1e-15);
    let (mut checked, mut differs) = (0, 0);
    for (i, &r) in s.ranges.iter().enumerate() {
        // The laser frame moves linearly between its poses at the start and the end of the sweep.
        let laser = start.compose(&amr.lidar.pose).interpolate(&end.compose(&amr.lidar.pose), (i + 1) as f64 / n);
        let o = s.beam_origin(i);
        assert!((o.x - laser.x).abs() < 1e-9 && (o.y - laser.y).abs() < 1e-9 && (o.yaw - laser.yaw).abs() < 1e-9);
        let th = laser.yaw + s.angle(i);
        if let Some(d) = ray_rect((laser.x, laser.y), th, &wall).filter(|d| *d <= 20.0) {
            assert!((r as f64 - d).abs() < 1e-4, "beam {i}: {r} vs {d}");
            checked += 1;
            let end_laser = end.compose(&amr.lidar.pose);
            if let Some(d_end) = ray_rect((end_laser.x, end_laser.y), end_laser.yaw + s.angle(i), &wall) {
                if (d_end - d).abs() > 0.01 {
                    differs += 1;
                }
            }
        }
    }
    assert!(checked > 100 && differs > 50, "{checked} {differs}");
    // Without distortion: every beam from the end pose, one timestamp.
    let s = scan(
        &cfg,
        &LidarNoise::none(),
        &sim.query_excluding(hs[0]),
        &Sweep { end_time: 5.0, base_start: start, base_end: end },
        &mut rng,
    );
    assert_eq!(s.time_increment, 0.0);
    assert_eq!(s.stamp, 5.0);
    assert_eq!(s.sensor_pose, s.sensor_pose_end);
}

#[test]
fn moving_robots_are_seen_where_they_are_after_a_step() {
    let amr = model("amr.urdf");
    let indoor = model("indoor.urdf");
    let mut sim = PhysicsSim::new(&world(vec![]), PhysicsConfig::default());
    let a = sim.add_robot(&amr, Pose2::new(0.0, 0.0, 0.0));
    let b = sim.add_robot(&indoor, Pose2::new(4.0, -1.0, std::f64::consts::FRAC_PI_2));
    sim.set_command(b, 0.5, 0.0);
    for _ in 0..40 {
        sim.step();
    }
    sim.sync_queries();
    let pb = sim.pose(b);
    assert!(pb.y > -0.8, "robot b moved: {pb:?}");
    let cfg = LidarConfig::from_spec(&amr.lidar);
    let s = take(&sim, a, &cfg, &LidarNoise::none(), 0);
    let laser = sim.pose(a).compose(&amr.lidar.pose);
    let mut n = 0;
    for (i, &r) in s.ranges.iter().enumerate() {
        let th = laser.yaw + s.angle(i);
        match ray_circle((laser.x, laser.y), th, (pb.x, pb.y), 0.18) {
            Some(d) => {
                assert!((r as f64 - d).abs() < 1e-4, "beam {i}: {r} vs {d}");
                n += 1;
            }
            None => assert_eq!(r, f32::INFINITY),
        }
    }
    assert!(n > 3);
}

#[test]
fn lidar_unit_schedules_sweeps_and_decodes_beams() {
    use orion_sim::sensor::{BeamReturn, LidarUnit};
    let amr = model("amr.urdf");
    let (mut sim, hs) = setup(vec![Rect::new(5.5, 0.0, 0.0, 1.0, 4.0)], &[(amr.clone(), Pose2::new(0.0, 0.0, 0.0))]);
    let mut cfg = LidarConfig::from_spec(&amr.lidar);
    cfg.samples = 181;
    cfg.angle_min = -std::f64::consts::FRAC_PI_2;
    cfg.angle_max = std::f64::consts::FRAC_PI_2;
    let mut unit = LidarUnit::new(cfg, LidarNoise::none(), 3, 0, 0.0, sim.pose(hs[0]));
    let mut scans = Vec::new();
    for _ in 0..50 {
        sim.step();
        if unit.due(sim.time()) {
            sim.sync_queries();
            scans.push(unit.scan(&sim, hs[0]));
        }
    }
    assert_eq!(scans.len(), 10, "1 s at 10 Hz");
    assert!((scans[0].stamp - 0.1).abs() < 1e-9 && (scans[9].stamp - 1.0).abs() < 1e-9);
    let s = &scans[9];
    assert_eq!(s.beam(90), BeamReturn::Hit(s.ranges[90] as f64));
    let (x, y) = s.point(90, s.ranges[90] as f64);
    assert!((x - 5.0).abs() < 1e-4 && y.abs() < 1e-4, "hit point on the face: ({x}, {y})");
    assert_eq!(s.beam(0), BeamReturn::NoReturn);
}
