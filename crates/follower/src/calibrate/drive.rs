//! `follower calibrate drive`: the robot's motors measured with the camera (docs/calibration.md,
//! "Drive").
//!
//! With the printed marker fixed in front of the robot, the robot drives short bursts
//! (forward at rising duties, turns in place, one wheel alone; [`plan`]), each followed by
//! the same duty reversed so the robot comes back, while the camera watches the marker
//! through the detector and the pose estimator. A static marker's distance and bearing
//! change only because the robot moves, so the series of them gives each wheel's speed per
//! duty, its deadband, the motor lag and delay, and the wheel base ([`fit`]). The report
//! goes to stdout as TOML: the figures as `#` comments, then a `[motors]` fragment
//! (`min_duty`, `max_wheel_speed_m_s`, `wheel_base_m`, `lag_s`); `--plot` draws the observed
//! and fitted series (SVG), `--json` writes the whole result.
//!
//! The robot is behind [`DriveRig`]: [`rig::CameraRig`] opens the camera and the motors as
//! `follower run` does (the `[motors]` board behind the `MotorGuard` with its dead-man, the
//! camera of `--source`); with `--dry-run`, `sim_rig::SimRig` (research builds) drives
//! follower-sim's robot and renders the static marker from its camera for the same detector
//! and pose. The motors are stopped on every way out: the end, an error, a tripped limit
//! (which ends the burst), SIGINT/SIGTERM.

pub mod fit;
mod plan;
mod rig;
#[cfg(feature = "research")]
mod sim_rig;
pub(super) mod svg;

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;
use serde::Serialize;

use crate::error::CliError;
use fit::{DriveFit, DriveModel, FitOptions, Sample};
use follower_runtime::{Overrides, Settings};
use plan::{Burst, Limits, PlanOptions, Recording};

/// A robot the calibration can drive and watch.
pub trait DriveRig {
    /// The rig's time, seconds.
    fn now(&self) -> f64;
    /// Sends duty (left, right; -1..=1) to the motors; returns when it was sent. Called at
    /// least once per frame, so it also feeds the motors' dead-man.
    fn send(&mut self, duty: [f64; 2]) -> anyhow::Result<f64>;
    /// Waits for the next camera frame and what perception saw in it.
    fn next_frame(&mut self) -> anyhow::Result<Frame>;
    /// Stops the motors.
    fn stop(&mut self) -> anyhow::Result<()>;
    /// True once the run has been asked to end (a signal).
    fn interrupted(&self) -> bool {
        false
    }
}

/// What perception saw of the marker.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Sighting {
    /// Camera to marker centre, metres.
    pub distance_m: f64,
    /// Bearing, degrees, positive right.
    pub bearing_deg: f64,
    /// Elevation, degrees, positive up.
    pub elevation_deg: f64,
}

/// One camera frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Frame {
    /// When it was taken, seconds (the rig's time).
    pub t_s: f64,
    /// The marker, if found.
    pub seen: Option<Sighting>,
}

impl Frame {
    /// The frame as the fit's sample: the horizontal range and the bearing.
    pub fn sample(&self) -> Option<Sample> {
        self.seen.map(|s| Sample {
            t_s: self.t_s,
            range_m: s.distance_m * s.elevation_deg.to_radians().cos(),
            bearing_deg: s.bearing_deg,
        })
    }
}

/// `follower calibrate drive`.
#[derive(Debug, Args)]
pub struct DriveArgs {
    /// Configuration file (TOML): the camera, the marker, the detector and `[motors]` (the
    /// board, max_duty, the dead-man timeout).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Side of the marker's white square as printed, metres [default: marker.size_m of
    /// --config, else 0.096].
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub marker_size: Option<f64>,
    /// Camera: `v4l:/dev/videoN`, `picam` or `frames:DIR`.
    #[arg(long, value_name = "SRC", default_value = follower_runtime::daemon::DEFAULT_SOURCE)]
    pub source: String,
    /// How far the camera sits ahead of the wheel axle, metres (with --dry-run the simulated
    /// robot's own, `camera_forward_m` of --robot).
    #[arg(
        long,
        value_name = "M",
        default_value_t = 0.08,
        allow_negative_numbers = true
    )]
    pub camera_forward: f64,
    /// The marker never comes nearer than this, metres.
    #[arg(
        long,
        value_name = "M",
        default_value_t = 0.5,
        allow_negative_numbers = true
    )]
    pub min_distance: f64,
    /// The robot never moves further than this from its start, metres.
    #[arg(
        long,
        value_name = "M",
        default_value_t = 0.3,
        allow_negative_numbers = true
    )]
    pub max_travel: f64,
    /// Also write the config fragment to this file.
    #[arg(long, value_name = "FILE")]
    pub out_config: Option<PathBuf>,
    /// Draw the observed and fitted distance and bearing into this SVG file.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
    /// Write the result (model, uncertainties, bursts; with --dry-run the simulated robot)
    /// as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Drive a simulated robot instead of the motors and the camera (builds with the
    /// research feature).
    #[arg(long)]
    pub dry_run: bool,
    /// The simulated robot.
    #[command(flatten)]
    pub robot: SimRobotArgs,
}

/// The simulated robot of `--dry-run`: a `[robot]` table with the scenario files' keys
/// (docs/simulation.md), then the flags; unset values are follower-sim's defaults, the wheel
/// base and top speed `[motors]`'.
#[derive(Debug, Default, Args)]
pub struct SimRobotArgs {
    /// A TOML file with a `[robot]` table (the scenario files' robot keys).
    #[arg(long, value_name = "FILE", requires = "dry_run")]
    pub robot: Option<PathBuf>,
    /// Wheel base, metres.
    #[arg(long, value_name = "M", requires = "dry_run")]
    pub robot_wheel_base: Option<f64>,
    /// Wheel speed at full duty, m/s.
    #[arg(long, value_name = "M_S", requires = "dry_run")]
    pub robot_max_speed: Option<f64>,
    /// Motor time constant, seconds.
    #[arg(long, value_name = "S", requires = "dry_run")]
    pub robot_lag: Option<f64>,
    /// Command latency, frames.
    #[arg(long, value_name = "N", requires = "dry_run")]
    pub robot_latency_frames: Option<usize>,
    /// Motor deadband, duty.
    #[arg(long, value_name = "DUTY", requires = "dry_run")]
    pub robot_deadband: Option<f64>,
    /// Per-wheel speed gain, `LEFT,RIGHT`.
    #[arg(long, value_name = "L,R", value_delimiter = ',', requires = "dry_run")]
    pub robot_gain: Option<Vec<f64>>,
    /// Relative wheel-speed noise (standard deviation).
    #[arg(long, value_name = "SD", requires = "dry_run")]
    pub robot_noise: Option<f64>,
    /// Distance from the camera to the simulated marker, metres.
    #[arg(long, value_name = "M", default_value_t = 1.2, requires = "dry_run")]
    pub marker_distance: f64,
    /// Simulated camera frame rate.
    #[arg(long, value_name = "FPS", default_value_t = 30.0, requires = "dry_run")]
    pub fps: f64,
    /// Seed of the wheel noise and the camera noise.
    #[arg(long, value_name = "S", default_value_t = 1, requires = "dry_run")]
    pub seed: u64,
}

/// The simulated robot's parameters as the fit reports its own (dry-run only).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Simulated {
    /// Wheel speed at duty 1 (left, right), m/s.
    pub top_speed_m_s: [f64; 2],
    /// Deadband, duty.
    pub deadband: f64,
    /// Motor time constant, seconds.
    pub lag_s: f64,
    /// Command latency, seconds.
    pub delay_s: f64,
    /// Wheel base, metres.
    pub wheel_base_m: f64,
    /// Relative wheel-speed noise.
    pub speed_noise: f64,
}

/// What `--json` writes.
#[derive(Debug, Serialize)]
struct JsonReport<'a> {
    model: DriveModel,
    /// Speed at duty 1 (left, right), m/s.
    top_speed_m_s: [f64; 2],
    fit: &'a DriveFit,
    bursts: &'a [Burst],
    simulated: Option<Simulated>,
}

fn check_args(args: &DriveArgs) -> Result<(), CliError> {
    let mut problems = Vec::new();
    let mut within = |flag: &str, v: f64, lo: f64, hi: f64| {
        if !(v.is_finite() && (lo..=hi).contains(&v)) {
            problems.push(format!("{flag}: must be in {lo}..={hi}, got {v}"));
        }
    };
    within("--camera-forward", args.camera_forward, -0.5, 0.5);
    within("--min-distance", args.min_distance, 0.2, 3.0);
    within("--max-travel", args.max_travel, 0.05, 1.0);
    within("--marker-distance", args.robot.marker_distance, 0.3, 5.0);
    within("--fps", args.robot.fps, 5.0, 120.0);
    if let Some(g) = &args.robot.robot_gain {
        if g.len() != 2 {
            problems.push(format!(
                "--robot-gain: two gains are needed, LEFT,RIGHT; got {}",
                g.len()
            ));
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(CliError::Usage(problems))
    }
}

/// Runs `follower calibrate drive`.
pub fn run(args: &DriveArgs) -> Result<(), CliError> {
    check_args(args)?;
    let overrides = Overrides {
        marker_size_m: args.marker_size,
        ..Overrides::default()
    };
    let setup = Settings::load(args.config.as_deref(), &overrides)?;
    let limits = Limits {
        min_distance_m: args.min_distance,
        max_travel_m: args.max_travel,
        max_bearing_deg: 15.0,
        lost_s: 0.3,
        max_duty: setup.motors.max_duty,
    };
    if args.dry_run {
        #[cfg(feature = "research")]
        {
            let (mut rig, simulated) = sim_rig::SimRig::from_args(&setup, &args.robot)?;
            let opts = PlanOptions::new(limits, rig.camera_forward_m());
            return calibrate(&mut rig, &opts, args, Some(simulated));
        }
        #[cfg(not(feature = "research"))]
        return Err(CliError::usage(format!(
            "--dry-run: the simulated robot needs the research feature: {}",
            crate::error::RESEARCH_HINT
        )));
    }
    let mut rig = rig::CameraRig::open(&setup, &args.source)?;
    let opts = PlanOptions::new(limits, args.camera_forward);
    calibrate(&mut rig, &opts, args, None)
}

/// Drives the plan, stops the motors, fits and reports.
fn calibrate(
    rig: &mut dyn DriveRig,
    opts: &PlanOptions,
    args: &DriveArgs,
    simulated: Option<Simulated>,
) -> Result<(), CliError> {
    let mut count = 0;
    let recording = plan::run(rig, opts, &mut |b| {
        count += 1;
        eprintln!(
            "burst {count:>2} {:<8} duty {:+.2} {:+.2} for {:.2} s: travel {:+.3} m, bearing \
             {:+.2} deg{}",
            format!("{:?}", b.kind).to_lowercase(),
            b.duty[0],
            b.duty[1],
            b.out_s,
            b.travel_m,
            b.bearing_change_deg,
            b.cut_short
                .map_or(String::new(), |w| format!(" (cut short: {w})"))
        );
    });
    let stopped = rig.stop();
    let recording = recording.context("calibration stopped, motors stopped")?;
    stopped.context("cannot stop the motors")?;
    let segments = recording.segments();
    let initial = recording.estimate.unwrap_or(DriveModel {
        slope_m_s: [0.5; 2],
        deadband: [0.0; 2],
        lag_s: 0.1,
        delay_s: 0.03,
        wheel_base_m: 0.15,
    });
    let fit_opts = FitOptions {
        camera_forward_m: opts.camera_forward_m,
        range_sigma_m: recording.rest_sigma[0],
        bearing_sigma_deg: recording.rest_sigma[1],
    };
    let fit = fit::fit(&segments, &initial, &fit_opts)
        .map_err(|e| CliError::Runtime(anyhow::Error::new(e).context("the fit failed")))?;
    let text = report(&fit, &recording, opts, simulated.as_ref());
    super::emit(&text, args.out_config.as_deref())?;
    if let Some(p) = &args.json {
        let m = fit.model;
        let j = JsonReport {
            model: m,
            top_speed_m_s: [m.wheel_speed(0, 1.0), m.wheel_speed(1, 1.0)],
            fit: &fit,
            bursts: &recording.bursts,
            simulated,
        };
        let text = serde_json::to_string_pretty(&j).context("cannot encode the JSON")?;
        std::fs::write(p, text + "\n").with_context(|| format!("cannot write {}", p.display()))?;
    }
    if let Some(p) = &args.plot {
        let svg = svg::plot(&fit, &segments, opts.camera_forward_m);
        std::fs::write(p, svg).with_context(|| format!("cannot write {}", p.display()))?;
    }
    Ok(())
}

/// A value rounded for the fragment, as TOML writes it.
fn toml_round(v: f64, digits: i32) -> String {
    super::toml_f(super::round(v, digits))
}

/// The report: the figures as comments, then the `[motors]` fragment.
fn report(
    fit: &DriveFit,
    rec: &Recording,
    opts: &PlanOptions,
    simulated: Option<&Simulated>,
) -> String {
    let m = &fit.model;
    let s = &fit.sigma;
    let max_duty = opts.limits.max_duty;
    let mut out = String::new();
    let start = rec.starts.first();
    let _ = writeln!(
        out,
        "# follower calibrate drive: {} bursts, {} frames with the marker of {} ({})",
        rec.bursts.len(),
        fit.samples,
        rec.frames.len(),
        start.map_or_else(
            || "no start".to_string(),
            |s| format!(
                "marker at {:.2} m, {:+.1} deg at the start",
                s.range_m, s.bearing_deg
            )
        )
    );
    let _ = writeln!(
        out,
        "# {:<8} {:>6} {:>6} {:>6} {:>9} {:>9}  note",
        "burst", "left", "right", "s", "travel_m", "turn_deg"
    );
    for b in &rec.bursts {
        let _ = writeln!(
            out,
            "# {:<8} {:>+6.2} {:>+6.2} {:>6.2} {:>+9.3} {:>+9.2}  {}",
            format!("{:?}", b.kind).to_lowercase(),
            b.duty[0],
            b.duty[1],
            b.out_s,
            b.travel_m,
            b.bearing_change_deg,
            b.cut_short.unwrap_or("")
        );
    }
    let _ = writeln!(
        out,
        "# {:<6} {:>16} {:>16} {:>18}",
        "wheel", "m/s per duty", "deadband", "speed at max_duty"
    );
    for (side, name) in ["left", "right"].iter().enumerate() {
        let _ = writeln!(
            out,
            "# {:<6} {:>9.4} ±{:<6.4} {:>9.4} ±{:<6.4} {:>18.4}",
            name,
            m.slope_m_s[side],
            s[side],
            m.deadband[side],
            s[2 + side],
            m.wheel_speed(side, max_duty)
        );
    }
    let (l, r) = (m.wheel_speed(0, max_duty), m.wheel_speed(1, max_duty));
    let _ = writeln!(
        out,
        "# the {} wheel is {:.1} % faster at max_duty {max_duty}",
        if r > l { "right" } else { "left" },
        (l.max(r) / l.min(r).max(1e-9) - 1.0) * 100.0
    );
    let _ = writeln!(
        out,
        "# lag (first-order time constant) {:.4} ±{:.4} s; pure delay (command to the camera's \
         view of the motion, the frame's latency included) {:.4} ±{:.4} s",
        m.lag_s, s[4], m.delay_s, s[5]
    );
    let _ = writeln!(
        out,
        "# wheel base {:.4} ±{:.4} m (camera {:.3} m ahead of the axle)",
        m.wheel_base_m, s[6], opts.camera_forward_m
    );
    let _ = writeln!(
        out,
        "# residuals: range {:.2} mm RMS, bearing {:.3} deg RMS ({} iterations)",
        fit.rms_range_m * 1e3,
        fit.rms_bearing_deg,
        fit.iterations
    );
    if let Some(t) = simulated {
        let _ = writeln!(
            out,
            "# simulated robot: top speed {:.4} / {:.4} m/s, deadband {:.4}, lag {:.4} s, \
             delay {:.4} s, wheel base {:.4} m, noise {}",
            t.top_speed_m_s[0],
            t.top_speed_m_s[1],
            t.deadband,
            t.lag_s,
            t.delay_s,
            t.wheel_base_m,
            t.speed_noise
        );
    }
    let _ = writeln!(
        out,
        "# min_duty: the larger deadband (both wheels move at the smallest command); \
         max_wheel_speed_m_s: the slower wheel at max_duty (what both can reach)"
    );
    let _ = writeln!(out, "[motors]");
    let _ = writeln!(
        out,
        "min_duty = {}",
        toml_round(m.deadband[0].max(m.deadband[1]), 3)
    );
    let _ = writeln!(out, "max_wheel_speed_m_s = {}", toml_round(l.min(r), 3));
    let _ = writeln!(out, "wheel_base_m = {}", toml_round(m.wheel_base_m, 3));
    let _ = writeln!(out, "lag_s = {}", toml_round(m.lag_s, 3));
    out
}
