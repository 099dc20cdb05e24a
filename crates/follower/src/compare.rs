//! `follower compare --eval DIR`: the thesis' Tables 4.1-4.3 redone on a truth-annotated
//! directory (`truth.jsonl` and `frames/`, as `../shared/eval-dev`, or the frames beside
//! `truth.jsonl`, as `follower render` writes them). Four configurations,
//! cc, cc + classifier, hough and hough + classifier, each scored by eval-dev's `score.py`
//! rules re-implemented here: a detection is a TP only if the marker is present and its
//! centre is within `max(3 px, 0.25 x the true TL diameter)`; a found marker outside that is
//! a FP and a FN; found on an absent frame is a FP; not found on an absent frame is a TN.
//! Printed as a Markdown table: TP/TN/FP/FN, mean centre and TL-diameter error over the TPs,
//! the candidates (mean per frame; with the classifier, how many recognition had it judge,
//! and how many of those it rejected that lie on a visible truth circle, centre within
//! `max(1.5 px, 0.15 x its diameter)`, or on none), and the median detector time per frame
//! (decode excluded; each frame is timed `--repeat` times and its fastest run kept, so other
//! load on the machine counts less).
//!
//! A second table judges every candidate of each backend with the classifier (untimed, as
//! a plain circle / non-circle filter, as the thesis scores it): how many of the candidates
//! on a truth circle it keeps, and how many of the others it removes.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use follower_capture::files::load_gray;
use follower_core::stats::summarize;
use follower_detector::{Backend, Detector, DetectorConfig, GrayView, Role};
use follower_scene::truth_line::{CircleTruthLine, TruthLine};

use crate::error::CliError;
use follower_runtime::settings::load_classifier;

/// `follower compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Directory with truth.jsonl and the frames it names (in frames/, as eval-dev, or beside
    /// it, as `follower render` writes them).
    #[arg(long, value_name = "DIR")]
    pub eval: PathBuf,
    /// Classifier model [default: the built-in one].
    #[arg(long, value_name = "FILE")]
    pub classifier_model: Option<PathBuf>,
    /// Times each frame is detected per configuration (its fastest time is kept).
    #[arg(long, value_name = "N", default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub repeat: u32,
}

/// Whether a candidate centred on `c` lies on the truth circle `t`: centre within
/// `max(1.5 px, 0.15 x its diameter)`.
fn on_circle(c: [f64; 2], t: &CircleTruthLine) -> bool {
    match (t.visible, t.center_px, t.diameter_px) {
        (true, Some(tc), Some(d)) => on_circle_at(c, tc, d),
        _ => false,
    }
}

/// Whether a candidate centred on `c` lies on a circle of centre `tc`, diameter `d`:
/// within `max(1.5 px, 0.15 d)` (also how `follower train` labels its candidates).
pub fn on_circle_at(c: [f64; 2], tc: [f64; 2], d: f64) -> bool {
    (tc[0] - c[0]).hypot(tc[1] - c[1]) <= (0.15 * d).max(1.5)
}

/// One configuration's score.
#[derive(Default)]
struct Score {
    tp: usize,
    tn: usize,
    fp: usize,
    fn_: usize,
    center_err: Vec<f64>,
    diam_err: Vec<f64>,
    times_us: Vec<f64>,
    /// Candidates over all frames.
    candidates: usize,
    /// Of them, judged by the classifier (recognition asks about those it would use).
    judged: usize,
    /// Judged non-circles that lie on a visible truth circle (true circles lost).
    rejected_true: usize,
    /// Judged non-circles on no truth circle (false candidates removed).
    rejected_false: usize,
    /// The classifier's verdicts over every candidate: (on a truth circle, kept).
    all_verdicts: [[usize; 2]; 2],
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// Runs `follower compare`.
pub fn run(args: &CompareArgs) -> Result<(), CliError> {
    let text = std::fs::read_to_string(args.eval.join("truth.jsonl"))
        .with_context(|| format!("reading {}/truth.jsonl", args.eval.display()))
        .map_err(|e| CliError::Usage(vec![format!("{e:#}")]))?;
    let mut truth = Vec::new();
    for (n, line) in text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
    {
        let t: TruthLine = serde_json::from_str(line)
            .map_err(|e| CliError::usage(format!("truth.jsonl line {}: {e}", n + 1)))?;
        truth.push(t);
    }
    let mut frames = Vec::new();
    for t in &truth {
        // eval-dev keeps its frames in frames/; `follower render` writes them beside
        // truth.jsonl.
        let nested = args.eval.join("frames").join(&t.frame);
        let path = if nested.exists() {
            nested
        } else {
            args.eval.join(&t.frame)
        };
        let f = load_gray(&path)
            .with_context(|| format!("reading {}", path.display()))
            .map_err(CliError::Runtime)?;
        frames.push(f);
    }
    let classifier = load_classifier(args.classifier_model.as_deref())?;
    crate::output::print_line(
        "| configuration | TP | TN | FP | FN | detected | centre error px (mean) \
         | TL diameter error px (mean abs) | candidates per frame (mean) | judged per frame \
         (mean) | rejected on a truth circle | rejected on none | median time per frame µs |",
    )?;
    crate::output::print_line("|---|---|---|---|---|---|---|---|---|---|---|---|---|")?;
    let mut filters = Vec::new();
    for (name, backend, with_classifier) in [
        ("cc", Backend::ConnectedComponents, false),
        ("cc + classifier", Backend::ConnectedComponents, true),
        ("hough", Backend::Hough, false),
        ("hough + classifier", Backend::Hough, true),
    ] {
        let mut det = Detector::new(DetectorConfig {
            backend,
            ..DetectorConfig::default()
        })
        .map_err(CliError::usage)?;
        if with_classifier {
            det.set_classifier(Some(classifier.clone()));
        }
        let mut s = Score::default();
        for (t, f) in truth.iter().zip(&frames) {
            let view = GrayView::new(&f.data, f.width, f.height)
                .map_err(|e| CliError::Runtime(e.into()))?;
            let mut fastest = f64::INFINITY;
            let mut d = None;
            for _ in 0..args.repeat {
                let start = Instant::now();
                d = det.detect(&view);
                fastest = fastest.min(start.elapsed().as_secs_f64() * 1e6);
            }
            s.times_us.push(fastest);
            let cands = det.candidates();
            s.candidates += cands.len();
            for (c, v) in cands.iter().zip(det.verdicts()) {
                let on = t.circles.iter().any(|tc| on_circle(c.center, tc));
                s.judged += usize::from(v.is_some());
                if *v == Some(false) {
                    if on {
                        s.rejected_true += 1;
                    } else {
                        s.rejected_false += 1;
                    }
                }
                if !with_classifier {
                    let kept = classifier.is_circle(&view, c);
                    s.all_verdicts[usize::from(on)][usize::from(kept)] += 1;
                }
            }
            let tl = t.circle("TL").and_then(|c| c.diameter_px);
            match (t.present, d) {
                (false, None) => s.tn += 1,
                (false, Some(_)) => s.fp += 1,
                (true, None) => s.fn_ += 1,
                (true, Some(d)) => {
                    let tol = tl.map_or(3.0, |d| (0.25 * d).max(3.0));
                    let err = t
                        .center_px
                        .map(|c| (c[0] - d.center_px[0]).hypot(c[1] - d.center_px[1]));
                    match err {
                        Some(e) if e <= tol => {
                            s.tp += 1;
                            s.center_err.push(e);
                            if let (Some(td), Some(o)) = (tl, d.circle(Role::TL)) {
                                s.diam_err.push((o.diameter_px - td).abs());
                            }
                        }
                        _ => {
                            s.fp += 1;
                            s.fn_ += 1;
                        }
                    }
                }
            }
        }
        let present = truth.iter().filter(|t| t.present).count();
        let frames_n = truth.len().max(1) as f64;
        // The classifier's columns, "-" without it.
        let judged = |v: String| if with_classifier { v } else { "-".to_string() };
        crate::output::print_line(&format!(
            "| {name} | {} | {} | {} | {} | {:.1}% | {:.2} | {:.2} | {:.1} | {} | {} | {} | {:.0} |",
            s.tp,
            s.tn,
            s.fp,
            s.fn_,
            100.0 * s.tp as f64 / present.max(1) as f64,
            mean(&s.center_err),
            mean(&s.diam_err),
            s.candidates as f64 / frames_n,
            judged(format!("{:.1}", s.judged as f64 / frames_n)),
            judged(s.rejected_true.to_string()),
            judged(s.rejected_false.to_string()),
            summarize(&mut s.times_us).map_or(f64::NAN, |s| s.median)
        ))?;
        if !with_classifier {
            filters.push((name, s.all_verdicts));
        }
    }
    crate::output::print_line("")?;
    crate::output::print_line(
        "| classifier on every candidate of | candidates on a truth circle | kept | other \
         candidates | removed |",
    )?;
    crate::output::print_line("|---|---|---|---|---|")?;
    for (name, [[other_removed, other_kept], [true_lost, true_kept]]) in filters {
        let pct = |a: usize, b: usize| 100.0 * a as f64 / (a + b).max(1) as f64;
        crate::output::print_line(&format!(
            "| {name} | {} | {:.1}% | {} | {:.1}% |",
            true_lost + true_kept,
            pct(true_kept, true_lost),
            other_removed + other_kept,
            pct(other_removed, other_kept)
        ))?;
    }
    Ok(())
}
