//! Detector robustness: `detect` never panics and stays sane whatever the frame's size or
//! content (empty, one pixel, one row or column, just under and at the 8 x 8 minimum, long
//! strips, a 4000 x 3000 frame, all black, all white, checkerboards, noise), and reads
//! stride-padded and cropped views (`GrayView::with_stride`) exactly like packed ones.
//! Property tests (fixed seed) run random small frames, raw bytes and random discs, through
//! one reused detector and a fresh one: same answer, so no state leaks between frames of
//! different sizes.

use std::cell::RefCell;

use follower_detector::{Detection, Detector, GrayView};
use follower_scene::MarkerPose;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

use crate::support::{detector, dist, Case};

/// SplitMix64: a tiny deterministic generator for test content.
struct Mix(u64);

impl Mix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn byte(&mut self) -> u8 {
        (self.next() >> 56) as u8
    }
}

/// Frame contents by name.
#[derive(Clone, Copy, Debug)]
enum Fill {
    Black,
    White,
    Grey,
    /// Squares of this many pixels.
    Checker(usize),
    /// Uniform random bytes from this seed.
    Noise(u64),
}

fn fill(w: usize, h: usize, f: Fill) -> Vec<u8> {
    let n = w * h;
    match f {
        Fill::Black => vec![0; n],
        Fill::White => vec![255; n],
        Fill::Grey => vec![128; n],
        Fill::Checker(s) => (0..n)
            .map(|i| {
                if ((i % w) / s + (i / w) / s) % 2 == 0 {
                    20
                } else {
                    235
                }
            })
            .collect(),
        Fill::Noise(seed) => {
            let mut r = Mix(seed);
            (0..n).map(|_| r.byte()).collect()
        }
    }
}

/// A detection is sane: 2..=4 circles, finite numbers, confidence in 0..=1, every circle
/// centre within the frame.
fn assert_sane(det: &Detection, w: usize, h: usize, what: &str) {
    assert!((2..=4).contains(&det.count()), "{what}: {det:?}");
    assert!(
        (0.0..=1.0).contains(&det.confidence) && det.residual_px.is_finite(),
        "{what}: {det:?}"
    );
    assert!(
        det.center_px.iter().all(|v| v.is_finite()),
        "{what}: {det:?}"
    );
    for c in det.seen() {
        let [x, y] = c.center;
        assert!(
            x >= -0.5 && y >= -0.5 && x <= w as f64 - 0.5 && y <= h as f64 - 0.5,
            "{what}: circle outside the frame: {det:?}"
        );
        assert!(
            c.diameter_px.is_finite() && c.diameter_px > 0.0,
            "{what}: {det:?}"
        );
    }
}

#[test]
fn odd_sizes_and_flat_contents_never_panic_and_find_nothing() {
    let sizes = [
        (0, 0),
        (0, 7),
        (7, 0),
        (1, 1),
        (1, 640),
        (640, 1),
        (2, 2),
        (7, 7),
        (7, 8),
        (8, 7),
        (8, 8),
        (9, 9),
        (9, 3000),
        (3000, 9),
        (16, 480),
        (640, 16),
    ];
    let fills = [
        Fill::Black,
        Fill::White,
        Fill::Grey,
        Fill::Checker(1),
        Fill::Checker(3),
        Fill::Noise(7),
    ];
    let mut reused = detector();
    for (w, h) in sizes {
        for f in fills {
            let data = fill(w, h, f);
            let view = GrayView::new(&data, w, h).expect("a packed buffer fits");
            let got = reused.detect(&view);
            let fresh = detector().detect(&view);
            assert_eq!(
                got, fresh,
                "{w}x{h} {f:?}: reused and fresh detectors differ"
            );
            assert!(got.is_none(), "{w}x{h} {f:?}: detected {got:?}");
            if w < 8 || h < 8 {
                assert_eq!(reused.candidates().len(), 0, "{w}x{h} {f:?}");
            }
        }
    }
}

#[test]
fn checkerboards_and_noise_at_full_size_find_nothing() {
    let mut d = detector();
    let (w, h) = (640, 480);
    let fills = [
        Fill::Checker(1),
        Fill::Checker(2),
        Fill::Checker(4),
        Fill::Checker(8),
        Fill::Checker(13),
        Fill::Checker(32),
        Fill::Noise(1),
        Fill::Noise(2),
        Fill::Noise(3),
    ];
    for f in fills {
        let data = fill(w, h, f);
        let got = d.detect(&GrayView::new(&data, w, h).unwrap());
        assert!(got.is_none(), "{f:?}: detected {got:?}");
    }
}

/// Pastes `src` (`sw` x `sh`) into `dst` (row length `dw`) at (`x0`, `y0`).
fn paste(dst: &mut [u8], dw: usize, src: &[u8], sw: usize, sh: usize, x0: usize, y0: usize) {
    for y in 0..sh {
        let d = (y0 + y) * dw + x0;
        dst[d..d + sw].copy_from_slice(&src[y * sw..(y + 1) * sw]);
    }
}

#[test]
fn large_frames() {
    let (w, h) = (4000, 3000);
    let mut d = detector();
    for f in [Fill::Black, Fill::White, Fill::Checker(5)] {
        let data = fill(w, h, f);
        let got = d.detect(&GrayView::new(&data, w, h).unwrap());
        assert!(got.is_none(), "4000x3000 {f:?}: detected {got:?}");
    }
    // A rendered 640 x 480 view of the marker pasted into a noisy 4000 x 3000 frame at
    // (2400, 1600): found where it was put.
    let case = Case::marker(
        "large frame",
        MarkerPose::at(0.8, 6.0, -4.0).yaw(30.0).roll(15.0),
    );
    let frame = case.scene().render();
    let truth = frame.truth[0].center_px;
    let mut data = fill(w, h, Fill::Noise(11));
    let (x0, y0) = (2400, 1600);
    paste(&mut data, w, &frame.image.data, 640, 480, x0, y0);
    let got = d
        .detect(&GrayView::new(&data, w, h).unwrap())
        .unwrap_or_else(|| panic!("not found in the 4000x3000 frame: {}", case.describe()));
    assert_sane(&got, w, h, "large frame");
    let expect = [truth[0] + x0 as f64, truth[1] + y0 as f64];
    assert!(
        dist(got.center_px, expect) < 0.5,
        "{}: centre {:?}, expected {expect:?}",
        case.describe(),
        got.center_px
    );
}

#[test]
fn stride_padded_and_cropped_views_read_like_packed_ones() {
    let case = Case::marker(
        "stride",
        MarkerPose::at(0.9, -7.0, 3.0).pitch(25.0).roll(-35.0),
    )
    .margin(0.0)
    .seed(5);
    let frame = case.scene().render();
    let (w, h) = (frame.image.width, frame.image.height);
    let packed = detector().detect(&frame.image.view());
    let packed = packed.unwrap_or_else(|| panic!("not found: {}", case.describe()));

    // Rows 677 bytes apart, the padding black or white (dark padding read as pixels would
    // make blobs at the right edge), the last row unpadded.
    for pad_value in [0u8, 255] {
        let stride = w + 37;
        let mut data = vec![pad_value; stride * (h - 1) + w];
        for y in 0..h {
            data[y * stride..y * stride + w].copy_from_slice(&frame.image.data[y * w..(y + 1) * w]);
        }
        let view = GrayView::with_stride(&data, w, h, stride).expect("the buffer fits");
        assert_eq!(
            detector().detect(&view),
            Some(packed),
            "padding {pad_value}: the strided view gives another answer"
        );
    }

    // A crop of a larger buffer: the frame inside an 800 x 600 black canvas at (96, 72),
    // viewed without a copy.
    let (cw, x0, y0) = (800, 96, 72);
    let mut canvas = vec![0u8; cw * 600];
    paste(&mut canvas, cw, &frame.image.data, w, h, x0, y0);
    let view = GrayView::with_stride(&canvas[y0 * cw + x0..], w, h, cw).expect("the crop fits");
    assert_eq!(detector().detect(&view), Some(packed), "cropped view");
}

thread_local! {
    /// One detector reused by every property case on this thread.
    static REUSED: RefCell<Detector> = RefCell::new(detector());
}

/// Runs a reused and a fresh detector on `data` viewed as `w` x `h` with `stride`: they
/// must agree, and any detection must be sane.
fn check_frame(data: &[u8], w: usize, h: usize, stride: usize) -> Result<(), TestCaseError> {
    let view = GrayView::with_stride(data, w, h, stride)
        .map_err(|e| TestCaseError::fail(format!("bad test view: {e}")))?;
    let reused = REUSED.with(|d| d.borrow_mut().detect(&view));
    let fresh = detector().detect(&view);
    prop_assert_eq!(reused, fresh);
    if let Some(det) = &reused {
        assert_sane(det, w, h, &format!("{w}x{h} stride {stride}"));
    }
    Ok(())
}

/// Frames of `w` x `h` with `pad` bytes of row padding: `(w, h, stride, bytes)`.
fn raw_frames() -> impl Strategy<Value = (usize, usize, usize, Vec<u8>)> {
    (0usize..40, 0usize..40, 0usize..4).prop_flat_map(|(w, h, pad)| {
        let stride = w + pad;
        let len = if h == 0 { 0 } else { stride * (h - 1) + w };
        (
            Just(w),
            Just(h),
            Just(stride),
            prop::collection::vec(any::<u8>(), len),
        )
    })
}

/// A disc: centre (fractions of the frame), radius in pixels, grey level.
type DiscSpec = (f64, f64, f64, u8);

/// Frames of dark and light discs on a flat level: `(w, h, background, discs)`.
fn disc_frames() -> impl Strategy<Value = (usize, usize, u8, Vec<DiscSpec>)> {
    (
        8usize..120,
        8usize..120,
        any::<u8>(),
        prop::collection::vec((0.0..1.0f64, 0.0..1.0f64, 0.5..30.0f64, any::<u8>()), 0..8),
    )
}

fn draw_discs(w: usize, h: usize, bg: u8, discs: &[DiscSpec]) -> Vec<u8> {
    let mut img = vec![bg; w * h];
    for &(fx, fy, r, level) in discs {
        let (cx, cy) = (fx * w as f64, fy * h as f64);
        for (i, px) in img.iter_mut().enumerate() {
            let (x, y) = ((i % w) as f64, (i / w) as f64);
            if (x - cx).powi(2) + (y - cy).powi(2) <= r * r {
                *px = level;
            }
        }
    }
    img
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 300,
        rng_seed: RngSeed::Fixed(0xF011_0E12),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_small_frames_never_panic((w, h, stride, data) in raw_frames()) {
        check_frame(&data, w, h, stride)?;
    }

    #[test]
    fn random_disc_frames_never_panic((w, h, bg, discs) in disc_frames()) {
        let img = draw_discs(w, h, bg, &discs);
        check_frame(&img, w, h, w)?;
    }
}

/// Square, hex and diamond lattices of equal dots (speaker grilles, perforated sheets)
/// filling the frame, facing the camera and turned: any four neighbours form one cell with
/// paper between them, and small dots can be measured into the marker's ratios, so only
/// the pattern's continuation beyond the four tells them from the marker (the lattice test,
/// and the crowd test for the dots round the paper; 7 of the 54 passed with the lattice test
/// alone).
#[test]
fn dot_lattices_filling_the_frame_give_nothing() {
    use follower_scene::pattern::{Lattice, Pattern};
    use follower_scene::{Background, Camera, Effects, Scene};
    let camera = Camera::default();
    let mut d = detector();
    let mut found = Vec::new();
    let mut n = 0;
    for lattice in Lattice::ALL {
        for pitch_px in [6.0, 8.0, 10.0, 13.0, 16.0, 20.0] {
            for (dot, yaw) in [(0.5, 0.0), (0.74, 25.0), (0.62, -45.0)] {
                let mut pattern = Pattern::facing(&camera, lattice, pitch_px, 1.5);
                pattern.dot = dot;
                pattern.pose = pattern.pose.yaw(yaw).roll(10.0);
                n += 1;
                let frame = Scene::default()
                    .with_background(Background::Pattern {
                        base: Box::new(Background::Flat(0.5)),
                        pattern,
                    })
                    .with_effects(Effects::typical())
                    .with_seed(4000 + n)
                    .render();
                let view = GrayView::new(&frame.image.data, frame.image.width, frame.image.height)
                    .expect("a rendered frame is packed");
                if let Some(got) = d.detect(&view) {
                    found.push(format!(
                        "{} pitch {pitch_px} px dot {dot} yaw {yaw}: {:?} conf {:.2}",
                        lattice.name(),
                        got.center_px,
                        got.confidence
                    ));
                }
            }
        }
    }
    assert!(
        found.is_empty(),
        "{} of {n} lattices detected:\n{}",
        found.len(),
        found.join("\n")
    );
}

/// The lattice test looks for dark dots with bright rings where a pattern would continue: a
/// marker on a plain dark table has dark all round it, which is no dot.
#[test]
fn a_marker_on_a_plain_dark_background_is_found() {
    use follower_scene::{Background, Effects, Scene};
    for (i, level) in [0.03, 0.1, 0.25].into_iter().enumerate() {
        for margin in [0.0, 0.5] {
            let pose = MarkerPose::at(0.8, 5.0, -3.0).yaw(20.0).roll(-10.0);
            let frame = Scene::default()
                .with_background(Background::Flat(level))
                .with_target(follower_scene::PlacedTarget::new(
                    follower_scene::Target::marker().with_margin(margin),
                    pose,
                    0.096 / 8.0,
                ))
                .with_effects(Effects::typical())
                .with_seed(4100 + i as u64)
                .render();
            let view = GrayView::new(&frame.image.data, frame.image.width, frame.image.height)
                .expect("a rendered frame is packed");
            let truth = frame.marker().expect("the marker is in the scene");
            let got = detector().detect(&view);
            assert!(
                got.is_some_and(|g| dist(g.center_px, truth.center_px) < 1.0),
                "background {level} margin {margin}: {got:?}"
            );
        }
    }
}
