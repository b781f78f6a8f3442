//! `orion-sim validate SUITE.toml`: every case × seed of a suite, KPI gates, regression against a
//! baseline, JUnit / JSON / markdown reports; `--shard K/N` and `--resume` for CI batches.
//! Exit 0 when everything passes, 1 when a gate, a regression check or a run fails, 2 on bad input.

use crate::error::InputError;
use crate::validate::{self, FailureOutputs, Report, RunsLog, Shard};
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Suite file (TOML), e.g. scenarios/suites/smoke.toml.
    pub suite: PathBuf,
    /// Write the JUnit XML report here.
    #[arg(long)]
    pub junit: Option<PathBuf>,
    /// Write the JSON report here (the input of `merge` and of `--baseline`).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write a markdown summary here (e.g. $GITHUB_STEP_SUMMARY).
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// Parallel runs (each run is single-threaded; results do not depend on this).
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Compare with a stored baseline (a JSON report of an earlier run).
    #[arg(long)]
    pub baseline: Option<PathBuf>,
    /// Store this run's JSON report as the baseline.
    #[arg(long)]
    pub write_baseline: Option<PathBuf>,
    /// Record every failing run as MCAP into this folder.
    #[arg(long)]
    pub record_failures: Option<PathBuf>,
    /// Draw every failing run (PNG) into this folder; the markdown summary links them.
    #[arg(long)]
    pub plots: Option<PathBuf>,
    /// Run only the K-th of N deterministic slices (1-based), e.g. 2/3.
    #[arg(long)]
    pub shard: Option<String>,
    /// Keep the finished runs in the runs log and run only the rest.
    #[arg(long)]
    pub resume: bool,
    /// The runs log (JSONL, one line per finished run). Default: next to --json (F.runs.jsonl),
    /// else SUITE-NAME[.shard-K-of-N].runs.jsonl in the current folder.
    #[arg(long)]
    pub runs_log: Option<PathBuf>,
    /// Run only this case (its id as in the report).
    #[arg(long)]
    pub case: Option<String>,
    /// Run only this seed.
    #[arg(long)]
    pub seed: Option<u64>,
}

/// Fails now, before any run, when an output cannot be written.
pub fn check_output(path: &Path) -> Result<(), InputError> {
    if path.is_dir() {
        return Err(InputError::new(path, "is a folder; an output file is expected here"));
    }
    let existed = path.exists();
    std::fs::OpenOptions::new()
        .append(true)
        .create(true)
        .open(path)
        .map_err(|e| InputError::new(path, format!("cannot write here: {e}")))?;
    if !existed {
        let _ = std::fs::remove_file(path);
    }
    Ok(())
}

pub fn check_output_dir(path: &Path) -> Result<(), InputError> {
    std::fs::create_dir_all(path).map_err(|e| InputError::new(path, format!("cannot create the folder: {e}")))?;
    let probe = path.join(".orion-sim-write-test");
    std::fs::write(&probe, b"").map_err(|e| InputError::new(path, format!("cannot write into the folder: {e}")))?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}

/// Reads a JSON report (a baseline, or a shard for `merge`).
pub fn read_report(path: &Path) -> Result<Report, InputError> {
    let text = std::fs::read_to_string(path).map_err(|e| InputError::new(path, format!("cannot read: {e}")))?;
    serde_json::from_str(&text)
        .map_err(|e| InputError::new(path, format!("not an orion-sim validate JSON report: {e}")))
}

/// Writes the reports that were asked for and prints the verdict; Err (exit 1) when it failed.
pub fn write_outputs(
    report: &Report,
    json: Option<&Path>,
    junit: Option<&Path>,
    markdown: Option<&Path>,
    write_baseline: Option<&Path>,
    plots: Option<&Path>,
) -> anyhow::Result<()> {
    let write =
        |p: &Path, text: &str| std::fs::write(p, text).map_err(|e| InputError::new(p, format!("cannot write: {e}")));
    let json_text = validate::to_json(report);
    if let Some(p) = json {
        write(p, &json_text)?;
    }
    if let Some(p) = write_baseline {
        write(p, &json_text)?;
    }
    if let Some(p) = junit {
        write(p, &validate::to_junit(report))?;
    }
    if let Some(p) = markdown {
        write(p, &validate::to_markdown(report, plots))?;
    }
    let t = &report.totals;
    println!(
        "{}{}: {} runs, {} passed, {} failed, {} errors; {} of {} cases failed their aggregate checks; {} regressions; {} flaky-looking",
        report.suite,
        report.partial.as_ref().map(|p| format!(" ({p})")).unwrap_or_default(),
        t.runs,
        t.passed,
        t.failed,
        t.errors,
        t.cases_failed,
        t.cases,
        t.regressions,
        t.flaky
    );
    for v in report.runs.iter().filter(|v| v.status != validate::Status::Pass) {
        let what = v.failure_text();
        println!("FAIL {} seed {}: {what}\n     reproduce: {}", v.case, v.seed, v.reproduce);
    }
    for c in report.cases.iter().filter(|c| c.status != validate::Status::Pass) {
        for g in c.gates.iter().filter(|g| !g.pass) {
            println!("FAIL {} (aggregate): {}", c.id, g.text());
        }
        for x in c.regression.iter().filter(|x| x.regressed) {
            println!("FAIL {} (regression): {}: {}", c.id, x.kpi, x.detail);
        }
    }
    for c in report.cases.iter().filter(|c| c.flaky.is_some()) {
        println!("flaky-looking {}: {}", c.id, c.flaky.as_deref().unwrap_or(""));
    }
    if report.passed {
        Ok(())
    } else {
        Err(crate::error::ResultFailed(format!(
            "{} failed: {} failing runs, {} errors, {} failing cases",
            report.suite, t.failed, t.errors, t.cases_failed
        ))
        .into())
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if args.jobs == 0 || args.jobs > 1024 {
        return Err(InputError::new("--jobs", format!("must be in 1..=1024, got {}", args.jobs)).into());
    }
    let (plan, runnables) = validate::load_suite(&args.suite)?;
    let shard = args.shard.as_deref().map(Shard::parse).transpose()?;
    if let Some(c) = &args.case {
        if !plan.cases.iter().any(|x| &x.id == c) {
            let ids: Vec<&str> = plan.cases.iter().map(|x| x.id.as_str()).collect();
            return Err(InputError::new(
                "--case",
                format!("no case \"{c}\" in {} (cases: {})", args.suite.display(), ids.join(", ")),
            )
            .into());
        }
    }
    let refs: Vec<_> = plan
        .run_refs()
        .into_iter()
        .filter(|r| shard.is_none_or(|s| s.holds(r.index)))
        .filter(|r| args.case.as_ref().is_none_or(|c| &plan.cases[r.case].id == c))
        .filter(|r| args.seed.is_none_or(|s| r.seed == s))
        .collect();
    if refs.is_empty() {
        return Err(InputError::new(&args.suite, "the selection (--shard/--case/--seed) holds no runs").into());
    }
    let mut partial: Vec<String> = Vec::new();
    if let Some(s) = shard {
        partial.push(s.label());
    }
    if let Some(c) = &args.case {
        partial.push(format!("case {c}"));
    }
    if let Some(s) = args.seed {
        partial.push(format!("seed {s}"));
    }
    let partial = (!partial.is_empty()).then(|| partial.join(", "));
    // Every output is checked before the first run.
    for p in [&args.json, &args.junit, &args.markdown, &args.write_baseline].into_iter().flatten() {
        check_output(p)?;
    }
    for d in [&args.record_failures, &args.plots].into_iter().flatten() {
        check_output_dir(d)?;
    }
    let baseline = match &args.baseline {
        Some(p) => Some((p.display().to_string(), read_report(p)?)),
        None => None,
    };
    let log_path = args.runs_log.clone().unwrap_or_else(|| match &args.json {
        Some(j) => j.with_extension("runs.jsonl"),
        None => {
            let sfx = shard.map(|s| format!(".shard-{}-of-{}", s.k, s.n)).unwrap_or_default();
            PathBuf::from(format!("{}{sfx}.runs.jsonl", plan.suite))
        }
    });
    let (mut log, kept) = RunsLog::open(&log_path, &plan, partial.clone(), args.resume)?;
    let todo: Vec<_> = refs.iter().filter(|r| !kept.iter().any(|k| k.index == r.index)).cloned().collect();
    if args.resume {
        eprintln!(
            "{}: {} runs already in {}, {} to run",
            plan.suite,
            refs.len() - todo.len(),
            log_path.display(),
            todo.len()
        );
    }
    let out = FailureOutputs { record_dir: args.record_failures.clone(), plots_dir: args.plots.clone() };
    let t0 = std::time::Instant::now();
    let mut records = validate::execute(&plan, &runnables, &todo, args.jobs, &mut log, &out)?;
    let wall = t0.elapsed().as_secs_f64();
    records.extend(kept.into_iter().filter(|k| refs.iter().any(|r| r.index == k.index)));
    records.sort_by_key(|r| r.index);
    let report = validate::evaluate(&plan, &records, baseline.as_ref().map(|(p, r)| (p.as_str(), r)), partial);
    eprintln!("{} runs in {wall:.1} s wall on {} jobs; runs log {}", todo.len(), args.jobs, log_path.display());
    write_outputs(
        &report,
        args.json.as_deref(),
        args.junit.as_deref(),
        args.markdown.as_deref(),
        args.write_baseline.as_deref(),
        args.plots.as_deref(),
    )
}
