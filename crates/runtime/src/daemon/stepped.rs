//! The daemon's parts on the caller's thread in the time of its [`Clock`]: the same
//! perception, [`ControlLoop`] and motor-guard decisions ([`GuardCore`]) as
//! [`Daemon::run`], without its threads, tokio runtime or real waits, so tests run the whole
//! daemon in simulated time with a fake clock and assert times in that time.
//!
//! What happens when, in the clock's time (`start` is the clock's time when the stepper is
//! made):
//!
//! - **frames**: the source is read ahead one frame; a frame arrives at `start +
//!   frame.timestamp` (a recording arrives at its recorded pace, a test source stamps its
//!   frames with the times it wants them to arrive). A gap in the timestamps is a camera
//!   that went quiet. As on the capture thread, a frame error drops that frame (counted in
//!   `dropped_frames`), the end of the stream ends the capture cleanly, any other error ends
//!   it with that error.
//! - **detector**: takes the newest frame that has arrived (older ones waiting are dropped,
//!   as the latest-frame slot drops them), at once or when it is done with the previous one;
//!   it is busy for the [`Stepper::with_perception_time`] of the frame (none by default).
//!   A panic in perception (or in that function: a test's injected fault) ends the run
//!   with [`Error::Panicked`], as the detector thread's panic ends [`Daemon::run`].
//!   The frame counts (the camera is alive) when it is taken; when the detector is done, a
//!   detection is observed and followed by a control cycle at once (the production loop's
//!   wake-up on an observation).
//! - **control**: a cycle every control period from `start`; each sends its command to the
//!   guard. After the capture has ended and the detector has taken the last frame, the
//!   next cycle is the last (`end of recording`, or `camera error`). The stop flag is
//!   checked at every cycle (`signal`). However the run ends, the guard halts and the motors
//!   stop at that moment.
//! - **guard**: [`GuardCore`] gets each command at once and writes to the driver what it
//!   decides; its dead-man and ramp steps come at the times it asks for.
//!
//! [`Stepper::step`] does everything due at the clock's current time; [`Stepper::next_event`]
//! says when the next thing is due, and [`Stepper::run_until`] moves a [`FakeClock`] from
//! event to event, so every write to the driver happens at its exact simulated time.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use follower_capture::{CaptureError, Frame, FrameSource};
use follower_motor::guard_core::{GuardAction, GuardCore};
use follower_motor::{DifferentialCommand, MotorDriver, MotorError};

use super::control::ControlLoop;
use super::{capture_failed, look_at, Daemon, Finished, Seams, Summary};
use crate::clock::{Clock, FakeClock};
use crate::pipeline::{Perception, Seen};
use crate::Error;

/// The simulated cost of perceiving a frame.
type PerceptionTime = Box<dyn FnMut(&Frame) -> Duration + Send>;

/// A frame the detector is working on: done at `ready`, taken at `taken`.
struct Busy {
    ready: Duration,
    taken: Duration,
    seen: Option<Seen>,
}

/// The daemon stepped in its clock's time; see the module docs.
pub struct Stepper {
    source: Box<dyn FrameSource + Send>,
    /// The next frame, read ahead, with its arrival time.
    next: Option<(Duration, Frame)>,
    /// How the capture ended, once it has.
    capture: Option<Result<(), CaptureError>>,
    dropped: u64,
    frame_errors: u64,
    perception: Perception,
    perception_time: PerceptionTime,
    busy: Option<Busy>,
    control: ControlLoop,
    control_paused: bool,
    guard: GuardCore,
    driver: Box<dyn MotorDriver + Send>,
    motors_stopped: bool,
    clock: Arc<dyn Clock>,
    stop: Arc<AtomicBool>,
    start: Duration,
    period: Duration,
    next_tick: Duration,
    ended_by: Option<&'static str>,
    error: Option<Error>,
}

/// Rounds `d` up to a whole microsecond (the fake clock's resolution).
fn ceil_us(d: Duration) -> Duration {
    let us = d.as_micros() as u64 + u64::from(d.subsec_nanos() % 1000 != 0);
    Duration::from_micros(us)
}

impl Stepper {
    /// The daemon with its seams at the clock's current time: the motors are stopped and the
    /// first frame is read ahead.
    pub fn new(daemon: Daemon, seams: Seams) -> Self {
        let Seams {
            source,
            driver,
            clock,
            stop,
        } = seams;
        let start = clock.now();
        let mut stepper = Self {
            source,
            next: None,
            capture: None,
            dropped: 0,
            frame_errors: 0,
            perception: daemon.perception,
            perception_time: Box::new(|_| Duration::ZERO),
            busy: None,
            control: ControlLoop::new(daemon.guidance, daemon.stall, start),
            control_paused: false,
            guard: GuardCore::new(daemon.guard, start),
            driver,
            motors_stopped: false,
            clock,
            stop,
            start,
            // On the clock's microsecond grid, so that every tick is a time the clock can show.
            period: ceil_us(daemon.period).max(Duration::from_micros(1)),
            next_tick: start,
            ended_by: None,
            error: None,
        };
        if let Err(e) = stepper.write(DifferentialCommand::STOP) {
            stepper.end("motor error", Some(Error::Motor(e)));
        }
        stepper.read_ahead();
        stepper
    }

    /// Sets the simulated time the detector spends on each frame (by default none), which
    /// is then the frame-to-command latency of a detection.
    pub fn with_perception_time(
        mut self,
        f: impl FnMut(&Frame) -> Duration + Send + 'static,
    ) -> Self {
        self.perception_time = Box::new(f);
        self
    }

    /// Stalls the control loop (`true`) or lets it go on (`false`): a stand-in for a hung
    /// control task. Frames still flow and the guard keeps its own time, so its dead-man
    /// stops the motors `timeout` after the last command.
    pub fn pause_control(&mut self, paused: bool) {
        self.control_paused = paused;
        if !paused {
            // The interval skips the ticks it missed.
            let now = self.clock.now();
            while self.next_tick < now {
                self.next_tick += self.period;
            }
        }
    }

    /// True until the run has ended.
    pub fn is_running(&self) -> bool {
        self.ended_by.is_none()
    }

    /// The control loop's state (counters, latencies).
    pub fn control(&self) -> &ControlLoop {
        &self.control
    }

    /// What the run did so far (`ended_by` is empty while it runs).
    pub fn summary(&self) -> Summary {
        Summary::new(
            self.control.counts(),
            self.control.latencies(),
            (
                self.dropped,
                self.frame_errors + self.source.dropped_frames(),
            ),
            self.ended_by.unwrap_or(""),
        )
    }

    /// Reads the next frame ahead, dropping frame errors, until a frame or the end.
    fn read_ahead(&mut self) {
        while self.next.is_none() && self.capture.is_none() {
            let mut frame = Frame::default();
            match self.source.read_into(&mut frame) {
                Ok(()) => {
                    let at = ceil_us(self.start + frame.timestamp);
                    self.next = Some((at, frame));
                }
                Err(e) if e.is_end_of_stream() => self.capture = Some(Ok(())),
                Err(e) if e.is_frame_error() => {
                    self.dropped += 1;
                    self.frame_errors += 1;
                }
                Err(e) => self.capture = Some(Err(e)),
            }
        }
    }

    /// When the next thing is due (a frame, the detector's result, a control tick, the
    /// guard); `None` once the run has ended. Never earlier than the clock's time.
    pub fn next_event(&self) -> Option<Duration> {
        if !self.is_running() {
            return None;
        }
        let now = self.clock.now();
        let mut at: Option<Duration> = None;
        let mut consider = |t: Duration| at = Some(at.map_or(t, |a: Duration| a.min(t)));
        match (&self.busy, &self.next) {
            (Some(busy), _) => consider(busy.ready),
            (None, Some((arrives, _))) => consider(*arrives),
            (None, None) => {}
        }
        if !self.control_paused {
            consider(self.next_tick);
        }
        if let Some(t) = self.guard.next_update(now) {
            consider(t);
        }
        at.map(|t| ceil_us(t.max(now)))
    }

    /// Does everything due at the clock's current time. Returns whether the run goes on.
    pub fn step(&mut self) -> bool {
        let now = self.clock.now();
        while self.is_running() {
            if self.busy.as_ref().is_some_and(|b| b.ready <= now) {
                self.detector_done(now);
            } else if self.busy.is_none() && self.next.as_ref().is_some_and(|(at, _)| *at <= now) {
                self.take_frame(now);
            } else if !self.control_paused && self.next_tick <= now {
                while self.next_tick <= now {
                    self.next_tick += self.period;
                }
                self.cycle(now);
            } else if self.guard.next_update(now).is_some_and(|t| t <= now) {
                let action = self.guard.update(now);
                self.act(action, now);
            } else {
                break;
            }
        }
        self.is_running()
    }

    /// Moves `clock` (the fake clock behind this stepper's [`Clock`]) from event to event up
    /// to `end`, stepping at each, and leaves it at `end` (or where the run ended). Returns
    /// whether the run goes on.
    pub fn run_until(&mut self, clock: &FakeClock, end: Duration) -> bool {
        while let Some(t) = self.next_event() {
            if t > end {
                break;
            }
            clock.set(t);
            self.step();
        }
        if self.is_running() {
            clock.set(end);
            self.step();
        }
        self.is_running()
    }

    /// The detector takes the newest frame that has arrived by `now`.
    fn take_frame(&mut self, now: Duration) {
        let Some((_, mut frame)) = self.next.take() else {
            return;
        };
        self.read_ahead();
        // Latest wins: frames that arrived while the detector was busy are overwritten.
        while self.next.as_ref().is_some_and(|(at, _)| *at <= now) {
            if let Some((_, newer)) = self.next.take() {
                frame = newer;
                self.dropped += 1;
                self.read_ahead();
            }
        }
        if !self
            .control
            .accept_frame(frame.width, frame.height, frame.data.len())
        {
            return;
        }
        // As on the detector thread: the frame counts (the camera is alive) when taken.
        self.control.frame_taken(now);
        let region = self.control.region(now, frame.width, frame.height);
        // A panic in perception ends the run as the detector thread's panic does.
        let (perception, perception_time) = (&mut self.perception, &mut self.perception_time);
        let looked = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let cost = perception_time(&frame);
            look_at(perception, &frame, region, now).map(|look| (cost, look))
        }));
        match looked {
            Ok(Ok((cost, look))) => {
                self.busy = Some(Busy {
                    ready: now + cost,
                    taken: now,
                    seen: look.and_then(|l| l.seen),
                })
            }
            Ok(Err(e)) => self.end("detector", Some(e)),
            Err(_) => self.end("detector", Some(Error::Panicked("detector"))),
        }
    }

    /// The detector is done with its frame at `now`.
    fn detector_done(&mut self, now: Duration) {
        let Some(busy) = self.busy.take() else {
            return;
        };
        let observed = self.control.perceived(busy.taken, busy.seen.as_ref());
        // The detector thread goes straight on to the newest frame, while the control task
        // wakes up for the observation: the next frame is taken before that cycle.
        if self.next.as_ref().is_some_and(|(at, _)| *at <= now) {
            self.take_frame(now);
        }
        if observed && !self.control_paused && self.is_running() {
            self.cycle(now);
        }
    }

    /// One control cycle at `now`.
    fn cycle(&mut self, now: Duration) {
        if self.stop.load(Ordering::Relaxed) {
            self.end("signal", None);
            return;
        }
        let decision = self.control.cycle(now);
        self.guard.command(decision.command, now);
        let action = self.guard.update(now);
        if !self.act(action, now) {
            return;
        }
        self.control.sent(now);
        decision.trace(now);
        let detector_finished =
            self.capture.is_some() && self.next.is_none() && self.busy.is_none();
        if detector_finished {
            let ended_by = match &self.capture {
                Some(c) if capture_failed(c) => "camera error",
                _ => "end of recording",
            };
            self.end(ended_by, None);
        }
    }

    /// Writes what the guard decided; on a driver error, one more stop, a halt and the end
    /// of the run. Returns false on a failure.
    fn act(&mut self, action: GuardAction, now: Duration) -> bool {
        let result = match action {
            GuardAction::Idle => Ok(()),
            GuardAction::Write(cmd) => self.write(cmd),
            GuardAction::Stop if self.motors_stopped => Ok(()),
            GuardAction::Stop => self.write(DifferentialCommand::STOP),
        };
        match result {
            Ok(()) => true,
            Err(e) => {
                if self.driver.stop().is_ok() {
                    self.motors_stopped = true;
                }
                self.guard.halt(now);
                self.end("motor error", Some(Error::Motor(e)));
                false
            }
        }
    }

    fn write(&mut self, cmd: DifferentialCommand) -> Result<(), MotorError> {
        self.driver.apply(cmd)?;
        self.motors_stopped = cmd.is_stop();
        Ok(())
    }

    /// Ends the run at the clock's time: the guard halts and the motors stop at once, as on
    /// every way out of the production loop.
    fn end(&mut self, ended_by: &'static str, error: Option<Error>) {
        if self.ended_by.is_some() {
            return;
        }
        self.ended_by = Some(ended_by);
        self.error = error;
        self.guard.halt(self.clock.now());
        if !self.motors_stopped {
            if let Err(e) = self.write(DifferentialCommand::STOP) {
                self.error.get_or_insert(Error::Motor(e));
            }
        }
    }

    /// Ends the run (if it has not ended: as by the stop flag) and says how it went; the
    /// motors are stopped.
    pub fn finish(mut self) -> Finished {
        self.end("signal", None);
        Finished {
            summary: self.summary(),
            result: self.error.take().map_or(Ok(()), Err),
            capture: self.capture.take().unwrap_or(Ok(())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn event_times_are_rounded_up_to_the_fake_clocks_microseconds() {
        assert_eq!(
            ceil_us(Duration::from_nanos(33_333_333)),
            Duration::from_micros(33_334)
        );
        assert_eq!(
            ceil_us(Duration::from_micros(40_000)),
            Duration::from_micros(40_000)
        );
        assert_eq!(ceil_us(Duration::ZERO), Duration::ZERO);
    }
}
