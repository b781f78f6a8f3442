//! `orion-sim train CONFIG.toml [--out DIR | --resume DIR]`: the DAgger imitation stage or the
//! option-critic (SAC) stage on CPU (`stage` in the config), with checkpoints, a metrics log
//! and exact resume.

use crate::error::InputError;
use crate::train::{Budget, SacTrainer, Stage, TrainConfig, Trainer, POLICY};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Training config (TOML; every field is documented in src/train/config.rs).
    pub config: PathBuf,
    /// Run folder for a new run (default: runs/<config file stem>).
    #[arg(long, conflicts_with = "resume")]
    pub out: Option<PathBuf>,
    /// Continue the run in this folder from its last checkpoint.
    #[arg(long)]
    pub resume: Option<PathBuf>,
    /// Rollout threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Stop (with a checkpoint) after this many rounds in this invocation.
    #[arg(long)]
    pub rounds: Option<usize>,
    /// Stop (with a checkpoint) after the round during which this many minutes passed.
    #[arg(long)]
    pub minutes: Option<f64>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let cfg = TrainConfig::load(&args.config)?;
    if let Some(m) = args.minutes {
        if !(m.is_finite() && m > 0.0) {
            return Err(InputError::new("--minutes", format!("must be a positive number, got {m}")).into());
        }
    }
    if args.threads == Some(0) {
        return Err(InputError::new("--threads", "must be at least 1").into());
    }
    let threads = args.threads.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    let budget = Budget { rounds: args.rounds, wall_s: args.minutes.map(|m| m * 60.0) };
    if cfg.stage == Stage::Sac {
        return run_sac(cfg, &args, threads, budget);
    }
    let mut trainer = match &args.resume {
        Some(dir) => Trainer::resume(cfg, &args.config, dir, threads)?,
        None => {
            let out = args
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from("runs").join(args.config.file_stem().unwrap_or_default()));
            Trainer::new(cfg, &args.config, &out, threads)?
        }
    };
    let total = trainer.cfg.dagger.iterations as u64;
    let bar = progress(total);
    bar.set_position(trainer.state.round as u64);
    trainer.run(budget, &bar)?;
    bar.finish();
    let s = &trainer.state;
    println!(
        "{}: round {}/{} · {} episodes · {} gradient steps · {:.1} min over {} chunk(s) · policy in {}",
        trainer.out.display(),
        s.round,
        total,
        s.episodes,
        s.grad_steps,
        s.wall_s / 60.0,
        s.chunks,
        trainer.out.join(POLICY).display()
    );
    Ok(())
}

fn progress(total: u64) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} round {pos}/{len} [{elapsed_precise}] {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

fn run_sac(cfg: TrainConfig, args: &Args, threads: usize, budget: Budget) -> anyhow::Result<()> {
    let mut trainer = match &args.resume {
        Some(dir) => SacTrainer::resume(cfg, &args.config, dir, threads)?,
        None => {
            let out = args
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from("runs").join(args.config.file_stem().unwrap_or_default()));
            SacTrainer::new(cfg, &args.config, &out, threads)?
        }
    };
    let total = trainer.total_rounds() as u64;
    let bar = progress(total);
    bar.set_position(trainer.state.round as u64);
    trainer.run(budget, &bar)?;
    bar.finish();
    let s = &trainer.state;
    println!(
        "{}: round {}/{} · {} episodes · {} updates · {:.1} min over {} chunk(s) · policy in {}",
        trainer.out.display(),
        s.round,
        total,
        s.episodes,
        s.updates,
        s.wall_s / 60.0,
        s.chunks,
        trainer.out.join(POLICY).display()
    );
    Ok(())
}
