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
    // Robots anywhere clear, some right beside shelves and beside each other.
    let (beams, hits) = compare_scans(7, 14, (1.0, 69.0), (1.0, 59.0), 0.9, 0);
    assert!(beams > 100_000 && hits > beams / 2, "{hits} hits of {beams} beams");
}

/// A crowd: 48 robots within 18 m × 16 m, most seeing a dozen others at a few metres, at every
/// heading (rotated boxes, cast over beam ranges in each box's frame), a quarter of them
/// standing still.
#[test]
fn binned_scene_ranges_equal_the_query_pipeline_in_a_crowd() {
    let (beams, hits) = compare_scans(11, 48, (26.0, 44.0), (22.0, 38.0), 0.9, 4);
    assert!(beams > 300_000 && hits > beams * 3 / 4, "{hits} hits of {beams} beams");
}

/// Runs `count` robots (placed clear of shelves in the box `xs` × `ys`, at least `apart` m
/// from each other; every `still`-th one standing) for 150 physics steps in the 70 m × 60 m
/// warehouse, and checks every sweep of the binned scene against the query pipeline's, bit
/// for bit. Returns the beams compared and how many of them hit.
fn compare_scans(seed: u64, count: usize, xs: (f64, f64), ys: (f64, f64), apart: f64, still: usize) -> (usize, usize) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let world = load_world(&root.join("worlds/warehouse_70x60.toml")).unwrap();
    let model = load_robot(&root.join("robots/amr.urdf")).unwrap();
    let mut sim = PhysicsSim::new(&world, PhysicsConfig::default());
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut poses: Vec<Pose2> = Vec::new();
    let mut tries = 0;
    while poses.len() < count {
        tries += 1;
        assert!(tries < 1_000_000, "only {} robots fit", poses.len());
        let (x, y) = (rng.random_range(xs.0..xs.1), rng.random_range(ys.0..ys.1));
        if world.is_clear(x, y, 0.45) && poses.iter().all(|p| (p.x - x).hypot(p.y - y) > apart) {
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
    let goals: Vec<(f64, f64)> = (0..poses.len())
        .map(|i| match still {
            s if s > 0 && i % s == 0 => (poses[i].x, poses[i].y),
            _ => (rng.random_range(0.0..70.0), rng.random_range(0.0..60.0)),
        })
        .collect();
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
    (beams, hits)
}
