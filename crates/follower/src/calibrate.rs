//! `follower calibrate`: calibration from frames of the printed marker (docs/calibration.md).
//!
//! - `calibrate thesis --csv FILE`: the thesis' procedure. Each CSV row names a frame and the
//!   distance and bearing measured for it; the fit (`follower_pose::calibrate::thesis_fit`)
//!   gives `k` of `D = k / d`, `fx` from the bearings and the `dx -> bearing` table, written
//!   as a `[pose]` fragment.
//! - `calibrate intrinsics PATH...`: Zhang's method on the marker's four centres, refined by
//!   least squares (`follower_pose::calibrate::intrinsics`), written as a `[camera]` fragment.
//! - `calibrate drive`: the motors measured by driving short bursts in front of the marker
//!   ([`drive`]), written as a `[motors]` fragment; its plot is SVG, drawn in every build.
//!
//! Stdout is valid TOML: the report as `#` comments, then the fragment, so it can be pasted
//! into a configuration file as it is. `--out-config` writes the same text to a file, and
//! `--plot` draws the fit (PNG; a build with the `research` feature only: without it
//! `--plot` is a usage error, exit 2, before any frame is read). A progress bar shows on
//! stderr when it is a terminal.

use std::fmt::Write as _;
use std::io::{IsTerminal, Write as _};
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use clap::{Args, Subcommand, ValueEnum};
use follower_capture::files::load_gray;
use follower_detector::{Detection, GrayView, Role};
use follower_pose::calibrate::{
    calibrate_intrinsics, fit_thesis, Distortion, IntrinsicsFit, IntrinsicsOptions, MarkerView,
    PrincipalPoint, ThesisFit, ThesisSample,
};
use follower_pose::thesis::largest_circle_px;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::error::CliError;
use crate::inputs::{expand, frame_name, Input};
use follower_runtime::{Overrides, Settings};

pub mod drive;
#[cfg(feature = "research")]
mod plot;

/// `follower calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Which calibration.
    #[command(subcommand)]
    pub command: CalibrateCommand,
}

/// The calibrations.
#[derive(Debug, Subcommand)]
pub enum CalibrateCommand {
    /// The thesis' procedure: frames with a measured distance and bearing (a CSV) give k of
    /// D = k / d, fx from the bearings and the dx -> bearing table (a `[pose]` fragment).
    Thesis(ThesisArgs),
    /// Camera intrinsics from 10+ frames of the marker tilted 20-45 degrees in different
    /// directions (Zhang's method, refined by least squares; a `[camera]` fragment).
    Intrinsics(IntrinsicsArgs),
    /// The motors, with the marker fixed 1-1.5 m ahead: short bursts forward, back and
    /// turning, watched by the camera, give each wheel's speed per duty and deadband, the
    /// lag and the wheel base (a `[motors]` fragment); --dry-run drives a simulated robot.
    Drive(drive::DriveArgs),
}

/// Options shared by both calibrations.
#[derive(Debug, Args)]
pub struct CommonArgs {
    /// Configuration file (TOML): its detector settings, marker size and camera apply.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Side of the marker's white square as printed, metres [default: marker.size_m of
    /// --config, else 0.096].
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub marker_size: Option<f64>,
    /// Also write the config fragment to this file.
    #[arg(long, value_name = "FILE")]
    pub out_config: Option<PathBuf>,
    /// Draw the fit into this PNG file (builds with the research feature only; the robot's
    /// build refuses --plot, exit 2).
    #[arg(long, value_name = "FILE.png")]
    pub plot: Option<PathBuf>,
}

/// `follower calibrate thesis`.
#[derive(Debug, Args)]
pub struct ThesisArgs {
    /// The measurements: header `frame,distance_m,bearing_deg`, one row per frame.
    #[arg(long, value_name = "FILE")]
    pub csv: PathBuf,
    /// Folder the CSV's frame names are relative to [default: the CSV's folder].
    #[arg(long, value_name = "DIR")]
    pub frames: Option<PathBuf>,
    /// Shared options.
    #[command(flatten)]
    pub common: CommonArgs,
}

/// Which distortion coefficients to fit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum DistortionArg {
    /// None (k1 = k2 = 0).
    None,
    /// k1 only.
    K1,
    /// k1 and k2 (rarely determined by four points per view).
    K1k2,
}

/// Principal point handling.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PrincipalPointArg {
    /// Fixed at the image centre.
    Center,
    /// Fitted.
    Free,
}

/// `follower calibrate intrinsics`.
#[derive(Debug, Args)]
pub struct IntrinsicsArgs {
    /// Shared options.
    #[command(flatten)]
    pub common: CommonArgs,
    /// Radial distortion coefficients to fit.
    #[arg(long, value_enum, default_value_t = DistortionArg::K1)]
    pub distortion: DistortionArg,
    /// Principal point: fixed at the image centre, or fitted.
    #[arg(long, value_enum, default_value_t = PrincipalPointArg::Center)]
    pub principal_point: PrincipalPointArg,
    /// Image files or directories of them (taken sorted by name).
    #[arg(required = true, value_name = "PATH")]
    pub paths: Vec<PathBuf>,
}

/// Runs `follower calibrate`.
pub fn run(args: &CalibrateArgs) -> Result<(), CliError> {
    match &args.command {
        CalibrateCommand::Thesis(a) => {
            refuse_png_plot(&a.common)?;
            thesis(a)
        }
        CalibrateCommand::Intrinsics(a) => {
            refuse_png_plot(&a.common)?;
            intrinsics(a)
        }
        CalibrateCommand::Drive(a) => drive::run(a),
    }
}

/// The PNG plots need the research feature: without it `--plot` is a usage error before any
/// frame is read.
fn refuse_png_plot(common: &CommonArgs) -> Result<(), CliError> {
    if common.plot.is_some() && !cfg!(feature = "research") {
        return Err(CliError::usage(format!(
            "--plot: the PNG plots need the research feature (leave --plot out for the \
             fitted config): {}",
            crate::error::RESEARCH_HINT
        )));
    }
    Ok(())
}

fn setup(common: &CommonArgs) -> Result<Settings, CliError> {
    let overrides = Overrides {
        marker_size_m: common.marker_size,
        ..Overrides::default()
    };
    Ok(Settings::load(common.config.as_deref(), &overrides)?)
}

/// What became of one frame.
struct Detected {
    label: String,
    result: Result<(Detection, usize, usize), String>,
}

/// Detects the marker in every frame, with a progress bar when stderr is a terminal.
fn detect_all(setup: &Settings, frames: &[(String, PathBuf)]) -> Result<Vec<Detected>, CliError> {
    let mut detector = setup.detector()?;
    let bar = if std::io::stderr().is_terminal() {
        let b =
            ProgressBar::with_draw_target(Some(frames.len() as u64), ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template("detecting {bar:30} {pos}/{len} {msg}") {
            b.set_style(style);
        }
        b
    } else {
        ProgressBar::hidden()
    };
    let mut out = Vec::with_capacity(frames.len());
    for (label, path) in frames {
        bar.set_message(label.clone());
        let result = load_gray(path).map_err(|e| e.to_string()).and_then(|f| {
            let view = GrayView::new(&f.data, f.width, f.height).map_err(|e| e.to_string())?;
            detector
                .detect(&view)
                .map(|d| (d, f.width, f.height))
                .ok_or_else(|| "marker not found".to_string())
        });
        out.push(Detected {
            label: label.clone(),
            result,
        });
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(out)
}

/// One CSV row.
struct Row {
    frame: String,
    distance_m: f64,
    bearing_deg: f64,
}

/// Parses the measurements CSV; every bad row is an error naming its line and column.
fn parse_csv(text: &str, origin: &Path) -> Result<Vec<Row>, CliError> {
    const HEADER: [&str; 3] = ["frame", "distance_m", "bearing_deg"];
    let o = origin.display();
    let mut lines = text.lines().enumerate();
    let header: Vec<String> = loop {
        match lines.next() {
            None => {
                return Err(CliError::usage(format!(
                    "{o}: empty: expected the header `frame,distance_m,bearing_deg`"
                )))
            }
            Some((_, l)) if l.trim().is_empty() => continue,
            Some((_, l)) => break l.split(',').map(|c| c.trim().to_lowercase()).collect(),
        }
    };
    if header != HEADER {
        return Err(CliError::usage(format!(
            "{o}: line 1: the header must be `frame,distance_m,bearing_deg`, got `{}`",
            header.join(",")
        )));
    }
    let mut rows = Vec::new();
    let mut problems = Vec::new();
    for (i, line) in lines {
        let n = i + 1;
        if line.trim().is_empty() || line.trim_start().starts_with('#') {
            continue;
        }
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if cells.len() != 3 {
            problems.push(format!(
                "{o}: line {n}: expected 3 columns (frame,distance_m,bearing_deg), got {}",
                cells.len()
            ));
            continue;
        }
        if cells[0].is_empty() {
            problems.push(format!("{o}: line {n}, column 1 (frame): empty"));
            continue;
        }
        let number = |col: usize, name: &str| -> Result<f64, String> {
            cells[col]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    format!(
                        "{o}: line {n}, column {} ({name}): `{}` is not a number",
                        col + 1,
                        cells[col]
                    )
                })
        };
        let d = number(1, "distance_m").and_then(|d| {
            if d > 0.0 {
                Ok(d)
            } else {
                Err(format!(
                    "{o}: line {n}, column 2 (distance_m): must be above 0 metres, got {d}"
                ))
            }
        });
        let b = number(2, "bearing_deg").and_then(|b| {
            if b.abs() < 89.0 {
                Ok(b)
            } else {
                Err(format!(
                    "{o}: line {n}, column 3 (bearing_deg): must be within -89..89 degrees, got {b}"
                ))
            }
        });
        match (d, b) {
            (Ok(distance_m), Ok(bearing_deg)) => rows.push(Row {
                frame: cells[0].to_string(),
                distance_m,
                bearing_deg,
            }),
            (d, b) => problems.extend(d.err().into_iter().chain(b.err())),
        }
    }
    if !problems.is_empty() {
        return Err(CliError::Usage(problems));
    }
    if rows.is_empty() {
        return Err(CliError::usage(format!("{o}: no rows after the header")));
    }
    Ok(rows)
}

fn thesis(args: &ThesisArgs) -> Result<(), CliError> {
    let setup = setup(&args.common)?;
    let text = std::fs::read_to_string(&args.csv)
        .map_err(|e| CliError::usage(format!("{}: cannot read: {e}", args.csv.display())))?;
    let rows = parse_csv(&text, &args.csv)?;
    let base = match &args.frames {
        Some(d) => d.clone(),
        None => args
            .csv
            .parent()
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf),
    };
    let frames: Vec<(String, PathBuf)> = rows
        .iter()
        .map(|r| (r.frame.clone(), base.join(&r.frame)))
        .collect();
    let detected = detect_all(&setup, &frames)?;
    let mut samples = Vec::new();
    let mut skipped = Vec::new();
    for (row, d) in rows.iter().zip(&detected) {
        match &d.result {
            Ok((det, w, h)) => {
                let est = setup.estimator(*w, *h)?;
                let cam = est.camera();
                let dx = cam.undistort_px(det.center_px)[0] - cam.intrinsics.cx;
                samples.push(ThesisSample {
                    label: d.label.clone(),
                    distance_m: row.distance_m,
                    bearing_deg: row.bearing_deg,
                    largest_circle_px: largest_circle_px(det),
                    dx_px: dx,
                });
            }
            Err(e) => skipped.push(format!("{}: {e}", d.label)),
        }
    }
    if samples.len() < 2 {
        return Err(CliError::Runtime(anyhow::anyhow!(
            "only {} of {} frames show the marker, at least 2 are needed{}",
            samples.len(),
            rows.len(),
            skipped_note(&skipped)
        )));
    }
    let fit = fit_thesis(&samples).context("the thesis fit failed")?;
    let text = thesis_report(&fit, rows.len(), &skipped);
    emit(&text, args.common.out_config.as_deref())?;
    #[cfg(feature = "research")]
    if let Some(p) = &args.common.plot {
        plot::thesis(&fit, p).with_context(|| format!("cannot draw {}", p.display()))?;
    }
    Ok(())
}

fn skipped_note(skipped: &[String]) -> String {
    if skipped.is_empty() {
        String::new()
    } else {
        format!(" (skipped: {})", skipped.join("; "))
    }
}

fn thesis_report(fit: &ThesisFit, total: usize, skipped: &[String]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# follower calibrate thesis: {} of {total} frames used",
        fit.residuals.len()
    );
    for k in skipped {
        let _ = writeln!(s, "# skipped {k}");
    }
    let _ = writeln!(
        s,
        "# {:<16} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8}",
        "frame", "d_px", "dx_px", "D_m", "k/d_m", "err_m", "bear", "atan", "err", "table*"
    );
    for r in &fit.residuals {
        let table = r
            .table_bearing_deg
            .map_or_else(|| "-".to_string(), |t| format!("{t:.2}"));
        let _ = writeln!(
            s,
            "# {:<16} {:>8.2} {:>8.1} {:>8.3} {:>8.3} {:>+8.3} {:>8.2} {:>8.2} {:>+8.2} {:>8}",
            r.label,
            r.largest_circle_px,
            r.dx_px,
            r.distance_m,
            r.fitted_distance_m,
            r.fitted_distance_m - r.distance_m,
            r.bearing_deg,
            r.atan_bearing_deg,
            r.atan_bearing_deg - r.bearing_deg,
            table
        );
    }
    let _ = writeln!(
        s,
        "# distance D = k / d: k = {:.4} px*m; error mean {:.4} m ({:.2} %), max {:.4} m ({:.2} %)",
        fit.model.k_px_m,
        fit.distance_error_m.mean_abs,
        fit.distance_error_pct.mean_abs,
        fit.distance_error_m.max_abs,
        fit.distance_error_pct.max_abs
    );
    let _ = writeln!(
        s,
        "# bearing atan(dx / fx): fx = {:.2} px; error mean {:.3} deg, max {:.3} deg",
        fit.fx_px, fit.atan_error_deg.mean_abs, fit.atan_error_deg.max_abs
    );
    match fit.table_error_deg {
        Some(e) => {
            let _ = writeln!(
                s,
                "# bearing table (*leave-one-out: each bearing predicted without its own \
                 point): error mean {:.3} deg, max {:.3} deg",
                e.mean_abs, e.max_abs
            );
        }
        None => {
            let _ = writeln!(
                s,
                "# bearing table: too few bearings for a leave-one-out check"
            );
        }
    }
    let _ = writeln!(
        s,
        "# camera.fx from the bearings: {:.2} (for [camera] when the intrinsics are not calibrated)",
        fit.fx_px
    );
    let _ = writeln!(
        s,
        "[pose]\nmodel = \"thesis\"\nk_px_m = {}",
        fit.model.k_px_m
    );
    let pts = fit
        .model
        .bearing_table
        .as_ref()
        .map(|t| t.points().to_vec())
        .unwrap_or_default();
    let list: Vec<String> = pts
        .iter()
        .map(|p| format!("[{}, {}]", toml_f(p[0]), toml_f(p[1])))
        .collect();
    let _ = writeln!(s, "bearing_table = [{}]", list.join(", "));
    s
}

/// A float as TOML writes it (always with a decimal point or exponent).
fn toml_f(v: f64) -> String {
    toml::Value::Float(v).to_string()
}

/// Prints `text` on stdout and writes it to `out` when given.
fn emit(text: &str, out: Option<&Path>) -> Result<(), CliError> {
    let mut stdout = std::io::stdout().lock();
    match stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush())
    {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => return Err(CliError::OutputClosed),
        Err(e) => {
            return Err(CliError::Runtime(
                anyhow::Error::new(e).context("cannot write stdout"),
            ))
        }
        Ok(()) => {}
    }
    if let Some(p) = out {
        std::fs::write(p, text).with_context(|| format!("cannot write {}", p.display()))?;
    }
    Ok(())
}

fn intrinsics(args: &IntrinsicsArgs) -> Result<(), CliError> {
    let setup = setup(&args.common)?;
    let inputs = expand(&args.paths)?;
    let mut skipped = Vec::new();
    let mut frames = Vec::new();
    for i in inputs {
        match i {
            Input::File(p) => frames.push((frame_name(&p), p)),
            Input::Unlisted { path, error } => {
                skipped.push(format!("{}: {error}", path.display()));
            }
        }
    }
    let detected = detect_all(&setup, &frames)?;
    let mut views = Vec::new();
    let mut size: Option<(usize, usize)> = None;
    for d in detected {
        match d.result {
            Ok((det, w, h)) => {
                if let Some((w0, h0)) = size {
                    if (w0, h0) != (w, h) {
                        return Err(CliError::usage(format!(
                            "{}: {w}x{h}, but the first frame is {w0}x{h0}: all frames must \
                             come from one camera mode",
                            d.label
                        )));
                    }
                }
                size = Some((w, h));
                let mut c = [[0.0; 2]; 4];
                let mut all = true;
                for r in Role::ALL {
                    match det.circle(r) {
                        Some(o) => c[r.index()] = o.center,
                        None => all = false,
                    }
                }
                if all {
                    views.push(MarkerView {
                        label: d.label,
                        centers_px: c,
                    });
                } else {
                    skipped.push(format!("{}: fewer than four circles seen", d.label));
                }
            }
            Err(e) => skipped.push(format!("{}: {e}", d.label)),
        }
    }
    let Some((width, height)) = size else {
        return Err(CliError::Runtime(anyhow::anyhow!(
            "no frame shows the marker{}",
            skipped_note(&skipped)
        )));
    };
    let opts = IntrinsicsOptions {
        width,
        height,
        marker_size_m: setup.marker_size_m,
        distortion: match args.distortion {
            DistortionArg::None => Distortion::None,
            DistortionArg::K1 => Distortion::K1,
            DistortionArg::K1k2 => Distortion::K1K2,
        },
        principal_point: match args.principal_point {
            PrincipalPointArg::Center => PrincipalPoint::Centre,
            PrincipalPointArg::Free => PrincipalPoint::Free,
        },
    };
    let fit = calibrate_intrinsics(&views, &opts).map_err(|e| {
        CliError::Runtime(anyhow::Error::new(e).context(format!(
            "calibration from {} views failed{}",
            views.len(),
            skipped_note(&skipped)
        )))
    })?;
    let text = intrinsics_report(&fit, &opts, frames.len(), &skipped);
    emit(&text, args.common.out_config.as_deref())?;
    #[cfg(feature = "research")]
    if let Some(p) = &args.common.plot {
        plot::intrinsics(&fit, p).with_context(|| format!("cannot draw {}", p.display()))?;
    }
    Ok(())
}

fn intrinsics_report(
    fit: &IntrinsicsFit,
    opts: &IntrinsicsOptions,
    total: usize,
    skipped: &[String],
) -> String {
    let mut s = String::new();
    let k = fit.camera.intrinsics;
    let c = fit.closed_form;
    let _ = writeln!(
        s,
        "# follower calibrate intrinsics: {} of {total} frames used ({}x{}, marker {} m, \
         distortion {:?}, principal point {:?})",
        fit.views.len(),
        opts.width,
        opts.height,
        opts.marker_size_m,
        opts.distortion,
        opts.principal_point
    );
    for k in skipped {
        let _ = writeln!(s, "# skipped {k}");
    }
    let _ = writeln!(
        s,
        "# closed form (Zhang): fx {:.2} fy {:.2} cx {:.2} cy {:.2}",
        c.fx, c.fy, c.cx, c.cy
    );
    let _ = writeln!(
        s,
        "# refined ({} iterations): RMS reprojection error {:.4} px over {} centres",
        fit.iterations,
        fit.rms_px,
        4 * fit.views.len()
    );
    match fit.sigma {
        Some(u) => {
            let _ = writeln!(
                s,
                "# 1-sigma (from the Jacobian; noise only, not detector bias): fx {:.2} fy {:.2} \
                 cx {:.2} cy {:.2} k1 {:.4} k2 {:.4}",
                u.fx, u.fy, u.cx, u.cy, u.k1, u.k2
            );
        }
        None => {
            let _ = writeln!(s, "# no uncertainty: as many parameters as measurements");
        }
    }
    let _ = writeln!(
        s,
        "# {:<16} {:>8} {:>10} {:>8} {:>8}",
        "frame", "tilt_deg", "distance_m", "rms_px", "max_px"
    );
    for v in &fit.views {
        let max = v
            .residuals_px
            .iter()
            .map(|e| e[0].hypot(e[1]))
            .fold(0.0, f64::max);
        let _ = writeln!(
            s,
            "# {:<16} {:>8.1} {:>10.3} {:>8.4} {:>8.4}",
            v.label,
            v.tilt_deg,
            v.pose.distance_m(),
            v.rms_px,
            max
        );
    }
    let _ = writeln!(
        s,
        "[camera]\nwidth = {}\nheight = {}\nfx = {}\nfy = {}\ncx = {}\ncy = {}\nk1 = {}\nk2 = {}",
        opts.width,
        opts.height,
        toml_f(round(k.fx, 3)),
        toml_f(round(k.fy, 3)),
        toml_f(round(k.cx, 3)),
        toml_f(round(k.cy, 3)),
        toml_f(round(fit.camera.k1, 6)),
        toml_f(round(fit.camera.k2, 6))
    );
    s
}

fn round(v: f64, digits: i32) -> f64 {
    let p = 10f64.powi(digits);
    (v * p).round() / p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_errors_name_line_and_column() {
        let p = Path::new("m.csv");
        let ok = parse_csv(
            "frame,distance_m,bearing_deg\na.png,0.5,-3\n\n# note\nb.png, 0.6 ,4\n",
            p,
        )
        .unwrap();
        assert_eq!(ok.len(), 2);
        assert_eq!(
            (ok[1].frame.as_str(), ok[1].distance_m, ok[1].bearing_deg),
            ("b.png", 0.6, 4.0)
        );
        let Err(CliError::Usage(lines)) = parse_csv(
            "frame,distance_m,bearing_deg\na.png,x,3\nb.png,0.5,95\nc.png,1\n",
            p,
        ) else {
            panic!("accepted")
        };
        assert_eq!(lines.len(), 3, "{lines:?}");
        assert!(
            lines[0].contains("line 2, column 2 (distance_m)"),
            "{lines:?}"
        );
        assert!(
            lines[1].contains("line 3, column 3 (bearing_deg)"),
            "{lines:?}"
        );
        assert!(lines[2].contains("line 4: expected 3 columns"), "{lines:?}");
        assert!(parse_csv("frame,dist,bearing\n", p).is_err());
        assert!(parse_csv("", p).is_err());
        assert!(parse_csv("frame,distance_m,bearing_deg\n", p).is_err());
        assert!(parse_csv("frame,distance_m,bearing_deg\na.png,-1,0\n", p).is_err());
    }
}
