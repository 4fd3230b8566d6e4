//! Small dense least squares: the normal equations of a polynomial basis, solved by Gaussian
//! elimination with partial pivoting.
//!
//! Every system here has at most 5 unknowns (a cubic in t̂, a quartic in Δ) on abscissae in
//! [-1, 1], where the Gram matrix of the monomials is well conditioned enough for f64 (its
//! condition number stays below ~1e5 for degree 4 on [-0.7, 0.7], so the solution keeps about
//! 10 digits). A pivot below 1e-12 of the largest diagonal entry means the data cannot
//! determine the polynomial (fewer distinct abscissae than unknowns): `None`.

/// The largest number of unknowns (degree 4 + 1).
pub const MAX_TERMS: usize = 5;

/// Solves `gram · a = rhs` for the first `n` unknowns (`gram` row-major, `MAX_TERMS` wide).
pub fn solve(gram: &[[f64; MAX_TERMS]; MAX_TERMS], rhs: &[f64; MAX_TERMS], n: usize) -> Option<[f64; MAX_TERMS]> {
    let mut m = *gram;
    let mut b = *rhs;
    let scale = (0..n).map(|i| m[i][i].abs()).fold(0.0, f64::max);
    if scale <= 0.0 || !scale.is_finite() {
        return None;
    }
    for col in 0..n {
        let pivot = (col..n).max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))?;
        if m[pivot][col].abs() <= 1e-12 * scale {
            return None;
        }
        m.swap(col, pivot);
        b.swap(col, pivot);
        let pivot_row = m[col];
        for row in col + 1..n {
            let f = m[row][col] / pivot_row[col];
            for (a, p) in m[row][col..n].iter_mut().zip(&pivot_row[col..n]) {
                *a -= f * p;
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; MAX_TERMS];
    for row in (0..n).rev() {
        let s: f64 = (row + 1..n).map(|k| m[row][k] * x[k]).sum();
        x[row] = (b[row] - s) / m[row][row];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Power sums Σ w x^k (k = 0..2·MAX_TERMS-2) and moments Σ w y x^k (k = 0..MAX_TERMS-1): all a
/// polynomial fit of degree ≤ 4 needs, and additive over data (a fold's training sums are the
/// whole set's minus the fold's).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Moments {
    pub pow: [f64; 2 * MAX_TERMS - 1],
    pub ypow: [f64; MAX_TERMS],
}

impl Moments {
    /// Adds the point (x, y) with weight w.
    pub fn add(&mut self, x: f64, y: f64, w: f64) {
        let mut p = w;
        for k in 0..self.pow.len() {
            self.pow[k] += p;
            if k < MAX_TERMS {
                self.ypow[k] += p * y;
            }
            p *= x;
        }
    }

    /// `self - other` (the training set's moments from the whole set's and a fold's).
    pub fn minus(&self, other: &Moments) -> Moments {
        let mut out = *self;
        out.pow.iter_mut().zip(&other.pow).for_each(|(a, b)| *a -= b);
        out.ypow.iter_mut().zip(&other.ypow).for_each(|(a, b)| *a -= b);
        out
    }

    /// The least-squares polynomial of degree `deg` (≤ 4), lowest power first.
    pub fn fit(&self, deg: usize) -> Option<Vec<f64>> {
        let n = deg + 1;
        let mut gram = [[0.0; MAX_TERMS]; MAX_TERMS];
        let mut rhs = [0.0; MAX_TERMS];
        for (i, row) in gram.iter_mut().enumerate().take(n) {
            row[..n].copy_from_slice(&self.pow[i..i + n]);
            rhs[i] = self.ypow[i];
        }
        solve(&gram, &rhs, n).map(|a| a[..n].to_vec())
    }
}

/// The least-squares polynomial of degree `deg` (≤ 3 here: t̂ is in [-1, 1]) through the points.
pub fn poly_fit(x: &[f64], y: &[f64], deg: usize) -> Option<Vec<f64>> {
    if x.len() < deg + 1 {
        return None;
    }
    let mut m = Moments::default();
    for (&a, &b) in x.iter().zip(y) {
        m.add(a, b, 1.0);
    }
    m.fit(deg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::polynomial::eval_poly;

    #[test]
    fn exact_polynomials_are_recovered() {
        let x: Vec<f64> = (0..9).map(|i| -0.7 + 0.175 * i as f64).collect();
        let p = [0.3, -1.2, 2.5, 9.0, -11.0];
        let y: Vec<f64> = x.iter().map(|&v| eval_poly(&p, v)).collect();
        let fit = poly_fit(&x, &y, 4).unwrap();
        for (a, b) in fit.iter().zip(&p) {
            assert!((a - b).abs() < 1e-8, "{fit:?}");
        }
    }

    #[test]
    fn underdetermined_fits_are_refused() {
        assert!(poly_fit(&[0.1, 0.2], &[1.0, 2.0], 2).is_none());
        assert!(poly_fit(&[0.5, 0.5, 0.5], &[1.0, 2.0, 3.0], 1).is_none());
    }

    #[test]
    fn moments_subtract() {
        let mut all = Moments::default();
        let mut part = Moments::default();
        for i in 0..10 {
            let x = i as f64 * 0.1;
            all.add(x, 2.0 * x + 1.0, 1.0);
            if i % 2 == 0 {
                part.add(x, 2.0 * x + 1.0, 1.0);
            }
        }
        let rest = all.minus(&part).fit(1).unwrap();
        assert!((rest[0] - 1.0).abs() < 1e-12 && (rest[1] - 2.0).abs() < 1e-12);
    }
}
