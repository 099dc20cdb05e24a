//! 8-connected component labelling over runs of dark pixels, with each component's area,
//! bounding box and first and second moments accumulated in the same pass.
//!
//! Each row's dark pixels are read as runs straight from the bit words (`trailing_zeros`),
//! runs of adjacent rows that touch (8-connectivity: overlapping or diagonal) are joined in a
//! union-find forest, and each run's moment sums (closed forms over the run) are added into
//! its component. A component's ellipse (centre, axes, orientation) then follows from its
//! sums without another pass over the image.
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
use std::ops::Range;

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

    fn add_run(&mut self, r: &Run) {
        let (x0, x1, y) = (i64::from(r.x0), i64::from(r.x1), i64::from(r.y));
        let n = x1 - x0 + 1;
        let sx = (x0 + x1) * n / 2;
        // The sum of x^2 over x0..=x1: n x0^2 + 2 x0 (0 + 1 + ... + (n-1)) + (0^2 + ... +
        // (n-1)^2), one division where the difference of two square-pyramidal numbers took
        // two (exact either way: each quotient is an integer).
        let m = n - 1;
        let sxx = n * x0 * x0 + x0 * m * n + m * n * (2 * m + 1) / 6;
        if self.area == 0 {
            self.x_min = r.x0;
            self.x_max = r.x1;
            self.y_min = r.y;
            self.y_max = r.y;
        } else {
            self.x_min = self.x_min.min(r.x0);
            self.x_max = self.x_max.max(r.x1);
            self.y_min = self.y_min.min(r.y);
            self.y_max = self.y_max.max(r.y);
        }
        self.area += n as u64;
        self.sx += sx;
        self.sy += n * y;
        self.sxx += sxx;
        self.syy += n * y * y;
        self.sxy += sx * y;
    }
}

/// Labels binary images; holds its run, forest and blob buffers between frames.
#[derive(Clone, Debug, Default)]
pub struct Labeler {
    runs: Vec<Run>,
    parent: Vec<u32>,
    blob_of: Vec<u32>,
    blobs: Vec<Blob>,
}

impl Labeler {
    /// Number of runs in the last image.
    pub fn run_count(&self) -> usize {
        self.runs.len()
    }

    /// The components of the last image, in order of their first run (top to bottom).
    pub fn blobs(&self) -> &[Blob] {
        &self.blobs
    }

    /// Labels `img`'s set pixels into 8-connected components.
    #[inline(never)] // a stage of its own in callgrind's counts (scripts/instructions.sh)
    pub fn label(&mut self, img: &BitImage) {
        self.runs.clear();
        self.parent.clear();
        self.blobs.clear();
        let mut prev = 0..0;
        for y in 0..img.height() {
            let start = self.runs.len();
            extract_runs(img.row(y), y as u32, &mut self.runs);
            let cur = start..self.runs.len();
            for i in cur.clone() {
                self.parent.push(i as u32);
            }
            join_rows(&self.runs, &mut self.parent, prev, cur.clone());
            prev = cur;
        }
        // Every run's parent has a smaller index (unions keep the older root, path halving
        // only shortcuts), so one pass in index order leaves every run pointing at its root.
        for i in 0..self.parent.len() {
            let p = self.parent[i] as usize;
            self.parent[i] = self.parent[p];
        }
        // Accumulate each run into its root's component.
        self.blob_of.clear();
        self.blob_of.resize(self.runs.len(), u32::MAX);
        for (run, &root) in self.runs.iter().zip(&self.parent) {
            let root = root as usize;
            let mut slot = self.blob_of[root];
            if slot == u32::MAX {
                slot = self.blobs.len() as u32;
                self.blob_of[root] = slot;
                self.blobs.push(Blob::default());
            }
            self.blobs[slot as usize].add_run(run);
        }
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

/// Joins the runs `cur` of one row with the touching runs `prev` of the row above
/// (8-connectivity: overlapping, or meeting at a corner).
fn join_rows(runs: &[Run], parent: &mut [u32], prev: Range<usize>, cur: Range<usize>) {
    let base_prev = prev.start;
    let prev = &runs[prev];
    let cur_runs = &runs[cur.clone()];
    let (mut a, mut b) = (0, 0);
    // Whether run `b` has already been joined to something above.
    let mut joined = false;
    while a < prev.len() && b < cur_runs.len() {
        let (ra, rb) = (prev[a], cur_runs[b]);
        if ra.x1 + 1 < rb.x0 {
            a += 1;
            continue;
        }
        if rb.x1 + 1 < ra.x0 {
            b += 1;
            joined = false;
            continue;
        }
        let ia = (base_prev + a) as u32;
        let ib = (cur.start + b) as u32;
        let root_a = find(parent, ia);
        if !joined {
            // A fresh run is its own root: hang it under the older component directly.
            parent[ib as usize] = root_a;
            joined = true;
        } else {
            let root_b = find(parent, ib);
            if root_a != root_b {
                // The older run (smaller index) stays the root.
                let (lo, hi) = if root_a < root_b {
                    (root_a, root_b)
                } else {
                    (root_b, root_a)
                };
                parent[hi as usize] = lo;
            }
        }
        if ra.x1 < rb.x1 {
            a += 1;
        } else {
            b += 1;
            joined = false;
        }
    }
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
                out.push(Run {
                    y,
                    x0,
                    x1: base - 1,
                });
                open = None;
            } else if ends != 0 {
                // It goes on into this word and ends at its first end.
                out.push(Run {
                    y,
                    x0,
                    x1: base + ends.trailing_zeros(),
                });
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
                out.push(Run {
                    y,
                    x0: a,
                    x1: base + ends.trailing_zeros(),
                });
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
        out.push(Run { y, x0, x1: last });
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

    /// Flood-fill reference labelling: component areas and bounding boxes, sorted.
    fn components_reference(img: &BitImage) -> Vec<(u64, u32, u32, u32, u32)> {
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
                let (mut n, mut x0, mut x1, mut y0, mut y1) = (0u64, sx, sx, sy, sy);
                while let Some((x, y)) = stack.pop() {
                    n += 1;
                    x0 = x0.min(x);
                    x1 = x1.max(x);
                    y0 = y0.min(y);
                    y1 = y1.max(y);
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
                out.push((n, x0 as u32, x1 as u32, y0 as u32, y1 as u32));
            }
        }
        out.sort_unstable();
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
            let mut b = Blob::default();
            b.add_run(&Run { y, x0, x1 });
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
            let mut l = Labeler::default();
            l.label(&img);
            let mut got: Vec<_> = l.blobs().iter().map(|b| (b.area, b.x_min, b.x_max, b.y_min, b.y_max)).collect();
            got.sort_unstable();
            prop_assert_eq!(got, components_reference(&img));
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
