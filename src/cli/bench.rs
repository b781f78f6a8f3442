//! `orion-sim bench <what>`: speed measurements (run them on a release build).

use clap::Subcommand;

/// What to benchmark.
#[derive(Subcommand, Debug)]
pub enum Which {
    /// Graph-mode decision step (observation pipeline for all agents), vs the reference.
    Graph(super::bench_graph::GraphArgs),
    /// Classical MAPF solvers on the MovingAI warehouse instances vs the reference timings.
    Mapf(super::bench_mapf::MapfArgs),
    /// PolicyNet forward: dense vs sparse attention, batch 1 vs team, optionally vs PyTorch.
    Nn(super::bench_nn::Args),
    /// Physics + LiDAR real-time factor: N diff-drive robots with waypoint trackers in a
    /// warehouse, rapier2d at `--physics-hz`, every robot scanning at `--lidar-hz`; one thread.
    Physics(super::bench_physics::PhysicsArgs),
    /// The full physics-mode loop (LiDAR, mapping, belief refresh, planner, tracking, rapier)
    /// on a scenario, for N robots; real-time factor and where the time goes.
    Loop(super::bench_loop::LoopArgs),
    /// Trainable PolicyNet: forward + backward + Adam per sample vs the inference forward.
    Train(super::bench_train::TrainArgs),
}

pub fn run(which: Which) -> anyhow::Result<()> {
    match which {
        Which::Graph(args) => super::bench_graph::run_graph(args),
        Which::Mapf(args) => super::bench_mapf::run_mapf(args),
        Which::Nn(args) => super::bench_nn::run(args),
        Which::Physics(args) => super::bench_physics::run_physics(args),
        Which::Loop(args) => super::bench_loop::run_loop(args),
        Which::Train(args) => super::bench_train::run_train(args),
    }
}
