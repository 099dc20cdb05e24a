//! `follower run --dry-run`: the daemon's real loop on the bundled recording with the
//! recording mock motors (samples/follow: the marker ahead at 1.6 m comes to 1.2 m, moves to
//! the right from 2 s, is hidden 3.5-3.8 s, comes back to 0.95 m, and leaves the view to the
//! left at about 6 s; see `follower render --path follow`).

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::{follower, repo_root, run, stderr};

#[derive(Debug, Clone, Copy)]
struct Rec {
    t_s: f64,
    left: f64,
    right: f64,
}

fn read_log(path: &std::path::Path) -> Vec<Rec> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).expect("a JSON line");
            Rec {
                t_s: v["t_ms"].as_f64().expect("t_ms") / 1e3,
                left: v["left"].as_f64().expect("left"),
                right: v["right"].as_f64().expect("right"),
            }
        })
        .collect()
}

/// The duty in force at `t_s`.
fn at(log: &[Rec], t_s: f64) -> Rec {
    *log.iter().rev().find(|r| r.t_s <= t_s).unwrap_or(&log[0])
}

#[test]
fn dry_run_follows_the_bundled_recording_and_stops_when_the_marker_is_gone() {
    let dir = tempfile::tempdir().unwrap();
    let log_path = dir.path().join("motors.jsonl");
    let started = Instant::now();
    let o = run([
        "run".as_ref(),
        "--dry-run".as_ref(),
        "--motor-log".as_ref(),
        log_path.as_os_str(),
    ]);
    let took = started.elapsed();
    assert!(o.status.success(), "{}", stderr(&o));
    // At the recording's pace: its 70 frames span 6.9 s.
    assert!(took >= Duration::from_secs(6), "{took:?}");
    let summary: serde_json::Value =
        serde_json::from_str(stderr(&o).lines().last().unwrap_or("")).expect("summary line");
    assert_eq!(summary["ended_by"], "end of recording", "{summary}");
    assert_eq!(summary["frames"], 70, "{summary}");
    let log = read_log(&log_path);
    assert!(log.len() > 10, "{log:?}");
    let first = log[0];
    assert_eq!((first.left, first.right), (0.0, 0.0), "starts stopped");
    // Too far ahead: forward on both wheels, no turn.
    let r = at(&log, 1.0);
    assert!(r.left > 0.3 && (r.left - r.right).abs() < 0.02, "{r:?}");
    // The marker moves right: turning right (left wheel faster; the ramp spreads the turn's
    // start over a few commands).
    let r = at(&log, 3.4);
    assert!(r.left > r.right + 0.1 && r.right > 0.0, "{r:?}");
    // Through the 0.3 s occlusion the robot keeps going (the tracker predicts).
    let r = at(&log, 3.7);
    assert!(r.left > 0.2, "{r:?}");
    // Back near the follow distance (0.95 m vs 1 m): much slower than at the start.
    let r = at(&log, 5.4);
    assert!(r.left.max(r.right) < 0.5 * at(&log, 1.0).left, "{r:?}");
    // Gone after about 5.9 s (last frame with the marker): stopped within the lost timeout
    // (0.4 s), the default ramp down from full duty (1/6 s) plus a control period and a
    // generous allowance for a loaded machine.
    let last = *log.last().unwrap();
    assert_eq!(
        (last.left, last.right),
        (0.0, 0.0),
        "the log ends with a stop"
    );
    let stop_t = log
        .iter()
        .rev()
        .take_while(|r| r.left == 0.0 && r.right == 0.0)
        .last()
        .unwrap()
        .t_s;
    assert!(
        stop_t > 5.9 && stop_t < 5.9 + 0.4 + 1.0 / 6.0 + 0.5,
        "stopped at {stop_t} s"
    );
}

/// Runs the looping dry run, lets it drive, sends each of `signals` (`kill -NAME`) with a
/// pause between, and waits for the exit: the time from the last signal to the exit, the
/// motor log, and stderr.
fn signalled(signals: &[&str]) -> (Duration, Vec<Rec>, String) {
    use std::io::Read;
    let dir = tempfile::tempdir().unwrap();
    let log_path = dir.path().join("motors.jsonl");
    let mut child = follower()
        .args(["run", "--dry-run", "--loop", "--motor-log"])
        .arg(&log_path)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn follower run");
    // Let it drive (the marker is 1.6 m ahead at the start): at least 1.5 s (the first
    // report's interval is checked against it), and until the log shows it moving, however
    // slowly a loaded machine starts the debug build.
    let started = Instant::now();
    loop {
        std::thread::sleep(Duration::from_millis(100));
        let moving = read_log(&log_path);
        if started.elapsed() >= Duration::from_millis(1500) && moving.iter().any(|r| r.left > 0.3) {
            break;
        }
        assert!(
            started.elapsed() < Duration::from_secs(30),
            "never moved: {moving:?}"
        );
    }
    let mut signalled = Instant::now();
    for (i, signal) in signals.iter().enumerate() {
        if i > 0 {
            std::thread::sleep(Duration::from_millis(300));
        }
        let status = Command::new("kill")
            .args([format!("-{signal}"), child.id().to_string()])
            .status()
            .expect("kill");
        assert!(status.success());
        signalled = Instant::now();
    }
    let exit = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        assert!(
            signalled.elapsed() < Duration::from_secs(5),
            "still running"
        );
        std::thread::sleep(Duration::from_millis(10));
    };
    let took = signalled.elapsed();
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        e.read_to_string(&mut err).expect("stderr");
    }
    assert!(exit.success(), "{exit:?}: {err}");
    (took, read_log(&log_path), err)
}

/// SIGTERM, SIGINT and SIGHUP each stop the motors and end the run cleanly (exit 0, the
/// motor log's last line a stop, the summary's `ended_by` "signal").
fn stops_on(signal: &str) {
    let (took, log, err) = signalled(&[signal]);
    assert!(
        took < Duration::from_secs(1),
        "exited {took:?} after SIG{signal}"
    );
    let last = log.last().unwrap();
    assert_eq!(
        (last.left, last.right),
        (0.0, 0.0),
        "last line is a stop: {log:?}"
    );
    assert!(err.contains("\"ended_by\":\"signal\""), "{err}");
}

#[test]
fn sigterm_stops_the_motors_and_ends_the_run_within_a_second() {
    stops_on("TERM");
}

#[test]
fn sigint_stops_the_motors_and_ends_the_run_within_a_second() {
    stops_on("INT");
}

#[test]
fn sighup_stops_the_motors_and_ends_the_run_within_a_second() {
    stops_on("HUP");
}

/// SIGUSR1 prints a report line (the run so far and the interval's latency) and the run
/// goes on; the next report covers only the time since the previous one.
#[test]
fn sigusr1_prints_a_report_and_the_run_goes_on() {
    let (_, log, err) = signalled(&["USR1", "USR1", "TERM"]);
    let reports: Vec<serde_json::Value> = err
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter(|v| v["kind"] == "report")
        .collect();
    assert_eq!(reports.len(), 2, "{err}");
    let (a, b) = (&reports[0], &reports[1]);
    assert!(a["frames"].as_u64() < b["frames"].as_u64(), "{err}");
    assert!(
        a["interval_s"].as_f64().unwrap() > 1.0,
        "from the start: {err}"
    );
    let second = b["interval_s"].as_f64().unwrap();
    assert!(
        second > 0.2 && second < 1.0,
        "since the first report: {err}"
    );
    assert!(a["interval_latency_p99_us"].as_f64().is_some(), "{err}");
    assert!(log.last().is_some_and(|r| r.left == 0.0 && r.right == 0.0));
}

#[test]
fn a_bad_config_is_exit_2_naming_the_key_before_any_motor_command() {
    let dir = tempfile::tempdir().unwrap();
    for (text, key) in [
        (
            "[control]\nmin_distance_m = 5.0\n",
            "control.min_distance_m",
        ),
        ("[control]\nrate_hz = 0\n", "control.rate_hz"),
        (
            "[tracking]\nlost_timeout_s = -1\n",
            "tracking.lost_timeout_s",
        ),
        ("[motors]\nmax_duty = 2.0\n", "motors.max_duty"),
        ("[motors]\nspeed = 1\n", "motors"),
        ("[camera]\nfx = -3\n", "camera.fx"),
        ("[steering]\ngain = 1\n", "steering"),
    ] {
        let config = dir.path().join("bad.toml");
        std::fs::write(&config, text).unwrap();
        let log_path = dir.path().join("motors.jsonl");
        let _ = std::fs::remove_file(&log_path);
        let o = run([
            "run".as_ref(),
            "--dry-run".as_ref(),
            "--config".as_ref(),
            config.as_os_str(),
            "--motor-log".as_ref(),
            log_path.as_os_str(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{text}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(&format!("error: {key}")),
            "{text}: {}",
            stderr(&o)
        );
        assert!(
            read_log(&log_path).is_empty(),
            "{text}: a motor command was written"
        );
    }
    // A recording that is not there.
    let o = run([
        "run".as_ref(),
        "--dry-run".as_ref(),
        "--frames".as_ref(),
        dir.path().join("nothing").as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--frames"), "{}", stderr(&o));
    // The bundled recording is where the tests expect it.
    assert!(repo_root().join("samples/follow/index.jsonl").is_file());
}
