//! `[motors]`: the driver board, its pins (`[motors.left]`, `[motors.right]`) and the shaping
//! of commands, read into the motor crate's `MotorsConfig` and checked by its own rules
//! (`docs/wiring.md` documents every key).

use follower_motor::config::{MotorsConfig, SideConfig};

use super::reader::Section;

/// Reads `[motors]`.
pub(super) fn read(s: &mut Section<'_>) -> MotorsConfig {
    let mut c = MotorsConfig::default();
    s.set("driver", &mut c.driver);
    s.set("backend", &mut c.backend);
    s.set("gpiochip", &mut c.gpiochip);
    s.set("pi_model", &mut c.pi_model);
    s.set("pwm", &mut c.pwm);
    s.set("pwm_frequency_hz", &mut c.pwm_frequency_hz);
    s.set("stop_mode", &mut c.stop_mode);
    s.set("timeout_ms", &mut c.timeout_ms);
    s.set("tick_ms", &mut c.tick_ms);
    s.set("reversal_dwell_ms", &mut c.reversal_dwell_ms);
    s.set("min_duty", &mut c.min_duty);
    s.set("max_duty", &mut c.max_duty);
    s.set("slew_per_s", &mut c.slew_per_s);
    s.set("max_accel_m_s2", &mut c.max_accel_m_s2);
    s.set("max_decel_m_s2", &mut c.max_decel_m_s2);
    s.set("lag_s", &mut c.lag_s);
    s.set("wheel_base_m", &mut c.wheel_base_m);
    s.set("max_wheel_speed_m_s", &mut c.max_wheel_speed_m_s);
    s.set("standby_pin", &mut c.standby_pin);
    if let Some(left) = s.table("left", side) {
        c.left = left;
    }
    if let Some(right) = s.table("right", side) {
        c.right = right;
    }
    s.push(c.validate());
    c
}

/// Reads `[motors.left]` or `[motors.right]`.
fn side(s: &mut Section<'_>) -> SideConfig {
    let mut c = SideConfig::default();
    s.set("pwm_pin", &mut c.pwm_pin);
    s.set("in1_pin", &mut c.in1_pin);
    s.set("in2_pin", &mut c.in2_pin);
    s.set("invert", &mut c.invert);
    c
}

#[cfg(test)]
mod tests {
    use follower_motor::config::{Backend, DriverKind};

    use crate::config::tests::{keys, texts};
    use crate::config::Config;

    #[test]
    fn motors_are_the_motor_crates_rules() {
        let c = Config::parse(
            "[motors]\ndriver = \"mock\"\nwheel_base_m = 0.2\nbackend = \"rppal\"\n\
             gpiochip = \"/dev/gpiochip4\"\n",
            "t",
        )
        .unwrap();
        assert_eq!(c.motors.wheel_base_m, 0.2);
        assert_eq!(c.motors.backend, Backend::Rppal);
        assert_eq!(c.motors.gpiochip, std::path::Path::new("/dev/gpiochip4"));
        let k = keys("[motors]\ndriver = \"l298n\"\n");
        assert!(!k.is_empty());
        assert!(k.iter().all(|k| k.starts_with("motors.")), "{k:?}");
    }

    #[test]
    fn every_wrong_key_type_and_table_is_named_by_its_full_key() {
        assert_eq!(
            texts("[motors]\nwheel_base_m = \"wide\"\n"),
            ["motors.wheel_base_m: invalid type: string \"wide\", expected f64"]
        );
        assert_eq!(
            texts("motors = 3\n"),
            ["motors: must be a table ([motors]), got integer"]
        );
        assert_eq!(
            keys(
                "[motors]\ndriverr = \"l298n\"\ntimeout_ms = -5\ngpiochip = 0\n\
                 backend = \"wiringpi\"\nleft = { pwm = 12, pwm_pin = \"twelve\" }\nright = 4\n"
            ),
            [
                "motors.driverr",
                "motors.backend",
                "motors.gpiochip",
                "motors.timeout_ms",
                "motors.left.pwm",
                "motors.left.pwm_pin",
                "motors.right",
            ]
        );
        assert_eq!(keys("[motors]\ndriver = \"l293d\"\n"), ["motors.driver"]);
        // A wrong-typed pin is one problem, not also a missing one.
        assert_eq!(
            keys(
                "[motors]\ndriver = \"l298n\"\n[motors.left]\npwm_pin = \"twelve\"\nin1_pin = 5\n\
                 in2_pin = 6\n[motors.right]\npwm_pin = 13\nin1_pin = 20\nin2_pin = 21\n"
            ),
            ["motors.left.pwm_pin"]
        );
    }

    #[test]
    fn every_toml_block_in_the_wiring_doc_is_valid() {
        let doc = include_str!("../../../../docs/wiring.md");
        let mut blocks = 0;
        let mut rest = doc;
        while let Some(start) = rest.find("```toml\n") {
            let body = &rest[start + 8..];
            let end = body.find("```").unwrap();
            let c = Config::parse(&body[..end], "wiring.md")
                .unwrap_or_else(|e| panic!("{e:?}\n{}", &body[..end]));
            assert!(c.motors.driver != DriverKind::Mock);
            blocks += 1;
            rest = &body[end..];
        }
        assert!(blocks >= 3, "one block per board, found {blocks}");
    }
}
