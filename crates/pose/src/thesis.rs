//! The thesis' calibrated models, kept selectable so users can compare (docs/calibration.md;
//! the thesis' method step 6): distance `D = k / d`, with `d` the largest circle's apparent diameter in pixels and `k`
//! the mean of `D * d` over measured pairs; bearing from the centre's horizontal offset `dx`
//! through a measured `dx -> angle` table with linear interpolation (the thesis' Eq. 3.12), or
//! `atan(dx / fx)` without a table.
//!
//! ```
//! use follower_pose::thesis::BearingTable;
//! let t = BearingTable::new(vec![[-100.0, -9.0], [0.0, 0.0], [100.0, 9.5]]).unwrap();
//! assert_eq!(t.bearing_deg(50.0), 4.75);
//! assert_eq!(t.bearing_deg(-50.0), -4.5);
//! // Beyond the table, the end segments are extended.
//! assert_eq!(t.bearing_deg(200.0), 19.0);
//! ```

use follower_detector::{Detection, Role};

use crate::error::ConfigIssue;

/// A `dx -> bearing` table: horizontal pixel offset of the marker centre from the principal
/// point, to degrees (positive right). At least two points, `dx` strictly increasing.
#[derive(Clone, Debug, PartialEq)]
pub struct BearingTable {
    points: Vec<[f64; 2]>,
}

impl BearingTable {
    /// A table from `[dx_px, bearing_deg]` points, sorted by `dx`; refused unless there are at
    /// least two, every value is finite and no two share a `dx`.
    pub fn new(mut points: Vec<[f64; 2]>) -> Result<Self, ConfigIssue> {
        const KEY: &str = "pose.bearing_table";
        if points.len() < 2 {
            return Err(ConfigIssue::new(
                KEY,
                format!(
                    "needs at least two [dx_px, bearing_deg] points, got {}",
                    points.len()
                ),
            ));
        }
        if let Some(p) = points
            .iter()
            .find(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(ConfigIssue::new(
                KEY,
                format!("every value must be a finite number, got {p:?}"),
            ));
        }
        points.sort_by(|a, b| a[0].total_cmp(&b[0]));
        if let Some(w) = points.windows(2).find(|w| w[0][0] == w[1][0]) {
            return Err(ConfigIssue::new(
                KEY,
                format!("two points share dx = {} px", w[0][0]),
            ));
        }
        Ok(Self { points })
    }

    /// The table's points, sorted by `dx`.
    pub fn points(&self) -> &[[f64; 2]] {
        &self.points
    }

    /// Bearing for offset `dx`, degrees: linear interpolation, and the end segments extended
    /// beyond the table.
    pub fn bearing_deg(&self, dx: f64) -> f64 {
        let p = &self.points;
        let i = p.partition_point(|q| q[0] <= dx).clamp(1, p.len() - 1);
        let (a, b) = (p[i - 1], p[i]);
        a[1] + (b[1] - a[1]) * (dx - a[0]) / (b[0] - a[0])
    }
}

/// The thesis' distance and bearing models with their calibrated constants.
#[derive(Clone, Debug, PartialEq)]
pub struct ThesisModel {
    /// `k` of `D = k / d`, pixel-metres (the thesis' 857 px·in is 21.77 px·m).
    pub k_px_m: f64,
    /// The bearing table, or `None` for `atan(dx / fx)`.
    pub bearing_table: Option<BearingTable>,
}

impl ThesisModel {
    /// Checks `k`.
    pub fn validate(&self) -> Result<(), ConfigIssue> {
        if !(self.k_px_m.is_finite() && self.k_px_m > 0.0) {
            return Err(ConfigIssue::new(
                "pose.k_px_m",
                format!("must be a positive number, got {}", self.k_px_m),
            ));
        }
        Ok(())
    }

    /// Distance for an apparent largest-circle diameter of `d_px` pixels.
    pub fn distance_m(&self, d_px: f64) -> f64 {
        self.k_px_m / d_px
    }
}

/// The diameter, pixels, that the largest circle (TL) shows in `det`: measured when TL is
/// seen, else the largest seen circle's diameter scaled by the marker's diameter ratios.
pub fn largest_circle_px(det: &Detection) -> f64 {
    if let Some(tl) = det.circle(Role::TL) {
        return tl.diameter_px;
    }
    det.seen()
        .map(|c| c.diameter_px * Role::TL.diameter() / c.role.diameter())
        .fold(0.0, f64::max)
}
