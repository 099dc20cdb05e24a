//! A camera that delivers bad frames, and one that fails.

use follower_capture::CaptureError;

use crate::support::*;

/// Bad frames are dropped and counted; they are no frames to the daemon, so a stretch of
/// them is a stall: the motors stop three frame periods (0.3 s at these 10 fps frames)
/// after the last good frame and drive again with the next.
#[test]
fn bad_frames_are_counted_and_time_out_like_no_frames() {
    let s = settings();
    let ahead = marker(2.0, 0.0);
    let mut script = Script::new().frames((0..=1000).step_by(100), &ahead);
    for _ in 0..30 {
        script = script.error(bad_frame());
    }
    let script = script.frames((2000..=2500).step_by(100), &ahead);
    let mut rig = Rig::new(&s, script);
    assert!(!rig.run_until(5000));
    // The last good frame at 1 s: stale at the first tick after 1.3 s.
    let r = rig.records(1000.5, 2000.0);
    let stop = r.iter().position(|x| x.is_stop()).expect("a stop");
    assert!(r[..stop].iter().all(driving), "{r:?}");
    assert_eq!(r[stop].t_ms, 1320.0, "{r:?}");
    assert_eq!(
        r.len(),
        stop + 1,
        "nothing more until the next good frame: {r:?}"
    );
    let r = rig.records(2000.0, 2000.5);
    assert!(
        r.first().is_some_and(driving),
        "drives with the next good frame: {r:?}"
    );
    let finished = rig.daemon.finish();
    assert_eq!(finished.summary.dropped_frames, 30);
    assert_eq!(finished.summary.frame_errors, 30);
    assert_eq!(finished.summary.camera_stalls, 1);
    assert_eq!(finished.summary.frames, 17);
    assert!(finished.result.is_ok() && finished.capture.is_ok());
}

/// The camera fails (no frame within its timeout, not a bad frame): the capture ends with
/// that error, the run ends at the next cycle with the motors stopped, and says why.
#[test]
fn a_failing_camera_ends_the_run_with_the_motors_stopped() {
    let s = settings();
    let ahead = marker(2.0, 0.0);
    let script = Script::new()
        .frames((0..=1000).step_by(100), &ahead)
        .error(CaptureError::Timeout {
            path: "/dev/video0".into(),
            after: ms(2000),
        })
        .frames([1100], &ahead);
    let mut rig = Rig::new(&s, script);
    assert!(!rig.run_until(5000), "the run ends");
    let r = rig.log.records();
    let last = r.last().unwrap();
    // The detector's last frame is the one at 1 s; its cycle is the run's last.
    assert!(last.is_stop() && last.t_ms == 1000.0, "{r:?}");
    assert!(r[1..r.len() - 1].iter().all(driving), "{r:?}");
    let finished = rig.daemon.finish();
    assert_eq!(finished.summary.ended_by, "camera error");
    assert_eq!(finished.summary.frames, 11);
    assert!(matches!(
        finished.capture,
        Err(CaptureError::Timeout { .. })
    ));
    assert!(finished.result.is_ok());
    assert_eq!(rig.log.len(), r.len(), "already stopped: no second stop");
}

/// A driver that fails ends the run with its error, after one more stop.
#[test]
fn a_failing_driver_ends_the_run_with_a_motor_error() {
    use follower_motor::mock::MockDriver;
    use follower_runtime::daemon::{Daemon, Seams};
    use follower_runtime::FakeClock;
    use std::sync::atomic::AtomicBool;
    use std::sync::Arc;

    let s = settings();
    let clock = FakeClock::new();
    // The initial stop succeeds; the first drive command fails.
    let mock = MockDriver::with_clock(clock.clone()).fail_after(1);
    let log = mock.log();
    let mut daemon = Daemon::new(&s).unwrap().stepper(Seams {
        source: Box::new(Script::new().frames((0..=1000).step_by(100), &marker(2.0, 0.0))),
        driver: Box::new(mock),
        clock: Arc::new(clock.clone()),
        stop: Arc::new(AtomicBool::new(false)),
    });
    assert!(!daemon.run_until(&clock, ms(5000)));
    let finished = daemon.finish();
    assert_eq!(finished.summary.ended_by, "motor error");
    assert!(matches!(
        finished.result,
        Err(follower_runtime::Error::Motor(_))
    ));
    let r = log.records();
    assert!(
        r.iter().all(|x| x.is_stop()) && r.last().unwrap().t_ms == 0.0,
        "{r:?}"
    );
}
