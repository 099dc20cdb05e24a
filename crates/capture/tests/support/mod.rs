//! Shared by the capture crate's integration tests: a stand-in for `rpicam-vid`, written as a
//! Python script into a temporary directory (CI has python3).

#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// The stand-in. It checks the standard arguments, then writes YUV420 frames of the asked
/// size with Y rows padded to `--fake-stride` (default: width rounded up to 64) with 0xEE,
/// Y(x, y) of frame k = (k * 31 + y * 7 + x) % 251, chroma 0x80.
/// `--fake-mode truncate` writes `--fake-frames` frames, half a frame, says "fake: bye" on
/// stderr and exits 3; `--fake-mode forever` writes frames every 5 ms until killed.
const SCRIPT: &str = r#"#!/usr/bin/env python3
import sys, time
args = sys.argv[1:]
def arg(name, default=None):
    return args[args.index(name) + 1] if name in args else default
if args[:5] != ['-t', '0', '-n', '--codec', 'yuv420'] or arg('-o') != '-' or arg('--framerate') is None:
    sys.stderr.write('fake: bad arguments %r\n' % args)
    sys.exit(2)
w, h = int(arg('--width')), int(arg('--height'))
stride = int(arg('--fake-stride', str((w + 63) // 64 * 64)))
mode = arg('--fake-mode', 'truncate')
n = int(arg('--fake-frames', '3'))
out = sys.stdout.buffer
def frame(k):
    b = bytearray()
    for y in range(h):
        b += bytes((k * 31 + y * 7 + x) % 251 for x in range(w)) + b'\xee' * (stride - w)
    b += b'\x80' * (2 * (stride // 2) * ((h + 1) // 2))
    return bytes(b)
sys.stderr.write('fake: started\n')
sys.stderr.flush()
k = 0
try:
    if mode == 'forever':
        while True:
            out.write(frame(k)); out.flush(); k += 1
            time.sleep(0.005)
    for k in range(n):
        out.write(frame(k))
    last = frame(n)
    out.write(last[: len(last) // 2])
    out.flush()
except BrokenPipeError:
    sys.exit(0)
sys.stderr.write('fake: bye\n')
sys.exit(3)
"#;

/// Writes the stand-in into `dir` and returns its path.
pub fn fake_rpicam(dir: &Path) -> PathBuf {
    let path = dir.join("fake-rpicam-vid");
    install_executable(&path, SCRIPT);
    path
}

/// Writes `contents` to `path` as an executable without ever holding `path` open for writing
/// in this process. Tests run in parallel threads, and a child forked by another thread
/// between our `open` and `close` would inherit the write descriptor; exec'ing the script then
/// fails with ETXTBSY ("Text file busy"). So the text goes to a side file, and `install`, a
/// child process of its own, writes the executable.
pub fn install_executable(path: &Path, contents: &str) {
    let source = path.with_extension("txt");
    std::fs::write(&source, contents).expect("write the script's text");
    let status = std::process::Command::new("install")
        .args(["-m", "0755"])
        .arg(&source)
        .arg(path)
        .status()
        .expect("run install");
    assert!(status.success(), "install {} failed", path.display());
}

/// The Y value the stand-in writes at (x, y) of frame k.
pub fn expected_y(k: u64, x: usize, y: usize) -> u8 {
    ((k as usize * 31 + y * 7 + x) % 251) as u8
}
