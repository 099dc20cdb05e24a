//! A panic on the production detector thread (`Daemon::run`), in a test binary of its own:
//! the motor guard's panic hook is process-wide, so in the `daemon` binary it also halted
//! the guards of the threaded tests running beside it (seen: "motor error" ending one of
//! them, 1 run in 5).

#[path = "daemon/support.rs"]
#[allow(dead_code)]
mod support;

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use follower_motor::mock::MockDriver;
use follower_runtime::daemon::{Daemon, Seams};
use follower_runtime::FakeClock;

use crate::support::*;

/// A clock that panics when the detector thread asks it the time: a stand-in for a panic in
/// perception on the production threads (the detector thread reads the clock for each frame
/// it takes).
struct PanicsOnTheDetectorThread(FakeClock);

impl follower_runtime::clock::Clock for PanicsOnTheDetectorThread {
    fn now(&self) -> std::time::Duration {
        assert!(
            std::thread::current().name() != Some("detector"),
            "injected detector fault"
        );
        follower_runtime::clock::Clock::now(&self.0)
    }
}

#[test]
fn a_panic_on_the_detector_thread_ends_the_run_with_the_motors_stopped() {
    let clock = FakeClock::new();
    let mock = MockDriver::with_clock(clock.clone());
    let log = mock.log();
    let finished = Daemon::new(&settings())
        .unwrap()
        .run(Seams {
            source: Box::new(Script::new().frames((0..30).map(|i| i * 100), &marker(2.0, 0.0))),
            driver: Box::new(mock),
            clock: Arc::new(PanicsOnTheDetectorThread(clock)),
            stop: Arc::new(AtomicBool::new(false)),
        })
        .unwrap();
    assert_eq!(finished.summary.ended_by, "detector");
    // The motor guard's panic hook halts it at the panic itself (from the panicking
    // thread), so the loop's next send meets the halt; either error names the fault.
    assert!(
        matches!(
            finished.result,
            Err(follower_runtime::Error::Panicked("detector"))
                | Err(follower_runtime::Error::Motor(
                    follower_motor::MotorError::Halted { .. }
                ))
        ),
        "{:?}",
        finished.result
    );
    let r = log.records();
    assert!(r.iter().all(|x| x.is_stop()), "never drove: {r:?}");
    assert!(!r.is_empty());
}
