//! The configuration file: TOML parsed raw with serde, then validated into a typed [`Config`].
//!
//! Parsing never stops at the first problem: unknown sections and keys, values of the wrong
//! type and values out of range are all collected as [`ConfigIssue`]s, each naming its key
//! (`detector.min_axis_ratio`), so that `follower check-config` can list every one of them.
//!
//! Today the file has `[camera]`, `[marker]`, `[detector]`, `[pose]` and `[capture]`; the motor
//! and control sections arrive with their issues. Every key is optional: a missing key takes
//! its default.

use std::path::Path;

use follower_control::{ControlConfig, TrackerConfig};
use follower_detector::marker::DEFAULT_MARKER_SIZE_M;
use follower_detector::{Backend, DetectorConfig, Intrinsics, ShapeMode, ThresholdMode};
use follower_motor::config::MotorsConfig;
use follower_pose::{BearingTable, CameraModel, PoseModel, ThesisModel};

use crate::config_follow;
use serde::de::{DeserializeOwned, Deserializer, Error as _, Visitor};
use serde::Deserialize;

/// Default focal length, pixels (the thesis' calibration of the Pi camera at 640x480).
pub const DEFAULT_FOCAL_PX: f64 = 604.0;
/// Default frame width of `[camera]`.
pub const DEFAULT_WIDTH: usize = 640;
/// Default frame height of `[camera]`.
pub const DEFAULT_HEIGHT: usize = 480;
/// Largest frame side accepted in `[camera]`.
pub const MAX_SIDE: i64 = 16384;
/// Largest marker side accepted, metres.
pub const MAX_MARKER_SIZE_M: f64 = 10.0;

pub use follower_core::ConfigIssue;

/// Which detector settings the `[detector]` keys start from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// [`DetectorConfig::default`]: adaptive threshold, ellipse shape test.
    #[default]
    Default,
    /// [`DetectorConfig::seed`]: the thesis' Otsu threshold and bounding-box ratio test.
    Seed,
}

impl Preset {
    /// The detector settings of this preset.
    pub fn detector_config(self) -> DetectorConfig {
        match self {
            Preset::Default => DetectorConfig::default(),
            Preset::Seed => DetectorConfig::seed(),
        }
    }

    /// Name as written in the file.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Default => "default",
            Preset::Seed => "seed",
        }
    }
}

/// The circle classifier of `detector.classifier` and `detector.classifier_model`.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct ClassifierSetting {
    /// Whether candidates pass the SVM + k-NN classifier (`classifier = "svm-knn"`).
    pub enabled: bool,
    /// The model file as written (relative paths are relative to the config file); `None`:
    /// the model built into the binary (`config/circle-classifier.bin`).
    pub model: Option<std::path::PathBuf>,
}

/// The camera of `[camera]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraConfig {
    /// Frame width the intrinsics are for, pixels.
    pub width: usize,
    /// Frame height the intrinsics are for, pixels.
    pub height: usize,
    /// Pinhole intrinsics.
    pub intrinsics: Intrinsics,
    /// Radial distortion coefficients `k1`, `k2` (0 and 0: none).
    pub distortion: [f64; 2],
}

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
            control_rate_hz: config_follow::DEFAULT_RATE_HZ,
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
        let mut table: toml::Table = toml::from_str(text).map_err(|e| {
            vec![ConfigIssue::new(
                origin,
                format!("invalid TOML{}: {}", location(text, e.span()), e.message()),
            )]
        })?;
        let mut issues = Vec::new();
        let has_camera = matches!(table.get("camera"), Some(toml::Value::Table(_)));
        strip_unknown::<RawConfig>(&mut table, "", &mut issues);
        let mut section = |name: &str| -> toml::Table {
            match table.remove(name) {
                None => toml::Table::new(),
                Some(toml::Value::Table(mut t)) => {
                    match name {
                        "camera" => strip_unknown::<RawCamera>(&mut t, name, &mut issues),
                        "marker" => strip_unknown::<RawMarker>(&mut t, name, &mut issues),
                        "pose" => strip_unknown::<RawPose>(&mut t, name, &mut issues),
                        "capture" => strip_unknown::<RawCapture>(&mut t, name, &mut issues),
                        "detector" => strip_unknown::<RawDetector>(&mut t, name, &mut issues),
                        // Checked key by key by config_follow.
                        _ => {}
                    }
                    t
                }
                Some(other) => {
                    issues.push(ConfigIssue::new(
                        name,
                        format!("must be a table ([{name}]), got {}", other.type_str()),
                    ));
                    toml::Table::new()
                }
            }
        };
        let (camera_t, marker_t, detector_t, pose_t, capture_t) = (
            section("camera"),
            section("marker"),
            section("detector"),
            section("pose"),
            section("capture"),
        );
        let (tracking_t, control_t, motors_t) =
            (section("tracking"), section("control"), section("motors"));
        let tracking = config_follow::tracking(tracking_t, &mut issues);
        let (control, control_rate_hz) = config_follow::control(control_t, &mut issues);
        let motors = config_follow::motors(motors_t, &mut issues);
        let raw = RawConfig {
            capture: deserialize_section(capture_t, "capture", &mut issues),
            camera: deserialize_section(camera_t, "camera", &mut issues),
            marker: deserialize_section(marker_t, "marker", &mut issues),
            detector: deserialize_section(detector_t, "detector", &mut issues),
            pose: deserialize_section(pose_t, "pose", &mut issues),
            tracking: None,
            control: None,
            motors: None,
        };
        let mut config = raw.validate(has_camera, &mut issues);
        config.tracking = tracking;
        config.control = control;
        config.control_rate_hz = control_rate_hz;
        config.motors = motors;
        if issues.is_empty() {
            Ok(config)
        } else {
            Err(issues)
        }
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

// ---------------------------------------------------------------------------------------------
// Raw schema. Each section is a serde struct with `deny_unknown_fields`; every field is a
// `Checked<T>`, which keeps a wrong-typed value's error instead of aborting the parse. Unknown
// keys are found and reported (all of them) before deserialising, from the struct's own field
// list, so the schema is written once.

/// The file's top level.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig {
    #[serde(default)]
    camera: RawCamera,
    #[serde(default)]
    marker: RawMarker,
    #[serde(default)]
    detector: RawDetector,
    #[serde(default)]
    pose: RawPose,
    capture: RawCapture,
    // Read by `config_follow` from the raw table; listed here so that the top level knows
    // the section names (never filled in).
    #[allow(dead_code)]
    tracking: Option<toml::Table>,
    #[allow(dead_code)]
    control: Option<toml::Table>,
    #[allow(dead_code)]
    motors: Option<toml::Table>,
}

/// `[camera]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    width: Option<Checked<i64>>,
    height: Option<Checked<i64>>,
    fx: Option<Checked<f64>>,
    fy: Option<Checked<f64>>,
    cx: Option<Checked<f64>>,
    cy: Option<Checked<f64>>,
    k1: Option<Checked<f64>>,
    k2: Option<Checked<f64>>,
}

/// `[pose]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPose {
    model: Option<Checked<RawPoseModel>>,
    k_px_m: Option<Checked<f64>>,
    bearing_table: Option<Checked<Vec<[f64; 2]>>>,
}

/// `pose.model`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(rename_all = "lowercase")]
enum RawPoseModel {
    Geometric,
    Thesis,
}

/// `[marker]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMarker {
    size_m: Option<Checked<f64>>,
}

/// `[detector]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDetector {
    preset: Option<Checked<Preset>>,
    threshold: Option<Checked<RawThreshold>>,
    shape: Option<Checked<RawShape>>,
    min_diameter_px: Option<Checked<f64>>,
    max_diameter_px: Option<Checked<f64>>,
    min_axis_ratio: Option<Checked<f64>>,
    min_contrast: Option<Checked<i64>>,
    tile_size: Option<Checked<i64>>,
    opening: Option<Checked<bool>>,
    allow_two_circles: Option<Checked<bool>>,
    backend: Option<Checked<RawBackend>>,
    classifier: Option<Checked<RawClassifier>>,
    classifier_model: Option<Checked<String>>,
}

/// `detector.backend`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(rename_all = "lowercase")]
enum RawBackend {
    Cc,
    Hough,
}

/// `detector.classifier`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum RawClassifier {
    None,
    SvmKnn,
}

/// `detector.threshold`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(rename_all = "lowercase")]
enum RawThreshold {
    Adaptive,
    Otsu,
}

/// `detector.shape`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(rename_all = "lowercase")]
enum RawShape {
    Ellipse,
    Bbox,
}

/// A value deserialised leniently: a wrong type becomes a kept error message.
#[derive(Debug)]
struct Checked<T>(Result<T, String>);

impl<'de, T: DeserializeOwned> Deserialize<'de> for Checked<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let value = toml::Value::deserialize(d)?;
        Ok(Checked(
            T::deserialize(value).map_err(|e| e.message().to_string()),
        ))
    }
}

/// Takes a present, well-typed value; records the type error of a wrong one.
fn take<T>(v: Option<Checked<T>>, key: &str, issues: &mut Vec<ConfigIssue>) -> Option<T> {
    match v?.0 {
        Ok(x) => Some(x),
        Err(problem) => {
            issues.push(ConfigIssue::new(key, problem));
            None
        }
    }
}

/// Deserialises one section (unknown keys already removed); a failure, which `Checked` fields
/// make unexpected, is reported against the section.
fn deserialize_section<T: DeserializeOwned + Default>(
    table: toml::Table,
    name: &str,
    issues: &mut Vec<ConfigIssue>,
) -> T {
    T::deserialize(toml::Value::Table(table)).unwrap_or_else(|e| {
        issues.push(ConfigIssue::new(name, e.message().to_string()));
        T::default()
    })
}

/// Removes (and reports) the keys of `table` that `T` does not have.
fn strip_unknown<T: DeserializeOwned>(
    table: &mut toml::Table,
    section: &str,
    issues: &mut Vec<ConfigIssue>,
) {
    let known = field_names::<T>();
    let unknown: Vec<String> = table
        .keys()
        .filter(|k| !known.contains(&k.as_str()))
        .cloned()
        .collect();
    for key in unknown {
        table.remove(&key);
        let (path, what) = if section.is_empty() {
            (key, "section")
        } else {
            (format!("{section}.{key}"), "key")
        };
        issues.push(ConfigIssue::new(
            path,
            format!("unknown {what} (expected one of: {})", known.join(", ")),
        ));
    }
}

/// The field names of a serde struct, read from its derived `Deserialize`.
fn field_names<T: DeserializeOwned>() -> &'static [&'static str] {
    struct Introspect<'a>(&'a mut &'static [&'static str]);
    impl<'de> Deserializer<'de> for Introspect<'_> {
        type Error = serde::de::value::Error;
        fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Self::Error> {
            Err(Self::Error::custom("not a struct"))
        }
        fn deserialize_struct<V: Visitor<'de>>(
            self,
            _name: &'static str,
            fields: &'static [&'static str],
            _visitor: V,
        ) -> Result<V::Value, Self::Error> {
            *self.0 = fields;
            Err(Self::Error::custom("field names read"))
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes
            byte_buf option unit unit_struct newtype_struct seq tuple tuple_struct map enum
            identifier ignored_any
        }
    }
    let mut fields: &'static [&'static str] = &[];
    let _ = T::deserialize(Introspect(&mut fields));
    fields
}

// ---------------------------------------------------------------------------------------------
// Validation.

impl RawConfig {
    fn validate(mut self, has_camera: bool, issues: &mut Vec<ConfigIssue>) -> Config {
        let camera = has_camera.then(|| self.camera.validate(issues));
        let marker_size_m = match take(self.marker.size_m, "marker.size_m", issues) {
            None => DEFAULT_MARKER_SIZE_M,
            Some(s) if s.is_finite() && s > 0.0 && s <= MAX_MARKER_SIZE_M => s,
            Some(s) => {
                issues.push(ConfigIssue::new(
                    "marker.size_m",
                    format!("must be in metres, above 0 and at most {MAX_MARKER_SIZE_M}, got {s}"),
                ));
                DEFAULT_MARKER_SIZE_M
            }
        };
        let classifier = self.detector.classifier_setting(issues);
        let (preset, detector) = self.detector.validate(issues);
        let pose = self.pose.validate(issues);
        Config {
            camera,
            marker_size_m,
            preset,
            detector,
            classifier,
            pose,
            capture: self.capture.validate(issues),
            tracking: TrackerConfig::default(),
            control: ControlConfig::default(),
            motors: MotorsConfig::default(),
            control_rate_hz: config_follow::DEFAULT_RATE_HZ,
        }
    }
}

impl RawCamera {
    fn validate(self, issues: &mut Vec<ConfigIssue>) -> CameraConfig {
        let mut side = |v, key: &str, default: usize| match take(v, key, issues) {
            None => default,
            Some(n) if (1..=MAX_SIDE).contains(&n) => n as usize,
            Some(n) => {
                issues.push(ConfigIssue::new(
                    key,
                    format!("must be a whole number of pixels in 1..={MAX_SIDE}, got {n}"),
                ));
                default
            }
        };
        let width = side(self.width, "camera.width", DEFAULT_WIDTH);
        let height = side(self.height, "camera.height", DEFAULT_HEIGHT);

        let mut focal = |v: Option<Checked<f64>>, key: &str| {
            let f = take(v, key, issues)?;
            if f.is_finite() && f > 0.0 {
                Some(f)
            } else {
                issues.push(ConfigIssue::new(
                    key,
                    format!("must be a positive focal length in pixels, got {f}"),
                ));
                None
            }
        };
        let fx = focal(self.fx, "camera.fx");
        let fy = focal(self.fy, "camera.fy");
        let fx_final = fx.or(fy).unwrap_or(DEFAULT_FOCAL_PX);
        let fy_final = fy.or(fx).unwrap_or(DEFAULT_FOCAL_PX);

        let mut principal = |v: Option<Checked<f64>>, key: &str, size: usize| {
            let default = size as f64 / 2.0;
            match take(v, key, issues) {
                None => default,
                Some(c) if c.is_finite() && (0.0..=size as f64).contains(&c) => c,
                Some(c) => {
                    let dim = if key.ends_with("cx") {
                        "width"
                    } else {
                        "height"
                    };
                    issues.push(ConfigIssue::new(
                        key,
                        format!("must lie in the frame, 0..={size} (camera.{dim}), got {c}"),
                    ));
                    default
                }
            }
        };
        let cx = principal(self.cx, "camera.cx", width);
        let cy = principal(self.cy, "camera.cy", height);
        let mut coefficient = |v: Option<Checked<f64>>, key: &str| match take(v, key, issues) {
            None => 0.0,
            Some(k) if k.is_finite() => k,
            Some(k) => {
                issues.push(ConfigIssue::new(
                    key,
                    format!("must be a finite number, got {k}"),
                ));
                0.0
            }
        };
        let k1 = coefficient(self.k1, "camera.k1");
        let k2 = coefficient(self.k2, "camera.k2");
        let intrinsics = Intrinsics {
            fx: fx_final,
            fy: fy_final,
            cx,
            cy,
        };
        if let Err(e) = CameraModel::new(intrinsics, k1, k2).validate(width, height) {
            if e.key == "camera.k1" || e.key == "camera.k2" {
                issues.push(ConfigIssue::new(e.key, e.problem));
            }
        }
        CameraConfig {
            width,
            height,
            intrinsics,
            distortion: [k1, k2],
        }
    }
}

impl RawPose {
    fn validate(self, issues: &mut Vec<ConfigIssue>) -> PoseModel {
        let model = take(self.model, "pose.model", issues);
        let k = take(self.k_px_m, "pose.k_px_m", issues);
        let table = take(self.bearing_table, "pose.bearing_table", issues).and_then(|points| {
            BearingTable::new(points)
                .map_err(|e| issues.push(ConfigIssue::new(e.key, e.problem)))
                .ok()
        });
        match model {
            None | Some(RawPoseModel::Geometric) => PoseModel::Geometric,
            Some(RawPoseModel::Thesis) => {
                let Some(k_px_m) = k else {
                    issues.push(ConfigIssue::new(
                        "pose.k_px_m",
                        "is required with model = \"thesis\" (D = k / d, pixel-metres; \
                         `follower calibrate thesis` measures it)",
                    ));
                    return PoseModel::Geometric;
                };
                let thesis = ThesisModel {
                    k_px_m,
                    bearing_table: table,
                };
                match thesis.validate() {
                    Ok(()) => PoseModel::Thesis(thesis),
                    Err(e) => {
                        issues.push(ConfigIssue::new(e.key, e.problem));
                        PoseModel::Geometric
                    }
                }
            }
        }
    }
}

impl RawDetector {
    /// `classifier` and `classifier_model` (taken out before the detector keys).
    fn classifier_setting(&mut self, issues: &mut Vec<ConfigIssue>) -> ClassifierSetting {
        let enabled = take(self.classifier.take(), "detector.classifier", issues)
            .is_some_and(|c| matches!(c, RawClassifier::SvmKnn));
        let model = take(
            self.classifier_model.take(),
            "detector.classifier_model",
            issues,
        );
        if model.as_deref() == Some("") {
            issues.push(ConfigIssue::new(
                "detector.classifier_model",
                "must be a file path (leave the key out for the built-in model)",
            ));
        }
        ClassifierSetting {
            enabled,
            model: model.filter(|m| !m.is_empty()).map(Into::into),
        }
    }

    fn validate(self, issues: &mut Vec<ConfigIssue>) -> (Preset, DetectorConfig) {
        let preset = take(self.preset, "detector.preset", issues).unwrap_or_default();
        let base = preset.detector_config();
        let mut c = base;
        if let Some(t) = take(self.threshold, "detector.threshold", issues) {
            c.threshold = match t {
                RawThreshold::Adaptive => ThresholdMode::Adaptive,
                RawThreshold::Otsu => ThresholdMode::Otsu,
            };
        }
        if let Some(s) = take(self.shape, "detector.shape", issues) {
            c.shape = match s {
                RawShape::Ellipse => ShapeMode::Ellipse,
                RawShape::Bbox => ShapeMode::BoundingBox,
            };
        }
        if let Some(v) = take(self.min_diameter_px, "detector.min_diameter_px", issues) {
            c.min_diameter_px = v;
        }
        if let Some(v) = take(self.max_diameter_px, "detector.max_diameter_px", issues) {
            c.max_diameter_px = v;
        }
        if let Some(v) = take(self.min_axis_ratio, "detector.min_axis_ratio", issues) {
            c.min_axis_ratio = v;
        }
        if let Some(v) = take(self.min_contrast, "detector.min_contrast", issues) {
            match u8::try_from(v) {
                Ok(v) => c.min_contrast = v,
                Err(_) => issues.push(ConfigIssue::new(
                    "detector.min_contrast",
                    format!("must be a grey-level difference in 0..=255, got {v}"),
                )),
            }
        }
        if let Some(v) = take(self.tile_size, "detector.tile_size", issues) {
            match usize::try_from(v) {
                Ok(v) => c.tile_size = v,
                Err(_) => issues.push(ConfigIssue::new(
                    "detector.tile_size",
                    format!("must be a whole number of pixels, got {v}"),
                )),
            }
        }
        if let Some(v) = take(self.opening, "detector.opening", issues) {
            c.opening = v;
        }
        if let Some(v) = take(self.allow_two_circles, "detector.allow_two_circles", issues) {
            c.allow_two_circles = v;
        }
        if let Some(b) = take(self.backend, "detector.backend", issues) {
            c.backend = match b {
                RawBackend::Cc => Backend::ConnectedComponents,
                RawBackend::Hough => Backend::Hough,
            };
        }
        // The detector's own rules decide the ranges. They report the first bad key; put that
        // key back to the preset's value and ask again, until all are found.
        let mut reported: Vec<&'static str> = Vec::new();
        while let Err(e) = c.validate() {
            if reported.contains(&e.key) || !reset_key(&mut c, &base, e.key) {
                issues.push(ConfigIssue::new(format!("detector.{}", e.key), e.problem));
                break;
            }
            issues.push(ConfigIssue::new(format!("detector.{}", e.key), e.problem));
            reported.push(e.key);
        }
        (preset, c)
    }
}

/// Puts `key` of `c` back to its value in `base`; false for a key this module does not know.
fn reset_key(c: &mut DetectorConfig, base: &DetectorConfig, key: &str) -> bool {
    match key {
        "threshold" => c.threshold = base.threshold,
        "shape" => c.shape = base.shape,
        "min_diameter_px" => c.min_diameter_px = base.min_diameter_px,
        "max_diameter_px" => c.max_diameter_px = base.max_diameter_px,
        "min_axis_ratio" => c.min_axis_ratio = base.min_axis_ratio,
        "min_contrast" => c.min_contrast = base.min_contrast,
        "tile_size" => c.tile_size = base.tile_size,
        "opening" => c.opening = base.opening,
        "allow_two_circles" => c.allow_two_circles = base.allow_two_circles,
        _ => return false,
    }
    true
}

// ---------------------------------------------------------------------------------------------
// `[capture]`: what is asked of a live camera (`follower record`, later `run`).

/// The capture settings of `[capture]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CaptureConfig {
    /// Frame width asked of the camera, pixels.
    pub width: usize,
    /// Frame height asked of the camera, pixels.
    pub height: usize,
    /// Frame rate asked of the camera.
    pub fps: f64,
    /// Bytes per Y row of the Pi camera's YUV420 stream; `None`: the width rounded up to 64.
    pub picam_stride: Option<usize>,
    /// First reconnection delay, milliseconds.
    pub retry_initial_ms: u64,
    /// Longest reconnection delay, milliseconds.
    pub retry_max_ms: u64,
}

impl Default for CaptureConfig {
    fn default() -> Self {
        Self {
            width: DEFAULT_WIDTH,
            height: DEFAULT_HEIGHT,
            fps: 30.0,
            picam_stride: None,
            retry_initial_ms: 100,
            retry_max_ms: 5000,
        }
    }
}

/// `[capture]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCapture {
    width: Option<Checked<i64>>,
    height: Option<Checked<i64>>,
    fps: Option<Checked<f64>>,
    picam_stride: Option<Checked<i64>>,
    retry_initial_ms: Option<Checked<i64>>,
    retry_max_ms: Option<Checked<i64>>,
}

impl RawCapture {
    fn validate(self, issues: &mut Vec<ConfigIssue>) -> CaptureConfig {
        let d = CaptureConfig::default();
        let mut int = |v, key: &str, range: std::ops::RangeInclusive<i64>, what: &str| {
            let n = take(v, key, issues)?;
            if range.contains(&n) {
                Some(n)
            } else {
                issues.push(ConfigIssue::new(
                    key,
                    format!(
                        "must be {what} in {}..={}, got {n}",
                        range.start(),
                        range.end()
                    ),
                ));
                None
            }
        };
        let width = int(
            self.width,
            "capture.width",
            1..=MAX_SIDE,
            "a number of pixels",
        );
        let height = int(
            self.height,
            "capture.height",
            1..=MAX_SIDE,
            "a number of pixels",
        );
        let stride = int(
            self.picam_stride,
            "capture.picam_stride",
            0..=4 * MAX_SIDE,
            "a number of bytes (0: width rounded up to 64)",
        );
        let initial = int(
            self.retry_initial_ms,
            "capture.retry_initial_ms",
            1..=60_000,
            "milliseconds",
        );
        let max = int(
            self.retry_max_ms,
            "capture.retry_max_ms",
            1..=600_000,
            "milliseconds",
        );
        let fps = match take(self.fps, "capture.fps", issues) {
            None => d.fps,
            Some(f) if f.is_finite() && f > 0.0 && f <= 1000.0 => f,
            Some(f) => {
                issues.push(ConfigIssue::new(
                    "capture.fps",
                    format!("must be frames per second in (0, 1000], got {f}"),
                ));
                d.fps
            }
        };
        let c = CaptureConfig {
            width: width.map_or(d.width, |n| n as usize),
            height: height.map_or(d.height, |n| n as usize),
            fps,
            picam_stride: stride.filter(|&s| s > 0).map(|s| s as usize),
            retry_initial_ms: initial.map_or(d.retry_initial_ms, |n| n as u64),
            retry_max_ms: max.map_or(d.retry_max_ms, |n| n as u64),
        };
        if c.picam_stride.is_some_and(|s| s < c.width) {
            issues.push(ConfigIssue::new(
                "capture.picam_stride",
                format!("must be 0 or at least capture.width ({})", c.width),
            ));
        }
        if c.retry_max_ms < c.retry_initial_ms {
            issues.push(ConfigIssue::new(
                "capture.retry_max_ms",
                format!(
                    "must not be below capture.retry_initial_ms ({})",
                    c.retry_initial_ms
                ),
            ));
        }
        c
    }
}

#[cfg(test)]
mod capture_tests {
    use super::*;

    #[test]
    fn capture_section_maps_and_reports_every_problem() {
        let c = Config::parse(
            "[capture]\nwidth = 500\nheight = 376\nfps = 15\npicam_stride = 512\nretry_initial_ms = 50\nretry_max_ms = 800\n",
            "t",
        )
        .unwrap();
        assert_eq!(
            c.capture,
            CaptureConfig {
                width: 500,
                height: 376,
                fps: 15.0,
                picam_stride: Some(512),
                retry_initial_ms: 50,
                retry_max_ms: 800,
            }
        );
        assert_eq!(
            Config::parse("[capture]\npicam_stride = 0\n", "t")
                .unwrap()
                .capture
                .picam_stride,
            None
        );
        let issues: Vec<String> = Config::parse(
            "[capture]\nwidth = 0\nfps = -1\npicam_stride = 100\nretry_initial_ms = 900\nretry_max_ms = 10\nexposure = 3\n",
            "t",
        )
        .unwrap_err()
        .into_iter()
        .map(|i| i.key)
        .collect();
        assert_eq!(
            issues,
            [
                "capture.exposure",
                "capture.width",
                "capture.fps",
                "capture.picam_stride",
                "capture.retry_max_ms"
            ]
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn keys(text: &str) -> Vec<String> {
        Config::parse(text, "t.toml")
            .unwrap_err()
            .into_iter()
            .map(|i| i.key)
            .collect()
    }

    #[test]
    fn empty_file_is_the_defaults() {
        assert_eq!(Config::parse("", "t").unwrap(), Config::default());
    }

    #[test]
    fn field_lists_are_read_from_the_schema() {
        assert_eq!(
            field_names::<RawConfig>(),
            ["camera", "marker", "detector", "pose", "capture", "tracking", "control", "motors"]
        );
        assert_eq!(
            field_names::<RawPose>(),
            ["model", "k_px_m", "bearing_table"]
        );
        assert_eq!(field_names::<RawMarker>(), ["size_m"]);
        assert_eq!(field_names::<RawDetector>().len(), 13);
    }

    #[test]
    fn full_file_maps_onto_typed_settings() {
        let c = Config::parse(
            r#"
            [camera]
            width = 1280
            height = 720
            fx = 900
            cy = 300.5
            [marker]
            size_m = 0.2
            [detector]
            preset = "seed"
            shape = "ellipse"
            min_contrast = 30
            tile_size = 16
            opening = false
            "#,
            "t",
        )
        .unwrap();
        let cam = c.camera.unwrap();
        assert_eq!((cam.width, cam.height), (1280, 720));
        assert_eq!(
            cam.intrinsics,
            Intrinsics {
                fx: 900.0,
                fy: 900.0,
                cx: 640.0,
                cy: 300.5
            }
        );
        assert_eq!(c.marker_size_m, 0.2);
        assert_eq!(c.preset, Preset::Seed);
        assert_eq!(c.detector.threshold, ThresholdMode::Otsu);
        assert_eq!(c.detector.shape, ShapeMode::Ellipse);
        assert_eq!((c.detector.min_contrast, c.detector.tile_size), (30, 16));
        assert!(!c.detector.opening);
    }

    #[test]
    fn distortion_and_the_thesis_model() {
        let c = Config::parse(
            r#"
            [camera]
            k1 = -0.21
            k2 = 0.05
            [pose]
            model = "thesis"
            k_px_m = 21.77
            bearing_table = [[100.0, 9.5], [-100.0, -9.0], [0.0, 0.0]]
            "#,
            "t",
        )
        .unwrap();
        assert_eq!(c.camera.unwrap().distortion, [-0.21, 0.05]);
        let PoseModel::Thesis(t) = &c.pose else {
            panic!("thesis model expected, got {:?}", c.pose);
        };
        assert_eq!(t.k_px_m, 21.77);
        assert_eq!(t.bearing_table.as_ref().unwrap().bearing_deg(50.0), 4.75);
        // Geometric is the default, and the calibrated constants may stay in the file.
        let c = Config::parse("[pose]\nk_px_m = 20.0\n", "t").unwrap();
        assert_eq!(c.pose, PoseModel::Geometric);
    }

    #[test]
    fn following_sections_are_read_and_checked() {
        let c = Config::parse(
            "[tracking]\nlost_timeout_s = 0.8\n[control]\nfollow_distance_m = 1.5\n[motors]\nwheel_base_m = 0.2\n",
            "t",
        )
        .unwrap();
        assert_eq!(c.tracking.lost_timeout_s, 0.8);
        assert_eq!(c.control.follow_distance_m, 1.5);
        assert_eq!(c.motors.wheel_base_m, 0.2);
        assert_eq!(
            keys("[control]\nmin_distance_m = 3\n[tracking]\nfull_frame_every = 0\n"),
            ["tracking.full_frame_every", "control.min_distance_m"]
        );
        assert_eq!(keys("control = 3\n"), ["control"]);
    }

    #[test]
    fn pose_problems_name_their_key() {
        assert_eq!(keys("[pose]\nmodel = \"thesis\"\n"), ["pose.k_px_m"]);
        assert_eq!(
            keys("[pose]\nmodel = \"thesis\"\nk_px_m = -3\n"),
            ["pose.k_px_m"]
        );
        assert_eq!(
            keys("[pose]\nbearing_table = [[1.0, 2.0]]\n"),
            ["pose.bearing_table"]
        );
        assert_eq!(
            keys("[pose]\nbearing_table = [[1.0, 2.0], [1.0, 3.0]]\n"),
            ["pose.bearing_table"]
        );
        assert_eq!(keys("[pose]\nmodel = \"magic\"\n"), ["pose.model"]);
        assert_eq!(keys("[pose]\nk = 1\n"), ["pose.k"]);
        // A lens whose distortion folds the frame back, and a non-number.
        assert_eq!(
            keys("[camera]\nfx = 300\nfy = 300\nk1 = -0.9\n"),
            ["camera.k1"]
        );
        assert_eq!(keys("[camera]\nk2 = \"x\"\n"), ["camera.k2"]);
    }

    #[test]
    fn every_problem_is_reported_with_its_key() {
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
            "#,
        );
        for want in [
            "colour",
            "camera.fx",
            "camera.cx",
            "camera.lens",
            "marker.size_m",
            "detector.threshold",
            "detector.min_axis_ratio",
            "detector.tile_size",
            "detector.min_contrast",
            "detector.max_diameter_px",
        ] {
            assert!(k.iter().any(|x| x == want), "{want} missing from {k:?}");
        }
    }

    #[test]
    fn syntax_errors_name_the_file_and_line() {
        let e = Config::parse("[camera]\nfx = = 3\n", "f.toml").unwrap_err();
        assert_eq!(e.len(), 1);
        assert_eq!(e[0].key, "f.toml");
        assert!(e[0].problem.contains("line 2"), "{}", e[0].problem);
    }

    #[test]
    fn a_section_that_is_not_a_table_is_an_issue() {
        assert_eq!(keys("marker = 3\n"), ["marker"]);
        assert_eq!(keys("[marker.extra]\nx = 1\n"), ["marker.extra"]);
    }
}
