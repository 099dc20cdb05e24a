//! Test helper: draws antialiased discs and squares through an affine map, so unit tests
//! have small, exact images without the scene renderer (which depends on this crate).

/// A grey frame.
pub struct Canvas {
    pub w: usize,
    pub h: usize,
    pub px: Vec<u8>,
}

impl Canvas {
    /// A `w` x `h` frame of grey level `bg`.
    pub fn new(w: usize, h: usize, bg: u8) -> Self {
        Self {
            w,
            h,
            px: vec![bg; w * h],
        }
    }

    /// The frame as a view.
    pub fn view(&self) -> crate::GrayView<'_> {
        crate::GrayView::new(&self.px, self.w, self.h).expect("canvas is consistent")
    }

    /// Paints level `v` where `inside(u)` holds, `u` the pixel mapped back through `inv`
    /// (image -> shape coordinates), with 4x4 supersampling.
    pub fn paint(&mut self, inv: &[[f64; 3]; 2], v: u8, inside: impl Fn([f64; 2]) -> bool) {
        for y in 0..self.h {
            for x in 0..self.w {
                let mut n = 0;
                for sy in 0..4 {
                    for sx in 0..4 {
                        let (px, py) = (
                            x as f64 + (sx as f64 + 0.5) / 4.0 - 0.5,
                            y as f64 + (sy as f64 + 0.5) / 4.0 - 0.5,
                        );
                        let u = [
                            inv[0][0] * px + inv[0][1] * py + inv[0][2],
                            inv[1][0] * px + inv[1][1] * py + inv[1][2],
                        ];
                        n += usize::from(inside(u));
                    }
                }
                if n > 0 {
                    let i = y * self.w + x;
                    let old = f64::from(self.px[i]);
                    let f = n as f64 / 16.0;
                    self.px[i] = (old * (1.0 - f) + f64::from(v) * f).round() as u8;
                }
            }
        }
    }

    /// Draws a marker-like target: a white square (`margin` units beyond the 8x8 square)
    /// with black discs `(center, diameter)` in marker units, placed by the affine map `a`
    /// (marker units -> pixels). Returns the map's inverse.
    pub fn target(&mut self, a: [[f64; 3]; 2], margin: f64, discs: &[([f64; 2], f64)]) {
        let inv = invert(a);
        self.paint(&inv, 220, |u| {
            (-margin..=8.0 + margin).contains(&u[0]) && (-margin..=8.0 + margin).contains(&u[1])
        });
        for &(c, d) in discs {
            self.paint(&inv, 20, |u| {
                (u[0] - c[0]).powi(2) + (u[1] - c[1]).powi(2) <= d * d / 4.0
            });
        }
    }

    /// Draws the real marker through `a`.
    pub fn marker(&mut self, a: [[f64; 3]; 2]) {
        let discs: Vec<_> = crate::marker::CIRCLES
            .iter()
            .map(|c| (c.center, c.diameter))
            .collect();
        self.target(a, 1.0, &discs);
    }
}

/// The affine map `scale * R(angle)` then `+ (tx, ty)`, as rows.
pub fn similarity(scale: f64, angle_deg: f64, t: [f64; 2]) -> [[f64; 3]; 2] {
    let (s, c) = angle_deg.to_radians().sin_cos();
    [[scale * c, -scale * s, t[0]], [scale * s, scale * c, t[1]]]
}

/// Applies an affine map given as rows.
pub fn apply(a: &[[f64; 3]; 2], u: [f64; 2]) -> [f64; 2] {
    [
        a[0][0] * u[0] + a[0][1] * u[1] + a[0][2],
        a[1][0] * u[0] + a[1][1] * u[1] + a[1][2],
    ]
}

fn invert(a: [[f64; 3]; 2]) -> [[f64; 3]; 2] {
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let (i00, i01, i10, i11) = (a[1][1] / det, -a[0][1] / det, -a[1][0] / det, a[0][0] / det);
    [
        [i00, i01, -(i00 * a[0][2] + i01 * a[1][2])],
        [i10, i11, -(i10 * a[0][2] + i11 * a[1][2])],
    ]
}
