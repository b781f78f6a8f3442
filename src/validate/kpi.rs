//! Key performance indicators of one physics run: what `validate` gates on and `sweep` plots.
//!
//! Most come from [`PhysicsResult`]; the ones that need the run's history (standstills,
//! deadlocks, when the clearance was smallest, the paths for pictures) come from a [`Monitor`]
//! that watches every physics step. The monitor reads only what a test harness outside the
//! robots would see (poses, arrival flags, clearance), never the planners' state.

use crate::episode::{PhysicsResult, StepView};
use serde::{Deserialize, Serialize};

/// Whether a larger or a smaller value of a KPI is better.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Better {
    Higher,
    Lower,
}

/// Per run (a gate is checked on every run) or per case (over the case's seeds).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scope {
    Run,
    Case,
}

/// One KPI a gate may name.
pub struct KpiDef {
    pub name: &'static str,
    pub unit: &'static str,
    pub better: Better,
    pub scope: Scope,
    pub doc: &'static str,
}

/// Every KPI, in report order.
pub const KPIS: &[KpiDef] = &[
    KpiDef { name: "success_rate", unit: "fraction", better: Better::Higher, scope: Scope::Case, doc: "share of the case's seeds in which every robot arrived" },
    KpiDef { name: "all_arrived", unit: "bool", better: Better::Higher, scope: Scope::Run, doc: "1 when every robot reached its target within the time limit" },
    KpiDef { name: "makespan", unit: "s", better: Better::Lower, scope: Scope::Run, doc: "sim time when the last robot arrived (undefined when one did not)" },
    KpiDef { name: "robot_time", unit: "s", better: Better::Lower, scope: Scope::Run, doc: "the slowest robot's arrival time (undefined when one did not arrive)" },
    KpiDef { name: "path_length", unit: "m", better: Better::Lower, scope: Scope::Run, doc: "the longest odometry distance of any robot" },
    KpiDef { name: "shelf_contacts", unit: "count", better: Better::Lower, scope: Scope::Run, doc: "contacts of robots with shelves and walls" },
    KpiDef { name: "robot_contacts", unit: "count", better: Better::Lower, scope: Scope::Run, doc: "contacts between robots" },
    KpiDef { name: "min_clearance", unit: "m", better: Better::Higher, scope: Scope::Run, doc: "smallest distance of any robot's footprint to a shelf or wall" },
    KpiDef { name: "standstill", unit: "s", better: Better::Lower, scope: Scope::Run, doc: "longest time a robot stayed within still_radius of one point before it arrived" },
    KpiDef { name: "no_progress", unit: "s", better: Better::Lower, scope: Scope::Run, doc: "longest time a robot went without getting progress_distance closer to its target than it had been, before it arrived (catches oscillation as well as standstills)" },
    KpiDef { name: "deadlocks", unit: "count", better: Better::Lower, scope: Scope::Run, doc: "times two or more unarrived robots within deadlock_radius of each other were all standing still for deadlock_after" },
    KpiDef { name: "explored", unit: "fraction", better: Better::Higher, scope: Scope::Run, doc: "share of the free space the team observed" },
    KpiDef { name: "decisions", unit: "count", better: Better::Lower, scope: Scope::Run, doc: "most waypoint decisions made for one robot" },
    KpiDef { name: "timeouts", unit: "count", better: Better::Lower, scope: Scope::Run, doc: "robots that had not arrived when the sim-time limit ended the run" },
];

pub fn kpi_def(name: &str) -> Option<&'static KpiDef> {
    KPIS.iter().find(|k| k.name == name)
}

/// When a standstill counts as one and when stillness becomes a deadlock.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MonitorSettings {
    /// A robot that stays within this distance of one point is standing still (m).
    pub still_radius: f64,
    /// Robots standing still for this long (s) …
    pub deadlock_after: f64,
    /// … within this distance of each other (m) are deadlocked.
    pub deadlock_radius: f64,
    /// Path samples for pictures, every this many seconds of sim time.
    pub trace_every: f64,
    /// A robot makes progress when it gets this much closer to its target than ever before (m).
    pub progress_distance: f64,
}

impl Default for MonitorSettings {
    fn default() -> Self {
        MonitorSettings {
            still_radius: 0.05,
            deadlock_after: 10.0,
            deadlock_radius: 3.0,
            trace_every: 0.2,
            progress_distance: 0.5,
        }
    }
}

/// A moment of a run worth pointing at: a contact, the smallest clearance, a standstill, a
/// deadlock.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Event {
    pub kind: String,
    /// Sim time (s) when it happened (for a standstill or deadlock: when it began).
    pub time: f64,
    /// How long it lasted (s), for standstills and deadlocks.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub duration: Option<f64>,
    /// The robots involved, by name.
    pub robots: Vec<String>,
    pub x: f64,
    pub y: f64,
}

/// One robot's share of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotKpis {
    pub name: String,
    pub arrival: Option<f64>,
    pub path_length: f64,
    pub decisions: usize,
    pub standstill: f64,
    #[serde(default)]
    pub no_progress: f64,
    pub min_clearance: f64,
}

/// The KPIs of one run, with the events behind them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunKpis {
    pub sim_time: f64,
    pub time_limit: f64,
    pub all_arrived: bool,
    pub makespan: Option<f64>,
    pub shelf_contacts: u64,
    pub robot_contacts: u64,
    pub min_clearance: f64,
    pub standstill: f64,
    /// Longest time without progress towards the target (s).
    #[serde(default)]
    pub no_progress: f64,
    pub deadlocks: u64,
    pub explored: f64,
    pub timeouts: u64,
    pub robots: Vec<RobotKpis>,
    pub events: Vec<Event>,
}

/// A measured value with the moment and the robot it belongs to.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    /// `None`: undefined in this run (e.g. a makespan when a robot did not arrive).
    pub value: Option<f64>,
    pub time: Option<f64>,
    pub robot: Option<String>,
    /// Why the value is undefined, or what it refers to.
    pub note: Option<String>,
}

impl RunKpis {
    /// The value of a per-run KPI, the sim time of the event behind it and its robot.
    pub fn get(&self, name: &str) -> Option<Measured> {
        let not_arrived = || {
            let late: Vec<&str> = self.robots.iter().filter(|r| r.arrival.is_none()).map(|r| r.name.as_str()).collect();
            format!("{} did not arrive within {:.0} s", late.join(", "), self.time_limit)
        };
        let first = |kind: &str| self.events.iter().find(|e| e.kind == kind);
        let longest = |kind: &str| {
            self.events
                .iter()
                .filter(|e| e.kind == kind)
                .max_by(|a, b| a.duration.unwrap_or(0.0).total_cmp(&b.duration.unwrap_or(0.0)))
        };
        let m = |value: Option<f64>, time: Option<f64>, robot: Option<String>, note: Option<String>| Measured {
            value,
            time,
            robot,
            note,
        };
        Some(match name {
            "all_arrived" => m(
                Some(if self.all_arrived { 1.0 } else { 0.0 }),
                Some(self.makespan.unwrap_or(self.sim_time)),
                None,
                (!self.all_arrived).then(not_arrived),
            ),
            "makespan" => m(
                self.makespan,
                Some(self.makespan.unwrap_or(self.sim_time)),
                None,
                self.makespan.is_none().then(not_arrived),
            ),
            "robot_time" => {
                let slow = self.robots.iter().filter_map(|r| r.arrival.map(|a| (a, &r.name))).fold(
                    None,
                    |acc: Option<(f64, &String)>, x| if acc.is_none_or(|a| x.0 > a.0) { Some(x) } else { acc },
                );
                if self.all_arrived {
                    let (t, n) = slow.expect("every robot arrived");
                    m(Some(t), Some(t), Some(n.clone()), None)
                } else {
                    m(None, Some(self.sim_time), None, Some(not_arrived()))
                }
            }
            "path_length" => {
                let r = self.robots.iter().max_by(|a, b| a.path_length.total_cmp(&b.path_length))?;
                m(Some(r.path_length), Some(self.sim_time), Some(r.name.clone()), None)
            }
            "shelf_contacts" => {
                let e = first("shelf_contact");
                m(Some(self.shelf_contacts as f64), e.map(|e| e.time), e.map(|e| e.robots.join(", ")), None)
            }
            "robot_contacts" => {
                let e = first("robot_contact");
                m(Some(self.robot_contacts as f64), e.map(|e| e.time), e.map(|e| e.robots.join(", ")), None)
            }
            "min_clearance" => {
                let e = first("min_clearance");
                m(Some(self.min_clearance), e.map(|e| e.time), e.map(|e| e.robots.join(", ")), None)
            }
            "standstill" => {
                let e = longest("standstill");
                m(Some(self.standstill), e.map(|e| e.time), e.map(|e| e.robots.join(", ")), None)
            }
            "no_progress" => {
                let e = longest("no_progress");
                m(Some(self.no_progress), e.map(|e| e.time), e.map(|e| e.robots.join(", ")), None)
            }
            "deadlocks" => {
                let e = first("deadlock");
                m(Some(self.deadlocks as f64), e.map(|e| e.time), e.map(|e| e.robots.join(", ")), None)
            }
            "explored" => m(Some(self.explored), Some(self.sim_time), None, None),
            "decisions" => {
                let r = self.robots.iter().max_by_key(|r| r.decisions)?;
                m(Some(r.decisions as f64), Some(self.sim_time), Some(r.name.clone()), None)
            }
            "timeouts" => {
                m(Some(self.timeouts as f64), Some(self.sim_time), None, (self.timeouts > 0).then(not_arrived))
            }
            _ => return None,
        })
    }
}

/// Sampled path of one robot, for pictures.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    pub points: Vec<(f64, f64)>,
}

/// Watches a physics run step by step.
pub struct Monitor {
    s: MonitorSettings,
    /// Per robot: where and since when it stands (anchor of the current stillness).
    anchor: Vec<(f64, f64, f64)>,
    longest: Vec<f64>,
    standstills: Vec<Event>,
    deadlocked: bool,
    deadlocks: Vec<Event>,
    clearance: f64,
    clearance_event: Option<Event>,
    pub traces: Vec<Trace>,
    arrived: Vec<bool>,
    /// Per robot: best distance to the target so far, when and where it was reached.
    best: Vec<(f64, f64, f64, f64)>,
    stalled: Vec<f64>,
    stalls: Vec<Event>,
    next_trace: f64,
}

impl Monitor {
    pub fn new(settings: MonitorSettings, n: usize) -> Self {
        Monitor {
            s: settings,
            anchor: vec![(f64::NAN, f64::NAN, 0.0); n],
            longest: vec![0.0; n],
            standstills: Vec::new(),
            deadlocked: false,
            deadlocks: Vec::new(),
            clearance: f64::INFINITY,
            clearance_event: None,
            traces: vec![Trace::default(); n],
            arrived: vec![false; n],
            best: vec![(f64::INFINITY, 0.0, f64::NAN, f64::NAN); n],
            stalled: vec![0.0; n],
            stalls: Vec::new(),
            next_trace: 0.0,
        }
    }

    /// Closes robot `i`'s stretch without progress at time `t`.
    fn close_stall(&mut self, i: usize, t: f64, name: &str) {
        let (_, t0, x, y) = self.best[i];
        let d = t - t0;
        if d > self.stalled[i] {
            self.stalled[i] = d;
        }
        if d >= self.s.deadlock_after && !x.is_nan() {
            self.stalls.push(Event {
                kind: "no_progress".into(),
                time: t0,
                duration: Some(d),
                robots: vec![name.to_string()],
                x,
                y,
            });
        }
    }

    fn close_stillness(&mut self, i: usize, t: f64, name: &str) {
        let (x, y, t0) = self.anchor[i];
        let d = t - t0;
        if d > self.longest[i] {
            self.longest[i] = d;
        }
        if d >= self.s.deadlock_after {
            self.standstills.push(Event {
                kind: "standstill".into(),
                time: t0,
                duration: Some(d),
                robots: vec![name.to_string()],
                x,
                y,
            });
        }
    }

    /// Call after every physics step.
    pub fn observe(&mut self, v: &StepView) {
        let run = v.run;
        let t = run.sim.time();
        let names = &run.scenario.scenario.robots;
        let n = run.n_robots();
        let sample = t >= self.next_trace;
        if sample {
            self.next_trace = t + self.s.trace_every;
        }
        for i in 0..n {
            let p = run.sim.pose(run.robots[i].handle);
            if !self.arrived[i] && (sample || run.robots[i].done) {
                self.traces[i].points.push((p.x, p.y));
                self.arrived[i] = run.robots[i].done;
            }
            let c = run.sim.min_clearance(run.robots[i].handle);
            if c < self.clearance {
                self.clearance = c;
                self.clearance_event = Some(Event {
                    kind: "min_clearance".into(),
                    time: t,
                    duration: None,
                    robots: vec![names[i].name.clone()],
                    x: p.x,
                    y: p.y,
                });
            }
            if run.robots[i].done {
                if !self.anchor[i].0.is_nan() {
                    self.close_stillness(i, t, &names[i].name);
                    self.anchor[i].0 = f64::NAN;
                    self.close_stall(i, t, &names[i].name);
                }
                continue;
            }
            let (tx, ty) = run.robots[i].target;
            let dist = (p.x - tx).hypot(p.y - ty);
            if self.best[i].0.is_infinite() {
                self.best[i] = (dist, t, p.x, p.y);
            } else if dist < self.best[i].0 - self.s.progress_distance {
                self.close_stall(i, t, &names[i].name);
                self.best[i] = (dist, t, p.x, p.y);
            }
            let (ax, ay, _) = self.anchor[i];
            if ax.is_nan() {
                self.anchor[i] = (p.x, p.y, t);
            } else if (p.x - ax).hypot(p.y - ay) > self.s.still_radius {
                self.close_stillness(i, t, &names[i].name);
                self.anchor[i] = (p.x, p.y, t);
            }
        }
        // Deadlock: two unarrived robots near each other, both still for deadlock_after.
        let still: Vec<usize> = (0..n)
            .filter(|&i| {
                !run.robots[i].done && !self.anchor[i].0.is_nan() && t - self.anchor[i].2 >= self.s.deadlock_after
            })
            .collect();
        let mut involved: Vec<usize> = Vec::new();
        for (a, &i) in still.iter().enumerate() {
            for &j in &still[a + 1..] {
                let (pi, pj) = (self.anchor[i], self.anchor[j]);
                if (pi.0 - pj.0).hypot(pi.1 - pj.1) <= self.s.deadlock_radius {
                    for k in [i, j] {
                        if !involved.contains(&k) {
                            involved.push(k);
                        }
                    }
                }
            }
        }
        let now = !involved.is_empty();
        if now && !self.deadlocked {
            involved.sort_unstable();
            let begun = involved.iter().map(|&k| self.anchor[k].2).fold(f64::NEG_INFINITY, f64::max);
            let (x, y) = (self.anchor[involved[0]].0, self.anchor[involved[0]].1);
            self.deadlocks.push(Event {
                kind: "deadlock".into(),
                time: begun,
                duration: None,
                robots: involved.iter().map(|&k| names[k].name.clone()).collect(),
                x,
                y,
            });
        }
        if let (true, false, Some(last)) = (self.deadlocked, now, self.deadlocks.last_mut()) {
            last.duration = Some(t - last.time);
        }
        self.deadlocked = now;
    }

    /// The run's KPIs: the result plus what the monitor saw.
    pub fn finish(mut self, r: &PhysicsResult, time_limit: f64) -> (RunKpis, Vec<Trace>) {
        let t = r.sim_time;
        for i in 0..r.robots.len() {
            if !self.anchor[i].0.is_nan() {
                let name = r.robots[i].name.clone();
                self.close_stillness(i, t, &name);
                self.close_stall(i, t, &name);
            }
        }
        if let (true, Some(last)) = (self.deadlocked, self.deadlocks.last_mut()) {
            last.duration = Some(t - last.time);
        }
        let mut events: Vec<Event> = Vec::new();
        // A contact between two robots is reported by both: count the pair once.
        let mut pairs = std::collections::BTreeSet::new();
        let mut shelf_contacts = 0u64;
        for c in &r.contacts {
            let robot = r.robots[c.robot].name.clone();
            let other = c.with.strip_prefix("robot ").and_then(|k| k.parse::<usize>().ok());
            match other {
                Some(k) => {
                    if pairs.insert((c.time.to_bits(), c.robot.min(k), c.robot.max(k))) {
                        let name = r.robots.get(k).map(|o| o.name.clone()).unwrap_or_else(|| c.with.clone());
                        events.push(Event {
                            kind: "robot_contact".into(),
                            time: c.time,
                            duration: None,
                            robots: vec![robot, name],
                            x: c.x,
                            y: c.y,
                        });
                    }
                }
                None => {
                    shelf_contacts += 1;
                    events.push(Event {
                        kind: "shelf_contact".into(),
                        time: c.time,
                        duration: None,
                        robots: vec![robot],
                        x: c.x,
                        y: c.y,
                    });
                }
            }
        }
        events.extend(self.clearance_event.take());
        events.extend(self.standstills.drain(..));
        events.extend(self.stalls.drain(..));
        events.extend(self.deadlocks.iter().cloned());
        events.sort_by(|a, b| a.time.total_cmp(&b.time).then_with(|| a.kind.cmp(&b.kind)));
        let robots: Vec<RobotKpis> = r
            .robots
            .iter()
            .enumerate()
            .map(|(i, rr)| RobotKpis {
                name: rr.name.clone(),
                arrival: rr.arrival_time,
                path_length: rr.odometry_distance,
                decisions: rr.decisions,
                standstill: self.longest[i],
                no_progress: self.stalled[i],
                // JSON has no infinity: a run too short to measure reports "far" as 1e9 m.
                min_clearance: rr.min_clearance.min(1e9),
            })
            .collect();
        let k = RunKpis {
            sim_time: t,
            time_limit,
            all_arrived: r.success,
            makespan: r.makespan,
            shelf_contacts,
            robot_contacts: pairs.len() as u64,
            min_clearance: r.robots.iter().map(|x| x.min_clearance).fold(1e9, f64::min),
            standstill: self.longest.iter().copied().fold(0.0, f64::max),
            no_progress: self.stalled.iter().copied().fold(0.0, f64::max),
            deadlocks: self.deadlocks.len() as u64,
            explored: r.explored_rate,
            timeouts: r.robots.iter().filter(|x| x.arrival_time.is_none()).count() as u64,
            robots,
            events,
        };
        (k, self.traces)
    }
}
