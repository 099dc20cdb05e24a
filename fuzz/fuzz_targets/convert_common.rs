// Included by the convert_* targets (not a target itself): runs one camera buffer through
// `Converter` twice into one reused frame, and the plane functions directly with layouts
// of the full `usize` range.

use follower_capture::convert::{luma_plane_to_gray, yuyv_to_gray, Converter, PixelFormat};
use follower_capture::Frame;
use follower_fuzz::Bytes;

/// Input: mode byte; width, height (u16 each) and stride padding (u16), or with mode bit 0
/// set, width, height and stride as u64 (the plane functions called directly); then the
/// buffer.
fn convert_one(format: PixelFormat, data: &[u8]) {
    let mut r = Bytes::new(data);
    let mode = r.u8();
    let mut frame = Frame::default();
    if mode & 1 != 0 && format != PixelFormat::Mjpeg {
        let (w, h, s) = (r.u64() as usize, r.u64() as usize, r.u64() as usize);
        let src = r.rest();
        let result = match format {
            PixelFormat::Yuyv => yuyv_to_gray(src, w, h, s, &mut frame),
            _ => luma_plane_to_gray(src, w, h, s, &mut frame),
        };
        if result.is_ok() {
            assert_eq!((frame.width, frame.height), (w, h));
            assert_eq!(frame.data.len(), w * h);
        }
        return;
    }
    let (w, h) = (usize::from(r.u16()), usize::from(r.u16()));
    let stride = format.min_stride(w) + usize::from(r.u16());
    let src = r.rest();
    let Ok(converter) = Converter::new(format, w, h, stride) else {
        return;
    };
    for _ in 0..2 {
        if converter.convert(src, &mut frame).is_ok() {
            assert_eq!((frame.width, frame.height), (w, h));
            assert_eq!(frame.data.len(), w * h);
        }
    }
}
