//! The server's TOML configuration: parsed with serde (unknown keys refused), then validated,
//! with every error naming the key it is about.
//!
//! `config/robot-server.toml` is the default; it is compiled into the binary, so the server
//! starts without any file. A file given with `--config` replaces it and must be complete,
//! except for the backend sections (`[mock]`, `[sim]`), which default to the values of
//! [`MockConfig::default`] and `sim_backend::SimConfig::default`.

use std::net::SocketAddr;
use std::path::Path;

use proto::tilt::TiltFilter;
use serde::Deserialize;

/// The default configuration, as shipped in `config/robot-server.toml`.
pub const DEFAULT_CONFIG_TOML: &str = include_str!("../../config/robot-server.toml");

/// A configuration that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The TOML is malformed, has an unknown key or a value of the wrong type.
    #[error("{origin}: {source}")]
    Parse {
        /// The file, or "built-in default".
        origin: String,
        /// toml's error, which names the key and the line.
        source: toml::de::Error,
    },
    /// A `[sim]` value is out of its allowed range (the message names the key).
    #[error(transparent)]
    Sim(#[from] sim_backend::config::SimConfigError),
    /// A value is out of its allowed range.
    #[error("{key}: {message}")]
    Invalid {
        /// The dotted key, e.g. `rt.priority`.
        key: &'static str,
        /// What is wrong.
        message: String,
    },
}

fn invalid(key: &'static str, message: impl Into<String>) -> ConfigError {
    ConfigError::Invalid { key, message: message.into() }
}

/// Which robot the server drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum BackendChoice {
    /// The servo-lag test double with a synthetic IMU.
    Mock,
    /// The rapier simulation of the HOAP-2.
    Sim,
}

/// The whole configuration.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Network side.
    pub server: ServerConfig,
    /// Real-time loop.
    pub rt: RtConfig,
    /// Tilt estimation.
    pub tilt: TiltFilter,
    /// Backend selection.
    pub backend: BackendConfig,
    /// Parameters of the mock backend.
    #[serde(default)]
    pub mock: MockConfig,
    /// Parameters of the simulated HOAP-2 (`sim_backend::SimConfig`).
    #[serde(default)]
    pub sim: sim_backend::SimConfig,
    /// A recording, if any (`[record]`).
    #[serde(default)]
    pub record: Option<crate::record::RecordConfig>,
    /// The live Foxglove view, if any (`[foxglove]`).
    #[serde(default)]
    pub foxglove: Option<crate::live::LiveConfig>,
}

/// `[server]`: the TCP relay.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServerConfig {
    /// Address to listen on; 127.0.0.1 unless the robot PC must be reached from another host.
    pub listen: SocketAddr,
    /// Shared secret every client must present, if set.
    pub token: Option<String>,
    /// Most clients connected at once (the controller included).
    pub max_clients: usize,
    /// An armed controller silent for longer than this latches a fault (ms).
    pub watchdog_timeout_ms: u32,
    /// Time a new connection has to send its hello (ms).
    pub handshake_timeout_ms: u32,
    /// A client whose socket accepts no data for this long is disconnected (ms).
    pub client_write_timeout_ms: u32,
}

/// `[rt]`: the real-time loop.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RtConfig {
    /// Loop period (µs); 1000 for the HOAP-2.
    pub period_us: u32,
    /// SCHED_FIFO priority 1–99; 0 keeps normal scheduling.
    pub priority: u8,
    /// SCHED_FIFO priority of the relay's threads (the telemetry pump and the tokio workers),
    /// below `priority`; 0 keeps them at normal scheduling.
    pub relay_priority: u8,
    /// SCHED_FIFO priority of a backend's own thread (the simulated robot's physics), below
    /// `priority`; 0 keeps it at normal scheduling.
    pub backend_priority: u8,
    /// Lock all memory with `mlockall`.
    pub lock_memory: bool,
    /// Pin the loop thread to this CPU.
    pub cpu: Option<u16>,
    /// Hold the CPUs' wake-up latency at this many µs through `/dev/cpu_dma_latency` while
    /// the server runs (0: no idle state slower than polling), as cyclictest does; None leaves
    /// the idle states alone.
    pub cpu_dma_latency_us: Option<u32>,
    /// Time spent measuring the gyro bias at start-up, robot held still (ms).
    pub calibration_ms: u32,
    /// Capacity of the relay-to-loop request queue.
    pub request_queue: usize,
}

/// `[backend]`: which robot.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BackendConfig {
    /// The backend.
    pub kind: BackendChoice,
}

/// `[mock]`: the test double. Joints follow their targets with a first-order lag; the IMU
/// reports a synthetic sway with bias, noise and quantisation.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct MockConfig {
    /// Servo time constant (ms); 0 follows the targets exactly.
    pub servo_time_constant_ms: f64,
    /// Constant gyro bias, body x/y/z (rad/s).
    pub gyro_bias_rad_s: [f64; 3],
    /// Standard deviation of the gyro's white noise per sample (rad/s).
    pub gyro_noise_rad_s: f64,
    /// Gyro quantum (rad/s per count); 0 for an ideal analogue gyro.
    pub gyro_lsb_rad_s: f64,
    /// Standard deviation of the accelerometer's white noise (m/s²).
    pub accel_noise_m_s2: f64,
    /// Amplitude of the synthetic lateral (roll) sway of the trunk (rad).
    pub sway_roll_rad: f64,
    /// Frequency of that sway (Hz).
    pub sway_hz: f64,
    /// Robot time at which the sway starts (s), so that the start-up bias measurement sees a
    /// robot at rest.
    pub sway_start_s: f64,
    /// Seed of the noise.
    pub seed: u64,
}

impl Default for MockConfig {
    fn default() -> Self {
        MockConfig {
            servo_time_constant_ms: 10.0,
            gyro_bias_rad_s: [0.0137, -0.0081, 0.0042],
            gyro_noise_rad_s: 0.005,
            gyro_lsb_rad_s: 0.0,
            accel_noise_m_s2: 0.05,
            sway_roll_rad: 0.0,
            sway_hz: 0.4,
            sway_start_s: 1.0,
            seed: 1,
        }
    }
}

fn check<T: PartialOrd + std::fmt::Display>(
    key: &'static str,
    v: T,
    lo: T,
    hi: T,
    unit: &str,
) -> Result<(), ConfigError> {
    if v >= lo && v <= hi { Ok(()) } else { Err(invalid(key, format!("must be {lo}..={hi} {unit}, got {v}"))) }
}

fn non_negative(key: &'static str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(invalid(key, format!("must be a finite number ≥ 0, got {v}")))
    }
}

impl MockConfig {
    fn validate(&self) -> Result<(), ConfigError> {
        non_negative("mock.servo_time_constant_ms", self.servo_time_constant_ms)?;
        if !self.gyro_bias_rad_s.iter().all(|b| b.is_finite() && b.abs() <= 1.0) {
            return Err(invalid("mock.gyro_bias_rad_s", "each value must be within ±1 rad/s"));
        }
        non_negative("mock.gyro_noise_rad_s", self.gyro_noise_rad_s)?;
        non_negative("mock.gyro_lsb_rad_s", self.gyro_lsb_rad_s)?;
        non_negative("mock.accel_noise_m_s2", self.accel_noise_m_s2)?;
        non_negative("mock.sway_roll_rad", self.sway_roll_rad)?;
        if self.sway_roll_rad > 0.5 {
            return Err(invalid("mock.sway_roll_rad", "must be at most 0.5 rad"));
        }
        non_negative("mock.sway_hz", self.sway_hz)?;
        non_negative("mock.sway_start_s", self.sway_start_s)
    }
}

impl Config {
    /// The built-in default configuration.
    pub fn default_config() -> Result<Config, ConfigError> {
        Config::parse(DEFAULT_CONFIG_TOML, "built-in default")
    }

    /// Reads and validates a configuration file.
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| ConfigError::Read { path: path.display().to_string(), source })?;
        Config::parse(&text, &path.display().to_string())
    }

    /// Parses and validates TOML text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Config, ConfigError> {
        let config: Config =
            toml::from_str(text).map_err(|source| ConfigError::Parse { origin: origin.to_owned(), source })?;
        config.validate()?;
        Ok(config)
    }

    /// Checks every value's range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let s = &self.server;
        if let Some(t) = &s.token
            && (t.is_empty() || t.len() > proto::msg::MAX_TOKEN_LEN)
        {
            return Err(invalid("server.token", format!("must be 1..={} bytes long", proto::msg::MAX_TOKEN_LEN)));
        }
        check("server.max_clients", s.max_clients, 1, 1024, "clients")?;
        if let Some(r) = &self.record {
            check("record.rotate_mib", r.rotate_mib, 1, 1 << 20, "MiB")?;
            if r.path.as_os_str().is_empty() {
                return Err(invalid("record.path", "must name a file"));
            }
        }
        check("server.handshake_timeout_ms", s.handshake_timeout_ms, 1, 60_000, "ms")?;
        check("server.client_write_timeout_ms", s.client_write_timeout_ms, 1, 60_000, "ms")?;
        let r = &self.rt;
        check("rt.period_us", r.period_us, 100, 100_000, "µs")?;
        check("rt.priority", r.priority, 0, 99, "")?;
        if r.relay_priority > 0 && r.relay_priority >= r.priority {
            return Err(invalid("rt.relay_priority", "must be below rt.priority, or 0 for normal scheduling"));
        }
        if r.backend_priority > 0 && r.backend_priority >= r.priority {
            return Err(invalid("rt.backend_priority", "must be below rt.priority, or 0 for normal scheduling"));
        }
        if let Some(l) = r.cpu_dma_latency_us {
            check("rt.cpu_dma_latency_us", l, 0, 1_000_000, "µs")?;
        }
        check("rt.calibration_ms", r.calibration_ms, 0, 60_000, "ms")?;
        check("rt.request_queue", r.request_queue, 8, 65_536, "entries")?;
        let min_watchdog_ms = (2 * r.period_us).div_ceil(1000);
        check(
            "server.watchdog_timeout_ms",
            s.watchdog_timeout_ms,
            min_watchdog_ms,
            10_000,
            "ms (at least two loop periods)",
        )?;
        self.tilt.validate().map_err(|m| invalid("tilt.time_constant_s", m))?;
        self.sim.validate()?;
        self.mock.validate()
    }

    /// The loop period in seconds.
    pub fn period_s(&self) -> f64 {
        f64::from(self.rt.period_us) * 1e-6
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_configs_parse_and_validate() {
        let c = Config::default_config().expect("built-in default");
        assert!(c.server.listen.ip().is_loopback(), "bind to loopback by default");
        assert_eq!(c.server.watchdog_timeout_ms, 50);
        assert_eq!(c.rt.period_us, 1000);
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        for entry in std::fs::read_dir(dir).expect("config dir") {
            let path = entry.expect("entry").path();
            let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default();
            if name.starts_with("robot-server") && name.ends_with(".toml") {
                Config::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            }
        }
    }

    fn with(replace: &str, by: &str) -> Result<Config, ConfigError> {
        assert!(DEFAULT_CONFIG_TOML.contains(replace), "{replace}");
        Config::parse(&DEFAULT_CONFIG_TOML.replacen(replace, by, 1), "test")
    }

    #[test]
    fn errors_name_the_key() {
        let e = with("priority = ", "prioriti = ").expect_err("unknown key").to_string();
        assert!(e.contains("prioriti"), "{e}");
        let e = with("period_us = 1000", "period_us = 5").expect_err("range").to_string();
        assert!(e.starts_with("rt.period_us"), "{e}");
        let e = with("watchdog_timeout_ms = 50", "watchdog_timeout_ms = 1").expect_err("range").to_string();
        assert!(e.starts_with("server.watchdog_timeout_ms"), "{e}");
        let e = with("kind = \"gyro\"", "kind = \"kalman\"").expect_err("variant").to_string();
        assert!(e.contains("kalman"), "{e}");
        let e = with("listen = \"127.0.0.1:7200\"", "listen = \"localhost\"").expect_err("addr").to_string();
        assert!(e.contains("listen"), "{e}");
        let e = with("[rt]", "[rt]\ncpu = -1").expect_err("type").to_string();
        assert!(e.contains("cpu"), "{e}");
    }
}
