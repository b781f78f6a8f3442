//! Command-line front ends: one file per `orion-sim` subcommand. Each exposes `Args` (clap)
//! and `run(args) -> anyhow::Result<()>`; errors that are bad input carry an
//! [`crate::error::InputError`] so that `main` exits with code 2.

pub mod bench;
pub mod bench_graph;
pub mod bench_loop;
pub mod bench_mapf;
pub mod bench_nn;
pub mod bench_physics;
pub mod bench_train;
pub mod common;
pub mod eval;
pub mod generate;
pub mod map;
pub mod mapf;
pub mod merge;
pub mod observe;
pub mod plot;
pub mod recover;
pub mod run;
pub mod sweep;
pub mod table;
pub mod testkit;
pub mod train;
pub mod validate;
pub mod weights;
