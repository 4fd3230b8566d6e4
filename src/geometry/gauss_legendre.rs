//! Gauss–Legendre quadrature: ∫_a^b f ≈ (b-a)/2 Σ w_i f((a+b)/2 + (b-a)/2 x_i).
//! The 8-point rule is exact for polynomials of degree 15; the speed |p'(u)| of a cubic is the
//! square root of a quartic, smooth except where the speed vanishes (handled by subdivision).

/// Nodes x_i (positive half; the rule is symmetric) and weights w_i of the 8-point rule.
const X8: [f64; 4] = [0.183_434_642_495_649_8, 0.525_532_409_916_329, 0.796_666_477_413_626_7, 0.960_289_856_497_536_3];
const W8: [f64; 4] = [0.362_683_783_378_362, 0.313_706_645_877_887_3, 0.222_381_034_453_374_5, 0.101_228_536_290_376_3];

/// ∫_a^b f with the 8-point Gauss–Legendre rule.
pub fn integrate8(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    let half = 0.5 * (b - a);
    let mid = 0.5 * (a + b);
    let mut sum = 0.0;
    for i in 0..4 {
        let dx = half * X8[i];
        sum += W8[i] * (f(mid - dx) + f(mid + dx));
    }
    sum * half
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_for_degree_15() {
        let f = |x: f64| x.powi(15) + 3.0 * x.powi(14) - x.powi(7) + 2.0;
        let exact = |x: f64| x.powi(16) / 16.0 + 3.0 * x.powi(15) / 15.0 - x.powi(8) / 8.0 + 2.0 * x;
        let (a, b) = (-0.3, 1.7);
        let got = integrate8(f, a, b);
        let want = exact(b) - exact(a);
        assert!((got - want).abs() < 1e-12 * want.abs(), "{got} vs {want}");
    }

    #[test]
    fn weights_sum_to_two() {
        assert!((2.0 * W8.iter().sum::<f64>() - 2.0).abs() < 1e-14);
    }
}
