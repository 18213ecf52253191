//! The simulation's settings: solver, servos, IMU, fall detection and perturbations.
//!
//! Deserialised from the `[sim]` section of the robot-server's configuration, or built in code
//! for training. Unknown keys are refused; [`SimConfig::validate`] names the key of any value out
//! of range. [`SimConfig::default`] is the model this project calibrated (see `docs/decisions.md`).

use serde::{Deserialize, Serialize};

/// Which description of the robot to simulate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    /// All 25 joints, as in `config/hoap2/hoap2.xml`. What the server serves.
    Full,
    /// The joints the vendor walk holds still (body, hip yaws, arm joints 2–5, head) welded at
    /// their walk values and their links merged into their parents: 12 joints instead of 25,
    /// for faster training.
    Reduced,
}

/// How rapier represents the joints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum JointModel {
    /// Reduced coordinates (rapier multibody): joints hold exactly.
    Multibody,
    /// Impulse constraints between free bodies.
    Impulse,
}

/// Position servo of every joint: a PD motor with saturated torque.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoConfig {
    /// Stiffness (N·m/rad).
    pub kp_nm_per_rad: f64,
    /// Damping (N·m·s/rad).
    pub kv_nm_s_per_rad: f64,
    /// Torque limit (N·m); the HOAP-2's motors give 9.
    pub max_torque_nm: f64,
}

/// The simulated torso IMU's errors.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuConfig {
    /// Constant gyro bias, body x/y/z (rad/s).
    pub gyro_bias_rad_s: [f64; 3],
    /// Gyro white noise, standard deviation per sample (rad/s).
    pub gyro_noise_rad_s: f64,
    /// Accelerometer white noise, standard deviation per sample (m/s²).
    pub accel_noise_m_s2: f64,
}

/// Robustness perturbations (thesis, further work): all off by default.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerturbationConfig {
    /// Ground tilt about the world x axis (rad); positive lowers the robot's right side. The robot
    /// is placed upright with level soles, so it stands on tilts up to about 0.05 rad.
    pub ground_roll_rad: f64,
    /// Ground tilt about the world y axis (rad); positive lowers the ground ahead.
    pub ground_pitch_rad: f64,
    /// Mass added to the left hand (kg; negative values are refused).
    pub left_hand_mass_kg: f64,
    /// Coulomb friction between the soles and the ground (1.0 in the Webots model).
    pub friction: f64,
}

/// The whole simulation configuration.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// The physics engine.
    pub engine: crate::engine::EngineKind,
    /// An MJCF description to load instead of the shipped `config/hoap2/hoap2.xml` (compiled
    /// in). It must name the same bodies, joints, actuators and sole geoms.
    pub model_file: Option<std::path::PathBuf>,
    /// Robot description variant.
    pub model: ModelKind,
    /// Joint representation.
    pub joints: JointModel,
    /// Physics step (ms).
    pub step_ms: f64,
    /// Constraint solver iterations per step.
    pub solver_iterations: usize,
    /// Servos.
    pub servo: ServoConfig,
    /// IMU errors.
    pub imu: ImuConfig,
    /// Torso tilt from upright beyond which the robot counts as fallen (rad).
    pub fall_tilt_rad: f64,
    /// Time the start stance settles on the ground before the snapshot (s).
    pub settle_s: f64,
    /// Perturbations.
    pub perturbation: PerturbationConfig,
    /// Seed of the IMU noise.
    pub seed: u64,
    /// rapier only: the torso's horizontal distance from rapier's origin (m) at which the robot
    /// is moved back to it, to keep `f32`'s resolution (`docs/decisions.md` §47); 0: never.
    pub recentre_m: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            engine: crate::engine::EngineKind::Rapier,
            model_file: None,
            model: ModelKind::Full,
            joints: JointModel::Multibody,
            step_ms: 1.0,
            solver_iterations: 1,
            servo: ServoConfig { kp_nm_per_rad: 100.0, kv_nm_s_per_rad: 2.0, max_torque_nm: 9.0 },
            imu: ImuConfig { gyro_bias_rad_s: [0.0; 3], gyro_noise_rad_s: 0.0, accel_noise_m_s2: 0.0 },
            fall_tilt_rad: 0.7,
            settle_s: 1.0,
            perturbation: PerturbationConfig {
                ground_roll_rad: 0.0,
                ground_pitch_rad: 0.0,
                left_hand_mass_kg: 0.0,
                friction: 1.0,
            },
            seed: 0,
            recentre_m: 1.0,
        }
    }
}

/// A simulation setting out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("sim.{key}: {message}")]
pub struct SimConfigError {
    /// The key under `[sim]`.
    pub key: &'static str,
    /// What is wrong.
    pub message: String,
}

fn within(key: &'static str, v: f64, lo: f64, hi: f64) -> Result<(), SimConfigError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(SimConfigError { key, message: format!("must be within {lo}..={hi}, got {v}") })
    }
}

impl SimConfig {
    /// Checks every value's range.
    pub fn validate(&self) -> Result<(), SimConfigError> {
        if self.engine == crate::engine::EngineKind::Mujoco && self.model == ModelKind::Reduced {
            return Err(SimConfigError {
                key: "model",
                message: "the reduced model is rapier's speed lever; MuJoCo runs the full model".into(),
            });
        }
        if self.engine == crate::engine::EngineKind::Mujoco && self.joints == JointModel::Impulse {
            return Err(SimConfigError {
                key: "joints",
                message: "impulse joints are rapier's; MuJoCo uses its own".into(),
            });
        }
        within("step_ms", self.step_ms, 0.1, 20.0)?;
        if !(1..=64).contains(&self.solver_iterations) {
            return Err(SimConfigError {
                key: "solver_iterations",
                message: format!("must be 1..=64, got {}", self.solver_iterations),
            });
        }
        within("servo.kp_nm_per_rad", self.servo.kp_nm_per_rad, 0.0, 10_000.0)?;
        within("servo.kv_nm_s_per_rad", self.servo.kv_nm_s_per_rad, 0.0, 1_000.0)?;
        within("servo.max_torque_nm", self.servo.max_torque_nm, 0.0, 100.0)?;
        for b in self.imu.gyro_bias_rad_s {
            within("imu.gyro_bias_rad_s", b, -1.0, 1.0)?;
        }
        within("imu.gyro_noise_rad_s", self.imu.gyro_noise_rad_s, 0.0, 1.0)?;
        within("imu.accel_noise_m_s2", self.imu.accel_noise_m_s2, 0.0, 10.0)?;
        within("fall_tilt_rad", self.fall_tilt_rad, 0.05, 1.5)?;
        within("settle_s", self.settle_s, 0.0, 10.0)?;
        within("perturbation.ground_roll_rad", self.perturbation.ground_roll_rad, -0.3, 0.3)?;
        within("perturbation.ground_pitch_rad", self.perturbation.ground_pitch_rad, -0.3, 0.3)?;
        within("perturbation.left_hand_mass_kg", self.perturbation.left_hand_mass_kg, 0.0, 2.0)?;
        within("perturbation.friction", self.perturbation.friction, 0.05, 3.0)?;
        // Within the ground slab with room to spare (20 m each way, engine/rapier/model.rs).
        within("recentre_m", self.recentre_m, 0.0, 10.0)
    }

    /// The physics step in seconds.
    pub fn step_s(&self) -> f64 {
        self.step_ms * 1e-3
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_errors_name_the_key() {
        SimConfig::default().validate().expect("default");
        let c = SimConfig { step_ms: 0.0, ..SimConfig::default() };
        assert!(c.validate().expect_err("range").to_string().starts_with("sim.step_ms"));
        let parsed: Result<SimConfig, _> = toml::from_str("step_ms = 2.0\nsolver_iterations = 4\n");
        assert_eq!(parsed.expect("partial table").solver_iterations, 4);
        let unknown: Result<SimConfig, _> = toml::from_str("stepms = 2.0\n");
        assert!(unknown.expect_err("unknown key").to_string().contains("stepms"));
    }
}
