//! 3x3 morphological opening on bit-packed binary images.
//!
//! Opening (erosion then dilation with a 3x3 square) removes dark specks and one-pixel
//! bridges, which splits circles that motion blur has joined, while leaving solid blobs
//! almost unchanged. Both steps are separable: a horizontal step with word shifts (carrying
//! bits across word boundaries), then a vertical step combining three rows, 64 pixels per
//! instruction, all four fused into one pass down the rows ([`open3x3_with`]). Pixels outside
//! the image count as clear (not dark).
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

/// Horizontal 3-wide erosion (`AND`) or dilation of one row into `out`, masked to the width
/// by `last_mask` (bits past the width stay clear). Pixels outside the row count as clear.
#[inline(always)]
fn horizontal<const AND: bool>(row: &[u64], out: &mut [u64], last_mask: u64) {
    let n = row.len().min(out.len());
    let mut prev = 0u64;
    for k in 0..n {
        let w = row[k];
        let next = if k + 1 < n { row[k + 1] } else { 0 };
        // Bit x of `l` holds pixel x-1, bit x of `r` pixel x+1.
        let l = (w << 1) | (prev >> 63);
        let r = (w >> 1) | (next << 63);
        out[k] = if AND { l & w & r } else { l | w | r };
        prev = w;
    }
    if let Some(last) = out[..n].last_mut() {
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

/// Reusable buffers for [`open3x3_with`]: two rings of three rows (the horizontal erosion of
/// the source rows, the horizontal dilation of the eroded rows) and one eroded row.
#[derive(Clone, Debug, Default)]
pub struct OpenBuffers {
    eroded_h: Vec<u64>,
    dilated_h: Vec<u64>,
    eroded: Vec<u64>,
}

/// 3x3 opening of `src` into `dst`, reusing `buf`'s allocations (the per-frame form).
///
/// One pass down the rows: each source row is eroded horizontally into a ring of three rows,
/// the vertical erosion of row `y` combines three of them, its horizontal dilation goes into a
/// second ring, and output row `y - 1` is the vertical dilation of three of those. Every word
/// is touched a handful of times and no intermediate image is written (the separable
/// erode-then-dilate of four whole-image passes took 760 thousand instructions a 640x480
/// frame; docs/detector.md, "Instruction counts").
#[inline(never)] // a stage of its own in callgrind's counts (scripts/instructions.sh)
pub fn open3x3_with(src: &BitImage, dst: &mut BitImage, buf: &mut OpenBuffers) {
    let (w, h) = (src.width(), src.height());
    dst.reshape(w, h);
    let words = src.words_per_row();
    if words == 0 || h == 0 {
        return;
    }
    let mask = last_word_mask(w);
    for v in [&mut buf.eroded_h, &mut buf.dilated_h] {
        v.clear();
        v.resize(3 * words, 0);
    }
    buf.eroded.clear();
    buf.eroded.resize(words, 0);
    let ring = |y: usize| (y % 3) * words..(y % 3 + 1) * words;

    horizontal::<true>(src.row(0), &mut buf.eroded_h[ring(0)], mask);
    for y in 0..h {
        if y + 1 < h {
            horizontal::<true>(src.row(y + 1), &mut buf.eroded_h[ring(y + 1)], mask);
        }
        // Vertical erosion: rows outside the image are clear, so the first and last rows
        // erode to nothing.
        if y == 0 || y + 1 == h {
            buf.eroded.fill(0);
        } else {
            let (a, b, c) = (ring(y - 1), ring(y), ring(y + 1));
            let he = &buf.eroded_h;
            for (k, e) in buf.eroded.iter_mut().enumerate() {
                *e = he[a.start + k] & he[b.start + k] & he[c.start + k];
            }
        }
        horizontal::<false>(&buf.eroded, &mut buf.dilated_h[ring(y)], mask);
        // Vertical dilation of row y - 1 (rows y - 2 and y are its neighbours).
        if y >= 1 {
            dilate_rows(&buf.dilated_h, words, y - 1, h, dst.row_mut(y - 1));
        }
    }
    dilate_rows(&buf.dilated_h, words, h - 1, h, dst.row_mut(h - 1));
}

/// Output row `y`: the OR of the horizontally dilated rows `y - 1`, `y` and `y + 1` held in
/// the ring `hd` (rows outside the image clear).
#[inline(always)]
fn dilate_rows(hd: &[u64], words: usize, y: usize, h: usize, out: &mut [u64]) {
    let at = |r: usize| &hd[(r % 3) * words..(r % 3 + 1) * words];
    let c = at(y);
    out[..words].copy_from_slice(c);
    for r in [y.wrapping_sub(1), y + 1] {
        if r < h {
            for (o, &v) in out.iter_mut().zip(at(r)) {
                *o |= v;
            }
        }
    }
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
            // Reused buffers holding another frame's bits give the same result.
            let mut dirty = BitImage::default();
            dirty.reset(w + 70, h + 3);
            for y in 0..h + 3 { for x in 0..w + 70 { dirty.set(x, y); } }
            let mut buf = OpenBuffers::default();
            open3x3_with(&dirty, &mut out, &mut buf);
            open3x3_with(&img, &mut out, &mut buf);
            for y in 0..h { prop_assert_eq!(out.row(y), r.row(y)); }
        }
    }
}
