//! The recording backend: [`MockDriver`] records every applied command with a timestamp, in
//! memory (read back through [`MockLog`]) and optionally as the JSON lines of the motor log
//! (`{"t_ms": 12.5, "left": 0.31, "right": 0.42}`, one per applied command, written and
//! flushed as it is applied so a killed process still leaves a log). Used by `follower run
//! --dry-run` and by tests; [`read_motor_log`] parses a log back.
//!
//! Timestamps come from a [`Clock`]: [`MonotonicClock`] (milliseconds since the mock was made)
//! or [`ManualClock`] (set by the test, for deterministic logs).

use std::fs::File;
use std::io::{BufRead, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use crate::{DifferentialCommand, MotorDriver, MotorError};

/// A time source for the mock's timestamps.
pub trait Clock: Send + Sync {
    /// Time since the clock's origin.
    fn now(&self) -> Duration;
}

/// Wall time since the clock was made (monotonic).
#[derive(Clone, Copy, Debug)]
pub struct MonotonicClock(Instant);

impl MonotonicClock {
    /// A clock whose origin is now.
    pub fn new() -> Self {
        Self(Instant::now())
    }
}

impl Default for MonotonicClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for MonotonicClock {
    fn now(&self) -> Duration {
        self.0.elapsed()
    }
}

/// A clock that only moves when told to; clones share the same time.
#[derive(Clone, Debug, Default)]
pub struct ManualClock(Arc<AtomicU64>);

impl ManualClock {
    /// A clock at zero.
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets the time.
    pub fn set(&self, t: Duration) {
        self.0.store(
            u64::try_from(t.as_nanos()).unwrap_or(u64::MAX),
            Ordering::SeqCst,
        );
    }

    /// Moves the time forward by `dt`.
    pub fn advance(&self, dt: Duration) {
        let dt = u64::try_from(dt.as_nanos()).unwrap_or(u64::MAX);
        self.0
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |t| {
                Some(t.saturating_add(dt))
            })
            .ok();
    }
}

impl Clock for ManualClock {
    fn now(&self) -> Duration {
        Duration::from_nanos(self.0.load(Ordering::SeqCst))
    }
}

/// One line of the motor log.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorRecord {
    /// Milliseconds since the log's origin (microsecond resolution).
    pub t_ms: f64,
    /// Left duty, -1..=1.
    pub left: f64,
    /// Right duty, -1..=1.
    pub right: f64,
}

impl MotorRecord {
    /// True when both duties are zero.
    pub fn is_stop(&self) -> bool {
        self.left == 0.0 && self.right == 0.0
    }

    /// The record's time as a duration.
    pub fn time(&self) -> Duration {
        Duration::from_secs_f64(self.t_ms.max(0.0) / 1000.0)
    }
}

/// A shared, read-only view of what a [`MockDriver`] applied. Clones see the same records.
#[derive(Clone)]
pub struct MockLog {
    records: Arc<Mutex<Vec<MotorRecord>>>,
    clock: Arc<dyn Clock>,
}

impl std::fmt::Debug for MockLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MockLog")
            .field("records", &self.lock().len())
            .finish_non_exhaustive()
    }
}

impl MockLog {
    fn lock(&self) -> MutexGuard<'_, Vec<MotorRecord>> {
        // A panic while holding this lock cannot leave the Vec inconsistent (push only).
        self.records.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Every record so far, oldest first.
    pub fn records(&self) -> Vec<MotorRecord> {
        self.lock().clone()
    }

    /// The latest record.
    pub fn last(&self) -> Option<MotorRecord> {
        self.lock().last().copied()
    }

    /// How many commands were applied.
    pub fn len(&self) -> usize {
        self.lock().len()
    }

    /// True before the first applied command.
    pub fn is_empty(&self) -> bool {
        self.lock().is_empty()
    }

    /// The mock clock's current time in the log's unit (ms), for comparing with records.
    pub fn now_ms(&self) -> f64 {
        to_ms(self.clock.now())
    }
}

fn to_ms(t: Duration) -> f64 {
    // Microsecond resolution keeps the lines short and exact in decimal.
    (t.as_micros() as f64) / 1000.0
}

/// The recording motor backend.
pub struct MockDriver {
    log: MockLog,
    sink: Option<(Option<PathBuf>, Box<dyn Write + Send>)>,
    fail_after: Option<u64>,
    applied: u64,
    in_memory: bool,
}

impl std::fmt::Debug for MockDriver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MockDriver")
            .field("log", &self.log)
            .field("fail_after", &self.fail_after)
            .field("applied", &self.applied)
            .finish_non_exhaustive()
    }
}

/// The error a [`MockDriver::fail_after`] mock returns: a stand-in for a GPIO failure.
#[derive(Debug, thiserror::Error)]
#[error("injected failure after {0} applied commands")]
pub struct InjectedFailure(pub u64);

impl MockDriver {
    /// A mock timestamped by a [`MonotonicClock`] started now, recording in memory only.
    pub fn new() -> Self {
        Self::with_clock(MonotonicClock::new())
    }

    /// A mock timestamped by `clock`.
    pub fn with_clock(clock: impl Clock + 'static) -> Self {
        Self {
            log: MockLog {
                records: Arc::default(),
                clock: Arc::new(clock),
            },
            sink: None,
            fail_after: None,
            applied: 0,
            in_memory: true,
        }
    }

    /// Also writes each applied command as one JSON line to `out`, flushed per line.
    pub fn write_to(mut self, out: impl Write + Send + 'static) -> Self {
        self.sink = Some((None, Box::new(out)));
        self
    }

    /// Also writes the motor log to the file `path` (created or truncated now).
    pub fn write_to_file(mut self, path: &Path) -> Result<Self, MotorError> {
        let file = File::create(path).map_err(|source| MotorError::LogIo {
            path: Some(path.to_path_buf()),
            source,
        })?;
        self.sink = Some((Some(path.to_path_buf()), Box::new(BufWriter::new(file))));
        Ok(self)
    }

    /// Keeps no record in memory (the [`MockLog`] stays empty), only writing to the sink: for
    /// a run of unbounded length (`follower run --dry-run --loop`), whose log would
    /// otherwise grow by a record per command (about 3 MiB an hour at 40 commands a second).
    pub fn sink_only(mut self) -> Self {
        self.in_memory = false;
        self
    }

    /// Makes every non-stop command after the first `n` applied ones fail (stops still
    /// succeed and are recorded, as a real board that lost one pin can still stop): for
    /// testing how callers handle a driver fault.
    pub fn fail_after(mut self, n: u64) -> Self {
        self.fail_after = Some(n);
        self
    }

    /// A handle that reads the records back (keep it before moving the mock into a guard).
    pub fn log(&self) -> MockLog {
        self.log.clone()
    }
}

impl Default for MockDriver {
    fn default() -> Self {
        Self::new()
    }
}

impl MotorDriver for MockDriver {
    fn apply(&mut self, cmd: DifferentialCommand) -> Result<(), MotorError> {
        if let Some(n) = self.fail_after {
            if self.applied >= n && !cmd.is_stop() {
                return Err(MotorError::Backend {
                    driver: "mock",
                    source: Box::new(InjectedFailure(n)),
                });
            }
        }
        let record = MotorRecord {
            t_ms: to_ms(self.log.clock.now()),
            left: cmd.left(),
            right: cmd.right(),
        };
        if self.in_memory {
            self.log.lock().push(record);
        }
        self.applied += 1;
        if let Some((path, out)) = &mut self.sink {
            let line = serde_json::to_string(&record).map_err(|e| MotorError::LogIo {
                path: path.clone(),
                source: e.into(),
            })?;
            writeln!(out, "{line}")
                .and_then(|()| out.flush())
                .map_err(|source| MotorError::LogIo {
                    path: path.clone(),
                    source,
                })?;
        }
        Ok(())
    }
}

/// Parses a motor log (one JSON record per line; blank lines are skipped).
pub fn read_motor_log(input: impl BufRead) -> Result<Vec<MotorRecord>, MotorError> {
    let mut out = Vec::new();
    for (i, line) in input.lines().enumerate() {
        let line = line.map_err(|source| MotorError::LogIo { path: None, source })?;
        if line.trim().is_empty() {
            continue;
        }
        let record: MotorRecord =
            serde_json::from_str(&line).map_err(|source| MotorError::LogParse {
                line: i + 1,
                source,
            })?;
        out.push(record);
    }
    Ok(out)
}

/// Reads the motor log file at `path`.
pub fn read_motor_log_file(path: &Path) -> Result<Vec<MotorRecord>, MotorError> {
    let file = File::open(path).map_err(|source| MotorError::LogIo {
        path: Some(path.to_path_buf()),
        source,
    })?;
    read_motor_log(std::io::BufReader::new(file))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(l: f64, r: f64) -> DifferentialCommand {
        DifferentialCommand::new(l, r).unwrap()
    }

    #[test]
    fn records_with_the_injected_clock() {
        let clock = ManualClock::new();
        let mut m = MockDriver::with_clock(clock.clone());
        let log = m.log();
        assert!(log.is_empty());
        clock.set(Duration::from_micros(12_500));
        m.apply(cmd(0.31, 0.42)).unwrap();
        clock.advance(Duration::from_millis(20));
        m.stop().unwrap();
        assert_eq!(
            log.records(),
            vec![
                MotorRecord {
                    t_ms: 12.5,
                    left: 0.31,
                    right: 0.42
                },
                MotorRecord {
                    t_ms: 32.5,
                    left: 0.0,
                    right: 0.0
                },
            ]
        );
        assert!(log.last().unwrap().is_stop());
        assert_eq!(log.len(), 2);
        assert_eq!(log.now_ms(), 32.5);
    }

    #[test]
    fn writes_json_lines_as_applied_and_reads_them_back() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("motor.jsonl");
        let clock = ManualClock::new();
        let mut m = MockDriver::with_clock(clock.clone())
            .write_to_file(&path)
            .unwrap();
        clock.set(Duration::from_micros(12_500));
        m.apply(cmd(0.31, 0.42)).unwrap();
        // Flushed per line: readable while the mock is still alive.
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text, "{\"t_ms\":12.5,\"left\":0.31,\"right\":0.42}\n");
        clock.advance(Duration::from_millis(1));
        m.apply(cmd(-1.0, 0.0)).unwrap();
        let back = read_motor_log_file(&path).unwrap();
        assert_eq!(back, m.log().records());
        assert_eq!(back[1].time(), Duration::from_micros(13_500));
    }

    #[test]
    fn reader_reports_the_bad_line() {
        let text = "{\"t_ms\": 1.0, \"left\": 0.1, \"right\": 0.2}\n\n{\"t_ms\": 2}\n";
        match read_motor_log(text.as_bytes()) {
            Err(MotorError::LogParse { line: 3, .. }) => {}
            other => panic!("{other:?}"),
        }
        let extra = "{\"t_ms\": 1.0, \"left\": 0.1, \"right\": 0.2, \"up\": 1}";
        assert!(read_motor_log(extra.as_bytes()).is_err());
        assert_eq!(read_motor_log("".as_bytes()).unwrap(), vec![]);
        assert!(matches!(
            read_motor_log_file(Path::new("/nonexistent/motor.jsonl")),
            Err(MotorError::LogIo { path: Some(_), .. })
        ));
    }

    #[test]
    fn a_sink_only_mock_writes_every_line_and_keeps_nothing_in_memory() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("motor.jsonl");
        let mut m = MockDriver::with_clock(ManualClock::new())
            .sink_only()
            .write_to_file(&path)
            .unwrap();
        for i in 0..100 {
            m.apply(cmd(f64::from(i) / 100.0, 0.0)).unwrap();
        }
        m.stop().unwrap();
        assert_eq!(read_motor_log_file(&path).unwrap().len(), 101);
        assert!(m.log().is_empty());
    }

    #[test]
    fn injected_failure_spares_stops() {
        let mut m = MockDriver::with_clock(ManualClock::new()).fail_after(1);
        m.apply(cmd(0.5, 0.5)).unwrap();
        assert!(matches!(
            m.apply(cmd(0.6, 0.6)),
            Err(MotorError::Backend { driver: "mock", .. })
        ));
        m.stop().unwrap();
        let r = m.log().records();
        assert_eq!(r.len(), 2);
        assert!(r[1].is_stop());
    }

    #[test]
    fn monotonic_clock_moves_forward() {
        let c = MonotonicClock::new();
        let a = c.now();
        std::thread::sleep(Duration::from_millis(2));
        assert!(c.now() > a);
    }
}
