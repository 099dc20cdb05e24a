//! `follower bench`: decode every frame into memory first (as the thesis did), then time,
//! single-threaded, and print one JSON object.
//!
//! Two modes. `"full"` (the default) times the detector alone on each whole frame. `"tracked"`
//! (`--track`) takes the inputs as one sequence and times each frame's work as the daemon's
//! detector thread does it (`follower_runtime::pipeline`): the tracker's search window around
//! its prediction (the full frame while the track is young or lost, and every
//! `tracking.full_frame_every` frames), the detector there (and on the whole frame when the
//! window misses), the pose, and the tracker's update. Frame times come from the folders'
//! `index.jsonl` where they have one, else from `--fps` (30 by default). Every timed pass
//! replays the sequence from its start with a fresh tracker.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use follower_capture::files::load_gray;
use follower_capture::Frame;
use follower_core::stats::summarize;
use follower_detector::{Detector, GrayView};
use follower_runtime::pipeline::{perceive, Guidance, Perception};
use follower_runtime::Settings;
use serde::Serialize;

use crate::cli::BenchArgs;
use crate::error::CliError;
use crate::inputs::{expand, FrameTimes, Input};
use crate::output::{round, JsonLines};

/// Default timed duration: passes are added until this much wall time has gone by.
pub const TARGET_TIME: Duration = Duration::from_secs(2);
/// Least number of timed passes by default.
pub const MIN_PASSES: u64 = 3;
/// Most passes run by default.
pub const MAX_PASSES: u64 = 10_000;
/// Most timed detector calls (frames x passes) run by default, to bound memory.
pub const MAX_SAMPLES: u64 = 5_000_000;

/// The JSON object `bench` prints.
#[derive(Debug, Serialize)]
pub struct BenchReport {
    /// What was timed: `"full"` (the detector on whole frames) or `"tracked"` (the daemon's
    /// per-frame work over the inputs as one sequence).
    pub mode: &'static str,
    /// Frames decoded and timed.
    pub frames: usize,
    /// Timed passes over all frames.
    pub iterations: u64,
    /// Timed frames (frames x iterations).
    pub samples: usize,
    /// Median time of one frame, microseconds.
    pub median_us: Option<f64>,
    /// 99th percentile (nearest rank), microseconds.
    pub p99_us: Option<f64>,
    /// Mean, microseconds.
    pub mean_us: Option<f64>,
    /// Fastest frame, microseconds.
    pub min_us: Option<f64>,
    /// Slowest frame, microseconds.
    pub max_us: Option<f64>,
    /// Frames per second at the median time: 1e6 / median_us.
    pub fps: Option<f64>,
    /// Frames in which the marker was found, in the last pass.
    pub detected: usize,
    /// Tracked: frames of the last pass for which the tracker gave a search window.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub window_searches: Option<usize>,
    /// Tracked: frames of the last pass in which the marker was found inside the window
    /// alone (no full-frame search).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub windowed: Option<usize>,
    /// Total time of the timed passes, seconds.
    pub total_s: Option<f64>,
}

/// What one pass over the frames found.
#[derive(Clone, Copy, Debug, Default)]
struct PassCounts {
    detected: usize,
    window_searches: usize,
    windowed: usize,
}

/// One pass of the detector over all frames, each timed into `samples` when given.
fn full_pass(
    detector: &mut Detector,
    views: &[GrayView<'_>],
    mut samples: Option<&mut Vec<f64>>,
) -> PassCounts {
    let mut counts = PassCounts::default();
    for view in views {
        let start = Instant::now();
        let det = detector.detect(view);
        if let Some(samples) = samples.as_deref_mut() {
            samples.push(start.elapsed().as_secs_f64() * 1e6);
        }
        counts.detected += usize::from(det.is_some());
    }
    counts
}

/// One pass over the sequence as the daemon's detector thread runs it, with a fresh tracker
/// (so every pass sees the same sequence): per frame, the tracker's window at the frame's
/// time, perception there (or on the whole frame), the observation. Perception keeps its
/// buffers across passes, warm as in the daemon. Each frame's work is timed into `samples`
/// when given.
fn tracked_pass(
    perception: &mut Perception,
    setup: &Settings,
    views: &[GrayView<'_>],
    times: &[Duration],
    mut samples: Option<&mut Vec<f64>>,
) -> Result<PassCounts, CliError> {
    let mut guidance = Guidance::new(setup)?;
    let mut counts = PassCounts::default();
    for (view, t) in views.iter().zip(times) {
        let start = Instant::now();
        let (look, window) = perceive(perception, &mut guidance, view, *t)?;
        let windowed_search = window.is_some();
        if let Some(samples) = samples.as_deref_mut() {
            samples.push(start.elapsed().as_secs_f64() * 1e6);
        }
        counts.detected += usize::from(look.seen.is_some());
        counts.window_searches += usize::from(windowed_search);
        counts.windowed += usize::from(look.windowed);
    }
    Ok(counts)
}

/// What is timed: the detector alone, or the daemon's tracked path.
enum Work<'a> {
    Full(Box<Detector>),
    Tracked {
        perception: Box<Perception>,
        setup: &'a Settings,
        times: Vec<Duration>,
    },
}

impl Work<'_> {
    fn pass(
        &mut self,
        views: &[GrayView<'_>],
        samples: Option<&mut Vec<f64>>,
    ) -> Result<PassCounts, CliError> {
        match self {
            Work::Full(detector) => Ok(full_pass(detector, views, samples)),
            Work::Tracked {
                perception,
                setup,
                times,
            } => tracked_pass(perception, setup, views, times, samples),
        }
    }
}

/// Runs `follower bench`.
pub fn run(args: &BenchArgs) -> Result<(), CliError> {
    let setup = args.detector.settings()?;
    let fps = args.fps.unwrap_or(f64::from(crate::inputs::DEFAULT_FPS));
    if !(fps.is_finite() && fps > 0.0) {
        return Err(CliError::usage(format!(
            "--fps: must be a positive number, got {fps}"
        )));
    }
    let inputs = expand(&args.paths)?;

    // Each decoded frame with its input position and path (for its time when tracked).
    let mut frames: Vec<(usize, PathBuf, Frame)> = Vec::with_capacity(inputs.len());
    for (i, input) in inputs.iter().enumerate() {
        match input {
            Input::File(path) => match load_gray(path) {
                Ok(f) => frames.push((i, path.clone(), f)),
                Err(e) => eprintln!("warning: skipped: {e}"),
            },
            Input::Unlisted { error, .. } => eprintln!("warning: skipped: {error}"),
        }
    }
    let mut views = Vec::with_capacity(frames.len());
    let mut kept = Vec::with_capacity(frames.len());
    for (i, path, f) in &frames {
        match GrayView::new(&f.data, f.width, f.height) {
            Ok(v) => {
                views.push(v);
                kept.push((*i, path));
            }
            Err(e) => eprintln!("warning: skipped a frame: {e}"),
        }
    }
    if views.is_empty() {
        return Err(CliError::usage("no frame could be decoded"));
    }
    eprintln!("bench: {} frames decoded into memory", views.len());

    let mut work = if args.detector.track {
        let mut clock = FrameTimes::new(Duration::from_secs_f64(1.0 / fps));
        let recorded = kept
            .iter()
            .filter(|(_, path)| clock.recorded(path).is_some())
            .count();
        let times: Vec<Duration> = kept.iter().map(|(i, path)| clock.time(path, *i)).collect();
        eprintln!(
            "bench: tracked: {recorded} of {} frame times from index.jsonl, the others at {fps} fps",
            times.len()
        );
        Work::Tracked {
            perception: Box::new(Perception::new(&setup)?),
            setup: &setup,
            times,
        }
    } else {
        Work::Full(Box::new(setup.detector()?))
    };

    // A warm-up pass (not in the report) grows the detector's buffers.
    let start = Instant::now();
    work.pass(&views, None)?;
    let warm = start.elapsed();
    let cap = MAX_PASSES
        .min((MAX_SAMPLES / views.len() as u64).max(1))
        .max(MIN_PASSES);
    match args.iterations {
        Some(n) => eprintln!(
            "bench: warm-up pass {:.1} ms; timing {n} passes",
            warm.as_secs_f64() * 1e3
        ),
        None => eprintln!(
            "bench: warm-up pass {:.1} ms; timing passes for {} s (at least {MIN_PASSES}, at most {cap})",
            warm.as_secs_f64() * 1e3,
            TARGET_TIME.as_secs()
        ),
    }

    let mut samples = Vec::new();
    let mut counts = PassCounts::default();
    let mut iterations = 0u64;
    let started = Instant::now();
    loop {
        let more = match args.iterations {
            Some(n) => iterations < u64::from(n),
            None => {
                iterations < MIN_PASSES || (started.elapsed() < TARGET_TIME && iterations < cap)
            }
        };
        if !more {
            break;
        }
        counts = work.pass(&views, Some(&mut samples))?;
        iterations += 1;
    }
    let total_us: f64 = samples.iter().sum();
    let stats = summarize(&mut samples);
    let tracked = matches!(work, Work::Tracked { .. });
    let report = BenchReport {
        mode: if tracked { "tracked" } else { "full" },
        frames: views.len(),
        iterations,
        samples: samples.len(),
        median_us: stats.and_then(|s| round(s.median, 2)),
        p99_us: stats.and_then(|s| round(s.p99, 2)),
        mean_us: stats.and_then(|s| round(s.mean, 2)),
        min_us: stats.and_then(|s| round(s.min, 2)),
        max_us: stats.and_then(|s| round(s.max, 2)),
        fps: stats.and_then(|s| round(1e6 / s.median, 2)),
        detected: counts.detected,
        window_searches: tracked.then_some(counts.window_searches),
        windowed: tracked.then_some(counts.windowed),
        total_s: round(total_us / 1e6, 4),
    };
    let mut out = JsonLines::stdout();
    out.write(&report)?;
    out.flush()
}
