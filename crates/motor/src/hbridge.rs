//! The driver-board logic: how a signed duty becomes pin levels and PWM duty on an L298N,
//! TB6612FNG or DRV8833, written against embedded-hal 1.0's `OutputPin` and `SetDutyCycle`
//! so it runs on any HAL (the rppal adapter in `rppal_backend`, the GPIO character device
//! adapter in `gpiocdev_backend`, or the recording fake pins of the tests here).
//!
//! Truth tables (from the datasheets):
//!
//! | board | forward | reverse | coast | brake |
//! |---|---|---|---|---|
//! | L298N (EN, IN1, IN2) | PWM, H, L | PWM, L, H | 0, L, L | full, L, L |
//! | TB6612FNG (PWM, IN1, IN2), STBY high | PWM, H, L | PWM, L, H | 0, L, L | 0, H, H |
//! | DRV8833 coast / fast decay (IN1, IN2) | PWM, L | L, PWM | L, L | - |
//! | DRV8833 brake / slow decay (IN1, IN2) | H, PWM(1-d) | PWM(1-d), H | - | H, H |
//!
//! When a side changes direction its PWM is turned off before the direction pins change.
//! When any pin fails, every other pin is still driven to its stop state (as far as it
//! works) and the first error is returned as [`MotorError::Pin`].

use embedded_hal::digital::OutputPin;
use embedded_hal::pwm::SetDutyCycle;

use crate::error::{BoxError, PinAction};
use crate::plan::{Board, PinKey, PinPlan, PinRole};
use crate::{DifferentialCommand, MotorDriver, MotorError, Side, StopMode};

/// A plan pin that a backend did not open (an internal inconsistency, reported rather than
/// a panic).
#[derive(Debug, thiserror::Error)]
#[error("BCM {0} was not opened for this role")]
pub struct NotOpened(pub u8);

/// Takes the pin opened for BCM `bcm` out of a backend's `(bcm, pin)` list.
#[cfg_attr(not(any(feature = "rppal", feature = "gpiocdev")), allow(dead_code))]
pub(crate) fn take_opened<T>(list: &mut Vec<(u8, T)>, bcm: u8) -> Result<T, BoxError> {
    list.iter()
        .position(|(b, _)| *b == bcm)
        .map(|i| list.swap_remove(i).1)
        .ok_or_else(|| Box::new(NotOpened(bcm)) as BoxError)
}

/// A pin with its place in the plan, for error reports.
#[derive(Debug)]
pub struct Labeled<T> {
    /// The pin implementation.
    pub pin: T,
    /// Its key.
    pub key: PinKey,
    /// Its BCM number.
    pub bcm: u8,
}

/// The pins of one motor.
#[derive(Debug)]
pub enum MotorPins<P, D> {
    /// L298N and TB6612FNG: a PWM speed input and two direction inputs.
    EnableDirection {
        /// ENA/ENB or PWMA/PWMB.
        pwm: Labeled<P>,
        /// IN1/IN3 or AIN1/BIN1.
        in1: Labeled<D>,
        /// IN2/IN4 or AIN2/BIN2.
        in2: Labeled<D>,
    },
    /// DRV8833: two PWM inputs.
    DualPwm {
        /// AIN1/BIN1.
        in1: Labeled<P>,
        /// AIN2/BIN2.
        in2: Labeled<P>,
    },
}

/// The direction last written to a motor's direction pins.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Dir {
    Unknown,
    Forward,
    Reverse,
    Stopped,
}

struct SideState<P, D> {
    pins: MotorPins<P, D>,
    invert: bool,
    dir: Dir,
}

/// A motor driver board behind [`MotorDriver`]. Dropping it writes a stop (and puts a
/// TB6612FNG in standby).
pub struct HBridge<P, D>
where
    P: SetDutyCycle,
    P::Error: std::error::Error + Send + Sync + 'static,
    D: OutputPin,
    D::Error: std::error::Error + Send + Sync + 'static,
{
    board: Board,
    stop_mode: StopMode,
    sides: [SideState<P, D>; 2],
    standby: Option<Labeled<D>>,
}

impl<P, D> std::fmt::Debug for HBridge<P, D>
where
    P: SetDutyCycle,
    P::Error: std::error::Error + Send + Sync + 'static,
    D: OutputPin,
    D::Error: std::error::Error + Send + Sync + 'static,
{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HBridge")
            .field("board", &self.board)
            .field("stop_mode", &self.stop_mode)
            .finish_non_exhaustive()
    }
}

/// A failed pin operation before it becomes a [`MotorError::Pin`].
struct PinFault {
    key: PinKey,
    bcm: u8,
    action: PinAction,
    source: BoxError,
}

fn write_pin<D>(p: &mut Labeled<D>, high: bool) -> Result<(), PinFault>
where
    D: OutputPin,
    D::Error: std::error::Error + Send + Sync + 'static,
{
    let r = if high {
        p.pin.set_high()
    } else {
        p.pin.set_low()
    };
    r.map_err(|e| PinFault {
        key: p.key,
        bcm: p.bcm,
        action: PinAction::Write,
        source: Box::new(e),
    })
}

fn set_duty<P>(p: &mut Labeled<P>, fraction: f64) -> Result<(), PinFault>
where
    P: SetDutyCycle,
    P::Error: std::error::Error + Send + Sync + 'static,
{
    let max = p.pin.max_duty_cycle();
    let f = fraction.clamp(0.0, 1.0);
    // Rounded to the nearest step; 0 and 1 are exact.
    let duty = (f * f64::from(max)).round() as u16;
    p.pin.set_duty_cycle(duty.min(max)).map_err(|e| PinFault {
        key: p.key,
        bcm: p.bcm,
        action: PinAction::SetDuty,
        source: Box::new(e),
    })
}

/// Where one motor's pins should be for a signed duty.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Target {
    dir: Dir,
    /// EnableDirection: (pwm, in1, in2); DualPwm: (in1 duty, in2 duty).
    pwm: f64,
    in1: f64,
    in2: f64,
}

fn target(board: Board, stop_mode: StopMode, duty: f64) -> Target {
    let mag = duty.abs().min(1.0);
    let dir = if duty > 0.0 {
        Dir::Forward
    } else if duty < 0.0 {
        Dir::Reverse
    } else {
        Dir::Stopped
    };
    let (h, l) = (1.0, 0.0);
    match (board, stop_mode, dir) {
        (Board::Drv8833, StopMode::Coast, Dir::Forward) => Target {
            dir,
            pwm: 0.0,
            in1: mag,
            in2: l,
        },
        (Board::Drv8833, StopMode::Coast, Dir::Reverse) => Target {
            dir,
            pwm: 0.0,
            in1: l,
            in2: mag,
        },
        (Board::Drv8833, StopMode::Coast, _) => Target {
            dir,
            pwm: 0.0,
            in1: l,
            in2: l,
        },
        (Board::Drv8833, StopMode::Brake, Dir::Forward) => Target {
            dir,
            pwm: 0.0,
            in1: h,
            in2: 1.0 - mag,
        },
        (Board::Drv8833, StopMode::Brake, Dir::Reverse) => Target {
            dir,
            pwm: 0.0,
            in1: 1.0 - mag,
            in2: h,
        },
        (Board::Drv8833, StopMode::Brake, _) => Target {
            dir,
            pwm: 0.0,
            in1: h,
            in2: h,
        },
        (_, _, Dir::Forward) => Target {
            dir,
            pwm: mag,
            in1: h,
            in2: l,
        },
        (_, _, Dir::Reverse) => Target {
            dir,
            pwm: mag,
            in1: l,
            in2: h,
        },
        (Board::L298n, StopMode::Brake, _) => Target {
            dir,
            pwm: h,
            in1: l,
            in2: l,
        },
        (Board::Tb6612fng, StopMode::Brake, _) => Target {
            dir,
            pwm: l,
            in1: h,
            in2: h,
        },
        (_, StopMode::Coast, _) => Target {
            dir,
            pwm: l,
            in1: l,
            in2: l,
        },
    }
}

impl<P, D> HBridge<P, D>
where
    P: SetDutyCycle,
    P::Error: std::error::Error + Send + Sync + 'static,
    D: OutputPin,
    D::Error: std::error::Error + Send + Sync + 'static,
{
    /// Builds the board from a validated plan, asking `make_pwm` / `make_digital` for each
    /// pin (they open the real pins, or make fakes). The motors are stopped before this
    /// returns; STBY (TB6612FNG) is driven high last.
    pub fn from_plan(
        plan: &PinPlan,
        mut make_pwm: impl FnMut(&crate::plan::PlannedPin) -> Result<P, BoxError>,
        mut make_digital: impl FnMut(&crate::plan::PlannedPin) -> Result<D, BoxError>,
    ) -> Result<Self, MotorError> {
        let missing = |side: Side, role: PinRole| MotorError::InvalidPlan {
            issues: vec![crate::plan::PlanIssue {
                key: crate::plan::PlanKey::Pin(PinKey {
                    side: Some(side),
                    role,
                }),
                problem: crate::plan::PlanProblem::Missing {
                    board: plan.board(),
                },
            }],
        };
        let mut pwm = |side: Side, role: PinRole| -> Result<Labeled<P>, MotorError> {
            let p = plan
                .side_pin(side, role)
                .ok_or_else(|| missing(side, role))?;
            let pin = make_pwm(p).map_err(|e| MotorError::pin_open(p, e))?;
            Ok(Labeled {
                pin,
                key: p.key,
                bcm: p.bcm,
            })
        };
        let mut digital = |p: &crate::plan::PlannedPin| -> Result<Labeled<D>, MotorError> {
            let pin = make_digital(p).map_err(|e| MotorError::pin_open(p, e))?;
            Ok(Labeled {
                pin,
                key: p.key,
                bcm: p.bcm,
            })
        };
        let mut side = |side: Side| -> Result<SideState<P, D>, MotorError> {
            let pins = if plan.board() == Board::Drv8833 {
                MotorPins::DualPwm {
                    in1: pwm(side, PinRole::In1)?,
                    in2: pwm(side, PinRole::In2)?,
                }
            } else {
                let in1 = plan
                    .side_pin(side, PinRole::In1)
                    .ok_or_else(|| missing(side, PinRole::In1))?;
                let in2 = plan
                    .side_pin(side, PinRole::In2)
                    .ok_or_else(|| missing(side, PinRole::In2))?;
                MotorPins::EnableDirection {
                    pwm: pwm(side, PinRole::Pwm)?,
                    in1: digital(in1)?,
                    in2: digital(in2)?,
                }
            };
            Ok(SideState {
                pins,
                invert: plan.inverted(side),
                dir: Dir::Unknown,
            })
        };
        let left = side(Side::Left)?;
        let right = side(Side::Right)?;
        let standby = match plan.pin(PinKey {
            side: None,
            role: PinRole::Standby,
        }) {
            Some(p) => Some(digital(p)?),
            None => None,
        };
        let mut bridge = Self {
            board: plan.board(),
            stop_mode: plan.stop_mode(),
            sides: [left, right],
            standby,
        };
        bridge.apply(DifferentialCommand::STOP)?;
        if let Some(stby) = &mut bridge.standby {
            if let Err(f) = write_pin(stby, true) {
                return Err(bridge.fault(f));
            }
        }
        Ok(bridge)
    }

    /// Builds a board from pins directly (for HALs other than rppal).
    pub fn new(
        board: Board,
        stop_mode: StopMode,
        left: (MotorPins<P, D>, bool),
        right: (MotorPins<P, D>, bool),
        standby: Option<Labeled<D>>,
    ) -> Self {
        let side = |(pins, invert)| SideState {
            pins,
            invert,
            dir: Dir::Unknown,
        };
        Self {
            board,
            stop_mode,
            sides: [side(left), side(right)],
            standby,
        }
    }

    /// The board.
    pub fn board(&self) -> Board {
        self.board
    }

    fn drive_side(&mut self, i: usize, duty: f64) -> Result<(), PinFault> {
        let (board, stop_mode) = (self.board, self.stop_mode);
        let s = &mut self.sides[i];
        let duty = if s.invert { -duty } else { duty };
        let t = target(board, stop_mode, duty);
        match &mut s.pins {
            MotorPins::EnableDirection { pwm, in1, in2 } => {
                if s.dir != t.dir {
                    // Direction change: no drive while the direction pins move.
                    s.dir = Dir::Unknown;
                    set_duty(pwm, 0.0)?;
                    write_pin(in1, t.in1 > 0.5)?;
                    write_pin(in2, t.in2 > 0.5)?;
                    s.dir = t.dir;
                }
                set_duty(pwm, t.pwm)?;
            }
            MotorPins::DualPwm { in1, in2 } => {
                if s.dir != t.dir {
                    s.dir = Dir::Unknown;
                }
                // The input that goes toward the stop level first.
                let stop = target(board, stop_mode, 0.0);
                if (t.in1 - stop.in1).abs() <= (t.in2 - stop.in2).abs() {
                    set_duty(in1, t.in1)?;
                    set_duty(in2, t.in2)?;
                } else {
                    set_duty(in2, t.in2)?;
                    set_duty(in1, t.in1)?;
                }
                s.dir = t.dir;
            }
        }
        Ok(())
    }

    /// After a failure: every pin to its stop state, ignoring further errors; returns the
    /// error with `all_stopped` telling whether that fully worked.
    fn fault(&mut self, first: PinFault) -> MotorError {
        let mut all = true;
        for i in 0..2 {
            self.sides[i].dir = Dir::Unknown;
            if self.drive_side(i, 0.0).is_err() {
                // Try the other pins one by one: a dead PWM pin must not keep the
                // direction pins of the same motor from being released.
                all = false;
                let t = target(self.board, self.stop_mode, 0.0);
                match &mut self.sides[i].pins {
                    MotorPins::EnableDirection { pwm, in1, in2 } => {
                        let _ = set_duty(pwm, t.pwm);
                        let _ = write_pin(in1, t.in1 > 0.5);
                        let _ = write_pin(in2, t.in2 > 0.5);
                    }
                    MotorPins::DualPwm { in1, in2 } => {
                        let _ = set_duty(in1, t.in1);
                        let _ = set_duty(in2, t.in2);
                    }
                }
            }
        }
        MotorError::Pin {
            key: first.key,
            bcm: first.bcm,
            action: first.action,
            all_stopped: all,
            source: first.source,
        }
    }
}

impl<P, D> MotorDriver for HBridge<P, D>
where
    P: SetDutyCycle,
    P::Error: std::error::Error + Send + Sync + 'static,
    D: OutputPin,
    D::Error: std::error::Error + Send + Sync + 'static,
{
    fn apply(&mut self, cmd: DifferentialCommand) -> Result<(), MotorError> {
        for (i, side) in Side::BOTH.into_iter().enumerate() {
            if let Err(f) = self.drive_side(i, cmd.get(side)) {
                return Err(self.fault(f));
            }
        }
        Ok(())
    }
}

impl<P, D> Drop for HBridge<P, D>
where
    P: SetDutyCycle,
    P::Error: std::error::Error + Send + Sync + 'static,
    D: OutputPin,
    D::Error: std::error::Error + Send + Sync + 'static,
{
    /// Best effort: a stop (the safety guard has normally written one already), then the
    /// TB6612FNG's standby. Pins themselves are released by their own `Drop`.
    fn drop(&mut self) {
        let _ = self.apply(DifferentialCommand::STOP);
        if let Some(stby) = &mut self.standby {
            let _ = stby.pin.set_low();
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::plan::{PlanRequest, PwmLayout, PwmMode, SidePins};
    use std::sync::{Arc, Mutex};

    /// What the fake pins saw: (bcm, value) with digital as 0/1 and PWM as a fraction.
    pub(crate) type Trace = Arc<Mutex<Vec<(u8, f64)>>>;

    #[derive(Debug, thiserror::Error)]
    #[error("fake pin {0} failed")]
    pub(crate) struct FakeError(u8);
    impl embedded_hal::digital::Error for FakeError {
        fn kind(&self) -> embedded_hal::digital::ErrorKind {
            embedded_hal::digital::ErrorKind::Other
        }
    }
    impl embedded_hal::pwm::Error for FakeError {
        fn kind(&self) -> embedded_hal::pwm::ErrorKind {
            embedded_hal::pwm::ErrorKind::Other
        }
    }

    pub(crate) struct FakePin {
        bcm: u8,
        trace: Trace,
        fail: Arc<Mutex<Option<u8>>>,
    }
    impl FakePin {
        fn record(&mut self, v: f64) -> Result<(), FakeError> {
            if *self.fail.lock().unwrap() == Some(self.bcm) {
                return Err(FakeError(self.bcm));
            }
            self.trace.lock().unwrap().push((self.bcm, v));
            Ok(())
        }
    }
    impl embedded_hal::digital::ErrorType for FakePin {
        type Error = FakeError;
    }
    impl OutputPin for FakePin {
        fn set_low(&mut self) -> Result<(), FakeError> {
            self.record(0.0)
        }
        fn set_high(&mut self) -> Result<(), FakeError> {
            self.record(1.0)
        }
    }
    impl embedded_hal::pwm::ErrorType for FakePinPwm {
        type Error = FakeError;
    }
    pub(crate) struct FakePinPwm(FakePin);
    impl SetDutyCycle for FakePinPwm {
        fn max_duty_cycle(&self) -> u16 {
            1000
        }
        fn set_duty_cycle(&mut self, duty: u16) -> Result<(), FakeError> {
            self.0.record(f64::from(duty) / 1000.0)
        }
    }

    pub(crate) struct Rig {
        pub bridge: HBridge<FakePinPwm, FakePin>,
        pub trace: Trace,
        pub fail: Arc<Mutex<Option<u8>>>,
    }

    impl Rig {
        /// The last value written to each pin, as (bcm, value) sorted by bcm.
        pub fn levels(&self) -> Vec<(u8, f64)> {
            levels(&self.trace)
        }
        fn take(&self) -> Vec<(u8, f64)> {
            std::mem::take(&mut *self.trace.lock().unwrap())
        }
    }

    /// The last value written to each pin, sorted by bcm.
    pub(crate) fn levels(trace: &Trace) -> Vec<(u8, f64)> {
        let mut last = std::collections::BTreeMap::new();
        for (b, v) in trace.lock().unwrap().iter() {
            last.insert(*b, *v);
        }
        last.into_iter().collect()
    }

    pub(crate) fn rig(board: Board, stop_mode: StopMode, invert_right: bool) -> Rig {
        let (left, right, standby) = match board {
            Board::Drv8833 => (
                SidePins {
                    pwm: None,
                    in1: Some(12),
                    in2: Some(13),
                    invert: false,
                },
                SidePins {
                    pwm: None,
                    in1: Some(18),
                    in2: Some(19),
                    invert: invert_right,
                },
                None,
            ),
            _ => (
                SidePins {
                    pwm: Some(12),
                    in1: Some(23),
                    in2: Some(24),
                    invert: false,
                },
                SidePins {
                    pwm: Some(13),
                    in1: Some(25),
                    in2: Some(26),
                    invert: invert_right,
                },
                (board == Board::Tb6612fng).then_some(22),
            ),
        };
        let plan = PinPlan::new(&PlanRequest {
            board,
            left,
            right,
            standby,
            pwm: PwmMode::Auto,
            layout: PwmLayout::Bcm283x,
            frequency_hz: 1000.0,
            stop_mode,
        })
        .unwrap();
        let trace = Trace::default();
        let fail = Arc::new(Mutex::new(None));
        let mk = |p: &crate::plan::PlannedPin| FakePin {
            bcm: p.bcm,
            trace: trace.clone(),
            fail: fail.clone(),
        };
        let bridge = HBridge::from_plan(&plan, |p| Ok(FakePinPwm(mk(p))), |p| Ok(mk(p))).unwrap();
        Rig {
            bridge,
            trace,
            fail,
        }
    }

    fn cmd(l: f64, r: f64) -> DifferentialCommand {
        DifferentialCommand::new(l, r).unwrap()
    }

    #[test]
    fn l298n_truth_table_and_inversion() {
        let mut r = rig(Board::L298n, StopMode::Coast, true);
        // Opened stopped: EN 0, INs low.
        assert_eq!(
            r.levels(),
            [
                (12, 0.0),
                (13, 0.0),
                (23, 0.0),
                (24, 0.0),
                (25, 0.0),
                (26, 0.0)
            ]
        );
        r.take();
        r.bridge.apply(cmd(0.5, 0.25)).unwrap();
        // Left forward: EN off, IN1 H, IN2 L, then EN 0.5. Right inverted: reverse.
        assert_eq!(
            r.take(),
            [
                (12, 0.0),
                (23, 1.0),
                (24, 0.0),
                (12, 0.5),
                (13, 0.0),
                (25, 0.0),
                (26, 1.0),
                (13, 0.25),
            ]
        );
        // Same direction: only the duty changes.
        r.bridge.apply(cmd(0.75, 0.25)).unwrap();
        assert_eq!(r.take(), [(12, 0.75), (13, 0.25)]);
        r.bridge.stop().unwrap();
        assert_eq!(
            r.levels(),
            [
                (12, 0.0),
                (13, 0.0),
                (23, 0.0),
                (24, 0.0),
                (25, 0.0),
                (26, 0.0)
            ]
        );
    }

    #[test]
    fn l298n_and_tb6612_brake() {
        let mut r = rig(Board::L298n, StopMode::Brake, false);
        r.bridge.apply(cmd(1.0, -1.0)).unwrap();
        r.bridge.stop().unwrap();
        // L298N fast stop: EN high with IN1 = IN2 = L.
        assert_eq!(
            r.levels(),
            [
                (12, 1.0),
                (13, 1.0),
                (23, 0.0),
                (24, 0.0),
                (25, 0.0),
                (26, 0.0)
            ]
        );
        let mut r = rig(Board::Tb6612fng, StopMode::Brake, false);
        r.bridge.apply(cmd(-0.3, 0.3)).unwrap();
        let levels = r.levels();
        assert_eq!(&levels[..3], &[(12, 0.3), (13, 0.3), (22, 1.0)]);
        assert_eq!(&levels[3..], &[(23, 0.0), (24, 1.0), (25, 1.0), (26, 0.0)]);
        r.bridge.stop().unwrap();
        // TB6612FNG short brake: IN1 = IN2 = H, STBY still high.
        assert_eq!(
            r.levels(),
            [
                (12, 0.0),
                (13, 0.0),
                (22, 1.0),
                (23, 1.0),
                (24, 1.0),
                (25, 1.0),
                (26, 1.0)
            ]
        );
    }

    #[test]
    fn tb6612_standby_high_after_stop_and_low_on_drop() {
        let r = rig(Board::Tb6612fng, StopMode::Coast, false);
        {
            let t = r.trace.lock().unwrap();
            let stby: Vec<_> = t.iter().filter(|(b, _)| *b == 22).collect();
            assert_eq!(
                stby,
                [&(22, 1.0)],
                "standby driven high once, after the stop"
            );
            assert_eq!(t.last(), Some(&(22, 1.0)));
        }
        let trace = r.trace.clone();
        drop(r.bridge);
        assert_eq!(trace.lock().unwrap().last(), Some(&(22, 0.0)));
    }

    #[test]
    fn dropping_the_board_stops_the_motors() {
        let mut r = rig(Board::L298n, StopMode::Coast, false);
        r.bridge.apply(cmd(0.8, -0.8)).unwrap();
        let trace = r.trace.clone();
        drop(r.bridge);
        assert_eq!(
            levels(&trace),
            [
                (12, 0.0),
                (13, 0.0),
                (23, 0.0),
                (24, 0.0),
                (25, 0.0),
                (26, 0.0)
            ]
        );
    }

    #[test]
    fn drv8833_fast_and_slow_decay() {
        let mut r = rig(Board::Drv8833, StopMode::Coast, false);
        r.bridge.apply(cmd(0.6, -0.2)).unwrap();
        assert_eq!(r.levels(), [(12, 0.6), (13, 0.0), (18, 0.0), (19, 0.2)]);
        r.bridge.stop().unwrap();
        assert_eq!(r.levels(), [(12, 0.0), (13, 0.0), (18, 0.0), (19, 0.0)]);

        let mut r = rig(Board::Drv8833, StopMode::Brake, false);
        assert_eq!(r.levels(), [(12, 1.0), (13, 1.0), (18, 1.0), (19, 1.0)]);
        r.bridge.apply(cmd(0.6, -0.2)).unwrap();
        // Slow decay: forward = IN1 high, IN2 PWM at 1 - 0.6 = 0.4; reverse mirrored.
        assert_eq!(r.levels(), [(12, 1.0), (13, 0.4), (18, 0.8), (19, 1.0)]);
    }

    #[test]
    fn a_failing_pin_stops_every_motor_it_can_and_is_reported() {
        let mut r = rig(Board::L298n, StopMode::Coast, false);
        r.bridge.apply(cmd(0.5, 0.5)).unwrap();
        r.take();
        // Right IN1 (BCM 25) dies; a reversal needs it.
        *r.fail.lock().unwrap() = Some(25);
        let err = r.bridge.apply(cmd(0.5, -0.5)).unwrap_err();
        match &err {
            MotorError::Pin {
                key,
                bcm: 25,
                action: PinAction::Write,
                all_stopped: false,
                ..
            } => {
                assert_eq!(key.to_string(), "right.in1_pin");
            }
            other => panic!("{other:?}"),
        }
        assert!(err.to_string().contains("BCM 25"), "{err}");
        // Everything else reached its stop level: both ENs 0, left INs low, right IN2 low.
        assert_eq!(
            r.levels(),
            [(12, 0.0), (13, 0.0), (23, 0.0), (24, 0.0), (26, 0.0)]
        );
    }

    #[test]
    fn open_failure_is_reported_with_the_pin() {
        let plan = PinPlan::new(&PlanRequest {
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
            pwm: PwmMode::Auto,
            layout: PwmLayout::Bcm283x,
            frequency_hz: 1000.0,
            stop_mode: StopMode::Coast,
        })
        .unwrap();
        let trace = Trace::default();
        let fail = Arc::new(Mutex::new(None));
        let err = HBridge::<FakePinPwm, FakePin>::from_plan(
            &plan,
            |p| {
                if p.bcm == 13 {
                    Err(Box::new(FakeError(13)))
                } else {
                    Ok(FakePinPwm(FakePin {
                        bcm: p.bcm,
                        trace: trace.clone(),
                        fail: fail.clone(),
                    }))
                }
            },
            |p| {
                Ok(FakePin {
                    bcm: p.bcm,
                    trace: trace.clone(),
                    fail: fail.clone(),
                })
            },
        )
        .unwrap_err();
        assert!(matches!(
            err,
            MotorError::Pin {
                bcm: 13,
                action: PinAction::Open,
                ..
            }
        ));
    }
}
