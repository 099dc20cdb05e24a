//! The raw command line, as clap parses it. Nothing here is validated beyond its type: the
//! subcommand modules turn these values into checked settings.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::str::FromStr;

use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Args, Parser, Subcommand, ValueEnum};
use follower_detector::{Backend, ClassifierChoice, UnknownName};
use follower_runtime::daemon::RunOptions;
use follower_runtime::{Overrides, Settings};

use crate::error::CliError;

/// follower: makes a robot follow a printed four-circle marker.
#[derive(Debug, Parser)]
#[command(name = "follower", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Find the marker in image files; one JSON line per frame on stdout.
    Detect(DetectArgs),
    /// Time the detector alone on frames preloaded into memory (with --track: the daemon's
    /// per-frame perception and tracking over the frames as one sequence); one JSON object
    /// on stdout.
    Bench(BenchArgs),
    /// Write a print-accurate SVG of the marker.
    Marker(MarkerArgs),
    /// Check a configuration file: exit 0 if valid, else `error: <key>: <problem>` lines and
    /// exit 2.
    CheckConfig(CheckConfigArgs),
    /// The follower daemon: camera, detector, tracker, control and motors; with --dry-run on
    /// recorded frames and the recording mock motors.
    Run(RunArgs),
    /// Lockstep bridge for external simulators: frames on stdin (16-byte header, then 8-bit
    /// grayscale), one JSON command line per frame on stdout, time from the timestamps.
    Step(StepArgs),
    /// Closed-loop simulation: a simulated robot follows a marker along a scenario's path
    /// through the real detector, tracker, controller and motor shaping; prints the metrics
    /// as one JSON object.
    #[cfg(feature = "research")]
    Sim(SimArgs),
    /// Render a short synthetic sequence (PNG frames and truth.jsonl) with the scene
    /// renderer: the marker walking across a cluttered room.
    #[cfg(feature = "research")]
    Render(RenderArgs),
    /// Record frames from a camera or a recording to disk, with an index of timestamps;
    /// Ctrl-C stops it with everything written intact.
    Record(RecordArgs),
    /// List the V4L2 video devices with their formats and frame sizes.
    Cameras(CamerasArgs),
    /// Calibrate from frames of the marker: the thesis' k and bearing table, or the camera's
    /// intrinsics; prints a config fragment.
    Calibrate(crate::calibrate::CalibrateArgs),
    /// Train the SVM + k-NN circle classifier on rendered scenes and write its model.
    #[cfg(feature = "research")]
    Train(crate::train::TrainArgs),
    /// Compare cc, cc+classifier, hough and hough+classifier on a truth-annotated directory.
    #[cfg(feature = "research")]
    Compare(crate::compare::CompareArgs),
    /// The detector's generalization check on rendered frames: detection-rate curves (blur,
    /// shadow, exposure, tilt, size, defocus, blur on a small marker), a marker-free corpus'
    /// false alarms and the confidence calibration; one JSON object on stdout, tables on
    /// stderr.
    #[cfg(feature = "research")]
    Generalize(crate::generalize::GeneralizeArgs),
}

/// A parser of one of `T`'s names (the detector's [`Backend`], [`ClassifierChoice`]): the
/// names, and the help's list of them, are the detector's own.
pub(crate) fn by_name<T>(names: &'static [&'static str]) -> impl TypedValueParser<Value = T>
where
    T: FromStr<Err = UnknownName> + Clone + Send + Sync + 'static,
{
    PossibleValuesParser::new(names).try_map(|name| name.parse::<T>())
}

/// Options shared by `detect` and `bench` (the default: no flag given).
#[derive(Debug, Default, Args)]
pub struct DetectorArgs {
    /// Configuration file (TOML); its camera, marker and detector settings apply unless a
    /// flag overrides them.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Focal length along x, pixels [default: --fy if given, else camera.fx of --config, else
    /// 604].
    #[arg(long, value_name = "PX", allow_negative_numbers = true)]
    pub fx: Option<f64>,
    /// Focal length along y, pixels [default: --fx if given, else camera.fy of --config, else
    /// 604].
    #[arg(long, value_name = "PX", allow_negative_numbers = true)]
    pub fy: Option<f64>,
    /// Principal point x, pixels [default: camera.cx of --config, else half the frame width].
    #[arg(long, value_name = "PX", allow_negative_numbers = true)]
    pub cx: Option<f64>,
    /// Principal point y, pixels [default: camera.cy of --config, else half the frame
    /// height].
    #[arg(long, value_name = "PX", allow_negative_numbers = true)]
    pub cy: Option<f64>,
    /// Radial distortion coefficient k1 (of r²) [default: camera.k1 of --config, else 0].
    #[arg(long, value_name = "K", allow_negative_numbers = true)]
    pub k1: Option<f64>,
    /// Radial distortion coefficient k2 (of r⁴) [default: camera.k2 of --config, else 0].
    #[arg(long, value_name = "K", allow_negative_numbers = true)]
    pub k2: Option<f64>,
    /// Side of the marker's white square, metres [default: marker.size_m of --config, else
    /// 0.096].
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub marker_size: Option<f64>,
    /// Candidate backend: connected components (threshold, opening, labelling) or the
    /// gradient Hough circle transform on the grey levels [default: detector.backend of
    /// --config, else cc].
    #[arg(long, value_parser = by_name::<Backend>(Backend::NAMES))]
    pub backend: Option<Backend>,
    /// Circle classifier applied to the candidates: none, or linear SVMs (one per
    /// circle-size subclass and non-circle) then k-NN on their prediction vectors [default:
    /// detector.classifier of --config, else none].
    #[arg(long, value_parser = by_name::<ClassifierChoice>(ClassifierChoice::NAMES))]
    pub classifier: Option<ClassifierChoice>,
    /// Classifier model file [default: detector.classifier_model of --config, else the
    /// model built in, config/circle-classifier.bin].
    #[arg(long, value_name = "FILE")]
    pub classifier_model: Option<PathBuf>,
    /// Treat the inputs as one video sequence and track the marker (the daemon's tracker:
    /// search window, predictions through short misses; frame times from index.jsonl).
    #[arg(long)]
    pub track: bool,
}

impl DetectorArgs {
    /// The flags as the runtime's plain overrides.
    pub fn overrides(&self) -> Overrides {
        Overrides {
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
            k1: self.k1,
            k2: self.k2,
            marker_size_m: self.marker_size,
            backend: self.backend,
            classifier: self.classifier.map(|c| c == ClassifierChoice::SvmKnn),
            classifier_model: self.classifier_model.clone(),
        }
    }

    /// The settings: `--config` (or the defaults) with the flags applied.
    pub fn settings(&self) -> Result<Settings, CliError> {
        Ok(Settings::load(self.config.as_deref(), &self.overrides())?)
    }
}

/// `follower detect`.
#[derive(Debug, Args)]
pub struct DetectArgs {
    /// Detector settings.
    #[command(flatten)]
    pub detector: DetectorArgs,
    /// Image files or directories of them (taken sorted by name), in this order.
    #[arg(required = true, value_name = "PATH")]
    pub paths: Vec<PathBuf>,
}

/// `follower bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Detector settings.
    #[command(flatten)]
    pub detector: DetectorArgs,
    /// Timed passes over all frames [default: enough for 2 s, at least 3].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub iterations: Option<u32>,
    /// With --track: frames per second of frames that have no timestamp in their folder's
    /// index.jsonl [default: 30].
    #[arg(long, value_name = "FPS", requires = "track")]
    pub fps: Option<f64>,
    /// Image files or directories of them (taken sorted by name), in this order.
    #[arg(required = true, value_name = "PATH")]
    pub paths: Vec<PathBuf>,
}

/// `follower marker`.
#[derive(Debug, Args)]
pub struct MarkerArgs {
    /// Side of the marker's white square, millimetres.
    #[arg(
        long,
        value_name = "MM",
        default_value_t = 96.0,
        allow_negative_numbers = true
    )]
    pub size_mm: f64,
    /// Write the SVG here instead of stdout.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// `follower check-config`.
#[derive(Debug, Args)]
pub struct CheckConfigArgs {
    /// The TOML file to check.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
}

/// `follower run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Configuration file (TOML) [default: the built-in defaults].
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Replay recorded frames at their pace with the recording mock motors instead of the
    /// camera and the motor board.
    #[arg(long)]
    pub dry_run: bool,
    /// Dry-run: the recording to replay (a directory of frames, with index.jsonl for its
    /// timestamps, or a raw recording) [default: the bundled samples/follow].
    #[arg(long, value_name = "DIR")]
    pub frames: Option<PathBuf>,
    /// The mock motors' log (JSON lines), written as commands are applied [default: stdout].
    #[arg(long, value_name = "FILE")]
    pub motor_log: Option<PathBuf>,
    /// Replay the recording again and again (until a signal).
    #[arg(long = "loop")]
    pub looping: bool,
    /// Camera (without --dry-run): `v4l:/dev/videoN`, `picam` or `frames:DIR`.
    #[arg(long, value_name = "SRC", default_value = follower_runtime::daemon::DEFAULT_SOURCE)]
    pub source: String,
    /// Log more: -v traces every control cycle and observation (debug), -vv everything.
    #[arg(short, long, action = clap::ArgAction::Count)]
    pub verbose: u8,
    /// The live view (docs/live-view.md): serve the page, the camera stream, the telemetry
    /// and STOP / RESUME on ADDR:PORT [default: `[web] listen`, else 127.0.0.1:8080]. Off
    /// unless this or `[web] listen` asks for it.
    #[arg(long, value_name = "ADDR:PORT", num_args = 0..=1)]
    pub web: Option<Option<SocketAddr>>,
}

impl RunArgs {
    /// The options as the runtime takes them.
    pub fn options(&self) -> RunOptions {
        RunOptions {
            config: self.config.clone(),
            dry_run: self.dry_run,
            frames: self.frames.clone(),
            motor_log: self.motor_log.clone(),
            looping: self.looping,
            source: self.source.clone(),
        }
    }
}

/// `follower step`.
#[derive(Debug, Args)]
pub struct StepArgs {
    /// Configuration file (TOML): camera, detector, pose, tracking, control and motor
    /// shaping settings.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
}

/// `follower sim`.
#[cfg(feature = "research")]
#[derive(Debug, Args)]
pub struct SimArgs {
    /// A built-in scenario (straight, turns, stop_and_go, occlusion, leave_view) or a
    /// scenario file (TOML, docs/simulation.md) [default: straight].
    #[arg(long, value_name = "NAME|FILE")]
    pub scenario: Option<String>,
    /// Directory to write metrics.json, trajectory.png and trace.jsonl into (created if
    /// missing).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Configuration file (TOML): camera, detector, pose, tracking, control and motor
    /// settings of the simulated robot.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Instead of one scenario: N robots drawn from ranges, each through every population
    /// scenario, the spread of the metrics as one JSON object (docs/simulation.md; 10 for a
    /// quick check, 50 for the full population); with --out, also population.json, runs.jsonl
    /// and run.svg.
    #[arg(long, value_name = "N", conflicts_with = "scenario", value_parser = clap::value_parser!(u32).range(1..=10000))]
    pub population: Option<u32>,
    /// Seed of the population's robots.
    #[arg(long, default_value_t = 1, requires = "population")]
    pub seed: u64,
    /// The live view of the simulated robot (docs/live-view.md) on ADDR:PORT [default:
    /// `[web] listen`, else 127.0.0.1:8080]; the simulation then runs at real time.
    #[arg(long, value_name = "ADDR:PORT", num_args = 0..=1, conflicts_with = "population")]
    pub web: Option<Option<SocketAddr>>,
}

/// `follower render`.
#[cfg(feature = "research")]
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Directory to write the frames (0000.png, ...) and truth.jsonl into (created if
    /// missing; existing files of the same names are overwritten).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Number of frames [default: 40 for the walk, the whole 7 s (70 frames) for follow].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub count: Option<u32>,
    /// Which motion: `walk` (across the room, 15 fps) or `follow` (the dry-run sample: 10 fps,
    /// approach, turn, a brief occlusion, then the marker leaves the view).
    #[arg(long, value_enum, default_value_t = RenderPath::Walk)]
    pub path: RenderPath,
    /// Seed of the room's clutter and the camera noise.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,
}

/// The motion `follower render` draws.
#[cfg(feature = "research")]
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RenderPath {
    /// The marker walking across the room and back.
    Walk,
    /// The dry-run sample: approach, turn, occlusion, leaving the view.
    Follow,
}

/// How `follower record` stores frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RecordFormatArg {
    /// One binary PGM per frame (000000.pgm, ...) plus index.jsonl.
    Pgm,
    /// One PNG per frame plus index.jsonl.
    Png,
    /// One raw file, frames.raw, with its own index (for long sessions).
    Raw,
}

/// `follower record`.
#[derive(Debug, Args)]
pub struct RecordArgs {
    /// The frame source: v4l:/dev/videoN, picam, or frames:DIR.
    #[arg(long, value_name = "SRC")]
    pub source: String,
    /// Directory to write into (created if missing; files of the same names are overwritten).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Stop after this many frames [default: until the source ends or Ctrl-C].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub count: Option<u64>,
    /// How frames are stored.
    #[arg(long, value_enum, default_value_t = RecordFormatArg::Pgm)]
    pub format: RecordFormatArg,
    /// Configuration file (TOML); its `[capture]` settings apply (size, fps, retry delays).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// The Pi camera's video program [default: rpicam-vid, then libcamera-vid].
    #[arg(long, value_name = "PROGRAM")]
    pub picam_program: Option<PathBuf>,
}

/// `follower cameras`.
#[derive(Debug, Args)]
pub struct CamerasArgs {
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Directory holding the video nodes [default: /dev].
    #[arg(long, value_name = "DIR")]
    pub dir: Option<PathBuf>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn clap_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn research_commands_come_with_the_research_feature() {
        for name in ["sim", "render", "train", "compare", "generalize"] {
            let present = Cli::command().find_subcommand(name).is_some();
            assert_eq!(present, cfg!(feature = "research"), "{name}");
        }
        for name in [
            "run",
            "step",
            "detect",
            "bench",
            "record",
            "cameras",
            "calibrate",
            "marker",
            "check-config",
        ] {
            assert!(Cli::command().find_subcommand(name).is_some(), "{name}");
        }
    }

    #[test]
    fn parses_the_design_md_command_line() {
        let cli = Cli::try_parse_from([
            "follower",
            "detect",
            "--fx",
            "604",
            "--fy",
            "604",
            "--cx",
            "320",
            "--cy",
            "240",
            "--marker-size",
            "0.3",
            "a.png",
            "dir",
        ])
        .unwrap();
        let Command::Detect(d) = cli.command else {
            panic!("not detect")
        };
        assert_eq!(d.detector.fx, Some(604.0));
        assert_eq!(d.detector.marker_size, Some(0.3));
        assert_eq!(d.detector.backend, None);
        assert_eq!(d.paths, [PathBuf::from("a.png"), PathBuf::from("dir")]);
        assert!(Cli::try_parse_from(["follower", "detect"]).is_err());
        assert!(Cli::try_parse_from(["follower", "bench", "--iterations", "0", "x"]).is_err());
    }

    #[test]
    fn web_is_off_alone_or_with_an_address() {
        let web = |args: &[&str]| {
            let cli = Cli::try_parse_from(args).unwrap();
            let Command::Run(r) = cli.command else {
                panic!("not run")
            };
            r.web
        };
        assert_eq!(web(&["follower", "run", "--dry-run"]), None);
        assert_eq!(web(&["follower", "run", "--web", "--dry-run"]), Some(None));
        assert_eq!(
            web(&["follower", "run", "--dry-run", "--web", "0.0.0.0:9000"]),
            Some(Some("0.0.0.0:9000".parse().unwrap()))
        );
        assert!(Cli::try_parse_from(["follower", "run", "--web", "robot"]).is_err());
    }
}
