//! `[detector]`: the preset the detector settings start from, the keys that override it, and
//! the circle classifier. The ranges are the detector crate's own rules.

use std::path::PathBuf;

use follower_detector::{Backend, ClassifierChoice, DetectorConfig, ShapeMode, ThresholdMode};
use serde::Deserialize;

use super::reader::Section;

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
    pub model: Option<PathBuf>,
}

/// Everything `[detector]` says.
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct DetectorSection {
    pub preset: Preset,
    pub config: DetectorConfig,
    pub classifier: ClassifierSetting,
}

/// Reads `[detector]`.
pub(super) fn read(s: &mut Section<'_>) -> DetectorSection {
    let preset: Preset = s.value("preset").unwrap_or_default();
    let mut c = preset.detector_config();
    if let Some(t) = s.named::<ThresholdMode>("threshold") {
        c.threshold = t;
    }
    if let Some(shape) = s.named::<ShapeMode>("shape") {
        c.shape = shape;
    }
    s.set("min_diameter_px", &mut c.min_diameter_px);
    s.set("max_diameter_px", &mut c.max_diameter_px);
    s.set("min_axis_ratio", &mut c.min_axis_ratio);
    if let Some(v) = s.checked(
        "min_contrast",
        |v: i64| u8::try_from(v).is_ok(),
        |v| format!("must be a grey-level difference in 0..=255, got {v}"),
    ) {
        c.min_contrast = v as u8;
    }
    if let Some(v) = s.checked(
        "tile_size",
        |v: i64| v >= 0,
        |v| format!("must be a whole number of pixels, got {v}"),
    ) {
        c.tile_size = v as usize;
    }
    s.set("opening", &mut c.opening);
    s.set("allow_two_circles", &mut c.allow_two_circles);
    if let Some(b) = s.named::<Backend>("backend") {
        c.backend = b;
    }
    let enabled = s.named::<ClassifierChoice>("classifier") == Some(ClassifierChoice::SvmKnn);
    let model: Option<String> = s.value("classifier_model");
    if model.as_deref() == Some("") {
        s.issue(
            "classifier_model",
            "must be a file path (leave the key out for the built-in model)",
        );
    }
    s.push(c.issues());
    DetectorSection {
        preset,
        config: c,
        classifier: ClassifierSetting {
            enabled,
            model: model.filter(|m| !m.is_empty()).map(Into::into),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::tests::keys;
    use crate::config::Config;

    #[test]
    fn a_preset_and_the_keys_over_it() {
        let c = Config::parse(
            "[detector]\npreset = \"seed\"\nshape = \"ellipse\"\nmin_contrast = 30\ntile_size = 16\nopening = false\nbackend = \"hough\"\nclassifier = \"svm-knn\"\nclassifier_model = \"m.bin\"\n",
            "t",
        )
        .unwrap();
        assert_eq!(c.preset, Preset::Seed);
        assert_eq!(c.detector.threshold, ThresholdMode::Otsu);
        assert_eq!(c.detector.shape, ShapeMode::Ellipse);
        assert_eq!((c.detector.min_contrast, c.detector.tile_size), (30, 16));
        assert!(!c.detector.opening);
        assert_eq!(c.detector.backend, Backend::Hough);
        assert_eq!(
            c.classifier,
            ClassifierSetting {
                enabled: true,
                model: Some("m.bin".into())
            }
        );
    }

    #[test]
    fn every_detector_problem_is_named() {
        assert_eq!(
            keys(
                "[detector]\nthreshold = \"magic\"\nmin_axis_ratio = 1.5\ntile_size = 2\n\
                 min_contrast = 300\nmax_diameter_px = -4\nbackend = 3\nclassifier_model = \"\"\n"
            ),
            [
                "detector.threshold",
                "detector.min_contrast",
                "detector.backend",
                "detector.classifier_model",
                "detector.max_diameter_px",
                "detector.min_axis_ratio",
                "detector.tile_size",
            ]
        );
        let e = Config::parse("[detector]\nbackend = \"sobel\"\n", "t").unwrap_err();
        assert_eq!(
            e[0].to_string(),
            "detector.backend: unknown backend \"sobel\" (expected one of: cc, hough)"
        );
    }
}
