//! The detector on rendered frames of the marker (`follower_fuzz::rendered_frames`: eight
//! 64 x 48 scenes) with mutated pixels, through the daemon's perception, with either
//! backend, with or without the classifier, with or without a search window around the
//! marker.
//!
//! Input: the scene (byte), flags (`follower_fuzz::detector_config`; bit 1 the classifier,
//! bit 7 a search window), tuning, the window's offset and size (four bytes), then 4-byte
//! edits `[op, position u16, value]`: set a pixel, add to it, a horizontal run of `value`
//! pixels set to black or white, a 4 x 4 block set to `value`.
#![no_main]

use follower_control::Region;
use follower_detector::GrayView;
use follower_fuzz::{rendered_frames, Bytes};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut r = Bytes::new(data);
    let frames = rendered_frames();
    let frame = &frames[usize::from(r.u8()) % frames.len()];
    let flags = r.u8();
    let tuning = r.u8();
    let (dx, dy, ww, wh) = (r.u8() as i8, r.u8() as i8, r.u8(), r.u8());
    let (w, h) = (frame.width, frame.height);
    let mut pixels = frame.data.clone();
    let edits = r.rest();
    for e in edits.chunks_exact(4) {
        let at = usize::from(u16::from_le_bytes([e[1], e[2]])) % pixels.len();
        let value = e[3];
        match e[0] % 4 {
            0 => pixels[at] = value,
            1 => pixels[at] = pixels[at].wrapping_add(value),
            2 => {
                let end = (at + usize::from(value)).min(pixels.len());
                let level = if e[0] & 0x80 != 0 { 255 } else { 0 };
                pixels[at..end].fill(level);
            }
            _ => {
                let (x, y) = (at % w, at / w);
                for row in pixels.chunks_exact_mut(w).skip(y).take(4) {
                    for p in row.iter_mut().skip(x).take(4) {
                        *p = value;
                    }
                }
            }
        }
    }
    let Ok(view) = GrayView::new(&pixels, w, h) else {
        return;
    };
    let Some(mut perception) = follower_fuzz::perception(flags, tuning) else {
        return;
    };
    // A window around the marker, as the tracker would ask, moved and sized by the input.
    let region = (flags & 0x80 != 0).then(|| {
        let side = usize::from(ww) + 1;
        let height = usize::from(wh) + 1;
        let cx = frame.center[0] as i64 + i64::from(dx);
        let cy = frame.center[1] as i64 + i64::from(dy);
        Region {
            x: (cx - side as i64 / 2).clamp(0, w as i64) as usize,
            y: (cy - height as i64 / 2).clamp(0, h as i64) as usize,
            width: side,
            height,
        }
    });
    let _ = perception.look(&view, region);
});
