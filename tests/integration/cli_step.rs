//! `follower step` in a closed loop: this test is the external simulator. It renders the
//! robot's camera view with follower-sim's closed-loop world, writes each frame to the
//! bridge's stdin, reads the answer line, and drives the simulated motors with its duty.
//! The marker stays followed by the same metrics as `follower sim`; closing stdin ends with
//! a stop line; a malformed header ends with a stop line and exit 2.

use std::io::{BufRead, BufReader, Write};
use std::process::Stdio;

use follower_scene::Camera;
use follower_sim::closed_loop::ClosedLoop;
use follower_sim::metrics::{MetricsRecorder, Sample};
use follower_sim::scenario::Scenario;

use crate::cli_sim::sim_config;
use crate::follower;

/// A 6 s straight walk at 0.2 m/s after 1 s standing.
const WALK: &str = r#"
duration_s = 6.0
seed = 11
[marker]
start = [1.08, 0.0]
height_m = 0.3
start_pause_s = 1.0
legs = [{ to = [3.0, 0.0], speed_m_s = 0.2 }]
"#;

fn header(w: u32, h: u32, t_us: u64) -> Vec<u8> {
    let mut v = Vec::with_capacity(16);
    v.extend_from_slice(&w.to_le_bytes());
    v.extend_from_slice(&h.to_le_bytes());
    v.extend_from_slice(&t_us.to_le_bytes());
    v
}

#[test]
fn step_keeps_a_rendered_walking_marker_followed() {
    let config = sim_config();
    let mut child = follower()
        .arg("step")
        .arg("--config")
        .arg(&config)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();

    let scenario = Scenario::from_toml(WALK, "step_walk").unwrap();
    let params = scenario.robot_params(0.15, 0.5);
    let settle = scenario.settle_s();
    let mut world = ClosedLoop::new(scenario, params, Camera::default(), 0.096).unwrap();
    // The defaults of [control]: follow 1.0 m, minimum 0.4 m.
    let mut metrics = MetricsRecorder::new(1.0, 0.4, settle);
    let mut start_x = None;
    while !world.done() {
        let (image, truth) = world.render();
        start_x.get_or_insert(truth.robot.x);
        let mut frame = header(image.width as u32, image.height as u32, world.t_us());
        frame.extend_from_slice(&image.data);
        stdin.write_all(&frame).unwrap();
        stdin.flush().unwrap();
        let line = lines.next().expect("an answer per frame").unwrap();
        let v: serde_json::Value = serde_json::from_str(&line).unwrap();
        assert_eq!(v["t_us"].as_u64(), Some(world.t_us()), "{line}");
        let (left, right) = (v["left"].as_f64().unwrap(), v["right"].as_f64().unwrap());
        metrics.record(&Sample {
            t_s: truth.t_s,
            dt_s: world.dt_s(),
            distance_m: truth.distance_m,
            bearing_deg: truth.bearing_deg,
            in_view: truth.in_view,
            occluded: truth.occluded,
            tracked: v["found"] == true,
            detected: v["detected"] == true,
            robot_speed_m_s: truth.robot_speed_m_s,
        });
        world.advance(left, right);
    }
    drop(stdin);
    let rest: Vec<String> = lines.map(Result::unwrap).collect();
    let status = child.wait().unwrap();
    assert!(status.success());
    assert_eq!(
        rest.len(),
        1,
        "only the stop line after the last answer: {rest:?}"
    );
    let stop: serde_json::Value = serde_json::from_str(&rest[0]).unwrap();
    assert_eq!(stop["stop"], true);
    assert_eq!(
        (stop["left"].as_f64(), stop["right"].as_f64()),
        (Some(0.0), Some(0.0))
    );

    let m = metrics.finish("step_walk");
    assert!(m.lost_s == 0.0 && m.detected_frames == m.frames, "{m:?}");
    let error = m.mean_distance_error_m.expect("counted frames");
    assert!(error < 0.1 * m.follow_distance_m, "{m:?}");
    assert!(m.min_distance_m >= m.min_allowed_m, "{m:?}");
    // The robot really drove after the marker (about 1 m in 5 s of walking).
    let moved = world.robot().pose().x - start_x.unwrap();
    assert!(moved > 0.6, "moved {moved} m: {m:?}");
}

#[test]
fn a_malformed_header_ends_with_a_stop_line_and_exit_2() {
    let mut child = follower()
        .arg("step")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    // One good (blank) frame, then a header claiming a 0 x 480 frame.
    let mut input = header(64, 48, 0);
    input.extend(std::iter::repeat_n(128u8, 64 * 48));
    input.extend(header(0, 480, 33_333));
    stdin.write_all(&input).unwrap();
    drop(stdin);
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let text = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2, "{text}");
    assert_eq!(lines[0]["found"], false);
    let last = &lines[1];
    assert_eq!(last["stop"], true);
    assert_eq!(
        (last["left"].as_f64(), last["right"].as_f64()),
        (Some(0.0), Some(0.0))
    );
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(err.contains("error:") && err.contains("0x480"), "{err}");
}
