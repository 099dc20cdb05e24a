//! The lockstep bridge behind `follower step`, for external simulators.
//!
//! Frames arrive on stdin, each a 16-byte header (u32 LE width, u32 LE height, u64 LE
//! timestamp in microseconds) and `width * height` bytes of 8-bit grayscale. Each runs through
//! the same perception, tracker, control law, mixing and motor shaping as `follower run`, with
//! time taken from the timestamps (never the wall clock), and is answered by one flushed JSON
//! line: `{"t_us": 33333, "found": true, "distance_m": 1.2, "bearing_deg": -3.0, "left":
//! 0.31, "right": 0.42, "tracked": "detected", ...}` (`found`: the tracker has a target the
//! robot acts on; `tracked` says whether it is this frame's detection or a prediction). End of input ends with a stop line (`left` = `right` = 0,
//! `"stop": true`) and exit 0; a malformed header, a truncated frame or a timestamp that goes
//! back ends with the stop line, the error on stderr and exit 2.

use std::io::{self, Read, Write};
use std::time::Duration;

use follower_core::stats::round;
use follower_detector::GrayView;
use serde::Serialize;

use crate::pipeline::{lockstep, Guidance, Perception};
use crate::settings::Settings;
use crate::Error;

/// Largest frame side accepted on the wire (the detector's own limit).
const MAX_SIDE: u32 = follower_detector::MAX_SIDE as u32;

/// One answer line.
#[derive(Debug, Serialize)]
struct StepLine {
    t_us: u64,
    found: bool,
    distance_m: Option<f64>,
    bearing_deg: Option<f64>,
    left: f64,
    right: f64,
    /// Extra: whether the marker was detected in this frame (`found` also covers the
    /// tracker's prediction through a short miss, and not a detection the tracker has not
    /// confirmed).
    detected: bool,
    /// Extra: what the tracker has: `detected` (following this frame's detection),
    /// `predicted`, `tentative` (a detection not acted on until confirmed) or `lost`.
    tracked: &'static str,
    /// Extra: whether the tracker's window alone was searched (the full frame otherwise).
    windowed: bool,
    /// Extra: the controller's mode.
    mode: &'static str,
    /// Extra: detector time for this frame, microseconds (wall clock; informational).
    latency_us: Option<f64>,
    /// Extra: present (true) on the final stop line only.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    stop: bool,
}

impl StepLine {
    fn stop(t_us: u64) -> Self {
        Self {
            t_us,
            found: false,
            distance_m: None,
            bearing_deg: None,
            left: 0.0,
            right: 0.0,
            detected: false,
            tracked: "lost",
            windowed: false,
            mode: "stop",
            latency_us: None,
            stop: true,
        }
    }
}

/// Why the input ended.
enum End {
    /// Clean end of input at a frame boundary.
    Eof,
    /// Malformed input.
    Bad(String),
}

/// Reads the next header: `Ok(None)` at a clean end of input.
fn read_header(input: &mut impl Read) -> Result<Option<(u32, u32, u64)>, End> {
    let mut h = [0u8; 16];
    let mut got = 0;
    while got < h.len() {
        match input.read(&mut h[got..]) {
            Ok(0) if got == 0 => return Ok(None),
            Ok(0) => {
                return Err(End::Bad(format!(
                    "truncated frame header: {got} of 16 bytes before the end of input"
                )))
            }
            Ok(n) => got += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(End::Bad(format!("reading stdin: {e}"))),
        }
    }
    let w = u32::from_le_bytes([h[0], h[1], h[2], h[3]]);
    let hgt = u32::from_le_bytes([h[4], h[5], h[6], h[7]]);
    let t = u64::from_le_bytes([h[8], h[9], h[10], h[11], h[12], h[13], h[14], h[15]]);
    if w == 0 || hgt == 0 || w > MAX_SIDE || hgt > MAX_SIDE {
        return Err(End::Bad(format!(
            "frame header gives {w}x{hgt}: each side must be 1..={MAX_SIDE} pixels"
        )));
    }
    Ok(Some((w, hgt, t)))
}

/// Reads the `len` pixel bytes of one frame into `buf` (cleared first; its capacity is
/// reused). The buffer grows with the bytes that actually arrive, not with what the header
/// claims: a header announcing 16384 x 16384 pixels followed by the end of input costs no
/// 256 MiB buffer.
fn read_frame(input: &mut impl Read, len: usize, buf: &mut Vec<u8>) -> Result<(), String> {
    buf.clear();
    let mut chunk = input.take(len as u64);
    loop {
        match chunk.read_to_end(buf) {
            Ok(_) => break,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(format!("reading stdin: {e}")),
        }
    }
    if buf.len() < len {
        return Err(format!(
            "{} of {len} bytes before the end of input",
            buf.len()
        ));
    }
    Ok(())
}

/// Runs the bridge from `input` to `out` until the input ends: `Ok` at a clean end of input,
/// [`Error::Invalid`] (key `step`) for malformed input; the last line written is a stop either
/// way.
pub fn bridge(setup: &Settings, input: &mut impl Read, out: &mut impl Write) -> Result<(), Error> {
    let mut perception = Perception::new(setup)?;
    let mut guidance = Guidance::new(setup)?;
    let mut shaper = guidance.shaper();
    let mut buf = Vec::new();
    let mut last_t: Option<u64> = None;
    let end = loop {
        let (w, h, t_us) = match read_header(input) {
            Ok(Some(header)) => header,
            Ok(None) => break End::Eof,
            Err(end) => break end,
        };
        if last_t.is_some_and(|last| t_us < last) {
            break End::Bad(format!(
                "timestamp {t_us} us goes back from {} us",
                last_t.unwrap_or_default()
            ));
        }
        let (w, h) = (w as usize, h as usize);
        if let Err(why) = read_frame(input, w * h, &mut buf) {
            break End::Bad(format!("truncated {w}x{h} frame at {t_us} us: {why}"));
        }
        last_t = Some(t_us);
        let t = Duration::from_micros(t_us);
        let view = match GrayView::new(&buf, w, h) {
            Ok(v) => v,
            Err(e) => break End::Bad(e.to_string()),
        };
        let (look, cycle, duty) =
            match lockstep(&mut perception, &mut guidance, &mut shaper, &view, t) {
                Ok(frame) => frame,
                Err(e) => {
                    write_line(out, &StepLine::stop(t_us))?;
                    return Err(e);
                }
            };
        write_line(
            out,
            &StepLine {
                t_us,
                found: cycle.track.is_some(),
                distance_m: cycle.track.and_then(|e| round(e.distance_m, 4)),
                bearing_deg: cycle.track.and_then(|e| round(e.bearing_deg, 3)),
                left: round(duty.left(), 4).unwrap_or(0.0),
                right: round(duty.right(), 4).unwrap_or(0.0),
                detected: look.seen.is_some(),
                tracked: cycle.state.name(),
                windowed: look.windowed,
                mode: cycle.control.mode.name(),
                latency_us: round(look.latency_us, 1),
                stop: false,
            },
        )?;
    };
    write_line(out, &StepLine::stop(last_t.unwrap_or(0)))?;
    match end {
        End::Eof => Ok(()),
        End::Bad(why) => Err(Error::invalid("step", why)),
    }
}

/// Writes `line` and a newline straight into `out` (no buffer per frame) and flushes.
fn write_line(out: &mut impl Write, line: &StepLine) -> Result<(), Error> {
    serde_json::to_writer(&mut *out, line).map_err(|e| Error::output(e.into()))?;
    out.write_all(b"\n").map_err(Error::output)?;
    out.flush().map_err(Error::output)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(w: u32, h: u32, t_us: u64, fill: u8) -> Vec<u8> {
        let mut v = Vec::new();
        v.extend_from_slice(&w.to_le_bytes());
        v.extend_from_slice(&h.to_le_bytes());
        v.extend_from_slice(&t_us.to_le_bytes());
        v.extend(std::iter::repeat_n(fill, (w * h) as usize));
        v
    }

    fn lines(out: &[u8]) -> Vec<serde_json::Value> {
        String::from_utf8(out.to_vec())
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect()
    }

    fn setup() -> Settings {
        Settings::from_config(None).unwrap()
    }

    #[test]
    fn every_frame_is_answered_and_the_end_is_a_stop() {
        let mut input = frame(64, 48, 0, 128);
        input.extend(frame(64, 48, 33_333, 128));
        let mut out = Vec::new();
        bridge(&setup(), &mut input.as_slice(), &mut out).unwrap();
        let l = lines(&out);
        assert_eq!(l.len(), 3);
        assert_eq!(l[1]["t_us"], 33_333);
        assert_eq!(l[1]["found"], false);
        assert_eq!(l[1]["tracked"], "lost");
        assert_eq!(
            (l[1]["left"].as_f64(), l[1]["right"].as_f64()),
            (Some(0.0), Some(0.0))
        );
        assert_eq!(l[2]["stop"], true);
        assert_eq!(l[2]["left"], 0.0);
        // No input at all: just the stop.
        let mut out = Vec::new();
        bridge(&setup(), &mut [].as_slice(), &mut out).unwrap();
        assert_eq!(lines(&out).len(), 1);
    }

    /// Seen fuzzing `step_stream` (its memory use): a 16-byte header announcing the largest
    /// frame and then nothing made the bridge zero a 256 MiB buffer before finding the input
    /// cut. The frame buffer now grows with the bytes read; the error says how many came.
    #[test]
    fn a_header_promising_a_huge_frame_then_nothing_is_a_truncated_frame() {
        let mut input = [MAX_SIDE.to_le_bytes(), MAX_SIDE.to_le_bytes()].concat();
        input.extend(0u64.to_le_bytes());
        input.extend([7u8; 100]);
        let mut out = Vec::new();
        let e = bridge(&setup(), &mut input.as_slice(), &mut out).unwrap_err();
        let Error::Invalid(msg) = e else {
            panic!("an invalid-input error expected");
        };
        assert!(
            msg[0]
                .problem
                .contains("truncated 16384x16384 frame at 0 us: 100 of 268435456 bytes"),
            "{msg:?}"
        );
        let mut buf = Vec::new();
        let mut short = [1u8; 10].as_slice();
        assert!(read_frame(&mut short, 1 << 28, &mut buf).is_err());
        assert!(buf.capacity() < 1 << 20, "{}", buf.capacity());
    }

    #[test]
    fn malformed_input_is_a_usage_error_after_a_stop_line() {
        for (input, why) in [
            (frame(0, 48, 0, 0), "each side"),
            (frame(64, 48, 0, 0)[..30].to_vec(), "truncated 64x48 frame"),
            (frame(64, 48, 0, 0)[..7].to_vec(), "truncated frame header"),
            (
                [frame(8, 8, 100, 0), frame(8, 8, 50, 0)].concat(),
                "goes back",
            ),
        ] {
            let mut out = Vec::new();
            let e = bridge(&setup(), &mut input.as_slice(), &mut out).unwrap_err();
            let Error::Invalid(msg) = e else {
                panic!("an invalid-input error expected for {why}");
            };
            assert_eq!(msg[0].key, "step");
            assert!(msg[0].problem.contains(why), "{msg:?}");
            let l = lines(&out);
            assert_eq!(l.last().unwrap()["stop"], true, "{why}");
        }
    }
}
