//! Small SVG line charts for learning curves and error traces: no fonts, no dependencies.
//!
//! A [`Chart`] is a set of [`Series`] on shared axes, each optionally with symmetric error bars.
//! [`Chart::to_svg`] lays out axes with round-number ticks, the series and a legend.

use std::fmt::Write;

/// One line of a chart.
#[derive(Clone, Debug, Default)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Points, in x order.
    pub points: Vec<(f64, f64)>,
    /// Half-length of an error bar at each point (same length as `points`), if any.
    pub error_bars: Option<Vec<f64>>,
    /// Dots instead of a line (a scatter plot; the points need no order).
    pub scatter: bool,
}

/// A chart.
#[derive(Clone, Debug, Default)]
pub struct Chart {
    /// Title above the plot.
    pub title: String,
    /// X axis label.
    pub x_label: String,
    /// Y axis label.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Vertical marker lines with a label (e.g. "teaching off").
    pub markers: Vec<(f64, String)>,
}

const COLORS: [&str; 12] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf",
    "#393b79", "#ad494a",
];

/// Round tick spacing for a span.
fn tick_step(span: f64) -> f64 {
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let raw = span / 6.0;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    mag * if norm < 1.5 {
        1.0
    } else if norm < 3.5 {
        2.0
    } else if norm < 7.5 {
        5.0
    } else {
        10.0
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// Keeps at most `max` points, each bucket represented by its largest |y| (peaks survive).
pub fn decimate(points: &[(f64, f64)], max: usize) -> Vec<(f64, f64)> {
    if points.len() <= max || max == 0 {
        return points.to_vec();
    }
    let bucket = points.len().div_ceil(max);
    points.chunks(bucket).filter_map(|c| c.iter().copied().max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))).collect()
}

impl Chart {
    /// The chart as an SVG document of `width` × `height` pixels.
    pub fn to_svg(&self, width: f64, height: f64) -> String {
        let (left, right, top, bottom) = (70.0, 190.0, 40.0, 50.0);
        let (pw, ph) = (width - left - right, height - top - bottom);
        let mut xs = (f64::INFINITY, f64::NEG_INFINITY);
        let mut ys = (f64::INFINITY, f64::NEG_INFINITY);
        for s in &self.series {
            for (i, (x, y)) in s.points.iter().enumerate() {
                let e = s.error_bars.as_ref().and_then(|e| e.get(i)).copied().unwrap_or(0.0);
                if x.is_finite() && y.is_finite() {
                    xs = (xs.0.min(*x), xs.1.max(*x));
                    ys = (ys.0.min(y - e), ys.1.max(y + e));
                }
            }
        }
        if !xs.0.is_finite() {
            xs = (0.0, 1.0);
            ys = (0.0, 1.0);
        }
        if ys.1 - ys.0 < 1e-12 {
            ys = (ys.0 - 0.5, ys.1 + 0.5);
        }
        if xs.1 - xs.0 < 1e-12 {
            xs = (xs.0 - 0.5, xs.1 + 0.5);
        }
        let pad = 0.05 * (ys.1 - ys.0);
        ys = (ys.0 - pad, ys.1 + pad);
        let sx = |x: f64| left + (x - xs.0) / (xs.1 - xs.0) * pw;
        let sy = |y: f64| top + (ys.1 - y) / (ys.1 - ys.0) * ph;
        let mut o = String::new();
        let _ = write!(
            o,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="12">"#
        );
        let _ = write!(o, r#"<rect width="100%" height="100%" fill="white"/>"#);
        let _ = write!(
            o,
            r#"<text x="{}" y="22" font-size="15" text-anchor="middle">{}</text>"#,
            left + pw / 2.0,
            esc(&self.title)
        );
        // Grid and ticks.
        let step = tick_step(xs.1 - xs.0);
        let mut t = (xs.0 / step).ceil() * step;
        while t <= xs.1 + 1e-9 {
            let x = sx(t);
            let _ = write!(o, r##"<line x1="{x:.1}" y1="{top}" x2="{x:.1}" y2="{:.1}" stroke="#eee"/>"##, top + ph);
            let _ = write!(
                o,
                r#"<text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
                top + ph + 16.0,
                fmt_tick(t, step)
            );
            t += step;
        }
        let step = tick_step(ys.1 - ys.0);
        let mut t = (ys.0 / step).ceil() * step;
        while t <= ys.1 + 1e-9 {
            let y = sy(t);
            let _ = write!(o, r##"<line x1="{left}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#eee"/>"##, left + pw);
            let _ = write!(
                o,
                r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
                left - 6.0,
                y + 4.0,
                fmt_tick(t, step)
            );
            t += step;
        }
        let _ =
            write!(o, r#"<rect x="{left}" y="{top}" width="{pw:.1}" height="{ph:.1}" fill="none" stroke="black"/>"#);
        let _ = write!(
            o,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            left + pw / 2.0,
            height - 12.0,
            esc(&self.x_label)
        );
        let _ = write!(
            o,
            r#"<text x="16" y="{:.1}" text-anchor="middle" transform="rotate(-90 16 {:.1})">{}</text>"#,
            top + ph / 2.0,
            top + ph / 2.0,
            esc(&self.y_label)
        );
        for (x, label) in &self.markers {
            let px = sx(*x);
            let _ = write!(
                o,
                r##"<line x1="{px:.1}" y1="{top}" x2="{px:.1}" y2="{:.1}" stroke="#555" stroke-dasharray="4 3"/>"##,
                top + ph
            );
            let _ = write!(o, r##"<text x="{:.1}" y="{:.1}" fill="#555">{}</text>"##, px + 4.0, top + 14.0, esc(label));
        }
        // Series.
        for (k, s) in self.series.iter().enumerate() {
            let color = COLORS[k % COLORS.len()];
            if let Some(errs) = &s.error_bars {
                for ((x, y), e) in s.points.iter().zip(errs) {
                    let _ = write!(
                        o,
                        r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{color}" stroke-opacity="0.5"/>"#,
                        sx(*x),
                        sy(y - e),
                        sx(*x),
                        sy(y + e)
                    );
                }
            }
            let finite = s.points.iter().filter(|(x, y)| x.is_finite() && y.is_finite());
            if s.scatter {
                for (x, y) in finite {
                    let _ = write!(o, r#"<circle cx="{:.1}" cy="{:.1}" r="1.6" fill="{color}"/>"#, sx(*x), sy(*y));
                }
            } else {
                let path: Vec<String> = finite.map(|(x, y)| format!("{:.1},{:.1}", sx(*x), sy(*y))).collect();
                let _ = write!(
                    o,
                    r#"<polyline fill="none" stroke="{color}" stroke-width="1.2" points="{}"/>"#,
                    path.join(" ")
                );
            }
            let ly = top + 10.0 + 16.0 * k as f64;
            let lx = left + pw + 12.0;
            let _ = write!(
                o,
                r#"<line x1="{lx:.1}" y1="{ly:.1}" x2="{:.1}" y2="{ly:.1}" stroke="{color}" stroke-width="2"/>"#,
                lx + 18.0
            );
            let _ = write!(o, r#"<text x="{:.1}" y="{:.1}">{}</text>"#, lx + 24.0, ly + 4.0, esc(&s.label));
        }
        o.push_str("</svg>\n");
        o
    }
}

fn fmt_tick(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 { 0 } else { (-step.log10()).ceil() as usize };
    format!("{v:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_svg_is_well_formed() {
        assert_eq!(tick_step(10.0), 2.0);
        assert_eq!(tick_step(0.3), 0.05);
        let chart = Chart {
            title: "a < b".into(),
            series: vec![Series {
                label: "s".into(),
                points: vec![(0.0, 1.0), (1.0, 2.0)],
                error_bars: Some(vec![0.1, 0.2]),
                scatter: false,
            }],
            markers: vec![(0.5, "off".into())],
            ..Chart::default()
        };
        let svg = chart.to_svg(600.0, 400.0);
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("a &lt; b") && svg.contains("polyline"));
        assert_eq!(decimate(&[(0.0, 1.0), (1.0, -5.0), (2.0, 0.5), (3.0, 0.1)], 2), vec![(1.0, -5.0), (2.0, 0.5)]);
    }
}
