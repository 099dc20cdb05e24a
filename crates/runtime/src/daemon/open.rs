//! Opening a run's frame source and motor driver from the settings and the command line's
//! [`RunOptions`]: the dry-run recording and the recording mock, a `frames:DIR` recording,
//! a reconnecting live camera, and the `[motors]` board through rppal or gpiocdev.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

use follower_capture::pace::Pacing;
use follower_capture::reconnect::{Backoff, ReconnectEvent, Reconnecting};
use follower_capture::spec::{self, CaptureSettings, SourceSpec};
use follower_capture::{CaptureError, FrameSource};
use follower_motor::config::DriverKind;
use follower_motor::mock::MockDriver;
use follower_motor::MotorDriver;

use super::RunOptions;
use crate::settings::Settings;
use crate::Error;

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

/// The frame source of a run: in dry-run the recording of `--frames` (or the bundled one)
/// at its recorded pace; else the camera of `--source`, a `frames:DIR` recording at its
/// recorded pace, or a live camera that reconnects with `[capture]`'s backoff and gives up
/// waiting when `stop` is set.
pub fn source(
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

/// The motor driver of a run: the recording mock in dry-run (or when `[motors] driver`
/// is `mock`), else the board of `[motors]` through its `backend` (gpiocdev or rppal).
pub fn driver(args: &RunOptions, setup: &Settings) -> Result<Box<dyn MotorDriver + Send>, Error> {
    if args.dry_run || setup.motors.driver == DriverKind::Mock {
        // Nothing reads the records back: only the log's lines, so a looping dry run keeps
        // constant memory.
        let mock = MockDriver::new().sink_only();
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

/// The board of `[motors]` through its backend.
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
