//! Learning curves: the return and length of every training episode, summarised over windows
//! as a mean with its standard error (thesis Fig. 4.4), as JSON and as an SVG plot.

use serde::Serialize;

use crate::plot::{Chart, Series};

/// One training episode.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Episode {
    /// Return.
    pub ret: f64,
    /// Steps.
    pub steps: usize,
}

/// A window of episodes.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Window {
    /// Index of the window's last episode (1-based).
    pub episode: usize,
    /// Mean steps per episode.
    pub mean_steps: f64,
    /// Standard error of that mean.
    pub se_steps: f64,
    /// Mean return.
    pub mean_return: f64,
    /// Its standard error.
    pub se_return: f64,
}

fn mean_se(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    if v.len() < 2 {
        return (m, 0.0);
    }
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// A learning curve as written to disk: what was trained (`run`, flattened in), every
/// episode, and the windows.
#[derive(Clone, Debug, Serialize)]
pub struct CurveFile<'a, R: Serialize> {
    /// What the run was.
    #[serde(flatten)]
    pub run: R,
    /// Every training episode.
    pub episodes: &'a [Episode],
    /// The windows summarising them.
    pub windows: &'a [Window],
}

/// Summarises `episodes` over consecutive windows of `width`.
pub fn windows(episodes: &[Episode], width: usize) -> Vec<Window> {
    episodes
        .chunks(width.max(1))
        .enumerate()
        .map(|(k, c)| {
            let (mean_steps, se_steps) = mean_se(&c.iter().map(|e| e.steps as f64).collect::<Vec<_>>());
            let (mean_return, se_return) = mean_se(&c.iter().map(|e| e.ret).collect::<Vec<_>>());
            Window { episode: k * width.max(1) + c.len(), mean_steps, se_steps, mean_return, se_return }
        })
        .collect()
}

/// The steps-per-episode chart with standard-error bars.
pub fn chart(title: &str, windows: &[Window]) -> Chart {
    Chart {
        title: title.to_owned(),
        x_label: "episode".into(),
        y_label: "steps per episode (mean ± s.e.)".into(),
        series: vec![Series {
            label: "steps".into(),
            points: windows.iter().map(|w| (w.episode as f64, w.mean_steps)).collect(),
            error_bars: Some(windows.iter().map(|w| w.se_steps).collect()),
            scatter: false,
        }],
        markers: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_give_mean_and_standard_error() {
        let e: Vec<Episode> = [1, 2, 3, 4, 10].iter().map(|s| Episode { ret: -(*s as f64), steps: *s }).collect();
        let w = windows(&e, 4);
        assert_eq!(w.len(), 2);
        assert_eq!((w[0].episode, w[0].mean_steps), (4, 2.5));
        // Sample s.d. of 1..4 is 1.291; over √4.
        assert!((w[0].se_steps - 1.290_994_448_7 / 2.0).abs() < 1e-9);
        assert_eq!((w[1].episode, w[1].mean_steps, w[1].se_steps), (5, 10.0, 0.0));
    }
}
