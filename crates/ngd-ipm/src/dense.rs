//! Dense factorisations with the parallelism passed in.
//!
//! faer's high-level methods (`Mat::llt`, `svd`, `qr`, `self_adjoint_eigenvalues`, `Llt::solve`)
//! read one process-wide setting; changing it for one solve would change it for every other
//! thread (a sweep solves many plants at once on rayon). These call faer's low-level kernels
//! with the [`Par`] of the program instead ([`parallelism`]).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::{cholesky, evd, qr, svd};
use faer::{Conj, Mat, MatRef, Par};

/// Plants with fewer states than this are solved sequentially: at the block orders of small
/// plants rayon's wake-ups cost more than the whole solve.
pub const PARALLEL_STATES: usize = 24;

/// The parallelism of every factorisation in the program of an n-state plant: sequential
/// below [`PARALLEL_STATES`], otherwise the current rayon pool (the caller's, inside a sweep).
pub fn parallelism(n: usize) -> Par {
    if n < PARALLEL_STATES {
        Par::Seq
    } else {
        Par::rayon(0)
    }
}

/// The lower Cholesky factor L (zero above the diagonal) of the symmetric matrix whose lower
/// triangle is `x`, x = L Lᵀ; `None` when x is not numerically positive definite.
pub fn cholesky_lower(x: MatRef<'_, f64>, par: Par) -> Option<Mat<f64>> {
    let d = x.nrows();
    let mut l = Mat::from_fn(d, d, |i, j| if i >= j { x[(i, j)] } else { 0.0 });
    let scratch = cholesky::llt::factor::cholesky_in_place_scratch::<f64>(d, par, Default::default());
    cholesky::llt::factor::cholesky_in_place(
        l.as_mut(),
        Default::default(),
        par,
        MemStack::new(&mut MemBuffer::new(scratch)),
        Default::default(),
    )
    .ok()?;
    // The kernel uses the strict upper triangle as workspace.
    for j in 1..d {
        for i in 0..j {
            l[(i, j)] = 0.0;
        }
    }
    Some(l)
}

/// x with L Lᵀ x = rhs, for the factor of [`cholesky_lower`].
pub fn cholesky_solve(l: MatRef<'_, f64>, rhs: &[f64], par: Par) -> Vec<f64> {
    let mut x = Mat::from_fn(rhs.len(), 1, |i, _| rhs[i]);
    let scratch = cholesky::llt::solve::solve_in_place_scratch::<f64>(l.nrows(), 1, par);
    cholesky::llt::solve::solve_in_place_with_conj(
        l,
        Conj::No,
        x.as_mut(),
        par,
        MemStack::new(&mut MemBuffer::new(scratch)),
    );
    (0..rhs.len()).map(|i| x[(i, 0)]).collect()
}

/// The eigenvalues, in nondecreasing order, of the symmetric matrix whose lower triangle is x.
pub fn sym_eigenvalues(x: MatRef<'_, f64>, par: Par) -> Option<Vec<f64>> {
    let d = x.nrows();
    let mut s = faer::diag::Diag::<f64>::zeros(d);
    let scratch = evd::self_adjoint_evd_scratch::<f64>(d, evd::ComputeEigenvectors::No, par, Default::default());
    evd::self_adjoint_evd(
        x,
        s.as_mut(),
        None,
        par,
        MemStack::new(&mut MemBuffer::new(scratch)),
        Default::default(),
    )
    .ok()?;
    Some(s.column_vector().iter().copied().collect())
}

/// The thin singular value decomposition x = U diag(s) Vᵀ, s nonincreasing.
pub struct Svd {
    pub u: Mat<f64>,
    pub s: Vec<f64>,
    pub v: Mat<f64>,
}

/// [`Svd`] of a square or rectangular x.
pub fn svd(x: MatRef<'_, f64>, par: Par) -> Option<Svd> {
    let (m, n) = x.shape();
    let k = m.min(n);
    let (mut u, mut v, mut s) = (Mat::zeros(m, k), Mat::zeros(n, k), faer::diag::Diag::<f64>::zeros(k));
    let thin = svd::ComputeSvdVectors::Thin;
    let scratch = svd::svd_scratch::<f64>(m, n, thin, thin, par, Default::default());
    svd::svd(
        x,
        s.as_mut(),
        Some(u.as_mut()),
        Some(v.as_mut()),
        par,
        MemStack::new(&mut MemBuffer::new(scratch)),
        Default::default(),
    )
    .ok()?;
    Some(Svd {
        u,
        s: s.column_vector().iter().copied().collect(),
        v,
    })
}

/// A Householder QR factorisation x P = Q R (P = I without pivoting): Q as faer's block
/// Householder sequence (`basis`, `coeff`), and R's diagonal.
pub struct Qr {
    pub basis: Mat<f64>,
    pub coeff: Mat<f64>,
    pub r_diag: Vec<f64>,
}

/// [`Qr`] of x, with column pivoting (largest remaining column first) when `pivot`.
pub fn qr(x: MatRef<'_, f64>, pivot: bool, par: Par) -> Qr {
    let (m, n) = x.shape();
    let k = m.min(n);
    let mut f = x.to_owned();
    let blocksize = qr::no_pivoting::factor::recommended_blocksize::<f64>(m, n);
    let mut coeff = Mat::zeros(blocksize, k);
    if pivot {
        let (mut fwd, mut bwd) = (vec![0usize; n], vec![0usize; n]);
        let scratch =
            qr::col_pivoting::factor::qr_in_place_scratch::<usize, f64>(m, n, blocksize, par, Default::default());
        qr::col_pivoting::factor::qr_in_place(
            f.as_mut(),
            coeff.as_mut(),
            &mut fwd,
            &mut bwd,
            par,
            MemStack::new(&mut MemBuffer::new(scratch)),
            Default::default(),
        );
    } else {
        let scratch = qr::no_pivoting::factor::qr_in_place_scratch::<f64>(m, n, blocksize, par, Default::default());
        qr::no_pivoting::factor::qr_in_place(
            f.as_mut(),
            coeff.as_mut(),
            par,
            MemStack::new(&mut MemBuffer::new(scratch)),
            Default::default(),
        );
    }
    let r_diag = (0..k).map(|i| f[(i, i)]).collect();
    let basis = Mat::from_fn(m, k, |i, j| match i.cmp(&j) {
        std::cmp::Ordering::Less => 0.0,
        std::cmp::Ordering::Equal => 1.0,
        std::cmp::Ordering::Greater => f[(i, j)],
    });
    Qr { basis, coeff, r_diag }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Side;

    fn spd(d: usize) -> Mat<f64> {
        let g = Mat::from_fn(d, d, |i, j| ((i * 7 + j * 3) % 11) as f64 / 11.0 - 0.4);
        let mut x = &g * g.transpose();
        for i in 0..d {
            x[(i, i)] += 0.5;
        }
        x
    }

    #[test]
    fn factorisations_equal_faers_high_level_ones_for_both_parallelisms() {
        for d in [1, 5, 40] {
            let x = spd(d);
            let want_l = x.llt(Side::Lower).unwrap().L().to_owned();
            let want_ev = x.self_adjoint_eigenvalues(Side::Lower).unwrap();
            let want_sv = x.singular_values().unwrap();
            for par in [Par::Seq, Par::rayon(2)] {
                let l = cholesky_lower(x.as_ref(), par).unwrap();
                assert!((&l - &want_l).norm_max() < 1e-13, "d = {d}");
                let rhs: Vec<f64> = (0..d).map(|i| i as f64 - 1.0).collect();
                let sol = cholesky_solve(l.as_ref(), &rhs, par);
                let back = &x * Mat::from_fn(d, 1, |i, _| sol[i]);
                assert!((0..d).all(|i| (back[(i, 0)] - rhs[i]).abs() < 1e-10), "d = {d}");
                let ev = sym_eigenvalues(x.as_ref(), par).unwrap();
                assert!(ev.iter().zip(&want_ev).all(|(a, b)| (a - b).abs() < 1e-12), "d = {d}");
                let s = svd(x.as_ref(), par).unwrap();
                assert!(s.s.iter().zip(&want_sv).all(|(a, b)| (a - b).abs() < 1e-12), "d = {d}");
                let usv = &s.u * Mat::from_fn(d, d, |i, j| if i == j { s.s[i] } else { 0.0 }) * s.v.transpose();
                assert!((&usv - &x).norm_max() < 1e-12, "d = {d}");
            }
        }
        let mut bad = spd(4);
        bad[(2, 2)] = -1.0;
        assert!(cholesky_lower(bad.as_ref(), Par::Seq).is_none());
    }

    #[test]
    fn qr_diagonal_has_the_magnitudes_of_faers() {
        let x = Mat::from_fn(9, 4, |i, j| ((i * 5 + j * 2) % 7) as f64 - 3.0);
        for (pivot, want) in [(false, x.qr().R().to_owned()), (true, x.col_piv_qr().R().to_owned())] {
            let q = qr(x.as_ref(), pivot, Par::Seq);
            for (i, d) in q.r_diag.iter().enumerate() {
                assert!((d.abs() - want[(i, i)].abs()).abs() < 1e-12, "pivot {pivot}, {i}");
            }
        }
    }
}
