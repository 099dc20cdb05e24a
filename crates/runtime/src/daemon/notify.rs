//! systemd's notification socket: READY after the first frame, WATCHDOG pings only while
//! frames arrive and the control loop runs, STOPPING at the end. Outside systemd (no
//! `NOTIFY_SOCKET`) nothing is sent. Time is the daemon clock's, passed in.

use std::time::Duration;

/// The notifier and its watchdog bookkeeping.
#[derive(Debug)]
pub struct Notifier {
    enabled: bool,
    watchdog: Option<Duration>,
    ready_sent: bool,
    last_ping: Duration,
}

impl Notifier {
    /// From the environment (`NOTIFY_SOCKET`, `WATCHDOG_USEC`), at `now`.
    pub fn from_env(now: Duration) -> Self {
        let enabled = std::env::var_os("NOTIFY_SOCKET").is_some();
        let watchdog = if enabled {
            sd_notify::watchdog_enabled()
        } else {
            None
        };
        Self::new(enabled, watchdog, now)
    }

    /// A notifier that sends nothing.
    #[cfg(test)]
    pub(crate) fn disabled() -> Self {
        Self::new(false, None, Duration::ZERO)
    }

    fn new(enabled: bool, watchdog: Option<Duration>, now: Duration) -> Self {
        Self {
            enabled,
            watchdog,
            ready_sent: false,
            last_ping: now,
        }
    }

    fn send(&self, state: &[sd_notify::NotifyState<'_>]) {
        if self.enabled {
            if let Err(e) = sd_notify::notify(state) {
                tracing::warn!("systemd notify: {e}");
            }
        }
    }

    /// READY, once (call it when the first frame has come).
    pub fn ready(&mut self) {
        if !self.ready_sent {
            self.send(&[sd_notify::NotifyState::Ready]);
            self.ready_sent = true;
        }
    }

    /// True once READY was sent.
    pub fn is_ready(&self) -> bool {
        self.ready_sent
    }

    /// Whether a WATCHDOG ping is due at `now`, `since_frame` after the last frame: only
    /// after READY, while frames arrive (the last within the watchdog interval), and half an
    /// interval after the previous ping.
    pub fn ping_due(&self, now: Duration, since_frame: Duration) -> bool {
        self.watchdog.is_some_and(|wd| {
            self.ready_sent && since_frame < wd && now.saturating_sub(self.last_ping) >= wd / 2
        })
    }

    /// One control cycle at `now`: pings the watchdog if due.
    pub fn cycle(&mut self, now: Duration, since_frame: Duration) {
        if self.ping_due(now, since_frame) {
            self.send(&[sd_notify::NotifyState::Watchdog]);
            self.last_ping = now;
        }
    }

    /// STOPPING.
    pub fn stopping(&self) {
        self.send(&[sd_notify::NotifyState::Stopping]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(v: u64) -> Duration {
        Duration::from_millis(v)
    }

    #[test]
    fn the_watchdog_is_pinged_only_after_ready_while_frames_arrive() {
        // Not enabled: nothing is sent, but the bookkeeping is the same.
        let mut n = Notifier::new(false, Some(ms(1000)), ms(0));
        assert!(!n.ping_due(ms(600), ms(0)), "not before READY");
        n.ready();
        assert!(n.is_ready());
        assert!(
            !n.ping_due(ms(499), ms(0)),
            "half an interval after the last ping"
        );
        assert!(n.ping_due(ms(500), ms(0)));
        assert!(!n.ping_due(ms(500), ms(1000)), "no frame for an interval");
        n.cycle(ms(500), ms(10));
        assert!(!n.ping_due(ms(999), ms(10)));
        assert!(n.ping_due(ms(1000), ms(10)));
        assert!(!Notifier::disabled().ping_due(ms(10_000), ms(0)));
    }
}
