//! The fit's figures as SVG: the search (best test and training error by number of
//! coefficients, the paper's figure 10, the chosen model ringed), the learning curve, and the
//! regression of computed over actual speed (dots, the fitted line and the diagonal).
//!
//! One small chart kind: axes with 5 ticks each, polylines or dots per series. Elements carry
//! classes (`series-<name>`, `chosen`) so tests can check the picture against the numbers.

use super::curves::{LearningPoint, Regression};
use super::search::{by_count, Scored};
use std::fmt::Write;

const W: f64 = 560.0;
const H: f64 = 360.0;
const L: f64 = 64.0;
const R: f64 = 20.0;
const T: f64 = 36.0;
const B: f64 = 48.0;

/// A series: name (class), colour, points, drawn as a line or as dots.
struct Series<'a> {
    name: &'a str,
    colour: &'a str,
    points: Vec<(f64, f64)>,
    line: bool,
}

struct Chart<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
    series: Vec<Series<'a>>,
    /// A ringed point (the chosen model).
    mark: Option<(f64, f64)>,
    /// The x values are counts: ticks on whole numbers only.
    integer_x: bool,
}

fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        v.filter(|x| x.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9);
    (lo - pad, hi + pad)
}

impl Chart<'_> {
    fn svg(&self) -> String {
        let all = || self.series.iter().flat_map(|s| s.points.iter());
        let (x0, x1) = range(all().map(|p| p.0));
        let (y0, y1) = range(all().map(|p| p.1));
        let sx = |x: f64| L + (x - x0) / (x1 - x0) * (W - L - R);
        let sy = |y: f64| H - B - (y - y0) / (y1 - y0) * (H - T - B);
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="DejaVu Sans, Arial, sans-serif" font-size="11">"#
        );
        let _ = writeln!(s, r#"<rect width="{W}" height="{H}" fill="white"/>"#);
        let _ =
            writeln!(s, r#"<text x="{}" y="20" text-anchor="middle" font-size="13">{}</text>"#, W / 2.0, self.title);
        let _ = writeln!(s, r##"<path d="M{L},{T} V{} H{}" fill="none" stroke="#333"/>"##, H - B, W - R);
        let x_ticks: Vec<(f64, String)> = if self.integer_x {
            integer_ticks(x0, x1).into_iter().map(|x| (x, format!("{x:.0}"))).collect()
        } else {
            (0..=4).map(|i| x0 + (x1 - x0) * i as f64 / 4.0).map(|x| (x, tick(x))).collect()
        };
        for (x, label) in x_ticks {
            let _ = writeln!(s, r#"<text x="{:.1}" y="{}" text-anchor="middle">{label}</text>"#, sx(x), H - B + 16.0);
        }
        for i in 0..=4 {
            let y = y0 + (y1 - y0) * i as f64 / 4.0;
            let _ = writeln!(s, r#"<text x="{}" y="{:.1}" text-anchor="end">{}</text>"#, L - 6.0, sy(y) + 4.0, tick(y));
        }
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
            (L + W - R) / 2.0,
            H - 10.0,
            self.x_label
        );
        let _ = writeln!(
            s,
            r#"<text transform="translate(16,{}) rotate(-90)" text-anchor="middle">{}</text>"#,
            (T + H - B) / 2.0,
            self.y_label
        );
        for (i, se) in self.series.iter().enumerate() {
            let _ = write!(s, r#"<g class="series-{}" fill="{}" stroke="{}">"#, se.name, se.colour, se.colour);
            if se.line {
                let d: Vec<String> = se.points.iter().map(|&(x, y)| format!("{:.1},{:.1}", sx(x), sy(y))).collect();
                let _ = write!(s, r#"<polyline points="{}" fill="none"/>"#, d.join(" "));
            }
            for &(x, y) in &se.points {
                let r = if se.line { 2.5 } else { 1.2 };
                let _ = write!(s, r#"<circle cx="{:.1}" cy="{:.1}" r="{r}" stroke="none"/>"#, sx(x), sy(y));
            }
            let _ = writeln!(s, "</g>");
            let ly = T + 14.0 * i as f64;
            let _ = writeln!(
                s,
                r#"<text x="{}" y="{:.1}" fill="{}" text-anchor="end">{}</text>"#,
                W - R - 4.0,
                ly + 4.0,
                se.colour,
                se.name
            );
        }
        if let Some((x, y)) = self.mark {
            let _ = writeln!(
                s,
                r#"<circle class="chosen" cx="{:.1}" cy="{:.1}" r="6" fill="none" stroke="black"/>"#,
                sx(x),
                sy(y)
            );
        }
        s.push_str("</svg>\n");
        s
    }
}

/// Whole-number ticks inside [lo, hi]: the multiples of the smallest step 1, 2 or 5 × 10^k
/// that the span holds at most 8 times (so at most 9 ticks).
fn integer_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let (first, last) = (lo.ceil(), hi.floor());
    if last < first {
        return vec![];
    }
    let span = last - first;
    let step =
        (0..20).flat_map(|k| [1.0, 2.0, 5.0].map(|m| m * 10f64.powi(k))).find(|&s| span / s <= 8.0).unwrap_or(f64::MAX);
    let start = (first / step).ceil() * step;
    (0..).map(|k| start + k as f64 * step).take_while(|&x| x <= last).collect()
}

fn tick(v: f64) -> String {
    let a = v.abs();
    if a >= 10.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.3}")
    }
}

/// The paper's figure 10: per number of coefficients the best test and training error.
pub fn search_svg(scores: &[Scored], chosen: usize) -> String {
    let rows = by_count(scores);
    let c = &scores[chosen];
    Chart {
        title: "Best cross-validated error by number of coefficients",
        x_label: "coefficients",
        y_label: "mean absolute error of δ",
        series: vec![
            Series {
                name: "test",
                colour: "#c0392b",
                points: rows.iter().map(|r| (r.0 as f64, r.1)).collect(),
                line: true,
            },
            Series {
                name: "train",
                colour: "#2471a3",
                points: rows.iter().map(|r| (r.0 as f64, r.2)).collect(),
                line: true,
            },
        ],
        mark: Some((c.structure.count() as f64, c.test)),
        integer_x: true,
    }
    .svg()
}

/// Error against training-set size.
pub fn learning_svg(points: &[LearningPoint]) -> String {
    Chart {
        title: "Learning curve of the chosen model",
        x_label: "training subsequences",
        y_label: "mean absolute error of δ",
        series: vec![
            Series {
                name: "test",
                colour: "#c0392b",
                points: points.iter().map(|p| (p.size, p.test)).collect(),
                line: true,
            },
            Series {
                name: "train",
                colour: "#2471a3",
                points: points.iter().map(|p| (p.size, p.train)).collect(),
                line: true,
            },
        ],
        mark: None,
        integer_x: false,
    }
    .svg()
}

/// Computed over actual speed (at most 4000 dots, evenly picked), the regression line and y = x.
pub fn regression_svg(reg: &Regression) -> String {
    let step = reg.points.len().div_ceil(4000).max(1);
    let dots: Vec<(f64, f64)> = reg.points.iter().step_by(step).copied().collect();
    let (lo, hi) = range(dots.iter().map(|p| p.0));
    let title = format!("Computed over actual speed: slope {:.3}, r {:.3}", reg.slope, reg.r);
    Chart {
        title: &title,
        x_label: "actual δ",
        y_label: "computed δ (out of fold)",
        series: vec![
            Series { name: "samples", colour: "#7f8c8d", points: dots, line: false },
            Series {
                name: "regression",
                colour: "#c0392b",
                points: vec![(lo, reg.intercept + reg.slope * lo), (hi, reg.intercept + reg.slope * hi)],
                line: true,
            },
            Series { name: "identity", colour: "#2471a3", points: vec![(lo, lo), (hi, hi)], line: true },
        ],
        mark: None,
        integer_x: false,
    }
    .svg()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A count axis (the search's coefficients, 1..11) is labelled with whole numbers only, a
    /// whole step apart, inside the drawn range (it read 1.1, 6.0, 11 before).
    #[test]
    fn count_axes_get_whole_ticks() {
        let points: Vec<(f64, f64)> = (1..=11).map(|n| (n as f64, 1.0 / n as f64)).collect();
        let chart = Chart {
            title: "t",
            x_label: "coefficients",
            y_label: "e",
            series: vec![Series { name: "test", colour: "#000", points, line: true }],
            mark: None,
            integer_x: true,
        };
        let svg = chart.svg();
        let x_row = format!(r#"y="{}" text-anchor="middle">"#, H - B + 16.0);
        let labels: Vec<&str> =
            svg.lines().filter_map(|l| l.split(&x_row).nth(1)).map(|l| l.trim_end_matches("</text>")).collect();
        assert!(labels.len() >= 3, "{svg}");
        for l in &labels {
            assert!(l.parse::<i64>().is_ok(), "{labels:?}");
        }
        assert_eq!(integer_ticks(0.5, 11.5), vec![2.0, 4.0, 6.0, 8.0, 10.0]);
        assert_eq!(integer_ticks(0.9, 3.1), vec![1.0, 2.0, 3.0]);
        assert_eq!(integer_ticks(-5.0, 205.0), vec![0.0, 50.0, 100.0, 150.0, 200.0]);
    }
}
