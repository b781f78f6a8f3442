use clap::{Parser, Subcommand};
use orion_sim::cli;

/// mimalloc: the simulation loop allocates and frees many short-lived vectors per sweep and
/// per decision round, which glibc's allocator serves more slowly.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// orion-sim: multi-robot warehouse navigation simulator (ORION pipeline, graph and physics mode).
#[derive(Parser)]
#[command(name = "orion-sim", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Physics-mode run of a scenario (rapier2d robots, LiDAR, mapping, planner, tracker).
    Run(cli::run::Args),
    /// Graph-mode evaluation: one episode per ORION map pair, Table I summary.
    Eval(cli::eval::Args),
    /// Run to decision step K and write every agent's observation (reference fixture format).
    Observe(cli::observe::Args),
    /// Load a map (map_server YAML or ORION PNG) and print what was understood.
    Map(cli::map::Args),
    /// Summarise a checkpoint file (.pth / .safetensors).
    InspectWeights(cli::weights::Args),
    /// Speed measurements (release build).
    Bench {
        #[command(subcommand)]
        which: cli::bench::Which,
    },
    /// Solve one MovingAI MAPF instance with a classical solver.
    Mapf(cli::mapf::Args),
    /// Training curves of a run's metrics log (PNG or SVG).
    Plot(cli::plot::Args),
    /// Results table of several `eval --json` files, with the paired comparison.
    Table(cli::table::Args),
    /// Train the ORION policy on CPU (DAgger imitation stage), with checkpoints and resume.
    Train(cli::train::Args),
    /// Run a validation suite: KPI gates, baseline regression, JUnit/JSON/markdown, shards.
    Validate(cli::validate::Args),
    /// Merge the JSON reports of a sharded suite into the report of an unsharded run.
    Merge(cli::merge::Args),
    /// Robustness sweep of one scenario over parameter values and seeds: CSV, plots, breakdown.
    Sweep(cli::sweep::Args),
    /// Print every bound on input (the README's limits table).
    Limits,
    /// Rebuild a recording cut short by a crash into an MCAP file with its summary and footer.
    Recover(cli::recover::Args),
    /// Generate a world file: `generate warehouse` (pallet racks, aisles, docks, seeded prior).
    Generate {
        #[command(subcommand)]
        what: cli::generate::What,
    },
    /// Helper processes for the tests (a recording to kill, the reader-test recordings, a recorded run).
    #[command(hide = true)]
    Testkit {
        #[command(subcommand)]
        what: cli::testkit::What,
    },
}

fn main() {
    orion_sim::tune_allocator();
    // Parallelism is per episode (eval, train) or explicit; candle's own element-wise pool
    // spins on a barrier and measured as pure overhead next to it.
    if std::env::var_os("CANDLE_NUM_THREADS").is_none() {
        std::env::set_var("CANDLE_NUM_THREADS", "1");
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(a) => cli::run::run(a),
        Command::Eval(a) => cli::eval::run(a),
        Command::Observe(a) => cli::observe::run(a),
        Command::Map(a) => cli::map::run(a),
        Command::InspectWeights(args) => cli::weights::run(args),
        Command::Bench { which } => cli::bench::run(which),
        Command::Mapf(args) => cli::mapf::run(args),
        Command::Train(args) => cli::train::run(args),
        Command::Table(args) => cli::table::run(args),
        Command::Plot(args) => cli::plot::run(args),
        Command::Validate(args) => cli::validate::run(args),
        Command::Merge(args) => cli::merge::run(args),
        Command::Sweep(args) => cli::sweep::run(args),
        Command::Generate { what } => cli::generate::run(what),
        Command::Recover(args) => cli::recover::run(args),
        Command::Testkit { what } => cli::testkit::run(what),
        Command::Limits => {
            print!("{}", orion_sim::limits::markdown());
            Ok(())
        }
    };
    if let Err(err) = result {
        let code = orion_sim::error::exit_code(&err);
        // One line: control characters that a message quotes are escaped.
        let text = orion_sim::error::one_line(&format!("{err:#}")).into_owned();
        if code == 3 {
            eprintln!("error: internal error (a bug in orion-sim, please report it): {text}");
        } else {
            eprintln!("error: {text}");
        }
        std::process::exit(code);
    }
}
