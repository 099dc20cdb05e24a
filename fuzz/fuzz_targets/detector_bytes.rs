//! The detector on frames of arbitrary size, stride and content, through the daemon's
//! perception (`Perception::look`: the search window first when there is one, then the whole
//! frame, then the pose), with either backend, with or without the classifier.
//!
//! Input: flags (`follower_fuzz::detector_config`; bit 1 the classifier, bit 7 a search
//! window), tuning, width and height (u16 each), row padding, the window (four u16), then
//! the pixels, repeated to fill the frame. Frames are capped at 2^12 pixels, except that a
//! side over the detector's limit (16384) is tried with a short other side.
#![no_main]

use follower_control::Region;
use follower_detector::GrayView;
use follower_fuzz::Bytes;
use libfuzzer_sys::fuzz_target;

/// Most pixels (stride included) a frame may have: small frames keep the target fast.
const MAX_AREA: usize = 1 << 12;
/// Most pixels of a frame with a side over the detector's limit (16384 x 16 fits).
const MAX_AREA_OVER_LIMIT: usize = 1 << 18;

fuzz_target!(|data: &[u8]| {
    let mut r = Bytes::new(data);
    let flags = r.u8();
    let tuning = r.u8();
    let width = usize::from(r.u16());
    let height = usize::from(r.u16());
    let pad = usize::from(r.u8() & 15);
    let window = [r.u16(), r.u16(), r.u16(), r.u16()].map(usize::from);
    let pixels = r.rest();
    let stride = width + pad;
    let over_limit = width.max(height) > follower_detector::MAX_SIDE;
    let cap = if over_limit {
        MAX_AREA_OVER_LIMIT
    } else {
        MAX_AREA
    };
    if stride == 0 || stride.saturating_mul(height) > cap {
        return;
    }
    let len = stride * height;
    let buf: Vec<u8> = if pixels.is_empty() {
        vec![0; len]
    } else {
        pixels.iter().copied().cycle().take(len).collect()
    };
    let Ok(view) = GrayView::with_stride(&buf, width, height, stride) else {
        return;
    };
    let Some(mut perception) = follower_fuzz::perception(flags, tuning) else {
        return;
    };
    let region = (flags & 0x80 != 0).then(|| Region {
        x: window[0],
        y: window[1],
        width: window[2],
        height: window[3],
    });
    let _ = perception.look(&view, region);
    // Buffers grown for this frame, reused on a smaller one (half the rows).
    if let Ok(half) = GrayView::with_stride(&buf, width, height / 2, stride) {
        let _ = perception.look(&half, None);
    }
});
