//! `follower render`: synthetic frames plus ground truth, readable by `detect`, and the
//! bundled follow sample reproduced exactly.

use std::path::Path;

use follower_scene::truth_line::TruthLine;

use crate::{json_lines, run, stderr};

/// The lines of `dir/truth.jsonl`.
pub fn read_truth(dir: &Path) -> Vec<TruthLine> {
    std::fs::read_to_string(dir.join("truth.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("bad truth line {l}: {e}")))
        .collect()
}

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
    let truth = read_truth(&out);
    assert_eq!(truth.len(), 3);
    for (i, t) in truth.iter().enumerate() {
        assert_eq!(t.frame, format!("{i:04}.png"));
        assert!(t.present);
        assert!(t.center_px.is_some(), "{t:?}");
        assert!(t.distance_m.is_some() && t.bearing_deg.is_some() && t.tilt_deg.is_some());
        assert_eq!(t.marker_size_m, Some(0.096));
        assert_eq!(t.circles.len(), 4);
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

/// `follower render --path follow` reproduces the bundled `samples/follow`: the decoded
/// pixels of every frame, truth.jsonl and index.jsonl. The sample is the dry-run recording
/// and `follower compare`'s example; regenerate it with `follower render --path follow --out
/// samples/follow` only when the renderer changes on purpose (tests/golden/README.md).
#[test]
fn render_reproduces_the_follow_sample() {
    let sample = crate::repo_root().join("samples/follow");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("follow");
    let o = run([
        "render".as_ref(),
        "--path".as_ref(),
        "follow".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for file in ["truth.jsonl", "index.jsonl"] {
        assert_eq!(
            std::fs::read_to_string(out.join(file)).unwrap(),
            std::fs::read_to_string(sample.join(file)).unwrap(),
            "{file}"
        );
    }
    let truth = read_truth(&sample);
    assert_eq!(truth.len(), 70);
    for t in &truth {
        let ours = image::open(out.join(&t.frame)).unwrap().to_luma8();
        let bundled = image::open(sample.join(&t.frame)).unwrap().to_luma8();
        assert_eq!(ours.dimensions(), bundled.dimensions(), "{}", t.frame);
        assert!(
            ours.as_raw() == bundled.as_raw(),
            "{}: pixels differ",
            t.frame
        );
    }
}
