//! The read paths allocate nothing per frame once started: pixel-format conversion into a
//! reused frame, the YUV420 pipe parser (in memory and through a real child process), raw
//! recording replay, the reconnecting wrapper, and the latest-frame hand-off.
//!
//! `follower_scene::alloc_count`'s counting allocator counts the allocations of this thread only,
//! so other threads (the test harness, the child's stderr reader) do not disturb the count.

mod support;

use std::io::Cursor;
use std::time::Duration;

use follower_capture::convert::{Converter, PixelFormat};
use follower_capture::latest::LatestFrame;
use follower_capture::picam::{PicamConfig, PicamSource, StreamRead, Yuv420Stream};
use follower_capture::rawfile::{RawSource, RawWriter};
use follower_capture::reconnect::{Backoff, Reconnecting};
use follower_capture::{Frame, FrameSource};
use follower_scene::alloc_count::{count_allocations, Counting};

#[global_allocator]
static GLOBAL: Counting = Counting;

const W: usize = 320;
const H: usize = 240;

fn yuv_stream(frames: usize, stride: usize) -> Vec<u8> {
    let mut out = Vec::new();
    for k in 0..frames {
        for y in 0..H {
            out.extend((0..stride).map(|x| (k + x + y) as u8));
        }
        out.extend(std::iter::repeat_n(0x80u8, stride * H / 2));
    }
    out
}

/// One test (the counter is global, so two counting tests must not run at once).
#[test]
fn read_paths_allocate_nothing_per_frame() {
    let n = count_allocations(|| {
        let v: Vec<u8> = Vec::with_capacity(64);
        std::hint::black_box(&v);
    });
    assert_eq!(n, 1, "the counting allocator does not count");

    // Conversions into a warmed-up frame.
    let mut frame = Frame::default();
    let buffers: Vec<(Converter, Vec<u8>)> = [
        (PixelFormat::Grey, 384),
        (PixelFormat::Yuyv, 2 * W),
        (PixelFormat::Nv12, 384),
        (PixelFormat::Yu12, 384),
    ]
    .into_iter()
    .map(|(fmt, stride)| {
        let c = Converter::new(fmt, W, H, stride).unwrap();
        let len = c.frame_len().unwrap();
        (c, (0..len).map(|i| i as u8).collect())
    })
    .collect();
    for (c, b) in &buffers {
        c.convert(b, &mut frame).unwrap();
    }
    let n = count_allocations(|| {
        for _ in 0..3 {
            for (c, b) in &buffers {
                c.convert(b, &mut frame).unwrap();
            }
        }
    });
    assert_eq!(n, 0, "{n} allocations converting GREY/YUYV/NV12/YU12");

    // The YUV420 pipe parser over 6 frames in memory.
    let bytes = yuv_stream(6, 384);
    let mut parser = Yuv420Stream::new(Cursor::new(&bytes[..]), W, H, 384).unwrap();
    assert_eq!(parser.read(&mut frame).unwrap(), StreamRead::Frame);
    let n = count_allocations(|| {
        for _ in 0..5 {
            assert_eq!(parser.read(&mut frame).unwrap(), StreamRead::Frame);
        }
    });
    assert_eq!(n, 0, "{n} allocations in the YUV420 parser");

    // The Pi camera source through a real pipe from a child process.
    let dir = tempfile::tempdir().unwrap();
    let config = PicamConfig {
        program: Some(support::fake_rpicam(dir.path())),
        width: W,
        height: H,
        fps: 30.0,
        stride: None,
        extra_args: vec!["--fake-mode".into(), "forever".into()],
    };
    let mut picam = PicamSource::spawn(&config).unwrap();
    picam.read_into(&mut frame).unwrap();
    let n = count_allocations(|| {
        for _ in 0..5 {
            picam.read_into(&mut frame).unwrap();
        }
    });
    assert_eq!(n, 0, "{n} allocations reading the Pi camera pipe");
    drop(picam);

    // Raw recording replay, bare and behind the reconnecting wrapper.
    let raw = dir.path().join("r.raw");
    let mut w = RawWriter::create(&raw, W, H).unwrap();
    let mut f = Frame::default();
    f.reshape(W, H);
    for k in 0..8 {
        f.seq = k;
        f.timestamp = Duration::from_millis(k * 33);
        w.write(&f).unwrap();
    }
    w.finish().unwrap();
    let mut replay = RawSource::open(&raw).unwrap();
    replay.read_into(&mut frame).unwrap();
    let n = count_allocations(|| {
        for _ in 0..5 {
            replay.read_into(&mut frame).unwrap();
        }
    });
    assert_eq!(n, 0, "{n} allocations replaying a raw recording");
    let mut wrapped = Reconnecting::new(|| RawSource::open(&raw), Backoff::default());
    wrapped.read_into(&mut frame).unwrap();
    let n = count_allocations(|| {
        for _ in 0..5 {
            wrapped.read_into(&mut frame).unwrap();
        }
    });
    assert_eq!(n, 0, "{n} allocations through Reconnecting");

    // The latest-frame slot swaps buffers.
    let slot = LatestFrame::new();
    let mut producer = frame.clone();
    let mut consumer = frame.clone();
    slot.publish(&mut producer);
    producer.reshape(W, H);
    let n = count_allocations(|| {
        for i in 0..10 {
            producer.data[0] = i;
            slot.publish(&mut producer);
            if i % 3 == 0 {
                assert!(slot.take(&mut consumer));
            }
            // The buffer handed back is at most one frame's size already.
            producer.reshape(W, H);
        }
    });
    assert_eq!(n, 0, "{n} allocations in the latest-frame slot");
}
