//! The Raspberry Pi adapter (cargo feature `rppal`; the other hardware adapter is
//! `gpiocdev_backend`). It implements embedded-hal 1.0's `OutputPin` and `SetDutyCycle` for rppal's pins
//! (rppal 0.22 has no embedded-hal 1.0 PWM traits of its own) and opens an
//! [`HBridge`] from a validated [`PinPlan`].
//!
//! - hardware PWM: `rppal::pwm::Pwm` on the plan's channel, through sysfs (needs the
//!   `pwm-2chan` overlay, see `docs/wiring.md`);
//! - software PWM: `rppal::gpio::OutputPin::set_pwm_frequency` (a thread toggling the pin;
//!   duty 0 and 1 are written as plain levels, with no thread);
//! - digital pins: `rppal::gpio::OutputPin`, opened low. Before a pin is configured its level
//!   is read: a pin that is already high is reported in [`RppalBoard::warnings`].
//!
//! rppal compiles on any Linux (it opens `/dev/gpiomem` and sysfs at run time), so this
//! module builds on x86 and armv7 alike; on a machine that is not a Pi, [`open`] fails with
//! [`MotorError::Backend`]. Nothing here has run on hardware in this repository's CI.

use rppal::gpio::{Gpio, Level, OutputPin as RppalOutputPin};
use rppal::pwm::{Channel, Polarity, Pwm};
use rppal::system::{DeviceInfo, SoC};

use crate::hbridge::HBridge;
use crate::plan::{PinKey, PinOutput, PinPlan, PlannedPin, PwmLayout};
use crate::MotorError;

/// An rppal GPIO or PWM error.
#[derive(Debug, thiserror::Error)]
pub enum RppalError {
    /// From `rppal::gpio`.
    #[error(transparent)]
    Gpio(#[from] rppal::gpio::Error),
    /// From `rppal::pwm`.
    #[error(transparent)]
    Pwm(#[from] rppal::pwm::Error),
    /// A hardware PWM channel number rppal does not have.
    #[error("no PWM channel {0}")]
    NoChannel(u8),
}

impl embedded_hal::digital::Error for RppalError {
    fn kind(&self) -> embedded_hal::digital::ErrorKind {
        embedded_hal::digital::ErrorKind::Other
    }
}

impl embedded_hal::pwm::Error for RppalError {
    fn kind(&self) -> embedded_hal::pwm::ErrorKind {
        embedded_hal::pwm::ErrorKind::Other
    }
}

/// A digital output pin.
#[derive(Debug)]
pub struct RppalOutput(RppalOutputPin);

impl embedded_hal::digital::ErrorType for RppalOutput {
    type Error = RppalError;
}

impl embedded_hal::digital::OutputPin for RppalOutput {
    fn set_low(&mut self) -> Result<(), RppalError> {
        self.0.set_low();
        Ok(())
    }

    fn set_high(&mut self) -> Result<(), RppalError> {
        self.0.set_high();
        Ok(())
    }
}

/// The resolution of [`RppalPwm`]'s duty (0.01 %).
pub const DUTY_STEPS: u16 = 10_000;

/// A PWM output: a hardware channel or a software-PWM pin.
#[derive(Debug)]
pub enum RppalPwm {
    /// A hardware PWM channel.
    Hardware(Pwm),
    /// Software PWM on a GPIO pin.
    Software {
        /// The pin.
        pin: RppalOutputPin,
        /// Its PWM frequency, Hz.
        frequency_hz: f64,
    },
}

impl embedded_hal::pwm::ErrorType for RppalPwm {
    type Error = RppalError;
}

impl embedded_hal::pwm::SetDutyCycle for RppalPwm {
    fn max_duty_cycle(&self) -> u16 {
        DUTY_STEPS
    }

    fn set_duty_cycle(&mut self, duty: u16) -> Result<(), RppalError> {
        let fraction = f64::from(duty.min(DUTY_STEPS)) / f64::from(DUTY_STEPS);
        match self {
            RppalPwm::Hardware(pwm) => Ok(pwm.set_duty_cycle(fraction)?),
            RppalPwm::Software { pin, frequency_hz } => {
                if duty == 0 || duty >= DUTY_STEPS {
                    pin.clear_pwm()?;
                    pin.write(if duty == 0 { Level::Low } else { Level::High });
                    Ok(())
                } else {
                    Ok(pin.set_pwm_frequency(*frequency_hz, fraction)?)
                }
            }
        }
    }
}

/// A board driven through rppal.
pub type RppalHBridge = HBridge<RppalPwm, RppalOutput>;

/// A pin that read high when it was opened (before this process drove it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HighAtOpen {
    /// The pin.
    pub key: PinKey,
    /// BCM number.
    pub bcm: u8,
}

impl std::fmt::Display for HighAtOpen {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: BCM {} was high before the motor driver took it (a motor may have moved)",
            self.key, self.bcm
        )
    }
}

/// An opened board, stopped, with what was found on opening.
#[derive(Debug)]
pub struct RppalBoard {
    /// The driver (give it to [`crate::MotorGuard::spawn`]).
    pub driver: RppalHBridge,
    /// Pins that were high before they were configured.
    pub warnings: Vec<HighAtOpen>,
}

/// The PWM layout of the Pi this runs on.
pub fn detect_layout() -> Result<PwmLayout, MotorError> {
    let info = DeviceInfo::new().map_err(|e| MotorError::Backend {
        driver: "rppal",
        source: Box::new(e),
    })?;
    Ok(match info.soc() {
        SoC::Bcm2712 => PwmLayout::Rp1,
        _ => PwmLayout::Bcm283x,
    })
}

fn channel(n: u8) -> Result<Channel, RppalError> {
    match n {
        0 => Ok(Channel::Pwm0),
        1 => Ok(Channel::Pwm1),
        2 => Ok(Channel::Pwm2),
        3 => Ok(Channel::Pwm3),
        _ => Err(RppalError::NoChannel(n)),
    }
}

/// Opens every pin of `plan` (made for [`detect_layout`]'s layout), stops the motors and,
/// on a TB6612FNG, raises STBY.
pub fn open(plan: &PinPlan) -> Result<RppalBoard, MotorError> {
    let gpio = Gpio::new().map_err(|e| MotorError::Backend {
        driver: "rppal",
        source: Box::new(e),
    })?;
    let mut warnings = Vec::new();
    let mut take = |p: &PlannedPin| -> Result<RppalOutputPin, MotorError> {
        let pin = gpio
            .get(p.bcm)
            .map_err(|e| MotorError::pin_open(p, Box::new(RppalError::from(e))))?;
        if pin.read() == Level::High {
            warnings.push(HighAtOpen {
                key: p.key,
                bcm: p.bcm,
            });
        }
        Ok(pin.into_output_low())
    };
    let frequency_hz = plan.frequency_hz();
    let mut pwm_pins = Vec::new();
    let mut digital_pins = Vec::new();
    for p in plan.pins() {
        match p.output {
            PinOutput::HardwarePwm { channel: ch } => {
                let pwm = channel(ch)
                    .and_then(|c| {
                        Ok(Pwm::with_frequency(
                            c,
                            frequency_hz,
                            0.0,
                            Polarity::Normal,
                            true,
                        )?)
                    })
                    .map_err(|e| MotorError::pin_open(p, Box::new(e)))?;
                pwm_pins.push((p.bcm, RppalPwm::Hardware(pwm)));
            }
            PinOutput::SoftwarePwm => {
                let pin = take(p)?;
                pwm_pins.push((p.bcm, RppalPwm::Software { pin, frequency_hz }));
            }
            PinOutput::Digital => digital_pins.push((p.bcm, RppalOutput(take(p)?))),
        }
    }
    let driver = HBridge::from_plan(
        plan,
        |p| crate::hbridge::take_opened(&mut pwm_pins, p.bcm),
        |p| crate::hbridge::take_opened(&mut digital_pins, p.bcm),
    )?;
    Ok(RppalBoard { driver, warnings })
}

pub use crate::hbridge::NotOpened;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channel_numbers_map_to_rppal_channels() {
        assert_eq!(channel(0).unwrap(), Channel::Pwm0);
        assert_eq!(channel(3).unwrap(), Channel::Pwm3);
        assert!(matches!(channel(4), Err(RppalError::NoChannel(4))));
    }

    #[test]
    fn open_without_a_pi_is_a_clear_error_not_a_panic() {
        // On a development machine or CI there is no Raspberry Pi GPIO; on a Pi this test
        // would open real pins, so it only runs where /dev/gpiomem is absent.
        if std::path::Path::new("/dev/gpiomem").exists() {
            return;
        }
        let plan = PinPlan::new(&crate::plan::PlanRequest {
            board: crate::plan::Board::L298n,
            left: crate::plan::SidePins {
                pwm: Some(12),
                in1: Some(23),
                in2: Some(24),
                invert: false,
            },
            right: crate::plan::SidePins {
                pwm: Some(13),
                in1: Some(25),
                in2: Some(26),
                invert: false,
            },
            standby: None,
            pwm: crate::plan::PwmMode::Auto,
            layout: PwmLayout::Bcm283x,
            frequency_hz: 1000.0,
            stop_mode: crate::StopMode::Coast,
        })
        .unwrap();
        let err = open(&plan).unwrap_err();
        assert!(
            matches!(
                err,
                MotorError::Backend {
                    driver: "rppal",
                    ..
                }
            ),
            "{err:?}"
        );
        // Not a Pi: the model cannot be detected either.
        assert!(detect_layout().is_err());
    }
}
