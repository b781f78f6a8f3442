//! The scenario TOML schema (see `scenarios/*.toml`), path resolution and validation.
//!
//! ```toml
//! name = "warehouse_3robots"
//! world = "../worlds/warehouse_70x60.toml"   # paths are relative to this file
//! seed = 1                                    # master seed; streams derive from it
//! time_limit = 900.0                          # s of sim time
//! map_resolution = 0.4                        # m per cell of the truth / prior / current maps
//! waypoint_tolerance = 0.5                    # m: arrival radius
//! decision_timeout = 20.0                     # s: replan when a waypoint takes longer
//! start_jitter = [0.2, 0.1]                   # optional: seeded start perturbation (m, rad)
//! allow_unreachable = false                   # optional: run although a target is unreachable
//! flow = false                                # optional: team-level traffic for dense fleets
//! [planner]
//! name = "greedy"                             # one of KNOWN_PLANNERS
//! weights = "../weights/orion.safetensors"    # optional; "orion" defaults to the shipped weights
//! [rates]
//! physics_hz = 50.0                           # >= 50
//! lidar_hz = 10.0                             # optional: default the URDF's update_rate
//! [lidar]                                     # optional overrides of the URDF ray sensor
//! samples = 720
//! range_max = 20.0
//! [lidar.noise]                               # optional; see NoiseOverrides / LidarNoise
//! profile = "sick_tim551"                     # optional: a real sensor's figures (NoiseProfile)
//! gaussian_sigma = 0.02
//! dropout = 0.01
//! no_hit = "inf"                              # "inf" | "nan" | "max_range"
//! motion_distortion = true
//! [mapping]                                  # optional; see MappingSettings
//! min_travel = 0.25                           # m moved, or
//! min_turn = 0.25                             # rad turned, or
//! max_interval = 1.0                          # s elapsed since a robot's last mapped scan
//! thin_beams = true                           # far free space from a subset of beams
//! [[robots]]
//! urdf = "../robots/amr.urdf"                 # a URDF (or xacro) with <gazebo> tags, or
//! # urdf = "../robots/turtlebot3/turtlebot3_burger.urdf"
//! # gazebo_model = "../robots/turtlebot3/turtlebot3_burger.model.sdf"  # drive + LiDAR from here
//! # sdf = "model.sdf"                         # an SDF model alone (instead of urdf)
//! start = [5.0, 3.0, 1.5708]                  # x, y, yaw
//! target = [60.0, 55.0]                       # optional
//! name = "robot_0"                            # optional
//! max_wheel_speed = 0.22                      # optional overrides of the description (m/s);
//! # also max_wheel_accel (m/s²), wheel_separation, wheel_radius (m), mass (kg)
//! ```
//! Every error names the file and the field, e.g. `scenarios/x.toml: robots[1].urdf: file not found (…)`.

use super::spec::{LidarOverrides, NoiseOverrides, PlannerSpec, RobotSpec};
use crate::error::{InputError, InputResult};
use crate::physics::PhysicsConfig;
use crate::robot::{Footprint, ModelOverrides, RobotDescription, RobotModel};
use crate::sensor::{LidarConfig, LidarNoise};
use crate::world::{load_world, Pose2, World};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Planner names a scenario may ask for: the planner registry's, so the schema and `run`
/// accept the same names.
pub const KNOWN_PLANNERS: &[&str] = crate::planner::PLANNER_NAMES;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    name: Option<String>,
    world: String,
    seed: u64,
    time_limit: f64,
    map_resolution: Option<f64>,
    waypoint_tolerance: Option<f64>,
    decision_timeout: Option<f64>,
    start_jitter: Option<[f64; 2]>,
    allow_unreachable: Option<bool>,
    flow: Option<bool>,
    planner: PlannerFile,
    rates: Option<RatesFile>,
    lidar: Option<LidarFile>,
    mapping: Option<MappingSettings>,
    robots: Vec<RobotFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PlannerFile {
    name: String,
    weights: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RatesFile {
    physics_hz: Option<f64>,
    lidar_hz: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LidarFile {
    samples: Option<usize>,
    angle_min: Option<f64>,
    angle_max: Option<f64>,
    range_min: Option<f64>,
    range_max: Option<f64>,
    noise: Option<NoiseOverrides>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotFile {
    name: Option<String>,
    urdf: Option<String>,
    gazebo_model: Option<String>,
    sdf: Option<String>,
    start: [f64; 3],
    target: Option<[f64; 2]>,
    max_wheel_speed: Option<f64>,
    max_wheel_accel: Option<f64>,
    wheel_separation: Option<f64>,
    wheel_radius: Option<f64>,
    mass: Option<f64>,
}

/// Changes made to a scenario before it is validated (by a validation suite or a sweep):
/// dotted-key values such as `lidar.noise.gaussian_sigma`, `planner.name`, `robots.1.target`
/// (a number indexes an array) or, with the `world.` prefix, keys of the scenario's world file
/// (`world.prior.seed`); and a team subset (indices into `[[robots]]`, applied after the values;
/// unnamed robots keep their full-team names, `robot_<index>`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ScenarioEdit {
    pub sets: Vec<(String, toml::Value)>,
    pub robots: Option<Vec<usize>>,
}

impl ScenarioEdit {
    pub fn is_empty(&self) -> bool {
        self.sets.is_empty() && self.robots.is_none()
    }

    fn world_sets(&self) -> impl Iterator<Item = (&str, &toml::Value)> {
        self.sets.iter().filter_map(|(k, v)| k.strip_prefix("world.").map(|k| (k, v)))
    }

    /// The scenario text with the edit applied (errors name `path` and the key).
    pub fn apply_to_scenario(&self, path: &Path, text: &str) -> InputResult<String> {
        let mut t: toml::Table = toml::from_str(text).map_err(|e| crate::world::toml_error(path, text, &e))?;
        for (k, v) in self.sets.iter().filter(|(k, _)| !k.starts_with("world.")) {
            set_dotted(&mut t, k, v.clone()).map_err(|m| InputError::new(path, format!("set {k}: {m}")))?;
        }
        if let Some(keep) = &self.robots {
            let Some(toml::Value::Array(all)) = t.get("robots") else {
                return Err(InputError::new(path, "robots: the scenario has no [[robots]] to choose from"));
            };
            let mut chosen = Vec::with_capacity(keep.len());
            for &i in keep {
                match all.get(i) {
                    Some(r) => {
                        // Robots keep the names they have in the full team.
                        let mut r = r.clone();
                        if let toml::Value::Table(t) = &mut r {
                            t.entry("name").or_insert_with(|| toml::Value::String(format!("robot_{i}")));
                        }
                        chosen.push(r)
                    }
                    None => {
                        return Err(InputError::new(
                            path,
                            format!("robots: index {i} is out of range (the scenario has {} robots)", all.len()),
                        ))
                    }
                }
            }
            t.insert("robots".into(), toml::Value::Array(chosen));
        }
        toml::to_string(&t).map_err(|e| InputError::new(path, format!("cannot re-serialise the edited scenario: {e}")))
    }

    /// The world text with the `world.`-prefixed values applied.
    pub fn apply_to_world(&self, path: &Path, text: &str) -> InputResult<String> {
        let mut t: toml::Table = toml::from_str(text).map_err(|e| crate::world::toml_error(path, text, &e))?;
        for (k, v) in self.world_sets() {
            set_dotted(&mut t, k, v.clone()).map_err(|m| InputError::new(path, format!("set world.{k}: {m}")))?;
        }
        toml::to_string(&t).map_err(|e| InputError::new(path, format!("cannot re-serialise the edited world: {e}")))
    }
}

/// Sets `a.b.0.c = v` in a TOML table: missing tables are created, numbers index arrays.
fn set_dotted(root: &mut toml::Table, key: &str, v: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err("empty key segment".into());
    }
    let mut cur: &mut toml::Value = root.entry(parts[0].to_string()).or_insert_with(|| {
        if parts.len() > 1 {
            toml::Value::Table(Default::default())
        } else {
            v.clone()
        }
    });
    for (depth, p) in parts.iter().enumerate().skip(1) {
        let last = depth == parts.len() - 1;
        cur = match cur {
            toml::Value::Table(t) => t.entry(p.to_string()).or_insert_with(|| {
                if last {
                    v.clone()
                } else {
                    toml::Value::Table(Default::default())
                }
            }),
            toml::Value::Array(a) => {
                let i: usize = p
                    .parse()
                    .map_err(|_| format!("`{}` is an array; `{p}` is not an index", parts[..depth].join(".")))?;
                let n = a.len();
                a.get_mut(i).ok_or_else(|| {
                    format!("index {i} is out of range (`{}` has {n} entries)", parts[..depth].join("."))
                })?
            }
            _ => return Err(format!("`{}` is not a table", parts[..depth].join("."))),
        };
    }
    *cur = v;
    Ok(())
}

/// A validated scenario with every path resolved against the scenario file's folder.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// The scenario file itself.
    pub path: PathBuf,
    pub name: String,
    pub world: PathBuf,
    pub seed: u64,
    /// Sim-time limit of the run (s).
    pub time_limit: f64,
    /// Cell size of the maps (m). Default 0.4 (ORION's CELL_SIZE).
    pub map_resolution: f64,
    /// Arrival radius for waypoints (m). Default 0.5.
    pub waypoint_tolerance: f64,
    /// A robot that has not reached its waypoint after this long asks for a new one (s).
    /// Default 20.
    pub decision_timeout: f64,
    /// Seeded perturbation of every start pose: x and y uniform in ±`.0` m, yaw in ±`.1` rad,
    /// drawn per robot from `stream_rng(seed, i, "start_jitter")`. Default none. It makes the
    /// seeds of a validation suite vary the initial conditions, not only the LiDAR noise.
    pub start_jitter: (f64, f64),
    /// Run even when a target cannot be reached in the ground truth (default: refused at load).
    pub allow_unreachable: bool,
    /// Team-level traffic in physics mode (default off): robots that stand still take their
    /// next node from one PIBT step per decision round on the belief's lattice graph instead of
    /// from the planner (see `PhysicsEpisode::set_flow`), so that dense fleets do not gridlock.
    pub flow: bool,
    pub planner: PlannerSpec,
    /// Physics rate (Hz). Default 50, at least 50.
    pub physics_hz: f64,
    pub lidar: LidarOverrides,
    pub noise: NoiseOverrides,
    pub mapping: MappingSettings,
    pub robots: Vec<RobotSpec>,
}

/// When and how densely LiDAR scans go into the map (the `[mapping]` table). Every scan is
/// cast and recorded at the LiDAR rate; the mapper takes a robot's scan when the robot has
/// moved `min_travel` or turned `min_turn` since its last mapped scan, or `max_interval` has
/// passed (the throttles of gmapping's linearUpdate/angularUpdate/temporalUpdate and
/// slam_toolbox's minimum_travel_distance/heading). Within a mapped scan every return marks
/// its cell. With `thin_beams` the free space is cleared hierarchically: every 8th beam all
/// the way; a beam whose index is divisible by 4, 2 or nothing more only from the range where
/// the beams above it (every 8th, 4th, 2nd) drift more than one map cell apart (5.7, 11.5
/// and 22.9 m for 720 beams over 360° and 0.4 m cells), so the cleared rays stay within about
/// a cell of each other everywhere. `MappingSettings::every_scan()` maps every scan and every
/// beam all the way.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MappingSettings {
    pub min_travel: f64,
    pub min_turn: f64,
    pub max_interval: f64,
    pub thin_beams: bool,
}

impl Default for MappingSettings {
    fn default() -> Self {
        MappingSettings { min_travel: 0.25, min_turn: 0.25, max_interval: 1.0, thin_beams: true }
    }
}

impl MappingSettings {
    /// Every scan, every beam, all the way.
    pub fn every_scan() -> Self {
        MappingSettings { min_travel: 0.0, min_turn: 0.0, max_interval: 0.0, thin_beams: false }
    }
}

/// A scenario with its world and robot models loaded and cross-checked (starts and targets
/// inside the bounds and clear of obstacles, robots not overlapping).
#[derive(Clone, Debug)]
pub struct LoadedScenario {
    pub scenario: Scenario,
    pub world: World,
    /// One model per robot, in `scenario.robots` order.
    pub models: Vec<RobotModel>,
}

/// Upper limits of scenario values: beyond them a run would hang or exhaust memory.
pub use crate::limits::{
    MAX_ABS_YAW, MAX_LIDAR_SAMPLES, MAX_MAP_RESOLUTION, MAX_PHYSICS_HZ, MAX_TIME_LIMIT_S, MAX_WAYPOINT_TOLERANCE,
    MIN_LIDAR_HZ, MIN_MAP_RESOLUTION,
};
pub const MAX_MAP_CELLS: f64 = crate::limits::MAX_GRID_CELLS as f64;

fn at_most(path: &Path, field: &str, v: f64, max: f64) -> InputResult<f64> {
    if v <= max {
        Ok(v)
    } else {
        Err(InputError::new(path, format!("{field}: {} is above the limit of {max}", crate::error::num(v))))
    }
}

fn positive(path: &Path, field: &str, v: f64) -> InputResult<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(InputError::new(path, format!("{field}: must be a positive number, got {}", crate::error::num(v))))
    }
}

fn resolve(path: &Path, rel: &str) -> PathBuf {
    let p = Path::new(rel);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        path.parent().unwrap_or(Path::new(".")).join(p)
    }
}

fn existing(path: &Path, field: &str, rel: &str) -> InputResult<PathBuf> {
    let p = resolve(path, rel);
    if p.is_file() {
        Ok(p)
    } else {
        Err(InputError::new(path, format!("{field}: file not found ({})", p.display())))
    }
}

impl Scenario {
    /// Reads and validates a scenario file (not the files it names; see [`Scenario::load_all`]).
    pub fn load(path: &Path) -> InputResult<Scenario> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| InputError::new(path, format!("cannot read scenario file: {e}")))?;
        Scenario::from_toml(path, &text)
    }

    /// Parses scenario text; relative paths are resolved against `path`'s folder.
    pub fn from_toml(path: &Path, text: &str) -> InputResult<Scenario> {
        let f: ScenarioFile = toml::from_str(text).map_err(|e| crate::world::toml_error(path, text, &e))?;
        let world = existing(path, "world", &f.world)?;
        let time_limit = at_most(path, "time_limit", positive(path, "time_limit", f.time_limit)?, MAX_TIME_LIMIT_S)?;
        let map_resolution = positive(path, "map_resolution", f.map_resolution.unwrap_or(0.4))?;
        if !(MIN_MAP_RESOLUTION..=MAX_MAP_RESOLUTION).contains(&map_resolution) {
            return Err(InputError::new(
                path,
                format!(
                    "map_resolution: must be in {MIN_MAP_RESOLUTION}..={MAX_MAP_RESOLUTION} m, got {map_resolution}"
                ),
            ));
        }
        let waypoint_tolerance = at_most(
            path,
            "waypoint_tolerance",
            positive(path, "waypoint_tolerance", f.waypoint_tolerance.unwrap_or(0.5))?,
            MAX_WAYPOINT_TOLERANCE,
        )?;
        let decision_timeout = positive(path, "decision_timeout", f.decision_timeout.unwrap_or(20.0))?;
        let start_jitter = match f.start_jitter {
            None => (0.0, 0.0),
            Some([xy, yaw]) => {
                if !(xy.is_finite()
                    && (0.0..=5.0).contains(&xy)
                    && yaw.is_finite()
                    && (0.0..=std::f64::consts::PI).contains(&yaw))
                {
                    return Err(InputError::new(
                        path,
                        format!("start_jitter: expected [xy in 0..=5 m, yaw in 0..=π rad], got [{xy}, {yaw}]"),
                    ));
                }
                (xy, yaw)
            }
        };
        if !KNOWN_PLANNERS.contains(&f.planner.name.as_str()) {
            return Err(InputError::new(
                path,
                format!(
                    "planner.name: unknown planner \"{}\" (expected one of {})",
                    f.planner.name,
                    KNOWN_PLANNERS.join(", ")
                ),
            ));
        }
        let weights = match &f.planner.weights {
            Some(w) => Some(existing(path, "planner.weights", w)?),
            None => None,
        };
        let rates = f.rates.as_ref();
        let physics_hz = positive(path, "rates.physics_hz", rates.and_then(|r| r.physics_hz).unwrap_or(50.0))?;
        if physics_hz < 50.0 {
            return Err(InputError::new(
                path,
                format!("rates.physics_hz: must be at least 50, got {}", crate::error::num(physics_hz)),
            ));
        }
        at_most(path, "rates.physics_hz", physics_hz, MAX_PHYSICS_HZ)?;
        let lidar_hz = match rates.and_then(|r| r.lidar_hz) {
            Some(v) => {
                let v = positive(path, "rates.lidar_hz", v)?;
                if v < MIN_LIDAR_HZ {
                    return Err(InputError::new(
                        path,
                        format!("rates.lidar_hz: must be at least {MIN_LIDAR_HZ}, got {}", crate::error::num(v)),
                    ));
                }
                Some(v)
            }
            None => None,
        };
        if let Some(l) = lidar_hz {
            if l > physics_hz {
                return Err(InputError::new(
                    path,
                    format!("rates.lidar_hz: {l} exceeds rates.physics_hz ({physics_hz})"),
                ));
            }
        }
        let lf = f.lidar.as_ref();
        let lidar = LidarOverrides {
            samples: lf.and_then(|l| l.samples),
            angle_min: lf.and_then(|l| l.angle_min),
            angle_max: lf.and_then(|l| l.angle_max),
            range_min: lf.and_then(|l| l.range_min),
            range_max: lf.and_then(|l| l.range_max),
            rate_hz: lidar_hz,
        };
        if lidar.samples == Some(0) {
            return Err(InputError::new(path, "lidar.samples: must be at least 1"));
        }
        if let Some(n) = lidar.samples.filter(|&n| n > MAX_LIDAR_SAMPLES) {
            return Err(InputError::new(path, format!("lidar.samples: {n} is above the limit of {MAX_LIDAR_SAMPLES}")));
        }
        for (k, v) in [("lidar.angle_min", lidar.angle_min), ("lidar.angle_max", lidar.angle_max)] {
            if let Some(v) = v {
                if !(v.is_finite() && v.abs() <= std::f64::consts::TAU) {
                    return Err(InputError::new(
                        path,
                        format!("{k}: must be a finite angle within ±2π rad, got {}", crate::error::num(v)),
                    ));
                }
            }
        }
        for (k, v) in [("lidar.range_min", lidar.range_min), ("lidar.range_max", lidar.range_max)] {
            if let Some(v) = v {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(InputError::new(
                        path,
                        format!("{k}: must be a finite number >= 0, got {}", crate::error::num(v)),
                    ));
                }
            }
        }
        let noise = lf.and_then(|l| l.noise.clone()).unwrap_or_default();
        if let Err((k, m)) = noise.resolve(LidarNoise::none()).check() {
            return Err(InputError::new(path, format!("lidar.noise.{k}: {m}")));
        }
        let mapping = f.mapping.unwrap_or_default();
        for (k, v) in [
            ("mapping.min_travel", mapping.min_travel),
            ("mapping.min_turn", mapping.min_turn),
            ("mapping.max_interval", mapping.max_interval),
        ] {
            if v.is_nan() || v < 0.0 {
                return Err(InputError::new(path, format!("{k}: must be a number >= 0, got {}", crate::error::num(v))));
            }
        }
        if f.robots.is_empty() {
            return Err(InputError::new(path, "robots: at least one [[robots]] entry is required"));
        }
        let mut robots = Vec::new();
        for (i, r) in f.robots.iter().enumerate() {
            let description = match (&r.urdf, &r.sdf, &r.gazebo_model) {
                (Some(u), None, g) => RobotDescription::Urdf {
                    urdf: existing(path, &format!("robots[{i}].urdf"), u)?,
                    gazebo_model: match g {
                        Some(g) => Some(existing(path, &format!("robots[{i}].gazebo_model"), g)?),
                        None => None,
                    },
                },
                (None, Some(s), None) => RobotDescription::Sdf { sdf: existing(path, &format!("robots[{i}].sdf"), s)? },
                (None, Some(_), Some(_)) => {
                    return Err(InputError::new(
                        path,
                        format!("robots[{i}].gazebo_model: goes with urdf; an sdf robot takes everything from its model"),
                    ))
                }
                (Some(_), Some(_), _) => {
                    return Err(InputError::new(path, format!("robots[{i}]: give urdf or sdf, not both")))
                }
                (None, None, _) => {
                    return Err(InputError::new(
                        path,
                        format!("robots[{i}]: needs a description: urdf = \"…\" (optionally with gazebo_model = \"…\") or sdf = \"…\""),
                    ))
                }
            };
            let overrides = ModelOverrides {
                max_wheel_speed: r.max_wheel_speed,
                max_wheel_accel: r.max_wheel_accel,
                wheel_separation: r.wheel_separation,
                wheel_radius: r.wheel_radius,
                mass: r.mass,
            };
            overrides.check(path, &format!("robots[{i}]."))?;
            if !r.start.iter().all(|v| v.is_finite()) {
                return Err(InputError::new(
                    path,
                    format!("robots[{i}].start: must be three finite numbers [x, y, yaw]"),
                ));
            }
            if r.start[2].abs() > MAX_ABS_YAW {
                return Err(InputError::new(
                    path,
                    format!(
                        "robots[{i}].start: yaw {} rad is beyond ±{MAX_ABS_YAW} rad",
                        crate::error::num(r.start[2])
                    ),
                ));
            }
            if let Some(t) = r.target {
                if !t.iter().all(|v| v.is_finite()) {
                    return Err(InputError::new(
                        path,
                        format!("robots[{i}].target: must be two finite numbers [x, y]"),
                    ));
                }
            }
            let name = r.name.clone().unwrap_or_else(|| format!("robot_{i}"));
            if !crate::record::is_ros_name_token(&name) {
                return Err(InputError::new(
                    path,
                    format!(
                        "robots[{i}].name: {name:?} is not a ROS name token (a letter, then letters, digits or \
                         underscores): it names the robot's topics and frames"
                    ),
                ));
            }
            if robots.iter().any(|o: &RobotSpec| o.name == name) {
                return Err(InputError::new(path, format!("robots[{i}].name: \"{name}\" is used twice")));
            }
            robots.push(RobotSpec {
                name,
                description,
                overrides,
                start: Pose2::new(r.start[0], r.start[1], r.start[2]),
                target: r.target.map(|t| (t[0], t[1])),
            });
        }
        let name = f
            .name
            .clone()
            .unwrap_or_else(|| path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default());
        Ok(Scenario {
            path: path.to_path_buf(),
            name,
            world,
            seed: f.seed,
            time_limit,
            map_resolution,
            waypoint_tolerance,
            decision_timeout,
            start_jitter,
            allow_unreachable: f.allow_unreachable.unwrap_or(false),
            flow: f.flow.unwrap_or(false),
            planner: PlannerSpec { name: f.planner.name.clone(), weights },
            physics_hz,
            lidar,
            noise,
            mapping,
            robots,
        })
    }

    /// Loads the scenario, its world and its robots, and checks them against each other.
    pub fn load_all(path: &Path) -> InputResult<LoadedScenario> {
        Scenario::load_all_edited(path, &ScenarioEdit::default())
    }

    /// [`Scenario::load_all`] with `edit` applied to the scenario's (and its world's) TOML
    /// before validation, so an edited scenario is checked exactly like a written one.
    pub fn load_all_edited(path: &Path, edit: &ScenarioEdit) -> InputResult<LoadedScenario> {
        let scenario = if edit.is_empty() {
            Scenario::load(path)?
        } else {
            let text = std::fs::read_to_string(path)
                .map_err(|e| InputError::new(path, format!("cannot read scenario file: {e}")))?;
            Scenario::from_toml(path, &edit.apply_to_scenario(path, &text)?)?
        };
        let world = if edit.world_sets().next().is_none() {
            load_world(&scenario.world)?
        } else {
            let wp = &scenario.world;
            let text =
                std::fs::read_to_string(wp).map_err(|e| InputError::new(wp, format!("cannot read world file: {e}")))?;
            World::from_toml(wp, &edit.apply_to_world(wp, &text)?)?
        };
        let mut models: Vec<RobotModel> = Vec::new();
        for (i, r) in scenario.robots.iter().enumerate() {
            // Robots with the same description and overrides share one model.
            let same =
                scenario.robots[..i].iter().position(|o| o.description == r.description && o.overrides == r.overrides);
            match same {
                Some(j) => models.push(models[j].clone()),
                None => {
                    let mut m = r.description.load()?;
                    m.apply_overrides(&r.overrides);
                    models.push(m);
                }
            }
        }
        let cells =
            (world.bounds.width() / scenario.map_resolution) * (world.bounds.height() / scenario.map_resolution);
        if cells > MAX_MAP_CELLS {
            return Err(InputError::new(
                path,
                format!(
                    "map_resolution: {} m gives {cells:.2e} cells for the {:.0} m × {:.0} m world (limit {MAX_MAP_CELLS:.0e})",
                    scenario.map_resolution,
                    world.bounds.width(),
                    world.bounds.height()
                ),
            ));
        }
        scenario.check_placement(&world, &models)?;
        if !scenario.allow_unreachable {
            scenario.check_reachable(&world, &models)?;
        }
        for (i, m) in models.iter().enumerate() {
            let cfg = scenario.lidar_config(m);
            if cfg.samples > MAX_LIDAR_SAMPLES {
                return Err(InputError::new(
                    path,
                    format!(
                        "lidar: robots[{i}] ends up with {} samples, above the limit of {MAX_LIDAR_SAMPLES}",
                        cfg.samples
                    ),
                ));
            }
            if cfg.range_max <= cfg.range_min {
                return Err(InputError::new(
                    path,
                    format!(
                        "lidar: robots[{i}] ends up with range_max {} <= range_min {}",
                        cfg.range_max, cfg.range_min
                    ),
                ));
            }
            if cfg.angle_max < cfg.angle_min {
                return Err(InputError::new(path, format!("lidar: robots[{i}] ends up with angle_max < angle_min")));
            }
        }
        Ok(LoadedScenario { scenario, world, models })
    }

    /// Applies [`Scenario::start_jitter`] for the scenario's seed and checks the moved starts.
    pub fn jitter_starts(&mut self, world: &World, models: &[RobotModel]) -> InputResult<()> {
        let (xy, yaw) = self.start_jitter;
        if xy == 0.0 && yaw == 0.0 {
            return Ok(());
        }
        use rand::RngExt;
        for (i, r) in self.robots.iter_mut().enumerate() {
            let mut rng = crate::sensor::stream_rng(self.seed, i as u64, "start_jitter");
            let (dx, dy, dyaw) = (
                rng.random_range(-1.0..=1.0) * xy,
                rng.random_range(-1.0..=1.0) * xy,
                rng.random_range(-1.0..=1.0) * yaw,
            );
            r.start = Pose2::new(r.start.x + dx, r.start.y + dy, r.start.yaw + dyaw);
        }
        self.check_placement(world, models)
            .map_err(|e| InputError::new(&e.path, format!("with start_jitter for seed {}: {}", self.seed, e.message)))
    }

    /// Every target reachable from its robot's start in the ground truth: a 4-connected search
    /// over a 0.1 m raster of the truth whose obstacles are grown by the footprint's inner
    /// radius (less a cell diagonal, so a passage the robot fits through is never closed).
    pub fn check_reachable(&self, world: &World, models: &[RobotModel]) -> InputResult<()> {
        let res = 0.1f64.min(self.map_resolution);
        let (w, h) = ((world.bounds.width() / res).ceil(), (world.bounds.height() / res).ceil());
        if w * h > 2e7 {
            return Ok(()); // too large to check cheaply; the run's own time limit applies
        }
        let raster = crate::world::rasterize(world.truth(), &world.bounds, res);
        let g = &raster.grid;
        let (gw, gh) = (g.width, g.height);
        let cell = |x: f64, y: f64| -> Option<usize> {
            let c = ((x - raster.origin_x) / res).floor();
            let r = ((y - raster.origin_y) / res).floor();
            (c >= 0.0 && r >= 0.0 && (c as usize) < gw && (r as usize) < gh).then(|| r as usize * gw + c as usize)
        };
        // Per grown footprint: the blocked cells, and the 4-connected components of the others
        // (one labelling for every robot of that size, instead of one search per robot).
        let mut searched: Vec<(f64, Vec<bool>, Vec<u32>)> = Vec::new();
        for (i, (r, m)) in self.robots.iter().zip(models).enumerate() {
            let Some((tx, ty)) = r.target else { continue };
            let inner = match m.footprint {
                Footprint::Circle { radius, .. } => radius,
                Footprint::Rect { size_x, size_y, .. } => 0.5 * size_x.min(size_y),
            };
            let grow = (inner - res * std::f64::consts::SQRT_2).max(0.0);
            if !searched.iter().any(|(g0, _, _)| *g0 == grow) {
                // Blocked cells: occupied, or within `grow` of an occupied cell.
                let k = (grow / res).ceil() as i64;
                let mut blocked: Vec<bool> = g.data.iter().map(|&v| v == crate::map::codes::OCCUPIED).collect();
                if k > 0 {
                    let occ = blocked.clone();
                    for rr in 0..gh as i64 {
                        for cc in 0..gw as i64 {
                            if !occ[rr as usize * gw + cc as usize] {
                                continue;
                            }
                            for dr in -k..=k {
                                for dc in -k..=k {
                                    let (nr, nc) = (rr + dr, cc + dc);
                                    if nr >= 0
                                        && nc >= 0
                                        && (nr as usize) < gh
                                        && (nc as usize) < gw
                                        && ((dr * dr + dc * dc) as f64).sqrt() * res <= grow
                                    {
                                        blocked[nr as usize * gw + nc as usize] = true;
                                    }
                                }
                            }
                        }
                    }
                }
                let component = free_components(&blocked, gw, gh);
                searched.push((grow, blocked, component));
            }
            let (_, blocked, component) = searched.iter().find(|(g0, _, _)| *g0 == grow).expect("searched");
            let (Some(s), Some(t)) = (cell(r.start.x, r.start.y), cell(tx, ty)) else { continue };
            if !walk_reaches(blocked, component, gw, gh, s, t) {
                return Err(InputError::new(
                    &self.path,
                    format!(
                        "robots[{i}].target: ({tx}, {ty}) cannot be reached from the start in the ground truth by a footprint {:.2} m wide (set allow_unreachable = true to run anyway)",
                        2.0 * inner
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Starts and targets inside the bounds and clear of ground-truth obstacles; robots apart.
    pub fn check_placement(&self, world: &World, models: &[RobotModel]) -> InputResult<()> {
        let path = &self.path;
        for (i, (r, m)) in self.robots.iter().zip(models).enumerate() {
            let radius = match m.footprint {
                Footprint::Circle { radius, .. } => radius,
                Footprint::Rect { size_x, size_y, .. } => 0.5 * size_x.min(size_y),
            };
            let s = r.start;
            if !world.footprint_clear(&m.footprint, &s) {
                return Err(InputError::new(
                    path,
                    format!(
                        "robots[{i}].start: ({}, {}) puts the footprint outside the world bounds or into an obstacle",
                        s.x, s.y
                    ),
                ));
            }
            if let Some((tx, ty)) = r.target {
                if !world.is_clear(tx, ty, radius) {
                    return Err(InputError::new(
                        path,
                        format!(
                            "robots[{i}].target: ({tx}, {ty}) is outside the world bounds or within {radius:.2} m of an obstacle (the robot could not stop there)"
                        ),
                    ));
                }
            }
            for (j, (o, om)) in self.robots.iter().zip(models).enumerate().take(i) {
                // Bounding circles: conservative for rectangular footprints.
                let min = m.footprint.bounding_radius() + om.footprint.bounding_radius();
                if let (Some(a), Some(b)) = (r.target, o.target) {
                    let d = (a.0 - b.0).hypot(a.1 - b.1);
                    if d < min {
                        return Err(InputError::new(
                            path,
                            format!("robots[{i}].target: {d:.2} m from robots[{j}]'s target; both robots cannot stand there (need {min:.2} m)"),
                        ));
                    }
                }
                if s.distance(&o.start) < min {
                    return Err(InputError::new(
                        path,
                        format!(
                            "robots[{i}].start: overlaps robots[{j}] (centres {:.2} m apart)",
                            s.distance(&o.start)
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The LiDAR of a robot of type `model` in this scenario: the URDF sensor with the
    /// scenario's overrides applied.
    pub fn lidar_config(&self, model: &RobotModel) -> LidarConfig {
        let mut c = LidarConfig::from_spec(&model.lidar);
        let o = &self.lidar;
        if let Some(v) = o.samples {
            c.samples = v;
        }
        if let Some(v) = o.angle_min {
            c.angle_min = v;
        }
        if let Some(v) = o.angle_max {
            c.angle_max = v;
        }
        if let Some(v) = o.range_min {
            c.range_min = v;
        }
        if let Some(v) = o.range_max {
            c.range_max = v;
        }
        if let Some(v) = o.rate_hz {
            c.rate_hz = v;
        }
        c
    }

    /// The LiDAR noise of a robot of type `model` in this scenario.
    pub fn lidar_noise(&self, model: &RobotModel) -> LidarNoise {
        self.noise.resolve(LidarNoise::from_spec(&model.lidar))
    }

    /// Physics settings at the scenario's rate.
    pub fn physics_config(&self) -> PhysicsConfig {
        PhysicsConfig { dt: 1.0 / self.physics_hz, ..PhysicsConfig::default() }
    }
}

/// Whether a 4-connected walk from cell `s` (blocked or not) through cells that are not
/// `blocked` reaches cell `t`, from the grid's [`free_components`]: when both are one cell, or
/// when `t` is free and in the component of `s` or, from a blocked `s`, of a free 4-neighbour
/// of it.
fn walk_reaches(blocked: &[bool], component: &[u32], w: usize, h: usize, s: usize, t: usize) -> bool {
    let joined = |v: usize| !blocked[v] && component[v] == component[t];
    s == t
        || (!blocked[t] && if blocked[s] { neighbours4(s, w, h).into_iter().flatten().any(joined) } else { joined(s) })
}

/// The 4-neighbours of cell `u` of a `w × h` grid (row-major), `None` off the grid.
fn neighbours4(u: usize, w: usize, h: usize) -> [Option<usize>; 4] {
    let (ur, uc) = (u / w, u % w);
    [(uc > 0).then(|| u - 1), (uc + 1 < w).then(|| u + 1), (ur > 0).then(|| u - w), (ur + 1 < h).then(|| u + w)]
}

/// The 4-connected components of the cells of a `w × h` grid that are not `blocked`: a
/// component index per free cell (`u32::MAX` for blocked ones).
fn free_components(blocked: &[bool], w: usize, h: usize) -> Vec<u32> {
    let mut component = vec![u32::MAX; w * h];
    let mut next = 0u32;
    let mut stack = Vec::new();
    for first in 0..w * h {
        if blocked[first] || component[first] != u32::MAX {
            continue;
        }
        component[first] = next;
        stack.push(first);
        while let Some(u) = stack.pop() {
            for v in neighbours4(u, w, h).into_iter().flatten() {
                if !blocked[v] && component[v] == u32::MAX {
                    component[v] = next;
                    stack.push(v);
                }
            }
        }
        next += 1;
    }
    component
}

#[cfg(test)]
mod edit_tests {
    use super::*;

    fn office() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/office_rehearsal.toml")
    }

    #[test]
    fn dotted_sets_reach_tables_arrays_and_the_world() {
        let edit = ScenarioEdit {
            sets: vec![
                ("planner.name".into(), toml::Value::String("optimistic".into())),
                ("lidar.noise.profile".into(), toml::Value::String("sick_tim551".into())),
                ("robots.1.start".into(), toml::Value::try_from([1.5, 6.0, 0.0]).unwrap()),
                ("world.prior.seed".into(), toml::Value::Integer(99)),
            ],
            robots: None,
        };
        let plain = Scenario::load_all(&office()).unwrap();
        let l = Scenario::load_all_edited(&office(), &edit).unwrap();
        assert_eq!(l.scenario.planner.name, "optimistic");
        assert_eq!(l.scenario.noise.profile, Some(crate::scenario::NoiseProfile::SickTim551));
        assert_eq!(l.scenario.robots[1].start, Pose2::new(1.5, 6.0, 0.0));
        assert_eq!(l.scenario.robots[0], plain.scenario.robots[0]);
        assert_ne!(l.world.prior, plain.world.prior, "another prior seed moves other shelves");
        let n = l.scenario.lidar_noise(&l.models[0]);
        assert_eq!((n.gaussian_sigma, n.bias), (0.02, 0.06));
    }

    #[test]
    fn a_team_subset_keeps_the_chosen_robots_in_order() {
        let edit = ScenarioEdit { sets: vec![], robots: Some(vec![1]) };
        let l = Scenario::load_all_edited(&office(), &edit).unwrap();
        assert_eq!(l.scenario.robots.len(), 1);
        assert_eq!(l.scenario.robots[0].name, "robot_1");
        let bad = ScenarioEdit { sets: vec![("robots.7.start".into(), toml::Value::Integer(1))], robots: None };
        let e = Scenario::load_all_edited(&office(), &bad).unwrap_err();
        assert!(e.message.contains("index 7 is out of range"), "{}", e.message);
    }

    #[test]
    fn start_jitter_is_seeded_and_bounded() {
        let mut a = Scenario::load_all(&office()).unwrap();
        a.scenario.start_jitter = (0.2, 0.1);
        let mut b = a.clone();
        let orig = a.scenario.robots.clone();
        a.scenario.jitter_starts(&a.world.clone(), &a.models.clone()).unwrap();
        b.scenario.jitter_starts(&b.world.clone(), &b.models.clone()).unwrap();
        assert_eq!(a.scenario.robots, b.scenario.robots, "same seed, same starts");
        for (r, o) in a.scenario.robots.iter().zip(&orig) {
            assert!((r.start.x - o.start.x).abs() <= 0.2 && (r.start.y - o.start.y).abs() <= 0.2);
            assert!((r.start.yaw - o.start.yaw).abs() <= 0.1);
            assert_ne!(r.start, o.start);
        }
        let mut c = Scenario::load_all(&office()).unwrap();
        c.scenario.start_jitter = (0.2, 0.1);
        c.scenario.seed += 1;
        c.scenario.jitter_starts(&c.world.clone(), &c.models.clone()).unwrap();
        assert_ne!(c.scenario.robots, a.scenario.robots, "another seed, other starts");
    }

    /// The component rule answers as a breadth-first walk from the start through free cells
    /// (the search it replaces, written out) on random grids, from free and blocked starts.
    #[test]
    fn free_components_answer_as_the_walk_from_the_start() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
        let (mut reached, mut not) = (0, 0);
        for _ in 0..200 {
            let (w, h) = (rng.random_range(1..20), rng.random_range(1..20));
            let density = rng.random_range(0.1..0.6);
            let blocked: Vec<bool> = (0..w * h).map(|_| rng.random_range(0.0..1.0) < density).collect();
            let component = free_components(&blocked, w, h);
            for _ in 0..10 {
                let (s, t) = (rng.random_range(0..w * h), rng.random_range(0..w * h));
                let mut seen = vec![false; w * h];
                let mut queue = std::collections::VecDeque::from([s]);
                seen[s] = true;
                let mut want = false;
                while let Some(u) = queue.pop_front() {
                    if u == t {
                        want = true;
                        break;
                    }
                    for v in neighbours4(u, w, h).into_iter().flatten() {
                        if !seen[v] && !blocked[v] {
                            seen[v] = true;
                            queue.push_back(v);
                        }
                    }
                }
                assert_eq!(walk_reaches(&blocked, &component, w, h, s, t), want, "{w}x{h} {s} -> {t}");
                if want {
                    reached += 1
                } else {
                    not += 1
                }
            }
        }
        assert!(reached > 300 && not > 300, "{reached} reached, {not} not");
    }
}
