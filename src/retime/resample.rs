//! Writing a channel again at the output times of a time warp τ: at output time h the input's
//! value at τ(h) ([`crate::gltf::sampling`] samples it as glTF defines).

use super::warp::Warp;
use crate::gltf::animation::{Interpolation, Keys};
use crate::gltf::sampling::{sample, value, Kind};

/// A channel written again: times and values as stored (f32).
#[derive(Clone, Debug, PartialEq)]
pub struct Resampled {
    pub times: Vec<f32>,
    pub values: Vec<f32>,
    pub width: usize,
    pub interpolation: Interpolation,
}

/// The channel `keys` retimed through `warp`, so that its value at output time h is the
/// input's at τ(h).
///
/// - STEP keys stay STEP keys, each moved to τ⁻¹ of its time (τ is monotone); keys that land on
///   the same output time keep the later value.
/// - LINEAR and CUBICSPLINE channels are sampled at the warp's output times, plus τ⁻¹ of their
///   keys outside the warp's source span (there τ has slope 1), and written LINEAR, or STEP
///   when `held` (animation "on twos": every part holds its drawing).
/// - Rotations are normalized and made sign-continuous (the same rotations, interpolated the
///   same by any reader).
pub fn resample(keys: &Keys, kind: Kind, warp: &Warp, held: bool) -> Resampled {
    let w = keys.width;
    if keys.interpolation == Interpolation::Step {
        return remap_step(keys, warp);
    }
    let h = warp.output_times();
    let tau = warp.source_times();
    let (first, last) = (tau[0], tau[tau.len() - 1]);
    let mut times: Vec<f64> = keys.times.iter().filter(|&&t| t < first).map(|&t| warp.inverse(t)).collect();
    times.extend_from_slice(h);
    times.extend(keys.times.iter().filter(|&&t| t > last).map(|&t| warp.inverse(t)));
    // Round to f32 (the stored precision) and keep strictly increasing times.
    let mut out_times: Vec<f32> = Vec::with_capacity(times.len());
    for t in times {
        let t32 = t as f32;
        if out_times.last().is_none_or(|&p| t32 > p) {
            out_times.push(t32);
        }
    }
    let mut values = Vec::with_capacity(out_times.len() * w);
    let mut v = vec![0.0; w];
    let mut prev: Option<Vec<f64>> = None;
    for &t in &out_times {
        sample(keys, kind, warp.at(t as f64), &mut v);
        if kind == Kind::Rotation {
            if let Some(p) = &prev {
                if p.iter().zip(&v).map(|(a, b)| a * b).sum::<f64>() < 0.0 {
                    v.iter_mut().for_each(|x| *x = -*x);
                }
            }
            prev = Some(v.clone());
        }
        values.extend(v.iter().map(|&x| x as f32));
    }
    let interpolation = if held { Interpolation::Step } else { Interpolation::Linear };
    Resampled { times: out_times, values, width: w, interpolation }
}

/// STEP keys moved to τ⁻¹ of their times.
fn remap_step(keys: &Keys, warp: &Warp) -> Resampled {
    let w = keys.width;
    let mut times: Vec<f32> = Vec::with_capacity(keys.times.len());
    let mut values: Vec<f32> = Vec::with_capacity(keys.values.len());
    for (k, &t) in keys.times.iter().enumerate() {
        let h = warp.inverse_f32(t);
        let v = value(keys, k).iter().map(|&x| x as f32);
        if times.last().is_some_and(|&p| h <= p) {
            // Lands on (or, by rounding, before) the previous key: the later value wins.
            values.truncate(values.len() - w);
            values.extend(v);
        } else {
            times.push(h);
            values.extend(v);
        }
    }
    Resampled { times, values, width: w, interpolation: Interpolation::Step }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gltf::sampling::sample_vec;
    use glam::{DQuat, DVec3};
    use proptest::prelude::*;

    fn keys(times: &[f64], values: &[f64], width: usize, interpolation: Interpolation) -> Keys {
        Keys { times: times.to_vec(), values: values.to_vec(), width, interpolation }
    }

    fn quat(v: &[f64]) -> DQuat {
        DQuat::from_xyzw(v[0], v[1], v[2], v[3])
    }

    /// The angle between two rotations (q and -q are the same rotation).
    fn angle(a: DQuat, b: DQuat) -> f64 {
        2.0 * a.dot(b).abs().min(1.0).acos()
    }

    #[test]
    fn linear_step_and_clamping() {
        let k = keys(&[1.0, 2.0, 4.0], &[0.0, 10.0, 2.0, 20.0, 6.0, 40.0], 2, Interpolation::Linear);
        assert_eq!(sample_vec(&k, Kind::Vector, 0.0), vec![0.0, 10.0]);
        assert_eq!(sample_vec(&k, Kind::Vector, 1.5), vec![1.0, 15.0]);
        assert_eq!(sample_vec(&k, Kind::Vector, 3.0), vec![4.0, 30.0]);
        assert_eq!(sample_vec(&k, Kind::Vector, 9.0), vec![6.0, 40.0]);
        let s = Keys { interpolation: Interpolation::Step, ..k };
        assert_eq!(sample_vec(&s, Kind::Vector, 1.99), vec![0.0, 10.0]);
        assert_eq!(sample_vec(&s, Kind::Vector, 2.0), vec![2.0, 20.0]);
    }

    #[test]
    fn cubic_weights_use_three_n_numbers_per_key() {
        // Two weights; key 0: in (9, 9), value (0, 1), out (1, 0); key 1: in (0, 1), value (1, 1), out (9, 9).
        let k = keys(
            &[0.0, 2.0],
            &[9.0, 9.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 9.0, 9.0],
            2,
            Interpolation::CubicSpline,
        );
        assert_eq!(sample_vec(&k, Kind::Vector, 0.0), vec![0.0, 1.0]);
        assert_eq!(sample_vec(&k, Kind::Vector, 2.0), vec![1.0, 1.0]);
        // u = 1/2, dt = 2: h00 = h01 = 1/2, h10 = 1/8, h11 = -1/8.
        let mid = sample_vec(&k, Kind::Vector, 1.0);
        assert!((mid[0] - (0.5 + 0.25)).abs() < 1e-15, "{mid:?}");
        assert!((mid[1] - (0.5 + 0.5 - 0.25)).abs() < 1e-15, "{mid:?}");
    }

    #[test]
    fn slerp_takes_the_shorter_arc() {
        let a = DQuat::from_rotation_z(0.1);
        let b = -DQuat::from_rotation_z(0.5); // the same rotation as +, stored negated
        let k = keys(&[0.0, 1.0], &[a.x, a.y, a.z, a.w, b.x, b.y, b.z, b.w], 4, Interpolation::Linear);
        let q = quat(&sample_vec(&k, Kind::Rotation, 0.5));
        assert!(angle(q, DQuat::from_rotation_z(0.3)) < 1e-12);
    }

    #[test]
    fn cubic_rotation_is_normalized() {
        // The validator's non-unit cubic quaternion case: values far from unit length.
        let z = [0.0; 4];
        let k = keys(
            &[0.0, 1.0],
            &[z, [0.0, 0.0, 0.0, 2.0], z, z, [0.0, 0.0, 3.0, 3.0], z].concat(),
            4,
            Interpolation::CubicSpline,
        );
        for t in [0.0, 0.3, 0.5, 1.0] {
            let q = sample_vec(&k, Kind::Rotation, t);
            let len: f64 = q.iter().map(|x| x * x).sum::<f64>().sqrt();
            assert!((len - 1.0).abs() < 1e-15, "t {t}: |q| = {len}");
        }
    }

    #[test]
    fn step_keys_move_through_tau() {
        // τ(h) = 2h on [0, 1]: a key at source 1.0 starts at output 0.5.
        let warp = Warp::new(vec![0.0, 0.25, 0.5, 0.75, 1.0], vec![0.0, 0.5, 1.0, 1.5, 2.0]);
        let k = keys(&[0.0, 1.0, 1.2, 3.0], &[1.0, 2.0, 3.0, 4.0], 1, Interpolation::Step);
        let r = resample(&k, Kind::Vector, &warp, false);
        assert_eq!(r.interpolation, Interpolation::Step);
        assert_eq!(r.times, vec![0.0, 0.5, 0.6, 2.0]);
        assert_eq!(r.values, vec![1.0, 2.0, 3.0, 4.0]);
    }

    #[test]
    fn linear_channels_get_the_warp_times_plus_keys_outside() {
        let warp = Warp::new(vec![0.0, 0.5, 1.0], vec![0.0, 0.8, 1.0]);
        let k = keys(&[0.0, 2.0], &[0.0, 2.0], 1, Interpolation::Linear);
        let r = resample(&k, Kind::Vector, &warp, false);
        assert_eq!(r.times, vec![0.0, 0.5, 1.0, 2.0]);
        assert_eq!(r.values, vec![0.0, 0.8, 1.0, 2.0]);
        assert_eq!(r.interpolation, Interpolation::Linear);
    }

    /// An independent slerp: glam's.
    fn reference_slerp(a: DQuat, b: DQuat, u: f64) -> DQuat {
        let b = if a.dot(b) < 0.0 { -b } else { b };
        a.slerp(b, u)
    }

    fn random_quat(axis: (f64, f64, f64), angle: f64) -> DQuat {
        let v = DVec3::new(axis.0, axis.1, axis.2);
        let v = if v.length() < 1e-3 { DVec3::X } else { v.normalize() };
        DQuat::from_axis_angle(v, angle)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        #[test]
        fn slerp_matches_a_reference(a in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0), ra in -6.3f64..6.3,
                                     b in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0), rb in -6.3f64..6.3,
                                     u in 0.0f64..1.0) {
            let (qa, qb) = (random_quat(a, ra), random_quat(b, rb));
            let k = keys(&[0.0, 1.0], &[qa.x, qa.y, qa.z, qa.w, qb.x, qb.y, qb.z, qb.w], 4, Interpolation::Linear);
            let got = quat(&sample_vec(&k, Kind::Rotation, u));
            let want = reference_slerp(qa, qb, u);
            prop_assert!(angle(got, want) < 1e-6, "angle {}", angle(got, want));
            // Along the shorter arc: never further from either key than the keys are apart.
            let span = angle(qa, qb);
            prop_assert!(angle(got, qa) <= span + 1e-9 && angle(got, qb) <= span + 1e-9);
        }

        #[test]
        fn cubic_results_are_unit_and_hit_the_keys(vals in prop::collection::vec(-2.0f64..2.0, 24), u in 0.0f64..1.0) {
            let k = keys(&[0.0, 0.7], &vals, 4, Interpolation::CubicSpline);
            let q = sample_vec(&k, Kind::Rotation, u * 0.7);
            let v = sample_vec(&k, Kind::Vector, u * 0.7);
            let len: f64 = q.iter().map(|x| x * x).sum::<f64>().sqrt();
            let raw_len: f64 = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if raw_len > 1e-9 {
                prop_assert!((len - 1.0).abs() < 1e-12);
                for c in 0..4 { prop_assert!((q[c] - v[c] / raw_len).abs() < 1e-9); }
            }
            prop_assert_eq!(&sample_vec(&k, Kind::Vector, 0.0)[..], &vals[4..8]);
            prop_assert_eq!(&sample_vec(&k, Kind::Vector, 0.7)[..], &vals[16..20]);
        }

        /// Through any monotone warp, each output sample carries the input at τ.
        #[test]
        fn resampled_channel_equals_input_at_tau(steps in prop::collection::vec(0.01f64..0.2, 2..40),
                                                 vals in prop::collection::vec(-3.0f64..3.0, 8),
                                                 step_interp in any::<bool>()) {
            let mut tau = vec![0.1];
            for s in &steps { tau.push(tau.last().unwrap() + s); }
            let h: Vec<f64> = (0..tau.len()).map(|k| (k as f32 / 24.0) as f64).collect();
            let warp = Warp::new(h.clone(), tau.clone());
            let interp = if step_interp { Interpolation::Step } else { Interpolation::Linear };
            let k = keys(&[0.0, 0.5, 1.0, 2.5], &vals, 2, interp);
            let r = resample(&k, Kind::Vector, &warp, false);
            let out = Keys { times: r.times.iter().map(|&t| t as f64).collect(),
                             values: r.values.iter().map(|&v| v as f64).collect(), width: 2, interpolation: r.interpolation };
            prop_assert!(r.times.windows(2).all(|p| p[1] > p[0]));
            for (j, &hj) in h.iter().enumerate() {
                let got = sample_vec(&out, Kind::Vector, hj);
                let want = sample_vec(&k, Kind::Vector, tau[j]);
                for c in 0..2 { prop_assert!((got[c] - want[c]).abs() < 1e-6, "h {} τ {}: {:?} vs {:?}", hj, tau[j], got, want); }
            }
        }
    }
}
