//! `follower record` and `follower cameras`: recordings round-trip bit-exactly (PGM and raw),
//! `--count` stops, the Pi camera source runs a stand-in program, Ctrl-C leaves a complete
//! recording and exit 0, bad sources are usage errors, and `cameras` copes with no devices.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::{follower, run, stderr, stdout};

/// Writes `n` PGM frames of 7x5 with an index of uneven timestamps and seq gaps into `dir`.
fn write_recording(dir: &Path, n: u64) -> Vec<Vec<u8>> {
    fs::create_dir_all(dir).unwrap();
    let mut index = String::new();
    let mut all = Vec::new();
    for k in 0..n {
        let data: Vec<u8> = (0..35).map(|i| (i * 7 + k * 40) as u8).collect();
        let name = format!("{k:06}.pgm");
        let mut bytes = b"P5\n7 5\n255\n".to_vec();
        bytes.extend(&data);
        fs::write(dir.join(&name), bytes).unwrap();
        index.push_str(&format!(
            "{{\"seq\":{},\"t_us\":{},\"file\":\"{name}\"}}\n",
            k * 2,
            k * k * 1000
        ));
        all.push(data);
    }
    fs::write(dir.join("index.jsonl"), index).unwrap();
    all
}

fn pgm_pixels(path: &Path) -> Vec<u8> {
    image::open(path).unwrap().into_luma8().into_raw()
}

fn summary(o: &std::process::Output) -> serde_json::Value {
    serde_json::from_str(stdout(o).trim()).unwrap_or_else(|e| panic!("{e}: {}", stdout(o)))
}

#[test]
fn a_recording_re_recorded_is_bit_exact_with_its_timestamps() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("src");
    let want = write_recording(&src, 4);

    // Directory to raw file, then raw file back to a directory.
    let raw = dir.path().join("raw");
    let o = run([
        "record",
        "--source",
        &format!("frames:{}", src.display()),
        "--out",
        raw.to_str().unwrap(),
        "--format",
        "raw",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = summary(&o);
    assert_eq!(
        (s["frames"].as_u64(), s["format"].as_str()),
        (Some(4), Some("raw"))
    );
    assert!(raw.join("frames.raw").is_file());

    let back = dir.path().join("back");
    let o = run([
        "record",
        "--source",
        &format!("frames:{}", raw.display()),
        "--out",
        back.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for (k, data) in want.iter().enumerate() {
        assert_eq!(&pgm_pixels(&back.join(format!("{k:06}.pgm"))), data);
    }
    assert_eq!(
        fs::read_to_string(back.join("index.jsonl")).unwrap(),
        fs::read_to_string(src.join("index.jsonl")).unwrap(),
        "seq and timestamps survive both conversions"
    );
}

#[test]
fn count_stops_early() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("src");
    write_recording(&src, 5);
    let out = dir.path().join("out");
    let o = run([
        "record",
        "--source",
        &format!("frames:{}", src.display()),
        "--out",
        out.to_str().unwrap(),
        "--count",
        "2",
        "--format",
        "png",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(summary(&o)["frames"], 2);
    assert_eq!(
        fs::read_to_string(out.join("index.jsonl"))
            .unwrap()
            .lines()
            .count(),
        2
    );
    assert!(out.join("000001.png").is_file() && !out.join("000002.png").exists());
}

/// A stand-in for rpicam-vid: YUV420 frames of the asked size (rows padded to 64), Y of
/// frame k at (x, y) = (k + x + y) % 256, every 10 ms, until killed.
fn fake_rpicam(dir: &Path) -> PathBuf {
    let path = dir.join("fake-rpicam-vid");
    install_executable(
        &path,
        r#"#!/usr/bin/env python3
import sys, time
a = sys.argv[1:]
w = int(a[a.index('--width') + 1]); h = int(a[a.index('--height') + 1])
assert '--codec' in a and a[a.index('--codec') + 1] == 'yuv420'
s = (w + 63) // 64 * 64
k = 0
try:
    while True:
        f = bytearray()
        for y in range(h):
            f += bytes((k + x + y) % 256 for x in range(w)) + b'\0' * (s - w)
        f += b'\x80' * (s * h // 2)
        sys.stdout.buffer.write(f); sys.stdout.buffer.flush()
        k += 1
        time.sleep(0.01)
except BrokenPipeError:
    pass
"#,
    );
    path
}

/// Writes `contents` to `path` as an executable without ever holding `path` open for writing
/// in this process: a child forked by a test on another thread while it is open would inherit
/// the write descriptor, and exec'ing the script would fail with ETXTBSY. The text goes to a
/// side file and `install`, a child process of its own, writes the executable.
fn install_executable(path: &Path, contents: &str) {
    let source = path.with_extension("txt");
    fs::write(&source, contents).unwrap();
    let status = Command::new("install")
        .args(["-m", "0755"])
        .arg(&source)
        .arg(path)
        .status()
        .unwrap();
    assert!(status.success(), "install {} failed", path.display());
}

fn small_capture_config(dir: &Path) -> PathBuf {
    let p = dir.join("follower.toml");
    fs::write(&p, "[capture]\nwidth = 40\nheight = 6\nfps = 30\n").unwrap();
    p
}

#[test]
fn picam_records_through_the_configured_program() {
    let dir = tempfile::tempdir().unwrap();
    let prog = fake_rpicam(dir.path());
    let config = small_capture_config(dir.path());
    let out = dir.path().join("out");
    let o = run([
        "record".as_ref(),
        "--source".as_ref(),
        "picam".as_ref(),
        "--config".as_ref(),
        config.as_os_str(),
        "--picam-program".as_ref(),
        prog.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--count".as_ref(),
        "3".as_ref(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(summary(&o)["frames"], 3);
    for k in 0..3usize {
        let px = pgm_pixels(&out.join(format!("{k:06}.pgm")));
        assert_eq!(px.len(), 40 * 6);
        for y in 0..6 {
            for x in 0..40 {
                assert_eq!(
                    px[y * 40 + x],
                    ((k + x + y) % 256) as u8,
                    "frame {k} ({x}, {y})"
                );
            }
        }
    }
}

#[test]
fn ctrl_c_stops_with_the_recording_intact() {
    let dir = tempfile::tempdir().unwrap();
    let prog = fake_rpicam(dir.path());
    let config = small_capture_config(dir.path());
    let out = dir.path().join("out");
    let child = follower()
        .arg("record")
        .args(["--source", "picam", "--config"])
        .arg(&config)
        .arg("--picam-program")
        .arg(&prog)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait (generously) until a few frames are indexed.
    let index = out.join("index.jsonl");
    let deadline = Instant::now() + Duration::from_secs(60);
    while fs::read_to_string(&index).map_or(0, |t| t.lines().count()) < 3 {
        assert!(Instant::now() < deadline, "no frames recorded in 60 s");
        std::thread::sleep(Duration::from_millis(20));
    }
    let kill = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "exit {:?}: {}", o.status, stderr(&o));
    let s = summary(&o);
    assert_eq!(s["stopped"], true);
    let n = s["frames"].as_u64().unwrap();
    let lines: Vec<String> = fs::read_to_string(&index)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    assert_eq!(lines.len() as u64, n, "one index line per frame");
    for (k, line) in lines.iter().enumerate() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_eq!(v["seq"], k as u64);
        let file = out.join(v["file"].as_str().unwrap());
        assert_eq!(
            pgm_pixels(&file).len(),
            40 * 6,
            "{} is whole",
            file.display()
        );
    }
    assert!(
        !out.join(format!("{n:06}.pgm")).exists(),
        "no frame beyond the index"
    );
}

#[test]
fn bad_sources_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let out = out.to_str().unwrap();
    let o = run(["record", "--source", "webcam", "--out", out]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("bad source \"webcam\""),
        "{}",
        stderr(&o)
    );

    let missing = dir.path().join("missing");
    let o = run([
        "record",
        "--source",
        &format!("frames:{}", missing.display()),
        "--out",
        out,
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));

    let o = run([
        "record",
        "--source",
        "picam",
        "--picam-program",
        "/nonexistent/rpicam-vid",
        "--out",
        out,
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("sudo apt install rpicam-apps"),
        "{}",
        stderr(&o)
    );

    let o = run([
        "record",
        "--source",
        "v4l:/nonexistent/video0",
        "--out",
        out,
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("/nonexistent/video0: open failed"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn cameras_lists_nothing_cleanly_and_reports_unreadable_nodes() {
    let dir = tempfile::tempdir().unwrap();
    let o = run(["cameras".as_ref(), "--dir".as_ref(), dir.path().as_os_str()]);
    assert!(o.status.success());
    assert!(
        stdout(&o).starts_with("no V4L2 video devices"),
        "{}",
        stdout(&o)
    );
    let o = run([
        "cameras".as_ref(),
        "--json".as_ref(),
        "--dir".as_ref(),
        dir.path().as_os_str(),
    ]);
    assert!(o.status.success());
    assert_eq!(stdout(&o).trim(), "[]");

    fs::write(dir.path().join("video0"), b"").unwrap();
    let o = run([
        "cameras".as_ref(),
        "--json".as_ref(),
        "--dir".as_ref(),
        dir.path().as_os_str(),
    ]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v[0]["capture"], false);
    assert!(v[0]["error"].is_string(), "{v}");
    // The real /dev: whatever is there, it lists and exits 0.
    assert!(run(["cameras"]).status.success());
}
