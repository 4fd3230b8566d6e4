//! Steps: the distances |p_{k+1} − p_k| between consecutive points of a polyline, in order.
//!
//! Polyline arc-length tables and the Δ measured from baked samples need one square root per
//! step; the square roots are taken two at a time (one packed `sqrtpd` on x86-64, exactly
//! rounded like the scalar one), which halves their cost. Each distance is the same f64 that
//! `DVec3::distance` gives.

use glam::DVec3;

/// Calls `f` with the distance from point k to point k + 1 for k = 0 .. n − 2, in order, the
/// points being `at(0) .. at(n − 1)`.
#[inline]
pub fn for_each_step(n: usize, at: impl Fn(usize) -> DVec3, mut f: impl FnMut(f64)) {
    let mut k = 0;
    while k + 2 < n {
        let (p0, p1, p2) = (at(k), at(k + 1), at(k + 2));
        let (s0, s1) = sqrt2((p0 - p1).length_squared(), (p1 - p2).length_squared());
        f(s0);
        f(s1);
        k += 2;
    }
    if k + 1 < n {
        f(at(k).distance(at(k + 1)));
    }
}

/// (√a, √b), correctly rounded.
#[inline(always)]
fn sqrt2(a: f64, b: f64) -> (f64, f64) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_cvtsd_f64, _mm_set_pd, _mm_sqrt_pd, _mm_unpackhi_pd};
        // SAFETY: SSE2 is part of every x86-64 CPU (the target enables it)
        unsafe {
            let r = _mm_sqrt_pd(_mm_set_pd(b, a));
            (_mm_cvtsd_f64(r), _mm_cvtsd_f64(_mm_unpackhi_pd(r, r)))
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    (a.sqrt(), b.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The same distances, bit for bit, as `DVec3::distance` one step at a time.
        #[test]
        fn steps_are_the_distances(pts in prop::collection::vec((-1e3f64..1e3, -1e3f64..1e3, -1e3f64..1e3), 0..20)) {
            let p: Vec<DVec3> = pts.iter().map(|&(x, y, z)| DVec3::new(x, y, z)).collect();
            let mut got = Vec::new();
            for_each_step(p.len(), |k| p[k], |s| got.push(s));
            let want: Vec<f64> = p.windows(2).map(|w| w[0].distance(w[1])).collect();
            prop_assert_eq!(got.len(), want.len());
            for (a, b) in got.iter().zip(&want) {
                prop_assert_eq!(a.to_bits(), b.to_bits());
            }
        }
    }
}
