//! V4L2 devices: USB UVC webcams, and the Pi camera on the legacy camera stack (or under
//! `libcamerify`).
//!
//! Built on the `v4l` crate with its kernel-ioctl backend (the `v4l2` feature, not libv4l):
//! its `v4l2-sys-mit` generates the kernel structures from `linux/videodev2.h` with bindgen at
//! build time, which needs libclang and, for a cross build, the target's kernel headers
//! (`.cargo/config.toml` points bindgen at them for the Pi targets; docs/deployment.md).
//!
//! [`V4l2Source`] negotiates the configured size, frame rate and the first format of
//! [`V4l2Config::formats`] the device offers (GREY, YUYV, NV12, YU12, then MJPEG), streams
//! through mmap buffers (`v4l`'s mmap stream, four buffers) and converts each buffer to
//! grayscale ([`crate::convert`]): the Y plane is copied out, MJPEG is decoded to luma. The
//! driver may pick another size than asked; the source uses what it picked. A buffer flagged
//! as erroneous, too short, or an undecodable MJPEG frame is dropped and counted;
//! [`MAX_BAD_IN_ROW`] of them in a row make the source fail with
//! [`CaptureError::TooManyBadFrames`] (a reconnecting consumer reopens it). No frame within
//! [`V4l2Config::timeout`] is [`CaptureError::Timeout`]; an unplugged device fails its poll or
//! dequeue with `ENODEV` ([`CaptureError::Device`]).
//!
//! `v4l`'s stream hands out one buffer at a time: each `next()` re-queues the buffer it handed
//! out last, then waits for and dequeues the next one. [`V4l2Source::open`] queues every
//! buffer but the first (which that first `next()` queues) and starts streaming, so a device
//! that cannot stream fails at open. Every read but the first then polls the device
//! itself (retrying on `EINTR`; `POLLERR`/`POLLHUP` without data means the device is gone)
//! and only asks the stream once a buffer is ready, so the stream's own wait never runs out
//! half-way through its step. The first read leaves the wait to the stream (with the same
//! timeout), since buffer 0 is queued only then, and so does every read if the driver granted
//! a single buffer. Should that wait run out or be interrupted, the next read dequeues one
//! buffer to put the stream back in step, and drops that frame (counted in
//! [`FrameSource::dropped_frames`], not as a bad one).
//!
//! Timestamps are taken from the monotonic clock when a buffer is dequeued (relative to the
//! source's opening). `v4l` does hand out the driver's buffer timestamp, but as a bare
//! `timeval` on whatever clock the buffer's flags name (monotonic, or copied from elsewhere,
//! or unknown), not relative to anything here; the dequeue time keeps one meaning for every
//! device.
//!
//! The capability query and the format enumeration are made here, through `v4l`'s ioctl
//! wrapper and its bindings, rather than with `Device::query_caps` and
//! `Capture::enum_formats`: those unwrap the driver's names as UTF-8 (a card name cut at 32
//! bytes inside a multi-byte character would panic), and the enumeration turns any error into
//! the end of the list. Here the names are decoded lossily, and an error is an error. A path
//! with a NUL byte is refused before `v4l` sees it (its open unwraps the C string). What of
//! `v4l` can still panic on the device's word: its stream's `Drop` if stopping the stream or
//! releasing its buffers (`VIDIOC_REQBUFS` with a count of 0) fails with anything but `ENODEV`
//! (the kernel answers `ENODEV` once a device is unplugged or unbound, which the VM suite does
//! mid-stream), its device handle's `Drop` if `close` fails, and `set_format`'s reading back of the
//! format if the driver names a field order, colour space, quantization or transfer function
//! that `linux/videodev2.h` does not define. (Its control API panics on control types it does
//! not know, vivid's among them; nothing here uses it.) Such a panic happens on the capture
//! thread; the motor guard's panic hook stops the motors for any panic in the process.
//!
//! [`list_devices`] enumerates `/dev/video*` for `follower cameras`.

use std::io;
use std::mem;
use std::os::fd::RawFd;
use std::os::unix::ffi::OsStrExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use v4l::buffer::{Flags as BufferFlags, Type as BufferType};
use v4l::capability::Flags as CapabilityFlags;
use v4l::frameinterval::FrameIntervalEnum;
use v4l::framesize::FrameSizeEnum;
use v4l::io::mmap::Stream as MmapStream;
use v4l::io::traits::{CaptureStream, Stream as StreamTrait};
use v4l::v4l2::{self as ioctl, vidioc};
use v4l::v4l_sys::{v4l2_capability, v4l2_fmtdesc};
use v4l::video::capture::Parameters;
use v4l::video::Capture;
use v4l::{Device, Format, FourCC, Fraction};

use crate::convert::{Converter, PixelFormat};
use crate::{CaptureError, Frame, FrameSource};

/// Bad buffers in a row after which a source is treated as broken.
pub const MAX_BAD_IN_ROW: u64 = 30;

/// mmap buffers asked of the driver: while the source holds the one it converts last, three
/// stay with the driver.
const BUFFERS: u32 = 4;

/// Longest wait `poll` takes (its timeout is an `i32` of milliseconds).
const MAX_WAIT: Duration = Duration::from_millis(i32::MAX as u64);

/// Settings of [`V4l2Source`].
#[derive(Clone, Debug, PartialEq)]
pub struct V4l2Config {
    /// The device node.
    pub path: PathBuf,
    /// Width asked for, pixels.
    pub width: usize,
    /// Height asked for, pixels.
    pub height: usize,
    /// Frame rate asked for (0: leave the driver's).
    pub fps: f64,
    /// Formats in order of preference.
    pub formats: Vec<PixelFormat>,
    /// Longest wait for a frame.
    pub timeout: Duration,
}

impl Default for V4l2Config {
    fn default() -> Self {
        Self {
            path: PathBuf::from("/dev/video0"),
            width: 640,
            height: 480,
            fps: 30.0,
            formats: PixelFormat::ALL.to_vec(),
            timeout: Duration::from_secs(2),
        }
    }
}

/// Chooses the first of `preferred` that `offered` (FourCC codes) holds; returns it with the
/// device's own code for it (MJPEG may be offered as `JPEG`).
pub fn choose_format(
    preferred: &[PixelFormat],
    offered: &[[u8; 4]],
) -> Option<(PixelFormat, [u8; 4])> {
    preferred.iter().find_map(|&want| {
        offered
            .iter()
            .find(|&&code| PixelFormat::from_fourcc(code) == Some(want))
            .map(|&code| (want, code))
    })
}

/// A streaming V4L2 capture device; see the module docs.
pub struct V4l2Source {
    /// Owns the device's descriptor (through `v4l`'s shared handle) and the mapped buffers;
    /// dropping it stops streaming, unmaps and closes.
    stream: MmapStream<'static>,
    fd: RawFd,
    converter: Converter,
    path: PathBuf,
    format: PixelFormat,
    width: usize,
    height: usize,
    fps: Option<f64>,
    timeout: Duration,
    /// No buffer has been read yet (buffer 0 is queued by the first read).
    first: bool,
    /// The driver has another buffer queued while the source holds one (it granted more
    /// than one), so a poll before asking the stream can see a buffer complete.
    poll_ahead: bool,
    /// The stream queued its buffer but dequeued none (its wait ran out or was interrupted).
    resync: bool,
    seq: u64,
    start: Instant,
    dropped: u64,
    bad_in_row: u64,
}

impl std::fmt::Debug for V4l2Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("V4l2Source")
            .field("path", &self.path)
            .field("format", &self.format)
            .field("width", &self.width)
            .field("height", &self.height)
            .field("seq", &self.seq)
            .field("dropped", &self.dropped)
            .finish()
    }
}

fn device_error<'a>(
    path: &'a Path,
    action: &'static str,
) -> impl Fn(io::Error) -> CaptureError + 'a {
    move |source| CaptureError::Device {
        path: path.to_path_buf(),
        action,
        source,
    }
}

/// Opens a device node read-write and non-blocking (`v4l`'s `Device::with_path`), refusing a
/// path with a NUL byte, which `v4l` would panic on.
fn open_device(path: &Path) -> io::Result<Device> {
    if path.as_os_str().as_bytes().contains(&0) {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "the path contains a NUL byte",
        ));
    }
    Device::with_path(path)
}

/// Frames per second of a frame interval (seconds per frame), if it is one.
fn fps_of(interval: Fraction) -> Option<f64> {
    (interval.numerator > 0 && interval.denominator > 0)
        .then(|| f64::from(interval.denominator) / f64::from(interval.numerator))
}

/// Queues the stream's buffers from index 1 on, before streaming starts; returns how many.
/// Buffer 0 is left to the stream's first `next()`, which queues the buffer it handed out
/// last (none yet: index 0) before it dequeues. The driver may have granted more or fewer
/// buffers than asked: `VIDIOC_QBUF` answers `EINVAL` for an index past the last.
fn queue_ahead(stream: &mut MmapStream<'static>) -> io::Result<usize> {
    let mut queued = 0;
    // VIDEO_MAX_FRAME is 32; the bound only keeps a broken driver from looping us.
    for index in 1..64 {
        match CaptureStream::queue(stream, index) {
            Ok(()) => queued += 1,
            Err(e) if e.raw_os_error() == Some(libc::EINVAL) => break,
            Err(e) => return Err(e),
        }
    }
    Ok(queued)
}

impl V4l2Source {
    /// Opens the device, negotiates format, size and rate, and starts streaming.
    pub fn open(config: &V4l2Config) -> Result<Self, CaptureError> {
        let path = config.path.as_path();
        let side = |v: usize| (1..=16384).contains(&v);
        if !side(config.width) || !side(config.height) {
            return Err(CaptureError::InvalidSetting {
                field: "width/height",
                problem: "must be 1..=16384 pixels",
            });
        }
        if !(config.fps.is_finite() && config.fps >= 0.0) {
            return Err(CaptureError::InvalidSetting {
                field: "fps",
                problem: "must be 0 (driver's choice) or positive",
            });
        }
        if path.as_os_str().as_bytes().contains(&0) {
            return Err(CaptureError::InvalidSetting {
                field: "path",
                problem: "contains a NUL byte",
            });
        }
        let device = open_device(path).map_err(device_error(path, "open"))?;
        // ENOTTY: the node is no V4L2 device at all (a regular file, another driver's node).
        let caps = query_caps(&device).map_err(|e| {
            if e.raw_os_error() == Some(libc::ENOTTY) {
                CaptureError::NotCapture {
                    path: path.to_path_buf(),
                }
            } else {
                device_error(path, "query capabilities")(e)
            }
        })?;
        if !caps.is_streaming_capture() {
            return Err(CaptureError::NotCapture {
                path: path.to_path_buf(),
            });
        }
        let mut offered_formats = Vec::new();
        enum_formats(&device, &mut offered_formats)
            .map_err(device_error(path, "enumerate formats"))?;
        let offered: Vec<[u8; 4]> = offered_formats.iter().map(|(code, _)| *code).collect();
        let no_format = |offered: &[[u8; 4]]| CaptureError::NoUsableFormat {
            path: path.to_path_buf(),
            offered: offered
                .iter()
                .map(|&c| PixelFormat::fourcc_text(c))
                .collect(),
        };
        let (_, code) =
            choose_format(&config.formats, &offered).ok_or_else(|| no_format(&offered))?;
        let requested = Format::new(
            config.width as u32,
            config.height as u32,
            FourCC::new(&code),
        );
        let got = device
            .set_format(&requested)
            .map_err(device_error(path, "set format"))?;
        let format = PixelFormat::from_fourcc(got.fourcc.repr)
            .ok_or_else(|| no_format(&[got.fourcc.repr]))?;
        let (width, height) = (got.width as usize, got.height as usize);
        let stride = match got.stride as usize {
            0 => format.min_stride(width),
            s => s,
        };
        let converter = Converter::new(format, width, height, stride)?;
        let mut fps = None;
        if config.fps > 0.0 {
            let interval = Fraction::new(1000, (config.fps * 1000.0).round().max(1.0) as u32);
            match device.set_params(&Parameters::new(interval)) {
                Ok(actual) => fps = fps_of(actual.interval),
                Err(e) => {
                    tracing::warn!(device = %path.display(), error = %e, "cannot set the frame rate; using the driver's");
                }
            }
        }
        let mut stream = MmapStream::with_buffers(&device, BufferType::VideoCapture, BUFFERS)
            .map_err(device_error(path, "allocate buffers"))?;
        // The wait of the first read, which the stream makes itself (the later ones poll
        // before asking it).
        stream.set_timeout(config.timeout.min(MAX_WAIT));
        let queued = queue_ahead(&mut stream).map_err(device_error(path, "queue buffers"))?;
        StreamTrait::start(&mut stream).map_err(device_error(path, "start streaming"))?;
        tracing::info!(
            device = %path.display(),
            %format,
            width,
            height,
            stride,
            fps = fps.unwrap_or(0.0),
            buffers = queued + 1,
            "V4L2 capture started"
        );
        Ok(Self {
            fd: device.handle().fd(),
            stream,
            converter,
            path: path.to_path_buf(),
            format,
            width,
            height,
            fps,
            timeout: config.timeout,
            first: true,
            poll_ahead: queued > 0,
            resync: false,
            seq: 0,
            start: Instant::now(),
            dropped: 0,
            bad_in_row: 0,
        })
    }

    /// The negotiated pixel format.
    pub fn format(&self) -> PixelFormat {
        self.format
    }

    /// The negotiated frame size.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// The frame rate the driver accepted, if it took one.
    pub fn fps(&self) -> Option<f64> {
        self.fps
    }

    /// Waits until a buffer is ready, or the timeout.
    fn wait_readable(&self) -> Result<(), CaptureError> {
        let mut pfd = libc::pollfd {
            fd: self.fd,
            events: libc::POLLIN,
            revents: 0,
        };
        let timeout_ms = i32::try_from(self.timeout.as_millis()).unwrap_or(i32::MAX);
        loop {
            // SAFETY: `pfd` is a valid, initialised pollfd that lives across the call, and the
            // count passed is 1; the fd is the open device, kept open by `self.stream`'s
            // handle for as long as `self` lives.
            let n = unsafe { libc::poll(&mut pfd, 1, timeout_ms) };
            if n < 0 {
                let e = io::Error::last_os_error();
                if e.kind() == io::ErrorKind::Interrupted {
                    continue;
                }
                return Err(device_error(&self.path, "poll")(e));
            }
            if n == 0 {
                return Err(self.timed_out());
            }
            if pfd.revents & (libc::POLLERR | libc::POLLHUP | libc::POLLNVAL) != 0
                && pfd.revents & libc::POLLIN == 0
            {
                return Err(device_error(&self.path, "poll")(
                    io::Error::from_raw_os_error(libc::ENODEV),
                ));
            }
            return Ok(());
        }
    }

    fn timed_out(&self) -> CaptureError {
        CaptureError::Timeout {
            path: self.path.clone(),
            after: self.timeout,
        }
    }
}

impl FrameSource for V4l2Source {
    fn read_into(&mut self, frame: &mut Frame) -> Result<(), CaptureError> {
        loop {
            if self.resync {
                // A buffer is queued: wait for it and dequeue it, and the stream's next step
                // re-queues it. Its frame is dropped (counted, its number skipped), not a bad
                // one.
                self.wait_readable()?;
                CaptureStream::dequeue(&mut self.stream)
                    .map_err(device_error(&self.path, "dequeue"))?;
                self.resync = false;
                self.seq += 1;
                self.dropped += 1;
            }
            if self.poll_ahead && !self.first {
                self.wait_readable()?;
            }
            let (buf, meta) = match CaptureStream::next(&mut self.stream) {
                Ok(next) => next,
                Err(e) => {
                    let kind = e.kind();
                    if matches!(kind, io::ErrorKind::TimedOut | io::ErrorKind::Interrupted) {
                        // The stream's own wait (the first read's) after it queued the buffer.
                        self.first = false;
                        self.resync = true;
                        if kind == io::ErrorKind::Interrupted {
                            continue;
                        }
                        return Err(self.timed_out());
                    }
                    return Err(device_error(&self.path, "dequeue")(e));
                }
            };
            self.first = false;
            let timestamp = self.start.elapsed();
            let converted = if meta.flags.contains(BufferFlags::ERROR) {
                Err(CaptureError::FrameSize {
                    expected: self.converter.frame_len().unwrap_or(1),
                    got: 0,
                })
            } else {
                // The mapping is the whole buffer; the frame is its first `bytesused` bytes.
                let used = buf.len().min(meta.bytesused as usize);
                self.converter.convert(&buf[..used], frame)
            };
            let seq = self.seq;
            self.seq += 1;
            match converted {
                Ok(()) => {
                    self.bad_in_row = 0;
                    frame.seq = seq;
                    frame.timestamp = timestamp;
                    return Ok(());
                }
                Err(e) => {
                    self.dropped += 1;
                    self.bad_in_row += 1;
                    tracing::debug!(device = %self.path.display(), error = %e, "frame dropped");
                    if self.bad_in_row >= MAX_BAD_IN_ROW {
                        return Err(CaptureError::TooManyBadFrames {
                            count: self.bad_in_row,
                        });
                    }
                }
            }
        }
    }

    fn dropped_frames(&self) -> u64 {
        self.dropped
    }
}

/// What `VIDIOC_QUERYCAP` tells of a node, its names decoded lossily.
#[derive(Clone, Debug, PartialEq)]
struct Caps {
    driver: String,
    card: String,
    bus: String,
    /// The node's own capabilities (`device_caps`), or the whole device's where the driver
    /// gives no per-node ones.
    flags: CapabilityFlags,
}

impl Caps {
    fn from_raw(raw: &v4l2_capability) -> Self {
        let device_caps =
            CapabilityFlags::from(raw.capabilities).contains(CapabilityFlags::DEVICE_CAPS);
        Self {
            driver: c_text(&raw.driver),
            card: c_text(&raw.card),
            bus: c_text(&raw.bus_info),
            flags: CapabilityFlags::from(if device_caps {
                raw.device_caps
            } else {
                raw.capabilities
            }),
        }
    }

    /// A video capture node with streaming I/O.
    fn is_streaming_capture(&self) -> bool {
        self.flags
            .contains(CapabilityFlags::VIDEO_CAPTURE | CapabilityFlags::STREAMING)
    }
}

/// A NUL-padded C string field as text, up to its first NUL, invalid UTF-8 replaced.
fn c_text(bytes: &[u8]) -> String {
    let end = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
    String::from_utf8_lossy(&bytes[..end]).into_owned()
}

fn query_caps(device: &Device) -> io::Result<Caps> {
    // SAFETY: `v4l2_capability` is a C struct of integers and integer arrays, for which all
    // zero bytes are a valid value.
    let mut raw: v4l2_capability = unsafe { mem::zeroed() };
    // SAFETY: VIDIOC_QUERYCAP writes one `struct v4l2_capability` through its argument, and
    // `raw` is one (the request code is computed from the same bindings' size), valid and
    // exclusively borrowed for the call; the descriptor is the open `device`'s.
    unsafe {
        ioctl::ioctl(
            device.handle().fd(),
            vidioc::VIDIOC_QUERYCAP,
            (&mut raw as *mut v4l2_capability).cast(),
        )
    }?;
    Ok(Caps::from_raw(&raw))
}

/// Appends the capture formats `device` offers (FourCC code, the driver's description) to
/// `out`, in the driver's order. The list ends where the driver answers `EINVAL`; any other
/// error is returned, with what was listed before it left in `out`.
fn enum_formats(device: &Device, out: &mut Vec<([u8; 4], String)>) -> io::Result<()> {
    // A bound against a driver that never ends its list.
    for index in 0..1024 {
        // SAFETY: `v4l2_fmtdesc` is a C struct of integers and integer arrays, for which all
        // zero bytes are a valid value.
        let mut raw: v4l2_fmtdesc = unsafe { mem::zeroed() };
        raw.index = index;
        raw.type_ = BufferType::VideoCapture as u32;
        // SAFETY: VIDIOC_ENUM_FMT reads and writes one `struct v4l2_fmtdesc` through its
        // argument, and `raw` is one (the request code is computed from the same bindings'
        // size), valid and exclusively borrowed for the call; the descriptor is the open
        // `device`'s.
        let result = unsafe {
            ioctl::ioctl(
                device.handle().fd(),
                vidioc::VIDIOC_ENUM_FMT,
                (&mut raw as *mut v4l2_fmtdesc).cast(),
            )
        };
        match result {
            Ok(()) => out.push((raw.pixelformat.to_le_bytes(), c_text(&raw.description))),
            Err(e) if e.raw_os_error() == Some(libc::EINVAL) => break,
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// Frame sizes a device offers for one format.
#[derive(Clone, Debug, PartialEq)]
pub enum FrameSizeInfo {
    /// One size, with the frame rates offered for it.
    Discrete {
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
        /// Frame rates offered (frames per second), highest first; empty if not listed.
        fps: Vec<f64>,
    },
    /// A range of sizes.
    Range {
        /// Smallest width.
        min_width: u32,
        /// Largest width.
        max_width: u32,
        /// Width step (1 for continuous).
        step_width: u32,
        /// Smallest height.
        min_height: u32,
        /// Largest height.
        max_height: u32,
        /// Height step (1 for continuous).
        step_height: u32,
    },
}

/// One pixel format a device offers.
#[derive(Clone, Debug, PartialEq)]
pub struct FormatInfo {
    /// FourCC code as text (`YUYV`).
    pub fourcc: String,
    /// The driver's description.
    pub description: String,
    /// True if this crate converts it to grayscale.
    pub usable: bool,
    /// Frame sizes offered.
    pub sizes: Vec<FrameSizeInfo>,
}

/// What `follower cameras` shows of one device node.
#[derive(Clone, Debug, PartialEq)]
pub struct DeviceInfo {
    /// The device node.
    pub path: PathBuf,
    /// Driver name (`uvcvideo`), if the device could be queried.
    pub driver: Option<String>,
    /// Card name (the camera's model).
    pub card: Option<String>,
    /// Bus (`usb-0000:00:14.0-1`).
    pub bus: Option<String>,
    /// True if it is a streaming video capture node.
    pub capture: bool,
    /// Formats offered (capture nodes only).
    pub formats: Vec<FormatInfo>,
    /// Why the device could not be queried, if it could not.
    pub error: Option<String>,
}

/// Lists the `/dev/video*` nodes (see [`list_devices_in`]).
pub fn list_devices() -> Result<Vec<DeviceInfo>, CaptureError> {
    list_devices_in(Path::new("/dev"))
}

/// Lists the `video*` nodes in `dir`, in numeric order, with their formats and sizes. A node
/// that cannot be opened or queried is listed with its error. An empty list means no device.
pub fn list_devices_in(dir: &Path) -> Result<Vec<DeviceInfo>, CaptureError> {
    let entries = std::fs::read_dir(dir).map_err(|source| CaptureError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut nodes: Vec<(u32, PathBuf)> = entries
        .filter_map(Result::ok)
        .filter_map(|e| {
            let name = e.file_name();
            let n = name.to_str()?.strip_prefix("video")?.parse::<u32>().ok()?;
            Some((n, e.path()))
        })
        .collect();
    nodes.sort();
    Ok(nodes.into_iter().map(|(_, p)| describe(&p)).collect())
}

/// Describes one device node.
pub fn describe(path: &Path) -> DeviceInfo {
    let mut info = DeviceInfo {
        path: path.to_path_buf(),
        driver: None,
        card: None,
        bus: None,
        capture: false,
        formats: Vec::new(),
        error: None,
    };
    let device = match open_device(path) {
        Ok(d) => d,
        Err(e) => {
            info.error = Some(e.to_string());
            return info;
        }
    };
    match query_caps(&device) {
        Ok(caps) => {
            info.capture = caps.is_streaming_capture();
            info.driver = Some(caps.driver);
            info.card = Some(caps.card);
            info.bus = Some(caps.bus);
        }
        Err(e) => {
            info.error = Some(e.to_string());
            return info;
        }
    }
    if !info.capture {
        return info;
    }
    let mut formats = Vec::new();
    if let Err(e) = enum_formats(&device, &mut formats) {
        info.error = Some(e.to_string());
    }
    for (code, description) in formats {
        let fourcc = FourCC::new(&code);
        let sizes = match device.enum_framesizes(fourcc) {
            Ok(list) => list
                .into_iter()
                .map(|s| match s.size {
                    FrameSizeEnum::Discrete(d) => FrameSizeInfo::Discrete {
                        width: d.width,
                        height: d.height,
                        fps: rates(&device, fourcc, d.width, d.height),
                    },
                    // Continuous ranges come as step 1.
                    FrameSizeEnum::Stepwise(s) => FrameSizeInfo::Range {
                        min_width: s.min_width,
                        max_width: s.max_width,
                        step_width: s.step_width,
                        min_height: s.min_height,
                        max_height: s.max_height,
                        step_height: s.step_height,
                    },
                })
                .collect(),
            Err(_) => Vec::new(),
        };
        info.formats.push(FormatInfo {
            fourcc: PixelFormat::fourcc_text(code),
            description,
            usable: PixelFormat::from_fourcc(code).is_some(),
            sizes,
        });
    }
    info
}

/// Frame rates offered for one format and size, highest first; a range gives its two ends.
fn rates(device: &Device, fourcc: FourCC, w: u32, h: u32) -> Vec<f64> {
    let mut out: Vec<f64> = match device.enum_frameintervals(fourcc, w, h) {
        Ok(list) => list
            .into_iter()
            .flat_map(|i| match i.interval {
                FrameIntervalEnum::Discrete(f) => vec![fps_of(f)],
                FrameIntervalEnum::Stepwise(s) => vec![fps_of(s.min), fps_of(s.max)],
            })
            .flatten()
            .collect(),
        Err(_) => Vec::new(),
    };
    out.sort_by(|a, b| b.total_cmp(a));
    out.dedup();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_choice_follows_preference() {
        let offered = [*b"MJPG", *b"YUYV", *b"H264"];
        assert_eq!(
            choose_format(&PixelFormat::ALL, &offered),
            Some((PixelFormat::Yuyv, *b"YUYV"))
        );
        assert_eq!(
            choose_format(&[PixelFormat::Mjpeg], &[*b"JPEG"]),
            Some((PixelFormat::Mjpeg, *b"JPEG"))
        );
        assert_eq!(
            choose_format(&PixelFormat::ALL, &[*b"H264", *b"RGB3"]),
            None
        );
    }

    #[test]
    fn missing_and_non_device_nodes_are_typed_errors() {
        let dir = tempfile::tempdir().unwrap();
        let missing = V4l2Config {
            path: dir.path().join("video7"),
            ..V4l2Config::default()
        };
        let e = V4l2Source::open(&missing).unwrap_err();
        assert!(
            matches!(e, CaptureError::Device { action: "open", .. }),
            "{e:?}"
        );
        assert!(!e.is_permanent(), "a camera may be plugged in later");
        // A regular file is no V4L2 device: the capability query fails with ENOTTY.
        std::fs::write(dir.path().join("video3"), b"").unwrap();
        let file = V4l2Config {
            path: dir.path().join("video3"),
            ..V4l2Config::default()
        };
        let e = V4l2Source::open(&file).unwrap_err();
        assert!(matches!(e, CaptureError::NotCapture { .. }), "{e:?}");
        assert!(e.is_permanent());
        let bad = V4l2Config { width: 0, ..file };
        assert!(matches!(
            V4l2Source::open(&bad),
            Err(CaptureError::InvalidSetting { .. })
        ));
    }

    #[test]
    fn driver_names_are_decoded_lossily_up_to_the_first_nul() {
        assert_eq!(c_text(b"uvcvideo\0\0\0\0\0\0\0\0"), "uvcvideo");
        assert_eq!(c_text(b"full"), "full");
        assert_eq!(c_text(b""), "");
        // A name cut inside a multi-byte character ("Kamera \u{2013}" truncated), and garbage
        // after the NUL: no panic, the bad byte replaced.
        assert_eq!(c_text(b"Kamera \xe2\x80\0\xff"), "Kamera \u{fffd}");
    }

    #[test]
    fn capabilities_of_the_node_win_over_the_devices() {
        // SAFETY: `v4l2_capability` is a C struct of integers and integer arrays, for which
        // all zero bytes are a valid value.
        let mut raw: v4l2_capability = unsafe { mem::zeroed() };
        raw.driver[..5].copy_from_slice(b"vivid");
        raw.card[..4].copy_from_slice(b"card");
        raw.bus_info[..8].copy_from_slice(b"platform");
        let capture = CapabilityFlags::VIDEO_CAPTURE | CapabilityFlags::STREAMING;
        // A node of a device that also has an output, which is this node's only capability.
        raw.capabilities =
            (capture | CapabilityFlags::VIDEO_OUTPUT | CapabilityFlags::DEVICE_CAPS).bits();
        raw.device_caps = (CapabilityFlags::VIDEO_OUTPUT | CapabilityFlags::STREAMING).bits();
        let caps = Caps::from_raw(&raw);
        assert_eq!(
            (caps.driver.as_str(), caps.card.as_str(), caps.bus.as_str()),
            ("vivid", "card", "platform")
        );
        assert!(!caps.is_streaming_capture());
        raw.device_caps = capture.bits();
        assert!(Caps::from_raw(&raw).is_streaming_capture());
        // Without DEVICE_CAPS the device-wide set is all there is.
        raw.capabilities = capture.bits();
        raw.device_caps = 0;
        assert!(Caps::from_raw(&raw).is_streaming_capture());
        raw.capabilities = CapabilityFlags::VIDEO_CAPTURE.bits();
        assert!(
            !Caps::from_raw(&raw).is_streaming_capture(),
            "no streaming I/O"
        );
    }

    #[test]
    fn frame_intervals_give_rates() {
        assert_eq!(fps_of(Fraction::new(1, 30)), Some(30.0));
        assert_eq!(fps_of(Fraction::new(1000, 15000)), Some(15.0));
        assert_eq!(fps_of(Fraction::new(0, 30)), None);
        assert_eq!(fps_of(Fraction::new(1, 0)), None);
    }

    #[test]
    fn a_path_with_a_nul_byte_is_refused_not_a_panic() {
        use std::os::unix::ffi::OsStrExt;
        let path = PathBuf::from(std::ffi::OsStr::from_bytes(b"/dev/video\0"));
        let config = V4l2Config {
            path: path.clone(),
            ..V4l2Config::default()
        };
        let e = V4l2Source::open(&config).unwrap_err();
        assert!(
            matches!(e, CaptureError::InvalidSetting { field: "path", .. }),
            "{e:?}"
        );
        assert!(e.is_permanent());
        let info = describe(&path);
        assert!(info.error.is_some() && !info.capture, "{info:?}");
    }

    #[test]
    fn listing_finds_video_nodes_in_numeric_order() {
        let dir = tempfile::tempdir().unwrap();
        assert!(list_devices_in(dir.path()).unwrap().is_empty());
        for name in ["video10", "video2", "videoX", "vbi0", "media0"] {
            std::fs::write(dir.path().join(name), b"").unwrap();
        }
        let found = list_devices_in(dir.path()).unwrap();
        let names: Vec<_> = found
            .iter()
            .map(|d| d.path.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["video2", "video10"]);
        // Regular files cannot be queried: listed with an error, no panic.
        assert!(found.iter().all(|d| d.error.is_some() && !d.capture));
        assert!(list_devices_in(&dir.path().join("nope")).is_err());
    }
}
