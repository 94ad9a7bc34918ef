//! Independent re-verification of an NGD design, from Y, F, Σ, M and K alone, with
//! nalgebra (shared by tests/properties.rs and tests/recovery.rs).
//! It does not call the crate's certificate: it recomputes each of Theorem 1's conditions.

use nalgebra::DMatrix;

/// The numbers the check computed.
#[derive(Debug)]
pub struct Verified {
    pub rho: f64,
    pub equality_residual: f64,
    /// λ_min / max|λ| of [[λY, Z], [Z, Y]], [[Σ − W, Z], [Z, M]], [[M, Y], [Y, Σ]].
    pub lmi_relative: [f64; 3],
}

/// `x ≤ limit`, false for NaN (so a NaN never passes a check).
fn within(x: f64, limit: f64) -> bool {
    x.partial_cmp(&limit).is_some_and(|o| o.is_le())
}

/// Relative tolerance of every check (the crate's certificate uses the same 1e-9).
pub const TOL: f64 = 1e-9;

fn block(a11: &DMatrix<f64>, a12: &DMatrix<f64>, a22: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a11.nrows();
    let mut b = DMatrix::zeros(2 * n, 2 * n);
    b.view_mut((0, 0), (n, n)).copy_from(a11);
    b.view_mut((0, n), (n, n)).copy_from(a12);
    b.view_mut((n, 0), (n, n)).copy_from(&a12.transpose());
    b.view_mut((n, n), (n, n)).copy_from(a22);
    b
}

/// Checks Theorem 1 at (α, λ) for the plant (A, B, W) and the point (Y, F, Σ, M) with gain K:
/// F = K Y, ρ(A + BK) ≤ √λ, the relative residual of A Y + B F = Y − 2αΣ, Y ≻ 0 and the
/// three LMIs, each to [`TOL`]. Err names the first failed check.
#[allow(clippy::too_many_arguments)]
pub fn verify(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    w: &DMatrix<f64>,
    alpha: f64,
    lambda: f64,
    y: &DMatrix<f64>,
    f: &DMatrix<f64>,
    sigma: &DMatrix<f64>,
    m: &DMatrix<f64>,
    k: &DMatrix<f64>,
) -> Result<Verified, String> {
    let fro = |x: &DMatrix<f64>| x.norm();
    let fk = (f - k * y).norm() / fro(f).max(f64::MIN_POSITIVE);
    if fk > 1e-8 {
        return Err(format!("F != K Y: relative {fk:e}"));
    }
    let acl = a + b * k;
    let rho = acl.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max);
    if !within(rho, lambda.sqrt() + TOL) {
        return Err(format!("rho(A+BK) = {rho} > sqrt(lambda) = {}", lambda.sqrt()));
    }
    let resid = a * y + b * f - y + sigma * (2.0 * alpha);
    let scale = fro(a) * fro(y) + fro(b) * fro(f) + fro(y) + 2.0 * alpha * fro(sigma);
    let equality_residual = fro(&resid) / scale;
    if !within(equality_residual, TOL) {
        return Err(format!("equality residual {equality_residual:e}"));
    }
    let sym = |x: &DMatrix<f64>| (x + x.transpose()) * 0.5;
    if nalgebra::Cholesky::new(sym(y)).is_none() {
        return Err("Y is not positive definite".into());
    }
    let z = y - sigma * (2.0 * alpha);
    let blocks = [
        block(&(y * lambda), &z, y),
        block(&(sigma - w), &z, m),
        block(m, y, sigma),
    ];
    let mut lmi_relative = [0.0; 3];
    for (i, blk) in blocks.iter().enumerate() {
        let ev = nalgebra::SymmetricEigen::new(sym(blk)).eigenvalues;
        let lo = ev.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = ev.iter().map(|x| x.abs()).fold(0.0, f64::max);
        lmi_relative[i] = lo / hi;
        if !within(-lmi_relative[i], TOL) {
            return Err(format!("LMI {}: relative min eigenvalue {:e}", i + 1, lmi_relative[i]));
        }
    }
    Ok(Verified {
        rho,
        equality_residual,
        lmi_relative,
    })
}

/// [`verify`] for a design of the crate, on the plant's own (original) data.
pub fn verify_design(p: &ngdctl::plant::Plant, d: &ngdctl::ngd::NgdDesign) -> Result<Verified, String> {
    verify(
        &p.a,
        &p.b,
        &p.w,
        d.params.alpha,
        d.params.lambda,
        &d.y,
        &d.f,
        &d.sigma,
        &d.m,
        &d.k,
    )
}

/// The robust design's vertex LMIs (docs/theory.md (g)), recomputed from Y, F and the corner
/// plants alone: at every corner (A_v, B_v) the block [[λY, A_vY + B_vF], [(A_vY + B_vF)ᵀ, Y]]
/// scaled to a unit diagonal has smallest eigenvalue ≥ −[`TOL`] (nalgebra's own symmetric
/// eigensolver), and ρ(A_v + B_vK) ≤ √λ + [`TOL`] (the consequence at the corner itself).
/// Returns the scaled minimum eigenvalue per corner; Err names the first corner that fails.
pub fn verify_vertices(
    corners: &[(DMatrix<f64>, DMatrix<f64>)],
    lambda: f64,
    y: &DMatrix<f64>,
    f: &DMatrix<f64>,
    k: &DMatrix<f64>,
) -> Result<Vec<f64>, String> {
    let mut out = Vec::new();
    for (v, (a, b)) in corners.iter().enumerate() {
        let g = a * y + b * f;
        let blk = block(&(y * lambda), &g, y);
        let d: Vec<f64> = (0..blk.nrows()).map(|i| 1.0 / blk[(i, i)].sqrt()).collect();
        let scaled = DMatrix::from_fn(blk.nrows(), blk.ncols(), |i, j| blk[(i, j)] * d[i] * d[j]);
        let sym = (&scaled + scaled.transpose()) * 0.5;
        let lo = nalgebra::SymmetricEigen::new(sym)
            .eigenvalues
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        if !within(-lo, TOL) {
            return Err(format!("corner {v}: vertex LMI scaled min eigenvalue {lo:e}"));
        }
        let acl = a + b * k;
        let rho = acl.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max);
        if !within(rho, lambda.sqrt() + TOL) {
            return Err(format!("corner {v}: rho(A_v + B_v K) = {rho} > sqrt(lambda)"));
        }
        out.push(lo);
    }
    Ok(out)
}
