use clap::{Parser, Subcommand};
use orion_sim::cli;
use orion_sim::error::InputError;

/// orion-sim: multi-robot warehouse navigation simulator (ORION pipeline, graph and physics mode).
#[derive(Parser)]
#[command(name = "orion-sim", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Speed benchmarks (use a release build).
    Bench {
        #[command(subcommand)]
        which: cli::bench::Which,
    },
}

fn main() {
    let cli = Cli::parse();
    let result: anyhow::Result<()> = match cli.command {
        Command::Bench { which } => cli::bench::run(which),
    };
    if let Err(err) = result {
        let code = if err.chain().any(|e| e.downcast_ref::<InputError>().is_some()) { 2 } else { 1 };
        eprintln!("error: {err:#}");
        std::process::exit(code);
    }
}
