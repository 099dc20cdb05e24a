//! Integration tests of the `follower` binary: one test binary (owned by the `follower`
//! package) with one module per area. Each test runs the built binary on files it writes
//! into its own temporary directory; nothing here reads the shared evaluation set.

mod cli_bench;
mod cli_calibrate;
mod cli_compare;
mod cli_config;
mod cli_detect;
mod cli_generalize;
mod cli_marker;
mod cli_record;
mod cli_render;
mod cli_run;
mod cli_sim;
mod cli_step;
mod cli_track;
mod cli_web;
mod scenes;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The binary under test, started through the target's runner when there is one.
///
/// When the tests are cross-compiled (say for armv7) and run under qemu user-mode emulation
/// without binfmt_misc, the `follower` binary is an ARM executable that the host cannot start
/// directly: it is started as `RUNNER... follower ARGS...` instead. The runner comes from
/// `FOLLOWER_TEST_RUNNER` (whitespace-separated; `.cargo/config.toml`'s qemu runners pass it
/// into the emulated test process with qemu's `-E`), or else from cargo's
/// `CARGO_TARGET_<TRIPLE>_RUNNER` for the cross targets (what `cross`'s images set).
pub fn follower() -> Command {
    let bin = env!("CARGO_BIN_EXE_follower");
    match runner() {
        Some((program, args)) => {
            let mut c = Command::new(program);
            c.args(args).arg(bin);
            c
        }
        None => Command::new(bin),
    }
}

/// The cargo runner variable of the target these tests were built for, if it is a cross
/// target that this project builds for (on the host the binary starts directly).
const TARGET_RUNNER_VAR: Option<&str> = if cfg!(all(target_arch = "arm", target_os = "linux")) {
    Some("CARGO_TARGET_ARMV7_UNKNOWN_LINUX_GNUEABIHF_RUNNER")
} else if cfg!(all(target_arch = "aarch64", target_os = "linux")) {
    Some("CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_RUNNER")
} else {
    None
};

/// The runner program and its arguments, if the binary under test needs one.
fn runner() -> Option<(String, Vec<String>)> {
    let spec = std::env::var("FOLLOWER_TEST_RUNNER")
        .ok()
        .filter(|s| !s.trim().is_empty())
        .or_else(|| TARGET_RUNNER_VAR.and_then(|v| std::env::var(v).ok()))?;
    let mut words = spec.split_whitespace().map(str::to_owned);
    let program = words.next()?;
    Some((program, words.collect()))
}

/// Runs `follower ARGS...` to completion.
pub fn run<I, S>(args: I) -> Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<std::ffi::OsStr>,
{
    follower()
        .args(args)
        .output()
        .expect("the follower binary runs")
}

/// The repository's root directory.
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Stdout as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).expect("stdout is UTF-8")
}

/// Stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).expect("stderr is UTF-8")
}

/// Stdout parsed as JSON lines.
pub fn json_lines(o: &Output) -> Vec<serde_json::Value> {
    stdout(o)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("bad JSON line {l:?}: {e}")))
        .collect()
}

/// Writes a flat grey PNG of `w` x `h`.
pub fn write_blank_png(path: &Path, w: u32, h: u32) {
    image::GrayImage::from_pixel(w, h, image::Luma([128]))
        .save(path)
        .expect("write a png");
}

/// Renders a fronto-parallel marker (white square of `unit_px * 8`, four black discs of
/// the marker's geometry (docs/marker.md)) with its top-left corner at (`x0`, `y0`) over a grey background,
/// anti-aliased by 4x4 supersampling. Pixel centres are at integer coordinates.
pub fn marker_image(w: u32, h: u32, x0: f64, y0: f64, unit_px: f64) -> image::GrayImage {
    const CIRCLES: [([f64; 2], f64); 4] = [
        ([2.0, 2.0], 3.0),
        ([6.0, 2.0], 2.5),
        ([6.0, 6.0], 1.5),
        ([2.0, 6.0], 2.0),
    ];
    image::GrayImage::from_fn(w, h, |px, py| {
        let mut sum = 0.0f64;
        for sy in 0..4 {
            for sx in 0..4 {
                let x = f64::from(px) - 0.375 + 0.25 * f64::from(sx);
                let y = f64::from(py) - 0.375 + 0.25 * f64::from(sy);
                let (u, v) = ((x - x0) / unit_px, (y - y0) / unit_px);
                let inside = (0.0..8.0).contains(&u) && (0.0..8.0).contains(&v);
                let ink = inside
                    && CIRCLES.iter().any(|(c, d)| {
                        (u - c[0]).powi(2) + (v - c[1]).powi(2) <= (d / 2.0) * (d / 2.0)
                    });
                sum += if ink {
                    20.0
                } else if inside {
                    230.0
                } else {
                    110.0
                };
            }
        }
        image::Luma([(sum / 16.0).round() as u8])
    })
}
