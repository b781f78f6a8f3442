//! Diff-drive kinematics under limits, rapier integration, contacts and clearance.

use orion_sim::physics::{actuate, wheel_targets, ContactOther, PhysicsConfig, PhysicsSim, WheelState};
use orion_sim::robot::{load_robot, RobotModel};
use orion_sim::world::{Bounds, Pose2, Rect, World};
use std::path::Path;

fn amr() -> RobotModel {
    load_robot(&Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/amr.urdf")).unwrap()
}

fn indoor() -> RobotModel {
    load_robot(&Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/indoor.urdf")).unwrap()
}

fn open_world(shelves: Vec<Rect>) -> World {
    World {
        name: "test".into(),
        bounds: Bounds { min_x: -50.0, min_y: -50.0, max_x: 50.0, max_y: 50.0 },
        walls: false,
        prior: shelves.clone(),
        shelves,
        obstacles: vec![],
        start_areas: vec![],
        prior_changes: None,
        notes: vec![],
    }
}

#[test]
fn wheel_speed_clamp_keeps_curvature() {
    let d = amr().drive; // b = 0.46, max rim speed 2 m/s
    let (l, r) = wheel_targets(&d, 5.0, 0.0);
    assert_eq!((l, r), (2.0, 2.0));
    let (l, r) = wheel_targets(&d, 2.0, 2.0);
    assert!((r - 2.0).abs() < 1e-12 && l < r);
    let (v, w) = ((l + r) / 2.0, (r - l) / 0.46);
    assert!((w / v - 1.0).abs() < 1e-12, "curvature ω/v stays 1, got {}", w / v);
    let (l, r) = wheel_targets(&d, 0.0, 100.0);
    assert!((l + 2.0).abs() < 1e-12 && (r - 2.0).abs() < 1e-12, "spin in place at ±2 m/s");
}

#[test]
fn acceleration_is_rate_limited_per_wheel() {
    let d = amr().drive; // 2.5 m/s² rim acceleration
    let dt = 0.02;
    let mut w = WheelState::default();
    let mut prev = 0.0;
    for k in 1..=30 {
        let (v, omega) = actuate(&d, &mut w, 1.5, 0.0, dt);
        let want = (2.5 * dt * k as f64).min(1.5);
        assert!((v - want).abs() < 1e-12, "step {k}: v = {v}, want {want}");
        assert!(v - prev <= 2.5 * dt + 1e-12);
        assert_eq!(omega, 0.0);
        prev = v;
    }
    // Braking is limited the same way.
    let (v, _) = actuate(&d, &mut w, 0.0, 0.0, dt);
    assert!((v - (1.5 - 0.05)).abs() < 1e-12);
}

#[test]
fn straight_line_distance_matches_the_speed_profile() {
    let m = amr();
    let mut sim = PhysicsSim::new(&open_world(vec![]), PhysicsConfig::default());
    let r = sim.add_robot(&m, Pose2::new(1.0, 2.0, 0.5));
    sim.set_command(r, 1.0, 0.0);
    for _ in 0..100 {
        sim.step();
    }
    // Σ dt·min(1, 2.5·k·dt) for k = 1..100 = 0.02·(0.05·210 + 80) = 1.81 m.
    let p = sim.pose(r);
    let dist = (p.x - 1.0).hypot(p.y - 2.0);
    assert!((dist - 1.81).abs() < 2e-3, "travelled {dist}");
    assert!((p.yaw - 0.5).abs() < 1e-4, "heading kept, got {}", p.yaw);
    let heading = (p.y - 2.0).atan2(p.x - 1.0);
    assert!((heading - 0.5).abs() < 1e-3);
    let (v, w) = sim.velocity(r);
    assert!((v - 1.0).abs() < 1e-3 && w.abs() < 1e-3);
    assert!((sim.time() - 2.0).abs() < 1e-12);
    assert_eq!(sim.contact_stats(r).total(), 0);
}

#[test]
fn turning_follows_the_wheel_velocities() {
    let m = amr();
    let cfg = PhysicsConfig::default();
    let mut sim = PhysicsSim::new(&open_world(vec![]), cfg);
    let r = sim.add_robot(&m, Pose2::new(0.0, 0.0, 0.0));
    sim.set_command(r, 0.8, 0.8); // radius 1 m
                                  // Reference: integrate the same wheel-speed sequence along exact arcs.
    let mut wheels = WheelState::default();
    let (mut x, mut y, mut th) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..250 {
        let (v, w) = actuate(&m.drive, &mut wheels, 0.8, 0.8, cfg.dt);
        if w.abs() > 1e-12 {
            x += v / w * ((th + w * cfg.dt).sin() - th.sin());
            y -= v / w * ((th + w * cfg.dt).cos() - th.cos());
        } else {
            x += v * cfg.dt * th.cos();
            y += v * cfg.dt * th.sin();
        }
        th += w * cfg.dt;
        sim.step();
    }
    let p = sim.pose(r);
    assert!((p.x - x).hypot(p.y - y) < 0.02, "sim ({}, {}) vs arcs ({x}, {y})", p.x, p.y);
    assert!(orion_sim::world::wrap_angle(p.yaw - th).abs() < 1e-3);
    // After the ramp-up the body turns on a 1 m radius (the ramp itself, wheels limited one
    // by one, shifts the circle's centre, so only the curvature is checked).
    let (v, w) = sim.velocity(r);
    assert!((v - 0.8).abs() < 1e-3 && (w - 0.8).abs() < 1e-3, "v {v}, ω {w}");
}

#[test]
fn driving_into_a_shelf_is_counted_and_stopped() {
    let m = amr();
    // Shelf face at x = 3.0; the AMR's front is 0.31 m ahead of base_link.
    let shelf = Rect::new(4.0, 0.0, 0.0, 2.0, 2.0);
    let mut sim = PhysicsSim::new(&open_world(vec![shelf]), PhysicsConfig::default());
    let r = sim.add_robot(&m, Pose2::new(0.0, 0.0, 0.0));
    sim.set_command(r, 1.0, 0.0);
    for _ in 0..250 {
        sim.step();
    }
    let p = sim.pose(r);
    assert!(p.x < 3.0 - 0.31 + 0.02, "robot must not pass into the shelf: x = {}", p.x);
    assert!(p.x > 3.0 - 0.31 - 0.1, "robot reached the shelf: x = {}", p.x);
    let s = sim.contact_stats(r);
    assert!(s.static_contacts >= 1, "{s:?}");
    assert_eq!(s.robot_contacts, 0);
    assert!(s.steps_in_contact > 50, "{s:?}");
    let ev = sim.drain_contact_events();
    assert!(!ev.is_empty() && ev.iter().all(|e| e.robot == 0 && e.other == ContactOther::Shelf(0)));
    assert!(ev[0].time > 1.0 && ev[0].time < 3.5, "contact at t = {}", ev[0].time);
    assert!(sim.min_clearance(r) < 0.01);
}

#[test]
fn robots_colliding_head_on_count_robot_contacts() {
    let mut sim = PhysicsSim::new(&open_world(vec![]), PhysicsConfig::default());
    let a = sim.add_robot(&amr(), Pose2::new(0.0, 0.0, 0.0));
    let b = sim.add_robot(&indoor(), Pose2::new(3.0, 0.0, std::f64::consts::PI));
    sim.set_command(a, 0.8, 0.0);
    sim.set_command(b, 0.4, 0.0);
    for _ in 0..200 {
        sim.step();
    }
    assert!(sim.contact_stats(a).robot_contacts >= 1);
    assert!(sim.contact_stats(b).robot_contacts >= 1);
    assert_eq!(sim.contact_stats(a).static_contacts, 0);
    let ev = sim.drain_contact_events();
    assert!(ev.iter().any(|e| e.robot == 0 && e.other == ContactOther::Robot(1)));
    assert!(ev.iter().any(|e| e.robot == 1 && e.other == ContactOther::Robot(0)));
}

#[test]
fn free_space_driving_has_no_contacts() {
    let shelves = vec![Rect::new(0.0, 10.0, 0.0, 20.0, 1.0), Rect::new(0.0, -10.0, 0.0, 20.0, 1.0)];
    let mut sim = PhysicsSim::new(&open_world(shelves), PhysicsConfig::default());
    let a = sim.add_robot(&amr(), Pose2::new(-5.0, 0.0, 0.0));
    let b = sim.add_robot(&amr(), Pose2::new(-5.0, 3.0, 0.0));
    sim.set_command(a, 2.0, 0.0);
    sim.set_command(b, 1.0, 0.3);
    for _ in 0..300 {
        sim.step();
    }
    assert_eq!(sim.contact_stats(a).total(), 0);
    assert_eq!(sim.contact_stats(b).total(), 0);
    assert!(sim.drain_contact_events().is_empty());
    assert!(sim.min_clearance(a) > 1.0);
}

#[test]
fn clearance_is_the_distance_to_the_nearest_obstacle() {
    let m = amr(); // box 0.62 x 0.52 centred on base_link
    let shelf = Rect::new(2.0, 0.0, 0.0, 1.0, 4.0); // face at x = 1.5
    let mut sim = PhysicsSim::new(&open_world(vec![shelf]), PhysicsConfig::default());
    let a = sim.add_robot(&m, Pose2::new(0.0, 0.0, 0.0));
    // A second robot 1.2 m to the left: gap 1.2 − 0.26 − 0.18 = 0.76 m (all within the 2 m range).
    let b = sim.add_robot(&indoor(), Pose2::new(0.0, 1.2, 0.0));
    sim.step();
    let want_a = (1.5f64 - 0.31).min(0.76);
    assert!((sim.clearance(a) - want_a).abs() < 1e-3, "a: {} vs {want_a}", sim.clearance(a));
    assert!((sim.clearance(b) - 0.76).abs() < 1e-3, "b: {}", sim.clearance(b));
    // Rotate robot a by 90°: its half-length towards the shelf becomes 0.26.
    sim.set_pose(a, Pose2::new(0.0, -1.0, std::f64::consts::FRAC_PI_2));
    sim.step();
    assert!((sim.clearance(a) - (1.5 - 0.26)).abs() < 1e-3, "a rotated: {}", sim.clearance(a));
    assert!(sim.min_clearance(a) <= sim.clearance(a));
}

/// Clearance is the least shape distance to any other collider, capped at the range: against
/// every collider of the scene, in a crowd of robots among rotated shelves (the clearance
/// search passes over candidates whose boxes lie farther than the nearest distance found).
#[test]
fn clearance_equals_the_least_distance_to_every_other_collider() {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let shelves: Vec<Rect> = (0..40)
        .map(|_| {
            let (x, y) = (rng.random_range(-10.0..10.0), rng.random_range(-10.0..10.0));
            Rect::new(x, y, rng.random_range(-1.6..1.6), rng.random_range(0.2..3.0), rng.random_range(0.2..1.5))
        })
        .collect();
    let mut sim = PhysicsSim::new(&open_world(shelves), PhysicsConfig::default());
    let models = [amr(), indoor()];
    let robots: Vec<_> = (0..60)
        .map(|i| {
            let p =
                Pose2::new(rng.random_range(-11.0..11.0), rng.random_range(-11.0..11.0), rng.random_range(-3.1..3.1));
            sim.add_robot(&models[i % 2], p)
        })
        .collect();
    let range = PhysicsConfig::default().clearance_range as f32;
    let (mut capped, mut touching) = (0, 0);
    for _ in 0..3 {
        sim.step();
        for &r in &robots {
            let body = sim.body(r);
            let colliders = sim.colliders();
            let (_, me) = colliders.iter().find(|(_, co)| co.parent() == Some(body)).unwrap();
            let want = colliders
                .iter()
                .filter(|(_, co)| co.parent() != Some(body))
                .filter_map(|(_, co)| {
                    parry2d::query::distance(me.position(), me.shape(), co.position(), co.shape()).ok()
                })
                .fold(range, |best, d| best.min(d.distance.max(0.0)));
            assert_eq!(sim.clearance(r), want as f64, "robot {r:?}");
            capped += (want == range) as usize;
            touching += (want == 0.0) as usize;
        }
    }
    assert!(capped > 0 && capped < 90 && touching > 0, "{capped} capped, {touching} touching of 180");
}

#[test]
fn same_inputs_give_identical_trajectories() {
    let run = || {
        let shelf = Rect::new(3.0, 0.5, 0.4, 1.0, 2.0);
        let mut sim = PhysicsSim::new(&open_world(vec![shelf]), PhysicsConfig::default());
        let a = sim.add_robot(&amr(), Pose2::new(0.0, 0.0, 0.0));
        let b = sim.add_robot(&indoor(), Pose2::new(1.5, -1.5, 1.2));
        let c = sim.add_robot(&amr(), Pose2::new(5.0, 0.0, 3.0));
        let mut out = Vec::new();
        for k in 0..300 {
            let w = ((k / 50) % 3) as f64 - 1.0;
            sim.set_command(a, 1.2, 0.3 * w);
            sim.set_command(b, 0.5, -0.2 * w);
            sim.set_command(c, 1.0, 0.1);
            sim.step();
            for h in [a, b, c] {
                let p = sim.pose(h);
                out.push((p.x.to_bits(), p.y.to_bits(), p.yaw.to_bits()));
            }
        }
        (out, sim.drain_contact_events().len())
    };
    let (x, ex) = run();
    let (y, ey) = run();
    assert_eq!(x, y);
    assert_eq!(ex, ey);
}
