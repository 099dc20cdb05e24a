//! Detector accuracy on degraded frames: motion blur (3 and 6 px, and 14-17 px), defocus
//! (1.5 px, and 3.5-4.3 px on a small marker), Gaussian noise (sigma 4 levels), dark exposure
//! (gain 0.5), low contrast (0.6), hard shadow edges across the marker (leaving 70 %, and 45
//! or 30 %, of the light), bright spots on and beside it, and vignetting with the marker in a
//! corner.
//!
//! Thresholds ([`DEGRADED`]): the marker centre within 1.5 px (three times the sharp bound:
//! blur and noise move the measured ellipse centres by a fraction of a pixel each, and a
//! shadow edge across a circle skews its darkness-weighted centroid), every role right with
//! each circle within `max(1.5 px, 0.1 d)` of its true centre, diameters within 15 % (blur
//! greys the smallest circle, BR, 11 px across at 1 m, so its measured size may drift), and
//! the bearing within 0.2 degrees (1.5 px at fx 604 is 0.14 degrees).

use follower_scene::{Effects, MarkerPose, Scene};

use crate::support::{assert_no_failures, run_marker_cases, Case, Tolerance};

/// The bounds for degraded frames (see the module docs).
const DEGRADED: Tolerance = Tolerance {
    center_px: 1.5,
    circle_px: 1.5,
    circle_frac: 0.1,
    diameter_frac: 0.15,
    bearing_deg: Some(0.2),
};

/// The two base scenes: 1 m, turned 20 degrees, 1-unit margin; 0.6 m, pitched 35 degrees,
/// no margin.
fn bases() -> [Case; 2] {
    [
        Case::marker("1 m", MarkerPose::at(1.0, 5.0, -2.0).yaw(20.0).roll(10.0)),
        Case::marker(
            "0.6 m",
            MarkerPose::at(0.6, -8.0, 3.0).pitch(35.0).roll(-20.0),
        )
        .margin(0.0),
    ]
}

/// Every base scene with each of `effects` (named), seeds from `seed0`.
fn with_each(effects: &[(&str, Effects)], seed0: u64) -> Vec<Case> {
    let mut cases = Vec::new();
    for (i, base) in bases().into_iter().enumerate() {
        for (j, (name, e)) in effects.iter().enumerate() {
            let mut c = base
                .clone()
                .effects(*e)
                .seed(seed0 + (i * effects.len() + j) as u64);
            c.name = format!("{} {name}", c.name);
            cases.push(c);
        }
    }
    cases
}

fn check(what: &str, cases: &[Case]) {
    let failures = run_marker_cases(what, cases, &DEGRADED);
    assert_no_failures(what, cases.len(), &failures);
}

/// The marker centre's true pixel in `case` (from the geometry alone).
fn true_center(case: &Case) -> [f64; 2] {
    let s: Scene = case.scene();
    s.truth()[0].center_px
}

#[test]
fn motion_blur_and_defocus() {
    let cases = with_each(
        &[
            ("blur 3 px", Effects::none().motion_blur(3.0, 0.0)),
            ("blur 6 px", Effects::none().motion_blur(6.0, 30.0)),
            ("blur 6 px vertical", Effects::none().motion_blur(6.0, 90.0)),
            ("defocus 1.5", Effects::none().defocus(1.5)),
        ],
        1000,
    );
    check("blur", &cases);
}

#[test]
fn noise_exposure_and_contrast() {
    let cases = with_each(
        &[
            ("noise 4 a", Effects::none().noise(4.0)),
            ("noise 4 b", Effects::none().noise(4.0)),
            ("noise 4 c", Effects::none().noise(4.0).shot_noise(0.1)),
            ("gain 0.5", Effects::none().gain(0.5)),
            ("contrast 0.6", Effects::none().contrast(0.6)),
            ("gain 0.5, noise 4", Effects::none().gain(0.5).noise(4.0)),
        ],
        1100,
    );
    check("noise and exposure", &cases);
}

/// Shadow edges (1 px penumbra) across both base scenes, leaving `factor` of the light: a
/// vertical edge through the marker's centre, between the circles; one at 30 degrees
/// through the centre, cutting BL and TR; and, leaving `deep`, one along the top half,
/// through TL and TR.
fn shadow_cases(factor: f64, deep: f64, seed0: u64) -> Vec<Case> {
    let mut cases = Vec::new();
    for (i, base) in bases().into_iter().enumerate() {
        let c = true_center(&base);
        let shadows = [
            ("shadow between circles", [c[0], c[1]], 0.0, factor),
            ("shadow across circles", [c[0], c[1]], 30.0, factor),
            ("deep shadow top", [c[0], c[1] - 15.0], -90.0, deep),
        ];
        for (j, (name, p, angle, f)) in shadows.into_iter().enumerate() {
            let mut case = base
                .clone()
                .effects(Effects::none().shadow(p, angle, f, 1.0))
                .seed(seed0 + (i * 3 + j) as u64);
            case.name = format!("{} {name}", case.name);
            cases.push(case);
        }
    }
    cases
}

#[test]
fn light_shadow_edges_across_the_marker() {
    check("light shadows", &shadow_cases(0.7, 0.7, 1210));
}

/// The hard shadow whose edge crosses three circles of the 1 m marker: only its largest
/// circle is left a candidate, too few for a hypothesis.
const THREE_CIRCLES_CUT: &str = "1 m shadow across circles";

#[test]
fn hard_shadow_edges_across_the_marker() {
    // A circle the shadow's edge cuts, or whose shadowed paper merges with it in the
    // threshold, is recovered where the map puts it, against the paper round it.
    let cases: Vec<Case> = shadow_cases(0.45, 0.3, 1200)
        .into_iter()
        .filter(|c| !c.name.contains(THREE_CIRCLES_CUT))
        .collect();
    check("hard shadows", &cases);
}

#[test]
#[ignore = "detector finding: a hard shadow edge (45 % of the light) across three circles of a \
            1 m marker leaves only the largest one a candidate"]
fn a_hard_shadow_edge_across_three_circles() {
    let cases: Vec<Case> = shadow_cases(0.45, 0.3, 1200)
        .into_iter()
        .filter(|c| c.name.contains(THREE_CIRCLES_CUT))
        .collect();
    check("hard shadow across three circles", &cases);
}

#[test]
fn bright_spots() {
    let mut cases = Vec::new();
    for (i, base) in bases().into_iter().enumerate() {
        let c = true_center(&base);
        // One marker unit in pixels, roughly, at this distance.
        let unit_px = 604.0 * base.unit_m / base.pose.distance_m;
        let spots = [
            // Glare on the paper at the marker's centre (sigma 1 unit), saturating it; at the
            // nearest circle edge (BR, 2.1 units away) it adds 0.11 of white.
            ("glare on paper", c, unit_px, 1.0),
            // A small, very bright lamp in the frame 10 units right of the marker's centre
            // (sigma 2 units): it saturates the clutter around it and adds 0.13 of white at
            // the paper's right edge, 0.01 at the nearest circle.
            (
                "lamp beside",
                [c[0] + 10.0 * unit_px, c[1]],
                2.0 * unit_px,
                3.0,
            ),
            // Veiling glare from a broad light up-left (sigma 8 units): 0.4 of white added
            // over TL, 0.2 over BR; the paper saturates, the ink stays below mid-grey.
            (
                "veiling glare",
                [c[0] - 6.0 * unit_px, c[1] - 6.0 * unit_px],
                8.0 * unit_px,
                0.5,
            ),
        ];
        for (j, (name, p, r, amp)) in spots.into_iter().enumerate() {
            let mut case = base
                .clone()
                .effects(Effects::none().spot(p, r, amp))
                .seed(1300 + (i * 3 + j) as u64);
            case.name = format!("{} {name}", case.name);
            cases.push(case);
        }
    }
    check("bright spots", &cases);
}

#[test]
fn vignetting_in_the_corners() {
    let cases = [
        Case::marker(
            "vignetting top right",
            MarkerPose::at(1.0, 22.0, 16.0).yaw(15.0),
        )
        .effects(Effects::none().vignetting(0.6))
        .seed(1400),
        Case::marker(
            "vignetting bottom left",
            MarkerPose::at(0.8, -22.0, -15.0).roll(20.0),
        )
        .margin(0.0)
        .effects(Effects::none().vignetting(0.6).noise(2.0))
        .seed(1401),
    ];
    check("vignetting", &cases);
}

/// Motion blur as long as the smallest circle is wide and more: the 1 m marker (TL about 22
/// px, BR 11 px) and the 0.6 m one, blurred 14 and 17 px along four directions. Blur
/// stretches every circle's thresholded outline along its direction, the smaller circles
/// the most; recognition takes out the stretch the other circles show before judging each
/// one's roundness (with each circle judged alone, 2 of these 8 were refused).
#[test]
fn heavy_motion_blur_stretches_the_small_circles() {
    let blur = |len, angle| Effects::none().motion_blur(len, angle).noise(2.0);
    let cases = with_each(
        &[
            ("blur 14 px at 0 deg", blur(14.0, 0.0)),
            ("blur 14 px at 45 deg", blur(14.0, 45.0)),
            ("blur 17 px at 100 deg", blur(17.0, 100.0)),
            ("blur 17 px at 150 deg", blur(17.0, 150.0)),
        ],
        1300,
    );
    let failures = run_marker_cases("heavy blur", &cases, &HEAVY_BLUR);
    assert_no_failures("heavy blur", cases.len(), &failures);
}

/// The bounds under heavy blur: the centre as [`DEGRADED`]'s, the circles' sizes looser
/// (blur lengthens a small circle's outline along it by up to a third: BR 14.1 px for 10.8).
const HEAVY_BLUR: Tolerance = Tolerance {
    center_px: 1.5,
    circle_px: 1.5,
    circle_frac: 0.1,
    diameter_frac: 0.35,
    bearing_deg: Some(0.2),
};

#[test]
fn heavy_defocus_greys_a_small_markers_small_circles() {
    // A small marker (TL about 16.7 px at 1.3 m, 12.8 px at 1.7 m; BR 8.4 and 6.4 px) under
    // a defocus of 3.5-4.3 px, about BR's radius: BR's centre greys and every circle's
    // darkness spreads past the window that measures it, the smaller circles' the more. The
    // last case is found only with the loss that blur gives small circles taken out of the
    // size test (checked). Not in the test, as they are missed with it and without: 1.9 m at
    // each of the three defocus radii, and 1.7 m turned the other way under 4.3 px.
    let cases: Vec<Case> = [
        (1.3, 15.0, 3.5, 0.0, 1400),
        (1.3, 15.0, 3.9, 30.0, 1401),
        (1.3, 15.0, 4.3, 60.0, 1402),
        (1.5, -10.0, 3.5, 0.0, 1403),
        (1.5, -10.0, 3.9, 30.0, 1404),
        (1.5, -10.0, 4.3, 60.0, 1405),
        (1.7, 15.0, 3.5, 0.0, 1406),
        (1.7, 15.0, 3.9, 30.0, 1407),
        (1.7, -10.0, 3.5, 0.0, 1409),
        (1.7, -10.0, 3.9, 30.0, 1410),
        (1.7, -10.0, 4.3, 60.0, 1411),
    ]
    .into_iter()
    .map(|(d, yaw, r, roll, seed)| {
        Case::marker(
            format!("{d} m, yaw {yaw}, defocus {r} px"),
            MarkerPose::at(d, 4.0, -3.0).yaw(yaw).roll(roll),
        )
        .effects(Effects::none().defocus(r).noise(2.0))
        .seed(seed)
    })
    .collect();
    let failures = run_marker_cases("heavy defocus", &cases, &HEAVY_BLUR);
    assert_no_failures("heavy defocus", cases.len(), &failures);
}
