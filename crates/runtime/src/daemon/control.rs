//! The control loop's per-cycle logic as a plain synchronous state machine fed with the
//! clock's time: it takes in what the detector made of each frame, decides each cycle's
//! command, and keeps the statistics of the run.
//!
//! - The command is the control law's (through [`Guidance`]), except that with no frame
//!   for the stall timeout (the camera has stalled, vanished or delivers only bad frames)
//!   it is [`DifferentialCommand::STOP`] whatever the control law says: a search turn, or a
//!   coast on the tracker's predictions, without a camera cannot find anything. The stall
//!   timeout is [`StallRule`]'s: three frame periods as measured (the median of the last
//!   intervals between frames taken; `capture.fps` before the first frame, the lost
//!   timeout between the first and the second), between two control periods and
//!   `tracking.lost_timeout_s`.
//!   A lost marker with the camera alive is the tracker's and the control law's business:
//!   it coasts on predictions up to the lost timeout.
//! - Faults are counted and logged once per episode: a stall when it begins (warning) and
//!   when frames return (info), a late cycle (the loop or the clock held up) when it
//!   happens.
//! - Frame-to-command latency: from the time the detector took the first frame with a
//!   detection since the last command to the time the next command reached the guard.
//! - Statistics: frames, detections (and those the tracker did not act on: tentative or
//!   rejected), frames predicted through, commands, and the latency summary
//!   ([`Latencies`]).
//!
//! The production loop (a tokio task, `super::Daemon::run`) and the simulated-time driver
//! ([`super::stepped::Stepper`]) both drive this; neither reads a clock here.

use std::cell::RefCell;
use std::time::Duration;

use follower_control::{Outcome, Region};
use follower_core::stats;
use follower_motor::DifferentialCommand;

use crate::pipeline::{Cycle, Guidance, Seen};

/// How many of the most recent latency samples the quantiles are taken over: 65,536 (about
/// 36 minutes of commands at 30 Hz, 512 KiB).
pub const LATENCY_WINDOW: usize = 1 << 16;

/// The frame-to-command latencies of a run in bounded memory: a ring of the
/// [`LATENCY_WINDOW`] most recent samples, from which the quantiles are taken, plus the count
/// and the maximum over the whole run.
///
/// A ring rather than a histogram: the quantiles come from exact samples through
/// [`follower_core::stats::summarize`], like every other timing report, and describe the
/// recent behaviour of a long run; the worst case of the whole run is kept apart, so a
/// stall early in a long run still shows in `latency_max_us`.
///
/// The ring and the summary's scratch copy are allocated and written through once, at
/// [`Latencies::new`] (2 x 512 KiB), so the process's memory is flat from the first sample
/// on: a soak that sees it grow sees a leak, not the window filling.
#[derive(Clone, Debug)]
pub struct Latencies {
    ring: Box<[f64]>,
    /// Samples in the ring (at most its length).
    filled: usize,
    /// The summary's sort buffer, as long as the ring.
    scratch: RefCell<Box<[f64]>>,
    count: u64,
    max: Option<f64>,
    last: Option<f64>,
}

/// A buffer of `n` samples, every page of it written (a zeroed allocation would stay
/// unmapped until used, and the memory would grow as the window fills).
fn touched(n: usize) -> Box<[f64]> {
    std::iter::repeat_n(f64::NAN, n).collect()
}

impl Default for Latencies {
    fn default() -> Self {
        Self::new()
    }
}

/// The summary of [`Latencies`], microseconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LatencySummary {
    /// Median of the recent window.
    pub median_us: f64,
    /// 99th percentile (nearest rank) of the recent window.
    pub p99_us: f64,
    /// 99.9th percentile (nearest rank) of the recent window.
    pub p999_us: f64,
    /// The largest latency of the whole run.
    pub max_us: f64,
    /// Samples in the whole run.
    pub count: u64,
}

impl Latencies {
    /// No samples; the window of [`LATENCY_WINDOW`] samples and its scratch copy allocated
    /// and touched.
    pub fn new() -> Self {
        Self {
            ring: touched(LATENCY_WINDOW),
            filled: 0,
            scratch: RefCell::new(touched(LATENCY_WINDOW)),
            count: 0,
            max: None,
            last: None,
        }
    }

    /// Records one latency, microseconds.
    pub fn record(&mut self, us: f64) {
        // The next place in the ring: the oldest sample's once it is full.
        let at = (self.count % self.ring.len() as u64) as usize;
        self.ring[at] = us;
        self.filled = (self.filled + 1).min(self.ring.len());
        self.count += 1;
        self.max = Some(self.max.map_or(us, |m| m.max(us)));
        self.last = Some(us);
    }

    /// The latest sample, microseconds.
    pub fn last(&self) -> Option<f64> {
        self.last
    }

    /// Forgets every sample (the window keeps its memory for the next ones).
    pub fn clear(&mut self) {
        self.filled = 0;
        self.count = 0;
        self.max = None;
    }

    /// Samples recorded over the whole run.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The summary; `None` before the first sample. Sorts a copy of the window in the
    /// scratch buffer: no allocation.
    pub fn summary(&self) -> Option<LatencySummary> {
        let mut scratch = self.scratch.borrow_mut();
        let window = scratch.get_mut(..self.filled)?;
        window.copy_from_slice(self.ring.get(..self.filled)?);
        let s = stats::summarize(window)?;
        Some(LatencySummary {
            median_us: s.median,
            p99_us: s.p99,
            p999_us: s.p999,
            max_us: self.max.unwrap_or(s.max),
            count: self.count,
        })
    }
}

/// The counters of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    /// Frames the detector took.
    pub frames: u64,
    /// Frames in which the marker was found.
    pub detections: u64,
    /// Detections the tracker held as tentative (not acted on until confirmed).
    pub tentative: u64,
    /// Detections the tracker dropped (weak and outside the track's gate).
    pub rejected: u64,
    /// Frames the tracker predicted through (a live track, and no detection it took).
    pub predicted: u64,
    /// Commands that reached the motor guard.
    pub commands: u64,
    /// Frames whose buffer did not match their size, or of another size than the run's
    /// first: not frames to the daemon (a source's fault, counted as a frame error).
    pub malformed: u64,
    /// Times the camera stalled: no frame for the stall timeout (the motors were stopped).
    pub camera_stalls: u64,
    /// Control cycles that came later than [`StallRule::late_cycle`] after the previous one
    /// (the control loop held up, or its clock jumped forward).
    pub late_cycles: u64,
}

/// When the camera counts as stalled, and when a control cycle counts as late.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StallRule {
    /// The frame period until the camera's own is measured (`1 / capture.fps`).
    pub nominal_period: Duration,
    /// Frame periods without a frame that make a stall.
    pub periods: u32,
    /// The shortest stall timeout (two control periods: a tick's jitter is no stall).
    pub floor: Duration,
    /// The longest stall timeout (`tracking.lost_timeout_s`).
    pub ceiling: Duration,
    /// A gap between two control cycles longer than this is a late cycle (three control
    /// periods).
    pub late_cycle: Duration,
}

impl StallRule {
    /// Frame periods without a frame that make a stall by default.
    pub const PERIODS: u32 = 3;

    /// The rule for a camera at `fps`, a control loop at `rate_hz` and the lost timeout
    /// `lost_timeout`.
    pub fn new(fps: f64, rate_hz: f64, lost_timeout: Duration) -> Self {
        let control = Duration::from_secs_f64(1.0 / rate_hz);
        Self {
            nominal_period: Duration::from_secs_f64(1.0 / fps),
            periods: Self::PERIODS,
            floor: 2 * control,
            ceiling: lost_timeout,
            late_cycle: 3 * control,
        }
    }

    /// The stall timeout for a measured frame `period`.
    pub fn timeout(&self, period: Duration) -> Duration {
        (period * self.periods).max(self.floor).min(self.ceiling)
    }
}

/// How many of the latest intervals between frames the frame period is the median of.
const PERIOD_SAMPLES: usize = 9;

/// The camera's frame period, measured: the median of the last [`PERIOD_SAMPLES`]
/// intervals between frames (a stall or a burst moves it by one sample, not more).
#[derive(Clone, Debug)]
struct FramePeriod {
    intervals: [Duration; PERIOD_SAMPLES],
    count: usize,
}

impl FramePeriod {
    fn new() -> Self {
        Self {
            intervals: [Duration::ZERO; PERIOD_SAMPLES],
            count: 0,
        }
    }

    fn push(&mut self, interval: Duration) {
        self.intervals[self.count % PERIOD_SAMPLES] = interval;
        self.count += 1;
    }

    /// The median of the samples (the larger middle one of an even count); `nominal`
    /// before the first.
    fn get(&self, nominal: Duration) -> Duration {
        let n = self.count.min(PERIOD_SAMPLES);
        if n == 0 {
            return nominal;
        }
        let mut sorted = self.intervals;
        let sorted = &mut sorted[..n];
        sorted.sort_unstable();
        sorted[n / 2]
    }
}

/// One cycle's decision.
#[derive(Clone, Copy, Debug)]
pub struct Decision {
    /// What guidance made of the cycle (tracker, control law, mixed command).
    pub cycle: Cycle,
    /// The command to send: the cycle's, or a stop when the camera is stale.
    pub command: DifferentialCommand,
    /// Time since the last frame (or since the loop started, before the first).
    pub since_frame: Duration,
    /// True when no frame came for longer than the frame timeout.
    pub camera_stale: bool,
}

impl Decision {
    /// Traces the cycle at `t` at debug level (`-v`).
    pub fn trace(&self, t: Duration) {
        let track = self.cycle.track;
        tracing::debug!(
            t_ms = t.as_secs_f64() * 1e3,
            tracked = self.cycle.state.name(),
            distance_m = track.map(|e| e.distance_m),
            bearing_deg = track.map(|e| e.bearing_deg),
            coasting = track.map(|e| e.coasting),
            mode = self.cycle.control.mode.name(),
            linear_m_s = self.cycle.control.linear_m_s,
            angular_rad_s = self.cycle.control.angular_rad_s,
            camera_stale = self.camera_stale,
            left = self.command.left(),
            right = self.command.right(),
            "cycle"
        );
    }
}

/// The control loop's state; see the module docs.
pub struct ControlLoop {
    guidance: Guidance,
    rule: StallRule,
    period: FramePeriod,
    /// Whether a frame has come yet (the start stands for the last frame until then).
    framed: bool,
    stalled: bool,
    /// The size of the run's frames (the first one's).
    size: Option<(usize, usize)>,
    /// Whether the last frame offered was refused.
    rejecting: bool,
    last_cycle: Option<Duration>,
    last_frame: Duration,
    pending_since: Option<Duration>,
    counts: Counts,
    latencies: Latencies,
    /// The latencies since the last [`ControlLoop::take_interval`].
    interval: Latencies,
    interval_start: Duration,
}

/// What the control loop did between two periodic reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// How long the interval was.
    pub length: Duration,
    /// The latency summary of the interval; `None` without a sample.
    pub latency: Option<LatencySummary>,
}

impl ControlLoop {
    /// A loop starting at `start` (which counts as the time of the last frame until the
    /// first comes), with the stale-camera stop of `rule`.
    pub fn new(guidance: Guidance, rule: StallRule, start: Duration) -> Self {
        Self {
            guidance,
            rule,
            period: FramePeriod::new(),
            framed: false,
            stalled: false,
            size: None,
            rejecting: false,
            last_cycle: None,
            last_frame: start,
            pending_since: None,
            counts: Counts::default(),
            latencies: Latencies::new(),
            interval: Latencies::new(),
            interval_start: start,
        }
    }

    /// The camera's frame period as measured so far (the nominal one before the first
    /// interval between two frames).
    pub fn frame_period(&self) -> Duration {
        self.period.get(self.rule.nominal_period)
    }

    /// The stale-camera timeout now: no frame for this long stops the motors. Between the
    /// first frame and the second the camera's period is unknown (a recording or a camera
    /// slower than `capture.fps`), so it is the ceiling, the lost timeout.
    pub fn frame_timeout(&self) -> Duration {
        if self.framed && self.period.count == 0 {
            return self.rule.ceiling;
        }
        self.rule.timeout(self.frame_period())
    }

    /// The tracker's estimate at `t` (its prediction, before a frame taken at `t` is
    /// observed).
    pub fn prediction(&mut self, t: Duration) -> Option<follower_control::TrackEstimate> {
        self.guidance.tracker_mut().estimate(t)
    }

    /// The tracker's search window for a `width` x `height` frame taken at `t`.
    pub fn region(&mut self, t: Duration, width: usize, height: usize) -> Option<Region> {
        self.guidance.tracker_mut().region(t, width, height)
    }

    /// The detector took a frame at `t`: the camera is alive.
    pub fn frame_taken(&mut self, t: Duration) {
        self.counts.frames += 1;
        if self.framed {
            self.period.push(t.saturating_sub(self.last_frame));
        }
        if self.stalled {
            self.stalled = false;
            tracing::info!(
                after_ms = t.saturating_sub(self.last_frame).as_secs_f64() * 1e3,
                "camera back: frames again"
            );
        }
        self.framed = true;
        self.last_frame = self.last_frame.max(t);
    }

    /// Whether a frame of `width` x `height` with `len` bytes is one to perceive: its buffer
    /// holds exactly its pixels, and it has the size of the run's first frame (a camera that
    /// changes its size mid-run would be perceived with the wrong intrinsics). Any other is
    /// counted (`malformed`), logged once per stretch, and is no frame: a stretch of them is
    /// a stall.
    pub fn accept_frame(&mut self, width: usize, height: usize, len: usize) -> bool {
        let whole = width.checked_mul(height) == Some(len);
        let size = *self.size.get_or_insert((width, height));
        let ok = whole && size == (width, height);
        if !ok {
            self.counts.malformed += 1;
            if !self.rejecting {
                tracing::warn!(
                    width,
                    height,
                    bytes = len,
                    expected = format!("{}x{}", size.0, size.1),
                    "frame of the wrong size dropped"
                );
            }
        }
        self.rejecting = !ok;
        ok
    }

    /// What perception saw in the frame taken at `t`: a detection goes to the tracker, and
    /// one the tracker takes starts the latency clock (unless an earlier detection is still
    /// waiting for its command); a miss is counted by the tracker too. Returns true for a
    /// detection the tracker took (the loop then cycles at once).
    pub fn perceived(&mut self, t: Duration, seen: Option<&Seen>) -> bool {
        let outcome = seen.map(|seen| {
            self.counts.detections += 1;
            self.guidance.observe(seen, t)
        });
        match outcome {
            Some(Outcome::Tentative) => self.counts.tentative += 1,
            Some(Outcome::Rejected) => self.counts.rejected += 1,
            Some(_) => {}
            None => self.guidance.miss(),
        }
        let accepted = outcome.is_some_and(Outcome::accepted);
        if !accepted && self.guidance.tracker_mut().estimate(t).is_some() {
            self.counts.predicted += 1;
        }
        if accepted {
            self.pending_since.get_or_insert(t);
        }
        accepted
    }

    /// Time since the last frame at `t`.
    pub fn since_frame(&self, t: Duration) -> Duration {
        t.saturating_sub(self.last_frame)
    }

    /// The cycle at `t`: guidance's command, or a stop once the camera is stale.
    pub fn cycle(&mut self, t: Duration) -> Decision {
        if let Some(gap) = self.last_cycle.map(|c| t.saturating_sub(c)) {
            if gap > self.rule.late_cycle {
                self.counts.late_cycles += 1;
                tracing::warn!(
                    gap_ms = gap.as_secs_f64() * 1e3,
                    "control cycle late: the loop or its clock was held up"
                );
            }
        }
        self.last_cycle = Some(t);
        let cycle = self.guidance.cycle(t);
        let since_frame = self.since_frame(t);
        let timeout = self.frame_timeout();
        let camera_stale = since_frame > timeout;
        if camera_stale && !self.stalled {
            self.stalled = true;
            self.counts.camera_stalls += 1;
            tracing::warn!(
                since_frame_ms = since_frame.as_secs_f64() * 1e3,
                timeout_ms = timeout.as_secs_f64() * 1e3,
                "camera stalled: no frame; motors stopped until frames return"
            );
        }
        let command = if camera_stale {
            DifferentialCommand::STOP
        } else {
            cycle.command
        };
        Decision {
            cycle,
            command,
            since_frame,
            camera_stale,
        }
    }

    /// The cycle's command reached the guard at `t`: counted, and the latency of the
    /// detection waiting for it recorded.
    pub fn sent(&mut self, t: Duration) {
        self.counts.commands += 1;
        if let Some(since) = self.pending_since.take() {
            let us = t.saturating_sub(since).as_secs_f64() * 1e6;
            self.latencies.record(us);
            self.interval.record(us);
        }
    }

    /// The interval since the previous call (or the start) up to `t`, and a new one from
    /// `t`: the periodic report's latencies, so that a slow drift shows in the report of
    /// the minute it happens rather than diluted in the run's window.
    pub fn take_interval(&mut self, t: Duration) -> Interval {
        let interval = Interval {
            length: t.saturating_sub(self.interval_start),
            latency: self.interval.summary(),
        };
        self.interval.clear();
        self.interval_start = t;
        interval
    }

    /// The counters so far.
    pub fn counts(&self) -> Counts {
        self.counts
    }

    /// The latencies so far.
    pub fn latencies(&self) -> &Latencies {
        &self.latencies
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::Perception;
    use crate::settings::Settings;
    use follower_control::Mode;
    use follower_scene::{MarkerPose, Scene};
    use std::ops::Not;
    use std::sync::OnceLock;

    fn ms(v: u64) -> Duration {
        Duration::from_millis(v)
    }

    /// A loop whose stall timeout is `frame_timeout` whatever the frame period.
    fn control(frame_timeout: Duration) -> ControlLoop {
        let rule = StallRule {
            nominal_period: frame_timeout,
            periods: 1,
            floor: frame_timeout,
            ceiling: frame_timeout,
            late_cycle: Duration::from_secs(3600),
        };
        with_rule(rule)
    }

    fn with_rule(rule: StallRule) -> ControlLoop {
        let settings = Settings::from_config(None).unwrap();
        ControlLoop::new(Guidance::new(&settings).unwrap(), rule, ms(0))
    }

    #[test]
    fn the_stall_timeout_is_three_measured_frame_periods_within_its_bounds() {
        // 30 fps camera, 30 Hz control, 0.4 s lost timeout.
        let rule = StallRule::new(30.0, 30.0, ms(400));
        let nominal = Duration::from_secs_f64(1.0 / 30.0);
        assert_eq!(
            rule.timeout(Duration::from_micros(33_333)),
            Duration::from_micros(99_999)
        );
        assert_eq!(
            rule.timeout(ms(10)),
            2 * Duration::from_secs_f64(1.0 / 30.0),
            "floor: two ticks"
        );
        assert_eq!(rule.timeout(ms(200)), ms(400), "ceiling: the lost timeout");
        let mut c = with_rule(rule);
        // Nominal (1 / 30 s) until an interval is measured.
        assert_eq!(c.frame_period(), nominal);
        assert_eq!(c.frame_timeout(), nominal * 3, "no frame yet");
        c.frame_taken(ms(0));
        assert_eq!(c.frame_period(), nominal, "one frame, no interval");
        assert_eq!(
            c.frame_timeout(),
            ms(400),
            "one frame: the period is unknown"
        );
        c.frame_taken(ms(100));
        assert_eq!(c.frame_period(), ms(100));
        c.frame_taken(ms(200));
        c.frame_taken(ms(300));
        assert_eq!((c.frame_period(), c.frame_timeout()), (ms(100), ms(300)));
        // One long gap is one sample of nine: the median stays.
        c.frame_taken(ms(1300));
        assert_eq!(c.frame_period(), ms(100));
        assert!(c.cycle(ms(1600)).camera_stale.not());
        assert!(c.cycle(ms(1601)).camera_stale);
        assert_eq!(c.counts().camera_stalls, 1);
        assert!(c.cycle(ms(1640)).camera_stale);
        assert_eq!(c.counts().camera_stalls, 1, "one stall, counted once");
        c.frame_taken(ms(1650));
        assert!(!c.cycle(ms(1660)).camera_stale);
        assert_eq!(
            c.counts().late_cycles,
            0,
            "no gap over three ticks (100 ms) yet"
        );
        c.cycle(ms(1761));
        assert_eq!(c.counts().late_cycles, 1, "1660 -> 1761");
    }

    /// What perception sees of the 96 mm marker 2 m ahead (beyond the 1 m follow distance).
    fn ahead() -> Seen {
        static SEEN: OnceLock<Seen> = OnceLock::new();
        *SEEN.get_or_init(|| {
            let frame = Scene::default()
                .with_marker(MarkerPose::at(2.0, 0.0, 0.0), 0.096)
                .render();
            let settings = Settings::from_config(None).unwrap();
            let mut perception = Perception::new(&settings).unwrap();
            let look = perception.look(&frame.image.view(), None).unwrap();
            look.seen.expect("the marker 2 m ahead is found")
        })
    }

    #[test]
    fn a_detection_drives_and_a_stale_camera_stops_after_the_timeout() {
        let mut c = control(ms(400));
        c.frame_taken(ms(0));
        assert!(c.perceived(ms(0), Some(&ahead())));
        let d = c.cycle(ms(0));
        assert_eq!(d.cycle.control.mode, Mode::Follow);
        assert!(!d.camera_stale && d.command.left() > 0.0);
        // Frames keep coming with the marker: still driving 400 ms after the last one...
        for t in (100..=300).step_by(100) {
            c.frame_taken(ms(t));
            c.perceived(ms(t), Some(&ahead()));
        }
        let d = c.cycle(ms(700));
        assert_eq!(d.since_frame, ms(400));
        assert!(!d.camera_stale, "exactly the timeout is not stale yet");
        // ...and stopped just after, even though the tracker may still predict.
        let d = c.cycle(ms(701));
        assert!(d.camera_stale);
        assert_eq!(d.command, DifferentialCommand::STOP);
        // A frame brings the camera back.
        c.frame_taken(ms(720));
        assert!(!c.cycle(ms(720)).camera_stale);
    }

    #[test]
    fn before_the_first_frame_the_start_counts_as_the_last_frame() {
        let mut c = control(ms(400));
        assert!(!c.cycle(ms(400)).camera_stale);
        assert!(c.cycle(ms(401)).camera_stale);
        assert!(!c.perceived(ms(401), None));
        assert_eq!(
            c.counts(),
            Counts {
                camera_stalls: 1,
                ..Counts::default()
            }
        );
    }

    #[test]
    fn latency_runs_from_the_first_waiting_detection_to_the_next_command() {
        let mut c = control(ms(400));
        c.sent(ms(5)); // no detection waiting: no sample
        assert_eq!(c.latencies().count(), 0);
        c.frame_taken(ms(10));
        c.perceived(ms(10), Some(&ahead()));
        c.frame_taken(ms(20));
        c.perceived(ms(20), Some(&ahead()));
        c.frame_taken(ms(25));
        c.perceived(ms(25), None);
        c.sent(ms(33)); // 23 ms after the first waiting detection
        c.sent(ms(40)); // none waiting
        c.frame_taken(ms(50));
        c.perceived(ms(50), Some(&ahead()));
        c.sent(ms(51));
        assert_eq!(
            c.counts(),
            Counts {
                frames: 4,
                detections: 3,
                predicted: 1,
                commands: 4,
                ..Counts::default()
            }
        );
        let s = c.latencies().summary().unwrap();
        assert_eq!(s.count, 2);
        assert_eq!(
            (s.median_us, s.p99_us, s.max_us),
            (12_000.0, 23_000.0, 23_000.0)
        );
    }

    #[test]
    fn the_latency_window_is_bounded_and_the_maximum_covers_the_whole_run() {
        let mut l = Latencies::new();
        // The whole window is in place from the start (allocated and written through).
        assert_eq!(
            (l.ring.len(), l.scratch.borrow().len(), l.filled),
            (LATENCY_WINDOW, LATENCY_WINDOW, 0)
        );
        assert!(l.summary().is_none());
        l.record(1e6); // an early stall
        for i in 0..(2 * LATENCY_WINDOW) {
            l.record((i % 100) as f64);
        }
        assert_eq!(l.filled, LATENCY_WINDOW);
        let s = l.summary().unwrap();
        assert_eq!(s.count, 2 * LATENCY_WINDOW as u64 + 1);
        assert_eq!(
            s.max_us, 1e6,
            "the stall is out of the window but not of the maximum"
        );
        // The window holds 0..100 repeated (65,536 = 655 * 100 + 36 samples).
        assert!(s.p99_us <= 99.0 && s.p999_us <= 99.0);
        assert!((s.median_us - 49.0).abs() <= 1.0, "{s:?}");
    }
}
