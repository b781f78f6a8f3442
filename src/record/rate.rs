//! A rate limiter for topics whose content changes at the caller's pace (maps): publish a
//! change at most once per period, and never lose the last change.

/// Decides when a changing topic is due. A change that arrives during the cool-down stays
/// pending and is published by the first call after the period has passed, so the recording
/// always ends up with the latest state once time moves on.
#[derive(Clone, Debug)]
pub struct RateLimiter {
    period_ns: u64,
    last_ns: Option<u64>,
    pending: bool,
}

impl RateLimiter {
    /// At most one publication per `period_ns` nanoseconds of sim time (0: every change).
    pub fn new(period_ns: u64) -> Self {
        RateLimiter { period_ns, last_ns: None, pending: false }
    }

    /// At most `hz` publications per second of sim time.
    pub fn from_hz(hz: f64) -> Self {
        let period = if hz > 0.0 { (1e9 / hz).round() as u64 } else { 0 };
        RateLimiter::new(period)
    }

    /// Call once per step with whether the content changed since the last call; returns true
    /// when the caller should publish now (the limiter then counts it as published).
    pub fn should_publish(&mut self, t_ns: u64, changed: bool) -> bool {
        self.pending |= changed;
        if !self.pending {
            return false;
        }
        let due = match self.last_ns {
            None => true,
            Some(last) => t_ns.saturating_sub(last) >= self.period_ns,
        };
        if due {
            self.last_ns = Some(t_ns);
            self.pending = false;
        }
        due
    }

    /// Whether a change is waiting for the period to pass.
    pub fn is_pending(&self) -> bool {
        self.pending
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn publishes_first_change_then_throttles_and_keeps_pending() {
        let mut r = RateLimiter::new(1_000);
        assert!(!r.should_publish(0, false), "nothing changed yet");
        assert!(r.should_publish(10, true));
        assert!(!r.should_publish(500, true), "inside the period");
        assert!(r.is_pending());
        assert!(!r.should_publish(900, false), "still inside the period");
        assert!(r.should_publish(1_010, false), "pending change goes out after the period");
        assert!(!r.should_publish(5_000, false), "nothing left");
    }

    #[test]
    fn zero_period_publishes_every_change() {
        let mut r = RateLimiter::from_hz(0.0);
        assert!(r.should_publish(0, true));
        assert!(r.should_publish(0, true));
        assert!(!r.should_publish(0, false));
    }
}
