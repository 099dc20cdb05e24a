//! `follower generalize`: the detector's own generalization check, independent of eval-dev.
//! Every frame is rendered by the scene renderer from the run's seed and the frame's id
//! (`generalize::scenes`), with backgrounds nobody tunes on (procedural clutter, dot
//! patterns, foliage, text and, with `--photos DIR`, crops of photographs), and scored as
//! eval-dev's scorer does: a detection is right when its centre is within `max(3 px, 0.25 x
//! the true TL diameter)` of the marker's; any other detection is a false alarm.
//!
//! It reports, as one JSON object on stdout and as Markdown tables on stderr:
//!
//! * detection-rate curves, one condition varied at a time over mild random others (motion
//!   blur 0-20 px, the light left in a hard shadow across the marker 1.0-0.2, exposure gain
//!   0.1-4, tilt 0-70 deg, TL diameter 6-120 px), `--frames-per-bin` frames per bin;
//! * a control bin (large frontal markers, clean) and the "hard" figure (size, tilt and blur
//!   drawn at random together over their full ranges, as eval-dev's hard frames), and the
//!   "cut" figure (`--cut` markers across the image edge, two or three circles in view, as a
//!   marker leaving the view is seen);
//! * the negative corpus: `--negatives` marker-free frames over 13 kinds (lattices, panels,
//!   polka dots, text, foliage, five decoy prints, plain clutter or photographs) under the
//!   same degradations, with every false alarm listed (id, what the frame holds, confidence);
//! * the confidence calibration table: every detection of the run in confidence bins of 0.1,
//!   with how many were right.
//!
//! `--plots DIR` writes the curves and the reliability diagram as SVG; `--misses` lists the
//! missed positives; `--save DIR` writes the PNG of every listed frame (`--save-all`: of
//! every frame).

mod plot;
mod scenes;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{anyhow, Context};
use clap::Args;
use follower_capture::files::load_gray;
use follower_detector::{Backend, ClassifierChoice, GrayView};
use follower_runtime::{Overrides, Settings};
use follower_scene::GrayImage;
use rand::Rng;
use rand_pcg::Pcg64;
use serde::Serialize;

use crate::error::CliError;
use crate::output::round;
use scenes::{Axis, Frame, Params, Photos, Profile, NEGATIVE_KINDS};

/// The default seed: no detector setting is ever tuned on the frames it gives.
pub const DEFAULT_SEED: u64 = 1_515_015;

/// Frames per curve bin, hard frames and negatives: the full run and `--quick`.
const FULL: (usize, usize, usize) = (40, 400, 5200);
const QUICK: (usize, usize, usize) = (8, 60, 390);
/// Frames of the cut profile: the full run and `--quick`.
const CUT: (usize, usize) = (400, 60);
/// Control frames (large, frontal, clean) per run.
const CONTROL: (usize, usize) = (40, 10);
/// Photographs are scaled to at most this side when loaded (a crop is then stretched to
/// 640 x 480 anyway).
const PHOTO_MAX_SIDE: usize = 1600;
/// Photographs are not looked for deeper than this below `--photos`.
const PHOTO_MAX_DEPTH: usize = 8;

/// `follower generalize`.
#[derive(Debug, Args)]
pub struct GeneralizeArgs {
    /// Configuration file (TOML) whose detector settings are checked.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Candidate backend [default: detector.backend of --config, else cc].
    #[arg(long, value_parser = crate::cli::by_name::<Backend>(Backend::NAMES))]
    pub backend: Option<Backend>,
    /// Circle classifier [default: detector.classifier of --config, else none].
    #[arg(long, value_parser = crate::cli::by_name::<ClassifierChoice>(ClassifierChoice::NAMES))]
    pub classifier: Option<ClassifierChoice>,
    /// Classifier model file [default: the built-in one].
    #[arg(long, value_name = "FILE")]
    pub classifier_model: Option<PathBuf>,
    /// Seed of every frame (the default is documented in docs/detector.md; no setting is
    /// tuned on it).
    #[arg(long, default_value_t = DEFAULT_SEED)]
    pub seed: u64,
    /// The short run (8 frames per bin, 60 hard frames, 60 cut, 390 negatives) instead of the
    /// full one (40, 400, 400, 5200).
    #[arg(long)]
    pub quick: bool,
    /// Frames per curve bin [default: 40, 8 with --quick].
    #[arg(long, value_name = "N")]
    pub frames_per_bin: Option<usize>,
    /// Frames of the combined "hard" profile [default: 400, 60 with --quick].
    #[arg(long, value_name = "N")]
    pub hard: Option<usize>,
    /// Frames of the "cut" profile: the marker across the image edge, two or three of its
    /// circles in view [default: 400, 60 with --quick].
    #[arg(long, value_name = "N")]
    pub cut: Option<usize>,
    /// Marker-free frames, spread evenly over the 13 kinds [default: 5200, 390 with --quick].
    #[arg(long, value_name = "N")]
    pub negatives: Option<usize>,
    /// Directory of photographs (every .jpg, .jpeg and .png below it) cropped into half the
    /// backgrounds; docs/detector.md says which packages to take them from.
    #[arg(long, value_name = "DIR")]
    pub photos: Option<PathBuf>,
    /// List every missed positive with its parameters.
    #[arg(long)]
    pub misses: bool,
    /// Write the curves and the reliability diagram as SVG files into DIR
    /// (generalize-AXIS.svg, generalize-calibration.svg).
    #[arg(long, value_name = "DIR")]
    pub plots: Option<PathBuf>,
    /// Write the PNG of every listed frame (false alarms; misses with --misses) into DIR.
    #[arg(long, value_name = "DIR")]
    pub save: Option<PathBuf>,
    /// With --save: write every frame scored, not only the listed ones (a set of hard frames
    /// for `follower bench` and scripts/instructions.sh).
    #[arg(long, requires = "save")]
    pub save_all: bool,
    /// Worker threads [default: the available cores, at most 4].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=64))]
    pub jobs: Option<u32>,
    /// Score the rendered frames as they are, without the JPEG round trip (quality 40-95,
    /// drawn per frame) that every frame otherwise goes through, as a camera's MJPEG stream
    /// and the evaluation set's frames do.
    #[arg(long)]
    pub no_jpeg: bool,
}

/// Least and greatest JPEG quality of the round trip each frame goes through.
const JPEG_QUALITY: (u8, u8) = (40, 95);

/// `img` encoded as a JPEG of `quality` and decoded again, as a camera's MJPEG stream or a
/// recording's compressed frames deliver it.
fn jpeg_round_trip(img: &GrayImage, quality: u8) -> Result<GrayImage, CliError> {
    let failed = |e: image::ImageError| CliError::Runtime(anyhow!("the JPEG round trip: {e}"));
    let mut bytes = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality)
        .encode(
            &img.data,
            img.width as u32,
            img.height as u32,
            image::ExtendedColorType::L8,
        )
        .map_err(failed)?;
    let decoded = image::load_from_memory_with_format(&bytes, image::ImageFormat::Jpeg)
        .map_err(failed)?
        .to_luma8();
    let (w, h) = (decoded.width() as usize, decoded.height() as usize);
    GrayImage::from_raw(w, h, decoded.into_raw())
        .ok_or_else(|| CliError::Runtime(anyhow!("the JPEG round trip changed the frame's size")))
}

/// What kind of frame a job renders.
#[derive(Clone, Copy, Debug)]
enum Job {
    Curve { axis: usize, bin: usize, k: usize },
    Control { k: usize },
    Hard { k: usize },
    Cut { k: usize },
    Negative { kind: usize, k: usize },
}

impl Job {
    fn id(&self) -> String {
        match *self {
            Job::Curve { axis, bin, k } => format!("{}/{bin}/{k}", Axis::ALL[axis].name()),
            Job::Control { k } => format!("control/{k}"),
            Job::Hard { k } => format!("hard/{k}"),
            Job::Cut { k } => format!("cut/{k}"),
            Job::Negative { kind, k } => format!("neg/{}/{k}", NEGATIVE_KINDS[kind]),
        }
    }
}

/// The detector's answer on one frame.
#[derive(Clone, Debug, Serialize)]
struct Found {
    center_px: [f64; 2],
    confidence: f64,
    circles: usize,
}

/// One scored frame.
struct Outcome {
    job: Job,
    id: String,
    params: Params,
    found: Option<Found>,
    /// Positives: whether the detection is right.
    correct: bool,
    /// Positives: the centre error of a detection.
    error_px: Option<f64>,
    /// The frame could not be placed (no view of the marker fits): not scored.
    skipped: bool,
}

/// A listed frame (a miss or a false alarm).
#[derive(Serialize)]
struct Listed<'a> {
    frame: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    found: Option<&'a Found>,
    #[serde(skip_serializing_if = "Option::is_none")]
    error_px: Option<f64>,
    params: &'a Params,
}

#[derive(Serialize)]
struct BinOut {
    lo: f64,
    hi: f64,
    frames: usize,
    detected: usize,
    rate: Option<f64>,
    false_alarms: usize,
}

#[derive(Serialize)]
struct CurveOut {
    axis: &'static str,
    label: &'static str,
    bins: Vec<BinOut>,
}

#[derive(Serialize)]
struct Total {
    frames: usize,
    detected: usize,
    rate: Option<f64>,
    false_alarms: usize,
}

#[derive(Serialize)]
struct KindOut {
    kind: &'static str,
    frames: usize,
    false_alarms: usize,
}

#[derive(Serialize)]
struct NegativesOut<'a> {
    frames: usize,
    false_alarms: usize,
    by_kind: Vec<KindOut>,
    list: Vec<Listed<'a>>,
}

#[derive(Serialize)]
struct CalOut {
    lo: f64,
    hi: f64,
    count: usize,
    correct: usize,
    fraction_correct: Option<f64>,
}

#[derive(Serialize)]
struct Report<'a> {
    seed: u64,
    quick: bool,
    backend: &'static str,
    classifier: bool,
    photos: usize,
    frames_per_bin: usize,
    curves: Vec<CurveOut>,
    control: Total,
    hard: Total,
    cut: Total,
    negatives: NegativesOut<'a>,
    calibration: Vec<CalOut>,
    #[serde(skip_serializing_if = "Option::is_none")]
    misses: Option<Vec<Listed<'a>>>,
}

fn rate(k: usize, n: usize) -> Option<f64> {
    (n > 0).then(|| round(k as f64 / n as f64, 4).unwrap_or(0.0))
}

/// Every .jpg/.jpeg/.png below `dir`, sorted by path, as grey pictures scaled to at most
/// [`PHOTO_MAX_SIDE`]; unreadable files are skipped with a warning.
fn load_photos(dir: &Path) -> Result<Photos, CliError> {
    fn walk(dir: &Path, depth: usize, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
        for entry in std::fs::read_dir(dir)? {
            let path = entry?.path();
            if path.is_dir() {
                if depth < PHOTO_MAX_DEPTH {
                    walk(&path, depth + 1, out)?;
                }
            } else if path
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "jpg" | "jpeg" | "png"))
            {
                out.push(path);
            }
        }
        Ok(())
    }
    let mut paths = Vec::new();
    walk(dir, 0, &mut paths)
        .with_context(|| format!("reading {}", dir.display()))
        .map_err(|e| CliError::Usage(vec![format!("--photos: {e:#}")]))?;
    paths.sort();
    let mut images = Vec::new();
    for path in paths {
        let frame = match load_gray(&path) {
            Ok(f) => f,
            Err(e) => {
                eprintln!("warning: skipping {}: {e}", path.display());
                continue;
            }
        };
        let name = path
            .strip_prefix(dir)
            .unwrap_or(&path)
            .display()
            .to_string();
        let Some(img) = GrayImage::from_raw(frame.width, frame.height, frame.data) else {
            continue;
        };
        images.push((name, shrink(img, PHOTO_MAX_SIDE)));
    }
    if images.is_empty() {
        return Err(CliError::usage(format!(
            "--photos: no readable .jpg or .png below {}",
            dir.display()
        )));
    }
    Ok(Photos { images })
}

/// `img` box-averaged by an integer factor until its longer side is at most `max_side`.
fn shrink(img: GrayImage, max_side: usize) -> GrayImage {
    let f = img.width.max(img.height).div_ceil(max_side).max(1);
    if f == 1 {
        return img;
    }
    let (w, h) = (img.width / f, img.height / f);
    let mut data = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let mut sum = 0u32;
            for yy in y * f..(y + 1) * f {
                for xx in x * f..(x + 1) * f {
                    sum += u32::from(img.data[yy * img.width + xx]);
                }
            }
            data.push((sum / (f * f) as u32) as u8);
        }
    }
    GrayImage::from_raw(w, h, data).unwrap_or(img)
}

/// A page of text: lines of random words (letters, digits, punctuation: dots, the letter o
/// and the digit 0 are the circle-like glyphs) in DejaVu Sans at 7-48 px, dark ink on paper
/// of random shades, drawn with plotters into a 640 x 480 picture.
fn text_page(rng: &mut Pcg64) -> Option<(GrayImage, String)> {
    use plotters::prelude::*;
    const CHARS: &[u8] =
        b"abcdefghijklmnopqrstuvwxyzooeeaaABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789..,:;!?()%@&*-";
    crate::font::register().ok()?;
    let (w, h) = (640u32, 480u32);
    let paper: u8 = rng.gen_range(150..250);
    let ink: u8 = rng.gen_range(0..70);
    let size = (rng.gen_range(7f64.ln()..48f64.ln())).exp();
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&RGBColor(paper, paper, paper)).ok()?;
        let colour = RGBColor(ink, ink, ink);
        let style = TextStyle::from(("sans-serif", size).into_font()).color(&colour);
        let mut y = rng.gen_range(-size..size);
        while y < f64::from(h) {
            let mut line = String::new();
            while line.len() < (2.0 * f64::from(w) / size) as usize + 4 {
                for _ in 0..rng.gen_range(1..10) {
                    line.push(char::from(CHARS[rng.gen_range(0..CHARS.len())]));
                }
                line.push(' ');
            }
            let x = rng.gen_range(-3.0 * size..size) as i32;
            root.draw_text(&line, &style, (x, y as i32)).ok()?;
            y += size * rng.gen_range(1.1..1.8);
        }
        root.present().ok()?;
    }
    let data: Vec<u8> = buf.chunks_exact(3).map(|p| p[0]).collect();
    let img = GrayImage::from_raw(w as usize, h as usize, data)?;
    Some((
        img,
        format!("text {size:.1} px, ink {ink} on paper {paper}"),
    ))
}

/// Renders and scores one job.
fn score(
    job: Job,
    seed: u64,
    jpeg: bool,
    photos: &Photos,
    det: &mut follower_detector::Detector,
    keep: &dyn Fn(&Outcome, &GrayImage),
) -> Result<Outcome, CliError> {
    let id = job.id();
    let frame: Option<Frame> = match job {
        Job::Curve { axis, bin, .. } => {
            let a = Axis::ALL[axis];
            let e = a.edges();
            scenes::positive(seed, &id, Profile::Curve(a, e[bin], e[bin + 1]), photos)
        }
        Job::Control { .. } => scenes::positive(seed, &id, Profile::Control, photos),
        Job::Hard { .. } => scenes::positive(seed, &id, Profile::Hard, photos),
        Job::Cut { .. } => scenes::positive(seed, &id, Profile::Cut, photos),
        Job::Negative { kind, .. } => {
            scenes::negative(seed, &id, NEGATIVE_KINDS[kind], photos, &text_page)
        }
    };
    let Some(frame) = frame else {
        return Ok(Outcome {
            job,
            id,
            params: Params::default(),
            found: None,
            correct: false,
            error_px: None,
            skipped: true,
        });
    };
    let rendered = frame.scene.render();
    let mut params = frame.params;
    let compressed;
    let img = if jpeg {
        let quality =
            scenes::rng_for(seed, &format!("{id}/jpeg")).gen_range(JPEG_QUALITY.0..=JPEG_QUALITY.1);
        params.jpeg_quality = Some(quality);
        compressed = jpeg_round_trip(&rendered.image, quality)?;
        &compressed
    } else {
        &rendered.image
    };
    let view = GrayView::new(&img.data, img.width, img.height)
        .map_err(|e| CliError::Runtime(anyhow!("a rendered frame: {e}")))?;
    let found = det.detect(&view).map(|d| Found {
        center_px: [
            round(d.center_px[0], 2).unwrap_or(d.center_px[0]),
            round(d.center_px[1], 2).unwrap_or(d.center_px[1]),
        ],
        confidence: round(d.confidence, 4).unwrap_or(d.confidence),
        circles: d.count(),
    });
    let (correct, error_px) = match (&frame.truth, &found) {
        (Some((c, tl)), Some(f)) => {
            let e = (f.center_px[0] - c[0]).hypot(f.center_px[1] - c[1]);
            (e <= (0.25 * tl).max(3.0), round(e, 2))
        }
        _ => (false, None),
    };
    let out = Outcome {
        job,
        id,
        params,
        found,
        correct,
        error_px,
        skipped: false,
    };
    keep(&out, img);
    Ok(out)
}

/// The listing of `o`.
fn listed(o: &Outcome) -> Listed<'_> {
    Listed {
        frame: &o.id,
        found: o.found.as_ref(),
        error_px: o.error_px,
        params: &o.params,
    }
}

/// Runs `follower generalize`.
pub fn run(args: &GeneralizeArgs) -> Result<(), CliError> {
    let started = Instant::now();
    let overrides = Overrides {
        backend: args.backend,
        classifier: args.classifier.map(|c| c == ClassifierChoice::SvmKnn),
        classifier_model: args.classifier_model.clone(),
        ..Overrides::default()
    };
    let settings = Settings::load(args.config.as_deref(), &overrides)?;
    let photos = match &args.photos {
        Some(dir) => load_photos(dir)?,
        None => Photos { images: Vec::new() },
    };
    let (fpb, hard_n, neg_n) = if args.quick { QUICK } else { FULL };
    let fpb = args.frames_per_bin.unwrap_or(fpb);
    let hard_n = args.hard.unwrap_or(hard_n);
    let neg_n = args.negatives.unwrap_or(neg_n);
    let control_n = if args.quick { CONTROL.1 } else { CONTROL.0 };
    for dir in [&args.plots, &args.save].into_iter().flatten() {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating {}", dir.display()))
            .map_err(CliError::Runtime)?;
    }

    let mut jobs = Vec::new();
    for (axis, a) in Axis::ALL.iter().enumerate() {
        for bin in 0..a.edges().len() - 1 {
            jobs.extend((0..fpb).map(|k| Job::Curve { axis, bin, k }));
        }
    }
    jobs.extend((0..control_n).map(|k| Job::Control { k }));
    jobs.extend((0..hard_n).map(|k| Job::Hard { k }));
    let cut_n = args.cut.unwrap_or(if args.quick { CUT.1 } else { CUT.0 });
    jobs.extend((0..cut_n).map(|k| Job::Cut { k }));
    let kinds = NEGATIVE_KINDS.len();
    jobs.extend((0..neg_n).map(|i| Job::Negative {
        kind: i % kinds,
        k: i / kinds,
    }));

    let threads = args.jobs.map_or_else(
        || {
            std::thread::available_parallelism()
                .map_or(1, |n| n.get())
                .min(4)
        },
        |n| n as usize,
    );
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Outcome>>> = Mutex::new((0..jobs.len()).map(|_| None).collect());
    let save_error: Mutex<Option<String>> = Mutex::new(None);
    let keep = |o: &Outcome, img: &GrayImage| {
        let Some(dir) = &args.save else { return };
        let listed = args.save_all
            || match o.job {
                Job::Negative { .. } => o.found.is_some(),
                _ => args.misses && !o.correct,
            };
        if !listed {
            return;
        }
        let path = dir.join(format!("{}.png", o.id.replace('/', "-")));
        let saved =
            image::GrayImage::from_raw(img.width as u32, img.height as u32, img.data.clone())
                .ok_or_else(|| "bad image size".to_string())
                .and_then(|i| i.save(&path).map_err(|e| e.to_string()));
        if let Err(e) = saved {
            if let Ok(mut slot) = save_error.lock() {
                slot.get_or_insert(format!("writing {}: {e}", path.display()));
            }
        }
    };
    let worker_error: Mutex<Option<CliError>> = Mutex::new(None);
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| {
                let mut det = match settings.detector() {
                    Ok(d) => d,
                    Err(e) => {
                        if let Ok(mut slot) = worker_error.lock() {
                            slot.get_or_insert(e.into());
                        }
                        return;
                    }
                };
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&job) = jobs.get(i) else { break };
                    match score(job, args.seed, !args.no_jpeg, &photos, &mut det, &keep) {
                        Ok(o) => {
                            if let Ok(mut r) = results.lock() {
                                r[i] = Some(o);
                            }
                        }
                        Err(e) => {
                            if let Ok(mut slot) = worker_error.lock() {
                                slot.get_or_insert(e);
                            }
                            break;
                        }
                    }
                }
            });
        }
    });
    if let Some(e) = worker_error.into_inner().ok().flatten() {
        return Err(e);
    }
    if let Some(e) = save_error.into_inner().ok().flatten() {
        return Err(CliError::Runtime(anyhow!("--save: {e}")));
    }
    let outcomes: Vec<Outcome> = results
        .into_inner()
        .map_err(|_| CliError::Runtime(anyhow!("a worker thread panicked")))?
        .into_iter()
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| CliError::Runtime(anyhow!("a frame was not scored")))?;

    // Curves.
    let mut curves = Vec::new();
    for (ai, a) in Axis::ALL.iter().enumerate() {
        let e = a.edges();
        let bins = (0..e.len() - 1)
            .map(|b| {
                let of_bin = outcomes.iter().filter(|o| {
                    !o.skipped
                        && matches!(o.job, Job::Curve { axis, bin, .. } if axis == ai && bin == b)
                });
                let (mut n, mut k, mut fa) = (0, 0, 0);
                for o in of_bin {
                    n += 1;
                    k += usize::from(o.correct);
                    fa += usize::from(o.found.is_some() && !o.correct);
                }
                BinOut {
                    lo: e[b],
                    hi: e[b + 1],
                    frames: n,
                    detected: k,
                    rate: rate(k, n),
                    false_alarms: fa,
                }
            })
            .collect();
        curves.push(CurveOut {
            axis: a.name(),
            label: a.label(),
            bins,
        });
    }
    let total = |pick: &dyn Fn(&Job) -> bool| {
        let (mut n, mut k, mut fa) = (0, 0, 0);
        for o in outcomes.iter().filter(|o| !o.skipped && pick(&o.job)) {
            n += 1;
            k += usize::from(o.correct);
            fa += usize::from(o.found.is_some() && !o.correct);
        }
        Total {
            frames: n,
            detected: k,
            rate: rate(k, n),
            false_alarms: fa,
        }
    };
    let control = total(&|j| matches!(j, Job::Control { .. }));
    let hard = total(&|j| matches!(j, Job::Hard { .. }));
    let cut = total(&|j| matches!(j, Job::Cut { .. }));

    // Negatives.
    let negs: Vec<&Outcome> = outcomes
        .iter()
        .filter(|o| !o.skipped && matches!(o.job, Job::Negative { .. }))
        .collect();
    let by_kind = NEGATIVE_KINDS
        .iter()
        .enumerate()
        .map(|(ki, &kind)| {
            let of: Vec<&&Outcome> = negs
                .iter()
                .filter(|o| matches!(o.job, Job::Negative { kind, .. } if kind == ki))
                .collect();
            KindOut {
                kind,
                frames: of.len(),
                false_alarms: of.iter().filter(|o| o.found.is_some()).count(),
            }
        })
        .collect();
    let alarms: Vec<Listed> = negs
        .iter()
        .filter(|o| o.found.is_some())
        .map(|o| listed(o))
        .collect();
    let misses = args.misses.then(|| {
        outcomes
            .iter()
            .filter(|o| !o.skipped && !matches!(o.job, Job::Negative { .. }) && !o.correct)
            .map(listed)
            .collect::<Vec<_>>()
    });

    // Calibration: every detection of the run.
    let mut cal: Vec<(usize, usize)> = vec![(0, 0); 10];
    for o in outcomes.iter().filter(|o| !o.skipped) {
        if let Some(f) = &o.found {
            let b = ((f.confidence * 10.0).floor().max(0.0) as usize).min(9);
            cal[b].0 += 1;
            cal[b].1 += usize::from(o.correct);
        }
    }
    let calibration: Vec<CalOut> = cal
        .iter()
        .enumerate()
        .map(|(b, &(n, k))| CalOut {
            lo: b as f64 / 10.0,
            hi: (b + 1) as f64 / 10.0,
            count: n,
            correct: k,
            fraction_correct: rate(k, n),
        })
        .collect();

    let skipped = outcomes.iter().filter(|o| o.skipped).count();
    let report = Report {
        seed: args.seed,
        quick: args.quick,
        backend: settings.detector.backend.name(),
        classifier: settings.classifier.is_some(),
        photos: photos.images.len(),
        frames_per_bin: fpb,
        curves,
        control,
        hard,
        cut,
        negatives: NegativesOut {
            frames: negs.len(),
            false_alarms: alarms.len(),
            by_kind,
            list: alarms,
        },
        calibration,
        misses,
    };

    if let Some(dir) = &args.plots {
        write_plots(dir, &report)?;
    }
    print_tables(
        &report,
        outcomes.len(),
        skipped,
        threads,
        started.elapsed().as_secs_f64(),
    );
    let line = serde_json::to_string(&report)
        .context("serialising the report")
        .map_err(CliError::Runtime)?;
    crate::output::print_line(&line)
}

fn write_plots(dir: &Path, report: &Report) -> Result<(), CliError> {
    let write = |name: &str, svg: String| {
        let path = dir.join(name);
        std::fs::write(&path, svg)
            .with_context(|| format!("writing {}", path.display()))
            .map_err(CliError::Runtime)
    };
    for (c, a) in report.curves.iter().zip(Axis::ALL) {
        let bins: Vec<plot::Bin> = c
            .bins
            .iter()
            .map(|b| plot::Bin {
                lo: b.lo,
                hi: b.hi,
                detected: b.detected,
                frames: b.frames,
            })
            .collect();
        let title = format!(
            "Detection rate against {} (seed {}, {} frames per bin)",
            a.name(),
            report.seed,
            report.frames_per_bin
        );
        write(
            &format!("generalize-{}.svg", a.name()),
            plot::curve(&title, a.label(), &bins, a.log()),
        )?;
    }
    let bins: Vec<plot::CalBin> = report
        .calibration
        .iter()
        .map(|b| plot::CalBin {
            lo: b.lo,
            hi: b.hi,
            count: b.count,
            correct: b.correct,
        })
        .collect();
    write(
        "generalize-calibration.svg",
        plot::calibration(
            &format!(
                "Confidence calibration (seed {}; count above each point)",
                report.seed
            ),
            &bins,
        ),
    )
}

/// The Markdown tables on stderr.
fn print_tables(r: &Report, frames: usize, skipped: usize, threads: usize, seconds: f64) {
    let pct = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{:.1}%", 100.0 * v));
    for c in &r.curves {
        eprintln!(
            "\n| {} | detected | rate | false alarms |\n|---|---|---|---|",
            c.label
        );
        for b in &c.bins {
            eprintln!(
                "| {}..{} | {}/{} | {} | {} |",
                b.lo,
                b.hi,
                b.detected,
                b.frames,
                pct(b.rate),
                b.false_alarms
            );
        }
    }
    eprintln!("\n| profile | detected | rate | false alarms |\n|---|---|---|---|");
    for (name, t) in [
        ("control (large, frontal, clean)", &r.control),
        ("hard (size, tilt, blur at random)", &r.hard),
        ("cut (by the image edge, 2-3 circles in view)", &r.cut),
    ] {
        eprintln!(
            "| {name} | {}/{} | {} | {} |",
            t.detected,
            t.frames,
            pct(t.rate),
            t.false_alarms
        );
    }
    eprintln!("\n| negatives | frames | false alarms |\n|---|---|---|");
    for k in &r.negatives.by_kind {
        eprintln!("| {} | {} | {} |", k.kind, k.frames, k.false_alarms);
    }
    eprintln!(
        "| all | {} | {} |",
        r.negatives.frames, r.negatives.false_alarms
    );
    for l in &r.negatives.list {
        if let Some(f) = l.found {
            eprintln!(
                "false alarm {}: confidence {}, {} circles at {:?}; {}{}",
                l.frame,
                f.confidence,
                f.circles,
                f.center_px,
                l.params.background,
                l.params
                    .target
                    .as_ref()
                    .map_or(String::new(), |t| format!("; {t}"))
            );
        }
    }
    eprintln!("\n| confidence | detections | correct | fraction correct |\n|---|---|---|---|");
    for b in &r.calibration {
        eprintln!(
            "| {:.1}-{:.1} | {} | {} | {} |",
            b.lo,
            b.hi,
            b.count,
            b.correct,
            b.fraction_correct
                .map_or("-".to_string(), |v| format!("{v:.3}"))
        );
    }
    eprintln!(
        "\n{frames} frames ({skipped} could not be placed) in {seconds:.1} s on {threads} threads"
    );
}
