//! Command-line front ends: one file per `orion-sim` subcommand. Each exposes `Args` (clap)
//! and `run(args) -> anyhow::Result<()>`; errors that are bad input carry an
//! [`crate::error::InputError`] so that `main` exits with code 2.

pub mod bench;
pub mod mapf;
