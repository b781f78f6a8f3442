//! `orion-sim bench train`: the trainable PolicyNet's forward + backward (+ Adam) per sample
//! on a training-map observation, next to the inference forward on the same observation.

use super::bench_nn::time;
use crate::episode::{EpisodeConfig, GraphEpisode};
use crate::map::load_orion_pair;
use crate::nn::{AttentionMode, PolicyNet};
use crate::train::{forward, imitation_loss, Adam, Batch, Params, Sample};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct TrainArgs {
    /// Prior map (ORION PNG); default: training map img_1.
    #[arg(long, default_value = "../shared/data/orion-maps/maps_priori/img_1.png")]
    pub prior: PathBuf,
    #[arg(long, default_value = "../shared/data/orion-maps/maps_GT/img_1.png")]
    pub truth: PathBuf,
    #[arg(long, default_value_t = 3)]
    pub agents: usize,
    /// Samples per gradient step.
    #[arg(long, default_value_t = 16)]
    pub batch: usize,
    #[arg(long, default_value_t = 5)]
    pub iters: usize,
}

pub fn run_train(args: TrainArgs) -> anyhow::Result<()> {
    let pair = load_orion_pair(&args.prior, &args.truth, args.agents)?;
    let mut ep = GraphEpisode::new(&pair, args.agents, EpisodeConfig::default())?;
    // A few greedy steps so that the current graph holds some FREE nodes.
    let mut greedy = crate::planner::GreedyPlanner;
    for _ in 0..8 {
        ep.step(&mut greedy)?;
    }
    let obs: Vec<_> = (0..args.agents).map(|a| ep.observe(a).obs).collect();
    let o = &obs[0];
    let n = o.node_inputs.len();
    let params = Params::init(1)?;
    let net = params.inference_net()?;
    let flops = PolicyNet::flops(o, AttentionMode::Sparse).unwrap_or(0) as f64;
    let t_inf = time(args.iters, || {
        let _ = net.forward(o);
    });
    let samples: Vec<Sample> = (0..args.batch)
        .map(|i| {
            let ob = obs[i % obs.len()].clone();
            let free: Vec<usize> = (0..ob.current_edge.len()).filter(|&k| ob.edge_padding_mask[k] == 0).collect();
            Sample { action: free[i % free.len()], option: 0, obs: ob }
        })
        .collect();
    let refs: Vec<&Sample> = samples.iter().collect();
    let batch = Batch::from_samples(&refs)?;
    let t_fwd = time(args.iters, || {
        let _ = forward(&params, &batch).unwrap();
    });
    let mut adam = Adam::new(1e-5, &params.vars)?;
    let t_step = time(args.iters, || {
        let f = forward(&params, &batch).unwrap();
        let (ce, bce) = imitation_loss(&f, &batch).unwrap();
        let g = (&ce + &bce).unwrap().backward().unwrap();
        adam.step(&params.vars, &g, Some(100.0)).unwrap();
    });
    let b = args.batch as f64;
    println!("observation: {n} nodes ({} agents, training map {})", args.agents, pair.name());
    println!(
        "inference forward (sparse):      {:>8.1} ms CPU/sample  {:>6.1} samples/s  {:>5.1} GFLOPS",
        t_inf.cpu_mean,
        1e3 / t_inf.cpu_mean,
        flops / t_inf.cpu_mean / 1e6
    );
    println!(
        "trainable forward (batch {:>3}):   {:>8.1} ms CPU/sample  {:>6.1} samples/s  {:>5.1} GFLOPS",
        args.batch,
        t_fwd.cpu_mean / b,
        1e3 * b / t_fwd.cpu_mean,
        flops * b / t_fwd.cpu_mean / 1e6
    );
    println!(
        "forward+backward+Adam (batch {:>3}): {:>6.1} ms CPU/sample  {:>6.1} samples/s  {:>5.1} GFLOPS (backward counted as 2× forward)",
        args.batch,
        t_step.cpu_mean / b,
        1e3 * b / t_step.cpu_mean,
        3.0 * flops * b / t_step.cpu_mean / 1e6
    );
    Ok(())
}
