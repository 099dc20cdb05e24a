//! A small static kd-tree for the k-NN stage: a few thousand points of a few dimensions
//! (one per SVM), built once when the model is loaded, queried without allocating.
//!
//! The tree is implicit: `order` is a permutation of the points such that for every range
//! `lo..hi` the median `mid = (lo + hi) / 2` is the node, `lo..mid` its lower side and
//! `mid + 1..hi` its upper side along `dims[mid]` (the dimension of widest spread).

/// Ranges of at most this many points are scanned, not split further.
const LEAF: usize = 6;

/// Deepest a search stack gets: the tree's depth is `log2(n / LEAF)`, under 32 for any `u32`
/// count of points.
const STACK: usize = 64;

/// The kd-tree over `n` points of dimension `dim` (the points themselves are copied in, in
/// tree order, so a search reads memory in order).
#[derive(Clone, Debug, Default)]
pub struct KdTree {
    dim: usize,
    order: Vec<u32>,
    dims: Vec<u8>,
    points: Vec<f32>,
}

impl KdTree {
    /// Builds the tree of the points `data` (row-major, `dim` values each).
    pub fn build(data: &[f32], dim: usize) -> Self {
        let n = data.len().checked_div(dim).unwrap_or(0);
        let mut t = Self {
            dim,
            order: (0..n as u32).collect(),
            dims: vec![0; n],
            points: Vec::new(),
        };
        t.split(data, 0, n);
        t.points = t
            .order
            .iter()
            .flat_map(|&i| {
                data[i as usize * dim..(i as usize + 1) * dim]
                    .iter()
                    .copied()
            })
            .collect();
        t
    }

    fn split(&mut self, data: &[f32], lo: usize, hi: usize) {
        if hi <= lo + LEAF {
            return;
        }
        let dim = self.dim;
        // The dimension of widest spread.
        let mut best = (0usize, -1.0f32);
        for d in 0..dim {
            let (mut mn, mut mx) = (f32::INFINITY, f32::NEG_INFINITY);
            for &i in &self.order[lo..hi] {
                let v = data[i as usize * dim + d];
                mn = mn.min(v);
                mx = mx.max(v);
            }
            if mx - mn > best.1 {
                best = (d, mx - mn);
            }
        }
        let d = best.0;
        let mid = (lo + hi) / 2;
        self.order[lo..hi].select_nth_unstable_by(mid - lo, |&a, &b| {
            data[a as usize * dim + d].total_cmp(&data[b as usize * dim + d])
        });
        self.dims[mid] = d as u8;
        self.split(data, lo, mid);
        self.split(data, mid + 1, hi);
    }

    /// Offers point `j` (tree order) at squared distance `d2` to the sorted `best`.
    #[inline]
    fn offer(&self, j: usize, d2: f32, best: &mut [(f32, u32)]) {
        let k = best.len();
        if d2 < best[k - 1].0 {
            let mut s = k - 1;
            while s > 0 && best[s - 1].0 > d2 {
                best[s] = best[s - 1];
                s -= 1;
            }
            best[s] = (d2, self.order[j]);
        }
    }

    #[inline]
    fn dist2(&self, j: usize, q: &[f32]) -> f32 {
        let p = &self.points[j * self.dim..(j + 1) * self.dim];
        p.iter().zip(q).map(|(a, b)| (a - b) * (a - b)).sum()
    }

    /// Fills `best` (ascending squared distance, point index) with the `best.len()` nearest
    /// points to `q` (indices into the points the tree was built from); unused slots keep an
    /// infinite distance. Allocates nothing.
    pub fn nearest(&self, q: &[f32], best: &mut [(f32, u32)]) {
        best.fill((f32::INFINITY, 0));
        if best.is_empty() || q.len() != self.dim || self.order.is_empty() {
            return;
        }
        let k = best.len();
        // Ranges still to search, each with the squared distance of its splitting plane
        // from `q` (a lower bound for every point in it, along one axis).
        let mut stack = [(0u32, 0u32, 0.0f32); STACK];
        stack[0] = (0, self.order.len() as u32, 0.0);
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (lo, hi, bound) = stack[top];
            let (lo, hi) = (lo as usize, hi as usize);
            if hi <= lo || bound >= best[k - 1].0 {
                continue;
            }
            if hi <= lo + LEAF {
                for j in lo..hi {
                    let d2 = self.dist2(j, q);
                    self.offer(j, d2, best);
                }
                continue;
            }
            let mid = (lo + hi) / 2;
            let d2 = self.dist2(mid, q);
            self.offer(mid, d2, best);
            let d = usize::from(self.dims[mid]);
            let diff = q[d] - self.points[mid * self.dim + d];
            let (near, far) = if diff < 0.0 {
                ((lo, mid), (mid + 1, hi))
            } else {
                ((mid + 1, hi), (lo, mid))
            };
            // Far side first on the stack, so the near side is searched first.
            if top + 2 > STACK {
                // Cannot happen for trees of u32 size (depth < 32); search no further.
                continue;
            }
            stack[top] = (far.0 as u32, far.1 as u32, diff * diff);
            stack[top + 1] = (near.0 as u32, near.1 as u32, 0.0);
            top += 2;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_same_neighbours_as_brute_force() {
        let mut s = 12345u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 33) as f32 / (1u64 << 31) as f32) * 10.0 - 5.0
        };
        let dim = 5;
        let data: Vec<f32> = (0..2000 * dim).map(|_| rnd()).collect();
        let tree = KdTree::build(&data, dim);
        for _ in 0..50 {
            let q: Vec<f32> = (0..dim).map(|_| rnd()).collect();
            let mut best = [(0.0, 0); 7];
            tree.nearest(&q, &mut best);
            let mut all: Vec<(f32, u32)> = (0..2000)
                .map(|i| {
                    let p = &data[i * dim..(i + 1) * dim];
                    (
                        p.iter().zip(&q).map(|(a, b)| (a - b) * (a - b)).sum(),
                        i as u32,
                    )
                })
                .collect();
            all.sort_by(|a, b| a.0.total_cmp(&b.0));
            assert_eq!(
                best.iter().map(|b| b.1).collect::<Vec<_>>(),
                all[..7].iter().map(|b| b.1).collect::<Vec<_>>()
            );
        }
    }
}
