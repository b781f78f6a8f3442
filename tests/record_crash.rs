//! Crash safety: a recording process killed with SIGKILL leaves a file whose completed chunks
//! still read back. The test starts `orion-sim testkit record-forever` (the small synthetic
//! load, 16 KiB chunks), kills it once the file holds several chunks, and reads what is there
//! with the `mcap` stream reader.

mod nn_common;

use orion_sim::record::msg::{Clock, Odometry, Time};
use orion_sim::record::synthetic::SyntheticLoad;
use orion_sim::record::METADATA_NAME;

/// The chunk size `testkit record-forever` records with.
const CHUNK: u64 = 16 * 1024;

#[test]
fn sigkilled_recording_keeps_its_completed_chunks() {
    let dir = std::env::temp_dir().join(format!("orion_record_crash_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("killed.mcap");
    nn_common::record_and_kill(&path, 5 * CHUNK);
    let bytes = std::fs::read(&path).unwrap();
    assert_ne!(&bytes[bytes.len() - 8..], b"\x89MCAP0\r\n", "the killed file must lack its footer");
    assert!(!matches!(mcap::Summary::read(&bytes), Ok(Some(_))), "a killed file has no summary section");

    // The run description was written before any chunk; count the complete chunks and the
    // message-index entries that made it to disk.
    let mut found_info = false;
    let (mut chunks, mut indexed) = (0usize, 0usize);
    let opts = mcap::read::Options::IgnoreEndMagic.into();
    for r in mcap::read::LinearReader::new_with_options(&bytes, opts).unwrap() {
        match r {
            Ok(mcap::records::Record::Metadata(m)) if m.name == METADATA_NAME => {
                assert_eq!(m.metadata["seed"], "42");
                found_info = true;
            }
            Ok(mcap::records::Record::Chunk { .. }) => chunks += 1,
            Ok(mcap::records::Record::MessageIndex(ix)) => indexed += ix.records.len(),
            Ok(_) => {}
            Err(_) => break,
        }
    }
    assert!(found_info, "orion-sim metadata record readable after the crash");
    assert!(chunks >= 3, "only {chunks} complete chunks in {} bytes", bytes.len());

    // Messages of completed chunks decode; reading stops at the torn tail.
    let mut clocks = Vec::new();
    let mut odom0 = Vec::new();
    let mut total = 0usize;
    let stream = mcap::MessageStream::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into()).unwrap();
    for m in stream {
        let Ok(m) = m else { break };
        total += 1;
        match m.channel.topic.as_str() {
            "/clock" => clocks.push(cdr::deserialize::<Clock>(&m.data).unwrap()),
            "/robot_0/odom" => odom0.push(cdr::deserialize::<Odometry>(&m.data).unwrap()),
            _ => {}
        }
    }
    let load = SyntheticLoad::small();
    assert!(total > 200, "only {total} messages survived");
    assert!(clocks.len() > 20);
    for (k, c) in clocks.iter().enumerate() {
        assert_eq!(c.clock, Time::from_ns(k as u64 * load.tick_ns()), "clock {k}: no gap, no garbage");
    }
    for (k, o) in odom0.iter().enumerate() {
        assert_eq!(o.pose.pose.position.x, SyntheticLoad::odom_pose(0, k as u64).x);
    }
    // Every message of every complete chunk is read (the index of the last chunk may still
    // have been in the write buffer, so the indexed count is a lower bound).
    assert!(total >= indexed && indexed > 0, "{total} messages read, {indexed} indexed");
    eprintln!("killed file: {} bytes, {chunks} chunks, {total} messages", bytes.len());
    let _ = std::fs::remove_dir_all(&dir);
}
