//! `follower generalize`: the quick mode on a tiny budget prints one JSON object of the
//! documented shape (curves per axis with their bins, control, hard, cut, the negatives by kind
//! with their listing, the ten confidence bins), finds every clean large frontal marker of
//! the control bin, and writes the SVG plots.

use crate::{run, stderr, stdout};

/// The curves' axes, in the report's order (JSON `axis`, plot `generalize-AXIS.svg`).
const AXES: [&str; 7] = [
    "blur",
    "shadow",
    "gain",
    "tilt",
    "size",
    "defocus",
    "blur-small",
];

#[test]
fn quick_generalize_reports_the_documented_shape() {
    let dir = tempfile::tempdir().unwrap();
    let plots = dir.path().join("plots");
    let o = run([
        "generalize".as_ref(),
        "--quick".as_ref(),
        "--frames-per-bin".as_ref(),
        "1".as_ref(),
        "--hard".as_ref(),
        "2".as_ref(),
        "--cut".as_ref(),
        "3".as_ref(),
        "--negatives".as_ref(),
        "13".as_ref(),
        "--jobs".as_ref(),
        "2".as_ref(),
        "--misses".as_ref(),
        "--plots".as_ref(),
        plots.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let r: serde_json::Value = serde_json::from_str(out.trim()).expect("one JSON object");
    assert_eq!(r["seed"], 1_515_015);
    assert_eq!(r["backend"], "cc");
    let curves = r["curves"].as_array().unwrap();
    let axes: Vec<&str> = curves.iter().map(|c| c["axis"].as_str().unwrap()).collect();
    assert_eq!(axes, AXES);
    for c in curves {
        for b in c["bins"].as_array().unwrap() {
            assert!(b["lo"].as_f64().unwrap() < b["hi"].as_f64().unwrap());
            assert!(b["frames"].as_u64().unwrap() <= 1);
            assert!(b["detected"].as_u64() <= b["frames"].as_u64());
        }
    }
    // The control bin: clean, large, frontal markers are all found.
    let control = &r["control"];
    assert!(control["frames"].as_u64().unwrap() >= 5, "{control}");
    assert_eq!(control["detected"], control["frames"], "{control}");
    assert_eq!(control["false_alarms"], 0);
    assert_eq!(r["hard"]["frames"], 2);
    // Cut frames: every one placed (two or three circles in view); misses list their count.
    assert_eq!(r["cut"]["frames"], 3, "{}", r["cut"]);
    for m in r["misses"].as_array().unwrap() {
        if m["frame"].as_str().unwrap().starts_with("cut/") {
            let n = m["params"]["circles_in_view"].as_u64().unwrap();
            assert!((2..=3).contains(&n), "{m}");
        }
    }
    let neg = &r["negatives"];
    assert_eq!(neg["by_kind"].as_array().unwrap().len(), 13);
    assert_eq!(
        neg["false_alarms"].as_u64().unwrap() as usize,
        neg["list"].as_array().unwrap().len()
    );
    let cal = r["calibration"].as_array().unwrap();
    assert_eq!(cal.len(), 10);
    let detections: u64 = cal.iter().map(|b| b["count"].as_u64().unwrap()).sum();
    assert!(detections >= control["detected"].as_u64().unwrap());
    assert!(r["misses"].is_array());
    for name in AXES.iter().chain(&["calibration"]) {
        let svg = std::fs::read_to_string(plots.join(format!("generalize-{name}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
            "{name}"
        );
    }
    // The tables go to stderr.
    assert!(stderr(&o).contains("| confidence | detections | correct | fraction correct |"));
}
