//! The motor guard's decisions as a synchronous state machine, driven by a time argument:
//! what to write when a command comes in, when the dead-man fires, when a ramp steps and
//! when a halt stops the motors. [`crate::MotorGuard`]'s thread feeds it with its own
//! monotonic time and does the waiting and the writing; the daemon's simulated-time driver
//! and the tests feed it with a fake clock, so the dead-man is checked in simulated time.
//!
//! Times are durations since any origin the caller keeps fixed.
//!
//! ```
//! use std::time::Duration;
//! use follower_motor::guard_core::{GuardAction, GuardCore};
//! use follower_motor::{DifferentialCommand, GuardConfig};
//! let ms = Duration::from_millis;
//! let mut core = GuardCore::new(GuardConfig::default(), ms(0));
//! let go = DifferentialCommand::new(0.5, 0.5).unwrap();
//! core.command(go, ms(10));
//! assert_eq!(core.update(ms(10)), GuardAction::Write(go));
//! // No fresh command for the 250 ms timeout: the dead-man stops the motors.
//! assert_eq!(core.next_update(ms(20)), Some(ms(260)));
//! assert_eq!(core.update(ms(259)), GuardAction::Idle);
//! assert_eq!(core.update(ms(260)), GuardAction::Stop);
//! assert!(core.is_stale());
//! ```

use std::time::Duration;

use crate::safety::GuardConfig;
use crate::shaping::Shaper;
use crate::DifferentialCommand;

/// What the caller must do with the motors now.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GuardAction {
    /// Nothing to write.
    Idle,
    /// Write this shaped duty.
    Write(DifferentialCommand),
    /// Safety stop (dead-man or halt): write a stop at once, unless the last successful
    /// write already was one.
    Stop,
}

/// The guard's state: the shaper, the target, the dead-man and the halt.
#[derive(Clone, Debug)]
pub struct GuardCore {
    config: GuardConfig,
    shaper: Shaper,
    target: DifferentialCommand,
    last_command: Duration,
    stale: bool,
    settled: bool,
    halted: bool,
    held: bool,
}

impl GuardCore {
    /// A core at `now` with the motors stopped and no command yet (stale); the caller writes
    /// the initial stop.
    pub fn new(config: GuardConfig, now: Duration) -> Self {
        let mut shaper = Shaper::new(config.shaping);
        shaper.force_stop(now);
        Self {
            config,
            shaper,
            target: DifferentialCommand::STOP,
            last_command: now,
            stale: true,
            settled: true,
            halted: false,
            held: false,
        }
    }

    /// The settings.
    pub fn config(&self) -> &GuardConfig {
        &self.config
    }

    /// A fresh command arrived at `now`: it becomes the target and feeds the dead-man.
    /// Ignored once halted, and while held.
    pub fn command(&mut self, cmd: DifferentialCommand, now: Duration) {
        if self.halted || self.held {
            return;
        }
        self.target = cmd;
        self.last_command = now;
        self.stale = false;
        self.settled = false;
    }

    /// What to write at `now`: the dead-man's stop once `timeout` has passed since the last
    /// command, else the shaper's next step toward the target while it has not settled.
    pub fn update(&mut self, now: Duration) -> GuardAction {
        if self.halted || self.held || self.stale {
            return GuardAction::Idle;
        }
        if now >= self.last_command + self.config.timeout {
            self.stale = true;
            self.shaper.force_stop(now);
            return GuardAction::Stop;
        }
        if !self.settled {
            let out = self.shaper.step(self.target, now);
            self.settled = out.settled;
            if let Some(cmd) = out.write {
                return GuardAction::Write(cmd);
            }
        }
        GuardAction::Idle
    }

    /// Halts for good at `now`: [`GuardAction::Stop`] the first time, [`GuardAction::Idle`]
    /// after. Later commands are ignored.
    pub fn halt(&mut self, now: Duration) -> GuardAction {
        if self.halted {
            return GuardAction::Idle;
        }
        self.halted = true;
        self.shaper.force_stop(now);
        GuardAction::Stop
    }

    /// Holds the motors stopped from `now` until [`GuardCore::release`] (an operator's stop:
    /// the live view's STOP button): an immediate stop like the dead-man's, bypassing the
    /// ramp; commands are ignored while held. [`GuardAction::Stop`] when the hold begins,
    /// [`GuardAction::Idle`] when already held or halted.
    pub fn hold(&mut self, now: Duration) -> GuardAction {
        if self.halted || self.held {
            return GuardAction::Idle;
        }
        self.held = true;
        self.stale = true;
        self.shaper.force_stop(now);
        GuardAction::Stop
    }

    /// Ends a hold: the motors stay stopped until the next command, which ramps up from zero
    /// (like the first command after a dead-man stop).
    pub fn release(&mut self) {
        self.held = false;
    }

    /// True while held ([`GuardCore::hold`]).
    pub fn is_held(&self) -> bool {
        self.held
    }

    /// The latest time at which [`GuardCore::update`] must run next (the dead-man's expiry,
    /// or one `tick` from `now` while a ramp is in progress); `None` while nothing is due
    /// before the next command (stale or halted).
    pub fn next_update(&self, now: Duration) -> Option<Duration> {
        if self.halted || self.held || self.stale {
            return None;
        }
        let dead = self.last_command + self.config.timeout;
        Some(if self.settled {
            dead
        } else {
            dead.min(now + self.config.tick)
        })
    }

    /// True while stopped by the dead-man (or before the first command).
    pub fn is_stale(&self) -> bool {
        self.stale
    }

    /// True once halted.
    pub fn is_halted(&self) -> bool {
        self.halted
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shaping::{ShapingConfig, SlewLimiter};

    fn ms(v: u64) -> Duration {
        Duration::from_millis(v)
    }

    fn cmd(l: f64, r: f64) -> DifferentialCommand {
        DifferentialCommand::new(l, r).unwrap()
    }

    #[test]
    fn starts_stale_and_idle() {
        let mut c = GuardCore::new(GuardConfig::default(), ms(0));
        assert!(c.is_stale() && !c.is_halted());
        assert_eq!(c.next_update(ms(0)), None);
        assert_eq!(c.update(ms(1000)), GuardAction::Idle);
    }

    #[test]
    fn dead_man_fires_exactly_at_the_timeout_and_does_not_latch() {
        let config = GuardConfig {
            timeout: ms(250),
            ..GuardConfig::default()
        };
        let mut c = GuardCore::new(config, ms(0));
        c.command(cmd(0.4, 0.4), ms(100));
        assert_eq!(c.update(ms(100)), GuardAction::Write(cmd(0.4, 0.4)));
        // Settled: the next thing due is the dead-man.
        assert_eq!(c.next_update(ms(100)), Some(ms(350)));
        // A fresh command (equal: nothing to write) feeds the dead-man.
        c.command(cmd(0.4, 0.4), ms(200));
        assert_eq!(c.update(ms(200)), GuardAction::Idle);
        assert_eq!(c.update(ms(449)), GuardAction::Idle);
        assert!(!c.is_stale());
        assert_eq!(c.update(ms(450)), GuardAction::Stop);
        assert!(c.is_stale());
        assert_eq!(c.update(ms(500)), GuardAction::Idle);
        assert_eq!(c.next_update(ms(500)), None);
        // The next command resumes.
        c.command(cmd(0.2, 0.2), ms(600));
        assert_eq!(c.update(ms(600)), GuardAction::Write(cmd(0.2, 0.2)));
        assert!(!c.is_stale());
    }

    #[test]
    fn a_ramp_steps_every_tick_until_settled() {
        let config = GuardConfig {
            timeout: ms(5000),
            tick: ms(10),
            shaping: ShapingConfig {
                slew: SlewLimiter::new(10.0),
                ..ShapingConfig::default()
            },
        };
        let mut c = GuardCore::new(config, ms(0));
        c.command(cmd(0.5, 0.5), ms(0));
        // The first step has dt = 0 (the ramp counts from here): nothing moves yet.
        assert_eq!(c.update(ms(0)), GuardAction::Idle);
        let mut t = ms(0);
        let mut writes = Vec::new();
        while let Some(next) = c.next_update(t).filter(|&n| n < ms(5000)) {
            t = next;
            if let GuardAction::Write(w) = c.update(t) {
                writes.push((t, w.left()));
            }
        }
        // 10 duty/s: 0.1 per 10 ms tick, 0.5 after 50 ms.
        assert_eq!(writes.len(), 5, "{writes:?}");
        assert_eq!(writes.last().map(|w| w.0), Some(ms(50)));
        assert!((writes[4].1 - 0.5).abs() < 1e-12);
    }

    #[test]
    fn a_halt_stops_once_and_ignores_later_commands() {
        let mut c = GuardCore::new(GuardConfig::default(), ms(0));
        c.command(cmd(0.7, 0.7), ms(0));
        assert_eq!(c.update(ms(0)), GuardAction::Write(cmd(0.7, 0.7)));
        assert_eq!(c.halt(ms(5)), GuardAction::Stop);
        assert_eq!(c.halt(ms(6)), GuardAction::Idle);
        c.command(cmd(0.7, 0.7), ms(7));
        assert_eq!(c.update(ms(7)), GuardAction::Idle);
        assert_eq!(c.next_update(ms(7)), None);
        assert!(c.is_halted());
    }

    #[test]
    fn a_hold_stops_at_once_ignores_commands_and_a_release_ramps_from_zero() {
        let config = GuardConfig {
            shaping: ShapingConfig {
                slew: SlewLimiter::new(1.0),
                ..ShapingConfig::default()
            },
            ..GuardConfig::default()
        };
        let mut core = GuardCore::new(config, ms(0));
        core.command(cmd(0.5, 0.5), ms(0));
        core.update(ms(0));
        // Ramp at 1 duty/s: 0.2 after 200 ms of 10 ms steps.
        let mut last = GuardAction::Idle;
        for t in (10..=200).step_by(10) {
            core.command(cmd(0.5, 0.5), ms(t));
            last = core.update(ms(t));
        }
        let GuardAction::Write(ramped) = last else {
            panic!("ramping: {last:?}")
        };
        assert!((ramped.left() - 0.2).abs() < 1e-9, "{ramped:?}");
        // The hold is immediate: a stop now, not a ramp down.
        assert_eq!(core.hold(ms(205)), GuardAction::Stop);
        assert!(core.is_held());
        assert_eq!(core.hold(ms(206)), GuardAction::Idle, "already held");
        core.command(cmd(0.5, 0.5), ms(210));
        assert_eq!(core.update(ms(210)), GuardAction::Idle);
        assert_eq!(core.next_update(ms(210)), None);
        // Released: nothing moves until the next command, which ramps up from zero.
        core.release();
        assert!(!core.is_held());
        assert_eq!(core.update(ms(300)), GuardAction::Idle);
        core.command(cmd(0.5, 0.5), ms(300));
        assert_eq!(
            core.update(ms(300)),
            GuardAction::Idle,
            "dt = 0 on the first step"
        );
        core.command(cmd(0.5, 0.5), ms(400));
        let GuardAction::Write(ramped) = core.update(ms(400)) else {
            panic!("ramping from zero")
        };
        assert!((ramped.left() - 0.1).abs() < 1e-9, "{ramped:?}");
        // A halt still wins over a hold.
        core.hold(ms(410));
        assert_eq!(core.halt(ms(420)), GuardAction::Stop);
        core.release();
        core.command(cmd(0.5, 0.5), ms(430));
        assert_eq!(core.update(ms(430)), GuardAction::Idle);
    }
}
