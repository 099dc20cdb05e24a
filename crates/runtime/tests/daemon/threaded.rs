//! The production threads and tokio loop (`Daemon::run`) in-process with the same seams.
//! Real threads make the interleaving the scheduler's, so these tests assert only what does
//! not depend on it: every frame is taken or counted as dropped, the motors start and end
//! stopped, and the run says why it ended. The fake clock never moves, so no time is
//! asserted.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use follower_motor::mock::MockDriver;
use follower_runtime::daemon::{Daemon, Seams};
use follower_runtime::FakeClock;

use crate::support::*;

fn run(
    script: Script,
    stop: bool,
) -> (
    follower_runtime::daemon::Finished,
    Vec<follower_motor::mock::MotorRecord>,
) {
    let clock = FakeClock::new();
    let mock = MockDriver::with_clock(clock.clone());
    let log = mock.log();
    let finished = Daemon::new(&settings())
        .unwrap()
        .run(Seams {
            source: Box::new(script),
            driver: Box::new(mock),
            clock: Arc::new(clock),
            stop: Arc::new(AtomicBool::new(stop)),
        })
        .unwrap();
    (finished, log.records())
}

#[test]
fn the_threaded_daemon_ends_with_its_source_and_stops_the_motors() {
    let script = Script::new().frames((0..30).map(|i| i * 100), &marker(2.0, 0.0));
    let (finished, r) = run(script, false);
    let s = &finished.summary;
    assert_eq!(s.ended_by, "end of recording", "{s:?}");
    assert_eq!(s.frames + s.dropped_frames, 30, "{s:?}");
    assert!(s.detections == s.frames && s.commands >= 1, "{s:?}");
    assert!(finished.result.is_ok() && finished.capture.is_ok());
    assert!(
        r.first().unwrap().is_stop() && r.last().unwrap().is_stop(),
        "{r:?}"
    );
}

#[test]
fn the_threaded_daemon_ends_on_the_stop_flag() {
    let script = Script::new().frames((0..30).map(|i| i * 100), &marker(2.0, 0.0));
    let (finished, r) = run(script, true);
    assert_eq!(finished.summary.ended_by, "signal");
    assert!(finished.result.is_ok());
    assert!(r.iter().all(|x| x.is_stop()), "{r:?}");
}
