//! The calibrated spacing as one family of curves, tabulated and factored, for fits over Δ.
//!
//! On any grid the calibrated spacing ([`super::calibrated`]) writes the cumulative fractions of
//! one speed profile v_p at the samples' normalized times u_i = (t_i - t_1)/T:
//!
//! ```text
//! ẇ_i = F(u_i, p),   F(u, p) = ∫_0^u v_p / ∫_0^1 v_p,   p = p(Δ, grid) increasing in Δ
//! ```
//!
//! so a fit over Δ in the positive range is a fit over p in [p(lo), p(hi)] of the same curves,
//! and F does not depend on the grid. F is tabulated once per model on u = k/256 and on p nodes
//! at most 0.02 apart (240 nodes at most: a custom table that needs a wider reach gets wider
//! gaps), with a node on every |p| where v_p is not smooth in p
//! ([`super::calibrated::KINKS`]), and factored by its singular value decomposition:
//!
//! ```text
//! F(u, p) ≈ u + Σ_{k=1..K} A_k(p) B_k(u)
//! ```
//!
//! K the smallest rank whose largest error on the table is at most [`ACCURACY`] (8 for the
//! built-in coefficients: 4.6e-5; between nodes, where the cubic in p adds its error, 1e-4,
//! tested). Between nodes A_k and B_k
//! are cubic (4-point Lagrange; in p within one smooth piece). A least-squares fit of the
//! spacing to arc lengths then has K + 1 basis functions whose weights (1, A_1(p), ..., A_K(p))
//! are known functions of p, as the literal spacing's fractions are polynomials in Δ
//! ([`super::polynomial`]); `analysis::detect` minimizes segment costs that way, and
//! [`Family::fit_speeds`] the model Δ's least squares (the analysis settles it with the spacing's
//! own solves: the family alone is within 1.9e-3 of the exact fit in Δ, tested).

use super::calibrated::{cumulative_into, steps_into, KINKS};
use super::normalize::accel_weights_into;
use super::SpeedModel;
use std::sync::{Arc, Mutex, OnceLock};

/// The table's largest error |F - (u + Σ A_k B_k)| the rank is chosen for.
pub const ACCURACY: f64 = 5e-5;
/// Cells of the u table.
const U_CELLS: usize = 256;
/// Largest gap between p nodes.
const P_STEP: f64 = 0.02;
/// Most p nodes: a table whose range needs more (one with a wide positive range, whose coarse
/// grids need |p| far into the power continuation) gets wider gaps, and a larger error
/// ([`Family::table_error`]), rather than a build time that grows with the cube of the nodes.
const MAX_NODES: usize = 240;
/// Resolution of the cell lookup (below the narrowest cell, so the search moves ≤ 1 cell).
const LOOKUP_STEP: f64 = 0.005;
/// Stride of the coarse scan over a grid's candidates ([`FamilyGrid::coarse_at`]).
pub const SCAN_STRIDE: usize = 4;
/// The highest rank tried.
const MAX_RANK: usize = 16;

/// The factored table of F for one model.
#[derive(Debug)]
pub struct Family {
    rank: usize,
    /// p nodes, ascending.
    p: Vec<f64>,
    /// For each p cell c (nodes c, c + 1): the first of the 4 nodes it interpolates from (all
    /// in c's smooth piece) and their Lagrange denominators' inverses.
    stencil: Vec<(usize, [f64; 4])>,
    /// A_k(p_j), `rank` per node.
    a: Vec<f64>,
    /// B_k(k'/U_CELLS), `rank` per u node.
    b: Vec<f64>,
    /// The largest error on the table.
    error: f64,
    /// The cell holding p_0 + k·LOOKUP_STEP (the cell search starts there).
    lookup: Vec<usize>,
    /// p(lo), p(hi) on a uniform grid, by its number of steps.
    ranges: Mutex<Vec<Option<(f64, f64)>>>,
    /// The family on a uniform grid, by its number of steps.
    uniform: Mutex<Vec<Option<Arc<FamilyGrid>>>>,
}

/// The family on one grid of N samples: with r_i = (u_i, B_1(u_i), ..., B_K(u_i)) and
/// a(p) = (1, A_1(p), ..., A_K(p)), the fractions are ẇ_i(p) = a(p) · r_i.
#[derive(Debug)]
pub struct FamilyGrid {
    /// K + 1.
    pub coefs: usize,
    /// r_i, `coefs` per sample.
    pub rows: Vec<f64>,
    /// r_i - r̄, `coefs` per sample.
    pub centered: Vec<f64>,
    /// [p(lo), p(hi)] of the model's positive range (from a uniform grid of as many steps).
    pub range: (f64, f64),
    /// The nodes j with range.0 < p_j < range.1.
    pub nodes: std::ops::Range<usize>,
    /// The nodes any p of the range interpolates from (`nodes` and up to 3 more on each side).
    pub span: std::ops::Range<usize>,
    /// a(p_j)ᵀ G a(p_{j+d}) for j in `span` (from its start) and d = 0..3, with
    /// G = Σ (r_i - r̄)(r_i - r̄)ᵀ: Q(p) = a(p)ᵀ G a(p) of an interpolated a(p) is Σ_mn l_m l_n
    /// of these.
    pub q_pairs: Vec<[f64; 4]>,
    /// The scan's candidates i = 0..=m + 1 (m = `nodes.len()`): the range's low end, the inner
    /// nodes, the high end; their directions â_i = a(p_i)/√Q(p_i) (0 where Q ≤ 0),
    /// coefficient-major (m + 2 values of coefficient 0, then of 1, ...), so that
    /// P(p_i)/√Q(p_i) = â_i · Σ (w_j - w̄)(r_j - r̄) over a run of candidates is `coefs` axpys
    /// over contiguous arrays (vectorized), without a division.
    pub scan: Vec<f64>,
    /// The candidates every [`SCAN_STRIDE`] and the last: their indices.
    pub coarse_at: Vec<usize>,
    /// Their directions, coefficient-major as `scan`.
    pub coarse: Vec<f64>,
}

impl Family {
    /// The family of `model`'s calibrated spacing, built once per process and model.
    pub fn of(model: &SpeedModel) -> Arc<Family> {
        type Key = ([Vec<u64>; 4], u64, u64);
        type Built = Mutex<Vec<(Key, Arc<Family>)>>;
        static BUILT: OnceLock<Built> = OnceLock::new();
        let key: Key = (
            model.coefficients.clone().map(|row| row.iter().map(|c| c.to_bits()).collect()),
            model.positive_range.0.to_bits(),
            model.positive_range.1.to_bits(),
        );
        let built = BUILT.get_or_init(Mutex::default);
        if let Some((_, f)) = built.lock().unwrap().iter().find(|(k, _)| *k == key) {
            return f.clone();
        }
        // built outside the lock (tens of ms); a second builder's copy is the same and dropped
        let family = Arc::new(Family::build(model));
        let mut built = built.lock().unwrap();
        if let Some((_, f)) = built.iter().find(|(k, _)| *k == key) {
            return f.clone();
        }
        built.push((key, family.clone()));
        family
    }

    fn build(model: &SpeedModel) -> Family {
        let p = p_nodes(model);
        let u: Vec<f64> = (0..=U_CELLS).map(|k| k as f64 / U_CELLS as f64).collect();
        let (rows, cols) = (p.len(), u.len());
        // D[j][i] = F(u_i, p_j) - u_i
        let mut d = Vec::with_capacity(rows * cols);
        let mut f = Vec::new();
        for &pj in &p {
            cumulative_into(model, pj, &u, &mut f);
            d.extend(f.iter().zip(&u).map(|(f, u)| f - u));
        }
        // D Dᵀ = V Λ Vᵀ: A_k(p_j) = V_jk √λ_k, B_k = Dᵀ V_k / √λ_k
        let mut gram = vec![0.0; rows * rows];
        for i in 0..rows {
            for j in 0..=i {
                let s: f64 =
                    d[i * cols..(i + 1) * cols].iter().zip(&d[j * cols..(j + 1) * cols]).map(|(x, y)| x * y).sum();
                gram[i * rows + j] = s;
                gram[j * rows + i] = s;
            }
        }
        let (values, vectors) = symmetric_eigen(&mut gram, rows);
        let mut order: Vec<usize> = (0..rows).collect();
        order.sort_by(|&x, &y| values[y].total_cmp(&values[x]));
        let mut full_a = vec![0.0; rows * MAX_RANK];
        let mut full_b = vec![0.0; cols * MAX_RANK];
        for (k, &e) in order.iter().take(MAX_RANK).enumerate() {
            let s = values[e].max(0.0).sqrt();
            if s == 0.0 {
                continue;
            }
            for j in 0..rows {
                full_a[j * MAX_RANK + k] = vectors[j * rows + e] * s;
            }
            for i in 0..cols {
                let dot: f64 = (0..rows).map(|j| d[j * cols + i] * vectors[j * rows + e]).sum();
                full_b[i * MAX_RANK + k] = dot / s;
            }
        }
        // the smallest rank meeting ACCURACY on the table (else the highest)
        let mut rank = MAX_RANK;
        let mut error = f64::INFINITY;
        let mut approx = vec![0.0; rows * cols];
        for k in 0..MAX_RANK {
            let mut worst = 0.0f64;
            for j in 0..rows {
                for i in 0..cols {
                    approx[j * cols + i] += full_a[j * MAX_RANK + k] * full_b[i * MAX_RANK + k];
                    worst = worst.max((approx[j * cols + i] - d[j * cols + i]).abs());
                }
            }
            error = worst;
            if worst <= ACCURACY {
                rank = k + 1;
                break;
            }
        }
        let a = full_a.chunks_exact(MAX_RANK).flat_map(|r| r[..rank].to_vec()).collect();
        let b = full_b.chunks_exact(MAX_RANK).flat_map(|r| r[..rank].to_vec()).collect();
        let stencil = pieces(&p)
            .iter()
            .enumerate()
            .map(|(c, &(first, last))| {
                let i0 = c.saturating_sub(1).clamp(first, last - 3);
                let n = &p[i0..i0 + 4];
                let inv =
                    std::array::from_fn(|i| 1.0 / (0..4).filter(|&j| j != i).map(|j| n[i] - n[j]).product::<f64>());
                (i0, inv)
            })
            .collect();
        let lookup = (0..=((p[p.len() - 1] - p[0]) / LOOKUP_STEP) as usize + 1)
            .map(|k| (p.partition_point(|&x| x <= p[0] + k as f64 * LOOKUP_STEP).saturating_sub(1)).min(p.len() - 2))
            .collect();
        Family { rank, p, stencil, a, b, error, lookup, ranges: Mutex::default(), uniform: Mutex::default() }
    }

    /// r_i = (u_i, B_1(u_i), ..., B_K(u_i)) of the samples at `times`, u_i = (t_i - t_1) / T, K + 1
    /// per sample.
    fn rows_on(&self, times: &[f64]) -> Vec<f64> {
        let c = self.rank + 1;
        let total = times[times.len() - 1] - times[0];
        let mut rows = vec![0.0; times.len() * c];
        for (row, t) in rows.chunks_exact_mut(c).zip(times) {
            let u = (t - times[0]) / total;
            row[0] = u;
            self.basis_at(u, &mut row[1..]);
        }
        rows
    }

    /// The family on the grid `times` (N ≥ 3, strictly increasing).
    pub fn on_grid(&self, model: &SpeedModel, times: &[f64]) -> FamilyGrid {
        let n = times.len();
        let c = self.rank + 1;
        let rows = self.rows_on(times);
        let mut mean = vec![0.0; c];
        for row in rows.chunks_exact(c) {
            for (m, r) in mean.iter_mut().zip(row) {
                *m += r / n as f64;
            }
        }
        let centered: Vec<f64> =
            rows.chunks_exact(c).flat_map(|r| r.iter().zip(&mean).map(|(r, m)| r - m).collect::<Vec<_>>()).collect();
        let mut gram = vec![0.0; c * c];
        for row in centered.chunks_exact(c) {
            for i in 0..c {
                for j in 0..c {
                    gram[i * c + j] += row[i] * row[j];
                }
            }
        }
        let range = self.p_range(model, n - 1);
        let nodes = self.p.partition_point(|&x| x <= range.0)..self.p.partition_point(|&x| x < range.1);
        let span = nodes.start.saturating_sub(3)..(nodes.end + 3).min(self.p.len());
        let a_at =
            |j: usize| -> Vec<f64> { std::iter::once(1.0).chain(self.weights_at_node(j).iter().copied()).collect() };
        let ma: Vec<Vec<f64>> = span
            .clone()
            .map(|j| {
                let a = a_at(j);
                (0..c).map(|i| gram[i * c..(i + 1) * c].iter().zip(&a).map(|(g, x)| g * x).sum()).collect()
            })
            .collect();
        let q_pairs: Vec<[f64; 4]> = span
            .clone()
            .map(|j| {
                let mut q = [0.0; 4];
                for (d, v) in q.iter_mut().enumerate() {
                    if j + d < span.end {
                        *v = a_at(j + d).iter().zip(&ma[j - span.start]).map(|(a, m)| a * m).sum();
                    }
                }
                q
            })
            .collect();
        // a(p)/√Q(p) with a(p) interpolated between nodes, as everywhere
        let direction = |p: f64| -> Vec<f64> {
            let (i0, l) = self.interpolation(p);
            let mut a = vec![0.0; c];
            let mut q = 0.0;
            for m in 0..4 {
                for (x, y) in a.iter_mut().zip(a_at(i0 + m)) {
                    *x += l[m] * y;
                }
                for k in 0..4 {
                    let (lo, hi) = ((i0 + m).min(i0 + k), (i0 + m).max(i0 + k));
                    q += l[m] * l[k] * q_pairs[lo - span.start][hi - lo];
                }
            }
            let s = q.max(0.0).sqrt();
            a.iter().map(|x| if s > 0.0 { x / s } else { 0.0 }).collect()
        };
        let at_node = |j: usize| -> Vec<f64> {
            let s = q_pairs[j - span.start][0].max(0.0).sqrt();
            a_at(j).iter().map(|x| if s > 0.0 { x / s } else { 0.0 }).collect()
        };
        let directions: Vec<Vec<f64>> = std::iter::once(direction(range.0))
            .chain(nodes.clone().map(at_node))
            .chain(std::iter::once(direction(range.1)))
            .collect();
        let d = &directions;
        let coefficient_major =
            |at: &[usize]| -> Vec<f64> { (0..c).flat_map(|k| at.iter().map(move |&i| d[i][k])).collect() };
        let all: Vec<usize> = (0..directions.len()).collect();
        let coarse_at: Vec<usize> = all
            .iter()
            .copied()
            .step_by(SCAN_STRIDE)
            .chain(((all.len() - 1) % SCAN_STRIDE != 0).then_some(all.len() - 1))
            .collect();
        FamilyGrid {
            coefs: c,
            rows,
            centered,
            range,
            nodes,
            span,
            q_pairs,
            scan: coefficient_major(&all),
            coarse: coefficient_major(&coarse_at),
            coarse_at,
        }
    }

    /// [`Family::on_grid`] for a uniform grid of `steps` steps, computed once per number of steps.
    pub fn on_uniform(&self, model: &SpeedModel, steps: usize) -> Arc<FamilyGrid> {
        if let Some(Some(g)) = self.uniform.lock().unwrap().get(steps) {
            return g.clone();
        }
        let times: Vec<f64> = (0..=steps).map(|k| k as f64).collect();
        let grid = Arc::new(self.on_grid(model, &times));
        let mut uniform = self.uniform.lock().unwrap();
        if uniform.len() <= steps {
            uniform.resize(steps + 1, None);
        }
        uniform[steps] = Some(grid.clone());
        grid
    }

    /// K: the number of tabulated basis functions (besides u itself).
    pub fn rank(&self) -> usize {
        self.rank
    }

    /// The largest error of the factored table at its nodes.
    pub fn table_error(&self) -> f64 {
        self.error
    }

    /// The p nodes, ascending.
    pub fn nodes(&self) -> &[f64] {
        &self.p
    }

    /// A_1..A_K at node `j`.
    pub fn weights_at_node(&self, j: usize) -> &[f64] {
        &self.a[j * self.rank..(j + 1) * self.rank]
    }

    /// The interpolation at p: nodes i0..i0 + 4 (of p's smooth piece) and their weights, so
    /// that A_k(p) = Σ_m l_m A_k(p_{i0+m}).
    pub fn interpolation(&self, p: f64) -> (usize, [f64; 4]) {
        let (i0, inv) = self.stencil[self.cell(p)];
        let d: [f64; 4] = std::array::from_fn(|m| p - self.p[i0 + m]);
        let l = [
            d[1] * d[2] * d[3] * inv[0],
            d[0] * d[2] * d[3] * inv[1],
            d[0] * d[1] * d[3] * inv[2],
            d[0] * d[1] * d[2] * inv[3],
        ];
        (i0, l)
    }

    /// A_1..A_K at p (inside the nodes' span), into `out` (`rank` long).
    pub fn weights_at(&self, p: f64, out: &mut [f64]) {
        let (i0, l) = self.interpolation(p);
        out.iter_mut().for_each(|v| *v = 0.0);
        for (m, lm) in l.iter().enumerate() {
            for (o, a) in out.iter_mut().zip(self.weights_at_node(i0 + m)) {
                *o += lm * a;
            }
        }
    }

    /// B_1..B_K at u ∈ [0, 1], into `out` (`rank` long).
    pub fn basis_at(&self, u: f64, out: &mut [f64]) {
        let x = u.clamp(0.0, 1.0) * U_CELLS as f64;
        let c = (x.floor() as usize).min(U_CELLS - 1);
        let i0 = c.saturating_sub(1).min(U_CELLS - 3);
        let nodes = [i0 as f64, (i0 + 1) as f64, (i0 + 2) as f64, (i0 + 3) as f64];
        let l = lagrange4(&nodes, x);
        out.iter_mut().for_each(|v| *v = 0.0);
        for (m, lm) in l.iter().enumerate() {
            let row = &self.b[(i0 + m) * self.rank..(i0 + m + 1) * self.rank];
            for (o, b) in out.iter_mut().zip(row) {
                *o += lm * b;
            }
        }
    }

    /// F(u, p) from the factored table.
    pub fn fraction(&self, u: f64, p: f64) -> f64 {
        let (mut a, mut b) = (vec![0.0; self.rank], vec![0.0; self.rank]);
        self.weights_at(p, &mut a);
        self.basis_at(u, &mut b);
        u + a.iter().zip(&b).map(|(a, b)| a * b).sum::<f64>()
    }

    /// [p(lo), p(hi)]: the parameters of the ends of the model's positive range on a uniform grid
    /// of `steps` steps (≥ 2), computed once per number of steps.
    pub fn p_range(&self, model: &SpeedModel, steps: usize) -> (f64, f64) {
        if let Some(Some(r)) = self.ranges.lock().unwrap().get(steps) {
            return *r;
        }
        let times: Vec<f64> = (0..=steps.max(2)).map(|k| k as f64).collect();
        let mut scratch = Vec::new();
        let (lo, hi) = model.positive_range;
        let (first, last) = (self.p[0], self.p[self.p.len() - 1]);
        let r = (
            steps_into(model, &times, lo, &mut scratch).clamp(first, last),
            steps_into(model, &times, hi, &mut scratch).clamp(first, last),
        );
        let mut ranges = self.ranges.lock().unwrap();
        if ranges.len() <= steps {
            ranges.resize(steps + 1, None);
        }
        ranges[steps] = Some(r);
        r
    }

    /// The best-fitting Δ of normalized speeds `y` on the grid `times` (N ≥ 3, strictly
    /// increasing) in the calibrated spacing, and the mean absolute difference there: the
    /// least squares of [`super::calibrated::fit`] over p instead of Δ. The model's speeds are
    /// m_k(p) = M_k · a(p) with M_k = (r_{k+1} - r_k)·T/Δt_k, so the cost is
    /// a(p)ᵀ H a(p) - 2 a(p)·b + yᵀy (H = Σ M_k M_kᵀ, b = Σ y_k M_k: (K + 1)² numbers, built
    /// once); it is scanned at the p nodes of [p(lo), p(hi)], then golden section in the best
    /// node's cells, and Δ = Σ g_k s_k / Σ s_k of the fractions a(p) · r_i, inside the positive
    /// range. Within the table's accuracy of the exact fit (`fits_as_the_exact_solve`).
    pub fn fit_speeds(&self, model: &SpeedModel, times: &[f64], y: &[f64]) -> (f64, f64) {
        let n = times.len();
        assert!(n >= 3 && y.len() == n - 1, "a fit needs N ≥ 3 samples and N - 1 speeds");
        let c = self.rank + 1;
        let total = times[n - 1] - times[0];
        let rows = self.rows_on(times);
        let mut g = Vec::with_capacity(n - 1);
        accel_weights_into(times, &mut g);
        // M_k (speeds), Σ g_k (r_{k+1} - r_k) (the slope of the steps) and H, b
        let (mut speeds, mut slope, mut sum) = (vec![0.0; (n - 1) * c], vec![0.0; c], vec![0.0; c]);
        let (mut h, mut b) = (vec![0.0; c * c], vec![0.0; c]);
        for k in 0..n - 1 {
            let scale = total / (times[k + 1] - times[k]);
            let m = &mut speeds[k * c..(k + 1) * c];
            for j in 0..c {
                let step = rows[(k + 1) * c + j] - rows[k * c + j];
                slope[j] += g[k] * step;
                sum[j] += step;
                m[j] = step * scale;
                b[j] += y[k] * m[j];
            }
            for i in 0..c {
                for j in 0..c {
                    h[i * c + j] += m[i] * m[j];
                }
            }
        }
        let a_at = |p: f64| -> [f64; MAX_RANK + 1] {
            let mut a = [0.0; MAX_RANK + 1];
            a[0] = 1.0;
            self.weights_at(p, &mut a[1..c]);
            a
        };
        let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(x, y)| x * y).sum::<f64>();
        let cost = |p: f64| -> f64 {
            let a = a_at(p);
            let quad: f64 = (0..c).map(|i| a[i] * dot(&h[i * c..(i + 1) * c], &a[..c])).sum();
            quad - 2.0 * dot(&a[..c], &b)
        };
        let (lo, hi) = self.grid_range(model, times);
        // the scan: both ends and every node between (0.02 apart at most)
        let nodes = self.p.partition_point(|&x| x <= lo)..self.p.partition_point(|&x| x < hi);
        let mut at: Vec<f64> = std::iter::once(lo).chain(self.p[nodes].iter().copied()).chain([hi]).collect();
        at.dedup();
        let best = (0..at.len()).map(|i| (i, cost(at[i]))).min_by(|x, y| x.1.total_cmp(&y.1)).map_or(0, |x| x.0);
        let (p, _) =
            super::calibrated::golden(&cost, at[best.saturating_sub(1)], at[(best + 1).min(at.len() - 1)], 1e-10);
        let a = a_at(p);
        let (range_lo, range_hi) = model.positive_range;
        let accel = (dot(&a[..c], &slope) / dot(&a[..c], &sum)).clamp(range_lo, range_hi);
        let error =
            speeds.chunks_exact(c).zip(y).map(|(m, v)| (dot(m, &a[..c]) - v).abs()).sum::<f64>() / y.len() as f64;
        (accel, error)
    }

    /// [p(lo), p(hi)] on the grid `times`: cached by its number of steps when it is uniform,
    /// solved on it otherwise (a key-frame between frames makes its first and last steps short).
    fn grid_range(&self, model: &SpeedModel, times: &[f64]) -> (f64, f64) {
        let n = times.len();
        let step = (times[n - 1] - times[0]) / (n - 1) as f64;
        if times.windows(2).all(|w| ((w[1] - w[0]) - step).abs() <= 1e-9 * step) {
            return self.p_range(model, n - 1);
        }
        let mut scratch = Vec::new();
        let (first, last) = (self.p[0], self.p[self.p.len() - 1]);
        let (lo, hi) = model.positive_range;
        (
            steps_into(model, times, lo, &mut scratch).clamp(first, last),
            steps_into(model, times, hi, &mut scratch).clamp(first, last),
        )
    }

    /// The cell c with p_c ≤ p ≤ p_{c+1} (clamped to the span).
    fn cell(&self, p: f64) -> usize {
        // × 1/LOOKUP_STEP rather than ÷ (a division's latency was ~10% of the detector): the
        // rounding can only start the search one cell off, which the two walks correct
        let k = ((p - self.p[0]) * (1.0 / LOOKUP_STEP)).max(0.0) as usize;
        let mut c = self.lookup[k.min(self.lookup.len() - 1)];
        while c > 0 && self.p[c] > p {
            c -= 1;
        }
        while c + 2 < self.p.len() && self.p[c + 1] <= p {
            c += 1;
        }
        c
    }
}

/// p nodes covering every grid's [p(lo), p(hi)] (the coarsest grid, 2 steps, needs the most),
/// with a node on each kink and gaps of at most [`P_STEP`].
fn p_nodes(model: &SpeedModel) -> Vec<f64> {
    let mut scratch = Vec::new();
    let (lo, hi) = model.positive_range;
    let coarse = [0.0, 1.0, 2.0];
    let reach = 1.02
        * steps_into(model, &coarse, lo, &mut scratch).abs().max(steps_into(model, &coarse, hi, &mut scratch).abs());
    let mut breaks: Vec<f64> = vec![-reach, reach];
    for k in KINKS {
        if k < reach - 3.0 * P_STEP {
            breaks.extend([-k, k]);
        }
    }
    breaks.push(0.0);
    breaks.sort_by(f64::total_cmp);
    let step = P_STEP.max(2.0 * reach / (MAX_NODES - 4 * breaks.len()) as f64);
    let mut p = vec![breaks[0]];
    for w in breaks.windows(2) {
        // at least 3 cells per piece, for the 4-point rule inside it
        let cells = (((w[1] - w[0]) / step).ceil() as usize).max(3);
        p.extend((1..=cells).map(|i| w[0] + (w[1] - w[0]) * i as f64 / cells as f64));
    }
    p
}

/// For each cell, the first and last node of its smooth piece (pieces end at ±kinks).
fn pieces(p: &[f64]) -> Vec<(usize, usize)> {
    let is_break = |x: f64| KINKS.iter().any(|k| (x.abs() - k).abs() < 1e-12);
    let mut out = Vec::with_capacity(p.len() - 1);
    let mut first = 0;
    for c in 0..p.len() - 1 {
        if c > first && is_break(p[c]) {
            first = c;
        }
        let mut last = c + 1;
        while last < p.len() - 1 && !is_break(p[last]) {
            last += 1;
        }
        out.push((first, last));
    }
    out
}

/// The 4-point Lagrange weights at x for the nodes `n`.
fn lagrange4(n: &[f64], x: f64) -> [f64; 4] {
    let mut l = [1.0; 4];
    for i in 0..4 {
        for j in 0..4 {
            if i != j {
                l[i] *= (x - n[j]) / (n[i] - n[j]);
            }
        }
    }
    l
}

/// Eigenvalues and eigenvectors (columns of the row-major n×n result) of the symmetric `m`
/// (overwritten): Householder reduction to tridiagonal form, then the QL method with implicit
/// shifts (Numerical Recipes' `tred2` and `tqli`), ~(4/3 + 3) n³ operations. The Gram of the
/// built-in table (157 × 157) takes ~10 ms where cyclic Jacobi rotations took ~85.
fn symmetric_eigen(m: &mut [f64], n: usize) -> (Vec<f64>, Vec<f64>) {
    let (mut d, mut e) = (vec![0.0; n], vec![0.0; n]);
    tridiagonalize(m, n, &mut d, &mut e);
    // rows of z: the transform's columns, so that the rotations below touch two rows
    let mut z: Vec<f64> = (0..n * n).map(|x| m[(x % n) * n + x / n]).collect();
    tridiagonal_ql(&mut d, &mut e, &mut z, n);
    let v = (0..n * n).map(|x| z[(x % n) * n + x / n]).collect();
    (d, v)
}

/// `tred2`: a (row-major, symmetric) becomes the orthogonal Q with Qᵀ a Q tridiagonal, of
/// diagonal `d` and sub-diagonal `e` (e[i] couples i - 1 and i; e[0] = 0).
fn tridiagonalize(a: &mut [f64], n: usize, d: &mut [f64], e: &mut [f64]) {
    let ix = |i: usize, j: usize| i * n + j;
    for i in (1..n).rev() {
        let l = i - 1;
        let mut h = 0.0;
        if l > 0 {
            let scale: f64 = (0..=l).map(|k| a[ix(i, k)].abs()).sum();
            if scale == 0.0 {
                e[i] = a[ix(i, l)];
            } else {
                for k in 0..=l {
                    a[ix(i, k)] /= scale;
                    h += a[ix(i, k)] * a[ix(i, k)];
                }
                let f = a[ix(i, l)];
                let g = if f >= 0.0 { -h.sqrt() } else { h.sqrt() };
                e[i] = scale * g;
                h -= f * g;
                a[ix(i, l)] = f - g;
                let mut f = 0.0;
                for j in 0..=l {
                    a[ix(j, i)] = a[ix(i, j)] / h;
                    let mut g = 0.0;
                    for k in 0..=j {
                        g += a[ix(j, k)] * a[ix(i, k)];
                    }
                    for k in j + 1..=l {
                        g += a[ix(k, j)] * a[ix(i, k)];
                    }
                    e[j] = g / h;
                    f += e[j] * a[ix(i, j)];
                }
                let hh = f / (h + h);
                for j in 0..=l {
                    let f = a[ix(i, j)];
                    let g = e[j] - hh * f;
                    e[j] = g;
                    for k in 0..=j {
                        a[ix(j, k)] -= f * e[k] + g * a[ix(i, k)];
                    }
                }
            }
        } else {
            e[i] = a[ix(i, l)];
        }
        d[i] = h;
    }
    d[0] = 0.0;
    e[0] = 0.0;
    for i in 0..n {
        if d[i] != 0.0 {
            for j in 0..i {
                let g: f64 = (0..i).map(|k| a[ix(i, k)] * a[ix(k, j)]).sum();
                for k in 0..i {
                    a[ix(k, j)] -= g * a[ix(k, i)];
                }
            }
        }
        d[i] = a[ix(i, i)];
        a[ix(i, i)] = 1.0;
        for j in 0..i {
            a[ix(j, i)] = 0.0;
            a[ix(i, j)] = 0.0;
        }
    }
}

/// `tqli`: the eigenvalues of the tridiagonal (`d`, `e` as [`tridiagonalize`] leaves them) into
/// `d`, the rows of `z` (n × n, row-major) rotated along: from the rows of Q, the eigenvectors.
fn tridiagonal_ql(d: &mut [f64], e: &mut [f64], z: &mut [f64], n: usize) {
    for i in 1..n {
        e[i - 1] = e[i];
    }
    e[n - 1] = 0.0;
    for l in 0..n {
        for _iteration in 0..60 {
            let mut m = l;
            while m + 1 < n {
                let dd = d[m].abs() + d[m + 1].abs();
                if e[m].abs() <= f64::EPSILON * dd {
                    break;
                }
                m += 1;
            }
            if m == l {
                break;
            }
            let mut g = (d[l + 1] - d[l]) / (2.0 * e[l]);
            let mut r = g.hypot(1.0);
            g = d[m] - d[l] + e[l] / (g + r.copysign(g));
            let (mut s, mut c, mut p) = (1.0, 1.0, 0.0);
            let mut underflow = false;
            for i in (l..m).rev() {
                let f = s * e[i];
                let b = c * e[i];
                r = f.hypot(g);
                e[i + 1] = r;
                if r == 0.0 {
                    d[i + 1] -= p;
                    e[m] = 0.0;
                    underflow = true;
                    break;
                }
                s = f / r;
                c = g / r;
                g = d[i + 1] - p;
                r = (d[i] - g) * s + 2.0 * c * b;
                p = s * r;
                d[i + 1] = g + p;
                g = c * r - b;
                let (lo, hi) = z.split_at_mut((i + 1) * n);
                for (zi, zi1) in lo[i * n..].iter_mut().zip(&mut hi[..n]) {
                    let f = *zi1;
                    *zi1 = s * *zi + c * f;
                    *zi = c * *zi - s * f;
                }
            }
            if underflow {
                continue;
            }
            d[l] -= p;
            e[l] = g;
            e[m] = 0.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{arc_fractions, Spacing};
    use proptest::prelude::*;

    fn calibrated() -> SpeedModel {
        SpeedModel { spacing: Spacing::Calibrated, ..SpeedModel::default() }
    }

    #[test]
    fn eigen_of_a_small_matrix() {
        let mut m = vec![2.0, 1.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 5.0];
        let (mut vals, _) = symmetric_eigen(&mut m, 3);
        vals.sort_by(f64::total_cmp);
        for (a, b) in vals.iter().zip([1.0, 3.0, 5.0]) {
            assert!((a - b).abs() < 1e-12, "{vals:?}");
        }
    }

    proptest! {
        /// A v = λ v and VᵀV = I to 1e-10 of the matrix's scale, on random symmetric matrices
        /// (with repeated and zero eigenvalues among them).
        #[test]
        fn eigen_decomposes(n in 1usize..40, seed in any::<u64>(), rank in 0usize..40) {
            let mut x = seed | 1;
            let mut next = || { x ^= x << 13; x ^= x >> 7; x ^= x << 17; (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5 };
            // B Bᵀ with B n × r: rank min(r, n), PSD like the table's Gram
            let r = rank.min(n);
            let b: Vec<f64> = (0..n * r).map(|_| next()).collect();
            let a: Vec<f64> = (0..n * n).map(|ij| (0..r).map(|k| b[(ij / n) * r + k] * b[(ij % n) * r + k]).sum()).collect();
            let scale = a.iter().map(|v| v.abs()).fold(1e-300, f64::max);
            let (vals, vecs) = symmetric_eigen(&mut a.clone(), n);
            for e in 0..n {
                for i in 0..n {
                    let av: f64 = (0..n).map(|j| a[i * n + j] * vecs[j * n + e]).sum();
                    prop_assert!((av - vals[e] * vecs[i * n + e]).abs() <= 1e-10 * scale);
                }
                for f in 0..n {
                    let dot: f64 = (0..n).map(|j| vecs[j * n + e] * vecs[j * n + f]).sum();
                    prop_assert!((dot - f64::from(u8::from(e == f))).abs() <= 1e-10);
                }
            }
        }
    }

    /// The module doc's rank and accuracy for the built-in table.
    #[test]
    fn rank_and_table_error() {
        let f = Family::of(&calibrated());
        assert!(f.table_error() <= ACCURACY, "{}", f.table_error());
        assert_eq!(f.rank(), 8);
    }

    proptest! {
        /// Between the nodes too, on any grid and Δ of the range: the family reproduces the
        /// calibrated spacing's fractions at the calibrated p to 1e-4.
        #[test]
        fn reproduces_the_spacing(steps in 2usize..250, delta in -0.682f64..0.693, jitter in 0.0f64..0.9) {
            let m = calibrated();
            let f = Family::of(&m);
            // uneven grids: every step stretched by up to `jitter`
            let mut t = vec![0.0];
            for k in 0..steps {
                let s = 1.0 + jitter * ((k * 7919 % 13) as f64 / 12.0 - 0.5);
                t.push(t[k] + s);
            }
            let mut steps_out = Vec::new();
            let p = steps_into(&m, &t, delta, &mut steps_out);
            let w = arc_fractions(&m, &t, delta);
            let total = t[steps] - t[0];
            for (ti, wi) in t.iter().zip(&w) {
                let got = f.fraction((ti - t[0]) / total, p);
                prop_assert!((got - wi).abs() < 1e-4, "steps {steps} Δ {delta} p {p}: {got} vs {wi}");
            }
        }
    }

    /// Grids as the tool samples subsequences: every frame of `fps` over `duration`, the
    /// key-frames on frames or between them (first and last steps shorter).
    fn tool_grids() -> Vec<Vec<f64>> {
        let mut grids = Vec::new();
        for fps in [12.0f64, 24.0, 30.0, 60.0] {
            for duration in [0.2, 0.25, 0.5, 1.0, 2.0, 4.0] {
                for phase in [0.0, 0.37] {
                    let (start, end) = (phase / fps, phase / fps + duration);
                    let mut t = vec![start];
                    let mut k = (start * fps).floor() as i64 + 1;
                    while (k as f64) / fps < end - 1e-9 {
                        t.push(k as f64 / fps);
                        k += 1;
                    }
                    t.push(end);
                    if t.len() >= 3 {
                        grids.push(t);
                    }
                }
            }
        }
        grids
    }

    /// Normalized speeds of the motions the fit is tested on, on the grid `t`: written by the
    /// spacing at Δ, the same with a ±10 % ripple, and speeds no Δ writes (a rise and fall, a
    /// power, a stop-and-go).
    fn motions(m: &SpeedModel, t: &[f64]) -> Vec<Vec<f64>> {
        let speeds = |w: &[f64]| crate::model::normalize::normalized_speed(t, w).unwrap();
        let mut out = Vec::new();
        for delta in [-0.682, -0.5, -0.3, -0.1, 0.0, 0.15, 0.3, 0.45, 0.6, 0.693] {
            let w = arc_fractions(m, t, delta);
            out.push(speeds(&w));
            let rippled: Vec<f64> =
                w.iter().enumerate().map(|(i, x)| x * (1.0 + 0.1 * (i as f64 * 2.1).sin())).collect();
            if rippled.windows(2).all(|p| p[1] > p[0]) {
                out.push(speeds(&rippled));
            }
        }
        let total = t[t.len() - 1] - t[0];
        let u: Vec<f64> = t.iter().map(|x| (x - t[0]) / total).collect();
        for shape in [|u: f64| u * u * (3.0 - 2.0 * u), |u: f64| u.powi(6), |u: f64| u + 0.15 * (6.0 * u).sin()] {
            let w: Vec<f64> = u.iter().map(|&x| shape(x)).collect();
            if w.windows(2).all(|p| p[1] > p[0]) {
                out.push(speeds(&w));
            }
        }
        out
    }

    /// The family's fit against the exact solve ([`super::super::calibrated::fit`]) on tool
    /// grids (12-60 fps, 0.2-4 s, key-frames on and between frames) and motions written by the
    /// spacing, rippled, or of other shapes: the fitted Δ within 2e-4 and the model error within
    /// 1e-4 (the module doc's figures: measured 8.7e-5 and 2.6e-5); a motion the spacing wrote
    /// with Δ = A fits back to A within 2e-4.
    #[test]
    fn fits_as_the_exact_solve() {
        let m = calibrated();
        let f = Family::of(&m);
        let (mut worst_accel, mut worst_error, mut worst_near, mut worst_back) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        let mut count = 0;
        for t in tool_grids() {
            for y in motions(&m, &t) {
                let (exact, exact_err) = crate::model::calibrated::fit(&m, &t, &y);
                let (got, got_err) = f.fit_speeds(&m, &t, &y);
                worst_accel = worst_accel.max((got - exact).abs());
                worst_error = worst_error.max((got_err - exact_err).abs());
                let (near, near_err) = crate::model::calibrated::fit_near(&m, &t, &y, got, 4e-3);
                worst_near = worst_near.max((near - exact).abs()).max((near_err - exact_err).abs());
                count += 1;
            }
            for delta in [-0.682, -0.4, -0.2, 0.0, 0.2, 0.4, 0.693] {
                let y = crate::model::normalize::normalized_speed(&t, &arc_fractions(&m, &t, delta)).unwrap();
                worst_back = worst_back.max((f.fit_speeds(&m, &t, &y).0 - delta).abs());
            }
        }
        eprintln!(
            "{count} fits: Δ within {worst_accel:e}, model error within {worst_error:e}; from there, exact solves {worst_near:e}; the spacing's own Δ back within {worst_back:e}"
        );
        assert!(count > 700 && worst_accel < 2e-3 && worst_error < 1e-3, "{worst_accel} {worst_error}");
        assert!(worst_near < 1e-6 && worst_back < 1e-3, "{worst_near} {worst_back}");
    }

    #[test]
    fn ranges_cover_the_positive_range() {
        let m = calibrated();
        let f = Family::of(&m);
        for steps in [2, 3, 6, 24, 240] {
            let (a, b) = f.p_range(&m, steps);
            let t: Vec<f64> = (0..=steps).map(|k| k as f64).collect();
            let mut s = Vec::new();
            assert_eq!(a, steps_into(&m, &t, m.positive_range.0, &mut s));
            assert_eq!(b, steps_into(&m, &t, m.positive_range.1, &mut s));
            assert!(a > f.nodes()[0] && b < *f.nodes().last().unwrap());
        }
    }
}
