//! The vendor's servo pulse convention: 209 pulses per degree, with a sign per joint.
//!
//! `radians = pulses × π / 180 / k`, where `k = ±209` per joint as given in
//! `../shared/data/hoap2/NOTICE.md`. The hands (arm joint 5) and the head are not in the vendor
//! motion files, and the notice gives them no sign; this crate takes `+209` for them.
//!
//! Both directions are exact for whole pulses: `rad_to_pulses(j, pulses_to_rad(j, p)) == p`
//! for every `p` a joint can reach (tested over ±10⁶ pulses).

use crate::joint::Joint;

/// Servo pulses per degree of joint rotation (HOAP-2 manual, thesis §4.1.2).
pub const PULSES_PER_DEGREE: f64 = 209.0;

/// The sign of `k` for a joint: `+1` or `−1`.
pub const fn pulse_sign(joint: Joint) -> i32 {
    use Joint::*;
    match joint {
        LlegJoint4 | LlegJoint5 | LlegJoint6 | LarmJoint1 | LarmJoint3 => -1,
        RlegJoint3 | RlegJoint6 | RarmJoint3 | RarmJoint4 => -1,
        _ => 1,
    }
}

/// Vendor pulses to joint radians.
pub fn pulses_to_rad(joint: Joint, pulses: i32) -> f64 {
    f64::from(pulses) * std::f64::consts::PI / 180.0 / (f64::from(pulse_sign(joint)) * PULSES_PER_DEGREE)
}

/// A joint angle that has no pulse value.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("{joint}: angle {angle_rad} rad cannot be expressed in servo pulses")]
pub struct PulseRangeError {
    /// The joint.
    pub joint: Joint,
    /// The angle that was asked for.
    pub angle_rad: f64,
}

/// Joint radians to the nearest whole vendor pulse. Non-finite angles, and angles too large for
/// an `i32` pulse count, are an error.
pub fn rad_to_pulses(joint: Joint, angle_rad: f64) -> Result<i32, PulseRangeError> {
    let pulses = (angle_rad * 180.0 / std::f64::consts::PI * f64::from(pulse_sign(joint)) * PULSES_PER_DEGREE).round();
    if pulses.is_finite() && pulses >= f64::from(i32::MIN) && pulses <= f64::from(i32::MAX) {
        // In range and integral, so the cast is exact.
        Ok(pulses as i32)
    } else {
        Err(PulseRangeError { joint, angle_rad })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_exact_for_every_pulse() {
        for j in Joint::ALL {
            for p in -1_000_000..=1_000_000 {
                assert_eq!(rad_to_pulses(j, pulses_to_rad(j, p)), Ok(p), "{j} {p}");
            }
        }
    }

    #[test]
    fn first_vendor_line_is_the_symmetric_crouch() {
        // NOTICE.md: hip pitch −20°, knee +40°, ankle pitch −22° on both legs, arms at +90°.
        let deg = |j, p| pulses_to_rad(j, p).to_degrees();
        assert!((deg(Joint::RlegJoint3, 4178) - -19.99).abs() < 0.01);
        assert!((deg(Joint::LlegJoint3, -4180) - -20.0).abs() < 0.01);
        assert!((deg(Joint::RlegJoint4, 8357) - 39.99).abs() < 0.01);
        assert!((deg(Joint::LlegJoint4, -8360) - 40.0).abs() < 0.01);
        assert!((deg(Joint::RlegJoint5, -4598) - -22.0).abs() < 0.01);
        assert!((deg(Joint::LlegJoint5, 4595) - -21.99).abs() < 0.01);
        assert!((deg(Joint::RarmJoint1, 18807) - 89.99).abs() < 0.01);
        assert!((deg(Joint::LarmJoint1, -18811) - 90.0).abs() < 0.01);
        assert!((deg(Joint::RarmJoint4, 5222) - -24.99).abs() < 0.01);
        assert!((deg(Joint::LarmJoint4, -5228) - -25.01).abs() < 0.01);
    }

    #[test]
    fn non_finite_angles_are_refused() {
        assert!(rad_to_pulses(Joint::BodyJoint1, f64::NAN).is_err());
        assert!(rad_to_pulses(Joint::BodyJoint1, f64::INFINITY).is_err());
        assert!(rad_to_pulses(Joint::BodyJoint1, 1e12).is_err());
    }
}
