//! `follower bench`: decode every frame into memory first (as the thesis did), then time the
//! detector alone, single-threaded, and print one JSON object.

use std::time::{Duration, Instant};

use follower_capture::files::load_gray;
use follower_capture::Frame;
use follower_detector::{Detector, GrayView};
use serde::Serialize;

use crate::cli::BenchArgs;
use crate::error::CliError;
use crate::inputs::{expand, Input};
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
    /// Frames decoded and timed.
    pub frames: usize,
    /// Timed passes over all frames.
    pub iterations: u64,
    /// Timed detector calls (frames x iterations).
    pub samples: usize,
    /// Median time of one detector call, microseconds.
    pub median_us: Option<f64>,
    /// 99th percentile (nearest rank), microseconds.
    pub p99_us: Option<f64>,
    /// Mean, microseconds.
    pub mean_us: Option<f64>,
    /// Fastest call, microseconds.
    pub min_us: Option<f64>,
    /// Slowest call, microseconds.
    pub max_us: Option<f64>,
    /// Frames per second at the median time: 1e6 / median_us.
    pub fps: Option<f64>,
    /// Frames in which the marker was found, in the last pass.
    pub detected: usize,
    /// Total detector time of the timed passes, seconds.
    pub total_s: Option<f64>,
}

/// Summary statistics of per-call times in microseconds (sorted in place).
pub fn summarize(samples: &mut [f64]) -> Option<(f64, f64, f64, f64, f64)> {
    if samples.is_empty() {
        return None;
    }
    samples.sort_by(f64::total_cmp);
    let n = samples.len();
    let median = if n % 2 == 1 {
        samples[n / 2]
    } else {
        (samples[n / 2 - 1] + samples[n / 2]) / 2.0
    };
    let p99 = samples[((0.99 * n as f64).ceil() as usize).clamp(1, n) - 1];
    let mean = samples.iter().sum::<f64>() / n as f64;
    Some((median, p99, mean, samples[0], samples[n - 1]))
}

/// One pass over all frames; returns the frames with a detection.
fn pass(detector: &mut Detector, views: &[GrayView<'_>], samples: Option<&mut Vec<f64>>) -> usize {
    let mut found = 0;
    match samples {
        Some(samples) => {
            for view in views {
                let start = Instant::now();
                let det = detector.detect(view);
                samples.push(start.elapsed().as_secs_f64() * 1e6);
                found += usize::from(det.is_some());
            }
        }
        None => {
            for view in views {
                found += usize::from(detector.detect(view).is_some());
            }
        }
    }
    found
}

/// Runs `follower bench`.
pub fn run(args: &BenchArgs) -> Result<(), CliError> {
    let setup = args.detector.settings()?;
    let mut detector = setup.detector()?;
    let inputs = expand(&args.paths)?;

    let mut frames: Vec<Frame> = Vec::with_capacity(inputs.len());
    for input in &inputs {
        match input {
            Input::File(path) => match load_gray(path) {
                Ok(f) => frames.push(f),
                Err(e) => eprintln!("warning: skipped: {e}"),
            },
            Input::Unlisted { error, .. } => eprintln!("warning: skipped: {error}"),
        }
    }
    let mut views = Vec::with_capacity(frames.len());
    for f in &frames {
        match GrayView::new(&f.data, f.width, f.height) {
            Ok(v) => views.push(v),
            Err(e) => eprintln!("warning: skipped a frame: {e}"),
        }
    }
    if views.is_empty() {
        return Err(CliError::usage("no frame could be decoded"));
    }
    eprintln!("bench: {} frames decoded into memory", views.len());

    // A warm-up pass (not in the report) grows the detector's buffers.
    let start = Instant::now();
    pass(&mut detector, &views, None);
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
    let mut detected = 0;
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
        detected = pass(&mut detector, &views, Some(&mut samples));
        iterations += 1;
    }
    let total_us: f64 = samples.iter().sum();
    let stats = summarize(&mut samples);
    let report = BenchReport {
        frames: views.len(),
        iterations,
        samples: samples.len(),
        median_us: stats.and_then(|s| round(s.0, 2)),
        p99_us: stats.and_then(|s| round(s.1, 2)),
        mean_us: stats.and_then(|s| round(s.2, 2)),
        min_us: stats.and_then(|s| round(s.3, 2)),
        max_us: stats.and_then(|s| round(s.4, 2)),
        fps: stats.and_then(|s| round(1e6 / s.0, 2)),
        detected,
        total_s: round(total_us / 1e6, 4),
    };
    let mut out = JsonLines::stdout();
    out.write(&report)?;
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics() {
        let mut s = vec![5.0, 1.0, 3.0, 2.0, 4.0];
        assert_eq!(summarize(&mut s), Some((3.0, 5.0, 3.0, 1.0, 5.0)));
        let mut s: Vec<f64> = (1..=200).map(f64::from).collect();
        let (median, p99, ..) = summarize(&mut s).unwrap();
        assert_eq!((median, p99), (100.5, 198.0));
        assert_eq!(summarize(&mut []), None);
    }
}
