//! The blocks wired together the way a physics-mode run uses them: scenario → world + robot
//! models → rapier world → trackers, LiDAR units → scans, contacts, clearance.

use orion_sim::control::{TrackerParams, WaypointTracker};
use orion_sim::physics::PhysicsSim;
use orion_sim::scenario::Scenario;
use orion_sim::sensor::{BeamReturn, LidarUnit};
use std::path::Path;

struct Outcome {
    arrived_at: Vec<Option<f64>>,
    contacts: Vec<u64>,
    min_clearance: Vec<f64>,
    scans: Vec<usize>,
    hits_robot1: usize,
    trace: Vec<u64>,
}

fn run(seconds: f64) -> Outcome {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/warehouse_3robots.toml");
    let l = Scenario::load_all(&path).unwrap();
    let s = &l.scenario;
    let mut sim = PhysicsSim::new(&l.world, s.physics_config());
    let handles: Vec<_> = s.robots.iter().zip(&l.models).map(|(r, m)| sim.add_robot(m, r.start)).collect();
    let trackers: Vec<_> = l
        .models
        .iter()
        .map(|m| WaypointTracker::new(TrackerParams::for_drive(&m.drive, s.waypoint_tolerance)))
        .collect();
    let mut lidars: Vec<_> = l
        .models
        .iter()
        .enumerate()
        .map(|(i, m)| LidarUnit::new(s.lidar_config(m), s.lidar_noise(m), s.seed, i, 0.0, s.robots[i].start))
        .collect();
    let n = handles.len();
    let mut out = Outcome {
        arrived_at: vec![None; n],
        contacts: vec![0; n],
        min_clearance: vec![0.0; n],
        scans: vec![0; n],
        hits_robot1: 0,
        trace: Vec::new(),
    };
    // Robot 1 goes up the east cross aisle (x = 44, shelf faces at 41.9 and 46.1); the others
    // head straight for their targets (there is no planner here).
    let mut routes: Vec<Vec<(f64, f64)>> = s.robots.iter().map(|r| vec![r.target.unwrap()]).collect();
    routes[1] = vec![(44.0, 8.0), (44.0, 50.0), s.robots[1].target.unwrap()];
    while sim.time() < seconds {
        for i in 0..n {
            let c = trackers[i].command(&sim.pose(handles[i]), routes[i][0]);
            if c.arrived && routes[i].len() > 1 {
                routes[i].remove(0);
            } else if c.arrived && out.arrived_at[i].is_none() {
                out.arrived_at[i] = Some(sim.time());
            }
            sim.set_command(handles[i], c.v, c.omega);
        }
        sim.step();
        if lidars.iter().any(|u| u.due(sim.time())) {
            sim.sync_queries();
            for i in 0..n {
                if lidars[i].due(sim.time()) {
                    let scan = lidars[i].scan(&sim, handles[i]);
                    out.scans[i] += 1;
                    if i == 1 {
                        out.hits_robot1 +=
                            (0..scan.ranges.len()).filter(|&b| matches!(scan.beam(b), BeamReturn::Hit(_))).count();
                    }
                    out.trace.extend(scan.ranges.iter().map(|r| r.to_bits() as u64));
                }
            }
        }
    }
    for (i, &h) in handles.iter().enumerate() {
        out.contacts[i] = sim.contact_stats(h).total();
        out.min_clearance[i] = sim.min_clearance(h);
        let p = sim.pose(h);
        out.trace.extend([p.x.to_bits(), p.y.to_bits(), p.yaw.to_bits()]);
    }
    out
}

#[test]
fn warehouse_scenario_runs_end_to_end_and_replays_exactly() {
    let a = run(45.0);
    // Robot 1 drives up the 4.2 m cross aisle: about 63 m at ≤ 2 m/s, no contact, shelves in
    // view on both sides, about 1.7 m beside its footprint.
    let t1 = a.arrived_at[1].expect("robot 1 reaches its target");
    assert!(t1 > 31.0 && t1 < 45.0, "arrived at {t1}");
    assert_eq!(a.contacts[1], 0);
    assert!(a.min_clearance[1] > 1.0 && a.min_clearance[1] < 2.0, "{}", a.min_clearance[1]);
    assert!(a.hits_robot1 > 1000);
    // Robots 0 and 2 head diagonally through the shelf rows (there is no planner here).
    assert!(a.contacts[0] > 0 && a.contacts[2] > 0, "{:?}", a.contacts);
    // 10 Hz scans for 45 s.
    assert!(a.scans.iter().all(|&k| k == 450), "{:?}", a.scans);
    let b = run(45.0);
    assert!(a.trace == b.trace, "same scenario, same seed: identical poses and ranges");
}
