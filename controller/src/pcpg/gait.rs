//! The HOAP-2 gait network: which joints the PCPGs drive, how they are coupled, where their
//! teaching signals come from, and the file the learnt network is kept in.
//!
//! Ten PCPGs drive the five non-yaw joints of each leg, in two chains (thesis §2.3.2, Fig. 4.2):
//! hip pitch → hip roll → knee → ankle pitch → ankle roll, each coupled to its predecessor with
//! τ_ext, and the two hip-pitch PCPGs (the chains' heads) coupled to each other, so that they keep
//! their learnt anti-phase. Two more PCPGs learn arm joint 1, the arm swing, each following the
//! hip pitch of its side. Every other joint (body, hip yaws, arm joints 2–5, head) holds the
//! constant value the vendor walk gives it (docs/decisions.md).

use std::path::Path;

use proto::motion::Motion;
use proto::{Joint, JointAngles};
use serde::{Deserialize, Serialize};

use super::network::{Network, NetworkError, Params, PcpgSpec};

/// The joints the PCPGs drive, in network order: left chain, right chain, arms.
pub const LEARNT_JOINTS: [Joint; 12] = [
    Joint::LlegJoint3,
    Joint::LlegJoint2,
    Joint::LlegJoint4,
    Joint::LlegJoint5,
    Joint::LlegJoint6,
    Joint::RlegJoint3,
    Joint::RlegJoint2,
    Joint::RlegJoint4,
    Joint::RlegJoint5,
    Joint::RlegJoint6,
    Joint::LarmJoint1,
    Joint::RarmJoint1,
];

/// Index in [`LEARNT_JOINTS`] of the left and right hip pitch, the chains' heads.
pub const HEADS: [usize; 2] = [0, 5];

/// Each PCPG's parent: the other head for a head, the predecessor in the chain, or for the arms
/// the hip pitch of their side.
pub fn parent_of(p: usize) -> Option<usize> {
    match p {
        0 => Some(5),
        5 => Some(0),
        1..=4 | 6..=9 => Some(p - 1),
        10 => Some(0),
        11 => Some(5),
        _ => None,
    }
}

/// One gait cycle of the vendor walk, as a periodic teaching signal.
#[derive(Clone, Debug)]
pub struct TeachingSignal {
    /// Cycle length (s) at speed 1.
    pub period_s: f64,
    /// Samples of one cycle, every `sample_s`.
    pub cycle: Vec<JointAngles>,
    /// Sample spacing (s).
    pub sample_s: f64,
    /// Mean of each joint over the cycle.
    pub mean: JointAngles,
    /// Playback speed factor the signal is sampled at.
    pub speed: f64,
}

/// How to cut the teaching signal out of the vendor walk.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TeachOptions {
    /// Where the cycle (or the first averaged cycle) starts in the file (s).
    pub start_s: f64,
    /// Cycle length (s); the thesis's Fig. 4.3 gives 2.514.
    pub period_s: f64,
    /// Consecutive cycles averaged into one: 1 keeps the raw recording; more smooth its
    /// jitter and its recording gaps.
    pub cycles: usize,
    /// Keep only this many harmonics of the cycle (a Fourier low-pass); 0 keeps all.
    pub harmonics: usize,
}

impl TeachOptions {
    /// One raw cycle of the steady walk, as the thesis's Fig. 4.3 uses.
    pub const RAW: TeachOptions = TeachOptions { start_s: 10.0, period_s: 2.514, cycles: 1, harmonics: 0 };
}

impl TeachingSignal {
    /// Cuts a cycle out of `motion` and plays it at `speed`.
    pub fn from_motion(motion: &Motion, opts: &TeachOptions, speed: f64) -> TeachingSignal {
        let sample_s = 0.001;
        let n = (opts.period_s / sample_s).round() as usize;
        let cycles = opts.cycles.max(1);
        let mut cycle = vec![JointAngles::splat(0.0); n];
        for (k, pose) in cycle.iter_mut().enumerate() {
            for c in 0..cycles {
                let p = motion.sample(opts.start_s + c as f64 * opts.period_s + k as f64 * sample_s);
                for j in Joint::ALL {
                    pose[j] += p[j] / cycles as f64;
                }
            }
        }
        if opts.harmonics > 0 {
            lowpass(&mut cycle, opts.harmonics);
        }
        let mut mean = JointAngles::splat(0.0);
        for pose in &cycle {
            for j in Joint::ALL {
                mean[j] += pose[j] / n as f64;
            }
        }
        TeachingSignal { period_s: n as f64 * sample_s, cycle, sample_s, mean, speed }
    }

    /// The pose at time `t_s` (periodic, linearly interpolated).
    pub fn sample(&self, t_s: f64) -> JointAngles {
        let n = self.cycle.len();
        let x = (t_s * self.speed / self.sample_s).rem_euclid(n as f64);
        let i = (x as usize).min(n - 1);
        let w = x - i as f64;
        let (a, b) = (&self.cycle[i], &self.cycle[(i + 1) % n]);
        let mut out = *a;
        for j in Joint::ALL {
            out[j] = a[j] + w * (b[j] - a[j]);
        }
        out
    }

    /// The fundamental frequency at this speed (rad/s).
    pub fn omega(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.period_s * self.speed
    }

    /// RMS and maximum error of the best fit of `harmonics` harmonics to each learnt joint: the
    /// floor that a PCPG of that many oscillators at the exact harmonics can reach.
    pub fn truncation_error(&self, harmonics: usize) -> (f64, f64) {
        let mut c = self.cycle.clone();
        lowpass(&mut c, harmonics);
        let (mut sum_sq, mut max, mut count) = (0.0, 0.0f64, 0usize);
        for (a, b) in self.cycle.iter().zip(&c) {
            for j in LEARNT_JOINTS {
                let e = a[j] - b[j];
                sum_sq += e * e;
                max = max.max(e.abs());
                count += 1;
            }
        }
        ((sum_sq / count.max(1) as f64).sqrt(), max)
    }
}

/// Keeps the mean and the first `harmonics` harmonics of each joint's periodic `cycle`.
fn lowpass(cycle: &mut [JointAngles], harmonics: usize) {
    let n = cycle.len();
    let tau = 2.0 * std::f64::consts::PI;
    for j in Joint::ALL {
        let x: Vec<f64> = cycle.iter().map(|p| p[j]).collect();
        let mean = x.iter().sum::<f64>() / n as f64;
        let mut coef = Vec::with_capacity(harmonics);
        for h in 1..=harmonics {
            let (mut a, mut b) = (0.0, 0.0);
            for (k, v) in x.iter().enumerate() {
                let (s, c) = (tau * h as f64 * k as f64 / n as f64).sin_cos();
                a += v * c;
                b += v * s;
            }
            coef.push((2.0 * a / n as f64, 2.0 * b / n as f64));
        }
        for (k, p) in cycle.iter_mut().enumerate() {
            let mut v = mean;
            for (h, (a, b)) in coef.iter().enumerate() {
                let (s, c) = (tau * (h + 1) as f64 * k as f64 / n as f64).sin_cos();
                v += a * c + b * s;
            }
            p[j] = v;
        }
    }
}

/// The HOAP-2 gait: the network and the constant joints.
#[derive(Clone, Debug)]
pub struct Gait {
    /// The PCPG network, one PCPG per entry of [`LEARNT_JOINTS`].
    pub network: Network,
    /// Values of the joints the network does not drive.
    pub fixed: JointAngles,
}

impl Gait {
    /// A fresh network for `teach`: `oscillators` per joint with initial frequencies
    /// `omega0 · (1, 2, …)`, offsets at the teaching signal's means.
    pub fn new(params: Params, teach: &TeachingSignal, oscillators: usize, omega0: f64) -> Result<Gait, NetworkError> {
        let specs: Vec<PcpgSpec> = LEARNT_JOINTS
            .iter()
            .enumerate()
            .map(|(p, j)| PcpgSpec {
                initial_omegas: (1..=oscillators).map(|i| omega0 * i as f64).collect(),
                parent: parent_of(p),
                offset: teach.mean[*j],
            })
            .collect();
        Ok(Gait { network: Network::new(params, &specs)?, fixed: teach.mean })
    }

    /// Integrates one step; while the network learns, it is taught `teach` at its own time.
    pub fn step(&mut self, dt: f64, teach: Option<&TeachingSignal>) {
        match teach {
            Some(sig) if self.network.learning() => self.network.step(dt, |t, out| {
                let pose = sig.sample(t);
                for (o, j) in out.iter_mut().zip(LEARNT_JOINTS) {
                    *o = pose[j];
                }
            }),
            _ => self.network.step_free(dt),
        }
    }

    /// The joint targets now.
    pub fn targets(&self) -> JointAngles {
        let mut out = self.fixed;
        for (p, j) in LEARNT_JOINTS.iter().enumerate() {
            out[*j] = self.network.output(p);
        }
        out
    }

    /// Saves the gait as versioned JSON.
    pub fn save(&self, path: &Path) -> Result<(), GaitFileError> {
        let file = GaitFile {
            format: FORMAT.to_owned(),
            version: VERSION,
            params: *self.network.params(),
            joints: LEARNT_JOINTS.iter().map(|j| j.name().to_owned()).collect(),
            pcpgs: self.network.specs(),
            state: self.network.state().to_vec(),
            fixed: Joint::ALL.iter().map(|j| (j.name().to_owned(), self.fixed[*j])).collect(),
            speed: self.network.speed(),
            learn_time_s: self.network.learn_time_s(),
        };
        let text = serde_json::to_string(&file).map_err(GaitFileError::Json)?;
        std::fs::write(path, text).map_err(|source| GaitFileError::Io { path: path.display().to_string(), source })
    }

    /// Loads a gait saved by [`Gait::save`], refusing another format, version or shape; if
    /// `oscillators` is given, every PCPG must have that many.
    pub fn load(path: &Path, oscillators: Option<usize>) -> Result<Gait, GaitFileError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| GaitFileError::Io { path: path.display().to_string(), source })?;
        let f: GaitFile = serde_json::from_str(&text).map_err(GaitFileError::Json)?;
        if f.format != FORMAT {
            return Err(GaitFileError::Format(format!("not a PCPG gait file (format {:?})", f.format)));
        }
        if f.version != VERSION {
            return Err(GaitFileError::Version { found: f.version, expected: VERSION });
        }
        let names: Vec<&str> = LEARNT_JOINTS.iter().map(|j| j.name()).collect();
        if f.joints != names || f.pcpgs.len() != LEARNT_JOINTS.len() {
            return Err(GaitFileError::Shape(format!("expected PCPGs for {names:?}, found {:?}", f.joints)));
        }
        if let Some(n) = oscillators
            && let Some(bad) = f.pcpgs.iter().position(|p| p.initial_omegas.len() != n)
        {
            return Err(GaitFileError::Shape(format!(
                "PCPG {} ({}) has {} oscillators, expected {n}",
                bad,
                names[bad],
                f.pcpgs[bad].initial_omegas.len()
            )));
        }
        let mut network = Network::new(f.params, &f.pcpgs).map_err(GaitFileError::Network)?;
        if !network.set_state(&f.state) {
            return Err(GaitFileError::Shape(format!(
                "state has {} values, the network needs {}",
                f.state.len(),
                network.state().len()
            )));
        }
        let mut fixed = JointAngles::splat(0.0);
        for (name, v) in &f.fixed {
            let j: Joint = name.parse().map_err(GaitFileError::Joint)?;
            fixed[j] = *v;
        }
        // The stored frequencies already include the speed factor; record it without rescaling.
        network.set_speed_factor_unscaled(f.speed);
        network.set_learning(false);
        network.set_coupling(true);
        Ok(Gait { network, fixed })
    }
}

const FORMAT: &str = "hoap2-pcpg-gait";
const VERSION: u32 = 1;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct GaitFile {
    format: String,
    version: u32,
    params: Params,
    joints: Vec<String>,
    pcpgs: Vec<PcpgSpec>,
    state: Vec<f64>,
    fixed: Vec<(String, f64)>,
    speed: f64,
    learn_time_s: f64,
}

/// A gait file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum GaitFileError {
    /// Reading or writing failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Not JSON of the gait format.
    #[error("not a valid PCPG gait file")]
    Json(#[source] serde_json::Error),
    /// JSON, but of another format.
    #[error("not a valid PCPG gait file: {0}")]
    Format(String),
    /// Another version of the format.
    #[error(
        "PCPG gait file version {found} is not supported (this build reads version {expected}); learn the gait again"
    )]
    Version {
        /// In the file.
        found: u32,
        /// Supported.
        expected: u32,
    },
    /// The network in the file does not fit.
    #[error("PCPG gait file of another shape: {0}")]
    Shape(String),
    /// The network in the file does not build.
    #[error("PCPG gait file of another shape")]
    Network(#[source] NetworkError),
    /// A held joint's name is not a HOAP-2 joint.
    #[error("PCPG gait file of another shape")]
    Joint(#[source] proto::joint::UnknownJoint),
}
