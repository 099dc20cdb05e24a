//! The clock seam: where the daemon's time comes from.
//!
//! Every time the daemon reasons about (a frame's age, the stale-camera stop, the
//! frame-to-command latency, the control period) is a [`Clock::now`], a duration since the
//! clock's origin. [`SystemClock`] is the monotonic clock of the machine; [`FakeClock`] is
//! moved by hand, so that tests run the daemon's logic in simulated time with no real waits.
//! Both are also time sources of the motor mock's log (`follower_motor::mock::Clock`), so a
//! test's motor log is stamped in the same simulated time.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A monotonic clock: time since its origin.
pub trait Clock: Send + Sync {
    /// Time since the clock's origin; never goes back.
    fn now(&self) -> Duration;
}

/// The machine's monotonic clock, from the instant it was made.
#[derive(Clone, Copy, Debug)]
pub struct SystemClock {
    origin: Instant,
}

impl SystemClock {
    /// A clock whose origin is now.
    pub fn new() -> Self {
        Self {
            origin: Instant::now(),
        }
    }
}

impl Default for SystemClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for SystemClock {
    fn now(&self) -> Duration {
        self.origin.elapsed()
    }
}

/// A clock that only moves when told to (microsecond resolution); clones share one time.
///
/// ```
/// use std::time::Duration;
/// use follower_runtime::{Clock, FakeClock};
/// let clock = FakeClock::new();
/// let seen_by_the_daemon = clock.clone();
/// clock.advance(Duration::from_millis(40));
/// assert_eq!(seen_by_the_daemon.now(), Duration::from_millis(40));
/// ```
#[derive(Clone, Debug, Default)]
pub struct FakeClock {
    now_us: Arc<AtomicU64>,
}

impl FakeClock {
    /// A clock at its origin.
    pub fn new() -> Self {
        Self::default()
    }

    /// Moves the clock on by `d`.
    pub fn advance(&self, d: Duration) {
        self.now_us
            .fetch_add(d.as_micros() as u64, Ordering::SeqCst);
    }

    /// Sets the clock to `t` since its origin, if that is not earlier than now (a monotonic
    /// clock never goes back).
    pub fn set(&self, t: Duration) {
        self.now_us
            .fetch_max(t.as_micros() as u64, Ordering::SeqCst);
    }
}

impl Clock for FakeClock {
    fn now(&self) -> Duration {
        Duration::from_micros(self.now_us.load(Ordering::SeqCst))
    }
}

/// The motor mock's timestamps in the daemon's time: a [`follower_motor::mock::MockDriver`]
/// made `with_clock(fake.clone())` logs each command at the simulated time it was applied.
impl follower_motor::mock::Clock for FakeClock {
    fn now(&self) -> Duration {
        Clock::now(self)
    }
}

impl follower_motor::mock::Clock for SystemClock {
    fn now(&self) -> Duration {
        Clock::now(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fake_clock_moves_only_forward_and_clones_share_it() {
        let c = FakeClock::new();
        let d = c.clone();
        assert_eq!(c.now(), Duration::ZERO);
        c.advance(Duration::from_millis(5));
        c.set(Duration::from_millis(3));
        assert_eq!(d.now(), Duration::from_millis(5));
        d.set(Duration::from_millis(9));
        assert_eq!(c.now(), Duration::from_millis(9));
    }

    #[test]
    fn the_system_clock_is_monotonic() {
        let c = SystemClock::new();
        let a = c.now();
        assert!(c.now() >= a);
    }
}
