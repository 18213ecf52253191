//! The HOAP-2's 25 joints: names, order, position limits and motor limits.
//!
//! Figures are from `../shared/docs/hoap2-model.md` §1.2 (the Webots HOAP-2 model): every motor
//! turns at most 5 rad/s with at most 9 N·m, and the position limits are the motor limits.
//! [`Joint::ALL`] fixes the canonical order used everywhere in this project, on the wire too:
//! body, left leg 1–6, right leg 1–6, left arm 1–5, right arm 1–5, head 1–2.

use std::fmt;
use std::ops::{Index, IndexMut};
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// Number of joints (motors) of the HOAP-2.
pub const JOINT_COUNT: usize = 25;

/// Speed limit of every HOAP-2 motor (rad/s).
pub const MAX_VELOCITY_RAD_S: f64 = 5.0;

/// Torque limit of every HOAP-2 motor (N·m).
pub const MAX_TORQUE_NM: f64 = 9.0;

/// One of the HOAP-2's 25 revolute joints, named as in the vendor and Webots models.
///
/// The discriminant is the joint's index in [`Joint::ALL`] and on the wire.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
#[allow(missing_docs)] // The variant names are the joint names; the table in `SPECS` documents them.
pub enum Joint {
    BodyJoint1 = 0,
    LlegJoint1,
    LlegJoint2,
    LlegJoint3,
    LlegJoint4,
    LlegJoint5,
    LlegJoint6,
    RlegJoint1,
    RlegJoint2,
    RlegJoint3,
    RlegJoint4,
    RlegJoint5,
    RlegJoint6,
    LarmJoint1,
    LarmJoint2,
    LarmJoint3,
    LarmJoint4,
    LarmJoint5,
    RarmJoint1,
    RarmJoint2,
    RarmJoint3,
    RarmJoint4,
    RarmJoint5,
    HeadJoint1,
    HeadJoint2,
}

/// Position range of a joint, in radians (inclusive).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lowest allowed angle (rad).
    pub min_rad: f64,
    /// Highest allowed angle (rad).
    pub max_rad: f64,
}

impl JointLimits {
    /// True when `angle_rad` lies within the range (NaN is never within).
    pub fn contains(&self, angle_rad: f64) -> bool {
        angle_rad >= self.min_rad && angle_rad <= self.max_rad
    }

    /// `angle_rad` moved into the range. NaN maps to the range's midpoint, so that a corrupt
    /// value can never reach a motor.
    pub fn clamp(&self, angle_rad: f64) -> f64 {
        if angle_rad.is_nan() {
            0.5 * (self.min_rad + self.max_rad)
        } else {
            angle_rad.clamp(self.min_rad, self.max_rad)
        }
    }
}

/// Static facts about one joint.
struct JointSpec {
    name: &'static str,
    limits: JointLimits,
}

const fn spec(name: &'static str, min_rad: f64, max_rad: f64) -> JointSpec {
    JointSpec { name, limits: JointLimits { min_rad, max_rad } }
}

/// Names and motor position limits, in [`Joint::ALL`] order (hoap2-model.md §1.2).
// The limits are the sheet's figures as printed; some are close to π/2 or π/3 but are not them.
#[allow(clippy::approx_constant)]
const SPECS: [JointSpec; JOINT_COUNT] = [
    spec("body_joint_1", -0.017453, 1.5708),
    spec("lleg_joint_1", -0.541052, 1.58825),
    spec("lleg_joint_2", -0.36652, 0.541052),
    spec("lleg_joint_3", -1.43117, 1.23918),
    spec("lleg_joint_4", -0.017453, 2.26893),
    spec("lleg_joint_5", -1.06465, 1.06465),
    spec("lleg_joint_6", -0.43633, 0.43633),
    spec("rleg_joint_1", -1.58825, 0.541052),
    spec("rleg_joint_2", -0.541052, 0.36652),
    spec("rleg_joint_3", -1.43117, 1.23918),
    spec("rleg_joint_4", -0.017453, 2.26893),
    spec("rleg_joint_5", -1.06465, 1.06465),
    spec("rleg_joint_6", -0.43633, 0.43633),
    spec("larm_joint_1", -1.5882, 2.6354),
    spec("larm_joint_2", -0.0175, 1.6755),
    spec("larm_joint_3", -1.5882, 1.5882),
    spec("larm_joint_4", -2.0071, 0.01745),
    spec("larm_joint_5", -1.0472, 1.0472),
    spec("rarm_joint_1", -1.5882, 2.6354),
    spec("rarm_joint_2", -1.6755, 0.0175),
    spec("rarm_joint_3", -1.5882, 1.5882),
    spec("rarm_joint_4", -2.0071, 0.01745),
    spec("rarm_joint_5", -1.0472, 1.0472),
    spec("head_joint_1", -1.0472, 1.0472),
    spec("head_joint_2", -0.2618, 1.0472),
];

impl Joint {
    /// All joints in canonical order; `Joint::ALL[j as usize] == j`.
    pub const ALL: [Joint; JOINT_COUNT] = [
        Joint::BodyJoint1,
        Joint::LlegJoint1,
        Joint::LlegJoint2,
        Joint::LlegJoint3,
        Joint::LlegJoint4,
        Joint::LlegJoint5,
        Joint::LlegJoint6,
        Joint::RlegJoint1,
        Joint::RlegJoint2,
        Joint::RlegJoint3,
        Joint::RlegJoint4,
        Joint::RlegJoint5,
        Joint::RlegJoint6,
        Joint::LarmJoint1,
        Joint::LarmJoint2,
        Joint::LarmJoint3,
        Joint::LarmJoint4,
        Joint::LarmJoint5,
        Joint::RarmJoint1,
        Joint::RarmJoint2,
        Joint::RarmJoint3,
        Joint::RarmJoint4,
        Joint::RarmJoint5,
        Joint::HeadJoint1,
        Joint::HeadJoint2,
    ];

    /// The joint's index in [`Joint::ALL`] and in every [`JointMap`].
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The joint at `index`, if there is one.
    pub fn from_index(index: usize) -> Option<Joint> {
        Joint::ALL.get(index).copied()
    }

    /// The vendor/Webots name, e.g. `"lleg_joint_3"`.
    pub const fn name(self) -> &'static str {
        SPECS[self as usize].name
    }

    /// The motor position limits.
    pub const fn limits(self) -> JointLimits {
        SPECS[self as usize].limits
    }
}

impl fmt::Display for Joint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A joint name that names no HOAP-2 joint.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown joint name {0:?} (expected e.g. body_joint_1, lleg_joint_1..6, rarm_joint_1..5, head_joint_1..2)")]
pub struct UnknownJoint(pub String);

impl FromStr for Joint {
    type Err = UnknownJoint;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Joint::ALL.iter().copied().find(|j| j.name() == s).ok_or_else(|| UnknownJoint(s.to_owned()))
    }
}

/// One value per joint, indexed by [`Joint`]. On the wire it is 25 values in canonical order.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct JointMap<T>(pub [T; JOINT_COUNT]);

impl<T: Copy> JointMap<T> {
    /// Every joint set to `value`.
    pub const fn splat(value: T) -> Self {
        JointMap([value; JOINT_COUNT])
    }
}

impl<T> JointMap<T> {
    /// `(joint, value)` pairs in canonical order.
    pub fn iter(&self) -> impl Iterator<Item = (Joint, &T)> {
        Joint::ALL.iter().copied().zip(self.0.iter())
    }
}

impl<T: Default + Copy> Default for JointMap<T> {
    fn default() -> Self {
        JointMap([T::default(); JOINT_COUNT])
    }
}

impl<T> Index<Joint> for JointMap<T> {
    type Output = T;
    fn index(&self, joint: Joint) -> &T {
        &self.0[joint.index()]
    }
}

impl<T> IndexMut<Joint> for JointMap<T> {
    fn index_mut(&mut self, joint: Joint) -> &mut T {
        &mut self.0[joint.index()]
    }
}

/// Joint angles in radians.
pub type JointAngles = JointMap<f64>;

impl JointAngles {
    /// The first joint whose angle is outside its limits (or NaN), with that angle.
    pub fn first_out_of_limits(&self) -> Option<(Joint, f64)> {
        self.iter().find(|(j, a)| !j.limits().contains(**a)).map(|(j, a)| (j, *a))
    }

    /// Every angle clamped into its joint's limits.
    pub fn clamped_to_limits(&self) -> JointAngles {
        let mut out = *self;
        for j in Joint::ALL {
            out[j] = j.limits().clamp(self[j]);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn order_names_and_indices_agree() {
        for (i, j) in Joint::ALL.iter().enumerate() {
            assert_eq!(j.index(), i);
            assert_eq!(Joint::from_index(i), Some(*j));
            assert_eq!(j.name().parse::<Joint>(), Ok(*j));
        }
        assert_eq!(Joint::from_index(JOINT_COUNT), None);
        assert!("lleg_joint_7".parse::<Joint>().is_err());
        assert_eq!(Joint::RlegJoint3.to_string(), "rleg_joint_3");
        assert_eq!(Joint::HeadJoint2.name(), "head_joint_2");
    }

    #[test]
    fn limits_match_the_fact_sheet_and_are_ordered() {
        for j in Joint::ALL {
            let l = j.limits();
            assert!(l.min_rad < l.max_rad, "{j}");
        }
        // Mirrored ranges (hoap2-model.md §1.2, "Points to note").
        assert_eq!(Joint::LlegJoint1.limits().max_rad, -Joint::RlegJoint1.limits().min_rad);
        assert_eq!(Joint::LlegJoint2.limits().min_rad, -Joint::RlegJoint2.limits().max_rad);
        assert_eq!(Joint::LarmJoint2.limits().max_rad, -Joint::RarmJoint2.limits().min_rad);
        assert_eq!(Joint::LlegJoint4.limits().max_rad, 2.26893);
    }

    #[test]
    fn clamp_handles_nan_and_bounds() {
        let l = Joint::LlegJoint4.limits();
        assert_eq!(l.clamp(10.0), l.max_rad);
        assert_eq!(l.clamp(-10.0), l.min_rad);
        assert!(l.contains(l.clamp(f64::NAN)));
        assert!(!l.contains(f64::NAN));
        let mut a = JointAngles::splat(0.0);
        assert_eq!(a.first_out_of_limits(), None);
        a[Joint::LlegJoint4] = -1.0;
        assert_eq!(a.first_out_of_limits(), Some((Joint::LlegJoint4, -1.0)));
        assert_eq!(a.clamped_to_limits().first_out_of_limits(), None);
    }
}
