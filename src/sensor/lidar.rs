//! Casting one LiDAR sweep against the physics scene.

use super::{LaserScan, LidarNoise, NoHit, RayScene, SweepRays};
use crate::robot::LidarSpec;
use crate::world::Pose2;
use rand::{Rng, RngExt};
use rand_distr::StandardNormal;

/// The geometry and timing of a LiDAR (from the URDF's ray sensor, possibly overridden).
/// Beams are spread over `[angle_min, angle_max]` inclusive, as Gazebo's ray sensor does:
/// `angle_increment = (angle_max − angle_min)/(samples − 1)`.
#[derive(Clone, Debug, PartialEq)]
pub struct LidarConfig {
    pub frame_id: String,
    /// Laser frame pose in base_link.
    pub mount: Pose2,
    pub samples: usize,
    pub angle_min: f64,
    pub angle_max: f64,
    pub range_min: f64,
    pub range_max: f64,
    /// Sweeps per second (Hz).
    pub rate_hz: f64,
}

impl LidarConfig {
    pub fn from_spec(spec: &LidarSpec) -> Self {
        LidarConfig {
            frame_id: spec.frame.clone(),
            mount: spec.pose,
            samples: spec.samples,
            angle_min: spec.min_angle,
            angle_max: spec.max_angle,
            range_min: spec.range_min,
            range_max: spec.range_max,
            rate_hz: spec.update_rate,
        }
    }

    pub fn angle_increment(&self) -> f64 {
        if self.samples > 1 {
            (self.angle_max - self.angle_min) / (self.samples - 1) as f64
        } else {
            0.0
        }
    }

    /// Duration of one sweep (s).
    pub fn scan_time(&self) -> f64 {
        1.0 / self.rate_hz
    }
}

impl Sweep {
    /// The laser positions at the sweep's two ends, and the largest distance (m) of any beam
    /// origin of the sweep from the end position (0 without motion distortion).
    pub fn origin_spread(&self, cfg: &LidarConfig, noise: &LidarNoise) -> ((f64, f64), f64) {
        let end = self.base_end.compose(&cfg.mount);
        let pad = if noise.motion_distortion {
            let start = self.base_start.compose(&cfg.mount);
            (end.x - start.x).hypot(end.y - start.y)
        } else {
            0.0
        };
        ((end.x, end.y), pad)
    }
}

/// Where the robot was during the sweep that ends now. `base_start` is base_link's pose at
/// `end_time − scan_time` (the end of the previous sweep), `base_end` its pose at `end_time`.
/// Without motion distortion only `base_end` is used. With it, the laser frame is taken to move
/// linearly (position) and at a constant turn rate between its poses at the two ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sweep {
    pub end_time: f64,
    pub base_start: Pose2,
    pub base_end: Pose2,
}

/// Casts one sweep. `query` (the rapier query pipeline, or a [`super::BinnedScene`] built from
/// it) must exclude the scanning robot's own body (see `PhysicsSim::query_excluding`);
/// everything else it sees is hit: shelves, obstacles, walls, other robots (at their current
/// poses). `rng` is the robot's own LiDAR stream; it is drawn
/// from only when `noise` is random.
///
/// With motion distortion beam `i` (of n) is measured at `end_time − scan_time + (i+1)·scan_time/n`
/// from the laser pose interpolated between the sweep's start and end poses, so the last beam
/// is measured at `end_time`; the scan is stamped with the first beam's time.
pub fn scan<S: RayScene + ?Sized>(
    cfg: &LidarConfig,
    noise: &LidarNoise,
    query: &S,
    sweep: &Sweep,
    rng: &mut impl Rng,
) -> LaserScan {
    let n = cfg.samples;
    let inc = cfg.angle_increment();
    let scan_time = cfg.scan_time();
    let laser_end = sweep.base_end.compose(&cfg.mount);
    let (laser_start, time_increment, stamp) = if noise.motion_distortion {
        let ti = scan_time / n as f64;
        let start = sweep.base_start.compose(&cfg.mount);
        (start.interpolate(&laser_end, 1.0 / n as f64), ti, sweep.end_time - scan_time + ti)
    } else {
        (laser_end, 0.0, sweep.end_time)
    };
    let laser_prev = sweep.base_start.compose(&cfg.mount);
    // Beam i's origin moves linearly from the previous sweep's end pose (exclusive) to this
    // one's (inclusive), turning at a constant rate.
    let (dx, dy) = (laser_end.x - laser_prev.x, laser_end.y - laser_prev.y);
    let dyaw = crate::world::wrap_angle(laser_end.yaw - laser_prev.yaw);
    // Only the draws a noise model needs are taken, always in this order per beam.
    let draw_jitter = noise.angular_sigma > 0.0;
    let draw_drop = noise.dropout > 0.0;
    let draw_spur = noise.spurious > 0.0;
    let draw_range = noise.gaussian_sigma > 0.0 || noise.proportional > 0.0;
    let step = inc + if noise.motion_distortion { dyaw / n as f64 } else { 0.0 };
    let (step_sin, step_cos) = step.sin_cos();
    let inv_resolution = if noise.resolution > 0.0 { 1.0 / noise.resolution } else { 0.0 };
    // In passes over parallel arrays, each with few live values: 1. every beam's draws (the
    // order per beam is fixed); 2. the beams' origins and bearings; 3. their directions;
    // 4. the whole sweep cast at once; 5. the noise models applied to the true ranges.
    let draws: Vec<Draws> = (0..n)
        .map(|_| Draws {
            z_ang: if draw_jitter { rng.sample(StandardNormal) } else { 0.0 },
            u_drop: if draw_drop { rng.random() } else { 1.0 },
            u_spur: if draw_spur { rng.random() } else { 1.0 },
            u_spur_r: if draw_spur { rng.random() } else { 0.0 },
            z_rng: if draw_range { rng.sample(StandardNormal) } else { 0.0 },
        })
        .collect();
    // Beam i's bearing is its heading plus `angle_min + i·inc` plus its jitter, summed in that
    // order. Without jitter draws every beam's jitter is the same σ·0, so the bearings are one
    // pass over the beam indices that does not read the draws.
    let jitter = draw_jitter.then(|| (noise.angular_sigma, &draws[..]));
    let no_jitter = noise.angular_sigma * 0.0;
    let (ox, oy, bearings): (Vec<f32>, Vec<f32>, Vec<f64>) = if noise.motion_distortion {
        let t: Vec<f64> = (0..n).map(|i| beam_index(i + 1) / n as f64).collect();
        (
            t.iter().map(|t| (laser_prev.x + dx * t) as f32).collect(),
            t.iter().map(|t| (laser_prev.y + dy * t) as f32).collect(),
            beam_bearings(t.iter().map(|t| laser_prev.yaw + dyaw * t), cfg.angle_min, inc, jitter, no_jitter),
        )
    } else {
        let bearings = beam_bearings(std::iter::repeat_n(laser_end.yaw, n), cfg.angle_min, inc, jitter, no_jitter);
        (vec![laser_end.x as f32; n], vec![laser_end.y as f32; n], bearings)
    };
    // Without jitter consecutive bearings differ by a constant step: the previous direction
    // is rotated (and recomputed exactly every 32 beams) instead of evaluating sin/cos.
    let dir = if draw_jitter {
        bearings.iter().map(|b| b.sin_cos()).map(|(sin, cos)| [cos as f32, sin as f32]).collect()
    } else {
        rotated_directions(&bearings, step_sin, step_cos)
    };
    let rays = SweepRays { ox, oy, dir, bearings };
    let max = cfg.range_max as f32;
    let hits = query.cast_sweep(&rays, max);
    let ranges = hits
        .iter()
        .zip(&draws)
        .map(|(&toi, &Draws { u_drop, u_spur, u_spur_r, z_rng, .. })| {
            let truth = (toi < max).then_some(toi as f64);
            let mut r = if u_drop < noise.dropout { None } else { truth };
            if u_spur < noise.spurious {
                let hi = r.unwrap_or(cfg.range_max);
                r = Some(cfg.range_min + u_spur_r * (hi - cfg.range_min).max(0.0));
            } else if let Some(d) = r {
                let sigma = if noise.proportional > 0.0 {
                    combined_sigma(noise.gaussian_sigma, noise.proportional, d)
                } else {
                    noise.gaussian_sigma
                };
                r = Some(d + noise.bias + sigma * z_rng);
            }
            if let Some(d) = r {
                if noise.resolution > 0.0 {
                    r = Some(round_half_away(d * inv_resolution) * noise.resolution);
                }
            }
            encode(r, cfg, noise.no_hit)
        })
        .collect();
    LaserScan {
        stamp,
        frame_id: cfg.frame_id.clone(),
        angle_min: cfg.angle_min,
        angle_max: cfg.angle_max,
        angle_increment: inc,
        time_increment,
        scan_time,
        range_min: cfg.range_min,
        range_max: cfg.range_max,
        ranges,
        sensor_pose: laser_start,
        sensor_pose_end: laser_end,
    }
}

/// A beam index (or count) as f64, the value `i as f64` gives: through u32, which converts in
/// one instruction where a u64 does not (sweeps hold at most
/// [`crate::limits::MAX_LIDAR_SAMPLES`] beams).
#[inline]
fn beam_index(i: usize) -> f64 {
    debug_assert!(i <= u32::MAX as usize);
    i as u32 as f64
}

/// The beams' bearings: `heading_i + angle_min + i·inc + jitter_i`, added in that order, where
/// `headings` gives each beam's heading and `jitter_i` is σ times beam i's angular draw, or
/// `no_jitter` for every beam when there are no angular draws (`jitter` is `None`).
#[inline]
fn beam_bearings(
    headings: impl Iterator<Item = f64>,
    angle_min: f64,
    inc: f64,
    jitter: Option<(f64, &[Draws])>,
    no_jitter: f64,
) -> Vec<f64> {
    let nominal = headings.enumerate().map(|(i, h)| h + angle_min + beam_index(i) * inc);
    match jitter {
        Some((sigma, draws)) => nominal.zip(draws).map(|(b, d)| b + sigma * d.z_ang).collect(),
        None => nominal.map(|b| b + no_jitter).collect(),
    }
}

/// Beams per block of [`rotated_directions`]: each block's first direction is evaluated, the
/// others are rotated from the one before.
const ROTATED_BLOCK: usize = 32;

/// The directions `[cos, sin]` of bearings that grow by a constant step: within each block of
/// [`ROTATED_BLOCK`] beams, the first from `sin_cos` of its bearing, each next one the one
/// before rotated by the step (`s·cos δ + c·sin δ`, `c·cos δ − s·sin δ`). The whole blocks are
/// rotated side by side, one lane each, which is the same arithmetic per beam in an order
/// the compiler vectorises; the last, shorter block on its own.
fn rotated_directions(bearings: &[f64], step_sin: f64, step_cos: f64) -> Vec<[f32; 2]> {
    let n = bearings.len();
    let full = n / ROTATED_BLOCK;
    let mut dir = vec![[0f32; 2]; n];
    let (mut s, mut c): (Vec<f64>, Vec<f64>) = (0..full).map(|k| bearings[k * ROTATED_BLOCK].sin_cos()).unzip();
    for j in 0..ROTATED_BLOCK.min(n) {
        if j > 0 {
            for (s, c) in s.iter_mut().zip(c.iter_mut()) {
                let (s0, c0) = (*s, *c);
                *s = s0 * step_cos + c0 * step_sin;
                *c = c0 * step_cos - s0 * step_sin;
            }
        }
        for (k, (&s, &c)) in s.iter().zip(&c).enumerate() {
            dir[k * ROTATED_BLOCK + j] = [c as f32, s as f32];
        }
    }
    let rest = full * ROTATED_BLOCK;
    let mut last = (0.0, 1.0);
    for (i, d) in dir.iter_mut().enumerate().skip(rest) {
        let (sin, cos) = if i == rest {
            bearings[i].sin_cos()
        } else {
            let (s0, c0) = last;
            (s0 * step_cos + c0 * step_sin, c0 * step_cos - s0 * step_sin)
        };
        last = (sin, cos);
        *d = [cos as f32, sin as f32];
    }
    dir
}

/// One beam's random draws (the value a noise model does not draw for when it is off).
#[derive(Clone, Copy)]
struct Draws {
    z_ang: f64,
    u_drop: f64,
    u_spur: f64,
    u_spur_r: f64,
    z_rng: f64,
}

/// σ of range noise with a range-proportional part. Kept out of line so that the beam loop
/// branches around it (no square root per beam when there is no proportional part).
#[inline(never)]
fn combined_sigma(gaussian: f64, proportional: f64, d: f64) -> f64 {
    (gaussian * gaussian + (proportional * d).powi(2)).sqrt()
}

/// `x.round()` (half away from zero) for |x| < 2^52 without a libm call: truncation of
/// `|x| + 0.5`.
#[inline]
fn round_half_away(x: f64) -> f64 {
    let t = ((x.abs() + 0.5) as i64) as f64;
    if x < 0.0 {
        -t
    } else {
        t
    }
}

fn encode(r: Option<f64>, cfg: &LidarConfig, no_hit: NoHit) -> f32 {
    match r {
        Some(d) if d >= cfg.range_min && d <= cfg.range_max => d as f32,
        Some(d) if d < cfg.range_min => match no_hit {
            NoHit::Inf => f32::NEG_INFINITY,
            NoHit::Nan => f32::NAN,
            NoHit::MaxRange => 0.0,
        },
        _ => match no_hit {
            NoHit::Inf => f32::INFINITY,
            NoHit::Nan => f32::NAN,
            NoHit::MaxRange => cfg.range_max as f32,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotated_directions_are_the_serial_rotation_bit_for_bit() {
        for n in [1usize, 2, 31, 32, 33, 64, 100, 720, 1081] {
            let inc = std::f64::consts::TAU / n as f64 + 1e-4;
            let (step_sin, step_cos) = inc.sin_cos();
            let bearings: Vec<f64> = (0..n).map(|i| -2.9 + i as f64 * inc).collect();
            // Beam by beam, as the definition reads: every 32nd evaluated, the others rotated.
            let mut last = (0.0, 1.0);
            let serial: Vec<[f32; 2]> = bearings
                .iter()
                .enumerate()
                .map(|(i, &b)| {
                    let (s, c) = if i % ROTATED_BLOCK == 0 {
                        b.sin_cos()
                    } else {
                        (last.0 * step_cos + last.1 * step_sin, last.1 * step_cos - last.0 * step_sin)
                    };
                    last = (s, c);
                    [c as f32, s as f32]
                })
                .collect();
            let blocked = rotated_directions(&bearings, step_sin, step_cos);
            let bits = |v: &[[f32; 2]]| v.iter().flat_map(|d| [d[0].to_bits(), d[1].to_bits()]).collect::<Vec<_>>();
            assert_eq!(bits(&blocked), bits(&serial), "n = {n}");
            // And the rotation stays on the true directions.
            for (d, b) in blocked.iter().zip(&bearings) {
                assert!((d[0] as f64 - b.cos()).abs() < 1e-6 && (d[1] as f64 - b.sin()).abs() < 1e-6);
            }
        }
    }
}
