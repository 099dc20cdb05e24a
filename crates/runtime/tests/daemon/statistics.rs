//! The summary counts what was fed in: frames, detections, commands (one per control tick
//! and one right after each detection) and the frame-to-command latencies (here the
//! simulated perception time of each detected frame).

use std::sync::atomic::Ordering;

use follower_core::stats::{quantile_sorted, summarize};

use crate::support::*;

#[test]
fn the_summary_matches_the_frames_detections_commands_and_latencies_fed_in() {
    let s = settings();
    let seen = marker(2.0, 0.0);
    let empty = empty();
    // Frames every 100 ms for 2 s; every fourth without the marker.
    let mut script = Script::new();
    for i in 0..20u64 {
        let image = if i % 4 == 0 { &empty } else { &seen };
        script = script.frames([i * 100], image);
    }
    let cost_ms = |seq: u64| seq % 5 + 1;
    let mut rig = Rig::new(&s, script);
    rig.daemon = {
        let Rig { daemon, .. } = rig;
        daemon.with_perception_time(move |f| ms(cost_ms(f.seq)))
    };
    assert!(!rig.run_until(10_000));
    let summary = rig.daemon.summary();
    let detected: Vec<u64> = (0..20).filter(|i| i % 4 != 0).collect();
    // The last frame (at 1.9 s, taking 5 ms) is detected; its cycle ends the run.
    let end_ms = 1900 + cost_ms(19);
    let ticks = (0..)
        .map(|k| k * PERIOD_MS)
        .take_while(|&t| t <= end_ms)
        .count() as u64;
    assert_eq!(summary.frames, 20);
    assert_eq!(summary.detections, detected.len() as u64);
    assert_eq!(summary.dropped_frames, 0);
    assert_eq!(
        summary.commands,
        ticks + detected.len() as u64,
        "{summary:?}"
    );
    assert_eq!(summary.ended_by, "end of recording");
    // Each detection's command follows at once when the detector is done: the latency is
    // its perception time.
    let mut fed: Vec<f64> = detected
        .iter()
        .map(|&i| cost_ms(i) as f64 * 1000.0)
        .collect();
    let expected = summarize(&mut fed).unwrap();
    assert_eq!(summary.latency_median_us, Some(expected.median));
    assert_eq!(summary.latency_p99_us, Some(quantile_sorted(&fed, 0.99)));
    assert_eq!(summary.latency_p999_us, Some(expected.p999));
    assert_eq!(summary.latency_max_us, Some(5000.0));
    assert_eq!(
        rig.daemon.control().latencies().count(),
        detected.len() as u64
    );
    assert!(!rig.stop.load(Ordering::Relaxed));
}

/// The stop flag (set by SIGINT/SIGTERM in production) ends the run at the next control
/// cycle with the motors stopped at once.
#[test]
fn the_stop_flag_ends_the_run_at_the_next_cycle_with_the_motors_stopped() {
    let s = settings();
    let script = Script::new().frames((0..=3000).step_by(100), &marker(2.0, 0.0));
    let mut rig = Rig::new(&s, script);
    assert!(rig.run_until(1010));
    assert!(rig.log.last().is_some_and(|r| driving(&r)));
    rig.stop.store(true, Ordering::Relaxed);
    assert!(!rig.run_until(2000));
    let last = rig.log.last().unwrap();
    assert!(
        last.is_stop() && last.t_ms == 1040.0,
        "the tick after 1.01 s: {last:?}"
    );
    let finished = rig.daemon.finish();
    assert_eq!(finished.summary.ended_by, "signal");
    assert!(finished.result.is_ok());
}
