//! Differential-drive actuation: commanded (v, ω) → wheel rim speeds → limited → body velocity.
//!
//! The model, per physics step of length `dt`:
//! 1. Inverse kinematics: `left = v − ω·b/2`, `right = v + ω·b/2` (rim speeds, m/s; b = wheel
//!    separation).
//! 2. Wheel-speed clamp: if either target exceeds `max_wheel_speed`, *both* are scaled by the
//!    same factor, so the commanded curvature ω/v is kept (a robot asked to turn while at top
//!    speed slows down instead of driving straighter).
//! 3. Rate limit: each wheel's rim speed moves towards its target by at most
//!    `max_wheel_accel·dt` (gazebo_ros_diff_drive applies `max_wheel_acceleration` per wheel the
//!    same way; during acceleration the curvature may therefore differ from the command).
//! 4. Forward kinematics: `v = (left + right)/2`, `ω = (right − left)/b`, applied to the body
//!    along its heading (no lateral slip: the wheels' non-holonomic constraint).

use crate::robot::DriveSpec;

/// The wheels' current rim speeds (m/s): the drive's dynamic state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WheelState {
    pub left: f64,
    pub right: f64,
}

impl WheelState {
    /// Body velocity `(v, ω)` produced by these wheel speeds.
    pub fn body_velocity(&self, spec: &DriveSpec) -> (f64, f64) {
        ((self.left + self.right) / 2.0, (self.right - self.left) / spec.wheel_separation)
    }
}

/// Steps 1–2: rim-speed targets for a command, clamped to the wheel-speed limit with the
/// curvature kept.
pub fn wheel_targets(spec: &DriveSpec, v: f64, omega: f64) -> (f64, f64) {
    let half = spec.wheel_separation / 2.0;
    let (mut l, mut r) = (v - omega * half, v + omega * half);
    if !(l.is_finite() && r.is_finite()) {
        return (0.0, 0.0);
    }
    let peak = l.abs().max(r.abs());
    if peak > spec.max_wheel_speed {
        let k = spec.max_wheel_speed / peak;
        l *= k;
        r *= k;
    }
    (l, r)
}

/// Steps 1–4: advances `wheels` by `dt` towards the command and returns the body velocity
/// `(v, ω)` to apply for this step.
pub fn actuate(spec: &DriveSpec, wheels: &mut WheelState, v: f64, omega: f64, dt: f64) -> (f64, f64) {
    let (tl, tr) = wheel_targets(spec, v, omega);
    let dmax = spec.max_wheel_accel * dt;
    let step = |cur: f64, target: f64| cur + (target - cur).clamp(-dmax, dmax);
    wheels.left = step(wheels.left, tl);
    wheels.right = step(wheels.right, tr);
    wheels.body_velocity(spec)
}
