//! Writes synthetic recordings with `orion_sim::record` (values documented in
//! `record::synthetic`), for the Python reader tests and for measuring the recorder.
//!
//! ```text
//! record_demo write DIR          DIR/demo.mcap, DIR/demo_bag/ (bag directory), DIR/demo.json
//! record_demo forever FILE       record without end (until killed), small chunks
//! record_demo bench [--out FILE] the typical load (10 robots, 720 beams @ 10 Hz, odom @ 50 Hz,
//!                                four maps @ 1 Hz, 60 s of sim time); prints throughput
//! ```

use std::path::PathBuf;

use clap::{Parser, Subcommand};
use orion_sim::record::synthetic::{bench, write_demo_set, SyntheticLoad};
use orion_sim::record::{Recorder, RecorderOptions};

#[derive(Parser)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Write the small synthetic run as a file and as a bag directory, plus its parameters.
    Write { dir: PathBuf },
    /// Record the small synthetic load until the process is killed.
    Forever {
        file: PathBuf,
        #[arg(long, default_value_t = 16 * 1024)]
        chunk_size: u64,
    },
    /// Time the recorder on the typical load.
    Bench {
        #[arg(long)]
        out: Option<PathBuf>,
        /// Sim seconds to record.
        #[arg(long, default_value_t = 60.0)]
        seconds: f64,
        #[arg(long, default_value_t = 512 * 1024)]
        chunk_size: u64,
        /// Width (m) of uniform noise on the ranges (0: exact closed forms, very compressible).
        #[arg(long, default_value_t = 0.02)]
        noise: f32,
    },
}

fn main() -> anyhow::Result<()> {
    match Cli::parse().command {
        Cmd::Write { dir } => {
            std::fs::create_dir_all(&dir)?;
            let params = write_demo_set(&dir)?;
            println!("{} messages in {}", params["message_count"], dir.display());
        }
        Cmd::Forever { file, chunk_size } => {
            let mut load = SyntheticLoad::small();
            load.ticks = u64::MAX;
            let opts = RecorderOptions { chunk_size, ..Default::default() };
            let mut rec = Recorder::create(&file, &load.robot_streams(), &load.info(), &opts)?;
            load.drive(&mut rec, |k| {
                if k % 5 == 0 {
                    std::thread::sleep(std::time::Duration::from_millis(1));
                }
            })?;
        }
        Cmd::Bench { out, seconds, chunk_size, noise } => {
            let mut load = SyntheticLoad::typical();
            load.range_noise = noise;
            load.ticks = (seconds * load.odom_hz).round() as u64;
            let out = out.unwrap_or_else(|| std::env::temp_dir().join("orion_record_bench.mcap"));
            let opts = RecorderOptions { chunk_size, ..Default::default() };
            let r = bench(&load, &out, &opts)?;
            println!(
                "recorder, typical load ({} robots, {} beams, range noise {} m): {:.1} sim s in \
                 {:.3} wall s ({:.0}x real time)",
                load.robots,
                load.beams,
                load.range_noise,
                r.sim_seconds,
                r.wall_seconds,
                r.real_time_factor()
            );
            println!(
                "  {} messages: {:.0} msg/s; payload {:.1} MB ({:.1} MB/s); file {:.1} MB \
                 ({:.1} MB/s, {} chunks)",
                r.summary.message_count,
                r.messages_per_second(),
                r.summary.payload_bytes as f64 / 1e6,
                r.payload_mb_per_second(),
                r.summary.file_bytes as f64 / 1e6,
                r.file_mb_per_second(),
                r.summary.chunk_count
            );
        }
    }
    Ok(())
}
