//! Pose accuracy on rendered scenes, against the renderer's exact truth: distance 0.25-3 m,
//! tilt 0-60 degrees, bearing from the optical axis to the edge of the view, with typical
//! sensor noise. Every case is reported in one table when anything fails.
//!
//! Bounds come from geometry, not from a previous run: a centre error of `e` px on a marker
//! whose circles span `s` px moves the scale by about `e / s`, so with the detector's sub-0.2 px
//! centres on markers spanning 20 px or more, 1.5 % per case is a loose bound and the mean
//! must stay under the 1 %; the bearing is the centre's ray, so 0.2 px at f = 604 px is
//! 0.02 degrees; the tilt and the normal's direction are bounded only where the perspective
//! is strong enough to fix them (large, tilted views), and there the flip must be resolved.

use follower_detector::Role;
use follower_pose::{CameraModel, Method, PoseEstimator, PoseModel};
use follower_scene::{Camera, Effects, MarkerPose, PlacedTarget, Target};

use crate::{detect, pose_at_pixel, truth, Case, LARGE_MARKER_M, MARKER_M};

/// One rendered case and what the estimate made of it.
struct Row {
    name: String,
    distance_err_pct: f64,
    bearing_err_deg: f64,
    tilt_err_deg: f64,
    normal_err_deg: f64,
    true_tilt_deg: f64,
    span_px: f64,
    method: Method,
}

/// The largest bearing, degrees, at which the whole print (with its margin) stays 6 px inside
/// the frame, searched inwards from the edge of the view.
fn edge_bearing(side_m: f64, pose: MarkerPose) -> f64 {
    let cam = Camera::default();
    let half_fov = (cam.cx / cam.fx).atan().to_degrees();
    let mut b = half_fov;
    while b > 0.0 {
        let p = MarkerPose {
            bearing_deg: b,
            ..pose
        };
        let pt = PlacedTarget::new(Target::marker().with_margin(1.0), p, side_m / 8.0);
        let inside = [[-1.0, -1.0], [9.0, -1.0], [9.0, 9.0], [-1.0, 9.0]]
            .iter()
            .all(|&c| {
                cam.project(pt.point_m(&p, c)).is_some_and(|px| {
                    px[0] >= 6.0 && px[1] >= 6.0 && px[0] <= 633.0 && px[1] <= 473.0
                })
            });
        if inside {
            return b;
        }
        b -= 0.5;
    }
    0.0
}

fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let n = (a.iter().map(|v| v * v).sum::<f64>() * b.iter().map(|v| v * v).sum::<f64>()).sqrt();
    (dot / n).clamp(-1.0, 1.0).acos().to_degrees()
}

fn run_case(name: String, side_m: f64, pose: MarkerPose, seed: u64) -> Result<Row, String> {
    let case = Case::marker(name.clone(), pose)
        .side(side_m)
        .effects(Effects::typical())
        .seed(seed);
    let frame = case.scene().render();
    let t = truth(&frame);
    let det = detect(&frame);
    let det = det.ok_or_else(|| format!("{}: not detected", case.describe()))?;
    let camera = CameraModel::pinhole(Camera::default().intrinsics());
    let est = PoseEstimator::new(camera, side_m, PoseModel::Geometric)
        .map_err(|e| e.to_string())?
        .estimate(&det, None);
    let r = t.pose.rotation();
    let true_normal = [r[0][2], r[1][2], r[2][2]];
    let normal_err_deg = est.pose.map_or(f64::NAN, |p| {
        let n = p.normal();
        angle_deg([n.x, n.y, n.z], true_normal)
    });
    let tl = &t.circles[Role::TL.index()].center_px;
    let br = &t.circles[Role::BR.index()].center_px;
    Ok(Row {
        name: case.describe(),
        distance_err_pct: (est.distance_m - t.distance_m) / t.distance_m * 100.0,
        bearing_err_deg: est.bearing_deg - t.bearing_deg,
        tilt_err_deg: est.tilt_deg.map_or(f64::NAN, |e| e - t.tilt_deg),
        normal_err_deg,
        true_tilt_deg: t.tilt_deg,
        span_px: (tl[0] - br[0]).hypot(tl[1] - br[1]),
        method: est.method,
    })
}

#[test]
fn pose_error_across_distance_tilt_and_bearing() {
    // (yaw, pitch, roll) giving tilts 0, 20, 40, 57 and 60 degrees.
    let orientations = [
        (0.0, 0.0, 0.0),
        (20.0, 0.0, 10.0),
        (0.0, -40.0, -20.0),
        (-42.0, 42.0, 30.0),
        (60.0, 0.0, 0.0),
    ];
    let mut rows = Vec::new();
    let mut problems = Vec::new();
    let mut misses = Vec::new();
    let mut seed = 10;
    for &(distance, side) in &[
        (0.25, MARKER_M),
        (0.5, MARKER_M),
        (1.0, MARKER_M),
        (1.5, MARKER_M),
        (2.0, LARGE_MARKER_M),
        (3.0, LARGE_MARKER_M),
    ] {
        for &(yaw, pitch, roll) in &orientations {
            let base = MarkerPose::facing(distance)
                .yaw(yaw)
                .pitch(pitch)
                .roll(roll);
            let edge = edge_bearing(side, base);
            for bearing in [0.0, -edge, edge] {
                let pose = MarkerPose {
                    bearing_deg: bearing,
                    elevation_deg: if bearing > 0.0 { -3.0 } else { 2.0 },
                    ..base
                };
                seed += 1;
                let name = format!("d{distance} t{yaw}/{pitch} b{bearing:.1}");
                match run_case(name, side, pose, seed) {
                    Ok(row) => rows.push(row),
                    Err(e) => misses.push(e),
                }
            }
        }
    }
    let mut table =
        String::from("dist%    bear°    tilt°   normal°  true-tilt span-px method  case\n");
    for r in &rows {
        table += &format!(
            "{:+7.3} {:+7.4} {:+7.2} {:7.2} {:7.1} {:7.1} {:>7} {}\n",
            r.distance_err_pct,
            r.bearing_err_deg,
            r.tilt_err_deg,
            r.normal_err_deg,
            r.true_tilt_deg,
            r.span_px,
            r.method.name(),
            r.name
        );
        if r.method != Method::Planar {
            problems.push(format!("{}: method {}", r.name, r.method.name()));
        }
        if r.distance_err_pct.abs() > 1.5 {
            problems.push(format!(
                "{}: distance off by {:.3} %",
                r.name, r.distance_err_pct
            ));
        }
        if r.bearing_err_deg.abs() > 0.05 {
            problems.push(format!(
                "{}: bearing off by {:.4} deg",
                r.name, r.bearing_err_deg
            ));
        }
        // Large, tilted views fix the normal: the flip must be resolved and the tilt close.
        if r.span_px >= 60.0 && r.true_tilt_deg >= 20.0 {
            if r.normal_err_deg.is_nan() || r.normal_err_deg > 6.0 {
                problems.push(format!(
                    "{}: normal off by {:.2} deg",
                    r.name, r.normal_err_deg
                ));
            }
            if r.tilt_err_deg.is_nan() || r.tilt_err_deg.abs() > 4.0 {
                problems.push(format!("{}: tilt off by {:.2} deg", r.name, r.tilt_err_deg));
            }
        }
    }
    let n = rows.len() as f64;
    let mean_d = rows.iter().map(|r| r.distance_err_pct.abs()).sum::<f64>() / n;
    let mean_b = rows.iter().map(|r| r.bearing_err_deg.abs()).sum::<f64>() / n;
    table += &format!("mean |distance error| {mean_d:.3} %, mean |bearing error| {mean_b:.4} deg over {n} cases\n");
    if mean_d > 0.5 {
        problems.push(format!("mean distance error {mean_d:.3} % > 0.5 %"));
    }
    if mean_b > 0.02 {
        problems.push(format!("mean bearing error {mean_b:.4} deg > 0.02 deg"));
    }
    // This test is about the pose: a frame the detector misses is the detector tests'
    // business (the known miss is the nearest, most tilted view at the edge, where the
    // marker's near side grows past the paper checks' expectations), but more than two would
    // leave the grid too thin to mean anything.
    if misses.len() > 2 {
        problems.push(format!(
            "{} of the grid's frames not detected",
            misses.len()
        ));
    }
    table += &misses.join("\n");
    eprintln!("{table}");
    assert!(problems.is_empty(), "{}\n{table}", problems.join("\n"));
}

/// Where the view cuts circles off (the marker at the image's edge), the two- and
/// three-circle estimates: distance from the seen circles' spacing and ellipses, bearing from
/// the predicted centre.
#[test]
fn partial_views_at_the_image_edge() {
    let mut table = String::new();
    let mut problems = Vec::new();
    let mut seen = [0usize; 2];
    let mut seed = 500;
    for &distance in &[0.4, 0.7, 1.0] {
        for &(yaw, pitch) in &[(0.0, 0.0), (25.0, 0.0), (0.0, 30.0)] {
            // Upright with its centre just past the right edge: TR and BR are cut, two circles
            // left. Turned 45 degrees in its plane with BR pointing at the right edge, 2.2
            // units from the centre: only BR is cut, three circles left.
            let unit_px = 0.096 * 604.0 / distance / 8.0;
            for (u, roll) in [(640.0 + 0.4 * unit_px, 0.0), (639.0 - 2.2 * unit_px, -45.0)] {
                let v = 240.0;
                seed += 1;
                let pose = pose_at_pixel(distance, u, v)
                    .yaw(yaw)
                    .pitch(pitch)
                    .roll(roll);
                let case = Case::marker(
                    format!("d{distance} t{yaw}/{pitch} at ({u:.0},{v:.0})"),
                    pose,
                )
                .effects(Effects::typical())
                .seed(seed);
                let frame = case.scene().render();
                let t = truth(&frame);
                let Some(det) = detect(&frame) else {
                    table += &format!("not detected: {}\n", case.describe());
                    continue;
                };
                let camera = CameraModel::pinhole(Camera::default().intrinsics());
                let est = PoseEstimator::new(camera, MARKER_M, PoseModel::Geometric)
                    .unwrap()
                    .estimate(&det, None);
                let d_err = (est.distance_m - t.distance_m) / t.distance_m * 100.0;
                let b_err = est.bearing_deg - t.bearing_deg;
                table += &format!(
                    "{:+7.3} % {:+7.3} deg {:>13} {}\n",
                    d_err,
                    b_err,
                    est.method.name(),
                    case.describe()
                );
                match est.method {
                    Method::TwoCircles => seen[0] += 1,
                    Method::ThreeCircles => seen[1] += 1,
                    _ => {}
                }
                if d_err.abs() > 3.0 || b_err.abs() > 0.2 {
                    problems.push(format!(
                        "{}: distance {d_err:+.3} %, bearing {b_err:+.3} deg",
                        case.describe()
                    ));
                }
            }
        }
    }
    eprintln!("{table}");
    assert!(
        seen[0] >= 3 && seen[1] >= 3,
        "too few partial views: {seen:?}\n{table}"
    );
    assert!(problems.is_empty(), "{}\n{table}", problems.join("\n"));
}
