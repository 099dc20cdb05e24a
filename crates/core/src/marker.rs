//! The four-circle marker's exact geometry, in marker units.
//!
//! A white square of 8 x 8 units carries four filled black circles (x right, y down, origin at
//! the square's top-left corner). Diameters are in the ratio 3:4:5:6, so every pair of circles
//! has a unique diameter ratio, and the clockwise order TL -> TR -> BR -> BL makes the marker
//! chiral: a mirrored print reverses it.
//!
//! ```
//! use follower_core::marker::{Role, MARKER_SIDE_UNITS};
//! assert_eq!(Role::TL.diameter(), 3.0);
//! assert_eq!(Role::BR.center(), [6.0, 6.0]);
//! // The default 96 mm print has a 12 mm unit, so TL is 36 mm across.
//! assert!((0.096 / MARKER_SIDE_UNITS * Role::TL.diameter() - 0.036).abs() < 1e-12);
//! ```

/// Side of the white square, in marker units.
pub const MARKER_SIDE_UNITS: f64 = 8.0;

/// The marker's center point, in marker units: what `center_px` is the image of.
pub const MARKER_CENTER: [f64; 2] = [4.0, 4.0];

/// Default printed side of the marker in metres (12 mm unit).
pub const DEFAULT_MARKER_SIZE_M: f64 = 0.096;

/// One of the marker's four circles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Role {
    /// Top-left, diameter 3 units (the largest).
    TL = 0,
    /// Top-right, diameter 2.5 units.
    TR = 1,
    /// Bottom-right, diameter 1.5 units (the smallest).
    BR = 2,
    /// Bottom-left, diameter 2 units.
    BL = 3,
}

impl Role {
    /// All roles in clockwise order from the top-left.
    pub const ALL: [Role; 4] = [Role::TL, Role::TR, Role::BR, Role::BL];

    /// Index 0..4 in clockwise order from the top-left.
    #[inline]
    pub fn index(self) -> usize {
        self as usize
    }

    /// The role with index `i` (modulo 4).
    #[inline]
    pub fn from_index(i: usize) -> Role {
        Self::ALL[i % 4]
    }

    /// Name as used in the JSON output: "TL", "TR", "BR", "BL".
    pub fn name(self) -> &'static str {
        match self {
            Role::TL => "TL",
            Role::TR => "TR",
            Role::BR => "BR",
            Role::BL => "BL",
        }
    }

    /// Circle center in marker units.
    #[inline]
    pub fn center(self) -> [f64; 2] {
        CIRCLES[self.index()].center
    }

    /// Circle diameter in marker units.
    #[inline]
    pub fn diameter(self) -> f64 {
        CIRCLES[self.index()].diameter
    }
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A circle of the marker, in marker units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CircleSpec {
    /// Which circle.
    pub role: Role,
    /// Center (x right, y down, origin top-left of the white square).
    pub center: [f64; 2],
    /// Diameter.
    pub diameter: f64,
}

/// The four circles, indexed by [`Role::index`].
pub const CIRCLES: [CircleSpec; 4] = [
    CircleSpec {
        role: Role::TL,
        center: [2.0, 2.0],
        diameter: 3.0,
    },
    CircleSpec {
        role: Role::TR,
        center: [6.0, 2.0],
        diameter: 2.5,
    },
    CircleSpec {
        role: Role::BR,
        center: [6.0, 6.0],
        diameter: 1.5,
    },
    CircleSpec {
        role: Role::BL,
        center: [2.0, 6.0],
        diameter: 2.0,
    },
];

/// Points of the white square, in marker units, that no circle covers and that lie at least
/// 0.45 units from every circle's edge: a real marker is bright there.
pub const PAPER_POINTS: [[f64; 2]; 13] = [
    [4.0, 4.0],
    [4.1, 2.0],
    [2.0, 4.2],
    [6.0, 4.1],
    [4.1, 6.0],
    [0.3, 0.3],
    [7.7, 0.3],
    [7.7, 7.7],
    [0.3, 7.7],
    [4.0, 0.3],
    [0.3, 4.0],
    [7.7, 4.0],
    [4.0, 7.7],
];

/// Whether `p` (marker units) lies more than `clearance` units outside every circle.
///
/// ```
/// use follower_core::marker::clear_of_circles;
/// assert!(clear_of_circles([4.0, 4.0], 0.45));
/// assert!(!clear_of_circles([2.0, 3.6], 0.45)); // 0.1 units below TL's edge
/// ```
pub fn clear_of_circles(p: [f64; 2], clearance: f64) -> bool {
    CIRCLES.iter().all(|c| {
        let d = ((p[0] - c.center[0]).powi(2) + (p[1] - c.center[1]).powi(2)).sqrt();
        d - c.diameter / 2.0 >= clearance
    })
}

/// Calls `f` with every point of a grid of `step` units over the white square whose distance
/// to every circle's edge and to the square's border is at least `clearance` units: the
/// paper that a real marker shows between its circles.
///
/// ```
/// use follower_core::marker::for_each_paper_point;
/// let mut n = 0;
/// for_each_paper_point(0.5, 0.45, |_| n += 1);
/// assert!(n > 100);
/// ```
pub fn for_each_paper_point(step: f64, clearance: f64, mut f: impl FnMut([f64; 2])) {
    let steps = ((MARKER_SIDE_UNITS - 2.0 * 0.2) / step).floor() as usize;
    for iy in 0..=steps {
        for ix in 0..=steps {
            let p = [0.2 + ix as f64 * step, 0.2 + iy as f64 * step];
            if clear_of_circles(p, clearance) {
                f(p);
            }
        }
    }
}

/// The geometry of one pair of circles (the pair table of docs/marker.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairSpec {
    /// The larger circle of the pair.
    pub large: Role,
    /// The smaller circle of the pair.
    pub small: Role,
    /// Center distance in marker units.
    pub distance: f64,
    /// Small diameter / large diameter.
    pub diameter_ratio: f64,
    /// Center distance / large diameter.
    pub distance_over_large: f64,
}

const fn pair(large: Role, small: Role) -> PairSpec {
    let a = CIRCLES[large as usize];
    let b = CIRCLES[small as usize];
    let dx = a.center[0] - b.center[0];
    let dy = a.center[1] - b.center[1];
    // Side pairs are 4 units apart, diagonals 4*sqrt(2); const fn has no sqrt.
    let distance = if dx == 0.0 || dy == 0.0 {
        4.0
    } else {
        5.656_854_249_492_381
    };
    PairSpec {
        large,
        small,
        distance,
        diameter_ratio: b.diameter / a.diameter,
        distance_over_large: distance / a.diameter,
    }
}

/// All six pairs, larger circle first.
pub const PAIRS: [PairSpec; 6] = [
    pair(Role::TL, Role::TR),
    pair(Role::TL, Role::BL),
    pair(Role::TR, Role::BR),
    pair(Role::BL, Role::BR),
    pair(Role::TL, Role::BR),
    pair(Role::TR, Role::BL),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pair_table_matches_design() {
        let expect = [
            (Role::TL, Role::TR, 4.0, 0.833, 1.333),
            (Role::TL, Role::BL, 4.0, 0.667, 1.333),
            (Role::TR, Role::BR, 4.0, 0.600, 1.600),
            (Role::BL, Role::BR, 4.0, 0.750, 2.000),
            (Role::TL, Role::BR, 5.657, 0.500, 1.886),
            (Role::TR, Role::BL, 5.657, 0.800, 2.263),
        ];
        for (p, e) in PAIRS.iter().zip(expect) {
            assert_eq!((p.large, p.small), (e.0, e.1));
            assert!((p.distance - e.2).abs() < 1e-3);
            assert!((p.diameter_ratio - e.3).abs() < 1e-3);
            assert!((p.distance_over_large - e.4).abs() < 1e-3);
            let (a, b) = (p.large.center(), p.small.center());
            assert!(
                (((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt() - p.distance).abs() < 1e-12
            );
        }
    }

    #[test]
    fn diameter_ratios_are_unique() {
        for (i, a) in PAIRS.iter().enumerate() {
            for b in &PAIRS[i + 1..] {
                assert!((a.diameter_ratio - b.diameter_ratio).abs() > 0.03);
            }
        }
    }

    #[test]
    fn paper_points_are_clear_of_circles() {
        for p in PAPER_POINTS {
            assert!((0.0..=8.0).contains(&p[0]) && (0.0..=8.0).contains(&p[1]));
            for c in CIRCLES {
                let d = ((p[0] - c.center[0]).powi(2) + (p[1] - c.center[1]).powi(2)).sqrt();
                assert!(
                    d - c.diameter / 2.0 >= 0.45,
                    "{p:?} too close to {:?}",
                    c.role
                );
            }
        }
    }
}
