//! `follower run --dry-run --web`: the live view wired from the command line and `[web]`
//! (docs/live-view.md): the address logged, the token asked for, STOP holding the mock
//! motors, and an address that cannot be listened on refused before the run.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::{follower, stderr};

/// One HTTP/1.1 request: the status and the body.
fn request(addr: SocketAddr, method: &str, path: &str, header: Option<&str>) -> (u16, String) {
    let mut s = TcpStream::connect(addr).expect("connect");
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let extra = header.map_or(String::new(), |h| format!("{h}\r\n"));
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: t\r\nConnection: close\r\n{extra}Content-Length: 0\r\n\r\n"
    )
    .unwrap();
    let mut reply = String::new();
    s.read_to_string(&mut reply).unwrap();
    let status = reply[9..12].parse().unwrap();
    let body = reply
        .split_once("\r\n\r\n")
        .map_or("", |(_, b)| b)
        .to_owned();
    (status, body)
}

fn duties(path: &std::path::Path) -> Vec<(f64, f64)> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).expect("a JSON line");
            (v["left"].as_f64().unwrap(), v["right"].as_f64().unwrap())
        })
        .collect()
}

#[test]
fn run_dry_run_web_logs_its_address_asks_for_the_token_and_stop_holds() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("follower.toml");
    std::fs::write(&config, "[web]\ntoken = \"integration-token\"\n").unwrap();
    let log = dir.path().join("motors.jsonl");
    let mut child = follower()
        .args([
            "run",
            "--dry-run",
            "--loop",
            "--web",
            "127.0.0.1:0",
            "--config",
        ])
        .arg(&config)
        .arg("--motor-log")
        .arg(&log)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn follower run");
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let addr: SocketAddr = loop {
        let line = lines.next().expect("a log line").unwrap();
        if let Some(rest) = line.split("live view on http://").nth(1) {
            break rest.split('/').next().unwrap().parse().unwrap();
        }
    };
    // Keep reading stderr so the daemon never blocks on it.
    let drain = std::thread::spawn(move || lines.count());
    assert_eq!(request(addr, "GET", "/api/state", None).0, 401);
    let (status, body) = request(
        addr,
        "GET",
        "/api/state",
        Some("Authorization: Bearer integration-token"),
    );
    assert_eq!(status, 200);
    let v: serde_json::Value = serde_json::from_str(&body).unwrap();
    for key in ["found", "distance_m", "bearing_deg", "left", "right"] {
        assert!(v.get(key).is_some(), "{key}: {body}");
    }
    // Driving (the recording starts 1.6 m away), then STOP: only stops from then on. Waits
    // are polls with deadlines, not fixed sleeps, so a loaded machine only makes them longer.
    let start = Instant::now();
    while !duties(&log).iter().any(|&(l, _)| l > 0.1) {
        assert!(start.elapsed() < Duration::from_secs(30), "never moved");
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(request(addr, "POST", "/api/stop", None).0, 200);
    let asked = Instant::now();
    while duties(&log).last() != Some(&(0.0, 0.0)) {
        assert!(asked.elapsed() < Duration::from_secs(10), "never stopped");
        std::thread::sleep(Duration::from_millis(10));
    }
    let n = duties(&log).len();
    std::thread::sleep(Duration::from_millis(700));
    let held = duties(&log);
    assert_eq!(held[n - 1], (0.0, 0.0), "{held:?}");
    assert!(held[n..].iter().all(|&d| d == (0.0, 0.0)), "{held:?}");
    let status = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    assert!(child.wait().unwrap().success());
    drain.join().unwrap();
}

#[test]
fn an_address_that_cannot_be_listened_on_is_refused() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let out = follower()
        .args(["run", "--dry-run", "--web", &addr])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("cannot listen on"),
        "{}",
        stderr(&out)
    );
    assert!(out.stdout.is_empty(), "no motor line before the refusal");
}
