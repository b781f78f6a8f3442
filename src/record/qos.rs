//! The QoS profiles written into channel metadata (`offered_qos_profiles`), in the YAML form
//! of rosbag2 metadata version 9, so that `ros2 bag play` republishes latched topics (maps,
//! static transforms, shelves) as transient-local and scans as sensor data.

/// The QoS a topic's publisher would offer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Qos {
    /// Sensor data: best effort, volatile, keep last 5 (rclcpp's `SensorDataQoS`).
    SensorData,
    /// Reliable, volatile, keep last 10: ordinary state topics.
    Reliable,
    /// Reliable, volatile, keep last 100: `/tf` (tf2's broadcaster).
    Tf,
    /// Reliable, transient local, keep last 1: latched topics (maps, `/tf_static`, shelves).
    Latched,
}

/// `Duration::infinite` as rosbag2 writes it (`RMW_DURATION_INFINITE` split in sec/nsec).
const INFINITE: &str = "sec: 9223372036\n    nsec: 854775807";

impl Qos {
    /// The (history depth, reliability, durability) triple.
    pub fn policy(self) -> (u32, &'static str, &'static str) {
        match self {
            Qos::SensorData => (5, "best_effort", "volatile"),
            Qos::Reliable => (10, "reliable", "volatile"),
            Qos::Tf => (100, "reliable", "volatile"),
            Qos::Latched => (1, "reliable", "transient_local"),
        }
    }

    /// A YAML list with one profile, indented by `indent` spaces (0 for channel metadata).
    pub fn yaml(self, indent: usize) -> String {
        let (depth, reliability, durability) = self.policy();
        let text = format!(
            "- history: keep_last\n  depth: {depth}\n  reliability: {reliability}\n  \
             durability: {durability}\n  deadline:\n    {INFINITE}\n  lifespan:\n    {INFINITE}\n  \
             liveliness: automatic\n  liveliness_lease_duration:\n    {INFINITE}\n  \
             avoid_ros_namespace_conventions: false"
        );
        let pad = " ".repeat(indent);
        text.lines().map(|l| format!("{pad}{l}")).collect::<Vec<_>>().join("\n")
    }
}
