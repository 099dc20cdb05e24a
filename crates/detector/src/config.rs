//! Detector settings, with the thesis-faithful `seed` preset beside the default.
//!
//! The settings chosen by name (the backend, the threshold, the shape test, the classifier)
//! parse from and print as the names of the configuration file and the command line
//! (`FromStr` and `Display`), so those names are written once, here.

use follower_core::ConfigIssue;

use crate::error::UnknownName;

/// `NAMES`, `name()`, `Display` and `FromStr` of an enum chosen by name.
macro_rules! named {
    ($ty:ident, $what:literal, { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $ty {
            /// The names accepted, as in the configuration file and on the command line.
            pub const NAMES: &'static [&'static str] = &[$($name),+];

            /// The name of this choice.
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }
        }

        impl std::fmt::Display for $ty {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl std::str::FromStr for $ty {
            type Err = UnknownName;

            fn from_str(s: &str) -> Result<Self, UnknownName> {
                match s {
                    $($name => Ok($ty::$variant),)+
                    _ => Err(UnknownName {
                        what: $what,
                        given: s.to_owned(),
                        expected: Self::NAMES,
                    }),
                }
            }
        }
    };
}

/// How the frame is binarised into dark candidate pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ThresholdMode {
    /// One global Otsu threshold (the thesis' method).
    Otsu,
    /// A local threshold per tile: the midpoint of the darkest and brightest pixel in the
    /// tile's neighbourhood, where that neighbourhood has contrast (robust to shadows,
    /// gradients and bright light sources).
    #[default]
    Adaptive,
}

/// How a blob's shape is judged circular.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ShapeMode {
    /// The thesis' bounding-box aspect ratio in 0.9..1.1: the marker must face the camera.
    BoundingBox,
    /// The blob must fill the ellipse of its second moments and fit its bounding box, with an
    /// axis ratio down to `min_axis_ratio`: tilted circles pass.
    #[default]
    Ellipse,
}

/// How circle candidates are found before the filters and recognition.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Backend {
    /// Connected components of the thresholded frame (threshold, opening, labelling).
    #[default]
    ConnectedComponents,
    /// The gradient Hough circle transform on the grey levels ([`crate::hough`]).
    Hough,
}

named!(Backend, "backend", { ConnectedComponents => "cc", Hough => "hough" });
named!(ThresholdMode, "threshold", { Adaptive => "adaptive", Otsu => "otsu" });
named!(ShapeMode, "shape", { Ellipse => "ellipse", BoundingBox => "bbox" });

/// Whether recognition asks a circle classifier about its candidates
/// ([`Detector::set_classifier`](crate::Detector::set_classifier) installs the model).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ClassifierChoice {
    /// No classifier: every candidate that passes the filters goes to recognition.
    #[default]
    None,
    /// The thesis' linear SVMs (one per circle-size subclass and non-circle), then k-NN on
    /// their prediction vectors ([`crate::classifier`]).
    SvmKnn,
}

named!(ClassifierChoice, "classifier", { None => "none", SvmKnn => "svm-knn" });

/// Detector settings. Build with [`DetectorConfig::default`] or [`DetectorConfig::seed`] and
/// adjust fields; [`Detector::new`](crate::Detector::new) validates them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetectorConfig {
    /// How candidates are found.
    pub backend: Backend,
    /// Binarisation method.
    pub threshold: ThresholdMode,
    /// Shape filter.
    pub shape: ShapeMode,
    /// Smallest circle diameter considered, pixels (>= 2).
    pub min_diameter_px: f64,
    /// Largest circle diameter considered, pixels; 0 means half the image's smaller side.
    pub max_diameter_px: f64,
    /// Smallest minor/major axis ratio a circle may show (cos of the largest tilt), 0.2..=1.
    pub min_axis_ratio: f64,
    /// Adaptive mode: least grey-level difference between a neighbourhood's darkest and
    /// brightest pixel for it to be thresholded locally (it must also reach a quarter of the
    /// local paper level); flatter tiles are wholly dark or wholly bright.
    pub min_contrast: u8,
    /// Adaptive mode: tile side in pixels (4..=64); the neighbourhood is 3x3 tiles.
    pub tile_size: usize,
    /// Apply the 3x3 morphological opening that splits circles joined by blur.
    pub opening: bool,
    /// Accept markers seen by only two circles when the others fall outside the image.
    pub allow_two_circles: bool,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            backend: Backend::ConnectedComponents,
            threshold: ThresholdMode::Adaptive,
            shape: ShapeMode::Ellipse,
            min_diameter_px: 3.0,
            max_diameter_px: 0.0,
            min_axis_ratio: 0.4,
            min_contrast: 20,
            tile_size: 8,
            opening: true,
            allow_two_circles: true,
        }
    }
}

impl DetectorConfig {
    /// The thesis' pipeline: global Otsu threshold and the bounding-box ratio filter.
    pub fn seed() -> Self {
        Self {
            threshold: ThresholdMode::Otsu,
            shape: ShapeMode::BoundingBox,
            ..Self::default()
        }
    }

    /// Every value out of its range, each named by its full key (`detector.tile_size`);
    /// empty when the settings are valid.
    pub fn issues(&self) -> Vec<ConfigIssue> {
        let mut issues = Vec::new();
        let mut bad = |key: &str, problem: String| {
            issues.push(ConfigIssue::new(key, problem).within("detector"));
        };
        let min_ok = self.min_diameter_px.is_finite() && self.min_diameter_px >= 2.0;
        if !min_ok {
            bad(
                "min_diameter_px",
                format!("must be at least 2, got {}", self.min_diameter_px),
            );
        }
        if !(self.max_diameter_px.is_finite() && self.max_diameter_px >= 0.0) {
            bad(
                "max_diameter_px",
                format!("must be 0 (auto) or positive, got {}", self.max_diameter_px),
            );
        } else if min_ok
            && self.max_diameter_px != 0.0
            && self.max_diameter_px < self.min_diameter_px
        {
            bad(
                "max_diameter_px",
                format!(
                    "must not be below min_diameter_px ({}), got {}",
                    self.min_diameter_px, self.max_diameter_px
                ),
            );
        }
        if !(0.2..=1.0).contains(&self.min_axis_ratio) {
            bad(
                "min_axis_ratio",
                format!("must be in 0.2..=1, got {}", self.min_axis_ratio),
            );
        }
        if !(4..=64).contains(&self.tile_size) {
            bad(
                "tile_size",
                format!("must be in 4..=64, got {}", self.tile_size),
            );
        }
        issues
    }

    /// Checks every value's range; the error is the first of [`DetectorConfig::issues`].
    pub fn validate(&self) -> Result<(), ConfigIssue> {
        ConfigIssue::first(self.issues())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_bad_values_name_their_key() {
        assert!(DetectorConfig::default().validate().is_ok());
        assert!(DetectorConfig::seed().validate().is_ok());
        let c = DetectorConfig {
            min_axis_ratio: 1.5,
            ..Default::default()
        };
        assert_eq!(c.validate().unwrap_err().key, "detector.min_axis_ratio");
        let c = DetectorConfig {
            min_diameter_px: f64::NAN,
            ..Default::default()
        };
        assert_eq!(c.validate().unwrap_err().key, "detector.min_diameter_px");
        let c = DetectorConfig {
            max_diameter_px: 2.5,
            ..Default::default()
        };
        assert_eq!(c.validate().unwrap_err().key, "detector.max_diameter_px");
        let c = DetectorConfig {
            tile_size: 2,
            ..Default::default()
        };
        assert_eq!(c.validate().unwrap_err().key, "detector.tile_size");
        // Every bad value, not only the first.
        let c = DetectorConfig {
            min_axis_ratio: 0.1,
            tile_size: 100,
            max_diameter_px: -1.0,
            ..Default::default()
        };
        let keys: Vec<String> = c.issues().into_iter().map(|i| i.key).collect();
        assert_eq!(
            keys,
            [
                "detector.max_diameter_px",
                "detector.min_axis_ratio",
                "detector.tile_size"
            ]
        );
    }

    #[test]
    fn named_settings_round_trip_through_their_names() {
        for b in [Backend::ConnectedComponents, Backend::Hough] {
            assert_eq!(b.to_string().parse::<Backend>(), Ok(b));
        }
        assert_eq!(Backend::NAMES, ["cc", "hough"]);
        assert_eq!("bbox".parse::<ShapeMode>(), Ok(ShapeMode::BoundingBox));
        assert_eq!("otsu".parse::<ThresholdMode>(), Ok(ThresholdMode::Otsu));
        assert_eq!(
            "svm-knn".parse::<ClassifierChoice>(),
            Ok(ClassifierChoice::SvmKnn)
        );
        assert_eq!(
            "sobel".parse::<Backend>().unwrap_err().to_string(),
            "unknown backend \"sobel\" (expected one of: cc, hough)"
        );
    }
}
