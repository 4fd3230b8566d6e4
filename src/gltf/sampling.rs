//! Sampling any animation channel at arbitrary times, as glTF 2.0 defines it (Appendix C):
//!
//! - STEP: the value of the last key at or before t.
//! - LINEAR: component-wise lerp; rotations (unit quaternions, x y z w) by slerp along the
//!   shorter arc (`a = acos|q_k·q_{k+1}|`, the second key negated when the dot is negative).
//! - CUBICSPLINE: the Hermite curve of each component with the tangents scaled by the key
//!   interval; for rotations the result is normalized.
//! - Before the first key the first value, after the last key the last value.
//!
//! Any width works: 3 for translation and scale, 4 for rotation, N for N morph weights (whose
//! CUBICSPLINE keys hold 3N numbers: N in-tangents, N values, N out-tangents), the pointed-at
//! type's size for KHR_animation_pointer.

use super::animation::{Interpolation, Keys};

/// How a channel's values combine between keys.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Components interpolate independently (translation, scale, weights, most pointers).
    Vector,
    /// A unit quaternion x y z w (node rotation, also through KHR_animation_pointer).
    Rotation,
}

impl Kind {
    /// The kind of a channel animating `path` (`translation`, `rotation`, `scale`, `weights`,
    /// or a KHR_animation_pointer JSON pointer).
    pub fn of_path(path: &str) -> Kind {
        if path == "rotation" || (path.starts_with("/nodes/") && path.ends_with("/rotation")) {
            Kind::Rotation
        } else {
            Kind::Vector
        }
    }
}

/// The stored value of key `k`.
pub(crate) fn value(keys: &Keys, k: usize) -> &[f64] {
    let w = keys.width;
    let at = if keys.interpolation == Interpolation::CubicSpline { (3 * k + 1) * w } else { k * w };
    &keys.values[at..at + w]
}

/// The channel's value at time `t`, written to `out` (`keys.width` numbers).
pub fn sample(keys: &Keys, kind: Kind, t: f64, out: &mut [f64]) {
    let (w, times) = (keys.width, &keys.times);
    let n = times.len();
    assert_eq!(out.len(), w, "output width");
    if n == 1 || t <= times[0] || t.is_nan() {
        out.copy_from_slice(value(keys, 0));
    } else if t >= times[n - 1] {
        out.copy_from_slice(value(keys, n - 1));
    } else {
        let i = times.partition_point(|&x| x <= t) - 1;
        let (t0, t1) = (times[i], times[i + 1]);
        let u = (t - t0) / (t1 - t0);
        match keys.interpolation {
            Interpolation::Step => out.copy_from_slice(value(keys, i)),
            Interpolation::Linear if t == t0 => out.copy_from_slice(value(keys, i)),
            Interpolation::Linear => match kind {
                Kind::Vector => {
                    let (a, b) = (value(keys, i), value(keys, i + 1));
                    for c in 0..w {
                        out[c] = (1.0 - u) * a[c] + u * b[c];
                    }
                }
                Kind::Rotation => slerp(value(keys, i), value(keys, i + 1), u, out),
            },
            Interpolation::CubicSpline => {
                let dt = t1 - t0;
                let base = |k: usize, slot: usize| &keys.values[(3 * k + slot) * w..(3 * k + slot + 1) * w];
                let (v0, b0, a1, v1) = (base(i, 1), base(i, 2), base(i + 1, 0), base(i + 1, 1));
                let (u2, u3) = (u * u, u * u * u);
                let h00 = 2.0 * u3 - 3.0 * u2 + 1.0;
                let h10 = u3 - 2.0 * u2 + u;
                let h01 = -2.0 * u3 + 3.0 * u2;
                let h11 = u3 - u2;
                for c in 0..w {
                    out[c] = h00 * v0[c] + h10 * dt * b0[c] + h01 * v1[c] + h11 * dt * a1[c];
                }
            }
        }
    }
    if kind == Kind::Rotation {
        normalize(out);
    }
}

/// The channel's value at time `t`.
pub fn sample_vec(keys: &Keys, kind: Kind, t: f64) -> Vec<f64> {
    let mut out = vec![0.0; keys.width];
    sample(keys, kind, t, &mut out);
    out
}

fn normalize(q: &mut [f64]) {
    let len = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    if len > 0.0 && len.is_finite() {
        q.iter_mut().for_each(|x| *x /= len);
    }
}

/// Spherical linear interpolation along the shorter arc (glTF 2.0 spec, Appendix C), normalized.
pub fn slerp(a: &[f64], b: &[f64], u: f64, out: &mut [f64]) {
    let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let s = if dot < 0.0 { -1.0 } else { 1.0 };
    let d = dot.abs();
    let (ka, kb) = if d > 1.0 - 1e-9 {
        // (Nearly) the same rotation: lerp, normalized below; the error is O(angle³).
        (1.0 - u, u)
    } else {
        let angle = d.min(1.0).acos();
        let sin = angle.sin();
        (((1.0 - u) * angle).sin() / sin, (u * angle).sin() / sin)
    };
    for c in 0..a.len() {
        out[c] = ka * a[c] + s * kb * b[c];
    }
    normalize(out);
}
