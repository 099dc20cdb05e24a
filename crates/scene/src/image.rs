//! Owned 8-bit grayscale images: what the renderer produces.

use follower_core::GrayView;

/// An owned, tightly packed, row-major 8-bit grayscale image.
///
/// `data.len()` should be `width * height`; the fields are public for easy construction, and
/// every method copes with an inconsistent buffer without panicking (see [`GrayImage::view`]).
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct GrayImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height` pixels, row by row from the top-left.
    pub data: Vec<u8>,
}

impl GrayImage {
    /// A `width` x `height` image with every pixel set to `fill`.
    pub fn new(width: usize, height: usize, fill: u8) -> Self {
        Self {
            width,
            height,
            data: vec![fill; width.saturating_mul(height)],
        }
    }

    /// Wraps `data` as a `width` x `height` image, or `None` if the length is not
    /// `width * height`.
    pub fn from_raw(width: usize, height: usize, data: Vec<u8>) -> Option<Self> {
        (width.checked_mul(height) == Some(data.len())).then_some(Self {
            width,
            height,
            data,
        })
    }

    /// The image as the detector's input type.
    ///
    /// If `data` is shorter than `width * height` (the fields are public), this views an empty
    /// 0 x 0 image instead of panicking.
    pub fn view(&self) -> GrayView<'_> {
        match GrayView::new(&self.data, self.width, self.height) {
            Ok(v) => v,
            Err(_) => empty_view(),
        }
    }

    /// The pixel at (`x`, `y`), or `None` outside the image.
    pub fn get(&self, x: usize, y: usize) -> Option<u8> {
        if x >= self.width || y >= self.height {
            return None;
        }
        self.data.get(y * self.width + x).copied()
    }

    /// Mean intensity of the pixels whose centres lie within `radius` of `center` (OpenCV
    /// convention: pixel centres at integer coordinates), or `None` if there are none.
    pub fn mean_in_disc(&self, center: [f64; 2], radius: f64) -> Option<f64> {
        let (mut sum, mut n) = (0.0, 0usize);
        let r2 = radius * radius;
        let y0 = (center[1] - radius).floor().max(0.0) as usize;
        let x0 = (center[0] - radius).floor().max(0.0) as usize;
        let y1 = (center[1] + radius).ceil().max(0.0) as usize;
        let x1 = (center[0] + radius).ceil().max(0.0) as usize;
        for y in y0..=y1.min(self.height.saturating_sub(1)) {
            for x in x0..=x1.min(self.width.saturating_sub(1)) {
                let (dx, dy) = (x as f64 - center[0], y as f64 - center[1]);
                if dx * dx + dy * dy <= r2 {
                    if let Some(v) = self.get(x, y) {
                        sum += f64::from(v);
                        n += 1;
                    }
                }
            }
        }
        (n > 0).then(|| sum / n as f64)
    }

    /// Mean intensity of the whole image (0 for an empty image).
    pub fn mean(&self) -> f64 {
        if self.data.is_empty() {
            return 0.0;
        }
        self.data.iter().map(|&v| f64::from(v)).sum::<f64>() / self.data.len() as f64
    }
}

fn empty_view() -> GrayView<'static> {
    // A 0 x 0 view of an empty slice needs no bytes, so this cannot fail; fall back to a
    // 1 x 1 view of a static pixel to stay panic-free whatever GrayView's rules become.
    static PIXEL: [u8; 1] = [0];
    match GrayView::new(&[], 0, 0) {
        Ok(v) => v,
        Err(_) => match GrayView::new(&PIXEL, 1, 1) {
            Ok(v) => v,
            Err(_) => unreachable!("a 1x1 view of one byte is valid"),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn new_view_and_get() {
        let mut img = GrayImage::new(4, 3, 7);
        img.data[4 * 2 + 3] = 9;
        assert_eq!(img.get(3, 2), Some(9));
        assert_eq!(img.get(4, 0), None);
        let v = img.view();
        assert_eq!((v.width(), v.height()), (4, 3));
        assert_eq!(v.get(3, 2), 9);
    }

    #[test]
    fn inconsistent_buffer_views_empty() {
        let img = GrayImage {
            width: 10,
            height: 10,
            data: vec![0; 5],
        };
        assert_eq!(img.view().width(), 0);
        assert!(GrayImage::from_raw(2, 2, vec![0; 3]).is_none());
        assert!(GrayImage::from_raw(2, 2, vec![0; 4]).is_some());
    }

    #[test]
    fn disc_mean() {
        let img = GrayImage::new(5, 5, 100);
        assert_eq!(img.mean_in_disc([2.0, 2.0], 1.0), Some(100.0));
        assert_eq!(img.mean_in_disc([-10.0, -10.0], 1.0), None);
        assert_eq!(img.mean(), 100.0);
    }
}
