//! Marker recognition on rendered scenes: role assignment in every roll quadrant; markers cut
//! by the image edge (two circles seen, `Fit::TwoCircles`; three seen, `Fit::ThreeCircles`);
//! and what must not be detected: the mirrored marker (and the marker seen from behind),
//! decoys (four equal circles, 1:1:2:2 ratios, the layout with swapped diameters, dot grids,
//! random discs) and marker-free clutter. For the mirrored marker and the decoys the test
//! also asserts that their discs were found as circle candidates, so the rejection is the
//! recogniser's and not a failure to see the discs.
//!
//! Cut-marker placements come from the truth: each case's hidden circles lie wholly outside
//! the frame and the others wholly inside, by the margins its comment gives (checked first).

use follower_detector::{Fit, Role};
use follower_scene::{MarkerPose, Target};

use crate::support::{
    assert_no_failures, check_marker, describe_detection, detect, discs_missing_from_candidates,
    pose_at_pixel, run_marker_cases, truth, visible_roles, Case, Tolerance,
};

#[test]
fn roles_in_every_roll_quadrant() {
    let rows = [
        (0.8, 3.0, 0.0, 25.0, 0.0, 30.0),
        (0.8, -3.0, 2.0, 0.0, 25.0, 120.0),
        (0.9, 6.0, -2.0, -25.0, 10.0, -150.0),
        (0.7, -6.0, 0.0, 10.0, -25.0, -60.0),
        (1.1, 0.0, 0.0, 40.0, 0.0, 90.0),
        (1.1, 0.0, 0.0, 0.0, 40.0, -90.0),
    ];
    let cases: Vec<Case> = rows
        .iter()
        .enumerate()
        .map(|(i, &(d, b, el, yaw, pitch, roll))| {
            let pose = MarkerPose::at(d, b, el).yaw(yaw).pitch(pitch).roll(roll);
            Case::marker(format!("roll {roll}"), pose).seed(2000 + i as u64)
        })
        .collect();
    let failures = run_marker_cases("roll quadrants", &cases, &Tolerance::SHARP);
    assert_no_failures("roll quadrants", cases.len(), &failures);
}

/// Renders each cut-marker case, checks the setup (exactly `seen` fully visible), then the
/// detection: found with `fit`, exactly the seen roles, each right, centre within
/// `center_px`.
fn check_cut(cases: &[(Case, Vec<Role>)], fit: Fit, center_px: f64) {
    let tol = Tolerance {
        center_px,
        bearing_deg: None,
        ..Tolerance::SHARP
    };
    let mut failures = Vec::new();
    for (case, seen) in cases {
        let frame = case.scene().render();
        let t = truth(&frame);
        assert_eq!(&visible_roles(t), seen, "test setup: {}", case.describe());
        for c in t.circles.iter().filter(|c| !c.visible) {
            let [x0, y0, x1, y1] = c.ellipse.expect("in front of the camera").bbox();
            assert!(
                x1 < -0.5 || y1 < -0.5 || x0 > 639.5 || y0 > 479.5,
                "test setup: {:?} is only partly outside: {}",
                c.role,
                case.describe()
            );
        }
        let (det, cands) = detect(&frame);
        if let Err(e) = check_marker(case, &frame, det.as_ref(), &cands, &tol) {
            failures.push(e);
        } else if let Some(d) = det.filter(|d| d.fit != fit) {
            failures.push(format!(
                "{}: fit {:?}, expected {fit:?}: {}",
                case.describe(),
                d.fit,
                describe_detection(&d)
            ));
        }
    }
    assert_no_failures(&format!("{fit:?} views"), cases.len(), &failures);
}

/// The marker cut by each image edge so that two circles are wholly outside: at 0.6 m facing
/// the camera (9.5 px or more between each circle and the edge, either side) and at 1.2 m
/// turned 25 degrees and rolled 8 (3.9 px or more).
#[test]
fn two_circle_views_at_each_edge() {
    use Role::{BL, BR, TL, TR};
    let mut cases = Vec::new();
    let placements = [
        ("left", [-2.25, 240.0], [-3.25, 240.0], vec![TR, BR]),
        ("right", [637.5, 240.0], [636.75, 240.0], vec![TL, BL]),
        ("top", [320.0, -4.0], [320.0, -1.25], vec![BR, BL]),
        ("bottom", [320.0, 476.0], [320.0, 478.75], vec![TL, TR]),
    ];
    for (i, (edge, near, far, seen)) in placements.into_iter().enumerate() {
        let a = pose_at_pixel(0.6, near[0], near[1]);
        let b = pose_at_pixel(1.2, far[0], far[1]).yaw(25.0).roll(8.0);
        cases.push((
            Case::marker(format!("{edge} edge, 0.6 m"), a).seed(2100 + i as u64),
            seen.clone(),
        ));
        cases.push((
            Case::marker(format!("{edge} edge, 1.2 m"), b)
                .margin(0.0)
                .seed(2110 + i as u64),
            seen,
        ));
    }
    check_cut(&cases, Fit::TwoCircles, 2.0);
}

/// The marker leaving the view sideways fast, 10-18 px during the exposure (object motion
/// blur: the marker moves, the background does not), two circles seen at mid-exposure: still
/// a two-circle view. (eval-dev's `seq_034` and `seq_041`, TL and BL in view under 14 px of
/// smear, lose more of the smaller circle's darkness than these renders do: they pass with
/// or without the two-circle check's wide window, which
/// `recognize::tests::the_wide_window_finds_a_smeared_circles_darkness` tests.)
#[test]
fn two_circle_views_of_a_marker_leaving_fast() {
    use Role::{BL, BR, TL, TR};
    let tol = Tolerance {
        center_px: 3.0,
        bearing_deg: None,
        ..Tolerance::SHARP
    };
    let mut failures = Vec::new();
    let mut total = 0;
    for (i, travel) in [10.0, 14.0, 18.0].into_iter().enumerate() {
        for (edge, u, dir, seen) in [
            ("right", 637.5, 1.0, vec![TL, BL]),
            ("left", -2.25, -1.0, vec![TR, BR]),
        ] {
            let start = pose_at_pixel(0.6, u - dir * travel / 2.0, 240.0);
            let end = pose_at_pixel(0.6, u + dir * travel / 2.0, 240.0);
            let case = Case::marker(format!("{edge} edge, {travel} px a frame"), start)
                .seed(2150 + i as u64);
            let mut scene = case.scene();
            scene.targets[0].motion_to = Some(end);
            let frame = scene.render();
            let t = truth(&frame);
            assert_eq!(visible_roles(t), seen, "test setup: {}", case.describe());
            total += 1;
            let (det, cands) = detect(&frame);
            if let Err(e) = check_marker(&case, &frame, det.as_ref(), &cands, &tol) {
                failures.push(e);
            } else if let Some(d) = det.filter(|d| d.fit != Fit::TwoCircles) {
                failures.push(format!("{}: fit {:?}", case.describe(), d.fit));
            }
        }
    }
    assert_no_failures("two-circle views in motion", total, &failures);
}

/// One circle just outside an edge: the marker rolled so that circle sticks out, the edge
/// between it and the others (margins either side: TL 2.7 px at 0.3 m, TR 3.9 px at 0.5 m,
/// BR 3.9 px at 1 m, BL 5.1 px at 0.6 m). Three centres fix an affine map, which ignores
/// perspective: the marker centre within 1.5 px.
#[test]
fn three_circle_views() {
    use Role::{BL, BR, TL, TR};
    let rows = [
        (
            "TL out of the top",
            0.3,
            47.5,
            [320.0, 33.25],
            vec![TR, BR, BL],
        ),
        (
            "TR out of the right",
            0.5,
            37.4,
            [615.0, 240.0],
            vec![TL, BR, BL],
        ),
        (
            "BR out of the bottom",
            1.0,
            42.5,
            [320.0, 466.25],
            vec![TL, TR, BL],
        ),
        (
            "BL out of the left",
            0.6,
            52.6,
            [21.75, 240.0],
            vec![TL, TR, BR],
        ),
    ];
    let cases: Vec<(Case, Vec<Role>)> = rows
        .into_iter()
        .enumerate()
        .map(|(i, (name, d, roll, c, seen))| {
            let pose = pose_at_pixel(d, c[0], c[1]).roll(roll);
            (Case::marker(name, pose).seed(2200 + i as u64), seen)
        })
        .collect();
    check_cut(&cases, Fit::ThreeCircles, 1.5);
}

/// Renders each case (not a genuine marker): no detection, and every disc at least
/// `min_candidate_px` across found among the candidates.
fn check_rejected(what: &str, cases: &[Case], min_candidate_px: f64) {
    let mut failures = Vec::new();
    for case in cases {
        let frame = case.scene().render();
        let (det, cands) = detect(&frame);
        if let Some(d) = det {
            failures.push(format!(
                "{}: detected: {}",
                case.describe(),
                describe_detection(&d)
            ));
        }
        let missing = discs_missing_from_candidates(&frame, &cands, min_candidate_px);
        if !missing.is_empty() {
            failures.push(format!(
                "{}: discs not among the {} candidates (not rejected by recognition): {}",
                case.describe(),
                cands.len(),
                missing.join(", ")
            ));
        }
    }
    assert_no_failures(what, cases.len(), &failures);
}

/// Poses for the rejection tests: facing, turned, rolled a quarter, pitched and upside down.
fn decoy_poses() -> [MarkerPose; 4] {
    [
        MarkerPose::at(0.8, 0.0, 0.0),
        MarkerPose::at(1.2, 10.0, -5.0).yaw(30.0).roll(20.0),
        MarkerPose::at(0.6, -8.0, 3.0).roll(90.0),
        MarkerPose::at(1.5, 5.0, 5.0).pitch(40.0).roll(180.0),
    ]
}

/// `target` (with a 1-unit margin) at every decoy pose, over clutter of density 1 or 2 (in
/// turn), each from its own seed.
fn decoy_cases(name: &str, target: &Target, seed0: u64) -> Vec<Case> {
    decoy_poses()
        .into_iter()
        .enumerate()
        .map(|(i, pose)| {
            Case::target(name, target.clone().with_margin(1.0), pose)
                .density(1.0 + (i % 2) as f64)
                .seed(seed0 + i as u64)
        })
        .collect()
}

#[test]
fn mirrored_marker_is_rejected() {
    let mut cases = decoy_cases("mirrored", &Target::mirrored_marker(), 2300);
    // The genuine print seen from behind (turned 160 degrees): its image is mirrored too.
    cases.push(Case::marker(
        "from behind",
        MarkerPose::at(1.0, 0.0, 0.0).yaw(160.0),
    ));
    cases.push(
        Case::marker(
            "from behind, rolled",
            MarkerPose::at(0.7, -5.0, 0.0).yaw(-150.0).roll(60.0),
        )
        .seed(2),
    );
    check_rejected("mirrored marker", &cases, 6.0);
}

#[test]
fn equal_circles_and_wrong_ratios_are_rejected() {
    let mut cases = decoy_cases("equal square", &Target::equal_square(), 2400);
    for (k, diameters) in [[1.0, 1.0, 2.0, 2.0], [2.0, 1.0, 1.0, 2.0]]
        .into_iter()
        .enumerate()
    {
        cases.extend(decoy_cases(
            &format!("ratios {diameters:?}"),
            &Target::ratios(&diameters),
            2410 + 10 * k as u64,
        ));
    }
    check_rejected("equal circles and 1:1:2:2", &cases, 6.0);
}

/// The marker's layout with two diameters swapped (none of these is a rotation or a mirror
/// image of the marker, whose clockwise sizes are 3, 2.5, 1.5, 2).
#[test]
fn swapped_diameters_are_rejected() {
    let mut cases = Vec::new();
    for (k, (name, diameters)) in [
        ("TL<->TR", [2.5, 3.0, 1.5, 2.0]),
        ("BR<->BL", [3.0, 2.5, 2.0, 1.5]),
        ("TL<->BL", [2.0, 2.5, 1.5, 3.0]),
    ]
    .into_iter()
    .enumerate()
    {
        cases.extend(decoy_cases(
            name,
            &Target::ratios(&diameters),
            2550 + 10 * k as u64,
        ));
    }
    check_rejected("swapped diameters", &cases, 6.0);
}

#[test]
fn dot_grids_are_rejected() {
    // (rows, columns, pitch, dot diameter), units.
    let grids = [
        (5, 5, 2.0, 1.0),
        (4, 6, 2.5, 1.5),
        (6, 6, 1.5, 1.0),
        (3, 3, 4.0, 2.5),
    ];
    let poses = [
        MarkerPose::at(0.8, 0.0, 0.0),
        MarkerPose::at(1.0, -6.0, 2.0).yaw(40.0).roll(15.0),
        MarkerPose::at(0.7, 5.0, -3.0)
            .yaw(-30.0)
            .pitch(30.0)
            .roll(-40.0),
    ];
    let mut cases = Vec::new();
    for (g, &(rows, cols, pitch, dia)) in grids.iter().enumerate() {
        let grid = Target::dot_grid(rows, cols, pitch, dia).with_margin(0.5);
        for (p, pose) in poses.iter().enumerate() {
            cases.push(
                Case::target(
                    format!("dot grid {rows}x{cols} pitch {pitch} dia {dia}"),
                    grid.clone(),
                    *pose,
                )
                .density(1.0 + p as f64)
                .seed(2600 + (3 * g + p) as u64),
            );
        }
    }
    check_rejected("dot grids", &cases, 6.0);
}

#[test]
fn random_discs_are_rejected() {
    let mut cases = Vec::new();
    for (i, (count, seed)) in [(4, 1), (5, 2), (6, 3), (8, 4), (8, 5), (12, 6)]
        .into_iter()
        .enumerate()
    {
        let pose = decoy_poses()[i % 4];
        cases.push(
            Case::target(
                format!("random discs {count} seed {seed}"),
                Target::random_discs(count, seed).with_margin(1.0),
                pose,
            )
            .density(1.0 + (i % 2) as f64)
            .seed(2700 + i as u64),
        );
    }
    check_rejected("random discs", &cases, 6.0);
}

#[test]
fn marker_free_clutter_gives_nothing() {
    let mut failures = Vec::new();
    let mut total = 0;
    for density in [0.5, 1.0, 2.0, 4.0, 8.0] {
        for seed in 1..=4u64 {
            total += 1;
            let frame = follower_scene::Scene::default()
                .with_background(follower_scene::Background::Clutter { density })
                .with_seed(3000 + seed)
                .render();
            let (det, cands) = detect(&frame);
            if let Some(d) = det {
                failures.push(format!(
                    "clutter density {density} seed {}: detected ({} candidates): {}",
                    3000 + seed,
                    cands.len(),
                    describe_detection(&d)
                ));
            }
        }
    }
    assert_no_failures("marker-free clutter", total, &failures);
}

/// Marker-free clutter frames that the detector has taken for a marker (found by the
/// sweep below and by a decoy test):
///
/// * density 2, seed 2523: two dark dots (12 and 7 px, 24 px apart) on a flat grey patch at
///   the top edge near (524, 10), taken for TR and BR with TL and BL above the frame; also
///   with a swapped-diameter decoy far from the dots (this seed first served a case of
///   `swapped_diameters_are_rejected`, which now uses other seeds to test the decoys);
/// * density 1, seed 9: two dots at the right edge near (630, 320), taken for BR and BL;
/// * density 4, seed 69: four specks near (603, 360) once taken for all four circles, with
///   diameters 2.1 (TL), 6.4 (TR), 3.5 (BR), 4.7 (BL) px that no marker view can have (no
///   longer detected since the detector's current changes; kept as a regression case).
///
/// The two-circle cases stopped once two-circle detections needed both circles to be at
/// least 8 px across.
#[test]
fn known_clutter_false_positives() {
    let mut failures = Vec::new();
    for (density, seed) in [(2.0, 2523), (1.0, 9), (4.0, 69)] {
        let frame = follower_scene::Scene::default()
            .with_background(follower_scene::Background::Clutter { density })
            .with_seed(seed)
            .render();
        if let (Some(d), _) = detect(&frame) {
            failures.push(format!(
                "clutter density {density} seed {seed}: detected: {}",
                describe_detection(&d)
            ));
        }
    }
    let decoy = Case::target(
        "TL<->BL",
        Target::ratios(&[2.0, 2.5, 1.5, 3.0]).with_margin(1.0),
        MarkerPose::at(1.2, 10.0, -5.0).yaw(30.0).roll(20.0),
    )
    .density(2.0)
    .seed(2523);
    if let (Some(d), _) = detect(&decoy.scene().render()) {
        failures.push(format!(
            "{}: detected: {}",
            decoy.describe(),
            describe_detection(&d)
        ));
    }
    assert_no_failures("known clutter false positives", 4, &failures);
}

/// 300 marker-free clutter frames (densities 1, 2 and 4, seeds 0..100): no detection.
#[test]
#[ignore = "heavy sweep (300 renders, about 45 s in debug, 13 s in release): \
            cargo test --release -p follower-detector --test scenes -- --ignored"]
fn marker_free_clutter_sweep() {
    let mut failures = Vec::new();
    for density in [1.0, 2.0, 4.0] {
        for seed in 0..100u64 {
            let frame = follower_scene::Scene::default()
                .with_background(follower_scene::Background::Clutter { density })
                .with_seed(seed)
                .render();
            if let (Some(d), _) = detect(&frame) {
                failures.push(format!(
                    "clutter density {density} seed {seed}: detected: {}",
                    describe_detection(&d)
                ));
            }
        }
    }
    assert_no_failures("marker-free clutter sweep", 300, &failures);
}
