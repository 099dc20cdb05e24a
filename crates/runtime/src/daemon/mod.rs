//! The daemon behind `follower run`: its threads, its control loop, and how its frame source
//! and motor driver are opened from the settings.
//!
//! ```text
//! capture thread ──newest frame──▶ detector thread ──observe──▶ guidance (tracker) ◀─┐
//!  (LatestFrame: latest wins,       (perception in the                               │
//!   reconnects with backoff)         tracker's window)          control task, fixed rate
//!                                                               (tokio interval): track,
//!                                                               control law, mixing ─────▶ MotorGuard
//!                                                                                           (shaping,
//!                                                                                            dead-man)
//! ```
//!
//! - `--dry-run`: the recorded frames of `--frames` (default: the bundled `samples/follow`)
//!   replayed at their recorded pace, and the recording mock as the motor driver; the motor
//!   log goes to `--motor-log` or stdout. The run exits 0 when the recording ends (unless
//!   `--loop`).
//! - Without it: the camera of `--source` (default `v4l:/dev/video0`) and the driver of
//!   `[motors]`.
//!
//! The motors stop on every way out: the end of the recording, SIGINT/SIGTERM (within one
//! control period), a lost target (the control law), a stale command (the guard's dead-man),
//! a panic (the guard's hook) and a driver error. Under systemd (`NOTIFY_SOCKET`), READY is
//! sent after the first frame and WATCHDOG pings only while frames arrive and the control
//! loop runs. Each cycle's observation, state and command are traced at debug level
//! (`-v`); a summary with the frame-to-command latency goes to stderr at the end.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{mpsc, Arc, Mutex, MutexGuard};
use std::thread;
use std::time::{Duration, Instant};

use follower_capture::latest::{CaptureThread, LatestFrame, Take};
use follower_capture::pace::Pacing;
use follower_capture::reconnect::{Backoff, ReconnectEvent, Reconnecting};
use follower_capture::spec::{self, CaptureSettings, SourceSpec};
use follower_capture::{CaptureError, Frame, FrameSource};
use follower_detector::GrayView;
use follower_motor::config::DriverKind;
use follower_motor::mock::MockDriver;
use follower_motor::{MotorDriver, MotorGuard};
use serde::Serialize;

use crate::pipeline::{Guidance, Perception};
use crate::settings::Settings;
use crate::Error;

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
            source: "v4l:/dev/video0".to_owned(),
        }
    }
}

/// Where the bundled dry-run recording is looked for, in order: `$FOLLOWER_SAMPLES`, the
/// installed copy beside the binary (`../share/follower/samples/follow`), then the source
/// tree this binary was built from.
fn bundled_recording() -> Option<PathBuf> {
    let mut candidates = Vec::new();
    if let Some(p) = std::env::var_os("FOLLOWER_SAMPLES") {
        candidates.push(PathBuf::from(p));
    }
    if let Ok(exe) = std::env::current_exe() {
        if let Some(dir) = exe.parent() {
            candidates.push(dir.join("../share/follower/samples/follow"));
        }
    }
    candidates.push(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../samples/follow"));
    candidates.into_iter().find(|p| p.is_dir())
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The frame source of this run.
fn open_source(
    args: &RunOptions,
    setup: &Settings,
    stop: &Arc<AtomicBool>,
) -> Result<Box<dyn FrameSource + Send>, Error> {
    let c = &setup.capture;
    let mut settings = CaptureSettings {
        width: c.width,
        height: c.height,
        fps: c.fps,
        picam_stride: c.picam_stride,
        ..CaptureSettings::default()
    };
    if args.dry_run {
        let dir = match &args.frames {
            Some(d) => d.clone(),
            None => bundled_recording().ok_or_else(|| {
                Error::invalid(
                    "--frames",
                    "no bundled recording found (set FOLLOWER_SAMPLES or pass --frames DIR)",
                )
            })?,
        };
        settings.looping = args.looping;
        settings.pacing = Some(Pacing::Recorded);
        return spec::open_recording(&dir, &settings)
            .map_err(|e| Error::invalid(format!("--frames {}", dir.display()), e.to_string()));
    }
    let spec: SourceSpec = args
        .source
        .parse()
        .map_err(|e: CaptureError| Error::invalid("--source", e.to_string()))?;
    if let SourceSpec::Frames(_) = spec {
        settings.looping = args.looping;
        settings.pacing = Some(Pacing::Recorded);
        return spec::open(&spec, &settings).map_err(Error::Source);
    }
    let backoff = Backoff {
        initial: Duration::from_millis(c.retry_initial_ms),
        max: Duration::from_millis(c.retry_max_ms),
        ..Backoff::default()
    };
    let live = Reconnecting::new(move || spec::open(&spec, &settings), backoff)
        .with_stop(Arc::clone(stop))
        .with_observer(log_camera_event)
        .open_now()
        .map_err(|e| match e {
            CaptureError::InvalidSetting { .. } | CaptureError::BadSpec { .. } => Error::Source(e),
            other => Error::Capture(other),
        })?;
    Ok(Box::new(live))
}

/// Logs what the reconnecting camera source went through.
fn log_camera_event(event: &ReconnectEvent<'_>) {
    match event {
        ReconnectEvent::Lost { error } => tracing::warn!("camera lost: {error}"),
        ReconnectEvent::AttemptFailed {
            attempt,
            error,
            retry_in,
        } => tracing::warn!(
            "camera: reconnection attempt {attempt} failed: {error}; retrying in {} ms",
            retry_in.as_millis()
        ),
        ReconnectEvent::Reconnected { attempts } => {
            tracing::info!("camera reconnected after {attempts} attempts")
        }
        ReconnectEvent::FrameDropped { error } => tracing::debug!("camera frame dropped: {error}"),
    }
}

/// The motor driver of this run: the recording mock in dry-run (or when `[motors] driver`
/// is `mock`), else the board of `[motors]` through its `backend` (gpiocdev or rppal).
fn open_driver(args: &RunOptions, setup: &Settings) -> Result<Box<dyn MotorDriver + Send>, Error> {
    if args.dry_run || setup.motors.driver == DriverKind::Mock {
        let mock = MockDriver::new();
        let mock = match &args.motor_log {
            Some(path) => mock.write_to_file(path).map_err(|e| {
                Error::invalid(format!("--motor-log {}", path.display()), e.to_string())
            })?,
            None => mock.write_to(std::io::stdout()),
        };
        return Ok(Box::new(mock));
    }
    open_board(setup)
}

fn open_board(setup: &Settings) -> Result<Box<dyn MotorDriver + Send>, Error> {
    use follower_motor::config::Backend;
    let m = &setup.motors;
    let layout = match (m.pi_model.layout(), m.backend) {
        (Some(l), _) => l,
        (None, Backend::Rppal) => follower_motor::rppal_backend::detect_layout()?,
        (None, Backend::Gpiocdev) => follower_motor::gpiocdev_backend::detect_layout(),
    };
    let built = setup.motor_setup(layout)?;
    for (key, w) in built.warnings() {
        tracing::warn!("motors: {key}: {w}");
    }
    let plan = built
        .plan
        .ok_or_else(|| Error::invalid("motors", "no pin plan for this driver"))?;
    match m.backend {
        Backend::Rppal => {
            let board = follower_motor::rppal_backend::open(&plan)?;
            for w in &board.warnings {
                tracing::warn!("motors: {w}");
            }
            Ok(Box::new(board.driver))
        }
        Backend::Gpiocdev => {
            use follower_motor::gpiocdev_backend::{self, GpiocdevOptions};
            let options = GpiocdevOptions::new(m.gpiochip.clone(), layout, m.pwm);
            let board = gpiocdev_backend::open(&plan, &options)?;
            for w in &board.warnings {
                tracing::warn!("motors: {w}");
            }
            tracing::info!(
                "motors: {} on {} (gpiocdev)",
                plan.board(),
                options.chip.display()
            );
            Ok(Box::new(board.driver))
        }
    }
}

/// What the run did, printed as one JSON line on stderr at the end.
#[derive(Debug, Default, Serialize)]
struct Summary {
    frames: u64,
    detections: u64,
    dropped_frames: u64,
    commands: u64,
    /// Frame taken by the detector to the first motor command after it, microseconds.
    latency_median_us: Option<f64>,
    latency_p99_us: Option<f64>,
    ended_by: &'static str,
}

/// State shared by the detector thread and the control task.
struct Shared {
    guidance: Mutex<Guidance>,
    /// Instants (µs since start) at which observations were taken in, not yet commanded.
    pending_since_us: AtomicU64,
    frames: AtomicU64,
    detections: AtomicU64,
    last_frame_us: AtomicU64,
    /// Wakes the control task as soon as an observation is in, so that a command follows a
    /// frame without waiting for the next tick.
    observed: tokio::sync::Notify,
}

const NONE_PENDING: u64 = u64::MAX;

/// The detector thread: newest frame, perception in the tracker's window, observation.
fn detector_thread(
    slot: Arc<LatestFrame>,
    mut perception: Perception,
    shared: Arc<Shared>,
    start: Instant,
    stop: Arc<AtomicBool>,
    ready: mpsc::Sender<()>,
) -> Result<(), Error> {
    let mut frame = Frame::default();
    let mut first = true;
    while !stop.load(Ordering::Relaxed) {
        match slot.wait_take(&mut frame, Duration::from_millis(100)) {
            Take::Frame => {}
            Take::Timeout => continue,
            Take::Closed => break,
        }
        let t = start.elapsed();
        let t_us = t.as_micros() as u64;
        shared.frames.fetch_add(1, Ordering::Relaxed);
        shared.last_frame_us.store(t_us, Ordering::Relaxed);
        if first {
            first = false;
            let _ = ready.send(());
        }
        let Ok(view) = GrayView::new(&frame.data, frame.width, frame.height) else {
            continue;
        };
        let region = lock(&shared.guidance)
            .tracker_mut()
            .region(t, frame.width, frame.height);
        let look = perception.look(&view, region)?;
        if let Some(seen) = &look.seen {
            shared.detections.fetch_add(1, Ordering::Relaxed);
            lock(&shared.guidance).observe(seen, t);
            let _ = shared.pending_since_us.compare_exchange(
                NONE_PENDING,
                t_us,
                Ordering::Relaxed,
                Ordering::Relaxed,
            );
            shared.observed.notify_one();
            tracing::debug!(
                t_ms = t.as_secs_f64() * 1e3,
                distance_m = seen.estimate.distance_m,
                bearing_deg = seen.estimate.bearing_deg,
                method = seen.estimate.method.name(),
                windowed = look.windowed,
                latency_us = look.latency_us,
                "observation"
            );
        } else {
            tracing::debug!(
                t_ms = t.as_secs_f64() * 1e3,
                latency_us = look.latency_us,
                "no marker"
            );
        }
    }
    Ok(())
}

/// systemd's notification socket, when running under it.
struct Notifier {
    enabled: bool,
    watchdog: Option<Duration>,
}

impl Notifier {
    fn from_env() -> Self {
        let enabled = std::env::var_os("NOTIFY_SOCKET").is_some();
        let watchdog = if enabled {
            sd_notify::watchdog_enabled()
        } else {
            None
        };
        Self { enabled, watchdog }
    }

    fn send(&self, state: &[sd_notify::NotifyState<'_>]) {
        if self.enabled {
            if let Err(e) = sd_notify::notify(state) {
                tracing::warn!("systemd notify: {e}");
            }
        }
    }
}

/// Runs `follower run`.
pub fn run(args: &RunOptions) -> Result<(), Error> {
    let setup = Settings::from_config(args.config.as_deref())?;
    let control_hz = setup.control_rate_hz;
    // No frame for this long (the camera is gone) stops the motors whatever the control law
    // says: a search turn without a camera cannot find anything.
    let frame_timeout = Duration::from_secs_f64(setup.tracking.lost_timeout_s);
    // Everything that can be refused is checked before a motor is touched.
    let perception = Perception::new(&setup)?;
    let guidance = Guidance::new(&setup)?;
    let guard_config = setup
        .motor_setup(follower_motor::plan::PwmLayout::Bcm283x)?
        .guard;

    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop)).map_err(|source| Error::Io {
            what: "installing the signal handlers",
            source,
        })?;
    }
    let source = open_source(args, &setup, &stop)?;
    let driver = open_driver(args, &setup)?;
    let guard = MotorGuard::spawn(driver, guard_config)?;
    // A signal that arrives while the loop is busy still stops the motors at once.
    let estop = guard.emergency_stop();
    let signal_stop = Arc::clone(&stop);

    let capture = CaptureThread::spawn(source);
    let slot = Arc::clone(capture.slot());
    let start = Instant::now();
    let shared = Arc::new(Shared {
        guidance: Mutex::new(guidance),
        pending_since_us: AtomicU64::new(NONE_PENDING),
        frames: AtomicU64::new(0),
        detections: AtomicU64::new(0),
        last_frame_us: AtomicU64::new(0),
        observed: tokio::sync::Notify::new(),
    });
    let (ready_tx, ready_rx) = mpsc::channel();
    let detector = {
        let (slot, shared, stop) = (Arc::clone(&slot), Arc::clone(&shared), Arc::clone(&stop));
        thread::Builder::new()
            .name("detector".into())
            .spawn(move || detector_thread(slot, perception, shared, start, stop, ready_tx))
            .map_err(|source| Error::Io {
                what: "starting the detector thread",
                source,
            })?
    };

    let notifier = Notifier::from_env();
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_time()
        .build()
        .map_err(|source| Error::Io {
            what: "starting the control loop's runtime",
            source,
        })?;
    let mut summary = Summary::default();
    let mut latencies: Vec<f64> = Vec::with_capacity(1 << 16);
    let result: Result<(), Error> = rt.block_on(async {
        let period = Duration::from_secs_f64(1.0 / control_hz);
        let mut ticks = tokio::time::interval(period);
        ticks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let mut ready_sent = false;
        let mut last_ping = Instant::now();
        loop {
            // Every period, and at once when an observation comes in.
            tokio::select! {
                _ = ticks.tick() => {}
                _ = shared.observed.notified() => {}
            }
            if signal_stop.load(Ordering::Relaxed) {
                estop.trigger();
                summary.ended_by = "signal";
                return Ok(());
            }
            if !ready_sent && ready_rx.try_recv().is_ok() {
                notifier.send(&[sd_notify::NotifyState::Ready]);
                ready_sent = true;
            }
            let t = start.elapsed();
            let cycle = lock(&shared.guidance).cycle(t);
            let since_frame = t.saturating_sub(Duration::from_micros(
                shared.last_frame_us.load(Ordering::Relaxed),
            ));
            let command = if since_frame > frame_timeout {
                follower_motor::DifferentialCommand::STOP
            } else {
                cycle.command
            };
            if let Err(e) = guard.send(command) {
                summary.ended_by = "motor error";
                return Err(Error::Motor(e));
            }
            summary.commands += 1;
            let pending = shared
                .pending_since_us
                .swap(NONE_PENDING, Ordering::Relaxed);
            if pending != NONE_PENDING && latencies.len() < latencies.capacity() {
                latencies.push(start.elapsed().as_micros() as f64 - pending as f64);
            }
            tracing::debug!(
                t_ms = t.as_secs_f64() * 1e3,
                tracked = cycle.track.is_some(),
                distance_m = cycle.track.map(|e| e.distance_m),
                bearing_deg = cycle.track.map(|e| e.bearing_deg),
                coasting = cycle.track.map(|e| e.coasting),
                mode = cycle.control.mode.name(),
                linear_m_s = cycle.control.linear_m_s,
                angular_rad_s = cycle.control.angular_rad_s,
                camera_stale = since_frame > frame_timeout,
                left = command.left(),
                right = command.right(),
                "cycle"
            );
            if let Some(wd) = notifier.watchdog {
                if ready_sent && since_frame < wd && last_ping.elapsed() >= wd / 2 {
                    notifier.send(&[sd_notify::NotifyState::Watchdog]);
                    last_ping = Instant::now();
                }
            }
            if detector.is_finished() {
                summary.ended_by = if slot.is_closed() {
                    "end of recording"
                } else {
                    "detector"
                };
                return Ok(());
            }
        }
    });
    notifier.send(&[sd_notify::NotifyState::Stopping]);
    stop.store(true, Ordering::Relaxed);
    // Stop the motors first, then collect the threads.
    let motors = guard.shutdown();
    let detector_result = match detector.join() {
        Ok(r) => r,
        Err(_) => Err(Error::Panicked("detector")),
    };
    summary.dropped_frames = slot.dropped();
    let capture_result = capture.stop();
    summary.frames = shared.frames.load(Ordering::Relaxed);
    summary.detections = shared.detections.load(Ordering::Relaxed);
    latencies.sort_by(f64::total_cmp);
    if !latencies.is_empty() {
        let at = |q: f64| latencies[((latencies.len() as f64 - 1.0) * q).round() as usize];
        summary.latency_median_us = Some(at(0.5).round());
        summary.latency_p99_us = Some(at(0.99).round());
    }
    if let Ok(text) = serde_json::to_string(&summary) {
        eprintln!("{text}");
    }
    result?;
    detector_result?;
    motors?;
    // A camera source stopped by the signal (the reconnecting source shares the stop flag) is
    // a clean end, not a capture failure.
    if !args.dry_run && !matches!(capture_result, Err(CaptureError::Stopped)) {
        capture_result?;
    }
    Ok(())
}
