//! Full `ros2msg` schema text: a type's definition followed by each dependency, the way
//! rosbag2 stores them, so that readers with no ROS installation (Foxglove, rosbags,
//! mcap-ros2-support) can decode every field.

use std::collections::{BTreeSet, HashSet};

use super::msg::definition_of;

/// The 80 `=` that separate definitions in a `ros2msg` schema.
pub const DELIMITER: &str = "================================================================================";

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
    "uint64", "string", "wstring",
];

/// The MCAP schema name of a type: `pkg/Type` becomes `pkg/msg/Type`.
pub fn schema_name(type_name: &str) -> String {
    match type_name.split_once('/') {
        Some((pkg, ty)) => format!("{pkg}/msg/{ty}"),
        None => type_name.to_string(),
    }
}

/// The non-primitive field types a definition names, as `pkg/Type` (a bare `Type` belongs to
/// `package`), in sorted order. Constants (`int32 X=1`) have primitive types and drop out.
fn dependencies(text: &str, package: &str) -> BTreeSet<String> {
    let mut deps = BTreeSet::new();
    for line in text.lines() {
        let line = line.trim_start();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let Some(ty) = line.split_whitespace().next() else {
            continue;
        };
        let ty = ty.split('[').next().unwrap_or(ty);
        let ty = ty.split("<=").next().unwrap_or(ty);
        if PRIMITIVES.contains(&ty) {
            continue;
        }
        if ty.contains('/') {
            deps.insert(ty.to_string());
        } else {
            deps.insert(format!("{package}/{ty}"));
        }
    }
    deps
}

/// The complete definition of `type_name` (`pkg/Type`): its own text, then for every type it
/// depends on (depth first, each dependency's own dependencies in sorted order, each type once)
/// a newline, the delimiter line, `MSG: pkg/Type` and that type's text. This is the order
/// rosbag2's message definition source produces.
///
/// Panics if a type in the closure has no definition in [`crate::record::msg`]: the set of
/// recorded types is fixed at compile time, and the unit tests walk all of them.
pub fn full_definition(type_name: &str) -> String {
    let mut seen = HashSet::new();
    let mut out = String::new();
    append(type_name, &mut seen, &mut out);
    out
}

fn append(type_name: &str, seen: &mut HashSet<String>, out: &mut String) {
    let text = definition_of(type_name).unwrap_or_else(|| panic!("no message definition for {type_name}"));
    out.push_str(text);
    let package = type_name.split('/').next().unwrap_or("");
    for dep in dependencies(text, package) {
        if seen.insert(dep.clone()) {
            out.push('\n');
            out.push_str(DELIMITER);
            out.push_str("\nMSG: ");
            out.push_str(&dep);
            out.push('\n');
            append(&dep, seen, out);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::msg::ALL_TYPES;

    #[test]
    fn every_type_resolves_and_lists_each_dependency_once() {
        for ty in ALL_TYPES {
            let full = full_definition(ty);
            let mut names: Vec<&str> = full.lines().filter_map(|l| l.strip_prefix("MSG: ")).collect();
            let n = names.len();
            names.sort();
            names.dedup();
            assert_eq!(n, names.len(), "{ty}: a dependency appears twice");
            assert!(!names.contains(ty), "{ty} lists itself");
            assert_eq!(full.matches(DELIMITER).count(), n);
        }
    }

    #[test]
    fn header_closure_is_time() {
        let full = full_definition("std_msgs/Header");
        assert_eq!(
            full,
            format!(
                "builtin_interfaces/Time stamp\nstring frame_id\n\n{DELIMITER}\n\
                 MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
            )
        );
    }

    #[test]
    fn odometry_dependencies_in_depth_first_sorted_order() {
        let full = full_definition("nav_msgs/Odometry");
        let names: Vec<&str> = full.lines().filter_map(|l| l.strip_prefix("MSG: ")).collect();
        assert_eq!(
            names,
            [
                "geometry_msgs/PoseWithCovariance",
                "geometry_msgs/Pose",
                "geometry_msgs/Point",
                "geometry_msgs/Quaternion",
                "geometry_msgs/TwistWithCovariance",
                "geometry_msgs/Twist",
                "geometry_msgs/Vector3",
                "std_msgs/Header",
                "builtin_interfaces/Time",
            ]
        );
    }

    #[test]
    fn schema_names_have_msg_namespace() {
        assert_eq!(schema_name("sensor_msgs/LaserScan"), "sensor_msgs/msg/LaserScan");
    }
}
