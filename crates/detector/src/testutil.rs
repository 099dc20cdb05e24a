//! Test helper: small frames rendered by `follower-scene`, drawn in pixels.
//!
//! A [`Sheet`] is a scene whose camera maps target units one to one onto pixels: a target
//! facing it at [`DEPTH_M`] with a unit of `DEPTH_M / FOCAL_PX` metres is drawn at one pixel
//! per unit, so shapes are given in pixel coordinates (pixel centres at integers, the
//! renderer's convention). The focal length is long, so perspective across these small
//! frames is negligible even for a tilted target. Without effects, a reflectance of `v / 255`
//! renders as grey level `v`, so the levels are given as bytes.

use follower_scene::{
    Background, Camera, Disc, Effects, GrayImage, MarkerPose, PlacedTarget, Rendered, Scene, Target,
};

/// Focal length of a sheet's camera, pixels.
pub const FOCAL_PX: f64 = 10_000.0;

/// Distance of a sheet's targets from the camera, metres.
pub const DEPTH_M: f64 = 10.0;

/// The reflectance that renders as grey level `v`.
pub fn level(v: u8) -> f64 {
    f64::from(v) / 255.0
}

/// A frame being composed: targets drawn in order, later ones covering earlier ones.
pub struct Sheet {
    scene: Scene,
}

impl Sheet {
    /// A `w` x `h` frame of grey level `bg`, no effects.
    pub fn new(w: usize, h: usize, bg: u8) -> Self {
        Self {
            scene: Scene::new(Camera::new(w, h, FOCAL_PX))
                .with_background(Background::Flat(level(bg))),
        }
    }

    /// The same sheet with `effects` (noise, say) over the whole frame.
    pub fn effects(mut self, effects: Effects) -> Self {
        self.scene = self.scene.with_effects(effects);
        self
    }

    /// Paper of level `paper` over the pixel rectangle `[x0, y0, x1, y1]`, carrying discs
    /// (`centre`, `diameter`, in pixels) of level `ink`.
    pub fn paper(self, rect: [f64; 4], paper: u8, discs: &[([f64; 2], f64)], ink: u8) -> Self {
        let [x0, y0, x1, y1] = rect;
        let discs = discs
            .iter()
            .map(|&(c, diameter)| Disc {
                center: [c[0] - x0, c[1] - y0],
                diameter,
                role: None,
            })
            .collect();
        let target = Target::custom([x1 - x0, y1 - y0], discs)
            .with_paper(level(paper))
            .with_ink(level(ink));
        self.placed(target, 1.0, [x0, y0])
    }

    /// `target` facing the camera, not turned, at `px_per_unit` pixels per unit, its point
    /// (0, 0) at pixel `origin_px`: pixel = `origin_px + px_per_unit * u`. (Its anchor is
    /// moved to the point the optical axis meets, so its truth's `center_px` is the frame's
    /// principal point.)
    pub fn placed(mut self, mut target: Target, px_per_unit: f64, origin_px: [f64; 2]) -> Self {
        let cam = &self.scene.camera;
        target.anchor = [
            (cam.cx - origin_px[0]) / px_per_unit,
            (cam.cy - origin_px[1]) / px_per_unit,
        ];
        self.scene = self.scene.with_target(PlacedTarget::new(
            target,
            MarkerPose::facing(DEPTH_M),
            px_per_unit * DEPTH_M / FOCAL_PX,
        ));
        self
    }

    /// `target` at `px_per_unit` pixels per unit (when facing the camera), its anchor at the
    /// frame's principal point (`w / 2`, `h / 2`), turned by `yaw_deg`, `pitch_deg` and
    /// `roll_deg` about it (`follower_scene::pose`'s convention: a positive roll turns it
    /// clockwise in the image, a pitch of `a` shortens its vertical by `cos(a)`).
    pub fn turned(
        mut self,
        target: Target,
        px_per_unit: f64,
        [yaw_deg, pitch_deg, roll_deg]: [f64; 3],
    ) -> Self {
        let pose = MarkerPose::facing(DEPTH_M)
            .yaw(yaw_deg)
            .pitch(pitch_deg)
            .roll(roll_deg);
        self.scene = self.scene.with_target(PlacedTarget::new(
            target,
            pose,
            px_per_unit * DEPTH_M / FOCAL_PX,
        ));
        self
    }

    /// The frame and the truth of its targets.
    pub fn render(&self) -> Rendered {
        self.scene.render()
    }

    /// The frame alone.
    pub fn image(&self) -> GrayImage {
        self.render().image
    }
}

/// The genuine marker with a 1-unit paper margin, paper at level 220 and ink at 20.
pub fn marker() -> Target {
    Target::marker()
        .with_margin(1.0)
        .with_paper(level(220))
        .with_ink(level(20))
}

/// A fixed-seed xorshift64 generator, for the tests that draw many floats (cheaper to read
/// than a proptest strategy where the draws are windows and coordinates, not the input).
pub struct XorShift(pub u64);

impl XorShift {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// A float in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sheet_draws_in_pixels_at_exact_levels() {
        // A 20 x 10 paper at (10, 5), a disc of 8 px at (20, 10) on it.
        let img = Sheet::new(40, 30, 90)
            .paper([10.0, 5.0, 30.0, 15.0], 220, &[([20.0, 10.0], 8.0)], 20)
            .image();
        let at = |x, y| img.get(x, y).expect("inside");
        assert_eq!(at(2, 2), 90, "background");
        assert_eq!(at(12, 7), 220, "paper");
        assert_eq!(at(20, 10), 20, "ink");
        // Pixel 10 straddles the paper's left edge at x = 10 (pixels cover [i - 0.5, i + 0.5]).
        assert_eq!(at(9, 10), 90);
        assert_eq!(at(10, 10), 155);
        assert_eq!(at(11, 10), 220);
    }
}
