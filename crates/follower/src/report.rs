//! The per-frame JSON line of `follower detect` (the contract in docs/cli.md):
//!
//! ```text
//! {"frame": "0001.png", "found": true, "center_px": [x, y],
//!  "circles": [{"id": "TL", "center_px": [x, y], "diameter_px": d}, ...],
//!  "distance_m": 1.23, "bearing_deg": -4.5, "tilt_deg": 12.0, "latency_us": 310.0, ...}
//! ```
//!
//! Pixels are rounded to 3 decimals, metres to 4, degrees to 3, microseconds to 1; a value
//! that is not a finite number is written as `null`, never as NaN.

use follower_control::TrackEstimate;
use follower_detector::{Detection, Fit};
use follower_pose::Estimate;
use serde::Serialize;

use crate::output::round;

/// A frame that was decoded and searched.
#[derive(Debug, Serialize)]
pub struct FrameLine<'a> {
    /// File name without folders.
    pub frame: &'a str,
    /// Whether the marker was found.
    pub found: bool,
    /// Image of the marker's centre point (4, 4), pixels.
    pub center_px: Option<[Option<f64>; 2]>,
    /// The circles actually seen.
    pub circles: Vec<CircleLine>,
    /// Camera centre to marker centre, metres.
    pub distance_m: Option<f64>,
    /// Horizontal angle of the marker centre, degrees, positive to the right.
    pub bearing_deg: Option<f64>,
    /// Tilt of the marker from facing the camera, degrees (null with fewer than 4 circles).
    pub tilt_deg: Option<f64>,
    /// The detector's own time for this frame, microseconds (decoding excluded).
    pub latency_us: Option<f64>,
    /// Extra: vertical angle of the marker centre, degrees, positive up.
    pub elevation_deg: Option<f64>,
    /// Extra: the detector's confidence, 0..1.
    pub confidence: Option<f64>,
    /// Extra: which model fixed the marker: "two_circles", "three_circles", "four_circles".
    pub fit: Option<&'static str>,
    /// Extra: which method produced distance and bearing: "planar", "three_circles",
    /// "two_circles", "sizes" or "thesis".
    pub pose_method: Option<&'static str>,
    /// Extra: root-mean-square reprojection error of the circle centres under the pose,
    /// pixels.
    pub reprojection_px: Option<f64>,
    /// Extra: relative likelihood of the mirror pose that was rejected (0 clear, 1 a tie).
    pub flip_likelihood: Option<f64>,
    /// Extra: the marker centre in camera coordinates (x right, y down, z forward), metres,
    /// when a pose was fitted.
    pub translation_m: Option<[Option<f64>; 3]>,
    /// Extra: the marker's unit normal (into the print) in camera coordinates, when a pose
    /// was fitted.
    pub normal: Option<[Option<f64>; 3]>,
    /// Extra, with `--track` only: "detected", "predicted" (no detection the tracker took:
    /// its prediction is reported), "tentative" (a detection not acted on until confident or
    /// confirmed; `found` is false) or "lost".
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tracked: Option<&'static str>,
    /// Extra, with `--track` only, present (true) when the detector found a marker in this
    /// frame that the tracker did not act on (tentative, or weak and outside the gate).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub ignored: bool,
}

/// One seen circle.
#[derive(Debug, Serialize)]
pub struct CircleLine {
    /// "TL", "TR", "BR" or "BL".
    pub id: &'static str,
    /// Sub-pixel centre, pixels.
    pub center_px: [Option<f64>; 2],
    /// Equivalent diameter, pixels.
    pub diameter_px: Option<f64>,
}

/// A frame that could not be read or decoded.
#[derive(Debug, Serialize)]
pub struct ErrorLine<'a> {
    /// File name without folders.
    pub frame: &'a str,
    /// Always false.
    pub found: bool,
    /// Why the frame could not be read.
    pub error: String,
}

impl<'a> ErrorLine<'a> {
    /// The line for `frame` failing with `error`.
    pub fn new(frame: &'a str, error: impl std::fmt::Display) -> Self {
        Self {
            frame,
            found: false,
            error: error.to_string(),
        }
    }
}

fn px(p: [f64; 2]) -> [Option<f64>; 2] {
    [round(p[0], 3), round(p[1], 3)]
}

impl<'a> FrameLine<'a> {
    /// The line for a searched frame: `detection` (if any) and its estimate; `latency_us` is
    /// the detector's time.
    pub fn new(
        frame: &'a str,
        detection: Option<(&Detection, &Estimate)>,
        latency_us: f64,
    ) -> Self {
        let latency_us = round(latency_us, 1);
        let Some((det, rb)) = detection else {
            return Self {
                frame,
                found: false,
                center_px: None,
                circles: Vec::new(),
                distance_m: None,
                bearing_deg: None,
                tilt_deg: None,
                latency_us,
                elevation_deg: None,
                confidence: None,
                fit: None,
                pose_method: None,
                reprojection_px: None,
                flip_likelihood: None,
                translation_m: None,
                normal: None,
                tracked: None,
                ignored: false,
            };
        };
        Self {
            frame,
            found: true,
            center_px: Some(px(det.center_px)),
            circles: det
                .seen()
                .map(|c| CircleLine {
                    id: c.role.name(),
                    center_px: px(c.center),
                    diameter_px: round(c.diameter_px, 3),
                })
                .collect(),
            distance_m: round(rb.distance_m, 4),
            bearing_deg: round(rb.bearing_deg, 3),
            tilt_deg: rb.tilt_deg.and_then(|t| round(t, 3)),
            latency_us,
            elevation_deg: round(rb.elevation_deg, 3),
            confidence: round(det.confidence, 3),
            fit: Some(match det.fit {
                Fit::TwoCircles => "two_circles",
                Fit::ThreeCircles => "three_circles",
                Fit::FourCircles => "four_circles",
            }),
            pose_method: Some(rb.method.name()),
            reprojection_px: rb.reprojection_px.and_then(|r| round(r, 3)),
            flip_likelihood: rb.flip_likelihood.and_then(|r| round(r, 3)),
            translation_m: rb.pose.map(|p| {
                let t = p.translation;
                [round(t.x, 4), round(t.y, 4), round(t.z, 4)]
            }),
            normal: rb.pose.map(|p| {
                let n = p.normal();
                [round(n.x, 4), round(n.y, 4), round(n.z, 4)]
            }),
            tracked: None,
            ignored: false,
        }
    }

    /// The line for a frame where the detector missed the marker and the tracker's
    /// prediction `e` stands in: found, no circles seen, no tilt.
    pub fn predicted(frame: &'a str, e: &TrackEstimate, latency_us: f64) -> Self {
        let mut line = Self::new(frame, None, latency_us);
        line.found = true;
        line.center_px = Some(px(e.center_px));
        line.distance_m = round(e.distance_m, 4);
        line.bearing_deg = round(e.bearing_deg, 3);
        line.tracked = Some("predicted");
        line
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use follower_detector::{CircleObservation, Intrinsics, Role};
    use follower_pose::{CameraModel, PoseEstimator, PoseModel};

    fn estimate(det: &Detection) -> Estimate {
        let k = Intrinsics {
            fx: 604.0,
            fy: 604.0,
            cx: 320.0,
            cy: 240.0,
        };
        PoseEstimator::new(CameraModel::pinhole(k), 0.096, PoseModel::Geometric)
            .unwrap()
            .estimate(det, None)
    }

    fn detection() -> Detection {
        // A marker facing the camera: 10 px per unit, top-left corner at (100, 50).
        let mut circles = [None; 4];
        for role in Role::ALL {
            let [x, y] = role.center();
            let d = role.diameter() * 10.0;
            circles[role.index()] = Some(CircleObservation {
                role,
                center: [100.0 + 10.0 * x, 50.0 + 10.0 * y],
                diameter_px: d,
                major_px: d,
                minor_px: d,
                angle_rad: 0.0,
            });
        }
        circles[Role::BR.index()] = None;
        Detection {
            circles,
            center_px: [140.0, 90.0],
            homography: [[10.0, 0.0, 100.0], [0.0, 10.0, 50.0], [0.0, 0.0, 1.0]],
            fit: Fit::ThreeCircles,
            confidence: 0.91234,
            residual_px: 0.1,
        }
    }

    #[test]
    fn found_line_has_the_contract_shape() {
        let det = detection();
        let est = estimate(&det);
        let line = FrameLine::new("a.png", Some((&det, &est)), 123.456);
        let v = serde_json::to_value(&line).unwrap();
        assert_eq!(v["frame"], "a.png");
        assert_eq!(v["found"], true);
        assert_eq!(v["center_px"], serde_json::json!([140.0, 90.0]));
        assert_eq!(v["circles"].as_array().unwrap().len(), 3);
        assert_eq!(v["circles"][0]["id"], "TL");
        assert_eq!(v["circles"][0]["diameter_px"], 30.0);
        // 12 mm unit at 10 px/unit and f = 604 px: depth 0.7248 m.
        let d = v["distance_m"].as_f64().unwrap();
        assert!(d > 0.7248 && d < 0.80, "{d}");
        assert!(v["bearing_deg"].as_f64().unwrap() < 0.0);
        assert!(v["tilt_deg"].is_null());
        assert_eq!(v["latency_us"], 123.5);
        assert_eq!(v["confidence"], 0.912);
        assert_eq!(v["fit"], "three_circles");
        assert_eq!(v["pose_method"], "three_circles");
    }

    #[test]
    fn non_finite_values_become_null() {
        let mut det = detection();
        det.center_px = [f64::NAN, 3.0];
        let mut est = estimate(&det);
        est.distance_m = f64::NAN;
        let text = serde_json::to_string(&FrameLine::new("x", Some((&det, &est)), 1.0)).unwrap();
        assert!(!text.contains("NaN") && !text.contains("inf"), "{text}");
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert!(v["center_px"][0].is_null());
        assert!(v["distance_m"].is_null());
    }
}
