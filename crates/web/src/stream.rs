//! The camera stream: JPEG encoding off the control and detector threads, and the
//! `multipart/x-mixed-replace` body of `/stream.mjpg`.
//!
//! The detector thread hands a grey frame to [`follower_runtime::live::Live`] only while
//! someone watches and at most at the stream's rate; the [`encoder`] task takes the newest,
//! encodes it on tokio's blocking pool (halved first at `stream_resolution = "half"`), and
//! publishes the finished multipart part in a `watch` channel. Each client waits for the
//! next part and writes it whole: its JPEG, then at once the next boundary (a browser
//! shows a part only once the boundary after it arrives; written later, every frame would
//! show one frame late). A client whose socket is full is simply not polled until it
//! drains, and then gets the newest part: it drops frames, nobody waits for it.

use std::borrow::Cow;
use std::convert::Infallible;
use std::sync::Arc;

use axum::body::{Body, Bytes};
use follower_runtime::config::StreamResolution;
use follower_runtime::live::{Live, Shot};
use image::codecs::jpeg::JpegEncoder;
use image::ExtendedColorType;
use tokio::sync::watch;

use crate::WebError;

/// The multipart boundary.
pub const BOUNDARY: &str = "frame";

/// JPEG quality of the stream (1..=100).
pub const QUALITY: u8 = 80;

/// One encoded frame, ready to write.
#[derive(Clone, Debug)]
pub struct Part {
    /// The frame's sequence number.
    pub frame: u64,
    /// The JPEG's size, bytes.
    pub jpeg_len: usize,
    /// Headers, JPEG and the next boundary: what a client writes.
    pub bytes: Bytes,
}

/// The grey `shot` at `resolution`: the frame itself, or each 2 x 2 block averaged (an odd
/// last row or column dropped). Returns the pixels, width and height.
pub fn scaled(shot: &Shot, resolution: StreamResolution) -> (Vec<u8>, usize, usize) {
    let (w, h) = (shot.overlay.width, shot.overlay.height);
    match resolution {
        StreamResolution::Full => (shot.data.clone(), w, h),
        StreamResolution::Half => {
            let (hw, hh) = (w / 2, h / 2);
            let mut out = Vec::with_capacity(hw * hh);
            for y in 0..hh {
                let top = &shot.data[2 * y * w..][..w];
                let bottom = &shot.data[(2 * y + 1) * w..][..w];
                for x in 0..hw {
                    let sum = u16::from(top[2 * x])
                        + u16::from(top[2 * x + 1])
                        + u16::from(bottom[2 * x])
                        + u16::from(bottom[2 * x + 1]);
                    out.push(((sum + 2) / 4) as u8);
                }
            }
            (out, hw, hh)
        }
    }
}

/// Encodes grey pixels as a baseline JPEG of `quality`.
pub fn encode_jpeg(
    pixels: &[u8],
    width: usize,
    height: usize,
    quality: u8,
) -> Result<Vec<u8>, WebError> {
    let mut out = Vec::with_capacity(pixels.len() / 8);
    let (w, h) = (
        u32::try_from(width).map_err(|_| WebError::FrameSize { width, height })?,
        u32::try_from(height).map_err(|_| WebError::FrameSize { width, height })?,
    );
    if pixels.len() != width * height {
        return Err(WebError::FrameSize { width, height });
    }
    JpegEncoder::new_with_quality(&mut out, quality)
        .encode(pixels, w, h, ExtendedColorType::L8)
        .map_err(|e| WebError::Encode(e.to_string()))?;
    Ok(out)
}

/// The JPEG of `shot` at `resolution`: at full resolution the camera's own JPEG when it
/// sent one (forwarded, with the standard Huffman tables filled in where it left them out:
/// [`crate::mjpeg`]), else the grey frame encoded (halved first at half resolution). A
/// camera JPEG that cannot be forwarded falls back to encoding, with a warning. A camera
/// JPEG that needs nothing added is borrowed, not copied.
pub fn jpeg_of(shot: &Shot, resolution: StreamResolution) -> Result<Cow<'_, [u8]>, WebError> {
    if resolution == StreamResolution::Full && !shot.jpeg.is_empty() {
        match crate::mjpeg::with_huffman_tables(&shot.jpeg) {
            Ok(jpeg) => return Ok(jpeg),
            Err(e) => tracing::warn!("live view: {e}; encoding the grey frame instead"),
        }
    }
    if shot.data.len() != shot.overlay.width * shot.overlay.height {
        return Err(WebError::FrameSize {
            width: shot.overlay.width,
            height: shot.overlay.height,
        });
    }
    let (pixels, w, h) = scaled(shot, resolution);
    encode_jpeg(&pixels, w, h, QUALITY).map(Cow::Owned)
}

/// The multipart part of `shot`: its headers (the frame's sequence number, and its overlay
/// as one line of JSON in `X-Overlay`, in camera pixels), the JPEG ([`jpeg_of`]), and the
/// next boundary.
pub fn part(shot: &Shot, resolution: StreamResolution) -> Result<Part, WebError> {
    let jpeg = jpeg_of(shot, resolution)?;
    let overlay =
        serde_json::to_string(&shot.overlay).map_err(|e| WebError::Encode(e.to_string()))?;
    let head = format!(
        "Content-Type: image/jpeg\r\nContent-Length: {}\r\nX-Frame: {}\r\nX-Overlay: {overlay}\r\n\r\n",
        jpeg.len(),
        shot.overlay.frame
    );
    let mut bytes = Vec::with_capacity(head.len() + jpeg.len() + BOUNDARY.len() + 6);
    bytes.extend_from_slice(head.as_bytes());
    bytes.extend_from_slice(&jpeg);
    bytes.extend_from_slice(format!("\r\n--{BOUNDARY}\r\n").as_bytes());
    Ok(Part {
        frame: shot.overlay.frame,
        jpeg_len: jpeg.len(),
        bytes: Bytes::from(bytes),
    })
}

/// Puts the calling thread (an encoder thread of the live view's blocking pool) in Linux's
/// `SCHED_IDLE` class: it runs only on CPU time the daemon's other threads leave, so a
/// viewer's JPEG encoding never delays a frame's detection or command, on a 2-core machine
/// least of all; under full load the stream slows down instead. Where the call is refused
/// (not Linux, or a seccomp filter that answers EPERM) the encoder runs at normal priority
/// and a debug line says so.
pub fn below_the_loop() {
    #[cfg(target_os = "linux")]
    {
        let param = libc::sched_param { sched_priority: 0 };
        // SAFETY: `sched_setscheduler` with pid 0 changes only the calling thread's policy;
        // `param` is a valid, initialised `sched_param` that outlives the call, and
        // SCHED_IDLE takes priority 0.
        let r = unsafe { libc::sched_setscheduler(0, libc::SCHED_IDLE, &param) };
        if r != 0 {
            tracing::debug!(
                "live view: the encoder keeps its priority (SCHED_IDLE refused: {})",
                std::io::Error::last_os_error()
            );
        }
    }
}

/// The encoder task: the newest frame of `live`, encoded on the blocking pool, into
/// `parts`. Ends when `live`'s frame sender is gone.
pub async fn encoder(
    live: Arc<Live>,
    parts: watch::Sender<Option<Arc<Part>>>,
    resolution: StreamResolution,
) {
    let mut frames = live.subscribe_frames();
    while frames.changed().await.is_ok() {
        let Some(shot) = frames.borrow_and_update().clone() else {
            continue;
        };
        if live.viewers() == 0 {
            continue;
        }
        match tokio::task::spawn_blocking(move || part(&shot, resolution)).await {
            Ok(Ok(p)) => {
                parts.send_replace(Some(Arc::new(p)));
            }
            Ok(Err(e)) => tracing::warn!("live view: a frame could not be encoded: {e}"),
            Err(e) => tracing::warn!("live view: the encoder failed: {e}"),
        }
    }
}

/// The body of one `/stream.mjpg` response: the first boundary, then each new part as it
/// comes; `viewer` (counted while the body lives) keeps the frames coming.
pub fn body(parts: watch::Receiver<Option<Arc<Part>>>, viewer: impl Send + 'static) -> Body {
    let opening = Bytes::from(format!("--{BOUNDARY}\r\n"));
    let stream = futures_util::stream::unfold(
        (Some(opening), parts, viewer),
        |(opening, mut parts, viewer)| async move {
            if let Some(o) = opening {
                return Some((Ok::<_, Infallible>(o), (None, parts, viewer)));
            }
            loop {
                parts.changed().await.ok()?;
                let next = parts.borrow_and_update().clone();
                if let Some(p) = next {
                    return Some((Ok(p.bytes.clone()), (None, parts, viewer)));
                }
            }
        },
    );
    Body::from_stream(stream)
}

#[cfg(test)]
mod tests {
    use super::*;
    use follower_runtime::live::Overlay;

    fn shot(w: usize, h: usize) -> Shot {
        Shot {
            data: (0..w * h).map(|i| (i % 251) as u8).collect(),
            jpeg: Vec::new(),
            overlay: Overlay {
                frame: 7,
                width: w,
                height: h,
                ..Overlay::default()
            },
        }
    }

    #[test]
    fn half_resolution_averages_2x2_blocks() {
        let s = Shot {
            data: vec![0, 4, 8, 9, 100, 0, 8, 9, 1, 1, 1, 1],
            jpeg: Vec::new(),
            overlay: Overlay {
                width: 4,
                height: 3,
                ..Overlay::default()
            },
        };
        let (px, w, h) = scaled(&s, StreamResolution::Half);
        assert_eq!((w, h), (2, 1));
        // (0 + 4 + 100 + 0) / 4 = 26, (8 + 9 + 8 + 9) / 4 = 8.5 rounds to 9.
        assert_eq!(px, [26, 9]);
    }

    #[test]
    fn a_part_is_headers_a_decodable_jpeg_and_the_next_boundary() {
        let s = shot(64, 48);
        for (res, size) in [
            (StreamResolution::Full, (64, 48)),
            (StreamResolution::Half, (32, 24)),
        ] {
            let p = part(&s, res).unwrap();
            let text = &p.bytes[..];
            let head_end = text.windows(4).position(|w| w == b"\r\n\r\n").unwrap() + 4;
            let head = std::str::from_utf8(&text[..head_end]).unwrap();
            assert!(head.starts_with("Content-Type: image/jpeg\r\n"), "{head}");
            assert!(head.contains(&format!("Content-Length: {}\r\n", p.jpeg_len)));
            assert!(head.contains("X-Frame: 7\r\n"));
            let jpeg = &text[head_end..head_end + p.jpeg_len];
            assert_eq!(&text[head_end + p.jpeg_len..], b"\r\n--frame\r\n");
            let img = image::load_from_memory(jpeg).unwrap();
            assert_eq!((img.width() as usize, img.height() as usize), size);
        }
    }

    /// The JPEG in a part's bytes.
    fn part_jpeg(p: &Part) -> &[u8] {
        let head_end = p.bytes.windows(4).position(|w| w == b"\r\n\r\n").unwrap() + 4;
        &p.bytes[head_end..head_end + p.jpeg_len]
    }

    #[test]
    fn a_camera_jpeg_is_forwarded_at_full_resolution_and_re_encoded_at_half() {
        let mut s = shot(64, 48);
        // A colour JPEG with its tables, as a camera that keeps them sends it: forwarded
        // byte for byte (the grey data is not what the stream shows).
        let img = image::RgbImage::from_fn(64, 48, |x, y| image::Rgb([x as u8 * 4, 0, y as u8]));
        let mut camera = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut camera, 90)
            .encode_image(&img)
            .unwrap();
        s.jpeg = camera.clone();
        let full = part(&s, StreamResolution::Full).unwrap();
        assert_eq!(part_jpeg(&full), &camera[..]);
        let half = part(&s, StreamResolution::Half).unwrap();
        let img = image::load_from_memory(part_jpeg(&half)).unwrap();
        assert_eq!((img.width(), img.height()), (32, 24));
        assert_eq!(
            img.color(),
            image::ColorType::L8,
            "encoded from the grey frame"
        );
        // A camera JPEG that cannot be walked: the grey frame is encoded instead.
        s.jpeg = b"\xff\xd8garbage".to_vec();
        let fallback = part(&s, StreamResolution::Full).unwrap();
        let img = image::load_from_memory(part_jpeg(&fallback)).unwrap();
        assert_eq!(
            (img.width(), img.height(), img.color()),
            (64, 48, image::ColorType::L8)
        );
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn the_encoder_thread_yields_to_the_loop_and_only_it() {
        // SAFETY (both calls): sched_getscheduler(0) only reads the calling thread's policy.
        let policy = || unsafe { libc::sched_getscheduler(0) };
        let before = policy();
        let inside = std::thread::spawn(move || {
            below_the_loop();
            policy()
        })
        .join()
        .unwrap();
        assert_eq!(inside, libc::SCHED_IDLE);
        assert_eq!(policy(), before, "the calling thread only");
    }

    #[test]
    fn a_frame_whose_buffer_does_not_match_its_size_is_refused() {
        let mut s = shot(8, 8);
        s.data.pop();
        assert!(matches!(
            part(&s, StreamResolution::Full),
            Err(WebError::FrameSize { .. })
        ));
    }
}
