//! `orion-sim recover FILE.mcap [-o OUT.mcap]`: rebuilds a recording cut short by a crash (no
//! summary, no footer, a torn last record) into a file that summary-based readers open.

use crate::record::recover::{default_output, recover};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The damaged recording (an MCAP file).
    pub file: PathBuf,
    /// Where to write the recovered file (default: FILE.recovered.mcap next to FILE).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let output = args.output.clone().unwrap_or_else(|| default_output(&args.file));
    let report = recover(&args.file, &output)?;
    println!("{report}");
    Ok(())
}
