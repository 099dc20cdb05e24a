//! The thesis' calibration (its section 3.4 and method step 6: docs/calibration.md): frames of the marker
//! at measured distances and bearings give
//!
//! - `k` of `D = k / d`: the mean of `D * d` over the frames, `d` the largest circle's
//!   apparent diameter in pixels (as the thesis does);
//! - `fx` of `bearing = atan(dx / fx)`: least squares on `tan(bearing) = dx / fx`, i.e.
//!   `1 / fx = sum(dx tan) / sum(dx²)`, `dx` the marker centre's offset from the principal
//!   point, pixels;
//! - the `dx -> bearing` table: the measured pairs, frames with the same measured bearing
//!   merged (their `dx` averaged), sorted by `dx`, for [`BearingTable`]'s interpolation.
//!
//! Residuals are reported for every model; the table's are leave-one-out (the bearing that
//! the table built *without* that frame's bearing predicts), since at its own points the
//! table is exact by construction.
//!
//! ```
//! use follower_pose::calibrate::{fit_thesis, ThesisSample};
//! let fx = 600.0;
//! let samples: Vec<ThesisSample> = [(0.5, -10.0), (0.7, 0.0), (0.9, 12.0)]
//!     .iter()
//!     .map(|&(d, b): &(f64, f64)| ThesisSample {
//!         label: format!("{d}"),
//!         distance_m: d,
//!         bearing_deg: b,
//!         largest_circle_px: 21.6 / d,
//!         dx_px: fx * b.to_radians().tan(),
//!     })
//!     .collect();
//! let fit = fit_thesis(&samples).unwrap();
//! assert!((fit.model.k_px_m - 21.6).abs() < 1e-9);
//! assert!((fit.fx_px - 600.0).abs() < 1e-9);
//! ```

use super::CalibrationError;
use crate::thesis::{BearingTable, ThesisModel};

/// One calibration frame: what was measured with a tape and protractor, and what the
/// detector saw.
#[derive(Clone, Debug, PartialEq)]
pub struct ThesisSample {
    /// The frame's name, for reports.
    pub label: String,
    /// Measured camera-to-marker distance, metres.
    pub distance_m: f64,
    /// Measured bearing, degrees, positive to the right.
    pub bearing_deg: f64,
    /// Apparent diameter of the largest circle, pixels ([`crate::thesis::largest_circle_px`]).
    pub largest_circle_px: f64,
    /// Horizontal offset of the marker centre from the principal point, pixels (undistorted).
    pub dx_px: f64,
}

/// The fitted models evaluated on one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ThesisResidual {
    /// The frame.
    pub label: String,
    /// Measured distance, metres.
    pub distance_m: f64,
    /// `k / d`, metres.
    pub fitted_distance_m: f64,
    /// Measured bearing, degrees.
    pub bearing_deg: f64,
    /// `atan(dx / fx)` with the fitted `fx`, degrees.
    pub atan_bearing_deg: f64,
    /// The bearing the table predicts from the other bearings' points (leave-one-out),
    /// degrees; `None` when fewer than two other points remain.
    pub table_bearing_deg: Option<f64>,
    /// The frame's `dx`, pixels.
    pub dx_px: f64,
    /// The frame's `d`, pixels.
    pub largest_circle_px: f64,
}

/// Mean and largest absolute error of a model over the frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorSummary {
    /// Mean of `|fitted - measured|`.
    pub mean_abs: f64,
    /// Largest `|fitted - measured|`.
    pub max_abs: f64,
}

impl ErrorSummary {
    /// The summary of `errors` (`None` if empty).
    pub fn of(errors: impl IntoIterator<Item = f64>) -> Option<Self> {
        let (mut n, mut sum, mut max) = (0usize, 0.0, 0.0f64);
        for e in errors {
            n += 1;
            sum += e.abs();
            max = max.max(e.abs());
        }
        (n > 0).then(|| Self {
            mean_abs: sum / n as f64,
            max_abs: max,
        })
    }
}

/// The result of [`fit_thesis`].
#[derive(Clone, Debug, PartialEq)]
pub struct ThesisFit {
    /// `k` and the bearing table, ready for [`crate::PoseModel::Thesis`].
    pub model: ThesisModel,
    /// The focal length fitted from the bearings, pixels.
    pub fx_px: f64,
    /// Every frame, in input order.
    pub residuals: Vec<ThesisResidual>,
    /// Distance error of `k / d`, metres.
    pub distance_error_m: ErrorSummary,
    /// Relative distance error of `k / d`, percent.
    pub distance_error_pct: ErrorSummary,
    /// Bearing error of `atan(dx / fx)`, degrees.
    pub atan_error_deg: ErrorSummary,
    /// Leave-one-out bearing error of the table, degrees (`None` with fewer than three
    /// distinct bearings).
    pub table_error_deg: Option<ErrorSummary>,
}

/// Two measured bearings closer than this, degrees, are the same table entry.
const SAME_BEARING_DEG: f64 = 1e-9;

/// Fits `k`, `fx` and the bearing table to `samples` (at least two frames).
pub fn fit_thesis(samples: &[ThesisSample]) -> Result<ThesisFit, CalibrationError> {
    if samples.len() < 2 {
        return Err(CalibrationError::TooFewSamples {
            found: samples.len(),
            needed: 2,
        });
    }
    for s in samples {
        check(s, "distance_m", s.distance_m, true, "a positive distance")?;
        check(s, "bearing_deg", s.bearing_deg, false, "within -89..89")?;
        if s.bearing_deg.abs() >= 89.0 {
            return Err(bad(s, "bearing_deg", "within -89..89", s.bearing_deg));
        }
        check(
            s,
            "largest_circle_px",
            s.largest_circle_px,
            true,
            "a positive diameter",
        )?;
        check(s, "dx_px", s.dx_px, false, "a finite offset")?;
    }
    let n = samples.len() as f64;
    let k = samples
        .iter()
        .map(|s| s.distance_m * s.largest_circle_px)
        .sum::<f64>()
        / n;
    let sxx: f64 = samples.iter().map(|s| s.dx_px * s.dx_px).sum();
    let sxt: f64 = samples
        .iter()
        .map(|s| s.dx_px * s.bearing_deg.to_radians().tan())
        .sum();
    if sxx <= 0.0 {
        return Err(CalibrationError::NoBearingSpread);
    }
    let inverse_fx = sxt / sxx;
    if !(inverse_fx.is_finite() && inverse_fx > 0.0) {
        return Err(CalibrationError::BearingSign { inverse_fx });
    }
    let fx = 1.0 / inverse_fx;

    let groups = group_by_bearing(samples);
    let table = table_from(&groups, None).ok_or(CalibrationError::TooFewSamples {
        found: groups.len(),
        needed: 2,
    })?;
    let residuals: Vec<ThesisResidual> = samples
        .iter()
        .map(|s| {
            let own = groups
                .iter()
                .position(|g| (g.bearing_deg - s.bearing_deg).abs() <= SAME_BEARING_DEG);
            ThesisResidual {
                label: s.label.clone(),
                distance_m: s.distance_m,
                fitted_distance_m: k / s.largest_circle_px,
                bearing_deg: s.bearing_deg,
                atan_bearing_deg: (s.dx_px / fx).atan().to_degrees(),
                table_bearing_deg: table_from(&groups, own).map(|t| t.bearing_deg(s.dx_px)),
                dx_px: s.dx_px,
                largest_circle_px: s.largest_circle_px,
            }
        })
        .collect();
    let summary = |f: &dyn Fn(&ThesisResidual) -> Option<f64>| {
        ErrorSummary::of(residuals.iter().filter_map(f))
    };
    let zero = ErrorSummary {
        mean_abs: 0.0,
        max_abs: 0.0,
    };
    Ok(ThesisFit {
        model: ThesisModel {
            k_px_m: k,
            bearing_table: Some(table),
        },
        fx_px: fx,
        distance_error_m: summary(&|r| Some(r.fitted_distance_m - r.distance_m)).unwrap_or(zero),
        distance_error_pct: summary(&|r| {
            Some((r.fitted_distance_m - r.distance_m) / r.distance_m * 100.0)
        })
        .unwrap_or(zero),
        atan_error_deg: summary(&|r| Some(r.atan_bearing_deg - r.bearing_deg)).unwrap_or(zero),
        table_error_deg: summary(&|r| r.table_bearing_deg.map(|t| t - r.bearing_deg)),
        residuals,
    })
}

fn bad(
    s: &ThesisSample,
    field: &'static str,
    expected: &'static str,
    value: f64,
) -> CalibrationError {
    CalibrationError::BadValue {
        label: s.label.clone(),
        field,
        expected,
        value,
    }
}

fn check(
    s: &ThesisSample,
    field: &'static str,
    value: f64,
    positive: bool,
    expected: &'static str,
) -> Result<(), CalibrationError> {
    if !value.is_finite() || (positive && value <= 0.0) {
        return Err(bad(s, field, expected, value));
    }
    Ok(())
}

/// Frames of one measured bearing, their `dx` averaged.
#[derive(Clone, Copy, Debug)]
struct Group {
    bearing_deg: f64,
    dx_px: f64,
}

fn group_by_bearing(samples: &[ThesisSample]) -> Vec<Group> {
    let mut sums: Vec<(f64, f64, usize)> = Vec::new();
    for s in samples {
        match sums
            .iter_mut()
            .find(|g| (g.0 - s.bearing_deg).abs() <= SAME_BEARING_DEG)
        {
            Some(g) => {
                g.1 += s.dx_px;
                g.2 += 1;
            }
            None => sums.push((s.bearing_deg, s.dx_px, 1)),
        }
    }
    sums.into_iter()
        .map(|(b, dx, n)| Group {
            bearing_deg: b,
            dx_px: dx / n as f64,
        })
        .collect()
}

/// The table of `groups` without group `skip`; groups whose averaged `dx` coincide are merged
/// (their bearings averaged). `None` with fewer than two points.
fn table_from(groups: &[Group], skip: Option<usize>) -> Option<BearingTable> {
    let mut pts: Vec<[f64; 2]> = groups
        .iter()
        .enumerate()
        .filter(|(i, _)| Some(*i) != skip)
        .map(|(_, g)| [g.dx_px, g.bearing_deg])
        .collect();
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let mut merged: Vec<([f64; 2], usize)> = Vec::new();
    for p in pts {
        match merged.last_mut() {
            Some((q, n)) if q[0] == p[0] => {
                q[1] += p[1];
                *n += 1;
            }
            _ => merged.push((p, 1)),
        }
    }
    let pts = merged
        .into_iter()
        .map(|(q, n)| [q[0], q[1] / n as f64])
        .collect();
    BearingTable::new(pts).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(d: f64, b: f64, k: f64, fx: f64) -> ThesisSample {
        ThesisSample {
            label: format!("{d}m_{b}deg"),
            distance_m: d,
            bearing_deg: b,
            largest_circle_px: k / d,
            dx_px: fx * b.to_radians().tan(),
        }
    }

    fn exact() -> Vec<ThesisSample> {
        let mut v = Vec::new();
        for (i, b) in [-20.0, -10.0, 0.0, 5.0, 10.0, 20.0].iter().enumerate() {
            for d in [0.45, 0.6] {
                v.push(sample(d + 0.01 * i as f64, *b, 21.77, 604.0));
            }
        }
        v
    }

    #[test]
    fn exact_data_give_k_and_fx_to_1e_9() {
        let fit = fit_thesis(&exact()).unwrap();
        assert!(
            (fit.model.k_px_m - 21.77).abs() < 1e-9,
            "{}",
            fit.model.k_px_m
        );
        assert!((fit.fx_px - 604.0).abs() < 1e-9, "{}", fit.fx_px);
        assert!(fit.distance_error_m.max_abs < 1e-12);
        assert!(fit.atan_error_deg.max_abs < 1e-9);
        // Two frames per bearing were merged: six points.
        let table = fit.model.bearing_table.as_ref().unwrap();
        assert_eq!(table.points().len(), 6);
        for r in &fit.residuals {
            assert!((r.fitted_distance_m - r.distance_m).abs() < 1e-12);
        }
    }

    #[test]
    fn the_table_interpolates_between_its_points() {
        let fit = fit_thesis(&exact()).unwrap();
        let table = fit.model.bearing_table.unwrap();
        let dx5 = 604.0 * 5f64.to_radians().tan();
        let dx10 = 604.0 * 10f64.to_radians().tan();
        assert!((table.bearing_deg(dx5) - 5.0).abs() < 1e-9);
        let mid = table.bearing_deg((dx5 + dx10) / 2.0);
        assert!((mid - 7.5).abs() < 1e-9, "{mid}");
        // Leave-one-out: bearing 5 predicted from 0 and 10 is close to (not exactly) 5.
        let r5 = fit.residuals.iter().find(|r| r.bearing_deg == 5.0).unwrap();
        let t = r5.table_bearing_deg.unwrap();
        assert!((t - 5.0).abs() < 0.05 && t != 5.0, "{t}");
        // Interior leave-one-out errors on a near-linear curve are small; the end points are
        // extrapolated, so larger.
        for r in fit.residuals.iter().filter(|r| r.bearing_deg.abs() < 20.0) {
            let e = r.table_bearing_deg.unwrap() - r.bearing_deg;
            assert!(e.abs() < 0.5, "{r:?}");
        }
        assert!(fit.table_error_deg.unwrap().max_abs < 1.0);
    }

    #[test]
    fn duplicate_bearings_average_their_dx() {
        let mut s = vec![
            sample(0.5, 0.0, 20.0, 600.0),
            sample(0.5, 10.0, 20.0, 600.0),
        ];
        let mut extra = sample(0.6, 10.0, 20.0, 600.0);
        extra.dx_px += 4.0;
        s.push(extra);
        let fit = fit_thesis(&s).unwrap();
        let pts = fit.model.bearing_table.unwrap().points().to_vec();
        let dx10 = 600.0 * 10f64.to_radians().tan();
        assert_eq!(pts.len(), 2);
        assert!((pts[1][0] - (dx10 + 2.0)).abs() < 1e-9 && pts[1][1] == 10.0);
    }

    #[test]
    fn bad_inputs_are_refused_with_the_reason() {
        assert!(matches!(
            fit_thesis(&exact()[..1]),
            Err(CalibrationError::TooFewSamples {
                found: 1,
                needed: 2
            })
        ));
        let ahead = vec![sample(0.5, 0.0, 20.0, 600.0), sample(0.7, 0.0, 20.0, 600.0)];
        assert_eq!(fit_thesis(&ahead), Err(CalibrationError::NoBearingSpread));
        let mut flipped = exact();
        for s in &mut flipped {
            s.dx_px = -s.dx_px;
        }
        assert!(matches!(
            fit_thesis(&flipped),
            Err(CalibrationError::BearingSign { .. })
        ));
        let mut neg = exact();
        neg[3].distance_m = -1.0;
        let e = fit_thesis(&neg).unwrap_err();
        assert!(
            matches!(
                &e,
                CalibrationError::BadValue {
                    field: "distance_m",
                    ..
                }
            ),
            "{e}"
        );
        let mut nan = exact();
        nan[0].largest_circle_px = f64::NAN;
        assert!(fit_thesis(&nan).is_err());
    }
}
