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
//! It never acts on a phantom (a detection of something that is not the marker), within
//! what one frame can tell:
//!
//! - **A track starts** on a detection at least [`TrackerConfig::start_confidence`]
//!   confident, or on [`TrackerConfig::confirm_detections`] detections within
//!   [`TrackerConfig::confirm_frames`] consecutive frames that agree with each other in
//!   position, apparent size and distance. Until then the detection is tentative:
//!   [`Tracker::estimate`] has nothing for the robot to act on.
//! - **An established track is moved** only by detections inside its gate: centre within
//!   [`GATE_SIGMAS`] of the prediction (Mahalanobis distance over both image axes) and
//!   distance within as many standard deviations of the predicted distance, or within
//!   [`CONSISTENT_RATIO`] of it (the marker coming closer or going away faster than the
//!   filter's model: the filters restart at the detection). A detection
//!   outside the gate below `start_confidence` is dropped ([`Outcome::Rejected`]); a
//!   confident one is tentative, and replaces the track only once confirmed like a new one
//!   (or starts a track once the old one is lost). A phantom that appears while the real
//!   marker is briefly hidden so needs to be confident and seen again before the robot
//!   turns to it, and the real marker coming back inside the gate takes the track on.
//!
//! Frames are counted by [`Tracker::observe`] and [`Tracker::miss`] (one call per frame);
//! a caller that only reports detections makes every detection a frame of its own.
//!
//! ```
//! use std::time::Duration;
//! use follower_control::{Observation, Tracker, TrackerConfig};
//! let mut t = Tracker::new(TrackerConfig::default()).unwrap();
//! for i in 0..10u32 {
//!     let at = Duration::from_millis(33 * u64::from(i));
//!     t.observe(&Observation { t: at, center_px: [100.0 + 5.0 * f64::from(i), 200.0],
//!         side_px: 60.0, distance_m: 1.0, bearing_deg: 0.0, confidence: 0.95 });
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
    /// A detection at least this confident (the detector's `confidence`, 0..=1) starts a
    /// track at once; a less confident one starts a track only once confirmed (0: every
    /// detection starts one).
    pub start_confidence: f64,
    /// How many mutually consistent detections confirm a tentative track (1: every
    /// detection confirms itself).
    pub confirm_detections: u32,
    /// Within how many consecutive frames those detections must come (at least
    /// `confirm_detections`, at most [`MAX_CONFIRM_FRAMES`]).
    pub confirm_frames: u32,
}

/// The longest confirmation window, frames (the tracker keeps this many tentative
/// detections, without allocating).
pub const MAX_CONFIRM_FRAMES: u32 = 8;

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
            start_confidence: 0.75,
            confirm_detections: 2,
            confirm_frames: 3,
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
            ("tracking.start_confidence", self.start_confidence, 0.0, 1.0),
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
        if !(1..=MAX_CONFIRM_FRAMES).contains(&self.confirm_detections) {
            issues.push(ConfigIssue::new(
                "tracking.confirm_detections",
                format!(
                    "must be a whole number of detections in 1..={MAX_CONFIRM_FRAMES}, got {}",
                    self.confirm_detections
                ),
            ));
        } else if !(self.confirm_detections..=MAX_CONFIRM_FRAMES).contains(&self.confirm_frames) {
            issues.push(ConfigIssue::new(
                "tracking.confirm_frames",
                format!(
                    "must be a whole number of frames in confirm_detections..={MAX_CONFIRM_FRAMES} \
                     ({}..={MAX_CONFIRM_FRAMES}), got {}",
                    self.confirm_detections, self.confirm_frames
                ),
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
    /// The detector's confidence in the detection, 0..=1.
    pub confidence: f64,
}

/// What the tracker did with an observation ([`Tracker::observe`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// A confident detection with no live track: a track starts at it.
    Started,
    /// Inside the live track's gate: the track follows it.
    Updated,
    /// The detection confirmed earlier tentative ones: a track starts from them (replacing
    /// the live track, if there was one).
    Confirmed,
    /// Not acted on until confirmed: below `start_confidence` with no live track, or
    /// confident but outside the live track's gate.
    Tentative,
    /// Below `start_confidence` and outside the live track's gate: dropped.
    Rejected,
    /// Not a usable observation (a non-finite value or a distance that is not positive).
    Invalid,
}

impl Outcome {
    /// True when the track now follows this detection (what the robot acts on).
    pub fn accepted(self) -> bool {
        matches!(self, Self::Started | Self::Updated | Self::Confirmed)
    }
}

/// What the tracker has at some time ([`Tracker::state`]), as `detect --track`, `step` and
/// the daemon's trace report it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrackState {
    /// A track, following the latest frame's detection.
    Detected,
    /// A track, predicted: the latest frame brought no detection it took.
    Predicted,
    /// No track to act on; the latest frame's detection is tentative.
    Tentative,
    /// No track to act on.
    Lost,
}

impl TrackState {
    /// The name in the JSON lines: `detected`, `predicted`, `tentative` or `lost`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Detected => "detected",
            Self::Predicted => "predicted",
            Self::Tentative => "tentative",
            Self::Lost => "lost",
        }
    }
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
    /// Frames since the last one whose detection the track took (0: the latest frame's).
    pub missed_frames: u64,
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
    /// The frame of the last observation taken.
    last_frame: u64,
    observations: u32,
}

/// A tentative detection and its frame.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    frame: u64,
    obs: Observation,
}

/// The tracker. Feed it observations in time order with [`Tracker::observe`]; ask it where
/// the target is with [`Tracker::estimate`] and where to search with [`Tracker::region`].
#[derive(Clone, Debug)]
pub struct Tracker {
    config: TrackerConfig,
    filters: Option<Filters>,
    frames_since_full: u32,
    /// Frames so far (observations and misses).
    frame: u64,
    /// Tentative detections of the confirmation window, oldest overwritten first.
    candidates: [Option<Candidate>; MAX_CONFIRM_FRAMES as usize],
    /// The latest frame's detection was tentative.
    tentative: bool,
}

/// The gate, standard deviations: an observation whose centre (Mahalanobis distance over
/// both image axes) or distance is further than this from the prediction is not the
/// tracked marker (another marker, a phantom, a mis-detection corrected, a fast turn), and
/// moves the track only through confirmation.
pub const GATE_SIGMAS: f64 = 6.0;

/// Where an observation falls against the live track's prediction.
enum Gate {
    /// Inside the gate: the track takes it in.
    Inside,
    /// The centre inside the gate, the distance beyond it but within [`CONSISTENT_RATIO`]
    /// of the prediction: the same target accelerating in range faster than the model
    /// allows (the track restarts at it, so the filter does not lag behind).
    Jump,
    /// Not the tracked target, as far as this frame tells.
    Outside,
}

/// Two detections agree (for confirmation) when their centres are within this many marker
/// sides of each other per frame between them...
const CONSISTENT_SIDES_PER_FRAME: f64 = 1.0;

/// ...and their apparent sides and distances are within this ratio of each other (also the
/// distance consistency of the gate).
pub const CONSISTENT_RATIO: f64 = 1.3;

/// Whether `b`, `frames` frames after `a`, is the same target moving plausibly.
fn consistent(a: &Observation, b: &Observation, frames: u64) -> bool {
    let side = a.side_px.max(b.side_px);
    let moved = (a.center_px[0] - b.center_px[0]).hypot(a.center_px[1] - b.center_px[1]);
    let ratio = |x: f64, y: f64| x.max(y) / x.min(y);
    b.t >= a.t
        && moved <= CONSISTENT_SIDES_PER_FRAME * side * frames as f64
        && a.side_px > 0.0
        && b.side_px > 0.0
        && ratio(a.side_px, b.side_px) <= CONSISTENT_RATIO
        && ratio(a.distance_m, b.distance_m) <= CONSISTENT_RATIO
}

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
            frame: 0,
            candidates: [None; MAX_CONFIRM_FRAMES as usize],
            tentative: false,
        })
    }

    /// The settings.
    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// Forgets the target and every tentative detection.
    pub fn reset(&mut self) {
        self.filters = None;
        self.candidates = [None; MAX_CONFIRM_FRAMES as usize];
        self.tentative = false;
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
            last_frame: self.frame,
            observations: 1,
        }
    }

    /// Counts the frame of the current call to `observe` or `miss`.
    fn next_frame(&mut self) {
        self.frame += 1;
    }

    /// A frame in which the detector found nothing: counts the frame (for confirmation and
    /// [`TrackEstimate::missed_frames`]). The track coasts.
    pub fn miss(&mut self) {
        self.next_frame();
        self.tentative = false;
    }

    /// Where `o` falls against the gate of `f` predicted to `o.t`.
    fn gate(&self, f: &Filters, o: &Observation) -> Gate {
        let c = &self.config;
        let dt = secs(o.t.saturating_sub(f.at));
        let (mut u, mut v, mut d) = (f.u, f.v, f.d);
        for k in [&mut u, &mut v, &mut d] {
            k.predict(dt);
        }
        let g2 = GATE_SIGMAS * GATE_SIGMAS;
        let centre =
            u.nis(o.center_px[0], c.sigma_center_px) + v.nis(o.center_px[1], c.sigma_center_px);
        if centre > g2 {
            return Gate::Outside;
        }
        if d.nis(o.distance_m, c.sigma_distance_frac * o.distance_m) <= g2 {
            return Gate::Inside;
        }
        let predicted = d.position().max(f64::MIN_POSITIVE);
        let ratio = predicted.max(o.distance_m) / predicted.min(o.distance_m);
        if ratio <= CONSISTENT_RATIO {
            Gate::Jump
        } else {
            Gate::Outside
        }
    }

    /// Takes `o` into `f` (predicted to its time).
    fn update(&self, f: &mut Filters, o: &Observation) {
        let c = &self.config;
        let dt = secs(o.t.saturating_sub(f.at));
        for k in [&mut f.u, &mut f.v, &mut f.d, &mut f.b] {
            k.predict(dt);
        }
        f.u.update(o.center_px[0], c.sigma_center_px);
        f.v.update(o.center_px[1], c.sigma_center_px);
        f.d.update(o.distance_m, c.sigma_distance_frac * o.distance_m);
        f.b.update(o.bearing_deg, c.sigma_bearing_deg);
        f.at = o.t;
        f.last_seen = o.t;
        f.last_frame = self.frame;
        f.side_px = o.side_px;
        f.observations += 1;
    }

    /// `o` is tentative: confirmed by the consistent tentative detections of the window
    /// (a track starts from the oldest of them through `o`), or kept for later.
    fn confirm_or_hold(&mut self, o: &Observation) -> Outcome {
        let c = self.config;
        let first = (self.frame + 1).saturating_sub(u64::from(c.confirm_frames));
        let mut agreeing: [Option<Candidate>; MAX_CONFIRM_FRAMES as usize] =
            [None; MAX_CONFIRM_FRAMES as usize];
        let mut n = 0;
        for cand in self.candidates.iter().flatten() {
            if cand.frame >= first
                && cand.frame < self.frame
                && consistent(&cand.obs, o, self.frame - cand.frame)
            {
                agreeing[n] = Some(*cand);
                n += 1;
            }
        }
        if n + 1 >= c.confirm_detections as usize {
            let agreeing = &mut agreeing[..n];
            agreeing.sort_unstable_by_key(|a| a.map(|a| a.frame));
            let mut seq = agreeing.iter().flatten().map(|a| a.obs).chain([*o]);
            let Some(oldest) = seq.next() else {
                return Outcome::Invalid;
            };
            let mut f = self.start(&oldest);
            for later in seq {
                self.update(&mut f, &later);
            }
            // The track's window is usable at once: it was seen more than once.
            f.observations = f.observations.max(2);
            self.filters = Some(f);
            self.candidates = [None; MAX_CONFIRM_FRAMES as usize];
            return Outcome::Confirmed;
        }
        let slot = (self.frame % u64::from(MAX_CONFIRM_FRAMES)) as usize;
        self.candidates[slot] = Some(Candidate {
            frame: self.frame,
            obs: *o,
        });
        self.tentative = true;
        Outcome::Tentative
    }

    /// Takes in a detection (the frame's): see the module docs for what it does with it.
    /// An observation older than the track's state, or one after the target was lost, is
    /// taken as if there were no track.
    pub fn observe(&mut self, o: &Observation) -> Outcome {
        self.next_frame();
        self.tentative = false;
        let valid = o.center_px.iter().all(|v| v.is_finite())
            && o.distance_m.is_finite()
            && o.distance_m > 0.0
            && o.bearing_deg.is_finite()
            && o.side_px.is_finite()
            && o.confidence.is_finite();
        if !valid {
            return Outcome::Invalid;
        }
        let c = self.config;
        let confident = o.confidence >= c.start_confidence;
        let live = self
            .filters
            .take()
            .filter(|f| o.t >= f.at && secs(o.t.saturating_sub(f.last_seen)) <= c.lost_timeout_s);
        let Some(mut f) = live else {
            if confident || c.confirm_detections <= 1 {
                self.filters = Some(self.start(o));
                self.candidates = [None; MAX_CONFIRM_FRAMES as usize];
                return Outcome::Started;
            }
            return self.confirm_or_hold(o);
        };
        match self.gate(&f, o) {
            Gate::Inside => {
                self.update(&mut f, o);
                self.filters = Some(f);
                return Outcome::Updated;
            }
            Gate::Jump => {
                let mut fresh = self.start(o);
                // A jump is not a young track: keep its count so the window stays in use.
                fresh.observations = f.observations + 1;
                self.filters = Some(fresh);
                return Outcome::Updated;
            }
            Gate::Outside => {}
        }
        if !confident {
            self.filters = Some(f);
            return Outcome::Rejected;
        }
        let n = f.observations;
        self.filters = Some(f);
        let outcome = if c.confirm_detections <= 1 {
            let mut fresh = self.start(o);
            fresh.observations = 2;
            self.filters = Some(fresh);
            Outcome::Confirmed
        } else {
            self.confirm_or_hold(o)
        };
        if outcome == Outcome::Confirmed {
            // A jump is not a young track: keep its count so the window stays in use.
            if let Some(fresh) = self.filters.as_mut() {
                fresh.observations = fresh.observations.max(n + 1);
            }
        }
        // Held while the track lives: the frame is a prediction, not a tentative start.
        self.tentative = false;
        outcome
    }

    /// What the tracker has at `t`, the time of the latest frame (see [`TrackState`]).
    pub fn state(&self, t: Duration) -> TrackState {
        match self.estimate(t) {
            Some(e) if e.missed_frames == 0 => TrackState::Detected,
            Some(_) => TrackState::Predicted,
            None if self.tentative => TrackState::Tentative,
            None => TrackState::Lost,
        }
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
            missed_frames: self.frame.saturating_sub(f.last_frame),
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
            confidence: 0.95,
        }
    }

    /// `obs` with the detector's `confidence`.
    fn seen(ms: u64, u: f64, d: f64, confidence: f64) -> Observation {
        Observation {
            confidence,
            ..obs(ms, u, d)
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
    fn a_confident_jump_restarts_the_track_once_confirmed() {
        let mut t = tracker();
        for i in 0..10u64 {
            t.observe(&obs(i * 33, 300.0, 1.0));
        }
        // Far outside the gate: held, the track stays where it was.
        assert_eq!(t.observe(&obs(330, 500.0, 1.0)), Outcome::Tentative);
        let e = t.estimate(Duration::from_millis(330)).unwrap();
        assert!((e.center_px[0] - 300.0).abs() < 1.0, "{e:?}");
        assert_eq!(t.state(Duration::from_millis(330)), TrackState::Predicted);
        // Seen there again in the next frame: the track moves there.
        assert_eq!(t.observe(&obs(363, 500.0, 1.0)), Outcome::Confirmed);
        let e = t.estimate(Duration::from_millis(363)).unwrap();
        assert!((e.center_px[0] - 500.0).abs() < 1.0, "{e:?}");
        assert_eq!(t.state(Duration::from_millis(363)), TrackState::Detected);
    }

    #[test]
    fn a_range_change_faster_than_the_model_is_followed_not_dropped() {
        let mut t = tracker();
        for i in 0..10u64 {
            t.observe(&obs(i * 33, 300.0, 2.3));
        }
        // 10% closer in one frame, centre where predicted, weak: the same marker.
        assert_eq!(t.observe(&seen(330, 300.0, 2.07, 0.5)), Outcome::Updated);
        let e = t.estimate(Duration::from_millis(330)).unwrap();
        assert!((e.distance_m - 2.07).abs() < 1e-9, "{e:?}");
        // Twice as far at the same place is not.
        assert_eq!(t.observe(&seen(363, 300.0, 4.2, 0.5)), Outcome::Rejected);
    }

    #[test]
    fn a_low_confidence_phantom_does_not_start_a_track() {
        let mut t = tracker();
        assert_eq!(t.observe(&seen(0, 200.0, 2.9, 0.5)), Outcome::Tentative);
        assert!(t.estimate(Duration::ZERO).is_none());
        assert_eq!(t.state(Duration::ZERO), TrackState::Tentative);
        // Nothing in the next frames: it never becomes a track.
        t.miss();
        assert_eq!(t.state(Duration::from_millis(33)), TrackState::Lost);
        t.miss();
        t.miss();
        // Once again, too late to confirm the first (3 frames later, a window of 3).
        assert_eq!(t.observe(&seen(133, 200.0, 2.9, 0.5)), Outcome::Tentative);
        assert!(t.estimate(Duration::from_millis(133)).is_none());
    }

    #[test]
    fn two_consistent_low_confidence_detections_start_a_track() {
        let mut t = tracker();
        assert_eq!(t.observe(&seen(0, 200.0, 2.0, 0.5)), Outcome::Tentative);
        t.miss();
        // Two of three frames, moved 6 px and 2% closer: the same target.
        assert_eq!(t.observe(&seen(67, 206.0, 1.96, 0.5)), Outcome::Confirmed);
        let e = t.estimate(Duration::from_millis(67)).unwrap();
        assert!((e.center_px[0] - 206.0).abs() < 1.0, "{e:?}");
        assert!(
            e.velocity_px_s[0] > 0.0,
            "the two frames give a velocity: {e:?}"
        );
        assert_eq!(e.missed_frames, 0);
        // Two inconsistent ones do not: another size and distance at the same place.
        let mut t = tracker();
        t.observe(&seen(0, 200.0, 2.0, 0.5));
        assert_eq!(t.observe(&seen(33, 200.0, 3.0, 0.5)), Outcome::Tentative);
        assert!(t.estimate(Duration::from_millis(33)).is_none());
    }

    #[test]
    fn a_far_low_confidence_detection_does_not_move_a_track() {
        let mut t = tracker();
        for i in 0..10u64 {
            t.observe(&obs(i * 33, 300.0, 1.5));
        }
        // A phantom at 2.9 m on the other side, twice: dropped each time.
        for i in 10..13u64 {
            assert_eq!(t.observe(&seen(i * 33, 100.0, 2.9, 0.6)), Outcome::Rejected);
        }
        let e = t.estimate(Duration::from_millis(12 * 33)).unwrap();
        assert!((e.center_px[0] - 300.0).abs() < 1.0, "{e:?}");
        assert!((e.distance_m - 1.5).abs() < 0.01, "{e:?}");
        assert_eq!(e.missed_frames, 3);
        assert_eq!(
            t.state(Duration::from_millis(12 * 33)),
            TrackState::Predicted
        );
        // The same confidence inside the gate is the marker: the track follows it.
        assert_eq!(t.observe(&seen(13 * 33, 301.0, 1.5, 0.6)), Outcome::Updated);
    }

    #[test]
    fn a_far_confident_phantom_while_the_marker_is_hidden_does_not_hijack_the_track() {
        let mut t = tracker();
        for i in 0..10u64 {
            t.observe(&obs(i * 33, 300.0, 1.5));
        }
        // The marker is hidden; a confident phantom appears far away.
        t.miss();
        assert_eq!(t.observe(&seen(363, 550.0, 2.9, 0.9)), Outcome::Tentative);
        let e = t.estimate(Duration::from_millis(363)).unwrap();
        assert!((e.center_px[0] - 300.0).abs() < 2.0, "{e:?}");
        assert!((e.distance_m - 1.5).abs() < 0.05, "{e:?}");
        // The marker comes back where it was predicted and keeps the track.
        assert_eq!(t.observe(&obs(396, 300.0, 1.5)), Outcome::Updated);
        let e = t.estimate(Duration::from_millis(396)).unwrap();
        assert!((e.center_px[0] - 300.0).abs() < 1.0, "{e:?}");
    }

    #[test]
    fn after_the_lost_timeout_a_confident_detection_acts_at_once_a_weak_one_when_confirmed() {
        // Hidden for 1 s at 30 fps (30 frames with nothing), back at the same place.
        for (confidence, first_acted) in [(0.95, 0), (0.5, 1)] {
            let mut t = tracker();
            for i in 0..10u64 {
                t.observe(&obs(i * 33, 300.0, 1.5));
            }
            for i in 10..40u64 {
                t.miss();
                assert_eq!(
                    t.estimate(Duration::from_millis(i * 33)).is_some(),
                    i * 33 - 9 * 33 <= 400,
                    "frame {i}"
                );
            }
            let mut acted = None;
            for k in 0..3u64 {
                let at = Duration::from_millis((40 + k) * 33);
                let outcome = t.observe(&seen((40 + k) * 33, 300.0, 1.5, confidence));
                if acted.is_none() && t.estimate(at).is_some() {
                    assert!(outcome.accepted());
                    acted = Some(k);
                }
            }
            // The confirming frame is 33 ms after the first: well within 0.3 s.
            assert_eq!(acted, Some(first_acted), "confidence {confidence}");
        }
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
        for (start_confidence, confirm_detections, confirm_frames, key) in [
            (1.5, 2, 3, "tracking.start_confidence"),
            (0.7, 0, 3, "tracking.confirm_detections"),
            (0.7, 3, 2, "tracking.confirm_frames"),
            (0.7, 2, MAX_CONFIRM_FRAMES + 1, "tracking.confirm_frames"),
        ] {
            let c = TrackerConfig {
                start_confidence,
                confirm_detections,
                confirm_frames,
                ..TrackerConfig::default()
            };
            assert_eq!(Tracker::new(c).unwrap_err().key, key);
        }
        let mut t = tracker();
        t.observe(&obs(0, f64::NAN, 1.0));
        assert!(t.estimate(Duration::ZERO).is_none());
    }
}
