//! The live view's cost per streamed frame: a 640 x 480 grey camera frame (the bundled
//! recording's size, rendered by the scene renderer) to the multipart part, at full and at
//! half resolution, and an MJPEG camera's own JPEG forwarded. `cargo bench -p follower-web --bench jpeg`.

use criterion::{criterion_group, criterion_main, Criterion};
use follower_runtime::config::StreamResolution;
use follower_runtime::live::{Overlay, Shot};
use follower_scene::{MarkerPose, Scene};

fn frame() -> Shot {
    let f = Scene::default()
        .with_marker(MarkerPose::at(1.5, 0.1, 0.0), 0.096)
        .render();
    let view = f.image.view();
    let (w, h) = (view.width(), view.height());
    let data = (0..h).flat_map(|y| view.row(y).to_vec()).collect();
    Shot {
        data,
        jpeg: Vec::new(),
        overlay: Overlay {
            width: w,
            height: h,
            ..Overlay::default()
        },
    }
}

fn bench(c: &mut Criterion) {
    let shot = frame();
    assert_eq!((shot.overlay.width, shot.overlay.height), (640, 480));
    for (name, res) in [
        ("part_640x480_full", StreamResolution::Full),
        ("part_640x480_half", StreamResolution::Half),
    ] {
        c.bench_function(name, |b| {
            b.iter(|| follower_web::stream::part(&shot, res).map(|p| p.jpeg_len))
        });
    }
    // An MJPEG camera's frame, forwarded instead of encoded (its JPEG made once here).
    let mut camera = shot.clone();
    camera.jpeg = follower_web::stream::encode_jpeg(&shot.data, 640, 480, 80).unwrap_or_default();
    c.bench_function("part_640x480_forwarded", |b| {
        b.iter(|| follower_web::stream::part(&camera, StreamResolution::Full).map(|p| p.jpeg_len))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
