//! The resolved settings of every command: the configuration file's values (or the
//! defaults), then the plain [`Overrides`] a caller gives (the command line's flags): an
//! override wins over the file, the file over the defaults.

use std::path::{Path, PathBuf};

use follower_control::{ControlConfig, TrackerConfig};
use follower_detector::classifier::{Classifier, Model};
use follower_detector::{Detector, DetectorConfig, Intrinsics};
use follower_motor::config::{MotorSetup, MotorsConfig};
use follower_motor::plan::PwmLayout;
use follower_pose::{CameraModel, PoseEstimator, PoseModel};

use crate::config::{CaptureConfig, Config, ConfigIssue, DEFAULT_FOCAL_PX};
use crate::Error;

/// Values that override the configuration file's, each `None` when not given. Problems are
/// named by the flag that gives each (`--fx`), since that is what a user typed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// Focal length along x, pixels (also `fy` when that is not given).
    pub fx: Option<f64>,
    /// Focal length along y, pixels (also `fx` when that is not given).
    pub fy: Option<f64>,
    /// Principal point x, pixels.
    pub cx: Option<f64>,
    /// Principal point y, pixels.
    pub cy: Option<f64>,
    /// Radial distortion coefficient k1.
    pub k1: Option<f64>,
    /// Radial distortion coefficient k2.
    pub k2: Option<f64>,
    /// Side of the marker's white square, metres.
    pub marker_size_m: Option<f64>,
    /// The detector's candidate backend.
    pub backend: Option<follower_detector::Backend>,
    /// Whether the circle classifier runs.
    pub classifier: Option<bool>,
    /// The classifier's model file.
    pub classifier_model: Option<PathBuf>,
}

/// One override's check: its flag, its value, the test it must pass, what it must be.
type OverrideCheck<'a> = (&'a str, Option<f64>, fn(f64) -> bool, &'a str);

impl Overrides {
    /// Every override that is out of range, named by its flag.
    pub fn issues(&self) -> Vec<ConfigIssue> {
        use crate::config::MAX_MARKER_SIZE_M;
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let marker =
            format!("the marker's side in metres, above 0 and at most {MAX_MARKER_SIZE_M}");
        let checks: [OverrideCheck<'_>; 7] = [
            (
                "--fx",
                self.fx,
                positive,
                "a positive focal length in pixels",
            ),
            (
                "--fy",
                self.fy,
                positive,
                "a positive focal length in pixels",
            ),
            ("--cx", self.cx, f64::is_finite, "a finite number of pixels"),
            ("--cy", self.cy, f64::is_finite, "a finite number of pixels"),
            ("--k1", self.k1, f64::is_finite, "a finite number"),
            ("--k2", self.k2, f64::is_finite, "a finite number"),
            (
                "--marker-size",
                self.marker_size_m,
                |m| m.is_finite() && m > 0.0 && m <= MAX_MARKER_SIZE_M,
                &marker,
            ),
        ];
        let mut problems = Vec::new();
        for (flag, value, ok, what) in checks {
            if let Some(v) = value.filter(|&v| !ok(v)) {
                problems.push(ConfigIssue::new(flag, format!("must be {what}, got {v}")));
            }
        }
        problems
    }
}

/// Everything the commands need to turn frames into detections, poses and motor commands.
#[derive(Clone, Debug)]
pub struct Settings {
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
    /// The live view's server (`[web]`).
    pub web: crate::config::WebConfig,
}

/// The classifier model shipped in `config/` and built into the binary
/// (`follower train` makes it again).
pub const BUILTIN_MODEL: &[u8] = include_bytes!("../../../config/circle-classifier.bin");

/// Loads the classifier from `path`, or the built-in model; a bad file is an
/// [`Error::Invalid`] naming it.
pub fn load_classifier(path: Option<&Path>) -> Result<Classifier, Error> {
    let (bytes, name) = match path {
        Some(p) => (
            std::fs::read(p).map_err(|e| {
                Error::invalid(p.display().to_string(), format!("cannot read: {e}"))
            })?,
            p.display().to_string(),
        ),
        None => (BUILTIN_MODEL.to_vec(), "the built-in model".to_string()),
    };
    let model = Model::from_bytes(&bytes).map_err(|e| Error::invalid(name, e.to_string()))?;
    Ok(Classifier::new(model))
}

impl Settings {
    /// Reads the configuration file at `config_path` (or takes the defaults) and applies
    /// `args`; every problem is an [`Error::Invalid`] naming its key.
    pub fn load(config_path: Option<&Path>, args: &Overrides) -> Result<Settings, Error> {
        let config = match config_path {
            Some(path) => Config::load(path)?,
            None => Config::default(),
        };
        Self::new(config, config_path, args)
    }

    /// The settings of `config` (read from `config_path`, against which a relative model
    /// path is resolved) with `args` applied.
    pub fn new(
        config: Config,
        config_path: Option<&Path>,
        args: &Overrides,
    ) -> Result<Settings, Error> {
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
        if let Some(backend) = args.backend {
            detector.backend = backend;
        }
        let enabled = args.classifier.unwrap_or(config.classifier.enabled);
        let model_path: Option<PathBuf> = match (&args.classifier_model, &config.classifier.model) {
            (Some(p), _) => Some(p.clone()),
            (None, Some(p)) if p.is_relative() => Some(
                config_path
                    .and_then(Path::parent)
                    .map_or_else(|| p.clone(), |d| d.join(p)),
            ),
            (None, Some(p)) => Some(p.clone()),
            (None, None) => None,
        };
        // Every override's problem is reported, with the model file's if it cannot be loaded.
        let mut problems = args.issues();
        let classifier = match enabled.then(|| load_classifier(model_path.as_deref())) {
            Some(Ok(c)) => Some(c),
            Some(Err(Error::Invalid(issues))) => {
                problems.extend(issues);
                None
            }
            Some(Err(e)) => return Err(e),
            None => None,
        };
        if !problems.is_empty() {
            return Err(Error::Invalid(problems));
        }
        let setup = Settings {
            classifier,
            detector,
            marker_size_m: args.marker_size_m.unwrap_or(config.marker_size_m),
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
            web: config.web.clone(),
        };
        Ok(setup)
    }

    /// The settings of the configuration file at `config` (or the defaults), with no
    /// overrides: for the commands that take only `--config` (`run`, `step`, `sim`).
    pub fn from_config(config: Option<&Path>) -> Result<Settings, Error> {
        Self::load(config, &Overrides::default())
    }

    /// A detector with these settings.
    pub fn detector(&self) -> Result<Detector, Error> {
        let mut d = Detector::new(self.detector)?;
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
    pub fn estimator(&self, width: usize, height: usize) -> Result<PoseEstimator, Error> {
        let [k1, k2] = self.distortion;
        let camera = CameraModel::new(self.intrinsics(width, height), k1, k2);
        camera.validate(width, height).map_err(|mut e| {
            e.problem
                .push_str(" (from --k1/--k2 or the config's [camera])");
            Error::from(e)
        })?;
        Ok(PoseEstimator::new(
            camera,
            self.marker_size_m,
            self.pose_model.clone(),
        )?)
    }

    /// `[motors]` built for the Pi's PWM pin `layout`: a problem is an [`Error::Invalid`]
    /// naming its key (every motor path checks the section this way before a motor is
    /// touched).
    pub fn motor_setup(&self, layout: PwmLayout) -> Result<MotorSetup, Error> {
        Ok(self.motors.build(layout)?)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_bad_override_is_named_with_an_unloadable_model() {
        let args = Overrides {
            fx: Some(0.0),
            k1: Some(f64::NAN),
            marker_size_m: Some(50.0),
            classifier: Some(true),
            classifier_model: Some(PathBuf::from("/nonexistent/model.bin")),
            ..Overrides::default()
        };
        let Err(Error::Invalid(issues)) = Settings::new(Config::default(), None, &args) else {
            panic!("bad overrides must be refused");
        };
        let keys: Vec<&str> = issues.iter().map(|i| i.key.as_str()).collect();
        assert_eq!(
            keys,
            ["--fx", "--k1", "--marker-size", "/nonexistent/model.bin"]
        );
        assert!(Overrides::default().issues().is_empty());
    }
}
