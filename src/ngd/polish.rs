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
    if n < 2 {
        return Some(y.clone());
    }
    // E δ = c: the strict upper triangle of A_cl Y − Y A_clᵀ (antisymmetric) must vanish.
    let comm = acl * y - y * acl.transpose();
    let c: Vec<f64> = (0..n)
        .flat_map(|j| (0..j).map(move |i| (i, j)))
        .map(|(i, j)| comm[(i, j)])
        .collect();
    let delta = least_norm(commutator_matrix(acl), &c)?;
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

/// Position of (r, c), r < c, in the strict upper triangle taken column by column.
fn strict_index(r: usize, c: usize) -> usize {
    c * (c - 1) / 2 + r
}

/// E (n(n−1)/2 × n(n+1)/2): column (i, j), i ≤ j, is the strict upper triangle of
/// A_cl S − S A_clᵀ for S = e_i e_jᵀ + e_j e_iᵀ (e_i e_iᵀ when i = j). Entry (r, c) of
/// A_cl S − S A_clᵀ is A_cl[r,i]·[c=j] + A_cl[r,j]·[c=i] − [r=i]·A_cl[c,j] − [r=j]·A_cl[c,i]
/// (the two terms of each pair once when i = j), so each column has O(n) entries.
fn commutator_matrix(acl: &DMatrix<f64>) -> faer::Mat<f64> {
    let n = acl.nrows();
    let mut e = faer::Mat::<f64>::zeros(n * (n - 1) / 2, n * (n + 1) / 2);
    let mut col = 0;
    for j in 0..n {
        for i in 0..=j {
            let pairs: &[(usize, usize)] = if i == j { &[(i, i)] } else { &[(i, j), (j, i)] };
            for &(p, q) in pairs {
                // S ∋ e_p e_qᵀ: A_cl e_p e_qᵀ fills column q with A_cl[:, p]; −e_p e_qᵀ A_clᵀ
                // fills row p with −A_cl[:, q]ᵀ.
                for r in 0..q {
                    e[(strict_index(r, q), col)] += acl[(r, p)];
                }
                for c in p + 1..n {
                    e[(strict_index(p, c), col)] -= acl[(c, q)];
                }
            }
            col += 1;
        }
    }
    e
}

/// The least-norm solution δ = E⁺c of E δ = c (E wide, r × k). With Eᵀ = Q R (faer's
/// blocked Householder QR) and every |R_ii| above 1e-8·max|R_ii| (E of full row rank),
/// δ = Q R⁻ᵀ c; otherwise from the thin SVD, singular values at most 1e-12·max|E_ij|
/// treated as zero: δ = Σ_{σᵢ > tol} vᵢ (uᵢᵀc)/σᵢ. At n = 64 (E is 2016 × 2080) the
/// polish, certificate and files took 21 s with the SVD and 1.4 s with the QR
/// (docs/benchmarks.md).
fn least_norm(e: faer::Mat<f64>, c: &[f64]) -> Option<Vec<f64>> {
    least_norm_qr(&e, c).or_else(|| least_norm_svd(e, c))
}

/// [`least_norm`] through the QR of Eᵀ; None when R is (nearly) singular.
fn least_norm_qr(e: &faer::Mat<f64>, c: &[f64]) -> Option<Vec<f64>> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::householder;
    let (r, k) = (e.nrows(), e.ncols());
    if r > k {
        return None;
    }
    let qr = e.transpose().qr();
    let rr = qr.R();
    let max = (0..r).map(|i| rr[(i, i)].abs()).fold(0.0, f64::max);
    if !(max > 0.0 && (0..r).all(|i| rr[(i, i)].abs() > 1e-8 * max)) {
        return None;
    }
    // Rᵀ y = c (forward substitution), then δ = Q [y; 0].
    let mut x = faer::Mat::<f64>::zeros(k, 1);
    for i in 0..r {
        let s: f64 = (0..i).map(|l| rr[(l, i)] * x[(l, 0)]).sum();
        x[(i, 0)] = (c[i] - s) / rr[(i, i)];
    }
    let scratch =
        householder::apply_block_householder_sequence_on_the_left_in_place_scratch::<f64>(k, qr.Q_coeff().nrows(), 1);
    householder::apply_block_householder_sequence_on_the_left_in_place_with_conj(
        qr.Q_basis(),
        qr.Q_coeff(),
        faer::Conj::No,
        x.as_mut(),
        faer::get_global_parallelism(),
        MemStack::new(&mut MemBuffer::new(scratch)),
    );
    let delta: Vec<f64> = (0..k).map(|i| x[(i, 0)]).collect();
    delta.iter().all(|d| d.is_finite()).then_some(delta)
}

/// [`least_norm`] through faer's thin SVD.
fn least_norm_svd(e: faer::Mat<f64>, c: &[f64]) -> Option<Vec<f64>> {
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

#[cfg(test)]
mod tests {
    //! The commutator matrix against its definition and the two least-norm solvers
    //! against each other.
    use super::*;

    fn acl(n: usize, repeated: bool) -> DMatrix<f64> {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut m = DMatrix::from_fn(n, n, |_, _| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        });
        if repeated {
            // A multiple of the identity plus a rank-one term: eigenvalue 0.3 repeated n − 1
            // times, so A_cl S symmetric has many more solutions and E loses rank.
            let u = m.column(0).clone_owned();
            m = DMatrix::identity(n, n) * 0.3 + &u * u.transpose();
        }
        m
    }

    #[test]
    fn commutator_matrix_columns_are_the_commutators_of_the_basis() {
        let n = 6;
        let a = acl(n, false);
        let e = commutator_matrix(&a);
        let mut col = 0;
        for j in 0..n {
            for i in 0..=j {
                let mut s = DMatrix::zeros(n, n);
                s[(i, j)] = 1.0;
                s[(j, i)] = 1.0;
                let comm = &a * &s - &s * a.transpose();
                for cc in 1..n {
                    for r in 0..cc {
                        let diff = (e[(strict_index(r, cc), col)] - comm[(r, cc)]).abs();
                        assert!(diff < 1e-15, "column ({i}, {j}), entry ({r}, {cc}): {diff:.1e}");
                    }
                }
                col += 1;
            }
        }
    }

    #[test]
    fn qr_and_svd_least_norm_solutions_agree_and_solve_the_system() {
        let n = 9;
        let e = commutator_matrix(&acl(n, false));
        let c: Vec<f64> = (0..e.nrows()).map(|i| ((i * 7919) % 97) as f64 / 97.0 - 0.5).collect();
        let qr = least_norm_qr(&e, &c).expect("full row rank");
        let svd = least_norm_svd(e.clone(), &c).expect("svd");
        let scale = svd.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (a, b) in qr.iter().zip(&svd) {
            assert!((a - b).abs() <= 1e-10 * scale, "{a} vs {b}");
        }
        for (i, ci) in c.iter().enumerate() {
            let row: f64 = (0..e.ncols()).map(|k| e[(i, k)] * qr[k]).sum();
            assert!((row - ci).abs() < 1e-12, "row {i}: {row} vs {ci}");
        }
    }

    #[test]
    fn a_rank_deficient_system_falls_back_to_the_svd() {
        let e = commutator_matrix(&acl(6, true));
        let c = vec![0.0; e.nrows()];
        assert!(
            least_norm_qr(&e, &c).is_none(),
            "repeated eigenvalues: R must be singular"
        );
        assert!(least_norm(e, &c).is_some_and(|d| d.iter().all(|v| v.abs() < 1e-14)));
    }
}
