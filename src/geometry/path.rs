//! A channel's trajectory: the segments between its keys and a cumulative arc-length table.
//!
//! Arc length at time t is `cum[i] + L_i(u)` for the segment i holding t; the inverse walks
//! the table (binary search, or a forward walk for sorted queries) and inverts one segment.
//! LINEAR lengths are exact (up to rounding); CUBICSPLINE lengths are accurate to 1e-9 of the
//! path length (see [`super::segment::Hermite`] and its tests).

use super::segment::{Hermite, Line, ParamCurve, ParamCurveArclen, Segment};
use super::steps::for_each_step;
use glam::DVec3;

/// Relative accuracy requested from segment inverses (of the segment's length).
const INVERSE_REL_ACCURACY: f64 = 1e-13;

/// A trajectory through keys at strictly increasing times.
#[derive(Clone, Debug)]
pub struct Path {
    times: Vec<f64>,
    shape: Shape,
    /// Arc length at each key; `cum[0] = 0`.
    cum: Vec<f64>,
}

/// The pieces between the keys.
#[derive(Clone, Debug)]
enum Shape {
    /// LINEAR: segment i is the line from point i to point i + 1 (kept as points: half the
    /// memory of one `Segment` per key, and the lengths are the table's differences).
    Polyline(Vec<DVec3>),
    /// One segment per pair of keys (CUBICSPLINE).
    Segments(Vec<Segment>),
}

impl Path {
    /// A polyline through `points` at `times` (LINEAR interpolation).
    pub fn linear(times: Vec<f64>, points: &[DVec3]) -> Self {
        Self::polyline(times, points.to_vec())
    }

    /// [`Path::linear`], taking the points.
    pub fn polyline(times: Vec<f64>, points: Vec<DVec3>) -> Self {
        assert_eq!(times.len(), points.len(), "one point per key");
        let mut cum = Vec::with_capacity(times.len());
        let mut acc = 0.0;
        cum.push(acc);
        for_each_step(
            points.len(),
            |k| points[k],
            |d| {
                acc += d;
                cum.push(acc);
            },
        );
        Path { times, shape: Shape::Polyline(points), cum }
    }

    /// The glTF CUBICSPLINE curve: per key an in-tangent a_k, a value v_k and an out-tangent b_k;
    /// the segment k → k+1 uses Δt·b_k and Δt·a_{k+1}.
    pub fn cubic(times: Vec<f64>, in_tangents: &[DVec3], values: &[DVec3], out_tangents: &[DVec3]) -> Self {
        let segments = (0..values.len().saturating_sub(1))
            .map(|k| {
                let dt = times[k + 1] - times[k];
                Segment::Hermite(Box::new(Hermite::new(
                    values[k],
                    out_tangents[k] * dt,
                    values[k + 1],
                    in_tangents[k + 1] * dt,
                )))
            })
            .collect();
        Self::from_segments(times, segments)
    }

    fn from_segments(times: Vec<f64>, segments: Vec<Segment>) -> Self {
        assert_eq!(times.len(), segments.len() + 1, "one segment between each two keys");
        let mut cum = Vec::with_capacity(times.len());
        cum.push(0.0);
        for s in &segments {
            cum.push(cum.last().unwrap() + s.length());
        }
        Path { times, shape: Shape::Segments(segments), cum }
    }

    /// Number of segments (keys - 1; 0 for a single key).
    fn segment_count(&self) -> usize {
        self.times.len().saturating_sub(1)
    }

    /// The point at parameter `u` of segment `i`.
    fn eval(&self, i: usize, u: f64) -> DVec3 {
        match &self.shape {
            Shape::Polyline(p) => Line { p0: p[i], p1: p[i + 1] }.eval(u),
            Shape::Segments(s) => s[i].eval(u),
        }
    }

    /// Key times.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Total arc length.
    pub fn length(&self) -> f64 {
        *self.cum.last().unwrap()
    }

    /// Arc length at each key.
    pub fn key_arclens(&self) -> &[f64] {
        &self.cum
    }

    /// The segment index and local parameter of time `t` (clamped to the path's span).
    fn locate_time(&self, t: f64) -> (usize, f64) {
        let n = self.segment_count();
        if n == 0 {
            return (0, 0.0);
        }
        let i = self.times.partition_point(|&x| x <= t).saturating_sub(1).min(n - 1);
        let (t0, t1) = (self.times[i], self.times[i + 1]);
        (i, ((t - t0) / (t1 - t0)).clamp(0.0, 1.0))
    }

    /// The original motion's position at time `t`: exactly the key value at a key time.
    pub fn point_at_time(&self, t: f64) -> DVec3 {
        if self.segment_count() == 0 {
            return DVec3::NAN;
        }
        let (i, u) = self.locate_time(t);
        self.eval(i, u)
    }

    /// Arc length travelled by time `t`: exactly the table's value at a key time.
    pub fn arclen_at_time(&self, t: f64) -> f64 {
        if self.segment_count() == 0 {
            return 0.0;
        }
        let (i, u) = self.locate_time(t);
        self.arclen_at(i, u)
    }

    /// Arc length at parameter `u` of segment `i`: exactly the table's value at its ends.
    fn arclen_at(&self, i: usize, u: f64) -> f64 {
        match (u, &self.shape) {
            (0.0, _) => self.cum[i],
            (1.0, _) => self.cum[i + 1],
            (_, Shape::Polyline(p)) => self.cum[i] + Line { p0: p[i], p1: p[i + 1] }.arclen_to(u, 0.0),
            (_, Shape::Segments(s)) => self.cum[i] + s[i].arclen_to(u, self.accuracy(i)),
        }
    }

    fn accuracy(&self, i: usize) -> f64 {
        match &self.shape {
            Shape::Polyline(_) => 0.0, // lines invert exactly
            Shape::Segments(s) => s[i].length() * INVERSE_REL_ACCURACY,
        }
    }

    /// Points at the non-decreasing arc lengths `w`, walking the table forward once; the
    /// parameters found never decrease, so the motion never runs backwards along the path.
    pub fn points_at_arclens(&self, w: &[f64]) -> Vec<DVec3> {
        let mut out = vec![DVec3::ZERO; w.len()];
        self.points_at_arclens_into(w, &mut out);
        out
    }

    /// [`Path::points_at_arclens`] into `out` (same length as `w`).
    pub fn points_at_arclens_into(&self, w: &[f64], out: &mut [DVec3]) {
        self.walk(w, |k, i, u| out[k] = self.eval(i, u));
    }

    /// A cursor for [`Path::points_at_arclens`] over consecutive runs of arc lengths, each run
    /// starting at or after where the previous one ended: the table is walked once in all.
    pub fn arclen_cursor(&self) -> ArclenCursor<'_> {
        ArclenCursor { path: self, i: 0 }
    }

    /// Times at which the original motion has travelled the non-decreasing arc lengths `w`
    /// (the inverse of [`Path::arclen_at_time`], found by the same walk as
    /// [`Path::points_at_arclens`], so `point_at_time` of each answer is the point that call
    /// gives, up to rounding). Non-decreasing; where the part stands still (a flat stretch of
    /// arc length) the answer is the start of the stretch for its arc length and beyond it for
    /// anything larger.
    pub fn times_at_arclens(&self, w: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; w.len()];
        self.times_at_arclens_into(w, &mut out);
        out
    }

    /// [`Path::times_at_arclens`] into `out` (same length as `w`).
    pub fn times_at_arclens_into(&self, w: &[f64], out: &mut [f64]) {
        self.walk(w, |k, i, u| {
            out[k] = match u {
                0.0 => self.times[i],
                1.0 => self.times[i + 1],
                _ => self.times[i] + u * (self.times[i + 1] - self.times[i]),
            }
        });
    }

    /// Calls `f(k, segment, parameter)` for each of the non-decreasing arc lengths `w[k]`,
    /// walking the table forward once; the parameters never decrease.
    fn walk(&self, w: &[f64], f: impl FnMut(usize, usize, f64)) {
        let n = self.segment_count();
        if n == 0 {
            return;
        }
        let first = w.first().copied().unwrap_or(0.0);
        // First segment whose end reaches `first`.
        let i = self.cum[1..].partition_point(|&c| c < first).min(n - 1);
        self.walk_from(i, w, f);
    }

    /// [`Path::walk`] from segment `i`, which must not be past the first segment whose end
    /// reaches `w[0]` (the walk finds that one); returns the segment of the last arc length.
    fn walk_from(&self, mut i: usize, w: &[f64], mut f: impl FnMut(usize, usize, f64)) -> usize {
        let n = self.segment_count();
        if n == 0 {
            return 0;
        }
        let mut last_u = 0.0f64;
        for (k, &s) in w.iter().enumerate() {
            let mut moved = false;
            while i + 1 < n && self.cum[i + 1] < s {
                i += 1;
                moved = true;
            }
            if moved {
                last_u = 0.0;
            }
            let u = match &self.shape {
                // a line's length is in the table already: no square root per sample
                Shape::Polyline(_) => {
                    let len = self.cum[i + 1] - self.cum[i];
                    if len > 0.0 {
                        ((s - self.cum[i]) / len).clamp(0.0, 1.0)
                    } else {
                        0.0
                    }
                }
                Shape::Segments(seg) => seg[i].inv_arclen(s - self.cum[i], self.accuracy(i)),
            }
            .max(last_u);
            last_u = u;
            f(k, i, u);
        }
        i
    }

    /// [`Path::walk_from`] and [`Line`] evaluation for a polyline, in one loop (the same
    /// arithmetic: the bake spends most of its time here).
    fn polyline_points_from(&self, points: &[DVec3], mut i: usize, w: &[f64], out: &mut [DVec3]) -> usize {
        let n = self.segment_count();
        if n == 0 {
            return 0;
        }
        let cum = &self.cum[..];
        let mut last_u = 0.0f64;
        for (&s, o) in w.iter().zip(out.iter_mut()) {
            let start = i;
            while i + 1 < n && cum[i + 1] < s {
                i += 1;
            }
            if i != start {
                last_u = 0.0;
            }
            let len = cum[i + 1] - cum[i];
            let u = if len > 0.0 { ((s - cum[i]) / len).clamp(0.0, 1.0) } else { 0.0 }.max(last_u);
            last_u = u;
            *o = (1.0 - u) * points[i] + u * points[i + 1];
        }
        i
    }

    /// A cursor for evaluating the original motion at non-decreasing times.
    pub fn cursor(&self) -> TimeCursor<'_> {
        TimeCursor { path: self, i: 0 }
    }
}

/// Points at runs of non-decreasing arc lengths, each run at or after the previous one (see
/// [`Path::arclen_cursor`]); gives what [`Path::points_at_arclens_into`] gives for each run.
pub struct ArclenCursor<'a> {
    path: &'a Path,
    /// The segment where the previous run ended.
    i: usize,
}

impl ArclenCursor<'_> {
    /// [`Path::points_at_arclens_into`] for the next run `w`.
    pub fn points_into(&mut self, w: &[f64], out: &mut [DVec3]) {
        let p = self.path;
        self.i = match &p.shape {
            Shape::Polyline(points) => p.polyline_points_from(points, self.i, w, out),
            Shape::Segments(_) => p.walk_from(self.i, w, |k, i, u| out[k] = p.eval(i, u)),
        };
    }
}

/// Sequential evaluation at non-decreasing times: walks the keys forward instead of searching.
pub struct TimeCursor<'a> {
    path: &'a Path,
    i: usize,
}

impl TimeCursor<'_> {
    /// The position at time `t` (clamped to the span); equals [`Path::point_at_time`].
    pub fn point_at(&mut self, t: f64) -> DVec3 {
        if self.path.segment_count() == 0 {
            return DVec3::NAN;
        }
        let (i, u) = self.locate(t);
        self.path.eval(i, u)
    }

    /// The arc length at time `t`; equals [`Path::arclen_at_time`].
    pub fn arclen_at(&mut self, t: f64) -> f64 {
        if self.path.segment_count() == 0 {
            return 0.0;
        }
        let (i, u) = self.locate(t);
        self.path.arclen_at(i, u)
    }

    /// [`Path::locate_time`], walking forward from the previous time (needs a segment).
    fn locate(&mut self, t: f64) -> (usize, f64) {
        let p = self.path;
        let n = p.segment_count();
        if self.i > 0 && t < p.times[self.i] {
            self.i = 0; // went back: restart (callers normally go forward)
        }
        while self.i + 1 < n && p.times[self.i + 1] <= t {
            self.i += 1;
        }
        let (t0, t1) = (p.times[self.i], p.times[self.i + 1]);
        (self.i, ((t - t0) / (t1 - t0)).clamp(0.0, 1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bent() -> Path {
        Path::linear(
            vec![0.0, 1.0, 2.0, 3.0],
            &[DVec3::ZERO, DVec3::new(3.0, 4.0, 0.0), DVec3::new(3.0, 4.0, 12.0), DVec3::new(3.0, 4.0, 12.0)],
        )
    }

    #[test]
    fn polyline_lengths_are_exact() {
        let p = bent();
        assert_eq!(p.key_arclens(), &[0.0, 5.0, 17.0, 17.0]);
        assert_eq!(p.arclen_at_time(1.5), 11.0);
        assert_eq!(p.point_at_time(2.0), DVec3::new(3.0, 4.0, 12.0));
    }

    #[test]
    fn inverse_walk_hits_keys_and_interpolates() {
        let p = bent();
        let pts = p.points_at_arclens(&[0.0, 2.5, 5.0, 11.0, 17.0]);
        assert_eq!(pts[0], DVec3::ZERO);
        assert!((pts[1] - DVec3::new(1.5, 2.0, 0.0)).length() < 1e-15);
        assert_eq!(pts[2], DVec3::new(3.0, 4.0, 0.0));
        assert!((pts[3] - DVec3::new(3.0, 4.0, 6.0)).length() < 1e-15);
        assert_eq!(pts[4], DVec3::new(3.0, 4.0, 12.0));
    }

    #[test]
    fn cursor_equals_point_at_time_and_arclen_at_time() {
        let p = bent();
        let mut c = p.cursor();
        for i in 0..=60 {
            let t = i as f64 * 0.05;
            assert_eq!(c.point_at(t), p.point_at_time(t), "t = {t}");
            assert_eq!(c.arclen_at(t), p.arclen_at_time(t), "t = {t}");
        }
    }

    #[test]
    fn arclen_cursor_equals_the_search() {
        let p = bent();
        // runs of arc lengths, each starting where the previous ended (shared ends, still stretch)
        let runs: [&[f64]; 4] = [&[0.0, 1.0, 5.0], &[5.0, 5.0, 9.0], &[17.0, 17.0], &[17.0, 18.0]];
        let mut a = p.arclen_cursor();
        for w in runs {
            let mut got = vec![DVec3::ZERO; w.len()];
            a.points_into(w, &mut got);
            assert_eq!(got, p.points_at_arclens(w), "run {w:?}");
        }
    }

    #[test]
    fn cubic_path_is_continuous_at_keys() {
        let times = vec![0.0, 0.5, 1.5];
        let v = [DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 1.0)];
        let a = [DVec3::Y, DVec3::Z, DVec3::X];
        let b = [DVec3::X, DVec3::Y, DVec3::Z];
        let p = Path::cubic(times, &a, &v, &b);
        assert_eq!(p.point_at_time(0.5), DVec3::X);
        let near = p.point_at_time(0.5 - 1e-9);
        assert!((near - DVec3::X).length() < 1e-8);
        let w = p.arclen_at_time(0.5);
        assert_eq!(w, p.key_arclens()[1]);
        let back = p.points_at_arclens(&[w])[0];
        assert!((back - DVec3::X).length() < 1e-9);
        let t = p.times_at_arclens(&[w])[0];
        assert!((t - 0.5).abs() < 1e-9, "{t}");
    }

    #[test]
    fn times_at_arclens_inverts_arclen_at_time() {
        let p = bent();
        // Segment 2 (t 2..3) stands still: arc length 17 is reached at t = 2.
        let t = p.times_at_arclens(&[0.0, 2.5, 5.0, 11.0, 17.0]);
        assert_eq!(t, vec![0.0, 0.5, 1.0, 1.5, 2.0]);
        for &x in &[0.1, 0.7, 1.3, 1.9] {
            let back = p.times_at_arclens(&[p.arclen_at_time(x)])[0];
            assert!((back - x).abs() < 1e-12, "{x} -> {back}");
        }
    }
}
