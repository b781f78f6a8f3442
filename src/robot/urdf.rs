//! URDF → [`RobotModel`]: links and joints through urdf-rs, `<gazebo>` tags through roxmltree
//! (urdf-rs drops unknown top-level tags, so the plugin and sensor blocks are read separately).
//! A file using xacro (its namespace, `${…}` or `$(…)`) is first expanded to plain URDF by
//! [`super::xacro`]. The plugin and sensor tags may be gazebo_ros or gz-sim ones (see
//! [`super::gazebo`]).
//!
//! Sources of each value, in order of preference:
//! - footprint: the first box, cylinder or sphere `<collision>` of `base_link` (or of the root
//!   link when there is no `base_link`), projected onto the floor; a mesh is an error.
//! - wheel joints: the plugin's `<left_joint>`/`<right_joint>` (ROS 1: `leftJoint`/`rightJoint`),
//!   else the two `continuous` joints, left = larger y.
//! - wheel separation / radius: the plugin's `<wheel_separation>` / `<wheel_diameter>`
//!   (ROS 1: `wheelSeparation` / `wheelDiameter`; gz-sim: `<wheel_radius>`), else the wheel joints' y distance and the
//!   wheel links' cylinder radius.
//! - top speed: gz-sim's `<max_linear_velocity>`, else the smaller wheel joint `<limit velocity>`
//!   (rad/s) × radius, else [`DEFAULT_MAX_SPEED`]. Acceleration: `<max_wheel_acceleration>`
//!   (ROS 1: `wheelAcceleration`; gz-sim: `<max_linear_acceleration>`), else
//!   [`DEFAULT_MAX_WHEEL_ACCEL`]; 0 in a gazebo_ros plugin means "unlimited" there and here.
//!   Every default taken is listed in [`RobotModel::defaults_used`].
//! - LiDAR: the `<gazebo reference="LINK">` holding a `<sensor type="ray">` (or `gpu_ray`,
//!   `lidar`, `gpu_lidar`, with a `<ray>` or a gz-sim `<lidar>` element);
//!   its pose is LINK's pose in base_link through the joint chain, composed with the sensor's
//!   `<pose>`. `samples`, `min_angle`, `max_angle`, `range/min`, `range/max` are required;
//!   `update_rate` defaults to 10 Hz, `range/resolution` to 0, the noise to none.

use super::gazebo::{self, DrivePlugin};
use super::model::{DriveSpec, Footprint, LidarSpec, RobotModel, DEFAULT_MAX_SPEED, DEFAULT_MAX_WHEEL_ACCEL};
use crate::error::{InputError, InputResult};
use crate::world::Pose2;
use std::path::Path;
use urdf_rs::{Geometry, JointType, Robot};

/// Reads a URDF file into a [`RobotModel`]. Errors name the file and the element.
pub fn load_robot(path: &Path) -> InputResult<RobotModel> {
    let text = std::fs::read_to_string(path).map_err(|e| InputError::new(path, format!("cannot read URDF: {e}")))?;
    parse_robot(path, &text)
}

/// Deepest element nesting a URDF may have (real ones nest a handful of levels).
pub use crate::limits::MAX_XML_DEPTH;

/// Parses XML text and bounds its nesting (the URDF reader and the xacro expander recurse per
/// element).
pub(crate) fn parse_xml<'a>(path: &Path, text: &'a str) -> InputResult<roxmltree::Document<'a>> {
    let doc =
        roxmltree::Document::parse(text).map_err(|e| InputError::new(path, format!("not well-formed XML: {e}")))?;
    let mut depth = vec![0u32; doc.descendants().count() + 1];
    for n in doc.descendants() {
        let d = n.parent().map_or(0, |p| depth[p.id().get_usize()] + 1);
        depth[n.id().get_usize()] = d;
        if d as usize > MAX_XML_DEPTH {
            return Err(InputError::new(path, format!("elements nest deeper than {MAX_XML_DEPTH} levels")));
        }
    }
    Ok(doc)
}

/// Parses URDF text; `path` names the source in errors and in [`RobotModel::source`] (and is
/// where xacro includes are resolved from).
pub fn parse_robot(path: &Path, text: &str) -> InputResult<RobotModel> {
    let parts = UrdfParts::parse(path, text)?;
    let doc = roxmltree::Document::parse(&parts.text)
        .map_err(|e| InputError::new(path, format!("not well-formed XML: {e}")))?;
    let root = doc.root_element();
    let mut defaults_used = parts.defaults_used.clone();
    // The diff-drive plugin, if any.
    let plugin = root
        .children()
        .filter(|n| n.has_tag_name("gazebo"))
        .flat_map(|g| g.children())
        .find(gazebo::is_diff_drive)
        .map(|p| gazebo::read_drive_plugin(path, p, "gazebo/"))
        .transpose()?;
    let drive = parts.drive(path, plugin.as_ref(), &mut defaults_used)?;
    let lidar = parse_lidar(path, &root, &parts.robot, &parts.base, &mut defaults_used)?;
    Ok(RobotModel {
        name: parts.robot.name.clone(),
        source: path.to_path_buf(),
        gazebo_model: None,
        footprint: parts.footprint,
        mass: parts.mass,
        drive,
        lidar,
        defaults_used,
        overrides: Vec::new(),
    })
}

/// What a URDF says by itself: links, joints, footprint, mass (the part shared by a URDF with
/// `<gazebo>` tags and a URDF paired with an SDF model).
pub(crate) struct UrdfParts {
    /// The URDF file.
    pub path: std::path::PathBuf,
    pub robot: Robot,
    /// The plain URDF text (xacro expanded).
    pub text: String,
    /// The base link's name (`base_link`, else the root link).
    pub base: String,
    pub footprint: Footprint,
    pub mass: f64,
    pub defaults_used: Vec<String>,
}

impl UrdfParts {
    pub fn parse(path: &Path, text: &str) -> InputResult<UrdfParts> {
        let doc = parse_xml(path, text)?;
        let root = doc.root_element();
        if !root.has_tag_name("robot") {
            return Err(InputError::new(
                path,
                format!("root element is <{}>, expected <robot>", root.tag_name().name()),
            ));
        }
        let text = if super::xacro::uses_xacro(text) {
            super::xacro::expand_document(path, &doc, &[])?
        } else {
            text.to_string()
        };
        let robot = urdf_rs::read_from_string(&text)
            .map_err(|e| InputError::new(path, format!("not a valid URDF: {}", e.to_string().replace('\n', " "))))?;
        let err = |m: String| InputError::new(path, m);

        let base = if robot.links.iter().any(|l| l.name == "base_link") {
            "base_link".to_string()
        } else {
            root_link(&robot).ok_or_else(|| err("no link found (expected <link name=\"base_link\">)".into()))?
        };
        let base_link = robot.links.iter().find(|l| l.name == base).expect("base link exists");
        let footprint = base_link
            .collision
            .iter()
            .find_map(|c| {
                let offset = Pose2::new(c.origin.xyz[0], c.origin.xyz[1], c.origin.rpy[2]);
                match &c.geometry {
                    Geometry::Box { size } => Some(Footprint::Rect { offset, size_x: size[0], size_y: size[1] }),
                    Geometry::Cylinder { radius, .. } | Geometry::Sphere { radius } => {
                        Some(Footprint::Circle { offset, radius: *radius })
                    }
                    Geometry::Capsule { radius, .. } => Some(Footprint::Circle { offset, radius: *radius }),
                    Geometry::Mesh { .. } => None,
                }
            })
            .ok_or_else(|| {
                err(format!("link[{base}]/collision: needs a <box>, <cylinder> or <sphere> geometry for the footprint"))
            })?;
        check_footprint(path, &format!("link[{base}]/collision/geometry"), &footprint)?;
        if let Some(l) =
            robot.links.iter().find(|l| !(l.inertial.mass.value.is_finite() && l.inertial.mass.value >= 0.0))
        {
            return Err(err(format!(
                "link \"{}\": inertial mass must be a finite number >= 0, got {}",
                l.name, l.inertial.mass.value
            )));
        }
        let mut defaults_used = Vec::new();
        let mut mass: f64 = robot.links.iter().map(|l| l.inertial.mass.value).sum();
        if mass <= 0.0 || !mass.is_finite() {
            mass = 1.0;
            defaults_used.push("mass=1.0 kg (no <inertial> mass on any link)".to_string());
        }
        Ok(UrdfParts { path: path.to_path_buf(), robot, text, base, footprint, mass, defaults_used })
    }

    /// The drive from the URDF's joints and `plugin` (found in `plugin_path`: the URDF, or the
    /// SDF model paired with it).
    pub fn drive(
        &self,
        plugin_path: &Path,
        plugin: Option<&DrivePlugin>,
        defaults_used: &mut Vec<String>,
    ) -> InputResult<DriveSpec> {
        let robot = &self.robot;
        let err = |m: String| InputError::new(plugin_path, m);
        let label = plugin.map_or("gazebo/plugin".to_string(), |p| p.label.clone());
        let find_joint = |name: &str, field: &str| -> InputResult<&urdf_rs::Joint> {
            robot.joints.iter().find(|j| j.name == name).ok_or_else(|| {
                err(format!("{label}/{field}: no joint named \"{name}\"{}", self.joint_hint(plugin_path)))
            })
        };
        let (left, right) = match (
            plugin.and_then(|p| p.left_joint.clone()),
            plugin.and_then(|p| p.right_joint.clone()),
        ) {
            (Some(l), Some(r)) => (find_joint(&l, "left_joint")?, find_joint(&r, "right_joint")?),
            _ => {
                let wheels: Vec<&urdf_rs::Joint> =
                    robot.joints.iter().filter(|j| j.joint_type == JointType::Continuous).collect();
                if wheels.len() != 2 {
                    return Err(err(format!(
                        "joint: expected two continuous wheel joints (or <left_joint>/<right_joint> in the diff-drive plugin), found {}",
                        wheels.len()
                    )));
                }
                if wheels[0].origin.xyz[1] >= wheels[1].origin.xyz[1] {
                    (wheels[0], wheels[1])
                } else {
                    (wheels[1], wheels[0])
                }
            }
        };
        let wheel_radius_of = |j: &urdf_rs::Joint| -> Option<f64> {
            let link = robot.links.iter().find(|l| l.name == j.child.link)?;
            link.collision.iter().find_map(|c| match c.geometry {
                Geometry::Cylinder { radius, .. } => Some(radius),
                _ => None,
            })
        };
        let wheel_separation = match plugin.and_then(|p| p.wheel_separation) {
            Some(s) => s,
            None => (left.origin.xyz[1] - right.origin.xyz[1]).abs(),
        };
        if !(wheel_separation > 0.0 && wheel_separation.is_finite()) {
            return Err(err(format!(
                "{label}/wheel_separation (or the wheel joint origins): must be positive, got {wheel_separation}"
            )));
        }
        let wheel_radius = match plugin.and_then(|p| p.wheel_radius) {
            Some(r) => r,
            None => wheel_radius_of(left).or_else(|| wheel_radius_of(right)).ok_or_else(|| {
                InputError::new(
                    &self.path,
                    format!(
                        "link[{}]/collision: no <cylinder> to take the wheel radius from (or give <wheel_diameter> / <wheel_radius> in the diff-drive plugin)",
                        left.child.link
                    ),
                )
            })?,
        };
        // urdf-rs reads an absent <limit> (or velocity attribute) as 0; an explicit one must be
        // a positive finite number, so the text is checked.
        for j in [left, right] {
            if let Some(v) = self.explicit_velocity_limit(&j.name) {
                if !(v.is_finite() && v > 0.0) {
                    return Err(InputError::new(
                        &self.path,
                        format!(
                            "joint \"{}\"/limit/velocity: a wheel's velocity limit must be a positive number (rad/s), got {}",
                            j.name,
                            crate::error::num(v)
                        ),
                    ));
                }
            }
        }
        let limit_of =
            |j: &urdf_rs::Joint| (j.limit.velocity.is_finite() && j.limit.velocity > 0.0).then_some(j.limit.velocity);
        let max_wheel_speed = match (plugin.and_then(|p| p.max_wheel_speed), limit_of(left), limit_of(right)) {
            (Some(v), _, _) => v,
            (None, Some(a), Some(b)) => a.min(b) * wheel_radius,
            (None, Some(a), None) | (None, None, Some(a)) => a * wheel_radius,
            (None, None, None) => {
                defaults_used.push(format!(
                    "max_wheel_speed={DEFAULT_MAX_SPEED:?} m/s ({})",
                    DrivePlugin::speed_default_reason(plugin)
                ));
                DEFAULT_MAX_SPEED
            }
        };
        let max_wheel_accel = match plugin.and_then(|p| p.max_wheel_accel) {
            Some(a) => a,
            None => {
                defaults_used.push(format!(
                    "max_wheel_accel={DEFAULT_MAX_WHEEL_ACCEL:?} m/s² ({})",
                    DrivePlugin::accel_default_reason(plugin)
                ));
                DEFAULT_MAX_WHEEL_ACCEL
            }
        };
        let max_wheel_torque = plugin.and_then(|p| p.max_wheel_torque);
        Ok(DriveSpec { wheel_separation, wheel_radius, max_wheel_speed, max_wheel_accel, max_wheel_torque })
    }

    /// The `velocity` attribute of joint `name`'s `<limit>` as written (NaN when it does not
    /// parse), or `None` when the text has none.
    fn explicit_velocity_limit(&self, name: &str) -> Option<f64> {
        let doc = roxmltree::Document::parse(&self.text).ok()?;
        let joint = doc.descendants().find(|n| n.has_tag_name("joint") && n.attribute("name") == Some(name))?;
        let v = joint.children().find(|n| n.has_tag_name("limit"))?.attribute("velocity")?;
        Some(v.trim().parse::<f64>().unwrap_or(f64::NAN))
    }

    /// Where the joints a plugin names are looked up, for a message (when the plugin is in
    /// another file).
    fn joint_hint(&self, plugin_path: &Path) -> String {
        if plugin_path == self.path {
            String::new()
        } else {
            format!(" in the URDF ({})", self.path.display())
        }
    }
}

/// A footprint with positive, finite extents.
pub(crate) fn check_footprint(path: &Path, at: &str, f: &Footprint) -> InputResult<()> {
    match *f {
        Footprint::Rect { size_x, size_y, .. } if !(size_x > 0.0 && size_y > 0.0 && (size_x + size_y).is_finite()) => {
            Err(InputError::new(path, format!("{at}/box: size must be positive")))
        }
        Footprint::Circle { radius, .. } if !(radius > 0.0 && radius.is_finite()) => {
            Err(InputError::new(path, format!("{at}: radius must be positive")))
        }
        _ => Ok(()),
    }
}

/// The link that is nobody's child.
pub(crate) fn root_link(robot: &Robot) -> Option<String> {
    robot.links.iter().find(|l| !robot.joints.iter().any(|j| j.child.link == l.name)).map(|l| l.name.clone())
}

/// Pose (planar) and height of `link` in `base`, through the chain of parent joints.
fn link_in_base(robot: &Robot, base: &str, link: &str) -> Option<(Pose2, f64)> {
    let mut pose = Pose2::default();
    let mut z = 0.0;
    for j in joint_chain(robot, base, link)?.iter().rev() {
        pose = pose.compose(&Pose2::new(j.origin.xyz[0], j.origin.xyz[1], j.origin.rpy[2]));
        z += j.origin.xyz[2];
    }
    Some((pose, z))
}

/// The joints from `link` up to `base` (child first); `None` when they are not connected.
fn joint_chain<'r>(robot: &'r Robot, base: &str, link: &str) -> Option<Vec<&'r urdf_rs::Joint>> {
    let mut chain = Vec::new();
    let mut cur = link.to_string();
    while cur != base {
        let j = robot.joints.iter().find(|j| j.child.link == cur)?;
        chain.push(j);
        cur = j.parent.link.clone();
        if chain.len() > robot.joints.len() {
            return None; // a cycle
        }
    }
    Some(chain)
}

/// The full 3D pose of `link` in `base` through the joint origins (`rpy` as URDF defines it:
/// fixed-axis roll, pitch, yaw).
pub(crate) fn link_isometry(robot: &Robot, base: &str, link: &str) -> Option<nalgebra::Isometry3<f64>> {
    let mut iso = nalgebra::Isometry3::identity();
    for j in joint_chain(robot, base, link)?.iter().rev() {
        let (o, r) = (j.origin.xyz, j.origin.rpy);
        iso *= nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(o[0], o[1], o[2]),
            nalgebra::UnitQuaternion::from_euler_angles(r[0], r[1], r[2]),
        );
    }
    Some(iso)
}

fn parse_lidar(
    path: &Path,
    root: &roxmltree::Node,
    robot: &Robot,
    base: &str,
    defaults_used: &mut Vec<String>,
) -> InputResult<LidarSpec> {
    let err = |m: String| InputError::new(path, m);
    let found = root.children().filter(|n| n.has_tag_name("gazebo")).find_map(|g| {
        let s = g.children().find(gazebo::is_lidar)?;
        Some((g, s))
    });
    let (gz, sensor) = found.ok_or_else(|| {
        err("gazebo: no <gazebo reference=\"...\"><sensor type=\"ray\"> block (or gpu_ray, lidar, gpu_lidar; the LiDAR is required: add one, or pair the URDF with its Gazebo model through gazebo_model in the scenario)".into())
    })?;
    let kind = sensor.attribute("type").unwrap_or("ray");
    let frame = gz
        .attribute("reference")
        .ok_or_else(|| {
            err(format!("gazebo/sensor[type={kind}]: the enclosing <gazebo> needs reference=\"<laser link>\""))
        })?
        .to_string();
    let here = format!("gazebo[reference={frame}]/sensor");
    let f = gazebo::read_sensor(path, sensor, &here)?;
    defaults_used.extend(f.defaults_used.iter().cloned());
    let (link_pose, link_z) = link_in_base(robot, base, &frame)
        .ok_or_else(|| err(format!("gazebo[reference={frame}]: no link \"{frame}\" connected to {base} by joints")))?;
    let (mut pose, mut height) = (link_pose, link_z);
    if let Some(p) = gazebo::child_text(sensor, "pose") {
        let v: Vec<f64> = p
            .split_whitespace()
            .map(|s| s.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| err(format!("{here}/pose: expected six numbers \"x y z roll pitch yaw\", got \"{p}\"")))?;
        if v.len() != 6 {
            return Err(err(format!("{here}/pose: expected six numbers \"x y z roll pitch yaw\", got \"{p}\"")));
        }
        pose = pose.compose(&Pose2::new(v[0], v[1], v[5]));
        height += v[2];
    }
    Ok(f.spec(frame, pose, height))
}
