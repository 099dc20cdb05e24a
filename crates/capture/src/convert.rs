//! Camera pixel formats to 8-bit grayscale.
//!
//! Every format here carries luma on its own, so conversion is a copy of the Y samples, never
//! colour arithmetic:
//!
//! | format | layout | gray is |
//! |---|---|---|
//! | `GREY` | one byte per pixel | the bytes, row by row |
//! | `YUYV` | 4:2:2 packed `Y0 U Y1 V` | every even byte |
//! | `NV12` | Y plane, then interleaved UV plane | the Y plane |
//! | `YU12` (I420) | Y plane, then U plane, then V plane | the Y plane |
//! | `MJPG` | one JPEG per frame | decoded straight to luma by `zune-jpeg` |
//!
//! Rows may be padded: `stride` is the bytes from one row's start to the next (V4L2's
//! `bytesperline`, the Pi camera's 64-byte-aligned width). A buffer shorter than a whole frame
//! is refused with [`CaptureError::FrameSize`], never read past.

use zune_jpeg::zune_core::bytestream::ZCursor;
use zune_jpeg::zune_core::colorspace::ColorSpace;
use zune_jpeg::zune_core::options::DecoderOptions;
use zune_jpeg::JpegDecoder;

use crate::{CaptureError, Frame};

/// A camera pixel format this crate turns into grayscale.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PixelFormat {
    /// 8-bit luma only (`GREY`).
    Grey,
    /// Packed 4:2:2, `Y0 U Y1 V` (`YUYV`).
    Yuyv,
    /// Planar 4:2:0, Y plane then interleaved UV (`NV12`).
    Nv12,
    /// Planar 4:2:0, Y then U then V planes (`YU12`, also called I420; the Pi camera's
    /// `yuv420`).
    Yu12,
    /// Motion JPEG, one JPEG image per frame (`MJPG`).
    Mjpeg,
}

impl PixelFormat {
    /// Every format, in the order of preference for a V4L2 device: formats that need no
    /// decoding first, MJPEG last.
    pub const ALL: [PixelFormat; 5] = [
        PixelFormat::Grey,
        PixelFormat::Yuyv,
        PixelFormat::Nv12,
        PixelFormat::Yu12,
        PixelFormat::Mjpeg,
    ];

    /// The V4L2 FourCC code.
    pub fn fourcc(self) -> [u8; 4] {
        match self {
            PixelFormat::Grey => *b"GREY",
            PixelFormat::Yuyv => *b"YUYV",
            PixelFormat::Nv12 => *b"NV12",
            PixelFormat::Yu12 => *b"YU12",
            PixelFormat::Mjpeg => *b"MJPG",
        }
    }

    /// The format with this FourCC code, if it is one of ours. `JPEG` is taken as MJPEG (some
    /// UVC drivers report it so).
    pub fn from_fourcc(code: [u8; 4]) -> Option<Self> {
        match &code {
            b"JPEG" => Some(PixelFormat::Mjpeg),
            _ => Self::ALL.into_iter().find(|f| f.fourcc() == code),
        }
    }

    /// The FourCC code as text (`"YUYV"`); non-printable bytes become `?`.
    pub fn fourcc_text(code: [u8; 4]) -> String {
        code.iter()
            .map(|&b| {
                if b.is_ascii_graphic() || b == b' ' {
                    char::from(b)
                } else {
                    '?'
                }
            })
            .collect::<String>()
            .trim_end()
            .to_string()
    }

    /// The smallest stride (bytes per row of the first plane) for `width` pixels.
    pub fn min_stride(self, width: usize) -> usize {
        match self {
            PixelFormat::Yuyv => width.saturating_mul(2),
            _ => width,
        }
    }

    /// Bytes of one whole uncompressed frame with rows of `stride` bytes (chroma planes of
    /// YU12 have half the stride), or `None` for MJPEG (variable) or on overflow.
    pub fn frame_len(self, stride: usize, height: usize) -> Option<usize> {
        let luma = stride.checked_mul(height)?;
        match self {
            PixelFormat::Grey | PixelFormat::Yuyv => Some(luma),
            PixelFormat::Nv12 => luma.checked_add(stride.checked_mul(height.div_ceil(2))?),
            PixelFormat::Yu12 => {
                let chroma = (stride / 2).checked_mul(height.div_ceil(2))?;
                luma.checked_add(chroma.checked_mul(2)?)
            }
            PixelFormat::Mjpeg => None,
        }
    }
}

impl std::fmt::Display for PixelFormat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&Self::fourcc_text(self.fourcc()))
    }
}

/// Copies the first `height` rows of `width` bytes, rows `stride` apart, out of `src` into
/// `frame` (resized to `width` x `height`). This is the Y plane of GREY, NV12 and YU12.
///
/// Needs `src` to hold at least `stride * (height - 1) + width` bytes.
pub fn luma_plane_to_gray(
    src: &[u8],
    width: usize,
    height: usize,
    stride: usize,
    frame: &mut Frame,
) -> Result<(), CaptureError> {
    check_source(src, width, height, stride, 1)?;
    frame.reshape(width, height);
    if stride == width {
        frame.data.copy_from_slice(&src[..width * height]);
    } else {
        for (row, out) in frame.data.chunks_exact_mut(width).enumerate() {
            let start = row * stride;
            out.copy_from_slice(&src[start..start + width]);
        }
    }
    Ok(())
}

/// Takes every even byte (the Y samples) of packed YUYV rows `stride` bytes apart into
/// `frame` (resized to `width` x `height`).
///
/// Needs `src` to hold at least `stride * (height - 1) + 2 * width` bytes.
pub fn yuyv_to_gray(
    src: &[u8],
    width: usize,
    height: usize,
    stride: usize,
    frame: &mut Frame,
) -> Result<(), CaptureError> {
    check_source(src, width, height, stride, 2)?;
    frame.reshape(width, height);
    for (row, out) in frame.data.chunks_exact_mut(width).enumerate() {
        let start = row * stride;
        let line = &src[start..start + 2 * width];
        for (o, pair) in out.iter_mut().zip(line.chunks_exact(2)) {
            *o = pair[0];
        }
    }
    Ok(())
}

fn check_layout(
    width: usize,
    height: usize,
    stride: usize,
    bytes_per_pixel: usize,
) -> Result<(), CaptureError> {
    if width == 0 || height == 0 {
        return Err(CaptureError::InvalidSetting {
            field: "width/height",
            problem: "must be at least 1",
        });
    }
    if stride < width.saturating_mul(bytes_per_pixel) {
        return Err(CaptureError::InvalidSetting {
            field: "stride",
            problem: "smaller than a row of pixels",
        });
    }
    Ok(())
}

/// Checks the layout and that `src` holds the `height` rows of `width` pixels of
/// `bytes_per_pixel` bytes, rows `stride` apart (the last row without its padding).
fn check_source(
    src: &[u8],
    width: usize,
    height: usize,
    stride: usize,
    bytes_per_pixel: usize,
) -> Result<(), CaptureError> {
    check_layout(width, height, stride, bytes_per_pixel)?;
    let needed = needed_len(width, height, stride, bytes_per_pixel)?;
    if src.len() < needed {
        return Err(CaptureError::FrameSize {
            expected: needed,
            got: src.len(),
        });
    }
    Ok(())
}

fn needed_len(
    width: usize,
    height: usize,
    stride: usize,
    bytes_per_pixel: usize,
) -> Result<usize, CaptureError> {
    // Checked throughout: a row of `width` pixels may itself overflow (a YUYV width over
    // half the address space with a stride of `usize::MAX` passes `check_layout`).
    width
        .checked_mul(bytes_per_pixel)
        .and_then(|row| stride.checked_mul(height - 1)?.checked_add(row))
        .ok_or(CaptureError::InvalidSetting {
            field: "stride",
            problem: "frame size overflows",
        })
}

/// Decodes MJPEG frames straight to luma (`zune-jpeg` with `ColorSpace::Luma`: for YCbCr
/// JPEGs the chroma is never converted). UVC MJPEG frames without Huffman tables get the
/// standard ones.
///
/// The decoder's own scratch buffers are allocated per frame inside `zune-jpeg`; the output
/// goes into the caller's reused frame.
#[derive(Clone, Debug)]
pub struct MjpegDecoder {
    options: DecoderOptions,
}

impl Default for MjpegDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl MjpegDecoder {
    /// A decoder that outputs luma, limited to 16384 pixels a side.
    pub fn new() -> Self {
        Self {
            options: DecoderOptions::default()
                .jpeg_set_out_colorspace(ColorSpace::Luma)
                .set_max_width(16384)
                .set_max_height(16384),
        }
    }

    /// Decodes one JPEG into `frame`, which must come out `width` x `height`.
    pub fn decode_into(
        &self,
        jpeg: &[u8],
        width: usize,
        height: usize,
        frame: &mut Frame,
    ) -> Result<(), CaptureError> {
        let mut decoder = JpegDecoder::new_with_options(ZCursor::new(jpeg), self.options);
        decoder
            .decode_headers()
            .map_err(|source| CaptureError::Mjpeg { source })?;
        let (got_width, got_height) = decoder.dimensions().unwrap_or((0, 0));
        let out_len = decoder.output_buffer_size().unwrap_or(0);
        if (got_width, got_height) != (width, height) || out_len != width * height {
            return Err(CaptureError::MjpegSize {
                width,
                height,
                got_width,
                got_height,
            });
        }
        frame.reshape(width, height);
        decoder
            .decode_into(&mut frame.data)
            .map_err(|source| CaptureError::Mjpeg { source })
    }
}

/// Converts whole camera buffers of one negotiated format and size to grayscale frames.
#[derive(Clone, Debug)]
pub struct Converter {
    format: PixelFormat,
    width: usize,
    height: usize,
    stride: usize,
    mjpeg: MjpegDecoder,
}

impl Converter {
    /// A converter for `format` frames of `width` x `height` with rows `stride` bytes apart
    /// (ignored for MJPEG). Fails if the size is zero or the stride is less than a row.
    pub fn new(
        format: PixelFormat,
        width: usize,
        height: usize,
        stride: usize,
    ) -> Result<Self, CaptureError> {
        let bytes_per_pixel = if format == PixelFormat::Yuyv { 2 } else { 1 };
        let stride = if format == PixelFormat::Mjpeg {
            width
        } else {
            stride
        };
        check_layout(width, height, stride, bytes_per_pixel)?;
        if format.frame_len(stride, height).is_none() && format != PixelFormat::Mjpeg {
            return Err(CaptureError::InvalidSetting {
                field: "width/height",
                problem: "frame size overflows",
            });
        }
        Ok(Self {
            format,
            width,
            height,
            stride,
            mjpeg: MjpegDecoder::new(),
        })
    }

    /// The format converted.
    pub fn format(&self) -> PixelFormat {
        self.format
    }

    /// Bytes a whole uncompressed buffer must hold (`None` for MJPEG).
    pub fn frame_len(&self) -> Option<usize> {
        self.format.frame_len(self.stride, self.height)
    }

    /// Converts one buffer into `frame` (its size and pixels; `seq` and `timestamp` are left
    /// to the caller). A buffer shorter than a whole frame is refused with
    /// [`CaptureError::FrameSize`] even if its Y plane is complete: it is a truncated frame.
    /// An MJPEG buffer that decodes is also copied into `frame.jpeg` (for the live view);
    /// for every other format, and on any error, `frame.jpeg` is left empty.
    pub fn convert(&self, src: &[u8], frame: &mut Frame) -> Result<(), CaptureError> {
        if let Some(expected) = self.frame_len() {
            if src.len() < expected {
                return Err(CaptureError::FrameSize {
                    expected,
                    got: src.len(),
                });
            }
        }
        frame.jpeg.clear();
        let (w, h, s) = (self.width, self.height, self.stride);
        match self.format {
            PixelFormat::Grey | PixelFormat::Nv12 | PixelFormat::Yu12 => {
                luma_plane_to_gray(src, w, h, s, frame)
            }
            PixelFormat::Yuyv => yuyv_to_gray(src, w, h, s, frame),
            PixelFormat::Mjpeg => {
                self.mjpeg.decode_into(src, w, h, frame)?;
                // A copy of the compressed frame into a reused buffer (no allocation once it
                // has a frame's size), for the live view's sake: far less work than the
                // decode above, which reads the same bytes and writes every pixel.
                frame.jpeg.extend_from_slice(src);
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fourcc_round_trips() {
        for f in PixelFormat::ALL {
            assert_eq!(PixelFormat::from_fourcc(f.fourcc()), Some(f));
        }
        assert_eq!(PixelFormat::from_fourcc(*b"JPEG"), Some(PixelFormat::Mjpeg));
        assert_eq!(PixelFormat::from_fourcc(*b"H264"), None);
        assert_eq!(PixelFormat::fourcc_text(*b"Y16 "), "Y16");
        assert_eq!(PixelFormat::fourcc_text([0x59, 0, 0xff, b'A']), "Y??A");
        assert_eq!(PixelFormat::Nv12.to_string(), "NV12");
    }

    #[test]
    fn frame_lengths() {
        assert_eq!(PixelFormat::Grey.frame_len(640, 480), Some(307_200));
        assert_eq!(PixelFormat::Yuyv.frame_len(1280, 480), Some(614_400));
        assert_eq!(PixelFormat::Nv12.frame_len(640, 480), Some(460_800));
        assert_eq!(PixelFormat::Yu12.frame_len(640, 480), Some(460_800));
        // Odd heights round the chroma rows up.
        assert_eq!(PixelFormat::Yu12.frame_len(4, 3), Some(12 + 2 * 2 * 2));
        assert_eq!(PixelFormat::Mjpeg.frame_len(640, 480), None);
        assert_eq!(PixelFormat::Grey.frame_len(usize::MAX, 2), None);
    }

    #[test]
    fn grey_with_and_without_stride_padding() {
        let mut f = Frame::default();
        luma_plane_to_gray(&[1, 2, 3, 4, 5, 6], 3, 2, 3, &mut f).unwrap();
        assert_eq!(
            (f.width, f.height, f.data.clone()),
            (3, 2, vec![1, 2, 3, 4, 5, 6])
        );
        // Rows of 3 pixels padded to 5 bytes: the padding (9s) never reaches the frame.
        let padded = [1, 2, 3, 9, 9, 4, 5, 6, 9, 9];
        luma_plane_to_gray(&padded, 3, 2, 5, &mut f).unwrap();
        assert_eq!(f.data, vec![1, 2, 3, 4, 5, 6]);
        // The last row's padding may be missing.
        luma_plane_to_gray(&padded[..8], 3, 2, 5, &mut f).unwrap();
        assert_eq!(f.data, vec![1, 2, 3, 4, 5, 6]);
        let e = luma_plane_to_gray(&padded[..7], 3, 2, 5, &mut f).unwrap_err();
        assert!(matches!(
            e,
            CaptureError::FrameSize {
                expected: 8,
                got: 7
            }
        ));
        assert!(luma_plane_to_gray(&padded, 3, 2, 2, &mut f).is_err());
        assert!(luma_plane_to_gray(&padded, 0, 2, 5, &mut f).is_err());
    }

    #[test]
    fn yuyv_takes_the_even_bytes() {
        // Two rows of 4 pixels: Y0 U Y1 V Y2 U Y3 V, with 2 bytes of row padding.
        let src = [
            10, 128, 20, 129, 30, 130, 40, 131, 0, 0, //
            50, 200, 60, 201, 70, 202, 80, 203, 0, 0,
        ];
        let mut f = Frame::default();
        yuyv_to_gray(&src, 4, 2, 10, &mut f).unwrap();
        assert_eq!(f.data, vec![10, 20, 30, 40, 50, 60, 70, 80]);
        assert!(yuyv_to_gray(&src[..17], 4, 2, 10, &mut f).is_err());
        assert!(yuyv_to_gray(&src, 4, 2, 7, &mut f).is_err());
    }

    #[test]
    fn nv12_and_yu12_take_the_y_plane() {
        // 4x2, Y = 1..=8, chroma bytes 200+.
        let y: Vec<u8> = (1..=8).collect();
        let nv12: Vec<u8> = y.iter().copied().chain([200, 201, 202, 203]).collect();
        let yu12: Vec<u8> = y.iter().copied().chain([200, 201, 210, 211]).collect();
        let mut f = Frame::default();
        let c = Converter::new(PixelFormat::Nv12, 4, 2, 4).unwrap();
        c.convert(&nv12, &mut f).unwrap();
        assert_eq!(f.data, y);
        let c = Converter::new(PixelFormat::Yu12, 4, 2, 4).unwrap();
        c.convert(&yu12, &mut f).unwrap();
        assert_eq!(f.data, y);
        // A whole Y plane but no chroma is a truncated frame.
        assert!(matches!(
            c.convert(&yu12[..9], &mut f),
            Err(CaptureError::FrameSize {
                expected: 12,
                got: 9
            })
        ));
    }

    #[test]
    fn converter_refuses_bad_layouts() {
        assert!(Converter::new(PixelFormat::Yuyv, 4, 2, 7).is_err());
        assert!(Converter::new(PixelFormat::Grey, 0, 2, 7).is_err());
        assert!(Converter::new(PixelFormat::Grey, usize::MAX / 2, 4, usize::MAX / 2).is_err());
        // MJPEG ignores the stride.
        assert!(Converter::new(PixelFormat::Mjpeg, 4, 2, 0).is_ok());
    }

    fn jpeg_gray(w: u32, h: u32, f: impl Fn(u32, u32) -> u8) -> Vec<u8> {
        let img = image::GrayImage::from_fn(w, h, |x, y| image::Luma([f(x, y)]));
        let mut out = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 100)
            .encode_image(&img)
            .unwrap();
        out
    }

    fn jpeg_rgb(w: u32, h: u32, px: [u8; 3]) -> Vec<u8> {
        let img = image::RgbImage::from_pixel(w, h, image::Rgb(px));
        let mut out = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 100)
            .encode_image(&img)
            .unwrap();
        out
    }

    #[test]
    fn mjpeg_decodes_to_luma() {
        let c = Converter::new(PixelFormat::Mjpeg, 32, 16, 0).unwrap();
        let mut f = Frame::default();
        // Flat grey survives JPEG exactly enough.
        c.convert(&jpeg_gray(32, 16, |_, _| 77), &mut f).unwrap();
        assert_eq!((f.width, f.height), (32, 16));
        assert!(
            f.data.iter().all(|&v| v.abs_diff(77) <= 1),
            "{:?}",
            &f.data[..8]
        );
        // A colour JPEG gives its luma: pure red is Y = 0.299 * 255 = 76 (JFIF BT.601).
        c.convert(&jpeg_rgb(32, 16, [255, 0, 0]), &mut f).unwrap();
        assert!(
            f.data.iter().all(|&v| v.abs_diff(76) <= 2),
            "{:?}",
            &f.data[..8]
        );
        // Wrong size and garbage are frame errors, not panics.
        let e = c.convert(&jpeg_gray(16, 16, |_, _| 0), &mut f).unwrap_err();
        assert!(
            matches!(e, CaptureError::MjpegSize { got_width: 16, .. }),
            "{e:?}"
        );
        assert!(e.is_frame_error());
        let e = c.convert(b"\xff\xd8 not a jpeg", &mut f).unwrap_err();
        assert!(e.is_frame_error(), "{e:?}");
        let whole = jpeg_gray(32, 16, |x, _| x as u8 * 8);
        let e = c.convert(&whole[..whole.len() / 3], &mut f);
        // A truncated JPEG either fails or decodes to something; it never panics.
        if let Err(e) = e {
            assert!(e.is_frame_error(), "{e:?}");
        }
    }

    #[test]
    fn an_mjpeg_frame_keeps_the_camera_bytes_and_other_formats_none() {
        let c = Converter::new(PixelFormat::Mjpeg, 32, 16, 0).unwrap();
        let mut f = Frame::default();
        let jpeg = jpeg_rgb(32, 16, [10, 200, 30]);
        c.convert(&jpeg, &mut f).unwrap();
        assert_eq!(f.jpeg, jpeg, "the camera's bytes, unchanged");
        // A frame that fails leaves nothing to forward (no stale JPEG of an older frame).
        assert!(c.convert(b"\xff\xd8 not a jpeg", &mut f).is_err());
        assert!(f.jpeg.is_empty());
        c.convert(&jpeg, &mut f).unwrap();
        let grey = Converter::new(PixelFormat::Grey, 32, 16, 32).unwrap();
        grey.convert(&[9; 32 * 16], &mut f).unwrap();
        assert!(f.jpeg.is_empty(), "a grey frame after an MJPEG one");
    }

    /// Found by the `convert_yuyv` fuzz target: a YUYV width whose row (two bytes a pixel)
    /// overflows `usize`, with a stride of `usize::MAX` (which passes the stride check), made
    /// the needed length overflow: a panic with overflow checks, and without them a wrapped
    /// length of 0 that let `Frame::reshape` ask for `2^63` bytes. Now a typed error.
    #[test]
    fn a_row_length_that_overflows_is_an_invalid_setting() {
        let mut frame = Frame::default();
        for width in [usize::MAX / 2 + 1, usize::MAX] {
            let e = yuyv_to_gray(&[0; 16], width, 1, usize::MAX, &mut frame).unwrap_err();
            assert!(
                matches!(
                    e,
                    CaptureError::InvalidSetting {
                        field: "stride",
                        ..
                    }
                ),
                "{e:?}"
            );
        }
        let e = luma_plane_to_gray(&[0; 16], usize::MAX, 2, usize::MAX, &mut frame).unwrap_err();
        assert!(matches!(e, CaptureError::InvalidSetting { .. }), "{e:?}");
        assert!(frame.data.is_empty());
    }
}
