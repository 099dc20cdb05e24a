//! Measures the safety guard's latencies through the recording mock and prints one JSON
//! object: command-to-write latency (send -> the mock's timestamp of the write) and how long
//! after the dead-man timeout the stop was written. Nothing is asserted; run it with
//! `cargo run --release -p follower-motor --example guard_latency`.

use std::time::{Duration, Instant};

use follower_core::stats::summarize;
use follower_motor::mock::MockDriver;
use follower_motor::{DifferentialCommand, GuardConfig, MotorGuard};

fn wait_len(log: &follower_motor::mock::MockLog, n: usize) -> Result<(), String> {
    let until = Instant::now() + Duration::from_secs(10);
    while log.len() < n {
        if Instant::now() > until {
            return Err(format!("no write after 10 s (have {} of {n})", log.len()));
        }
        std::thread::yield_now();
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mock = MockDriver::new();
    let log = mock.log();
    let guard = MotorGuard::spawn(mock, GuardConfig::default())?;
    wait_len(&log, 1)?;

    let mut latency_us = Vec::new();
    for i in 0..500 {
        let duty = if i % 2 == 0 { 0.5 } else { 0.6 };
        let sent = log.now_ms();
        guard.send(DifferentialCommand::new(duty, duty)?)?;
        wait_len(&log, i + 2)?;
        let written = log.last().map_or(sent, |r| r.t_ms);
        latency_us.push((written - sent) * 1000.0);
    }

    let timeout = GuardConfig::default().timeout;
    let mut late_ms = Vec::new();
    for _ in 0..10 {
        let n = log.len();
        let sent = log.now_ms();
        guard.send(DifferentialCommand::new(0.3, 0.3)?)?;
        // The caller now "hangs": it sends nothing until the stop is in the log (the write
        // of the command itself, then the stop).
        wait_len(&log, n + 2)?;
        let stop = log.last().map_or(sent, |r| r.t_ms);
        if !log.last().is_some_and(|r| r.is_stop()) {
            return Err("the dead-man write was not a stop".into());
        }
        late_ms.push(stop - sent - timeout.as_secs_f64() * 1000.0);
    }
    drop(guard);
    let latency = summarize(&mut latency_us).ok_or("no command was written")?;
    let late = summarize(&mut late_ms).ok_or("no dead-man trial stopped the motors")?;
    println!(
        "{{\"commands\": {}, \"write_latency_median_us\": {:.1}, \"write_latency_p99_us\": {:.1}, \
         \"deadman_trials\": {}, \"deadman_after_timeout_median_ms\": {:.2}, \"deadman_after_timeout_max_ms\": {:.2}}}",
        latency_us.len(),
        latency.median,
        latency.p99,
        late_ms.len(),
        late.median,
        late.max,
    );
    Ok(())
}
