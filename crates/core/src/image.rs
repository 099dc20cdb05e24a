//! Borrowed 8-bit grayscale images: the detector's only input type.

use crate::error::ImageError;

/// A borrowed, row-major, 8-bit grayscale image.
///
/// `stride` is the distance in bytes between the starts of two rows (at least `width`), so a
/// padded camera buffer (a Y plane with stride padding) can be viewed without a copy.
///
/// ```
/// use follower_core::GrayView;
/// let px = [0u8, 1, 2, 3, 4, 5];
/// let img = GrayView::new(&px, 3, 2).unwrap();
/// assert_eq!(img.get(2, 1), 5);
/// assert_eq!(img.row(1), &[3, 4, 5]);
/// ```
#[derive(Clone, Copy, Debug)]
pub struct GrayView<'a> {
    data: &'a [u8],
    width: usize,
    height: usize,
    stride: usize,
}

impl<'a> GrayView<'a> {
    /// Views `data` as a tightly packed `width` x `height` image.
    pub fn new(data: &'a [u8], width: usize, height: usize) -> Result<Self, ImageError> {
        Self::with_stride(data, width, height, width)
    }

    /// Views `data` as a `width` x `height` image whose rows start `stride` bytes apart.
    pub fn with_stride(
        data: &'a [u8],
        width: usize,
        height: usize,
        stride: usize,
    ) -> Result<Self, ImageError> {
        if stride < width {
            return Err(ImageError::StrideTooSmall { width, stride });
        }
        let needed = if height == 0 {
            0
        } else {
            stride
                .checked_mul(height - 1)
                .and_then(|n| n.checked_add(width))
                .ok_or(ImageError::TooLarge { width, height })?
        };
        if data.len() < needed {
            return Err(ImageError::BufferTooSmall {
                needed,
                got: data.len(),
            });
        }
        Ok(Self {
            data,
            width,
            height,
            stride,
        })
    }

    /// The `width` x `height` window of this image whose top-left pixel is (`x`, `y`),
    /// sharing its buffer; `None` unless the window lies wholly inside the image and is not
    /// empty.
    ///
    /// ```
    /// use follower_core::GrayView;
    /// let data: Vec<u8> = (0..20).collect();
    /// let img = GrayView::new(&data, 5, 4).unwrap();
    /// let w = img.window(1, 2, 3, 2).unwrap();
    /// assert_eq!((w.width(), w.height(), w.get(0, 0), w.get(2, 1)), (3, 2, 11, 18));
    /// assert!(img.window(3, 0, 3, 1).is_none());
    /// ```
    pub fn window(&self, x: usize, y: usize, width: usize, height: usize) -> Option<GrayView<'a>> {
        if width == 0
            || height == 0
            || x.checked_add(width)? > self.width
            || y.checked_add(height)? > self.height
        {
            return None;
        }
        let start = y * self.stride + x;
        GrayView::with_stride(self.data.get(start..)?, width, height, self.stride).ok()
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Bytes between the starts of two rows.
    pub fn stride(&self) -> usize {
        self.stride
    }

    /// Row `y` (exactly `width` pixels). Panics if `y >= height`.
    #[inline]
    pub fn row(&self, y: usize) -> &'a [u8] {
        let start = y * self.stride;
        &self.data[start..start + self.width]
    }

    /// The pixel at (`x`, `y`). Panics if out of bounds.
    #[inline]
    pub fn get(&self, x: usize, y: usize) -> u8 {
        self.row(y)[x]
    }

    /// Bilinearly interpolated intensity at a sub-pixel position (pixel centres at integer
    /// coordinates), or `None` outside the image.
    // Always inlined: the detector's filters call it in their hot loop, where inlined it
    // took a tenth fewer of their instructions (docs/detector.md, "Instruction counts").
    #[inline(always)]
    pub fn sample(&self, x: f64, y: f64) -> Option<f64> {
        // The interior, where the pixel at (floor x, floor y) has a right and a lower
        // neighbour: `floor(x) + 1 < width` is `x < width - 1` for x >= 0, so the test is
        // made on the floats, before any conversion (a NaN fails it too). The detector calls
        // this ten thousand times on a crowded frame: this order takes a fifth fewer
        // instructions than converting first (callgrind on the hard set's slow frames,
        // docs/detector.md "Worst case"); the value is the same to the bit.
        // Lengths and coordinates go through `SampleIndex`, whose conversions to and from
        // f64 are one instruction each (i64 on 64-bit targets, usize on 32-bit ones); no
        // length changes in the conversion.
        let (x_end, y_end) = (
            self.width.saturating_sub(1) as SampleIndex as f64,
            self.height.saturating_sub(1) as SampleIndex as f64,
        );
        if x >= 0.0 && y >= 0.0 && x < x_end && y < y_end {
            // Truncation is the floor here (both are at least 0), and it is one instruction
            // where `floor` is a libm call (x86_64 without SSE4.1).
            let (xi, yi) = (x as SampleIndex, y as SampleIndex);
            let (fx, fy) = (x - xi as f64, y - yi as f64);
            // (A cast to itself on 32-bit targets, where SampleIndex is usize.)
            #[allow(clippy::unnecessary_cast)]
            let (x0, y0) = (xi as usize, yi as usize);
            let i = y0 * self.stride + x0;
            let j = i + self.stride;
            let (p00, p01) = (self.data[i], self.data[i + 1]);
            let (p10, p11) = (self.data[j], self.data[j + 1]);
            let a = f64::from(p00) * (1.0 - fx) + f64::from(p01) * fx;
            let b = f64::from(p10) * (1.0 - fx) + f64::from(p11) * fx;
            return Some(a * (1.0 - fy) + b * fy);
        }
        if !(x >= 0.0 && y >= 0.0) {
            return None;
        }
        // The last row or column: only exactly on a pixel.
        let (x0, y0) = (x as usize, y as usize);
        if x0 < self.width && y0 < self.height && x.fract() == 0.0 && y.fract() == 0.0 {
            return Some(f64::from(self.get(x0, y0)));
        }
        None
    }
}

/// The integer [`GrayView::sample`] converts coordinates and lengths through: one whose
/// conversions to and from f64 are single instructions. On 64-bit targets that is i64 (x86_64
/// converts a usize in six; a slice is never longer than i64::MAX bytes); on 32-bit ones it
/// is usize itself, where i64's conversions are library calls (`__aeabi_l2d`, `__aeabi_d2lz`:
/// 633 thousand of armv7's instructions a frame on eval-dev, counted under qemu with
/// `scripts/pi-instructions.sh`). Every value converted is at most the image's width or
/// height, so both give the same results to the bit.
#[cfg(target_pointer_width = "64")]
type SampleIndex = i64;
/// See the 64-bit definition.
#[cfg(not(target_pointer_width = "64"))]
type SampleIndex = usize;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_short_buffers_and_bad_strides() {
        assert!(matches!(
            GrayView::new(&[0; 5], 3, 2),
            Err(ImageError::BufferTooSmall { needed: 6, got: 5 })
        ));
        assert!(matches!(
            GrayView::with_stride(&[0; 8], 3, 2, 2),
            Err(ImageError::StrideTooSmall { .. })
        ));
        // A padded last row may be omitted.
        assert!(GrayView::with_stride(&[0; 7], 3, 2, 4).is_ok());
        assert!(GrayView::new(&[], 0, 0).is_ok());
        assert!(GrayView::new(&[], 5, 0).is_ok());
    }

    #[test]
    fn bilinear_sampling() {
        let px = [0u8, 100, 200, 100];
        let img = GrayView::new(&px, 2, 2).unwrap();
        assert_eq!(img.sample(0.5, 0.0), Some(50.0));
        assert_eq!(img.sample(0.5, 0.5), Some(100.0));
        assert_eq!(img.sample(1.0, 1.0), Some(100.0));
        assert_eq!(img.sample(1.5, 0.0), None);
        assert_eq!(img.sample(-0.1, 0.0), None);
        assert_eq!(img.sample(f64::NAN, 0.0), None);
    }

    /// The sampler as it was written first (floor, checked conversions, rows sliced), kept
    /// as the reference the faster one must equal to the bit.
    fn reference_sample(img: &GrayView<'_>, x: f64, y: f64) -> Option<f64> {
        if !(x >= 0.0 && y >= 0.0) {
            return None;
        }
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        // (`x0 + 1` overflowed for a coordinate past usize::MAX, 1e300 say: the first
        // version panicked there, the reference says "outside".)
        if x0.saturating_add(1) >= img.width || y0.saturating_add(1) >= img.height {
            if x0 < img.width && y0 < img.height && x.fract() == 0.0 && y.fract() == 0.0 {
                return Some(f64::from(img.get(x0, y0)));
            }
            return None;
        }
        let (fx, fy) = (x - x0 as f64, y - y0 as f64);
        let (r0, r1) = (img.row(y0), img.row(y0 + 1));
        let a = f64::from(r0[x0]) * (1.0 - fx) + f64::from(r0[x0 + 1]) * fx;
        let b = f64::from(r1[x0]) * (1.0 - fx) + f64::from(r1[x0 + 1]) * fx;
        Some(a * (1.0 - fy) + b * fy)
    }

    #[test]
    fn sampling_equals_the_reference_to_the_bit() {
        // A fixed-seed walk over strided images of several sizes, with coordinates inside,
        // on the last row and column, exactly on pixels, just outside, and not finite.
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for (w, h, stride) in [(1, 1, 1), (2, 2, 2), (7, 5, 9), (64, 48, 64), (33, 1, 40)] {
            let px: Vec<u8> = (0..stride * h).map(|_| next() as u8).collect();
            let img = GrayView::with_stride(&px, w, h, stride).unwrap();
            let specials = [
                0.0,
                -0.0,
                -1e-9,
                f64::NAN,
                f64::INFINITY,
                -f64::INFINITY,
                1e300,
            ];
            for k in 0..20_000 {
                let coord = |r: u64, n: usize| -> f64 {
                    match r % 8 {
                        0 => specials[(r >> 8) as usize % specials.len()],
                        1 => (r >> 8) as f64 % n as f64, // on a pixel
                        2 => n as f64 - 1.0,             // the last one
                        3 => n as f64 - 1.0 + ((r >> 8) % 100) as f64 * 1e-3,
                        _ => ((r >> 11) as f64 / (1u64 << 53) as f64) * (n as f64 + 1.0) - 0.5,
                    }
                };
                let (x, y) = (coord(next(), w), coord(next(), h));
                let (got, want) = (img.sample(x, y), reference_sample(&img, x, y));
                assert_eq!(
                    got.map(f64::to_bits),
                    want.map(f64::to_bits),
                    "{w}x{h}/{stride} at ({x}, {y}), draw {k}"
                );
            }
        }
    }
}
