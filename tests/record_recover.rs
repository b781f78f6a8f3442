//! `orion-sim recover`: a recording whose process was killed with SIGKILL (no summary, no
//! footer) becomes a file that summary-based readers open, with every message a linear read
//! of the cut file yields (same channels, sequence numbers, times and bytes), in Rust (the
//! `mcap` crate's summary and indexed stream) and in Python (`mcap.reader.make_reader`, which
//! fails on the cut file, and rosbags' `AnyReader`). Bad input exits 2 with one line.
//!
//! Needs `python3` with the packages of `.ci/requirements.txt`; without them the test fails.

mod nn_common;

use std::path::{Path, PathBuf};
use std::process::Command;

use orion_sim::record::METADATA_NAME;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_orion-sim"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("orion_record_recover_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// (channel id, sequence, log time, publish time, payload) of every message.
type Msg = (u16, u32, u64, u64, Vec<u8>);

/// What a linear read of a cut file yields: every message up to the first error.
fn linear_messages(bytes: &[u8]) -> Vec<Msg> {
    let opts = mcap::read::Options::IgnoreEndMagic.into();
    let mut out = Vec::new();
    for m in mcap::MessageStream::new_with_options(bytes, opts).unwrap() {
        let Ok(m) = m else { break };
        out.push((m.channel.id, m.sequence, m.log_time, m.publish_time, m.data.into_owned()));
    }
    out
}

/// (opcode, offset, body length) of the top-level records, by MCAP framing.
fn record_offsets(bytes: &[u8]) -> Vec<(u8, usize, usize)> {
    let mut out = Vec::new();
    let mut at = 8;
    while at + 9 <= bytes.len() {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        if at + 9 + len > bytes.len() {
            break;
        }
        out.push((bytes[at], at, len));
        at += 9 + len;
    }
    out
}

/// Runs `recover` and returns its one stdout line.
fn recover(args: &[&Path]) -> String {
    let out = bin().arg("recover").args(args).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "recover {args:?} failed: {}{stdout}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(stdout.lines().count(), 1, "one line expected: {stdout}");
    stdout.trim_end().to_string()
}

/// Opens `recovered` through its summary and checks it holds exactly `want`.
fn check_recovered(recovered: &Path, want: &[Msg]) {
    let bytes = std::fs::read(recovered).unwrap();
    assert_eq!(&bytes[bytes.len() - 8..], mcap::MAGIC, "the recovered file ends with its footer and magic");
    let summary = mcap::Summary::read(&bytes).unwrap().expect("the recovered file has a summary");
    assert!(!summary.chunk_indexes.is_empty(), "chunk indexes in the summary");
    let stats = summary.stats.as_ref().expect("statistics in the summary");
    assert_eq!(stats.message_count, want.len() as u64);
    let want_channels: std::collections::BTreeSet<u16> = want.iter().map(|m| m.0).collect();
    assert!(want_channels.iter().all(|id| summary.channels.contains_key(id)), "channels keep their ids");

    // The strict reader (end magic required) reads every message, in the cut file's order.
    let got: Vec<Msg> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.expect("every message of the recovered file reads");
            (m.channel.id, m.sequence, m.log_time, m.publish_time, m.data.into_owned())
        })
        .collect();
    assert_eq!(got.len(), want.len(), "message count");
    assert!(got == want, "the same messages (channel, sequence, times, bytes) as the cut file");

    // Random access through the chunk indexes gives the same count.
    let mut indexed = 0usize;
    for ci in &summary.chunk_indexes {
        indexed += summary.stream_chunk(&bytes, ci).unwrap().map(|m| m.unwrap()).count();
    }
    assert_eq!(indexed, want.len(), "messages reached through the chunk indexes");

    // The run description written before the first chunk survives.
    let info = summary
        .metadata_indexes
        .iter()
        .map(|ix| mcap::read::metadata(&bytes, ix).unwrap())
        .find(|m| m.name == METADATA_NAME)
        .expect("the orion-sim metadata record");
    assert_eq!(info.metadata["seed"], "42");
}

/// Runs tests/python/check_recovered.py; returns its JSON line.
fn python_check(recovered: &Path, cut: &Path) -> serde_json::Value {
    if let Err(why) = nn_common::python_ready("mcap, mcap_ros2, rosbags") {
        panic!("the Python reader check needs python3 with `pip install -r .ci/requirements.txt` ({why})");
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/check_recovered.py");
    let out = Command::new("python3").arg(&script).arg(recovered).arg(cut).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "Python readers failed on {}:\n{stdout}{}",
        recovered.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("not a JSON line from the script ({e}): {stdout}"))
}

#[test]
fn recover_makes_a_killed_recording_readable() {
    let dir = tmp("killed");
    let cut = dir.join("killed.mcap");
    nn_common::record_and_kill(&cut, 300_000);
    let bytes = std::fs::read(&cut).unwrap();
    assert_ne!(&bytes[bytes.len() - 8..], mcap::MAGIC, "the killed file must lack its footer");
    assert!(!matches!(mcap::Summary::read(&bytes), Ok(Some(_))), "a killed file has no summary");
    let want = linear_messages(&bytes);
    assert!(want.len() > 1000, "only {} messages before the cut", want.len());

    // Default output: FILE.recovered.mcap next to FILE.
    let line = recover(&[&cut]);
    eprintln!("{line}");
    let recovered = dir.join("killed.recovered.mcap");
    assert!(line.starts_with(&format!("recovered {} messages on 23 channels", want.len())), "{line}");
    assert!(line.contains("log time 0.000 s to ") && line.contains("dropped "), "{line}");
    check_recovered(&recovered, &want);

    // The Python readers: the summary-based reader and rosbags open the recovered file and
    // count what Rust counts; the summary-based reader fails on the cut file.
    let py = python_check(&recovered, &cut);
    eprintln!("python: {}", py["cut_error"]);
    let n = serde_json::json!(want.len());
    assert_eq!(py["make_reader"], n, "{py}");
    assert_eq!(py["statistics_message_count"], n, "{py}");
    assert_eq!(py["anyreader"], n, "{py}");
    assert_eq!(py["anyreader_message_count"], n, "{py}");
    assert_eq!(py["make_reader_topics"], py["anyreader_topics"], "{py}");
    assert!(py["cut_error"].is_string(), "make_reader(...).iter_messages() must fail on the cut file: {py}");

    // A torn last record (the file cut inside a record): the tail is dropped and counted, the
    // rest equals the linear read again.
    let torn = dir.join("torn.mcap");
    std::fs::write(&torn, &bytes[..bytes.len() - 777]).unwrap();
    let want_torn = linear_messages(&bytes[..bytes.len() - 777]);
    let out = dir.join("torn_fixed.mcap");
    let line = recover(&[&torn, Path::new("-o"), &out]);
    eprintln!("{line}");
    assert!(line.starts_with(&format!("recovered {} messages", want_torn.len())), "{line}");
    let dropped: u64 = line
        .split("dropped ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("no dropped-bytes count in: {line}"));
    assert!(dropped > 0 && dropped < bytes.len() as u64, "{line}");
    assert!(line.contains("torn record at byte"), "{line}");
    check_recovered(&out, &want_torn);

    // Damage in the middle: one byte flipped inside the compressed data of the chunk that
    // starts nearest the file's middle. Recovery stops just before that chunk and keeps what
    // came before it, as a linear read of the file cut there does.
    let chunk_at = record_offsets(&bytes)
        .into_iter()
        .filter(|&(op, _, _)| op == 0x06)
        .map(|(_, at, len)| (at, len))
        .min_by_key(|&(at, _)| at.abs_diff(bytes.len() / 2))
        .unwrap();
    let mut hurt = bytes.clone();
    hurt[chunk_at.0 + 9 + 44 + (chunk_at.1 - 44) / 2] ^= 0x5a; // 44: chunk header with "zstd"
    let damaged = dir.join("damaged.mcap");
    std::fs::write(&damaged, &hurt).unwrap();
    let fixed = dir.join("damaged_fixed.mcap");
    let line = recover(&[&damaged, Path::new("-o"), &fixed]);
    eprintln!("{line}");
    assert!(line.contains(&format!("malformed record at byte {}: chunk", chunk_at.0)), "{line}");
    assert!(line.contains(&format!("dropped {} bytes", bytes.len() - chunk_at.0)), "{line}");
    check_recovered(&fixed, &linear_messages(&bytes[..chunk_at.0]));

    // Recovering a complete file keeps everything.
    let again = dir.join("again.mcap");
    let line = recover(&[&recovered, Path::new("-o"), &again]);
    assert!(line.contains("the input was complete"), "{line}");
    check_recovered(&again, &want);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs `recover` on bad input: exit 2 and one stderr line naming `needle`.
fn expect_input_error(args: &[&Path], needle: &str) {
    let out = bin().arg("recover").args(args).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "recover {args:?}: {stderr}");
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
    assert!(stderr.starts_with("error: ") && stderr.contains(needle), "`{needle}` not named: {stderr}");
}

#[test]
fn recover_refuses_bad_input_with_one_line() {
    let dir = tmp("bad");
    let text = dir.join("notes.mcap");
    std::fs::write(&text, "not a recording\n").unwrap();
    expect_input_error(&[&text], &format!("{}: not an MCAP file", text.display()));
    assert!(!dir.join("notes.recovered.mcap").exists(), "nothing written for bad input");
    let empty = dir.join("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    expect_input_error(&[&empty], &format!("{}: not an MCAP file", empty.display()));
    let missing = dir.join("missing.mcap");
    expect_input_error(&[&missing], &format!("{}: cannot read", missing.display()));
    expect_input_error(&[&dir], &format!("{}: is a folder", dir.display()));

    // A readable recording, an output that cannot be written.
    let good = dir.join("good.mcap");
    let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(&good).unwrap())).unwrap();
    w.finish().unwrap();
    drop(w);
    let nowhere = dir.join("no/such/folder/out.mcap");
    expect_input_error(&[&good, Path::new("-o"), &nowhere], &format!("{}: cannot write", nowhere.display()));
    expect_input_error(&[&good, Path::new("-o"), &good], "is the input file");
    let _ = std::fs::remove_dir_all(&dir);
}
