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
//! SIGTERM / SIGHUP, within one control period), a lost target (the control law), a camera
//! stall (no frame for three frame periods: [`control::StallRule`]), a stale command (the
//! guard's dead-man), a panic (the guard's hook) and a driver error. SIGUSR1 prints a
//! [`Report`] line and the run goes on (docs/faults.md). Each cycle's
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
use crate::live::{Faults, FrameRate, Live, Overlay, Shot, Telemetry};
use crate::pipeline::{Guidance, Look, Perception};
use crate::settings::Settings;
use crate::Error;
use control::{ControlLoop, Counts, Latencies, StallRule};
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
    /// Frames that came unreadable (truncated, of the wrong size, undecodable), whether the
    /// source skipped them itself (a reconnecting camera) or returned them (then they are in
    /// `dropped_frames` too), and frames of another size than the run's first.
    pub frame_errors: u64,
    /// Times the camera stalled (no frame for three frame periods) and the motors stopped.
    pub camera_stalls: u64,
    /// Control cycles that came more than three control periods after the previous one.
    pub late_cycles: u64,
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
        (dropped_frames, frame_errors): (u64, u64),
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
            frame_errors: frame_errors + counts.malformed,
            camera_stalls: counts.camera_stalls,
            late_cycles: counts.late_cycles,
            latency_median_us: l.map(|l| l.median_us.round()),
            latency_p99_us: l.map(|l| l.p99_us.round()),
            latency_p999_us: l.map(|l| l.p999_us.round()),
            latency_max_us: l.map(|l| l.max_us.round()),
            ended_by,
        }
    }
}

/// The periodic report of a running daemon, one JSON line on stderr for each SIGUSR1
/// (`follower run`; [`Daemon::with_reports`]): the run's [`Summary`] so far (`ended_by`
/// empty) and the latency of the interval since the previous report.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Report {
    /// Always `"report"`: tells this line from the final summary.
    pub kind: &'static str,
    /// The daemon's time of the report (since its clock's origin), seconds.
    pub t_s: f64,
    /// The run so far.
    #[serde(flatten)]
    pub summary: Summary,
    /// Seconds since the previous report (or the start).
    pub interval_s: f64,
    /// Latency samples in the interval.
    pub interval_latency_count: u64,
    /// The interval's median latency, microseconds.
    pub interval_latency_median_us: Option<f64>,
    /// The interval's 99th percentile latency (nearest rank), microseconds.
    pub interval_latency_p99_us: Option<f64>,
    /// The interval's largest latency, microseconds.
    pub interval_latency_max_us: Option<f64>,
}

impl Report {
    /// The report at `t` of `control` (whose interval it ends) with `dropped_frames`.
    fn take(t: Duration, control: &mut ControlLoop, dropped: (u64, u64)) -> Self {
        let summary = Summary::new(control.counts(), control.latencies(), dropped, "");
        let interval = control.take_interval(t);
        let l = interval.latency;
        Self {
            kind: "report",
            t_s: follower_core::stats::round(t.as_secs_f64(), 3).unwrap_or(0.0),
            summary,
            interval_s: follower_core::stats::round(interval.length.as_secs_f64(), 3)
                .unwrap_or(0.0),
            interval_latency_count: l.map_or(0, |l| l.count),
            interval_latency_median_us: l.map(|l| l.median_us.round()),
            interval_latency_p99_us: l.map(|l| l.p99_us.round()),
            interval_latency_max_us: l.map(|l| l.max_us.round()),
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
    stall: StallRule,
    /// Set (by SIGUSR1 in `follower run`) to have the control loop print a [`Report`].
    reports: Option<Arc<AtomicBool>>,
    follow_distance_m: f64,
    min_distance_m: f64,
    live: Option<Arc<Live>>,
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
            // No frame for three frame periods (the camera has stalled or is gone) stops the
            // motors whatever the control law says: a search turn or a coast on predictions
            // without a camera cannot find anything.
            stall: StallRule::new(
                settings.capture.fps,
                settings.control_rate_hz,
                Duration::from_secs_f64(settings.tracking.lost_timeout_s),
            ),
            reports: None,
            follow_distance_m: settings.control.follow_distance_m,
            min_distance_m: settings.control.min_distance_m,
            live: None,
        })
    }

    /// Prints a [`Report`] line on stderr at the first control cycle after `flag` is set,
    /// and clears it ([`Daemon::run`] only).
    pub fn with_reports(mut self, flag: Arc<AtomicBool>) -> Self {
        self.reports = Some(flag);
        self
    }

    /// The daemon publishing into `live` for the live view (telemetry every cycle, camera
    /// frames while someone watches), and holding the motors while `live` asks for a STOP.
    pub fn with_live(mut self, live: Arc<Live>) -> Self {
        self.live = Some(live);
        self
    }

    /// The control period (`1 / control.rate_hz`).
    pub fn period(&self) -> Duration {
        self.period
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
            control: Mutex::new(ControlLoop::new(self.guidance, self.stall, clock.now())),
            observed: tokio::sync::Notify::new(),
        });
        let (ready_tx, ready_rx) = mpsc::channel();
        let live = self.live.clone();
        let detector = {
            let (slot, shared, clock, stop, live) = (
                Arc::clone(&slot),
                Arc::clone(&shared),
                Arc::clone(&clock),
                Arc::clone(&stop),
                live.clone(),
            );
            let perception = self.perception;
            thread::Builder::new()
                .name("detector".into())
                .spawn(move || {
                    let link = Link {
                        shared: &shared,
                        clock: &*clock,
                        stop: &stop,
                        ready: &ready_tx,
                        live: live.as_deref(),
                    };
                    detector_thread(&slot, perception, &link)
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
        let reports = self.reports;
        let start = clock.now();
        let mut view = LiveState {
            distances: (self.follow_distance_m, self.min_distance_m),
            ..LiveState::default()
        };
        let result: Result<(), Error> = rt.block_on(async {
            let mut ticks = tokio::time::interval(self.period);
            ticks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
            loop {
                // Every period, at once when an observation comes in, and at once on the
                // live view's STOP or RESUME.
                let operator = async {
                    match &live {
                        Some(live) => live.changed().await,
                        None => std::future::pending().await,
                    }
                };
                tokio::select! {
                    _ = ticks.tick() => {}
                    _ = shared.observed.notified() => {}
                    _ = operator => {}
                }
                if stop.load(Ordering::Relaxed) {
                    estop.trigger();
                    ended_by = "signal";
                    return Ok(());
                }
                if !notifier.is_ready() && ready_rx.try_recv().is_ok() {
                    notifier.ready();
                }
                // The operator's STOP holds the motors through the guard's thread (at once,
                // bypassing the ramp) until RESUME; the loop keeps tracking meanwhile.
                if let Some(live) = &live {
                    let wanted = live.stop_requested();
                    if wanted != view.held {
                        if let Err(e) = guard.hold(wanted) {
                            ended_by = "motor error";
                            return Err(Error::Motor(e));
                        }
                        view.held = wanted;
                        tracing::info!(
                            stopped = wanted,
                            "live view: {}",
                            if wanted { "STOP" } else { "RESUME" }
                        );
                    }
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
                if reports
                    .as_ref()
                    .is_some_and(|f| f.swap(false, Ordering::Relaxed))
                {
                    let dropped = (slot.dropped(), slot.frame_errors());
                    let report = Report::take(t, &mut control, dropped);
                    if let Ok(text) = serde_json::to_string(&report) {
                        eprintln!("{text}");
                    }
                }
                let snapshot = live.as_ref().map(|live| {
                    view.telemetry(
                        live,
                        &control,
                        &decision,
                        guard.status().applied,
                        t.saturating_sub(start),
                        slot.dropped(),
                    )
                });
                drop(control);
                if let (Some(live), Some(snapshot)) = (&live, snapshot) {
                    live.publish(snapshot);
                }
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
        // The detector failed (or panicked) even if the recording had ended meanwhile.
        if detector_result.is_err() {
            ended_by = "detector";
        }
        let dropped = (slot.dropped(), slot.frame_errors());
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

/// What the detector thread shares with the rest of the daemon.
struct Link<'a> {
    shared: &'a Shared,
    clock: &'a dyn Clock,
    stop: &'a AtomicBool,
    ready: &'a mpsc::Sender<()>,
    live: Option<&'a Live>,
}

/// The detector thread: newest frame, perception in the tracker's window, observation; for
/// the live view, the frame's overlay, and the frame itself while someone watches.
fn detector_thread(
    slot: &LatestFrame,
    mut perception: Perception,
    link: &Link<'_>,
) -> Result<(), Error> {
    let mut frame = Frame::default();
    let mut first = true;
    while !link.stop.load(Ordering::Relaxed) {
        match slot.wait_take(&mut frame, Duration::from_millis(100)) {
            Take::Frame => {}
            Take::Timeout => continue,
            Take::Closed => break,
        }
        let t = link.clock.now();
        let (region, prediction) = {
            let mut control = lock(&link.shared.control);
            if !control.accept_frame(frame.width, frame.height, frame.data.len()) {
                continue;
            }
            control.frame_taken(t);
            let prediction = link.live.and_then(|_| control.prediction(t));
            (control.region(t, frame.width, frame.height), prediction)
        };
        if first {
            first = false;
            let _ = link.ready.send(());
        }
        let Some(look) = look_at(&mut perception, &frame, region, t)? else {
            continue;
        };
        if lock(&link.shared.control).perceived(t, look.seen.as_ref()) {
            link.shared.observed.notify_one();
        }
        if let Some(live) = link.live {
            let overlay = Overlay::new(
                frame.seq,
                (frame.width, frame.height),
                &look,
                region,
                prediction,
            );
            if live.wants_frame(t) {
                live.publish_frame(Shot {
                    data: frame.data.clone(),
                    jpeg: frame.jpeg.clone(),
                    overlay: overlay.clone(),
                });
            }
            live.set_overlay(overlay);
        }
    }
    Ok(())
}

/// What the control loop keeps for the live view between cycles.
#[derive(Default)]
struct LiveState {
    /// The guard holds the motors for the operator's STOP.
    held: bool,
    rate: FrameRate,
    /// The control law's follow and minimum distances.
    distances: (f64, f64),
}

impl LiveState {
    /// The snapshot of the cycle `decision` at `t_s` since the start.
    fn telemetry(
        &mut self,
        live: &Live,
        control: &ControlLoop,
        decision: &control::Decision,
        applied: follower_motor::DifferentialCommand,
        t: Duration,
        dropped_frames: u64,
    ) -> Telemetry {
        let (follow_distance_m, min_distance_m) = self.distances;
        let counts = control.counts();
        let overlay = live.overlay();
        let track = decision.cycle.track;
        Telemetry {
            t_s: t.as_secs_f64(),
            found: track.is_some(),
            distance_m: track.map(|e| e.distance_m),
            bearing_deg: track.map(|e| e.bearing_deg),
            detected: overlay.center_px.is_some(),
            tracked: decision.cycle.state.name(),
            mode: decision.cycle.control.mode.name(),
            left: applied.left(),
            right: applied.right(),
            stopped: self.held,
            fps: self.rate.update(t, counts.frames),
            latency_us: control.latencies().last(),
            follow_distance_m,
            min_distance_m,
            faults: Faults {
                dropped_frames,
                rejected_detections: counts.rejected,
                stale_camera: counts.camera_stalls,
            },
            viewers: live.viewers(),
            overlay,
        }
    }
}

/// The first half of `follower run`: the settings of `--config` and the [`Daemon`] built
/// from them, everything that can be refused refused before a motor is touched. The caller
/// may attach a live view ([`Daemon::with_live`]) before [`execute`].
pub fn prepare(args: &RunOptions) -> Result<(Settings, Daemon), Error> {
    let setup = Settings::from_config(args.config.as_deref())?;
    let daemon = Daemon::new(&setup)?;
    Ok((setup, daemon))
}

/// The second half of `follower run`: SIGINT/SIGTERM/SIGHUP on the stop flag, SIGUSR1 on the
/// report flag ([`Report`]), the source and driver of [`open`], [`Daemon::run`] on the system
/// clock, and the summary line on stderr.
pub fn execute(args: &RunOptions, setup: &Settings, daemon: Daemon) -> Result<(), Error> {
    let stop = Arc::new(AtomicBool::new(false));
    let reports = Arc::new(AtomicBool::new(false));
    // SIGHUP stops like SIGTERM (there is nothing to reload in place: a new configuration
    // is a restart, which systemd's `reload` of the unit does not pretend otherwise); left
    // at its default, SIGHUP would kill the process without the final stop.
    let signals = [
        (signal_hook::consts::SIGINT, &stop),
        (signal_hook::consts::SIGTERM, &stop),
        (signal_hook::consts::SIGHUP, &stop),
        (signal_hook::consts::SIGUSR1, &reports),
    ];
    for (signal, flag) in signals {
        signal_hook::flag::register(signal, Arc::clone(flag)).map_err(|source| Error::Io {
            what: "installing the signal handlers",
            source,
        })?;
    }
    let daemon = daemon.with_reports(reports);
    let source = open::source(args, setup, &stop)?;
    let driver = open::driver(args, setup)?;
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

/// Runs `follower run` without a live view: [`prepare`], then [`execute`].
pub fn run(args: &RunOptions) -> Result<(), Error> {
    let (setup, daemon) = prepare(args)?;
    execute(args, &setup, daemon)
}
