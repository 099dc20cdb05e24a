//! The real rig: the camera and the motors opened as `follower run` opens them
//! (`follower_runtime::daemon::open`: the camera of `--source`, reconnecting, and the
//! `[motors]` board), the duty sent through the `MotorGuard` (its own thread, the dead-man of
//! `motors.timeout_ms`, stops on drop, panic and driver errors), and the newest frame taken
//! from the capture thread and run through the detector and the pose estimator.
//!
//! The guard's shaping is the configuration's except the ramp and the duty map: the
//! calibration measures the motors' own response to the duty it sends (`min_duty` and the
//! ramp would hide the deadband and the lag), and keeps every duty within `max_duty` itself.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context as _, Result};
use follower_capture::latest::{CaptureThread, Take};
use follower_detector::GrayView;
use follower_motor::config::DriverKind;
use follower_motor::plan::PwmLayout;
use follower_motor::shaping::{DutyRange, SlewLimiter};
use follower_motor::{DifferentialCommand, MotorGuard};
use follower_runtime::daemon::{open, RunOptions};
use follower_runtime::pipeline::Perception;
use follower_runtime::Settings;

use super::{DriveRig, Frame, Sighting};
use crate::error::CliError;

/// How long to wait for a frame before giving up (the guard's dead-man has stopped the
/// motors by then).
const FRAME_TIMEOUT: Duration = Duration::from_millis(500);

/// The robot's camera and motors.
pub struct CameraRig {
    guard: Option<MotorGuard>,
    capture: Option<CaptureThread>,
    frame: follower_capture::Frame,
    perception: Perception,
    origin: Instant,
    stop: Arc<AtomicBool>,
}

impl CameraRig {
    /// Opens the camera of `source` and the motors of `setup`'s `[motors]`.
    pub fn open(setup: &Settings, source: &str) -> Result<Self, CliError> {
        if setup.motors.driver == DriverKind::Mock {
            return Err(CliError::usage(
                "calibrate drive: [motors] driver is mock: it needs the motor board (or \
                 --dry-run for the simulated robot)",
            ));
        }
        let mut guard_config = setup.motor_setup(PwmLayout::Bcm283x)?.guard;
        guard_config.shaping.slew = SlewLimiter::new(f64::INFINITY);
        guard_config.shaping.range = DutyRange::FULL;
        let perception = Perception::new(setup)?;
        let stop = Arc::new(AtomicBool::new(false));
        for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            signal_hook::flag::register(signal, Arc::clone(&stop))
                .context("cannot install the signal handlers")?;
        }
        let options = RunOptions {
            source: source.to_string(),
            ..RunOptions::default()
        };
        let camera = open::source(&options, setup, &stop)?;
        let driver = open::driver(&options, setup)?;
        let guard = MotorGuard::spawn(driver, guard_config)
            .map_err(|e| CliError::Runtime(anyhow!(e).context("cannot start the motor guard")))?;
        Ok(Self {
            guard: Some(guard),
            capture: Some(CaptureThread::spawn(camera)),
            frame: follower_capture::Frame::default(),
            perception,
            origin: Instant::now(),
            stop,
        })
    }
}

impl DriveRig for CameraRig {
    fn now(&self) -> f64 {
        self.origin.elapsed().as_secs_f64()
    }

    fn send(&mut self, duty: [f64; 2]) -> Result<f64> {
        let guard = self
            .guard
            .as_ref()
            .ok_or_else(|| anyhow!("motors stopped"))?;
        let cmd = DifferentialCommand::new(duty[0], duty[1]).context("bad duty")?;
        guard.send(cmd).context("motor error")?;
        Ok(self.now())
    }

    fn next_frame(&mut self) -> Result<Frame> {
        let capture = self
            .capture
            .as_ref()
            .ok_or_else(|| anyhow!("camera stopped"))?;
        match capture.slot().wait_take(&mut self.frame, FRAME_TIMEOUT) {
            Take::Frame => {}
            Take::Timeout => return Err(anyhow!("no camera frame for 0.5 s")),
            Take::Closed => return Err(anyhow!("the camera ended")),
        }
        let t_s = self.now();
        let f = &self.frame;
        let view = GrayView::new(&f.data, f.width, f.height).context("bad camera frame")?;
        let look = self.perception.look(&view, None)?;
        Ok(Frame {
            t_s,
            seen: look.seen.map(|s| Sighting {
                distance_m: s.estimate.distance_m,
                bearing_deg: s.estimate.bearing_deg,
                elevation_deg: s.estimate.elevation_deg,
            }),
        })
    }

    fn stop(&mut self) -> Result<()> {
        let motors = match self.guard.take() {
            Some(g) => g.shutdown().context("motor error at the stop"),
            None => Ok(()),
        };
        if let Some(c) = self.capture.take() {
            let _ = c.stop();
        }
        motors
    }

    fn interrupted(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

impl Drop for CameraRig {
    fn drop(&mut self) {
        let _ = DriveRig::stop(self);
    }
}
