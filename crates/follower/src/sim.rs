//! `follower sim`: the closed-loop simulator (docs/simulation.md).
//!
//! A scenario (built in, or a TOML file: `docs/simulation.md`) moves the marker along a path;
//! a simulated differential-drive robot (`follower_sim::robot`) carries the camera. Each
//! frame period of simulated time, the robot's camera view is rendered with the scene
//! renderer and run through the very pipeline `follower step` runs (`follower_runtime::pipeline::lockstep`) —
//! perception on the tracker's window, `guidance.observe`, `guidance.cycle`, the motor
//! shaper — with time taken from the frame's timestamp, never the wall clock; the shaped duty
//! then drives the simulated motors for the next period. At the end it prints one JSON
//! object with the metrics of `follower_sim::metrics` (the contract's fields first: docs/cli.md), and with
//! `--out DIR` writes `metrics.json`, `trajectory.png` (top-down plot) and `trace.jsonl`
//! (one line per frame). Everything is deterministic from the scenario's seed.

mod plot;
pub mod population;

use std::fs;
use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::Context;
use follower_scene::Camera;
use follower_sim::closed_loop::{ClosedLoop, Truth};
use follower_sim::metrics::{Metrics, MetricsRecorder, Sample};
use follower_sim::scenario::{Scenario, BUILTIN, DEFAULT_SCENARIO};
use serde::Serialize;

use crate::cli::SimArgs;
use crate::error::CliError;
use crate::output::round;
use follower_runtime::live::{Faults, Live, Overlay, Shot, Telemetry};
use follower_runtime::pipeline::{lockstep_windowed, Guidance, Perception};
use follower_runtime::Settings;

/// The default simulated camera size (the project's 640 x 480).
const DEFAULT_SIZE: (usize, usize) = (640, 480);

/// One line of `trace.jsonl`.
#[derive(Debug, Serialize)]
pub struct TraceLine {
    /// Simulated time, seconds.
    pub t_s: f64,
    /// Robot axle midpoint (x, y), metres, and heading, degrees.
    pub robot: [Option<f64>; 3],
    /// Marker centre (x, y), metres.
    pub marker: [Option<f64>; 2],
    /// True camera-to-marker distance, metres.
    pub distance_m: Option<f64>,
    /// True bearing, degrees.
    pub bearing_deg: Option<f64>,
    /// In view (occluded or not).
    pub in_view: bool,
    /// Hidden by an occlusion.
    pub occluded: bool,
    /// Detected in this frame.
    pub detected: bool,
    /// Tracked (the bridge's `found`).
    pub found: bool,
    /// Tracked distance, metres.
    pub est_distance_m: Option<f64>,
    /// Tracked bearing, degrees.
    pub est_bearing_deg: Option<f64>,
    /// The controller's mode.
    pub mode: &'static str,
    /// Shaped left duty.
    pub left: f64,
    /// Shaped right duty.
    pub right: f64,
}

/// A finished run.
pub struct Run {
    /// The metrics.
    pub metrics: Metrics,
    /// One line per frame.
    pub trace: Vec<TraceLine>,
    /// Robot path (x, y).
    pub robot_path: Vec<(f64, f64)>,
    /// Marker path (x, y, visible).
    pub marker_path: Vec<(f64, f64, bool)>,
    /// Time between frames, seconds.
    pub dt_s: f64,
    /// Wall-clock cost per frame: rendering, perception (medians, milliseconds).
    pub median_ms: (f64, f64),
}

/// The scenario named (built in) or at a path; the default one when `None`.
pub fn load_scenario(arg: Option<&str>) -> Result<Scenario, CliError> {
    let arg = arg.unwrap_or(DEFAULT_SCENARIO);
    if BUILTIN.iter().any(|(n, _)| *n == arg) {
        return Scenario::builtin(arg).map_err(CliError::usage);
    }
    let path = Path::new(arg);
    if !path.is_file() {
        return Err(CliError::usage(format!(
            "--scenario {arg}: neither a built-in scenario ({}) nor a file",
            BUILTIN.map(|(n, _)| n).join(", ")
        )));
    }
    let text = fs::read_to_string(path)
        .map_err(|e| CliError::usage(format!("--scenario {}: {e}", path.display())))?;
    let name = path.file_stem().map_or_else(
        || "scenario".to_string(),
        |s| s.to_string_lossy().into_owned(),
    );
    Scenario::from_toml(&text, &name)
        .map_err(|e| CliError::usage(format!("--scenario {}: {e}", path.display())))
}

/// The simulated camera: the configuration's intrinsics (and size, when `[camera]` gives
/// one), else 640 x 480 with f = 604 and the principal point at the centre.
pub fn camera(setup: &Settings) -> Camera {
    let (w, h) = setup.camera_size.unwrap_or(DEFAULT_SIZE);
    let k = setup.intrinsics(w, h);
    Camera {
        width: w,
        height: h,
        fx: k.fx,
        fy: k.fy,
        cx: k.cx,
        cy: k.cy,
    }
}

fn median(v: &mut [f64]) -> f64 {
    follower_core::stats::summarize(v).map_or(0.0, |s| s.median)
}

fn sample(truth: &Truth, dt_s: f64, tracked: bool, detected: bool) -> Sample {
    Sample {
        t_s: truth.t_s,
        dt_s,
        distance_m: truth.distance_m,
        bearing_deg: truth.bearing_deg,
        in_view: truth.in_view,
        occluded: truth.occluded,
        tracked,
        detected,
        robot_speed_m_s: truth.robot_speed_m_s,
    }
}

/// Simulates `scenario` with `setup`'s camera, detector, tracker, controller and motors.
pub fn simulate(setup: &Settings, scenario: Scenario) -> Result<Run, CliError> {
    simulate_live(setup, scenario, None)
}

/// The live view's part of one simulated frame: the snapshot and (while watched) the frame
/// published into `live`, with the operator's STOP applied to `duty` (a stop, and the shaper
/// ramping from zero again after RESUME).
struct LiveFrame<'a> {
    image: &'a follower_scene::GrayImage,
    frame: u64,
    t: Duration,
    look: &'a follower_runtime::pipeline::Look,
    region: Option<follower_control::Region>,
    prediction: Option<follower_control::TrackEstimate>,
    cycle: &'a follower_runtime::pipeline::Cycle,
}

fn publish_live(
    live: &Live,
    f: &LiveFrame<'_>,
    setup: &Settings,
    shaper: &mut follower_motor::shaping::Shaper,
    duty: &mut follower_motor::DifferentialCommand,
    rate: &mut follower_runtime::live::FrameRate,
) {
    if live.stop_requested() {
        shaper.force_stop(f.t);
        *duty = follower_motor::DifferentialCommand::STOP;
    }
    let overlay = Overlay::new(
        f.frame,
        (f.image.width, f.image.height),
        f.look,
        f.region,
        f.prediction,
    );
    if live.wants_frame(f.t) {
        live.publish_frame(Shot {
            data: f.image.data.clone(),
            jpeg: Vec::new(),
            overlay: overlay.clone(),
        });
    }
    let track = f.cycle.track;
    live.publish(Telemetry {
        t_s: f.t.as_secs_f64(),
        found: track.is_some(),
        distance_m: track.map(|e| e.distance_m),
        bearing_deg: track.map(|e| e.bearing_deg),
        detected: f.look.seen.is_some(),
        tracked: f.cycle.state.name(),
        mode: f.cycle.control.mode.name(),
        left: duty.left(),
        right: duty.right(),
        stopped: live.stop_requested(),
        fps: rate.update(f.t, f.frame + 1),
        // Simulated time: perception and the command share the frame's instant.
        latency_us: Some(f.look.latency_us),
        follow_distance_m: setup.control.follow_distance_m,
        min_distance_m: setup.control.min_distance_m,
        faults: Faults::default(),
        viewers: live.viewers(),
        overlay,
    });
}

/// [`simulate`], publishing each frame into `live` (when given) at real time: the live
/// view of `follower sim --web`.
pub fn simulate_live(
    setup: &Settings,
    scenario: Scenario,
    live: Option<&Live>,
) -> Result<Run, CliError> {
    let params = scenario.robot_params(setup.motors.wheel_base_m, setup.motors.max_wheel_speed_m_s);
    let settle_s = scenario.settle_s();
    let name = scenario.name.clone();
    let mut world = ClosedLoop::new(scenario, params, camera(setup), setup.marker_size_m)
        .map_err(CliError::usage)?;
    let mut perception = Perception::new(setup)?;
    let mut guidance = Guidance::new(setup)?;
    let mut shaper = guidance.shaper();
    let mut recorder = MetricsRecorder::new(
        setup.control.follow_distance_m,
        setup.control.min_distance_m,
        settle_s,
    );
    let (mut render_ms, mut look_ms) = (Vec::new(), Vec::new());
    let (mut trace, mut robot_path, mut marker_path) = (Vec::new(), Vec::new(), Vec::new());
    let wall = Instant::now();
    let mut rate = follower_runtime::live::FrameRate::default();
    let mut frame = 0u64;
    while !world.done() {
        let started = Instant::now();
        let (image, truth) = world.render();
        render_ms.push(started.elapsed().as_secs_f64() * 1e3);
        let t = Duration::from_micros(world.t_us());
        let view = image.view();
        let started = Instant::now();
        let prediction = live.and_then(|_| guidance.tracker_mut().estimate(t));
        let (look, region, cycle, mut duty) =
            lockstep_windowed(&mut perception, &mut guidance, &mut shaper, &view, t)?;
        look_ms.push(started.elapsed().as_secs_f64() * 1e3);
        if let Some(live) = live {
            let f = LiveFrame {
                image: &image,
                frame,
                t,
                look: &look,
                region,
                prediction,
                cycle: &cycle,
            };
            publish_live(live, &f, setup, &mut shaper, &mut duty, &mut rate);
            // Real time, so that the page shows the robot as it would move.
            if let Some(ahead) = t.checked_sub(wall.elapsed()) {
                std::thread::sleep(ahead);
            }
        }
        frame += 1;
        let tracked = cycle.track.is_some();
        let detected = look.seen.is_some();
        recorder.record(&sample(&truth, world.dt_s(), tracked, detected));
        let r = truth.robot;
        let m = truth.marker.position;
        robot_path.push((r.x, r.y));
        marker_path.push((m[0], m[1], truth.visible()));
        trace.push(TraceLine {
            t_s: round(truth.t_s, 4).unwrap_or(0.0),
            robot: [
                round(r.x, 4),
                round(r.y, 4),
                round(r.heading_rad.to_degrees(), 2),
            ],
            marker: [round(m[0], 4), round(m[1], 4)],
            distance_m: round(truth.distance_m, 4),
            bearing_deg: round(truth.bearing_deg, 3),
            in_view: truth.in_view,
            occluded: truth.occluded,
            detected,
            found: tracked,
            est_distance_m: cycle.track.and_then(|e| round(e.distance_m, 4)),
            est_bearing_deg: cycle.track.and_then(|e| round(e.bearing_deg, 3)),
            mode: cycle.control.mode.name(),
            left: round(duty.left(), 4).unwrap_or(0.0),
            right: round(duty.right(), 4).unwrap_or(0.0),
        });
        world.advance(duty.left(), duty.right());
    }
    Ok(Run {
        dt_s: world.dt_s(),
        metrics: recorder.finish(&name),
        trace,
        robot_path,
        marker_path,
        median_ms: (median(&mut render_ms), median(&mut look_ms)),
    })
}

fn write_outputs(dir: &Path, run: &Run, setup: &Settings) -> anyhow::Result<()> {
    fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut text = serde_json::to_string_pretty(&run.metrics.rounded(5))?;
    text.push('\n');
    let path = dir.join("metrics.json");
    fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))?;
    let mut lines = Vec::new();
    for line in &run.trace {
        serde_json::to_writer(&mut lines, line)?;
        lines.push(b'\n');
    }
    let path = dir.join("trace.jsonl");
    fs::write(&path, lines).with_context(|| format!("cannot write {}", path.display()))?;
    let path = dir.join("trajectory.png");
    plot::trajectory(
        &path,
        &run.metrics.scenario,
        &run.robot_path,
        &run.marker_path,
        setup.control.follow_distance_m,
        run.dt_s,
    )
    .with_context(|| format!("cannot write {}", path.display()))
}

/// The population's camera: the configuration's when `[camera]` sets a size, else 320 x
/// 240 px at f = 302 (the default 640 x 480 camera's field of view at a quarter of the
/// rendering cost).
fn population_setup(mut setup: Settings) -> Settings {
    if setup.camera_size.is_none() {
        setup.camera_size = Some((320, 240));
        setup.fx /= 2.0;
        setup.fy /= 2.0;
    }
    setup
}

fn print_line(text: &str) -> Result<(), CliError> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.write_all(b"\n"))
        .and_then(|()| out.flush())
        .map_err(crate::output::io_error)
}

/// Runs `follower sim --population N`.
fn run_population(args: &SimArgs, robots: usize) -> Result<(), CliError> {
    let setup = population_setup(Settings::from_config(args.config.as_deref())?);
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let started = Instant::now();
    let (report, runs, example) = population::run(&setup, robots, args.seed, threads)?;
    let text = serde_json::to_string(&report)
        .context("serialising the population")
        .map_err(CliError::Runtime)?;
    if let Some(dir) = &args.out {
        let write = || -> anyhow::Result<()> {
            fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
            fs::write(
                dir.join("population.json"),
                serde_json::to_string_pretty(&report)? + "\n",
            )?;
            let mut lines = String::new();
            for r in &runs {
                lines += &serde_json::to_string(r)?;
                lines.push('\n');
            }
            fs::write(dir.join("runs.jsonl"), lines)?;
            if let Some(run) = &example {
                let title = format!(
                    "{}, robot 0 (mean error {:.1} %)",
                    run.metrics.scenario,
                    run.metrics.mean_error_fraction.unwrap_or(f64::NAN) * 100.0
                );
                let svg = population::svg(
                    run,
                    &title,
                    setup.control.follow_distance_m,
                    setup.control.min_distance_m,
                );
                fs::write(dir.join("run.svg"), svg)?;
            }
            Ok(())
        };
        write().map_err(CliError::Runtime)?;
    }
    print_line(&text)?;
    eprintln!(
        "sim: {robots} robots x {} scenarios in {:.1} s on {threads} threads",
        report.scenarios.len(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Runs `follower sim`.
pub fn run(args: &SimArgs) -> Result<(), CliError> {
    if let Some(robots) = args.population {
        return run_population(args, robots as usize);
    }
    let setup = Settings::from_config(args.config.as_deref())?;
    let scenario = load_scenario(args.scenario.as_deref())?;
    let server = match follower_web::WebOptions::resolve(args.web, &setup.web)? {
        Some(web) => {
            let live = Live::new(web.stream_fps);
            let server = follower_web::WebServer::start(&web, live.clone())?;
            Some((server, live))
        }
        None => None,
    };
    let started = Instant::now();
    let run = simulate_live(&setup, scenario, server.as_ref().map(|(_, l)| &**l))?;
    drop(server);
    if let Some(dir) = &args.out {
        write_outputs(dir, &run, &setup).map_err(CliError::Runtime)?;
    }
    // Design.md's fields first (the struct's order), numbers rounded to 5 decimals.
    let mut text = serde_json::to_string(&run.metrics.rounded(5))
        .context("serialising the metrics")
        .map_err(CliError::Runtime)?;
    text.push('\n');
    {
        use std::io::Write;
        let mut out = std::io::stdout().lock();
        out.write_all(text.as_bytes())
            .and_then(|()| out.flush())
            .map_err(crate::output::io_error)?;
    }
    eprintln!(
        "sim: {} frames ({:.1} s simulated) in {:.1} s; per frame, median: render {:.1} ms, \
         perception + control {:.1} ms",
        run.metrics.frames,
        run.metrics.duration_s,
        started.elapsed().as_secs_f64(),
        run.median_ms.0,
        run.median_ms.1
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenarios_by_name_or_file_and_clear_errors() {
        assert_eq!(load_scenario(None).unwrap().name, "straight");
        assert_eq!(load_scenario(Some("turns")).unwrap().name, "turns");
        let e = load_scenario(Some("no-such-thing")).unwrap_err();
        let CliError::Usage(msg) = e else {
            panic!("usage error expected")
        };
        assert!(msg[0].contains("straight, turns"), "{msg:?}");
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("mine.toml");
        fs::write(&path, "duration_s = 1\n[marker]\nstart = [1, 0]\n").unwrap();
        let s = load_scenario(path.to_str()).unwrap();
        assert_eq!(s.name, "mine");
        fs::write(&path, "duration_s = -1\n[marker]\nstart = [1, 0]\n").unwrap();
        let CliError::Usage(msg) = load_scenario(path.to_str()).unwrap_err() else {
            panic!("usage error expected")
        };
        assert!(msg[0].contains("duration_s"), "{msg:?}");
    }

    #[test]
    fn a_short_run_on_a_small_camera_follows_a_standing_marker() {
        // 320 x 240 px at f = 302 (the 640 x 480 f = 604 field of view) keeps this fast.
        let mut setup = Settings::from_config(None).unwrap();
        setup.camera_size = Some((320, 240));
        setup.fx = 302.0;
        setup.fy = 302.0;
        let scenario = Scenario::from_toml(
            "duration_s = 2\n[marker]\nstart = [0.9, 0.0]\nheading_deg = 0\n",
            "stand",
        )
        .unwrap();
        let run = simulate(&setup, scenario).unwrap();
        let m = &run.metrics;
        assert_eq!(m.frames, 60);
        assert!(m.detected_frames > 50, "{m:?}");
        assert!(m.min_distance_m > setup.control.min_distance_m);
        assert_eq!(run.trace.len(), 60);
        assert_eq!(m.scenario, "stand");
    }
}
