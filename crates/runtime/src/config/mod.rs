//! The configuration file: TOML read section by section into a typed [`Config`].
//!
//! Every section is read the same way, by one small reader (`reader::Section`): each
//! key is asked for by name and converted to its type, its range checked by this module or
//! by the crate the setting belongs to, and every problem (an unknown section or key, a value
//! of the wrong type, a value out of range, a table that is not a table) is collected as a
//! [`ConfigIssue`] named by its full dotted key from the file's root (`camera.fx`,
//! `motors.left.pwm_pin`), so that `follower check-config` lists every one of them. A syntax
//! error is one issue naming the file, its line and column.
//!
//! One private module per section: `camera` (`[camera]`, `[marker]`), `detector`, `pose`,
//! `capture`, `follow` (`[tracking]`, `[control]`), `motors` and `web`; their types are re-exported
//! here. Every key is optional: a missing key takes its default (documented in
//! `config/follower.toml`).

use std::path::Path;

use follower_control::{ControlConfig, TrackerConfig};
use follower_detector::marker::DEFAULT_MARKER_SIZE_M;
use follower_detector::DetectorConfig;
use follower_motor::config::MotorsConfig;
use follower_pose::PoseModel;

mod camera;
mod capture;
mod detector;
mod follow;
mod motors;
mod pose;
mod reader;
mod web;

pub use camera::{
    CameraConfig, DEFAULT_FOCAL_PX, DEFAULT_HEIGHT, DEFAULT_WIDTH, MAX_MARKER_SIZE_M, MAX_SIDE,
};
pub use capture::CaptureConfig;
pub use detector::{ClassifierSetting, Preset};
pub use follow::DEFAULT_RATE_HZ;
pub use follower_core::ConfigIssue;
pub use web::{
    token_problem, StreamResolution, WebConfig, DEFAULT_STREAM_FPS, MAX_TOKEN_LEN, MIN_TOKEN_LEN,
};

use reader::Section;

/// A validated configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    /// The camera, if the file has a `[camera]` section.
    pub camera: Option<CameraConfig>,
    /// Side of the marker's white square, metres.
    pub marker_size_m: f64,
    /// The preset the detector settings started from.
    pub preset: Preset,
    /// Detector settings, already validated by the detector's own rules.
    pub detector: DetectorConfig,
    /// The circle classifier (`detector.classifier`, `detector.classifier_model`).
    pub classifier: ClassifierSetting,
    /// How distance and bearing are computed (`[pose]`).
    pub pose: PoseModel,
    /// Camera capture settings of `[capture]`.
    pub capture: CaptureConfig,
    /// The tracker (`[tracking]`).
    pub tracking: TrackerConfig,
    /// The control law (`[control]`).
    pub control: ControlConfig,
    /// The motor driver and its shaping (`[motors]`).
    pub motors: MotorsConfig,
    /// Control cycles per second (`control.rate_hz`).
    pub control_rate_hz: f64,
    /// The live view's server (`[web]`).
    pub web: WebConfig,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            camera: None,
            marker_size_m: DEFAULT_MARKER_SIZE_M,
            preset: Preset::Default,
            detector: DetectorConfig::default(),
            classifier: ClassifierSetting::default(),
            pose: PoseModel::Geometric,
            capture: CaptureConfig::default(),
            tracking: TrackerConfig::default(),
            control: ControlConfig::default(),
            motors: MotorsConfig::default(),
            control_rate_hz: DEFAULT_RATE_HZ,
            web: WebConfig::default(),
        }
    }
}

impl Config {
    /// Reads and validates the file at `path`.
    pub fn load(path: &Path) -> Result<Config, Vec<ConfigIssue>> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            vec![ConfigIssue::new(
                path.display().to_string(),
                format!("cannot read: {e}"),
            )]
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses and validates TOML `text`; `origin` names the text in syntax errors.
    pub fn parse(text: &str, origin: &str) -> Result<Config, Vec<ConfigIssue>> {
        let table: toml::Table = toml::from_str(text).map_err(|e| {
            vec![ConfigIssue::new(
                origin,
                format!("invalid TOML{}: {}", location(text, e.span()), e.message()),
            )]
        })?;
        let mut issues = Vec::new();
        let mut root = Section::root(table, &mut issues);
        let camera = root.table("camera", camera::read);
        let marker_size_m = root.table("marker", camera::marker);
        let detector = root.table("detector", detector::read).unwrap_or_default();
        let pose = root.table("pose", pose::read);
        let capture = root.table("capture", capture::read);
        let tracking = root.table("tracking", follow::tracking);
        let control = root.table("control", follow::control);
        let motors = root.table("motors", motors::read);
        let web = root.table("web", web::read);
        root.finish();
        if !issues.is_empty() {
            return Err(issues);
        }
        let d = Config::default();
        let (control, control_rate_hz) = control.unwrap_or((d.control, d.control_rate_hz));
        Ok(Config {
            camera,
            marker_size_m: marker_size_m.unwrap_or(d.marker_size_m),
            preset: detector.preset,
            detector: detector.config,
            classifier: detector.classifier,
            pose: pose.unwrap_or(d.pose),
            capture: capture.unwrap_or(d.capture),
            tracking: tracking.unwrap_or(d.tracking),
            control,
            motors: motors.unwrap_or(d.motors),
            control_rate_hz,
            web: web.unwrap_or_default(),
        })
    }
}

/// " at line L, column C" for a byte span of `text`, or nothing.
fn location(text: &str, span: Option<std::ops::Range<usize>>) -> String {
    let Some(span) = span else {
        return String::new();
    };
    let before = &text[..span.start.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    format!(" at line {line}, column {column}")
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The keys of the problems of `text`, in order.
    pub(crate) fn keys(text: &str) -> Vec<String> {
        Config::parse(text, "t.toml")
            .unwrap_err()
            .into_iter()
            .map(|i| i.key)
            .collect()
    }

    /// The problems of `text` as `key: problem`, in order.
    pub(crate) fn texts(text: &str) -> Vec<String> {
        Config::parse(text, "t.toml")
            .unwrap_err()
            .iter()
            .map(ToString::to_string)
            .collect()
    }

    #[test]
    fn empty_file_is_the_defaults() {
        assert_eq!(Config::parse("", "t").unwrap(), Config::default());
    }

    /// The value of `section.key` in `text`, as TOML.
    fn documented(text: &str, section: &str, key: &str) -> toml::Value {
        let table: toml::Table = toml::from_str(text).unwrap();
        table[section][key].clone()
    }

    #[test]
    fn the_shipped_file_parses_to_its_documented_values() {
        let text = include_str!("../../../../config/follower.toml");
        let c = Config::parse(text, "config/follower.toml").unwrap();
        let float = |s, k| documented(text, s, k).as_float().unwrap();
        let int = |s, k| documented(text, s, k).as_integer().unwrap();
        let cam = c.camera.unwrap();
        assert_eq!(cam.width as i64, int("camera", "width"));
        assert_eq!(cam.intrinsics.fx, float("camera", "fx"));
        assert_eq!(cam.intrinsics.cy, float("camera", "cy"));
        assert_eq!(
            cam.distortion,
            [float("camera", "k1"), float("camera", "k2")]
        );
        assert_eq!(c.marker_size_m, float("marker", "size_m"));
        assert_eq!(
            c.preset.name(),
            documented(text, "detector", "preset").as_str().unwrap()
        );
        assert_eq!(
            c.detector.min_axis_ratio,
            float("detector", "min_axis_ratio")
        );
        assert_eq!(
            i64::from(c.detector.min_contrast),
            int("detector", "min_contrast")
        );
        assert_eq!(
            c.detector.backend.name(),
            documented(text, "detector", "backend").as_str().unwrap()
        );
        assert!(!c.classifier.enabled);
        assert_eq!(c.pose, PoseModel::Geometric);
        assert_eq!(c.capture.fps, float("capture", "fps"));
        assert_eq!(c.capture.picam_stride, None);
        assert_eq!(
            c.capture.retry_max_ms as i64,
            int("capture", "retry_max_ms")
        );
        assert_eq!(
            c.tracking.lost_timeout_s,
            float("tracking", "lost_timeout_s")
        );
        assert_eq!(
            i64::from(c.tracking.full_frame_every),
            int("tracking", "full_frame_every")
        );
        assert_eq!(c.control.heading.kd, float("control", "heading_kd"));
        assert_eq!(c.control_rate_hz, float("control", "rate_hz"));
        assert_eq!(c.motors.timeout_ms as i64, int("motors", "timeout_ms"));
        assert_eq!(c.motors.wheel_base_m, float("motors", "wheel_base_m"));
        assert_eq!(c.motors, MotorsConfig::default());
        assert_eq!(c.web.stream_fps, float("web", "stream_fps"));
        assert_eq!(
            c.web.stream_resolution.name(),
            documented(text, "web", "stream_resolution")
                .as_str()
                .unwrap()
        );
        assert_eq!((c.web.listen, c.web.token.as_deref()), (None, None));
    }

    #[test]
    fn every_problem_is_reported_with_its_full_key() {
        let k = keys(
            r#"
            colour = "red"
            [camera]
            fx = -1
            cx = 5000
            lens = "wide"
            [marker]
            size_m = "big"
            [detector]
            threshold = "magic"
            min_axis_ratio = 1.5
            tile_size = 2
            min_contrast = 300
            max_diameter_px = -4
            [tracking]
            full_frame_every = 0
            [control]
            min_distance_m = 3
            [motors]
            wheel_base_m = "wide"
            "#,
        );
        assert_eq!(
            k,
            [
                "colour",
                "camera.lens",
                "camera.fx",
                "camera.cx",
                "marker.size_m",
                "detector.threshold",
                "detector.min_contrast",
                "detector.max_diameter_px",
                "detector.min_axis_ratio",
                "detector.tile_size",
                "tracking.full_frame_every",
                "control.min_distance_m",
                "motors.wheel_base_m",
            ]
        );
        let t = texts("[camera]\nfxx = 600\n");
        assert_eq!(
            t,
            ["camera.fxx: unknown key (expected one of: width, height, fx, fy, cx, cy, k1, k2)"]
        );
        let t = texts("colour = 1\n");
        assert_eq!(
            t,
            [
                "colour: unknown section (expected one of: camera, marker, detector, pose, \
              capture, tracking, control, motors, web)"
            ]
        );
    }

    #[test]
    fn syntax_errors_name_the_file_and_line() {
        let e = Config::parse("[camera]\nfx = = 3\n", "f.toml").unwrap_err();
        assert_eq!(e.len(), 1);
        assert_eq!(e[0].key, "f.toml");
        assert!(e[0].problem.contains("line 2, column"), "{}", e[0].problem);
    }

    #[test]
    fn a_section_that_is_not_a_table_is_an_issue() {
        assert_eq!(keys("marker = 3\n"), ["marker"]);
        assert_eq!(keys("control = 3\n"), ["control"]);
        assert_eq!(keys("[marker.extra]\nx = 1\n"), ["marker.extra"]);
    }
}
