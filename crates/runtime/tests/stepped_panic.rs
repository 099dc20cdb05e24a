//! A panic in perception in the stepped (fake-time) daemon, in a test binary of its own for
//! the same reason as `detector_panic.rs`: the motor guard's panic hook is process-wide, so
//! a deliberate panic in the `daemon` binary would halt the guards of its threaded tests if
//! the two ever ran at the same time (they do not only because of the order libtest starts
//! them in).

#[path = "daemon/support.rs"]
#[allow(dead_code)]
mod support;

use std::time::Duration;

use follower_runtime::Error;

use crate::support::*;

/// The detector panics on a frame: the run ends at that instant with the motors stopped and
/// the panic as its error (in production the process exits 1 and systemd restarts it).
#[test]
fn a_detector_panic_stops_the_motors_at_once_and_ends_the_run() {
    let ahead = marker(2.0, 0.0);
    let script = Script::new().frames(at_30fps(0..=90), &ahead);
    let mut rig = Rig::new(&settings(), script).with_perception_time(|frame| {
        assert!(frame.seq != 20, "injected detector fault");
        Duration::ZERO
    });
    assert!(!rig.run_until(5000));
    let r = rig.log.records();
    let last = r.last().expect("records");
    assert!(last.is_stop() && last.t_ms == (20 * 33) as f64, "{r:?}");
    assert!(r[1..r.len() - 1].iter().all(driving), "{r:?}");
    let finished = rig.daemon.finish();
    assert_eq!(finished.summary.ended_by, "detector");
    assert!(matches!(finished.result, Err(Error::Panicked("detector"))));
}
