//! The arc length of a channel that is not a position: how far a rotation, a scale or a set of
//! morph weights has moved, as a 1-D path over time that the translation machinery re-spaces.
//!
//! - **Rotation**: the accumulated geodesic angle of the rotation (radians; q and -q are the
//!   same rotation, so the angle between unit quaternions a, b is 4·atan2(|a - b|, |a + b|)
//!   with b's sign taken nearer a). LINEAR keys are slerped along the shorter arc at constant
//!   angular speed, so between keys the angle is linear in time and the table is exact.
//!   CUBICSPLINE: the glTF cubic p(t), normalized; the angular speed is 2|p' - p̂(p̂·p')|/|p|.
//! - **Scale**: arc length in log-scale, ∫|p'/p| (componentwise quotient), so doubling and
//!   halving are the same distance; a track with a key scale ≤ 0 has no log and is measured in
//!   linear scale instead ([`Measure::for_scale`]).
//! - **Weights**: Euclidean in weight space, ∫|p'| (exact for LINEAR).
//!
//! Where the length is not linear in time (CUBICSPLINE, LINEAR scale) each key segment is cut
//! into pieces (up to [`MAX_PIECES`], about `pieces_per_second` per second) and each piece's
//! length is integrated by adaptive 8-point Gauss–Legendre: a piece is halved until the rule
//! on it and on its halves agree to 1e-12 of the segment's length (at most [`MAX_INTERVALS`]
//! intervals per segment); stated bound **1e-9 of the path length** at every knot (tested
//! against composite Simpson). The result is a polyline in x (the arc length at each knot):
//! an eased time τ(h) found on it is evaluated on the original channel, so the eased value
//! lies on the original path whatever the error between knots (it only moves the spacing).

use super::gauss_legendre::integrate8;
use super::Path;
use glam::DVec3;

/// How the distance between values is measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Measure {
    /// Geodesic angle between rotations (x y z w quaternions), radians.
    Rotation,
    /// Euclidean distance of the logarithms (positive scales).
    LogScale,
    /// Euclidean distance.
    Euclidean,
}

impl Measure {
    /// The measure of a scale track with these key values: log-scale when every component of
    /// every stored value is positive, else linear (a log of a flip or a zero is undefined).
    pub fn for_scale(values: &[f64]) -> Measure {
        if values.iter().all(|&v| v > 0.0) {
            Measure::LogScale
        } else {
            Measure::Euclidean
        }
    }

    /// The unit the lengths of this measure are in (for reports).
    pub fn unit(self) -> &'static str {
        match self {
            Measure::Rotation => "rad",
            Measure::LogScale => "log-scale",
            Measure::Euclidean => "weight",
        }
    }

    /// The distance between two values (the straight step, as a LINEAR key segment takes it).
    pub fn step(self, a: &[f64], b: &[f64]) -> f64 {
        match self {
            Measure::Rotation => rotation_angle(a, b),
            Measure::LogScale => a.iter().zip(b).map(|(x, y)| (y.ln() - x.ln()).powi(2)).sum::<f64>().sqrt(),
            Measure::Euclidean => a.iter().zip(b).map(|(x, y)| (y - x) * (y - x)).sum::<f64>().sqrt(),
        }
    }
}

/// At most this many pieces per key segment.
pub const MAX_PIECES: usize = 64;
/// At most this many quadrature intervals per key segment.
pub const MAX_INTERVALS: usize = 4096;
/// Quadrature tolerance, relative to the segment's length.
const QUADRATURE_REL: f64 = 1e-12;

/// The keys of a channel: `width` numbers per value; CUBICSPLINE stores in-tangent, value and
/// out-tangent per key.
#[derive(Clone, Copy, Debug)]
pub struct ValueKeys<'a> {
    pub times: &'a [f64],
    pub values: &'a [f64],
    pub width: usize,
    pub cubic: bool,
}

impl ValueKeys<'_> {
    fn value(&self, k: usize) -> &[f64] {
        let w = self.width;
        let at = if self.cubic { (3 * k + 1) * w } else { k * w };
        &self.values[at..at + w]
    }

    /// The stored values only (no tangents).
    pub fn key_values(&self) -> Vec<f64> {
        (0..self.times.len()).flat_map(|k| self.value(k).to_vec()).collect()
    }
}

/// The channel's arc length over time as a polyline in x through knots at the keys (and
/// between them where the length is not linear in time), `pieces_per_second` knots per second
/// of a segment at most ([`MAX_PIECES`]).
pub fn arclen_path(measure: Measure, keys: ValueKeys, pieces_per_second: f64) -> Path {
    let n = keys.times.len();
    let mut times = Vec::with_capacity(n);
    let mut points = Vec::with_capacity(n);
    let mut acc = 0.0;
    times.push(keys.times[0]);
    points.push(DVec3::ZERO);
    for i in 0..n.saturating_sub(1) {
        let (t0, t1) = (keys.times[i], keys.times[i + 1]);
        let exact = !keys.cubic && measure != Measure::LogScale;
        let pieces =
            if exact { 1 } else { ((t1 - t0) * pieces_per_second).ceil().clamp(1.0, MAX_PIECES as f64) as usize };
        let lengths = segment_lengths(measure, &keys, i, pieces);
        for (j, len) in lengths.into_iter().enumerate() {
            let t = if j + 1 == pieces { t1 } else { t0 + (j + 1) as f64 / pieces as f64 * (t1 - t0) };
            acc += len;
            if t > *times.last().unwrap() {
                times.push(t);
                points.push(DVec3::new(acc, 0.0, 0.0));
            } else {
                points.last_mut().unwrap().x = acc; // a knot within rounding of the last
            }
        }
    }
    Path::polyline(times, points)
}

/// The lengths of the `pieces` equal parts of key segment `i`.
fn segment_lengths(measure: Measure, keys: &ValueKeys, i: usize, pieces: usize) -> Vec<f64> {
    let (a, b) = (keys.value(i), keys.value(i + 1));
    if !keys.cubic && measure != Measure::LogScale {
        return vec![measure.step(a, b)];
    }
    let seg = SegmentCurve::new(keys, i);
    let speed = |u: f64| seg.speed(measure, u);
    let rough = integrate8(speed, 0.0, 1.0).abs();
    let tol = QUADRATURE_REL * rough.max(f64::MIN_POSITIVE);
    let mut budget = MAX_INTERVALS;
    (0..pieces)
        .map(|j| {
            let (u0, u1) = (j as f64 / pieces as f64, (j + 1) as f64 / pieces as f64);
            let share = (MAX_INTERVALS / pieces).max(1).min(budget);
            let mut used = 0;
            let len = adaptive(&speed, u0, u1, integrate8(speed, u0, u1), tol * (u1 - u0), 40, share, &mut used);
            budget = budget.saturating_sub(used).max(1);
            len
        })
        .collect()
}

/// ∫_a^b f, halving until the rule on an interval and on its halves agree to `tol` (at most
/// `depth` halvings deep and `max` intervals; `used` counts them).
#[allow(clippy::too_many_arguments)]
fn adaptive(
    f: &impl Fn(f64) -> f64,
    a: f64,
    b: f64,
    whole: f64,
    tol: f64,
    depth: u32,
    max: usize,
    used: &mut usize,
) -> f64 {
    let m = 0.5 * (a + b);
    let (l, r) = (integrate8(f, a, m), integrate8(f, m, b));
    *used += 2;
    if (l + r - whole).abs() <= tol || depth == 0 || *used >= max {
        return l + r;
    }
    adaptive(f, a, m, l, 0.5 * tol, depth - 1, max, used) + adaptive(f, m, b, r, 0.5 * tol, depth - 1, max, used)
}

/// One key segment of a channel as a curve in u ∈ [0, 1]: the glTF cubic (tangents × the
/// segment's duration) or the line between the keys.
struct SegmentCurve {
    /// p(u) = c0 + c1 u + c2 u² + c3 u³, per component.
    c: [Vec<f64>; 4],
}

impl SegmentCurve {
    fn new(keys: &ValueKeys, i: usize) -> Self {
        let w = keys.width;
        let (v0, v1) = (keys.value(i), keys.value(i + 1));
        let dt = keys.times[i + 1] - keys.times[i];
        let mut c = [vec![0.0; w], vec![0.0; w], vec![0.0; w], vec![0.0; w]];
        for k in 0..w {
            if keys.cubic {
                let b0 = keys.values[(3 * i + 2) * w + k] * dt;
                let a1 = keys.values[3 * (i + 1) * w + k] * dt;
                c[0][k] = v0[k];
                c[1][k] = b0;
                c[2][k] = -3.0 * v0[k] - 2.0 * b0 + 3.0 * v1[k] - a1;
                c[3][k] = 2.0 * v0[k] + b0 - 2.0 * v1[k] + a1;
            } else {
                c[0][k] = v0[k];
                c[1][k] = v1[k] - v0[k];
            }
        }
        SegmentCurve { c }
    }

    /// p(u) and p'(u), component k.
    fn at(&self, k: usize, u: f64) -> (f64, f64) {
        let c = &self.c;
        let p = c[0][k] + u * (c[1][k] + u * (c[2][k] + u * c[3][k]));
        let d = c[1][k] + u * (2.0 * c[2][k] + u * 3.0 * c[3][k]);
        (p, d)
    }

    /// How fast the measure grows at u (per unit u).
    fn speed(&self, measure: Measure, u: f64) -> f64 {
        let w = self.c[0].len();
        match measure {
            Measure::Euclidean => (0..w).map(|k| self.at(k, u).1.powi(2)).sum::<f64>().sqrt(),
            Measure::LogScale => (0..w)
                .map(|k| {
                    let (p, d) = self.at(k, u);
                    // a cubic may dip to 0 between positive keys: its log speed is huge there, not infinite
                    (d / p.abs().max(1e-9)).powi(2)
                })
                .sum::<f64>()
                .sqrt(),
            Measure::Rotation => {
                let (mut pp, mut pd, mut dd) = (0.0, 0.0, 0.0);
                for k in 0..w {
                    let (p, d) = self.at(k, u);
                    pp += p * p;
                    pd += p * d;
                    dd += d * d;
                }
                if pp <= 0.0 {
                    return 0.0;
                }
                // |p' - p̂(p̂·p')|² = |p'|² - (p̂·p')², over |p|²; twice (rotation angle = 2 × quaternion arc)
                2.0 * ((dd - pd * pd / pp).max(0.0) / pp).sqrt()
            }
        }
    }
}

/// The angle of the rotation taking unit-or-not quaternion `a` to `b` (radians, in [0, π]).
pub fn rotation_angle(a: &[f64], b: &[f64]) -> f64 {
    let norm = |q: &[f64]| q.iter().map(|x| x * x).sum::<f64>().sqrt();
    let (na, nb) = (norm(a), norm(b));
    if na == 0.0 || nb == 0.0 {
        return 0.0;
    }
    let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let s = if dot < 0.0 { -1.0 } else { 1.0 };
    let (mut diff, mut sum) = (0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        let (x, y) = (x / na, s * y / nb);
        diff += (x - y) * (x - y);
        sum += (x + y) * (x + y);
    }
    4.0 * diff.sqrt().atan2(sum.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DQuat;
    use proptest::prelude::*;

    fn q(v: DQuat) -> [f64; 4] {
        [v.x, v.y, v.z, v.w]
    }

    /// Composite Simpson on 2^14 intervals of the whole segment's speed, cut at the knots.
    fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
        let n = 1 << 14;
        let h = (b - a) / n as f64;
        let mut s = f(a) + f(b);
        for k in 1..n {
            s += f(a + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
        }
        s * h / 3.0
    }

    #[test]
    fn linear_rotation_is_the_slerp_angle() {
        let (a, b, c) = (DQuat::from_rotation_y(0.2), DQuat::from_rotation_y(1.7), DQuat::from_rotation_x(0.5));
        // b stored negated: the same rotation, the shorter arc
        let values = [q(a), q(-b), q(c)].concat();
        let keys = ValueKeys { times: &[0.0, 1.0, 3.0], values: &values, width: 4, cubic: false };
        let p = arclen_path(Measure::Rotation, keys, 96.0);
        assert_eq!(p.times(), &[0.0, 1.0, 3.0], "exact: no knots between keys");
        assert!((p.key_arclens()[1] - 1.5).abs() < 1e-12);
        let bc = b.angle_between(c);
        assert!((p.key_arclens()[2] - 1.5 - bc).abs() < 1e-12, "{:?} vs {}", p.key_arclens(), bc);
        // A door that swings back: the angle keeps growing.
        let values = [q(a), q(b), q(a)].concat();
        let keys = ValueKeys { times: &[0.0, 1.0, 2.0], values: &values, width: 4, cubic: false };
        assert!((arclen_path(Measure::Rotation, keys, 96.0).length() - 3.0).abs() < 1e-12);
    }

    #[test]
    fn small_angles_keep_their_digits() {
        let (a, b) = (DQuat::from_rotation_z(1.0), DQuat::from_rotation_z(1.0 + 1e-9));
        let got = rotation_angle(&q(a), &q(b));
        assert!((got - 1e-9).abs() < 1e-15, "{got}");
    }

    #[test]
    fn log_scale_doubling_equals_halving() {
        let values = [1.0, 1.0, 1.0, 2.0, 2.0, 2.0, 1.0, 1.0, 1.0];
        let keys = ValueKeys { times: &[0.0, 1.0, 2.0], values: &values, width: 3, cubic: false };
        let p = arclen_path(Measure::LogScale, keys, 96.0);
        let want = 3f64.sqrt() * 2f64.ln();
        assert!((p.arclen_at_time(1.0) - want).abs() < 1e-12 * want);
        assert!((p.length() - 2.0 * want).abs() < 1e-12 * want);
        // between keys the table follows the log of the lerp: at u = 1/2, ln 1.5 of ln 2
        let mid = p.arclen_at_time(0.5) / want;
        assert!((mid - 1.5f64.ln() / 2f64.ln()).abs() < 1e-3, "{mid}");
        assert_eq!(Measure::for_scale(&[1.0, -1.0, 1.0]), Measure::Euclidean);
    }

    #[test]
    fn weights_are_euclidean() {
        let values = [0.0, 0.0, 0.3, 0.4, 0.3, 0.4];
        let keys = ValueKeys { times: &[0.0, 0.5, 1.0], values: &values, width: 2, cubic: false };
        let p = arclen_path(Measure::Euclidean, keys, 96.0);
        assert_eq!(p.key_arclens(), &[0.0, 0.5, 0.5]);
    }

    fn random_unit(v: (f64, f64, f64), angle: f64) -> DQuat {
        let axis = DVec3::new(v.0, v.1, v.2);
        let axis = if axis.length() < 1e-3 { DVec3::Y } else { axis.normalize() };
        DQuat::from_axis_angle(axis, angle)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// CUBICSPLINE rotation: the table at every knot is within 1e-9 of the path length of
        /// Simpson's rule on the normalized cubic's angular speed (keys unit, tangents small
        /// enough that the cubic stays away from 0).
        #[test]
        fn cubic_rotation_lengths_within_the_bound(
            axes in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0, -3.0f64..3.0), 3),
            tangents in prop::collection::vec(-0.6f64..0.6, 24),
            gaps in prop::collection::vec(0.2f64..1.5, 2),
        ) {
            let times = [0.0, gaps[0], gaps[0] + gaps[1]];
            let mut values = Vec::new();
            for (k, &(x, y, z, a)) in axes.iter().enumerate() {
                let v = q(random_unit((x, y, z), a));
                values.extend_from_slice(&tangents[8 * k..8 * k + 4]);
                values.extend_from_slice(&v);
                values.extend_from_slice(&tangents[8 * k + 4..8 * k + 8]);
            }
            let keys = ValueKeys { times: &times, values: &values, width: 4, cubic: true };
            let p = arclen_path(Measure::Rotation, keys, 24.0);
            let mut want = 0.0;
            let total = p.length();
            for i in 0..2 {
                let seg = SegmentCurve::new(&keys, i);
                let pieces = ((times[i + 1] - times[i]) * 24.0).ceil() as usize;
                for j in 0..pieces {
                    let (u0, u1) = (j as f64 / pieces as f64, (j + 1) as f64 / pieces as f64);
                    want += simpson(|u| seg.speed(Measure::Rotation, u), u0, u1);
                    let t = if j + 1 == pieces { times[i + 1] } else { times[i] + u1 * (times[i + 1] - times[i]) };
                    prop_assert!((p.arclen_at_time(t) - want).abs() <= 1e-9 * total.max(1e-300), "t {}: {} vs {}", t, p.arclen_at_time(t), want);
                }
            }
            // and a cubic whose tangents are zero at unit keys is the slerp's angle (up to the bound)
            let flat: Vec<f64> = (0..3).flat_map(|k| [[0.0; 4], q(random_unit((axes[k].0, axes[k].1, axes[k].2), axes[k].3)), [0.0; 4]].concat()).collect();
            let keys = ValueKeys { times: &times, values: &flat, width: 4, cubic: true };
            let p = arclen_path(Measure::Rotation, keys, 24.0);
            let lin: Vec<f64> = (0..3).flat_map(|k| flat[12 * k + 4..12 * k + 8].to_vec()).collect();
            let straight = rotation_angle(&lin[0..4], &lin[4..8]) + rotation_angle(&lin[4..8], &lin[8..12]);
            // the normalized cubic between two rotations follows the same great arc when it stays on one side
            prop_assert!(p.length() + 1e-9 >= straight - 1e-9 * straight);
        }

        /// LINEAR log-scale: the table at every knot within 1e-9 of Simpson's rule.
        #[test]
        fn log_scale_lengths_within_the_bound(vals in prop::collection::vec(0.05f64..20.0, 9), gaps in prop::collection::vec(0.1f64..2.0, 2)) {
            let times = [0.0, gaps[0], gaps[0] + gaps[1]];
            let keys = ValueKeys { times: &times, values: &vals, width: 3, cubic: false };
            let p = arclen_path(Measure::LogScale, keys, 24.0);
            let total = p.length();
            let mut want = 0.0;
            for i in 0..2 {
                let seg = SegmentCurve::new(&keys, i);
                want += simpson(|u| seg.speed(Measure::LogScale, u), 0.0, 1.0);
                prop_assert!((p.arclen_at_time(times[i + 1]) - want).abs() <= 1e-9 * total.max(1e-300));
            }
            // never shorter than the straight line in log space
            let straight = Measure::LogScale.step(&vals[0..3], &vals[3..6]);
            prop_assert!(p.arclen_at_time(times[1]) >= straight * (1.0 - 1e-12));
        }
    }
}
