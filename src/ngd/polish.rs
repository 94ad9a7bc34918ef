//! The polishing step between a returned point and its certificate.

use super::Variables;
use crate::plant::Plant;
use nalgebra::DMatrix;

/// Makes the equality of Theorem 1 hold to rounding for the gain K, so that the identity
/// A + BK = I − 2αΣP is exact rather than off by (residual)·P, which matters when P = Y⁻¹ is
/// ill-conditioned. With A_cl = A + BK it projects Y (least-norm change, in the coordinates
/// of its upper triangle) onto the subspace {Y = Yᵀ : A_cl Y symmetric}, then sets
/// F = K Y and Σ = sym((I − A_cl) Y) / (2α). M is kept. The change is of the size of the
/// solver's residual; the certificate then re-checks every constraint on the polished
/// point, and reports the residuals of the point before polishing beside it. If the
/// projection cannot be computed, Y is kept (F and Σ are still set from it).
pub fn polish(plant: &Plant, alpha: f64, k: &DMatrix<f64>, v: Variables) -> Variables {
    let n = plant.n();
    let acl = &plant.a + &plant.b * k;
    let y = project(&acl, &v.y).unwrap_or(v.y);
    let sigma = crate::linalg::symmetrize(&((DMatrix::identity(n, n) - &acl) * &y / (2.0 * alpha)));
    Variables {
        f: k * &y,
        sigma,
        y,
        m: v.m,
    }
}

/// The least-norm change of the symmetric Y (in the coordinates of its upper triangle)
/// that makes A_cl Y symmetric; None when it cannot be computed or is not finite.
fn project(acl: &DMatrix<f64>, y: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = y.nrows();
    // E δ = c: the strict upper triangle of A_cl Y − Y A_clᵀ (antisymmetric) must vanish.
    let strict = |x: &DMatrix<f64>| -> Vec<f64> {
        (0..n)
            .flat_map(|c| (0..c).map(move |r| (r, c)))
            .map(|(r, c)| x[(r, c)])
            .collect()
    };
    let comm = |x: &DMatrix<f64>| acl * x - x * acl.transpose();
    let neq = n * (n - 1) / 2;
    let nvar = n * (n + 1) / 2;
    if neq == 0 {
        return Some(y.clone());
    }
    let mut e = faer::Mat::<f64>::zeros(neq, nvar);
    let mut col = 0;
    for j in 0..n {
        for i in 0..=j {
            let mut basis = DMatrix::zeros(n, n);
            basis[(i, j)] = 1.0;
            basis[(j, i)] = 1.0;
            for (r, x) in strict(&comm(&basis)).into_iter().enumerate() {
                e[(r, col)] = x;
            }
            col += 1;
        }
    }
    let c = strict(&comm(y));
    let delta = least_norm(e, &c)?;
    let mut y2 = y.clone();
    let mut idx = 0;
    for j in 0..n {
        for i in 0..=j {
            y2[(i, j)] -= delta[idx];
            if i != j {
                y2[(j, i)] -= delta[idx];
            }
            idx += 1;
        }
    }
    crate::linalg::all_finite(&y2).then_some(y2)
}

/// The least-norm solution δ = E⁺c of E δ = c (E wide), from faer's thin SVD, singular
/// values at most 1e-12·max|E_ij| treated as zero: δ = Σ_{σᵢ > tol} vᵢ (uᵢᵀc)/σᵢ. faer's
/// blocked SVD takes seconds where nalgebra's took minutes at n = 64 (E is 2016 × 2080).
fn least_norm(e: faer::Mat<f64>, c: &[f64]) -> Option<Vec<f64>> {
    let scale = (0..e.ncols())
        .flat_map(|j| (0..e.nrows()).map(move |i| (i, j)))
        .fold(0.0f64, |m, (i, j)| m.max(e[(i, j)].abs()))
        .max(f64::MIN_POSITIVE);
    let tol = 1e-12 * scale;
    let svd = e.thin_svd().ok()?;
    let (u, v, s) = (svd.U(), svd.V(), svd.S().column_vector());
    let mut delta = vec![0.0; e.ncols()];
    for k in 0..s.nrows() {
        if s[k].is_nan() || s[k] <= tol {
            continue;
        }
        let coef = (0..u.nrows()).map(|i| u[(i, k)] * c[i]).sum::<f64>() / s[k];
        for (i, d) in delta.iter_mut().enumerate() {
            *d += v[(i, k)] * coef;
        }
    }
    Some(delta)
}
