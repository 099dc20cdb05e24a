//! `follower calibrate`: intrinsics recovered from rendered views of the marker (a camera of
//! fx = 700, not the default 604, so the test cannot pass by falling back on a default), and
//! the thesis fit end to end from a generated CSV.

use std::fs;
use std::path::Path;

use follower_scene::{Background, Camera, Effects, MarkerPose, PlacedTarget, Scene, Target};

use crate::{run, stderr, stdout};

const MARKER_M: f64 = 0.096;

/// Renders `pose` with `camera` (typical sensor noise, clutter) into `path`.
fn render(camera: Camera, pose: MarkerPose, seed: u64, path: &Path) {
    let img = Scene::new(camera)
        .with_background(Background::Clutter { density: 1.0 })
        .with_target(PlacedTarget::new(
            Target::marker().with_margin(1.0),
            pose,
            MARKER_M / 8.0,
        ))
        .with_effects(Effects::typical())
        .with_seed(seed)
        .render()
        .image;
    image::GrayImage::from_raw(img.width as u32, img.height as u32, img.data)
        .expect("a full buffer")
        .save(path)
        .expect("write a frame");
}

/// Ten poses: 0.4-1.2 m, tilted 20-45 degrees in different directions, rolled, spread over
/// the image.
fn tilted_poses() -> Vec<MarkerPose> {
    // (distance, bearing, elevation, yaw, pitch, roll)
    [
        (0.45, -8.0, 4.0, 35.0, 0.0, 10.0),
        (0.55, 6.0, -3.0, -30.0, 10.0, -20.0),
        (0.5, 0.0, 6.0, 5.0, 40.0, 30.0),
        (0.6, -5.0, -6.0, 0.0, -35.0, 0.0),
        (0.7, 10.0, 5.0, 25.0, 25.0, 45.0),
        (0.8, -12.0, 2.0, -28.0, -22.0, -30.0),
        (0.9, 8.0, -8.0, 30.0, -25.0, 15.0),
        (1.0, -6.0, 7.0, -25.0, 28.0, 60.0),
        (1.1, 14.0, 0.0, 40.0, 8.0, -45.0),
        (1.2, -14.0, -5.0, -15.0, -38.0, 20.0),
    ]
    .iter()
    .map(|&(d, b, e, y, p, r)| MarkerPose::at(d, b, e).yaw(y).pitch(p).roll(r))
    .collect()
}

fn parse_toml(text: &str) -> toml::Table {
    toml::from_str(text).unwrap_or_else(|e| panic!("stdout is not TOML ({e}):\n{text}"))
}

#[test]
fn intrinsics_recover_the_renderers_fx_within_1_percent_from_10_frames() {
    let dir = tempfile::tempdir().unwrap();
    let camera = Camera::new(640, 480, 700.0);
    for (i, pose) in tilted_poses().into_iter().enumerate() {
        let tilt = pose.tilt_deg();
        assert!((20.0..=45.0).contains(&tilt), "pose {i} tilt {tilt}");
        render(
            camera,
            pose,
            i as u64 + 1,
            &dir.path().join(format!("{i:02}.png")),
        );
    }
    let fragment = dir.path().join("camera.toml");
    let plot = dir.path().join("intrinsics.png");
    let o = run([
        "calibrate".as_ref(),
        "intrinsics".as_ref(),
        "--out-config".as_ref(),
        fragment.as_os_str(),
        "--plot".as_ref(),
        plot.as_os_str(),
        dir.path().as_os_str(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("10 of 10 frames used"), "{text}");
    let cam = parse_toml(&text)["camera"].as_table().unwrap().clone();
    let fx = cam["fx"].as_float().unwrap();
    let fy = cam["fy"].as_float().unwrap();
    assert!((fx - 700.0).abs() / 700.0 < 0.01, "fx {fx}\n{text}");
    assert!((fy - 700.0).abs() / 700.0 < 0.01, "fy {fy}\n{text}");
    assert_eq!(cam["width"].as_integer(), Some(640));
    assert_eq!(cam["cx"].as_float(), Some(320.0));
    // No distortion was rendered: the fitted k1 stays small.
    assert!(cam["k1"].as_float().unwrap().abs() < 0.05, "{text}");
    assert_eq!(fs::read_to_string(&fragment).unwrap(), text);
    let png = image::open(&plot).unwrap();
    assert_eq!((png.width(), png.height()), (1200, 560));
}

#[test]
fn intrinsics_refuse_face_on_and_too_few_views() {
    let dir = tempfile::tempdir().unwrap();
    let camera = Camera::new(640, 480, 700.0);
    for i in 0..5u32 {
        let pose = MarkerPose::at(0.5 + 0.1 * f64::from(i), 4.0 * f64::from(i) - 8.0, 2.0)
            .roll(30.0 * f64::from(i));
        render(
            camera,
            pose,
            u64::from(i) + 1,
            &dir.path().join(format!("{i}.png")),
        );
    }
    let o = run([
        "calibrate".as_ref(),
        "intrinsics".as_ref(),
        dir.path().as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    let e = stderr(&o);
    assert!(
        e.contains("tilted 20-45 degrees in different directions"),
        "{e}"
    );

    let few = tempfile::tempdir().unwrap();
    for (i, pose) in tilted_poses().into_iter().take(2).enumerate() {
        render(camera, pose, 1, &few.path().join(format!("{i}.png")));
    }
    let o = run([
        "calibrate".as_ref(),
        "intrinsics".as_ref(),
        few.path().as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("at least 3 needed"), "{}", stderr(&o));
}

#[test]
fn thesis_fit_from_a_generated_csv() {
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    fs::create_dir(&frames).unwrap();
    let camera = Camera::default();
    let mut csv = String::from("frame,distance_m,bearing_deg\n");
    let mut i = 0;
    for d in [0.45, 0.55, 0.67] {
        for b in [-15.0, -7.0, 0.0, 7.0, 15.0] {
            let name = format!("f{i:02}.png");
            render(
                camera,
                MarkerPose::at(d, b, 0.0),
                i + 1,
                &frames.join(&name),
            );
            csv.push_str(&format!("{name},{d},{b}\n"));
            i += 1;
        }
    }
    // A frame without the marker is listed and skipped.
    crate::write_blank_png(&frames.join("empty.png"), 640, 480);
    csv.push_str("empty.png,0.5,0\n");
    let csv_path = dir.path().join("measured.csv");
    fs::write(&csv_path, &csv).unwrap();
    let plot = dir.path().join("thesis.png");
    let o = run([
        "calibrate".as_ref(),
        "thesis".as_ref(),
        "--csv".as_ref(),
        csv_path.as_os_str(),
        "--frames".as_ref(),
        frames.as_os_str(),
        "--plot".as_ref(),
        plot.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("15 of 16 frames used"), "{text}");
    assert!(
        text.contains("# skipped empty.png: marker not found"),
        "{text}"
    );
    let pose = parse_toml(&text)["pose"].as_table().unwrap().clone();
    assert_eq!(pose["model"].as_str(), Some("thesis"));
    // k = D * d of the TL circle (36 mm) at f = 604 is 604 * 0.036 = 21.74 px m on the axis;
    // off the axis a facing marker images larger (by up to 1 / cos(15 deg), 3.5 %), which
    // the thesis' model averages into k.
    let k = pose["k_px_m"].as_float().unwrap();
    let on_axis = 604.0 * 0.036;
    assert!(k > on_axis && k < on_axis * 1.035, "{k}\n{text}");
    let table = pose["bearing_table"].as_array().unwrap();
    assert_eq!(table.len(), 5, "{text}");
    let fx_line = text
        .lines()
        .find(|l| l.starts_with("# bearing atan(dx / fx): fx = "))
        .unwrap();
    let fx: f64 = fx_line["# bearing atan(dx / fx): fx = ".len()..]
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((fx - 604.0).abs() < 6.0, "{fx_line}");
    assert!(image::open(&plot).is_ok());

    // A bad row is a usage error naming its line and column.
    fs::write(
        &csv_path,
        "frame,distance_m,bearing_deg\nf00.png,0.5,0\nf01.png,far,3\n",
    )
    .unwrap();
    let o = run([
        "calibrate".as_ref(),
        "thesis".as_ref(),
        "--csv".as_ref(),
        csv_path.as_os_str(),
        "--frames".as_ref(),
        frames.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("line 3, column 2 (distance_m): `far` is not a number"),
        "{}",
        stderr(&o)
    );
}

/// Runs `calibrate drive --dry-run` on a simulated robot; returns the stdout and the JSON.
fn drive_dry_run(robot: &[&str]) -> (String, serde_json::Value) {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("drive.json");
    let plot = dir.path().join("drive.svg");
    let mut args: Vec<&std::ffi::OsStr> = vec![
        "calibrate".as_ref(),
        "drive".as_ref(),
        "--dry-run".as_ref(),
        "--json".as_ref(),
        json.as_os_str(),
        "--plot".as_ref(),
        plot.as_os_str(),
    ];
    args.extend(robot.iter().map(std::ffi::OsStr::new));
    let o = run(args);
    assert!(o.status.success(), "{}", stderr(&o));
    let svg = fs::read_to_string(&plot).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    let report: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(&json).unwrap()).unwrap();
    (stdout(&o), report)
}

/// The fitted robot against the simulated one: top speed per side within 5 %, deadband
/// within 0.01 duty (or 5 %), lag within 5 % (or 10 ms), wheel base within 5 %; the fragment
/// is TOML with the four [motors] keys and agrees with the JSON.
fn check_recovered(text: &str, report: &serde_json::Value) {
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    let sim = &report["simulated"];
    let model = &report["model"];
    for side in 0..2 {
        let fitted = f(&report["top_speed_m_s"][side]);
        let truth = f(&sim["top_speed_m_s"][side]);
        assert!(
            (fitted / truth - 1.0).abs() <= 0.05,
            "top speed {side}: {fitted} vs {truth}\n{text}"
        );
        let deadband = f(&model["deadband"][side]);
        let truth = f(&sim["deadband"]);
        assert!(
            (deadband - truth).abs() <= 0.01_f64.max(0.05 * truth),
            "deadband {side}: {deadband} vs {truth}\n{text}"
        );
    }
    let (lag, truth) = (f(&model["lag_s"]), f(&sim["lag_s"]));
    assert!(
        (lag - truth).abs() <= 0.01_f64.max(0.05 * truth),
        "lag {lag} vs {truth}\n{text}"
    );
    let (base, truth) = (f(&model["wheel_base_m"]), f(&sim["wheel_base_m"]));
    assert!(
        (base / truth - 1.0).abs() <= 0.05,
        "wheel base {base} vs {truth}\n{text}"
    );
    let motors = parse_toml(text)["motors"].as_table().unwrap().clone();
    let keys: Vec<&str> = motors.keys().map(String::as_str).collect();
    assert_eq!(
        keys,
        ["lag_s", "max_wheel_speed_m_s", "min_duty", "wheel_base_m"],
        "{text}"
    );
    let slower = f(&report["top_speed_m_s"][0]).min(f(&report["top_speed_m_s"][1]));
    let fragment = motors["max_wheel_speed_m_s"].as_float().unwrap();
    assert!((fragment - slower).abs() < 1e-3, "{text}");
}

#[test]
fn drive_dry_run_recovers_the_issues_robot() {
    // Issue 16's robot: 0.16 m wheel base, 0.6 m/s, 80 ms lag, 0.05 deadband, 2 % gain error
    // per wheel, wheel noise, one frame of latency.
    let (text, report) = drive_dry_run(&[
        "--robot-wheel-base",
        "0.16",
        "--robot-max-speed",
        "0.6",
        "--robot-lag",
        "0.08",
        "--robot-deadband",
        "0.05",
        "--robot-gain",
        "0.98,1.02",
        "--robot-noise",
        "0.02",
    ]);
    check_recovered(&text, &report);
    assert!(text.contains("# simulated robot:"), "{text}");
}

#[test]
fn drive_dry_run_recovers_a_slow_laggy_robot_with_a_wide_deadband_and_unequal_wheels() {
    let dir = tempfile::tempdir().unwrap();
    let robot = dir.path().join("robot.toml");
    fs::write(
        &robot,
        "[robot]\nwheel_base_m = 0.22\nmax_wheel_speed_m_s = 0.35\ntime_constant_s = 0.18\n\
         deadband_duty = 0.13\nwheel_gain = [1.08, 0.93]\nlatency_frames = 2\n\
         camera_forward_m = 0.05\n",
    )
    .unwrap();
    let (text, report) = drive_dry_run(&["--robot", robot.to_str().unwrap(), "--seed", "3"]);
    check_recovered(&text, &report);
}

#[test]
fn drive_refuses_bad_flags_before_driving() {
    for args in [
        vec!["calibrate", "drive", "--dry-run", "--robot-gain", "1.0"],
        vec!["calibrate", "drive", "--dry-run", "--max-travel", "5"],
        vec!["calibrate", "drive", "--robot-lag", "0.1"],
    ] {
        let o = run(args.clone());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    }
}
