//! The waypoint tracker: limits, arrival in continuous space, and closed-loop driving in rapier.

use orion_sim::control::{TrackerParams, WaypointTracker};
use orion_sim::physics::{PhysicsConfig, PhysicsSim};
use orion_sim::robot::load_robot;
use orion_sim::world::{Bounds, Pose2, World};
use std::path::Path;

fn params() -> TrackerParams {
    TrackerParams { max_v: 1.5, max_omega: 1.0, max_decel: 1.0, tolerance: 0.2, k_heading: 2.0, turn_in_place: 1.0 }
}

#[test]
fn commands_respect_limits_and_arrival() {
    let t = WaypointTracker::new(params());
    let here = Pose2::new(0.0, 0.0, 0.0);
    let c = t.command(&here, (10.0, 0.0));
    assert_eq!((c.v, c.omega, c.arrived), (1.5, 0.0, false));
    let c = t.command(&here, (0.5, 0.0));
    assert!((c.v - (2.0f64 * 1.0 * 0.5).sqrt()).abs() < 1e-12, "stopping profile, got {}", c.v);
    let c = t.command(&here, (-5.0, 0.1));
    assert_eq!(c.v, 0.0, "behind: turn in place");
    assert_eq!(c.omega, 1.0, "turn rate saturates");
    let c = t.command(&here, (0.1, 0.15));
    assert!(c.arrived && c.v == 0.0 && c.omega == 0.0 && (c.distance - 0.1f64.hypot(0.15)).abs() < 1e-12);
    let c = t.command(&Pose2::new(0.0, 0.0, 0.3), (10.0, 0.0));
    assert!(c.omega < 0.0 && c.v > 0.0 && c.v < 1.5);
}

#[test]
fn closed_loop_reaches_waypoints() {
    let m = load_robot(&Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/amr.urdf")).unwrap();
    let world = World {
        name: "open".into(),
        bounds: Bounds { min_x: -20.0, min_y: -20.0, max_x: 20.0, max_y: 20.0 },
        walls: true,
        shelves: vec![],
        obstacles: vec![],
        prior: vec![],
        start_areas: vec![],
        prior_changes: None,
        notes: vec![],
    };
    let mut sim = PhysicsSim::new(&world, PhysicsConfig::default());
    let r = sim.add_robot(&m, Pose2::new(0.0, 0.0, 0.0));
    let t = WaypointTracker::new(TrackerParams::for_drive(&m.drive, 0.3));
    assert_eq!(t.params.max_v, 2.0);
    let waypoints = [(5.0, 0.0), (5.0, 5.0), (-3.0, 2.0), (0.0, -4.0)];
    let mut steps_used = Vec::new();
    for wp in waypoints {
        let mut k = 0;
        loop {
            let c = t.command(&sim.pose(r), wp);
            if c.arrived {
                break;
            }
            sim.set_command(r, c.v, c.omega);
            sim.step();
            k += 1;
            assert!(k < 2000, "waypoint {wp:?} not reached; at {:?}", sim.pose(r));
        }
        let p = sim.pose(r);
        assert!((p.x - wp.0).hypot(p.y - wp.1) <= 0.3);
        steps_used.push(k);
    }
    assert_eq!(sim.contact_stats(r).total(), 0);
    // 5 m from rest with a 2 m/s cap and 2.5 m/s² ramps takes at least 2.5 s + ramp time.
    assert!(steps_used[0] as f64 * 0.02 > 2.5, "{steps_used:?}");
}
