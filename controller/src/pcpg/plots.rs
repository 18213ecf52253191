//! Fig. 4.3-style plots of a learning run: the error per joint over time, and the phase offsets.

use super::gait::LEARNT_JOINTS;
use super::learn::Traces;
use crate::plot::{Chart, Series, decimate};

/// The error chart (P_teach − G per joint) with a marker where teaching stopped.
pub fn error_chart(traces: &Traces, learn_s: f64, title: &str) -> Chart {
    Chart {
        title: title.to_owned(),
        x_label: "time (s)".into(),
        y_label: "P_teach − G (rad)".into(),
        series: LEARNT_JOINTS
            .iter()
            .enumerate()
            .map(|(k, j)| Series {
                label: j.name().to_owned(),
                points: decimate(
                    &traces.t_s.iter().copied().zip(traces.error_rad[k].iter().copied()).collect::<Vec<_>>(),
                    1500,
                ),
                error_bars: None,
                scatter: false,
            })
            .collect(),
        markers: vec![(learn_s, "teaching off".into())],
    }
}

/// The phase offsets φ_Δ of the left hip pitch PCPG's oscillators 2…N.
pub fn phase_chart(traces: &Traces, learn_s: f64) -> Chart {
    let n = traces.phase_offsets_rad.first().map_or(0, Vec::len);
    Chart {
        title: "Phase offsets φ_Δ, left hip pitch PCPG".into(),
        x_label: "time (s)".into(),
        y_label: "φ_Δ (rad)".into(),
        series: (0..n)
            .map(|i| Series {
                label: format!("oscillator {}", i + 2),
                points: decimate(
                    &traces.t_s.iter().copied().zip(traces.phase_offsets_rad.iter().map(|v| v[i])).collect::<Vec<_>>(),
                    1500,
                ),
                error_bars: None,
                scatter: false,
            })
            .collect(),
        markers: vec![(learn_s, "teaching off".into())],
    }
}
