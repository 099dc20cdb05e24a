//! `follower compare`: the four configurations scored on a truth-annotated directory made by
//! `follower render`, plus one marker-free frame. Every configuration must find the rendered
//! marker on every frame and nothing on the blank one; the classifier rows must say how many
//! candidates recognition had it judge, and the second table must judge every candidate.

use std::io::Write;

use crate::{run, stderr, stdout};

/// The cells of the Markdown table row that starts with `| name |`.
fn row<'a>(table: &'a str, name: &str) -> Vec<&'a str> {
    let line = table
        .lines()
        .find(|l| l.starts_with(&format!("| {name} |")))
        .unwrap_or_else(|| panic!("no row {name} in\n{table}"));
    line.trim_matches('|').split('|').map(str::trim).collect()
}

#[test]
fn compare_scores_the_four_configurations_on_rendered_truth() {
    let dir = tempfile::tempdir().unwrap();
    let eval = dir.path().join("eval");
    let o = run([
        "render".as_ref(),
        "--out".as_ref(),
        eval.as_os_str(),
        "--count".as_ref(),
        "4".as_ref(),
        "--seed".as_ref(),
        "3".as_ref(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // A marker-free frame: flat grey.
    image::GrayImage::from_pixel(640, 480, image::Luma([128]))
        .save(eval.join("blank.png"))
        .unwrap();
    let mut truth = std::fs::OpenOptions::new()
        .append(true)
        .open(eval.join("truth.jsonl"))
        .unwrap();
    writeln!(truth, r#"{{"frame":"blank.png","present":false}}"#).unwrap();
    drop(truth);

    let o = run([
        "compare".as_ref(),
        "--eval".as_ref(),
        eval.as_os_str(),
        "--repeat".as_ref(),
        "1".as_ref(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = stdout(&o);
    for name in ["cc", "cc + classifier", "hough", "hough + classifier"] {
        let r = row(&table, name);
        // TP, TN, FP, FN: all four markers found at their true centre, the blank frame empty.
        assert_eq!(&r[1..5], ["4", "1", "0", "0"], "{name}: {r:?}");
        assert_eq!(r[5], "100.0%", "{name}");
        let centre_err: f64 = r[6].parse().unwrap();
        assert!(centre_err < 0.5, "{name}: centre error {centre_err}");
        let judged = r[9];
        if name.ends_with("classifier") {
            let judged: f64 = judged.parse().unwrap();
            assert!(judged > 0.0, "{name}: the classifier judged nothing");
            // No candidate on a marker circle was rejected.
            assert_eq!(r[10], "0", "{name}: {r:?}");
        } else {
            assert_eq!(judged, "-", "{name}");
        }
    }
    // The classifier over every candidate of each backend: the marker's 4 x 4 circles.
    for name in ["cc", "hough"] {
        let line = table
            .lines()
            .filter(|l| l.starts_with(&format!("| {name} |")))
            .nth(1)
            .unwrap_or_else(|| panic!("no second-table row {name} in\n{table}"));
        let r: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        assert_eq!(r.len(), 5, "{line}");
        let on_circles: usize = r[1].parse().unwrap();
        assert!(
            on_circles >= 16,
            "{name}: {on_circles} candidates on the 16 circles"
        );
    }
}

#[test]
fn compare_without_truth_is_a_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    let o = run([
        "compare".as_ref(),
        "--eval".as_ref(),
        dir.path().as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("truth.jsonl"), "{}", stderr(&o));
}

#[test]
fn a_closed_pipe_ends_compare_quietly() {
    use std::io::Read;
    use std::process::Stdio;
    let dir = tempfile::tempdir().unwrap();
    let eval = dir.path().join("eval");
    let o = run([
        "render".as_ref(),
        "--out".as_ref(),
        eval.as_os_str(),
        "--count".as_ref(),
        "3".as_ref(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut child = crate::follower()
        .arg("compare")
        .arg("--eval")
        .arg(&eval)
        .args(["--repeat", "1"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 16];
    child.stdout.take().unwrap().read_exact(&mut first).unwrap();
    // The read end is dropped here, as `| head -c 16` would.
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(first.starts_with(b"| configuration"));
}

/// The bundled follow sample (rendered, with frames where the marker is hidden) is a
/// truth-annotated directory that compare scores.
#[test]
fn compare_scores_the_follow_sample() {
    let sample = crate::repo_root().join("samples/follow");
    let o = run([
        "compare".as_ref(),
        "--eval".as_ref(),
        sample.as_os_str(),
        "--repeat".as_ref(),
        "1".as_ref(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = stdout(&o);
    let truth = crate::cli_render::read_truth(&sample);
    let absent = truth.iter().filter(|t| !t.present).count();
    assert!(absent > 0, "the sample has frames without the marker");
    let r = row(&table, "cc");
    let [tp, tn, _fp, fn_]: [usize; 4] =
        std::array::from_fn(|i| r[1 + i].parse().unwrap_or_else(|e| panic!("{r:?}: {e}")));
    // By the scoring rules, each frame with the marker is a TP or a FN (a found marker off
    // its true centre counts as a FP and a FN), and each frame without it a TN or a FP.
    assert_eq!(tp + fn_, truth.len() - absent, "{r:?}");
    assert!(tn <= absent, "{r:?}");
    assert!(tp > 0 && tn > 0, "{r:?}");
}
