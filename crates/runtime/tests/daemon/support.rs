//! What the daemon tests share: a scripted frame source, rendered frames, and a daemon
//! wired to the mock motors and a fake clock.

use std::collections::VecDeque;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

use follower_capture::{CaptureError, Frame, FrameSource};
use follower_motor::mock::{MockDriver, MockLog, MotorRecord};
use follower_runtime::daemon::stepped::Stepper;
use follower_runtime::daemon::{Daemon, Seams};
use follower_runtime::{FakeClock, Settings};
use follower_scene::{GrayImage, MarkerPose, Scene};

/// Milliseconds as a duration.
pub fn ms(v: u64) -> Duration {
    Duration::from_millis(v)
}

/// The default settings at 25 Hz, so that control ticks fall on whole milliseconds (every
/// 40 ms from the start).
pub fn settings() -> Settings {
    let mut s = Settings::from_config(None).expect("default settings");
    s.control_rate_hz = 25.0;
    // No ramp: these tests time the safety stops and the law's commands to the tick, which
    // the default ramp (several ticks from stop to full) would spread out.
    s.motors.slew_per_s = Some(f64::INFINITY);
    s
}

/// The control period of [`settings`].
pub const PERIOD_MS: u64 = 40;

/// What the default camera sees of the 96 mm marker at `distance_m`, `bearing_deg`.
pub fn marker(distance_m: f64, bearing_deg: f64) -> Arc<GrayImage> {
    let scene = Scene::default().with_marker(MarkerPose::at(distance_m, bearing_deg, 0.0), 0.096);
    Arc::new(scene.render().image)
}

/// What the default camera sees with no marker in view.
pub fn empty() -> Arc<GrayImage> {
    Arc::new(Scene::default().render().image)
}

/// A frame source that plays a script: frames (an image arriving at a time since the start)
/// and errors, in order, then the end of the stream.
#[derive(Default)]
pub struct Script {
    items: VecDeque<Result<(Duration, Arc<GrayImage>), CaptureError>>,
    seq: u64,
}

impl Script {
    /// An empty script.
    pub fn new() -> Self {
        Self::default()
    }

    /// `image` arriving at each of `times_ms`.
    pub fn frames(
        mut self,
        times_ms: impl IntoIterator<Item = u64>,
        image: &Arc<GrayImage>,
    ) -> Self {
        for t in times_ms {
            self.items.push_back(Ok((ms(t), Arc::clone(image))));
        }
        self
    }

    /// `error`, next.
    pub fn error(mut self, error: CaptureError) -> Self {
        self.items.push_back(Err(error));
        self
    }
}

impl FrameSource for Script {
    fn read_into(&mut self, frame: &mut Frame) -> Result<(), CaptureError> {
        match self.items.pop_front() {
            Some(Ok((t, image))) => {
                frame.reshape(image.width, image.height);
                frame.data.copy_from_slice(&image.data);
                frame.seq = self.seq;
                frame.timestamp = t;
                self.seq += 1;
                Ok(())
            }
            Some(Err(e)) => Err(e),
            None => Err(CaptureError::EndOfStream { frames: self.seq }),
        }
    }
}

/// A bad frame, as a camera delivers one now and then.
pub fn bad_frame() -> CaptureError {
    CaptureError::FrameSize {
        expected: 640 * 480,
        got: 1000,
    }
}

/// The daemon of `settings` on `source`, the mock motors and a fake clock at zero.
pub struct Rig {
    /// The daemon's time.
    pub clock: FakeClock,
    /// What the motors were told, stamped in simulated time.
    pub log: MockLog,
    /// The daemon.
    pub daemon: Stepper,
    /// The daemon's stop flag (the signal handlers' in production).
    pub stop: Arc<AtomicBool>,
}

impl Rig {
    /// Wires it up.
    pub fn new(settings: &Settings, source: impl FrameSource + Send + 'static) -> Self {
        let clock = FakeClock::new();
        let mock = MockDriver::with_clock(clock.clone());
        Self::with_driver(settings, source, clock, mock)
    }

    /// Wires it up with `driver` in front of the recording mock `mock`, on `clock`.
    pub fn with_driver(
        settings: &Settings,
        source: impl FrameSource + Send + 'static,
        clock: FakeClock,
        mock: impl follower_motor::MotorDriver + Send + 'static + Logged,
    ) -> Self {
        let log = mock.mock_log();
        let stop = Arc::new(AtomicBool::new(false));
        let daemon = Daemon::new(settings)
            .expect("valid settings")
            .stepper(Seams {
                source: Box::new(source),
                driver: Box::new(mock),
                clock: Arc::new(clock.clone()),
                stop: Arc::clone(&stop),
            });
        Self {
            clock,
            log,
            daemon,
            stop,
        }
    }

    /// The same rig with the detector busy `f(frame)` per frame (simulated time).
    pub fn with_perception_time(self, f: impl FnMut(&Frame) -> Duration + Send + 'static) -> Self {
        let Rig {
            clock,
            log,
            daemon,
            stop,
        } = self;
        Rig {
            clock,
            log,
            daemon: daemon.with_perception_time(f),
            stop,
        }
    }

    /// Runs the daemon in simulated time up to `end_ms`; true while it still runs.
    pub fn run_until(&mut self, end_ms: u64) -> bool {
        self.daemon.run_until(&self.clock, ms(end_ms))
    }

    /// The motor records from `from_ms` (inclusive) to `to_ms` (exclusive).
    pub fn records(&self, from_ms: f64, to_ms: f64) -> Vec<MotorRecord> {
        self.log
            .records()
            .into_iter()
            .filter(|r| r.t_ms >= from_ms && r.t_ms < to_ms)
            .collect()
    }
}

/// A driver whose writes end up in a [`MockLog`].
pub trait Logged {
    /// The log.
    fn mock_log(&self) -> MockLog;
}

impl Logged for MockDriver {
    fn mock_log(&self) -> MockLog {
        self.log()
    }
}

/// The duty of each wheel when turning in place at `rad_s` with the default `[motors]`
/// (0.15 m between the wheels, 0.5 m/s at full duty): each wheel moves at `rad_s` times half
/// the wheel base.
pub fn turn_duty(rad_s: f64) -> f64 {
    rad_s * 0.15 / 2.0 / 0.5
}

/// True when `r` turns right in place at `duty` (left wheel forward, right back).
pub fn turning_right(r: &MotorRecord, duty: f64) -> bool {
    (r.left - duty).abs() < 1e-9 && (r.right + duty).abs() < 1e-9
}

/// True when `r` drives forward, about straight.
pub fn driving(r: &MotorRecord) -> bool {
    r.left > 0.3 && r.right > 0.3
}

/// A frame every 33 ms: the times of frames `k` (about 30 fps).
pub fn at_30fps(k: std::ops::RangeInclusive<u64>) -> impl Iterator<Item = u64> {
    k.map(|k| k * 33)
}
