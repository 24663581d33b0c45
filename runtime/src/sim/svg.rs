//! A top view of a simulated run as SVG text: the table, every object at
//! its start (dashed outline) and at the end (filled, in its colour when the
//! scene names one), the end-effector's path, the step numbers where each
//! step began, a legend and a 10 cm scale bar.
//!
//! The picture is drawn as the robot sees the table from above: the
//! robot's facing (x in `std::tabletop`, −y in `std::longvil`) points up,
//! its left points left. Every number is printed with one decimal, so the
//! same run gives the same text.

use super::SimRun;
use crate::exec::World;
use grasp_compiler::ir::Program;
use std::fmt::Write as _;

/// Pixels per metre.
const SCALE: f64 = 600.0;
const MARGIN: f64 = 30.0;
const LEGEND_H: f64 = 70.0;

/// CSS colour keywords a scene's `color:` may use as they are.
const COLOURS: &[(&str, &str)] = &[
    ("black", "#222222"),
    ("blue", "#2f6fd0"),
    ("brown", "#8b5a2b"),
    ("cyan", "#20b8c8"),
    ("gray", "#888888"),
    ("green", "#2e9e44"),
    ("grey", "#888888"),
    ("orange", "#f08a24"),
    ("pink", "#f08cb4"),
    ("purple", "#8a4fc0"),
    ("red", "#d83a32"),
    ("white", "#f4f4f4"),
    ("yellow", "#e8c62a"),
];

fn colour(name: Option<&str>) -> &'static str {
    name.and_then(|n| {
        COLOURS
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(n))
            .map(|(_, v)| *v)
    })
    .unwrap_or("#9a9a9a")
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The picture's extent in the view frame (the world turned so that the
/// robot faces +x): x and y ranges.
struct View {
    x_lo: f64,
    x_hi: f64,
    y_lo: f64,
    y_hi: f64,
    /// cos and sin of the turn from the world into the view frame.
    turn: (f64, f64),
}

impl View {
    /// World point (x, y) in the view frame.
    fn local(&self, x: f64, y: f64) -> (f64, f64) {
        let (c, s) = self.turn;
        (c * x - s * y, s * x + c * y)
    }
    /// A box's extents (x, y) along the view frame's axes.
    fn extents(&self, size: [f64; 3]) -> (f64, f64) {
        let (c, s) = (self.turn.0.abs(), self.turn.1.abs());
        (c * size[0] + s * size[1], s * size[0] + c * size[1])
    }
    /// Picture coordinates of world point (x, y).
    fn px(&self, x: f64, y: f64) -> (f64, f64) {
        let (x, y) = self.local(x, y);
        self.px_local(x, y)
    }
    /// Picture coordinates of view point (x, y).
    fn px_local(&self, x: f64, y: f64) -> (f64, f64) {
        (
            MARGIN + (self.y_hi - y) * SCALE,
            MARGIN + (self.x_hi - x) * SCALE,
        )
    }
    fn width(&self) -> f64 {
        2.0 * MARGIN + (self.y_hi - self.y_lo) * SCALE
    }
    fn height(&self) -> f64 {
        2.0 * MARGIN + (self.x_hi - self.x_lo) * SCALE
    }
}

/// Where the world's robot stands (x, y).
fn base(program: &Program) -> Option<[f64; 2]> {
    program.env.robot.as_deref().map(|r| [r.base[0], r.base[1]])
}

/// The picture's extent: the base, a table in front of it, and everything
/// the run drew (objects, features, the path), at most 3 m a side.
fn view(program: &Program, run: &SimRun) -> View {
    let yaw = program.env.robot.as_deref().map_or(0.0, |r| r.yaw());
    let mut v = View {
        x_lo: 0.0,
        x_hi: 0.0,
        y_lo: 0.0,
        y_hi: 0.0,
        turn: ((-yaw).cos(), (-yaw).sin()),
    };
    // The base and a metre-wide table in front of it.
    let (bx, by) = base(program).map_or((0.0, 0.0), |[x, y]| v.local(x, y));
    (v.x_lo, v.x_hi, v.y_lo, v.y_hi) = (bx.min(0.1), bx + 0.7, by - 0.5, by + 0.5);
    let worlds = [&run.initial, &run.final_world];
    for w in worlds {
        for (o, s) in program.objects.iter().zip(&w.objects) {
            let [x, y, _] = s.position;
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            let ((x, y), (ex, ey)) = (v.local(x, y), v.extents(o.size));
            v.x_lo = v.x_lo.min(x - ex / 2.0 - 0.02);
            v.x_hi = v.x_hi.max(x + ex / 2.0 + 0.02);
            v.y_lo = v.y_lo.min(y - ey / 2.0 - 0.02);
            v.y_hi = v.y_hi.max(y + ey / 2.0 + 0.02);
        }
    }
    let feature_points = program.features.iter().flat_map(|f| f.path.iter());
    for p in feature_points.chain(run.trajectory.poses.iter().map(|p| &p.position)) {
        let (x, y) = v.local(p[0], p[1]);
        if x.is_finite() && y.is_finite() {
            v.x_lo = v.x_lo.min(x - 0.02);
            v.x_hi = v.x_hi.max(x + 0.02);
            v.y_lo = v.y_lo.min(y - 0.02);
            v.y_hi = v.y_hi.max(y + 0.02);
        }
    }
    // At most 3 m a side, so a runaway object cannot make a huge picture.
    v.x_lo = v.x_lo.max(v.x_hi - 3.0);
    v.y_lo = v.y_lo.max(v.y_hi - 3.0);
    v
}

/// Every object of `w`: a dashed outline (the start), or filled and named
/// (the end).
fn objects(out: &mut String, program: &Program, v: &View, w: &World, filled: bool) {
    // Labels of objects at the same spot (a tower) go one under the other.
    let mut labelled: Vec<[f64; 2]> = Vec::new();
    for (o, s) in program.objects.iter().zip(&w.objects) {
        let [x, y, _] = s.position;
        if !(x.is_finite() && y.is_finite()) {
            continue;
        }
        // Top left corner: the largest x and the largest y.
        let ((lx, ly), (ex, ey)) = (v.local(x, y), v.extents(o.size));
        let (left, top) = v.px_local(lx + ex / 2.0, ly + ey / 2.0);
        let (wd, ht) = (ey * SCALE, ex * SCALE);
        let c = colour(o.color.as_deref());
        if filled {
            let _ = writeln!(
                out,
                r##"  <rect x="{left:.1}" y="{top:.1}" width="{wd:.1}" height="{ht:.1}" fill="{c}" fill-opacity="0.85" stroke="#333333" stroke-width="1"><title>{} (end)</title></rect>"##,
                esc(&o.name)
            );
            let (cx, cy) = v.px(x, y);
            let below = labelled
                .iter()
                .filter(|[lx, ly]| (lx - x).abs() < 0.02 && (ly - y).abs() < 0.02)
                .count();
            labelled.push([x, y]);
            let _ = writeln!(
                out,
                r##"  <text x="{cx:.1}" y="{:.1}" font-size="10" text-anchor="middle" fill="#111111">{}</text>"##,
                cy + ht / 2.0 + 11.0 + 11.0 * below as f64,
                esc(&o.name)
            );
        } else {
            let _ = writeln!(
                out,
                r##"  <rect x="{left:.1}" y="{top:.1}" width="{wd:.1}" height="{ht:.1}" fill="none" stroke="{c}" stroke-width="2" stroke-dasharray="4 3"><title>{} (start)</title></rect>"##,
                esc(&o.name)
            );
        }
    }
}

/// Each feature as a polyline in its colour, a ring at its start marker, a
/// filled square at its end marker, and its name by the start.
fn features(out: &mut String, program: &Program, v: &View) {
    for f in &program.features {
        let c = colour(f.color.as_deref());
        let pts: Vec<String> = f
            .path
            .iter()
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .map(|p| {
                let (a, b) = v.px(p[0], p[1]);
                format!("{a:.1},{b:.1}")
            })
            .collect();
        let _ = writeln!(
            out,
            r##"  <polyline points="{}" fill="none" stroke="{c}" stroke-width="4" stroke-linecap="round" stroke-linejoin="round"/>"##,
            pts.join(" ")
        );
        if let Some(s) = f.path.first() {
            let (a, b) = v.px(s[0], s[1]);
            let _ = writeln!(
                out,
                r##"  <circle cx="{a:.1}" cy="{b:.1}" r="6.0" fill="#ffffff" stroke="{c}" stroke-width="3"/>"##
            );
            let _ = writeln!(
                out,
                r##"  <text x="{:.1}" y="{:.1}" font-size="10" fill="#333333">{} (start)</text>"##,
                a + 9.0,
                b + 4.0,
                esc(&f.name)
            );
        }
        if let Some(e) = f.path.last() {
            let (a, b) = v.px(e[0], e[1]);
            let _ = writeln!(
                out,
                r##"  <rect x="{:.1}" y="{:.1}" width="10.0" height="10.0" fill="{c}" stroke="#333333"/>"##,
                a - 5.0,
                b - 5.0
            );
            let _ = writeln!(
                out,
                r##"  <text x="{:.1}" y="{:.1}" font-size="10" fill="#333333">end</text>"##,
                a + 8.0,
                b + 4.0
            );
        }
    }
}

/// The top view of `run`, a simulated run of `program`, as SVG text.
pub fn render(program: &Program, run: &SimRun) -> String {
    let v = view(program, run);
    let (w, h) = (v.width(), v.height() + LEGEND_H);
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.1}" height="{h:.1}" viewBox="0 0 {w:.1} {h:.1}" font-family="sans-serif">"#
    );
    let title = program.name.as_deref().unwrap_or("program");
    let verdict = match run.diverged_at {
        None => "agrees with the symbolic executor".to_string(),
        Some(s) => format!("diverges from the symbolic executor at step {s}"),
    };
    let _ = writeln!(out, "  <title>{}: {verdict}</title>", esc(title));
    let _ = writeln!(
        out,
        r##"  <rect x="0" y="0" width="{w:.1}" height="{h:.1}" fill="#ffffff"/>"##
    );
    table_and_robot(&mut out, program, &v);
    features(&mut out, program, &v);
    objects(&mut out, program, &v, &run.initial, false);
    objects(&mut out, program, &v, &run.final_world, true);
    path(&mut out, &v, run);
    legend(&mut out, &v, title, &verdict);
    out.push_str("</svg>\n");
    out
}

/// The table and the robot's base.
fn table_and_robot(out: &mut String, program: &Program, v: &View) {
    let (tl, tt) = v.px_local(v.x_hi, v.y_hi);
    let _ = writeln!(
        out,
        r##"  <rect x="{tl:.1}" y="{tt:.1}" width="{:.1}" height="{:.1}" fill="#eadcc4" stroke="#b8a27e" stroke-width="1"/>"##,
        (v.y_hi - v.y_lo) * SCALE,
        (v.x_hi - v.x_lo) * SCALE
    );
    // The robot's base.
    let [bx, by] = base(program).unwrap_or([0.0, 0.0]);
    let (bx, by) = v.px(bx, by);
    let _ = writeln!(
        out,
        r##"  <circle cx="{bx:.1}" cy="{by:.1}" r="{:.1}" fill="#5a6270"/>"##,
        0.075 * SCALE
    );
    let _ = writeln!(
        out,
        r##"  <text x="{bx:.1}" y="{:.1}" font-size="11" text-anchor="middle" fill="#ffffff">robot</text>"##,
        by + 4.0
    );
}

/// The end-effector's path, and a numbered dot where each step starts.
fn path(out: &mut String, v: &View, run: &SimRun) {
    let mut pts = String::new();
    let mut last = String::new();
    for p in &run.trajectory.poses {
        let [x, y, _] = p.position;
        if x.is_finite() && y.is_finite() {
            let (a, b) = v.px(x, y);
            let point = format!("{a:.1},{b:.1}");
            // Vertical moves and pauses repeat a point of the top view.
            if point == last {
                continue;
            }
            if !pts.is_empty() {
                pts.push(' ');
            }
            pts.push_str(&point);
            last = point;
        }
    }
    let _ = writeln!(
        out,
        r##"  <polyline points="{pts}" fill="none" stroke="#1b3a8a" stroke-width="1.5" stroke-opacity="0.8"/>"##
    );
    for m in &run.marks {
        let (a, b) = v.px(m.start[0], m.start[1]);
        let _ = writeln!(
            out,
            r##"  <circle cx="{a:.1}" cy="{b:.1}" r="7.0" fill="#1b3a8a"/>"##
        );
        let _ = writeln!(
            out,
            r##"  <text x="{a:.1}" y="{:.1}" font-size="9" text-anchor="middle" fill="#ffffff">{}</text>"##,
            b + 3.0,
            m.number
        );
    }
}

/// The legend, the 10 cm scale bar and the verdict under the picture.
fn legend(out: &mut String, v: &View, title: &str, verdict: &str) {
    let ly = v.height() + 10.0;
    let _ = writeln!(
        out,
        r##"  <rect x="{MARGIN:.1}" y="{ly:.1}" width="14.0" height="10.0" fill="none" stroke="#555555" stroke-width="2" stroke-dasharray="4 3"/>"##
    );
    let _ = writeln!(
        out,
        r##"  <text x="{:.1}" y="{:.1}" font-size="11">start</text>"##,
        MARGIN + 20.0,
        ly + 9.0
    );
    let _ = writeln!(
        out,
        r##"  <rect x="{:.1}" y="{ly:.1}" width="14.0" height="10.0" fill="#9a9a9a" stroke="#333333"/>"##,
        MARGIN + 60.0
    );
    let _ = writeln!(
        out,
        r##"  <text x="{:.1}" y="{:.1}" font-size="11">end</text>"##,
        MARGIN + 80.0,
        ly + 9.0
    );
    let _ = writeln!(
        out,
        r##"  <line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#1b3a8a" stroke-width="1.5"/>"##,
        MARGIN + 115.0,
        ly + 5.0,
        MARGIN + 135.0,
        ly + 5.0
    );
    let _ = writeln!(
        out,
        r##"  <text x="{:.1}" y="{:.1}" font-size="11">end-effector path (numbers: where each step starts)</text>"##,
        MARGIN + 140.0,
        ly + 9.0
    );
    let sy = ly + 30.0;
    let _ = writeln!(
        out,
        r##"  <line x1="{MARGIN:.1}" y1="{sy:.1}" x2="{:.1}" y2="{sy:.1}" stroke="#111111" stroke-width="2"/>"##,
        MARGIN + 0.1 * SCALE
    );
    let _ = writeln!(
        out,
        r##"  <text x="{:.1}" y="{:.1}" font-size="11">10 cm · x up (away from the robot), y left</text>"##,
        MARGIN + 0.1 * SCALE + 8.0,
        sy + 4.0
    );
    let _ = writeln!(
        out,
        r##"  <text x="{MARGIN:.1}" y="{:.1}" font-size="11">{}: {}</text>"##,
        sy + 22.0,
        esc(title),
        esc(verdict)
    );
}
