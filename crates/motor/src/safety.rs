//! The safety guard: [`MotorGuard`] owns the driver on a dedicated thread and is the only way
//! the rest of `follower` moves a motor. Whatever the caller does, the motors stop:
//!
//! - **dead-man**: no fresh command within the timeout (default 250 ms) -> stop, enforced by
//!   the guard's thread even when the caller hangs; the next command resumes (ramping up
//!   from zero);
//! - **drop**: dropping the guard writes a final stop and joins the thread;
//! - **panic**: a process-wide panic hook (chained to the previous hook, installed on the
//!   first guard) halts every live guard and waits (up to 500 ms) for the stops to be
//!   written, so even `panic = "abort"` builds stop first. Any panic in the process counts:
//!   after one, the program's state is suspect;
//! - **signal**: [`EmergencyStop`] (`Clone + Send + Sync`), wired by the daemon to SIGINT /
//!   SIGTERM. [`EmergencyStop::trigger_signal_safe`] is only an atomic store, so it may be
//!   called from inside a signal handler; the thread notices within 10 ms;
//! - **driver fault**: an error from the driver (a GPIO error: the board has already stopped
//!   what it could) is followed by one more stop attempt, halts the guard, and is returned
//!   by the next [`MotorGuard::send`].
//!
//! Halts (emergency stop, panic, fault) latch: every later `send` returns
//! [`MotorError::Halted`]. A dead-man stop does not latch, nor does a hold
//! ([`MotorGuard::hold`]: an operator's stop, immediate like the dead-man's, that ignores
//! commands until it is released).
//!
//! Safety stops are immediate (they bypass the ramp); every commanded value goes through the
//! [`crate::shaping::Shaper`] (ramp, reversal through zero, deadband, maximum duty, duplicate skipping) on
//! the thread, which steps every `tick` while a ramp is in progress. The motor is stopped
//! when the guard starts, so a log always begins and ends with a stop.
//!
//! The decisions (dead-man, ramp steps, halt) are [`GuardCore`]'s, a synchronous state
//! machine driven by a time argument; this thread gives it its real monotonic time and does
//! the waiting, so the dead-man holds even when the caller hangs, while tests and the
//! daemon's simulated-time driver run the same core in fake time.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, Once, OnceLock, Weak};
use std::thread::{JoinHandle, ThreadId};
use std::time::{Duration, Instant};

use crate::guard_core::{GuardAction, GuardCore};
use crate::shaping::ShapingConfig;
use crate::{DifferentialCommand, MotorDriver, MotorError};

/// The longest the guard thread sleeps without looking at the emergency-stop flag.
pub const POLL: Duration = Duration::from_millis(10);

/// How long the panic hook waits for the guards' stops.
pub const PANIC_STOP_WAIT: Duration = Duration::from_millis(500);

/// Why a guard halted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HaltReason {
    /// [`EmergencyStop`] was triggered (a signal, or the daemon deciding so).
    EmergencyStop,
    /// A thread of the process panicked.
    Panic,
    /// The driver returned an error or panicked.
    DriverFault,
}

impl HaltReason {
    fn code(self) -> u8 {
        match self {
            HaltReason::EmergencyStop => 1,
            HaltReason::Panic => 2,
            HaltReason::DriverFault => 3,
        }
    }

    fn from_code(code: u8) -> Option<Self> {
        match code {
            1 => Some(HaltReason::EmergencyStop),
            2 => Some(HaltReason::Panic),
            3 => Some(HaltReason::DriverFault),
            _ => None,
        }
    }
}

impl std::fmt::Display for HaltReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            HaltReason::EmergencyStop => "emergency stop",
            HaltReason::Panic => "a thread panicked",
            HaltReason::DriverFault => "the motor driver failed",
        })
    }
}

/// Settings of a [`MotorGuard`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuardConfig {
    /// Dead-man timeout: stop when no command arrived for this long.
    pub timeout: Duration,
    /// Ramp step period while the output has not reached the target.
    pub tick: Duration,
    /// Ramp, reversal, deadband and maximum duty.
    pub shaping: ShapingConfig,
}

impl Default for GuardConfig {
    /// 250 ms timeout, 10 ms tick, default shaping.
    fn default() -> Self {
        Self {
            timeout: Duration::from_millis(250),
            tick: Duration::from_millis(10),
            shaping: ShapingConfig::default(),
        }
    }
}

/// A snapshot of what the guard has done.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuardStatus {
    /// The last duty written successfully.
    pub applied: DifferentialCommand,
    /// How many writes reached the driver successfully.
    pub writes: u64,
    /// True while stopped by the dead-man (or before the first command).
    pub stale: bool,
    /// Set once the guard has halted.
    pub halted: Option<HaltReason>,
}

enum Msg {
    Command(DifferentialCommand),
    Hold(bool),
    Wake,
    Shutdown,
}

struct Shared {
    halt: AtomicU8,
    /// True once the stop that follows a halt has been written (or the thread has ended).
    halt_stopped: Mutex<bool>,
    halt_cv: Condvar,
    fault: Mutex<Option<MotorError>>,
    status: Mutex<GuardStatus>,
    thread: OnceLock<ThreadId>,
    wake: Mutex<Option<Sender<Msg>>>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // Every critical section here is a plain store; a poisoned lock holds valid data.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Shared {
    fn halted(&self) -> Option<HaltReason> {
        HaltReason::from_code(self.halt.load(Ordering::SeqCst))
    }

    /// Sets the halt reason if none is set yet; true when this call set it.
    fn set_halt(&self, reason: HaltReason) -> bool {
        self.halt
            .compare_exchange(0, reason.code(), Ordering::SeqCst, Ordering::SeqCst)
            .is_ok()
    }

    fn wake(&self) {
        if let Some(tx) = lock(&self.wake).as_ref() {
            let _ = tx.send(Msg::Wake);
        }
    }

    fn mark_halt_stopped(&self) {
        *lock(&self.halt_stopped) = true;
        self.halt_cv.notify_all();
    }

    fn wait_halt_stopped(&self, until: Instant) {
        let mut done = lock(&self.halt_stopped);
        while !*done {
            let left = until.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return;
            }
            done = match self.halt_cv.wait_timeout(done, left) {
                Ok((g, _)) => g,
                Err(e) => e.into_inner().0,
            };
        }
    }
}

static LIVE: Mutex<Vec<Weak<Shared>>> = Mutex::new(Vec::new());
static HOOK: Once = Once::new();

/// Installs the process-wide panic hook that halts every live guard (done automatically by
/// [`MotorGuard::spawn`]; call it again after installing your own hook with `set_hook`
/// without chaining — it runs only once per process, so prefer chaining).
pub fn install_panic_hook() {
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            halt_all(HaltReason::Panic);
            previous(info);
        }));
    });
}

/// Halts every live guard in the process and waits (up to [`PANIC_STOP_WAIT`]) until each
/// has written its stop. The guard whose own thread calls this is not waited for.
pub fn halt_all(reason: HaltReason) {
    let live: Vec<Arc<Shared>> = lock(&LIVE).iter().filter_map(Weak::upgrade).collect();
    for shared in &live {
        shared.set_halt(reason);
        shared.wake();
    }
    let until = Instant::now() + PANIC_STOP_WAIT;
    let me = std::thread::current().id();
    for shared in &live {
        if shared.thread.get() != Some(&me) {
            shared.wait_halt_stopped(until);
        }
    }
}

/// A handle that stops a guard's motors from anywhere, including a signal handler.
#[derive(Clone)]
pub struct EmergencyStop {
    shared: Arc<Shared>,
}

impl std::fmt::Debug for EmergencyStop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EmergencyStop")
            .field("halted", &self.shared.halted())
            .finish()
    }
}

impl EmergencyStop {
    /// Halts the guard and wakes its thread, which stops the motors at once.
    pub fn trigger(&self) {
        self.shared.set_halt(HaltReason::EmergencyStop);
        self.shared.wake();
    }

    /// Halts the guard with a single atomic store: async-signal-safe (no lock, no
    /// allocation). The thread notices within [`POLL`].
    pub fn trigger_signal_safe(&self) {
        self.shared.set_halt(HaltReason::EmergencyStop);
    }

    /// True once the guard has halted for any reason.
    pub fn is_halted(&self) -> bool {
        self.shared.halted().is_some()
    }
}

/// The guarded motor handle. See the module docs for what it guarantees.
pub struct MotorGuard {
    tx: Sender<Msg>,
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for MotorGuard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MotorGuard")
            .field("status", &self.status())
            .finish_non_exhaustive()
    }
}

impl MotorGuard {
    /// Moves `driver` onto a new thread named `motor-guard`, stops the motors, and returns the
    /// handle. Installs the panic hook on first use.
    pub fn spawn<D>(driver: D, config: GuardConfig) -> Result<MotorGuard, MotorError>
    where
        D: MotorDriver + Send + 'static,
    {
        install_panic_hook();
        let (tx, rx) = mpsc::channel();
        let shared = Arc::new(Shared {
            halt: AtomicU8::new(0),
            halt_stopped: Mutex::new(false),
            halt_cv: Condvar::new(),
            fault: Mutex::new(None),
            status: Mutex::new(GuardStatus {
                applied: DifferentialCommand::STOP,
                writes: 0,
                stale: true,
                halted: None,
            }),
            thread: OnceLock::new(),
            wake: Mutex::new(Some(tx.clone())),
        });
        let worker = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("motor-guard".into())
            .spawn(move || {
                let _ = worker.thread.set(std::thread::current().id());
                run(driver, &rx, &worker, config);
                worker.mark_halt_stopped();
                // Break the Shared -> Sender cycle so nothing lingers.
                *lock(&worker.wake) = None;
            })
            .map_err(MotorError::Spawn)?;
        {
            let mut live = lock(&LIVE);
            live.retain(|w| w.strong_count() > 0);
            live.push(Arc::downgrade(&shared));
        }
        Ok(MotorGuard {
            tx,
            shared,
            thread: Some(thread),
        })
    }

    /// Sends a fresh command (it also feeds the dead-man). Returns the driver's error the
    /// first time after a fault, then [`MotorError::Halted`] for every later call.
    pub fn send(&self, cmd: DifferentialCommand) -> Result<(), MotorError> {
        if let Some(reason) = self.shared.halted() {
            if let Some(fault) = lock(&self.shared.fault).take() {
                return Err(fault);
            }
            return Err(MotorError::Halted { reason });
        }
        self.tx
            .send(Msg::Command(cmd))
            .map_err(|_| MotorError::GuardGone)
    }

    /// Holds the motors stopped (`true`: an immediate stop, bypassing the ramp, as the
    /// dead-man's; later commands are ignored) or ends the hold (`false`: the next command
    /// ramps up from zero). Unlike a halt, a hold does not latch: it is the live view's STOP
    /// and RESUME. The guard's thread acts on it at once.
    pub fn hold(&self, on: bool) -> Result<(), MotorError> {
        if let Some(reason) = self.shared.halted() {
            return Err(MotorError::Halted { reason });
        }
        self.tx
            .send(Msg::Hold(on))
            .map_err(|_| MotorError::GuardGone)
    }

    /// A handle that halts this guard from anywhere.
    pub fn emergency_stop(&self) -> EmergencyStop {
        EmergencyStop {
            shared: Arc::clone(&self.shared),
        }
    }

    /// What the guard has done so far.
    pub fn status(&self) -> GuardStatus {
        let mut s = *lock(&self.shared.status);
        s.halted = self.shared.halted();
        s
    }

    /// Stops the motors, ends the thread, and returns the driver's fault if there was one
    /// that no `send` has reported yet. Dropping the guard does the same, silently.
    pub fn shutdown(mut self) -> Result<(), MotorError> {
        self.finish()
    }

    fn finish(&mut self) -> Result<(), MotorError> {
        let _ = self.tx.send(Msg::Shutdown);
        let joined = self.thread.take().map(JoinHandle::join);
        if let Some(fault) = lock(&self.shared.fault).take() {
            return Err(fault);
        }
        match joined {
            Some(Err(_)) => Err(MotorError::GuardGone),
            _ => Ok(()),
        }
    }
}

impl Drop for MotorGuard {
    fn drop(&mut self) {
        if self.thread.is_some() {
            let _ = self.finish();
        }
    }
}

/// The guard thread's state besides the shaper.
struct Worker<'a, D> {
    driver: D,
    shared: &'a Shared,
    /// True when the last successful write was a stop.
    stopped: bool,
}

impl<D: MotorDriver> Worker<'_, D> {
    /// Writes `cmd`; on an error or a panic in the driver, tries one stop, records the fault
    /// and halts. Returns false on failure.
    fn write(&mut self, cmd: DifferentialCommand) -> bool {
        let result = catch_unwind(AssertUnwindSafe(|| self.driver.apply(cmd)));
        match result {
            Ok(Ok(())) => {
                self.stopped = cmd.is_stop();
                let mut st = lock(&self.shared.status);
                st.applied = cmd;
                st.writes += 1;
                true
            }
            Ok(Err(e)) => {
                self.fail(Some(e));
                false
            }
            Err(_panic) => {
                self.fail(None);
                false
            }
        }
    }

    fn fail(&mut self, error: Option<MotorError>) {
        self.stopped = false;
        if let Ok(Ok(())) = catch_unwind(AssertUnwindSafe(|| self.driver.stop())) {
            self.stopped = true;
            let mut st = lock(&self.shared.status);
            st.applied = DifferentialCommand::STOP;
            st.writes += 1;
        }
        if let Some(e) = error {
            let mut fault = lock(&self.shared.fault);
            if fault.is_none() {
                *fault = Some(e);
            }
        }
        self.shared.set_halt(HaltReason::DriverFault);
    }
}

/// The guard thread: waits for commands (at most until the core's next update, and never
/// longer than [`POLL`], to notice a halt), feeds them to the [`GuardCore`] with the time
/// since the thread started, and writes what it decides.
fn run<D: MotorDriver>(driver: D, rx: &Receiver<Msg>, shared: &Shared, config: GuardConfig) {
    let origin = Instant::now();
    let mut w = Worker {
        driver,
        shared,
        stopped: false,
    };
    let mut core = GuardCore::new(config, Duration::ZERO);
    w.write(DifferentialCommand::STOP);
    loop {
        let now = origin.elapsed();
        let mut wait = POLL;
        if shared.halted().is_none() {
            if let Some(at) = core.next_update(now) {
                wait = wait.min(at.saturating_sub(now));
            }
        }
        let mut msg = rx.recv_timeout(wait);
        // Latest wins: drain the commands already queued behind this one. A hold or a
        // release is acted on in its place in the queue: commands before a hold are
        // superseded by it, commands after a release are taken.
        let mut fresh = None;
        loop {
            match msg {
                Ok(Msg::Command(c)) => fresh = Some(c),
                Ok(Msg::Hold(on)) => {
                    fresh = None;
                    let now = origin.elapsed();
                    if on {
                        if core.hold(now) == GuardAction::Stop && !w.stopped {
                            w.write(DifferentialCommand::STOP);
                        }
                    } else {
                        core.release();
                    }
                }
                _ => break,
            }
            msg = match rx.try_recv() {
                Ok(next) => Ok(next),
                Err(_) => Ok(Msg::Wake),
            };
        }
        if let Some(c) = fresh {
            core.command(c, origin.elapsed());
        }
        match msg {
            Ok(Msg::Shutdown) | Err(RecvTimeoutError::Disconnected) => break,
            _ => {}
        }
        let now = origin.elapsed();

        if shared.halted().is_some() {
            if core.halt(now) == GuardAction::Stop {
                if !w.stopped {
                    w.write(DifferentialCommand::STOP);
                }
                shared.mark_halt_stopped();
            }
            continue;
        }
        match core.update(now) {
            GuardAction::Stop => {
                if !w.stopped {
                    w.write(DifferentialCommand::STOP);
                }
            }
            GuardAction::Write(cmd) => {
                w.write(cmd);
            }
            GuardAction::Idle => {}
        }
        lock(&shared.status).stale = core.is_stale();
    }
    if !w.stopped {
        w.write(DifferentialCommand::STOP);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mock::{MockDriver, MockLog, MotorRecord};
    use crate::shaping::{DutyRange, Mixer, SlewLimiter};
    use std::sync::Barrier;

    /// Guards share the process-wide panic hook; the panic tests would halt the guards of
    /// tests running beside them, so every guard test holds this lock.
    static SERIAL: Mutex<()> = Mutex::new(());

    fn serial() -> MutexGuard<'static, ()> {
        SERIAL.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn cmd(l: f64, r: f64) -> DifferentialCommand {
        DifferentialCommand::new(l, r).unwrap()
    }

    /// Waits (up to 10 s: a loaded CI machine) until `pred` holds for the log.
    fn wait_for(log: &MockLog, pred: impl Fn(&[MotorRecord]) -> bool) -> Vec<MotorRecord> {
        let until = Instant::now() + Duration::from_secs(10);
        loop {
            let r = log.records();
            if pred(&r) {
                return r;
            }
            assert!(Instant::now() < until, "timed out; log: {r:?}");
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    fn quick() -> GuardConfig {
        GuardConfig {
            timeout: Duration::from_secs(5),
            ..GuardConfig::default()
        }
    }

    fn duties(r: &[MotorRecord]) -> Vec<(f64, f64)> {
        r.iter().map(|x| (x.left, x.right)).collect()
    }

    #[test]
    fn starts_stopped_applies_and_skips_duplicates_and_stops_on_drop() {
        let _s = serial();
        let mock = MockDriver::new();
        let log = mock.log();
        let guard = MotorGuard::spawn(mock, quick()).unwrap();
        wait_for(&log, |r| !r.is_empty());
        for _ in 0..5 {
            guard.send(cmd(0.5, -0.25)).unwrap();
        }
        wait_for(&log, |r| r.len() >= 2);
        // Let any duplicate through if the guard were to write one.
        std::thread::sleep(Duration::from_millis(50));
        assert_eq!(guard.status().applied, cmd(0.5, -0.25));
        drop(guard);
        assert_eq!(
            duties(&log.records()),
            [(0.0, 0.0), (0.5, -0.25), (0.0, 0.0)]
        );
    }

    #[test]
    fn dead_man_stops_after_the_timeout_while_the_caller_is_blocked() {
        let _s = serial();
        let mock = MockDriver::new();
        let log = mock.log();
        let timeout = Duration::from_millis(250);
        let guard = Arc::new(
            MotorGuard::spawn(
                mock,
                GuardConfig {
                    timeout,
                    ..GuardConfig::default()
                },
            )
            .unwrap(),
        );
        let barrier = Arc::new(Barrier::new(2));
        let sent_at = Arc::new(Mutex::new(0.0));
        let caller = {
            let (guard, barrier, sent_at, log) =
                (guard.clone(), barrier.clone(), sent_at.clone(), log.clone());
            std::thread::spawn(move || {
                *sent_at.lock().unwrap() = log.now_ms();
                guard.send(cmd(0.4, 0.4)).unwrap();
                barrier.wait(); // blocked until the test has seen the stop
            })
        };
        let r = wait_for(&log, |r| {
            r.iter()
                .position(|x| !x.is_stop())
                .is_some_and(|i| r[i + 1..].iter().any(MotorRecord::is_stop))
        });
        let moving = r.iter().position(|x| !x.is_stop()).unwrap();
        let stop = r[moving + 1..].iter().find(|x| x.is_stop()).unwrap();
        let sent = *sent_at.lock().unwrap();
        let after = stop.t_ms - sent;
        assert!(after >= 250.0, "stopped {after} ms after the command");
        assert!(
            after < 250.0 + 5000.0,
            "stopped {after} ms after the command"
        );
        assert!(guard.status().stale);
        barrier.wait();
        caller.join().unwrap();
        // A fresh command resumes: the dead-man does not latch.
        guard.send(cmd(0.2, 0.2)).unwrap();
        wait_for(&log, |r| r.last().is_some_and(|x| x.left == 0.2));
    }

    #[test]
    fn a_hold_stops_at_once_through_a_ramp_holds_and_a_release_lets_commands_through() {
        let _s = serial();
        let mock = MockDriver::new();
        let log = mock.log();
        // A slow ramp (0.5 duty/s): ramping down from 0.3 would take 600 ms.
        let config = GuardConfig {
            shaping: crate::shaping::ShapingConfig {
                slew: crate::shaping::SlewLimiter::new(0.5),
                ..crate::shaping::ShapingConfig::default()
            },
            ..quick()
        };
        let guard = MotorGuard::spawn(mock, config).unwrap();
        let moving = |r: &[MotorRecord]| r.last().is_some_and(|x| x.left >= 0.3);
        let start = std::time::Instant::now();
        while !moving(&log.records()) && start.elapsed() < Duration::from_secs(5) {
            guard.send(cmd(0.3, 0.3)).unwrap();
            std::thread::sleep(Duration::from_millis(10));
        }
        assert!(moving(&log.records()));
        let held_at = log.now_ms();
        guard.hold(true).unwrap();
        let r = wait_for(&log, |r| r.last().is_some_and(MotorRecord::is_stop));
        let stop = r.last().unwrap();
        assert!(
            stop.t_ms - held_at < 100.0,
            "stopped {} ms after the hold",
            stop.t_ms - held_at
        );
        // Commands are ignored while held.
        let writes = guard.status().writes;
        for _ in 0..10 {
            guard.send(cmd(0.3, 0.3)).unwrap();
            std::thread::sleep(Duration::from_millis(5));
        }
        assert_eq!(guard.status().writes, writes);
        assert!(guard.status().applied.is_stop());
        // Released: commands drive again.
        guard.hold(false).unwrap();
        let start = std::time::Instant::now();
        while guard.status().applied.is_stop() && start.elapsed() < Duration::from_secs(5) {
            guard.send(cmd(0.3, 0.3)).unwrap();
            std::thread::sleep(Duration::from_millis(10));
        }
        assert!(!guard.status().applied.is_stop());
    }

    #[test]
    fn ramp_is_rate_limited_and_ratio_preserving() {
        let _s = serial();
        let mock = MockDriver::new();
        let log = mock.log();
        let rate = 2.0; // duty per second: 0 -> 1 takes at least 500 ms
        let guard = MotorGuard::spawn(
            mock,
            GuardConfig {
                shaping: ShapingConfig {
                    slew: SlewLimiter::new(rate),
                    ..ShapingConfig::default()
                },
                ..quick()
            },
        )
        .unwrap();
        wait_for(&log, |r| !r.is_empty());
        let sent = log.now_ms();
        guard.send(cmd(1.0, 0.5)).unwrap();
        let r = wait_for(&log, |r| r.last().is_some_and(|x| x.left == 1.0));
        let ramp = &r[1..];
        assert!(ramp.len() >= 10, "a ramp in steps, got {}", ramp.len());
        for pair in ramp.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            assert!(b.left > a.left, "monotonic: {a:?} -> {b:?}");
            // Ratio kept at every step of the ramp.
            assert!((b.right - b.left / 2.0).abs() < 1e-9, "{b:?}");
        }
        let reached = ramp.last().unwrap().t_ms;
        assert!(
            reached - sent >= 1000.0 / rate,
            "reached full duty {} ms after the command",
            reached - sent
        );
    }

    #[test]
    fn deadband_max_duty_and_mixing_through_the_guard() {
        let _s = serial();
        let mock = MockDriver::new();
        let log = mock.log();
        let guard = MotorGuard::spawn(
            mock,
            GuardConfig {
                shaping: ShapingConfig {
                    range: DutyRange::new(0.2, 0.8).unwrap(),
                    ..ShapingConfig::default()
                },
                ..quick()
            },
        )
        .unwrap();
        // Wheel base 0.2 m, 0.5 m/s at full duty; 0.5 m/s + 2 rad/s saturates to
        // (3/7, 1) (see shaping's tests), then maps to 0.2 + 0.6 * 3/7 and 0.8.
        let mixer = Mixer::new(0.2, 0.5).unwrap();
        guard.send(mixer.mix(0.5, 2.0).unwrap()).unwrap();
        let r = wait_for(&log, |r| r.len() >= 2);
        assert!(
            (r[1].left - (0.2 + 0.6 * 3.0 / 7.0)).abs() < 1e-9,
            "{:?}",
            r[1]
        );
        assert!((r[1].right - 0.8).abs() < 1e-9);
        // A tiny request still gets the wheel past its deadband.
        guard.send(cmd(0.01, 0.0)).unwrap();
        let r = wait_for(&log, |r| r.len() >= 3);
        assert!((r[2].left - 0.206).abs() < 1e-9, "{:?}", r[2]);
        assert_eq!(r[2].right, 0.0);
    }

    #[test]
    fn reversal_passes_through_zero() {
        let _s = serial();
        let mock = MockDriver::new();
        let log = mock.log();
        let dwell = Duration::from_millis(30);
        let guard = MotorGuard::spawn(
            mock,
            GuardConfig {
                shaping: ShapingConfig {
                    reversal_dwell: dwell,
                    ..ShapingConfig::default()
                },
                ..quick()
            },
        )
        .unwrap();
        guard.send(cmd(0.6, 0.6)).unwrap();
        wait_for(&log, |r| r.len() >= 2);
        let sent = log.now_ms();
        guard.send(cmd(-0.6, 0.6)).unwrap();
        let r = wait_for(&log, |r| r.last().is_some_and(|x| x.left == -0.6));
        assert_eq!(
            duties(&r),
            [(0.0, 0.0), (0.6, 0.6), (0.0, 0.6), (-0.6, 0.6)]
        );
        // The zero went out no earlier than the command, the reversal a dwell later.
        assert!(r[3].t_ms - sent >= 30.0, "dwell at zero: {r:?}");
    }

    #[test]
    fn emergency_stop_halts_and_latches() {
        let _s = serial();
        let mock = MockDriver::new();
        let log = mock.log();
        let guard = MotorGuard::spawn(mock, quick()).unwrap();
        let estop = guard.emergency_stop();
        guard.send(cmd(0.7, 0.7)).unwrap();
        wait_for(&log, |r| r.len() >= 2);
        let from_elsewhere = estop.clone();
        std::thread::spawn(move || from_elsewhere.trigger())
            .join()
            .unwrap();
        wait_for(&log, |r| r.len() >= 3 && r[2].is_stop());
        assert!(estop.is_halted());
        assert!(matches!(
            guard.send(cmd(0.7, 0.7)),
            Err(MotorError::Halted {
                reason: HaltReason::EmergencyStop
            })
        ));
        assert_eq!(guard.status().halted, Some(HaltReason::EmergencyStop));
        drop(guard);
        assert_eq!(log.len(), 3, "no second stop: already stopped");
    }

    #[test]
    fn signal_safe_trigger_is_noticed_by_polling() {
        let _s = serial();
        let mock = MockDriver::new();
        let log = mock.log();
        let guard = MotorGuard::spawn(mock, quick()).unwrap();
        guard.send(cmd(0.3, 0.3)).unwrap();
        wait_for(&log, |r| r.len() >= 2);
        guard.emergency_stop().trigger_signal_safe();
        wait_for(&log, |r| r.last().is_some_and(MotorRecord::is_stop));
    }

    #[test]
    fn stop_on_panic_of_the_owning_thread() {
        let _s = serial();
        let mock = MockDriver::new();
        let log = mock.log();
        let t = std::thread::spawn(move || {
            let guard = MotorGuard::spawn(mock, quick()).unwrap();
            guard.send(cmd(0.9, 0.9)).unwrap();
            while guard.status().applied.is_stop() {
                std::thread::sleep(Duration::from_millis(1));
            }
            panic!("controller bug (expected by this test)");
        });
        assert!(t.join().is_err());
        let r = log.records();
        assert_eq!(r.last().map(MotorRecord::is_stop), Some(true), "{r:?}");
        assert!(r.iter().any(|x| x.left == 0.9));
    }

    #[test]
    fn panic_anywhere_halts_every_guard_through_the_hook() {
        let _s = serial();
        let mock = MockDriver::new();
        let log = mock.log();
        let guard = MotorGuard::spawn(mock, quick()).unwrap();
        guard.send(cmd(0.5, 0.5)).unwrap();
        wait_for(&log, |r| r.len() >= 2);
        // Another thread, which does not own the guard, panics. (The hook waits up to
        // 500 ms for the stop; a loaded machine may take longer, so poll.)
        let t = std::thread::spawn(|| panic!("unrelated panic (expected by this test)"));
        assert!(t.join().is_err());
        wait_for(&log, |r| r.len() >= 3 && r[2].is_stop());
        assert!(matches!(
            guard.send(cmd(0.5, 0.5)),
            Err(MotorError::Halted {
                reason: HaltReason::Panic
            })
        ));
    }

    #[test]
    fn driver_fault_stops_halts_and_is_reported() {
        let _s = serial();
        // The initial stop and one command succeed; the second command fails.
        let mock = MockDriver::new().fail_after(2);
        let log = mock.log();
        let guard = MotorGuard::spawn(mock, quick()).unwrap();
        guard.send(cmd(0.5, 0.5)).unwrap();
        wait_for(&log, |r| r.len() >= 2);
        guard.send(cmd(0.6, 0.6)).unwrap();
        wait_for(&log, |r| r.len() >= 3);
        assert!(log.last().unwrap().is_stop());
        let deadline = Instant::now() + Duration::from_secs(10);
        while guard.status().halted.is_none() {
            assert!(Instant::now() < deadline);
            std::thread::sleep(Duration::from_millis(1));
        }
        assert!(matches!(
            guard.send(cmd(0.1, 0.1)),
            Err(MotorError::Backend { driver: "mock", .. })
        ));
        assert!(matches!(
            guard.send(cmd(0.1, 0.1)),
            Err(MotorError::Halted {
                reason: HaltReason::DriverFault
            })
        ));
        assert!(guard.shutdown().is_ok(), "the fault was already reported");
    }

    #[test]
    fn a_panicking_driver_is_contained() {
        let _s = serial();
        struct Bomb(MockDriver);
        impl MotorDriver for Bomb {
            fn apply(&mut self, cmd: DifferentialCommand) -> Result<(), MotorError> {
                if cmd.left() > 0.8 {
                    panic!("driver bug (expected by this test)");
                }
                self.0.apply(cmd)
            }
        }
        let mock = MockDriver::new();
        let log = mock.log();
        let guard = MotorGuard::spawn(Bomb(mock), quick()).unwrap();
        guard.send(cmd(0.5, 0.5)).unwrap();
        wait_for(&log, |r| r.len() >= 2);
        guard.send(cmd(0.9, 0.9)).unwrap();
        wait_for(&log, |r| r.len() >= 3);
        assert!(log.last().unwrap().is_stop());
        let deadline = Instant::now() + Duration::from_secs(10);
        while guard.send(cmd(0.1, 0.1)).is_ok() {
            assert!(Instant::now() < deadline);
            std::thread::sleep(Duration::from_millis(1));
        }
        assert!(guard.status().halted.is_some());
    }
}
