//! A sweep of random rendered scenes: how often the detector finds the marker, by condition,
//! and whether it raises false alarms on decoys.
//!
//! ```sh
//! cargo run --release -p follower --example sweep -- 400          # 400 scenes, seed 12345
//! cargo run --release -p follower --example sweep -- 400 7 misses # another seed; list misses
//! ```
//!
//! Three scenes in four hold the marker, at a random pose (0.25..3 m for the 96 mm print,
//! twice that for a 0.2 m print; bearing +-20, elevation +-12, yaw +-60, pitch +-30, roll +-20
//! degrees) over clutter, with random degradations (motion blur up to 12 px in 40% of scenes,
//! defocus up to 3 px in 30%, gain 0.5..1.5, contrast 0.6..1.1, noise, vignetting, a shadow
//! edge in 20%) and a random paper margin (none in half the scenes). The fourth holds a decoy
//! instead: a mirrored marker, four equal circles, 1:1:2:2 diameters, or a dot grid. Only
//! scenes with all four circles in view are scored. A detection counts when its centre is
//! within max(3 px, 0.25 x the TL diameter) of the truth, as in the evaluation set's scorer.

use std::collections::BTreeMap;

use follower_detector::{Detector, DetectorConfig, GrayView};
use follower_scene::{Background, Effects, MarkerPose, PlacedTarget, Scene, Target};
use rand::{Rng, SeedableRng};

fn main() {
    let mut args = std::env::args().skip(1);
    let n: u64 = args.next().and_then(|v| v.parse().ok()).unwrap_or(200);
    let seed: u64 = args.next().and_then(|v| v.parse().ok()).unwrap_or(12345);
    let list_misses = args.next().is_some_and(|v| v == "misses");
    let Ok(mut det) = Detector::new(DetectorConfig::default()) else {
        eprintln!("error: the default detector settings do not validate");
        std::process::exit(2);
    };
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let (mut tp, mut missed, mut fp, mut negatives) = (0u32, 0u32, 0u32, 0u32);
    let mut bins = BTreeMap::<String, (u32, u32)>::new();
    let mut errors = Vec::new();
    for i in 0..n {
        let size = if rng.gen_bool(0.7) { 0.096 } else { 0.2 };
        let d = rng.gen_range(0.25..3.0) * if size > 0.1 { 2.0 } else { 1.0 };
        let pose = MarkerPose::at(d, rng.gen_range(-20.0..20.0), rng.gen_range(-12.0..12.0))
            .yaw(rng.gen_range(-60.0..60.0))
            .pitch(rng.gen_range(-30.0..30.0))
            .roll(rng.gen_range(-20.0..20.0));
        let blur = if rng.gen_bool(0.4) {
            rng.gen_range(0.0..12.0)
        } else {
            0.0
        };
        let defocus = if rng.gen_bool(0.3) {
            rng.gen_range(0.0..3.0)
        } else {
            0.0
        };
        let margin = if rng.gen_bool(0.5) {
            0.0
        } else {
            rng.gen_range(0.3..2.0)
        };
        let mut effects = Effects::none()
            .gain(rng.gen_range(0.5..1.5))
            .contrast(rng.gen_range(0.6..1.1))
            .noise(rng.gen_range(0.5..6.0))
            .defocus(defocus)
            .vignetting(rng.gen_range(0.0..0.5));
        if blur > 0.0 {
            effects = effects.motion_blur(blur, rng.gen_range(0.0..180.0));
        }
        if rng.gen_bool(0.2) {
            effects = effects.shadow(
                [rng.gen_range(100.0..540.0), 240.0],
                rng.gen_range(0.0..180.0),
                rng.gen_range(0.3..0.7),
                2.0,
            );
        }
        let present = i % 4 != 3;
        let target = if present {
            Target::marker()
        } else {
            match rng.gen_range(0..4) {
                0 => Target::mirrored_marker(),
                1 => Target::equal_square(),
                2 => Target::ratios(&[2.0, 2.0, 1.0, 1.0]),
                _ => Target::dot_grid(4, 4, 2.0, 1.2),
            }
        };
        let frame = Scene::default()
            .with_background(Background::Clutter {
                density: rng.gen_range(0.5..2.0),
            })
            .with_effects(effects)
            .with_seed(i)
            .with_target(PlacedTarget::new(
                target.with_margin(margin),
                pose,
                size / 8.0,
            ))
            .render();
        let Ok(view) = GrayView::new(&frame.image.data, frame.image.width, frame.image.height)
        else {
            continue;
        };
        let got = det.detect(&view);
        if !present {
            negatives += 1;
            if got.is_some() {
                fp += 1;
                println!("false alarm: scene {i}");
            }
            continue;
        }
        let Some(truth) = frame.marker() else {
            continue;
        };
        if !truth.circles.iter().all(|c| c.visible) {
            continue;
        }
        let tl = truth.circles[0].diameter_px;
        let ok = got.is_some_and(|g| {
            let e =
                (g.center_px[0] - truth.center_px[0]).hypot(g.center_px[1] - truth.center_px[1]);
            errors.push(e);
            e <= (0.25 * tl).max(3.0)
        });
        if ok {
            tp += 1;
        } else {
            missed += 1;
            if list_misses {
                println!(
                    "miss: scene {i} d {d:.2} m, TL {tl:.1} px, tilt {:.0} deg, blur {blur:.1} px, \
                     defocus {defocus:.1} px, margin {margin:.2}",
                    truth.tilt_deg
                );
            }
        }
        for key in [
            format!(
                "blur {:>2}..{:<2} px",
                (blur / 3.0).floor() * 3.0,
                (blur / 3.0).floor() * 3.0 + 3.0
            ),
            match ((tl / 10.0).floor() as i32 * 10).min(60) {
                60 => "TL 60+ px".to_string(),
                lo => format!("TL {lo:>2}..{:<2} px", lo + 10),
            },
            format!(
                "tilt {:>2}..{:<2} deg",
                (truth.tilt_deg / 15.0).floor() * 15.0,
                (truth.tilt_deg / 15.0).floor() * 15.0 + 15.0
            ),
        ] {
            let e = bins.entry(key).or_default();
            e.1 += 1;
            e.0 += u32::from(ok);
        }
    }
    errors.sort_by(f64::total_cmp);
    let total = tp + missed;
    println!(
        "found {tp} of {total} markers ({:.1}%), false alarms {fp} of {negatives} decoys, median centre error {:.3} px",
        100.0 * f64::from(tp) / f64::from(total.max(1)),
        errors.get(errors.len() / 2).copied().unwrap_or(f64::NAN)
    );
    for (k, (found, of)) in bins {
        println!("  {k}: {found}/{of}");
    }
}
