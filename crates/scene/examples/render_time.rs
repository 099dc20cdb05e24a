//! Times the renderer on typical 640 x 480 frames (run with `--release`).
//!
//! `cargo run --release -p follower-scene --example render_time`

use std::time::Instant;

use follower_scene::{Background, Effects, MarkerPose, Scene};

fn time(name: &str, scene: &Scene) {
    let _ = scene.render();
    let n = 20;
    let mut best = f64::INFINITY;
    let mut total = 0.0;
    for _ in 0..n {
        let t = Instant::now();
        let r = scene.render();
        let ms = t.elapsed().as_secs_f64() * 1e3;
        std::hint::black_box(r);
        best = best.min(ms);
        total += ms;
    }
    println!(
        "{name:<40} mean {:6.1} ms  best {:6.1} ms",
        total / n as f64,
        best
    );
}

fn main() {
    let pose = MarkerPose::at(1.0, 10.0, 0.0).yaw(40.0);
    let base = Scene::default().with_marker(pose, 0.096).with_seed(1);
    time("flat, no effects", &base);
    let clutter = base
        .clone()
        .with_background(Background::Clutter { density: 1.0 });
    time("clutter, no effects", &clutter);
    time(
        "clutter, 3 px motion blur",
        &clutter
            .clone()
            .with_effects(Effects::none().motion_blur(3.0, 0.0)),
    );
    time(
        "clutter, typical + blur + shadow + spot",
        &clutter.clone().with_effects(
            Effects::typical()
                .motion_blur(3.0, 30.0)
                .defocus(1.5)
                .shadow([320.0, 0.0], 20.0, 0.5, 3.0)
                .spot([200.0, 150.0], 60.0, 0.3)
                .gradient(0.2, 45.0)
                .sharpen(0.3),
        ),
    );
    time(
        "marker at 0.25 m filling the frame",
        &Scene::default()
            .with_background(Background::Clutter { density: 1.0 })
            .with_marker(MarkerPose::facing(0.25).yaw(30.0), 0.096),
    );
    time(
        "clutter density 3, defocus 6",
        &base
            .clone()
            .with_background(Background::Clutter { density: 3.0 })
            .with_effects(Effects::typical().defocus(6.0)),
    );
}
