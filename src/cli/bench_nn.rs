//! The PolicyNet forward benchmark (`orion-sim bench nn`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;

use crate::error::InputError;
use crate::nn::{AttentionMode, PolicyNet};
use crate::observe::Observation;

const DEFAULT_CASE: &str = "img_0_3agents_step3";
const DEFAULT_WEIGHTS: &str = "policy_random_seed1155.safetensors";

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Checkpoint (.pth or .safetensors); default: the seed-1155 fixture.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Observation JSON files of one team (the first is used for batch 1); default: the
    /// three agents of the img_0 step-3 fixture.
    #[arg(long, num_args = 1..)]
    pub obs: Vec<PathBuf>,
    /// Timed repetitions per configuration.
    #[arg(long, default_value_t = 10)]
    pub iters: usize,
    /// CPU threads for candle's GEMM (sets RAYON_NUM_THREADS).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Skip the dense formulation (slow).
    #[arg(long)]
    pub no_dense: bool,
    /// Python interpreter with torch: runs benches/torch_forward.py on the same files.
    #[arg(long)]
    pub torch: Option<PathBuf>,
}

fn fixtures() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    ["..", "../.."]
        .iter()
        .map(|up| root.join(up).join("shared/fixtures/orion-reference"))
        .find(|p| p.is_dir())
}

fn read_obs(p: &Path) -> Result<Observation, InputError> {
    let s = std::fs::read_to_string(p)
        .map_err(|e| InputError::new(p, format!("cannot read: {e}")))?;
    serde_json::from_str(&s)
        .map_err(|e| InputError::new(p, format!("not an observation JSON: {e}")))
}

/// (mean, min) milliseconds of `f` over `iters` runs after one warm-up.
fn time<F: FnMut()>(iters: usize, mut f: F) -> (f64, f64) {
    f();
    let mut v = Vec::with_capacity(iters);
    for _ in 0..iters {
        let t = Instant::now();
        f();
        v.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    (mean, v.iter().copied().fold(f64::INFINITY, f64::min))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    // candle reads this on every GEMM; set it before the first one.
    std::env::set_var("RAYON_NUM_THREADS", args.threads.to_string());
    let fx = fixtures();
    let weights = match (&args.weights, &fx) {
        (Some(w), _) => w.clone(),
        (None, Some(f)) => f.join(DEFAULT_WEIGHTS),
        (None, None) => {
            anyhow::bail!("no --weights given and the shared fixtures were not found")
        }
    };
    let obs_paths: Vec<PathBuf> = if !args.obs.is_empty() {
        args.obs.clone()
    } else {
        let f = fx.context("no --obs given and the shared fixtures were not found")?;
        (0..3)
            .map(|i| f.join(format!("{DEFAULT_CASE}_agent{i}.json")))
            .collect()
    };
    let team: Vec<Observation> = obs_paths
        .iter()
        .map(|p| read_obs(p))
        .collect::<Result<_, _>>()?;
    let net = PolicyNet::load(&weights)?;
    for (p, o) in obs_paths.iter().zip(&team) {
        net.try_forward(o)
            .map_err(|e| InputError::new(p, e.to_string()))?;
    }
    let o0 = &team[0];
    println!(
        "PolicyNet forward, {} nodes (edge nnz {}, navi nnz {}), team of {}, {} thread(s), {} iterations",
        o0.node_inputs.len(),
        o0.edge_adj.iter().map(Vec::len).sum::<usize>(),
        o0.navi_adj.iter().map(Vec::len).sum::<usize>(),
        team.len(),
        args.threads,
        args.iters
    );
    println!(
        "{:<22} {:>6} {:>12} {:>12} {:>14} {:>8} {:>8}",
        "engine", "batch", "mean ms", "min ms", "ms/decision", "GFLOP", "GFLOPS"
    );
    let refs: Vec<&Observation> = team.iter().collect();
    let mut modes = vec![AttentionMode::Sparse];
    if !args.no_dense {
        modes.push(AttentionMode::Dense);
    }
    let mut sparse_ms = f64::NAN;
    for mode in modes {
        let net = net.clone().with_mode(mode);
        let gflop1 = PolicyNet::flops(o0, mode)? as f64 / 1e9;
        let gflop_team: f64 = team
            .iter()
            .map(|o| PolicyNet::flops(o, mode).map(|f| f as f64 / 1e9))
            .sum::<Result<f64, _>>()?;
        let name = format!("rust candle {mode:?}").to_lowercase();
        let (m1, n1) = time(args.iters, || {
            std::hint::black_box(net.forward(o0));
        });
        println!(
            "{name:<22} {:>6} {m1:>12.2} {n1:>12.2} {m1:>14.2} {gflop1:>8.3} {:>8.1}",
            1,
            gflop1 / (n1 / 1e3)
        );
        let (mb, nb) = time(args.iters, || {
            std::hint::black_box(net.forward_batch(&refs));
        });
        let per = mb / team.len() as f64;
        println!(
            "{name:<22} {:>6} {mb:>12.2} {nb:>12.2} {per:>14.2} {gflop_team:>8.3} {:>8.1}",
            team.len(),
            gflop_team / (nb / 1e3)
        );
        if mode == AttentionMode::Sparse {
            sparse_ms = m1;
        }
    }
    if let Some(py) = &args.torch {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/torch_forward.py");
        let mut cmd = std::process::Command::new(py);
        cmd.arg(&script)
            .arg("--weights")
            .arg(&weights)
            .arg("--iters")
            .arg(args.iters.to_string())
            .arg("--obs");
        cmd.args(&obs_paths);
        cmd.env("OMP_NUM_THREADS", args.threads.to_string());
        let out = cmd
            .output()
            .with_context(|| format!("running {}", py.display()))?;
        if !out.status.success() {
            anyhow::bail!(
                "torch benchmark failed: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        let text = String::from_utf8_lossy(&out.stdout);
        let mut torch_ms = f64::NAN;
        for line in text.lines() {
            if let Some(rest) = line.strip_prefix("RESULT ") {
                let v: serde_json::Value = serde_json::from_str(rest)?;
                let mean = v["mean_ms"].as_f64().unwrap_or(f64::NAN);
                let min = v["min_ms"].as_f64().unwrap_or(f64::NAN);
                let batch = v["batch"].as_u64().unwrap_or(1);
                let gflop =
                    PolicyNet::flops(o0, AttentionMode::Dense)? as f64 / 1e9 * batch as f64;
                let name = format!("pytorch {}", v["engine"].as_str().unwrap_or("?"));
                println!(
                    "{name:<22} {batch:>6} {mean:>12.2} {min:>12.2} {:>14.2} {gflop:>8.3} {:>8.1}",
                    mean / batch as f64,
                    gflop / (min / 1e3)
                );
                if batch == 1 {
                    torch_ms = mean;
                }
            } else {
                println!("  {line}");
            }
        }
        println!(
            "speed-up of rust sparse over pytorch (batch 1, mean): {:.2}x",
            torch_ms / sparse_ms
        );
    }
    Ok(())
}
