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
    /// Solve one MovingAI MAPF instance with a classical solver.
    Mapf(cli::mapf::Args),
    /// Benchmarks (release build).
    Bench(cli::bench::Args),
}

fn main() {
    let cli = Cli::parse();
    let result: anyhow::Result<()> = match cli.command {
        Command::Mapf(args) => cli::mapf::run(args),
        Command::Bench(args) => cli::bench::run(args),
    };
    if let Err(err) = result {
        let code = if err.chain().any(|e| e.downcast_ref::<InputError>().is_some()) { 2 } else { 1 };
        eprintln!("error: {err:#}");
        std::process::exit(code);
    }
}
