//! Fault injection (docs/faults.md has the table): each fault injected into the in-process
//! daemon through its seams (the frame source, the detector's simulated cost, the motor
//! driver, the fake clock, the stop flag), with the time at which the motors stop asserted
//! in simulated time, what the statistics count, and how the daemon comes back.
//!
//! The camera runs at about 30 fps (a frame every 33 ms; the marker 2 m ahead, so the robot
//! drives), the control loop at 25 Hz (ticks every 40 ms from 0). A camera fault is no
//! frame for three frame periods (99 ms measured): the motors stop at the first tick after
//! that, at most 99 + 40 = 139 ms after the last frame, under the 150 ms required and well
//! before the marker's lost timeout (0.4 s).

use std::io;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use follower_capture::reconnect::{Backoff, Reconnecting};
use follower_capture::CaptureError;
use follower_motor::mock::{MockDriver, MockLog, MotorRecord};
use follower_motor::{DifferentialCommand, MotorDriver, MotorError};
use follower_runtime::{Error, FakeClock};
use follower_scene::GrayImage;

use crate::support::*;

/// The first control tick strictly after `t_ms`.
fn tick_after(t_ms: u64) -> u64 {
    (t_ms / PERIOD_MS + 1) * PERIOD_MS
}

/// The required bound: a camera fault stops the motors within this of the last frame.
const CAMERA_FAULT_STOP_MS: f64 = 150.0;

/// The last frame before each camera fault below (frame 30).
const LAST_MS: u64 = 30 * 33;

/// Frame 61, the first after each camera fault below.
const BACK_MS: u64 = 61 * 33;

/// The stop after `from_ms`, with everything before it (from `from_ms`) driving.
fn stop_after(rig: &Rig, from_ms: f64) -> MotorRecord {
    let r = rig.records(from_ms, 1e9);
    let stop = r.iter().position(MotorRecord::is_stop).expect("a stop");
    assert!(
        r[..stop].iter().all(driving),
        "drives until the stop: {r:?}"
    );
    r[stop]
}

/// Checks the common shape of a camera fault: driving up to the frame at [`LAST_MS`], a
/// stop at the first tick more than three frame periods later, nothing until the camera is
/// back at [`BACK_MS`], then driving again at once.
fn assert_camera_fault(rig: &Rig) {
    let stop = stop_after(rig, 100.0);
    let expected = tick_after(LAST_MS + 99) as f64;
    assert_eq!(stop.t_ms, expected, "stopped at the first tick after 99 ms");
    assert!(stop.t_ms - LAST_MS as f64 <= CAMERA_FAULT_STOP_MS);
    let quiet = rig.records(stop.t_ms + 0.5, BACK_MS as f64);
    assert!(
        quiet.is_empty(),
        "stopped until the camera is back: {quiet:?}"
    );
    let back = rig.records(BACK_MS as f64, 1e9);
    assert!(
        back.first()
            .is_some_and(|r| driving(r) && r.t_ms == BACK_MS as f64),
        "drives again with the first frame back: {back:?}"
    );
}

/// The camera stalls (no frame for a second) and comes back.
#[test]
fn a_stalled_camera_stops_the_motors_within_150_ms_and_they_resume_with_its_frames() {
    let ahead = marker(2.0, 0.0);
    let script = Script::new()
        .frames(at_30fps(0..=30), &ahead)
        .frames(at_30fps(61..=90), &ahead);
    let mut rig = Rig::new(&settings(), script);
    assert!(!rig.run_until(5000), "the run ends with the script");
    assert_camera_fault(&rig);
    let s = rig.daemon.summary();
    assert_eq!((s.camera_stalls, s.frame_errors, s.late_cycles), (1, 0, 0));
    assert_eq!(s.ended_by, "end of recording");
}

/// Truncated frames (the converter's size error), then frames of another size than the
/// run's (a camera that renegotiated its format): none is a frame, so the stretch is a
/// stall; every one is counted as a frame error.
#[test]
fn truncated_and_wrong_size_frames_stop_the_motors_as_a_stall_and_are_counted() {
    let ahead = marker(2.0, 0.0);
    let small = Arc::new(GrayImage {
        width: 320,
        height: 240,
        data: vec![128; 320 * 240],
    });
    let mut script = Script::new().frames(at_30fps(0..=30), &ahead);
    for _ in 0..20 {
        script = script.error(CaptureError::FrameSize {
            expected: 640 * 480,
            got: 640 * 100,
        });
    }
    let script = script
        .frames(at_30fps(31..=45), &small)
        .frames(at_30fps(61..=90), &ahead);
    let mut rig = Rig::new(&settings(), script);
    assert!(!rig.run_until(5000));
    assert_camera_fault(&rig);
    let s = rig.daemon.summary();
    assert_eq!((s.camera_stalls, s.frame_errors), (1, 20 + 15), "{s:?}");
    assert_eq!(
        s.frames,
        31 + 30,
        "only the whole, right-sized frames count: {s:?}"
    );
}

/// A camera delivering garbage (noise of the right size) is alive: what it shows has no
/// marker, so this is a lost marker, not a camera fault. The robot coasts (on the tracker's
/// predictions for the lost timeout, then on the control law's dead reckoning) up to
/// `control.coast_s` (1.5 s) after the last detection, not less, and then stops; nothing in
/// the garbage is taken for the marker.
#[test]
fn garbage_frames_are_a_lost_marker_coasting_up_to_the_coast_time() {
    let ahead = marker(2.0, 0.0);
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let noise = Arc::new(GrayImage {
        width: 640,
        height: 480,
        data: (0..640 * 480)
            .map(|_| {
                // xorshift64
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                (seed >> 56) as u8
            })
            .collect(),
    });
    let script = Script::new()
        .frames(at_30fps(0..=30), &ahead)
        .frames(at_30fps(31..=90), &noise);
    let s = settings();
    let mut rig = Rig::new(&s, script);
    assert!(!rig.run_until(5000));
    let stop = stop_after(&rig, 100.0);
    let coast = Duration::from_secs_f64(s.control.coast_s.max(s.tracking.lost_timeout_s));
    let coast = coast.as_millis() as u64;
    // The coast lasts up to 1.5 s after the detection at 990 ms (2490 ms), so the first
    // tick without it is the first after it.
    assert_eq!(stop.t_ms, tick_after(LAST_MS + coast - 1) as f64);
    assert!(
        stop.t_ms - LAST_MS as f64 > CAMERA_FAULT_STOP_MS,
        "no camera stop"
    );
    let summary = rig.daemon.summary();
    assert_eq!(
        summary.detections, 31,
        "nothing found in the noise: {summary:?}"
    );
    assert_eq!((summary.camera_stalls, summary.frame_errors), (0, 0));
    assert!(summary.predicted_frames > 0, "{summary:?}");
}

/// The camera vanishes mid-stream (the device is gone: reads fail, two reopens fail) and
/// the reconnecting source opens it again: the outage is a stall, and the daemon follows
/// again with the first frame after the reconnection.
#[test]
fn a_camera_that_vanishes_is_a_stall_and_the_reconnected_camera_resumes() {
    let ahead = marker(2.0, 0.0);
    let gone = || CaptureError::Device {
        path: "/dev/video0".into(),
        action: "dequeue",
        source: io::Error::from_raw_os_error(19), // ENODEV
    };
    let opens = Arc::new(Mutex::new(0u32));
    let counter = Arc::clone(&opens);
    let open = move || {
        let mut n = counter.lock().unwrap_or_else(|p| p.into_inner());
        *n += 1;
        match *n {
            1 => Ok(Script::new().frames(at_30fps(0..=30), &ahead).error(gone())),
            2 | 3 => Err(gone()),
            _ => Ok(Script::new().frames(at_30fps(61..=90), &ahead)),
        }
    };
    let backoff = Backoff {
        initial: Duration::from_millis(1),
        max: Duration::from_millis(2),
        factor: 2.0,
        max_attempts: None,
    };
    let mut rig = Rig::new(&settings(), Reconnecting::new(open, backoff));
    assert!(!rig.run_until(5000));
    assert_camera_fault(&rig);
    assert_eq!(
        *opens.lock().unwrap(),
        4,
        "opened, lost, two failed attempts, reopened"
    );
    let s = rig.daemon.summary();
    assert_eq!(s.camera_stalls, 1);
    assert_eq!(s.ended_by, "end of recording");
}

/// A camera that vanishes for good (the reconnecting source gives up): the capture ends
/// with the error and the run ends at that instant with the motors stopped.
#[test]
fn a_camera_that_never_comes_back_ends_the_run_stopped_at_once() {
    let ahead = marker(2.0, 0.0);
    let opens = Arc::new(Mutex::new(0u32));
    let counter = Arc::clone(&opens);
    let open = move || {
        let mut n = counter.lock().unwrap_or_else(|p| p.into_inner());
        *n += 1;
        if *n == 1 {
            Ok(Script::new()
                .frames(at_30fps(0..=30), &ahead)
                .error(CaptureError::Timeout {
                    path: "/dev/video0".into(),
                    after: ms(2000),
                }))
        } else {
            Err(CaptureError::Timeout {
                path: "/dev/video0".into(),
                after: ms(2000),
            })
        }
    };
    let backoff = Backoff {
        initial: Duration::from_millis(1),
        max: Duration::from_millis(1),
        factor: 1.0,
        max_attempts: Some(2),
    };
    let mut rig = Rig::new(&settings(), Reconnecting::new(open, backoff));
    assert!(!rig.run_until(5000));
    let r = rig.log.records();
    let last = r.last().expect("records");
    assert!(last.is_stop() && last.t_ms == LAST_MS as f64, "{r:?}");
    let finished = rig.daemon.finish();
    assert_eq!(finished.summary.ended_by, "camera error");
    assert!(matches!(finished.capture, Err(CaptureError::GaveUp { .. })));
}

/// The detector takes 100 ms a frame at 30 fps: two frames in three are overwritten
/// (counted as dropped), the camera is not stalled (the measured frame period is the
/// detector's, 100 ms, so the stall timeout is 300 ms), and the robot keeps following with a
/// 100 ms latency.
#[test]
fn a_detector_slower_than_the_frame_rate_drops_frames_but_keeps_following() {
    let ahead = marker(2.0, 0.0);
    let script = Script::new().frames(at_30fps(0..=90), &ahead);
    let mut rig =
        Rig::new(&settings(), script).with_perception_time(|_| Duration::from_millis(100));
    assert!(!rig.run_until(5000));
    let r = rig.records(1.0, 2900.0);
    assert!(
        !r.is_empty() && r.iter().all(driving),
        "never stopped: {r:?}"
    );
    let s = rig.daemon.summary();
    assert_eq!(s.camera_stalls, 0, "{s:?}");
    // Taken at 0, 100, 200, ... (the newest frame arrived by then): one frame in three.
    assert_eq!(s.frames + s.dropped_frames, 91, "{s:?}");
    assert!(s.dropped_frames >= 55, "{s:?}");
    assert_eq!(s.latency_median_us, Some(100_000.0), "{s:?}");
}

/// A driver whose writes fail from some point: the run ends with the motor error after one
/// more stop (attempted), at the instant of the failure.
#[test]
fn a_motor_write_that_fails_ends_the_run_at_that_instant() {
    let ahead = marker(2.0, 0.0);
    let clock = FakeClock::new();
    // The initial stop and 10 commands succeed; the 12th write fails.
    let mock = MockDriver::with_clock(clock.clone()).fail_after(11);
    let mut rig = Rig::with_driver(
        &settings(),
        Script::new().frames(at_30fps(0..=90), &ahead),
        clock,
        mock,
    );
    assert!(!rig.run_until(5000));
    let r = rig.log.records();
    // Eleven writes, the twelfth fails (not applied) at the frame of 198 ms, and the stop
    // that follows it at that instant.
    assert_eq!(r.len(), 12, "{r:?}");
    assert!(r[1..11].iter().all(driving), "{r:?}");
    assert!(r[11].is_stop() && r[11].t_ms == (6 * 33) as f64, "{r:?}");
    let finished = rig.daemon.finish();
    assert_eq!(finished.summary.ended_by, "motor error");
    assert!(matches!(finished.result, Err(Error::Motor(_))));
}

/// A driver in front of the mock whose `nth` write blocks for `block` of the fake clock's
/// time (the GPIO or PWM write hung that long).
struct Blocking {
    inner: MockDriver,
    clock: FakeClock,
    writes: u32,
    nth: u32,
    block: Duration,
}

impl MotorDriver for Blocking {
    fn apply(&mut self, cmd: DifferentialCommand) -> Result<(), MotorError> {
        self.writes += 1;
        if self.writes == self.nth {
            self.clock.advance(self.block);
        }
        self.inner.apply(cmd)
    }
}

impl Logged for Blocking {
    fn mock_log(&self) -> MockLog {
        self.inner.log()
    }
}

/// A motor write that blocks for 300 ms: everything waits (in production the guard's
/// thread waits; the control loop and the detector go on), the write lands late, and the
/// first cycle after it writes the command of the moment; the late cycle is counted once.
#[test]
fn a_motor_write_that_blocks_delays_that_write_only() {
    let ahead = marker(2.0, 0.0);
    let clock = FakeClock::new();
    let driver = Blocking {
        inner: MockDriver::with_clock(clock.clone()),
        clock: clock.clone(),
        writes: 0,
        nth: 5,
        block: Duration::from_millis(300),
    };
    let mut rig = Rig::with_driver(
        &settings(),
        Script::new().frames(at_30fps(0..=90), &ahead),
        clock,
        driver,
    );
    assert!(!rig.run_until(5000));
    let r = rig.log.records();
    // The fifth write (the fourth command) lands 300 ms late; the writes go on after it.
    let late = &r[4];
    let next = &r[5];
    assert!(driving(late) && driving(next), "{r:?}");
    assert!(next.t_ms - late.t_ms <= PERIOD_MS as f64, "{r:?}");
    assert!(r.last().is_some_and(MotorRecord::is_stop));
    let s = rig.daemon.summary();
    assert_eq!(s.late_cycles, 1, "{s:?}");
    assert_eq!(s.camera_stalls, 0, "the frames were there: {s:?}");
}

/// The clock jumps forward 2 s with nothing running meanwhile (the machine suspended, the
/// process frozen; the camera's frames resume after it): the first cycle after the jump
/// sees no frame for 2 s and stops the motors at that instant; the late cycle and the stall
/// are counted; the next frame drives again. (The clock seam is monotonic by contract: the
/// system clock is CLOCK_MONOTONIC, and the fake clock refuses to go back.)
#[test]
fn a_clock_that_jumps_forward_stops_the_motors_at_the_jump_and_resumes() {
    let ahead = marker(2.0, 0.0);
    let script = Script::new()
        .frames(at_30fps(0..=30), &ahead)
        .frames(at_30fps(92..=120), &ahead);
    let mut rig = Rig::new(&settings(), script);
    assert!(rig.run_until(1000));
    // The jump: from 1000 ms straight to 3000 ms, no event in between.
    rig.clock.set(ms(3000));
    assert!(rig.daemon.step());
    let r = rig.records(1000.5, 3000.5);
    assert!(
        r.len() == 1 && r[0].is_stop() && r[0].t_ms == 3000.0,
        "stopped at the jump: {r:?}"
    );
    assert!(!rig.run_until(6000));
    let back = rig.records(3000.5, 1e9);
    assert!(
        back.first()
            .is_some_and(|x| driving(x) && x.t_ms == (92 * 33) as f64),
        "{back:?}"
    );
    let s = rig.daemon.summary();
    assert_eq!((s.late_cycles, s.camera_stalls), (1, 1), "{s:?}");
    // The clock never goes back.
    let now = follower_runtime::clock::Clock::now(&rig.clock);
    rig.clock.set(ms(10));
    assert_eq!(follower_runtime::clock::Clock::now(&rig.clock), now);
}

/// The stop flag (SIGINT, SIGTERM and SIGHUP set it in `follower run`) set between two
/// cycles: the motors stop at the next cycle, the run ends by `signal`.
#[test]
fn the_stop_flag_stops_the_motors_at_the_next_cycle() {
    let ahead = marker(2.0, 0.0);
    let mut rig = Rig::new(&settings(), Script::new().frames(at_30fps(0..=90), &ahead));
    assert!(rig.run_until(1010));
    rig.stop.store(true, Ordering::Relaxed);
    assert!(!rig.run_until(5000));
    let r = rig.records(1010.0, 1e9);
    // The next cycle: the detection of the frame at 1023 ms.
    assert!(
        r.len() == 1 && r[0].is_stop() && r[0].t_ms == 1023.0,
        "{r:?}"
    );
    assert_eq!(rig.daemon.summary().ended_by, "signal");
}
