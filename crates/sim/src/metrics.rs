//! How well a closed-loop run followed the marker: the `follower sim` metrics (docs/cli.md), from
//! one [`Sample`] per simulated frame. `follower sim` and the `follower step` closed-loop test
//! compute them the same way.
//!
//! Definitions (distances are the true camera-centre-to-marker-centre distances of the
//! simulation, not the robot's estimates):
//!
//! * the distance error `|distance - follow_distance|` and the absolute true bearing count on
//!   frames where the marker is visible (in view, not occluded) once the run has settled:
//!   from the first frame within 10 % of the follow distance, or from the scenario's
//!   `settle_s` (2 s by default) at the latest, so the initial approach of a robot that
//!   starts far away is not counted but a robot that never gets there is;
//! * `lost_s`: total time the tracker had no target while the marker was in view (occluded
//!   or not): out-of-view time is not lost time;
//! * `reacquire_s`: the longest time from the marker becoming visible again (after an
//!   occlusion, or re-entering the view) to the first frame in which it is detected and
//!   tracked; an event still open at the end counts up to the end (and in `unreacquired`);
//! * `lost_stop_s`: the longest time from the tracker losing the target to the robot's
//!   forward speed falling under 2 cm/s (the robot stopping); losses that end before the
//!   robot stops are not counted; `null` if the target was never lost;
//! * `min_distance_m`: the closest the camera came to the marker over the whole run.

use serde::Serialize;

/// Forward speed under which the robot counts as stopped, m/s.
pub const STOPPED_M_S: f64 = 0.02;

/// The keys the `follower sim` contract (docs/cli.md) requires in the metrics JSON.
pub const CONTRACT_KEYS: [&str; 10] = [
    "scenario",
    "duration_s",
    "follow_distance_m",
    "min_allowed_m",
    "mean_distance_error_m",
    "max_distance_error_m",
    "mean_abs_bearing_deg",
    "lost_s",
    "reacquire_s",
    "min_distance_m",
];

/// One frame of a closed-loop run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Simulated time, seconds.
    pub t_s: f64,
    /// Time until the next frame, seconds.
    pub dt_s: f64,
    /// True camera-to-marker distance, metres.
    pub distance_m: f64,
    /// True bearing, degrees.
    pub bearing_deg: f64,
    /// The marker is in view (occluded or not).
    pub in_view: bool,
    /// The marker is hidden by an occlusion.
    pub occluded: bool,
    /// The tracker has a target (the bridge's `found`).
    pub tracked: bool,
    /// The detector found the marker in this frame.
    pub detected: bool,
    /// The robot's forward speed, m/s.
    pub robot_speed_m_s: f64,
}

impl Sample {
    fn visible(&self) -> bool {
        self.in_view && !self.occluded
    }
}

/// The metrics of a run (the contract's fields first, then extras).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// Scenario name.
    pub scenario: String,
    /// Simulated time, seconds.
    pub duration_s: f64,
    /// The configured follow distance, metres.
    pub follow_distance_m: f64,
    /// The configured minimum distance, metres.
    pub min_allowed_m: f64,
    /// Mean distance error over the counted frames, metres (`null` if none counted).
    pub mean_distance_error_m: Option<f64>,
    /// Largest distance error over the counted frames, metres.
    pub max_distance_error_m: Option<f64>,
    /// Mean absolute true bearing over the counted frames, degrees.
    pub mean_abs_bearing_deg: Option<f64>,
    /// Time without a tracked target while the marker was in view, seconds.
    pub lost_s: f64,
    /// Longest reacquisition, seconds (0 when the marker never reappeared).
    pub reacquire_s: f64,
    /// Closest camera-to-marker distance, metres.
    pub min_distance_m: f64,
    /// Extra: frames simulated.
    pub frames: usize,
    /// Extra: frames in which the detector found the marker.
    pub detected_frames: usize,
    /// Extra: frames in which the marker was visible.
    pub visible_frames: usize,
    /// Extra: when the error started counting, seconds.
    pub settled_at_s: f64,
    /// Extra: time over which the error counted, seconds.
    pub counted_s: f64,
    /// Extra: how many times the marker became visible again.
    pub reappearances: usize,
    /// Extra: reappearances never followed by a detection.
    pub unreacquired: usize,
    /// Extra: longest time from losing the target to the robot stopping, seconds.
    pub lost_stop_s: Option<f64>,
    /// Extra: the mean distance error as a fraction of the follow distance.
    pub mean_error_fraction: Option<f64>,
}

impl Metrics {
    /// The same metrics with every number rounded to `decimals` places (for printing).
    pub fn rounded(&self, decimals: i32) -> Metrics {
        let r = |x: f64| follower_core::stats::round(x, decimals).unwrap_or(x);
        Metrics {
            scenario: self.scenario.clone(),
            duration_s: r(self.duration_s),
            follow_distance_m: r(self.follow_distance_m),
            min_allowed_m: r(self.min_allowed_m),
            mean_distance_error_m: self.mean_distance_error_m.map(r),
            max_distance_error_m: self.max_distance_error_m.map(r),
            mean_abs_bearing_deg: self.mean_abs_bearing_deg.map(r),
            lost_s: r(self.lost_s),
            reacquire_s: r(self.reacquire_s),
            min_distance_m: r(self.min_distance_m),
            settled_at_s: r(self.settled_at_s),
            counted_s: r(self.counted_s),
            lost_stop_s: self.lost_stop_s.map(r),
            mean_error_fraction: self.mean_error_fraction.map(r),
            ..*self
        }
    }
}

/// Accumulates [`Sample`]s into [`Metrics`].
#[derive(Clone, Debug)]
pub struct MetricsRecorder {
    follow_m: f64,
    min_allowed_m: f64,
    settle_s: f64,
    settled_at: Option<f64>,
    frames: usize,
    duration_s: f64,
    detected: usize,
    visible: usize,
    counted_s: f64,
    error_sum: f64,
    error_max: Option<f64>,
    bearing_sum: f64,
    lost_s: f64,
    min_distance: f64,
    was_visible: Option<bool>,
    open_reappearance: Option<f64>,
    reappearances: usize,
    reacquire_s: f64,
    unreacquired: usize,
    was_tracked: bool,
    lost_at: Option<f64>,
    lost_stop_s: Option<f64>,
}

impl MetricsRecorder {
    /// A recorder for a robot keeping `follow_distance_m`, never to come within
    /// `min_allowed_m`, whose error counts from `settle_s` at the latest.
    pub fn new(follow_distance_m: f64, min_allowed_m: f64, settle_s: f64) -> Self {
        Self {
            follow_m: follow_distance_m,
            min_allowed_m,
            settle_s,
            settled_at: None,
            frames: 0,
            duration_s: 0.0,
            detected: 0,
            visible: 0,
            counted_s: 0.0,
            error_sum: 0.0,
            error_max: None,
            bearing_sum: 0.0,
            lost_s: 0.0,
            min_distance: f64::INFINITY,
            was_visible: None,
            open_reappearance: None,
            reappearances: 0,
            reacquire_s: 0.0,
            unreacquired: 0,
            was_tracked: false,
            lost_at: None,
            lost_stop_s: None,
        }
    }

    /// Takes in one frame (in time order).
    pub fn record(&mut self, s: &Sample) {
        self.frames += 1;
        self.duration_s = s.t_s + s.dt_s;
        self.detected += usize::from(s.detected);
        self.min_distance = self.min_distance.min(s.distance_m);
        let error = (s.distance_m - self.follow_m).abs();
        if self.settled_at.is_none()
            && (s.t_s >= self.settle_s || (s.visible() && error <= 0.1 * self.follow_m))
        {
            self.settled_at = Some(s.t_s);
        }
        if s.visible() {
            self.visible += 1;
            if self.settled_at.is_some() {
                self.counted_s += s.dt_s;
                self.error_sum += error * s.dt_s;
                self.bearing_sum += s.bearing_deg.abs() * s.dt_s;
                self.error_max = Some(self.error_max.map_or(error, |m: f64| m.max(error)));
            }
        }
        if s.in_view && !s.tracked {
            self.lost_s += s.dt_s;
        }
        // Reappearances.
        if s.visible() && self.was_visible == Some(false) {
            self.reappearances += 1;
            self.open_reappearance = Some(s.t_s);
        }
        if let Some(since) = self.open_reappearance {
            if s.visible() && s.detected && s.tracked {
                self.reacquire_s = self.reacquire_s.max(s.t_s - since);
                self.open_reappearance = None;
            } else if !s.visible() {
                // Gone again before it was found: that event counts up to now.
                self.reacquire_s = self.reacquire_s.max(s.t_s - since);
                self.open_reappearance = None;
                self.unreacquired += 1;
            }
        }
        self.was_visible = Some(s.visible());
        // Stopping after a loss.
        if self.was_tracked && !s.tracked {
            self.lost_at = Some(s.t_s);
        }
        if s.tracked {
            self.lost_at = None;
        }
        if let Some(at) = self.lost_at {
            if s.robot_speed_m_s.abs() < STOPPED_M_S {
                let took = s.t_s - at;
                self.lost_stop_s = Some(self.lost_stop_s.map_or(took, |m: f64| m.max(took)));
                self.lost_at = None;
            }
        }
        self.was_tracked = s.tracked;
    }

    /// The metrics of the frames recorded so far.
    pub fn finish(&self, scenario: &str) -> Metrics {
        let mut reacquire_s = self.reacquire_s;
        let mut unreacquired = self.unreacquired;
        if let Some(since) = self.open_reappearance {
            reacquire_s = reacquire_s.max(self.duration_s - since);
            unreacquired += 1;
        }
        let counted = self.counted_s > 0.0;
        let mean_error = counted.then(|| self.error_sum / self.counted_s);
        Metrics {
            scenario: scenario.to_string(),
            duration_s: self.duration_s,
            follow_distance_m: self.follow_m,
            min_allowed_m: self.min_allowed_m,
            mean_distance_error_m: mean_error,
            max_distance_error_m: self.error_max,
            mean_abs_bearing_deg: counted.then(|| self.bearing_sum / self.counted_s),
            lost_s: self.lost_s,
            reacquire_s,
            min_distance_m: if self.min_distance.is_finite() {
                self.min_distance
            } else {
                0.0
            },
            frames: self.frames,
            detected_frames: self.detected,
            visible_frames: self.visible,
            settled_at_s: self.settled_at.unwrap_or(self.duration_s),
            counted_s: self.counted_s,
            reappearances: self.reappearances,
            unreacquired,
            lost_stop_s: self.lost_stop_s,
            mean_error_fraction: mean_error.map(|e| e / self.follow_m),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t_s: f64, distance_m: f64, visible: bool, tracked: bool) -> Sample {
        Sample {
            t_s,
            dt_s: 0.1,
            distance_m,
            bearing_deg: 2.0,
            in_view: visible,
            occluded: false,
            tracked,
            detected: tracked && visible,
            robot_speed_m_s: if tracked { 0.2 } else { 0.0 },
        }
    }

    #[test]
    fn errors_count_after_settling_and_only_while_visible() {
        let mut m = MetricsRecorder::new(1.0, 0.4, 2.0);
        // Approach from 2 m: not counted until within 10 %.
        m.record(&sample(0.0, 2.0, true, true));
        m.record(&sample(0.1, 1.5, true, true));
        m.record(&sample(0.2, 1.05, true, true));
        m.record(&sample(0.3, 0.9, true, true));
        // Invisible: not counted.
        m.record(&sample(0.4, 3.0, false, false));
        let r = m.finish("x");
        assert!((r.settled_at_s - 0.2).abs() < 1e-12);
        assert!((r.mean_distance_error_m.unwrap() - 0.075).abs() < 1e-9);
        assert!((r.max_distance_error_m.unwrap() - 0.1).abs() < 1e-9);
        assert!((r.mean_abs_bearing_deg.unwrap() - 2.0).abs() < 1e-9);
        assert!((r.min_distance_m - 0.9).abs() < 1e-12);
        assert_eq!((r.frames, r.visible_frames, r.detected_frames), (5, 4, 4));
        assert!((r.duration_s - 0.5).abs() < 1e-12);
        // Out of view: not lost time. The robot was already still when lost.
        assert_eq!(r.lost_s, 0.0);
        assert_eq!(r.lost_stop_s, Some(0.0));
    }

    #[test]
    fn a_robot_that_never_gets_close_is_counted_from_settle_s() {
        let mut m = MetricsRecorder::new(1.0, 0.4, 0.5);
        for i in 0..10 {
            m.record(&sample(f64::from(i) * 0.1, 2.0, true, true));
        }
        let r = m.finish("far");
        assert!((r.settled_at_s - 0.5).abs() < 1e-9);
        assert!((r.mean_distance_error_m.unwrap() - 1.0).abs() < 1e-9);
        assert!((r.mean_error_fraction.unwrap() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn lost_time_and_reacquisition() {
        let mut m = MetricsRecorder::new(1.0, 0.4, 0.0);
        m.record(&sample(0.0, 1.0, true, true));
        // Occluded for 0.3 s (in view): lost for the last 0.2 s of it.
        for (i, tracked) in [(1, true), (2, false), (3, false)] {
            m.record(&Sample {
                occluded: true,
                ..sample(f64::from(i) * 0.1, 1.0, true, tracked)
            });
        }
        // Visible again at 0.4, detected from 0.6.
        m.record(&sample(0.4, 1.0, true, false));
        m.record(&sample(0.5, 1.0, true, false));
        m.record(&sample(0.6, 1.0, true, true));
        let r = m.finish("occ");
        assert!((r.lost_s - 0.4).abs() < 1e-9, "{r:?}");
        assert!((r.reacquire_s - 0.2).abs() < 1e-9);
        assert_eq!((r.reappearances, r.unreacquired), (1, 0));
        // Gone at 0.7 and back at 0.8, never found: counts to the end.
        m.record(&sample(0.7, 1.0, false, false));
        m.record(&sample(0.8, 1.0, true, false));
        m.record(&sample(0.9, 1.0, true, false));
        let r = m.finish("occ");
        assert!((r.reacquire_s - 0.2).abs() < 1e-9);
        assert_eq!((r.reappearances, r.unreacquired), (2, 1));
    }

    #[test]
    fn stopping_after_a_loss_is_timed() {
        let mut m = MetricsRecorder::new(1.0, 0.4, 0.0);
        m.record(&sample(0.0, 1.0, true, true));
        for (i, speed) in [(1, 0.2), (2, 0.1), (3, 0.01), (4, 0.0)] {
            m.record(&Sample {
                robot_speed_m_s: speed,
                ..sample(f64::from(i) * 0.1, 1.0, false, false)
            });
        }
        let r = m.finish("stop");
        assert!((r.lost_stop_s.unwrap() - 0.2).abs() < 1e-9);
        assert_eq!(r.scenario, "stop");
        let rounded = r.rounded(1);
        assert_eq!(rounded.lost_stop_s, Some(0.2));
        assert_eq!(rounded.frames, r.frames);
        let json = serde_json::to_value(&r).unwrap();
        for key in CONTRACT_KEYS {
            assert!(json.get(key).is_some(), "{key}");
        }
    }
}
