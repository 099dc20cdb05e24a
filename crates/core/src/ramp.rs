//! The one rule a speed ramp needs to choose its limit: whether a change of speed slows the
//! wheel down (the braking limit applies) or speeds it up (the acceleration limit). The motor
//! driver's slew limiter (`follower-motor`) and the controller's model of the robot's motion
//! (`follower-control`) both ramp by it, so the model predicts the ramp the motors get.

/// Whether going from speed `from` to speed `to` (signed, any unit) slows down: the new speed
/// is no larger in magnitude, or the direction reverses (through zero, which is braking first).
///
/// ```
/// use follower_core::ramp::slows_down;
/// assert!(slows_down(0.5, 0.2)); // less speed, same direction
/// assert!(slows_down(0.5, -0.1)); // a reversal brakes through zero
/// assert!(slows_down(0.3, 0.3)); // holding speed needs no acceleration
/// assert!(!slows_down(0.2, 0.5)); // more speed
/// assert!(!slows_down(0.0, -0.4)); // from standstill either way is speeding up
/// ```
pub fn slows_down(from: f64, to: f64) -> bool {
    to.abs() <= from.abs() || to * from < 0.0
}
