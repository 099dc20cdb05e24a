//! `follower bench`: frames preloaded, detector timed alone (`"mode": "full"`) or the
//! daemon's tracked path over the frames as one sequence (`--track`, `"mode": "tracked"`),
//! one JSON object.

use std::fs;

use crate::{json_lines, run, stderr, write_blank_png};

#[test]
fn bench_prints_one_object_with_the_contract_keys() {
    let dir = tempfile::tempdir().unwrap();
    for i in 0..3 {
        write_blank_png(&dir.path().join(format!("{i}.png")), 160, 120);
    }
    fs::write(dir.path().join("9.png"), b"corrupt").unwrap();
    let o = run([
        "bench".as_ref(),
        "--iterations".as_ref(),
        "2".as_ref(),
        dir.path().as_os_str(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = json_lines(&o);
    assert_eq!(lines.len(), 1, "one JSON object on stdout");
    let b = &lines[0];
    for key in [
        "frames",
        "iterations",
        "median_us",
        "p99_us",
        "fps",
        "mean_us",
        "min_us",
        "detected",
    ] {
        assert!(b.get(key).is_some(), "{key} missing from {b}");
    }
    assert_eq!(b["mode"], "full");
    assert!(b.get("windowed").is_none(), "{b}");
    assert_eq!(b["frames"], 3, "the corrupt frame is skipped");
    assert_eq!(b["iterations"], 2);
    assert_eq!(b["detected"], 0);
    let median = b["median_us"].as_f64().unwrap();
    let (min, p99) = (b["min_us"].as_f64().unwrap(), b["p99_us"].as_f64().unwrap());
    assert!(min <= median && median <= p99, "{b}");
    if median > 0.0 {
        let fps = b["fps"].as_f64().unwrap();
        assert!((fps - 1e6 / median).abs() <= 0.01 * fps + 0.01, "{b}");
    }
    // Progress and warnings go to stderr only.
    assert!(stderr(&o).contains("9.png"), "{}", stderr(&o));
}

#[test]
fn default_iterations_are_at_least_three() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("tiny.png");
    write_blank_png(&p, 16, 16);
    let o = run(["bench".as_ref(), p.as_os_str()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let b = &json_lines(&o)[0];
    assert!(b["iterations"].as_u64().unwrap() >= 3, "{b}");
    assert_eq!(b["frames"], 1);
}

#[test]
fn nothing_decodable_is_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.png");
    fs::write(&p, b"corrupt").unwrap();
    let o = run(["bench".as_ref(), p.as_os_str()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(o.stdout.is_empty());
    let o = run(["bench", "--iterations", "0", "x.png"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn bench_takes_the_hough_backend() {
    // The backend is accepted; a missing frame is still bad input.
    let o = run(["bench", "--backend", "hough", "x.png"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!stderr(&o).contains("not available"), "{}", stderr(&o));
}

#[test]
fn tracked_bench_runs_the_follow_sample_as_the_daemon_does() {
    let sample = crate::repo_root().join("samples/follow");
    let truth = crate::cli_render::read_truth(&sample);
    let o = run([
        "bench".as_ref(),
        "--track".as_ref(),
        "--iterations".as_ref(),
        "1".as_ref(),
        sample.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = json_lines(&o);
    assert_eq!(lines.len(), 1, "one JSON object on stdout");
    let b = &lines[0];
    assert_eq!(b["mode"], "tracked");
    assert_eq!(b["frames"], truth.len());
    assert_eq!(b["samples"], truth.len());
    let (searches, windowed, detected) = (
        b["window_searches"].as_u64().unwrap(),
        b["windowed"].as_u64().unwrap(),
        b["detected"].as_u64().unwrap(),
    );
    // The marker is in view for most of the sample: the tracker narrows the search to a
    // window on most frames, and finds it there on some; a window search that misses falls
    // back to the whole frame, so windowed finds are at most the window searches and the
    // detections.
    let present = truth.iter().filter(|t| t.present).count() as u64;
    assert!(searches > 0 && windowed > 0, "{b}");
    assert!(windowed <= searches && windowed <= detected, "{b}");
    assert!(detected <= present, "{b}");
    // The frame times come from the sample's index.jsonl.
    assert!(
        stderr(&o).contains("70 of 70 frame times from index.jsonl"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn tracked_bench_without_an_index_uses_the_given_frame_rate() {
    let dir = tempfile::tempdir().unwrap();
    for i in 0..2 {
        write_blank_png(&dir.path().join(format!("{i}.png")), 64, 48);
    }
    let o = run([
        "bench".as_ref(),
        "--track".as_ref(),
        "--fps".as_ref(),
        "15".as_ref(),
        "--iterations".as_ref(),
        "1".as_ref(),
        dir.path().as_os_str(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let b = &json_lines(&o)[0];
    assert_eq!(b["mode"], "tracked");
    assert_eq!(
        (b["frames"].as_u64(), b["windowed"].as_u64()),
        (Some(2), Some(0))
    );
    assert!(stderr(&o).contains("0 of 2 frame times from index.jsonl, the others at 15 fps"));
    // --fps belongs to --track, and must be a positive rate.
    let p = dir.path().join("0.png");
    let o = run([
        "bench".as_ref(),
        "--fps".as_ref(),
        "15".as_ref(),
        p.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let o = run([
        "bench".as_ref(),
        "--track".as_ref(),
        "--fps".as_ref(),
        "0".as_ref(),
        p.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(o.stdout.is_empty());
}
