//! Validation suites: the TOML schema and its expansion into a [`Plan`] of numbered runs.
//!
//! ```toml
//! name = "smoke"                       # default: the file's stem
//! seeds = "1..5"                       # default seeds of every case: a list or "a..b" (inclusive)
//! set = { start_jitter = [0.3, 0.2] }  # scenario values for every case (before the case's own)
//!
//! [regression]                         # optional; see RegressionSettings
//! alpha = 0.05
//!
//! [monitor]                            # optional; see MonitorSettings
//! deadlock_after = 10.0
//!
//! [[cases]]
//! name = "warehouse"
//! scenario = "../warehouse_3robots.toml"   # relative to this file
//! seeds = [1, 2, 3]                    # overrides the suite's
//! planner = "greedy"                   # shorthand for set."planner.name"
//! noise_profile = "sick_tim551"        # shorthand for set."lidar.noise.profile"
//! prior_seed = 7                       # shorthand for set."world.prior.seed"
//! robots = [0, 2]                      # team subset (indices into the scenario's [[robots]])
//! time_limit = 300.0                   # shorthand for set."time_limit"
//! set = { "lidar.noise.dropout" = 0.05 }            # any scenario field; `world.` for the world's
//! vary = { planner = ["greedy", "optimistic"] }     # one case per combination
//! gates = [
//!   { kpi = "success_rate", expected = 1.0, acceptable = 0.8 },
//!   { kpi = "makespan", expected = 60.0, acceptable = 90.0, unit = "s" },
//! ]
//! ```

use super::kpi::{kpi_def, Better, MonitorSettings, Scope, KPIS};
use super::stats::fnv1a;
use crate::error::{InputError, InputResult};
use crate::planner::PlannerSpec;
use crate::scenario::{LoadedScenario, Scenario, ScenarioEdit};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Most runs one suite may expand to (a typo in a range should not start a million runs).
pub use crate::limits::MAX_SUITE_RUNS as MAX_RUNS;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SuiteFile {
    name: Option<String>,
    seeds: Option<SeedsFile>,
    /// Scenario values applied to every case (before the case's own).
    set: Option<toml::Table>,
    regression: Option<RegressionSettings>,
    monitor: Option<MonitorSettings>,
    #[serde(default)]
    cases: Vec<CaseFile>,
}

#[derive(Deserialize, Clone)]
#[serde(untagged)]
enum SeedsFile {
    List(Vec<u64>),
    Range(String),
}

#[derive(Deserialize, Clone)]
#[serde(deny_unknown_fields)]
struct CaseFile {
    name: String,
    scenario: String,
    seeds: Option<SeedsFile>,
    planner: Option<String>,
    noise_profile: Option<String>,
    prior_seed: Option<u64>,
    robots: Option<Vec<usize>>,
    time_limit: Option<f64>,
    set: Option<toml::Table>,
    vary: Option<toml::Table>,
    #[serde(default)]
    gates: Vec<GateFile>,
}

#[derive(Deserialize, Clone)]
#[serde(deny_unknown_fields)]
struct GateFile {
    kpi: String,
    expected: Option<f64>,
    acceptable: f64,
    unit: Option<String>,
}

/// How a run is compared with the stored baseline (the `[regression]` table).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RegressionSettings {
    /// Significance level of every test (one-sided).
    pub alpha: f64,
    /// Drop of the success rate (absolute) that is tolerated.
    pub success_tolerance: f64,
    /// Per-run KPIs compared seed by seed with the baseline.
    pub kpis: Vec<String>,
    /// Worsening of a paired KPI's mean that is tolerated, relative to the baseline's mean.
    pub relative_tolerance: f64,
    /// Bootstrap resamples of the paired differences.
    pub resamples: usize,
    /// A case whose makespan varies across seeds by more than this coefficient of variation, or
    /// whose seeds disagree on success, is reported as flaky-looking.
    pub flaky_spread: f64,
}

impl Default for RegressionSettings {
    fn default() -> Self {
        RegressionSettings {
            alpha: 0.05,
            success_tolerance: 0.0,
            kpis: vec!["makespan".into()],
            relative_tolerance: 0.05,
            resamples: 2000,
            flaky_spread: 0.25,
        }
    }
}

/// One KPI gate: pass when the measured value is at least as good as `acceptable`; a value
/// between `expected` and `acceptable` passes with a note.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gate {
    pub kpi: String,
    pub unit: String,
    pub better: Better,
    pub scope: Scope,
    pub expected: f64,
    pub acceptable: f64,
}

impl Gate {
    /// Whether `v` is at least as good as `limit`.
    pub fn meets(&self, v: f64, limit: f64) -> bool {
        match self.better {
            Better::Higher => v >= limit,
            Better::Lower => v <= limit,
        }
    }

    /// `≥ 0.8` or `≤ 90 s`.
    pub fn describe(&self, limit: f64) -> String {
        let op = if self.better == Better::Higher { "≥" } else { "≤" };
        format!("{op} {}", fmt_value(limit, &self.unit))
    }
}

/// A number with its unit, compactly.
pub fn fmt_value(v: f64, unit: &str) -> String {
    let num = if v.fract() == 0.0 && v.abs() < 1e15 { format!("{v:.0}") } else { format!("{v:.3}") };
    match unit {
        "count" | "bool" | "fraction" => num,
        u => format!("{num} {u}"),
    }
}

/// One case after expansion: a scenario with its edit, seeds and gates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CasePlan {
    /// `name`, or `name[key=value,…]` for a combination of `vary`.
    pub id: String,
    /// The scenario as the suite names it (relative to the suite file).
    pub scenario: String,
    pub seeds: Vec<u64>,
    pub gates: Vec<Gate>,
    /// Index of the case's first run in the suite.
    pub first_run: usize,
    /// The edit, as `key = value` lines (for the report).
    pub edits: Vec<String>,
}

/// A whole suite, expanded: what every report carries so that shard outputs can be merged
/// without the suite file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub suite: String,
    /// The suite file as it was named on the command line (for reproduce commands).
    pub suite_path: String,
    /// FNV-1a of the expanded plan and the scenario and world texts it reads.
    pub fingerprint: String,
    pub regression: RegressionSettings,
    pub monitor: MonitorSettings,
    pub cases: Vec<CasePlan>,
    pub runs: usize,
}

/// A case ready to run: the loaded scenario (seed set per run) and the planner.
pub struct Runnable {
    pub loaded: LoadedScenario,
    pub planner: PlannerSpec,
    /// The scenario text, for recordings.
    pub text: String,
}

/// One run of the plan.
#[derive(Clone, Debug)]
pub struct RunRef {
    pub index: usize,
    pub case: usize,
    pub seed: u64,
}

impl Plan {
    pub fn run_refs(&self) -> Vec<RunRef> {
        let mut v = Vec::with_capacity(self.runs);
        for (c, case) in self.cases.iter().enumerate() {
            for (k, &seed) in case.seeds.iter().enumerate() {
                v.push(RunRef { index: case.first_run + k, case: c, seed });
            }
        }
        v
    }

    /// The command that repeats one run (with its gates).
    pub fn reproduce(&self, case: &str, seed: u64) -> String {
        format!("orion-sim validate {} --case {} --seed {seed}", shell_quote(&self.suite_path), shell_quote(case))
    }
}

fn shell_quote(s: &str) -> String {
    if s.chars().all(|c| c.is_ascii_alphanumeric() || "-_./".contains(c)) {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

fn parse_seeds(path: &Path, field: &str, s: &SeedsFile) -> InputResult<Vec<u64>> {
    let v = match s {
        SeedsFile::List(v) => v.clone(),
        SeedsFile::Range(r) => {
            let bad = || {
                InputError::new(path, format!("{field}: expected a list of seeds or \"a..b\" (inclusive), got \"{r}\""))
            };
            let (a, b) = r.split_once("..").ok_or_else(bad)?;
            let a: u64 = a.trim().parse().map_err(|_| bad())?;
            let b: u64 = b.trim().parse().map_err(|_| bad())?;
            if b < a {
                return Err(InputError::new(path, format!("{field}: the range \"{r}\" is empty")));
            }
            if b - a >= MAX_RUNS as u64 {
                return Err(InputError::new(path, format!("{field}: \"{r}\" has more than {MAX_RUNS} seeds")));
            }
            (a..=b).collect()
        }
    };
    if v.is_empty() {
        return Err(InputError::new(path, format!("{field}: no seeds")));
    }
    let mut sorted = v.clone();
    sorted.sort_unstable();
    if sorted.windows(2).any(|w| w[0] == w[1]) {
        return Err(InputError::new(path, format!("{field}: a seed is listed twice")));
    }
    Ok(v)
}

/// Flattens `{ a = { b = 1 } }` and `{ "a.b" = 1 }` alike into `("a.b", 1)`.
fn flatten(prefix: &str, t: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            toml::Value::Table(inner) => flatten(&key, inner, out),
            other => out.push((key, other.clone())),
        }
    }
}

fn display_value(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// A shorthand key of a case (or of `vary`) as the scenario key it sets.
fn shorthand(key: &str) -> &str {
    match key {
        "planner" => "planner.name",
        "noise_profile" => "lidar.noise.profile",
        "prior_seed" => "world.prior.seed",
        other => other,
    }
}

fn gates_of(path: &Path, field: &str, gates: &[GateFile]) -> InputResult<Vec<Gate>> {
    let mut out = Vec::new();
    for (i, g) in gates.iter().enumerate() {
        let f = format!("{field}.gates[{i}]");
        let Some(def) = kpi_def(&g.kpi) else {
            let names: Vec<&str> = KPIS.iter().map(|k| k.name).collect();
            return Err(InputError::new(
                path,
                format!("{f}.kpi: unknown KPI \"{}\" (expected one of {})", g.kpi, names.join(", ")),
            ));
        };
        if let Some(u) = &g.unit {
            if u != def.unit {
                return Err(InputError::new(
                    path,
                    format!("{f}.unit: {} is measured in {}, not {u}", def.name, def.unit),
                ));
            }
        }
        let expected = g.expected.unwrap_or(g.acceptable);
        for (k, v) in [("acceptable", g.acceptable), ("expected", expected)] {
            if !v.is_finite() {
                return Err(InputError::new(path, format!("{f}.{k}: must be a finite number, got {v}")));
            }
        }
        let gate = Gate {
            kpi: def.name.into(),
            unit: def.unit.into(),
            better: def.better,
            scope: def.scope,
            expected,
            acceptable: g.acceptable,
        };
        if !gate.meets(expected, g.acceptable) {
            return Err(InputError::new(
                path,
                format!(
                    "{f}: expected {expected} is worse than acceptable {} ({} is better {})",
                    g.acceptable,
                    def.name,
                    if def.better == Better::Higher { "higher" } else { "lower" }
                ),
            ));
        }
        out.push(gate);
    }
    Ok(out)
}

/// Loads a suite: every case's scenario is loaded and checked now, so bad input stops the suite
/// before the first run (exit 2). A robot without a target passes here (the scenario schema
/// allows exploration runs) and becomes the run's error.
pub fn load_suite(path: &Path) -> InputResult<(Plan, Vec<Runnable>)> {
    let text =
        std::fs::read_to_string(path).map_err(|e| InputError::new(path, format!("cannot read suite file: {e}")))?;
    load_suite_text(path, &text)
}

/// [`load_suite`] from text; `path` names the suite in messages and anchors relative paths.
pub fn load_suite_text(path: &Path, text: &str) -> InputResult<(Plan, Vec<Runnable>)> {
    let text = text.to_string();
    let f: SuiteFile = toml::from_str(&text).map_err(|e| crate::world::toml_error(path, &text, &e))?;
    if f.cases.is_empty() {
        return Err(InputError::new(path, "cases: at least one [[cases]] entry is required"));
    }
    let regression = f.regression.clone().unwrap_or_default();
    let r = &regression;
    if !(r.alpha > 0.0 && r.alpha < 0.5) {
        return Err(InputError::new(path, format!("regression.alpha: must be in (0, 0.5), got {}", r.alpha)));
    }
    for (k, v) in [
        ("success_tolerance", r.success_tolerance),
        ("relative_tolerance", r.relative_tolerance),
        ("flaky_spread", r.flaky_spread),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(InputError::new(path, format!("regression.{k}: must be a finite number >= 0, got {v}")));
        }
    }
    if !(1..=1_000_000).contains(&r.resamples) {
        return Err(InputError::new(
            path,
            format!("regression.resamples: must be in 1..=1000000, got {}", r.resamples),
        ));
    }
    for k in &r.kpis {
        match kpi_def(k) {
            Some(d) if d.scope == Scope::Run && d.unit != "bool" => {}
            _ => {
                return Err(InputError::new(
                    path,
                    format!(
                    "regression.kpis: \"{k}\" is not a per-run numeric KPI (e.g. makespan, path_length, min_clearance)"
                ),
                ))
            }
        }
    }
    let monitor = f.monitor.unwrap_or_default();
    for (k, v) in [
        ("still_radius", monitor.still_radius),
        ("deadlock_after", monitor.deadlock_after),
        ("deadlock_radius", monitor.deadlock_radius),
        ("trace_every", monitor.trace_every),
        ("progress_distance", monitor.progress_distance),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(InputError::new(path, format!("monitor.{k}: must be a positive number, got {v}")));
        }
    }
    let default_seeds = match &f.seeds {
        Some(s) => parse_seeds(path, "seeds", s)?,
        None => vec![1],
    };
    let base = path.parent().unwrap_or(Path::new("."));
    let mut cases = Vec::new();
    let mut runnables = Vec::new();
    let mut digest = Vec::new();
    let mut runs = 0usize;
    for (ci, c) in f.cases.iter().enumerate() {
        let field = format!("cases[{ci}]");
        if c.name.trim().is_empty() {
            return Err(InputError::new(path, format!("{field}.name: must not be empty")));
        }
        let seeds = match &c.seeds {
            Some(s) => parse_seeds(path, &format!("{field}.seeds"), s)?,
            None => default_seeds.clone(),
        };
        let scenario_path: PathBuf =
            if Path::new(&c.scenario).is_absolute() { PathBuf::from(&c.scenario) } else { base.join(&c.scenario) };
        if !scenario_path.is_file() {
            return Err(InputError::new(
                path,
                format!("{field}.scenario: file not found ({})", scenario_path.display()),
            ));
        }
        let mut sets: Vec<(String, toml::Value)> = Vec::new();
        if let Some(t) = &f.set {
            flatten("", t, &mut sets);
        }
        if let Some(p) = &c.planner {
            sets.push(("planner.name".into(), toml::Value::String(p.clone())));
        }
        if let Some(p) = &c.noise_profile {
            sets.push(("lidar.noise.profile".into(), toml::Value::String(p.clone())));
        }
        if let Some(s) = c.prior_seed {
            sets.push(("world.prior.seed".into(), toml::Value::Integer(s as i64)));
        }
        if let Some(t) = c.time_limit {
            sets.push(("time_limit".into(), toml::Value::Float(t)));
        }
        if let Some(t) = &c.set {
            flatten("", t, &mut sets);
        }
        // The combinations of `vary`, in key order.
        let mut combos: Vec<Vec<(String, toml::Value)>> = vec![vec![]];
        if let Some(v) = &c.vary {
            for (k, vals) in v {
                let toml::Value::Array(vals) = vals else {
                    return Err(InputError::new(path, format!("{field}.vary.{k}: must be a list of values")));
                };
                if vals.is_empty() {
                    return Err(InputError::new(path, format!("{field}.vary.{k}: the list is empty")));
                }
                combos = combos
                    .into_iter()
                    .flat_map(|pre| {
                        vals.iter().map(move |val| {
                            let mut p = pre.clone();
                            p.push((k.clone(), val.clone()));
                            p
                        })
                    })
                    .collect();
                if combos.len() > MAX_RUNS {
                    return Err(InputError::new(path, format!("{field}.vary: more than {MAX_RUNS} combinations")));
                }
            }
        }
        let gates = gates_of(path, &field, &c.gates)?;
        for combo in combos {
            let id = if combo.is_empty() {
                c.name.clone()
            } else {
                let parts: Vec<String> = combo.iter().map(|(k, v)| format!("{k}={}", display_value(v))).collect();
                format!("{}[{}]", c.name, parts.join(","))
            };
            if cases.iter().any(|x: &CasePlan| x.id == id) {
                return Err(InputError::new(path, format!("{field}.name: case \"{id}\" appears twice")));
            }
            let mut edit = ScenarioEdit { sets: sets.clone(), robots: c.robots.clone() };
            for (k, v) in &combo {
                if k == "robots" {
                    let toml::Value::Array(a) = v else {
                        return Err(InputError::new(
                            path,
                            format!("{field}.vary.robots: each value must be a list of robot indices"),
                        ));
                    };
                    let idx: Option<Vec<usize>> =
                        a.iter().map(|x| x.as_integer().and_then(|i| usize::try_from(i).ok())).collect();
                    edit.robots = Some(idx.ok_or_else(|| {
                        InputError::new(path, format!("{field}.vary.robots: robot indices must be integers >= 0"))
                    })?);
                } else {
                    edit.sets.push((shorthand(k).to_string(), v.clone()));
                }
            }
            let loaded = Scenario::load_all_edited(&scenario_path, &edit).map_err(|e| {
                let edits: Vec<String> = edit.sets.iter().map(|(k, v)| format!("{k} = {v}")).collect();
                let with = if edits.is_empty() { String::new() } else { format!(" (with {})", edits.join(", ")) };
                InputError::new(path, format!("case \"{id}\"{with}: {}: {}", e.path.display(), e.message))
            })?;
            let sc = &loaded.scenario;
            let planner = PlannerSpec::new(&sc.planner.name, sc.planner.weights.as_deref())
                .map_err(|e| InputError::new(path, format!("case \"{id}\": planner: {}", e.message)))?;
            let scen_text = std::fs::read_to_string(&scenario_path).unwrap_or_default();
            let world_text = std::fs::read_to_string(&sc.world).unwrap_or_default();
            let text = edit.apply_to_scenario(&scenario_path, &scen_text)?;
            digest.extend_from_slice(text.as_bytes());
            digest.extend_from_slice(world_text.as_bytes());
            let edits: Vec<String> = edit
                .sets
                .iter()
                .map(|(k, v)| format!("{k} = {v}"))
                .chain(edit.robots.iter().map(|r| format!("robots = {r:?}")))
                .collect();
            cases.push(CasePlan {
                id,
                scenario: c.scenario.clone(),
                seeds: seeds.clone(),
                gates: gates.clone(),
                first_run: runs,
                edits,
            });
            runs += seeds.len();
            if runs > MAX_RUNS {
                return Err(InputError::new(path, format!("the suite expands to more than {MAX_RUNS} runs")));
            }
            runnables.push(Runnable { loaded, planner, text });
        }
    }
    let name = f
        .name
        .clone()
        .unwrap_or_else(|| path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default());
    let mut plan = Plan {
        suite: name,
        suite_path: path.display().to_string(),
        fingerprint: String::new(),
        regression,
        monitor,
        cases,
        runs,
    };
    digest.extend_from_slice(serde_json::to_string(&plan).expect("plan serialises").as_bytes());
    plan.fingerprint = format!("{:016x}", fnv1a(&digest));
    Ok((plan, runnables))
}
