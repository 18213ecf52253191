//! Pictures of the robot, as the thesis's Fig. 4.13 shows its gait: evenly spaced snapshots of
//! the collision boxes, drawn from the side and from the front, as an SVG.
//!
//! Each snapshot gets its own cell, centred on the robot's position then, so that a walk of
//! metres still fits; the ground line is at z = 0 in every cell. Boxes are drawn far to near
//! (painter's order), each as the outline of its projected corners.

use std::fmt::Write as _;

use nalgebra::{Point3, Vector3};

use crate::engine::LinkBox;

/// The robot at one instant.
#[derive(Clone, Debug)]
pub struct Snapshot {
    /// Time since the start (s).
    pub time_s: f64,
    /// Where the cell is centred (m, world): the mean of the boxes' centres.
    pub centre_m: Vector3<f64>,
    /// Every box.
    pub boxes: Vec<LinkBox>,
}

impl Snapshot {
    /// The boxes at `time_s`, centred on their mean position.
    pub fn new(time_s: f64, boxes: Vec<LinkBox>) -> Snapshot {
        let n = boxes.len().max(1) as f64;
        let centre_m = boxes.iter().fold(Vector3::zeros(), |acc, b| acc + b.position_m) / n;
        Snapshot { time_s, centre_m, boxes }
    }
}

/// Takes snapshots at `from_s`, `from_s + every_s`, … (`frames` of them), and one more at the
/// end if the run ends (a fall) between two: feed it every physics step with [`Self::watch`].
#[derive(Clone, Debug)]
pub struct SnapshotPlan {
    /// The first snapshot's time (s).
    pub from_s: f64,
    /// The interval (s).
    pub every_s: f64,
    /// How many.
    pub frames: usize,
    /// Those taken so far.
    pub taken: Vec<Snapshot>,
    last: Option<Snapshot>,
}

impl SnapshotPlan {
    /// A plan with nothing taken.
    pub fn new(from_s: f64, every_s: f64, frames: usize) -> SnapshotPlan {
        SnapshotPlan { from_s, every_s, frames, taken: Vec::new(), last: None }
    }

    /// [`Self::new`] for what a user asked: the interval positive, 1 to 40 snapshots (a
    /// picture's width), the first at a time ≥ 0; otherwise what is wrong.
    pub fn checked(from_s: f64, every_s: f64, frames: usize) -> Result<SnapshotPlan, String> {
        if every_s > 0.0 && (1..=40).contains(&frames) && from_s >= 0.0 {
            Ok(SnapshotPlan::new(from_s, every_s, frames))
        } else {
            Err(format!(
                "the time between snapshots must be positive, their number 1..=40 and the first one's time ≥ 0 \
                 (got {every_s} s, {frames}, {from_s} s)"
            ))
        }
    }

    /// Sees the simulation at time `t_s`; takes a snapshot when one is due.
    pub fn watch(&mut self, sim: &crate::Sim, t_s: f64) {
        if self.wants(t_s)
            && let Some(boxes) = sim.link_boxes()
        {
            self.see(t_s, boxes);
        }
    }

    /// Whether a moment at `t_s` can still matter (before that, or after the last snapshot,
    /// nothing is kept).
    pub fn wants(&self, t_s: f64) -> bool {
        self.taken.len() < self.frames && t_s + 1e-9 >= self.from_s
    }

    /// Sees the robot's `boxes` at time `t_s` (from a simulation or a recording); takes a
    /// snapshot when one is due.
    pub fn see(&mut self, t_s: f64, boxes: Vec<LinkBox>) {
        if !self.wants(t_s) {
            return;
        }
        let snap = Snapshot::new(t_s, boxes);
        let due = self.from_s + self.every_s * self.taken.len() as f64;
        if t_s + 1e-9 >= due {
            self.taken.push(snap);
            self.last = None;
        } else {
            self.last = Some(snap);
        }
    }

    /// The snapshots, with the last moment seen appended if it came after the last one taken.
    pub fn finish(mut self) -> Vec<Snapshot> {
        if self.taken.len() < self.frames
            && let Some(l) = self.last.take()
        {
            self.taken.push(l);
        }
        self.taken
    }
}

/// Pixels per metre.
const SCALE: f64 = 420.0;
/// A cell's width and height (m).
const CELL_W_M: f64 = 0.36;
const CELL_H_M: f64 = 0.62;
/// Room for the labels (px).
const LABEL_PX: f64 = 22.0;

/// A view: which world axis runs right, and the depth along which boxes are sorted.
#[derive(Clone, Copy)]
enum View {
    /// From the robot's right (−y), looking along +y: x runs right.
    Side,
    /// From in front (+x), looking along −x: +y runs right.
    Front,
}

impl View {
    fn horizontal(self, p: &Vector3<f64>) -> f64 {
        match self {
            View::Side => p.x,
            View::Front => p.y,
        }
    }
    /// Larger is farther from the viewer.
    fn depth(self, p: &Vector3<f64>) -> f64 {
        match self {
            View::Side => p.y,
            View::Front => -p.x,
        }
    }
    fn name(self) -> &'static str {
        match self {
            View::Side => "side (from the right)",
            View::Front => "front",
        }
    }
}

fn corners(b: &LinkBox) -> [Vector3<f64>; 8] {
    let h = b.half_extents_m;
    let mut out = [Vector3::zeros(); 8];
    for (i, c) in out.iter_mut().enumerate() {
        let sx = if i & 1 == 0 { -1.0 } else { 1.0 };
        let sy = if i & 2 == 0 { -1.0 } else { 1.0 };
        let sz = if i & 4 == 0 { -1.0 } else { 1.0 };
        let local = Point3::new(sx * h.x, sy * h.y, sz * h.z);
        *c = b.rotation * local.coords + b.position_m;
    }
    out
}

/// The convex hull of `points` (Andrew's monotone chain), counter-clockwise.
fn hull(mut points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut lower: Vec<(f64, f64)> = Vec::new();
    for &p in &points {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], p) <= 0.0 {
            lower.pop();
        }
        lower.push(p);
    }
    let mut upper: Vec<(f64, f64)> = Vec::new();
    for &p in points.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], p) <= 0.0 {
            upper.pop();
        }
        upper.push(p);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

fn draw_cell(svg: &mut String, snap: &Snapshot, view: View, x0: f64, y0: f64) {
    let centre = view.horizontal(&snap.centre_m);
    let ground_y = y0 + CELL_H_M * SCALE;
    let _ = writeln!(
        svg,
        r##"<line x1="{x0:.1}" y1="{ground_y:.1}" x2="{:.1}" y2="{ground_y:.1}" stroke="#6a8" stroke-width="1.5"/>"##,
        x0 + CELL_W_M * SCALE
    );
    let mut boxes: Vec<&LinkBox> = snap.boxes.iter().collect();
    boxes.sort_by(|a, b| view.depth(&b.position_m).total_cmp(&view.depth(&a.position_m)));
    for b in boxes {
        let pts: Vec<(f64, f64)> = corners(b)
            .iter()
            .map(|c| (x0 + (CELL_W_M / 2.0 + view.horizontal(c) - centre) * SCALE, ground_y - c.z * SCALE))
            .collect();
        let poly: Vec<String> = hull(pts).iter().map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
        let _ = writeln!(
            svg,
            r##"<polygon points="{}" fill="#c9cdd6" stroke="#333" stroke-width="0.7" fill-opacity="0.9"/>"##,
            poly.join(" ")
        );
    }
}

/// The snapshots as one SVG: a row of side views above a row of front views, each cell
/// labelled with its time, and `title` on top.
pub fn gait_svg(snapshots: &[Snapshot], title: &str) -> String {
    let cell_w = CELL_W_M * SCALE;
    let cell_h = CELL_H_M * SCALE + LABEL_PX;
    let width = (snapshots.len().max(1) as f64 * cell_w).max(400.0);
    let height = LABEL_PX * 1.5 + 2.0 * (cell_h + LABEL_PX);
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}" font-family="sans-serif" font-size="12">"##
    );
    let _ = writeln!(svg, r##"<rect width="100%" height="100%" fill="white"/>"##);
    let _ = writeln!(svg, r##"<text x="6" y="16" font-size="14">{}</text>"##, escape(title));
    for (row, view) in [View::Side, View::Front].into_iter().enumerate() {
        let top = LABEL_PX * 1.5 + row as f64 * (cell_h + LABEL_PX);
        let _ = writeln!(svg, r##"<text x="6" y="{:.1}" fill="#555">{}</text>"##, top + 14.0, view.name());
        for (i, snap) in snapshots.iter().enumerate() {
            let x0 = i as f64 * cell_w;
            draw_cell(&mut svg, snap, view, x0, top + LABEL_PX);
            let _ = writeln!(
                svg,
                r##"<text x="{:.1}" y="{:.1}" text-anchor="middle" fill="#333">{:.2} s</text>"##,
                x0 + cell_w / 2.0,
                top + LABEL_PX + cell_h - 4.0,
                snap.time_s
            );
        }
    }
    svg.push_str("</svg>\n");
    svg
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    #[test]
    fn a_box_projects_to_its_rectangle_and_hulls_are_convex() {
        let b = LinkBox {
            half_extents_m: Vector3::new(0.1, 0.2, 0.3),
            position_m: Vector3::new(1.0, 2.0, 3.0),
            rotation: UnitQuaternion::identity(),
        };
        let side: Vec<(f64, f64)> = corners(&b).iter().map(|c| (View::Side.horizontal(c), c.z)).collect();
        let h = hull(side);
        assert_eq!(h.len(), 4, "{h:?}");
        let (xs, zs): (Vec<f64>, Vec<f64>) = h.iter().copied().unzip();
        let span = |v: &[f64]| {
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max) - v.iter().copied().fold(f64::INFINITY, f64::min)
        };
        assert!((span(&xs) - 0.2).abs() < 1e-12 && (span(&zs) - 0.6).abs() < 1e-12);
        // Turned 90° about z, the box shows its y extent from the side.
        let turned =
            LinkBox { rotation: UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2), ..b };
        let xs: Vec<f64> = corners(&turned).iter().map(|c| View::Side.horizontal(c)).collect();
        assert!((span(&xs) - 0.4).abs() < 1e-12);
    }

    #[test]
    fn the_svg_has_a_cell_per_snapshot_and_view() {
        let b = LinkBox {
            half_extents_m: Vector3::new(0.05, 0.05, 0.05),
            position_m: Vector3::new(0.0, 0.0, 0.3),
            rotation: UnitQuaternion::identity(),
        };
        let snaps: Vec<Snapshot> =
            (0..3).map(|i| Snapshot::new(f64::from(i) * 0.25, vec![b.clone(), b.clone()])).collect();
        let svg = gait_svg(&snaps, "a <test>");
        assert_eq!(svg.matches("<polygon").count(), 3 * 2 * 2);
        assert_eq!(svg.matches("<line").count(), 3 * 2);
        assert!(svg.contains("a &lt;test&gt;") && svg.contains("0.50 s"));
    }
}
