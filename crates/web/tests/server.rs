//! The live view in-process: the real daemon (`Daemon::run`: its threads and tokio loop) on
//! rendered frames paced like a 30 fps camera, the recording mock motors, and the server on
//! a free loopback port, spoken to over plain TCP. What is checked: the token rules, the
//! state's field names (those of `follower step`'s lines, plus the overlay), STOP reaching
//! the mock motors through the guard and holding until RESUME, the stream's parts (an MJPEG
//! camera's own JPEG forwarded as it came), and a
//! stalled stream client not holding up the loop or the other clients.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

use follower_capture::{CaptureError, Frame, FrameSource};
use follower_motor::mock::{MockDriver, MockLog};
use follower_runtime::config::{StreamResolution, WebConfig};
use follower_runtime::daemon::{Daemon, Finished, Seams};
use follower_runtime::live::Live;
use follower_runtime::{Settings, SystemClock};
use follower_scene::{MarkerPose, Scene};
use follower_web::{WebOptions, WebServer};

/// The marker 2 m ahead, 5 degrees right (beyond the 1 m follow distance: the robot drives),
/// served like a 30 fps camera until the stop flag.
struct Paced {
    image: Vec<u8>,
    size: (usize, usize),
    seq: u64,
    start: Instant,
    stop: Arc<AtomicBool>,
    /// The camera's own JPEG sent with every frame (an MJPEG camera), or empty.
    jpeg: Vec<u8>,
}

impl Paced {
    fn new(stop: Arc<AtomicBool>, jpeg: Vec<u8>) -> Self {
        let f = Scene::default()
            .with_marker(MarkerPose::at(2.0, 5.0, 0.0), 0.096)
            .render()
            .image;
        Self {
            size: (f.width, f.height),
            image: f.data,
            seq: 0,
            start: Instant::now(),
            stop,
            jpeg,
        }
    }
}

impl FrameSource for Paced {
    fn read_into(&mut self, frame: &mut Frame) -> Result<(), CaptureError> {
        if self.stop.load(Ordering::Relaxed) {
            return Err(CaptureError::EndOfStream { frames: self.seq });
        }
        let due = Duration::from_micros(self.seq * 33_333);
        if let Some(wait) = due.checked_sub(self.start.elapsed()) {
            thread::sleep(wait);
        }
        frame.reshape(self.size.0, self.size.1);
        frame.data.copy_from_slice(&self.image);
        frame.jpeg.clear();
        frame.jpeg.extend_from_slice(&self.jpeg);
        frame.seq = self.seq;
        frame.timestamp = due;
        self.seq += 1;
        Ok(())
    }
}

/// A running daemon with its live view.
struct Rig {
    server: WebServer,
    live: Arc<Live>,
    log: MockLog,
    stop: Arc<AtomicBool>,
    daemon: Option<thread::JoinHandle<Finished>>,
}

impl Rig {
    fn start(token: Option<&str>) -> Self {
        Self::start_with_jpeg(token, Vec::new())
    }

    /// A rig whose camera sends `jpeg` beside each grey frame, as an MJPEG camera does.
    fn start_with_jpeg(token: Option<&str>, jpeg: Vec<u8>) -> Self {
        let mut settings = Settings::from_config(None).unwrap();
        settings.web = WebConfig {
            token: token.map(str::to_owned),
            ..WebConfig::default()
        };
        let options = WebOptions {
            listen: "127.0.0.1:0".parse().unwrap(),
            token: token.map(str::to_owned),
            token_generated: false,
            stream_fps: 10.0,
            resolution: StreamResolution::Full,
        };
        let live = Live::new(options.stream_fps);
        let server = WebServer::start(&options, Arc::clone(&live)).unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let mock = MockDriver::new();
        let log = mock.log();
        let daemon = Daemon::new(&settings).unwrap().with_live(Arc::clone(&live));
        let seams = Seams {
            source: Box::new(Paced::new(Arc::clone(&stop), jpeg)),
            driver: Box::new(mock),
            clock: Arc::new(SystemClock::new()),
            stop: Arc::clone(&stop),
        };
        let daemon = thread::spawn(move || daemon.run(seams).unwrap());
        Self {
            server,
            live,
            log,
            stop,
            daemon: Some(daemon),
        }
    }

    fn addr(&self) -> SocketAddr {
        self.server.addr()
    }

    /// Waits (up to 10 s) until the motors were given a non-zero duty.
    fn wait_moving(&self) {
        let start = Instant::now();
        while self.log.records().last().is_none_or(|r| r.is_stop()) {
            assert!(start.elapsed() < Duration::from_secs(10), "never moved");
            thread::sleep(Duration::from_millis(10));
        }
    }

    fn finish(mut self) -> Finished {
        self.stop.store(true, Ordering::Relaxed);
        self.daemon.take().unwrap().join().unwrap()
    }
}

/// One HTTP/1.1 request; the status and the body.
fn request(addr: SocketAddr, method: &str, path: &str, headers: &[&str]) -> (u16, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let mut text = format!("{method} {path} HTTP/1.1\r\nHost: test\r\nConnection: close\r\n");
    for h in headers {
        text += &format!("{h}\r\n");
    }
    text += "Content-Length: 0\r\n\r\n";
    s.write_all(text.as_bytes()).unwrap();
    let mut reply = String::new();
    s.read_to_string(&mut reply).unwrap();
    let status = reply[9..12].parse().unwrap();
    let body = reply
        .split_once("\r\n\r\n")
        .map_or(String::new(), |(_, b)| b.to_owned());
    (status, body)
}

/// Opens the stream; the reader positioned after the response's headers.
fn open_stream(addr: SocketAddr, query: &str) -> BufReader<TcpStream> {
    open_stream_on(TcpStream::connect(addr).unwrap(), query)
}

/// [`open_stream`] on a connection made by the caller.
fn open_stream_on(mut s: TcpStream, query: &str) -> BufReader<TcpStream> {
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(s, "GET /stream.mjpg{query} HTTP/1.1\r\nHost: test\r\n\r\n").unwrap();
    let mut r = BufReader::new(s);
    let mut line = String::new();
    r.read_line(&mut line).unwrap();
    assert!(line.starts_with("HTTP/1.1 200"), "{line}");
    let mut content_type = String::new();
    loop {
        line.clear();
        r.read_line(&mut line).unwrap();
        if line.to_ascii_lowercase().starts_with("content-type:") {
            content_type = line.clone();
        }
        if line == "\r\n" {
            break;
        }
    }
    assert!(
        content_type.contains("multipart/x-mixed-replace; boundary=frame"),
        "{content_type}"
    );
    r
}

/// The next part of a stream whose body is chunked: its frame number and JPEG.
fn next_part(r: &mut BufReader<TcpStream>) -> (u64, Vec<u8>) {
    // Chunked transfer: read chunks until a whole part (headers, JPEG, next boundary) is in.
    let mut body = Vec::new();
    loop {
        let mut size = String::new();
        r.read_line(&mut size).unwrap();
        let n = usize::from_str_radix(size.trim(), 16).unwrap();
        let mut chunk = vec![0; n + 2];
        r.read_exact(&mut chunk).unwrap();
        body.extend_from_slice(&chunk[..n]);
        let text = String::from_utf8_lossy(&body).into_owned();
        if let Some(head_end) = body.windows(4).position(|w| w == b"\r\n\r\n") {
            let head = String::from_utf8_lossy(&body[..head_end]).into_owned();
            if let Some(len) = head
                .lines()
                .find_map(|l| l.strip_prefix("Content-Length: "))
                .map(|l| l.trim().parse::<usize>().unwrap())
            {
                let start = head_end + 4;
                if body.len() >= start + len + 11 {
                    assert_eq!(&body[start + len..start + len + 11], b"\r\n--frame\r\n");
                    let frame = head
                        .lines()
                        .find_map(|l| l.strip_prefix("X-Frame: "))
                        .unwrap()
                        .trim()
                        .parse()
                        .unwrap();
                    return (frame, body[start..start + len].to_vec());
                }
            } else if text.starts_with("--frame\r\n") && head_end == 7 {
                // Only the opening boundary so far.
                continue;
            }
        }
    }
}

/// A connection to `addr` whose receive buffer is 4 KiB from the start: set before the
/// connection is made, so the window it advertises never exceeds it (set after, the window
/// the kernel has already offered stays open, and a stalled reader's socket holds dozens
/// of parts).
fn connect_with_small_receive_buffer(addr: SocketAddr) -> TcpStream {
    let socket = socket2::Socket::new(
        socket2::Domain::for_address(addr),
        socket2::Type::STREAM,
        Some(socket2::Protocol::TCP),
    )
    .unwrap();
    socket.set_recv_buffer_size(4096).unwrap();
    socket.connect(&addr.into()).unwrap();
    socket.into()
}

#[test]
fn with_a_token_everything_but_the_page_and_stop_needs_it() {
    let rig = Rig::start(Some("s3cret-token"));
    let a = rig.addr();
    let (status, page) = request(a, "GET", "/", &[]);
    assert_eq!(status, 200);
    assert!(
        page.contains("<canvas id=\"view\"")
            && !page.contains("http://")
            && !page.contains("https://")
    );
    for path in ["/api/state", "/api/events", "/stream.mjpg"] {
        assert_eq!(
            request(a, "GET", path, &[]).0,
            401,
            "{path} without a token"
        );
        assert_eq!(
            request(a, "GET", path, &["Authorization: Bearer wrong-token"]).0,
            401,
            "{path} with a wrong token"
        );
        assert_eq!(
            request(a, "GET", &format!("{path}?token=wrong-token"), &[]).0,
            401,
            "{path} with a wrong query token"
        );
    }
    let (status, body) = request(
        a,
        "GET",
        "/api/state",
        &["Authorization: Bearer s3cret-token"],
    );
    assert_eq!(status, 200, "{body}");
    assert_eq!(
        request(a, "GET", "/api/state?token=s3cret-token", &[]).0,
        200
    );
    // STOP without the token; RESUME only with it.
    assert_eq!(request(a, "POST", "/api/stop", &[]).0, 200);
    assert!(rig.live.stop_requested());
    assert_eq!(request(a, "POST", "/api/resume", &[]).0, 401);
    assert!(rig.live.stop_requested());
    assert_eq!(
        request(
            a,
            "POST",
            "/api/resume",
            &["Authorization: Bearer s3cret-token"]
        )
        .0,
        200
    );
    assert!(!rig.live.stop_requested());
    // Nothing else is served, and GET does not stop.
    assert_eq!(request(a, "GET", "/api/stop", &[]).0, 405);
    assert_eq!(request(a, "POST", "/api/config", &[]).0, 404);
    rig.finish();
}

#[test]
fn without_a_token_nothing_asks_for_one() {
    let rig = Rig::start(None);
    assert_eq!(request(rig.addr(), "GET", "/api/state", &[]).0, 200);
    assert_eq!(request(rig.addr(), "POST", "/api/resume", &[]).0, 200);
    rig.finish();
}

#[test]
fn an_mjpeg_cameras_own_frames_are_streamed_as_they_came() {
    // A colour JPEG of the camera's size with its Huffman tables (a camera that keeps them;
    // the tables' insertion for one that leaves them out is follower-web's mjpeg unit test).
    let img = image::RgbImage::from_fn(640, 480, |x, y| {
        image::Rgb([(x % 256) as u8, (y % 256) as u8, 90])
    });
    let mut camera = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut camera, 75)
        .encode_image(&img)
        .unwrap();
    let rig = Rig::start_with_jpeg(None, camera.clone());
    let mut stream = open_stream(rig.addr(), "");
    for _ in 0..3 {
        let (_, jpeg) = next_part(&mut stream);
        assert_eq!(
            jpeg, camera,
            "the camera's bytes, not a re-encoding of the grey frame"
        );
    }
    drop(stream);
    rig.finish();
}

#[test]
fn the_state_names_its_fields_as_step_does_and_follows_the_frames() {
    let rig = Rig::start(None);
    rig.wait_moving();
    // A few cycles after the first command the tracker has the marker and the loop turns
    // toward it; polled (a loaded machine may take longer), then every field is checked on
    // that one snapshot.
    let start = Instant::now();
    let (body, v) = loop {
        let (status, body) = request(rig.addr(), "GET", "/api/state", &[]);
        assert_eq!(status, 200);
        let v: serde_json::Value = serde_json::from_str(&body).unwrap();
        let turning = v["left"].as_f64().unwrap_or(0.0) > v["right"].as_f64().unwrap_or(0.0);
        if v["found"] == true && turning {
            break (body, v);
        }
        assert!(start.elapsed() < Duration::from_secs(10), "{body}");
        thread::sleep(Duration::from_millis(50));
    };
    for key in [
        "found",
        "distance_m",
        "bearing_deg",
        "left",
        "right",
        "follow_distance_m",
        "min_distance_m",
        "tracked",
        "mode",
        "fps",
        "latency_us",
        "stopped",
        "faults",
        "overlay",
    ] {
        assert!(v.get(key).is_some(), "{key} missing from {body}");
    }
    assert_eq!(v["found"], true, "{body}");
    // The renderer's marker is 2 m ahead (camera to marker centre), 5 degrees right.
    let d = v["distance_m"].as_f64().unwrap();
    let b = v["bearing_deg"].as_f64().unwrap();
    assert!((d - 2.0).abs() < 0.1, "{d}");
    assert!((b - 5.0).abs() < 1.0, "{b}");
    assert_eq!(v["follow_distance_m"], 1.0);
    assert_eq!(v["min_distance_m"], 0.4);
    // Turning right toward it: more duty on the left.
    assert!(
        v["left"].as_f64().unwrap() > v["right"].as_f64().unwrap(),
        "{body}"
    );
    let circles = v["overlay"]["circles"].as_array().unwrap();
    assert_eq!(circles.len(), 4, "{body}");
    assert_eq!(v["overlay"]["width"], 640);
    rig.finish();
}

#[test]
fn stop_reaches_the_motors_at_once_and_holds_until_resume() {
    let rig = Rig::start(Some("s3cret-token"));
    rig.wait_moving();
    let asked = rig.log.now_ms();
    assert_eq!(request(rig.addr(), "POST", "/api/stop", &[]).0, 200);
    let start = Instant::now();
    let stopped_at = loop {
        if let Some(r) = rig.log.records().iter().rev().find(|r| r.t_ms >= asked) {
            if r.is_stop() {
                break r.t_ms;
            }
        }
        assert!(start.elapsed() < Duration::from_secs(5), "never stopped");
        thread::sleep(Duration::from_millis(1));
    };
    assert!(
        stopped_at - asked < 100.0,
        "the stop came {} ms after STOP was asked",
        stopped_at - asked
    );
    // Held: half a second of control cycles with the marker in view, and no other write.
    thread::sleep(Duration::from_millis(500));
    let after: Vec<_> = rig
        .log
        .records()
        .into_iter()
        .filter(|r| r.t_ms >= stopped_at)
        .collect();
    assert!(after.iter().all(|r| r.is_stop()), "{after:?}");
    let (_, body) = request(rig.addr(), "GET", "/api/state?token=s3cret-token", &[]);
    let v: serde_json::Value = serde_json::from_str(&body).unwrap();
    assert_eq!(v["stopped"], true);
    assert_eq!(
        (v["left"].as_f64(), v["right"].as_f64()),
        (Some(0.0), Some(0.0))
    );
    // RESUME: the loop's commands drive again.
    assert_eq!(
        request(
            rig.addr(),
            "POST",
            "/api/resume",
            &["Authorization: Bearer s3cret-token"]
        )
        .0,
        200
    );
    rig.wait_moving();
    let finished = rig.finish();
    assert!(finished.result.is_ok());
    assert_eq!(finished.summary.ended_by, "signal");
}

#[test]
fn a_stalled_stream_client_holds_up_neither_the_loop_nor_the_other_clients() {
    let rig = Rig::start(None);
    rig.wait_moving();
    // A client that opens the stream and never reads: with a 4 KiB receive buffer, and the
    // server's send buffer bounded (`follower_web::SEND_BUFFER_BYTES`), its connection holds
    // a few parts (4.4 KB each here) and stays full.
    let stalled = open_stream_on(connect_with_small_receive_buffer(rig.addr()), "");
    let mut reader = open_stream(rig.addr(), "");
    let (first, jpeg) = next_part(&mut reader);
    let img = image::load_from_memory(&jpeg).unwrap();
    assert_eq!((img.width(), img.height()), (640, 480));
    // The reading client keeps getting new frames (about 10 a second, the stream's rate, of
    // a 30 fps camera, on an idle machine). Counted in parts, not seconds: the encoder runs
    // below the loop's priority (SCHED_IDLE), so on a machine busy with other tests it may
    // send far fewer a second, and the property is that it keeps sending to this client.
    let start = Instant::now();
    let mut last = first;
    let mut parts = 0;
    while parts < 20 {
        let (frame, _) = next_part(&mut reader);
        assert!(frame > last, "frame {frame} after {last}");
        last = frame;
        parts += 1;
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "{parts} parts in 60 s"
        );
    }
    assert_eq!(rig.live.viewers(), 2);
    let commands_before = rig.live.state().t_s;
    drop(reader);
    let finished = rig.finish();
    // The stalled client got what its buffers held, then (once it reads) the newest part:
    // far fewer parts than the reading client, which is to say it dropped frames.
    let mut stalled = stalled;
    let mut held = Vec::new();
    stalled
        .get_ref()
        .set_read_timeout(Some(Duration::from_millis(500)))
        .unwrap();
    let _ = stalled.read_to_end(&mut held);
    let stalled_parts = held.windows(9).filter(|w| w == b"X-Frame: ").count();
    eprintln!("stalled client: {stalled_parts} parts, reading client: {parts}");
    assert!(
        stalled_parts * 2 < parts,
        "the stalled client got {stalled_parts} parts, the reading one {parts}"
    );
    // The loop ran throughout, frames and commands (a loop held up behind the stalled client
    // would have taken none after its buffers filled). A hang guard, not a rate: on a loaded
    // machine the detector takes fewer than the camera's 30 a second.
    let s = &finished.summary;
    assert!(commands_before > 2.0, "{commands_before}");
    assert!(s.frames as f64 > 5.0 * commands_before, "{s:?}");
    assert!(s.commands as f64 > 5.0 * commands_before, "{s:?}");
}
