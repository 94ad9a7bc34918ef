//! A block-diagonal semidefinite program in LMI form and its primal-dual interior-point
//! solver.
//!
//! ```text
//! minimise cᵀx  subject to  S_j(x) = C_j + 𝒜_j(x) ⪰ 0,  j = 1…J,
//! 𝒜_j(x) = L_j(N x_lift) + Σ_{extra k} x_k E_jk,
//! ```
//!
//! where x = [x_lift, x_extra], N (q × p_lift) is a dense lifting (for Theorem 1: an
//! orthonormal basis of the solutions of its equality constraints), L_j: ℝ^q → 𝕊^{d_j} a
//! structured linear map given by its action and adjoint ([`LinearMap`], O(n³) each), and
//! E_jk sparse symmetric matrices ([`SparseTerm`]). Equality constraints are not part of
//! the form: they are eliminated by N before the solve.
//!
//! The solver is the homogeneous self-dual embedding of CVXOPT's `conelp` (Vandenberghe,
//! "The CVXOPT linear and quadratic cone program solvers", 2010) with G = −𝒜, h = C:
//!
//! ```text
//! [0]   [ 0    −𝒜*  c] [x]
//! [s] = [ 𝒜     0   C] [z]      s, z ⪰ 0, τ, κ ≥ 0,
//! [κ]   [−cᵀ  −⟨C,·⟩ 0] [τ]
//! ```
//!
//! Nesterov–Todd scaling per block (R with Rᵀ z R = R⁻¹ s R⁻ᵀ = Λ diagonal, from two
//! Cholesky factors and one SVD), Mehrotra predictor–corrector, and a Newton system reduced
//! to the p × p Schur complement H_kl = Σ_j ⟨A_jk, V_j A_jl V_j⟩, V_j = (R Rᵀ)⁻¹, which is
//! formed as Nᵀ [L*(V L(N e_k) V)]_k — each scaling is applied as two d×d products, never
//! as a Kronecker product — and factored by a dense Cholesky.

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};
use faer_lapack::small;

use crate::dense;

/// A linear map ℝ^q → symmetric d×d matrices, given by its action and its adjoint.
pub trait LinearMap: Sync + Send {
    /// Order d of the image matrices.
    fn dim(&self) -> usize;
    /// Length q of the argument.
    fn len_in(&self) -> usize;
    /// L(u), a symmetric d×d matrix.
    fn apply(&self, u: &[f64]) -> Mat<f64>;
    /// out += L*(t) for a symmetric d×d matrix t (⟨L*(t), u⟩ = ⟨t, L(u)⟩, Frobenius).
    fn adjoint_add(&self, t: MatRef<'_, f64>, out: &mut [f64]);
}

/// x_var · E with E symmetric, listed entry by entry (both triangles: (r, c, v) and (c, r, v)).
#[derive(Debug, Clone)]
pub struct SparseTerm {
    /// Index into x; must be an extra (non-lifted) variable.
    pub var: usize,
    pub entries: Vec<(usize, usize, f64)>,
}

/// One LMI block S_j(x) = C_j + L_j(N x_lift) + Σ x_k E_jk ⪰ 0.
pub struct Block {
    /// C_j (d×d, symmetric).
    pub constant: Mat<f64>,
    /// L_j; None when the block does not depend on the lifted variables.
    pub map: Option<Box<dyn LinearMap>>,
    pub sparse: Vec<SparseTerm>,
}

impl Block {
    pub fn dim(&self) -> usize {
        self.constant.nrows()
    }
}

/// The conic program (see the module documentation).
pub struct Sdp {
    /// N, q × p_lift (may have p_lift = 0 columns).
    pub lift: Mat<f64>,
    /// Number of extra variables (after the lifted ones).
    pub n_extra: usize,
    /// Objective c (length p_lift + n_extra); all zeros for a feasibility problem.
    pub c: Vec<f64>,
    pub blocks: Vec<Block>,
    /// A_jk = L_j(N e_k) for every block with a map and every lifted column, filled at the
    /// first Schur complement when they hold at most [`IMAGE_CACHE_ENTRIES`] numbers in all
    /// (small programs, where allocation, not arithmetic, dominates); they never change, and
    /// with them 𝒜 and 𝒜* are Σ_k x_k A_jk and ⟨A_jk, z_j⟩.
    /// Leave it `Default::default()`; the blocks must not change after the first
    /// [`Sdp::apply`], [`Sdp::adjoint`] or solve.
    pub images: std::sync::OnceLock<Option<Vec<Vec<Mat<f64>>>>>,
    /// The parallelism of every factorisation of the solve ([`crate::dense::parallelism`]).
    pub par: Par,
}

/// Largest Σ_j p_lift·d_j² for which [`Sdp::images`] is kept (the bundled plant: 1 536;
/// bench's n = 16 plant: 2.5·10⁵, not kept).
pub const IMAGE_CACHE_ENTRIES: usize = 1 << 16;

/// Why the solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Primal and dual residuals and the gap are within the tolerances.
    Solved,
    /// Progress stopped (step collapse or iteration limit) within the reduced tolerances
    /// (Clarabel's AlmostSolved).
    AlmostSolved,
    /// A certificate of primal infeasibility was found (z ⪰ 0, 𝒜*z ≈ 0, ⟨C, z⟩ < 0).
    PrimalInfeasible,
    /// Progress stopped (step collapse, a failed factorisation or the iteration limit) and the
    /// best certificate of primal infeasibility seen meets only the reduced tolerance
    /// (Clarabel's AlmostPrimalInfeasible): ‖𝒜*z‖ ≤ eps_infeas_reduced·(−⟨C, z⟩), which
    /// proves that no feasible x has ‖x‖ < (−⟨C, z⟩)/‖𝒜*z‖ (in the scaled program).
    AlmostPrimalInfeasible,
    /// A certificate of dual infeasibility was found (𝒜x ⪰ 0, cᵀx < 0).
    DualInfeasible,
    /// The iteration limit was reached first.
    MaxIterations,
    /// A factorisation failed or the step length collapsed.
    NumericalError,
    /// The problem data or the settings were rejected before any iteration.
    InvalidInput,
}

impl Status {
    /// Whether the status is a (full or reduced accuracy) infeasibility certificate, which
    /// comes without a point.
    pub fn is_infeasible(self) -> bool {
        matches!(
            self,
            Status::PrimalInfeasible | Status::AlmostPrimalInfeasible | Status::DualInfeasible
        )
    }
}

/// Stopping rules and limits; [`Settings::default`] mirrors Clarabel's defaults. Solved
/// also requires the point x/τ itself to satisfy every LMI to within eps_feas (relative).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Iteration limit (Clarabel: 200).
    pub max_iter: u32,
    /// Absolute duality gap tolerance (Clarabel: 1e-8).
    pub eps_abs: f64,
    /// Relative duality gap tolerance (Clarabel: 1e-8).
    pub eps_rel: f64,
    /// Relative primal and dual residual tolerance (Clarabel's eps_feas: 1e-8).
    pub eps_feas: f64,
    /// Infeasibility certificate tolerance (Clarabel's eps_primal_inf / eps_dual_inf: 1e-8).
    pub eps_infeas: f64,
    /// Reduced infeasibility tolerance for [`Status::AlmostPrimalInfeasible`] (Clarabel's
    /// reduced_tol_infeas_rel: 5e-5).
    pub eps_infeas_reduced: f64,
    /// Reduced tolerances for [`Status::AlmostSolved`] (Clarabel: 5e-5, 5e-5, 1e-4).
    pub eps_abs_reduced: f64,
    pub eps_rel_reduced: f64,
    pub eps_feas_reduced: f64,
    /// Fraction of the distance to the cone boundary taken per step (0.99).
    pub step_fraction: f64,
    /// Static regularisation of the Schur complement, relative to its largest diagonal entry.
    pub static_reg: f64,
    /// For Solved when the program has an objective (c ≠ 0), in place of eps_abs / eps_rel:
    /// the gap |cᵀx̄ + ⟨C, z̄⟩| relative to max(|cᵀx̄|, |⟨C, z̄⟩|) (1e-8), and
    /// [`OBJECTIVE_TERMS`] times that for the complementarity ⟨s̄, z̄⟩ and the residuals'
    /// share of the gap (see README.md, "Objectives"). AlmostSolved keeps the reduced
    /// tolerances.
    pub eps_rel_objective: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            max_iter: 200,
            eps_abs: 1e-8,
            eps_rel: 1e-8,
            eps_feas: 1e-8,
            eps_infeas: 1e-8,
            eps_infeas_reduced: 5e-5,
            eps_abs_reduced: 5e-5,
            eps_rel_reduced: 5e-5,
            eps_feas_reduced: 1e-4,
            step_fraction: 0.99,
            static_reg: 1e-13,
            eps_rel_objective: 1e-8,
        }
    }
}

impl Settings {
    /// Checks every tolerance is finite and positive, 0 < step_fraction < 1, max_iter ≥ 1.
    pub fn validate(&self) -> Result<(), String> {
        let pos = [
            ("eps_abs", self.eps_abs),
            ("eps_rel", self.eps_rel),
            ("eps_feas", self.eps_feas),
            ("eps_infeas", self.eps_infeas),
            ("eps_infeas_reduced", self.eps_infeas_reduced),
            ("eps_abs_reduced", self.eps_abs_reduced),
            ("eps_rel_reduced", self.eps_rel_reduced),
            ("eps_feas_reduced", self.eps_feas_reduced),
            ("eps_rel_objective", self.eps_rel_objective),
        ];
        for (name, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name}: must be a finite number > 0, got {v}"));
            }
        }
        if !(self.step_fraction > 0.0 && self.step_fraction < 1.0) {
            return Err(format!("step_fraction: must be in (0, 1), got {}", self.step_fraction));
        }
        if !(self.static_reg.is_finite() && self.static_reg >= 0.0) {
            return Err(format!(
                "static_reg: must be a finite number >= 0, got {}",
                self.static_reg
            ));
        }
        if self.max_iter == 0 {
            return Err("max_iter: must be at least 1".into());
        }
        Ok(())
    }
}

/// What one iteration reports to the progress callback (residuals are relative, as in the
/// stopping rules).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iteration {
    /// Iterations completed before this report (0: the starting point).
    pub iteration: u32,
    pub primal_residual: f64,
    pub dual_residual: f64,
    /// |cᵀx̄ + ⟨C, z̄⟩|, the absolute duality gap of the normalised iterate.
    pub gap: f64,
    /// μ = (⟨s, z⟩ + τκ)/(Σ d_j + 1).
    pub mu: f64,
    /// Step length of the previous iteration (0 at the start).
    pub step: f64,
}

/// The solver's result: the last iterate normalised by τ (x̄ = x/τ, z̄ = z/τ), or for an
/// infeasibility status the raw certificate direction.
#[derive(Debug, Clone)]
pub struct SdpSolution {
    pub status: Status,
    pub x: Vec<f64>,
    /// Dual variables, one per block.
    pub z: Vec<Mat<f64>>,
    pub iterations: u32,
    pub primal_residual: f64,
    pub dual_residual: f64,
    pub gap: f64,
    /// Why the input was rejected, for [`Status::InvalidInput`] and [`Status::NumericalError`].
    pub message: Option<String>,
}

// ---------- small dense helpers ----------

fn inner(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> f64 {
    let mut s = 0.0;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            s += a[(i, j)] * b[(i, j)];
        }
    }
    s
}

fn fro(a: MatRef<'_, f64>) -> f64 {
    inner(a, a).sqrt()
}

/// Frobenius norm.
pub fn fro_norm(a: &Mat<f64>) -> f64 {
    fro(a.as_ref())
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// a·b, sequential below 2²⁴ multiply-adds (faer's thread pool costs more than it saves
/// there, and the Schur complement is already parallel over its columns).
///
/// Below [`SMALL_PRODUCT`] multiply-adds the product is a plain column-by-column loop: at
/// the block orders of small plants (2n = 8 on the bundled one) faer's dispatch, SIMD set-up
/// and workspace cost more than the arithmetic.
pub fn mul(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let (m, k, n) = (a.nrows(), a.ncols(), b.ncols());
    let mut c = Mat::zeros(m, n);
    if m * k * n <= SMALL_PRODUCT {
        product_into(a, b, c.as_mut());
        return c;
    }
    let par = if m * k * n < 1 << 24 { Par::Seq } else { Par::rayon(0) };
    matmul(c.as_mut(), Accum::Replace, a, b, 1.0, par);
    c
}

/// Largest product (multiply-adds) that [`mul`] computes by its own loop: 16 × 16 × 16.
const SMALL_PRODUCT: usize = 4096;

/// (X + Xᵀ)/2.
pub fn sym(x: MatRef<'_, f64>) -> Mat<f64> {
    Mat::from_fn(x.nrows(), x.ncols(), |i, j| 0.5 * (x[(i, j)] + x[(j, i)]))
}

/// a · b · aᵀ for symmetric b, symmetrised.
fn congruence(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    sym_product(a, b, a.transpose())
}

/// (X + Xᵀ)/2 for X = l·m·r (square). When both products are small ([`SMALL_PRODUCT`]) and
/// the intermediates fit [`SMALL_TEMP`], they live on the stack and only the result is
/// allocated (the same loop and summation order as [`mul`]'s small path).
///
/// Computing only the lower triangle of the second product (faer's triangular product, half
/// its work) was tried: on random matrices it agrees to 1e-14, but single-input plants with
/// n = 10–13 of tests/fixtures/random_plants.json then stalled (NumericalError after ~170
/// iterations instead of Solved in ~11), so the symmetrised full product stays.
fn sym_product(l: MatRef<'_, f64>, m: MatRef<'_, f64>, r: MatRef<'_, f64>) -> Mat<f64> {
    let (p, k, q, n) = (l.nrows(), l.ncols(), m.ncols(), r.ncols());
    debug_assert!(m.nrows() == k && r.nrows() == q && p == n);
    if p * q > SMALL_TEMP || p * n > SMALL_TEMP || p * k * q > SMALL_PRODUCT || p * q * n > SMALL_PRODUCT {
        return sym(mul(mul(l, m).as_ref(), r).as_ref());
    }
    let mut t = [0.0; SMALL_TEMP];
    let mut x = [0.0; SMALL_TEMP];
    product_into(l, m, MatMut::from_column_major_slice_mut(&mut t[..p * q], p, q));
    let t = MatRef::from_column_major_slice(&t[..p * q], p, q);
    product_into(t, r, MatMut::from_column_major_slice_mut(&mut x[..p * n], p, n));
    Mat::from_fn(p, n, |i, j| 0.5 * (x[i + j * p] + x[j + i * p]))
}

/// s ← s + x·a, in place (`s += a * x` would allocate the product first).
fn add_scaled(mut s: MatMut<'_, f64>, a: MatRef<'_, f64>, x: f64) {
    for (mut sj, aj) in s.as_mut().col_iter_mut().zip(a.col_iter()) {
        sj.as_mut().iter_mut().zip(aj.iter()).for_each(|(s, &a)| *s += x * a);
    }
}

/// Largest intermediate (entries) that [`sym_product`] keeps on the stack: 32 × 32.
const SMALL_TEMP: usize = 1024;

/// c ← c + a·b, column by column (skipping zero entries of b, which the lifted images have
/// many of). Contiguous columns (a and c column-major, the usual case) run as slice loops,
/// which the compiler vectorises; a transposed a falls back to strided iterators.
fn product_into(a: MatRef<'_, f64>, b: MatRef<'_, f64>, mut c: MatMut<'_, f64>) {
    let a_cols = a.row_stride() == 1;
    for (mut cj, bj) in c.as_mut().col_iter_mut().zip(b.col_iter()) {
        for (ap, &bpj) in a.col_iter().zip(bj.iter()) {
            if bpj == 0.0 {
                continue;
            }
            match (a_cols, cj.as_mut().try_as_col_major_mut()) {
                (true, Some(cs)) => {
                    let ap = ap.try_as_col_major().expect("row stride 1").as_slice();
                    cs.as_slice_mut().iter_mut().zip(ap).for_each(|(c, &a)| *c += a * bpj);
                }
                _ => cj.as_mut().iter_mut().zip(ap.iter()).for_each(|(c, &a)| *c += a * bpj),
            }
        }
    }
}

/// Whether v is exactly the identity (the starting point's scaling, V = I, where
/// V A V = A needs no products).
fn is_identity(v: &Mat<f64>) -> bool {
    v.nrows() == v.ncols()
        && (0..v.ncols()).all(|j| (0..v.nrows()).all(|i| v[(i, j)] == if i == j { 1.0 } else { 0.0 }))
}

/// The smallest eigenvalue of the symmetric matrix whose lower triangle is `x`; `None` when
/// an entry is not finite or the eigensolver fails. Orders up to `small::SMALL_EIG` go to
/// faer-lapack's unblocked tridiagonal QL kernel (on x scaled by its largest entry), which
/// allocates nothing; larger ones to faer's eigensolver with parallelism `par`.
fn min_eig(x: MatRef<'_, f64>, par: Par) -> Option<f64> {
    let d = x.nrows();
    if d <= small::SMALL_EIG {
        let mut big = 0.0_f64;
        for j in 0..d {
            for i in j..d {
                let v = x[(i, j)];
                if !v.is_finite() {
                    return None;
                }
                big = big.max(v.abs());
            }
        }
        if big == 0.0 {
            return Some(0.0);
        }
        let mut scaled = [0.0; small::SMALL_EIG * small::SMALL_EIG];
        for j in 0..d {
            for i in j..d {
                scaled[i + j * d] = x[(i, j)] / big;
            }
        }
        let scaled = MatRef::from_column_major_slice(&scaled[..d * d], d, d);
        let mut w = [0.0; small::SMALL_EIG];
        if small::sym_eigenvalues(scaled, &mut w) {
            return Some(w[0] * big);
        }
    }
    dense::sym_eigenvalues(x, par)?.into_iter().reduce(f64::min)
}

// ---------- operators of the program ----------

impl Sdp {
    pub fn n_lift(&self) -> usize {
        self.lift.ncols()
    }
    pub fn n_vars(&self) -> usize {
        self.n_lift() + self.n_extra
    }
    /// Whether c ≠ 0 (an optimisation, not a feasibility problem): then [`Settings::eps_rel_objective`]
    /// decides Solved, and the search direction's Δs comes from the primal equation.
    pub fn has_objective(&self) -> bool {
        self.c.iter().any(|&v| v != 0.0)
    }

    /// Shapes, finiteness and index ranges.
    pub fn validate(&self) -> Result<(), String> {
        if self.c.len() != self.n_vars() {
            return Err(format!("c has length {}, expected {}", self.c.len(), self.n_vars()));
        }
        if self.blocks.is_empty() {
            return Err("no LMI blocks".into());
        }
        for (j, b) in self.blocks.iter().enumerate() {
            let d = b.dim();
            if b.constant.ncols() != d {
                return Err(format!("block {j}: constant is not square"));
            }
            if let Some(m) = &b.map {
                if m.dim() != d || m.len_in() != self.lift.nrows() {
                    return Err(format!("block {j}: map shape does not match"));
                }
            }
            for t in &b.sparse {
                if t.var < self.n_lift() || t.var >= self.n_vars() {
                    return Err(format!(
                        "block {j}: sparse term on variable {} outside the extra range",
                        t.var
                    ));
                }
                if t.entries.iter().any(|&(r, c, v)| r >= d || c >= d || !v.is_finite()) {
                    return Err(format!("block {j}: sparse entry out of range or not finite"));
                }
            }
        }
        Ok(())
    }

    fn lifted(&self, x: &[f64]) -> Vec<f64> {
        let q = self.lift.nrows();
        let mut u = vec![0.0; q];
        for (k, &xk) in x[..self.n_lift()].iter().enumerate() {
            if xk != 0.0 {
                for (ui, ni) in u.iter_mut().zip(self.lift.col_as_slice(k)) {
                    *ui += xk * ni;
                }
            }
        }
        u
    }

    /// 𝒜_j(x) for every block (no constant).
    pub fn apply(&self, x: &[f64]) -> Vec<Mat<f64>> {
        let images = self.images();
        let u = if images.is_some() { vec![] } else { self.lifted(x) };
        self.blocks
            .iter()
            .enumerate()
            .map(|(j, b)| {
                let d = b.dim();
                let mut s = match (&b.map, images) {
                    // Σ_k x_k A_jk.
                    (Some(_), Some(im)) => {
                        let mut s = Mat::zeros(d, d);
                        for (ak, &xk) in im[j].iter().zip(x) {
                            if xk != 0.0 {
                                add_scaled(s.as_mut(), ak.as_ref(), xk);
                            }
                        }
                        s
                    }
                    (Some(m), None) => m.apply(&u),
                    (None, _) => Mat::zeros(d, d),
                };
                for t in &b.sparse {
                    for &(r, c, v) in &t.entries {
                        s[(r, c)] += v * x[t.var];
                    }
                }
                s
            })
            .collect()
    }

    /// 𝒜*(z) = Σ_j 𝒜_j*(z_j).
    pub fn adjoint(&self, z: &[Mat<f64>]) -> Vec<f64> {
        let images = self.images();
        let mut g = vec![0.0; if images.is_some() { 0 } else { self.lift.nrows() }];
        let mut out = vec![0.0; self.n_vars()];
        for (j, (b, zj)) in self.blocks.iter().zip(z).enumerate() {
            match (&b.map, images) {
                // ⟨A_jk, z_j⟩.
                (Some(_), Some(im)) => {
                    for (o, ak) in out.iter_mut().zip(&im[j]) {
                        *o += inner(ak.as_ref(), zj.as_ref());
                    }
                }
                (Some(m), None) => m.adjoint_add(zj.as_ref(), &mut g),
                (None, _) => {}
            }
            for t in &b.sparse {
                out[t.var] += t.entries.iter().map(|&(r, c, v)| v * zj[(r, c)]).sum::<f64>();
            }
        }
        if images.is_none() {
            for (k, o) in out[..self.n_lift()].iter_mut().enumerate() {
                *o += dot(self.lift.col_as_slice(k), &g);
            }
        }
        out
    }

    /// [`Sdp::images`], computed on first use (None when too large to keep).
    fn images(&self) -> Option<&Vec<Vec<Mat<f64>>>> {
        self.images
            .get_or_init(|| {
                let pl = self.n_lift();
                let size: usize = self
                    .blocks
                    .iter()
                    .filter(|b| b.map.is_some())
                    .map(|b| pl * b.dim() * b.dim())
                    .sum();
                (size <= IMAGE_CACHE_ENTRIES).then(|| {
                    self.blocks
                        .iter()
                        .map(|b| match &b.map {
                            Some(m) => (0..pl).map(|k| m.apply(self.lift.col_as_slice(k))).collect(),
                            None => Vec::new(),
                        })
                        .collect()
                })
            })
            .as_ref()
    }

    /// With the images A_jk cached: H_kl += ⟨A_jk, sym(V A_jl V)⟩ directly (p² inner
    /// products of d×d matrices, no adjoint and no lifting product), and the cross terms
    /// with the block's sparse terms.
    fn schur_add_cached(&self, b: &Block, images: &[Mat<f64>], vj: &Mat<f64>, h: &mut Mat<f64>) {
        let identity = is_identity(vj);
        for (l, al) in images.iter().enumerate() {
            let t = if identity {
                al.clone()
            } else {
                sym_product(vj.as_ref(), al.as_ref(), vj.as_ref())
            };
            for (k, ak) in images[..=l].iter().enumerate() {
                let val = inner(ak.as_ref(), t.as_ref());
                h[(k, l)] += val;
                if k != l {
                    h[(l, k)] += val;
                }
            }
            for st in &b.sparse {
                let val: f64 = st.entries.iter().map(|&(r, c, w)| w * t[(c, r)]).sum();
                h[(l, st.var)] += val;
                h[(st.var, l)] += val;
            }
        }
    }

    /// Adds Σ_j ⟨A_jk, V_j A_jl V_j⟩ to h (p × p). The lifted columns k are split over the
    /// available threads: each forms V L(N e_k) V (two d×d products) and its adjoint.
    /// With [`Sdp::images`] kept, directly ([`Sdp::schur_add_cached`]).
    fn schur_add(&self, v: &[Mat<f64>], h: &mut Mat<f64>) {
        let pl = self.n_lift();
        let q = self.lift.nrows();
        let images = self.images();
        let mut g = Mat::<f64>::zeros(q, if images.is_some() { 0 } else { pl });
        for (j, (b, vj)) in self.blocks.iter().zip(v).enumerate() {
            if let (Some(im), true) = (images, b.map.is_some()) {
                self.schur_add_cached(b, &im[j], vj, h);
            } else if let Some(m) = &b.map {
                // Threads only pay off beyond ~10⁷ multiply-adds per block (a spawn costs tens
                // of µs; the bundled plant's whole solve takes a few ms).
                let d = b.dim();
                let threads = if pl * d * d * d < 10_000_000 {
                    1
                } else {
                    std::thread::available_parallelism()
                        .map_or(1, |t| t.get())
                        .min(pl.max(1))
                };
                let chunk = pl.div_ceil(threads.max(1)).max(1);
                let identity = is_identity(vj);
                let column = |k: usize| -> SchurColumn {
                    let ak = m.apply(self.lift.col_as_slice(k));
                    let t = if identity {
                        ak
                    } else {
                        sym_product(vj.as_ref(), ak.as_ref(), vj.as_ref())
                    };
                    let mut gk = vec![0.0; q];
                    m.adjoint_add(t.as_ref(), &mut gk);
                    let cross = b
                        .sparse
                        .iter()
                        .map(|st| (st.var, st.entries.iter().map(|&(r, c, w)| w * t[(c, r)]).sum()))
                        .collect();
                    (gk, cross)
                };
                let results: Vec<Vec<SchurColumn>> = if threads == 1 {
                    vec![(0..pl).map(column).collect()]
                } else {
                    std::thread::scope(|sc| {
                        let handles: Vec<_> = (0..pl)
                            .step_by(chunk)
                            .map(|k0| {
                                let column = &column;
                                sc.spawn(move || (k0..(k0 + chunk).min(pl)).map(column).collect::<Vec<_>>())
                            })
                            .collect();
                        handles.into_iter().map(|h| h.join().expect("Schur worker")).collect()
                    })
                };
                for (k, (gk, cross)) in results.into_iter().flatten().enumerate() {
                    for (gi, x) in g.col_as_slice_mut(k).iter_mut().zip(gk) {
                        *gi += x;
                    }
                    for (var, val) in cross {
                        h[(k, var)] += val;
                        h[(var, k)] += val;
                    }
                }
            }
            for (a, sa) in b.sparse.iter().enumerate() {
                for sb in &b.sparse[a..] {
                    let mut val = 0.0;
                    for &(r, c, w) in &sa.entries {
                        for &(r2, c2, w2) in &sb.entries {
                            val += w * w2 * vj[(c, r2)] * vj[(c2, r)];
                        }
                    }
                    h[(sa.var, sb.var)] += val;
                    if sa.var != sb.var {
                        h[(sb.var, sa.var)] += val;
                    }
                }
            }
        }
        if pl > 0 && images.is_none() {
            let hl = mul(self.lift.transpose(), g.as_ref());
            for j in 0..pl {
                for i in 0..pl {
                    h[(i, j)] += 0.5 * (hl[(i, j)] + hl[(j, i)]);
                }
            }
        }
    }

    /// The lower Cholesky factor of the regularised Schur complement.
    fn schur(&self, v: &[Mat<f64>], reg: f64) -> Option<Mat<f64>> {
        let p = self.n_vars();
        let mut h = Mat::<f64>::zeros(p, p);
        self.schur_add(v, &mut h);
        let dmax = (0..p)
            .map(|i| h[(i, i)].abs())
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        for i in 0..p {
            h[(i, i)] += reg * dmax;
        }
        for attempt in 0..4 {
            if let Some(l) = dense::cholesky_lower(h.as_ref(), self.par) {
                return Some(l);
            }
            let bump = dmax * 1e-12 * 100f64.powi(attempt);
            for i in 0..p {
                h[(i, i)] += bump;
            }
        }
        None
    }
}

// ---------- Nesterov–Todd scaling ----------

/// R with Rᵀ z R = R⁻¹ s R⁻ᵀ = diag(λ); G = R Rᵀ satisfies G z G = s.
struct Scaling {
    r: Mat<f64>,
    /// R⁻ᵀ.
    rit: Mat<f64>,
    lam: Vec<f64>,
    /// G = R Rᵀ.
    g: Mat<f64>,
    /// V = G⁻¹ = R⁻ᵀ R⁻¹.
    v: Mat<f64>,
    par: Par,
}

impl Scaling {
    fn new(s: &Mat<f64>, z: &Mat<f64>, par: Par) -> Option<Scaling> {
        let l1 = dense::cholesky_lower(s.as_ref(), par)?;
        let l2 = dense::cholesky_lower(z.as_ref(), par)?;
        let m = mul(l2.transpose(), l1.as_ref());
        let svd = dense::svd(m.as_ref(), par)?;
        let d = s.nrows();
        let lam = svd.s;
        if lam.iter().any(|&l| !(l > 0.0 && l.is_finite())) {
            return None;
        }
        let isq: Vec<f64> = lam.iter().map(|l| 1.0 / l.sqrt()).collect();
        let lv = mul(l1.as_ref(), svd.v.as_ref());
        let lu = mul(l2.as_ref(), svd.u.as_ref());
        let r = Mat::from_fn(d, d, |i, j| lv[(i, j)] * isq[j]);
        let rit = Mat::from_fn(d, d, |i, j| lu[(i, j)] * isq[j]);
        let g = sym(mul(r.as_ref(), r.transpose()).as_ref());
        let v = sym(mul(rit.as_ref(), rit.transpose()).as_ref());
        Some(Scaling { r, rit, lam, g, v, par })
    }
    /// R⁻¹ Δs R⁻ᵀ.
    fn scale_s(&self, ds: &Mat<f64>) -> Mat<f64> {
        congruence(self.rit.transpose(), ds.as_ref())
    }
    /// Rᵀ Δz R.
    fn scale_z(&self, dz: &Mat<f64>) -> Mat<f64> {
        congruence(self.r.transpose(), dz.as_ref())
    }
    /// Largest α with Λ + α·x ⪰ 0 (∞ when x ⪰ 0).
    fn max_step(&self, x: &Mat<f64>) -> Option<f64> {
        let d = self.lam.len();
        let isq: Vec<f64> = self.lam.iter().map(|l| 1.0 / l.sqrt()).collect();
        let y = Mat::from_fn(d, d, |i, j| x[(i, j)] * isq[i] * isq[j]);
        let e = min_eig(y.as_ref(), self.par)?;
        Some(if e < 0.0 { -1.0 / e } else { f64::INFINITY })
    }
}

/// L*(V L(N e_k) V) for one column k, and its products with the block's sparse terms.
type SchurColumn = (Vec<f64>, Vec<(usize, f64)>);

/// The largest step along a direction, and the direction's Δs̃, Δz̃ in scaled coordinates.
type ScaledStep = (f64, Vec<Mat<f64>>, Vec<Mat<f64>>);

/// A search direction of the embedding.
struct Dir {
    x: Vec<f64>,
    s: Vec<Mat<f64>>,
    z: Vec<Mat<f64>>,
    tau: f64,
    kappa: f64,
}

/// The current iterate and its residuals.
struct State {
    x: Vec<f64>,
    s: Vec<Mat<f64>>,
    z: Vec<Mat<f64>>,
    tau: f64,
    kappa: f64,
}

struct Residuals {
    /// r_x = −𝒜*(z) + cτ.
    rx: Vec<f64>,
    /// r_z = s − 𝒜(x) − Cτ.
    rz: Vec<Mat<f64>>,
    /// r_τ = κ + cᵀx + ⟨C, z⟩.
    rtau: f64,
    pres: f64,
    dres: f64,
    gap: f64,
    /// ⟨C, z⟩ and 𝒜*(z) for the infeasibility test.
    cz: f64,
    az_norm: f64,
    cx: f64,
    ax_minus_s_norm: f64,
    /// ⟨s̄, z̄⟩ and |⟨x̄, r̄_x⟩| + |⟨z̄, r̄_z⟩| (x̄ = x/τ, r̄ = r/τ): the normalised gap is
    /// cᵀx̄ + ⟨C, z̄⟩ = ⟨s̄, z̄⟩ + ⟨x̄, r̄_x⟩ − ⟨z̄, r̄_z⟩.
    sz: f64,
    residual_gap: f64,
}

/// The best primal infeasibility certificate so far: (‖𝒜*z‖/(−⟨C, z⟩), x, z, iteration).
type Certificate = (f64, Vec<f64>, Vec<Mat<f64>>, u32);

/// Solves the program from the standard starting point; `progress` is called once per
/// iteration (and once for the starting point).
pub fn solve(sdp: &Sdp, settings: &Settings, progress: &mut dyn FnMut(&Iteration)) -> SdpSolution {
    let fail = |status, msg: String| SdpSolution {
        status,
        x: vec![],
        z: vec![],
        iterations: 0,
        primal_residual: f64::NAN,
        dual_residual: f64::NAN,
        gap: f64::NAN,
        message: Some(msg),
    };
    if let Err(e) = settings.validate().and_then(|_| sdp.validate()) {
        return fail(Status::InvalidInput, e);
    }
    let Some(mut st) = start(sdp, settings) else {
        return fail(Status::NumericalError, "no starting point (singular 𝒜*𝒜)".into());
    };
    let nu: f64 = sdp.blocks.iter().map(|b| b.dim() as f64).sum::<f64>() + 1.0;
    let c_norm = norm(&sdp.c);
    let h_norm = sdp
        .blocks
        .iter()
        .map(|b| fro(b.constant.as_ref()).powi(2))
        .sum::<f64>()
        .sqrt();
    let mut step = 0.0;
    let mut small_steps = 0;
    let mut best_cert: Option<Certificate> = None;
    let objective = sdp.has_objective();
    for iter in 0..=settings.max_iter {
        let res = residuals(sdp, &st, c_norm, h_norm);
        let mu = (st
            .s
            .iter()
            .zip(&st.z)
            .map(|(s, z)| inner(s.as_ref(), z.as_ref()))
            .sum::<f64>()
            + st.tau * st.kappa)
            / nu;
        progress(&Iteration {
            iteration: iter,
            primal_residual: res.pres,
            dual_residual: res.dres,
            gap: res.gap,
            mu,
            step,
        });
        let finish = |status, st: &State| {
            let (x, z) = match status {
                Status::PrimalInfeasible | Status::AlmostPrimalInfeasible | Status::DualInfeasible => {
                    (st.x.clone(), st.z.clone())
                }
                _ => (
                    st.x.iter().map(|v| v / st.tau).collect(),
                    st.z.iter().map(|z| z * (1.0 / st.tau)).collect(),
                ),
            };
            SdpSolution {
                status,
                x,
                z,
                iterations: iter,
                primal_residual: res.pres,
                dual_residual: res.dres,
                gap: res.gap,
                message: None,
            }
        };
        let gap_rel = res.gap / (res.cx.abs().min(res.cz.abs()) / st.tau).max(1.0);
        let converged = |feas: f64, abs: f64, rel: f64| {
            res.pres <= feas && res.dres <= feas && (res.gap <= abs || gap_rel <= rel) && point_feasible(sdp, &st, feas)
        };
        let solved = match objective {
            false => converged(settings.eps_feas, settings.eps_abs, settings.eps_rel),
            true => {
                converged(settings.eps_feas, 0.0, f64::INFINITY)
                    && objective_converged(&res, st.tau, settings.eps_rel_objective)
            }
        };
        if solved {
            return finish(Status::Solved, &st);
        }
        let almost = || {
            converged(
                settings.eps_feas_reduced,
                settings.eps_abs_reduced,
                settings.eps_rel_reduced,
            )
        };
        // As Clarabel: certificates are only looked for once κ/τ > 1.
        let infeasible_looking = st.kappa > st.tau;
        if infeasible_looking && res.cz < 0.0 && res.az_norm <= settings.eps_infeas * -res.cz {
            return finish(Status::PrimalInfeasible, &st);
        }
        if infeasible_looking && res.cz < 0.0 {
            let ratio = res.az_norm / -res.cz;
            if best_cert.as_ref().map_or(true, |b| ratio < b.0) {
                best_cert = Some((ratio, st.x.clone(), st.z.clone(), iter));
            }
        }
        if infeasible_looking && res.cx < 0.0 && res.ax_minus_s_norm <= settings.eps_infeas * -res.cx {
            return finish(Status::DualInfeasible, &st);
        }
        let stop = |status, msg: &str| {
            if almost() {
                finish(Status::AlmostSolved, &st)
            } else if let Some((ratio, x, z, at)) = best_cert.clone().filter(|b| b.0 <= settings.eps_infeas_reduced) {
                let mut out = finish(Status::AlmostPrimalInfeasible, &st);
                out.x = x;
                out.z = z;
                out.message = Some(format!(
                    "{msg}; certificate of primal infeasibility of reduced accuracy at iteration {at}: ‖𝒜*z‖/(−⟨C, z⟩) = {ratio:.1e}"
                ));
                out
            } else {
                let mut out = finish(status, &st);
                out.message = Some(msg.into());
                out
            }
        };
        if iter == settings.max_iter {
            return stop(Status::MaxIterations, "iteration limit");
        }
        let mut trial = State {
            x: st.x.clone(),
            s: st.s.clone(),
            z: st.z.clone(),
            tau: st.tau,
            kappa: st.kappa,
        };
        match iterate(sdp, settings, &mut trial, &res, mu) {
            Some(a) => step = a,
            None => {
                return stop(
                    Status::NumericalError,
                    "a scaling or Schur complement factorisation failed",
                )
            }
        }
        small_steps = if step < 1e-8 { small_steps + 1 } else { 0 };
        if small_steps >= 5 {
            return stop(Status::NumericalError, "the step length collapsed");
        }
        st = trial;
    }
    unreachable!("the loop returns at iter == max_iter")
}

/// Solved's gap test for a program with an objective, relative to the objective itself (no
/// absolute branch, no floor of one: a small optimum must be as accurate as a large one):
/// |cᵀx̄ + ⟨C, z̄⟩| ≤ eps·scale, scale = max(|cᵀx̄|, |⟨C, z̄⟩|). The normalised gap is
/// ⟨s̄, z̄⟩ + ⟨x̄, r̄_x⟩ − ⟨z̄, r̄_z⟩, and near these optima the complementarity ⟨s̄, z̄⟩ and
/// ⟨x̄, r̄_x⟩ cancel to a gap 30× smaller than either (the dual residual stalls at ~1e-10
/// relative while ‖x̄‖ is ~1e4), so ⟨s̄, z̄⟩ and |⟨x̄, r̄_x⟩| + |⟨z̄, r̄_z⟩| must also be
/// ≤ [`OBJECTIVE_TERMS`]·eps·scale: they stall at 2e-8 – 1.0e-7 of the objective (the cost
/// programs of tests/objectives.rs, bench's n = 16 and 32) while the gap goes on to 1e-9.
fn objective_converged(res: &Residuals, tau: f64, eps: f64) -> bool {
    let scale = res.cx.abs().max(res.cz.abs()) / tau;
    let terms = OBJECTIVE_TERMS * eps * scale;
    res.gap <= eps * scale && res.sz <= terms && res.residual_gap <= terms
}

/// How much larger than the gap ⟨s̄, z̄⟩ and the residuals' share of it may be for Solved
/// in a program with an objective ([`Settings::eps_rel_objective`]).
pub const OBJECTIVE_TERMS: f64 = 100.0;

/// Whether every block C_j + 𝒜_j(x/τ) itself (not only the slack s/τ) has
/// λ_min ≥ −eps·‖·‖_F: a feasibility problem is only solved by a point that satisfies it.
fn point_feasible(sdp: &Sdp, st: &State, eps: f64) -> bool {
    let xbar: Vec<f64> = st.x.iter().map(|v| v / st.tau).collect();
    sdp.blocks.iter().zip(sdp.apply(&xbar)).all(|(b, a)| {
        let m = &b.constant + &a;
        min_eig(m.as_ref(), sdp.par).is_some_and(|e| e >= -eps * fro(m.as_ref()))
    })
}

fn residuals(sdp: &Sdp, st: &State, c_norm: f64, h_norm: f64) -> Residuals {
    let ax = sdp.apply(&st.x);
    let az = sdp.adjoint(&st.z);
    let rx: Vec<f64> = az.iter().zip(&sdp.c).map(|(a, c)| -a + c * st.tau).collect();
    let rz: Vec<Mat<f64>> = sdp
        .blocks
        .iter()
        .zip(&st.s)
        .zip(&ax)
        .map(|((b, s), a)| s - a - &b.constant * st.tau)
        .collect();
    let cz: f64 = sdp
        .blocks
        .iter()
        .zip(&st.z)
        .map(|(b, z)| inner(b.constant.as_ref(), z.as_ref()))
        .sum();
    let cx = dot(&sdp.c, &st.x);
    let rtau = st.kappa + cx + cz;
    let sq = |v: &[Mat<f64>]| v.iter().map(|m| fro(m.as_ref()).powi(2)).sum::<f64>().sqrt();
    let (xn, sn, zn) = (norm(&st.x) / st.tau, sq(&st.s) / st.tau, sq(&st.z) / st.tau);
    let pres = sq(&rz) / st.tau / (1.0 + h_norm + xn + sn).max(1.0);
    let dres = norm(&rx) / st.tau / (1.0 + c_norm + xn + zn).max(1.0);
    let gap = (cx + cz).abs() / st.tau;
    let ax_minus_s: Vec<Mat<f64>> = ax.iter().zip(&st.s).map(|(a, s)| a - s).collect();
    let t2 = st.tau * st.tau;
    let sz =
        st.s.iter()
            .zip(&st.z)
            .map(|(s, z)| inner(s.as_ref(), z.as_ref()))
            .sum::<f64>()
            / t2;
    let zr: f64 = st.z.iter().zip(&rz).map(|(z, r)| inner(z.as_ref(), r.as_ref())).sum();
    let residual_gap = (dot(&st.x, &rx).abs() + zr.abs()) / t2;
    Residuals {
        sz,
        residual_gap,
        rx,
        rz,
        rtau,
        pres,
        dres,
        gap,
        cz,
        az_norm: norm(&az),
        cx,
        ax_minus_s_norm: sq(&ax_minus_s),
    }
}

/// CVXOPT's starting point: x least squares for S(x) ≈ 0, z least norm with 𝒜*z = c, each
/// shifted into the interior.
fn start(sdp: &Sdp, settings: &Settings) -> Option<State> {
    let eye: Vec<Mat<f64>> = sdp.blocks.iter().map(|b| Mat::identity(b.dim(), b.dim())).collect();
    let llt = sdp.schur(&eye, settings.static_reg.max(1e-12))?;
    let minus_c: Vec<Mat<f64>> = sdp.blocks.iter().map(|b| &b.constant * -1.0).collect();
    let x = dense::cholesky_solve(llt.as_ref(), &sdp.adjoint(&minus_c), sdp.par);
    let ax = sdp.apply(&x);
    let mut s: Vec<Mat<f64>> = sdp.blocks.iter().zip(&ax).map(|(b, a)| &b.constant + a).collect();
    let w = dense::cholesky_solve(llt.as_ref(), &sdp.c, sdp.par);
    let mut z = sdp.apply(&w);
    for v in [&mut s, &mut z] {
        let mut shift = f64::NEG_INFINITY;
        let mut nrm = 0.0f64;
        for m in v.iter() {
            shift = shift.max(-min_eig(m.as_ref(), sdp.par)?);
            nrm = nrm.max(fro(m.as_ref()));
        }
        let shift = if shift >= -1e-8 * nrm.max(1.0) {
            1.0 + shift
        } else {
            0.0
        };
        for m in v.iter_mut() {
            for i in 0..m.nrows() {
                m[(i, i)] += shift;
            }
        }
    }
    Some(State {
        x,
        s,
        z,
        tau: 1.0,
        kappa: 1.0,
    })
}

/// A solution x of the Schur system and its Δz = sign·V 𝒜(x) V + (a constant), corrected so
/// that the Δz actually computed satisfies 𝒜*Δz = target: δ = H⁻¹ sign (target − 𝒜*Δz),
/// x += δ, 𝒜x += 𝒜δ, Δz += sign·V 𝒜δ V. Forming Δz = V(· − 𝒜x)V cancels in the directions
/// where V is large (near the optimum of a program with an objective), and the dual residual
/// then grew by ×7 per iteration on the bundled plant's cost; the correction is formed
/// without that cancellation (δ is small). Two rounds.
fn correct_dual(
    sdp: &Sdp,
    llt: &Mat<f64>,
    sc: &[Scaling],
    sign: f64,
    target: &[f64],
    (x, ax, dz): (&mut Vec<f64>, &mut Vec<Mat<f64>>, &mut Vec<Mat<f64>>),
) {
    for _ in 0..2 {
        let r: Vec<f64> = target
            .iter()
            .zip(sdp.adjoint(dz))
            .map(|(t, a)| sign * (t - a))
            .collect();
        let delta = dense::cholesky_solve(llt.as_ref(), &r, sdp.par);
        let ad = sdp.apply(&delta);
        x.iter_mut().zip(&delta).for_each(|(x, d)| *x += d);
        for ((w, (a, d)), z) in sc.iter().zip(ax.iter_mut().zip(&ad)).zip(dz.iter_mut()) {
            *a += d;
            *z += congruence(w.v.as_ref(), d.as_ref()) * sign;
        }
    }
}

/// One Mehrotra predictor–corrector iteration; returns the step length taken.
fn iterate(sdp: &Sdp, settings: &Settings, st: &mut State, res: &Residuals, mu: f64) -> Option<f64> {
    let sc: Vec<Scaling> =
        st.s.iter()
            .zip(&st.z)
            .map(|(s, z)| Scaling::new(s, z, sdp.par))
            .collect::<Option<_>>()?;
    let vs: Vec<Mat<f64>> = sc.iter().map(|w| w.v.clone()).collect();
    let llt = sdp.schur(&vs, settings.static_reg)?;
    // The τ column: H v = 𝒜*(V C V) + c, Δz_v = V(𝒜v − C)V.
    let vcv: Vec<Mat<f64>> = sdp
        .blocks
        .iter()
        .zip(&sc)
        .map(|(b, w)| congruence(w.v.as_ref(), b.constant.as_ref()))
        .collect();
    let mut rhs_v = sdp.adjoint(&vcv);
    for (r, c) in rhs_v.iter_mut().zip(&sdp.c) {
        *r += c;
    }
    let objective = sdp.has_objective();
    let v = dense::cholesky_solve(llt.as_ref(), &rhs_v, sdp.par);
    let av = sdp.apply(&v);
    let dz_v: Vec<Mat<f64>> = sdp
        .blocks
        .iter()
        .zip(&sc)
        .zip(&av)
        .map(|((b, w), a)| congruence(w.v.as_ref(), (a - &b.constant).as_ref()))
        .collect();
    let (mut v, mut av, mut dz_v) = (v, av, dz_v);
    if objective {
        correct_dual(sdp, &llt, &sc, 1.0, &sdp.c, (&mut v, &mut av, &mut dz_v));
    }
    let c_dzv: f64 = sdp
        .blocks
        .iter()
        .zip(&dz_v)
        .map(|(b, d)| inner(b.constant.as_ref(), d.as_ref()))
        .sum();
    let denom = -st.kappa / st.tau - dot(&sdp.c, &v) + c_dzv;

    let solve_dir = |eta: f64, ds: &[Mat<f64>], dtau: f64| -> Dir {
        // δ = Λ ⊘ d_s, Q = R δ Rᵀ.
        let q: Vec<Mat<f64>> = sc
            .iter()
            .zip(ds)
            .map(|(w, d)| {
                let n = w.lam.len();
                let delta = Mat::from_fn(n, n, |i, j| 2.0 * d[(i, j)] / (w.lam[i] + w.lam[j]));
                congruence(w.r.as_ref(), delta.as_ref())
            })
            .collect();
        let t: Vec<Mat<f64>> = sc
            .iter()
            .zip(&q)
            .zip(&res.rz)
            .map(|((w, q), rz)| congruence(w.v.as_ref(), (rz * eta + q).as_ref()))
            .collect();
        let mut rhs = sdp.adjoint(&t);
        for (r, rx) in rhs.iter_mut().zip(&res.rx) {
            *r -= eta * rx;
        }
        let mut u = dense::cholesky_solve(llt.as_ref(), &rhs, sdp.par);
        let mut au = sdp.apply(&u);
        let mut dz_u: Vec<Mat<f64>> = sc
            .iter()
            .zip(&q)
            .zip(&res.rz)
            .zip(&au)
            .map(|(((w, q), rz), a)| congruence(w.v.as_ref(), (rz * eta + q - a).as_ref()))
            .collect();
        if objective {
            let target: Vec<f64> = res.rx.iter().map(|r| eta * r).collect();
            correct_dual(sdp, &llt, &sc, -1.0, &target, (&mut u, &mut au, &mut dz_u));
        }
        let c_dzu: f64 = sdp
            .blocks
            .iter()
            .zip(&dz_u)
            .map(|(b, d)| inner(b.constant.as_ref(), d.as_ref()))
            .sum();
        let d_tau = (-eta * res.rtau - dot(&sdp.c, &u) - c_dzu - dtau / st.tau) / denom;
        let x: Vec<f64> = u.iter().zip(&v).map(|(a, b)| a - d_tau * b).collect();
        let z: Vec<Mat<f64>> = dz_u.iter().zip(&dz_v).map(|(a, b)| a + b * d_tau).collect();
        // Δs = 𝒜Δx + CΔτ − η r_z, the primal equation, for a program with an objective: its
        // solution lies on the boundary, where V is ill-conditioned and Q − G Δz G (the same
        // Δs in exact arithmetic) loses the primal residual (it grew from 1e-9 to 0.2 on the
        // bundled plant's cost). Feasibility problems keep the complementarity form.
        let s: Vec<Mat<f64>> = if objective {
            sdp.blocks
                .iter()
                .zip(au.iter().zip(&av))
                .zip(&res.rz)
                .map(|((b, (au, av)), rz)| sym((au - av * d_tau + &b.constant * d_tau - rz * eta).as_ref()))
                .collect()
        } else {
            sc.iter()
                .zip(&q)
                .zip(&z)
                .map(|((w, q), dz)| q - congruence(w.g.as_ref(), dz.as_ref()))
                .collect()
        };
        let d_kappa = (dtau - st.kappa * d_tau) / st.tau;
        Dir {
            x,
            s,
            z,
            tau: d_tau,
            kappa: d_kappa,
        }
    };
    let max_step = |d: &Dir| -> Option<ScaledStep> {
        let mut a = f64::INFINITY;
        let ss: Vec<Mat<f64>> = sc.iter().zip(&d.s).map(|(w, x)| w.scale_s(x)).collect();
        let zz: Vec<Mat<f64>> = sc.iter().zip(&d.z).map(|(w, x)| w.scale_z(x)).collect();
        for (w, (x, y)) in sc.iter().zip(ss.iter().zip(&zz)) {
            a = a.min(w.max_step(x)?).min(w.max_step(y)?);
        }
        if d.tau < 0.0 {
            a = a.min(-st.tau / d.tau);
        }
        if d.kappa < 0.0 {
            a = a.min(-st.kappa / d.kappa);
        }
        Some((a, ss, zz))
    };
    // Predictor.
    let ds_aff: Vec<Mat<f64>> = sc
        .iter()
        .map(|w| {
            let n = w.lam.len();
            Mat::from_fn(n, n, |i, j| if i == j { -w.lam[i] * w.lam[i] } else { 0.0 })
        })
        .collect();
    let aff = solve_dir(1.0, &ds_aff, -st.tau * st.kappa);
    let (a_aff, ss, zz) = max_step(&aff)?;
    let a_aff = a_aff.min(1.0);
    let sigma = (1.0 - a_aff).powi(3).clamp(0.0, 1.0);
    // Corrector: d_s = −Λ² + σμI − sym(Δs̃_a Δz̃_a).
    let ds: Vec<Mat<f64>> = sc
        .iter()
        .zip(ss.iter().zip(&zz))
        .map(|(w, (s, z))| {
            let n = w.lam.len();
            let p = mul(s.as_ref(), z.as_ref());
            Mat::from_fn(n, n, |i, j| {
                let base = if i == j { -w.lam[i] * w.lam[i] + sigma * mu } else { 0.0 };
                base - 0.5 * (p[(i, j)] + p[(j, i)])
            })
        })
        .collect();
    let dir = solve_dir(1.0 - sigma, &ds, -st.tau * st.kappa + sigma * mu - aff.tau * aff.kappa);
    let (a_max, _, _) = max_step(&dir)?;
    let a = (settings.step_fraction * a_max).min(1.0);
    if !a.is_finite() {
        return None;
    }
    for (x, dx) in st.x.iter_mut().zip(&dir.x) {
        *x += a * dx;
    }
    for (s, ds) in st.s.iter_mut().zip(&dir.s) {
        *s = sym((&*s + ds * a).as_ref());
    }
    for (z, dz) in st.z.iter_mut().zip(&dir.z) {
        *z = sym((&*z + dz * a).as_ref());
    }
    st.tau += a * dir.tau;
    st.kappa += a * dir.kappa;
    Some(a)
}

#[cfg(test)]
pub(crate) mod tests {
    //! The small-order paths of the dense kernels against faer's general routines.
    use super::*;

    /// A deterministic m × n matrix with entries in [−1, 1) (a linear congruential generator).
    pub(crate) fn matrix(m: usize, n: usize, seed: u64) -> Mat<f64> {
        let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        Mat::from_fn(m, n, |_, _| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        })
    }

    fn faer_product(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
        let mut c = Mat::zeros(a.nrows(), b.ncols());
        matmul(c.as_mut(), Accum::Replace, a, b, 1.0, Par::Seq);
        c
    }

    fn rel(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
        fro((a - b).as_ref()) / fro(b.as_ref()).max(f64::MIN_POSITIVE)
    }

    #[test]
    fn small_products_equal_faers_with_plain_and_transposed_factors() {
        for (m, k, n) in [(1, 1, 1), (3, 5, 2), (8, 8, 8), (16, 16, 16), (7, 40, 3), (20, 20, 20)] {
            let (a, at, b) = (matrix(m, k, 1), matrix(k, m, 2), matrix(k, n, 3));
            assert!(rel(&mul(a.as_ref(), b.as_ref()), &faer_product(a.as_ref(), b.as_ref())) < 1e-15);
            let (x, y) = (
                mul(at.transpose(), b.as_ref()),
                faer_product(at.transpose(), b.as_ref()),
            );
            assert!(rel(&x, &y) < 1e-15, "{m}×{k}×{n} transposed: {}", rel(&x, &y));
        }
    }

    #[test]
    fn sym_product_is_the_symmetrised_triple_product() {
        for d in [1, 4, 8, 16, 17, 33, 64, 128] {
            let (l, m) = (matrix(d, d, 4), matrix(d, d, 5));
            let m = sym(m.as_ref());
            let want = sym(faer_product(faer_product(l.as_ref(), m.as_ref()).as_ref(), l.transpose()).as_ref());
            let got = congruence(l.as_ref(), m.as_ref());
            assert!(rel(&got, &want) < 1e-14, "d = {d}: {}", rel(&got, &want));
            assert_eq!(got, got.transpose().to_owned(), "d = {d}: not symmetric");
            // A transposed factor (the scalings' R⁻¹ Δs R⁻ᵀ).
            let want_t = sym(faer_product(faer_product(l.transpose(), m.as_ref()).as_ref(), l.as_ref()).as_ref());
            let got_t = congruence(l.transpose(), m.as_ref());
            assert!(
                rel(&got_t, &want_t) < 1e-14,
                "transposed, d = {d}: {}",
                rel(&got_t, &want_t)
            );
            // The Schur complement's form: V A V with V symmetric (large path from d = 33).
            let v = sym(l.as_ref());
            let want = sym(faer_product(faer_product(v.as_ref(), m.as_ref()).as_ref(), v.as_ref()).as_ref());
            let got = sym_product(v.as_ref(), m.as_ref(), v.as_ref());
            assert!(rel(&got, &want) < 1e-14, "V A V, d = {d}: {}", rel(&got, &want));
            assert_eq!(got, got.transpose().to_owned(), "V A V, d = {d}: not symmetric");
        }
    }

    #[test]
    fn min_eig_of_small_blocks_equals_faers_at_every_scale() {
        for d in 1..=12 {
            for (seed, scale) in [(6, 1.0), (7, 1e-9), (8, 1e9)] {
                let x = sym(matrix(d, d, seed + d as u64).as_ref()) * scale;
                let want = x
                    .self_adjoint_eigenvalues(faer::Side::Lower)
                    .unwrap()
                    .into_iter()
                    .fold(f64::INFINITY, f64::min);
                let got = min_eig(x.as_ref(), Par::Seq).unwrap();
                assert!(
                    (got - want).abs() <= 1e-13 * fro(x.as_ref()),
                    "d = {d}, scale {scale}: {got} vs {want}"
                );
            }
        }
        assert_eq!(min_eig(Mat::<f64>::zeros(3, 3).as_ref(), Par::Seq), Some(0.0));
        let mut nan = Mat::<f64>::identity(3, 3);
        nan[(2, 1)] = f64::NAN;
        assert_eq!(min_eig(nan.as_ref(), Par::Seq), None);
    }
}
