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
    /// Also time the building blocks (GEMM, attention kernels, LayerNorm) on this input size.
    #[arg(long)]
    pub parts: bool,
    /// Python interpreter with torch: runs benches/torch_forward.py on the same files.
    #[arg(long)]
    pub torch: Option<PathBuf>,
}

fn fixtures() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    ["..", "../.."].iter().map(|up| root.join(up).join("shared/fixtures/orion-reference")).find(|p| p.is_dir())
}

fn read_obs(p: &Path) -> Result<Observation, InputError> {
    let s = std::fs::read_to_string(p).map_err(|e| InputError::new(p, format!("cannot read: {e}")))?;
    serde_json::from_str(&s).map_err(|e| InputError::new(p, format!("not an observation JSON: {e}")))
}

/// CPU time of the calling thread in ms (Linux: /proc/thread-self/schedstat, in ns), or
/// `None` where unavailable. Why: the benchmark machines are shared, and wall time there
/// measures the neighbours' load as much as this code. The counter advances in scheduler
/// ticks, so it is read around a whole loop, never around one short call.
pub(crate) fn thread_cpu_ms() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns / 1e6)
}

/// Per-call timing in ms: wall mean and min, and CPU mean (total thread CPU / iters;
/// equal to the wall mean where the thread CPU clock is unavailable).
pub(crate) struct Timing {
    pub wall_mean: f64,
    pub wall_min: f64,
    pub cpu_mean: f64,
}

/// Time `iters` calls of `f` after one warm-up.
pub(crate) fn time<F: FnMut()>(iters: usize, mut f: F) -> Timing {
    f();
    let mut wall = Vec::with_capacity(iters);
    let c0 = thread_cpu_ms();
    for _ in 0..iters {
        let t = Instant::now();
        f();
        wall.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let wall_mean = wall.iter().sum::<f64>() / iters.max(1) as f64;
    let cpu_mean = match (c0, thread_cpu_ms()) {
        (Some(a), Some(b)) => (b - a) / iters.max(1) as f64,
        _ => wall_mean,
    };
    Timing { wall_mean, wall_min: wall.iter().copied().fold(f64::INFINITY, f64::min), cpu_mean }
}

/// Time the pieces of one encoder layer at this observation's size.
fn parts(o: &Observation, iters: usize) -> anyhow::Result<()> {
    use candle_core::{Device, Tensor};
    let n = o.node_inputs.len();
    let dev = Device::Cpu;
    let x = Tensor::randn(0f32, 1.0, (n, 128), &dev)?;
    let w1 = Tensor::randn(0f32, 0.1, (128, 512), &dev)?;
    let w2 = Tensor::randn(0f32, 0.1, (512, 128), &dev)?;
    let w3 = Tensor::randn(0f32, 0.1, (128, 384), &dev)?;
    let h = x.matmul(&w1)?;
    let report = |name: &str, flop: f64, t: Timing| {
        println!(
            "  part {name:<34} wall min {:>7.3}  CPU mean {:>7.3}  {:>6.1} GFLOPS",
            t.wall_min,
            t.cpu_mean,
            flop / 1e9 / (t.cpu_mean / 1e3)
        );
    };
    let nf = n as f64;
    report(
        "gemm n×128 · 128×512",
        2.0 * nf * 128.0 * 512.0,
        time(iters, || {
            std::hint::black_box(x.matmul(&w1).unwrap());
        }),
    );
    report(
        "gemm n×512 · 512×128",
        2.0 * nf * 128.0 * 512.0,
        time(iters, || {
            std::hint::black_box(h.matmul(&w2).unwrap());
        }),
    );
    report(
        "gemm n×128 · 128×384 (qkv)",
        2.0 * nf * 128.0 * 384.0,
        time(iters, || {
            std::hint::black_box(x.matmul(&w3).unwrap());
        }),
    );
    let b = Tensor::zeros(512, candle_core::DType::F32, &dev)?;
    report(
        "bias add + relu n×512",
        0.0,
        time(iters, || {
            std::hint::black_box(h.broadcast_add(&b).unwrap().relu().unwrap());
        }),
    );
    let g = Tensor::ones(128, candle_core::DType::F32, &dev)?;
    let bb = Tensor::zeros(128, candle_core::DType::F32, &dev)?;
    report(
        "layer_norm n×128",
        0.0,
        time(iters, || {
            std::hint::black_box(candle_nn::ops::layer_norm(&x, &g, &bb, 1e-5).unwrap());
        }),
    );
    let q = x.flatten_all()?.to_vec1::<f32>()?;
    report(
        "full attention n×n (fusion layer)",
        4.0 * nf * nf * 128.0,
        time(iters, || {
            std::hint::black_box(crate::nn::full_attention(&q, &q, &q, n, n, 8, 0.25, None));
        }),
    );
    for (name, adj) in [("edge_adj", &o.edge_adj), ("navi_adj", &o.navi_adj)] {
        let csr = crate::nn::Csr::from_lists(adj, n).map_err(anyhow::Error::msg)?;
        report(
            &format!("sparse attention {name}"),
            4.0 * csr.nnz() as f64 * 128.0,
            time(iters, || {
                std::hint::black_box(crate::nn::sparse_attention(&q, &q, &q, &csr, 8, 0.25));
            }),
        );
    }
    Ok(())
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
        (0..3).map(|i| f.join(format!("{DEFAULT_CASE}_agent{i}.json"))).collect()
    };
    let team: Vec<Observation> = obs_paths.iter().map(|p| read_obs(p)).collect::<Result<_, _>>()?;
    let net = PolicyNet::load(&weights)?;
    for (p, o) in obs_paths.iter().zip(&team) {
        net.try_forward(o).map_err(|e| InputError::new(p, e.to_string()))?;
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
    println!("times in ms per call; CPU = the benchmark thread's CPU time (robust to a shared machine)");
    println!(
        "{:<22} {:>5} {:>9} {:>9} {:>9} {:>12} {:>7} {:>10}",
        "engine", "batch", "wall mean", "wall min", "CPU mean", "CPU/decision", "GFLOP", "GFLOPS/CPU"
    );
    let row = |name: &str, batch: usize, t: &Timing, gflop: f64| {
        println!(
            "{name:<22} {batch:>5} {:>9.2} {:>9.2} {:>9.2} {:>12.2} {gflop:>7.3} {:>10.1}",
            t.wall_mean,
            t.wall_min,
            t.cpu_mean,
            t.cpu_mean / batch as f64,
            gflop / (t.cpu_mean / 1e3)
        );
    };
    if args.parts {
        parts(o0, args.iters)?;
    }
    let refs: Vec<&Observation> = team.iter().collect();
    let mut modes = vec![AttentionMode::Sparse];
    if !args.no_dense {
        modes.push(AttentionMode::Dense);
    }
    let mut sparse_cpu = f64::NAN;
    for mode in modes {
        let net = net.clone().with_mode(mode);
        let gflop1 = PolicyNet::flops(o0, mode)? as f64 / 1e9;
        let gflop_team: f64 =
            team.iter().map(|o| PolicyNet::flops(o, mode).map(|f| f as f64 / 1e9)).sum::<Result<f64, _>>()?;
        let name = format!("rust candle {mode:?}").to_lowercase();
        let t1 = time(args.iters, || {
            std::hint::black_box(net.forward(o0));
        });
        row(&name, 1, &t1, gflop1);
        let tb = time(args.iters, || {
            std::hint::black_box(net.forward_batch(&refs));
        });
        row(&name, team.len(), &tb, gflop_team);
        if mode == AttentionMode::Sparse {
            sparse_cpu = t1.cpu_mean;
        }
    }
    if let Some(py) = &args.torch {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/torch_forward.py");
        let mut cmd = std::process::Command::new(py);
        cmd.arg(&script).arg("--weights").arg(&weights).arg("--iters").arg(args.iters.to_string()).arg("--obs");
        cmd.args(&obs_paths);
        cmd.env("OMP_NUM_THREADS", args.threads.to_string());
        let out = cmd.output().with_context(|| format!("running {}", py.display()))?;
        if !out.status.success() {
            anyhow::bail!("torch benchmark failed: {}", String::from_utf8_lossy(&out.stderr));
        }
        let text = String::from_utf8_lossy(&out.stdout);
        let mut torch_cpu = f64::NAN;
        let gflop1 = PolicyNet::flops(o0, AttentionMode::Dense)? as f64 / 1e9;
        for line in text.lines() {
            if let Some(rest) = line.strip_prefix("RESULT ") {
                let v: serde_json::Value = serde_json::from_str(rest)?;
                let g = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
                let batch = v["batch"].as_u64().unwrap_or(1) as usize;
                let t = Timing { wall_mean: g("wall_mean_ms"), wall_min: g("wall_min_ms"), cpu_mean: g("cpu_mean_ms") };
                row(&format!("pytorch {}", v["engine"].as_str().unwrap_or("?")), batch, &t, gflop1 * batch as f64);
                if batch == 1 {
                    torch_cpu = t.cpu_mean;
                }
            } else {
                println!("  {line}");
            }
        }
        println!("rust sparse vs pytorch, batch 1, CPU mean: {:.2}x faster", torch_cpu / sparse_cpu);
    }
    Ok(())
}
