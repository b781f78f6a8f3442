//! The simulator tags a URDF `<gazebo>` block or an SDF model shares: the differential-drive
//! `<plugin>` and the LiDAR `<sensor>`, in both the Gazebo classic (gazebo_ros) and the gz-sim
//! spelling.
//!
//! Diff-drive plugins:
//! - gazebo_ros (`libgazebo_ros_diff_drive.so`, ROS 1 camelCase names too): `left_joint`,
//!   `right_joint`, `wheel_separation`, `wheel_diameter`, `max_wheel_acceleration` (rim, m/s²;
//!   0 = unlimited), `max_wheel_torque`.
//! - gz-sim (`gz-sim-diff-drive-system`, `gz::sim::systems::DiffDrive`; the older
//!   `ignition-gazebo-diff-drive-system` too): `left_joint`, `right_joint` (the first of each
//!   is the wheel), `wheel_separation`, `wheel_radius`, `max_linear_velocity` (else
//!   `max_velocity`), `max_linear_acceleration` (else `max_acceleration`). Both wheels at the
//!   rim speed give the linear speed, so the linear limits are the rim limits here; the angular
//!   limits are not modelled (the turn rate follows from the rim speed and the separation).
//!
//! LiDAR sensors: `type` `ray` / `gpu_ray` (classic) or `lidar` / `gpu_lidar` (gz-sim), with a
//! `<ray>` or a `<lidar>` element: `scan/horizontal/{samples, min_angle, max_angle}`,
//! `range/{min, max, resolution}`, `noise/{type, mean, stddev}`; `update_rate` beside it.

use crate::error::{InputError, InputResult};
use std::path::Path;

/// The sensor types read as a planar LiDAR.
pub const LIDAR_TYPES: &[&str] = &["ray", "gpu_ray", "lidar", "gpu_lidar"];

/// LiDAR update rate when the sensor gives none (Hz).
pub const DEFAULT_LIDAR_HZ: f64 = 10.0;

pub(crate) fn child<'a, 'i>(node: roxmltree::Node<'a, 'i>, name: &str) -> Option<roxmltree::Node<'a, 'i>> {
    node.children().find(|c| c.has_tag_name(name))
}

pub(crate) fn child_text(node: roxmltree::Node, name: &str) -> Option<String> {
    child(node, name).map(|c| c.text().unwrap_or("").trim().to_string())
}

/// A diff-drive plugin element?
pub(crate) fn is_diff_drive(n: &roxmltree::Node) -> bool {
    n.has_tag_name("plugin")
        && (n.attribute("filename").is_some_and(|f| f.contains("diff_drive") || f.contains("diff-drive"))
            || n.attribute("name").is_some_and(|f| f.ends_with("systems::DiffDrive")))
}

/// A LiDAR sensor element?
pub(crate) fn is_lidar(n: &roxmltree::Node) -> bool {
    n.has_tag_name("sensor") && n.attribute("type").is_some_and(|t| LIDAR_TYPES.contains(&t))
}

/// What a diff-drive plugin says; `None` = not given.
#[derive(Clone, Debug, Default)]
pub(crate) struct DrivePlugin {
    /// `gazebo/plugin[libgazebo_ros_diff_drive]`-style prefix for messages.
    pub label: String,
    pub left_joint: Option<String>,
    pub right_joint: Option<String>,
    pub wheel_separation: Option<f64>,
    pub wheel_radius: Option<f64>,
    /// Rim speed limit (m/s).
    pub max_wheel_speed: Option<f64>,
    /// Rim acceleration limit (m/s²); infinite = unlimited.
    pub max_wheel_accel: Option<f64>,
    pub max_wheel_torque: Option<f64>,
    /// Which names the limits were looked up under (for the defaults' reasons).
    pub gz: bool,
}

/// The label of a plugin in messages: `{prefix}plugin[FILE]` (FILE without a `.so`).
fn plugin_label(prefix: &str, n: &roxmltree::Node) -> String {
    let f = n.attribute("filename").unwrap_or("diff_drive");
    format!("{prefix}plugin[{}]", f.strip_suffix(".so").unwrap_or(f))
}

/// Reads a diff-drive plugin; `prefix` locates it in messages (`gazebo/`, `model[x]/`).
pub(crate) fn read_drive_plugin(path: &Path, n: roxmltree::Node, prefix: &str) -> InputResult<DrivePlugin> {
    let label = plugin_label(prefix, &n);
    let gz = n.attribute("filename").is_some_and(|f| f.contains("gz-sim") || f.contains("ignition-gazebo"))
        || n.attribute("name").is_some_and(|f| f.ends_with("systems::DiffDrive"));
    let text = |names: &[&str]| names.iter().find_map(|name| child_text(n, name));
    let num = |names: &[&str]| -> InputResult<Option<f64>> {
        let Some((name, t)) = names.iter().find_map(|name| child_text(n, name).map(|t| (*name, t))) else {
            return Ok(None);
        };
        match t.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Some(v)),
            _ => Err(InputError::new(path, format!("{label}/{name}: expected a number, got \"{t}\""))),
        }
    };
    let positive = |name: &str, v: Option<f64>| -> InputResult<Option<f64>> {
        match v {
            Some(x) if x <= 0.0 => {
                Err(InputError::new(path, format!("{label}/{name}: must be positive, got {}", crate::error::num(x))))
            }
            _ => Ok(v),
        }
    };
    let wheel_separation = positive("wheel_separation", num(&["wheel_separation", "wheelSeparation"])?)?;
    let wheel_radius = match positive("wheel_radius", num(&["wheel_radius"])?)? {
        Some(r) => Some(r),
        None => positive("wheel_diameter", num(&["wheel_diameter", "wheelDiameter"])?)?.map(|d| d / 2.0),
    };
    let max_wheel_speed = match positive("max_linear_velocity", num(&["max_linear_velocity"])?)? {
        Some(v) => Some(v),
        None => positive("max_velocity", num(&["max_velocity"])?)?,
    };
    let max_wheel_accel = match num(&["max_linear_acceleration", "max_acceleration"])? {
        Some(a) => Some(positive("max_linear_acceleration", Some(a))?.unwrap()),
        None => match num(&["max_wheel_acceleration", "wheelAcceleration"])? {
            Some(a) if a < 0.0 => {
                return Err(InputError::new(path, format!("{label}/max_wheel_acceleration: must not be negative")))
            }
            // 0 means "no limit" in gazebo_ros_diff_drive.
            Some(0.0) => Some(f64::INFINITY),
            other => other,
        },
    };
    let max_wheel_torque = num(&["max_wheel_torque", "wheelTorque"])?;
    Ok(DrivePlugin {
        label: label.clone(),
        left_joint: text(&["left_joint", "leftJoint"]),
        right_joint: text(&["right_joint", "rightJoint"]),
        wheel_separation,
        wheel_radius,
        max_wheel_speed,
        max_wheel_accel,
        max_wheel_torque,
        gz,
    })
}

impl DrivePlugin {
    /// Why a speed default was needed, for [`super::RobotModel::defaults_used`].
    pub fn speed_default_reason(plugin: Option<&DrivePlugin>) -> String {
        match plugin {
            Some(p) if p.gz => {
                "no <max_linear_velocity> in the diff-drive plugin, no <limit velocity> on the wheel joints"
            }
            _ => "no <limit velocity> on the wheel joints",
        }
        .to_string()
    }

    pub fn accel_default_reason(plugin: Option<&DrivePlugin>) -> String {
        match plugin {
            Some(p) if p.gz => "no <max_linear_acceleration> in the diff-drive plugin",
            Some(_) => "no <max_wheel_acceleration> in the diff-drive plugin",
            None => "no diff-drive plugin",
        }
        .to_string()
    }
}

/// A LiDAR sensor's values, without its pose.
#[derive(Clone, Debug)]
pub(crate) struct SensorFields {
    pub update_rate: f64,
    pub samples: usize,
    pub min_angle: f64,
    pub max_angle: f64,
    pub range_min: f64,
    pub range_max: f64,
    pub range_resolution: f64,
    pub noise_mean: f64,
    pub noise_stddev: f64,
    /// `update_rate=10.0 Hz (...)` when the rate was defaulted.
    pub defaults_used: Vec<String>,
}

impl SensorFields {
    /// The LiDAR these values describe, mounted on `frame` at `pose` and `height` (m).
    pub fn spec(&self, frame: String, pose: crate::world::Pose2, height: f64) -> super::LidarSpec {
        super::LidarSpec {
            frame,
            pose,
            height,
            update_rate: self.update_rate,
            samples: self.samples,
            min_angle: self.min_angle,
            max_angle: self.max_angle,
            range_min: self.range_min,
            range_max: self.range_max,
            range_resolution: self.range_resolution,
            noise_mean: self.noise_mean,
            noise_stddev: self.noise_stddev,
        }
    }
}

/// Reads a LiDAR `<sensor>`; `here` locates it in messages (`gazebo[reference=x]/sensor`).
pub(crate) fn read_sensor(path: &Path, sensor: roxmltree::Node, here: &str) -> InputResult<SensorFields> {
    let err = |m: String| InputError::new(path, m);
    let elem = if child(sensor, "ray").is_some() {
        "ray"
    } else if child(sensor, "lidar").is_some() {
        "lidar"
    } else {
        return Err(err(format!("{here}: no <lidar> (or <ray>) element")));
    };
    let at = |p: &[&str]| -> Option<String> {
        let mut n = sensor;
        for name in p {
            n = child(n, name)?;
        }
        Some(n.text().unwrap_or("").trim().to_string())
    };
    let num = |p: &[&str], required: bool| -> InputResult<Option<f64>> {
        match at(p) {
            None if required => Err(err(format!("{here}/{}: missing", p.join("/")))),
            None => Ok(None),
            Some(t) => t
                .parse::<f64>()
                .map(Some)
                .map_err(|_| err(format!("{here}/{}: expected a number, got \"{t}\"", p.join("/")))),
        }
    };
    let samples = num(&[elem, "scan", "horizontal", "samples"], true)?.unwrap();
    if samples < 1.0 || samples.fract() != 0.0 {
        return Err(err(format!("{here}/{elem}/scan/horizontal/samples: must be a positive integer, got {samples}")));
    }
    let min_angle = num(&[elem, "scan", "horizontal", "min_angle"], true)?.unwrap();
    let max_angle = num(&[elem, "scan", "horizontal", "max_angle"], true)?.unwrap();
    if !(min_angle.is_finite() && max_angle.is_finite()) {
        return Err(err(format!("{here}/{elem}/scan/horizontal: min_angle and max_angle must be finite numbers")));
    }
    if max_angle < min_angle {
        return Err(err(format!(
            "{here}/{elem}/scan/horizontal: max_angle ({max_angle}) is below min_angle ({min_angle})"
        )));
    }
    let range_min = num(&[elem, "range", "min"], true)?.unwrap();
    let range_max = num(&[elem, "range", "max"], true)?.unwrap();
    if !(range_min >= 0.0 && range_max > range_min && range_max.is_finite()) {
        return Err(err(format!("{here}/{elem}/range: need 0 <= min < max, got min {range_min}, max {range_max}")));
    }
    let range_resolution = num(&[elem, "range", "resolution"], false)?.unwrap_or(0.0);
    let mut defaults_used = Vec::new();
    let update_rate = match num(&["update_rate"], false)? {
        Some(r) => r,
        None => {
            defaults_used.push(format!("lidar update_rate={DEFAULT_LIDAR_HZ:?} Hz (no <update_rate> in the sensor)"));
            DEFAULT_LIDAR_HZ
        }
    };
    if update_rate.is_nan() || update_rate <= 0.0 {
        return Err(err(format!("{here}/update_rate: must be positive, got {update_rate}")));
    }
    let (mut noise_mean, mut noise_stddev) = (0.0, 0.0);
    if let Some(noise) = child(sensor, elem).and_then(|r| child(r, "noise")) {
        let kind =
            child_text(noise, "type").or_else(|| noise.attribute("type").map(str::to_string)).unwrap_or_default();
        if kind != "gaussian" && kind != "none" {
            return Err(err(format!("{here}/{elem}/noise/type: expected \"gaussian\" or \"none\", got \"{kind}\"")));
        }
        if kind == "gaussian" {
            noise_mean = num(&[elem, "noise", "mean"], false)?.unwrap_or(0.0);
            noise_stddev = num(&[elem, "noise", "stddev"], false)?.unwrap_or(0.0);
            if !(noise_stddev >= 0.0 && noise_stddev.is_finite() && noise_mean.is_finite()) {
                return Err(err(format!("{here}/{elem}/noise: stddev must be a finite number >= 0 and mean finite")));
            }
        }
    }
    Ok(SensorFields {
        update_rate,
        samples: samples as usize,
        min_angle,
        max_angle,
        range_min,
        range_max,
        range_resolution,
        noise_mean,
        noise_stddev,
        defaults_used,
    })
}
