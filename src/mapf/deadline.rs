//! The solvers' time limit: the only place in MAPF code that reads the wall clock.

use std::time::{Duration, Instant};

/// An optional wall-clock deadline. Everything else in the solvers is deterministic given the
/// seed; when a limit binds, *where* a search stops depends on machine speed, so results obtained
/// under a binding limit can differ between machines (results that finish in time do not).
#[derive(Clone, Copy, Debug)]
pub struct Deadline {
    start: Instant,
    end: Option<Instant>,
}

impl Deadline {
    /// A deadline `limit` from now (`None` = no limit).
    pub fn after(limit: Option<Duration>) -> Self {
        let start = Instant::now();
        Deadline { start, end: limit.map(|l| start + l) }
    }

    /// Whether the deadline has passed.
    #[inline]
    pub fn expired(&self) -> bool {
        self.end.is_some_and(|e| Instant::now() >= e)
    }

    /// Whether there is a limit at all.
    pub fn is_limited(&self) -> bool {
        self.end.is_some()
    }

    /// Time since the deadline was created.
    pub fn elapsed(&self) -> Duration {
        self.start.elapsed()
    }
}
