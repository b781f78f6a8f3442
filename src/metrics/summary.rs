use crate::episode::EpisodeResult;
use serde::Serialize;

/// Mean and (population) standard deviation.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct MeanStd {
    pub mean: f64,
    pub std: f64,
}

impl MeanStd {
    pub fn of(values: &[f64]) -> Option<MeanStd> {
        if values.is_empty() {
            return None;
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
        Some(MeanStd { mean, std: var.sqrt() })
    }
}

/// Table I-style summary: distances and steps over successful episodes, success and explored
/// rate over all episodes (as the reference's test driver reports them).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub planner: String,
    pub agents: usize,
    pub episodes: usize,
    pub successes: usize,
    pub success_rate: f64,
    pub max_dist: Option<MeanStd>,
    pub mean_dist: Option<MeanStd>,
    pub min_dist: Option<MeanStd>,
    pub steps: Option<MeanStd>,
    pub explored_rate: Option<MeanStd>,
    pub failed_maps: Vec<String>,
}

impl Summary {
    pub fn of(planner: &str, agents: usize, eps: &[EpisodeResult]) -> Summary {
        let ok: Vec<&EpisodeResult> = eps.iter().filter(|e| e.success).collect();
        let col = |f: fn(&EpisodeResult) -> f64| MeanStd::of(&ok.iter().map(|e| f(e)).collect::<Vec<_>>());
        Summary {
            planner: planner.to_string(),
            agents,
            episodes: eps.len(),
            successes: ok.len(),
            success_rate: if eps.is_empty() { 0.0 } else { ok.len() as f64 / eps.len() as f64 },
            max_dist: col(|e| e.max_dist),
            mean_dist: col(|e| e.mean_dist),
            min_dist: col(|e| e.min_dist),
            steps: col(|e| e.steps as f64),
            explored_rate: MeanStd::of(&eps.iter().map(|e| e.explored_rate).collect::<Vec<_>>()),
            failed_maps: eps.iter().filter(|e| !e.success).map(|e| e.map.clone()).collect(),
        }
    }

    /// One markdown table row: planner | agents | max | mean | min | steps | success.
    pub fn table_row(&self) -> String {
        let f = |m: Option<MeanStd>| m.map(|m| format!("{:.2} ± {:.2}", m.mean, m.std)).unwrap_or_else(|| "–".into());
        format!(
            "| {} | {} | {} | {} | {} | {} | {:.0}% ({}/{}) |",
            self.planner,
            self.agents,
            f(self.max_dist),
            f(self.mean_dist),
            f(self.min_dist),
            self.steps.map(|m| format!("{:.2}", m.mean)).unwrap_or_else(|| "–".into()),
            self.success_rate * 100.0,
            self.successes,
            self.episodes
        )
    }

    pub fn table_header() -> &'static str {
        "| planner | agents | max dist (m) | mean dist (m) | min dist (m) | steps | success |\n|---|---|---|---|---|---|---|"
    }
}
