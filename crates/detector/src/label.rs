//! 8-connected component labelling over runs of dark pixels, with each component's area,
//! bounding box and first and second moments accumulated in the same pass.
//!
//! Each row's dark pixels are read as runs straight from the bit words (`trailing_zeros`).
//! A run that touches no run of the row above (8-connectivity: overlapping or diagonal)
//! opens a component; one that touches some joins theirs, and where it touches runs of
//! different components they are merged (a union-find forest over the components, the older
//! one kept). Each run's moment sums (closed forms over the run, the squares from a table of
//! prefix sums) go straight into its component, and a merge adds one component's sums into the
//! other's, so one pass down the rows gives every component's sums. A component's ellipse
//! (centre, axes, orientation) then follows from them without another pass over the image.
//!
//! ```
//! use follower_detector::label::Labeler;
//! use follower_detector::threshold::BitImage;
//! let mut img = BitImage::default();
//! img.reset(10, 6);
//! for y in 1..4 { for x in 1..4 { img.set(x, y); } } // a 3x3 square
//! img.set(4, 4); // touches it diagonally: same component
//! img.set(8, 1); // a separate pixel
//! let mut l = Labeler::default();
//! l.label(&img);
//! assert_eq!(l.blobs().len(), 2);
//! let big = l.blobs().iter().find(|b| b.area == 10).unwrap();
//! assert_eq!((big.x_min, big.x_max, big.y_min, big.y_max), (1, 4, 1, 4));
//! ```

use crate::threshold::BitImage;

/// One run of dark pixels: row `y`, columns `x0..=x1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Run {
    /// Row.
    pub y: u32,
    /// First column.
    pub x0: u32,
    /// Last column (inclusive).
    pub x1: u32,
}

/// A connected component and its moment sums (pixel centres at integer coordinates).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Blob {
    /// Number of pixels.
    pub area: u64,
    /// Sum of x.
    pub sx: i64,
    /// Sum of y.
    pub sy: i64,
    /// Sum of x^2.
    pub sxx: i64,
    /// Sum of y^2.
    pub syy: i64,
    /// Sum of x*y.
    pub sxy: i64,
    /// Leftmost column.
    pub x_min: u32,
    /// Rightmost column.
    pub x_max: u32,
    /// Top row.
    pub y_min: u32,
    /// Bottom row.
    pub y_max: u32,
}

impl Blob {
    /// Centroid.
    pub fn centroid(&self) -> [f64; 2] {
        let n = self.area as f64;
        [self.sx as f64 / n, self.sy as f64 / n]
    }

    /// Covariance (xx, yy, xy) of the pixel set, each pixel a unit square (hence the 1/12).
    pub fn covariance(&self) -> [f64; 3] {
        let n = self.area as f64;
        let [mx, my] = self.centroid();
        [
            self.sxx as f64 / n - mx * mx + 1.0 / 12.0,
            self.syy as f64 / n - my * my + 1.0 / 12.0,
            self.sxy as f64 / n - mx * my,
        ]
    }

    /// Bounding-box width in pixels.
    pub fn width(&self) -> u32 {
        self.x_max - self.x_min + 1
    }

    /// Bounding-box height in pixels.
    pub fn height(&self) -> u32 {
        self.y_max - self.y_min + 1
    }

    /// The sums of run `r` (the sum of `x^2` from the prefix sums in `sums`).
    #[inline(always)]
    fn of_run(r: &Run, sums: &PrefixSums) -> Blob {
        let (x0, x1, y) = (r.x0 as usize, r.x1 as usize, i64::from(r.y));
        let n = (x1 - x0 + 1) as i64;
        // (x0 + x1) n is even: one of n and x0 + x1 = 2 x0 + n - 1 is.
        let sx = ((x0 + x1) as u64 * n as u64 / 2) as i64;
        Blob {
            area: n as u64,
            sx,
            sy: n * y,
            sxx: (sums.xx[x1 + 1] - sums.xx[x0]) as i64,
            syy: n * y * y,
            sxy: sx * y,
            x_min: r.x0,
            x_max: r.x1,
            y_min: r.y,
            y_max: r.y,
        }
    }

    /// Adds run `r` (on a row at or below every row of the blob) to a non-empty blob: the
    /// sums as [`Blob::merge`] adds them, the box without the rows' min and max a run below
    /// cannot move (through `merge`, labelling took 1,134 thousand instructions a frame
    /// against 1,075, callgrind on 48 of eval-dev's frames).
    #[inline(always)]
    fn add_run(&mut self, r: &Run, sums: &PrefixSums) {
        self.add_sums(&Self::of_run(r, sums));
        self.x_min = self.x_min.min(r.x0);
        self.x_max = self.x_max.max(r.x1);
        self.y_max = r.y;
    }

    /// Adds the pixels of `o` (disjoint from this blob's) to this one.
    fn merge(&mut self, o: &Blob) {
        self.add_sums(o);
        self.x_min = self.x_min.min(o.x_min);
        self.x_max = self.x_max.max(o.x_max);
        self.y_min = self.y_min.min(o.y_min);
        self.y_max = self.y_max.max(o.y_max);
    }

    /// Adds `o`'s area and moment sums to this blob's (not its box).
    #[inline(always)]
    fn add_sums(&mut self, o: &Blob) {
        self.area += o.area;
        self.sx += o.sx;
        self.sy += o.sy;
        self.sxx += o.sxx;
        self.syy += o.syy;
        self.sxy += o.sxy;
    }
}

/// Prefix sums of `x^2` over a row: `xx[k]` is the sum of the squares of `0..k`, for `k` up
/// to the row's length in bits (a run's sum of squares is one difference).
#[derive(Clone, Debug, Default)]
struct PrefixSums {
    xx: Vec<u64>,
}

impl PrefixSums {
    /// Makes the sums cover at least `0..=bits`, extending what was there (a tracked search
    /// window changes width from frame to frame; the table only ever grows to the widest).
    fn cover(&mut self, bits: usize) {
        let mut k = self.xx.len() as u64;
        let mut ss = match self.xx.last() {
            Some(&last) => last + (k - 1) * (k - 1),
            None => 0,
        };
        while self.xx.len() <= bits {
            self.xx.push(ss);
            ss += k * k;
            k += 1;
        }
    }
}

/// One run of a row and the component it joined (the labeller's working form of [`Run`]).
#[derive(Clone, Copy, Debug)]
struct Span {
    x0: u32,
    x1: u32,
    label: u32,
}

/// Labels binary images; holds its run, forest and blob buffers between frames.
#[derive(Clone, Debug, Default)]
pub struct Labeler {
    /// The runs of the row above and of this row, with the component each joined.
    prev: Vec<Span>,
    cur: Vec<Span>,
    /// Runs in the last image.
    run_count: usize,
    /// Union-find forest over the components opened so far (in the order they opened), and
    /// their sums (a merged component's sums live in its root's).
    parent: Vec<u32>,
    sums: Vec<Blob>,
    /// The live components, in the order they opened.
    blobs: Vec<Blob>,
    prefix: PrefixSums,
}

impl Labeler {
    /// Number of runs in the last image.
    pub fn run_count(&self) -> usize {
        self.run_count
    }

    /// The components of the last image, in order of their first run (top to bottom, then
    /// left to right).
    pub fn blobs(&self) -> &[Blob] {
        &self.blobs
    }

    /// Labels `img`'s set pixels into 8-connected components.
    #[inline(never)] // a stage of its own in callgrind's counts (scripts/instructions.sh)
    pub fn label(&mut self, img: &BitImage) {
        self.prev.clear();
        self.parent.clear();
        self.sums.clear();
        self.blobs.clear();
        self.run_count = 0;
        self.prefix.cover(img.words_per_row() * 64);
        for y in 0..img.height() {
            self.cur.clear();
            join_row(
                img.row(y),
                y as u32,
                &self.prev,
                &mut self.cur,
                &mut self.parent,
                &mut self.sums,
                &self.prefix,
            );
            self.run_count += self.cur.len();
            std::mem::swap(&mut self.prev, &mut self.cur);
        }
        // A component is opened by the first run (in row order) that touches no run above,
        // and a merge keeps the older one, so the live ones in the order they opened are in
        // the order of their first run.
        for (i, (b, &p)) in self.sums.iter().zip(&self.parent).enumerate() {
            if p as usize == i {
                self.blobs.push(*b);
            }
        }
    }
}

/// Reads row `y`'s runs (`bits`) into `cur`, joining each to the components of the runs of
/// the row above (`prev`) it touches (8-connectivity: overlapping, or meeting at a corner):
/// a run touching none opens a component, one touching runs of different components merges
/// them. Each run's sums go into its component's (`sums`, `parent` the forest over them).
/// (The runs are read first and joined after: joining each as it was read took 11 % more
/// instructions, callgrind: 1,282 against 1,155 thousand a frame on 48 of eval-dev's frames.)
fn join_row(
    bits: &[u64],
    y: u32,
    prev: &[Span],
    cur: &mut Vec<Span>,
    parent: &mut Vec<u32>,
    sums: &mut Vec<Blob>,
    prefix: &PrefixSums,
) {
    for_each_run(bits, |x0, x1| cur.push(Span { x0, x1, label: 0 }));
    // The runs above from the first that may touch the current run or a later one.
    let mut above_rest = prev;
    for span in cur.iter_mut() {
        let (x0, x1) = (span.x0, span.x1);
        while let Some((first, rest)) = above_rest.split_first() {
            if first.x1 + 1 >= x0 {
                break;
            }
            above_rest = rest;
        }
        let mut root = u32::MAX;
        for above in above_rest.iter().take_while(|p| p.x0 <= x1 + 1) {
            let r = find(parent, above.label);
            if root == u32::MAX {
                root = r;
            } else if r != root {
                // Two components meet: the older (smaller index) stays the root and takes
                // the other's sums.
                let (lo, hi) = if r < root { (r, root) } else { (root, r) };
                parent[hi as usize] = lo;
                let moved = sums[hi as usize];
                sums[lo as usize].merge(&moved);
                root = lo;
            }
        }
        let run = Run { y, x0, x1 };
        if root == u32::MAX {
            root = sums.len() as u32;
            parent.push(root);
            sums.push(Blob::of_run(&run, prefix));
        } else {
            sums[root as usize].add_run(&run, prefix);
        }
        span.label = root;
    }
}

/// Root of `i` in the forest, halving the path on the way.
#[inline]
fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let gp = parent[parent[i as usize] as usize];
        parent[i as usize] = gp;
        i = gp;
    }
    i
}

/// Appends the runs of set bits of one bit row.
///
/// Word by word, a run starts at a set bit whose left neighbour is clear and ends at a set
/// bit whose right neighbour is clear: both sets come out of the word with two shifts, and
/// are read lowest bit first (`trailing_zeros`, then clearing that bit), so a run costs two
/// bit scans. A run reaching a word's top bit goes on into the next word. (It replaced a
/// state machine with a branch per edge on whether a run was open: labelling took 4 % fewer
/// instructions, callgrind, docs/detector.md "Worst case".)
pub fn extract_runs(row: &[u64], y: u32, out: &mut Vec<Run>) {
    for_each_run(row, |x0, x1| out.push(Run { y, x0, x1 }));
}

/// Calls `f(x0, x1)` for each run of set bits of one bit row, left to right (the walk of
/// [`extract_runs`], for a caller that uses each run at once).
#[inline(always)]
fn for_each_run(row: &[u64], mut f: impl FnMut(u32, u32)) {
    // The start of the run that reached the previous word's top bit, if one did.
    let mut open: Option<u32> = None;
    for (k, &word) in row.iter().enumerate() {
        let base = (k * 64) as u32;
        let carried = u64::from(open.is_some());
        let mut starts = word & !((word << 1) | carried);
        // Ends inside the word; a set top bit is the next word's to end (or the row's).
        let mut ends = word & !(word >> 1) & !(1u64 << 63);
        if let Some(x0) = open {
            if word & 1 == 0 {
                // The run ended on the previous word's top bit.
                f(x0, base - 1);
                open = None;
            } else if ends != 0 {
                // It goes on into this word and ends at its first end.
                f(x0, base + ends.trailing_zeros());
                ends &= ends - 1;
                open = None;
            } else {
                continue; // every bit set: it goes on
            }
        }
        while starts != 0 {
            let a = base + starts.trailing_zeros();
            starts &= starts - 1;
            if ends != 0 {
                f(a, base + ends.trailing_zeros());
                ends &= ends - 1;
            } else {
                // The last run of the word reaches its top bit.
                open = Some(a);
            }
        }
    }
    if let Some(x0) = open {
        // Bits past the width are zero, so a run open at the end ends at the last bit.
        let last = (row.len() * 64) as u32 - 1;
        f(x0, last);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn runs_reference(row: &[bool], y: u32) -> Vec<Run> {
        let mut out = Vec::new();
        let mut x = 0;
        while x < row.len() {
            if row[x] {
                let s = x;
                while x < row.len() && row[x] {
                    x += 1;
                }
                out.push(Run {
                    y,
                    x0: s as u32,
                    x1: x as u32 - 1,
                });
            } else {
                x += 1;
            }
        }
        out
    }

    /// Flood-fill reference labelling: each component's area, moment sums and bounding box,
    /// in the order of its first pixel in raster order (the order of its first run).
    fn components_reference(img: &BitImage) -> Vec<Blob> {
        let (w, h) = (img.width(), img.height());
        let mut seen = vec![false; w * h];
        let mut out = Vec::new();
        for sy in 0..h {
            for sx in 0..w {
                if !img.get(sx, sy) || seen[sy * w + sx] {
                    continue;
                }
                let mut stack = vec![(sx, sy)];
                seen[sy * w + sx] = true;
                let mut b = Blob {
                    x_min: sx as u32,
                    x_max: sx as u32,
                    y_min: sy as u32,
                    y_max: sy as u32,
                    ..Blob::default()
                };
                while let Some((x, y)) = stack.pop() {
                    let (xi, yi) = (x as i64, y as i64);
                    b.area += 1;
                    b.sx += xi;
                    b.sy += yi;
                    b.sxx += xi * xi;
                    b.syy += yi * yi;
                    b.sxy += xi * yi;
                    b.x_min = b.x_min.min(x as u32);
                    b.x_max = b.x_max.max(x as u32);
                    b.y_min = b.y_min.min(y as u32);
                    b.y_max = b.y_max.max(y as u32);
                    for dy in -1i64..=1 {
                        for dx in -1i64..=1 {
                            let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                            if nx >= 0 && ny >= 0 && (nx as usize) < w && (ny as usize) < h {
                                let (nx, ny) = (nx as usize, ny as usize);
                                if img.get(nx, ny) && !seen[ny * w + nx] {
                                    seen[ny * w + nx] = true;
                                    stack.push((nx, ny));
                                }
                            }
                        }
                    }
                }
                out.push(b);
            }
        }
        out
    }

    #[test]
    fn a_runs_moment_sums_equal_the_sums_over_its_pixels() {
        for (x0, x1, y) in [
            (0, 0, 0),
            (0, 639, 479),
            (5, 5, 3),
            (17, 300, 12),
            (1000, 16383, 16383),
        ] {
            let mut sums = PrefixSums::default();
            sums.cover(16384);
            let b = Blob::of_run(&Run { y, x0, x1 }, &sums);
            let xs = i64::from(x0)..=i64::from(x1);
            let y = i64::from(y);
            assert_eq!(b.area, (x1 - x0 + 1) as u64);
            assert_eq!(b.sx, xs.clone().sum::<i64>());
            assert_eq!(b.sxx, xs.clone().map(|x| x * x).sum::<i64>());
            assert_eq!(b.sy, y * b.area as i64);
            assert_eq!(b.syy, y * y * b.area as i64);
            assert_eq!(b.sxy, xs.map(|x| x * y).sum::<i64>());
        }
    }

    #[test]
    fn prefix_sums_grow_to_the_widest_row_and_keep_their_values() {
        let mut p = PrefixSums::default();
        for bits in [5, 70, 3, 640, 64, 1000] {
            p.cover(bits);
            assert!(p.xx.len() > bits);
            for (k, &v) in p.xx.iter().enumerate() {
                assert_eq!(v, (0..k as u64).map(|i| i * i).sum::<u64>(), "k = {k}");
            }
        }
        assert_eq!(p.xx.len(), 1001);
    }

    #[test]
    fn runs_across_word_edges_match_reference() {
        // The patterns the random rows rarely draw: whole words set, runs ending exactly on
        // a word's top bit, starting on its bottom bit, one pixel either side of the edge,
        // and runs to the row's end.
        let mut rows: Vec<Vec<bool>> = vec![
            vec![true; 64],
            vec![true; 200],
            (0..192).map(|x| x < 64).collect(),
            (0..192).map(|x| x >= 64).collect(),
            (0..192).map(|x| x == 63 || x == 64).collect(),
            (0..192).map(|x| x == 63 || x == 65).collect(),
            (0..192).map(|x| (60..130).contains(&x)).collect(),
            (0..192).map(|x| x % 2 == 0).collect(),
            (0..192).map(|x| x % 64 == 0 || x % 64 == 63).collect(),
            (0..130).map(|x| x >= 127).collect(),
        ];
        for period in [3, 5, 63, 64, 65, 127] {
            rows.push((0..300).map(|x| (x / period) % 2 == 1).collect());
        }
        for bits in rows {
            let mut img = BitImage::default();
            img.reset(bits.len(), 1);
            for (x, &b) in bits.iter().enumerate() {
                if b {
                    img.set(x, 0);
                }
            }
            let mut got = Vec::new();
            extract_runs(img.row(0), 0, &mut got);
            assert_eq!(got, runs_reference(&bits, 0), "{bits:?}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 96, rng_seed: proptest::test_runner::RngSeed::Fixed(11), ..ProptestConfig::default() })]
        #[test]
        fn runs_match_reference(bits in proptest::collection::vec(any::<bool>(), 1..300)) {
            let mut img = BitImage::default();
            img.reset(bits.len(), 1);
            for (x, &b) in bits.iter().enumerate() { if b { img.set(x, 0); } }
            let mut got = Vec::new();
            extract_runs(img.row(0), 0, &mut got);
            prop_assert_eq!(got, runs_reference(&bits, 0));
        }

        #[test]
        fn components_match_flood_fill(w in 1usize..140, h in 1usize..14, density in 0.1f64..0.7, seed in any::<u64>()) {
            let mut img = BitImage::default();
            img.reset(w, h);
            let mut s = seed | 1;
            for y in 0..h { for x in 0..w {
                s ^= s << 13; s ^= s >> 7; s ^= s << 17;
                if (s % 1000) as f64 / 1000.0 < density { img.set(x, y); }
            }}
            let want = components_reference(&img);
            let mut l = Labeler::default();
            l.label(&img);
            prop_assert_eq!(l.blobs(), &want[..]);
            prop_assert_eq!(l.run_count(), (0..h).map(|y| { let mut r = Vec::new(); extract_runs(img.row(y), y as u32, &mut r); r.len() }).sum::<usize>());
            // Buffers holding another image's components give the same result.
            let mut other = BitImage::default();
            other.reset(w + 70, h + 5);
            for y in 0..h + 5 { for x in (y % 3..w + 70).step_by(2) { other.set(x, y); } }
            let mut reused = Labeler::default();
            reused.label(&other);
            reused.label(&img);
            prop_assert_eq!(reused.blobs(), &want[..]);
        }
    }

    #[test]
    fn moments_of_a_rectangle() {
        let mut img = BitImage::default();
        img.reset(100, 50);
        for y in 10..20 {
            for x in 60..90 {
                img.set(x, y);
            }
        }
        let mut l = Labeler::default();
        l.label(&img);
        let b = l.blobs()[0];
        assert_eq!(b.area, 300);
        assert_eq!(b.centroid(), [74.5, 14.5]);
        let [cxx, cyy, cxy] = b.covariance();
        // A w x h rectangle of unit pixels has variance w^2/12 along x.
        assert!((cxx - 900.0 / 12.0).abs() < 1e-9);
        assert!((cyy - 100.0 / 12.0).abs() < 1e-9);
        assert!(cxy.abs() < 1e-9);
    }
}
