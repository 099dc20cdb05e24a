//! Scenarios that open `follower_capture::v4l2::V4l2Source` directly against vivid, below the
//! `follower` binary: `formats` streams every uncompressed format the source converts, and
//! `error-injection` uses vivid's error-injection controls to make the device drop buffers
//! and flag them as erroneous.
//!
//! vivid offers no compressed format, so MJPEG is not streamed here.

use std::io;
use std::mem;
use std::os::fd::RawFd;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use follower_capture::convert::PixelFormat;
use follower_capture::v4l2::{V4l2Config, V4l2Source};
use follower_capture::{CaptureError, Frame, FrameSource};
use serde_json::{json, Value};
use v4l::control::{Control, Value as ControlValue};
use v4l::v4l2::{self as ioctl, vidioc};
use v4l::v4l_sys::v4l2_queryctrl;

use crate::{round3, VIDEO};

/// The formats of [`PixelFormat`] that vivid offers (every one but MJPEG).
const UNCOMPRESSED: [PixelFormat; 4] = [
    PixelFormat::Grey,
    PixelFormat::Yuyv,
    PixelFormat::Nv12,
    PixelFormat::Yu12,
];

/// Frames streamed per format.
const FRAMES: u64 = 15;

/// The size asked for (vivid's default, which it grants).
const WIDTH: usize = 640;
const HEIGHT: usize = 480;

/// Least luma contrast (max - min) of a stream: vivid's default test pattern (75 % colour
/// bars) spans black to 75 % white, about 16..180 in limited range and 0..191 in full range.
const MIN_CONTRAST: u8 = 100;

fn config(format: PixelFormat, timeout: Duration) -> V4l2Config {
    V4l2Config {
        path: VIDEO.into(),
        width: WIDTH,
        height: HEIGHT,
        fps: 30.0,
        formats: vec![format],
        timeout,
    }
}

/// Every uncompressed format negotiated and streamed for [`FRAMES`] frames; each must give
/// frames of the asked size with a test pattern's luma, strictly increasing timestamps,
/// sequence numbers 0, 1, 2, ... and no drop, and a second open of the streaming device must
/// fail with `EBUSY` as a `CaptureError::Device`.
pub fn formats() -> Result<Value> {
    let results: Vec<Value> = UNCOMPRESSED.into_iter().map(stream_format).collect();
    let ok = results.iter().all(|r| r["ok"] == json!(true));
    Ok(json!({"ok": ok, "frames_each": FRAMES, "formats": results}))
}

fn stream_format(format: PixelFormat) -> Value {
    let cfg = config(format, Duration::from_secs(2));
    let t0 = Instant::now();
    let mut src = match V4l2Source::open(&cfg) {
        Ok(src) => src,
        Err(e) => {
            return json!({"format": format.to_string(), "ok": false, "open_error": e.to_string()})
        }
    };
    let opened_ms = t0.elapsed().as_secs_f64() * 1e3;
    // vivid has one capture queue: while it streams for `src`, setting a format elsewhere is
    // refused with EBUSY.
    let second = V4l2Source::open(&cfg);
    let busy = matches!(&second, Err(CaptureError::Device { source, .. })
        if source.raw_os_error() == Some(libc::EBUSY));
    let second_open = match &second {
        Ok(_) => "opened a second time".to_string(),
        Err(e) => e.to_string(),
    };
    drop(second);
    let mut frame = Frame::default();
    let mut timestamps = Vec::new();
    let mut seqs = Vec::new();
    let (mut min, mut max) = (u8::MAX, u8::MIN);
    let mut sized = true;
    let mut read_error = None;
    for _ in 0..FRAMES {
        if let Err(e) = src.read_into(&mut frame) {
            read_error = Some(e.to_string());
            break;
        }
        timestamps.push(frame.timestamp.as_secs_f64());
        seqs.push(frame.seq);
        sized &=
            frame.width == WIDTH && frame.height == HEIGHT && frame.data.len() == WIDTH * HEIGHT;
        min = frame.data.iter().copied().fold(min, u8::min);
        max = frame.data.iter().copied().fold(max, u8::max);
    }
    let first_frame_ms = timestamps.first().map(|t| round3(t * 1e3));
    let monotonic = timestamps.windows(2).all(|w| w[1] > w[0]);
    let consecutive = seqs.iter().copied().eq(0..seqs.len() as u64);
    let span = match (timestamps.first(), timestamps.last()) {
        (Some(a), Some(b)) if b > a => Some(b - a),
        _ => None,
    };
    let fps_measured = span.map(|s| round3((timestamps.len() - 1) as f64 / s));
    // vivid writes YUV in limited range (black 16, white 235) and GREY in full range.
    let in_range = format == PixelFormat::Grey || (16 <= min && max <= 235);
    let contrast = max.saturating_sub(min) >= MIN_CONTRAST;
    let ok = read_error.is_none()
        && seqs.len() as u64 == FRAMES
        && src.format() == format
        && src.size() == (WIDTH, HEIGHT)
        && sized
        && monotonic
        && consecutive
        && src.dropped_frames() == 0
        && contrast
        && in_range
        && busy;
    json!({"format": format.to_string(), "ok": ok, "negotiated": src.format().to_string(),
           "size": [src.size().0, src.size().1], "frames": seqs.len(), "read_error": read_error,
           "luma_min": min, "luma_max": max, "monotonic": monotonic,
           "consecutive_seq": consecutive, "last_seq": seqs.last(),
           "dropped": src.dropped_frames(), "fps_accepted": src.fps(),
           "fps_measured": fps_measured, "opened_ms": round3(opened_ms),
           "first_frame_ms": first_frame_ms, "second_open_busy": busy,
           "second_open": second_open})
}

/// vivid's control that makes it leave this percentage of frames unwritten (no buffer
/// completes for them).
const DROPPED_PERCENT: &str = "Percentage of Dropped Buffers";
/// vivid's button that flags the next completed buffer with `V4L2_BUF_FLAG_ERROR`.
const FLAG_ERROR: &str = "Inject V4L2_BUF_FLAG_ERROR";

/// `V4L2_CTRL_FLAG_NEXT_CTRL`: `VIDIOC_QUERYCTRL` answers the next control after the id.
const NEXT_CTRL: u32 = 0x8000_0000;

/// The names and ids of a device's controls, from `VIDIOC_QUERYCTRL`. `v4l`'s
/// `query_controls` is not used: it unwraps the control's type and name, and panics on
/// vivid's control types.
fn control_ids(fd: RawFd) -> io::Result<Vec<(String, u32)>> {
    let mut found = Vec::new();
    let mut id = 0u32;
    // A bound against a driver whose list never ends.
    for _ in 0..1024 {
        // SAFETY: `v4l2_queryctrl` is a C struct of integers and integer arrays, for which all
        // zero bytes are a valid value.
        let mut q: v4l2_queryctrl = unsafe { mem::zeroed() };
        q.id = id | NEXT_CTRL;
        // SAFETY: VIDIOC_QUERYCTRL reads and writes one `struct v4l2_queryctrl` through its
        // argument, and `q` is one (the request code is computed from the same bindings'
        // size), valid and exclusively borrowed for the call; `fd` is an open V4L2 device.
        let result = unsafe {
            ioctl::ioctl(
                fd,
                vidioc::VIDIOC_QUERYCTRL,
                (&mut q as *mut v4l2_queryctrl).cast(),
            )
        };
        match result {
            Ok(()) => {}
            Err(e) if e.raw_os_error() == Some(libc::EINVAL) => break,
            Err(e) => return Err(e),
        }
        let end = q.name.iter().position(|&b| b == 0).unwrap_or(q.name.len());
        found.push((String::from_utf8_lossy(&q.name[..end]).into_owned(), q.id));
        id = q.id;
    }
    Ok(found)
}

/// The control device of the scenario; it sets the dropped-buffer percentage back to 0 when
/// dropped, so that a failure half-way leaves vivid streaming for the scenarios after it.
struct Injector {
    device: v4l::Device,
    dropped_percent: u32,
    flag_error: u32,
}

impl Injector {
    fn set_dropped_percent(&self, percent: i64) -> Result<()> {
        self.device
            .set_control(Control {
                id: self.dropped_percent,
                value: ControlValue::Integer(percent),
            })
            .with_context(|| format!("setting {DROPPED_PERCENT:?} to {percent}"))
    }

    fn flag_next_buffer(&self) -> Result<()> {
        self.device
            .set_control(Control {
                id: self.flag_error,
                value: ControlValue::None,
            })
            .with_context(|| format!("pressing {FLAG_ERROR:?}"))
    }
}

impl Drop for Injector {
    fn drop(&mut self) {
        let _ = self.set_dropped_percent(0);
    }
}

/// A read's outcome for the scenario's JSON.
fn read(src: &mut V4l2Source, frame: &mut Frame) -> (bool, String) {
    match src.read_into(frame) {
        Ok(()) => (true, format!("frame {}", frame.seq)),
        Err(e) => (false, format!("{e:?}")),
    }
}

/// vivid's error injection: with every buffer dropped by the driver the first read times out
/// (`CaptureError::Timeout`) and so does a second; once buffers come again the source puts
/// its stream back in step, dropping (and counting) one frame. Then one buffer flagged with
/// `V4L2_BUF_FLAG_ERROR` is dropped and counted, its sequence number skipped, and the reads
/// go on.
pub fn error_injection() -> Result<Value> {
    const TIMEOUT: Duration = Duration::from_millis(300);
    let device = v4l::Device::with_path(VIDEO).with_context(|| format!("opening {VIDEO}"))?;
    let controls = control_ids(device.handle().fd()).context("listing vivid's controls")?;
    let find = |name: &str| controls.iter().find(|c| c.0 == name).map(|c| c.1);
    let (Some(dropped_percent), Some(flag_error)) = (find(DROPPED_PERCENT), find(FLAG_ERROR))
    else {
        let names: Vec<&str> = controls.iter().map(|c| c.0.as_str()).collect();
        return Ok(
            json!({"ok": false, "error": "vivid's error-injection controls not found",
                         "controls": names}),
        );
    };
    let injector = Injector {
        device,
        dropped_percent,
        flag_error,
    };
    injector.set_dropped_percent(100)?;
    let mut src = V4l2Source::open(&config(PixelFormat::Grey, TIMEOUT))
        .context("opening vivid with every buffer dropped")?;
    let mut frame = Frame::default();
    let t0 = Instant::now();
    let first = src.read_into(&mut frame);
    let first_ms = t0.elapsed().as_secs_f64() * 1e3;
    let first_timed_out = matches!(first, Err(CaptureError::Timeout { .. }));
    let second = src.read_into(&mut frame);
    let second_timed_out = matches!(second, Err(CaptureError::Timeout { .. }));
    let dropped_while_none = src.dropped_frames();
    injector.set_dropped_percent(0)?;
    let resumed: Vec<(bool, String)> = (0..3).map(|_| read(&mut src, &mut frame)).collect();
    let resumed_seq = frame.seq;
    let dropped_resync = src.dropped_frames();
    // The stream's step put back: buffer 0's frame dropped, the reads go on at number 1.
    let resync_ok = resumed.iter().all(|r| r.0) && dropped_resync == 1 && resumed_seq == 3;

    injector.flag_next_buffer()?;
    // The flagged buffer is the next one vivid completes, which up to the three already
    // completed may precede; eight reads pass it.
    let mut seqs = vec![frame.seq];
    let mut flagged_reads = Vec::new();
    for _ in 0..8 {
        let r = read(&mut src, &mut frame);
        if r.0 {
            seqs.push(frame.seq);
        }
        flagged_reads.push(r);
    }
    let gaps: Vec<u64> = seqs.windows(2).map(|w| w[1] - w[0]).collect();
    let dropped_flagged = src.dropped_frames() - dropped_resync;
    let flag_ok = flagged_reads.iter().all(|r| r.0)
        && dropped_flagged == 1
        && gaps.iter().filter(|&&g| g == 2).count() == 1
        && gaps.iter().all(|&g| g == 1 || g == 2);
    drop(src);
    drop(injector);

    let ok = first_timed_out && second_timed_out && dropped_while_none == 0 && resync_ok && flag_ok;
    let text = |r: &Result<(), CaptureError>| match r {
        Ok(()) => "frame".to_string(),
        Err(e) => format!("{e:?}"),
    };
    Ok(json!({"ok": ok, "timeout_ms": TIMEOUT.as_millis() as u64,
              "first": text(&first), "first_ms": round3(first_ms), "second": text(&second),
              "dropped_while_no_buffers": dropped_while_none,
              "resumed": resumed.iter().map(|r| &r.1).collect::<Vec<_>>(),
              "dropped_after_resync": dropped_resync,
              "flagged_reads": flagged_reads.iter().map(|r| &r.1).collect::<Vec<_>>(),
              "seq_gaps": gaps, "dropped_flagged": dropped_flagged}))
}
