//! `follower sim`: every shipped scenario, run closed-loop through the real detector,
//! tracker, controller and motor shaping, keeps the mean distance error under 10 % of the
//! follow distance and never comes closer than the configured minimum.
//!
//! The runs use the shipped configuration, config/follower.toml, as a user would.

use std::path::{Path, PathBuf};

use crate::{run, stderr, stdout};

/// The configuration the simulation tests run with: the shipped one.
pub fn sim_config() -> PathBuf {
    crate::repo_root().join("config/follower.toml")
}

fn sim(scenario: &str, out: Option<&Path>) -> serde_json::Value {
    sim_with(scenario, out, sim_config())
}

fn sim_with(scenario: &str, out: Option<&Path>, config: PathBuf) -> serde_json::Value {
    let mut args = vec![
        "sim".into(),
        "--scenario".into(),
        scenario.into(),
        "--config".into(),
        config.into_os_string(),
    ];
    if let Some(out) = out {
        args.push("--out".into());
        args.push(out.as_os_str().to_owned());
    }
    let o = run(args);
    assert!(o.status.success(), "{scenario}: {}", stderr(&o));
    let text = stdout(&o);
    assert_eq!(text.lines().count(), 1, "one JSON object: {text}");
    serde_json::from_str(&text).unwrap()
}

fn f(m: &serde_json::Value, key: &str) -> f64 {
    m[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is not a number in {m}"))
}

/// The criteria every shipped scenario must meet.
fn assert_followed(m: &serde_json::Value) {
    for key in follower_sim::metrics::CONTRACT_KEYS {
        assert!(m.get(key).is_some(), "{key} missing from {m}");
    }
    let follow = f(m, "follow_distance_m");
    assert!(
        f(m, "mean_distance_error_m") < 0.1 * follow,
        "mean error too large: {m}"
    );
    assert!(
        f(m, "min_distance_m") >= f(m, "min_allowed_m"),
        "came too close: {m}"
    );
    assert!(f(m, "counted_s") > 0.5 * f(m, "duration_s"), "{m}");
}

#[test]
fn straight_walk_is_followed_and_the_outputs_are_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let m = sim("straight", Some(&out));
    assert_eq!(m["scenario"], "straight");
    assert_followed(&m);
    assert_eq!(f(&m, "lost_s"), 0.0, "{m}");
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(file, m);
    let png = image::open(out.join("trajectory.png")).unwrap();
    assert_eq!((png.width(), png.height()), (1000, 800));
    let trace = std::fs::read_to_string(out.join("trace.jsonl")).unwrap();
    assert_eq!(trace.lines().count() as u64, m["frames"].as_u64().unwrap());
    let last: serde_json::Value = serde_json::from_str(trace.lines().last().unwrap()).unwrap();
    assert!(
        last["robot"][0].as_f64().unwrap() > 1.0,
        "the robot moved: {last}"
    );
}

#[test]
fn turns_are_followed() {
    let m = sim("turns", None);
    assert_followed(&m);
    assert_eq!(f(&m, "lost_s"), 0.0, "{m}");
}

#[test]
fn stop_and_go_is_followed() {
    let m = sim("stop_and_go", None);
    assert_followed(&m);
}

#[test]
fn occlusions_are_bridged_and_the_marker_is_found_again() {
    let m = sim("occlusion", None);
    assert_followed(&m);
    assert_eq!(m["reappearances"], 2, "{m}");
    assert_eq!(m["unreacquired"], 0, "{m}");
    // Generous: a few frames, not the whole run.
    assert!(f(&m, "reacquire_s") < 1.0, "{m}");
    assert!(f(&m, "lost_s") < 1.0, "{m}");
}

#[test]
fn leaving_the_view_stops_the_robot_until_the_search_finds_the_marker() {
    // The default law turns after the marker fast enough to find it again before its
    // search would start (docs/simulation.md); feedback alone and an early search exercise
    // the lost -> search path tested here.
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("feedback.toml");
    let shipped = std::fs::read_to_string(sim_config()).unwrap();
    std::fs::write(
        &config,
        shipped
            .replace("feed_forward = 1.0", "feed_forward = 0.0")
            .replace("search_after_s = 2.0", "search_after_s = 0.1"),
    )
    .unwrap();
    let out = dir.path().join("out");
    let m = sim_with("leave_view", Some(&out), config);
    assert_followed(&m);
    // The target was lost and the robot stood still (under 2 cm/s) within a second.
    let stop = m["lost_stop_s"].as_f64().expect("the target was lost");
    assert!(stop < 1.0, "{m}");
    let trace: Vec<serde_json::Value> = std::fs::read_to_string(out.join("trace.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let modes: Vec<&str> = trace.iter().map(|l| l["mode"].as_str().unwrap()).collect();
    let first_lost = modes.iter().position(|&x| x == "lost").expect("lost");
    let search = modes.iter().position(|&x| x == "search").expect("searched");
    assert!(search > first_lost);
    // While lost (before searching) the duty ramps down (the default ramp: stop to full in
    // 1/6 s, 5 frames at 30 fps) and then stays zero.
    let duty = |l: &serde_json::Value| {
        l["left"]
            .as_f64()
            .unwrap()
            .abs()
            .max(l["right"].as_f64().unwrap().abs())
    };
    let lost = &trace[first_lost..search];
    assert!(lost.windows(2).all(|w| duty(&w[1]) <= duty(&w[0])));
    for l in lost.iter().skip(6) {
        assert_eq!(duty(l), 0.0, "{l}");
    }
    // The search found it again, and the robot followed it to the end.
    assert_eq!(m["unreacquired"], 0, "{m}");
    assert_eq!(trace.last().unwrap()["found"], true);
}

#[test]
fn bad_scenarios_are_usage_errors() {
    let o = run(["sim", "--scenario", "no_such_scenario"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("straight, turns"), "{}", stderr(&o));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(
        &path,
        "duration_s = 5\nfps = -3\n[marker]\nstart = [1, 0]\n",
    )
    .unwrap();
    let o = run(["sim".as_ref(), "--scenario".as_ref(), path.as_os_str()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("fps"), "{}", stderr(&o));
    assert!(stdout(&o).is_empty());
}

/// `follower sim --scenario turns` (built-in defaults, no --config) prints exactly
/// tests/golden/sim_turns.json.
///
/// The golden file is a regression snapshot, the specification of "the closed loop behaves
/// as before": it is not derived from geometry. When the behaviour changes on purpose,
/// regenerate it deliberately (tests/golden/README.md):
/// `cargo run --release -p follower -- sim --scenario turns > tests/golden/sim_turns.json`,
/// and commit it with the change.
#[test]
fn turns_output_equals_the_golden_file() {
    let golden = std::fs::read_to_string(crate::repo_root().join("tests/golden/sim_turns.json"))
        .expect("tests/golden/sim_turns.json");
    let o = run(["sim", "--scenario", "turns"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        stdout(&o),
        golden,
        "the sim output differs from the golden snapshot (see tests/golden/README.md)"
    );
}

/// `sim --population`: three robots of seed 1 through every population scenario. The
/// issue's safety rules hold (no run inside the minimum distance; every robot that keeps up
/// finds the marker again within 0.3 s of the 1 s occlusion), the groups partition the robots, and the
/// files of `--out` say what stdout says. (The spreads' targets are measured on 50 robots,
/// docs/simulation.md; three robots only check the machinery and the rules.)
#[test]
fn a_small_population_keeps_the_safety_rules_and_writes_its_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("pop");
    let o = run([
        "sim".as_ref(),
        "--population".as_ref(),
        "3".as_ref(),
        "--seed".as_ref(),
        "1".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert_eq!(text.lines().count(), 1, "one JSON object: {text}");
    let p: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(p["robots"], 3);
    assert_eq!(p["seed"], 1);
    let min_allowed = f(&p, "min_allowed_m");
    let scenarios = p["scenarios"].as_array().unwrap();
    // One result per scenario file of scenarios/population, each under its own name.
    let shipped = std::fs::read_dir(crate::repo_root().join("scenarios/population"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "toml")
        })
        .count();
    let mut named: Vec<&str> = scenarios
        .iter()
        .map(|s| s["scenario"].as_str().unwrap())
        .collect();
    named.sort_unstable();
    named.dedup();
    assert_eq!(
        (named.len(), scenarios.len()),
        (shipped, shipped),
        "{named:?}"
    );
    assert!(named.contains(&"occlusion_1s"), "{named:?}");
    for s in scenarios {
        let count = |g: &str| s[g]["robots"].as_u64().unwrap();
        assert_eq!(count("keeps_up") + count("too_slow"), 3, "{s}");
        assert!(count("fast_enough") <= count("keeps_up"), "{s}");
    }
    // runs.jsonl: one line per robot and scenario, scenario by scenario.
    let runs = std::fs::read_to_string(out.join("runs.jsonl")).unwrap();
    let runs: Vec<serde_json::Value> = runs
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(runs.len(), 3 * scenarios.len());
    let mut reacquired = 0;
    for (i, r) in runs.iter().enumerate() {
        let s = &scenarios[i / 3];
        assert_eq!(r["robot"], i % 3, "{r}");
        assert!(
            f(r, "min_distance_m") >= min_allowed,
            "{}: came inside the minimum distance: {r}",
            s["scenario"]
        );
        // A robot slower than the walker can fall out of the detector's range during the
        // occlusion; the rule is for the robots that keep up (robot 2 of seed 1 does).
        if s["scenario"] == "occlusion_1s" && r["keeps_up"] == true {
            assert!(f(r, "reacquire_s") < 0.3, "re-acquisition: {r}");
            reacquired += 1;
        }
    }
    assert!(reacquired > 0, "no robot kept up through the occlusion");
    for (k, s) in scenarios.iter().enumerate() {
        let keeping = runs[3 * k..3 * k + 3]
            .iter()
            .filter(|r| r["keeps_up"] == true)
            .count() as u64;
        assert_eq!(keeping, s["keeps_up"]["robots"].as_u64().unwrap(), "{s}");
    }
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("population.json")).unwrap())
            .unwrap();
    assert_eq!(file, p);
    let svg = std::fs::read_to_string(out.join("run.svg")).unwrap();
    assert!(svg.contains("<svg"), "{}", &svg[..svg.len().min(200)]);
}
