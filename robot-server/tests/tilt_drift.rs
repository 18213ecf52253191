//! Tilt estimation drift on the mock's biased, noisy, quantised gyro, against closed-form
//! expectations (the full 10-minute figures are in the README, from `robot-server bench-tilt`).

use robot_server::bench::tilt_drift::{DriftSetup, run};

#[test]
fn float_mean_bias_fixes_the_integer_mean_drift_and_the_complementary_filter_bounds_it() {
    let setup = DriftSetup::default();
    let report = run(1.0, &setup);
    let get = |name: &str| report.results.iter().find(|r| r.estimator == name).expect("estimator");
    let lsb = setup.mock.gyro_lsb_rad_s;
    let minute_s = 60.0;

    // Integer mean: the bias of x is 2.74 counts, truncated to 2, leaving 0.74 counts; y keeps
    // −0.62 of its −1.62. Over one minute that integrates to 0.222 and 0.186 rad.
    let x_residual = (setup.mock.gyro_bias_rad_s[0] / lsb).fract() * lsb;
    let expected_int = x_residual * minute_s;
    let int = get("gyro_integer_mean");
    assert!((int.final_error_rad - expected_int).abs() < 0.03, "{} vs {expected_int}", int.final_error_rad);

    // Float mean: only the mean of 1000 noisy samples is off, by σ/√N per axis (σ including the
    // quantisation's lsb²/12), plus the noise's random walk σ√(dt·T).
    let sigma = (setup.mock.gyro_noise_rad_s.powi(2) + lsb * lsb / 12.0).sqrt();
    let drift_sigma = ((sigma / (setup.calibration_samples as f64).sqrt() * minute_s).powi(2)
        + sigma * sigma * setup.dt_s * minute_s)
        .sqrt();
    let float = get("gyro_float_mean");
    assert!(float.final_error_rad < 5.0 * drift_sigma, "{} vs σ {drift_sigma}", float.final_error_rad);
    assert!(int.final_error_rad > 5.0 * float.final_error_rad, "the thesis's 'magnitudes'");

    // The complementary filter does not drift: bounded by the accelerometer's view of gravity.
    let comp = get("complementary");
    assert!(comp.max_error_rad < 0.01, "{}", comp.max_error_rad);
}
