//! Truth and rendering checks of the scene renderer against hand-computed geometry.

use follower_core::marker::{Role, CIRCLES};
use follower_scene::{
    Background, Camera, Effects, MarkerPose, PlacedTarget, Rendered, Scene, Target, TargetTruth,
};

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

fn marker_scene(pose: MarkerPose, side_m: f64) -> Scene {
    Scene::default()
        .with_background(Background::Flat(0.5))
        .with_marker(pose, side_m)
}

fn only(r: &Rendered) -> &TargetTruth {
    match r.marker() {
        Some(t) => t,
        None => panic!("no marker truth"),
    }
}

#[test]
fn on_axis_facing_marker_projects_by_hand() {
    let cam = Camera::default();
    let z = 1.2;
    let side = 0.096;
    let u = side / 8.0;
    let truth = marker_scene(MarkerPose::facing(z), side).truth();
    let t = &truth[0];
    assert!(t.genuine);
    assert!(close(t.center_px[0], cam.cx, 1e-9) && close(t.center_px[1], cam.cy, 1e-9));
    assert!(close(t.distance_m, z, 1e-12));
    assert!(close(t.bearing_deg, 0.0, 1e-12) && close(t.elevation_deg, 0.0, 1e-12));
    assert!(close(t.tilt_deg, 0.0, 1e-9) && close(t.tilt_from_axis_deg, 0.0, 1e-6));
    for (c, spec) in t.circles.iter().zip(CIRCLES) {
        assert_eq!(c.role, Some(spec.role));
        let ex = cam.cx + cam.fx * (spec.center[0] - 4.0) * u / z;
        let ey = cam.cy + cam.fy * (spec.center[1] - 4.0) * u / z;
        assert!(close(c.center_px[0], ex, 1e-9), "{:?} {ex}", c.center_px);
        assert!(close(c.center_px[1], ey, 1e-9));
        assert!(close(c.diameter_px, cam.fx * spec.diameter * u / z, 1e-9));
        let e = c.ellipse.expect("ellipse");
        assert!(close(e.a, e.b, 1e-9));
        assert!(c.visible);
    }
    // TL by hand: 12 mm units, -2 units left and up at 1.2 m.
    let tl = &t.circles[Role::TL.index()];
    assert!(close(tl.center_px[0], 320.0 - 604.0 * 0.024 / 1.2, 1e-9));
    assert!(close(tl.diameter_px, 604.0 * 0.036 / 1.2, 1e-9));
}

#[test]
fn bearing_and_elevation_signs() {
    let t = &marker_scene(MarkerPose::at(1.0, 10.0, 0.0), 0.096).truth()[0];
    assert!(t.bearing_deg > 0.0 && t.center_px[0] > 320.0);
    assert!(close(t.bearing_deg, 10.0, 1e-9));
    // On the horizon the centre projects at cx + fx tan(bearing).
    assert!(close(
        t.center_px[0],
        320.0 + 604.0 * 10f64.to_radians().tan(),
        1e-9
    ));
    assert!(close(t.center_px[1], 240.0, 1e-9));
    let t = &marker_scene(MarkerPose::at(1.0, -15.0, 8.0), 0.096).truth()[0];
    assert!(t.bearing_deg < 0.0 && t.center_px[0] < 320.0);
    assert!(t.elevation_deg > 0.0 && t.center_px[1] < 240.0);
    assert!(close(
        t.translation_m[0].atan2(t.translation_m[2]).to_degrees(),
        -15.0,
        1e-9
    ));
}

#[test]
fn tilt_from_yaw_and_pitch() {
    let t = &marker_scene(MarkerPose::facing(1.0).yaw(40.0), 0.096).truth()[0];
    assert!(close(t.tilt_deg, 40.0, 1e-9));
    assert!(close(t.tilt_from_axis_deg, 40.0, 1e-9));
    // Yaw shortens horizontal extents: minor / major = cos(tilt) near the axis.
    let tl = &t.circles[0];
    let e = tl.ellipse.expect("ellipse");
    assert!(
        close(e.b / e.a, 40f64.to_radians().cos(), 0.02),
        "{}",
        e.b / e.a
    );
    assert!(
        close(e.angle_deg, 90.0, 3.0),
        "major axis vertical: {}",
        e.angle_deg
    );
    let t = &marker_scene(MarkerPose::facing(1.0).yaw(30.0).pitch(-40.0), 0.096).truth()[0];
    let expect = (30f64.to_radians().cos() * 40f64.to_radians().cos())
        .acos()
        .to_degrees();
    assert!(close(t.tilt_deg, expect, 1e-9));
    // Off-axis, facing the camera: no tilt from the line of sight, but tilted from the axis.
    let t = &marker_scene(MarkerPose::at(1.0, 20.0, 0.0), 0.096).truth()[0];
    assert!(close(t.tilt_deg, 0.0, 1e-9) && close(t.tilt_from_axis_deg, 20.0, 1e-9));
}

#[test]
fn reproduces_the_evaluation_sets_truth() {
    // img_0000.png of eval-dev: pose and expected truth copied from truth.jsonl.
    let pose = MarkerPose::from_translation([0.72738, -0.51189, 2.04705], 0.393, -11.505, 16.087);
    let t = &marker_scene(pose, 0.3).truth()[0];
    assert!(close(t.distance_m, 2.23194, 1e-4));
    assert!(close(t.bearing_deg, 19.5618, 1e-3));
    assert!(close(t.tilt_deg, 11.512, 1e-3));
    assert!(close(t.center_px[0], 534.621, 0.01) && close(t.center_px[1], 88.962, 0.01));
    let expect = [
        ([518.718, 62.835], 33.944),
        ([564.194, 71.145], 29.303),
        ([550.755, 115.469], 17.343),
        ([505.991, 106.211], 22.329),
    ];
    for (c, (p, d)) in t.circles.iter().zip(expect) {
        assert!(
            close(c.center_px[0], p[0], 0.01) && close(c.center_px[1], p[1], 0.01),
            "{:?} vs {p:?}",
            c.center_px
        );
        assert!(close(c.diameter_px, d, 0.005), "{} vs {d}", c.diameter_px);
    }
}

#[test]
fn reproduces_a_steeply_tilted_evaluation_frame() {
    // img_0004.png of eval-dev: tilt 55 degrees, 0.2 m print.
    let pose = MarkerPose::from_translation([-0.12752, -0.0172, 1.1638], 32.263, 47.919, 17.701);
    let t = &marker_scene(pose, 0.2).truth()[0];
    assert!(close(t.distance_m, 1.17089, 1e-4));
    assert!(close(t.bearing_deg, -6.2533, 1e-3));
    assert!(close(t.tilt_deg, 55.479, 1e-3));
    assert!(close(t.center_px[0], 253.816, 0.01) && close(t.center_px[1], 231.074, 0.01));
    let expect = [
        ([225.821, 208.627], 30.513),
        ([275.783, 219.327], 26.153),
        ([280.483, 252.455], 14.177),
        ([233.642, 241.863], 18.411),
    ];
    for (c, (p, d)) in t.circles.iter().zip(expect) {
        assert!(close(c.center_px[0], p[0], 0.01) && close(c.center_px[1], p[1], 0.01));
        assert!(close(c.diameter_px, d, 0.005), "{} vs {d}", c.diameter_px);
        assert!(c.visible);
    }
}

#[test]
fn equivalent_diameter_matches_the_local_jacobian() {
    // For a small disc the exact conic and the first-order (Jacobian) estimate agree.
    let pose = MarkerPose::at(2.0, 12.0, -6.0)
        .yaw(35.0)
        .pitch(20.0)
        .roll(10.0);
    let pt = PlacedTarget::marker(pose, 0.096);
    let cam = Camera::default();
    let h = pt.homography(&cam, &pose);
    let t = &Scene::default().with_target(pt.clone()).truth()[0];
    for (c, spec) in t.circles.iter().zip(CIRCLES) {
        let [s, u] = spec.center;
        let q = [
            h[0][0] * s + h[0][1] * u + h[0][2],
            h[1][0] * s + h[1][1] * u + h[1][2],
            h[2][0] * s + h[2][1] * u + h[2][2],
        ];
        let (x, y) = (q[0] / q[2], q[1] / q[2]);
        let j = [
            [
                (h[0][0] - x * h[2][0]) / q[2],
                (h[0][1] - x * h[2][1]) / q[2],
            ],
            [
                (h[1][0] - y * h[2][0]) / q[2],
                (h[1][1] - y * h[2][1]) / q[2],
            ],
        ];
        let det = (j[0][0] * j[1][1] - j[0][1] * j[1][0]).abs();
        let approx = spec.diameter * det.sqrt();
        assert!(
            close(c.diameter_px, approx, 0.002 * approx),
            "{} vs {approx}",
            c.diameter_px
        );
        assert!(close(c.center_px[0], x, 1e-9) && close(c.center_px[1], y, 1e-9));
    }
}

#[test]
fn rendered_levels_dark_in_circles_bright_on_paper() {
    let r = marker_scene(MarkerPose::facing(0.5), 0.096).render();
    let t = only(&r);
    let tl = &t.circles[0];
    let inside = r
        .image
        .mean_in_disc(tl.center_px, tl.diameter_px * 0.4)
        .unwrap_or(255.0);
    assert_eq!(inside, (255.0f64 * 0.06).round());
    // Paper at the marker centre (4, 4) and at another paper point.
    let paper = r.image.mean_in_disc(t.center_px, 3.0).unwrap_or(0.0);
    assert_eq!(paper, (255.0f64 * 0.85).round());
    // Background far from the marker.
    assert_eq!(r.image.get(5, 5), Some(128));
}

#[test]
fn rendered_discs_match_the_truth_ellipses() {
    // Area and centroid of the rendered ink agree with the projected conic.
    let pose = MarkerPose::at(0.6, 5.0, 3.0)
        .yaw(45.0)
        .pitch(-15.0)
        .roll(25.0);
    let scene = Scene::default()
        .with_background(Background::Flat(0.85))
        .with_marker(pose, 0.096);
    let r = scene.render();
    let t = only(&r);
    let (paper, ink) = (255.0 * 0.85, 255.0 * 0.06);
    for c in &t.circles {
        let e = c.ellipse.expect("ellipse");
        let [x0, y0, x1, y1] = e.bbox();
        let (mut area, mut sx, mut sy) = (0.0, 0.0, 0.0);
        for y in (y0.floor() as usize - 1)..=(y1.ceil() as usize + 1) {
            for x in (x0.floor() as usize - 1)..=(x1.ceil() as usize + 1) {
                let v = f64::from(r.image.get(x, y).unwrap_or(0));
                let a = ((paper - v) / (paper - ink)).clamp(0.0, 1.0);
                area += a;
                sx += a * x as f64;
                sy += a * y as f64;
            }
        }
        let d_area = 2.0 * (area / std::f64::consts::PI).sqrt();
        assert!(
            close(d_area, c.diameter_px, 0.01 * c.diameter_px),
            "{d_area} vs {}",
            c.diameter_px
        );
        let (mx, my) = (sx / area, sy / area);
        assert!(
            close(mx, e.center[0], 0.05) && close(my, e.center[1], 0.05),
            "centroid {mx},{my} vs {:?}",
            e.center
        );
    }
}

#[test]
fn mirrored_marker_really_is_mirrored() {
    let pose = MarkerPose::facing(0.5);
    let mirrored = Scene::default()
        .with_target(PlacedTarget::new(Target::mirrored_marker(), pose, 0.012))
        .render();
    let t = &mirrored.truth[0];
    assert!(!t.genuine);
    assert!(t.circles.iter().all(|c| c.role.is_none()));
    // The 3-unit disc (index 0) is on the right, at the mirror image of the marker's TL.
    let normal = &marker_scene(pose, 0.096).truth()[0];
    let (m0, n0) = (&t.circles[0], &normal.circles[0]);
    assert!(close(
        m0.center_px[0] - 320.0,
        320.0 - n0.center_px[0],
        1e-9
    ));
    assert!(close(m0.diameter_px, n0.diameter_px, 1e-9));
    // And the pixels agree: dark at the mirrored TL position, paper at the marker's TL.
    let img = &mirrored.image;
    assert!(
        img.mean_in_disc(m0.center_px, m0.diameter_px * 0.45)
            .unwrap_or(255.0)
            < 20.0
    );
    // Halfway between the 2.5- and 3-unit radii around (2, 2): ink on the marker, paper on
    // the mirror image.
    let u_px = 604.0 * 0.012 / 0.5;
    let probe = [n0.center_px[0] + 1.375 * u_px, n0.center_px[1]];
    let genuine = marker_scene(pose, 0.096).render().image;
    assert!(genuine.mean_in_disc(probe, 1.0).unwrap_or(255.0) < 20.0);
    assert!(img.mean_in_disc(probe, 1.0).unwrap_or(0.0) > 200.0);
}

#[test]
fn circles_cut_by_the_image_edge_are_not_visible() {
    // A big marker whose left column hangs over the left edge.
    let cam = Camera::default();
    let z = 0.5;
    // Put the marker centre at x = 20 px: TL and BL (2 units left of centre) are cut.
    let x = (20.0 - cam.cx) / cam.fx * z;
    let pose = MarkerPose::from_translation([x, 0.0, z], 0.0, 0.0, 0.0);
    let t = &marker_scene(pose, 0.096).truth()[0];
    let vis: Vec<bool> = t.circles.iter().map(|c| c.visible).collect();
    assert_eq!(vis, vec![false, true, true, false]);
    assert!(!t.all_visible);
    assert!(t.circles[0].center_px[0] < 0.0);
    // Still rendered without trouble.
    let r = marker_scene(pose, 0.096).render();
    assert_eq!(r.image.data.len(), 640 * 480);
}

#[test]
fn covered_circles_are_not_visible() {
    let pose = MarkerPose::facing(0.5);
    // A small sheet of paper (2 x 2 units of 12 mm) over the marker's TL circle, nearer.
    let cover = Target::custom([2.0, 2.0], vec![]);
    let tl = MarkerPose::from_translation(
        [-0.024 * 0.45 / 0.5, -0.024 * 0.45 / 0.5, 0.45],
        0.0,
        0.0,
        0.0,
    );
    let scene = marker_scene(pose, 0.096).with_target(PlacedTarget::new(cover, tl, 0.012));
    let t = &scene.truth()[0];
    assert!(!t.circles[0].visible);
    assert!(t.circles[1].visible && t.circles[2].visible && t.circles[3].visible);
    let r = scene.render();
    let c = &t.circles[0];
    assert!(r.image.mean_in_disc(c.center_px, 3.0).unwrap_or(0.0) > 200.0);
}

#[test]
fn decoys_have_truth_but_are_not_genuine() {
    let pose = MarkerPose::facing(1.0);
    for target in [
        Target::equal_square(),
        Target::ratios(&[2.0, 2.0, 3.0, 3.0]),
        Target::dot_grid(4, 5, 2.0, 1.0),
        Target::random_discs(6, 1),
    ] {
        let n = target.discs.len();
        let r = Scene::default()
            .with_target(PlacedTarget::new(target, pose, 0.012))
            .render();
        assert!(r.marker().is_none());
        assert_eq!(r.truth[0].circles.len(), n);
        for c in &r.truth[0].circles {
            assert!(
                r.image
                    .mean_in_disc(c.center_px, c.diameter_px * 0.4)
                    .unwrap_or(255.0)
                    < 20.0
            );
        }
    }
}

#[test]
fn moving_target_truth_is_mid_exposure_and_smeared() {
    let start = MarkerPose::at(1.0, -2.0, 0.0);
    let end = MarkerPose::at(1.0, 2.0, 0.0);
    let scene = Scene::default().with_target(PlacedTarget::marker(start, 0.096).moving_to(end));
    let r = scene.render();
    let t = only(&r);
    assert!(close(t.bearing_deg, 0.0, 1e-9));
    assert!(close(t.center_px[0], 320.0, 1e-9));
    // The smear: partial values along the direction of travel at the TL edge.
    let tl = &t.circles[0];
    let edge_x = (tl.center_px[0] + tl.diameter_px / 2.0).round() as usize;
    let v = r
        .image
        .get(edge_x, tl.center_px[1].round() as usize)
        .unwrap_or(0);
    assert!(v > 40 && v < 190, "{v}");
}

#[test]
fn degenerate_scenes_do_not_panic() {
    // Edge-on, very near, partly behind the camera, huge, tiny, invalid.
    for pose in [
        MarkerPose::facing(1.0).yaw(90.0),
        MarkerPose::facing(0.01).yaw(89.0),
        MarkerPose::at(0.05, 80.0, 0.0).yaw(-80.0),
        MarkerPose::facing(1e-6),
        MarkerPose::facing(1e6),
        MarkerPose::facing(f64::NAN),
    ] {
        let s = marker_scene(pose, 0.5).with_effects(Effects::typical().defocus(12.0));
        let r = s.render();
        assert_eq!(r.image.data.len(), 640 * 480);
        let _ = s.validate();
    }
    assert!(marker_scene(MarkerPose::facing(f64::NAN), 0.1)
        .validate()
        .is_err());
    let bad = Scene::default().with_camera(Camera::new(0, 0, 1.0));
    assert!(bad.validate().is_err());
    assert_eq!(bad.render().image.data.len(), 0);
}

#[test]
fn effects_change_the_frame_as_documented() {
    let base = marker_scene(MarkerPose::facing(0.8), 0.096);
    let plain = base.render().image;
    let dark = base
        .clone()
        .with_effects(Effects::none().gain(0.5))
        .render()
        .image;
    assert!(dark.mean() < plain.mean() * 0.6);
    let shadow = base
        .clone()
        .with_effects(Effects::none().shadow([320.0, 0.0], 0.0, 0.3, 2.0))
        .render()
        .image;
    assert_eq!(shadow.get(600, 10), Some((128.0f64 * 0.3).round() as u8));
    assert_eq!(shadow.get(10, 10), plain.get(10, 10));
    let noisy = base
        .clone()
        .with_effects(Effects::none().noise(5.0))
        .render()
        .image;
    let diff: f64 = noisy
        .data
        .iter()
        .zip(&plain.data)
        .map(|(a, b)| (f64::from(*a) - f64::from(*b)).powi(2))
        .sum::<f64>()
        / plain.data.len() as f64;
    assert!(close(diff.sqrt(), 5.0, 0.3), "noise rms {}", diff.sqrt());
    let blurred = base
        .clone()
        .with_effects(Effects::none().motion_blur(6.0, 0.0))
        .render();
    let t = only(&blurred);
    let tl = &t.circles[0];
    let y = tl.center_px[1].round() as usize;
    let xe = (tl.center_px[0] + tl.diameter_px / 2.0).round() as usize;
    // Horizontal blur softens the left/right edges of the disc.
    let soft = (xe - 2..=xe + 2).filter(|&x| {
        let v = blurred.image.get(x, y).unwrap_or(0);
        v > 30 && v < 200
    });
    assert!(soft.count() >= 3);
}
