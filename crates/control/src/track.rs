//! The marker tracker: four constant-velocity Kalman filters ([`crate::kalman::Cv1`]) for the
//! marker centre's image column and row, its distance and its bearing.
//!
//! It smooths the detector's observations, predicts through misses for up to
//! [`TrackerConfig::lost_timeout_s`] (after which the target is lost and
//! [`Tracker::estimate`] returns `None`), and tells the detector where to look next
//! ([`Tracker::region`]): a window around the predicted marker, or the full frame when the
//! track is young, coasting or lost, and every [`TrackerConfig::full_frame_every`] frames so a
//! second marker or a jump is never missed for long.
//!
//! ```
//! use std::time::Duration;
//! use follower_control::{Observation, Tracker, TrackerConfig};
//! let mut t = Tracker::new(TrackerConfig::default()).unwrap();
//! for i in 0..10u32 {
//!     let at = Duration::from_millis(33 * u64::from(i));
//!     t.observe(&Observation { t: at, center_px: [100.0 + 5.0 * f64::from(i), 200.0],
//!         side_px: 60.0, distance_m: 1.0, bearing_deg: 0.0 });
//! }
//! // 100 ms after the last frame the centre is predicted further along.
//! let e = t.estimate(Duration::from_millis(33 * 9 + 100)).unwrap();
//! assert!(e.coasting && e.center_px[0] > 145.0);
//! // Long after, the target is lost.
//! assert!(t.estimate(Duration::from_secs(5)).is_none());
//! ```

use std::time::Duration;

use follower_core::ConfigIssue;

use crate::error::check_range;
use crate::kalman::Cv1;

/// Tracker settings (`[tracking]` in the configuration file).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerConfig {
    /// How long after the last observation predictions are still trusted, seconds; after it
    /// the target is lost (and the robot stops).
    pub lost_timeout_s: f64,
    /// Acceleration noise of the image position, pixels / s² (how abruptly the marker may
    /// move across the image).
    pub accel_px_s2: f64,
    /// Acceleration noise of the distance, m / s².
    pub accel_distance_m_s2: f64,
    /// Acceleration noise of the bearing, degrees / s².
    pub accel_bearing_deg_s2: f64,
    /// Standard deviation of an observed centre, pixels.
    pub sigma_center_px: f64,
    /// Standard deviation of an observed distance, as a fraction of it.
    pub sigma_distance_frac: f64,
    /// Standard deviation of an observed bearing, degrees.
    pub sigma_bearing_deg: f64,
    /// Search the full frame at least every this many frames (1 = always).
    pub full_frame_every: u32,
    /// Half the search window beyond the marker's predicted half side, in marker sides.
    pub region_margin: f64,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            lost_timeout_s: 0.4,
            accel_px_s2: 4000.0,
            accel_distance_m_s2: 3.0,
            accel_bearing_deg_s2: 400.0,
            sigma_center_px: 0.5,
            sigma_distance_frac: 0.01,
            sigma_bearing_deg: 0.05,
            full_frame_every: 10,
            region_margin: 1.0,
        }
    }
}

impl TrackerConfig {
    /// Every setting out of its range, each named by its `tracking.*` key; empty when valid.
    pub fn issues(&self) -> Vec<ConfigIssue> {
        let mut issues: Vec<ConfigIssue> = [
            ("tracking.lost_timeout_s", self.lost_timeout_s, 0.0, 60.0),
            ("tracking.accel_px_s2", self.accel_px_s2, 1e-3, 1e7),
            (
                "tracking.accel_distance_m_s2",
                self.accel_distance_m_s2,
                1e-6,
                1e3,
            ),
            (
                "tracking.accel_bearing_deg_s2",
                self.accel_bearing_deg_s2,
                1e-3,
                1e6,
            ),
            (
                "tracking.sigma_center_px",
                self.sigma_center_px,
                1e-3,
                100.0,
            ),
            (
                "tracking.sigma_distance_frac",
                self.sigma_distance_frac,
                1e-5,
                1.0,
            ),
            (
                "tracking.sigma_bearing_deg",
                self.sigma_bearing_deg,
                1e-5,
                10.0,
            ),
            ("tracking.region_margin", self.region_margin, 0.1, 20.0),
        ]
        .into_iter()
        .filter_map(|(key, v, lo, hi)| check_range(key, v, lo, hi))
        .collect();
        if self.full_frame_every == 0 {
            issues.push(ConfigIssue::new(
                "tracking.full_frame_every",
                "must be at least 1 (1 searches the full frame every time)",
            ));
        }
        issues
    }

    /// Checks every setting; the error is the first of [`TrackerConfig::issues`].
    pub fn validate(&self) -> Result<(), ConfigIssue> {
        ConfigIssue::first(self.issues())
    }
}

/// One detection, as the tracker sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    /// When the frame was taken.
    pub t: Duration,
    /// Image of the marker centre, pixels.
    pub center_px: [f64; 2],
    /// Apparent side of the marker, pixels (sizes the search window).
    pub side_px: f64,
    /// Camera to marker centre, metres.
    pub distance_m: f64,
    /// Bearing of the marker centre, degrees, positive right.
    pub bearing_deg: f64,
}

/// The tracker's belief at some time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackEstimate {
    /// Predicted image of the marker centre, pixels.
    pub center_px: [f64; 2],
    /// Its image velocity, pixels / s.
    pub velocity_px_s: [f64; 2],
    /// Standard deviation of the centre, pixels (the larger of the two axes).
    pub center_sigma_px: f64,
    /// Apparent side of the marker at the last observation, pixels.
    pub side_px: f64,
    /// Predicted distance, metres.
    pub distance_m: f64,
    /// Rate of change of the distance, m / s (positive: moving away).
    pub distance_rate_m_s: f64,
    /// Predicted bearing, degrees, positive right.
    pub bearing_deg: f64,
    /// Rate of change of the bearing, degrees / s.
    pub bearing_rate_deg_s: f64,
    /// Time since the last observation.
    pub since_seen: Duration,
    /// True when this is a prediction past the last observation rather than the observation
    /// itself.
    pub coasting: bool,
}

/// A window of the frame, pixels: columns `x..x + width`, rows `y..y + height`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Region {
    /// First column.
    pub x: usize,
    /// First row.
    pub y: usize,
    /// Width.
    pub width: usize,
    /// Height.
    pub height: usize,
}

#[derive(Clone, Copy, Debug)]
struct Filters {
    u: Cv1,
    v: Cv1,
    d: Cv1,
    b: Cv1,
    /// Time the filters' state refers to.
    at: Duration,
    side_px: f64,
    last_seen: Duration,
    observations: u32,
}

/// The tracker. Feed it observations in time order with [`Tracker::observe`]; ask it where
/// the target is with [`Tracker::estimate`] and where to search with [`Tracker::region`].
#[derive(Clone, Debug)]
pub struct Tracker {
    config: TrackerConfig,
    filters: Option<Filters>,
    frames_since_full: u32,
}

/// An innovation beyond this many standard deviations is a jump (another marker, a
/// mis-detection corrected, a fast turn): the track restarts at the observation.
const GATE_SIGMAS: f64 = 6.0;

fn secs(d: Duration) -> f64 {
    d.as_secs_f64()
}

impl Tracker {
    /// A tracker with validated settings.
    pub fn new(config: TrackerConfig) -> Result<Self, ConfigIssue> {
        config.validate()?;
        Ok(Self {
            config,
            filters: None,
            frames_since_full: 0,
        })
    }

    /// The settings.
    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// Forgets the target.
    pub fn reset(&mut self) {
        self.filters = None;
    }

    fn start(&self, o: &Observation) -> Filters {
        let c = &self.config;
        Filters {
            u: Cv1::new(o.center_px[0], c.sigma_center_px, c.accel_px_s2),
            v: Cv1::new(o.center_px[1], c.sigma_center_px, c.accel_px_s2),
            d: Cv1::new(
                o.distance_m,
                c.sigma_distance_frac * o.distance_m,
                c.accel_distance_m_s2,
            ),
            b: Cv1::new(o.bearing_deg, c.sigma_bearing_deg, c.accel_bearing_deg_s2),
            at: o.t,
            side_px: o.side_px,
            last_seen: o.t,
            observations: 1,
        }
    }

    /// Takes in a detection. An observation older than the track's state, one after the
    /// target was lost, or one far outside the prediction restarts the track at it.
    pub fn observe(&mut self, o: &Observation) {
        let valid = o.center_px.iter().all(|v| v.is_finite())
            && o.distance_m.is_finite()
            && o.distance_m > 0.0
            && o.bearing_deg.is_finite();
        if !valid {
            return;
        }
        let c = self.config;
        let restart = match &self.filters {
            None => true,
            Some(f) => o.t < f.at || secs(o.t.saturating_sub(f.last_seen)) > c.lost_timeout_s,
        };
        if restart {
            self.filters = Some(self.start(o));
            return;
        }
        let Some(f) = self.filters.as_mut() else {
            return;
        };
        let dt = secs(o.t - f.at);
        for k in [&mut f.u, &mut f.v, &mut f.d, &mut f.b] {
            k.predict(dt);
        }
        let sigma_d = c.sigma_distance_frac * o.distance_m;
        let jump = f.u.nis(o.center_px[0], c.sigma_center_px) > GATE_SIGMAS * GATE_SIGMAS
            || f.v.nis(o.center_px[1], c.sigma_center_px) > GATE_SIGMAS * GATE_SIGMAS
            || f.d.nis(o.distance_m, sigma_d) > GATE_SIGMAS * GATE_SIGMAS;
        if jump {
            let n = f.observations;
            let mut fresh = self.start(o);
            // A jump is not a young track: keep its count so the window stays in use.
            fresh.observations = n + 1;
            self.filters = Some(fresh);
            return;
        }
        f.u.update(o.center_px[0], c.sigma_center_px);
        f.v.update(o.center_px[1], c.sigma_center_px);
        f.d.update(o.distance_m, sigma_d);
        f.b.update(o.bearing_deg, c.sigma_bearing_deg);
        f.at = o.t;
        f.last_seen = o.t;
        f.side_px = o.side_px;
        f.observations += 1;
    }

    /// The belief at time `t` (at or after the last observation), or `None` when there is
    /// no target or it was last seen more than `lost_timeout_s` before `t`.
    pub fn estimate(&self, t: Duration) -> Option<TrackEstimate> {
        let f = self.filters.as_ref()?;
        let since_seen = t.saturating_sub(f.last_seen);
        if secs(since_seen) > self.config.lost_timeout_s {
            return None;
        }
        let dt = secs(t.saturating_sub(f.at));
        let mut u = f.u;
        let mut v = f.v;
        u.predict(dt);
        v.predict(dt);
        Some(TrackEstimate {
            center_px: [u.position(), v.position()],
            velocity_px_s: [u.velocity(), v.velocity()],
            center_sigma_px: u.position_sigma().max(v.position_sigma()),
            side_px: f.side_px,
            distance_m: f.d.position_at(dt).max(0.0),
            distance_rate_m_s: f.d.velocity(),
            bearing_deg: f.b.position_at(dt),
            bearing_rate_deg_s: f.b.velocity(),
            since_seen,
            coasting: t > f.last_seen,
        })
    }

    /// Where the detector should search a `width` x `height` frame taken at `t`: a window
    /// around the predicted marker, or `None` for the full frame (no track yet, a track of a
    /// single observation, a coasting track, or the periodic full-frame search). Call once per
    /// frame: it counts frames for the periodic search.
    pub fn region(&mut self, t: Duration, width: usize, height: usize) -> Option<Region> {
        self.frames_since_full += 1;
        let young = self.filters.as_ref().is_none_or(|f| f.observations < 2);
        let est = self.estimate(t);
        let full = young
            || est.is_none_or(|e| secs(e.since_seen) > 0.12)
            || self.frames_since_full >= self.config.full_frame_every;
        if full {
            self.frames_since_full = 0;
            return None;
        }
        let e = est?;
        let half = e.side_px * (0.5 + self.config.region_margin) + 3.0 * e.center_sigma_px + 8.0;
        let x0 = (e.center_px[0] - half).floor().max(0.0);
        let y0 = (e.center_px[1] - half).floor().max(0.0);
        let x1 = (e.center_px[0] + half).ceil().min(width as f64);
        let y1 = (e.center_px[1] + half).ceil().min(height as f64);
        if !(x1 - x0 >= 16.0 && y1 - y0 >= 16.0) {
            // The prediction left the frame, or the window would be too small to hold a
            // marker: search everything.
            self.frames_since_full = 0;
            return None;
        }
        Some(Region {
            x: x0 as usize,
            y: y0 as usize,
            width: (x1 - x0) as usize,
            height: (y1 - y0) as usize,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(ms: u64, u: f64, d: f64) -> Observation {
        Observation {
            t: Duration::from_millis(ms),
            center_px: [u, 240.0],
            side_px: 50.0,
            distance_m: d,
            bearing_deg: (u - 320.0) / 10.0,
        }
    }

    fn tracker() -> Tracker {
        Tracker::new(TrackerConfig::default()).unwrap()
    }

    #[test]
    fn smooths_and_predicts_a_moving_marker() {
        let mut t = tracker();
        for i in 0..30u64 {
            t.observe(&obs(i * 33, 100.0 + 4.0 * i as f64, 1.0 + 0.01 * i as f64));
        }
        let last = 29 * 33;
        let e = t.estimate(Duration::from_millis(last)).unwrap();
        assert!(!e.coasting);
        assert!(
            (e.velocity_px_s[0] - 4.0 / 0.033).abs() < 5.0,
            "{:?}",
            e.velocity_px_s
        );
        // Predicted two frames ahead: 8 px further along.
        let p = t.estimate(Duration::from_millis(last + 66)).unwrap();
        assert!(p.coasting);
        assert!(
            (p.center_px[0] - (216.0 + 8.0)).abs() < 1.0,
            "{:?}",
            p.center_px
        );
        assert!((p.distance_m - 1.31).abs() < 0.01);
        assert!(p.center_sigma_px > e.center_sigma_px);
    }

    #[test]
    fn lost_after_the_timeout_and_restarted_by_the_next_observation() {
        let mut t = tracker();
        t.observe(&obs(0, 300.0, 1.0));
        t.observe(&obs(33, 302.0, 1.0));
        assert!(t.estimate(Duration::from_millis(33 + 399)).is_some());
        assert!(t.estimate(Duration::from_millis(33 + 401)).is_none());
        t.observe(&obs(2000, 50.0, 2.0));
        let e = t.estimate(Duration::from_millis(2000)).unwrap();
        assert_eq!(e.center_px[0], 50.0);
        assert_eq!(e.velocity_px_s[0], 0.0);
    }

    #[test]
    fn a_jump_restarts_the_track_at_the_new_position() {
        let mut t = tracker();
        for i in 0..10u64 {
            t.observe(&obs(i * 33, 300.0, 1.0));
        }
        t.observe(&obs(330, 500.0, 1.0));
        let e = t.estimate(Duration::from_millis(330)).unwrap();
        assert_eq!(e.center_px[0], 500.0);
    }

    #[test]
    fn region_around_the_prediction_with_periodic_full_frames() {
        let mut t = tracker();
        assert_eq!(t.region(Duration::ZERO, 640, 480), None, "no track yet");
        t.observe(&obs(0, 320.0, 1.0));
        assert_eq!(
            t.region(Duration::from_millis(33), 640, 480),
            None,
            "young track"
        );
        let mut windows = 0;
        let mut fulls = 0;
        for i in 1..=40u64 {
            t.observe(&obs(i * 33, 320.0, 1.0));
            match t.region(Duration::from_millis(i * 33 + 33), 640, 480) {
                Some(r) => {
                    windows += 1;
                    // 50 px side: half window 75 px + 3 sigma + 8 around 320, 240.
                    assert!(r.x < 320 - 75 && r.x + r.width > 320 + 75, "{r:?}");
                    assert!(r.width < 250, "{r:?}");
                    assert!(r.y + r.height <= 480 && r.x + r.width <= 640);
                }
                None => fulls += 1,
            }
        }
        assert_eq!(fulls, 4, "every 10th frame searches the full frame");
        assert_eq!(windows, 36);
        // Coasting: the full frame.
        assert_eq!(
            t.region(Duration::from_millis(41 * 33 + 200), 640, 480),
            None
        );
    }

    #[test]
    fn bad_settings_and_observations() {
        let c = TrackerConfig {
            full_frame_every: 0,
            ..TrackerConfig::default()
        };
        assert_eq!(
            Tracker::new(c).unwrap_err().key,
            "tracking.full_frame_every"
        );
        let c = TrackerConfig {
            lost_timeout_s: f64::NAN,
            ..TrackerConfig::default()
        };
        assert_eq!(Tracker::new(c).unwrap_err().key, "tracking.lost_timeout_s");
        let c = TrackerConfig {
            lost_timeout_s: -1.0,
            region_margin: 0.0,
            full_frame_every: 0,
            ..TrackerConfig::default()
        };
        let keys: Vec<String> = c.issues().into_iter().map(|i| i.key).collect();
        assert_eq!(
            keys,
            [
                "tracking.lost_timeout_s",
                "tracking.region_margin",
                "tracking.full_frame_every"
            ]
        );
        let mut t = tracker();
        t.observe(&obs(0, f64::NAN, 1.0));
        assert!(t.estimate(Duration::ZERO).is_none());
    }
}
