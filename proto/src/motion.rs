//! The vendor's motion file format: one sample per line, joint positions in servo pulses.
//!
//! A line is `period_ms,2,<21 pulse values>,<trailing fields>`: the sampling period in ms
//! (1 in the HOAP-2 walk), an unused field, then the joints in the order of [`FILE_JOINTS`]
//! (`../shared/data/hoap2/NOTICE.md`). Trailing fields (`60,R,R,R`) carry no joint data. Joints
//! not in the file (the hands and the head) stay at 0. Pulses become radians with
//! [`crate::pulse::pulses_to_rad`].
//!
//! A malformed line, or one that puts a joint outside its limits, is refused with its line
//! number. [`Motion::sample`] plays the motion back at any time, interpolating linearly.

use std::path::Path;

use crate::joint::{Joint, JointAngles};
use crate::pulse::pulses_to_rad;

/// The joints of a motion file's pulse columns (2 to 22), in file order.
pub const FILE_JOINTS: [Joint; 21] = [
    Joint::RlegJoint1,
    Joint::RlegJoint2,
    Joint::RlegJoint3,
    Joint::RlegJoint4,
    Joint::RlegJoint5,
    Joint::RlegJoint6,
    Joint::RarmJoint1,
    Joint::RarmJoint2,
    Joint::RarmJoint3,
    Joint::RarmJoint4,
    Joint::LlegJoint1,
    Joint::LlegJoint2,
    Joint::LlegJoint3,
    Joint::LlegJoint4,
    Joint::LlegJoint5,
    Joint::LlegJoint6,
    Joint::LarmJoint1,
    Joint::LarmJoint2,
    Joint::LarmJoint3,
    Joint::LarmJoint4,
    Joint::BodyJoint1,
];

/// Fields before the pulse columns.
const LEADING_FIELDS: usize = 2;

/// A motion file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum MotionError {
    /// The file could not be read.
    #[error("cannot read motion file {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// A line is malformed or out of range.
    #[error("{origin}:{line}: {message}")]
    Line {
        /// The file.
        origin: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The file holds no samples.
    #[error("{0}: no motion samples")]
    Empty(String),
}

/// A joint trajectory: poses with their start times.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    poses: Vec<JointAngles>,
    start_s: Vec<f64>,
    duration_s: f64,
}

impl Motion {
    /// Reads a vendor motion file.
    pub fn load(path: &Path) -> Result<Motion, MotionError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| MotionError::Read { path: path.display().to_string(), source })?;
        Motion::parse(&text, &path.display().to_string())
    }

    /// Parses vendor motion text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Motion, MotionError> {
        let mut poses = Vec::new();
        let mut start_s = Vec::new();
        let mut t_ms: u64 = 0;
        for (i, raw) in text.lines().enumerate() {
            let line = raw.trim();
            if line.is_empty() {
                continue;
            }
            let err = |message: String| MotionError::Line { origin: origin.to_owned(), line: i + 1, message };
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            if fields.len() < LEADING_FIELDS + FILE_JOINTS.len() {
                return Err(err(format!(
                    "expected at least {} comma-separated fields (period, 2, then 21 joint pulses), found {}",
                    LEADING_FIELDS + FILE_JOINTS.len(),
                    fields.len()
                )));
            }
            let period_ms: u64 = fields[0].parse().ok().filter(|p| *p >= 1).ok_or_else(|| {
                err(format!("field 1 (sampling period in ms) must be a whole number ≥ 1, got {:?}", fields[0]))
            })?;
            let mut pose = JointAngles::splat(0.0);
            for (k, joint) in FILE_JOINTS.iter().enumerate() {
                let field = fields[LEADING_FIELDS + k];
                let pulses: i32 = field.parse().map_err(|_| {
                    err(format!(
                        "field {} ({joint}) must be a whole number of pulses, got {field:?}",
                        LEADING_FIELDS + k + 1
                    ))
                })?;
                let angle = pulses_to_rad(*joint, pulses);
                let l = joint.limits();
                if !l.contains(angle) {
                    return Err(err(format!(
                        "{joint} at {pulses} pulses is {angle:.4} rad, outside its limits [{}, {}]",
                        l.min_rad, l.max_rad
                    )));
                }
                pose[*joint] = angle;
            }
            poses.push(pose);
            start_s.push(t_ms as f64 * 1e-3);
            t_ms += period_ms;
        }
        if poses.is_empty() {
            return Err(MotionError::Empty(origin.to_owned()));
        }
        Ok(Motion { poses, start_s, duration_s: t_ms as f64 * 1e-3 })
    }

    /// A motion from poses sampled every `period_s`.
    pub fn from_poses(poses: Vec<JointAngles>, period_s: f64) -> Option<Motion> {
        if poses.is_empty() || period_s.is_nan() || period_s <= 0.0 {
            return None;
        }
        let start_s = (0..poses.len()).map(|i| i as f64 * period_s).collect();
        let duration_s = poses.len() as f64 * period_s;
        Some(Motion { poses, start_s, duration_s })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.poses.len()
    }

    /// Whether there are no samples (never true for a loaded motion).
    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    /// Total duration (s): the last sample's start plus its period.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// The samples, in order.
    pub fn poses(&self) -> &[JointAngles] {
        &self.poses
    }

    /// The first pose.
    pub fn first_pose(&self) -> &JointAngles {
        &self.poses[0]
    }

    /// The pose at `t_s`, interpolated linearly between samples, held before the start and
    /// after the last sample.
    pub fn sample(&self, t_s: f64) -> JointAngles {
        let last = self.poses.len() - 1;
        if t_s.is_nan() || t_s <= self.start_s[0] {
            return self.poses[0];
        }
        if t_s >= self.start_s[last] {
            return self.poses[last];
        }
        // First sample starting after t_s; the samples are evenly spaced in the usual case.
        let i = self.start_s.partition_point(|s| *s <= t_s);
        let (t0, t1) = (self.start_s[i - 1], self.start_s[i]);
        let w = (t_s - t0) / (t1 - t0);
        let (a, b) = (&self.poses[i - 1], &self.poses[i]);
        let mut out = *a;
        for j in Joint::ALL {
            out[j] = a[j] + w * (b[j] - a[j]);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LINE: &str = "1,2,-2,-3,4178,8357,-4598,-3,18807,-2091,-2090,5222,-2,-3,-4180,-8360,4595,0,-18811,2087,2087,-5228,3,60,R,R,R";

    #[test]
    fn a_vendor_line_is_the_crouch() {
        let m = Motion::parse(&format!("{LINE}\n{LINE}\n"), "test").expect("valid");
        assert_eq!(m.len(), 2);
        assert!((m.duration_s() - 0.002).abs() < 1e-12);
        let p = m.first_pose();
        assert!((p[Joint::LlegJoint4].to_degrees() - 40.0).abs() < 0.01);
        assert!((p[Joint::RlegJoint3].to_degrees() + 20.0).abs() < 0.01);
        assert!((p[Joint::LarmJoint1].to_degrees() - 90.0).abs() < 0.01);
        assert_eq!(p[Joint::HeadJoint1], 0.0);
        assert_eq!(p[Joint::LarmJoint5], 0.0);
    }

    #[test]
    fn malformed_lines_are_refused_with_their_number() {
        let bad = LINE.replace(",8357,", ",83x7,");
        let e = Motion::parse(&format!("{LINE}\n{bad}\n"), "walk.csv").expect_err("bad pulse").to_string();
        assert!(e.starts_with("walk.csv:2:") && e.contains("rleg_joint_4"), "{e}");
        let e = Motion::parse("1,2,3\n", "m").expect_err("short").to_string();
        assert!(e.starts_with("m:1:") && e.contains("at least 23"), "{e}");
        let e = Motion::parse(&LINE.replacen("1,", "0,", 1), "m").expect_err("period").to_string();
        assert!(e.contains("period"), "{e}");
        let knee_bent_backwards = LINE.replace(",8357,", ",-8357,");
        let e = Motion::parse(&knee_bent_backwards, "m").expect_err("limits").to_string();
        assert!(e.contains("outside its limits"), "{e}");
        assert!(matches!(Motion::parse("\n\n", "m"), Err(MotionError::Empty(_))));
    }

    #[test]
    fn sampling_interpolates_and_holds_the_ends() {
        let mut a = JointAngles::splat(0.0);
        let mut b = a;
        a[Joint::LlegJoint4] = 0.2;
        b[Joint::LlegJoint4] = 0.4;
        let m = Motion::from_poses(vec![a, b], 0.001).expect("two poses");
        assert_eq!(m.sample(-1.0)[Joint::LlegJoint4], 0.2);
        assert!((m.sample(0.00025)[Joint::LlegJoint4] - 0.25).abs() < 1e-12);
        assert_eq!(m.sample(0.5)[Joint::LlegJoint4], 0.4);
    }
}
