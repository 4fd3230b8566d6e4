//! Speed key-frames of a dense trajectory (samples at times t_i with arc lengths w_i).
//!
//! **Cost of a subsequence** a..b (sample indices, both key-frames): how far the motion is from
//! the model's, in arc length, with the best Δ:
//!
//! ```text
//! C(a, b) = min over Δ in the positive range of  Σ_{a<i<b} ( w_i - w_a - L ẇ_i(Δ) )²,   L = w_b - w_a
//! ```
//!
//! with ẇ_i(Δ) the model's arc-length fractions on the subsequence's grid, in the model's
//! spacing: the one the tool bakes with. In the literal spacing they are polynomials in Δ
//! ([`crate::model::polynomial`], exact); in the calibrated one (the default) they are
//! F(u_i, p), one family of curves in a parameter p that rises with Δ on every grid, so the
//! minimum over Δ is one over p ∈ [p(lo), p(hi)], with F tabulated and factored as
//! u + Σ_k A_k(p) B_k(u), K = 8 terms, within 1e-4 ([`crate::model::family`]; the cost is then
//! minimized over its p nodes, then by Brent's method). Residuals in arc length, not in speed: position noise of SD σ adds about
//! σ to each w_i (the step errors telescope), independently from sample to sample, where it
//! would add correlated errors of √2 σ to every step length.
//!
//! **[`detect_keys`]** (the method `--keys auto` uses): the segmentation minimizing
//! Σ_j (C'_j + β_j) by dynamic programming (optimal partitioning) over subsequences of at least
//! `min_steps` steps, `min_duration` (0.12 s) and at most `max_duration` (4 s); with
//! `exhaustive`, over every such subsequence (the exact optimum), by default over key-frame
//! positions chosen first (see **Search** below). C' is C with the subsequence's start arc length and length fitted too
//! ([`segment_cost_free`]). The penalty of a subsequence of m_j steps out of n - 1 has the shape
//! of the modified BIC of Zhang & Siegmund (2007):
//!
//! ```text
//! β_j = σ² ( p ln n + q ln((n - 1) / m_j) ),   p = `penalty` = 1.75,  q = `length_penalty` = 1
//! ```
//!
//! **Search.** The exhaustive search tries every sample as a key-frame and every one within 4 s
//! before it as the previous one: ~100 segment costs per sample at 24 samples/s, ~0.5 µs each,
//! about 0.1 s per 2,400-sample channel. The default search makes ~10 times fewer (measured:
//! 22,000 against 220,000 on 2,578 samples at 24/s) in two passes:
//!
//! 1. Key-frames among candidates ([`key_candidates`]): the local maxima of a change score
//!    (a likelihood-ratio statistic of a break at the sample against one smooth piece over
//!    ±0.2 s, [`change_scores`], O(n h) with h the half-window in samples), plus fillers
//!    wherever those leave more than 0.25 s.
//! 2. Key-frames among the samples within 2 of the first pass's ([`band_around`]), each
//!    subsequence spanning at most two of those bands: it moves a key-frame or drops one.
//!
//! The placement below then searches every sample within `reach` again. On the evaluation's
//! trajectories (README) recall stays within 1.7 points of the exhaustive search's and
//! precision within 2.8 (most rows within 1); tests compare the two. It is not exact: a
//! key-frame that no candidate comes within 2 samples of is found only if the placement
//! reaches it.
//!
//! Cost of one segment: every candidate (a, b) costs O(N) sums plus a fixed scan and
//! refinement over p (calibrated; [`family_cost`]) or Δ (literal); on a uniform grid the
//! fractions are cached per segment length, with what of the cost does not depend on the arc
//! lengths, and the rest runs on fixed-size arrays (`FractionCache`, no allocation, the same
//! operations in the same order as the general [`segment_cost_free`], so the same bits; the
//! calibrated family's grids are shared by the whole process). The candidates a for b are tried in order of their total without the cost,
//! best(a) + β; once that total is no better than the best found for b the rest are skipped:
//! C ≥ 0 and rounded addition is monotone, so they could not have won (an exact skip).
//! A start a whose total best(a) + C'(a, b) exceeds the best for b by more than 1000 β is
//! dropped for every later b (as PELT, Killick et al. 2012, does with a margin of 0): not
//! exact here, since a cut-off model subsequence can fit worse than the whole, but on the
//! evaluation's trajectories it changes no key-frame, and it halves the first pass's costs on a
//! long smooth channel (5,556 → 3,787 per 2,400 samples). The second pass and the placement
//! keep the costs they compute (`FractionCache::remember`): the placement asks again for a
//! third of its segments.
//!
//! The second term (mBIC's Σ ln(n / n_j), from integrating the likelihood over where the
//! change-points may fall) makes a short subsequence, whose three fitted parameters follow the
//! noise of few samples, pay more than a long one; q = 1 is mBIC's own weight, p was tuned on
//! synthetic trajectories of seeds 7 and 11 (not the evaluation's 2024). σ² is the noise
//! variance plus a floor of (`floor` × the mean step)², 2% by default, that stands for the
//! model's own error on real motion. [`detect_keys_in_positions`] measures arc length along a
//! smoothed path when the positions are noisy ([`projected_arclen`]) and takes σ from the
//! positions ([`position_noise`], third differences: on synthetic trajectories at noise 0.125
//! it is 1.15 / 1.03 × the true SD at 12 / 24 samples/s, the residual SD of the true
//! segmentation 1.12 / 1.04 ×); [`detect_keys`], given arc lengths only, estimates σ from them
//! ([`noise_sigma`], which reads the speed changes at key-frames as noise too: 1.38 / 1.11 ×).
//!
//! **Placement.** The optimum places each key-frame at the most likely sample, but where the
//! speed hardly jumps and only the acceleration changes, the likelihood of its position is flat
//! or has two humps, and that sample can be far from most of the probability. Each inner
//! key-frame is then moved, its neighbours k_{j-1}, k_{j+1} fixed, to the sample k whose window
//! k ± 2 holds the most posterior probability of the position c (flat prior over c within 6
//! samples of the optimum's choice):
//!
//! ```text
//! P(c) ∝ exp( -(C'(k_{j-1}, c) + C'(c, k_{j+1}) + length terms) / 2σ² ),   k = argmax Σ_{|c-k|≤2} P(c)
//! ```
//!
//! (the Bayes choice when a key-frame counts as found within 2 samples; ties go to the least
//! expected distance, so a sharp optimum stays where it is). It trades a little mean time error
//! for fewer key-frames placed 3 or more samples off.
//!
//! **[`detect_keys_baseline`]**: the paper's method (section 5.3), as reconstructed here: a
//! window of 0.46 s centred on each sample, an F-test (ANOVA of nested least-squares fits) of
//! "one subsequence over the window" against "two subsequences that meet at this sample"
//! (2 more parameters: a second Δ and the key-frame's arc length), key-frames where p < α, one per
//! half-window (the largest F). Each half-window has at least 3 steps, so that the test has
//! residual degrees of freedom at 12 samples/s.

use super::fit::{minimize_poly, rss_poly};
use crate::model::family::{Family, FamilyGrid, SCAN_STRIDE};
use crate::model::polynomial::{eval_poly, model_fraction_polys, Poly};
use crate::model::{Spacing, SpeedModel};
use glam::{DMat4, DVec3, DVec4};
use statrs::distribution::{ContinuousCDF, FisherSnedecor};
use std::sync::Arc;

/// Options of [`detect_keys`].
#[derive(Clone, Debug, PartialEq)]
pub struct DetectOptions {
    /// β's part per subsequence, in units of σ² ln n.
    pub penalty: f64,
    /// β's part that grows as a subsequence gets shorter, in units of σ² ln(n / its steps).
    pub length_penalty: f64,
    /// The noise floor σ_min as a fraction of the mean step length.
    pub floor: f64,
    /// Fewest steps (samples - 1) in a subsequence.
    pub min_steps: usize,
    /// Shortest subsequence (s).
    pub min_duration: f64,
    /// Longest subsequence (s); longer motions are split.
    pub max_duration: f64,
    /// Half-width (samples) of the window of most probable positions a key-frame is moved to; 0: none.
    pub window: usize,
    /// How far (samples) a key-frame may move.
    pub reach: usize,
    /// The posterior's temperature in units of σ².
    pub temperature: f64,
    /// Search every sample as a key-frame and every earlier one within `max_duration` as the
    /// previous one (the exact optimum, ~10 times the cost); else the two passes of the module
    /// doc's **Search**. Default false.
    pub exhaustive: bool,
}

impl Default for DetectOptions {
    fn default() -> Self {
        DetectOptions {
            penalty: 1.75,
            length_penalty: 1.0,
            floor: 0.02,
            min_steps: 2,
            min_duration: 0.12,
            max_duration: 4.0,
            window: 2,
            reach: 6,
            temperature: 2.0,
            exhaustive: false,
        }
    }
}

/// Options of [`detect_keys_baseline`].
#[derive(Clone, Debug, PartialEq)]
pub struct BaselineOptions {
    /// The window (s), centred on the candidate key-frame.
    pub window: f64,
    /// Significance level of the F-test.
    pub alpha: f64,
    /// Fewest steps on each side of the candidate.
    pub min_side_steps: usize,
}

impl Default for BaselineOptions {
    fn default() -> Self {
        BaselineOptions { window: 0.46, alpha: 0.05, min_side_steps: 3 }
    }
}

/// C(a, b): the least-squares arc-length residual of the best model fit to samples a..=b.
pub fn segment_cost(model: &SpeedModel, times: &[f64], w: &[f64], a: usize, b: usize) -> f64 {
    if b <= a + 1 {
        return 0.0;
    }
    let length = w[b] - w[a];
    if length <= 0.0 {
        return w[a + 1..b].iter().map(|x| (x - w[a]).powi(2)).sum();
    }
    if model.spacing == Spacing::Calibrated {
        let family = Family::of(model);
        let grid = family.on_grid(model, &times[a..=b]);
        return family_cost_fixed_ends(&family, &grid, &w[a..=b]);
    }
    let polys = model_fraction_polys(model, &times[a..=b]);
    let interior: Vec<Vec<f64>> =
        polys[1..polys.len() - 1].iter().map(|p| p.iter().map(|c| c * length).collect()).collect();
    let y: Vec<f64> = w[a + 1..b].iter().map(|x| x - w[a]).collect();
    let rss = rss_poly(&y, &interior, |_| 1.0);
    let (lo, hi) = model.positive_range;
    minimize_poly(&rss, lo, hi).1.max(0.0)
}

/// C(a, b) with the subsequence's start arc length and length free (fitted by least squares
/// with Δ), every sample a..=b counted: min over Δ, α, L ≥ 0 of Σ (w_i - α - L ẇ_i(Δ))². With
/// the key-frames' own arc lengths fitted rather than taken as measured, noise at a key-frame
/// sample does not tilt the whole fit.
pub fn segment_cost_free(model: &SpeedModel, times: &[f64], w: &[f64], a: usize, b: usize) -> f64 {
    if b <= a + 1 {
        return 0.0;
    }
    if model.spacing == Spacing::Calibrated {
        let family = Family::of(model);
        let grid = family.on_grid(model, &times[a..=b]);
        return family_cost(&family, &grid, &w[a..=b], &mut Vec::new());
    }
    let polys = model_fraction_polys(model, &times[a..=b]);
    cost_with_polys(&w[a..=b], &polys, model.positive_range)
}

/// A family's uniform grids by segment length (samples).
type FamilyGrids = Vec<Option<Arc<FamilyGrid>>>;

/// Most coefficients (K + 1) of a family [`family_cost`] works with on the stack.
const MAX_FAMILY_COEFS: usize = 17;

/// [`segment_cost_free`] in the calibrated spacing: the fractions are a(p) · r_i on `grid`
/// ([`crate::model::family`]), so with P(p) = a(p) · Σ (w_i - w̄)(r_i - r̄) and
/// Q(p) = a(p)ᵀ G a(p) (G = Σ (r_i - r̄)(r_i - r̄)ᵀ) the cost is min over p of Σ (w_i - w̄)² - P²/Q (P ≤ 0: no length).
///
/// Method: P/√Q = â(p) · Σ (w_i - w̄)(r_i - r̄) with â = a/√Q tabulated per grid at the range's
/// ends and inner nodes ([`FamilyGrid::scan`]): a coarse scan of every [`SCAN_STRIDE`]-th of
/// those, a fine one of the candidates within the stride of the best, then [`REFINE_STEPS`]
/// parabolic steps on the interpolated cost from the best and its neighbours (between nodes
/// a(p) is Σ_m l_m a(p_m), so P is Σ_m l_m P(p_m) and Q is Σ_mn l_m l_n of the grid's node
/// pairs). Accuracy: within 1e-6 of a step² of the cost's minimum over the range (tested
/// against brute force; the default noise floor's variance is 4e-4 of a step²). It assumes
/// the cost's minimum over p lies within a stride of the coarse scan's best (a dip narrower than
/// 4 nodes, 0.08 in p, would be missed). Measured on a 2,400-sample smooth channel: ~0.5 µs
/// a segment where scanning every node and Brent's method took ~1.5.
fn family_cost(family: &Family, grid: &FamilyGrid, ws: &[f64], scratch: &mut Vec<f64>) -> f64 {
    match grid.coefs {
        9 => family_cost_sized::<9>(family, grid, ws, scratch),
        _ => family_cost_sized::<MAX_FAMILY_COEFS>(family, grid, ws, scratch),
    }
}

/// [`family_cost`] on arrays of C ≥ `grid.coefs` (C = the built-in table's 9: unrolled).
fn family_cost_sized<const C: usize>(family: &Family, grid: &FamilyGrid, ws: &[f64], scratch: &mut Vec<f64>) -> f64 {
    let n = ws.len() as f64;
    let mean_w = ws.iter().sum::<f64>() / n;
    let sww: f64 = ws.iter().map(|x| (x - mean_w).powi(2)).sum();
    if ws.len() <= 2 || sww <= 0.0 {
        return 0.0;
    }
    let c = grid.coefs;
    let mut pp = [0.0; C];
    for (x, g) in ws.iter().zip(grid.centered.chunks_exact(c)) {
        let d = x - mean_w;
        for (p, g) in pp.iter_mut().zip(g) {
            *p += d * g;
        }
    }
    let node_rss = |x: f64| if x <= 0.0 { sww } else { (sww - x * x).max(0.0) };
    // the scan's candidates: i = 0 the range's low end, 1..=m the inner nodes, m + 1 the high end
    let (lo, hi) = grid.range;
    let (first, m) = (grid.nodes.start, grid.nodes.len());
    let x = |i: usize| match i {
        0 => lo,
        i if i <= m => family.nodes()[first + i - 1],
        _ => hi,
    };
    // coarse: every SCAN_STRIDE-th candidate and the last
    let (mut bi, mut bv) = (0, f64::INFINITY);
    scan_into(&grid.coarse, grid.coarse_at.len(), 0..grid.coarse_at.len(), &pp[..c], scratch);
    for (&i, &v) in grid.coarse_at.iter().zip(scratch.iter()) {
        let v = node_rss(v);
        if v < bv {
            (bi, bv) = (i, v);
        }
    }
    // fine: the candidates within SCAN_STRIDE of the best
    let window = bi.saturating_sub(SCAN_STRIDE - 1)..(bi + SCAN_STRIDE).min(m + 2);
    let from = window.start;
    scan_into(&grid.scan, m + 2, window, &pp[..c], scratch);
    for (i, &v) in scratch.iter().enumerate().map(|(k, v)| (from + k, v)) {
        let v = node_rss(v);
        if v < bv || v == bv && i < bi {
            (bi, bv) = (i, v);
        }
    }
    if m == 0 {
        return bv;
    }
    // three candidates around the best (it and its neighbours, or the three at an end)
    let mid = bi.clamp(1, m);
    let scan_at = |i: usize| (0..c).map(|k| pp[k] * grid.scan[k * (m + 2) + i]).sum::<f64>();
    let around = [mid - 1, mid, mid + 1].map(|i| (x(i), node_rss(scan_at(i))));
    // P at the nodes the refinement interpolates from (those near the best), each computed once
    let base = (first + mid).saturating_sub(8);
    let mut p_near = [f64::NAN; 16];
    let mut p_at_node = |j: usize| {
        let direct = || pp[0] + dot(family.weights_at_node(j), &pp[1..c]);
        match p_near.get_mut(j.wrapping_sub(base)) {
            Some(v) if v.is_nan() => *v = direct(),
            Some(_) => {}
            None => return direct(),
        }
        p_near[j - base]
    };
    let at = |p: f64| {
        let (i0, l) = family.interpolation(p);
        let pairs = &grid.q_pairs[i0 - grid.span.start..i0 - grid.span.start + 4];
        let mut big_p = 0.0;
        let mut q = 0.0;
        for m in 0..4 {
            big_p += l[m] * p_at_node(i0 + m);
            q += l[m] * l[m] * pairs[m][0];
            for k in m + 1..4 {
                q += 2.0 * l[m] * l[k] * pairs[m][k - m];
            }
        }
        if big_p <= 0.0 || q <= 0.0 {
            sww
        } else {
            (sww - big_p * big_p / q).max(0.0)
        }
    };
    bv.min(parabolic_min(at, around, REFINE_STEPS))
}

/// `out` = P/√Q at the candidates `run` of a coefficient-major direction table of `len`
/// candidates ([`FamilyGrid::scan`]): one axpy per coefficient.
fn scan_into(table: &[f64], len: usize, run: std::ops::Range<usize>, pp: &[f64], out: &mut Vec<f64>) {
    out.clear();
    out.extend(table[run.clone()].iter().map(|d| pp[0] * d));
    for (k, &pk) in pp.iter().enumerate().skip(1) {
        let row = &table[k * len + run.start..k * len + run.end];
        for (o, d) in out.iter_mut().zip(row) {
            *o += pk * d;
        }
    }
}

/// x · y over `x`'s length.
fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

/// Steps of [`parabolic_min`] after [`family_cost`]'s scan of the nodes: 2 leave up to 2.9e-4
/// of a step² where the minimum sits at a kink of the family, 5 leave 1.7e-7 (the test's cases).
const REFINE_STEPS: usize = 5;

/// Successive parabolic interpolation: from three points (x ascending, `(x, f(x))`) around a
/// minimum, `steps` times the vertex of the parabola through the best bracketing three
/// (clamped to their span) is evaluated; the least value seen. Near a smooth minimum each step
/// roughly squares the error; it never returns more than the least of `pts`.
fn parabolic_min(mut f: impl FnMut(f64) -> f64, mut pts: [(f64, f64); 3], steps: usize) -> f64 {
    let mut best = pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    for _ in 0..steps {
        let [(a, fa), (b, fb), (c, fc)] = pts;
        let num = (b - a).powi(2) * (fb - fc) - (b - c).powi(2) * (fb - fa);
        let den = (b - a) * (fb - fc) - (b - c) * (fb - fa);
        if den == 0.0 || !(num / den).is_finite() {
            break;
        }
        let u = (b - 0.5 * num / den).clamp(a, c);
        if u == a || u == b || u == c {
            break;
        }
        let fu = f(u);
        best = best.min(fu);
        pts = match (u < b, fu < fb) {
            (true, true) => [(a, fa), (u, fu), (b, fb)],
            (true, false) => [(u, fu), (b, fb), (c, fc)],
            (false, true) => [(b, fb), (u, fu), (c, fc)],
            (false, false) => [(a, fa), (b, fb), (u, fu)],
        };
    }
    best
}

/// [`segment_cost`] in the calibrated spacing: the key-frames' arc lengths fixed, min over p of
/// Σ_{a<i<b} (w_i - w_a - L a(p) · r_i)².
fn family_cost_fixed_ends(family: &Family, grid: &FamilyGrid, ws: &[f64]) -> f64 {
    let (c, n) = (grid.coefs, ws.len());
    let length = ws[n - 1] - ws[0];
    let rss = |a: &[f64]| -> f64 {
        (1..n - 1)
            .map(|i| {
                let f: f64 = a.iter().zip(&grid.rows[i * c..(i + 1) * c]).map(|(a, r)| a * r).sum();
                (ws[i] - ws[0] - length * f).powi(2)
            })
            .sum()
    };
    let at = |p: f64| {
        let mut a = [1.0; MAX_FAMILY_COEFS];
        family.weights_at(p, &mut a[1..c]);
        rss(&a[..c])
    };
    let at_node = |j: usize| {
        let mut a = [1.0; MAX_FAMILY_COEFS];
        a[1..c].copy_from_slice(family.weights_at_node(j));
        rss(&a[..c])
    };
    min_over_family(family, grid, at_node, at).max(0.0)
}

/// min over p in `grid`'s range of the cost: the best of the range's ends and the nodes inside
/// it (`at_node`), refined by Brent's method (`at`) between that point's neighbours.
fn min_over_family(family: &Family, grid: &FamilyGrid, at_node: impl Fn(usize) -> f64, at: impl Fn(f64) -> f64) -> f64 {
    let (lo, hi) = grid.range;
    let p = family.nodes();
    let x = |i: usize| match i {
        0 => lo,
        i if i <= grid.nodes.len() => p[grid.nodes.start + i - 1],
        _ => hi,
    };
    let last = grid.nodes.len() + 1;
    let (mut bi, mut bv) = (0, at(lo));
    for i in 1..=last {
        let v = if i < last { at_node(grid.nodes.start + i - 1) } else { at(hi) };
        if v < bv {
            (bi, bv) = (i, v);
        }
    }
    // 1e-5 in p: the cost's curvature in p is at most ~1e4 L² on 240 samples, so its value is
    // then within 1e-6 L² of the minimum's
    let (_, v) = brent_min(&at, x(bi.saturating_sub(1)), x((bi + 1).min(last)), 1e-5);
    bv.min(v)
}

/// The minimum of `f` on [a, b] by Brent's method (golden section with parabolic steps, as in
/// Numerical Recipes' `brent`), to `tol` in x: (x, f(x)).
fn brent_min(mut f: impl FnMut(f64) -> f64, mut a: f64, mut b: f64, tol: f64) -> (f64, f64) {
    const CGOLD: f64 = 0.381_966_011_250_105;
    let mut x = a + CGOLD * (b - a);
    let (mut w, mut v) = (x, x);
    let mut fx = f(x);
    let (mut fw, mut fv) = (fx, fx);
    let (mut d, mut e) = (0.0f64, 0.0f64);
    for _ in 0..100 {
        let xm = 0.5 * (a + b);
        let tol1 = tol + 1e-12 * x.abs();
        let tol2 = 2.0 * tol1;
        if (x - xm).abs() <= tol2 - 0.5 * (b - a) {
            break;
        }
        let mut parabolic = false;
        if e.abs() > tol1 {
            let r = (x - w) * (fx - fv);
            let q0 = (x - v) * (fx - fw);
            let mut p = (x - v) * q0 - (x - w) * r;
            let mut q = 2.0 * (q0 - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            let etemp = e;
            e = d;
            if p.abs() < (0.5 * q * etemp).abs() && p > q * (a - x) && p < q * (b - x) {
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = tol1.copysign(xm - x);
                }
                parabolic = true;
            }
        }
        if !parabolic {
            e = if x >= xm { a - x } else { b - x };
            d = CGOLD * e;
        }
        let u = if d.abs() >= tol1 { x + d } else { x + tol1.copysign(d) };
        let fu = f(u);
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, fv) = (w, fw);
            (w, fw) = (x, fx);
            (x, fx) = (u, fu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, fv) = (w, fw);
                (w, fw) = (u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    (x, fx)
}

/// [`segment_cost_free`] for the arc lengths `ws` of a segment whose model fractions (as
/// polynomials in Δ) are `polys`.
fn cost_with_polys(ws: &[f64], polys: &[Poly], (lo, hi): (f64, f64)) -> f64 {
    let n = ws.len() as f64;
    let mean_w = ws.iter().sum::<f64>() / n;
    let sww: f64 = ws.iter().map(|x| (x - mean_w).powi(2)).sum();
    if ws.len() <= 2 || sww <= 0.0 {
        return 0.0;
    }
    let deg = polys.iter().map(Vec::len).max().unwrap();
    let mut mean_f = vec![0.0; deg];
    for p in polys {
        for (m, c) in mean_f.iter_mut().zip(p) {
            *m += c / n;
        }
    }
    // P(Δ) = Σ (w_i - w̄)(f_i - f̄),  Q(Δ) = Σ (f_i - f̄)²
    let mut pp = vec![0.0; deg];
    let mut qq = vec![0.0; 2 * deg - 1];
    let mut g = vec![0.0; deg];
    for (x, p) in ws.iter().zip(polys) {
        for k in 0..deg {
            g[k] = p.get(k).copied().unwrap_or(0.0) - mean_f[k];
            pp[k] += (x - mean_w) * g[k];
        }
        for i in 0..deg {
            for j in 0..deg {
                qq[i + j] += g[i] * g[j];
            }
        }
    }
    let rss = |d: f64| {
        let (p, q) = (eval_poly(&pp, d), eval_poly(&qq, d));
        if p <= 0.0 || q <= 0.0 {
            sww
        } else {
            (sww - p * p / q).max(0.0)
        }
    };
    min_over_range(rss, lo, hi)
}

/// min over Δ in [lo, hi] of `rss`: the best of a 25-point grid, refined by 30 golden-section
/// steps in the two cells around it.
fn min_over_range(rss: impl Fn(f64) -> f64, lo: f64, hi: f64) -> f64 {
    min_over_range_with(|i| rss(grid_point(lo, hi, i)), &rss, lo, hi)
}

/// Points of [`min_over_range`]'s grid.
const GRID_STEPS: usize = 24;

/// Grid point `i` of [`min_over_range`] on [lo, hi].
fn grid_point(lo: f64, hi: f64, i: usize) -> f64 {
    let h = (hi - lo) / GRID_STEPS as f64;
    lo + h * i as f64
}

/// [`min_over_range`], with `rss_at_grid(i)` giving (the same bits as) `rss(grid_point(lo, hi, i))`.
fn min_over_range_with(rss_at_grid: impl Fn(usize) -> f64, rss: impl Fn(f64) -> f64, lo: f64, hi: f64) -> f64 {
    let h = (hi - lo) / GRID_STEPS as f64;
    let (mut bi, mut bv) = (0, f64::INFINITY);
    for i in 0..=GRID_STEPS {
        let v = rss_at_grid(i);
        if v < bv {
            (bi, bv) = (i, v);
        }
    }
    // golden-section search in the two cells around the best grid point
    let (mut x0, mut x1) = (lo + h * bi.saturating_sub(1) as f64, (lo + h * (bi + 1) as f64).min(hi));
    let r = 0.5 * (5f64.sqrt() - 1.0);
    // each step keeps one of its two points (c becomes the next d, or d the next c) and its
    // value: one new evaluation per step
    let (mut c, mut d) = (x1 - r * (x1 - x0), x0 + r * (x1 - x0));
    let (mut fc, mut fd) = (rss(c), rss(d));
    for _ in 0..30 {
        if fc < fd {
            (x1, d, fd) = (d, c, fc);
            c = x1 - r * (x1 - x0);
            fc = rss(c);
        } else {
            (x0, c, fc) = (c, d, fd);
            d = x0 + r * (x1 - x0);
            fd = rss(d);
        }
    }
    bv.min(rss(0.5 * (x0 + x1)))
}

mod front;

/// The noise SD of arc lengths `w` at `times`: each sample against a cubic fitted by least
/// squares to the 7 samples around it (5 or fewer at the ends), residuals standardized by their
/// leverage, 1.4826 × their median absolute value. 0 with fewer than 6 samples. On an even grid
/// the inner samples' fits are one weighted sum ([`front::noise_weights`]) and the median is
/// selected, not sorted: O(n), measured ~23 µs for 2,400 samples at 24/s (310 µs with a 4×4
/// inverse per sample and a sort; `cargo bench --bench core -- "detect front end"`).
pub fn noise_sigma(times: &[f64], w: &[f64]) -> f64 {
    let n = times.len();
    if n < 6 {
        return 0.0;
    }
    let even = front::even_step(times).map(|_| front::noise_weights());
    let mut r = Vec::with_capacity(n);
    for c in 0..n {
        match even {
            Some((h, scale)) if c >= 3 && c + 3 < n => {
                let window = &w[c - 3..=c + 3];
                r.push(window.iter().zip(h).map(|(x, k)| k * (x - w[c])).sum::<f64>().abs() * scale);
            }
            _ => r.extend(noise_residual(times, w, c)),
        }
    }
    if r.is_empty() {
        return 0.0;
    }
    robust_sd(&mut r)
}

/// The SD of normal values whose absolute values are `r`: 1.4826 × their median (the upper one
/// of an even count), by selection: the value a sort finds, in O(n).
fn robust_sd(r: &mut [f64]) -> f64 {
    let mid = r.len() / 2;
    1.4826 * *r.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// [`noise_sigma`]'s standardized residual of sample c (n ≥ 6), by the normal equations; none
/// where the fit is degenerate.
fn noise_residual(times: &[f64], w: &[f64], c: usize) -> Option<f64> {
    let n = times.len();
    let half = 3usize;
    let a = c.saturating_sub(half).min(n.saturating_sub(2 * half + 1));
    let b = (a + 2 * half).min(n - 1);
    if b - a < 5 {
        return None;
    }
    let scale = (times[b] - times[a]).max(1e-12) / 2.0;
    let mid = 0.5 * (times[a] + times[b]);
    let row = |i: usize| {
        let x = (times[i] - mid) / scale;
        DVec4::new(1.0, x, x * x, x * x * x)
    };
    let mut ata = DMat4::ZERO;
    let mut aty = DVec4::ZERO;
    for i in a..=b {
        let v = row(i);
        ata += DMat4::from_cols(v * v.x, v * v.y, v * v.z, v * v.w);
        aty += v * (w[i] - w[c]);
    }
    if ata.determinant().abs() < 1e-12 {
        return None;
    }
    let inv = ata.inverse();
    let coef = inv * aty;
    let v = row(c);
    let leverage = v.dot(inv * v);
    if leverage >= 1.0 - 1e-9 {
        return None;
    }
    Some((-coef.dot(v)).abs() / (1.0 - leverage).sqrt())
}

/// |Δ³x|, |Δ³y|, |Δ³z| of each 4 consecutive positions.
fn abs_third_differences(positions: &[DVec3]) -> Vec<f64> {
    positions
        .windows(4)
        .flat_map(|p| {
            let v = p[3] - 3.0 * p[2] + 3.0 * p[1] - p[0];
            [v.x.abs(), v.y.abs(), v.z.abs()]
        })
        .collect()
}

/// The SD of independent noise on the coordinates of `positions` (evenly sampled): 1.4826 × the
/// median absolute third difference over √20, pooled over x, y and z. Third differences cancel
/// smooth motion (up to its jerk) and the median ignores the few that straddle a key-frame.
/// The median by selection (the value a sort finds): ~23 µs for 2,400 samples, 110 µs sorted.
pub fn position_noise(positions: &[DVec3]) -> f64 {
    let mut d = abs_third_differences(positions);
    if d.is_empty() {
        return 0.0;
    }
    robust_sd(&mut d) / 20f64.sqrt()
}

/// Arc lengths through noisy positions with the noise's bias removed from each step: position
/// noise of SD σ lengthens a step d to about √(d² + 6σ²) on average, so each step counts as
/// √(max(|Δp|² - 6σ², 0)).
pub fn debiased_arclen(positions: &[DVec3], sigma: f64) -> Vec<f64> {
    let mut w = Vec::with_capacity(positions.len());
    let mut acc = 0.0;
    for (i, p) in positions.iter().enumerate() {
        if i > 0 {
            acc += (p.distance_squared(positions[i - 1]) - 6.0 * sigma * sigma).max(0.0).sqrt();
        }
        w.push(acc);
    }
    w
}

/// Arc lengths of noisy positions measured along a smoothed path: the path is the polyline
/// through local quadratic fits (in time, over 7 samples) of the positions, and each position
/// counts at the arc length of its nearest point on that path (searched near its own sample).
/// Noise across the path then no longer lengthens the motion, and noise along it stays
/// independent from sample to sample (chord lengths would add it up). Without noise this is
/// the chord length of the positions. On an even grid the inner fits are one weighted sum
/// ([`front::smoothing_weights`]); O(n) either way. Measured ~130 µs for 2,400 samples at
/// 24/s, most of it the nearest-point search, 6 segments per sample (270 µs with a 3×3 inverse
/// per sample).
pub fn projected_arclen(times: &[f64], positions: &[DVec3], sigma: f64) -> Vec<f64> {
    let weights = front::even_step(times).map(|_| front::smoothing_weights());
    projected_arclen_by(times, positions, sigma, weights)
}

/// [`projected_arclen`] with the inner samples' smoothing `weights` (an even grid's), else
/// each sample's fit by its normal equations.
fn projected_arclen_by(times: &[f64], positions: &[DVec3], sigma: f64, weights: Option<[f64; 7]>) -> Vec<f64> {
    let n = positions.len();
    if sigma <= 0.0 || n < 8 {
        return super::Samples::from_positions(times.to_vec(), positions.to_vec()).arclen;
    }
    let smooth: Vec<DVec3> = (0..n)
        .map(|c| match weights {
            Some(k) if c >= 3 && c + 3 < n => positions[c - 3..=c + 3].iter().zip(k).map(|(p, k)| *p * k).sum(),
            _ => smooth_at(times, positions, c),
        })
        .collect();
    // each segment's start, vector, squared length, length and start arc length once (not
    // once per nearby sample)
    let mut segments: Vec<Segment> = Vec::with_capacity(n - 1);
    let mut at = 0.0;
    for p in smooth.windows(2) {
        let ab = p[1] - p[0];
        let len2 = ab.length_squared();
        let len = len2.sqrt();
        segments.push(Segment { a: p[0], ab, len2, len, at });
        at += len;
    }
    positions
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            // the last sample's default is the path's end
            let mut best = (f64::INFINITY, if i + 1 < n { segments[i].at } else { at });
            for s in &segments[i.saturating_sub(3)..(i + 3).min(n - 1)] {
                let u = if s.len2 > 0.0 { ((p - s.a).dot(s.ab) / s.len2).clamp(0.0, 1.0) } else { 0.0 };
                let d = (s.a + s.ab * u).distance_squared(p);
                // the first nearest segment
                if d < best.0 {
                    best = (d, s.at + u * s.len);
                }
            }
            best.1
        })
        .collect()
}

/// A segment of [`projected_arclen`]'s smoothed path: its start, vector, squared length,
/// length and the arc length at its start.
#[derive(Clone, Copy)]
struct Segment {
    a: DVec3,
    ab: DVec3,
    len2: f64,
    len: f64,
    at: f64,
}

/// [`projected_arclen`]'s quadratic through the 7 positions around sample c (n ≥ 7), at c, by
/// its normal equations.
fn smooth_at(times: &[f64], positions: &[DVec3], c: usize) -> DVec3 {
    let n = positions.len();
    let a = c.saturating_sub(3).min(n - 7);
    let b = a + 6;
    let scale = (times[b] - times[a]).max(1e-12) / 2.0;
    let mid = 0.5 * (times[a] + times[b]);
    let (mut s0, mut s1, mut s2, mut s3, mut s4) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let (mut y0, mut y1, mut y2) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
    for i in a..=b {
        let x = (times[i] - mid) / scale;
        s0 += 1.0;
        s1 += x;
        s2 += x * x;
        s3 += x * x * x;
        s4 += x * x * x * x;
        y0 += positions[i];
        y1 += positions[i] * x;
        y2 += positions[i] * x * x;
    }
    let m = glam::DMat3::from_cols_array(&[s0, s1, s2, s1, s2, s3, s2, s3, s4]).inverse();
    let x = (times[c] - mid) / scale;
    let coef = |k: usize| y0 * m.col(0)[k] + y1 * m.col(1)[k] + y2 * m.col(2)[k];
    coef(0) + coef(1) * x + coef(2) * x * x
}

/// The speed key-frames of sampled positions: [`detect_keys_with_noise`] on their arc lengths
/// along a smoothed path ([`projected_arclen`]) when they are noisy, with the noise SD measured
/// on the positions ([`position_noise`]).
pub fn detect_keys_in_positions(
    times: &[f64],
    positions: &[DVec3],
    model: &SpeedModel,
    opts: &DetectOptions,
) -> Vec<usize> {
    let sigma = position_noise(positions);
    let w = projected_arclen(times, positions, sigma);
    detect_keys_with_noise(times, &w, sigma, model, opts)
}

/// The speed key-frames of the samples: indices into `times`, the first and last included.
pub fn detect_keys(times: &[f64], w: &[f64], model: &SpeedModel, opts: &DetectOptions) -> Vec<usize> {
    detect_keys_with_noise(times, w, noise_sigma(times, w), model, opts)
}

/// [`detect_keys`] with the noise SD σ of the arc lengths given (see the module doc for β).
pub fn detect_keys_with_noise(
    times: &[f64],
    w: &[f64],
    sigma: f64,
    model: &SpeedModel,
    opts: &DetectOptions,
) -> Vec<usize> {
    let n = times.len();
    assert_eq!(n, w.len());
    if n < 2 {
        return (0..n).collect();
    }
    let last = n - 1;
    let total = w[last] - w[0];
    if total <= 0.0 || last < 2 * opts.min_steps {
        return vec![0, last];
    }
    let floor = opts.floor * total / last as f64;
    let var = sigma * sigma + floor * floor;
    let beta = opts.penalty * var * (n as f64).ln();
    // the length term by number of steps
    let by_steps: Vec<f64> =
        (0..n).map(|k| if k == 0 { 0.0 } else { opts.length_penalty * var * (last as f64 / k as f64).ln() }).collect();
    let mut fractions = FractionCache::new(times);
    let mut dp = Partition { times, w, model, opts, beta, by_steps: &by_steps, fractions: &mut fractions };
    let keys = if opts.exhaustive {
        dp.optimal(&(0..n).collect::<Vec<_>>(), None)
    } else {
        let candidates = key_candidates(times, w, var, opts);
        dp.optimal(&candidates, None).map(|first| {
            dp.fractions.remember();
            let (around, band) = band_around(&first, BAND, n);
            dp.optimal(&around, Some(&band)).unwrap_or(first)
        })
    };
    let Some(mut keys) = keys else {
        return vec![0, last];
    };
    if opts.window > 0 {
        relocate(times, w, var, &by_steps, model, opts, &mut fractions, &mut keys);
    }
    keys
}

/// A start is dropped once its total exceeds the best by this many β (module doc, **Search**).
const PELT_MARGIN: f64 = 1000.0;

/// Half-width (samples) of the band the second pass searches around each key-frame of the first.
const BAND: usize = 2;

/// The samples within `half` of each of `keys` (ascending) and, for each, the index of the key
/// it is near (the first one, where two bands meet; `usize::MAX` for the other samples).
fn band_around(keys: &[usize], half: usize, n: usize) -> (Vec<usize>, Vec<usize>) {
    let mut around = Vec::new();
    let mut near = vec![usize::MAX; n];
    for (j, &k) in keys.iter().enumerate() {
        let (lo, hi) = (k.saturating_sub(half), (k + half).min(n - 1));
        for (x, slot) in (lo..=hi).zip(&mut near[lo..=hi]) {
            if *slot == usize::MAX {
                *slot = j;
                around.push(x);
            }
        }
    }
    (around, near)
}

/// The dynamic program of [`detect_keys_with_noise`] over one trajectory.
struct Partition<'a> {
    times: &'a [f64],
    w: &'a [f64],
    model: &'a SpeedModel,
    opts: &'a DetectOptions,
    beta: f64,
    by_steps: &'a [f64],
    fractions: &'a mut FractionCache,
}

impl Partition<'_> {
    /// The segmentation minimizing Σ (C' + β + length term) whose key-frames are among
    /// `positions` (ascending, the first and last samples included): `None` when no
    /// segmentation meets the duration limits. With `band` (the first pass's key each position
    /// is near, [`band_around`]), a subsequence spans at most two of those bands: it may move
    /// a key-frame within its band or drop one, not reach further.
    fn optimal(&mut self, positions: &[usize], band: Option<&[usize]>) -> Option<Vec<usize>> {
        let (times, opts) = (self.times, self.opts);
        let n = times.len();
        let last = n - 1;
        // best[b]: the least penalized cost of samples 0..=b ending with a key-frame at b
        let mut best = vec![f64::INFINITY; n];
        let mut from = vec![usize::MAX; n];
        best[0] = 0.0;
        // the starts still in play, ascending: those within `max_duration` of b
        let mut starts: Vec<usize> = vec![0];
        // candidates for the key-frame before b, by their cost-free total: C ≥ 0 and rounding is
        // monotone, so once that total is no better than best[b] no later candidate can win, and
        // their costs are not computed; equal totals go to the latest a (the first one a scan from
        // b back would have kept)
        let mut candidates: Vec<(f64, usize)> = Vec::new();
        // the starts tried for b with their totals without β: those too far above best[b] are
        // dropped (PELT_MARGIN)
        let mut spent: Vec<(usize, f64)> = Vec::new();
        for &b in &positions[1..] {
            if b < opts.min_steps {
                starts.push(b);
                continue;
            }
            // a start more than max_duration before b is out of reach of every later b too (the
            // latest start, b - min_steps, is always in reach, as in a scan from b back)
            starts.retain(|&a| a + opts.min_steps >= b || times[b] - times[a] <= opts.max_duration + 1e-9);
            if let Some(near) = band {
                starts.retain(|&a| near[a] + 2 >= near[b]);
            }
            candidates.clear();
            for &a in starts.iter().take_while(|&&a| a + opts.min_steps <= b) {
                let long_enough = times[b] - times[a] >= opts.min_duration - 1e-9 || a == 0 && b == last;
                if best[a].is_finite() && long_enough {
                    candidates.push((best[a] + self.beta + self.by_steps[b - a], a));
                }
            }
            candidates.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(y.1.cmp(&x.1)));
            for &(bound, a) in &candidates {
                if bound > best[b] || bound == best[b] && a < from[b] {
                    break;
                }
                let cost = self.fractions.cost(self.model, times, self.w, a, b);
                let c = best[a] + cost + self.beta + self.by_steps[b - a];
                if c < best[b] || c == best[b] && a > from[b] {
                    best[b] = c;
                    from[b] = a;
                }
                spent.push((a, best[a] + cost));
            }
            let limit = best[b] + PELT_MARGIN * self.beta;
            spent.retain(|&(_, total)| total > limit);
            if !spent.is_empty() {
                starts.retain(|a| !spent.iter().any(|(x, _)| x == a));
                spent.clear();
            }
            starts.push(b);
        }
        if !best[last].is_finite() {
            return None;
        }
        let mut keys = vec![last];
        let mut b = last;
        while b > 0 {
            b = from[b];
            keys.push(b);
        }
        keys.reverse();
        Some(keys)
    }
}

/// The samples [`detect_keys_with_noise`] tries as key-frames when it does not search them all:
/// the first and the last; each local maximum above 2σ² (over ± ~0.06 s) of the change
/// score ([`change_scores`]), the likelihood-ratio statistic of a break at the sample against one
/// smooth piece through the window around it; and, where those leave a gap of more than
/// ~0.25 s, evenly spaced fillers, so that no subsequence the model could fit is out of reach.
/// Inner key-frames are then placed by [`relocate`] among every sample within `reach`.
pub fn key_candidates(times: &[f64], w: &[f64], var: f64, opts: &DetectOptions) -> Vec<usize> {
    key_candidates_by(times, w, var, opts, change_scores)
}

/// [`key_candidates`] with the change scores from `change_scores` (times, w, h).
fn key_candidates_by(
    times: &[f64],
    w: &[f64],
    var: f64,
    opts: &DetectOptions,
    change_scores: impl Fn(&[f64], &[f64], usize) -> Vec<f64>,
) -> Vec<usize> {
    let n = times.len();
    let last = n - 1;
    let rate = last as f64 / (times[last] - times[0]).max(1e-12);
    let half = ((0.2 * rate).round() as usize).max(3);
    let radius = ((0.06 * rate).round() as usize).max(1);
    let gap = ((0.25 * rate).round() as usize).max(2 * opts.min_steps).max(2);
    let scores = change_scores(times, w, half);
    let threshold = 2.0 * var;
    let mut keys = vec![0];
    let push = |keys: &mut Vec<usize>, k: usize| {
        let prev = *keys.last().expect("starts with 0");
        if k > prev {
            let fill = (k - prev - 1) / gap;
            for j in 1..=fill {
                keys.push(prev + j * (k - prev) / (fill + 1));
            }
            keys.push(k);
        }
    };
    for c in 1..last {
        let lo = c.saturating_sub(radius);
        let hi = (c + radius).min(last);
        let s = scores[c];
        let is_peak = s > threshold && (lo..=hi).all(|k| k == c || scores[k] < s || scores[k] == s && k > c);
        if is_peak {
            push(&mut keys, c);
        }
    }
    push(&mut keys, last);
    keys
}

/// The change score of each sample c: RSS(one cubic in t through samples c - h..=c + h) -
/// RSS(a quadratic through c - h..=c) - RSS(a quadratic through c..=c + h), in the arc
/// lengths w. A key-frame breaks the speed or its slope, which one smooth piece cannot follow
/// and two can; without one the statistic is about σ² χ²(2). 0 where the window does not fit.
/// O(n h): each fit from its window's moments in local coordinates, or on an even grid by
/// projections on orthonormal polynomials of the window's shape, each quadratic once
/// ([`front::change_scores_even`]: ~5 multiply-adds per window sample, not ~25). Measured:
/// [`key_candidates`] ~70 µs for 2,400 samples at 24/s (h = 5), 520 µs by normal equations.
pub fn change_scores(times: &[f64], w: &[f64], h: usize) -> Vec<f64> {
    let n = times.len();
    if n < 2 * h + 1 {
        return vec![0.0; n];
    }
    match front::even_step(times) {
        Some(_) => front::change_scores_even(w, h),
        None => change_scores_general(times, w, h),
    }
}

/// [`change_scores`] by the normal equations of each fit (n ≥ 2h + 1).
fn change_scores_general(times: &[f64], w: &[f64], h: usize) -> Vec<f64> {
    let n = times.len();
    let mut out = vec![0.0; n];
    for c in h..n - h {
        let scale = (times[c + h] - times[c - h]).max(1e-12) / 2.0;
        let x = |i: usize| (times[i] - times[c]) / scale;
        let one = poly_rss::<4>(c - h..=c + h, &x, w, w[c]);
        let left = poly_rss::<3>(c - h..=c, &x, w, w[c]);
        let right = poly_rss::<3>(c..=c + h, &x, w, w[c]);
        out[c] = (one - left - right).max(0.0);
    }
    out
}

/// RSS of the least-squares polynomial of D coefficients in x(i) through w_i - `origin`, i in
/// `range` (normal equations by Gaussian elimination; x within [-1, 1] keeps them well
/// conditioned for D ≤ 4).
fn poly_rss<const D: usize>(
    range: std::ops::RangeInclusive<usize>,
    x: &impl Fn(usize) -> f64,
    w: &[f64],
    origin: f64,
) -> f64 {
    let mut m = [[0.0; D]; D];
    let mut r = [0.0; D];
    let mut yy = 0.0;
    for i in range {
        let (xi, y) = (x(i), w[i] - origin);
        let mut p = [1.0; D];
        for k in 1..D {
            p[k] = p[k - 1] * xi;
        }
        for j in 0..D {
            r[j] += p[j] * y;
            for k in 0..D {
                m[j][k] += p[j] * p[k];
            }
        }
        yy += y * y;
    }
    // solve m c = r; RSS = yy - c · r
    let mut c = r;
    for col in 0..D {
        let piv = m[col][col];
        if piv.abs() < 1e-300 {
            return 0.0;
        }
        let pivot_row = m[col];
        for row in col + 1..D {
            let f = m[row][col] / piv;
            for (x, p) in m[row][col..].iter_mut().zip(&pivot_row[col..]) {
                *x -= f * p;
            }
            c[row] -= f * c[col];
        }
    }
    for col in (0..D).rev() {
        let mut v = c[col];
        for k in col + 1..D {
            v -= m[col][k] * c[k];
        }
        c[col] = v / m[col][col];
    }
    (yy - c.iter().zip(&r).map(|(a, b)| a * b).sum::<f64>()).max(0.0)
}

/// Moves each inner key-frame in turn, its neighbours fixed, to the centre of the window of
/// 2 `window` + 1 samples holding the most posterior probability of its position (∝
/// exp(-cost / (`temperature` σ²)) over the positions within `reach` samples, cost = the two
/// subsequences' C' and length terms).
#[allow(clippy::too_many_arguments)]
fn relocate(
    times: &[f64],
    w: &[f64],
    var: f64,
    by_steps: &[f64],
    model: &SpeedModel,
    opts: &DetectOptions,
    fractions: &mut FractionCache,
    keys: &mut [usize],
) {
    for j in 1..keys.len().saturating_sub(1) {
        let (a, c, b) = (keys[j - 1], keys[j], keys[j + 1]);
        let fits = |k: usize| {
            k >= a + opts.min_steps
                && k + opts.min_steps <= b
                && times[k] - times[a] >= opts.min_duration - 1e-9
                && times[b] - times[k] >= opts.min_duration - 1e-9
        };
        let ks: Vec<usize> = (c.saturating_sub(opts.reach)..=(c + opts.reach).min(b)).filter(|&k| fits(k)).collect();
        if ks.len() < 2 {
            continue;
        }
        let cs: Vec<f64> = ks
            .iter()
            .map(|&k| {
                fractions.cost(model, times, w, a, k)
                    + fractions.cost(model, times, w, k, b)
                    + by_steps[k - a]
                    + by_steps[b - k]
            })
            .collect();
        keys[j] = most_probable_window(&ks, &cs, opts.temperature * var, opts.window);
    }
}

/// The centre k among positions `ks` (ascending) whose window k ± `window` holds the most
/// posterior mass, the mass of position i being ∝ exp(-(cs_i - min cs) / `scale`); among windows
/// of (nearly) equal mass, the one with the least expected distance to the position.
fn most_probable_window(ks: &[usize], cs: &[f64], scale: f64, window: usize) -> usize {
    let lo = cs.iter().copied().fold(f64::INFINITY, f64::min);
    let pr: Vec<f64> = cs.iter().map(|x| (-(x - lo) / scale).exp()).collect();
    let total: f64 = pr.iter().sum();
    let mut best = (f64::NEG_INFINITY, ks[0]);
    for &k in ks {
        let mass: f64 = ks.iter().zip(&pr).filter(|(&q, _)| q.abs_diff(k) <= window).map(|(_, p)| p).sum();
        let spread: f64 = ks.iter().zip(&pr).map(|(&q, p)| p * q.abs_diff(k) as f64).sum();
        let score = (mass - 1e-3 * spread) / total;
        if score > best.0 {
            best = (score, k);
        }
    }
    best.1
}

/// The model's fractions depend only on the normalized times of a segment; on a uniform grid
/// (a baked channel) that is the number of samples alone, so they are computed once per length
/// (indexed by it), also laid out flat with a fixed number of coefficients for [`cost_fixed`].
struct FractionCache {
    uniform: bool,
    by_len: Vec<Option<Fractions>>,
    /// The calibrated spacing's family and its grids, by segment length.
    family: Option<(Arc<Family>, FamilyGrids)>,
    /// [`family_cost`]'s scratch.
    scratch: Vec<f64>,
    /// Costs already computed, by (a, b), once [`FractionCache::remember`] is called: the
    /// second pass and the placement ask for many of the same segments.
    memo: Option<std::collections::HashMap<(usize, usize), f64, std::hash::BuildHasherDefault<PairHasher>>>,
}

/// A multiplicative hash of the memo's sample indices (SipHash's resistance to chosen keys is of
/// no use here, and it cost ~5% of the detector).
#[derive(Default)]
struct PairHasher(u64);

impl std::hash::Hasher for PairHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.write_u64(u64::from(*b));
        }
    }
    fn write_usize(&mut self, x: usize) {
        self.write_u64(x as u64);
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    }
}

/// The fractions of one segment length: as polynomials, and what [`cost_fixed`] needs of them
/// that does not depend on the arc lengths, computed once (`coefs` coefficients per sample; 0
/// when the polynomials do not have that layout and [`cost_with_polys`] is used).
struct Fractions {
    polys: Vec<Poly>,
    /// g_i = f_i - f̄ per sample, `coefs` each (zero padded).
    centered: Vec<f64>,
    /// Q(Δ) = Σ (f_i - f̄)², as `2 coefs - 1` coefficients.
    qq: [f64; 2 * MAX_COEFS],
    /// Q at the points of [`min_over_range`]'s grid over `range`.
    q_at_grid: [f64; GRID_STEPS + 1],
    coefs: usize,
    /// The Δ range the cost is minimized over (the model's positive range).
    range: (f64, f64),
}

/// Most coefficients per fraction [`cost_fixed`] is instantiated for.
const MAX_COEFS: usize = 8;

impl Fractions {
    /// The fractions `polys` of one segment length, for costs over the Δ range `(lo, hi)`.
    fn new(polys: Vec<Poly>, range: (f64, f64)) -> Self {
        let coefs = polys.iter().map(Vec::len).max().unwrap_or(0);
        // zero padding is what cost_with_polys computes (a missing coefficient counts as 0)
        // when only the first polynomial (ẇ_0 = 0) is shorter: its zeros go into sums still +0
        let fixed = (1..=MAX_COEFS).contains(&coefs) && polys.iter().skip(1).all(|p| p.len() == coefs);
        let mut f = Fractions {
            polys,
            centered: Vec::new(),
            qq: [0.0; 2 * MAX_COEFS],
            q_at_grid: [0.0; GRID_STEPS + 1],
            coefs: 0,
            range,
        };
        if !fixed {
            return f;
        }
        let mut flat = vec![0.0; coefs * f.polys.len()];
        for (row, p) in flat.chunks_exact_mut(coefs).zip(&f.polys) {
            row[..p.len()].copy_from_slice(p);
        }
        // cost_with_polys's operations in its order, so its bits
        let n = f.polys.len() as f64;
        let mut mean_f = [0.0; MAX_COEFS];
        for row in flat.chunks_exact(coefs) {
            for k in 0..coefs {
                mean_f[k] += row[k] / n;
            }
        }
        for row in flat.chunks_exact_mut(coefs) {
            for k in 0..coefs {
                row[k] -= mean_f[k];
            }
            for i in 0..coefs {
                for j in 0..coefs {
                    f.qq[i + j] += row[i] * row[j];
                }
            }
        }
        let qq = &f.qq[..2 * coefs - 1];
        for (i, q) in f.q_at_grid.iter_mut().enumerate() {
            *q = eval_poly(qq, grid_point(range.0, range.1, i));
        }
        f.centered = flat;
        f.coefs = coefs;
        f
    }

    fn cost(&self, ws: &[f64]) -> f64 {
        match self.coefs {
            1 => cost_fixed::<1>(ws, self),
            2 => cost_fixed::<2>(ws, self),
            3 => cost_fixed::<3>(ws, self),
            4 => cost_fixed::<4>(ws, self),
            5 => cost_fixed::<5>(ws, self),
            6 => cost_fixed::<6>(ws, self),
            7 => cost_fixed::<7>(ws, self),
            8 => cost_fixed::<8>(ws, self),
            _ => cost_with_polys(ws, &self.polys, self.range),
        }
    }
}

impl FractionCache {
    fn new(times: &[f64]) -> Self {
        // uniform to 1/1000 of a step (f32 key times of a baked clip are): the fractions then
        // differ by far less than the noise the cost is compared against
        let uniform = front::even_step(times).is_some();
        FractionCache { uniform, by_len: Vec::new(), family: None, scratch: Vec::new(), memo: None }
    }

    /// From now on, keeps every cost it computes.
    fn remember(&mut self) {
        self.memo.get_or_insert_with(Default::default);
    }

    /// C'(a, b) ([`segment_cost_free`]).
    fn cost(&mut self, model: &SpeedModel, times: &[f64], w: &[f64], a: usize, b: usize) -> f64 {
        if let Some(&c) = self.memo.as_ref().and_then(|m| m.get(&(a, b))) {
            return c;
        }
        let c = self.compute(model, times, w, a, b);
        if let Some(m) = &mut self.memo {
            m.insert((a, b), c);
        }
        c
    }

    fn compute(&mut self, model: &SpeedModel, times: &[f64], w: &[f64], a: usize, b: usize) -> f64 {
        if !self.uniform || b <= a + 1 {
            return segment_cost_free(model, times, w, a, b);
        }
        let len = b - a + 1;
        if model.spacing == Spacing::Calibrated {
            let (family, grids) = self.family.get_or_insert_with(|| (Family::of(model), Vec::new()));
            if grids.len() <= len {
                grids.resize(len + 1, None);
            }
            let grid = grids[len].get_or_insert_with(|| family.on_uniform(model, len - 1));
            return family_cost(family, grid, &w[a..=b], &mut self.scratch);
        }
        if self.by_len.len() <= len {
            self.by_len.resize_with(len + 1, || None);
        }
        let fractions = self.by_len[len]
            .get_or_insert_with(|| Fractions::new(model_fraction_polys(model, &times[a..=b]), model.positive_range));
        fractions.cost(&w[a..=b])
    }
}

/// [`cost_with_polys`] for fractions of `D` coefficients each, with what does not depend on
/// the arc lengths `ws` taken from `fr` (computed once per segment length): the same operations
/// in the same order (so the same bits), on fixed-size arrays the compiler unrolls, without
/// allocating, minimized over `fr`'s Δ range.
fn cost_fixed<const D: usize>(ws: &[f64], fr: &Fractions) -> f64 {
    let (lo, hi) = fr.range;
    let n = ws.len() as f64;
    let mean_w = ws.iter().sum::<f64>() / n;
    let sww: f64 = ws.iter().map(|x| (x - mean_w).powi(2)).sum();
    if ws.len() <= 2 || sww <= 0.0 {
        return 0.0;
    }
    // P(Δ) = Σ (w_i - w̄)(f_i - f̄),  Q(Δ) = Σ (f_i - f̄)² (in `fr`)
    let mut pp = [0.0; D];
    for (x, g) in ws.iter().zip(fr.centered.chunks_exact(D)) {
        for k in 0..D {
            pp[k] += (x - mean_w) * g[k];
        }
    }
    let qq = &fr.qq[..2 * D - 1];
    let rss_of = |p: f64, q: f64| if p <= 0.0 || q <= 0.0 { sww } else { (sww - p * p / q).max(0.0) };
    let rss = |d: f64| rss_of(eval_poly(&pp, d), eval_poly(qq, d));
    let rss_at_grid = |i: usize| rss_of(eval_poly(&pp, grid_point(lo, hi, i)), fr.q_at_grid[i]);
    min_over_range_with(rss_at_grid, rss, lo, hi)
}

/// One F-test of the baseline scan: (F, p-value) for a key-frame at sample `c` against one
/// subsequence over samples a..=b.
pub fn f_test(model: &SpeedModel, times: &[f64], w: &[f64], a: usize, c: usize, b: usize) -> (f64, f64) {
    let df = (b - a) as f64 - 4.0;
    let one = segment_cost(model, times, w, a, b);
    let mean_step = ((w[b] - w[a]) / (b - a) as f64).max(1e-300);
    let two = (segment_cost(model, times, w, a, c) + segment_cost(model, times, w, c, b))
        .max(df * (1e-5 * mean_step).powi(2))
        .min(one);
    let f = ((one - two) / 2.0) / (two / df);
    let p = match FisherSnedecor::new(2.0, df) {
        Ok(dist) if f.is_finite() => 1.0 - dist.cdf(f),
        _ => 1.0,
    };
    (f, p)
}

/// The paper's scan (see the module doc): key-frame indices, first and last included.
pub fn detect_keys_baseline(times: &[f64], w: &[f64], model: &SpeedModel, opts: &BaselineOptions) -> Vec<usize> {
    let n = times.len();
    if n < 2 {
        return (0..n).collect();
    }
    let half = opts.window / 2.0;
    let tol = 1e-6;
    let k = opts.min_side_steps;
    let mut found: Vec<(f64, usize)> = Vec::new();
    for c in k..n.saturating_sub(k) {
        let mut a = times.partition_point(|&t| t < times[c] - half - tol);
        a = a.min(c - k);
        let mut b = times.partition_point(|&t| t <= times[c] + half + tol) - 1;
        b = b.max(c + k).min(n - 1);
        if b - c < k || w[b] <= w[a] {
            continue;
        }
        let (f, p) = f_test(model, times, w, a, c, b);
        if p < opts.alpha {
            found.push((f, c));
        }
    }
    found.sort_by(|x, y| y.0.total_cmp(&x.0));
    let mut keys: Vec<usize> = Vec::new();
    for (_, c) in found {
        if keys.iter().all(|&q| (times[q] - times[c]).abs() > half + tol) {
            keys.push(c);
        }
    }
    keys.push(0);
    keys.push(n - 1);
    keys.sort_unstable();
    keys.dedup();
    keys
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::arc_fractions;

    /// Two model subsequences of 0.5 s at 24 fps meeting at 0.5 s with a speed change.
    fn two_pieces() -> (Vec<f64>, Vec<f64>) {
        let m = SpeedModel { spacing: crate::model::Spacing::Literal, ..SpeedModel::default() };
        let t: Vec<f64> = (0..=24).map(|k| k as f64 / 24.0).collect();
        let first = arc_fractions(&m, &t[..=12], 0.3);
        let second = arc_fractions(&m, &t[12..], -0.2);
        let mut w: Vec<f64> = first.iter().map(|f| f * 1.0).collect();
        w.extend(second[1..].iter().map(|f| 1.0 + 2.0 * f));
        (t, w)
    }

    #[test]
    fn cached_fractions_cost_what_direct_fractions_cost() {
        // f32 key times of a baked clip: uniform to rounding, so the cache is used
        let times: Vec<f64> = (0..200).map(|k| (k as f32 / 24.0) as f64).collect();
        let w: Vec<f64> = times.iter().map(|t| t * t + (5.0 * t).sin()).collect();
        let model = SpeedModel { spacing: crate::model::Spacing::Literal, ..SpeedModel::default() };
        let mut cache = FractionCache::new(&times);
        assert!(cache.uniform);
        for (a, b) in [(0, 12), (100, 130), (150, 199), (3, 5)] {
            let direct = segment_cost_free(&model, &times, &w, a, b);
            let cached = cache.cost(&model, &times, &w, a, b);
            assert!((direct - cached).abs() <= 1e-6 * direct.abs().max(1e-12), "{a}..{b}: {direct} vs {cached}");
        }
        assert!(!FractionCache::new(&[0.0, 0.1, 0.3]).uniform);
    }

    #[test]
    fn fixed_size_cost_is_bit_identical_to_the_general_one() {
        // the DP's decisions must not move: same operations, same order, same bits
        let times: Vec<f64> = (0..130).map(|k| (k as f32 / 24.0) as f64).collect();
        let mut rng = fastrand::Rng::with_seed(5);
        let w: Vec<f64> = times.iter().map(|t| t * t + (5.0 * t).sin() + 0.01 * rng.f64()).collect();
        let model = SpeedModel { spacing: crate::model::Spacing::Literal, ..SpeedModel::default() };
        let mut cache = FractionCache::new(&times);
        for a in 0..times.len() {
            for b in a + 2..times.len().min(a + 100) {
                let fixed = cache.cost(&model, &times, &w, a, b);
                let polys = &cache.by_len[b - a + 1].as_ref().unwrap().polys;
                let general = cost_with_polys(&w[a..=b], polys, model.positive_range);
                assert_eq!(general.to_bits(), fixed.to_bits(), "{a}..{b}: {general} vs {fixed}");
            }
        }
        assert!(cache.by_len.iter().flatten().all(|f| f.coefs == 4));
    }

    #[test]
    fn key_frames_go_to_the_most_probable_window() {
        let ks: Vec<usize> = (10..=22).collect();
        // a sharp optimum stays put (equal-mass windows around it do not pull it aside)
        let mut cs = vec![100.0; ks.len()];
        cs[6] = 0.0;
        assert_eq!(most_probable_window(&ks, &cs, 2.0, 2), 16);
        // a narrow best position beside a broad hump of nearly as good ones: the hump wins
        let mut cs = vec![100.0; ks.len()];
        cs[12] = 0.0;
        for c in &mut cs[1..6] {
            *c = 0.5;
        }
        assert_eq!(most_probable_window(&ks, &cs, 2.0, 2), 13);
        // without the window (width 0) the optimum is kept
        assert_eq!(most_probable_window(&ks, &cs, 2.0, 0), 22);
    }

    #[test]
    fn model_motion_costs_nothing() {
        let m = SpeedModel { spacing: crate::model::Spacing::Literal, ..SpeedModel::default() };
        let (t, w) = two_pieces();
        assert!(segment_cost(&m, &t, &w, 0, 12) < 1e-14);
        assert!(segment_cost(&m, &t, &w, 12, 24) < 1e-14);
        assert!(segment_cost(&m, &t, &w, 0, 24) > 1e-4);
    }

    /// The calibrated template: the tool's own (default) spacing costs nothing beyond the
    /// family's table error, on the cached uniform grid as on the general path, and its
    /// key-frame is found.
    #[test]
    fn calibrated_motion_costs_nothing_and_its_key_frame_is_found() {
        let m = SpeedModel::default();
        assert_eq!(m.spacing, Spacing::Calibrated);
        let t: Vec<f64> = (0..=60).map(|k| k as f64 / 24.0).collect();
        let mut w = arc_fractions(&m, &t[..=24], 0.55);
        w.extend(arc_fractions(&m, &t[24..], -0.45)[1..].iter().map(|f| 1.0 + 3.0 * f));
        // 1e-4 of the length per sample at most: below (1e-4 L)² per sample
        let bound = |steps: usize, length: f64| (steps + 1) as f64 * (1e-4 * length).powi(2);
        assert!(segment_cost(&m, &t, &w, 0, 24) < bound(24, 1.0));
        assert!(segment_cost_free(&m, &t, &w, 24, 60) < bound(36, 3.0));
        let mut cache = FractionCache::new(&t);
        assert!(cache.uniform);
        for (a, b) in [(0, 24), (24, 60), (0, 60), (10, 40)] {
            let (direct, cached) = (segment_cost_free(&m, &t, &w, a, b), cache.cost(&m, &t, &w, a, b));
            assert!((direct - cached).abs() <= 1e-5 * direct + 1e-12, "{a}..{b}: {direct} vs {cached}");
        }
        assert!(segment_cost_free(&m, &t, &w, 0, 60) > 1e3 * bound(60, 4.0));
        assert_eq!(detect_keys(&t, &w, &m, &DetectOptions::default()), vec![0, 24, 60]);
    }

    /// min over p of Σ (w_i - w̄ - L a(p) · (r_i - r̄))², L ≥ 0, by brute force: a(p) interpolated
    /// ([`Family::weights_at`]) on 4,001 points of the range, then Brent's method to 1e-12 around
    /// the best.
    fn dense_family_cost(family: &Family, grid: &FamilyGrid, ws: &[f64]) -> f64 {
        let c = grid.coefs;
        let mean = ws.iter().sum::<f64>() / ws.len() as f64;
        let sww: f64 = ws.iter().map(|x| (x - mean).powi(2)).sum();
        let rss = |p: f64| {
            let mut a = vec![1.0; c];
            family.weights_at(p, &mut a[1..]);
            let (mut pq, mut qq) = (0.0, 0.0);
            for (x, g) in ws.iter().zip(grid.centered.chunks_exact(c)) {
                let f: f64 = a.iter().zip(g).map(|(a, g)| a * g).sum();
                pq += (x - mean) * f;
                qq += f * f;
            }
            if pq <= 0.0 || qq <= 0.0 {
                sww
            } else {
                (sww - pq * pq / qq).max(0.0)
            }
        };
        let (lo, hi) = grid.range;
        let at = |k: usize| lo + (hi - lo) * k as f64 / 4000.0;
        let best = (0..=4000).min_by(|&x, &y| rss(at(x)).total_cmp(&rss(at(y)))).unwrap();
        let (_, v) = brent_min(rss, at(best.saturating_sub(1)), at((best + 1).min(4000)), 1e-12);
        v.min(rss(at(best)))
    }

    #[test]
    fn family_cost_is_the_dense_minimum() {
        // the nodes' scan and the parabolic steps against brute force, on model motion (Δ across
        // the kinks of the family at |p| = 0.08, 0.16, 0.35) with and without noise, and on
        // motion the model does not follow. Bound: 1e-6 of a step² (1/400 of the default noise
        // floor's variance, (0.02 step)²); measured 1.7e-7 (2 parabolic steps: 2.9e-4, across
        // a kink; the previous full scan with Brent's method: 5.4e-8).
        let model = SpeedModel::default();
        let family = Family::of(&model);
        let mut rng = fastrand::Rng::with_seed(17);
        for case in 0..400 {
            let steps = 3 + rng.usize(..60);
            let t: Vec<f64> = (0..=steps).map(|k| k as f64 / 24.0).collect();
            let delta = -0.6 + 1.2 * rng.f64();
            let noise = [0.0, 1e-3, 1e-2][case % 3];
            let ws: Vec<f64> = if case % 4 == 3 {
                t.iter().map(|t| (3.0 * t + rng.f64()).sin() + noise * rng.f64()).collect()
            } else {
                arc_fractions(&model, &t, delta).iter().map(|f| 2.0 * f + noise * (rng.f64() - 0.5)).collect()
            };
            let grid = family.on_uniform(&model, steps);
            let fast = family_cost(&family, &grid, &ws, &mut Vec::new());
            let dense = dense_family_cost(&family, &grid, &ws);
            let step2 = ((ws[steps] - ws[0]) / steps as f64).powi(2);
            let mean = ws.iter().sum::<f64>() / ws.len() as f64;
            let sww: f64 = ws.iter().map(|x| (x - mean).powi(2)).sum();
            assert!(fast - dense <= 1e-6 * step2, "case {case}, {steps} steps, Δ {delta}: {fast} vs dense {dense}");
            assert!(fast - dense >= -1e-12 * sww, "case {case}: below the dense minimum: {fast} vs {dense}");
        }
    }

    #[test]
    fn brent_finds_a_minimum() {
        let (x, v) = brent_min(|x: f64| (x - 0.3).powi(2) + 1.0, -1.0, 1.0, 1e-9);
        assert!((x - 0.3).abs() < 1e-8 && (v - 1.0).abs() < 1e-15);
        let (x, _) = brent_min(|x: f64| x, 0.0, 1.0, 1e-9);
        assert!(x < 1e-8);
    }

    #[test]
    fn finds_the_key_frame_of_clean_model_motion() {
        let m = SpeedModel { spacing: crate::model::Spacing::Literal, ..SpeedModel::default() };
        let (t, w) = two_pieces();
        assert_eq!(detect_keys(&t, &w, &m, &DetectOptions::default()), vec![0, 12, 24]);
        // the scan finds it too, and more: a window inside a subsequence is not a model
        // subsequence, so without noise the two-piece fit is always significantly better
        let scan = detect_keys_baseline(&t, &w, &m, &BaselineOptions::default());
        assert!(scan.contains(&12), "{scan:?}");
    }

    #[test]
    fn still_and_even_motion_have_no_inner_key_frames() {
        let m = SpeedModel { spacing: crate::model::Spacing::Literal, ..SpeedModel::default() };
        let t: Vec<f64> = (0..48).map(|k| k as f64 / 24.0).collect();
        assert_eq!(detect_keys(&t, &vec![2.0; 48], &m, &DetectOptions::default()), vec![0, 47]);
        let fr = arc_fractions(&m, &t, 0.0);
        assert_eq!(detect_keys(&t, &fr, &m, &DetectOptions::default()), vec![0, 47]);
    }

    /// [`two_pieces`] along a straight line with position noise of SD `sigma` per coordinate.
    fn noisy_two_pieces(sigma: f64, seed: u64) -> (Vec<f64>, Vec<DVec3>) {
        let (t, w) = two_pieces();
        let mut rng = fastrand::Rng::with_seed(seed);
        let dir = DVec3::new(1.0, 2.0, 2.0) / 3.0;
        let mut g = || super::super::synth::gauss(&mut rng) * sigma;
        (t, w.iter().map(|&x| dir * x + DVec3::new(g(), g(), g())).collect())
    }

    #[test]
    fn finds_the_key_frame_of_noisy_model_motion_and_nothing_else() {
        let m = SpeedModel { spacing: crate::model::Spacing::Literal, ..SpeedModel::default() };
        // σ = 0.05 × the mean step (0.125 units)
        for seed in 0..10 {
            let (t, p) = noisy_two_pieces(0.05 * 0.125, seed);
            let keys = detect_keys_in_positions(&t, &p, &m, &DetectOptions::default());
            assert!(keys.len() == 3 && keys[1].abs_diff(12) <= 1, "seed {seed}: {keys:?}");
        }
    }

    #[test]
    fn short_subsequences_pay_the_length_term() {
        // a kink-free noisy ramp: without the length term and with a small penalty, noise is
        // split off into short pieces; the length term removes them
        let m = SpeedModel { spacing: crate::model::Spacing::Literal, ..SpeedModel::default() };
        let mut rng = fastrand::Rng::with_seed(3);
        let t: Vec<f64> = (0..97).map(|k| k as f64 / 24.0).collect();
        let w: Vec<f64> = t.iter().map(|x| x + 0.01 * super::super::synth::gauss(&mut rng)).collect();
        let loose = DetectOptions { penalty: 0.5, length_penalty: 0.0, ..DetectOptions::default() };
        let split = detect_keys_with_noise(&t, &w, 0.01, &m, &loose);
        assert!(split.len() > 2, "{split:?}");
        let with_length = DetectOptions { length_penalty: 1.0, ..loose };
        let fewer = detect_keys_with_noise(&t, &w, 0.01, &m, &with_length);
        assert!(fewer.len() < split.len(), "{fewer:?} vs {split:?}");
        assert_eq!(detect_keys_with_noise(&t, &w, 0.01, &m, &DetectOptions::default()), vec![0, 96]);
    }

    #[test]
    fn position_noise_measures_the_noise_of_eased_motion() {
        // speed changes at the key-frame do not count as noise (the median ignores them)
        let (_, w) = two_pieces();
        let sigma = 0.01;
        let mut est = Vec::new();
        for seed in 0..20 {
            let (t, p) = noisy_two_pieces(sigma, seed);
            assert_eq!(t.len(), w.len());
            est.push(position_noise(&p));
        }
        let mean = est.iter().sum::<f64>() / est.len() as f64;
        assert!((mean / sigma - 1.0).abs() < 0.1, "{mean}");
    }

    #[test]
    fn noise_sigma_measures_white_noise() {
        let mut rng = fastrand::Rng::with_seed(7);
        let t: Vec<f64> = (0..400).map(|k| k as f64 / 24.0).collect();
        let w: Vec<f64> =
            t.iter().map(|x| 3.0 * x + 0.2 * x * x + 0.01 * super::super::synth::gauss(&mut rng)).collect();
        let s = noise_sigma(&t, &w);
        assert!((s - 0.01).abs() < 0.0015, "{s}");
    }

    #[test]
    fn candidates_hold_the_ends_a_sample_near_the_key_frame_and_no_long_gap() {
        let (t, w) = two_pieces();
        let var = (0.02 * 3.0 / 24.0f64).powi(2);
        let c = key_candidates(&t, &w, var, &DetectOptions::default());
        assert_eq!((c[0], *c.last().unwrap()), (0, 24));
        assert!(c.windows(2).all(|p| p[0] < p[1]), "{c:?}");
        assert!(c.iter().any(|&k| k.abs_diff(12) <= 1), "{c:?}");
        // fillers every 0.25 s at most: 6 samples at 24 per second
        assert!(c.windows(2).all(|p| p[1] - p[0] <= 6), "{c:?}");
    }

    #[test]
    fn change_score_is_zero_on_one_cubic_and_large_at_a_break() {
        let t: Vec<f64> = (0..40).map(|k| k as f64 / 24.0).collect();
        let smooth: Vec<f64> = t.iter().map(|x| 1.0 + 2.0 * x - x * x * x).collect();
        assert!(change_scores(&t, &smooth, 4).iter().all(|&s| s < 1e-20));
        let kink: Vec<f64> =
            t.iter().map(|&x| if x < 20.0 / 24.0 { x } else { 20.0 / 24.0 + 3.0 * (x - 20.0 / 24.0) }).collect();
        let s = change_scores(&t, &kink, 4);
        let top = (0..40).max_by(|&a, &b| s[a].total_cmp(&s[b])).unwrap();
        assert_eq!(top, 20, "{s:?}");
    }

    #[test]
    fn band_marks_the_samples_near_each_key_frame() {
        let (around, near) = band_around(&[0, 3, 10], 2, 12);
        assert_eq!(around, vec![0, 1, 2, 3, 4, 5, 8, 9, 10, 11]);
        assert_eq!((near[1], near[2], near[4], near[8], near[6]), (0, 0, 1, 2, usize::MAX));
    }

    /// The two-pass search against the exhaustive one on seeded synthetic trajectories (the
    /// evaluation's generator, another seed): about as many key-frames found, and most of them
    /// the same samples (the README's evaluation has the full comparison).
    #[test]
    fn the_candidate_search_finds_what_the_exhaustive_one_finds() {
        use super::super::synth::{generate, score, Score, SynthSpec};
        let model = SpeedModel::default();
        let exhaustive = DetectOptions { exhaustive: true, ..DetectOptions::default() };
        for (fps, noise) in [(24.0, 0.0), (24.0, 0.125), (12.0, 0.125)] {
            let mut rng = fastrand::Rng::with_seed(99);
            let (mut fast, mut full, mut same, mut found) = (Score::default(), Score::default(), 0, 0);
            for _ in 0..12 {
                let s = generate(&SynthSpec { fps, noise, subsequences: 8 }, &model, &mut rng);
                let a = detect_keys_in_positions(&s.times, &s.positions, &model, &DetectOptions::default());
                let b = detect_keys_in_positions(&s.times, &s.positions, &model, &exhaustive);
                fast.add(&score(&s.times, &s.keys, &a, 2));
                full.add(&score(&s.times, &s.keys, &b, 2));
                same += a.iter().filter(|k| b.contains(k)).count();
                found += b.len();
            }
            let at = format!("{fps}/s noise {noise}");
            assert!(fast.recall() >= full.recall() - 0.05, "{at}: recall {} vs {}", fast.recall(), full.recall());
            assert!(
                fast.precision() >= full.precision() - 0.05,
                "{at}: precision {} vs {}",
                fast.precision(),
                full.precision()
            );
            assert!(same as f64 >= 0.8 * found as f64, "{at}: {same} of {found} key-frames the same");
        }
    }
}
