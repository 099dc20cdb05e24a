//! The daemon behind `follower run`: its threads, its control loop, and how its frame source
//! and motor driver are opened from the settings.
//!
//! ```text
//! capture thread ──newest frame──▶ detector thread ──observe──▶ control loop ◀──────────┐
//!  (LatestFrame: latest wins,       (perception in the         (ControlLoop: tracker,  │
//!   reconnects with backoff)         tracker's window)          control law, mixing,    │
//!                                                               stale-camera stop,      │
//!                                                               statistics)  ───────────┴──▶ MotorGuard
//!                                                               tokio task: every period     (shaping,
//!                                                               and at once on a detection   dead-man)
//! ```
//!
//! One part per job:
//!
//! * [`open`]: the frame source and the motor driver from the settings and [`RunOptions`]
//!   (`--dry-run`: the recorded frames of `--frames`, default the bundled `samples/follow`,
//!   at their recorded pace, and the recording mock; else the camera of `--source` and the
//!   driver of `[motors]`);
//! * [`control`]: the per-cycle logic as a synchronous state machine fed with the clock's
//!   time (observations in, the command out, the stale-camera stop, latency and counters);
//! * [`notify`]: systemd's READY / WATCHDOG / STOPPING;
//! * this module: [`Daemon`], the threads, the tokio runtime of the control loop, the stop
//!   flag and the shutdown; [`run`] adds the signals and the summary line;
//! * [`stepped`]: the same parts on the caller's thread in simulated time, for tests.
//!
//! Time comes from the [`Clock`] seam everywhere the daemon reasons about it (a frame's
//! age, the stale-camera stop, the latency, the watchdog): [`SystemClock`] in production.
//! The motors stop on every way out: the end of the recording, the stop flag (SIGINT /
//! SIGTERM, within one control period), a lost target (the control law), a stale command
//! (the guard's dead-man), a panic (the guard's hook) and a driver error. Each cycle's
//! observation, state and command are traced at debug level (`-v`); a summary with the
//! frame-to-command latency goes to stderr at the end.

pub mod control;
pub mod notify;
pub mod open;
pub mod stepped;

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex, MutexGuard};
use std::thread;
use std::time::Duration;

use follower_capture::latest::{CaptureThread, LatestFrame, Take};
use follower_capture::{CaptureError, Frame, FrameSource};
use follower_detector::GrayView;
use follower_motor::{GuardConfig, MotorDriver, MotorGuard};
use serde::Serialize;

use crate::clock::{Clock, SystemClock};
use crate::pipeline::{Guidance, Look, Perception};
use crate::settings::Settings;
use crate::Error;
use control::{ControlLoop, Counts, Latencies};
use notify::Notifier;

/// The camera a live run opens unless told otherwise.
pub const DEFAULT_SOURCE: &str = "v4l:/dev/video0";

/// How `follower run` was asked to run (the command line's options, as plain values).
#[derive(Clone, Debug, PartialEq)]
pub struct RunOptions {
    /// The configuration file, if any.
    pub config: Option<PathBuf>,
    /// Replay a recording with the recording mock motors instead of the camera and the board.
    pub dry_run: bool,
    /// Dry-run: the recording to replay (default: the bundled `samples/follow`).
    pub frames: Option<PathBuf>,
    /// The mock motors' log file (default: stdout).
    pub motor_log: Option<PathBuf>,
    /// Replay the recording again and again.
    pub looping: bool,
    /// The camera without `dry_run`: `v4l:/dev/videoN`, `picam` or `frames:DIR`.
    pub source: String,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            config: None,
            dry_run: false,
            frames: None,
            motor_log: None,
            looping: false,
            source: DEFAULT_SOURCE.to_owned(),
        }
    }
}

/// What a run did, printed as one JSON line on stderr at the end (the field names are a
/// contract: the integration and VM suites read them).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Summary {
    /// Frames the detector took.
    pub frames: u64,
    /// Frames with the marker found.
    pub detections: u64,
    /// Detections the tracker held as tentative: not acted on (until confirmed by the next).
    pub tentative_detections: u64,
    /// Detections the tracker dropped: below `tracking.start_confidence` and outside the
    /// live track's gate.
    pub rejected_detections: u64,
    /// Frames the tracker predicted through (a live track and no detection it took).
    pub predicted_frames: u64,
    /// Frames the capture side dropped (overwritten before the detector took them).
    pub dropped_frames: u64,
    /// Commands sent to the motor guard.
    pub commands: u64,
    /// Frame taken by the detector to the first motor command after it, microseconds:
    /// median of the most recent [`control::LATENCY_WINDOW`] samples.
    pub latency_median_us: Option<f64>,
    /// The same, 99th percentile (nearest rank).
    pub latency_p99_us: Option<f64>,
    /// The same, 99.9th percentile (nearest rank).
    pub latency_p999_us: Option<f64>,
    /// The largest latency of the whole run.
    pub latency_max_us: Option<f64>,
    /// Why the run ended: `end of recording`, `signal` (the stop flag), `motor error`,
    /// `camera error` or `detector`.
    pub ended_by: &'static str,
}

impl Summary {
    fn new(
        counts: Counts,
        latencies: &Latencies,
        dropped_frames: u64,
        ended_by: &'static str,
    ) -> Self {
        let l = latencies.summary();
        Self {
            frames: counts.frames,
            detections: counts.detections,
            tentative_detections: counts.tentative,
            rejected_detections: counts.rejected,
            predicted_frames: counts.predicted,
            dropped_frames,
            commands: counts.commands,
            latency_median_us: l.map(|l| l.median_us.round()),
            latency_p99_us: l.map(|l| l.p99_us.round()),
            latency_p999_us: l.map(|l| l.p999_us.round()),
            latency_max_us: l.map(|l| l.max_us.round()),
            ended_by,
        }
    }
}

/// How a run ended: its summary, the result of the loop, the detector and the motors, and
/// how the capture side ended (kept apart: a recording's read error does not fail a
/// dry run, and a live camera stopped by the stop flag is a clean end).
#[derive(Debug)]
pub struct Finished {
    /// What the run did.
    pub summary: Summary,
    /// The first failure of the control loop, the detector or the motors.
    pub result: Result<(), Error>,
    /// How the capture side ended.
    pub capture: Result<(), CaptureError>,
}

/// What a daemon runs with: the seams to the world outside.
pub struct Seams {
    /// The camera (or a recording, or a test's frames).
    pub source: Box<dyn FrameSource + Send>,
    /// The motors (a board, or the recording mock).
    pub driver: Box<dyn MotorDriver + Send>,
    /// Where the daemon's time comes from.
    pub clock: Arc<dyn Clock>,
    /// Set from anywhere (the signal handlers) to stop the run within a control period.
    pub stop: Arc<AtomicBool>,
}

/// The daemon: the settings' perception, guidance and motor guard, checked, ready to run
/// with its [`Seams`] (threads and a tokio control loop: [`Daemon::run`]; or on the
/// caller's thread in simulated time: [`Daemon::stepper`]).
pub struct Daemon {
    perception: Perception,
    guidance: Guidance,
    guard: GuardConfig,
    period: Duration,
    frame_timeout: Duration,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl Daemon {
    /// The daemon of `settings`; everything that can be refused is refused here, before a
    /// source or a motor is opened.
    pub fn new(settings: &Settings) -> Result<Self, Error> {
        let perception = Perception::new(settings)?;
        let guidance = Guidance::new(settings)?;
        let guard = settings
            .motor_setup(follower_motor::plan::PwmLayout::Bcm283x)?
            .guard;
        Ok(Self {
            perception,
            guidance,
            guard,
            period: Duration::from_secs_f64(1.0 / settings.control_rate_hz),
            // No frame for this long (the camera is gone) stops the motors whatever the
            // control law says: a search turn without a camera cannot find anything.
            frame_timeout: Duration::from_secs_f64(settings.tracking.lost_timeout_s),
        })
    }

    /// The control period (`1 / control.rate_hz`).
    pub fn period(&self) -> Duration {
        self.period
    }

    /// The stale-camera timeout (`tracking.lost_timeout_s`).
    pub fn frame_timeout(&self) -> Duration {
        self.frame_timeout
    }

    /// The motor guard's settings (dead-man timeout, tick, shaping).
    pub fn guard_config(&self) -> GuardConfig {
        self.guard
    }

    /// Runs until the source ends, the stop flag is set, or something fails: the capture
    /// and detector threads, the motor guard's thread, and the control loop (a tokio
    /// current-thread runtime on this thread: every control period, and at once after a
    /// detection). Fails only when it cannot start; how it ended is in [`Finished`].
    pub fn run(self, seams: Seams) -> Result<Finished, Error> {
        let Seams {
            source,
            driver,
            clock,
            stop,
        } = seams;
        let guard = MotorGuard::spawn(driver, self.guard)?;
        // The stop flag ends the loop at its next cycle, which stops the motors at once.
        let estop = guard.emergency_stop();
        let capture = CaptureThread::spawn(source);
        let slot = Arc::clone(capture.slot());
        let shared = Arc::new(Shared {
            control: Mutex::new(ControlLoop::new(
                self.guidance,
                self.frame_timeout,
                clock.now(),
            )),
            observed: tokio::sync::Notify::new(),
        });
        let (ready_tx, ready_rx) = mpsc::channel();
        let detector = {
            let (slot, shared, clock, stop) = (
                Arc::clone(&slot),
                Arc::clone(&shared),
                Arc::clone(&clock),
                Arc::clone(&stop),
            );
            let perception = self.perception;
            thread::Builder::new()
                .name("detector".into())
                .spawn(move || {
                    detector_thread(&slot, perception, &shared, &*clock, &stop, &ready_tx)
                })
                .map_err(|source| Error::Io {
                    what: "starting the detector thread",
                    source,
                })?
        };

        let mut notifier = Notifier::from_env(clock.now());
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_time()
            .build()
            .map_err(|source| Error::Io {
                what: "starting the control loop's runtime",
                source,
            })?;
        let mut ended_by = "";
        let result: Result<(), Error> = rt.block_on(async {
            let mut ticks = tokio::time::interval(self.period);
            ticks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
            loop {
                // Every period, and at once when an observation comes in.
                tokio::select! {
                    _ = ticks.tick() => {}
                    _ = shared.observed.notified() => {}
                }
                if stop.load(Ordering::Relaxed) {
                    estop.trigger();
                    ended_by = "signal";
                    return Ok(());
                }
                if !notifier.is_ready() && ready_rx.try_recv().is_ok() {
                    notifier.ready();
                }
                let t = clock.now();
                // One lock for the cycle: the guard's send is a channel send and never waits.
                let mut control = lock(&shared.control);
                let decision = control.cycle(t);
                if let Err(e) = guard.send(decision.command) {
                    ended_by = "motor error";
                    return Err(Error::Motor(e));
                }
                control.sent(clock.now());
                drop(control);
                decision.trace(t);
                notifier.cycle(t, decision.since_frame);
                if detector.is_finished() {
                    ended_by = if slot.is_closed() {
                        "end of recording"
                    } else {
                        "detector"
                    };
                    return Ok(());
                }
            }
        });
        notifier.stopping();
        stop.store(true, Ordering::Relaxed);
        // Stop the motors first, then collect the threads.
        let motors = guard.shutdown().map_err(Error::Motor);
        let detector_result = match detector.join() {
            Ok(r) => r,
            Err(_) => Err(Error::Panicked("detector")),
        };
        let dropped = slot.dropped();
        let capture_result = capture.stop();
        if ended_by == "end of recording" && capture_failed(&capture_result) {
            ended_by = "camera error";
        }
        let control = lock(&shared.control);
        let summary = Summary::new(control.counts(), control.latencies(), dropped, ended_by);
        Ok(Finished {
            summary,
            result: result.and(detector_result).and(motors),
            capture: capture_result,
        })
    }

    /// The same daemon on the caller's thread in the time of `seams.clock`, for tests: see
    /// [`stepped::Stepper`].
    pub fn stepper(self, seams: Seams) -> stepped::Stepper {
        stepped::Stepper::new(self, seams)
    }
}

/// True when the capture side ended with an error other than being asked to stop.
fn capture_failed(capture: &Result<(), CaptureError>) -> bool {
    matches!(capture, Err(e) if !matches!(e, CaptureError::Stopped))
}

/// State shared by the detector thread and the control task.
struct Shared {
    control: Mutex<ControlLoop>,
    /// Wakes the control task as soon as an observation is in, so that a command follows a
    /// frame without waiting for the next tick.
    observed: tokio::sync::Notify,
}

/// Perception on `frame` in `region` (`None` for a frame whose buffer does not match its
/// size), traced at debug level.
fn look_at(
    perception: &mut Perception,
    frame: &Frame,
    region: Option<follower_control::Region>,
    t: Duration,
) -> Result<Option<Look>, Error> {
    let Ok(view) = GrayView::new(&frame.data, frame.width, frame.height) else {
        return Ok(None);
    };
    let look = perception.look(&view, region)?;
    match &look.seen {
        Some(seen) => tracing::debug!(
            t_ms = t.as_secs_f64() * 1e3,
            distance_m = seen.estimate.distance_m,
            bearing_deg = seen.estimate.bearing_deg,
            method = seen.estimate.method.name(),
            windowed = look.windowed,
            latency_us = look.latency_us,
            "observation"
        ),
        None => tracing::debug!(
            t_ms = t.as_secs_f64() * 1e3,
            latency_us = look.latency_us,
            "no marker"
        ),
    }
    Ok(Some(look))
}

/// The detector thread: newest frame, perception in the tracker's window, observation.
fn detector_thread(
    slot: &LatestFrame,
    mut perception: Perception,
    shared: &Shared,
    clock: &dyn Clock,
    stop: &AtomicBool,
    ready: &mpsc::Sender<()>,
) -> Result<(), Error> {
    let mut frame = Frame::default();
    let mut first = true;
    while !stop.load(Ordering::Relaxed) {
        match slot.wait_take(&mut frame, Duration::from_millis(100)) {
            Take::Frame => {}
            Take::Timeout => continue,
            Take::Closed => break,
        }
        let t = clock.now();
        let region = {
            let mut control = lock(&shared.control);
            control.frame_taken(t);
            control.region(t, frame.width, frame.height)
        };
        if first {
            first = false;
            let _ = ready.send(());
        }
        let Some(look) = look_at(&mut perception, &frame, region, t)? else {
            continue;
        };
        if lock(&shared.control).perceived(t, look.seen.as_ref()) {
            shared.observed.notify_one();
        }
    }
    Ok(())
}

/// Runs `follower run`: the settings of `--config`, SIGINT/SIGTERM on the stop flag, the
/// source and driver of [`open`], [`Daemon::run`] on the system clock, and the summary line
/// on stderr.
pub fn run(args: &RunOptions) -> Result<(), Error> {
    let setup = Settings::from_config(args.config.as_deref())?;
    // Everything that can be refused is checked before a motor is touched.
    let daemon = Daemon::new(&setup)?;
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop)).map_err(|source| Error::Io {
            what: "installing the signal handlers",
            source,
        })?;
    }
    let source = open::source(args, &setup, &stop)?;
    let driver = open::driver(args, &setup)?;
    let finished = daemon.run(Seams {
        source,
        driver,
        clock: Arc::new(SystemClock::new()),
        stop,
    })?;
    if let Ok(text) = serde_json::to_string(&finished.summary) {
        eprintln!("{text}");
    }
    finished.result?;
    // A camera source stopped by the signal (the reconnecting source shares the stop flag) is
    // a clean end, not a capture failure; a recording's read error does not fail a dry run.
    if !args.dry_run && capture_failed(&finished.capture) {
        finished.capture?;
    }
    Ok(())
}
