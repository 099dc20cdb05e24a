//! 3x3 morphological opening on bit-packed binary images.
//!
//! Opening (erosion then dilation with a 3x3 square) removes dark specks and one-pixel
//! bridges, which splits circles that motion blur has joined, while leaving solid blobs
//! almost unchanged. Both steps are separable: a horizontal pass with word shifts (carrying
//! bits across word boundaries), then a vertical pass combining three rows, 64 pixels per
//! instruction. Pixels outside the image count as clear (not dark).
//!
//! ```
//! use follower_detector::morphology::open3x3;
//! use follower_detector::threshold::BitImage;
//! let mut img = BitImage::default();
//! img.reset(8, 8);
//! for y in 2..5 { for x in 2..5 { img.set(x, y); } } // a 3x3 square survives
//! img.set(7, 7); // a lone speck does not
//! let mut out = BitImage::default();
//! open3x3(&img, &mut out);
//! assert!(out.get(3, 3) && out.get(2, 2) && out.get(4, 4));
//! assert!(!out.get(7, 7));
//! assert_eq!(out.count_ones(), 9);
//! ```

use crate::threshold::BitImage;

/// `row` shifted so that bit x holds pixel x-1 (`dir = 1`) or x+1 (`dir = -1`), zero-filled.
#[inline]
fn shifted(row: &[u64], k: usize, dir: i32) -> u64 {
    let w = row[k];
    if dir > 0 {
        let carry = if k > 0 { row[k - 1] >> 63 } else { 0 };
        (w << 1) | carry
    } else {
        let carry = if k + 1 < row.len() {
            row[k + 1] << 63
        } else {
            0
        };
        (w >> 1) | carry
    }
}

/// Horizontal 3-wide erosion (`and = true`) or dilation of one row, masked to `width`.
#[inline]
fn horizontal(row: &[u64], out: &mut [u64], and: bool, last_mask: u64) {
    for k in 0..row.len() {
        let (l, c, r) = (shifted(row, k, 1), row[k], shifted(row, k, -1));
        out[k] = if and { l & c & r } else { l | c | r };
    }
    if let Some(last) = out.last_mut() {
        *last &= last_mask;
    }
}

/// Mask of the valid bits in a row's last word.
fn last_word_mask(width: usize) -> u64 {
    match width % 64 {
        0 => u64::MAX,
        r => (1u64 << r) - 1,
    }
}

/// Applies a separable 3x3 erosion (`and = true`) or dilation from `src` into `dst`, using
/// `tmp` for the horizontal pass.
fn square3(src: &BitImage, tmp: &mut BitImage, dst: &mut BitImage, and: bool) {
    let (w, h) = (src.width(), src.height());
    tmp.reset(w, h);
    dst.reset(w, h);
    let mask = last_word_mask(w);
    for y in 0..h {
        horizontal(src.row(y), tmp.row_mut(y), and, mask);
    }
    let words = src.words_per_row();
    for y in 0..h {
        for k in 0..words {
            let c = tmp.row(y)[k];
            let up = if y > 0 { tmp.row(y - 1)[k] } else { 0 };
            let down = if y + 1 < h { tmp.row(y + 1)[k] } else { 0 };
            dst.row_mut(y)[k] = if and { up & c & down } else { up | c | down };
        }
    }
}

/// Reusable buffers for [`open3x3_with`].
#[derive(Clone, Debug, Default)]
pub struct OpenBuffers {
    tmp: BitImage,
    eroded: BitImage,
}

/// 3x3 opening of `src` into `dst`, reusing `buf`'s allocations (the per-frame form).
pub fn open3x3_with(src: &BitImage, dst: &mut BitImage, buf: &mut OpenBuffers) {
    square3(src, &mut buf.tmp, &mut buf.eroded, true);
    square3(&buf.eroded, &mut buf.tmp, dst, false);
}

/// 3x3 opening of `src` into `dst` (allocates scratch buffers; see [`open3x3_with`]).
pub fn open3x3(src: &BitImage, dst: &mut BitImage) {
    open3x3_with(src, dst, &mut OpenBuffers::default());
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Pixel-by-pixel reference opening.
    fn reference_open(src: &BitImage) -> BitImage {
        let (w, h) = (src.width() as i64, src.height() as i64);
        let at = |img: &BitImage, x: i64, y: i64| {
            x >= 0 && y >= 0 && x < w && y < h && img.get(x as usize, y as usize)
        };
        let mut er = BitImage::default();
        er.reset(w as usize, h as usize);
        for y in 0..h {
            for x in 0..w {
                if (-1..=1).all(|dy| (-1..=1).all(|dx| at(src, x + dx, y + dy))) {
                    er.set(x as usize, y as usize);
                }
            }
        }
        let mut out = BitImage::default();
        out.reset(w as usize, h as usize);
        for y in 0..h {
            for x in 0..w {
                if (-1..=1).any(|dy| (-1..=1).any(|dx| at(&er, x + dx, y + dy))) {
                    out.set(x as usize, y as usize);
                }
            }
        }
        out
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(7), ..ProptestConfig::default() })]
        #[test]
        fn matches_reference(w in 1usize..150, h in 1usize..12, density in 0.3f64..0.95, seed in any::<u64>()) {
            let mut img = BitImage::default();
            img.reset(w, h);
            let mut s = seed | 1;
            for y in 0..h {
                for x in 0..w {
                    s ^= s << 13; s ^= s >> 7; s ^= s << 17;
                    if (s % 1000) as f64 / 1000.0 < density { img.set(x, y); }
                }
            }
            let mut out = BitImage::default();
            open3x3(&img, &mut out);
            let r = reference_open(&img);
            for y in 0..h { prop_assert_eq!(out.row(y), r.row(y)); }
        }
    }
}
