//! `orion-sim eval`: one graph-mode episode per map pair, a Table I-style summary, JSON.
//!
//! Every finished episode is appended to a JSON Lines log as it ends (a header line with the
//! settings, then one `{"index": i, "episode": {…}}` line per episode, in the order they
//! finish), so that a run cut short keeps what it did: `--resume` reads the log back (a last
//! line cut short by a kill is dropped), runs only the missing episodes, and reports exactly
//! what an uninterrupted run reports (episodes in map order, whatever the threads).

use super::common::{episode_seed, map_pairs};
use crate::episode::{ConflictRules, EpisodeConfig, EpisodeResult, GraphEpisode};
use crate::error::{InputError, InputResult};
use crate::map::load_orion_pair;
use crate::metrics::Summary;
use crate::planner::PlannerSpec;
use anyhow::Context;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Folder of prior maps (ORION PNGs).
    #[arg(long)]
    pub prior_dir: PathBuf,
    /// Folder of ground-truth maps (same file names).
    #[arg(long)]
    pub truth_dir: PathBuf,
    /// Team size.
    #[arg(long)]
    pub agents: usize,
    /// Only these maps (file stems, comma separated), e.g. img_0,img_3.
    #[arg(long, value_delimiter = ',')]
    pub maps: Option<Vec<String>>,
    /// Planner: greedy (and the others listed by the error message for an unknown name).
    #[arg(long, default_value = "greedy")]
    pub planner: String,
    /// Network weights (.pth or .safetensors) for network planners.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Step limit of an episode.
    #[arg(long, default_value_t = 128)]
    pub max_steps: usize,
    /// Ablation "w/o dual-stage" (orion only): finish on arrival, no scripted moves.
    #[arg(long)]
    pub single_stage: bool,
    /// Network ablations (orion only; comma separated): without-option, without-current,
    /// without-combined. Weights trained with `[ablation]` need the same here.
    #[arg(long, default_value = "none")]
    pub ablation: String,
    /// Use the reference's conflict rules (swaps allowed, finished agents do not block).
    #[arg(long)]
    pub reference_conflicts: bool,
    /// Base seed of the per-episode random streams.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write {"summary": …, "episodes": […]} here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// The episodes log (JSON Lines, one line per finished episode, flushed as it ends).
    /// Default: F.episodes.jsonl next to `--json F` (no log without either).
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Continue a run cut short: keep the episodes already in the log, run only the others.
    /// The log must come from the same settings (maps, agents, planner, weights, steps, seed).
    #[arg(long)]
    pub resume: bool,
}

/// The episodes log's first line: the settings the episodes depend on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct LogHeader {
    kind: String,
    maps: Vec<String>,
    agents: usize,
    planner: String,
    weights: Option<String>,
    single_stage: bool,
    #[serde(default = "no_ablation")]
    ablation: String,
    reference_conflicts: bool,
    max_steps: usize,
    seed: u64,
}

fn no_ablation() -> String {
    "none".into()
}

/// One episode of the log, as written.
#[derive(Serialize)]
struct LogLine<'a> {
    index: usize,
    episode: &'a EpisodeResult,
}

/// One episode of the log, as read back.
#[derive(Deserialize)]
struct LoggedLine {
    index: usize,
    episode: EpisodeResult,
}

/// The open episodes log; lines are appended whole and flushed one by one.
struct EpisodesLog {
    path: PathBuf,
    file: std::fs::File,
}

impl EpisodesLog {
    /// Opens the log: a fresh one (truncating) with its header, or with `resume` the episodes
    /// already in it (by map index), which must come from the same settings. The log is cut
    /// back to its last complete line, so that new lines follow whole ones.
    fn open(path: &Path, header: &LogHeader, resume: bool) -> InputResult<(EpisodesLog, Vec<Option<EpisodeResult>>)> {
        let mut kept: Vec<Option<EpisodeResult>> = vec![None; header.maps.len()];
        let write_err = |e: std::io::Error| InputError::new(path, format!("cannot write the episodes log: {e}"));
        if resume && path.is_file() {
            let text =
                std::fs::read(path).map_err(|e| InputError::new(path, format!("cannot read the episodes log: {e}")))?;
            // Only whole lines count: a line without its newline was cut short by a kill.
            let whole = text.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
            let text = std::str::from_utf8(&text[..whole]).map_err(|e| {
                let line = text[..e.valid_up_to()].iter().filter(|&&b| b == b'\n').count() + 1;
                InputError::new(path, format!("line {line}: not UTF-8 text"))
            })?;
            let mut lines = text.lines();
            if let Some(first) = lines.next() {
                let h: LogHeader = serde_json::from_str(first)
                    .map_err(|e| InputError::new(path, format!("line 1: not an eval episodes-log header: {e}")))?;
                if h != *header {
                    return Err(InputError::new(
                        path,
                        format!("line 1: {}; remove the log or drop --resume", differences(&h, header)),
                    ));
                }
                for (i, l) in lines.enumerate() {
                    let n = i + 2;
                    let line: LoggedLine = serde_json::from_str(l)
                        .map_err(|e| InputError::new(path, format!("line {n}: not an episode record: {e}")))?;
                    let e = line.episode;
                    let known = header.maps.get(line.index).is_some_and(|m| *m == e.map) && e.agents == header.agents;
                    if !known {
                        return Err(InputError::new(
                            path,
                            format!(
                                "line {n}: episode {} (map `{}`, {} agents) is not in this evaluation",
                                line.index, e.map, e.agents
                            ),
                        ));
                    }
                    if kept[line.index].is_none() {
                        kept[line.index] = Some(e);
                    }
                }
                let file = std::fs::OpenOptions::new().write(true).open(path).map_err(write_err)?;
                file.set_len(whole as u64).map_err(write_err)?;
                drop(file);
                let file = std::fs::OpenOptions::new().append(true).open(path).map_err(write_err)?;
                return Ok((EpisodesLog { path: path.to_path_buf(), file }, kept));
            }
        }
        let mut file = std::fs::File::create(path).map_err(write_err)?;
        let mut line = serde_json::to_string(header).expect("the header serialises");
        line.push('\n');
        file.write_all(line.as_bytes()).map_err(write_err)?;
        file.flush().map_err(write_err)?;
        Ok((EpisodesLog { path: path.to_path_buf(), file }, kept))
    }

    /// Appends one finished episode as one line, written whole and flushed.
    fn append(&mut self, index: usize, episode: &EpisodeResult) -> InputResult<()> {
        let mut line = serde_json::to_string(&LogLine { index, episode }).expect("an episode serialises");
        line.push('\n');
        self.file
            .write_all(line.as_bytes())
            .and_then(|_| self.file.flush())
            .map_err(|e| InputError::new(&self.path, format!("cannot append to the episodes log: {e}")))
    }
}

/// Which settings of a log's header differ from this run's, e.g. `max_steps 12 (this run: 20)`.
fn differences(log: &LogHeader, run: &LogHeader) -> String {
    let (a, b) = (serde_json::to_value(log).expect("serialises"), serde_json::to_value(run).expect("serialises"));
    let mut out = Vec::new();
    if let (Some(a), Some(b)) = (a.as_object(), b.as_object()) {
        for (k, v) in b {
            let w = a.get(k).unwrap_or(&serde_json::Value::Null);
            if w != v {
                out.push(format!("{k} {w} (this run: {v})"));
            }
        }
    }
    format!("the log comes from other settings: {}", out.join(", "))
}

/// `F.episodes.jsonl` next to `F` (`out.json` → `out.episodes.jsonl`).
fn default_log(json: &Path) -> PathBuf {
    json.with_extension("episodes.jsonl")
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if let Some(p) = &args.json {
        super::validate::check_output(p)?;
    }
    let log_path = args.log.clone().or_else(|| args.json.as_deref().map(default_log));
    match &log_path {
        Some(p) => {
            if args.json.as_deref() == Some(p.as_path()) {
                return Err(InputError::new(p, "is both the --json report and the --log episodes log").into());
            }
            super::validate::check_output(p)?;
        }
        None if args.resume => {
            return Err(InputError::new("--resume", "needs the episodes log: give --log FILE or --json F").into())
        }
        None => {}
    }
    let pairs = map_pairs(&args.prior_dir, &args.truth_dir, args.maps.as_deref())?;
    let mut spec = PlannerSpec::new(&args.planner, args.weights.as_deref())?;
    if args.single_stage {
        if spec.name != "orion" {
            return Err(crate::error::InputError::new("--single-stage", "applies to --planner orion only").into());
        }
        spec.single_stage = true;
    }
    spec.ablation = crate::planner::Ablation::parse(&args.ablation).map_err(|m| InputError::new("--ablation", m))?;
    if !spec.ablation.is_none() && spec.name != "orion" {
        return Err(InputError::new("--ablation", "applies to --planner orion only").into());
    }
    let conflicts = if args.reference_conflicts { ConflictRules::reference() } else { ConflictRules::default() };
    let header = LogHeader {
        kind: "eval-episodes".into(),
        maps: pairs
            .iter()
            .map(|(_, truth)| truth.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default())
            .collect(),
        agents: args.agents,
        planner: args.planner.clone(),
        weights: args.weights.as_ref().map(|w| w.display().to_string()),
        single_stage: args.single_stage,
        ablation: spec.ablation.label(),
        reference_conflicts: args.reference_conflicts,
        max_steps: args.max_steps,
        seed: args.seed,
    };
    let (log, kept) = match &log_path {
        Some(p) => {
            let (log, kept) = EpisodesLog::open(p, &header, args.resume)?;
            if args.resume {
                let done = kept.iter().filter(|k| k.is_some()).count();
                eprintln!("resuming from {}: {done} of {} episodes already done", p.display(), pairs.len());
            }
            (Some(Mutex::new(log)), kept)
        }
        None => (None, vec![None; pairs.len()]),
    };
    let todo: Vec<usize> = (0..pairs.len()).filter(|&i| kept[i].is_none()).collect();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(args.threads.unwrap_or(0)).build()?;
    let bar = indicatif::ProgressBar::new(pairs.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} episodes [{elapsed_precise} < {eta}] {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_position((pairs.len() - todo.len()) as u64);
    let started = std::time::Instant::now();
    let results: Vec<anyhow::Result<EpisodeResult>> = pool.install(|| {
        todo.par_iter()
            .map(|&i| {
                let (prior, truth) = &pairs[i];
                let pair = load_orion_pair(prior, truth, args.agents)?;
                let cfg =
                    EpisodeConfig { max_steps: args.max_steps, conflicts, seed: episode_seed(args.seed, &pair.name()) };
                let mut planner = spec.build();
                let mut ep = GraphEpisode::new(&pair, args.agents, cfg)?;
                let r = ep.run(planner.as_mut()).with_context(|| format!("episode on {}", pair.name()))?;
                if let Some(log) = &log {
                    log.lock().unwrap_or_else(|p| p.into_inner()).append(i, &r)?;
                }
                bar.inc(1);
                Ok(r)
            })
            .collect()
    });
    bar.finish_and_clear();
    // Map order, whichever episodes came from the log and whichever finished first.
    let mut ran = todo.into_iter().zip(results);
    let mut episodes = Vec::with_capacity(pairs.len());
    for k in kept {
        match k {
            Some(e) => episodes.push(e),
            None => episodes.push(ran.next().expect("one result per episode run").1?),
        }
    }
    let wall = started.elapsed().as_secs_f64();
    let mut label = if args.single_stage { format!("{}-single-stage", args.planner) } else { args.planner.clone() };
    if !spec.ablation.is_none() {
        label = format!("{label}-{}", spec.ablation.label());
    }
    let summary = Summary::of(&label, args.agents, &episodes);
    println!("{}", Summary::table_header());
    println!("{}", summary.table_row());
    println!(
        "explored rate {:.3} · {} episodes in {:.1} s wall · failed: {}",
        summary.explored_rate.map(|m| m.mean).unwrap_or(0.0),
        episodes.len(),
        wall,
        if summary.failed_maps.is_empty() { "none".to_string() } else { summary.failed_maps.join(", ") }
    );
    if let Some(path) = &args.json {
        let doc = serde_json::json!({ "summary": summary, "episodes": episodes });
        std::fs::write(path, serde_json::to_string_pretty(&doc)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
