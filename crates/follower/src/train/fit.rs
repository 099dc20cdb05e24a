//! Harvesting, fitting and scoring for `follower train` (feature `train`: linfa-svm).

use anyhow::Context;
use follower_detector::classifier::{
    features, svm_decision, Classifier, Model, FEATURES, MAX_SVMS,
};
use follower_detector::{Backend, Detector, DetectorConfig};
use follower_scene::{
    Background, Effects, MarkerPose, PlacedTarget, RoundKind, RoundShape, Scene, Target,
};
use linfa::prelude::*;
use linfa_svm::Svm;
use ndarray::{Array1, Array2};
use rand::{Rng, SeedableRng};

use crate::compare::on_circle_at as on;
use crate::error::CliError;

/// Size subclasses (upper diameter bounds, px) of the positives.
pub const SUBCLASS_BOUNDS: [f64; 3] = [10.0, 20.0, 35.0];

/// One labelled feature vector.
struct Sample {
    f: [f32; FEATURES],
    label: u8,
}

fn subclass(d: f64) -> u8 {
    1 + SUBCLASS_BOUNDS.iter().filter(|&&b| d >= b).count() as u8
}

/// A random room (clutter, lighting, camera degradations) and a marker placed in it: the
/// ranges cover what the product meets (tilts to 60 degrees, motion blur to 15 px, defocus,
/// noise, exposure and contrast changes, grey paper, light spots).
fn random_scene(rng: &mut rand_pcg::Pcg64, seed: u64) -> (Scene, PlacedTarget) {
    let pose = MarkerPose::at(
        rng.gen_range(0.3..3.0),
        rng.gen_range(-22.0..22.0),
        rng.gen_range(-14.0..14.0),
    )
    .yaw(rng.gen_range(-55.0..55.0))
    .pitch(rng.gen_range(-45.0..45.0))
    .roll(rng.gen_range(-180.0..180.0));
    let mut effects = Effects::none()
        .noise(rng.gen_range(0.0..5.0))
        .shot_noise(rng.gen_range(0.0..0.35))
        .vignetting(rng.gen_range(0.0..0.6))
        .gain(rng.gen_range(0.35..2.5))
        .contrast(rng.gen_range(0.55..1.25))
        .offset(rng.gen_range(-23.0..21.0));
    if rng.gen_bool(0.4) {
        effects = effects.motion_blur(rng.gen_range(0.0..15.0), rng.gen_range(0.0..180.0));
    }
    if rng.gen_bool(0.3) {
        effects = effects.defocus(rng.gen_range(0.0..3.5));
    }
    if rng.gen_bool(0.5) {
        effects = effects.sharpen(rng.gen_range(0.0..0.9));
    }
    if rng.gen_bool(0.4) {
        effects = effects.gradient(rng.gen_range(0.0..0.8), rng.gen_range(0.0..360.0));
    }
    if rng.gen_bool(0.3) {
        effects = effects.spot(
            [rng.gen_range(0.0..640.0), rng.gen_range(0.0..480.0)],
            rng.gen_range(30.0..200.0),
            rng.gen_range(-0.6..0.7),
        );
    }
    let paper = rng.gen_range(0.52..0.93);
    let ink = paper * rng.gen_range(0.03..0.12);
    let room = Scene::default()
        .with_background(Background::Clutter {
            density: rng.gen_range(0.3..3.0),
        })
        .with_effects(effects)
        .with_seed(seed);
    let target = PlacedTarget::new(
        Target::marker()
            .with_margin(rng.gen_range(0.0..1.5))
            .with_paper(paper)
            .with_ink(ink),
        pose,
        0.096 / 8.0,
    );
    (room, target)
}

/// The label of a candidate at `c` of a marker-free render whose clutter drew `round`:
/// on a single dark dot, a circle of the dot's size subclass; within the larger semi-axis
/// of any other round shape's centre (an ellipse, a disc of a black blob), `None` (left out: it may or may not look round);
/// anything else is a non-circle (rectangle corners, ring and line pieces, texture).
fn clutter_label(c: [f64; 2], round: &[RoundShape]) -> Option<u8> {
    let mut label = Some(0);
    for r in round {
        let a = r.semi_axes_px[0];
        let d = (r.center_px[0] - c[0]).hypot(r.center_px[1] - c[1]);
        match r.kind {
            RoundKind::Dot if on(c, r.center_px, 2.0 * a) => {
                // A later shape may have covered part of it: only a clean hit counts.
                label = label.map(|l| if l == 0 { subclass(2.0 * a) } else { l });
            }
            _ if d <= a.max(2.0) => return None,
            _ => {}
        }
    }
    label
}

/// Renders `n` scenes with the marker and `n` without from `seed`, and labels the candidates
/// of both backends: on a visible marker circle, its size subclass; in the marker-free
/// render, by [`clutter_label`] (candidates of the marked render off the marker are left
/// out: the marker-free twin holds the same clutter).
fn harvest(n: u32, seed: u64) -> Result<Vec<Sample>, CliError> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut dets = Vec::new();
    for backend in [Backend::ConnectedComponents, Backend::Hough] {
        dets.push(
            Detector::new(DetectorConfig {
                backend,
                ..DetectorConfig::default()
            })
            .map_err(CliError::usage)?,
        );
    }
    let mut out = Vec::new();
    for i in 0..n {
        let (room, target) =
            random_scene(&mut rng, seed.wrapping_mul(1000).wrapping_add(u64::from(i)));
        let round = room.background_round_shapes();
        let with = room.clone().with_target(target).render();
        let without = room.render();
        for det in &mut dets {
            for (frame, marked) in [(&with, true), (&without, false)] {
                let view = frame.image.view();
                det.detect(&view);
                for c in det.candidates() {
                    let mut f = [0.0; FEATURES];
                    if features(&view, c, &mut f).is_none() {
                        continue;
                    }
                    let label = if marked {
                        let hit = frame.marker().and_then(|t| {
                            t.circles
                                .iter()
                                .find(|tc| tc.visible && on(c.center, tc.center_px, tc.diameter_px))
                        });
                        match hit {
                            Some(tc) => subclass(tc.diameter_px),
                            None => continue,
                        }
                    } else {
                        match clutter_label(c.center, &round) {
                            Some(l) => l,
                            None => continue,
                        }
                    };
                    out.push(Sample { f, label });
                }
            }
        }
    }
    Ok(out)
}

/// One-vs-rest linear SVM for `positive(label)`: (weights, bias) of its decision function.
fn fit_svm(samples: &[Sample], positive: impl Fn(u8) -> bool) -> anyhow::Result<Vec<f32>> {
    let n = samples.len();
    let mut x = Array2::<f64>::zeros((n, FEATURES));
    let mut y = Array1::<bool>::from_elem(n, false);
    for (i, s) in samples.iter().enumerate() {
        for (j, v) in s.f.iter().enumerate() {
            x[[i, j]] = f64::from(*v);
        }
        y[i] = positive(s.label);
    }
    let ds = Dataset::new(x, y);
    let model = Svm::<f64, bool>::params()
        .linear_kernel()
        .pos_neg_weights(1.0, 1.0)
        .fit(&ds)
        .context("fitting a linear SVM")?;
    // The decision function is linear: its value at 0 is the bias, and its change along
    // each unit vector a weight.
    let zero = Array1::<f64>::zeros(FEATURES);
    let bias = model.weighted_sum(&zero) - model.rho;
    let mut w = Vec::with_capacity(FEATURES + 1);
    for j in 0..FEATURES {
        let mut e = Array1::<f64>::zeros(FEATURES);
        e[j] = 1.0;
        w.push((model.weighted_sum(&e) - model.rho - bias) as f32);
    }
    w.push(bias as f32);
    Ok(w)
}

/// Keeps at most `per_class` samples of each label (deterministically, evenly spread).
fn balance(samples: Vec<Sample>, per_class: usize) -> Vec<Sample> {
    let mut counts = [0usize; MAX_SVMS];
    for s in &samples {
        counts[usize::from(s.label)] += 1;
    }
    let mut seen = [0usize; MAX_SVMS];
    samples
        .into_iter()
        .filter(|s| {
            let l = usize::from(s.label);
            seen[l] += 1;
            let stride = counts[l].div_ceil(per_class).max(1);
            (seen[l] - 1) % stride == 0
        })
        .collect()
}

/// Runs `follower train`.
pub fn run(args: &super::TrainArgs) -> Result<(), CliError> {
    let started = std::time::Instant::now();
    let train = balance(harvest(args.scenes, args.seed)?, args.per_class as usize);
    let valid = harvest(args.scenes / 2, args.seed.wrapping_add(1))?;
    // Labels 0 (non-circle) and 1..=4 (size subclasses): one SVM each.
    let classes = SUBCLASS_BOUNDS.len() as u8 + 2;
    eprintln!(
        "training on {} candidates ({} circles), validating on {}",
        train.len(),
        train.iter().filter(|s| s.label != 0).count(),
        valid.len()
    );
    let mut weights = Vec::new();
    for class in 0..classes {
        weights.extend(fit_svm(&train, |l| l == class)?);
    }
    let svms = weights.len() / (FEATURES + 1);
    let combined = fit_svm(&train, |l| l != 0)?;
    let vectors: Vec<f32> = train
        .iter()
        .flat_map(|s| {
            weights
                .chunks_exact(FEATURES + 1)
                .map(|w| svm_decision(w, &s.f))
        })
        .collect();
    let k = args.k as usize;
    let mut model = Model {
        svms,
        k,
        min_votes: k / 2 + 1,
        weights: weights.clone(),
        vectors,
        labels: train.iter().map(|s| s.label).collect(),
    };
    model.validate().map_err(|e| CliError::Runtime(e.into()))?;
    // The operating point: the most circle votes that still keep `--recall` of the
    // validation circles (the stage must not cost true detections).
    let probe = Classifier::new(model.clone());
    let mut hist = vec![0usize; k + 1];
    for s in valid.iter().filter(|s| s.label != 0) {
        hist[probe.circle_votes(&s.f)] += 1;
    }
    let circles: usize = hist.iter().sum();
    model.min_votes = (1..=k)
        .rev()
        .find(|&v| hist[v..].iter().sum::<usize>() as f64 >= args.recall * circles as f64)
        .unwrap_or(1);
    let classifier = Classifier::new(model.clone());
    let recall = |set: &[Sample], circle: bool| {
        let of: Vec<&Sample> = set.iter().filter(|s| (s.label != 0) == circle).collect();
        let right = of
            .iter()
            .filter(|s| classifier.classify_features(&s.f) == circle)
            .count();
        100.0 * right as f64 / of.len().max(1) as f64
    };
    let accuracy = |set: &[Sample]| {
        let (mut knn, mut one, mut vote) = (0usize, 0usize, 0usize);
        for s in set {
            let truth = s.label != 0;
            knn += usize::from(classifier.classify_features(&s.f) == truth);
            one += usize::from((svm_decision(&combined, &s.f) > 0.0) == truth);
            let mut d = [0.0f32; MAX_SVMS];
            classifier.decisions(&s.f, &mut d);
            let best = (0..svms)
                .max_by(|&a, &b| d[a].total_cmp(&d[b]))
                .unwrap_or(0);
            vote += usize::from((best != 0) == truth);
        }
        let pct = |c: usize| 100.0 * c as f64 / set.len().max(1) as f64;
        (pct(knn), pct(one), pct(vote))
    };
    let (tk, to, tv) = accuracy(&train);
    let (vk, vo, vv) = accuracy(&valid);
    crate::output::print_line("| method | training accuracy | validation accuracy |")?;
    crate::output::print_line("|---|---|---|")?;
    crate::output::print_line(&format!(
        "| {svms} SVMs + {k}-NN (circle if >= {} of {k} votes) | {tk:.1}% | {vk:.1}% |",
        model.min_votes
    ))?;
    crate::output::print_line(&format!("| one combined SVM | {to:.1}% | {vo:.1}% |"))?;
    crate::output::print_line(&format!("| SVM voting | {tv:.1}% | {vv:.1}% |"))?;
    crate::output::print_line("")?;
    crate::output::print_line(&format!(
        "SVM + k-NN at the operating point: circles kept {:.1}% (training) / {:.1}% \
         (validation), non-circles removed {:.1}% / {:.1}%; model: {} training vectors, \
         trained in {:.0} s",
        recall(&train, true),
        recall(&valid, true),
        recall(&train, false),
        recall(&valid, false),
        model.labels.len(),
        started.elapsed().as_secs_f64()
    ))?;
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating {}", dir.display()))
            .map_err(CliError::Runtime)?;
    }
    std::fs::write(&args.out, model.to_bytes())
        .with_context(|| format!("writing {}", args.out.display()))
        .map_err(CliError::Runtime)?;
    eprintln!("model written to {}", args.out.display());
    Ok(())
}
