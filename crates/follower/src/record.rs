//! `follower record --source SRC --out DIR [--count N]`: any frame source to disk, with an
//! index of timestamps, for dry-runs and calibration.
//!
//! SRC is `v4l:/dev/videoN`, `picam` or `frames:DIR` (docs/cli.md). A live source must open at
//! start (a wrong device path fails at once, exit 1); after that it runs through
//! [`Reconnecting`]: a camera that vanishes is reopened with capped exponential
//! backoff (`[capture]` `retry_initial_ms`, `retry_max_ms`), each attempt reported on stderr.
//! Frames go to DIR as `000000.pgm`... with `index.jsonl` (or `.png`, or one `frames.raw`
//! with `--format raw`). Ctrl-C (SIGINT) or SIGTERM stops the loop after the current frame;
//! the index is flushed and the run exits 0. The end prints one JSON object on stdout:
//! `{"source", "out", "format", "frames", "dropped", "duration_s", "fps", "stopped"}`.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context;
use follower_capture::reconnect::{Backoff, ReconnectEvent, Reconnecting};
use follower_capture::record::{RecordFormat, Recorder};
use follower_capture::spec::{self, CaptureSettings, SourceSpec};
use follower_capture::{CaptureError, Frame, FrameSource};
use serde::Serialize;

use crate::cli::{RecordArgs, RecordFormatArg};
use crate::error::CliError;
use crate::output::JsonLines;
use follower_runtime::config::Config;

/// The summary printed at the end.
#[derive(Debug, Serialize)]
struct Summary {
    source: String,
    out: String,
    format: &'static str,
    frames: u64,
    dropped: u64,
    duration_s: f64,
    fps: f64,
    stopped: bool,
}

/// Runs `follower record`.
pub fn run(args: &RecordArgs) -> Result<(), CliError> {
    let config = match &args.config {
        Some(path) => Config::load(path)
            .map_err(|issues| CliError::Usage(issues.iter().map(ToString::to_string).collect()))?,
        None => Config::default(),
    };
    let spec: SourceSpec = args
        .source
        .parse()
        .map_err(|e: CaptureError| CliError::usage(e))?;
    let c = config.capture;
    let settings = CaptureSettings {
        width: c.width,
        height: c.height,
        fps: c.fps,
        picam_program: args.picam_program.clone(),
        picam_stride: c.picam_stride,
        looping: false,
        pacing: None,
    };
    let backoff = Backoff {
        initial: Duration::from_millis(c.retry_initial_ms),
        max: Duration::from_millis(c.retry_max_ms),
        ..Backoff::default()
    };

    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop))
            .context("installing the Ctrl-C handler")?;
    }

    let mut source: Box<dyn FrameSource> = match &spec {
        // A recording does not come back by waiting: open it once.
        SourceSpec::Frames(_) => spec::open(&spec, &settings).map_err(CliError::usage)?,
        _ => {
            let (open_spec, open_settings) = (spec.clone(), settings.clone());
            let live = Reconnecting::new(move || spec::open(&open_spec, &open_settings), backoff)
                .with_stop(Arc::clone(&stop))
                .with_observer(report)
                .open_first()
                .map_err(|e| match e {
                    CaptureError::InvalidSetting { .. } | CaptureError::BadSpec { .. } => {
                        CliError::usage(e)
                    }
                    other => runtime(other),
                })?;
            Box::new(live)
        }
    };

    let format = match args.format {
        RecordFormatArg::Pgm => RecordFormat::Pgm,
        RecordFormatArg::Png => RecordFormat::Png,
        RecordFormatArg::Raw => RecordFormat::Raw,
    };
    let mut recorder = Recorder::create(&args.out, format).map_err(runtime)?;

    let started = Instant::now();
    let mut frame = Frame::default();
    let mut failure = None;
    while !stop.load(Ordering::Relaxed) && args.count.is_none_or(|n| recorder.frames() < n) {
        match source.read_into(&mut frame) {
            Ok(()) => {
                if let Err(e) = recorder.write(&frame) {
                    failure = Some(e);
                    break;
                }
            }
            Err(e) if e.is_end_of_stream() => break,
            Err(CaptureError::Stopped) => break,
            Err(e) if e.is_frame_error() => eprintln!("record: frame dropped: {e}"),
            Err(e) => {
                failure = Some(e);
                break;
            }
        }
    }
    let duration = started.elapsed().as_secs_f64();
    let dropped = source.dropped_frames();
    // Stop the source (kills a child process) before the final flush.
    drop(source);
    let frames = recorder.finish().map_err(runtime)?;
    if let Some(e) = failure {
        return Err(CliError::Runtime(anyhow::anyhow!(
            "recording stopped after {frames} frames: {e}"
        )));
    }
    let summary = Summary {
        source: spec.to_string(),
        out: args.out.display().to_string(),
        format: match format {
            RecordFormat::Pgm => "pgm",
            RecordFormat::Png => "png",
            RecordFormat::Raw => "raw",
        },
        frames,
        dropped,
        duration_s: (duration * 1000.0).round() / 1000.0,
        fps: if duration > 0.0 {
            ((frames as f64 / duration) * 100.0).round() / 100.0
        } else {
            0.0
        },
        stopped: stop.load(Ordering::Relaxed),
    };
    let mut out = JsonLines::stdout();
    out.write(&summary)?;
    out.flush()
}

/// A capture failure as a runtime error. Its message already includes its cause, so the cause
/// is not chained again.
fn runtime(e: CaptureError) -> CliError {
    CliError::Runtime(anyhow::anyhow!("{e}"))
}

/// Reports a reconnection step on stderr (the binary has no log subscriber yet).
fn report(event: &ReconnectEvent<'_>) {
    match event {
        ReconnectEvent::Lost { error } => eprintln!("record: source lost: {error}"),
        ReconnectEvent::AttemptFailed {
            attempt,
            error,
            retry_in,
        } => eprintln!(
            "record: reconnection attempt {attempt} failed: {error}; retrying in {} ms",
            retry_in.as_millis()
        ),
        ReconnectEvent::Reconnected { attempts } => {
            eprintln!("record: reconnected after {attempts} attempts")
        }
        ReconnectEvent::FrameDropped { error } => eprintln!("record: frame dropped: {error}"),
    }
}
