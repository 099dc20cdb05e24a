//! 3x3 morphological opening on bit-packed binary images.
//!
//! Opening (erosion then dilation with a 3x3 square) removes dark specks and one-pixel
//! bridges, which splits circles that motion blur has joined, while leaving solid blobs
//! almost unchanged. A 3x3 square is separable and its vertical and horizontal parts commute,
//! so each step is one vertical combination of three rows (`AND` for the erosion, `OR` for
//! the dilation, 64 pixels per instruction) followed by one horizontal step with word shifts
//! (carrying bits across word boundaries): four passes over the frame's words, no more
//! ([`open3x3_with`]). Pixels outside the image count as clear (not dark).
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

/// Horizontal 3-wide erosion (`AND`) or dilation of every row of `src` (rows of `words`
/// words) into `out`, masked to the width by `last_mask` (bits past the width stay clear).
/// Pixels outside a row count as clear.
#[inline(always)]
fn horizontal<const AND: bool>(src: &[u64], out: &mut [u64], words: usize, last_mask: u64) {
    // Bit x of `l` holds pixel x-1, bit x of `r` pixel x+1.
    let step = |prev: u64, w: u64, next: u64| {
        let l = (w << 1) | (prev >> 63);
        let r = (w >> 1) | (next << 63);
        if AND {
            l & w & r
        } else {
            l | w | r
        }
    };
    for (row, out) in src.chunks_exact(words).zip(out.chunks_exact_mut(words)) {
        // Every word but the last has a next one: zipped slices, so no index is checked
        // (indexing `row[k + 1]` left the checks in, and their cost moved with unrelated
        // changes elsewhere in the crate: 223 against 255 thousand instructions a frame).
        let (Some((last_out, outs)), Some((&last, _))) = (out.split_last_mut(), row.split_last())
        else {
            continue;
        };
        let mut prev = 0u64;
        for ((o, &w), &next) in outs.iter_mut().zip(row).zip(&row[1..]) {
            *o = step(prev, w, next);
            prev = w;
        }
        *last_out = step(prev, last, 0) & last_mask;
    }
}

/// `out[i] = op(src[i - words], src[i], src[i + words])` for the rows 1 to h - 2 of an
/// image of `words` words a row (`AND` or `OR`): the vertical step, over the whole image in
/// one loop the compiler vectorises.
#[inline(always)]
fn vertical<const AND: bool>(src: &[u64], out: &mut [u64], words: usize) {
    let n = src.len();
    if n < 3 * words {
        return;
    }
    let inner = &mut out[words..n - words];
    let (up, mid, down) = (
        &src[..n - 2 * words],
        &src[words..n - words],
        &src[2 * words..],
    );
    for (((o, &a), &b), &c) in inner.iter_mut().zip(up).zip(mid).zip(down) {
        *o = if AND { a & b & c } else { a | b | c };
    }
}

/// Mask of the valid bits in a row's last word.
fn last_word_mask(width: usize) -> u64 {
    match width % 64 {
        0 => u64::MAX,
        r => (1u64 << r) - 1,
    }
}

/// Reusable buffers for [`open3x3_with`]: two whole images of words (the vertical steps'
/// results and the erosion).
#[derive(Clone, Debug, Default)]
pub struct OpenBuffers {
    columns: Vec<u64>,
    eroded: Vec<u64>,
}

/// 3x3 opening of `src` into `dst`, reusing `buf`'s allocations (the per-frame form).
///
/// A 3x3 square's vertical and horizontal parts commute, so the erosion is the horizontal
/// erosion of the vertical one (the `AND` of each row with the rows above and below: rows
/// outside the image are clear, so the first and last erode to nothing), and the dilation
/// the horizontal dilation of the vertical one: four passes over the frame's words, the two
/// vertical ones a single vectorised loop each, the two horizontal ones a shift and a carry
/// a word. (The separable erode-then-dilate with four horizontal and four vertical steps in
/// whole-image passes took 760 thousand instructions a 640x480 frame, and fused row by row
/// 457 thousand; docs/detector.md, "Instruction counts".)
#[inline(never)] // a stage of its own in callgrind's counts (scripts/instructions.sh)
pub fn open3x3_with(src: &BitImage, dst: &mut BitImage, buf: &mut OpenBuffers) {
    let (w, h) = (src.width(), src.height());
    dst.reshape(w, h);
    let words = src.words_per_row();
    if words == 0 || h == 0 {
        return;
    }
    let n = words * h;
    let mask = last_word_mask(w);
    let src = src.words();
    // Every word of both is written below but the vertical erosion's first and last rows.
    buf.columns.resize(n, 0);
    buf.eroded.resize(n, 0);
    buf.columns[..words].fill(0);
    buf.columns[n - words..].fill(0);
    // Erosion: vertical (rows 0 and h - 1 stay clear), then horizontal.
    vertical::<true>(src, &mut buf.columns, words);
    horizontal::<true>(&buf.columns, &mut buf.eroded, words, mask);
    // Dilation: vertical (the first and last rows have one neighbour inside), then
    // horizontal.
    let cols = &mut buf.columns;
    let er = &buf.eroded;
    vertical::<false>(er, cols, words);
    if h == 1 {
        cols[..words].copy_from_slice(&er[..words]);
    } else {
        for ((o, &a), &b) in cols[..words].iter_mut().zip(&er[..words]).zip(&er[words..]) {
            *o = a | b;
        }
        let last = n - words;
        for ((o, &a), &b) in cols[last..]
            .iter_mut()
            .zip(&er[last - words..last])
            .zip(&er[last..])
        {
            *o = a | b;
        }
    }
    horizontal::<false>(&buf.columns, dst.words_mut(), words, mask);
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
