//! The GPIO character-device adapter (cargo feature `gpiocdev`): opens an [`HBridge`] from a
//! validated [`PinPlan`] through the Linux GPIO uAPI v2 (`/dev/gpiochipN`, the `gpiocdev`
//! crate) and the kernel's PWM sysfs (`/sys/class/pwm`). It works on every Raspberry Pi
//! kernel (rppal's `/dev/gpiomem` is Pi-only) and on any other Linux board, and it is the
//! backend the VM suite (`tests/vm/`, `docs/testing-vm.md`) runs against `gpio-sim` lines.
//!
//! - pin numbers are line offsets of the configured chip (`[motors] gpiochip`); on a Pi the
//!   header's chip numbers its lines by BCM number;
//! - digital pins and software-PWM pins are one line request, every line opened as an output
//!   at its inactive (low) level; nothing is driven high before the bridge has written a stop;
//! - hardware PWM: a planned channel is exported and driven through
//!   `<pwmchip>/pwmN/{period,duty_cycle,enable}`; the pwmchip is the Pi's (`pwmchip0` on Pi
//!   1-4, `pwmchip2` on the Pi 5, as rppal uses). When that chip does not exist and
//!   `pwm` is not `"hardware"`, the pin falls back to software PWM with a warning;
//! - software PWM: one thread per pin toggling its line with deadlines on a condition
//!   variable, so a new duty takes effect at once; duty 0 and 1 are written as plain levels
//!   by the caller, synchronously, and the thread then idles.
//!
//! When the driver is dropped the bridge writes a stop, the PWM threads are joined, sysfs
//! channels are disabled, and the line request is released.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use gpiocdev::line::{Offset, Value};
use gpiocdev::Request;

use crate::hbridge::HBridge;
use crate::plan::{PinKey, PinOutput, PinPlan, PlannedPin, PwmLayout, PwmMode};
use crate::MotorError;

/// The consumer name the lines are requested under (shown by `gpioinfo`).
pub const CONSUMER: &str = "follower";

/// A GPIO character-device or PWM sysfs error.
#[derive(Debug, thiserror::Error)]
pub enum GpiocdevError {
    /// From the `gpiocdev` crate (chip, request or line-value ioctl).
    #[error(transparent)]
    Gpio(#[from] gpiocdev::Error),
    /// The chip has fewer lines than a planned pin needs.
    #[error("{}: line {offset} does not exist (the chip has {lines} lines)", chip.display())]
    NoSuchLine {
        /// The chip.
        chip: PathBuf,
        /// The line asked for.
        offset: Offset,
        /// How many lines the chip has.
        lines: u32,
    },
    /// A PWM sysfs file could not be written or did not appear.
    #[error("{}", path.display())]
    Sysfs {
        /// The file or directory.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: io::Error,
    },
    /// A software PWM thread could not be started.
    #[error("could not start the software PWM thread of line {offset}")]
    Thread {
        /// The line.
        offset: Offset,
        /// The error from the OS.
        #[source]
        source: io::Error,
    },
    /// The software PWM thread of a line stopped after a failed write.
    #[error("the software PWM thread of line {offset} failed")]
    ThreadFailed {
        /// The line.
        offset: Offset,
    },
}

impl embedded_hal::digital::Error for GpiocdevError {
    fn kind(&self) -> embedded_hal::digital::ErrorKind {
        embedded_hal::digital::ErrorKind::Other
    }
}

impl embedded_hal::pwm::Error for GpiocdevError {
    fn kind(&self) -> embedded_hal::pwm::ErrorKind {
        embedded_hal::pwm::ErrorKind::Other
    }
}

/// A digital output: one line of the shared request.
#[derive(Debug)]
pub struct CdevOutput {
    request: Arc<Request>,
    offset: Offset,
}

impl embedded_hal::digital::ErrorType for CdevOutput {
    type Error = GpiocdevError;
}

impl embedded_hal::digital::OutputPin for CdevOutput {
    fn set_low(&mut self) -> Result<(), GpiocdevError> {
        Ok(self.request.set_value(self.offset, Value::Inactive)?)
    }

    fn set_high(&mut self) -> Result<(), GpiocdevError> {
        Ok(self.request.set_value(self.offset, Value::Active)?)
    }
}

/// The resolution of the PWM outputs' duty (0.01 %).
pub const DUTY_STEPS: u16 = 10_000;

/// A hardware PWM channel driven through the kernel's PWM sysfs.
#[derive(Debug)]
pub struct SysfsPwm {
    chip: PathBuf,
    channel: u8,
    period_ns: u64,
    /// The channel's `duty_cycle` file, written on every command (built once, here).
    duty_path: PathBuf,
}

fn write_attr(path: &Path, value: impl std::fmt::Display) -> Result<(), GpiocdevError> {
    fs::write(path, value.to_string()).map_err(|source| GpiocdevError::Sysfs {
        path: path.to_path_buf(),
        source,
    })
}

impl SysfsPwm {
    /// Exports `channel` of `chip` (a `/sys/class/pwm/pwmchipN` directory) if needed, and
    /// sets it to `frequency_hz` with duty 0, enabled. The channel's directory may take a
    /// moment to appear (udev applies its permissions): it is waited for up to `wait`.
    pub fn open(
        chip: &Path,
        channel: u8,
        frequency_hz: f64,
        wait: Duration,
    ) -> Result<Self, GpiocdevError> {
        let dir = chip.join(format!("pwm{channel}"));
        if !dir.is_dir() {
            write_attr(&chip.join("export"), channel)?;
            let deadline = Instant::now() + wait;
            while !dir.join("enable").exists() {
                if Instant::now() >= deadline {
                    return Err(GpiocdevError::Sysfs {
                        path: dir,
                        source: io::Error::new(
                            io::ErrorKind::NotFound,
                            "the exported PWM channel did not appear",
                        ),
                    });
                }
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        let period_ns = (1e9 / frequency_hz).round().max(1.0) as u64;
        let pwm = Self {
            chip: chip.to_path_buf(),
            channel,
            period_ns,
            duty_path: dir.join("duty_cycle"),
        };
        // duty_cycle must never exceed period: zero it first.
        write_attr(&pwm.duty_path, 0)?;
        write_attr(&dir.join("period"), period_ns)?;
        write_attr(&dir.join("enable"), 1)?;
        Ok(pwm)
    }
}

impl Drop for SysfsPwm {
    fn drop(&mut self) {
        // Best effort: the bridge has already written duty 0.
        let _ = write_attr(&self.duty_path, 0);
        let _ = write_attr(&self.duty_path.with_file_name("enable"), 0);
        let _ = write_attr(&self.chip.join("unexport"), self.channel);
    }
}

/// What the caller and a software PWM thread share (the default: duty 0, running).
#[derive(Debug, Default)]
struct SoftState {
    /// Duty in steps of [`DUTY_STEPS`].
    duty: u16,
    /// Bumped on every change, so the thread restarts its cycle.
    generation: u64,
    stop: bool,
    failed: bool,
}

#[derive(Debug, Default)]
struct SoftShared {
    state: Mutex<SoftState>,
    changed: Condvar,
}

impl SoftShared {
    fn lock(&self) -> MutexGuard<'_, SoftState> {
        self.state
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

/// Software PWM on one line: a thread toggling it at the plan's frequency.
#[derive(Debug)]
pub struct SoftPwm {
    request: Arc<Request>,
    offset: Offset,
    shared: Arc<SoftShared>,
    thread: Option<JoinHandle<()>>,
}

/// What a software PWM thread writes through (the line request, or a fake in tests).
trait LineWriter: Send + Sync + 'static {
    fn write(&self, offset: Offset, high: bool) -> Result<(), gpiocdev::Error>;
}

impl LineWriter for Request {
    fn write(&self, offset: Offset, high: bool) -> Result<(), gpiocdev::Error> {
        self.set_value(offset, Value::from(high))
    }
}

/// The toggling loop. Holds the lock while it writes, so a caller's duty 0/1 level (also
/// written under the lock) is never overwritten by a stale toggle.
fn soft_loop<W: LineWriter>(
    writer: Arc<W>,
    offset: Offset,
    shared: Arc<SoftShared>,
    period: Duration,
) {
    let mut st = shared.lock();
    loop {
        if st.stop || st.failed {
            return;
        }
        if st.duty == 0 || st.duty >= DUTY_STEPS {
            st = shared
                .changed
                .wait(st)
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            continue;
        }
        let generation = st.generation;
        let on = period.mul_f64(f64::from(st.duty) / f64::from(DUTY_STEPS));
        let start = Instant::now();
        for (high, until) in [(true, start + on), (false, start + period)] {
            if writer.write(offset, high).is_err() {
                st.failed = true;
                return;
            }
            loop {
                let now = Instant::now();
                if now >= until || st.stop || st.generation != generation {
                    break;
                }
                st = shared
                    .changed
                    .wait_timeout(st, until - now)
                    .unwrap_or_else(std::sync::PoisonError::into_inner)
                    .0;
            }
            if st.stop || st.generation != generation {
                break;
            }
        }
    }
}

impl SoftPwm {
    /// Starts the thread for `offset` of `request` (the line must be an output, low).
    fn spawn(
        request: Arc<Request>,
        offset: Offset,
        frequency_hz: f64,
    ) -> Result<Self, GpiocdevError> {
        let shared = Arc::new(SoftShared::default());
        let period = Duration::from_secs_f64(1.0 / frequency_hz);
        let thread = {
            let (writer, shared) = (Arc::clone(&request), Arc::clone(&shared));
            std::thread::Builder::new()
                .name(format!("pwm-line{offset}"))
                .spawn(move || soft_loop(writer, offset, shared, period))
                .map_err(|source| GpiocdevError::Thread { offset, source })?
        };
        Ok(Self {
            request,
            offset,
            shared,
            thread: Some(thread),
        })
    }
}

/// Sets a software PWM's duty; 0 and full are written as levels at once, by the caller.
fn set_soft_duty<W: LineWriter>(
    writer: &W,
    offset: Offset,
    shared: &SoftShared,
    duty: u16,
) -> Result<(), GpiocdevError> {
    let duty = duty.min(DUTY_STEPS);
    let mut st = shared.lock();
    if st.failed {
        return Err(GpiocdevError::ThreadFailed { offset });
    }
    if st.duty == duty {
        return Ok(());
    }
    st.duty = duty;
    st.generation = st.generation.wrapping_add(1);
    if duty == 0 || duty == DUTY_STEPS {
        writer.write(offset, duty == DUTY_STEPS)?;
    }
    shared.changed.notify_all();
    Ok(())
}

impl Drop for SoftPwm {
    fn drop(&mut self) {
        self.shared.lock().stop = true;
        self.shared.changed.notify_all();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        let _ = self.request.set_value(self.offset, Value::Inactive);
    }
}

/// A PWM output: a sysfs hardware channel or a software-PWM line.
#[derive(Debug)]
pub enum CdevPwm {
    /// A hardware PWM channel.
    Sysfs(SysfsPwm),
    /// Software PWM on a line.
    Software(SoftPwm),
}

impl embedded_hal::pwm::ErrorType for CdevPwm {
    type Error = GpiocdevError;
}

impl embedded_hal::pwm::SetDutyCycle for CdevPwm {
    fn max_duty_cycle(&self) -> u16 {
        DUTY_STEPS
    }

    fn set_duty_cycle(&mut self, duty: u16) -> Result<(), GpiocdevError> {
        match self {
            CdevPwm::Sysfs(p) => {
                let ns = (u128::from(p.period_ns) * u128::from(duty.min(DUTY_STEPS))
                    / u128::from(DUTY_STEPS)) as u64;
                write_attr(&p.duty_path, ns)
            }
            CdevPwm::Software(p) => set_soft_duty(&*p.request, p.offset, &p.shared, duty),
        }
    }
}

/// A board driven through the GPIO character device.
pub type CdevHBridge = HBridge<CdevPwm, CdevOutput>;

/// Where the `gpiocdev` backend finds its devices, and how strict it is about PWM.
#[derive(Clone, Debug, PartialEq)]
pub struct GpiocdevOptions {
    /// The GPIO character device, e.g. `/dev/gpiochip0`.
    pub chip: PathBuf,
    /// The PWM sysfs chip for the plan's hardware channels, e.g. `/sys/class/pwm/pwmchip0`.
    pub pwm_chip: PathBuf,
    /// The configured PWM mode: with [`PwmMode::Hardware`] a missing PWM chip is an error,
    /// otherwise its pins fall back to software PWM.
    pub pwm_mode: PwmMode,
    /// How long an exported PWM channel's sysfs directory is waited for.
    pub export_wait: Duration,
}

impl GpiocdevOptions {
    /// Options for `chip`, with the Pi's PWM chip for `layout`.
    pub fn new(chip: impl Into<PathBuf>, layout: PwmLayout, pwm_mode: PwmMode) -> Self {
        Self {
            chip: chip.into(),
            pwm_chip: pi_pwm_chip(layout),
            pwm_mode,
            export_wait: Duration::from_secs(1),
        }
    }
}

/// The PWM sysfs chip of the Pi's header channels (what rppal uses too).
pub fn pi_pwm_chip(layout: PwmLayout) -> PathBuf {
    PathBuf::from(match layout {
        PwmLayout::Bcm283x => "/sys/class/pwm/pwmchip0",
        PwmLayout::Rp1 => "/sys/class/pwm/pwmchip2",
    })
}

/// The PWM layout from the device tree's `compatible` (`brcm,bcm2712` is the Pi 5); the
/// Pi 1-4 mapping for anything else, including boards without a device tree.
pub fn detect_layout() -> PwmLayout {
    layout_from_compatible(&fs::read("/proc/device-tree/compatible").unwrap_or_default())
}

/// The PWM layout for a device-tree `compatible` (NUL-separated strings).
pub fn layout_from_compatible(compatible: &[u8]) -> PwmLayout {
    if compatible.split(|b| *b == 0).any(|s| s == b"brcm,bcm2712") {
        PwmLayout::Rp1
    } else {
        PwmLayout::Bcm283x
    }
}

/// Something to tell the user about an opened board.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum OpenWarning {
    /// A hardware-PWM pin was given software PWM because the PWM chip does not exist.
    NoPwmChip {
        /// The pin.
        key: PinKey,
        /// Its line.
        bcm: u8,
        /// The PWM chip looked for.
        pwm_chip: PathBuf,
    },
}

impl std::fmt::Display for OpenWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OpenWarning::NoPwmChip { key, bcm, pwm_chip } => write!(
                f,
                "{key}: line {bcm} uses software PWM because {} does not exist (enable the pwm-2chan overlay for hardware PWM)",
                pwm_chip.display()
            ),
        }
    }
}

/// An opened board, stopped, with what was found on opening.
#[derive(Debug)]
pub struct CdevBoard {
    /// The driver (give it to [`crate::MotorGuard::spawn`]).
    pub driver: CdevHBridge,
    /// Pins that fell back to software PWM.
    pub warnings: Vec<OpenWarning>,
}

fn backend_error(e: GpiocdevError) -> MotorError {
    MotorError::Backend {
        driver: "gpiocdev",
        source: Box::new(e),
    }
}

/// Each pin of a plan with its sysfs PWM channel (None: a line of the request).
type Assigned = Vec<(PlannedPin, Option<u8>)>;

/// How each pin of `plan` will be driven by this backend, given whether the PWM chip
/// exists: `(pin, Some(channel))` for sysfs PWM, `(pin, None)` for a line of the request.
fn assign(
    plan: &PinPlan,
    options: &GpiocdevOptions,
    pwm_chip_exists: bool,
) -> Result<(Assigned, Vec<OpenWarning>), MotorError> {
    let mut out = Vec::new();
    let mut warnings = Vec::new();
    for p in plan.pins() {
        let channel = match p.output {
            PinOutput::HardwarePwm { channel } if pwm_chip_exists => Some(channel),
            PinOutput::HardwarePwm { .. } if options.pwm_mode == PwmMode::Hardware => {
                return Err(MotorError::pin_open(
                    p,
                    Box::new(GpiocdevError::Sysfs {
                        path: options.pwm_chip.clone(),
                        source: io::Error::new(
                            io::ErrorKind::NotFound,
                            "no such PWM chip (pwm = \"hardware\" needs the pwm-2chan overlay)",
                        ),
                    }),
                ));
            }
            PinOutput::HardwarePwm { .. } => {
                warnings.push(OpenWarning::NoPwmChip {
                    key: p.key,
                    bcm: p.bcm,
                    pwm_chip: options.pwm_chip.clone(),
                });
                None
            }
            PinOutput::Digital | PinOutput::SoftwarePwm => None,
        };
        out.push((*p, channel));
    }
    Ok((out, warnings))
}

/// Opens every pin of `plan` on `options.chip`, stops the motors and, on a TB6612FNG,
/// raises STBY.
pub fn open(plan: &PinPlan, options: &GpiocdevOptions) -> Result<CdevBoard, MotorError> {
    let chip = gpiocdev::chip::Chip::from_path(&options.chip)
        .map_err(|e| backend_error(GpiocdevError::Gpio(e)))?;
    let lines = chip
        .info()
        .map_err(|e| backend_error(GpiocdevError::Gpio(e)))?
        .num_lines;
    drop(chip);
    let (assigned, warnings) = assign(plan, options, options.pwm_chip.is_dir())?;
    let line_pins: Vec<&PlannedPin> = assigned
        .iter()
        .filter(|(_, ch)| ch.is_none())
        .map(|(p, _)| p)
        .collect();
    if let Some(p) = line_pins.iter().find(|p| u32::from(p.bcm) >= lines) {
        return Err(MotorError::pin_open(
            p,
            Box::new(GpiocdevError::NoSuchLine {
                chip: options.chip.clone(),
                offset: u32::from(p.bcm),
                lines,
            }),
        ));
    }
    let offsets: Vec<Offset> = line_pins.iter().map(|p| u32::from(p.bcm)).collect();
    let request = Arc::new(
        Request::builder()
            .on_chip(&options.chip)
            .with_consumer(CONSUMER)
            .with_lines(&offsets)
            .as_output(Value::Inactive)
            .request()
            .map_err(|e| backend_error(GpiocdevError::Gpio(e)))?,
    );
    let frequency_hz = plan.frequency_hz();
    let mut pwm_pins: Vec<(u8, CdevPwm)> = Vec::new();
    let mut digital_pins: Vec<(u8, CdevOutput)> = Vec::new();
    for (p, channel) in &assigned {
        let offset = u32::from(p.bcm);
        match (p.output, channel) {
            (_, Some(ch)) => {
                let pwm = SysfsPwm::open(&options.pwm_chip, *ch, frequency_hz, options.export_wait)
                    .map_err(|e| MotorError::pin_open(p, Box::new(e)))?;
                pwm_pins.push((p.bcm, CdevPwm::Sysfs(pwm)));
            }
            (PinOutput::Digital, None) => digital_pins.push((
                p.bcm,
                CdevOutput {
                    request: Arc::clone(&request),
                    offset,
                },
            )),
            (_, None) => {
                let soft = SoftPwm::spawn(Arc::clone(&request), offset, frequency_hz)
                    .map_err(|e| MotorError::pin_open(p, Box::new(e)))?;
                pwm_pins.push((p.bcm, CdevPwm::Software(soft)));
            }
        }
    }
    let driver = HBridge::from_plan(
        plan,
        |p| crate::hbridge::take_opened(&mut pwm_pins, p.bcm),
        |p| crate::hbridge::take_opened(&mut digital_pins, p.bcm),
    )?;
    Ok(CdevBoard { driver, warnings })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{Board, PlanRequest, SidePins};
    use crate::StopMode;

    /// Records every write with its time.
    #[derive(Default)]
    struct FakeLine {
        writes: Mutex<Vec<(Instant, bool)>>,
        fail: std::sync::atomic::AtomicBool,
    }

    impl LineWriter for FakeLine {
        fn write(&self, _offset: Offset, high: bool) -> Result<(), gpiocdev::Error> {
            if self.fail.load(std::sync::atomic::Ordering::Relaxed) {
                return Err(gpiocdev::Error::InvalidArgument("fake failure".into()));
            }
            self.writes.lock().unwrap().push((Instant::now(), high));
            Ok(())
        }
    }

    fn spawn_fake(period: Duration) -> (Arc<FakeLine>, Arc<SoftShared>, JoinHandle<()>) {
        let line = Arc::new(FakeLine::default());
        let sh = Arc::new(SoftShared::default());
        let t = {
            let (l, s) = (Arc::clone(&line), Arc::clone(&sh));
            std::thread::spawn(move || soft_loop(l, 7, s, period))
        };
        (line, sh, t)
    }

    fn stop(sh: &SoftShared, t: JoinHandle<()>) {
        sh.lock().stop = true;
        sh.changed.notify_all();
        t.join().unwrap();
    }

    /// High time / total time over the recorded toggles.
    fn measured_duty(writes: &[(Instant, bool)]) -> f64 {
        let (mut high, mut total) = (Duration::ZERO, Duration::ZERO);
        for w in writes.windows(2) {
            let d = w[1].0 - w[0].0;
            total += d;
            if w[0].1 {
                high += d;
            }
        }
        high.as_secs_f64() / total.as_secs_f64()
    }

    #[test]
    fn software_pwm_toggles_at_the_duty_and_stops_at_once() {
        let (line, sh, t) = spawn_fake(Duration::from_millis(20));
        set_soft_duty(&*line, 7, &sh, 2_500).unwrap();
        std::thread::sleep(Duration::from_millis(400));
        let writes = line.writes.lock().unwrap().clone();
        assert!(writes.len() >= 10, "only {} toggles", writes.len());
        // Generous: a loaded machine delays wake-ups, it cannot change the pattern much.
        let d = measured_duty(&writes);
        assert!((0.1..0.5).contains(&d), "duty {d}");
        // Duty 0: written by the caller, the thread idles afterwards.
        set_soft_duty(&*line, 7, &sh, 0).unwrap();
        let n = line.writes.lock().unwrap().len();
        assert_eq!(line.writes.lock().unwrap().last().map(|w| w.1), Some(false));
        std::thread::sleep(Duration::from_millis(100));
        assert_eq!(line.writes.lock().unwrap().len(), n, "toggled after duty 0");
        // Full duty: one high write, no toggling.
        set_soft_duty(&*line, 7, &sh, DUTY_STEPS).unwrap();
        std::thread::sleep(Duration::from_millis(60));
        let w = line.writes.lock().unwrap().clone();
        assert_eq!(w.len(), n + 1);
        assert!(w[n].1);
        stop(&sh, t);
    }

    #[test]
    fn a_failed_write_is_reported_by_the_next_duty() {
        let (line, sh, t) = spawn_fake(Duration::from_millis(5));
        line.fail.store(true, std::sync::atomic::Ordering::Relaxed);
        set_soft_duty(&*line, 7, &sh, 5_000).unwrap();
        t.join().unwrap();
        let e = set_soft_duty(&*line, 7, &sh, 1_000).unwrap_err();
        assert!(
            matches!(e, GpiocdevError::ThreadFailed { offset: 7 }),
            "{e}"
        );
    }

    #[test]
    fn sysfs_pwm_exports_and_writes_period_and_duty() {
        let dir = tempfile::tempdir().unwrap();
        let chip = dir.path();
        // A fake pwmchip: the channel directory exists once "exported".
        fs::create_dir(chip.join("pwm1")).unwrap();
        for f in ["enable", "period", "duty_cycle"] {
            fs::write(chip.join("pwm1").join(f), "").unwrap();
        }
        let p = SysfsPwm::open(chip, 1, 1000.0, Duration::from_millis(10)).unwrap();
        let read = |f: &str| fs::read_to_string(chip.join("pwm1").join(f)).unwrap();
        assert_eq!(read("period"), "1000000");
        assert_eq!(read("enable"), "1");
        assert_eq!(read("duty_cycle"), "0");
        let mut pwm = CdevPwm::Sysfs(p);
        use embedded_hal::pwm::SetDutyCycle;
        pwm.set_duty_cycle(2_500).unwrap();
        assert_eq!(read("duty_cycle"), "250000");
        pwm.set_duty_cycle(u16::MAX).unwrap();
        assert_eq!(read("duty_cycle"), "1000000");
        drop(pwm);
        assert_eq!(read("enable"), "0");
        assert_eq!(fs::read_to_string(chip.join("unexport")).unwrap(), "1");
        // A channel that never appears is a clear error, not a hang.
        let e = SysfsPwm::open(chip, 0, 1000.0, Duration::from_millis(20)).unwrap_err();
        assert!(e.to_string().ends_with("pwm0"), "{e}");
        assert_eq!(fs::read_to_string(chip.join("export")).unwrap(), "0");
    }

    fn l298n_plan(pwm: PwmMode) -> PinPlan {
        PinPlan::new(&PlanRequest {
            board: Board::L298n,
            left: SidePins {
                pwm: Some(12),
                in1: Some(23),
                in2: Some(24),
                invert: false,
            },
            right: SidePins {
                pwm: Some(13),
                in1: Some(25),
                in2: Some(26),
                invert: false,
            },
            standby: None,
            pwm,
            layout: PwmLayout::Bcm283x,
            frequency_hz: 1000.0,
            stop_mode: StopMode::Coast,
        })
        .unwrap()
    }

    #[test]
    fn hardware_pins_fall_back_to_software_without_a_pwm_chip_unless_required() {
        let plan = l298n_plan(PwmMode::Auto);
        let mut o = GpiocdevOptions::new("/dev/null", PwmLayout::Bcm283x, PwmMode::Auto);
        let (pins, warnings) = assign(&plan, &o, false).unwrap();
        assert!(pins.iter().all(|(_, ch)| ch.is_none()));
        assert_eq!(warnings.len(), 2);
        assert!(warnings[0]
            .to_string()
            .starts_with("left.pwm_pin: line 12 uses software PWM"));
        let (pins, warnings) = assign(&plan, &o, true).unwrap();
        assert_eq!(pins.iter().filter(|(_, ch)| ch.is_some()).count(), 2);
        assert!(warnings.is_empty());
        o.pwm_mode = PwmMode::Hardware;
        let e = assign(&plan, &o, false).unwrap_err();
        assert!(matches!(e, MotorError::Pin { bcm: 12, .. }), "{e:?}");
    }

    #[test]
    fn layouts_and_pwm_chips() {
        assert_eq!(
            layout_from_compatible(b"raspberrypi,5-model-b\0brcm,bcm2712\0"),
            PwmLayout::Rp1
        );
        assert_eq!(
            layout_from_compatible(b"raspberrypi,4-model-b\0brcm,bcm2711\0"),
            PwmLayout::Bcm283x
        );
        assert_eq!(layout_from_compatible(b""), PwmLayout::Bcm283x);
        assert_eq!(
            pi_pwm_chip(PwmLayout::Rp1),
            Path::new("/sys/class/pwm/pwmchip2")
        );
    }

    #[test]
    fn a_missing_chip_is_a_clear_error_not_a_panic() {
        let plan = l298n_plan(PwmMode::Software);
        let o = GpiocdevOptions::new(
            "/dev/no-such-gpiochip",
            PwmLayout::Bcm283x,
            PwmMode::Software,
        );
        let e = open(&plan, &o).unwrap_err();
        assert!(
            matches!(
                e,
                MotorError::Backend {
                    driver: "gpiocdev",
                    ..
                }
            ),
            "{e:?}"
        );
        // Not a GPIO chip at all.
        let o = GpiocdevOptions::new("/dev/null", PwmLayout::Bcm283x, PwmMode::Software);
        assert!(open(&plan, &o).is_err());
    }
}
