//! SDF models (gz-sim / Gazebo `model.sdf`) as robot descriptions: alone, or paired with a URDF
//! that gives the links while the model gives the drive and the LiDAR (the usual ROS 2 layout:
//! the description package says what the robot is, the Gazebo model how it is driven and
//! sensed).
//!
//! Frames follow SDFormat 1.7+: a link's `<pose>` is in the model frame, a joint's in its child
//! link's frame, a collision's or sensor's in its link's frame, unless `relative_to` names
//! another frame of the model (`__model__`, a link, a joint or a `<frame>`). Poses are
//! `x y z roll pitch yaw` (`degrees="true"` allowed) or, with `rotation_format="quat_xyzw"`,
//! `x y z qx qy qz qw`; they are composed in 3D (nalgebra `Isometry3`) and projected on the
//! floor at the end. Nested models, `<include>` and frames of other models are not read.
//!
//! An SDF-only robot: the base link is `base_link`, else the model's `canonical_link`, else its
//! first link; the footprint is the base link's first `<box>`, `<cylinder>` or `<sphere>`
//! collision (a mesh is an error), the mass the sum of the links' `<inertial><mass>` (a link
//! without `<inertial>` counts 0; an `<inertial>` without `<mass>` SDF's default 1 kg). The
//! wheels are the diff-drive plugin's `<left_joint>`/`<right_joint>` (their separation and
//! their child links' cylinder radius unless the plugin gives them; a top speed from the
//! joints' `<axis><limit><velocity>` unless the plugin gives one). The LiDAR is the first
//! `<sensor>` of a LiDAR type in any link.
//!
//! With a URDF: footprint, mass and wheel joints come from the URDF (the plugin's joint names
//! must be URDF joints); the plugin and the LiDAR from the model, whose frame is the URDF's
//! root link (as when gz-sim loads a URDF), re-expressed in the URDF's base link.

use super::gazebo::{self, child, child_text, DrivePlugin};
use super::model::{DriveSpec, Footprint, LidarSpec, RobotModel, DEFAULT_MAX_SPEED, DEFAULT_MAX_WHEEL_ACCEL};
use super::urdf::{check_footprint, link_isometry, parse_xml, root_link, UrdfParts};
use crate::error::{InputError, InputResult};
use crate::world::Pose2;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use std::path::Path;

/// Largest tilt of the scan plane that still counts as a level 2D LiDAR (degrees).
pub use crate::limits::MAX_LIDAR_TILT_DEG;
/// Longest chain of `relative_to` references (a cycle ends here).
use crate::limits::MAX_SDF_FRAME_DEPTH as MAX_FRAME_DEPTH;

fn read(path: &Path, what: &str) -> InputResult<String> {
    std::fs::read_to_string(path).map_err(|e| InputError::new(path, format!("cannot read {what}: {e}")))
}

/// Reads an SDF model file as a robot of its own.
pub fn load_sdf_robot(path: &Path) -> InputResult<RobotModel> {
    parse_sdf_robot(path, &read(path, "SDF model")?)
}

/// Reads a URDF (links) and the SDF model that drives and senses it.
pub fn load_urdf_with_model(urdf: &Path, sdf: &Path) -> InputResult<RobotModel> {
    parse_urdf_with_model(urdf, &read(urdf, "URDF")?, sdf, &read(sdf, "SDF model")?)
}

/// The planar projection of a 3D pose: position and heading of its x axis.
fn planar(iso: &Isometry3<f64>) -> Pose2 {
    let x = iso.rotation * Vector3::x();
    Pose2::new(iso.translation.x, iso.translation.y, x.y.atan2(x.x))
}

struct Model<'a, 'i> {
    path: &'a Path,
    node: roxmltree::Node<'a, 'i>,
    name: String,
}

impl<'a, 'i> Model<'a, 'i> {
    fn open(path: &'a Path, doc: &'a roxmltree::Document<'i>) -> InputResult<Model<'a, 'i>> {
        let root = doc.root_element();
        if !root.has_tag_name("sdf") {
            return Err(InputError::new(
                path,
                format!("root element is <{}>, expected <sdf> (an SDF model file)", root.tag_name().name()),
            ));
        }
        let node = child(root, "model").ok_or_else(|| {
            let found = root.children().find(|c| c.is_element()).map(|c| c.tag_name().name().to_string());
            InputError::new(
                path,
                match found {
                    Some(f) => format!("sdf: expected a <model>, found <{f}> (a model file, not a world, is needed)"),
                    None => "sdf: no <model> element".to_string(),
                },
            )
        })?;
        let name = node.attribute("name").unwrap_or("model").to_string();
        Ok(Model { path, node, name })
    }

    fn err(&self, m: String) -> InputError {
        InputError::new(self.path, m)
    }

    fn named(&self, tag: &str, name: &str) -> Option<roxmltree::Node<'a, 'i>> {
        self.node.children().find(|c| c.has_tag_name(tag) && c.attribute("name") == Some(name))
    }

    fn links(&self) -> impl Iterator<Item = roxmltree::Node<'a, 'i>> + '_ {
        self.node.children().filter(|c| c.has_tag_name("link"))
    }

    /// `<pose>` of an element (identity when absent), and its `relative_to`.
    fn pose_elem(&self, elem: roxmltree::Node, at: &str) -> InputResult<(Isometry3<f64>, Option<String>)> {
        let Some(p) = child(elem, "pose") else { return Ok((Isometry3::identity(), None)) };
        let rel = p.attribute("relative_to").filter(|r| !r.is_empty()).map(str::to_string);
        let text = p.text().unwrap_or("").trim();
        let v: Vec<f64> = text
            .split_whitespace()
            .map(|s| s.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| self.err(format!("{at}/pose: expected numbers, got \"{text}\"")))?;
        if !v.iter().all(|x| x.is_finite()) {
            return Err(self.err(format!("{at}/pose: numbers must be finite, got \"{text}\"")));
        }
        let format = p.attribute("rotation_format").unwrap_or("euler_rpy");
        let iso = match (format, v.len()) {
            (_, 0) => Isometry3::identity(),
            ("euler_rpy", 6) => {
                let k = if p.attribute("degrees") == Some("true") { std::f64::consts::PI / 180.0 } else { 1.0 };
                Isometry3::from_parts(
                    Translation3::new(v[0], v[1], v[2]),
                    UnitQuaternion::from_euler_angles(v[3] * k, v[4] * k, v[5] * k),
                )
            }
            ("quat_xyzw", 7) => {
                let q = Quaternion::new(v[6], v[3], v[4], v[5]);
                if q.norm() < 1e-9 {
                    return Err(self.err(format!("{at}/pose: the quaternion is zero")));
                }
                Isometry3::from_parts(Translation3::new(v[0], v[1], v[2]), UnitQuaternion::from_quaternion(q))
            }
            ("euler_rpy", n) => {
                return Err(self.err(format!("{at}/pose: expected six numbers \"x y z roll pitch yaw\", got {n}")))
            }
            ("quat_xyzw", n) => {
                return Err(self.err(format!("{at}/pose: expected seven numbers \"x y z qx qy qz qw\", got {n}")))
            }
            (f, _) => return Err(self.err(format!("{at}/pose: rotation_format=\"{f}\" is not supported"))),
        };
        Ok((iso, rel))
    }

    /// The pose of an element in the model frame: its `<pose>` in `relative_to` if given, else
    /// in `default` (its parent frame).
    fn placed(
        &self,
        elem: roxmltree::Node,
        at: &str,
        default: impl FnOnce() -> InputResult<Isometry3<f64>>,
        depth: usize,
    ) -> InputResult<Isometry3<f64>> {
        let (p, rel) = self.pose_elem(elem, at)?;
        let parent = match rel {
            // The innermost reference names the element; outer ones would only repeat it.
            Some(r) => self.frame(&r, depth + 1).map_err(|e| {
                if e.message.contains("relative_to=") {
                    e
                } else {
                    InputError::new(&e.path, format!("{at}/pose relative_to=\"{r}\": {}", e.message))
                }
            })?,
            None => default()?,
        };
        Ok(parent * p)
    }

    /// The model-frame pose of the frame called `name`.
    fn frame(&self, name: &str, depth: usize) -> InputResult<Isometry3<f64>> {
        if depth > MAX_FRAME_DEPTH {
            return Err(self.err(format!("frames refer to each other in a cycle (through \"{name}\")")));
        }
        if name.is_empty() || name == "__model__" {
            return Ok(Isometry3::identity());
        }
        let m = &self.name;
        if let Some(l) = self.named("link", name) {
            return self.placed(l, &format!("model[{m}]/link[{name}]"), || Ok(Isometry3::identity()), depth);
        }
        if let Some(j) = self.named("joint", name) {
            let at = format!("model[{m}]/joint[{name}]");
            let child_link = child_text(j, "child").ok_or_else(|| self.err(format!("{at}/child: missing")))?;
            return self.placed(j, &at, || self.frame(&child_link, depth + 1), depth);
        }
        if let Some(f) = self.named("frame", name) {
            let attached = f.attribute("attached_to").unwrap_or("").to_string();
            return self.placed(f, &format!("model[{m}]/frame[{name}]"), || self.frame(&attached, depth + 1), depth);
        }
        if name.contains("::") {
            return Err(self.err(format!("\"{name}\" is a frame of a nested model (not supported)")));
        }
        if name == "world" {
            return Err(self.err("poses relative to the world are not supported in a robot model".into()));
        }
        Err(self.err(format!("model[{m}] has no link, joint or frame named \"{name}\"")))
    }

    fn link_pose(&self, link: roxmltree::Node) -> InputResult<Isometry3<f64>> {
        self.frame(link.attribute("name").unwrap_or(""), 0)
    }

    fn drive_plugin(&self) -> InputResult<Option<DrivePlugin>> {
        self.node
            .children()
            .find(gazebo::is_diff_drive)
            .map(|p| gazebo::read_drive_plugin(self.path, p, &format!("model[{}]/", self.name)))
            .transpose()
    }

    /// The LiDAR in the model frame.
    fn lidar(&self, defaults_used: &mut Vec<String>) -> InputResult<(LidarSpec, Isometry3<f64>)> {
        let m = &self.name;
        let (link, sensor) = self
            .links()
            .find_map(|l| Some((l, l.children().find(gazebo::is_lidar)?)))
            .ok_or_else(|| {
                self.err(format!(
                    "model[{m}]: no LiDAR <sensor type=\"gpu_lidar\"> (or lidar, ray, gpu_ray) in any link (the LiDAR is required)"
                ))
            })?;
        let lname = link.attribute("name").unwrap_or("").to_string();
        let here = format!("model[{m}]/link[{lname}]/sensor[{}]", sensor.attribute("name").unwrap_or("?"));
        let f = gazebo::read_sensor(self.path, sensor, &here)?;
        defaults_used.extend(f.defaults_used.iter().cloned());
        let iso = self.placed(sensor, &here, || self.link_pose(link), 0)?;
        let spec = f.spec(lname, Pose2::default(), 0.0);
        Ok((spec, iso))
    }

    /// Sets the LiDAR's planar pose from its pose in the base frame; a tilted scan plane is an
    /// error.
    fn place_lidar(&self, spec: &mut LidarSpec, in_base: &Isometry3<f64>) -> InputResult<()> {
        let up = in_base.rotation * Vector3::z();
        let tilt = up.z.clamp(-1.0, 1.0).acos().to_degrees();
        if tilt > MAX_LIDAR_TILT_DEG {
            return Err(self.err(format!(
                "model[{}]/link[{}]/sensor: the pose tilts the scan plane by {tilt:.0}° (only a level LiDAR, within {MAX_LIDAR_TILT_DEG}°, is modelled)",
                self.name, spec.frame
            )));
        }
        spec.pose = planar(in_base);
        spec.height = in_base.translation.z;
        Ok(())
    }
}

/// Mass of an SDF link: `<inertial><mass>` (SDF's default 1 kg when `<inertial>` has none).
fn link_mass(model: &Model, link: roxmltree::Node) -> InputResult<f64> {
    let Some(inertial) = child(link, "inertial") else { return Ok(0.0) };
    match child_text(inertial, "mass") {
        None => Ok(1.0),
        Some(t) => match t.parse::<f64>() {
            Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
            _ => Err(model.err(format!(
                "model[{}]/link[{}]/inertial/mass: must be a finite number >= 0, got \"{t}\"",
                model.name,
                link.attribute("name").unwrap_or("?")
            ))),
        },
    }
}

/// Parses an SDF model as a robot of its own; `path` names it in errors.
pub fn parse_sdf_robot(path: &Path, text: &str) -> InputResult<RobotModel> {
    let doc = parse_xml(path, text)?;
    let model = Model::open(path, &doc)?;
    let m = model.name.clone();
    let base = model
        .named("link", "base_link")
        .or_else(|| model.node.attribute("canonical_link").and_then(|c| model.named("link", c)))
        .or_else(|| model.links().next())
        .ok_or_else(|| model.err(format!("model[{m}]: no <link> (nested models and <include> are not read)")))?;
    let bname = base.attribute("name").unwrap_or("").to_string();
    let base_pose = model.link_pose(base)?;
    let to_base = base_pose.inverse();

    // Footprint.
    let mut footprint = None;
    let mut mesh = None;
    for c in base.children().filter(|c| c.has_tag_name("collision")) {
        let at = format!("model[{m}]/link[{bname}]/collision[{}]", c.attribute("name").unwrap_or("?"));
        let Some(g) = child(c, "geometry").and_then(|g| g.children().find(|s| s.is_element())) else { continue };
        let num = |shape: roxmltree::Node, field: &str| -> InputResult<Vec<f64>> {
            let t = child_text(shape, field)
                .ok_or_else(|| model.err(format!("{at}/geometry/{}/{field}: missing", shape.tag_name().name())))?;
            t.split_whitespace().map(|s| s.parse::<f64>()).collect::<Result<_, _>>().map_err(|_| {
                model.err(format!("{at}/geometry/{}/{field}: expected numbers, got \"{t}\"", shape.tag_name().name()))
            })
        };
        let offset = planar(&(to_base * model.placed(c, &at, || Ok(base_pose), 0)?));
        let f = match g.tag_name().name() {
            "box" => {
                let s = num(g, "size")?;
                if s.len() != 3 {
                    return Err(model.err(format!("{at}/geometry/box/size: expected three numbers")));
                }
                Footprint::Rect { offset, size_x: s[0], size_y: s[1] }
            }
            "cylinder" | "sphere" | "capsule" => {
                let r = num(g, "radius")?;
                if r.len() != 1 {
                    return Err(model.err(format!("{at}/geometry/{}/radius: expected one number", g.tag_name().name())));
                }
                Footprint::Circle { offset, radius: r[0] }
            }
            other => {
                mesh.get_or_insert((at.clone(), other.to_string()));
                continue;
            }
        };
        check_footprint(path, &format!("{at}/geometry"), &f)?;
        footprint = Some(f);
        break;
    }
    let footprint = footprint.ok_or_else(|| match &mesh {
        Some((at, shape)) => model.err(format!(
            "{at}/geometry: a <{shape}> gives no planar footprint here; give the base link a <box>, <cylinder> or <sphere> collision"
        )),
        None => model.err(format!(
            "model[{m}]/link[{bname}]/collision: needs a <box>, <cylinder> or <sphere> geometry for the footprint"
        )),
    })?;

    let mut defaults_used = Vec::new();
    let mut mass = 0.0;
    for l in model.links() {
        mass += link_mass(&model, l)?;
    }
    if !(mass > 0.0 && mass.is_finite()) {
        mass = 1.0;
        defaults_used.push("mass=1.0 kg (no <inertial> mass on any link)".to_string());
    }

    // Drive.
    let plugin = model.drive_plugin()?.ok_or_else(|| {
        model.err(format!(
            "model[{m}]: no diff-drive <plugin> (gz-sim-diff-drive-system, or libgazebo_ros_diff_drive.so) to take the wheels from"
        ))
    })?;
    let label = plugin.label.clone();
    let wheel = |field: &str, name: Option<&String>| -> InputResult<(Isometry3<f64>, String, roxmltree::Node)> {
        let name = name.ok_or_else(|| model.err(format!("{label}/{field}: missing")))?;
        let j = model
            .named("joint", name)
            .ok_or_else(|| model.err(format!("{label}/{field}: no joint named \"{name}\" in model[{m}]")))?;
        let link =
            child_text(j, "child").ok_or_else(|| model.err(format!("model[{m}]/joint[{name}]/child: missing")))?;
        Ok((to_base * model.frame(name, 0)?, link, j))
    };
    let (lpose, llink, ljoint) = wheel("left_joint", plugin.left_joint.as_ref())?;
    let (rpose, rlink, rjoint) = wheel("right_joint", plugin.right_joint.as_ref())?;
    let wheel_separation = match plugin.wheel_separation {
        Some(s) => s,
        None => (lpose.translation.y - rpose.translation.y).abs(),
    };
    if wheel_separation.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Err(model.err(format!("{label}/wheel_separation: not given, and the wheel joints are not apart in y")));
    }
    let cylinder_of = |link: &str| -> Option<f64> {
        let l = model.named("link", link)?;
        l.children().filter(|c| c.has_tag_name("collision")).find_map(|c| {
            let cyl = child(child(c, "geometry")?, "cylinder")?;
            child_text(cyl, "radius")?.parse::<f64>().ok().filter(|r| *r > 0.0 && r.is_finite())
        })
    };
    let wheel_radius = match plugin.wheel_radius {
        Some(r) => r,
        None => cylinder_of(&llink).or_else(|| cylinder_of(&rlink)).ok_or_else(|| {
            model.err(format!(
                "model[{m}]/link[{llink}]/collision: no <cylinder> to take the wheel radius from (or give <wheel_radius> in the diff-drive plugin)"
            ))
        })?,
    };
    let limit_of = |j: roxmltree::Node| -> Option<f64> {
        let t = child_text(child(child(j, "axis")?, "limit")?, "velocity")?;
        t.parse::<f64>().ok().filter(|v| *v > 0.0 && v.is_finite())
    };
    let max_wheel_speed = match (plugin.max_wheel_speed, limit_of(ljoint), limit_of(rjoint)) {
        (Some(v), _, _) => v,
        (None, Some(a), Some(b)) => a.min(b) * wheel_radius,
        (None, Some(a), None) | (None, None, Some(a)) => a * wheel_radius,
        (None, None, None) => {
            defaults_used.push(format!(
                "max_wheel_speed={DEFAULT_MAX_SPEED:?} m/s ({})",
                DrivePlugin::speed_default_reason(Some(&plugin))
            ));
            DEFAULT_MAX_SPEED
        }
    };
    let max_wheel_accel = plugin.max_wheel_accel.unwrap_or_else(|| {
        defaults_used.push(format!(
            "max_wheel_accel={DEFAULT_MAX_WHEEL_ACCEL:?} m/s² ({})",
            DrivePlugin::accel_default_reason(Some(&plugin))
        ));
        DEFAULT_MAX_WHEEL_ACCEL
    });
    let drive = DriveSpec {
        wheel_separation,
        wheel_radius,
        max_wheel_speed,
        max_wheel_accel,
        max_wheel_torque: plugin.max_wheel_torque,
    };

    let (mut lidar, in_model) = model.lidar(&mut defaults_used)?;
    model.place_lidar(&mut lidar, &(to_base * in_model))?;
    Ok(RobotModel {
        name: m,
        source: path.to_path_buf(),
        gazebo_model: None,
        footprint,
        mass,
        drive,
        lidar,
        defaults_used,
        overrides: Vec::new(),
    })
}

/// Parses a URDF and the SDF model paired with it (see the module docs).
pub fn parse_urdf_with_model(
    urdf_path: &Path,
    urdf_text: &str,
    sdf_path: &Path,
    sdf_text: &str,
) -> InputResult<RobotModel> {
    let parts = UrdfParts::parse(urdf_path, urdf_text)?;
    let doc = parse_xml(sdf_path, sdf_text)?;
    let model = Model::open(sdf_path, &doc)?;
    let mut defaults_used = parts.defaults_used.clone();
    let plugin = model.drive_plugin()?;
    let drive = parts.drive(sdf_path, plugin.as_ref(), &mut defaults_used)?;
    let (mut lidar, in_model) = model.lidar(&mut defaults_used)?;
    // The model frame is the URDF's root link.
    let root = root_link(&parts.robot).unwrap_or_else(|| parts.base.clone());
    let base_in_root = link_isometry(&parts.robot, &root, &parts.base).ok_or_else(|| {
        InputError::new(urdf_path, format!("link[{}]: not connected to the root link {root} by joints", parts.base))
    })?;
    model.place_lidar(&mut lidar, &(base_in_root.inverse() * in_model))?;
    Ok(RobotModel {
        name: parts.robot.name.clone(),
        source: urdf_path.to_path_buf(),
        gazebo_model: Some(sdf_path.to_path_buf()),
        footprint: parts.footprint,
        mass: parts.mass,
        drive,
        lidar,
        defaults_used,
        overrides: Vec::new(),
    })
}
