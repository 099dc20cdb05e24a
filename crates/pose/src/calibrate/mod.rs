//! Calibration from frames of the marker itself, no checkerboard needed.
//!
//! - [`thesis_fit`]: the thesis' procedure (its method step 6: docs/calibration.md): frames with a measured
//!   distance and bearing give `k` of `D = k / d` (the mean of `D * d`), a focal length from
//!   `tan(bearing) = dx / fx` by least squares, and the measured `dx -> bearing` table.
//! - [`intrinsics`]: the camera's intrinsics (and optionally radial distortion) from views
//!   of the marker at varied, tilted poses: Zhang's closed form on the four-centre
//!   homographies, then Levenberg–Marquardt on the reprojection error of the circle centres.
//!
//! Both take measurements (what the detector found), not images: the `follower calibrate`
//! subcommand runs the detector and hands the results here.

pub mod intrinsics;
pub mod thesis_fit;
mod zhang;

pub use intrinsics::{
    calibrate_intrinsics, Distortion, IntrinsicsFit, IntrinsicsOptions, MarkerView, PrincipalPoint,
    Uncertainty, ViewFit,
};
pub use thesis_fit::{fit_thesis, ErrorSummary, ThesisFit, ThesisResidual, ThesisSample};

use thiserror::Error;

/// Why a calibration could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CalibrationError {
    /// Too few usable frames or views.
    #[error("{found} usable frame(s), at least {needed} needed")]
    TooFewSamples {
        /// How many were usable.
        found: usize,
        /// How many the method needs.
        needed: usize,
    },
    /// A measurement that is not a finite number in its valid range.
    #[error("{label}: {field} must be {expected}, got {value}")]
    BadValue {
        /// The frame or view.
        label: String,
        /// Which value.
        field: &'static str,
        /// What it must be.
        expected: &'static str,
        /// What it was.
        value: f64,
    },
    /// Every frame has `dx = 0` (marker straight ahead): no focal length can be fitted.
    #[error(
        "every frame has the marker straight ahead (dx = 0): the bearings fix no focal \
         length; add frames with the marker left and right of the centre"
    )]
    NoBearingSpread,
    /// The bearings grow against the offsets.
    #[error(
        "the measured bearings have the opposite sign to the marker's offsets in the image \
         (fitted 1/fx = {inverse_fx:.3e} per px): bearings must be positive to the right"
    )]
    BearingSign {
        /// The least-squares slope of `tan(bearing)` against `dx`.
        inverse_fx: f64,
    },
    /// An option out of range.
    #[error("{option}: must be {expected}, got {value}")]
    BadOption {
        /// Which option.
        option: &'static str,
        /// What it must be.
        expected: &'static str,
        /// What it was.
        value: f64,
    },
    /// The four centres of a view do not fix a homography (collinear or coincident).
    #[error("{label}: its four circle centres do not fix a homography (degenerate view)")]
    DegenerateView {
        /// The view.
        label: String,
    },
    /// The views are nearly fronto-parallel, or all tilted about one axis.
    #[error(
        "the views cannot fix the focal length: {tilted} of {views} are tilted by 10 degrees \
         or more (largest tilt {max_tilt_deg:.1} degrees){axis_note}; Zhang's method needs \
         tilted views: take frames with the marker tilted 20-45 degrees in different \
         directions (left, right, up, down)"
    )]
    Degenerate {
        /// Number of views.
        views: usize,
        /// Views tilted by 10 degrees or more.
        tilted: usize,
        /// Largest tilt seen, degrees.
        max_tilt_deg: f64,
        /// Extra remark about the tilt axes (empty or starting with ", ").
        axis_note: &'static str,
    },
    /// The closed-form solution gave no valid camera (noise or a degenerate set of views).
    #[error(
        "the closed-form solution gives no valid camera (B = K^-T K^-1 is not positive \
         definite): the views are too noisy or too alike; add views tilted 20-45 degrees in \
         different directions"
    )]
    ClosedForm,
    /// The refinement left the valid region (a view behind the camera, or a folding lens).
    #[error("the least-squares refinement failed: {reason}")]
    Refinement {
        /// What went wrong.
        reason: &'static str,
    },
}
