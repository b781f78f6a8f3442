//! The per-sweep polar z-buffer scene gives exactly the ranges of the rapier query pipeline.

use orion_sim::control::{TrackerParams, WaypointTracker};
use orion_sim::physics::{PhysicsConfig, PhysicsSim};
use orion_sim::robot::load_robot;
use orion_sim::sensor::{LidarConfig, LidarNoise, LidarUnit, NoHit};
use orion_sim::world::{load_world, Pose2};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

#[test]
fn binned_scene_ranges_equal_the_query_pipeline_bit_for_bit() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let world = load_world(&root.join("worlds/warehouse_70x60.toml")).unwrap();
    let model = load_robot(&root.join("robots/amr.urdf")).unwrap();
    let mut sim = PhysicsSim::new(&world, PhysicsConfig::default());
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    // Robots anywhere clear, some right beside shelves and beside each other.
    let mut poses: Vec<Pose2> = Vec::new();
    while poses.len() < 14 {
        let (x, y) = (rng.random_range(1.0..69.0), rng.random_range(1.0..59.0));
        if world.is_clear(x, y, 0.45) && poses.iter().all(|p| (p.x - x).hypot(p.y - y) > 0.9) {
            poses.push(Pose2::new(x, y, rng.random_range(-3.1..3.1)));
        }
    }
    let handles: Vec<_> = poses.iter().map(|p| sim.add_robot(&model, *p)).collect();
    let mut cfg = LidarConfig::from_spec(&model.lidar);
    cfg.range_max = 20.0;
    let noises = [
        LidarNoise::none(),
        LidarNoise {
            gaussian_sigma: 0.01,
            angular_sigma: 0.003,
            dropout: 0.01,
            spurious: 0.01,
            no_hit: NoHit::Inf,
            motion_distortion: true,
            ..LidarNoise::none()
        },
        // The shipped scenarios' kind: motion distortion and range noise, no angular jitter
        // (the scene then casts index ranges of beams instead of bearing bins).
        LidarNoise {
            gaussian_sigma: 0.01,
            dropout: 0.005,
            no_hit: NoHit::Inf,
            motion_distortion: true,
            ..LidarNoise::none()
        },
    ];
    let mut binned: Vec<LidarUnit> = Vec::new();
    let mut piped: Vec<LidarUnit> = Vec::new();
    for (i, p) in poses.iter().enumerate() {
        let noise = noises[i % noises.len()];
        binned.push(LidarUnit::new(cfg.clone(), noise, 3, i, 0.0, *p));
        piped.push(LidarUnit::new(cfg.clone(), noise, 3, i, 0.0, *p));
    }
    let tracker = WaypointTracker::new(TrackerParams::for_drive(&model.drive, 0.5));
    let goals: Vec<(f64, f64)> =
        (0..poses.len()).map(|_| (rng.random_range(0.0..70.0), rng.random_range(0.0..60.0))).collect();
    let (mut beams, mut hits) = (0usize, 0usize);
    for _ in 0..150 {
        for (i, &h) in handles.iter().enumerate() {
            let c = tracker.command(&sim.pose(h), goals[i]);
            sim.set_command(h, c.v, c.omega);
        }
        sim.step();
        if binned[0].due(sim.time()) {
            sim.sync_queries();
            for (i, &h) in handles.iter().enumerate() {
                let a = binned[i].scan(&sim, h);
                let b = piped[i].scan_with_pipeline(&sim, h);
                for (k, (ra, rb)) in a.ranges.iter().zip(&b.ranges).enumerate() {
                    assert_eq!(ra.to_bits(), rb.to_bits(), "robot {i} beam {k} at t {}: {ra} vs {rb}", sim.time());
                }
                beams += a.ranges.len();
                hits += a.ranges.iter().filter(|r| r.is_finite()).count();
            }
        }
    }
    assert!(beams > 100_000 && hits > beams / 2, "{hits} hits of {beams} beams");
}
