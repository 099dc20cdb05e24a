//! What can be put in front of the camera: a white rectangle of paper carrying black discs.
//!
//! Coordinates are target units, x right and y down along the print, origin at the top-left
//! corner of the printed area (for the marker, the 8 x 8 square of
//! [`follower_core::marker`]). The paper may extend beyond the printed area by a margin.
//! The marker table is never copied here: [`Target::marker`] reads
//! [`follower_core::marker::CIRCLES`].

use follower_core::marker::{Role, CIRCLES, MARKER_SIDE_UNITS};

/// A filled black disc on a target, in target units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disc {
    /// Centre.
    pub center: [f64; 2],
    /// Diameter.
    pub diameter: f64,
    /// The marker circle this disc is, for the genuine marker only.
    pub role: Option<Role>,
}

/// Which kind of target this is: the genuine marker or a decoy.
#[derive(Clone, Debug, PartialEq)]
pub enum TargetKind {
    /// The real four-circle marker.
    Marker,
    /// The marker mirrored left to right (a print seen from behind): must be rejected.
    MirroredMarker,
    /// Four equal circles in the marker's square layout.
    EqualSquare,
    /// The marker's layout with other diameters (TL, TR, BR, BL).
    Ratios([f64; 4]),
    /// A regular grid of equal dots.
    DotGrid {
        /// Rows of dots.
        rows: usize,
        /// Columns of dots.
        cols: usize,
    },
    /// Discs at random places, from [`Target::random_discs`].
    RandomDiscs,
    /// Anything else built with [`Target::custom`].
    Custom,
}

/// A white paper rectangle with black discs.
#[derive(Clone, Debug, PartialEq)]
pub struct Target {
    /// Kind, for the truth record.
    pub kind: TargetKind,
    /// Width and height of the printed area, units.
    pub size: [f64; 2],
    /// Extra white paper around the printed area, units: left, top, right, bottom.
    pub margin: [f64; 4],
    /// The point the pose places (and whose projection is `center_px`), units.
    pub anchor: [f64; 2],
    /// The discs.
    pub discs: Vec<Disc>,
    /// Reflectance of the paper, 0..1 (default 0.85).
    pub paper: f64,
    /// Reflectance of the ink, 0..1 (default 0.06).
    pub ink: f64,
}

/// Default paper reflectance.
pub const DEFAULT_PAPER: f64 = 0.85;
/// Default ink reflectance.
pub const DEFAULT_INK: f64 = 0.06;

impl Target {
    /// The genuine marker: 8 x 8 units, discs from [`follower_core::marker::CIRCLES`],
    /// anchor at its centre (4, 4), no margin.
    pub fn marker() -> Self {
        let discs = CIRCLES
            .iter()
            .map(|c| Disc {
                center: c.center,
                diameter: c.diameter,
                role: Some(c.role),
            })
            .collect();
        let mut t = Self::custom([MARKER_SIDE_UNITS, MARKER_SIDE_UNITS], discs);
        t.kind = TargetKind::Marker;
        t
    }

    /// The marker mirrored left to right (x -> 8 - x): the 3-unit disc is top-right, the
    /// clockwise order of sizes reversed. Disc roles are `None` (it is not a marker), disc
    /// `i` is the mirror image of marker circle `i`.
    pub fn mirrored_marker() -> Self {
        let mut t = Self::marker();
        t.kind = TargetKind::MirroredMarker;
        for d in &mut t.discs {
            d.center[0] = MARKER_SIDE_UNITS - d.center[0];
            d.role = None;
        }
        t
    }

    /// Four equal 2.5-unit circles at the marker's circle centres.
    pub fn equal_square() -> Self {
        let mut t = Self::ratios(&[2.5; 4]);
        t.kind = TargetKind::EqualSquare;
        t
    }

    /// The marker's layout (centres TL (2, 2), TR (6, 2), BR (6, 6), BL (2, 6) on an 8 x 8
    /// square) with other diameters, in units, in the order TL, TR, BR, BL. A diameter above 4
    /// reaches past the square's edge (add a margin), and neighbours overlap when their
    /// diameters add up to more than 8; nothing stops either. Disc roles are `None`.
    pub fn ratios(diameters: &[f64; 4]) -> Self {
        let mut t = Self::marker();
        t.kind = TargetKind::Ratios(*diameters);
        for (d, &dia) in t.discs.iter_mut().zip(diameters) {
            d.diameter = dia;
            d.role = None;
        }
        t
    }

    /// A `rows` x `cols` grid of dots of `diameter` units, `pitch` units apart, on paper of
    /// `cols * pitch` x `rows * pitch` units (half a pitch of paper around the outer dots),
    /// anchored at its centre.
    pub fn dot_grid(rows: usize, cols: usize, pitch: f64, diameter: f64) -> Self {
        let mut discs = Vec::with_capacity(rows.saturating_mul(cols).min(1 << 16));
        for r in 0..rows {
            for c in 0..cols {
                discs.push(Disc {
                    center: [(c as f64 + 0.5) * pitch, (r as f64 + 0.5) * pitch],
                    diameter,
                    role: None,
                });
            }
        }
        let mut t = Self::custom([cols as f64 * pitch, rows as f64 * pitch], discs);
        t.kind = TargetKind::DotGrid { rows, cols };
        t
    }

    /// Up to `count` non-overlapping discs of 1 to 3 units, placed at random (from `seed`) on
    /// an 8 x 8 paper, at least 0.3 units apart and from the edge (placement gives up on a
    /// disc after 200 tries, so crowded requests get fewer discs).
    pub fn random_discs(count: usize, seed: u64) -> Self {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let mut discs: Vec<Disc> = Vec::new();
        let side = MARKER_SIDE_UNITS;
        for _ in 0..count.min(64) {
            for _ in 0..200 {
                let diameter = rng.gen_range(1.0..3.0);
                let r = diameter / 2.0 + 0.3;
                if 2.0 * r >= side {
                    continue;
                }
                let center = [rng.gen_range(r..side - r), rng.gen_range(r..side - r)];
                let clear = discs.iter().all(|d| {
                    let gap = (d.center[0] - center[0]).hypot(d.center[1] - center[1]);
                    gap > d.diameter / 2.0 + diameter / 2.0 + 0.3
                });
                if clear {
                    discs.push(Disc {
                        center,
                        diameter,
                        role: None,
                    });
                    break;
                }
            }
        }
        let mut t = Self::custom([side, side], discs);
        t.kind = TargetKind::RandomDiscs;
        t
    }

    /// Any paper of `size` units carrying `discs`, anchored at its centre.
    pub fn custom(size: [f64; 2], discs: Vec<Disc>) -> Self {
        Self {
            kind: TargetKind::Custom,
            size,
            margin: [0.0; 4],
            anchor: [size[0] / 2.0, size[1] / 2.0],
            discs,
            paper: DEFAULT_PAPER,
            ink: DEFAULT_INK,
        }
    }

    /// The same target with `units` of white paper on every side.
    pub fn with_margin(self, units: f64) -> Self {
        self.with_margins([units; 4])
    }

    /// The same target with white paper margins (left, top, right, bottom), units.
    pub fn with_margins(mut self, margins: [f64; 4]) -> Self {
        self.margin = margins;
        self
    }

    /// The same target with paper reflectance `paper` (0..1).
    pub fn with_paper(mut self, paper: f64) -> Self {
        self.paper = paper;
        self
    }

    /// The same target with ink reflectance `ink` (0..1).
    pub fn with_ink(mut self, ink: f64) -> Self {
        self.ink = ink;
        self
    }

    /// Whether this is the genuine (unmirrored) marker.
    pub fn is_marker(&self) -> bool {
        self.kind == TargetKind::Marker
    }

    /// The paper's extent in units: `[x0, y0, x1, y1]` (printed area plus margins).
    pub fn paper_rect(&self) -> [f64; 4] {
        [
            -self.margin[0],
            -self.margin[1],
            self.size[0] + self.margin[2],
            self.size[1] + self.margin[3],
        ]
    }

    /// The unit length in metres for a printed width of `width_m` (for the marker, its side:
    /// `width_m / 8`).
    pub fn unit_for_width(&self, width_m: f64) -> f64 {
        if self.size[0] > 0.0 {
            width_m / self.size[0]
        } else {
            0.0
        }
    }

    /// Checks sizes, margins, reflectances and discs for finite, sensible values.
    pub fn validate(&self) -> Result<(), super::SceneError> {
        use super::SceneError;
        if !(self.size[0].is_finite()
            && self.size[1].is_finite()
            && self.size[0] > 0.0
            && self.size[1] > 0.0)
        {
            return Err(SceneError::new(
                "target.size",
                format!("must be positive, got {:?}", self.size),
            ));
        }
        if self.margin.iter().any(|m| !(m.is_finite() && *m >= 0.0)) {
            return Err(SceneError::new(
                "target.margin",
                format!("must be non-negative, got {:?}", self.margin),
            ));
        }
        if !(self.anchor[0].is_finite() && self.anchor[1].is_finite()) {
            return Err(SceneError::new(
                "target.anchor",
                "must be finite".to_string(),
            ));
        }
        for (key, v) in [("target.paper", self.paper), ("target.ink", self.ink)] {
            if !(v.is_finite() && (0.0..=1.5).contains(&v)) {
                return Err(SceneError::new(key, format!("must be in 0..1.5, got {v}")));
            }
        }
        for d in &self.discs {
            if !(d.center[0].is_finite()
                && d.center[1].is_finite()
                && d.diameter.is_finite()
                && d.diameter >= 0.0)
            {
                return Err(SceneError::new("target.discs", format!("bad disc {d:?}")));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marker_comes_from_the_detector_table() {
        let m = Target::marker();
        assert!(m.is_marker());
        assert_eq!(m.discs.len(), 4);
        for (d, c) in m.discs.iter().zip(CIRCLES) {
            assert_eq!(
                (d.center, d.diameter, d.role),
                (c.center, c.diameter, Some(c.role))
            );
        }
        assert_eq!(m.anchor, [4.0, 4.0]);
        assert_eq!(m.unit_for_width(0.096), 0.012);
    }

    #[test]
    fn mirrored_marker_is_mirrored() {
        let m = Target::mirrored_marker();
        assert!(!m.is_marker());
        // The largest disc (3 units) is top-right, the smallest (1.5) bottom-left.
        let largest = m.discs.iter().fold(
            m.discs[0],
            |a, &b| if b.diameter > a.diameter { b } else { a },
        );
        assert_eq!((largest.center, largest.diameter), ([6.0, 2.0], 3.0));
        let smallest = m.discs.iter().fold(
            m.discs[0],
            |a, &b| if b.diameter < a.diameter { b } else { a },
        );
        assert_eq!(smallest.center, [2.0, 6.0]);
        // Going clockwise from the top-left the sizes run 2.5, 3, 2, 1.5 instead of 3, 2.5,
        // 1.5, 2: the order is reversed.
        let at = |c: [f64; 2]| m.discs.iter().find(|d| d.center == c).map(|d| d.diameter);
        assert_eq!(
            [
                at([2.0, 2.0]),
                at([6.0, 2.0]),
                at([6.0, 6.0]),
                at([2.0, 6.0])
            ],
            [Some(2.5), Some(3.0), Some(2.0), Some(1.5)]
        );
    }

    #[test]
    fn decoys() {
        let e = Target::equal_square();
        assert!(e
            .discs
            .iter()
            .all(|d| d.diameter == 2.5 && d.role.is_none()));
        let r = Target::ratios(&[1.0, 1.0, 2.0, 2.0]);
        assert_eq!(r.discs[2].diameter, 2.0);
        assert_eq!(r.discs[2].center, [6.0, 6.0]);
        let g = Target::dot_grid(3, 4, 2.0, 1.0);
        assert_eq!(g.discs.len(), 12);
        assert_eq!(g.size, [8.0, 6.0]);
        assert_eq!(g.anchor, [4.0, 3.0]);
        assert_eq!(g.discs[5].center, [3.0, 3.0]);
        assert_eq!(
            Target::marker().with_margin(0.5).paper_rect(),
            [-0.5, -0.5, 8.5, 8.5]
        );
        assert!(Target::marker().validate().is_ok());
        let r = Target::random_discs(5, 3);
        assert_eq!(r, Target::random_discs(5, 3));
        assert!(!r.discs.is_empty() && r.discs.len() <= 5);
        for (i, a) in r.discs.iter().enumerate() {
            assert!(a.center[0] - a.diameter / 2.0 > 0.0 && a.center[0] + a.diameter / 2.0 < 8.0);
            for b in &r.discs[i + 1..] {
                let gap = (a.center[0] - b.center[0]).hypot(a.center[1] - b.center[1]);
                assert!(gap > (a.diameter + b.diameter) / 2.0);
            }
        }
        assert!(Target::marker().with_margin(-1.0).validate().is_err());
    }
}
