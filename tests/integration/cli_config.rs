//! `follower check-config` and `--config`: every problem reported as `error: <key>: ...`,
//! exit 2.

use std::fs;

use crate::{marker_image, repo_root, run, stderr, stdout};

fn check(text: &str) -> std::process::Output {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("c.toml");
    fs::write(&p, text).unwrap();
    run(["check-config".as_ref(), p.as_os_str()])
}

fn error_keys(o: &std::process::Output) -> Vec<String> {
    stderr(o)
        .lines()
        .filter_map(|l| l.strip_prefix("error: "))
        .map(|l| l.split(": ").next().unwrap().to_string())
        .collect()
}

#[test]
fn the_shipped_config_is_valid() {
    let p = repo_root().join("config/follower.toml");
    let o = run(["check-config".as_ref(), p.as_os_str()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stdout(&o).contains("ok"));
}

#[test]
fn an_empty_config_is_valid() {
    assert_eq!(check("").status.code(), Some(0));
}

#[test]
fn unknown_keys_and_sections_are_named() {
    let o = check("[camera]\nfx = 600\nfocal = 3\n[motors]\nleft_pin = 5\n");
    assert_eq!(o.status.code(), Some(2));
    let keys = error_keys(&o);
    assert!(keys.contains(&"camera.focal".to_string()), "{keys:?}");
    assert!(keys.contains(&"motors.left_pin".to_string()), "{keys:?}");
    assert!(
        stderr(&o).contains("error: camera.focal: unknown key (expected one of: width, height"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn wrong_types_and_non_tables_name_their_full_key() {
    let o = check(
        "[motors]
wheel_base_m = \"wide\"
[motors.left]
pwm_pin = -1
",
    );
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        error_keys(&o),
        ["motors.wheel_base_m", "motors.left.pwm_pin"]
    );
    let o = check(
        "motors = 3
",
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).starts_with("error: motors: must be a table"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn out_of_range_values_are_all_reported_with_their_keys() {
    let o = check(
        "[camera]\nfy = 0\n[marker]\nsize_m = -0.1\n[detector]\nmin_axis_ratio = 2.0\n\
         tile_size = 100\nthreshold = \"sometimes\"\nmin_contrast = -1\n",
    );
    assert_eq!(o.status.code(), Some(2));
    let keys = error_keys(&o);
    for want in [
        "camera.fy",
        "marker.size_m",
        "detector.min_axis_ratio",
        "detector.tile_size",
        "detector.threshold",
        "detector.min_contrast",
    ] {
        assert!(keys.contains(&want.to_string()), "{want} not in {keys:?}");
    }
    assert!(stdout(&o).is_empty());
}

#[test]
fn wrong_types_and_syntax_errors_are_exit_2() {
    let o = check("[detector]\nopening = \"yes\"\n");
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(error_keys(&o), ["detector.opening"]);
    let o = check("[detector\n");
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).starts_with("error: "), "{}", stderr(&o));
    assert!(stderr(&o).contains("at line 1, column"), "{}", stderr(&o));
    let o = run(["check-config", "/nonexistent/follower.toml"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn detect_uses_the_config_and_rejects_a_bad_one() {
    let dir = tempfile::tempdir().unwrap();
    let frame = dir.path().join("m.png");
    // Marker centre at (300, 240): 20 px left of a principal point at cx = 320.
    marker_image(640, 480, 220.0, 160.0, 20.0)
        .save(&frame)
        .unwrap();

    let bad = dir.path().join("bad.toml");
    fs::write(&bad, "[marker]\nsize = 0.1\n").unwrap();
    let o = run([
        "detect".as_ref(),
        "--config".as_ref(),
        bad.as_os_str(),
        frame.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(o.stdout.is_empty());
    assert_eq!(error_keys(&o), ["marker.size"]);

    // A bigger marker at the same image size is proportionally farther away.
    let good = dir.path().join("good.toml");
    fs::write(
        &good,
        "[camera]\ncx = 320\ncy = 240\n[marker]\nsize_m = 0.192\n",
    )
    .unwrap();
    let small = run(["detect".as_ref(), frame.as_os_str()]);
    let big = run([
        "detect".as_ref(),
        "--config".as_ref(),
        good.as_os_str(),
        frame.as_os_str(),
    ]);
    assert!(big.status.success(), "{}", stderr(&big));
    let d = |o: &std::process::Output| -> f64 {
        let v: serde_json::Value = serde_json::from_str(stdout(o).lines().next().unwrap()).unwrap();
        assert_eq!(v["found"], true, "{v}");
        v["distance_m"].as_f64().unwrap()
    };
    let (ds, db) = (d(&small), d(&big));
    assert!((db / ds - 2.0).abs() < 0.01, "{ds} {db}");
    // A flag overrides the file.
    let flag = run([
        "detect".as_ref(),
        "--config".as_ref(),
        good.as_os_str(),
        "--marker-size".as_ref(),
        "0.096".as_ref(),
        frame.as_os_str(),
    ]);
    assert!((d(&flag) - ds).abs() < 1e-3);
}
