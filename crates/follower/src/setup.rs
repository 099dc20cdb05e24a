//! Detector settings for `detect` and `bench`, from `--config` and the flags: flags override
//! the file, the file overrides the defaults.

use std::path::{Path, PathBuf};

use follower_control::{ControlConfig, TrackerConfig};
use follower_detector::classifier::{Classifier, Model};
use follower_detector::{Detector, DetectorConfig, Intrinsics};
use follower_motor::config::{MotorSetup, MotorsConfig};
use follower_motor::plan::PwmLayout;
use follower_pose::{CameraModel, PoseEstimator, PoseModel};

use crate::cli::{Backend, ClassifierArg, DetectorArgs};
use crate::config::{CaptureConfig, Config, DEFAULT_FOCAL_PX};
use crate::error::CliError;

/// Everything `detect` and `bench` need to turn frames into detections.
#[derive(Clone, Debug)]
pub struct Setup {
    /// Detector settings (validated).
    pub detector: DetectorConfig,
    /// Side of the marker's white square, metres.
    pub marker_size_m: f64,
    /// Focal lengths, pixels.
    pub fx: f64,
    /// See `fx`.
    pub fy: f64,
    /// Principal point; `None` means the centre of each frame (width / 2).
    pub cx: Option<f64>,
    /// Principal point; `None` means the centre of each frame (height / 2).
    pub cy: Option<f64>,
    /// Frame size the configured camera is for, to warn when frames differ.
    pub camera_size: Option<(usize, usize)>,
    /// Radial distortion coefficients `k1`, `k2`.
    pub distortion: [f64; 2],
    /// How distance and bearing are computed.
    pub pose_model: PoseModel,
    /// The tracker's settings (`[tracking]`).
    pub tracking: TrackerConfig,
    /// The control law's settings (`[control]`).
    pub control: ControlConfig,
    /// The motor driver and shaping (`[motors]`).
    pub motors: MotorsConfig,
    /// What is asked of a live camera (`[capture]`).
    pub capture: CaptureConfig,
    /// Control cycles per second (`control.rate_hz`).
    pub control_rate_hz: f64,
    /// The circle classifier, loaded once, if enabled.
    pub classifier: Option<Classifier>,
}

/// The classifier model shipped in `config/` and built into the binary
/// (`follower train` makes it again).
pub const BUILTIN_MODEL: &[u8] = include_bytes!("../../../config/circle-classifier.bin");

/// Loads the classifier from `path`, or the built-in model; a bad file is a usage error.
pub fn load_classifier(path: Option<&Path>) -> Result<Classifier, CliError> {
    let (bytes, name) = match path {
        Some(p) => (
            std::fs::read(p)
                .map_err(|e| CliError::usage(format!("{}: cannot read: {e}", p.display())))?,
            p.display().to_string(),
        ),
        None => (BUILTIN_MODEL.to_vec(), "the built-in model".to_string()),
    };
    let model = Model::from_bytes(&bytes).map_err(|e| CliError::usage(format!("{name}: {e}")))?;
    Ok(Classifier::new(model))
}

impl Setup {
    /// Resolves the settings; every problem becomes a usage error (exit 2).
    pub fn from_args(args: &DetectorArgs) -> Result<Setup, CliError> {
        let config = match &args.config {
            Some(path) => Config::load(path).map_err(|issues| {
                CliError::Usage(issues.iter().map(ToString::to_string).collect())
            })?,
            None => Config::default(),
        };
        let cam = config.camera;
        let distortion = cam.map_or([0.0, 0.0], |c| c.distortion);
        let fx = args
            .fx
            .or(args.fy)
            .or(cam.map(|c| c.intrinsics.fx))
            .unwrap_or(DEFAULT_FOCAL_PX);
        let fy = args
            .fy
            .or(args.fx)
            .or(cam.map(|c| c.intrinsics.fy))
            .unwrap_or(DEFAULT_FOCAL_PX);
        let mut detector = config.detector;
        match args.backend {
            Some(Backend::Cc) => detector.backend = follower_detector::Backend::ConnectedComponents,
            Some(Backend::Hough) => detector.backend = follower_detector::Backend::Hough,
            None => {}
        }
        let enabled = match args.classifier {
            Some(c) => c == ClassifierArg::SvmKnn,
            None => config.classifier.enabled,
        };
        let model_path: Option<PathBuf> = match (&args.classifier_model, &config.classifier.model) {
            (Some(p), _) => Some(p.clone()),
            (None, Some(p)) if p.is_relative() => Some(
                args.config
                    .as_deref()
                    .and_then(Path::parent)
                    .map_or_else(|| p.clone(), |d| d.join(p)),
            ),
            (None, Some(p)) => Some(p.clone()),
            (None, None) => None,
        };
        let classifier = if enabled {
            Some(load_classifier(model_path.as_deref())?)
        } else {
            None
        };
        let setup = Setup {
            classifier,
            detector,
            marker_size_m: args.marker_size.unwrap_or(config.marker_size_m),
            fx,
            fy,
            cx: args.cx.or(cam.map(|c| c.intrinsics.cx)),
            cy: args.cy.or(cam.map(|c| c.intrinsics.cy)),
            camera_size: cam.map(|c| (c.width, c.height)),
            distortion: [
                args.k1.unwrap_or(distortion[0]),
                args.k2.unwrap_or(distortion[1]),
            ],
            pose_model: config.pose.clone(),
            tracking: config.tracking,
            control: config.control,
            motors: config.motors,
            capture: config.capture,
            control_rate_hz: config.control_rate_hz,
        };
        let mut problems = Vec::new();
        for (flag, v) in [("--fx", args.fx), ("--fy", args.fy)] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0) {
                    problems.push(format!(
                        "{flag}: must be a positive focal length in pixels, got {v}"
                    ));
                }
            }
        }
        for (flag, v) in [
            ("--cx", args.cx),
            ("--cy", args.cy),
            ("--k1", args.k1),
            ("--k2", args.k2),
        ] {
            if let Some(v) = v {
                if !v.is_finite() {
                    problems.push(format!(
                        "{flag}: must be a finite number of pixels, got {v}"
                    ));
                }
            }
        }
        if let Some(m) = args.marker_size {
            if !(m.is_finite() && m > 0.0) {
                problems.push(format!(
                    "--marker-size: must be the marker's side in metres, above 0, got {m}"
                ));
            }
        }
        if problems.is_empty() {
            Ok(setup)
        } else {
            Err(CliError::Usage(problems))
        }
    }

    /// The settings of the configuration file at `config` (or the defaults), with no flags:
    /// for the commands that take only `--config` (`run`, `step`, `sim`).
    pub fn from_config(config: Option<&std::path::Path>) -> Result<Setup, CliError> {
        Self::from_args(&DetectorArgs {
            config: config.map(std::path::Path::to_path_buf),
            ..DetectorArgs::default()
        })
    }

    /// A detector with these settings.
    pub fn detector(&self) -> Result<Detector, CliError> {
        let mut d = Detector::new(self.detector).map_err(CliError::usage)?;
        d.set_classifier(self.classifier.clone());
        Ok(d)
    }

    /// The intrinsics for a `width` x `height` frame.
    pub fn intrinsics(&self, width: usize, height: usize) -> Intrinsics {
        Intrinsics {
            fx: self.fx,
            fy: self.fy,
            cx: self.cx.unwrap_or(width as f64 / 2.0),
            cy: self.cy.unwrap_or(height as f64 / 2.0),
        }
    }

    /// The pose estimator for a `width` x `height` frame.
    pub fn estimator(&self, width: usize, height: usize) -> Result<PoseEstimator, CliError> {
        let [k1, k2] = self.distortion;
        let camera = CameraModel::new(self.intrinsics(width, height), k1, k2);
        camera.validate(width, height).map_err(|e| {
            CliError::usage(format!(
                "{} (from --k1/--k2 or the config's [camera]): {}",
                e.key, e.problem
            ))
        })?;
        PoseEstimator::new(camera, self.marker_size_m, self.pose_model.clone())
            .map_err(CliError::usage)
    }

    /// `[motors]` built for the Pi's PWM pin `layout`: a problem is a usage error naming its
    /// key (every motor path checks the section this way before a motor is touched).
    pub fn motor_setup(&self, layout: PwmLayout) -> Result<MotorSetup, CliError> {
        self.motors
            .build(layout)
            .map_err(|issues| CliError::Usage(issues.iter().map(ToString::to_string).collect()))
    }

    /// Warns once on stderr if frames are not the size the configured camera is for.
    pub fn check_frame_size(&self, width: usize, height: usize, warned: &mut bool) {
        if let Some((w, h)) = self.camera_size {
            if !*warned && (w, h) != (width, height) {
                eprintln!(
                    "warning: frames are {width}x{height} but [camera] is for {w}x{h}; \
                     its intrinsics are used unscaled"
                );
                *warned = true;
            }
        }
    }
}
