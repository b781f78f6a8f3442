//! What a recording says about itself: the `orion-sim` Metadata record (scenario, seed, world
//! hash, crate version) and the rosbag2 bag metadata (`metadata.yaml` / the `rosbag2`
//! Metadata record) built from the recorder's own counts.

use std::collections::BTreeMap;

use super::qos::Qos;

/// Name of the MCAP Metadata record that describes the run.
pub const METADATA_NAME: &str = "orion-sim";

/// The run description stored in the recording. The caller supplies every value, so the
/// recorder never reads the clock, the environment or the git state.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordInfo {
    /// The scenario file text as loaded.
    pub scenario: String,
    pub seed: u64,
    /// A hash of the world (shelves, maps) identifying the layout the run used.
    pub world_hash: String,
    /// `env!("CARGO_PKG_VERSION")` of the simulator that ran.
    pub crate_version: String,
    /// Any further key/value pairs (git SHA, planner name, ...).
    pub extra: BTreeMap<String, String>,
}

impl RecordInfo {
    /// The key/value map of the `orion-sim` Metadata record (extra keys cannot override the
    /// four standard ones).
    pub fn to_map(&self) -> BTreeMap<String, String> {
        let mut m = self.extra.clone();
        m.insert("scenario".into(), self.scenario.clone());
        m.insert("seed".into(), self.seed.to_string());
        m.insert("world_hash".into(), self.world_hash.clone());
        m.insert("crate_version".into(), self.crate_version.clone());
        m
    }
}

/// One topic's line in the bag metadata.
pub(crate) struct TopicCount<'a> {
    pub topic: &'a str,
    pub schema_name: String,
    pub qos: Qos,
    pub count: u64,
}

/// A YAML double-quoted scalar (a JSON string literal is one).
fn quoted(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| "\"\"".to_string())
}

/// The rosbag2 `BagMetadata` mapping (version 9, the Jazzy layout), without the
/// `rosbag2_bagfile_information:` root key, each line indented by `indent` spaces.
pub(crate) fn bag_metadata_yaml(
    file_name: &str,
    bounds: Option<(u64, u64)>,
    topics: &[TopicCount<'_>],
    info: &RecordInfo,
    indent: usize,
) -> String {
    let (start, end) = bounds.unwrap_or((0, 0));
    let duration = end - start;
    let total: u64 = topics.iter().map(|t| t.count).sum();
    let mut y = String::new();
    y.push_str("version: 9\nstorage_identifier: mcap\n");
    y.push_str(&format!("duration:\n  nanoseconds: {duration}\n"));
    y.push_str(&format!("starting_time:\n  nanoseconds_since_epoch: {start}\n"));
    y.push_str(&format!("message_count: {total}\n"));
    y.push_str("topics_with_message_count:\n");
    for t in topics {
        y.push_str(&format!(
            "  - topic_metadata:\n      name: {}\n      type: {}\n      \
             serialization_format: cdr\n      offered_qos_profiles:\n{}\n      \
             type_description_hash: \"\"\n    message_count: {}\n",
            quoted(t.topic),
            quoted(&t.schema_name),
            t.qos.yaml(8),
            t.count
        ));
    }
    y.push_str("compression_format: \"\"\ncompression_mode: \"\"\n");
    y.push_str(&format!("relative_file_paths:\n  - {}\n", quoted(file_name)));
    y.push_str(&format!(
        "files:\n  - path: {}\n    starting_time:\n      nanoseconds_since_epoch: {start}\n    \
         duration:\n      nanoseconds: {duration}\n    message_count: {total}\n",
        quoted(file_name)
    ));
    y.push_str("custom_data:\n");
    y.push_str(&format!("  orion_sim.seed: {}\n", quoted(&info.seed.to_string())));
    y.push_str(&format!("  orion_sim.world_hash: {}\n", quoted(&info.world_hash)));
    y.push_str(&format!("  orion_sim.crate_version: {}\n", quoted(&info.crate_version)));
    y.push_str("ros_distro: jazzy\n");
    let pad = " ".repeat(indent);
    y.lines().map(|l| format!("{pad}{l}\n")).collect()
}
