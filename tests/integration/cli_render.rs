//! `follower render`: synthetic frames plus ground truth, readable by `detect`.

use crate::{json_lines, run, stderr};

#[test]
fn render_writes_frames_and_truth_that_detect_reads() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("seq");
    let o = run([
        "render".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
        "--count".as_ref(),
        "3".as_ref(),
        "--seed".as_ref(),
        "5".as_ref(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let truth: Vec<serde_json::Value> = std::fs::read_to_string(out.join("truth.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(truth.len(), 3);
    for (i, t) in truth.iter().enumerate() {
        assert_eq!(t["frame"], format!("{i:04}.png"));
        assert_eq!(t["present"], true);
        for key in [
            "center_px",
            "distance_m",
            "bearing_deg",
            "tilt_deg",
            "marker_size_m",
        ] {
            assert!(t[key].is_number() || t[key].is_array(), "{key} in {t}");
        }
        assert_eq!(t["circles"].as_array().unwrap().len(), 4);
        assert!(out.join(format!("{i:04}.png")).is_file());
    }

    // The same seed gives the same frames.
    let again = dir.path().join("again");
    let o = run([
        "render".as_ref(),
        "--out".as_ref(),
        again.as_os_str(),
        "--count".as_ref(),
        "1".as_ref(),
        "--seed".as_ref(),
        "5".as_ref(),
    ]);
    assert!(o.status.success());
    assert_eq!(
        std::fs::read(out.join("0000.png")).unwrap(),
        std::fs::read(again.join("0000.png")).unwrap()
    );

    let o = run(["detect".as_ref(), out.as_os_str()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let frames: Vec<String> = json_lines(&o)
        .iter()
        .map(|l| l["frame"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(frames, ["0000.png", "0001.png", "0002.png"]);
}

#[test]
fn render_refuses_a_zero_count() {
    let dir = tempfile::tempdir().unwrap();
    let o = run([
        "render".as_ref(),
        "--out".as_ref(),
        dir.path().as_os_str(),
        "--count".as_ref(),
        "0".as_ref(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}
