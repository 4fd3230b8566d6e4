//! SVG plots of one node's translation (one column per file; two files: before and after):
//!
//! 1. per subsequence, the normalized speed δ over normalized time t̂ (dots) with the model's
//!    curve at the fitted Δ (line), as the paper's figures 6 and 9;
//! 2. the spacing chart: per subsequence a line from key-frame to key-frame with a tick where
//!    each frame falls (its arc-length fraction), as animators draw them;
//! 3. the path (the two coordinate axes it spreads most along), a dot per sample coloured by time
//!    (blue → yellow), key-frames ringed, as the paper's figure 3.
//!
//! Elements carry classes (`frame-tick`, `key-mark`, `frame-dot`, `key-dot`, `speed-dot`,
//! `model-curve`) so that tests can check the picture against the analysis.

use super::ChannelAnalysis;
use crate::model::normalize::{normalized_speed, normalized_time};
use crate::model::spacing::model_speeds;
use crate::model::SpeedModel;
use std::fmt::Write;

const COL_W: f64 = 640.0;
const MARGIN: f64 = 20.0;
const SMALL_W: f64 = 122.0;
const SMALL_H: f64 = 110.0;
const PER_ROW: usize = 4;
/// At most this many subsequences get a speed panel (all get a spacing-chart row).
pub const MAX_SPEED_PANELS: usize = 16;
const ROW_H: f64 = 26.0;
const PATH_H: f64 = 300.0;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The colour of normalized time u ∈ [0, 1]: a viridis-like ramp from blue to yellow.
pub fn time_colour(u: f64) -> (u8, u8, u8) {
    let stops = [
        (0.0, (68.0, 1.0, 84.0)),
        (0.33, (49.0, 104.0, 142.0)),
        (0.66, (53.0, 183.0, 121.0)),
        (1.0, (253.0, 231.0, 37.0)),
    ];
    let u = u.clamp(0.0, 1.0);
    let i = stops.iter().rposition(|s| s.0 <= u).unwrap().min(stops.len() - 2);
    let (a, b) = (stops[i], stops[i + 1]);
    let f = (u - a.0) / (b.0 - a.0);
    let mix = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    (mix(a.1 .0, b.1 .0), mix(a.1 .1, b.1 .1), mix(a.1 .2, b.1 .2))
}

/// The height of one column.
fn column_height(c: &ChannelAnalysis) -> f64 {
    let panels = c.subsequences.len().min(MAX_SPEED_PANELS);
    let speed_rows = panels.div_ceil(PER_ROW) as f64;
    60.0 + speed_rows * (SMALL_H + 40.0) + 30.0 + c.subsequences.len() as f64 * ROW_H + 40.0 + PATH_H + MARGIN
}

/// The SVG document for one or two (before, after) analyses of the same node.
pub fn plot_svg(columns: &[(&str, &ChannelAnalysis)], model: &SpeedModel) -> String {
    let width = COL_W * columns.len() as f64;
    let height = columns.iter().map(|(_, c)| column_height(c)).fold(0.0, f64::max);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="DejaVu Sans, Arial, sans-serif" font-size="11">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    for (i, (title, c)) in columns.iter().enumerate() {
        let _ = writeln!(s, r#"<g class="column" transform="translate({},0)">"#, i as f64 * COL_W);
        column(&mut s, title, c, model);
        let _ = writeln!(s, "</g>");
    }
    s.push_str("</svg>\n");
    s
}

fn column(s: &mut String, title: &str, c: &ChannelAnalysis, model: &SpeedModel) {
    let node = c.node_name.clone().unwrap_or_else(|| format!("node {}", c.node));
    let anim = c.animation_name.clone().unwrap_or_else(|| format!("animation {}", c.animation));
    let _ = writeln!(
        s,
        r#"<text class="title" x="{MARGIN}" y="22" font-size="14" font-weight="bold">{}</text>"#,
        esc(title)
    );
    let _ = writeln!(
        s,
        r#"<text x="{MARGIN}" y="40">{} / {}: {} samples, {} key-frames ({})</text>"#,
        esc(&anim),
        esc(&node),
        c.samples.times.len(),
        c.key_frames.len(),
        c.keys_from
    );
    let mut y = 60.0;
    // 1. normalized speed per subsequence
    let _ = writeln!(
        s,
        r#"<text class="heading" x="{MARGIN}" y="{}" font-weight="bold">Normalized speed δ over normalized time t̂ (dots), model curve at the fitted Δ (line)</text>"#,
        y + 4.0
    );
    y += 14.0;
    for (j, q) in c.subsequences.iter().enumerate().take(MAX_SPEED_PANELS) {
        let (col, row) = (j % PER_ROW, j / PER_ROW);
        let x0 = MARGIN + 26.0 + col as f64 * (SMALL_W + 32.0);
        let y0 = y + row as f64 * (SMALL_H + 40.0) + 14.0;
        let (a, b) = (c.key_index[j], c.key_index[j + 1]);
        speed_panel(s, x0, y0, j + 1, &c.samples.times[a..=b], &c.samples.arclen[a..=b], q, model);
    }
    let panels = c.subsequences.len().min(MAX_SPEED_PANELS);
    y += panels.div_ceil(PER_ROW) as f64 * (SMALL_H + 40.0) + 16.0;
    // 2. spacing chart
    let _ = writeln!(
        s,
        r#"<text class="heading" x="{MARGIN}" y="{y}" font-weight="bold">Spacing chart: a tick per frame between key-frames</text>"#
    );
    y += 14.0;
    let (lx0, lx1) = (MARGIN + 30.0, COL_W - 190.0);
    for (j, q) in c.subsequences.iter().enumerate() {
        let yy = y + j as f64 * ROW_H + ROW_H / 2.0;
        let (a, b) = (c.key_index[j], c.key_index[j + 1]);
        let w = &c.samples.arclen[a..=b];
        let len = w[w.len() - 1] - w[0];
        let _ = writeln!(s, r#"<text x="{MARGIN}" y="{}" >{}</text>"#, yy + 4.0, j + 1);
        let _ = writeln!(s, r##"<line x1="{lx0}" y1="{yy}" x2="{lx1}" y2="{yy}" stroke="#888" stroke-width="1"/>"##);
        for (x, cls, h) in [(lx0, "key-mark", 9.0), (lx1, "key-mark", 9.0)] {
            let _ = writeln!(
                s,
                r##"<line class="{cls}" x1="{x:.2}" y1="{:.2}" x2="{x:.2}" y2="{:.2}" stroke="black" stroke-width="2.5"/>"##,
                yy - h,
                yy + h
            );
        }
        for wi in &w[1..w.len() - 1] {
            let f = if len > 0.0 { (wi - w[0]) / len } else { 0.0 };
            let x = lx0 + f * (lx1 - lx0);
            let _ = writeln!(
                s,
                r##"<line class="frame-tick" x1="{x:.2}" y1="{:.2}" x2="{x:.2}" y2="{:.2}" stroke="#d62728" stroke-width="1.5"/>"##,
                yy - 6.0,
                yy + 6.0
            );
        }
        let a_txt = q.model_accel.map_or("-".into(), |v| format!("{v:+.2}"));
        let _ = writeln!(
            s,
            r#"<text class="chart-label" x="{}" y="{}">F {:.1}  A {}  {}</text>"#,
            lx1 + 10.0,
            yy + 4.0,
            q.frames,
            a_txt,
            q.category.as_str()
        );
    }
    y += c.subsequences.len() as f64 * ROW_H + 24.0;
    // 3. the path
    path_panel(s, y, c);
}

#[allow(clippy::too_many_arguments)]
fn speed_panel(
    s: &mut String,
    x0: f64,
    y0: f64,
    number: usize,
    times: &[f64],
    w: &[f64],
    q: &super::SubsequenceAnalysis,
    model: &SpeedModel,
) {
    let (pw, ph) = (SMALL_W, SMALL_H);
    let ymax = 2.5;
    let px = |t: f64| x0 + (t + 1.0) / 2.0 * pw;
    let py = |d: f64| y0 + ph - (d.clamp(0.0, ymax) / ymax) * ph;
    let _ = writeln!(
        s,
        r##"<rect x="{x0}" y="{y0}" width="{pw}" height="{ph}" fill="none" stroke="#444" stroke-width="0.8"/>"##
    );
    let _ = writeln!(
        s,
        r##"<line x1="{x0}" y1="{:.2}" x2="{:.2}" y2="{:.2}" stroke="#ccc" stroke-dasharray="3,3"/>"##,
        py(1.0),
        x0 + pw,
        py(1.0)
    );
    for (v, label) in [(0.0, "0"), (1.0, "1"), (2.0, "2")] {
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{:.2}" font-size="9" text-anchor="end">{label}</text>"#,
            x0 - 3.0,
            py(v) + 3.0
        );
    }
    for (v, label) in [(-1.0, "-1"), (0.0, "0"), (1.0, "1")] {
        let _ = writeln!(
            s,
            r#"<text x="{:.2}" y="{}" font-size="9" text-anchor="middle">{label}</text>"#,
            px(v),
            y0 + ph + 11.0
        );
    }
    let _ = writeln!(
        s,
        r#"<text class="axis-label" x="{:.2}" y="{}" font-size="10" text-anchor="middle">normalized time t̂</text>"#,
        x0 + pw / 2.0,
        y0 + ph + 23.0
    );
    let _ = writeln!(
        s,
        r#"<text class="axis-label" x="{}" y="{:.2}" font-size="10" text-anchor="middle" transform="rotate(-90 {} {:.2})">speed δ</text>"#,
        x0 - 14.0,
        y0 + ph / 2.0,
        x0 - 14.0,
        y0 + ph / 2.0
    );
    let head = format!("{number}: {:.2}-{:.2} s", q.start, q.end);
    let _ = writeln!(s, r#"<text x="{x0}" y="{}" font-size="10">{}</text>"#, y0 - 4.0, esc(&head));
    let (Some(speeds), Some(delta)) = (normalized_speed(times, w).filter(|_| times.len() >= 3), q.model_accel) else {
        let _ = writeln!(
            s,
            r#"<text x="{:.2}" y="{:.2}" font-size="10" text-anchor="middle">{}</text>"#,
            x0 + pw / 2.0,
            y0 + ph / 2.0,
            if q.length <= 0.0 { "still" } else { "no in-between" }
        );
        return;
    };
    let th = normalized_time(times);
    // the model's curve on this grid: δ(t̂, Δ) - c(Δ), c from the grid (what the fit compares with)
    let grid_model = model_speeds(model, times, delta);
    let curve = crate::model::calibrated::speed_curve(model, times, delta); // the spacing's own curve
    let shift = th.iter().zip(&grid_model).map(|(t, m)| curve(*t) - m).sum::<f64>() / th.len() as f64;
    let pts: Vec<String> = (0..=60)
        .map(|i| {
            let t = -1.0 + i as f64 / 30.0;
            format!("{:.2},{:.2}", px(t), py(curve(t) - shift))
        })
        .collect();
    let _ = writeln!(
        s,
        r##"<polyline class="model-curve" points="{}" fill="none" stroke="#1f77b4" stroke-width="1.6"/>"##,
        pts.join(" ")
    );
    for (t, d) in th.iter().zip(&speeds) {
        let _ = writeln!(
            s,
            r##"<circle class="speed-dot" cx="{:.2}" cy="{:.2}" r="2.6" fill="#d62728"/>"##,
            px(*t),
            py(*d)
        );
    }
    let err = q.model_error.map_or(String::new(), |e| format!(" err {e:.3}"));
    let _ = writeln!(s, r#"<text x="{}" y="{}" font-size="9">Δ model {delta:+.2}{err}</text>"#, x0 + 3.0, y0 + 11.0);
}

fn path_panel(s: &mut String, y: f64, c: &ChannelAnalysis) {
    let _ = writeln!(
        s,
        r#"<text class="heading" x="{MARGIN}" y="{y}" font-weight="bold">Path, a dot per sample coloured by time (blue → yellow), key-frames ringed</text>"#
    );
    let p = &c.samples.positions;
    let (lo, hi) =
        p.iter().fold((glam::DVec3::splat(f64::INFINITY), glam::DVec3::splat(f64::NEG_INFINITY)), |(l, h), v| {
            (l.min(*v), h.max(*v))
        });
    let ext = hi - lo;
    let mut axes = [(ext.x, 0usize, "x"), (ext.y, 1, "y"), (ext.z, 2, "z")];
    axes.sort_by(|a, b| b.0.total_cmp(&a.0));
    let (ha, va) = if axes[0].1 < axes[1].1 { (axes[0], axes[1]) } else { (axes[1], axes[0]) };
    let (x0, y0, w, h) = (MARGIN + 30.0, y + 12.0, COL_W - 2.0 * MARGIN - 40.0, PATH_H - 40.0);
    let span = ha.0.max(va.0).max(1e-12);
    let scale = (w / span).min(h / span);
    let comp = |v: &glam::DVec3, k: usize| [v.x, v.y, v.z][k];
    // centred in the panel, the same scale on both axes
    let (cx, cy) = ((w - ha.0 * scale) / 2.0, (h - va.0 * scale) / 2.0);
    let px = |v: &glam::DVec3| x0 + cx + (comp(v, ha.1) - comp(&lo, ha.1)) * scale;
    let py = |v: &glam::DVec3| y0 + h - cy - (comp(v, va.1) - comp(&lo, va.1)) * scale;
    let _ = writeln!(s, r##"<rect x="{x0}" y="{y0}" width="{w}" height="{h}" fill="none" stroke="#ddd"/>"##);
    let _ = writeln!(
        s,
        r#"<text class="axis-label" x="{:.2}" y="{:.2}" font-size="10" text-anchor="middle">{}</text>"#,
        x0 + w / 2.0,
        y0 + h + 14.0,
        ha.2
    );
    let _ = writeln!(
        s,
        r#"<text class="axis-label" x="{}" y="{:.2}" font-size="10">{}</text>"#,
        x0 - 14.0,
        y0 + h / 2.0,
        va.2
    );
    let line: Vec<String> = p.iter().map(|v| format!("{:.2},{:.2}", px(v), py(v))).collect();
    let _ = writeln!(s, r##"<polyline points="{}" fill="none" stroke="#bbb" stroke-width="1"/>"##, line.join(" "));
    let (t0, t1) = (c.samples.times[0], *c.samples.times.last().unwrap());
    for (v, t) in p.iter().zip(&c.samples.times) {
        let (r, g, b) = time_colour((t - t0) / (t1 - t0).max(1e-12));
        let _ = writeln!(
            s,
            r#"<circle class="frame-dot" cx="{:.2}" cy="{:.2}" r="3" fill="rgb({r},{g},{b})"/>"#,
            px(v),
            py(v)
        );
    }
    for &k in &c.key_index {
        let v = &p[k];
        let _ = writeln!(
            s,
            r#"<circle class="key-dot" cx="{:.2}" cy="{:.2}" r="6" fill="none" stroke="black" stroke-width="1.5"/>"#,
            px(v),
            py(v)
        );
    }
}
