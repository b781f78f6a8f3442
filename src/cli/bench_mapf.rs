//! The MAPF solver benchmark (`orion-sim bench mapf`): MovingAI warehouse instances vs the reference timings.

use std::path::PathBuf;
use std::time::Duration;

use crate::error::InputError;
use crate::mapf::{solve, SolveOptions, Solver};

/// Options of `bench mapf`.
#[derive(clap::Args, Debug)]
pub struct MapfArgs {
    /// Folder with `warehouse-10-20-10-2-1.map` and its `-random-N.scen` files.
    #[arg(long, default_value = "../shared/data/movingai")]
    pub data: PathBuf,
    /// Agent counts.
    #[arg(long, value_delimiter = ',', default_value = "10,50,100,200,500")]
    pub ks: Vec<usize>,
    /// Solvers.
    #[arg(long, value_delimiter = ',', value_enum, default_value = "eecbs,lns2")]
    pub solvers: Vec<Solver>,
    /// Scenario numbers.
    #[arg(long, value_delimiter = ',', default_value = "1,2,3,4,5,6,7,8,9,10,11,12,13,14,15")]
    pub scens: Vec<usize>,
    /// Per-instance time limit in seconds.
    #[arg(long = "time-limit", default_value_t = 30.0)]
    pub time_limit: f64,
    /// EECBS suboptimality bound.
    #[arg(long, default_value_t = 1.2)]
    pub w: f64,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Solve each instance this many times and average its time (thread CPU time is counted
    /// in scheduler ticks of a few ms, so small instances need repeats).
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
}

/// CPU time of the calling thread in ms (Linux `schedstat`; `None` elsewhere). The machines
/// that run benchmarks are often shared, and CPU time is far less sensitive to that than wall time.
fn thread_cpu_ms() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns / 1e6)
}

/// Reference solver times on this map, one core (docs/mapf.md), in ms.
fn reference_ms(solver: Solver, k: usize) -> Option<f64> {
    match (solver, k) {
        (Solver::Eecbs, 10) => Some(2.0),
        (Solver::Eecbs, 50) => Some(28.0),
        (Solver::Eecbs, 100) => Some(129.0),
        (Solver::Lns2, 10) => Some(1.4),
        (Solver::Lns2, 50) => Some(7.0),
        (Solver::Lns2, 100) => Some(29.0),
        _ => None,
    }
}

pub fn run_mapf(args: MapfArgs) -> anyhow::Result<()> {
    if !(args.time_limit > 0.0) {
        return Err(InputError::new("--time-limit", "must be positive").into());
    }
    let map = args.data.join("warehouse-10-20-10-2-1.map");
    println!("times per solved instance; cpu = thread CPU time, ratio = mean cpu / reference");
    println!(
        "{:>5} {:>6} {:>7} {:>10} {:>10} {:>10} {:>10} {:>8} {:>8} {:>9}",
        "k", "solver", "solved", "wall_ms", "cpu_ms", "median_cpu", "max_cpu", "ref_ms", "ratio", "soc/lb"
    );
    for &k in &args.ks {
        for &solver in &args.solvers {
            let mut times = Vec::new();
            let mut cpu = Vec::new();
            let mut ratios = Vec::new();
            let mut failures = Vec::new();
            let mut attempted = 0;
            for &s in &args.scens {
                let scen = args.data.join(format!("warehouse-10-20-10-2-1-random-{s}.scen"));
                let (graph, starts, goals) = super::mapf::load_instance(&map, &scen, k, true)?;
                attempted += 1;
                let opts = SolveOptions {
                    solver,
                    w: args.w,
                    time_limit: Some(Duration::from_secs_f64(args.time_limit)),
                    seed: args.seed,
                    goal_blocking: true,
                    anytime: false,
                };
                let reps = args.repeat.max(1);
                let c0 = thread_cpu_ms();
                let mut result = solve(&graph, &starts, &goals, &opts);
                let mut wall = result.as_ref().map_or(0.0, |s| s.elapsed.as_secs_f64() * 1e3);
                for _ in 1..reps {
                    if result.is_err() {
                        break;
                    }
                    result = solve(&graph, &starts, &goals, &opts);
                    wall += result.as_ref().map_or(0.0, |s| s.elapsed.as_secs_f64() * 1e3);
                }
                let c1 = thread_cpu_ms();
                match result {
                    Ok(sol) => {
                        let wall = wall / reps as f64;
                        times.push(wall);
                        // solve() ends with validation, which is not solver time: time it
                        // separately and subtract it.
                        let v0 = thread_cpu_ms();
                        for _ in 0..reps {
                            let _ = crate::mapf::validate(&graph, &starts, &goals, &sol.paths, true);
                        }
                        let v1 = thread_cpu_ms();
                        cpu.push(match (c0, c1, v0, v1) {
                            (Some(a), Some(b), Some(c), Some(d)) => ((b - a) - (d - c)).max(0.0) / reps as f64,
                            _ => wall,
                        });
                        ratios.push(sol.soc as f64 / sol.lower_bound as f64);
                    }
                    Err(e) => failures.push(format!("scen {s}: {e}")),
                }
            }
            let mut sorted = cpu.clone();
            sorted.sort_by(f64::total_cmp);
            let mean = |v: &[f64]| {
                if v.is_empty() {
                    f64::NAN
                } else {
                    v.iter().sum::<f64>() / v.len() as f64
                }
            };
            let m = mean(&cpu);
            let median = if sorted.is_empty() { f64::NAN } else { sorted[sorted.len() / 2] };
            let max = sorted.last().copied().unwrap_or(f64::NAN);
            let (rs, ratio) = match reference_ms(solver, k) {
                Some(r) => (format!("{r:.1}"), format!("{:.2}", m / r)),
                None => ("-".into(), "-".into()),
            };
            println!(
                "{:>5} {:>6} {:>7} {:>10.2} {:>10.2} {:>10.2} {:>10.2} {:>8} {:>8} {:>9.4}",
                k,
                solver.name(),
                format!("{}/{}", times.len(), attempted),
                mean(&times),
                m,
                median,
                max,
                rs,
                ratio,
                mean(&ratios)
            );
            for f in failures {
                println!("      {f}");
            }
        }
    }
    Ok(())
}
