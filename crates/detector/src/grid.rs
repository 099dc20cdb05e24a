//! A uniform grid over the candidates' centres, so that recognition asks for the candidates
//! near a point instead of scanning all of them.
//!
//! Recognition looks for a pair's partner within a few diameters of the larger circle and
//! for each predicted circle within a small distance of the prediction. Scanning every
//! candidate for each cost 256 x 256 pair tests and about 1,000 tests per hypothesis on a
//! crowded frame; through the grid, recognition on the hard set's slow frames fell from 5.7
//! to 3.8 M instructions a frame (callgrind, docs/detector.md "Worst case"). The grid hands back a superset
//! of the candidates within a square (every candidate of the cells the square touches), and
//! the callers apply their exact tests to it, so what they find does not change.
//!
//! ```
//! use follower_detector::grid::Grid;
//! let centres = [[5.0, 5.0], [100.0, 80.0], [7.0, 9.0]];
//! let mut grid = Grid::default();
//! grid.build(centres.iter().copied(), 128, 96);
//! let mut near = Vec::new();
//! grid.near([6.0, 6.0], 4.0, &mut near);
//! near.sort_unstable();
//! assert_eq!(near, [0, 2]);
//! ```

/// Fewest pixels on a cell's side.
const MIN_CELL: f64 = 16.0;

/// Most cells along the frame's longer side (a frame of the detector's largest side gets
/// cells of 256 px rather than a million cells).
const MAX_CELLS_PER_SIDE: usize = 64;

/// Candidate indices bucketed by the cell of their centre; the buffers are kept between
/// frames.
#[derive(Clone, Debug, Default)]
pub struct Grid {
    /// Side of a cell, pixels.
    cell: f64,
    /// Cells across and down.
    cols: usize,
    rows: usize,
    /// `start[c]..start[c + 1]` are cell `c`'s entries of `items`.
    start: Vec<u32>,
    /// Candidate indices, grouped by cell, ascending within a cell.
    items: Vec<u32>,
    /// Each candidate's cell, while building (`u32::MAX`: a centre that is not finite).
    cell_of: Vec<u32>,
    /// The candidates whose centre is not finite: every answer holds them, as a scan of
    /// every candidate would meet them (whatever its tests then make of a NaN).
    anywhere: Vec<u32>,
}

impl Grid {
    /// Buckets `centres` (candidate `k` at the `k`-th) for a `width` x `height` frame.
    /// Centres off the frame go to the nearest border cell; those not finite to no cell
    /// (every answer holds them).
    pub fn build(&mut self, centres: impl Iterator<Item = [f64; 2]>, width: usize, height: usize) {
        let side = width.max(height).max(1);
        self.cell = MIN_CELL.max((side as f64 / MAX_CELLS_PER_SIDE as f64).ceil());
        self.cols = ((width.max(1) as f64 / self.cell).ceil() as usize).max(1);
        self.rows = ((height.max(1) as f64 / self.cell).ceil() as usize).max(1);
        let cells = self.cols * self.rows;
        self.cell_of.clear();
        self.anywhere.clear();
        for (k, p) in centres.enumerate() {
            if p[0].is_finite() && p[1].is_finite() {
                let (cx, cy) = (self.col(p[0]), self.row(p[1]));
                self.cell_of.push((cy * self.cols + cx) as u32);
            } else {
                self.cell_of.push(u32::MAX);
                self.anywhere.push(k as u32);
            }
        }
        // Counting sort by cell: stable, so ascending indices within a cell.
        self.start.clear();
        self.start.resize(cells + 1, 0);
        for &c in self.cell_of.iter().filter(|&&c| c != u32::MAX) {
            self.start[c as usize + 1] += 1;
        }
        for c in 0..cells {
            self.start[c + 1] += self.start[c];
        }
        self.items.clear();
        self.items
            .resize(self.cell_of.len() - self.anywhere.len(), 0);
        // `start[c]` is advanced as cell `c` fills, then restored from its neighbour.
        for (k, &c) in self.cell_of.iter().enumerate() {
            if c == u32::MAX {
                continue;
            }
            let slot = &mut self.start[c as usize];
            self.items[*slot as usize] = k as u32;
            *slot += 1;
        }
        for c in (1..=cells).rev() {
            self.start[c] = self.start[c - 1];
        }
        self.start[0] = 0;
    }

    /// Appends to `out` every candidate whose cell meets the square of half-side `reach`
    /// round `p`: all those within `reach` of `p` on both axes, and some further, then those
    /// whose centre is not finite. Cell by cell, ascending within a cell. `p` and `reach`
    /// must be finite (a NaN would answer one column); the callers scan every candidate
    /// otherwise.
    pub fn near(&self, p: [f64; 2], reach: f64, out: &mut Vec<u32>) {
        if self.cols == 0 {
            return;
        }
        let (c0, c1) = (self.col(p[0] - reach), self.col(p[0] + reach));
        let (r0, r1) = (self.row(p[1] - reach), self.row(p[1] + reach));
        for r in r0..=r1 {
            let (a, b) = (r * self.cols + c0, r * self.cols + c1);
            let span = self.start[a] as usize..self.start[b + 1] as usize;
            out.extend_from_slice(&self.items[span]);
        }
        out.extend_from_slice(&self.anywhere);
    }

    /// The column of `x`, clamped to the grid (a NaN gives column 0).
    fn col(&self, x: f64) -> usize {
        // Truncation is the floor at 0 and above (and no libm call).
        ((x / self.cell).max(0.0) as usize).min(self.cols - 1)
    }

    /// The row of `y`, clamped to the grid.
    fn row(&self, y: f64) -> usize {
        ((y / self.cell).max(0.0) as usize).min(self.rows - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn near_is_a_superset_of_the_square_and_never_repeats() {
        // Fixed-seed centres over a frame and past its edges; every query's answer holds
        // each candidate within the square exactly once.
        let mut rng = crate::testutil::XorShift(0x1234_5678_9abc_def1);
        let mut unit = move || rng.unit();
        for (w, h) in [(640, 480), (9, 9000), (1, 1), (16384, 16384)] {
            let centres: Vec<[f64; 2]> = (0..300)
                .map(|_| {
                    [
                        unit() * (w as f64 + 40.0) - 20.0,
                        unit() * (h as f64 + 40.0) - 20.0,
                    ]
                })
                .collect();
            let mut grid = Grid::default();
            grid.build(centres.iter().copied(), w, h);
            let mut near = Vec::new();
            for _ in 0..200 {
                let p = [unit() * w as f64, unit() * h as f64];
                let reach = unit() * 0.3 * w.max(h) as f64;
                near.clear();
                grid.near(p, reach, &mut near);
                let mut sorted = near.clone();
                sorted.sort_unstable();
                sorted.dedup();
                assert_eq!(sorted.len(), near.len(), "a candidate repeated");
                for (k, c) in centres.iter().enumerate() {
                    let inside = (c[0] - p[0]).abs() <= reach && (c[1] - p[1]).abs() <= reach;
                    if inside {
                        assert!(
                            near.contains(&(k as u32)),
                            "{w}x{h}: {c:?} near {p:?} {reach}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn a_centre_that_is_not_finite_is_in_every_answer() {
        let centres = [
            [5.0, 5.0],
            [f64::NAN, 3.0],
            [600.0, 400.0],
            [1.0, f64::INFINITY],
        ];
        let mut grid = Grid::default();
        grid.build(centres.iter().copied(), 640, 480);
        let mut near = Vec::new();
        grid.near([600.0, 400.0], 2.0, &mut near);
        assert_eq!(near, [2, 1, 3]);
    }

    #[test]
    fn a_frame_without_candidates_answers_nothing() {
        let mut grid = Grid::default();
        let mut near = Vec::new();
        grid.near([1.0, 1.0], 5.0, &mut near);
        grid.build(std::iter::empty(), 640, 480);
        grid.near([1.0, 1.0], 500.0, &mut near);
        assert!(near.is_empty());
    }
}
