//! One line of a `truth.jsonl` file: the exact ground truth of one frame, as `follower
//! render` writes it and `follower compare` and the tests read it.
//!
//! The fields are the evaluation set's (`../shared/eval-dev/truth.jsonl`): `frame`,
//! `present`, `center_px`, `distance_m`, `bearing_deg`, `tilt_deg`, `marker_size_m` and
//! `circles` (each `id`, `center_px`, `diameter_px`, `visible`), plus `t_s`, the frame's
//! time in its sequence, which `follower render` adds. Fields this type does not know
//! (eval-dev's `set`, `pose`, `conditions`, ...) are ignored when reading.
//!
//! An absent marker is written with `"present": false` and `"center_px": null` (and null
//! distance, bearing and tilt, no circles). Reading accepts every form in use: `null`, a
//! missing key (eval-dev leaves the keys out when the marker is absent), `[x, y]`, and
//! `[null, null]` (a pair with any null is no point).
//!
//! ```
//! use follower_scene::truth_line::TruthLine;
//! let absent = TruthLine::absent("0035.png", Some(3.5), 0.096);
//! let text = serde_json::to_string(&absent).unwrap();
//! assert!(text.contains(r#""center_px":null"#));
//! let back: TruthLine = serde_json::from_str(&text).unwrap();
//! assert_eq!(back, absent);
//! let old: TruthLine =
//!     serde_json::from_str(r#"{"frame":"a.png","present":false,"center_px":[null,null]}"#)
//!         .unwrap();
//! assert_eq!(old.center_px, None);
//! ```

use follower_core::stats::round;
use serde::{Deserialize, Deserializer, Serialize};

use crate::truth::TargetTruth;

/// Decimal places of pixel coordinates and diameters in a written line.
pub const PX_DECIMALS: i32 = 3;
/// Decimal places of `distance_m`.
pub const DISTANCE_DECIMALS: i32 = 5;
/// Decimal places of `bearing_deg`.
pub const BEARING_DECIMALS: i32 = 4;
/// Decimal places of `tilt_deg`.
pub const TILT_DECIMALS: i32 = 3;
/// Decimal places of `t_s`.
pub const TIME_DECIMALS: i32 = 4;

/// One frame's ground truth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthLine {
    /// The frame's file name, without folders.
    pub frame: String,
    /// The frame's time in its sequence, seconds (written by `follower render`; eval-dev
    /// has none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_s: Option<f64>,
    /// Whether the genuine marker is in the frame.
    pub present: bool,
    /// The image of the marker's centre point (4, 4), pixels; `None` when absent.
    #[serde(default, deserialize_with = "point")]
    pub center_px: Option<[f64; 2]>,
    /// Camera centre to the marker's centre, metres.
    #[serde(default)]
    pub distance_m: Option<f64>,
    /// Bearing of the marker's centre, degrees, positive right.
    #[serde(default)]
    pub bearing_deg: Option<f64>,
    /// Angle between the marker's normal and the line of sight, degrees.
    #[serde(default)]
    pub tilt_deg: Option<f64>,
    /// Side of the printed marker, metres (absent in hand-written lines).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub marker_size_m: Option<f64>,
    /// The marker's circles with their identity (empty when absent).
    #[serde(default)]
    pub circles: Vec<CircleTruthLine>,
}

/// One circle of a [`TruthLine`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CircleTruthLine {
    /// "TL", "TR", "BR" or "BL" (`None` when a hand-written line leaves it out: the circle
    /// still counts for scoring candidates, it just has no role).
    #[serde(default)]
    pub id: Option<String>,
    /// Centre of the projected circle, pixels.
    #[serde(default, deserialize_with = "point")]
    pub center_px: Option<[f64; 2]>,
    /// Equivalent diameter of the projected ellipse, pixels.
    #[serde(default)]
    pub diameter_px: Option<f64>,
    /// Whether the circle is inside the image and not covered (true when not given).
    #[serde(default = "visible_by_default")]
    pub visible: bool,
}

fn visible_by_default() -> bool {
    true
}

/// A point as `[x, y]`, `[null, null]` (or any pair with a null: no point) or `null`.
fn point<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
    let pair = Option::<[Option<f64>; 2]>::deserialize(d)?;
    Ok(match pair {
        Some([Some(x), Some(y)]) => Some([x, y]),
        _ => None,
    })
}

/// `[x, y]` rounded to [`PX_DECIMALS`]; `None` unless both are finite.
fn rounded_point(p: [f64; 2]) -> Option<[f64; 2]> {
    Some([round(p[0], PX_DECIMALS)?, round(p[1], PX_DECIMALS)?])
}

impl TruthLine {
    /// The line of a frame that holds the marker whose truth is `m` (values rounded to the
    /// `*_DECIMALS` places; the circles without a marker role are left out).
    pub fn of_marker(frame: impl Into<String>, t_s: Option<f64>, m: &TargetTruth) -> Self {
        Self {
            frame: frame.into(),
            t_s: t_s.and_then(|t| round(t, TIME_DECIMALS)),
            present: true,
            center_px: rounded_point(m.center_px),
            distance_m: round(m.distance_m, DISTANCE_DECIMALS),
            bearing_deg: round(m.bearing_deg, BEARING_DECIMALS),
            tilt_deg: round(m.tilt_deg, TILT_DECIMALS),
            marker_size_m: Some(m.width_m),
            circles: m
                .circles
                .iter()
                .filter_map(|c| {
                    Some(CircleTruthLine {
                        id: Some(c.role?.name().to_string()),
                        center_px: rounded_point(c.center_px),
                        diameter_px: round(c.diameter_px, PX_DECIMALS),
                        visible: c.visible,
                    })
                })
                .collect(),
        }
    }

    /// The line of a frame without the marker (a marker of side `marker_size_m` metres
    /// belongs to the sequence).
    pub fn absent(frame: impl Into<String>, t_s: Option<f64>, marker_size_m: f64) -> Self {
        Self {
            frame: frame.into(),
            t_s: t_s.and_then(|t| round(t, TIME_DECIMALS)),
            present: false,
            center_px: None,
            distance_m: None,
            bearing_deg: None,
            tilt_deg: None,
            marker_size_m: Some(marker_size_m),
            circles: Vec::new(),
        }
    }

    /// The circle named `id` ("TL", ...), if the line has it.
    pub fn circle(&self, id: &str) -> Option<&CircleTruthLine> {
        self.circles.iter().find(|c| c.id.as_deref() == Some(id))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{MarkerPose, Scene};

    #[test]
    fn reads_the_evaluation_set_format() {
        let present = r#"{"frame": "img_0000.png", "set": "scenes", "present": true,
            "center_px": [534.621, 88.962], "distance_m": 2.23194, "bearing_deg": 19.5618,
            "tilt_deg": 11.512, "pose": {"yaw_deg": 0.393, "t_m": [0.7, -0.5, 2.0]},
            "marker_size_m": 0.3, "circles": [{"id": "TL", "center_px": [518.718, 62.835],
            "diameter_px": 33.944, "visible": true}], "conditions": {"jpeg_quality": 93},
            "t": 0}"#;
        let t: TruthLine = serde_json::from_str(present).unwrap();
        assert!(t.present);
        assert_eq!(t.center_px, Some([534.621, 88.962]));
        assert_eq!(t.marker_size_m, Some(0.3));
        assert_eq!(t.t_s, None);
        assert_eq!(t.circle("TL").and_then(|c| c.diameter_px), Some(33.944));
        let absent = r#"{"frame": "img_0002.png", "set": "decoys", "present": false,
            "circles": [], "marker_size_m": 0.096, "conditions": {"decoy": "wrong_swapped"}}"#;
        let t: TruthLine = serde_json::from_str(absent).unwrap();
        assert!(!t.present);
        assert_eq!((t.center_px, t.distance_m), (None, None));
    }

    #[test]
    fn reads_every_form_of_an_absent_centre() {
        for centre in ["null", "[null, null]", "[1.0, null]"] {
            let line = format!(r#"{{"frame": "a.png", "present": false, "center_px": {centre}}}"#);
            let t: TruthLine = serde_json::from_str(&line).unwrap();
            assert_eq!(t.center_px, None, "{centre}");
            assert!(t.circles.is_empty());
        }
        let t: TruthLine = serde_json::from_str(r#"{"frame": "a.png", "present": false}"#).unwrap();
        assert_eq!(t.center_px, None);
    }

    #[test]
    fn an_absent_marker_is_written_with_a_null_centre() {
        let text = serde_json::to_string(&TruthLine::absent("x.png", Some(0.1), 0.096)).unwrap();
        assert_eq!(
            text,
            r#"{"frame":"x.png","t_s":0.1,"present":false,"center_px":null,"distance_m":null,"bearing_deg":null,"tilt_deg":null,"marker_size_m":0.096,"circles":[]}"#
        );
    }

    #[test]
    fn a_rendered_marker_round_trips() {
        let frame = Scene::default()
            .with_marker(MarkerPose::at(1.0, 5.0, 0.0), 0.096)
            .render();
        let line = TruthLine::of_marker("m.png", Some(1.0 / 3.0), frame.marker().unwrap());
        assert_eq!(line.t_s, Some(0.3333));
        assert_eq!(line.circles.len(), 4);
        assert!(line.center_px.is_some_and(|c| c[0] > 320.0));
        let back: TruthLine = serde_json::from_str(&serde_json::to_string(&line).unwrap()).unwrap();
        assert_eq!(back, line);
    }
}
