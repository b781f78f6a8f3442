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
//! urdf = "../robots/amr.urdf"
//! start = [5.0, 3.0, 1.5708]                  # x, y, yaw
//! target = [60.0, 55.0]                       # optional
//! name = "robot_0"                            # optional
//! ```
//! Every error names the file and the field, e.g. `scenarios/x.toml: robots[1].urdf: file not found (…)`.

use super::spec::{LidarOverrides, NoiseOverrides, PlannerSpec, RobotSpec};
use crate::error::{InputError, InputResult};
use crate::physics::PhysicsConfig;
use crate::robot::{load_robot, Footprint, RobotModel};
use crate::sensor::{LidarConfig, LidarNoise};
use crate::world::{load_world, Pose2, World};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Planner names a scenario may ask for.
pub const KNOWN_PLANNERS: &[&str] = &["orion", "greedy", "optimistic", "eecbs", "lns2", "pibt", "prioritized"];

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
    urdf: String,
    start: [f64; 3],
    target: Option<[f64; 2]>,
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

fn positive(path: &Path, field: &str, v: f64) -> InputResult<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(InputError::new(path, format!("{field}: must be a positive number, got {v}")))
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
        let time_limit = positive(path, "time_limit", f.time_limit)?;
        let map_resolution = positive(path, "map_resolution", f.map_resolution.unwrap_or(0.4))?;
        let waypoint_tolerance = positive(path, "waypoint_tolerance", f.waypoint_tolerance.unwrap_or(0.5))?;
        let decision_timeout = positive(path, "decision_timeout", f.decision_timeout.unwrap_or(20.0))?;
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
            return Err(InputError::new(path, format!("rates.physics_hz: must be at least 50, got {physics_hz}")));
        }
        let lidar_hz = match rates.and_then(|r| r.lidar_hz) {
            Some(v) => Some(positive(path, "rates.lidar_hz", v)?),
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
        for (k, v) in [("lidar.range_min", lidar.range_min), ("lidar.range_max", lidar.range_max)] {
            if let Some(v) = v {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(InputError::new(path, format!("{k}: must be a finite number >= 0, got {v}")));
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
                return Err(InputError::new(path, format!("{k}: must be a number >= 0, got {v}")));
            }
        }
        if f.robots.is_empty() {
            return Err(InputError::new(path, "robots: at least one [[robots]] entry is required"));
        }
        let mut robots = Vec::new();
        for (i, r) in f.robots.iter().enumerate() {
            let urdf = existing(path, &format!("robots[{i}].urdf"), &r.urdf)?;
            if !r.start.iter().all(|v| v.is_finite()) {
                return Err(InputError::new(
                    path,
                    format!("robots[{i}].start: must be three finite numbers [x, y, yaw]"),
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
            if robots.iter().any(|o: &RobotSpec| o.name == name) {
                return Err(InputError::new(path, format!("robots[{i}].name: \"{name}\" is used twice")));
            }
            robots.push(RobotSpec {
                name,
                urdf,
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
        let scenario = Scenario::load(path)?;
        let world = load_world(&scenario.world)?;
        let mut models: Vec<RobotModel> = Vec::new();
        for r in &scenario.robots {
            match models.iter().find(|m| m.source == r.urdf) {
                Some(m) => models.push(m.clone()),
                None => models.push(load_robot(&r.urdf)?),
            }
        }
        scenario.check_placement(&world, &models)?;
        for (i, m) in models.iter().enumerate() {
            let cfg = scenario.lidar_config(m);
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

    /// Starts and targets inside the bounds and clear of ground-truth obstacles; robots apart.
    pub fn check_placement(&self, world: &World, models: &[RobotModel]) -> InputResult<()> {
        let path = &self.path;
        for (i, (r, m)) in self.robots.iter().zip(models).enumerate() {
            let radius = match m.footprint {
                Footprint::Circle { radius, .. } => radius,
                Footprint::Rect { size_x, size_y, .. } => 0.5 * size_x.min(size_y),
            };
            let s = r.start;
            if !world.is_clear(s.x, s.y, radius) {
                return Err(InputError::new(
                    path,
                    format!(
                        "robots[{i}].start: ({}, {}) is outside the world bounds or within {radius:.2} m of an obstacle",
                        s.x, s.y
                    ),
                ));
            }
            if let Some((tx, ty)) = r.target {
                if !world.is_clear(tx, ty, 0.0) {
                    return Err(InputError::new(
                        path,
                        format!("robots[{i}].target: ({tx}, {ty}) is outside the world bounds or inside an obstacle"),
                    ));
                }
            }
            for (j, (o, om)) in self.robots.iter().zip(models).enumerate().take(i) {
                let min = 0.5 * (m.footprint.bounding_radius() + om.footprint.bounding_radius());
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
