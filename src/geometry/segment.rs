//! Curve segments between two keys, parameterized by u ∈ [0, 1].

use super::gauss_legendre::integrate8;
use glam::DVec3;

/// A curve parameterized on [0, 1].
pub trait ParamCurve {
    /// The point at parameter `u`; `eval(0)` and `eval(1)` are the end points exactly.
    fn eval(&self, u: f64) -> DVec3;
}

/// Arc length of a curve and its inverse, to a stated accuracy (kurbo's `ParamCurveArclen`).
pub trait ParamCurveArclen: ParamCurve {
    /// Length of the curve on [0, u], with absolute error at most `accuracy`.
    fn arclen_to(&self, u: f64, accuracy: f64) -> f64;
    /// Total length.
    fn arclen(&self, accuracy: f64) -> f64 {
        self.arclen_to(1.0, accuracy)
    }
    /// The parameter u at which the length from 0 is `s` (clamped to [0, length]), with the
    /// length at the answer within `accuracy` of `s`. Monotone in `s`.
    fn inv_arclen(&self, s: f64, accuracy: f64) -> f64;
}

/// A straight segment (LINEAR interpolation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    pub p0: DVec3,
    pub p1: DVec3,
}

impl ParamCurve for Line {
    fn eval(&self, u: f64) -> DVec3 {
        // (1-u) p0 + u p1 gives the end points exactly at u = 0 and u = 1.
        (1.0 - u) * self.p0 + u * self.p1
    }
}

impl ParamCurveArclen for Line {
    fn arclen_to(&self, u: f64, _accuracy: f64) -> f64 {
        u.clamp(0.0, 1.0) * self.p0.distance(self.p1)
    }
    fn inv_arclen(&self, s: f64, _accuracy: f64) -> f64 {
        let len = self.p0.distance(self.p1);
        if len > 0.0 {
            (s / len).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }
}

/// The glTF CUBICSPLINE segment: p(u) = h00 v_k + h10 Δt b_k + h01 v_{k+1} + h11 Δt a_{k+1}
/// (glTF 2.0 spec, Appendix C), with the tangents already multiplied by the duration Δt.
///
/// Its length is computed once by adaptive 8-point Gauss–Legendre on a subdivision of [0, 1]
/// (halve an interval until the rule on it and on its halves agree to `tol` × its width), and
/// kept as a table of (u, length) knots; lengths inside a knot interval use the rule on the
/// part, and the inverse is a Newton iteration safeguarded by bisection on that interval.
///
/// The speed |p'(u)| is evaluated from p1 - p0 and the tangents, so its rounding is relative
/// to the segment's own size, not to its distance from the origin (a 1 cm segment at x = 100
/// never met a tolerance of 1e-13 of its length when p'(u) was a sum of p0 and p1 terms).
/// Subdivision stops at depth [`MAX_DEPTH`] and after [`MAX_SPLITS`] halvings, so it ends on
/// any curve; the table records the estimated error of each knot's length.
#[derive(Clone, Debug)]
pub struct Hermite {
    pub p0: DVec3,
    /// Out-tangent of the first key × Δt.
    pub m0: DVec3,
    pub p1: DVec3,
    /// In-tangent of the second key × Δt.
    pub m1: DVec3,
    /// Knots (u_j, length on [0, u_j]), u_0 = 0, last = (1, total length).
    knots: Vec<(f64, f64)>,
    /// Estimated error of each knot's length: the sum of |rule − rule on the halves| of the
    /// intervals before it (an overestimate: the halves' sum is kept, which is far better).
    errors: Vec<f64>,
    /// Whether some interval was kept at [`MAX_DEPTH`] or [`MAX_SPLITS`] before it met the
    /// tolerance (a cusp): halving further would not do better within the bounds.
    exhausted: bool,
    /// The tolerance the table was built to (per unit of u): what a refinement can reach.
    tol: f64,
}

/// Relative accuracy the Hermite table is built to (of the segment's control-polygon length).
const HERMITE_REL_TOL: f64 = 1e-13;
/// Deepest halving of [0, 1] (intervals of 2^-40).
pub const MAX_DEPTH: u32 = 40;
/// Most halvings for one segment's table (at most 2 · 4096 + 1 knots).
pub const MAX_SPLITS: u32 = 4096;
/// Most halvings of one [`ParamCurveArclen::arclen_to`] asked for more than the table holds.
const MAX_REFINE_SPLITS: u32 = 256;

/// The state of one table's subdivision.
struct Subdivision {
    tol: f64,
    splits_left: u32,
    knots: Vec<(f64, f64)>,
    errors: Vec<f64>,
    exhausted: bool,
}

impl Hermite {
    /// Builds the segment and its length table.
    pub fn new(p0: DVec3, m0: DVec3, p1: DVec3, m1: DVec3) -> Self {
        let mut h = Hermite { p0, m0, p1, m1, knots: Vec::new(), errors: Vec::new(), exhausted: false, tol: 0.0 };
        // Control polygon of the equivalent Bézier bounds the length from above.
        let (b1, b2) = (p0 + m0 / 3.0, p1 - m1 / 3.0);
        let bound = p0.distance(b1) + b1.distance(b2) + b2.distance(p1);
        let tol = (bound * HERMITE_REL_TOL).max(1e-300);
        h.tol = tol;
        let mut s =
            Subdivision { tol, splits_left: MAX_SPLITS, knots: vec![(0.0, 0.0)], errors: vec![0.0], exhausted: false };
        if bound > 0.0 {
            h.subdivide(0.0, 1.0, h.gl(0.0, 1.0), 0, &mut s);
        } else {
            s.knots.push((1.0, 0.0));
            s.errors.push(0.0);
        }
        (h.knots, h.errors, h.exhausted) = (s.knots, s.errors, s.exhausted);
        h
    }

    /// p'(u), from the chord p1 - p0 and the tangents.
    pub fn deriv(&self, u: f64) -> DVec3 {
        let u2 = u * u;
        (-6.0 * u2 + 6.0 * u) * (self.p1 - self.p0)
            + (3.0 * u2 - 4.0 * u + 1.0) * self.m0
            + (3.0 * u2 - 2.0 * u) * self.m1
    }

    fn gl(&self, a: f64, b: f64) -> f64 {
        integrate8(|u| self.deriv(u).length(), a, b)
    }

    fn subdivide(&self, a: f64, b: f64, whole: f64, depth: u32, s: &mut Subdivision) {
        let m = 0.5 * (a + b);
        let (left, right) = (self.gl(a, m), self.gl(m, b));
        let diff = (whole - (left + right)).abs();
        // Scale the tolerance with the interval so the errors of the pieces add up to ≤ tol.
        let met = diff <= s.tol * (b - a);
        if met || depth >= MAX_DEPTH || s.splits_left == 0 {
            s.exhausted |= !met;
            let base = s.knots.last().unwrap().1;
            let err = s.errors.last().unwrap() + diff;
            s.knots.push((m, base + left));
            s.knots.push((b, base + left + right));
            s.errors.extend([err, err]);
        } else {
            s.splits_left -= 1;
            self.subdivide(a, m, left, depth + 1, s);
            self.subdivide(m, b, right, depth + 1, s);
        }
    }

    /// The length on [a, b] to `accuracy`, by the same halving as the table, from `whole`,
    /// the rule on [a, b] (for [`ParamCurveArclen::arclen_to`] asked for more than the table),
    /// within `budget` halvings.
    fn refine(&self, a: f64, b: f64, whole: f64, accuracy: f64, depth: u32, budget: &mut u32) -> f64 {
        let m = 0.5 * (a + b);
        let (left, right) = (self.gl(a, m), self.gl(m, b));
        let enough = accuracy.max(self.tol * (b - a));
        if depth >= MAX_DEPTH || *budget == 0 || (whole - (left + right)).abs() <= enough {
            return left + right;
        }
        *budget -= 1;
        let half = 0.5 * accuracy;
        self.refine(a, m, left, half, depth + 1, budget) + self.refine(m, b, right, half, depth + 1, budget)
    }

    /// Number of knots of the length table (for tests of its size).
    pub fn knot_count(&self) -> usize {
        self.knots.len()
    }

    /// Estimated error of the table's total length.
    pub fn length_error(&self) -> f64 {
        *self.errors.last().unwrap()
    }

    /// Index j of the knot interval [u_j, u_{j+1}] holding u.
    fn interval_of_u(&self, u: f64) -> usize {
        let i = self.knots.partition_point(|k| k.0 <= u);
        i.saturating_sub(1).min(self.knots.len() - 2)
    }

    /// Total length from the table.
    pub fn length(&self) -> f64 {
        self.knots.last().unwrap().1
    }
}

impl ParamCurve for Hermite {
    fn eval(&self, u: f64) -> DVec3 {
        let (u2, u3) = (u * u, u * u * u);
        let h00 = 2.0 * u3 - 3.0 * u2 + 1.0;
        let h10 = u3 - 2.0 * u2 + u;
        let h01 = -2.0 * u3 + 3.0 * u2;
        let h11 = u3 - u2;
        h00 * self.p0 + h10 * self.m0 + h01 * self.p1 + h11 * self.m1
    }
}

impl ParamCurveArclen for Hermite {
    /// The table's length to u's knot plus the rule on the rest of u's interval, checked
    /// against the rule on its halves: when they agree to what the knot's estimated error
    /// leaves of `accuracy` (never less than the table's own tolerance on that width: finer
    /// cannot be had), that sum; else the rest is halved as the table was (at most 256 times).
    /// A table that reached its bounds (a cusp) answers as it is.
    fn arclen_to(&self, u: f64, accuracy: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        let j = self.interval_of_u(u);
        let (uj, lj) = self.knots[j];
        if u == 1.0 && (self.errors[j + 1] <= accuracy || self.exhausted) {
            return self.length();
        }
        let part = self.gl(uj, u);
        if self.exhausted || u == uj {
            return lj + part;
        }
        let rest = (accuracy - self.errors[j]).max(self.tol * (u - uj));
        let m = 0.5 * (uj + u);
        let (left, right) = (self.gl(uj, m), self.gl(m, u));
        if (part - (left + right)).abs() <= rest {
            return lj + part;
        }
        let mut budget = MAX_REFINE_SPLITS;
        let half = 0.5 * rest;
        lj + self.refine(uj, m, left, half, 1, &mut budget) + self.refine(m, u, right, half, 1, &mut budget)
    }

    fn inv_arclen(&self, s: f64, accuracy: f64) -> f64 {
        let total = self.length();
        if s <= 0.0 || total <= 0.0 {
            return 0.0;
        }
        if s >= total {
            return 1.0;
        }
        let j = self.knots.partition_point(|k| k.1 < s).clamp(1, self.knots.len() - 1) - 1;
        let (mut lo, llo) = self.knots[j];
        let (mut hi, _) = self.knots[j + 1];
        let target = s - llo;
        let base = lo;
        let mut u = lo + (hi - lo) * 0.5;
        for _ in 0..100 {
            let f = self.gl(base, u) - target;
            if f.abs() <= accuracy {
                break;
            }
            if f > 0.0 {
                hi = u
            } else {
                lo = u
            }
            let speed = self.deriv(u).length();
            let newton = if speed > 0.0 { u - f / speed } else { f64::NAN };
            u = if newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
            if hi - lo <= f64::EPSILON * 4.0 {
                break;
            }
        }
        u
    }
}

/// One segment of a path.
#[derive(Clone, Debug)]
pub enum Segment {
    Line(Line),
    Hermite(Box<Hermite>),
}

impl Segment {
    /// Length of the whole segment.
    pub fn length(&self) -> f64 {
        match self {
            Segment::Line(l) => l.arclen(0.0),
            Segment::Hermite(h) => h.length(),
        }
    }
}

impl ParamCurve for Segment {
    fn eval(&self, u: f64) -> DVec3 {
        match self {
            Segment::Line(l) => l.eval(u),
            Segment::Hermite(h) => h.eval(u),
        }
    }
}

impl ParamCurveArclen for Segment {
    fn arclen_to(&self, u: f64, accuracy: f64) -> f64 {
        match self {
            Segment::Line(l) => l.arclen_to(u, accuracy),
            Segment::Hermite(h) => h.arclen_to(u, accuracy),
        }
    }
    fn inv_arclen(&self, s: f64, accuracy: f64) -> f64 {
        match self {
            Segment::Line(l) => l.inv_arclen(s, accuracy),
            Segment::Hermite(h) => h.inv_arclen(s, accuracy),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Reference length by composite Simpson on 2^18 intervals with Richardson extrapolation.
    fn reference_length(h: &Hermite) -> f64 {
        let simpson = |n: usize| {
            let dx = 1.0 / n as f64;
            let mut s = h.deriv(0.0).length() + h.deriv(1.0).length();
            for i in 1..n {
                let w = if i % 2 == 1 { 4.0 } else { 2.0 };
                s += w * h.deriv(i as f64 * dx).length();
            }
            s * dx / 3.0
        };
        let (a, b) = (simpson(1 << 17), simpson(1 << 18));
        b + (b - a) / 15.0
    }

    /// Reference length on [0, u]: composite Simpson on 2^16 and 2^17 intervals, Richardson.
    fn reference_to(h: &Hermite, u: f64) -> f64 {
        let simpson = |n: usize| {
            let dx = u / n as f64;
            let mut s = h.deriv(0.0).length() + h.deriv(u).length();
            for i in 1..n {
                s += if i % 2 == 1 { 4.0 } else { 2.0 } * h.deriv(i as f64 * dx).length();
            }
            s * dx / 3.0
        };
        let (a, b) = (simpson(1 << 16), simpson(1 << 17));
        b + (b - a) / 15.0
    }

    #[test]
    fn straight_hermite_has_chord_length() {
        let p0 = DVec3::new(1.0, 2.0, 3.0);
        let p1 = DVec3::new(4.0, 6.0, 3.0);
        let d = p1 - p0;
        let h = Hermite::new(p0, d, p1, d); // tangents = chord: uniform motion on the line
        assert!((h.length() - 5.0).abs() < 1e-12);
        assert!((h.inv_arclen(2.5, 1e-12) - 0.5).abs() < 1e-9);
    }

    #[test]
    fn end_points_are_exact() {
        let h = Hermite::new(DVec3::new(0.1, 0.2, 0.3), DVec3::X, DVec3::new(0.7, -0.2, 0.9), DVec3::Y);
        assert_eq!(h.eval(0.0), h.p0);
        assert_eq!(h.eval(1.0), h.p1);
        let l = Line { p0: h.p0, p1: h.p1 };
        assert_eq!(l.eval(0.0), l.p0);
        assert_eq!(l.eval(1.0), l.p1);
    }

    /// Issue 17: short segments far from the origin, zero tangents (the speed vanishes at both
    /// ends). The table used to subdivide to depth 40 (2 GiB); it now meets its tolerance with
    /// a few knots, and the length is exact to 1e-9 of the segment's own length.
    #[test]
    fn short_segments_far_from_the_origin_are_accurate_and_small() {
        for (x0, x1) in [(100.0, 100.01), (10.0, 10.001), (1e6, 1e6 + 0.125), (-3e4, -3e4 + 1e-3)] {
            let (p0, p1) = (DVec3::new(x0, 2.0, -1.0), DVec3::new(x1, 2.0, -1.0));
            let h = Hermite::new(p0, DVec3::ZERO, p1, DVec3::ZERO);
            let want = p1.distance(p0);
            assert!((h.length() - want).abs() <= 1e-9 * want, "{x0}: {} vs {want}", h.length());
            assert!(h.knot_count() < 200, "{x0}: {} knots", h.knot_count());
        }
    }

    /// Every table ends within its bounds, whatever the curve (cusps, huge tangents, tiny
    /// chords), and its estimated error is stated.
    #[test]
    fn tables_are_bounded_on_pathological_curves() {
        let cusp = Hermite::new(DVec3::ZERO, DVec3::new(3.0, 0.0, 0.0), DVec3::ZERO, DVec3::new(3.0, 0.0, 0.0));
        let huge = Hermite::new(DVec3::ZERO, DVec3::splat(1e30), DVec3::X, DVec3::splat(-1e30));
        let tiny = Hermite::new(DVec3::splat(1e15), DVec3::ZERO, DVec3::splat(1e15 + 0.125), DVec3::ZERO);
        let sub = Hermite::new(DVec3::ZERO, DVec3::splat(1e-300), DVec3::splat(1e-300), DVec3::ZERO);
        for h in [cusp, huge, tiny, sub] {
            assert!(h.knot_count() <= 2 * MAX_SPLITS as usize + 1);
            assert!(h.length().is_finite() && h.length_error().is_finite());
            // asked for more than can be had, it ends (at most 256 halvings); at the accuracy
            // the paths ask for (1e-13 of the length) it is within 1e-9 of the length
            let (fine, asked) = (h.arclen_to(0.3, 1e-300), h.arclen_to(0.3, 1e-13 * h.length()));
            let r = reference_to(&h, 0.3);
            let tol = 1e-9 * h.length().max(1e-300);
            assert!((fine - r).abs() <= tol && (asked - r).abs() <= tol, "{fine}, {asked} vs {r}");
            if h.exhausted {
                assert_eq!(fine, h.arclen_to(0.3, f64::INFINITY), "a table at its bounds is not halved again");
            }
        }
    }

    /// `arclen_to` honours its accuracy: asked for more than the table holds, it refines, and
    /// the answer is within what was asked of the reference.
    #[test]
    fn arclen_to_honours_its_accuracy() {
        let h =
            Hermite::new(DVec3::ZERO, DVec3::new(4.0, 9.0, 0.0), DVec3::new(1.0, 0.0, 0.0), DVec3::new(5.0, -7.0, 2.0));
        let r = reference_length(&h);
        for acc in [1e-3, 1e-9, 1e-14] {
            let got = h.arclen_to(1.0, acc);
            assert!((got - r).abs() <= acc.max(1e-12 * r), "{acc}: {got} vs {r}");
        }
        // the part of a knot interval, asked for far less than the table's own error
        let coarse = h.arclen_to(0.37, f64::INFINITY);
        let fine = h.arclen_to(0.37, 1e-300);
        assert!((coarse - fine).abs() <= 1e-9 * r);
    }

    fn vec3() -> impl Strategy<Value = DVec3> {
        (-10.0f64..10.0, -10.0f64..10.0, -10.0f64..10.0).prop_map(|(x, y, z)| DVec3::new(x, y, z))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// Stated bound: the table's length is within 1e-9 of the true length (relative).
        #[test]
        fn hermite_length_within_1e9(p0 in vec3(), m0 in vec3(), p1 in vec3(), m1 in vec3()) {
            let h = Hermite::new(p0, m0, p1, m1);
            let r = reference_length(&h);
            prop_assert!((h.length() - r).abs() <= 1e-9 * r.max(1e-12), "{} vs {}", h.length(), r);
        }

        /// The inverse hits the requested length to 1e-9 of the segment length and is monotone.
        #[test]
        fn hermite_inverse_is_accurate_and_monotone(p0 in vec3(), m0 in vec3(), p1 in vec3(), m1 in vec3()) {
            let h = Hermite::new(p0, m0, p1, m1);
            let total = h.length();
            let acc = 1e-12 * total.max(1e-300);
            let mut prev = 0.0;
            for i in 0..=40 {
                let s = total * i as f64 / 40.0;
                let u = h.inv_arclen(s, acc);
                prop_assert!(u + 1e-12 >= prev, "not monotone at {}", i);
                prev = u;
                prop_assert!((h.arclen_to(u, acc) - s).abs() <= 1e-9 * total.max(1e-300));
            }
        }
    }
}
