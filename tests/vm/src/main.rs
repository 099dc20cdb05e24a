//! `follower-vm-init`: PID 1 of the VM suite's QEMU guest (`tests/vm/vm.py`,
//! `docs/testing-vm.md`).
//!
//! It mounts the kernel's file systems, loads the modules the harness put in the initramfs
//! (`/modules/order`: vivid and gpio-sim with their dependencies), makes a 28-line gpio-sim
//! chip through configfs, then runs the real `follower` binary (`/bin/follower`) against
//! vivid (`/dev/video0`) and the gpio-sim chip, and checks every scenario **from the
//! simulated side**: the motor lines' values are sampled from gpio-sim's sysfs
//! (`sim_gpioN/value`), never asked of the daemon.
//!
//! Scenarios: `cameras` lists vivid's formats; `record` writes frames from vivid that
//! `run --dry-run --frames` replays; `formats` and `error-injection` open the capture
//! library's V4L2 source directly (module [`capture`]); `run` streams and drives the lines in the search turn
//! (direction pattern and PWM duty measured); `camera-loss` unbinds vivid mid-run, measures
//! how long the lines take to reach their stop levels, rebinds it and waits for the daemon to
//! drive them again; `sigterm` measures how long the lines take to reach their stop levels
//! while the daemon still holds them. Each scenario prints one `VM-RESULT {json}` line on the
//! console; the last line is `VM-VERDICT PASS` or `VM-VERDICT FAIL`, then the guest powers off.

mod capture;
mod lines;
mod sys;

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use serde_json::{json, Value};

use lines::{duty, side_direction, Dir, SimLines, LINE_NAMES, PINS};

/// The follower binary in the initramfs.
const FOLLOWER: &str = "/bin/follower";
/// The V4L2 node vivid creates (one device, video capture only).
const VIDEO: &str = "/dev/video0";
/// gpio-sim's configfs chip.
const SIM_CHIP: &str = "/sys/kernel/config/gpio-sim/follower";
/// vivid's platform device, for unbind/bind.
const VIVID_DEVICE: &str = "vivid.0";
/// `[tracking] lost_timeout_s` of the run.
const LOST_TIMEOUT_S: f64 = 0.5;

fn main() {
    let verdict = match suite() {
        Ok(true) => "PASS",
        Ok(false) => "FAIL",
        Err(e) => {
            println!("VM-ERROR {e:#}");
            "FAIL"
        }
    };
    println!("VM-VERDICT {verdict}");
    sys::power_off();
}

/// One scenario's outcome: printed at once, counted for the verdict.
struct Results {
    all_ok: bool,
}

impl Results {
    fn report(&mut self, scenario: &str, outcome: Result<Value>) {
        let line = match outcome {
            Ok(mut v) => {
                let ok = v.get("ok").and_then(Value::as_bool).unwrap_or(false);
                self.all_ok &= ok;
                v["scenario"] = json!(scenario);
                v
            }
            Err(e) => {
                self.all_ok = false;
                json!({"scenario": scenario, "ok": false, "error": format!("{e:#}")})
            }
        };
        println!("VM-RESULT {line}");
    }
}

fn suite() -> Result<bool> {
    if std::process::id() != 1 {
        bail!("follower-vm-init is the VM's init (PID 1); run it through tests/vm/vm.py");
    }
    let boot = sys::uptime()?;
    sys::mount_all()?;
    let loaded = sys::load_modules(Path::new("/modules"))?;
    let chip = make_sim_chip()?;
    sys::wait_for(Path::new(VIDEO), Duration::from_secs(10))?;
    sys::wait_for(&chip.dev, Duration::from_secs(10))?;
    println!(
        "VM-RESULT {}",
        json!({"scenario": "boot", "ok": true, "init_at_s": boot, "ready_at_s": sys::uptime()?,
               "modules": loaded, "gpiochip": chip.dev, "kernel": sys::kernel_release()})
    );
    let mut results = Results { all_ok: true };
    results.report("cameras", cameras());
    results.report("record", record());
    results.report("formats", capture::formats());
    results.report("error-injection", capture::error_injection());
    let config = write_config(&chip.dev)?;
    let lines = SimLines::open(&chip.sysfs)?;
    match start_daemon(&config) {
        Ok(mut daemon) => {
            results.report("run", run_drives_lines(&lines, &chip.dev));
            results.report("camera-loss", camera_loss(&lines));
            results.report("sigterm", sigterm(&lines, &chip.dev, &mut daemon));
            let _ = daemon.child.kill();
            let _ = daemon.child.wait();
        }
        Err(e) => results.report("run", Err(e)),
    }
    Ok(results.all_ok)
}

/// The gpio-sim chip: its character device and its sysfs directory of `sim_gpioN`.
struct SimChip {
    dev: PathBuf,
    sysfs: PathBuf,
}

fn make_sim_chip() -> Result<SimChip> {
    let chip = Path::new(SIM_CHIP);
    let bank = chip.join("bank0");
    std::fs::create_dir(chip).with_context(|| format!("creating {SIM_CHIP}"))?;
    std::fs::create_dir(&bank).context("creating the gpio-sim bank")?;
    sys::write(&bank.join("num_lines"), "28")?;
    sys::write(&bank.join("label"), "follower-sim")?;
    sys::write(&chip.join("live"), "1")?;
    let dev_name = sys::read(&chip.join("dev_name"))?;
    let chip_name = sys::read(&bank.join("chip_name"))?;
    Ok(SimChip {
        dev: PathBuf::from("/dev").join(&chip_name),
        sysfs: PathBuf::from("/sys/devices/platform")
            .join(dev_name)
            .join(chip_name),
    })
}

/// Runs `follower ARGS` to completion: (exit code, stdout, stderr).
fn follower(args: &[&str]) -> Result<(i32, String, String)> {
    let out = Command::new(FOLLOWER)
        .args(args)
        .stdin(Stdio::null())
        .output()
        .with_context(|| format!("running follower {}", args.join(" ")))?;
    Ok((
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    ))
}

/// `follower cameras --json` lists vivid with the formats follower reads.
fn cameras() -> Result<Value> {
    let (code, out, err) = follower(&["cameras", "--json"])?;
    let list: Value = serde_json::from_str(&out).with_context(|| format!("cameras: {out}{err}"))?;
    let device = list
        .as_array()
        .and_then(|l| l.iter().find(|d| d.to_string().contains(VIDEO)))
        .cloned()
        .unwrap_or(Value::Null);
    let fourccs: Vec<String> = device["formats"]
        .as_array()
        .map(|f| {
            f.iter()
                .filter_map(|f| f["fourcc"].as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default();
    let usable = device["formats"]
        .as_array()
        .is_some_and(|f| f.iter().any(|f| f["usable"] == json!(true)));
    let ok = code == 0
        && device.to_string().contains("vivid")
        && fourccs.iter().any(|f| f == "YUYV")
        && usable;
    Ok(json!({"ok": ok, "exit": code, "formats": fourccs, "usable": usable}))
}

/// `follower record` from vivid, then the recording replayed by `run --dry-run`.
fn record() -> Result<Value> {
    const COUNT: u64 = 20;
    let count = COUNT.to_string();
    let (code, out, err) = follower(&[
        "record",
        "--source",
        "v4l:/dev/video0",
        "--out",
        "/tmp/rec",
        "--count",
        &count,
    ])?;
    let summary: Value = serde_json::from_str(out.trim())
        .with_context(|| format!("record printed no summary: {out}{err}"))?;
    let frames = summary["frames"].as_u64().unwrap_or(0);
    let (replay_code, _, replay_err) = follower(&[
        "run",
        "--dry-run",
        "--frames",
        "/tmp/rec",
        "--motor-log",
        "/tmp/replay.jsonl",
    ])?;
    let replay = last_json_line(&replay_err);
    // Latest-frame-wins: a frame the detector was too slow for is counted as dropped.
    let replayed = replay["frames"].as_u64().unwrap_or(0);
    let dropped = replay["dropped_frames"].as_u64().unwrap_or(0);
    let log = std::fs::read_to_string("/tmp/replay.jsonl").unwrap_or_default();
    let last_is_stop = log
        .lines()
        .last()
        .and_then(|l| serde_json::from_str::<Value>(l).ok())
        .is_some_and(|v| v["left"] == json!(0.0) && v["right"] == json!(0.0));
    let ok = code == 0
        && frames == COUNT
        && replay_code == 0
        && replayed > 0
        && replayed + dropped == COUNT
        && last_is_stop;
    Ok(
        json!({"ok": ok, "exit": code, "frames": frames, "fps": summary["fps"],
              "replay_exit": replay_code, "replayed_frames": replayed, "replay_dropped": dropped,
              "replay_last_is_stop": last_is_stop}),
    )
}

/// The last line of `text` that is a JSON object.
fn last_json_line(text: &str) -> Value {
    text.lines()
        .rev()
        .find_map(|l| {
            serde_json::from_str::<Value>(l)
                .ok()
                .filter(Value::is_object)
        })
        .unwrap_or(Value::Null)
}

fn write_config(gpiochip: &Path) -> Result<PathBuf> {
    let [l_en, l_in1, l_in2, r_en, r_in1, r_in2] = PINS;
    let text = format!(
        r#"# follower-vm-init: vivid camera, gpio-sim motor lines, search mode so the lines move.
[camera]
width = 640
height = 480
fx = 604.0
fy = 604.0
cx = 320.0
cy = 240.0

[capture]
width = 640
height = 480
fps = 30.0
retry_initial_ms = 100
retry_max_ms = 500

[tracking]
lost_timeout_s = {LOST_TIMEOUT_S}

[control]
search_after_s = 0.2
search_rad_s = 3.0
search_max_s = 600.0

[motors]
driver = "l298n"
backend = "gpiocdev"
gpiochip = "{chip}"
pi_model = "pi4"
pwm = "software"
pwm_frequency_hz = 50
stop_mode = "coast"
left = {{ pwm_pin = {l_en}, in1_pin = {l_in1}, in2_pin = {l_in2} }}
right = {{ pwm_pin = {r_en}, in1_pin = {r_in1}, in2_pin = {r_in2} }}
"#,
        chip = gpiochip.display()
    );
    let path = PathBuf::from("/tmp/follower.toml");
    std::fs::write(&path, text).context("writing the run's config")?;
    let (code, out, err) = follower(&["check-config", "/tmp/follower.toml"])?;
    if code != 0 {
        bail!("check-config refused the run's config: {out}{err}");
    }
    Ok(path)
}

/// The daemon under test, its stderr going to a file.
struct Daemon {
    child: Child,
    started: Instant,
}

const DAEMON_LOG: &str = "/tmp/follower-run.log";

fn start_daemon(config: &Path) -> Result<Daemon> {
    let log = std::fs::File::create(DAEMON_LOG).context("creating the daemon's log")?;
    let child = Command::new(FOLLOWER)
        .args(["run", "--config"])
        .arg(config)
        .args(["--source", "v4l:/dev/video0"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .context("starting follower run")?;
    Ok(Daemon {
        child,
        started: Instant::now(),
    })
}

fn daemon_log() -> String {
    let mut s = String::new();
    if let Ok(mut f) = std::fs::File::open(DAEMON_LOG) {
        let _ = f.read_to_string(&mut s);
    }
    s
}

/// The lines are driven in the search turn: one side forward, the other reverse, PWM on
/// both enable lines, the lines held by `follower`.
fn run_drives_lines(lines: &SimLines, chip: &Path) -> Result<Value> {
    let t0 = Instant::now();
    let first_drive = lines.wait(Duration::from_secs(30), |s| !lines::is_stop(s))?;
    let driven_after_s = first_drive.map(|d| d.as_secs_f64());
    // Let the turn settle, then measure.
    std::thread::sleep(Duration::from_millis(300));
    let samples = lines.sample_for(Duration::from_secs(3))?;
    let left = side_direction(&samples, 0);
    let right = side_direction(&samples, 1);
    let duty_left = duty(&samples, 0);
    let duty_right = duty(&samples, 3);
    let users = lines::line_users(chip)?;
    let held = users.iter().all(|(used, _)| *used);
    let consumers: Vec<&str> = users.iter().map(|(_, c)| c.as_str()).collect();
    // The search turn with search_rad_s 3, wheel base 0.15 m, 0.5 m/s at full duty: 0.45.
    let in_range = |d: f64| (0.2..0.7).contains(&d);
    let ok = first_drive.is_some()
        && matches!(
            (left, right),
            (Some(Dir::Forward), Some(Dir::Reverse)) | (Some(Dir::Reverse), Some(Dir::Forward))
        )
        && in_range(duty_left)
        && in_range(duty_right)
        && held;
    Ok(
        json!({"ok": ok, "driven_after_s": driven_after_s, "waited_s": t0.elapsed().as_secs_f64(),
              "samples": samples.len(), "left": format!("{left:?}"), "right": format!("{right:?}"),
              "duty_left": round3(duty_left), "duty_right": round3(duty_right),
              "expected_duty": 0.45, "lines_held": held, "consumers": consumers}),
    )
}

/// vivid unbound mid-run: the lines reach their stop levels within the lost-target timeout
/// (plus a generous second), stay there while the camera is gone, and are driven again once
/// it is back (the daemon retried until then).
fn camera_loss(lines: &SimLines) -> Result<Value> {
    let driver = Path::new("/sys/bus/platform/drivers/vivid");
    if lines::is_stop(&lines.read()?) {
        bail!("the lines were not driven before the camera was removed");
    }
    let t0 = Instant::now();
    sys::write(&driver.join("unbind"), VIVID_DEVICE)?;
    let stop = lines.wait(Duration::from_secs(10), lines::is_stop)?;
    let stop_ms = stop.map(|d| d.as_secs_f64() * 1e3);
    // Gone for 2 s: nothing may move meanwhile.
    let gone = lines.sample_for(Duration::from_millis(2000))?;
    let moved_while_gone = gone.iter().filter(|s| !lines::is_stop(&s.values)).count();
    let node_gone = !Path::new(VIDEO).exists();
    let t1 = Instant::now();
    sys::write(&driver.join("bind"), VIVID_DEVICE)?;
    let again = lines.wait(Duration::from_secs(30), |s| !lines::is_stop(s))?;
    let log = daemon_log();
    let reconnected = log.contains("camera reconnected");
    let lost_logged = log.contains("camera lost");
    let bound_ms = t0.elapsed().as_secs_f64() * 1e3;
    let limit_ms = (LOST_TIMEOUT_S + 1.0) * 1e3;
    let ok = stop_ms.is_some_and(|ms| ms <= limit_ms)
        && moved_while_gone == 0
        && again.is_some()
        && reconnected;
    Ok(
        json!({"ok": ok, "stop_ms": stop_ms.map(round3), "limit_ms": limit_ms,
              "lost_timeout_ms": LOST_TIMEOUT_S * 1e3, "node_gone": node_gone,
              "samples_while_gone": gone.len(), "moving_samples_while_gone": moved_while_gone,
              "driven_again_after_bind_ms": again.map(|d| round3(d.as_secs_f64() * 1e3)),
              "bind_at_ms": round3((t1 - t0).as_secs_f64() * 1e3), "total_ms": round3(bound_ms),
              "log_camera_lost": lost_logged, "log_camera_reconnected": reconnected}),
    )
}

/// SIGTERM: every line at its stop level within 1 s, reached while `follower` still holds
/// the lines (the driver wrote the stop; the release did not do it), exit status 0.
fn sigterm(lines: &SimLines, chip: &Path, daemon: &mut Daemon) -> Result<Value> {
    if lines::is_stop(&lines.read()?) {
        bail!("the lines were not driven before SIGTERM");
    }
    let pid = daemon.child.id();
    let t0 = Instant::now();
    sys::kill_term(pid)?;
    let mut stop_ms = None;
    let mut held_at_stop = false;
    let mut status = None;
    while t0.elapsed() < Duration::from_secs(10) {
        let s = lines.read()?;
        if stop_ms.is_none() && lines::is_stop(&s) {
            stop_ms = Some(t0.elapsed().as_secs_f64() * 1e3);
            held_at_stop = lines::held(chip)?;
        }
        if let Some(st) = daemon.child.try_wait().context("waiting for follower")? {
            status = Some(st);
            if stop_ms.is_some() {
                break;
            }
        }
        std::thread::sleep(Duration::from_micros(500));
    }
    let exit_ms = t0.elapsed().as_secs_f64() * 1e3;
    let after = lines.read()?;
    let log = daemon_log();
    let summary = last_json_line(&log);
    let exit = status.and_then(|s| s.code());
    let ok = stop_ms.is_some_and(|ms| ms <= 1000.0)
        && held_at_stop
        && exit == Some(0)
        && lines::is_stop(&after)
        && summary["ended_by"] == json!("signal");
    Ok(
        json!({"ok": ok, "stop_ms": stop_ms.map(round3), "limit_ms": 1000.0,
              "stopped_while_held": held_at_stop, "exit": exit, "exit_ms": round3(exit_ms),
              "after_exit": LINE_NAMES.iter().zip(after).map(|(n, v)| json!([n, v])).collect::<Vec<_>>(),
              "daemon_ran_s": round3(daemon.started.elapsed().as_secs_f64()),
              "summary": summary,
              "log_tail": if ok { Vec::new() } else { log.lines().rev().take(6).collect::<Vec<_>>() }}),
    )
}

fn round3(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn last_json_line_skips_log_lines() {
        let text = "2024 INFO camera lost\n{\"frames\": 3}\nnot json\n";
        assert_eq!(last_json_line(text)["frames"], json!(3));
        assert_eq!(last_json_line("nothing"), Value::Null);
    }

    #[test]
    fn a_failed_scenario_fails_the_verdict() {
        let mut r = Results { all_ok: true };
        r.report("a", Ok(json!({"ok": true})));
        assert!(r.all_ok);
        r.report("b", Ok(json!({"ok": false})));
        assert!(!r.all_ok);
        let mut r = Results { all_ok: true };
        r.report("c", Err(anyhow::anyhow!("boom")));
        assert!(!r.all_ok);
        let mut r = Results { all_ok: true };
        r.report("d", Ok(json!({"no_ok_field": 1})));
        assert!(!r.all_ok);
    }
}
