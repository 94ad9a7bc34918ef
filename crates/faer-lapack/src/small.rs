//! Unblocked scalar kernels for small matrices, where faer's blocked and SIMD-dispatched
//! routines spend more time on dispatch and workspace than on arithmetic.
//!
//! [`sym_eigenvalues`] serves `xSYEVR` with `JOBZ = 'N'` for n ≤ [`SMALL_EIG`]: Clarabel
//! calls it for every PSD cone at every step-length computation, on blocks of order 2n for
//! Theorem 1 (8 × 8 on the bundled plant), and it was 28 % of a whole design's time through
//! faer's `self_adjoint_evd` (a `perf` profile of `ngd::design` on qube_servo2). ngd-ipm
//! calls it directly for the step lengths of its blocks of order ≤ [`SMALL_EIG`].
//! [`square_svd`] serves `xGESDD` / `xGESVD` with both vector sets (`'S'` or `'A'`) of a
//! square n × n matrix, n ≤ [`SMALL_SVD`]: Clarabel's NT scaling of each PSD cone takes the
//! SVD of L_zᵀL_s at every iteration (10 % of the design after the eigenvalue kernel).

use crate::util::Scalar;
use faer::{MatMut, MatRef};

/// Largest order served by [`sym_eigenvalues`].
pub const SMALL_EIG: usize = 32;

/// √(a² + b²) without destructive overflow or underflow.
fn hypot<T: Scalar>(a: T, b: T) -> T {
    let (a, b) = (a.abs(), b.abs());
    let (big, small) = if a > b { (a, b) } else { (b, a) };
    if big == T::ZERO {
        return T::ZERO;
    }
    let r = small / big;
    big * (T::ONE + r * r).sqrt()
}

/// All eigenvalues, ascending, of the symmetric matrix whose lower triangle is `lower`
/// (n ≤ [`SMALL_EIG`], every entry finite, scaled into LAPACK's safe range by the caller),
/// written to `w[0..n]`. Householder reduction to tridiagonal form (EISPACK `tred1`,
/// unaccumulated), then the implicit QL method with Wilkinson shifts (EISPACK `tql1`). Both
/// steps are backward stable, so every eigenvalue is exact for a matrix within
/// O(n·ε·‖A‖) of A, as for LAPACK's `xSTERF`. Returns false (and leaves `w` unspecified)
/// if an eigenvalue needs more than 30 QL iterations; `lower` is never written.
pub fn sym_eigenvalues<T: Scalar>(lower: MatRef<'_, T>, w: &mut [T]) -> bool {
    let n = lower.nrows();
    debug_assert!(n <= SMALL_EIG && lower.ncols() == n && w.len() >= n);
    let mut a = [[T::ZERO; SMALL_EIG]; SMALL_EIG];
    for j in 0..n {
        for i in j..n {
            a[i][j] = lower[(i, j)];
        }
    }
    let mut e = [T::ZERO; SMALL_EIG];
    tridiagonalize(&mut a, n, &mut e);
    for i in 0..n {
        w[i] = a[i][i];
    }
    if !tridiagonal_eigenvalues(&mut w[..n], &mut e[..n]) {
        return false;
    }
    w[..n].sort_by(|x, y| x.partial_cmp(y).unwrap_or(core::cmp::Ordering::Equal));
    true
}

/// Householder reduction of the symmetric matrix in the lower triangle of `a[0..n][0..n]`
/// to tridiagonal form: on return the diagonal of `a` is the tridiagonal's diagonal and
/// `e[i]` (i ≥ 1) its subdiagonal entry (i, i−1); `e[0]` = 0.
#[allow(clippy::needless_range_loop)] // EISPACK's index form, kept to be checked against it
fn tridiagonalize<T: Scalar>(a: &mut [[T; SMALL_EIG]; SMALL_EIG], n: usize, e: &mut [T; SMALL_EIG]) {
    for i in (1..n).rev() {
        let l = i - 1;
        let scale = (0..i).fold(T::ZERO, |s, k| s + a[i][k].abs());
        if l == 0 || scale == T::ZERO {
            e[i] = a[i][l];
            continue;
        }
        let mut h = T::ZERO;
        for k in 0..i {
            a[i][k] /= scale;
            h += a[i][k] * a[i][k];
        }
        let f = a[i][l];
        let g = if f >= T::ZERO { -h.sqrt() } else { h.sqrt() };
        e[i] = scale * g;
        h -= f * g;
        a[i][l] = f - g;
        // p = A u / h into e[0..i], and K = uᵀp / 2h
        let mut f = T::ZERO;
        for j in 0..i {
            let mut g = T::ZERO;
            for k in 0..=j {
                g += a[j][k] * a[i][k];
            }
            for k in j + 1..i {
                g += a[k][j] * a[i][k];
            }
            e[j] = g / h;
            f += e[j] * a[i][j];
        }
        let hh = f / (h + h);
        // A ← A − u qᵀ − q uᵀ with q = p − K u
        for j in 0..i {
            let f = a[i][j];
            let g = e[j] - hh * f;
            e[j] = g;
            for k in 0..=j {
                a[j][k] -= f * e[k] + g * a[i][k];
            }
        }
    }
    e[0] = T::ZERO;
}

/// Eigenvalues of the symmetric tridiagonal matrix with diagonal `d` and subdiagonal
/// `e[1..]` (`e[0]` ignored), by implicit QL with Wilkinson shifts; `d` is overwritten with
/// the eigenvalues (unordered), `e` destroyed. False after 30 iterations on one eigenvalue.
fn tridiagonal_eigenvalues<T: Scalar>(d: &mut [T], e: &mut [T]) -> bool {
    let n = d.len();
    if n == 0 {
        return true;
    }
    for i in 1..n {
        e[i - 1] = e[i];
    }
    e[n - 1] = T::ZERO;
    for l in 0..n {
        let mut iterations = 0;
        loop {
            let mut m = l;
            while m + 1 < n {
                let dd = d[m].abs() + d[m + 1].abs();
                if e[m].abs() <= T::PREC * dd || e[m].abs() <= T::SAFMIN {
                    break;
                }
                m += 1;
            }
            if m == l {
                break;
            }
            if iterations == 30 {
                return false;
            }
            iterations += 1;
            let mut g = (d[l + 1] - d[l]) / (e[l] + e[l]);
            let mut r = hypot(g, T::ONE);
            g = d[m] - d[l] + e[l] / (g + if g >= T::ZERO { r } else { -r });
            let (mut s, mut c, mut p) = (T::ONE, T::ONE, T::ZERO);
            let mut underflow = false;
            for i in (l..m).rev() {
                let f = s * e[i];
                let b = c * e[i];
                r = hypot(f, g);
                e[i + 1] = r;
                if r == T::ZERO {
                    // a zero rotation: the matrix splits at i + 1
                    d[i + 1] -= p;
                    e[m] = T::ZERO;
                    underflow = true;
                    break;
                }
                s = f / r;
                c = g / r;
                g = d[i + 1] - p;
                r = (d[i] - g) * s + (c + c) * b;
                p = s * r;
                d[i + 1] = g + p;
                g = c * r - b;
            }
            if underflow {
                continue;
            }
            d[l] -= p;
            e[l] = g;
            e[m] = T::ZERO;
        }
    }
    true
}

/// Largest order served by [`square_svd`].
pub const SMALL_SVD: usize = 32;

/// Sweeps of [`square_svd`] before it gives up (quadratic convergence needs 5–10).
const MAX_SWEEPS: usize = 40;

/// SVD A = U·diag(s)·Vᵀ of the square matrix `a` (n ≤ [`SMALL_SVD`], finite entries within
/// LAPACK's safe range, scaled by the caller), by one-sided Jacobi (Hestenes; the rotation of
/// Demmel and Veselić, "Jacobi's method is more accurate than QR", 1992) on the columns of a
/// stack copy: G ← A·V until every pair of columns of G is orthogonal to working precision
/// (|g_pᵀg_q| ≤ n·ε‖g_p‖‖g_q‖), then s_j = ‖g_j‖, u_j = g_j/s_j, sorted descending. Backward
/// stable, with U and V orthonormal to O(n·ε). Writes `s`, `u` (n × n) and `vt` = Vᵀ (n × n)
/// and returns true; returns false, writing nothing, when the sweeps do not converge or some
/// s_j ≤ n·ε·s_max (a numerically rank-deficient A, whose u_j a column norm cannot define:
/// the caller's general SVD serves it).
pub fn square_svd<T: Scalar>(a: MatRef<'_, T>, s: &mut [T], mut u: MatMut<'_, T>, mut vt: MatMut<'_, T>) -> bool {
    let n = a.nrows();
    debug_assert!(n <= SMALL_SVD && a.ncols() == n && s.len() >= n);
    // column-major copies: g[j] is column j of G, v[j] column j of V
    let mut g = [[T::ZERO; SMALL_SVD]; SMALL_SVD];
    let mut v = [[T::ZERO; SMALL_SVD]; SMALL_SVD];
    for j in 0..n {
        for i in 0..n {
            g[j][i] = a[(i, j)];
        }
        v[j][j] = T::ONE;
    }
    if !orthogonalize_columns(&mut g, &mut v, n) {
        return false;
    }
    let mut norms = [T::ZERO; SMALL_SVD];
    for j in 0..n {
        norms[j] = g[j][..n].iter().fold(T::ZERO, |acc, &x| acc + x * x).sqrt();
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&x, &y| norms[y].partial_cmp(&norms[x]).unwrap_or(core::cmp::Ordering::Equal));
    let smax = if n > 0 { norms[order[0]] } else { T::ZERO };
    let floor = T::PREC * count::<T>(n) * smax;
    if n > 0 && !(norms[order[n - 1]] > floor && norms[order[n - 1]] > T::ZERO) {
        return false;
    }
    for (k, &j) in order.iter().enumerate() {
        s[k] = norms[j];
        for i in 0..n {
            u[(i, k)] = g[j][i] / norms[j];
            vt[(k, i)] = v[j][i];
        }
    }
    true
}

/// n as a scalar (n ≤ 32).
fn count<T: Scalar>(n: usize) -> T {
    (0..n).fold(T::ZERO, |acc, _| acc + T::ONE)
}

/// Rotates pairs of columns of `g` (and the same pairs of `v`) until all are mutually
/// orthogonal to n·ε (|g_pᵀg_q| ≤ n·ε‖g_p‖‖g_q‖); false after [`MAX_SWEEPS`] sweeps.
#[allow(clippy::needless_range_loop)] // two columns of one array, indexed together
fn orthogonalize_columns<T: Scalar>(
    g: &mut [[T; SMALL_SVD]; SMALL_SVD],
    v: &mut [[T; SMALL_SVD]; SMALL_SVD],
    n: usize,
) -> bool {
    let tol = T::PREC * count::<T>(n);
    for _ in 0..MAX_SWEEPS {
        let mut rotated = false;
        for p in 0..n {
            for q in p + 1..n {
                let (mut alpha, mut beta, mut gamma) = (T::ZERO, T::ZERO, T::ZERO);
                for i in 0..n {
                    alpha += g[p][i] * g[p][i];
                    beta += g[q][i] * g[q][i];
                    gamma += g[p][i] * g[q][i];
                }
                if gamma.abs() <= tol * alpha.sqrt() * beta.sqrt() {
                    continue;
                }
                rotated = true;
                // tan θ = t solves t² + 2ζt − 1 = 0, the smaller root
                let zeta = (beta - alpha) / (gamma + gamma);
                let t = T::ONE / (zeta.abs() + hypot(T::ONE, zeta));
                let t = if zeta >= T::ZERO { t } else { -t };
                let c = T::ONE / (T::ONE + t * t).sqrt();
                let sn = c * t;
                rotate(g, p, q, c, sn, n);
                rotate(v, p, q, c, sn, n);
            }
        }
        if !rotated {
            return true;
        }
    }
    false
}

/// Columns p and q of `x` ← (c·x_p − s·x_q, s·x_p + c·x_q).
#[allow(clippy::needless_range_loop)] // two columns of one array, indexed together
fn rotate<T: Scalar>(x: &mut [[T; SMALL_SVD]; SMALL_SVD], p: usize, q: usize, c: T, s: T, n: usize) {
    for i in 0..n {
        let (xp, xq) = (x[p][i], x[q][i]);
        x[p][i] = c * xp - s * xq;
        x[q][i] = s * xp + c * xq;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eigenvalues of a symmetric matrix given row-major.
    fn eig(n: usize, rows: &[f64]) -> Vec<f64> {
        let m = faer::Mat::from_fn(n, n, |i, j| rows[i * n + j]);
        let mut w = vec![0.0; n];
        assert!(sym_eigenvalues(m.as_ref(), &mut w));
        w
    }

    #[test]
    fn known_spectra() {
        assert!(eig(0, &[]).is_empty());
        assert_eq!(eig(1, &[-3.5]), vec![-3.5]);
        let w = eig(2, &[2.0, 1.0, 1.0, 2.0]);
        assert!((w[0] - 1.0).abs() < 1e-15 && (w[1] - 3.0).abs() < 1e-15, "{w:?}");
        // Clarabel's own test matrix: eigenvalues −1, −1, 8, 9
        let w = eig(4, &[3., 2., 4., 0., 2., 0., 2., 0., 4., 2., 3., 0., 0., 0., 0., 9.]);
        for (x, y) in w.iter().zip([-1.0, -1.0, 8.0, 9.0]) {
            assert!((x - y).abs() < 1e-14, "{w:?}");
        }
        // the second-difference matrix tridiag(−1, 2, −1): 2 − 2cos(kπ/(n+1))
        let n = 32;
        let rows: Vec<f64> = (0..n * n)
            .map(|k| match (k / n) as i64 - (k % n) as i64 {
                0 => 2.0,
                1 | -1 => -1.0,
                _ => 0.0,
            })
            .collect();
        let w = eig(n, &rows);
        for (k, x) in w.iter().enumerate() {
            let exact = 2.0 - 2.0 * ((k + 1) as f64 * std::f64::consts::PI / (n + 1) as f64).cos();
            assert!((x - exact).abs() < 1e-14, "k = {k}: {x} vs {exact}");
        }
    }

    /// The kernel itself (the LAPACK entry points fall back to faer when it declines, which
    /// would hide a failure): it serves a well-conditioned matrix with an exact SVD and
    /// declines a singular one.
    #[test]
    fn square_svd_serves_full_rank_and_declines_singular() {
        let n = 8;
        let a = faer::Mat::from_fn(n, n, |i, j| {
            1.0 / (1.0 + i as f64 + j as f64) + if i == j { 2.0 } else { 0.0 }
        });
        let (mut s, mut u, mut vt) = (
            vec![0.0; n],
            faer::Mat::<f64>::zeros(n, n),
            faer::Mat::<f64>::zeros(n, n),
        );
        assert!(square_svd(a.as_ref(), &mut s, u.as_mut(), vt.as_mut()));
        assert!(s.windows(2).all(|w| w[0] >= w[1]) && s[n - 1] > 0.0, "{s:?}");
        let rebuilt = &u * faer::Mat::from_fn(n, n, |i, j| if i == j { s[i] } else { 0.0 }) * &vt;
        let identity = faer::Mat::<f64>::identity(n, n);
        let err = |x: faer::Mat<f64>| {
            (0..n)
                .flat_map(|i| (0..n).map(move |j| (i, j)))
                .map(|(i, j)| x[(i, j)].abs())
                .fold(0.0, f64::max)
        };
        assert!(err(&rebuilt - &a) < 1e-14, "reconstruction");
        assert!(err(u.transpose() * &u - &identity) < 1e-14, "U orthonormal");
        assert!(err(&vt * vt.transpose() - &identity) < 1e-14, "V orthonormal");
        let singular = faer::Mat::from_fn(n, n, |i, j| (i + 1) as f64 * (j + 1) as f64);
        assert!(!square_svd(singular.as_ref(), &mut s, u.as_mut(), vt.as_mut()));
    }

    #[test]
    fn only_the_lower_triangle_is_read() {
        let m = faer::Mat::from_fn(3, 3, |i, j| if i >= j { (i + j) as f64 } else { f64::NAN });
        let mut w = [0.0; 3];
        assert!(sym_eigenvalues(m.as_ref(), &mut w));
        assert!(w.iter().all(|x| x.is_finite()), "{w:?}");
        let trace: f64 = w.iter().sum();
        assert!((trace - (0.0 + 2.0 + 4.0)).abs() < 1e-14);
    }
}
