//! The live view's hand-off point ([`Live`]): what the daemon (or `follower sim`) publishes
//! for the web server, and the operator's STOP / RESUME coming back.
//!
//! Everything here is "latest wins", never a queue: the telemetry and the camera frame are
//! each one `tokio::sync::watch` value that the publisher replaces without waiting
//! (`send_replace`: a brief write lock, never an await), and each reader takes the newest one
//! when it is ready for it, so a slow or stalled browser drops frames and never delays the
//! loop. The detector thread copies a frame for the stream only while someone watches it
//! ([`Live::viewer`]) and at most at the stream's rate. STOP and RESUME are an atomic flag
//! and a wake-up: the control loop notices at once and holds the motors through the motor
//! guard's own thread (`follower_motor::MotorGuard::hold`).

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use follower_control::{Region, TrackEstimate};
use serde::Serialize;
use tokio::sync::{watch, Notify};

use crate::pipeline::Look;

/// One circle of the overlay.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OverlayCircle {
    /// The circle's role: `TL`, `TR`, `BR` or `BL`.
    pub id: &'static str,
    /// Centre, pixels of the camera frame.
    pub center_px: [f64; 2],
    /// Equivalent diameter, pixels.
    pub diameter_px: f64,
    /// The ellipse's full major axis, pixels.
    pub major_px: f64,
    /// The ellipse's full minor axis, pixels.
    pub minor_px: f64,
    /// The major axis' direction, radians from +x towards +y.
    pub angle_rad: f64,
}

/// What the page draws over one camera frame, in that frame's pixels.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Overlay {
    /// The frame's sequence number (as the camera or the recording numbered it).
    pub frame: u64,
    /// The frame's width, pixels.
    pub width: usize,
    /// The frame's height, pixels.
    pub height: usize,
    /// The circles found, with their roles.
    pub circles: Vec<OverlayCircle>,
    /// The marker's centre, when found.
    pub center_px: Option<[f64; 2]>,
    /// The search window the detector looked in first, `[x, y, width, height]`.
    pub region: Option<[usize; 4]>,
    /// The tracker's prediction of the marker's centre at the frame's time.
    pub predicted_px: Option<[f64; 2]>,
    /// The frame's detection's tilt, degrees (four circles only).
    pub tilt_deg: Option<f64>,
    /// The detector's time on the frame, microseconds.
    pub detector_us: f64,
}

impl Overlay {
    /// The overlay of frame `frame` (`width` x `height`): what perception saw (`look`), the
    /// window it was given and the tracker's prediction before it looked.
    pub fn new(
        frame: u64,
        (width, height): (usize, usize),
        look: &Look,
        region: Option<Region>,
        prediction: Option<TrackEstimate>,
    ) -> Self {
        let circles = look.seen.map_or_else(Vec::new, |s| {
            s.detection
                .seen()
                .map(|c| OverlayCircle {
                    id: c.role.name(),
                    center_px: c.center,
                    diameter_px: c.diameter_px,
                    major_px: c.major_px,
                    minor_px: c.minor_px,
                    angle_rad: c.angle_rad,
                })
                .collect()
        });
        Self {
            frame,
            width,
            height,
            circles,
            center_px: look.seen.map(|s| s.detection.center_px),
            region: region.map(|r| [r.x, r.y, r.width, r.height]),
            predicted_px: prediction.map(|p| p.center_px),
            tilt_deg: look.seen.and_then(|s| s.estimate.tilt_deg),
            detector_us: look.latency_us,
        }
    }
}

/// The counters of things that went wrong, as the page shows them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Faults {
    /// Frames the capture side dropped (overwritten before the detector took them).
    pub dropped_frames: u64,
    /// Detections the tracker refused (weak, outside the track's gate).
    pub rejected_detections: u64,
    /// Times the camera stalled (no frame for three measured frame periods, at most
    /// `tracking.lost_timeout_s`: motors stopped); the run summary's `camera_stalls`.
    pub stale_camera: u64,
}

/// One snapshot of the loop: `GET /api/state`'s object and each `/api/events` message. The
/// names shared with `follower step`'s lines mean the same: `found` (the tracker has a
/// target the robot acts on), `distance_m`, `bearing_deg` (the tracker's), `left`, `right`
/// (the duty the motors were last given).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Telemetry {
    /// Seconds since the loop started.
    pub t_s: f64,
    /// The tracker has a target the robot acts on.
    pub found: bool,
    /// The tracker's distance, metres.
    pub distance_m: Option<f64>,
    /// The tracker's bearing, degrees, positive to the right.
    pub bearing_deg: Option<f64>,
    /// Whether the latest frame had the marker.
    pub detected: bool,
    /// The tracker's state: `detected`, `predicted`, `tentative` or `lost`.
    pub tracked: &'static str,
    /// The control law's mode (`follow`, `turn_in_place`, `too_close`, `search`, ...).
    pub mode: &'static str,
    /// The left duty the motors were last given, -1..1.
    pub left: f64,
    /// The right duty the motors were last given, -1..1.
    pub right: f64,
    /// True while the operator's STOP holds the motors (until RESUME).
    pub stopped: bool,
    /// Frames the detector took per second (over the last second or so).
    pub fps: f64,
    /// The latest frame-to-command latency, microseconds.
    pub latency_us: Option<f64>,
    /// The control law's follow distance, metres (`control.follow_distance_m`).
    pub follow_distance_m: f64,
    /// The control law's minimum distance, metres (`control.min_distance_m`).
    pub min_distance_m: f64,
    /// What went wrong so far.
    pub faults: Faults,
    /// Browsers watching the camera stream now.
    pub viewers: usize,
    /// The overlay of the latest frame (with its tilt and the detector's time).
    pub overlay: Overlay,
}

/// One camera frame handed to the stream, with its overlay.
#[derive(Clone, Debug, PartialEq)]
pub struct Shot {
    /// 8-bit grey pixels, row-major, `width * height` bytes.
    pub data: Vec<u8>,
    /// The camera's own JPEG of the frame (an MJPEG camera's bytes, as they came), or empty.
    /// At full resolution the stream forwards it instead of encoding `data`.
    pub jpeg: Vec<u8>,
    /// The frame's overlay (its size and sequence number included).
    pub overlay: Overlay,
}

/// The hand-off between the loop and the web server; see the module docs. Shared as an
/// `Arc<Live>`.
pub struct Live {
    state: watch::Sender<Arc<Telemetry>>,
    shots: watch::Sender<Option<Arc<Shot>>>,
    overlay: Mutex<Overlay>,
    stop: AtomicBool,
    wake: Notify,
    viewers: AtomicUsize,
    shot_every_us: u64,
    last_shot_us: AtomicU64,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl Live {
    /// A hand-off whose camera frames are taken at most `stream_fps` times a second
    /// (`web.stream_fps`).
    pub fn new(stream_fps: f64) -> Arc<Self> {
        let every = if stream_fps.is_finite() && stream_fps > 0.0 {
            1e6 / stream_fps
        } else {
            1e6
        };
        Arc::new(Self {
            state: watch::Sender::new(Arc::new(Telemetry::default())),
            shots: watch::Sender::new(None),
            overlay: Mutex::new(Overlay::default()),
            stop: AtomicBool::new(false),
            wake: Notify::new(),
            viewers: AtomicUsize::new(0),
            shot_every_us: every as u64,
            last_shot_us: AtomicU64::new(u64::MAX),
        })
    }

    // The loop's side.

    /// Publishes a snapshot (never waits).
    pub fn publish(&self, telemetry: Telemetry) {
        self.state.send_replace(Arc::new(telemetry));
    }

    /// True when a frame taken at `t` should go to the stream: someone watches, and the
    /// stream's period has passed since the last one. Claims the slot when true.
    pub fn wants_frame(&self, t: Duration) -> bool {
        if self.viewers.load(Ordering::Relaxed) == 0 {
            return false;
        }
        let now = t.as_micros() as u64;
        let last = self.last_shot_us.load(Ordering::Relaxed);
        // A tolerance of half a frame at 30 fps keeps a 10 fps stream of a 30 fps camera at
        // every third frame rather than every fourth; never more than a quarter of the
        // stream's own period, so a fast stream of a faster camera is not sent every frame.
        let tolerance = 16_000.min(self.shot_every_us / 4);
        let due = last == u64::MAX || now.saturating_sub(last) + tolerance >= self.shot_every_us;
        if due {
            self.last_shot_us.store(now, Ordering::Relaxed);
        }
        due
    }

    /// Hands a frame to the stream (never waits).
    pub fn publish_frame(&self, shot: Shot) {
        self.shots.send_replace(Some(Arc::new(shot)));
    }

    /// Records the overlay of the latest frame (for the next snapshot).
    pub fn set_overlay(&self, overlay: Overlay) {
        *lock(&self.overlay) = overlay;
    }

    /// The overlay of the latest frame.
    pub fn overlay(&self) -> Overlay {
        lock(&self.overlay).clone()
    }

    /// True while the operator's STOP holds.
    pub fn stop_requested(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }

    /// Resolves when STOP or RESUME was asked for (the control loop waits on it beside its
    /// ticks).
    pub async fn changed(&self) {
        self.wake.notified().await;
    }

    // The web server's side.

    /// The latest snapshot.
    pub fn state(&self) -> Arc<Telemetry> {
        self.state.borrow().clone()
    }

    /// A receiver of the snapshots (each reader sees the newest when it looks).
    pub fn subscribe_state(&self) -> watch::Receiver<Arc<Telemetry>> {
        self.state.subscribe()
    }

    /// A receiver of the stream's frames.
    pub fn subscribe_frames(&self) -> watch::Receiver<Option<Arc<Shot>>> {
        self.shots.subscribe()
    }

    /// The operator's STOP: the control loop holds the motors at once, until [`Live::resume`].
    pub fn stop(&self) {
        self.stop.store(true, Ordering::SeqCst);
        self.wake.notify_one();
    }

    /// The operator's RESUME: the control loop lets its commands through again.
    pub fn resume(&self) {
        self.stop.store(false, Ordering::SeqCst);
        self.wake.notify_one();
    }

    /// One more stream viewer while the returned guard lives: frames are copied for the
    /// stream only while there is one.
    pub fn viewer(self: &Arc<Self>) -> Viewer {
        self.viewers.fetch_add(1, Ordering::SeqCst);
        Viewer {
            live: Arc::clone(self),
        }
    }

    /// Stream viewers now.
    pub fn viewers(&self) -> usize {
        self.viewers.load(Ordering::SeqCst)
    }
}

/// A stream viewer, counted while it lives ([`Live::viewer`]).
pub struct Viewer {
    live: Arc<Live>,
}

impl Drop for Viewer {
    fn drop(&mut self) {
        self.live.viewers.fetch_sub(1, Ordering::SeqCst);
    }
}

/// The detector's frame rate over a sliding second: the loop feeds it its frame count.
#[derive(Clone, Debug, Default)]
pub struct FrameRate {
    marks: std::collections::VecDeque<(Duration, u64)>,
}

impl FrameRate {
    /// Notes that `frames` frames had been taken by `t`, and returns the rate over the
    /// marks of the last second (0 until two marks span some time).
    pub fn update(&mut self, t: Duration, frames: u64) -> f64 {
        self.marks.push_back((t, frames));
        while self
            .marks
            .front()
            .is_some_and(|(t0, _)| t.saturating_sub(*t0) > Duration::from_secs(1))
        {
            self.marks.pop_front();
        }
        match (self.marks.front(), self.marks.back()) {
            (Some((t0, f0)), Some((t1, f1))) if t1 > t0 => {
                (f1 - f0) as f64 / (*t1 - *t0).as_secs_f64()
            }
            _ => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_wanted_only_while_watched_and_at_the_stream_rate() {
        let live = Live::new(10.0);
        let ms = Duration::from_millis;
        assert!(!live.wants_frame(ms(0)), "nobody watches");
        let viewer = live.viewer();
        assert_eq!(live.viewers(), 1);
        assert!(live.wants_frame(ms(0)));
        // A 30 fps camera: every third frame (100 ms) goes to a 10 fps stream.
        let taken: Vec<u64> = (1..=9)
            .map(|i| i * 100 / 3)
            .filter(|&t| live.wants_frame(ms(t)))
            .collect();
        assert_eq!(taken, [100, 200, 300]);
        drop(viewer);
        assert_eq!(live.viewers(), 0);
        assert!(!live.wants_frame(ms(1000)));
    }

    #[test]
    fn a_fast_stream_of_a_fast_camera_takes_every_other_frame() {
        // 100 fps camera (10 ms), 50 fps stream (20 ms): half a 30 fps frame of tolerance
        // (16 ms) would let every frame through; a quarter of the stream's period keeps
        // every other one.
        let live = Live::new(50.0);
        let _viewer = live.viewer();
        let us = Duration::from_micros;
        let taken = (0..12u64)
            .filter(|&i| live.wants_frame(us(i * 10_000)))
            .count();
        assert_eq!(taken, 6);
    }

    #[test]
    fn stop_and_resume_flip_the_flag_and_wake_the_loop() {
        let live = Live::new(10.0);
        assert!(!live.stop_requested());
        live.stop();
        assert!(live.stop_requested());
        // The wake-up is stored: the loop sees it even if it was not waiting yet.
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_time()
            .build()
            .unwrap();
        rt.block_on(async {
            tokio::time::timeout(Duration::from_secs(1), live.changed())
                .await
                .expect("woken");
        });
        live.resume();
        assert!(!live.stop_requested());
    }

    #[test]
    fn the_frame_rate_is_taken_over_the_last_second() {
        let mut r = FrameRate::default();
        let ms = Duration::from_millis;
        assert_eq!(r.update(ms(0), 0), 0.0);
        let mut rate = 0.0;
        for i in 1..=30 {
            rate = r.update(ms(i * 100), i);
        }
        assert!((rate - 10.0).abs() < 1e-9, "{rate}");
        // The marks older than a second are gone: 5 frames in the last second.
        for i in 1..=10 {
            rate = r.update(ms(3000 + i * 100), 30 + i / 2);
        }
        assert!((rate - 5.0).abs() < 1e-9, "{rate}");
    }
}
