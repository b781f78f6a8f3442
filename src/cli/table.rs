//! `orion-sim table EVAL.json…`: the results table of several `eval --json` files — each
//! planner over its own successful episodes, and the paired comparison over the episodes
//! that every planner of the same team size solved.

use crate::error::InputError;
use crate::metrics::MeanStd;
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Files written by `orion-sim eval --json`.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
}

struct Ep {
    map: String,
    success: bool,
    max: f64,
    mean: f64,
    min: f64,
    steps: f64,
}

struct Run {
    planner: String,
    agents: usize,
    eps: Vec<Ep>,
}

fn load(path: &PathBuf) -> anyhow::Result<Run> {
    let text = std::fs::read_to_string(path).map_err(|e| InputError::new(path, format!("cannot read: {e}")))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| InputError::new(path, format!("not JSON: {e}")))?;
    let bad = |what: &str| InputError::new(path, format!("not an `eval --json` file: {what}"));
    let s = v.get("summary").ok_or_else(|| bad("no `summary`"))?;
    let planner = s.get("planner").and_then(|p| p.as_str()).ok_or_else(|| bad("no summary.planner"))?.to_string();
    let agents = s.get("agents").and_then(|p| p.as_u64()).ok_or_else(|| bad("no summary.agents"))? as usize;
    let mut eps = Vec::new();
    for (i, e) in v.get("episodes").and_then(|e| e.as_array()).ok_or_else(|| bad("no `episodes`"))?.iter().enumerate() {
        let f = |k: &str| e.get(k).and_then(|x| x.as_f64()).ok_or_else(|| bad(&format!("episode {i} lacks `{k}`")));
        eps.push(Ep {
            map: e.get("map").and_then(|m| m.as_str()).ok_or_else(|| bad(&format!("episode {i} lacks `map`")))?.into(),
            success: e
                .get("success")
                .and_then(|m| m.as_bool())
                .ok_or_else(|| bad(&format!("episode {i} lacks `success`")))?,
            max: f("max_dist")?,
            mean: f("mean_dist")?,
            min: f("min_dist")?,
            steps: f("steps")?,
        });
    }
    Ok(Run { planner, agents, eps })
}

fn cell(v: &[f64]) -> String {
    MeanStd::of(v).map(|m| format!("{:.2} ± {:.2}", m.mean, m.std)).unwrap_or_else(|| "–".into())
}

fn row(r: &Run, maps: Option<&BTreeSet<String>>) -> String {
    let sel: Vec<&Ep> = r.eps.iter().filter(|e| e.success && maps.is_none_or(|m| m.contains(&e.map))).collect();
    let col = |f: fn(&Ep) -> f64| sel.iter().map(|e| f(e)).collect::<Vec<f64>>();
    let ok = r.eps.iter().filter(|e| e.success).count();
    format!(
        "| {} | {} | {:.0}% ({}/{}) | {} | {} | {} | {} |",
        r.planner,
        r.agents,
        100.0 * ok as f64 / r.eps.len().max(1) as f64,
        ok,
        r.eps.len(),
        cell(&col(|e| e.max)),
        cell(&col(|e| e.mean)),
        cell(&col(|e| e.min)),
        MeanStd::of(&col(|e| e.steps)).map(|m| format!("{:.2}", m.mean)).unwrap_or_else(|| "–".into()),
    )
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let runs: Vec<Run> = args.files.iter().map(load).collect::<anyhow::Result<_>>()?;
    let mut by_size: BTreeMap<usize, Vec<&Run>> = BTreeMap::new();
    for r in &runs {
        by_size.entry(r.agents).or_default().push(r);
    }
    let header = "| planner | agents | success | max dist (m) | mean dist (m) | min dist (m) | steps |\n|---|---|---|---|---|---|---|";
    println!("Over each planner's successful episodes:\n\n{header}");
    for rs in by_size.values() {
        for r in rs {
            println!("{}", row(r, None));
        }
    }
    println!("\nPaired: over the episodes that every planner of the team size solved (distances and steps; success is still over all):\n\n{header}");
    for (size, rs) in &by_size {
        let mut common: Option<BTreeSet<String>> = None;
        for r in rs {
            let solved: BTreeSet<String> = r.eps.iter().filter(|e| e.success).map(|e| e.map.clone()).collect();
            common = Some(match common {
                None => solved,
                Some(c) => c.intersection(&solved).cloned().collect(),
            });
        }
        let common = common.unwrap_or_default();
        for r in rs {
            println!("{}", row(r, Some(&common)));
        }
        println!("| ({} paired episodes at {size} agents) | | | | | | |", common.len());
    }
    Ok(())
}
