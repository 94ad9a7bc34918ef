//! Theorem 1 of the paper as a [`crate::sdp::Sdp`], with its equality constraint eliminated.
//!
//! A Y + B F = Y − 2αΣ splits into a symmetric part, which defines
//! Σ = sym((I − A) Y − B F)/(2α) = (Y − sym(H))/(2α), H = A Y + B F, and an antisymmetric
//! part H − Hᵀ = 0: n(n−1)/2 homogeneous conditions on u = (svec Y, vec F) (svec: the upper
//! triangle, off-diagonal entries scaled by √2, so that ‖u‖ = ‖(Y, F)‖_F). With a fixed
//! gain, F − K Y = 0 adds m·n more. An orthonormal basis N of their solutions (column-pivoted
//! QR of the constraint matrix, once) is the lifting of the SDP: u = N x_lift, so every
//! iterate satisfies the equality exactly and the Schur complement has only dim N columns
//! (n + m·n for a free gain) plus, in the full formulation, the n(n+1)/2 entries of M.
//! Z = Y − 2αΣ = sym(H).

use crate::dense;
use crate::sdp::{mul, Block, LinearMap, Sdp, SparseTerm};
use faer::{Mat, Par};
use nalgebra::{DMatrix, DVector};

/// Which of ngdctl's two equivalent conic programs to pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Formulation {
    /// Y, Σ, M, F and the three 2n×2n LMIs of Theorem 1.
    #[default]
    Full,
    /// Σ eliminated, M dropped: [[λY, Z], [Z, Y]] ⪰ 0 and Σ − W ⪰ 0 (M rebuilt afterwards by
    /// the caller, e.g. `ngdctl::ngd::sdp::complete_reduced`).
    Reduced,
}

/// A linear combination y·Y + σ·Σ + z·Z of Theorem 1's n×n matrices (as functions of u).
#[derive(Debug, Clone, Copy, Default)]
pub struct Lin {
    pub y: f64,
    pub sigma: f64,
    pub z: f64,
}

const fn lin(y: f64, sigma: f64, z: f64) -> Lin {
    Lin { y, sigma, z }
}

/// The map u = (svec Y, vec F) ↦ [[L11, L12], [L12, L22]] (or the single n×n L11), each
/// part a [`Lin`]. Costs two n×n products each way.
pub struct Theorem1Map {
    n: usize,
    m: usize,
    a: Mat<f64>,
    b: Mat<f64>,
    alpha: f64,
    /// [L11] or [L11, L12, L22].
    parts: Vec<Lin>,
}

/// Position of Y_ab (a ≤ b) in svec order.
fn tri_index(a: usize, b: usize) -> usize {
    let (a, b) = if a <= b { (a, b) } else { (b, a) };
    b * (b + 1) / 2 + a
}

impl Theorem1Map {
    fn tri(&self) -> usize {
        self.n * (self.n + 1) / 2
    }
    /// Y (n×n) and F (m×n) from u.
    fn unpack(&self, u: &[f64]) -> (Mat<f64>, Mat<f64>) {
        let (n, m) = (self.n, self.m);
        let r = std::f64::consts::FRAC_1_SQRT_2;
        let y = Mat::from_fn(n, n, |i, j| {
            let v = u[tri_index(i, j)];
            if i == j {
                v
            } else {
                v * r
            }
        });
        let t = self.tri();
        let f = Mat::from_fn(m, n, |i, j| u[t + j * m + i]);
        (y, f)
    }
    /// Y, Σ, Z at u.
    fn matrices(&self, u: &[f64]) -> (Mat<f64>, Mat<f64>, Mat<f64>, Mat<f64>) {
        let (y, f) = self.unpack(u);
        let h = mul(self.a.as_ref(), y.as_ref()) + mul(self.b.as_ref(), f.as_ref());
        let z = crate::sdp::sym(h.as_ref());
        let sigma = (&y - &z) * (0.5 / self.alpha);
        (y, f, sigma, z)
    }
    fn combine(&self, l: Lin, y: &Mat<f64>, s: &Mat<f64>, z: &Mat<f64>) -> Mat<f64> {
        let n = self.n;
        Mat::from_fn(n, n, |i, j| l.y * y[(i, j)] + l.sigma * s[(i, j)] + l.z * z[(i, j)])
    }
}

impl LinearMap for Theorem1Map {
    fn dim(&self) -> usize {
        if self.parts.len() == 1 {
            self.n
        } else {
            2 * self.n
        }
    }
    fn len_in(&self) -> usize {
        self.tri() + self.m * self.n
    }
    fn apply(&self, u: &[f64]) -> Mat<f64> {
        let n = self.n;
        let (y, _, s, z) = self.matrices(u);
        let p11 = self.combine(self.parts[0], &y, &s, &z);
        if self.parts.len() == 1 {
            return p11;
        }
        let p12 = self.combine(self.parts[1], &y, &s, &z);
        let p22 = self.combine(self.parts[2], &y, &s, &z);
        Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
            (true, true) => p11[(i, j)],
            (true, false) => p12[(i, j - n)],
            (false, true) => p12[(j, i - n)],
            (false, false) => p22[(i - n, j - n)],
        })
    }
    fn adjoint_add(&self, t: faer::MatRef<'_, f64>, out: &mut [f64]) {
        let n = self.n;
        // X_Y, X_Σ, X_Z: the symmetric matrices paired with Y, Σ and Z.
        let mut xs = [Mat::<f64>::zeros(n, n), Mat::zeros(n, n), Mat::zeros(n, n)];
        let mut add = |l: Lin, w: f64, blk: &dyn Fn(usize, usize) -> f64| {
            for (x, c) in xs.iter_mut().zip([l.y, l.sigma, l.z]) {
                if c != 0.0 {
                    for j in 0..n {
                        for i in 0..n {
                            x[(i, j)] += w * c * blk(i, j);
                        }
                    }
                }
            }
        };
        if self.parts.len() == 1 {
            add(self.parts[0], 1.0, &|i, j| 0.5 * (t[(i, j)] + t[(j, i)]));
        } else {
            add(self.parts[0], 1.0, &|i, j| 0.5 * (t[(i, j)] + t[(j, i)]));
            add(self.parts[1], 2.0, &|i, j| 0.5 * (t[(i, j + n)] + t[(j, i + n)]));
            add(self.parts[2], 1.0, &|i, j| {
                0.5 * (t[(i + n, j + n)] + t[(j + n, i + n)])
            });
        }
        let [xy, xsig, xz] = xs;
        // ⟨X_Σ, Σ⟩ + ⟨X_Z, Z⟩ = ⟨X_Σ/(2α), Y⟩ + ⟨Q, A Y + B F⟩ with Q = X_Z − X_Σ/(2α).
        let k = 0.5 / self.alpha;
        let q = &xz - &xsig * k;
        let gy = &xy + &xsig * k + mul(self.a.transpose(), q.as_ref());
        let gf = mul(self.b.transpose(), q.as_ref());
        let r2 = std::f64::consts::SQRT_2;
        for b in 0..n {
            for a in 0..=b {
                let v = if a == b {
                    gy[(a, a)]
                } else {
                    (gy[(a, b)] + gy[(b, a)]) / r2
                };
                out[tri_index(a, b)] += v;
            }
        }
        let tri = self.tri();
        for j in 0..n {
            for i in 0..self.m {
                out[tri + j * self.m + i] += gf[(i, j)];
            }
        }
    }
}

/// The map of one limit block on u = (svec Y, vec F) (see [`Limits`]; the constant part,
/// with its unit corner, is the block's [`Block::constant`]). O(n²) each way.
struct LimitMap {
    n: usize,
    m: usize,
    kind: LimitKind,
}

enum LimitKind {
    /// u ↦ [[0, c·f_r], [c·f_rᵀ, Y]], (n+1)×(n+1), f_r row r of F; c = 0 for an x0 block.
    Bordered { row: usize, coef: f64 },
    /// u ↦ −c·Y_jj, 1×1.
    Diagonal { j: usize, coef: f64 },
    /// u ↦ [[0, F], [Fᵀ, Y]], (m+n)×(m+n) (the cost's (X) block, X in sparse terms).
    Gain,
}

impl LinearMap for LimitMap {
    fn dim(&self) -> usize {
        match self.kind {
            LimitKind::Bordered { .. } => self.n + 1,
            LimitKind::Diagonal { .. } => 1,
            LimitKind::Gain => self.n + self.m,
        }
    }
    fn len_in(&self) -> usize {
        self.n * (self.n + 1) / 2 + self.m * self.n
    }
    fn apply(&self, u: &[f64]) -> Mat<f64> {
        let (n, m, tri) = (self.n, self.m, self.n * (self.n + 1) / 2);
        let r = std::f64::consts::FRAC_1_SQRT_2;
        match self.kind {
            LimitKind::Bordered { row, coef } => Mat::from_fn(n + 1, n + 1, |i, j| match (i, j) {
                (0, 0) => 0.0,
                (0, j) | (j, 0) => coef * u[tri + (j - 1) * m + row],
                (i, j) if i == j => u[tri_index(i - 1, i - 1)],
                (i, j) => r * u[tri_index(i - 1, j - 1)],
            }),
            LimitKind::Diagonal { j, coef } => Mat::from_fn(1, 1, |_, _| -coef * u[tri_index(j, j)]),
            LimitKind::Gain => Mat::from_fn(m + n, m + n, |i, j| match (i < m, j < m) {
                (true, true) => 0.0,
                (true, false) => u[tri + (j - m) * m + i],
                (false, true) => u[tri + (i - m) * m + j],
                (false, false) if i == j => u[tri_index(i - m, i - m)],
                (false, false) => r * u[tri_index(i - m, j - m)],
            }),
        }
    }
    fn adjoint_add(&self, t: faer::MatRef<'_, f64>, out: &mut [f64]) {
        let (n, m, tri) = (self.n, self.m, self.n * (self.n + 1) / 2);
        let r = std::f64::consts::FRAC_1_SQRT_2;
        match self.kind {
            LimitKind::Bordered { row, coef } => {
                for b in 0..n {
                    for a in 0..=b {
                        out[tri_index(a, b)] += match a == b {
                            true => t[(a + 1, a + 1)],
                            false => r * (t[(a + 1, b + 1)] + t[(b + 1, a + 1)]),
                        };
                    }
                    if coef != 0.0 {
                        out[tri + b * m + row] += coef * (t[(0, b + 1)] + t[(b + 1, 0)]);
                    }
                }
            }
            LimitKind::Diagonal { j, coef } => out[tri_index(j, j)] -= coef * t[(0, 0)],
            LimitKind::Gain => {
                for b in 0..n {
                    for a in 0..=b {
                        out[tri_index(a, b)] += match a == b {
                            true => t[(m + a, m + a)],
                            false => r * (t[(m + a, m + b)] + t[(m + b, m + a)]),
                        };
                    }
                    for i in 0..m {
                        out[tri + b * m + i] += t[(i, m + b)] + t[(m + b, i)];
                    }
                }
            }
        }
    }
}

/// The blocks of [`Limits`] for the balanced problem (x̂ = D⁻¹x, û = S⁻¹u,
/// Y = w·DŶD, F = w·SF̂D; [`Units`]): x0ᵀY⁻¹x0 ≤ 1 ⇔ ξᵀŶ⁻¹ξ ≤ 1 with ξ = D⁻¹x0/√w;
/// f_iY⁻¹f_iᵀ ≤ ū_i² ⇔ f̂_iŶ⁻¹f̂_iᵀ ≤ (ū_i/(S_ii√w))²; Y_jj ≤ x̄_j² ⇔ Ŷ_jj ≤ (x̄_j/(d_j√w))².
/// Each with a unit corner: [[1, ξᵀ], [ξ, Ŷ]], [[1, f̂_i/û_i], [f̂_iᵀ/û_i, Ŷ]], 1 − Ŷ_jj/x̂_j².
/// The x0 blocks come with any finite limit, or always with `always_x0` (the effort).
fn limit_blocks(lim: &Limits, units: &Units, n: usize, m: usize, always_x0: bool) -> Vec<Block> {
    if !lim.is_active() && !always_x0 {
        return vec![];
    }
    let rw = units.w.sqrt();
    let map = |kind| Some(Box::new(LimitMap { n, m, kind }) as Box<dyn LinearMap>);
    let corner = |d: usize| Mat::from_fn(d, d, |i, j| if i == 0 && j == 0 { 1.0 } else { 0.0 });
    let mut blocks = Vec::new();
    for x in &lim.x0 {
        let xi: Vec<f64> = (0..n).map(|j| x[j] / (units.d[j] * rw)).collect();
        blocks.push(Block {
            constant: Mat::from_fn(n + 1, n + 1, |i, j| match (i, j) {
                (0, 0) => 1.0,
                (0, j) => xi[j - 1],
                (i, 0) => xi[i - 1],
                _ => 0.0,
            }),
            map: map(LimitKind::Bordered { row: 0, coef: 0.0 }),
            sparse: vec![],
        });
    }
    for (i, u) in lim.finite_inputs() {
        let uhat = u / (units.s[i] * rw);
        blocks.push(Block {
            constant: corner(n + 1),
            map: map(LimitKind::Bordered {
                row: i,
                coef: 1.0 / uhat,
            }),
            sparse: vec![],
        });
    }
    for (j, x) in lim.finite_states() {
        let xhat = x / (units.d[j] * rw);
        blocks.push(Block {
            constant: corner(1),
            map: map(LimitKind::Diagonal {
                j,
                coef: 1.0 / (xhat * xhat),
            }),
            sparse: vec![],
        });
    }
    blocks
}

/// Theorem 1's data (original coordinates; the solver rescales internally).
#[derive(Debug, Clone)]
pub struct Problem {
    /// n×n state matrix.
    pub a: DMatrix<f64>,
    /// n×m input matrix.
    pub b: DMatrix<f64>,
    /// n×n noise covariance W (symmetric positive definite).
    pub w: DMatrix<f64>,
    /// Step size α > 0.
    pub alpha: f64,
    /// Contraction rate 0 < λ < 1.
    pub lambda: f64,
    /// Some(K) (m×n): add F = K Y (the search for Y, Σ, M representing a given gain; with an
    /// objective, that gain's cost bound or effort).
    pub fixed_gain: Option<DMatrix<f64>>,
    pub formulation: Formulation,
    /// Input and state limits and the initial states they hold from (none by default).
    pub limits: Limits,
    /// What the design minimises ([`Objective::Feasible`] by default: Theorem 1 as printed).
    /// [`Objective::Cost`] and [`Objective::Effort`] always pose the reduced program
    /// (M absent, [`Point::m`] = None, the caller completes M), whatever `formulation` says.
    pub objective: Objective,
}

/// The design objective: a design is the optimum of the stated SDP (ngdctl's objectives
/// spec). Every program has the variables Y ∈ 𝕊ⁿ, F ∈ ℝ^{m×n} (K = F Y⁻¹), Z = AY + BF
/// symmetric, Σ = (Y − Z)/(2α), and the constraints T(α, λ): (L1) [[λY, Z], [Z, Y]] ⪰ 0,
/// (LW) Σ − (1 + δ)W ⪰ 0 with δ = [`REDUCED_LIMIT_MARGIN`], plus the limit blocks of
/// [`Limits`] when a limit is finite. Values are in the plant's units.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Objective {
    /// Theorem 1 as printed, zero objective (a feasibility problem) in the chosen
    /// [`Formulation`]; [`crate::Solution::objective_value`] is None.
    #[default]
    Feasible,
    /// Minimise J = tr(QY) + 2 tr(NF) + tr(RX) over T(α, λ), the limits, (C)
    /// [[Y − W, Z], [Z, Y]] ⪰ 0 (Y ⪰ A_cl Y A_clᵀ + W, hence Y ⪰ Σ∞) and (X)
    /// [[X, F], [Fᵀ, Y]] ⪰ 0 (X ⪰ K Y Kᵀ), X ∈ 𝕊ᵐ: J bounds the stationary cost
    /// E[xᵀQx + 2xᵀNu + uᵀRu] of u = Kx. Q (n×n) and R (m×m) symmetric, N n×m; the caller
    /// checks [[Q, N], [Nᵀ, R]] ⪰ 0.
    Cost {
        q: DMatrix<f64>,
        r: DMatrix<f64>,
        n: DMatrix<f64>,
    },
    /// Minimise γ over T(α, λ), (X0) [[1, x0ᵀ], [x0, Y]] ⪰ 0 for every x0 point (always,
    /// limits or not), the limits, and (G) [[γ, f_i/s_i], [f_iᵀ/s_i, Y]] ⪰ 0 per input i
    /// (f_i Y⁻¹ f_iᵀ ≤ γ s_i², s_i = ū_i where finite, else 1): from the x0 set,
    /// |u_i(k)| ≤ s_i √γ for all k ≥ 0 (noise-free). Needs at least one x0 point. On the
    /// bundled plant and bench's random plants γ keeps decreasing as Y grows (no minimiser):
    /// the returned point keeps the guarantee, but its γ depends on where the solver stops
    /// (README.md, "Objectives").
    Effort,
}

impl Objective {
    /// Whether the program has an objective (then it is posed in the reduced form).
    pub fn is_optimisation(&self) -> bool {
        !matches!(self, Objective::Feasible)
    }

    /// Shapes, finiteness, Q and R symmetric; Effort needs an x0 point.
    fn validate(&self, n: usize, m: usize, limits: &Limits) -> Result<(), String> {
        match self {
            Objective::Feasible => Ok(()),
            Objective::Effort if limits.x0.is_empty() => {
                Err("x0: the effort objective needs at least one initial state".into())
            }
            Objective::Effort => Ok(()),
            Objective::Cost { q, r, n: cross } => {
                for (name, mat, shape) in [("Q", q, (n, n)), ("R", r, (m, m)), ("N", cross, (n, m))] {
                    if mat.shape() != shape {
                        let (a, b) = shape;
                        return Err(format!(
                            "cost {name}: must be {a}x{b}, got {}x{}",
                            mat.nrows(),
                            mat.ncols()
                        ));
                    }
                    if mat.iter().any(|v| !v.is_finite()) {
                        return Err(format!("cost {name}: every entry must be finite"));
                    }
                }
                for (name, mat) in [("Q", q), ("R", r)] {
                    if (mat - mat.transpose()).amax() > 1e-12 * mat.amax() {
                        return Err(format!("cost {name}: must be symmetric"));
                    }
                }
                Ok(())
            }
        }
    }
}

/// Actuator and state limits in the plant's units, and the initial states x0 they are
/// guaranteed from (ngdctl's docs/theory.md (e)): with any finite limit the program gets,
/// on Y and F,
///
/// ```text
/// (X0) [[1, x0ᵀ], [x0, Y]] ⪰ 0 per x0 point          (x0ᵀ Y⁻¹ x0 ≤ 1),
/// (U)  [[1, f_i/ū_i], [f_iᵀ/ū_i, Y]] ⪰ 0 per finite ū_i (f_i Y⁻¹ f_iᵀ ≤ ū_i², f_i row i of F),
/// (S)  1 − Y_jj/x̄_j² ≥ 0 per finite x̄_j              (Y_jj ≤ x̄_j²),
/// ```
///
/// each written with a unit constant corner so that a tiny or huge limit keeps its block's
/// entries of order one, and the reduced formulation asks Σ − W ⪰ δW
/// ([`REDUCED_LIMIT_MARGIN`]) so that M is rebuilt without rescaling (Y, F, Σ), which (U)
/// and (S) forbid. Without a finite limit nothing is added, not even (X0) (except for
/// [`Objective::Effort`], which always has the (X0) blocks).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Limits {
    /// ū_i > 0 per input (+∞: unlimited); empty: no input limit.
    pub inputs: Vec<f64>,
    /// x̄_j > 0 per state (+∞: unlimited); empty: no state limit.
    pub states: Vec<f64>,
    /// The initial states (each of length n); at least one when a limit is finite.
    pub x0: Vec<DVector<f64>>,
}

impl Limits {
    /// Whether some limit is finite (then the limit blocks are added).
    pub fn is_active(&self) -> bool {
        self.inputs.iter().chain(&self.states).any(|v| v.is_finite())
    }
    /// (i, ū_i) of the finite input limits.
    pub fn finite_inputs(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.inputs.iter().copied().enumerate().filter(|(_, u)| u.is_finite())
    }
    /// (j, x̄_j) of the finite state limits.
    pub fn finite_states(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.states.iter().copied().enumerate().filter(|(_, x)| x.is_finite())
    }
    /// Lengths (m or empty, n or empty, x0 of length n), every limit > 0 (+∞ allowed),
    /// x0 finite and not empty when a limit is finite.
    fn validate(&self, n: usize, m: usize) -> Result<(), String> {
        for (name, v, len) in [("input_limits", &self.inputs, m), ("state_limits", &self.states, n)] {
            if !v.is_empty() && v.len() != len {
                return Err(format!("{name}: must have {len} entries (or none), got {}", v.len()));
            }
            if let Some(bad) = v.iter().find(|x| x.is_nan() || **x <= 0.0) {
                return Err(format!("{name}: every limit must be > 0 (inf: none), got {bad}"));
            }
        }
        if let Some(x) = self
            .x0
            .iter()
            .find(|x| x.len() != n || x.iter().any(|v| !v.is_finite()))
        {
            return Err(format!("x0: every point must have {n} finite entries, got {}", x.len()));
        }
        if self.is_active() && self.x0.is_empty() {
            return Err("x0: a finite limit needs at least one initial state".into());
        }
        Ok(())
    }
}

/// δ of the reduced formulation's Σ − W ⪰ δW when a limit is active (as ngdctl's
/// `ngd::sdp::REDUCED_LIMIT_MARGIN`): it tightens every limit by a factor √(1 + δ) at most.
pub const REDUCED_LIMIT_MARGIN: f64 = 1e-6;

impl Problem {
    /// Theorem 1 for (A, B, W, α, λ) with the defaults: free gain, [`Formulation::Full`], no
    /// limits, [`Objective::Feasible`] (set the other fields with struct update syntax).
    pub fn new(a: DMatrix<f64>, b: DMatrix<f64>, w: DMatrix<f64>, alpha: f64, lambda: f64) -> Problem {
        Problem {
            a,
            b,
            w,
            alpha,
            lambda,
            fixed_gain: None,
            formulation: Formulation::default(),
            limits: Limits::default(),
            objective: Objective::default(),
        }
    }

    /// Shapes, finiteness, α > 0, 0 < λ < 1, W symmetric with a positive diagonal, and the
    /// objective's data ([`Objective`]).
    pub fn validate(&self) -> Result<(), String> {
        let n = self.a.nrows();
        if n == 0 || self.a.ncols() != n {
            return Err(format!("A: must be square and non-empty, got {}x{}", n, self.a.ncols()));
        }
        if self.b.nrows() != n || self.b.ncols() == 0 {
            return Err(format!(
                "B: must be {n}xm with m >= 1, got {}x{}",
                self.b.nrows(),
                self.b.ncols()
            ));
        }
        if self.w.shape() != (n, n) {
            return Err(format!("W: must be {n}x{n}, got {}x{}", self.w.nrows(), self.w.ncols()));
        }
        if let Some(k) = &self.fixed_gain {
            if k.shape() != (self.b.ncols(), n) {
                return Err(format!(
                    "K: must be {}x{n}, got {}x{}",
                    self.b.ncols(),
                    k.nrows(),
                    k.ncols()
                ));
            }
        }
        let finite = |m: &DMatrix<f64>| m.iter().all(|x| x.is_finite());
        if !(finite(&self.a) && finite(&self.b) && finite(&self.w) && self.fixed_gain.as_ref().map_or(true, finite)) {
            return Err("A, B, W and K must be finite".into());
        }
        if (0..n).any(|i| self.w[(i, i)] <= 0.0) || (&self.w - self.w.transpose()).amax() > 1e-12 * self.w.amax() {
            return Err("W: must be symmetric with a positive diagonal".into());
        }
        if !(self.alpha.is_finite() && self.alpha > 0.0) {
            return Err(format!("alpha: must be a finite number > 0, got {}", self.alpha));
        }
        if !(self.lambda > 0.0 && self.lambda < 1.0) {
            return Err(format!("lambda: must be in (0, 1), got {}", self.lambda));
        }
        self.limits.validate(n, self.b.ncols())?;
        self.objective.validate(n, self.b.ncols(), &self.limits)
    }
}

fn to_faer(m: &DMatrix<f64>) -> Mat<f64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

/// Orthonormal basis (q × dim) of {u : E u = 0} for Eᵀ (q × r, r < q): with Eᵀ = Q R the
/// null space is Q[:, rank..]. An unpivoted blocked QR (matrix–matrix work) is used when
/// every |R_ii| exceeds 1e-8·max|R_ii| (Eᵀ of full column rank); otherwise a column-pivoted
/// QR decides the rank (#|R_ii| > 1e-10·|R_00|). Only the trailing q − rank columns of Q
/// are formed. Either way E·N = O(ε‖E‖) (Householder QR is backward stable).
pub fn null_space(et: &Mat<f64>, par: Par) -> Mat<f64> {
    let (q, r) = (et.nrows(), et.ncols());
    if r == 0 {
        return Mat::identity(q, q);
    }
    if r < q {
        let qr = dense::qr(et.as_ref(), false, par);
        let diag: Vec<f64> = qr.r_diag.iter().map(|d| d.abs()).collect();
        let max = diag.iter().copied().fold(0.0, f64::max);
        if max > 0.0 && diag.iter().all(|&d| d > 1e-8 * max) {
            return trailing_q(qr.basis.as_ref(), qr.coeff.as_ref(), r, par);
        }
    }
    let qr = dense::qr(et.as_ref(), true, par);
    let r0 = qr.r_diag[0].abs();
    let rank = qr.r_diag.iter().filter(|d| d.abs() > 1e-10 * r0).count();
    trailing_q(qr.basis.as_ref(), qr.coeff.as_ref(), rank, par)
}

/// Columns rank.. of the q×q orthogonal factor given by its block Householder sequence
/// (faer's Q_basis and Q_coeff): Q applied to [0; I].
fn trailing_q(basis: faer::MatRef<'_, f64>, coeff: faer::MatRef<'_, f64>, rank: usize, par: Par) -> Mat<f64> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::householder;
    let q = basis.nrows();
    let k = q - rank;
    let mut out = Mat::<f64>::zeros(q, k);
    for j in 0..k {
        out[(rank + j, j)] = 1.0;
    }
    let scratch =
        householder::apply_block_householder_sequence_on_the_left_in_place_scratch::<f64>(q, coeff.nrows(), k);
    householder::apply_block_householder_sequence_on_the_left_in_place_with_conj(
        basis,
        coeff,
        faer::Conj::No,
        out.as_mut(),
        par,
        MemStack::new(&mut MemBuffer::new(scratch)),
    );
    out
}

/// An exact change of units: x̂ = D⁻¹x, û = S⁻¹u, Ŵ = D⁻¹WD⁻¹/w, so Â = D⁻¹AD,
/// B̂ = D⁻¹BS, K̂ = S⁻¹KD, and Y = w·DŶD, F = w·SF̂D, Σ = w·DΣ̂D, M = w·DM̂D. D balances
/// the rows and columns of A together with the noise standard deviations (Osborne's
/// iteration in powers of two, noise counted in the rows), S gives B̂ unit columns, w gives
/// Ŵ a unit largest diagonal entry. Badly scaled state units otherwise let an almost-zero Y
/// pass the absolute part of the stopping rules.
#[derive(Debug, Clone)]
pub struct Units {
    pub d: Vec<f64>,
    pub s: Vec<f64>,
    pub w: f64,
}

fn pow2(x: f64) -> f64 {
    if x.is_finite() && x > 0.0 {
        2f64.powi(x.log2().round() as i32)
    } else {
        1.0
    }
}

impl Units {
    pub fn balance(a: &DMatrix<f64>, b: &DMatrix<f64>, w: &DMatrix<f64>) -> Units {
        let (n, m) = (a.nrows(), b.ncols());
        let mut d = vec![1.0; n];
        let wmax = (0..n).map(|i| w[(i, i)]).fold(0.0, f64::max).max(f64::MIN_POSITIVE);
        let noise: Vec<f64> = (0..n).map(|i| (w[(i, i)] / wmax).max(0.0).sqrt()).collect();
        for _ in 0..30 {
            let mut changed = false;
            for i in 0..n {
                let r: f64 = (0..n)
                    .filter(|&j| j != i)
                    .map(|j| a[(i, j)].abs() * d[j] / d[i])
                    .sum::<f64>()
                    + noise[i] / d[i];
                let c: f64 = (0..n).filter(|&j| j != i).map(|j| a[(j, i)].abs() * d[i] / d[j]).sum();
                if r > 0.0 && c > 0.0 {
                    let f = pow2((r / c).sqrt());
                    if f != 1.0 && (r / f + c * f) < 0.95 * (r + c) {
                        d[i] *= f;
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        let s: Vec<f64> = (0..m)
            .map(|j| pow2(1.0 / (0..n).map(|i| (b[(i, j)] / d[i]).powi(2)).sum::<f64>().sqrt()))
            .collect();
        let wd = (0..n).map(|i| w[(i, i)] / (d[i] * d[i])).fold(0.0, f64::max);
        Units {
            d,
            s,
            w: wd.max(f64::MIN_POSITIVE),
        }
    }

    /// (Â, B̂, Ŵ, K̂).
    fn apply(&self, p: &Problem) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, Option<DMatrix<f64>>) {
        let (d, s) = (&self.d, &self.s);
        let a = DMatrix::from_fn(p.a.nrows(), p.a.ncols(), |i, j| p.a[(i, j)] * d[j] / d[i]);
        let b = DMatrix::from_fn(p.b.nrows(), p.b.ncols(), |i, j| p.b[(i, j)] * s[j] / d[i]);
        let w = DMatrix::from_fn(p.w.nrows(), p.w.ncols(), |i, j| p.w[(i, j)] / (d[i] * d[j] * self.w));
        let k = p
            .fixed_gain
            .as_ref()
            .map(|k| DMatrix::from_fn(k.nrows(), k.ncols(), |i, j| k[(i, j)] * d[j] / s[i]));
        (a, b, w, k)
    }
}

/// Eᵀ (q × (n(n−1)/2 + m·n for a fixed gain)) of the homogeneous equality conditions on
/// u = (svec Y, vec F): the antisymmetric part of A Y + B F (rows (i, j), i < j), and
/// F − K Y for a fixed gain K. Row = variable of u, column = condition.
fn equality_matrix(a: &Mat<f64>, b: &Mat<f64>, k: Option<&Mat<f64>>) -> Mat<f64> {
    let (n, m) = (a.nrows(), b.ncols());
    let tri = n * (n + 1) / 2;
    let n_asym = n * (n - 1) / 2;
    let n_gain = if k.is_some() { m * n } else { 0 };
    let mut et = Mat::<f64>::zeros(tri + m * n, n_asym + n_gain);
    equality_rows_y(a, k, &mut et);
    let asym_row = |i: usize, j: usize| j * (j - 1) / 2 + i; // i < j
    for j in 0..n {
        for l in 0..m {
            let var = tri + j * m + l;
            // H = B·E_lj: column j = B[:, l].
            for i in 0..n {
                if i < j {
                    et[(var, asym_row(i, j))] += b[(i, l)];
                } else if i > j {
                    et[(var, asym_row(j, i))] -= b[(i, l)];
                }
            }
            if k.is_some() {
                et[(var, n_asym + j * m + l)] += 1.0;
            }
        }
    }
    et
}

/// The rows of [`equality_matrix`] for the svec Y entries: (A Y_basis)_ij − (A Y_basis)_ji
/// and −K Y_basis.
fn equality_rows_y(a: &Mat<f64>, k: Option<&Mat<f64>>, et: &mut Mat<f64>) {
    let n = a.nrows();
    let n_asym = n * (n - 1) / 2;
    let r = std::f64::consts::FRAC_1_SQRT_2;
    let asym_row = |i: usize, j: usize| j * (j - 1) / 2 + i; // i < j
    for bb in 0..n {
        for aa in 0..=bb {
            let var = tri_index(aa, bb);
            // H = A·Y_basis: columns bb = A[:, aa]·c, aa = A[:, bb]·c.
            let c = if aa == bb { 1.0 } else { r };
            let mut h = Mat::<f64>::zeros(n, n);
            for i in 0..n {
                h[(i, bb)] += c * a[(i, aa)];
                if aa != bb {
                    h[(i, aa)] += c * a[(i, bb)];
                }
            }
            for j in 1..n {
                for i in 0..j {
                    et[(var, asym_row(i, j))] = h[(i, j)] - h[(j, i)];
                }
            }
            if let Some(k) = k {
                // (F − K Y)_{l j}: −K·Y_basis.
                for l in 0..k.nrows() {
                    et[(var, n_asym + bb * k.nrows() + l)] -= c * k[(l, aa)];
                    if aa != bb {
                        et[(var, n_asym + aa * k.nrows() + l)] -= c * k[(l, bb)];
                    }
                }
            }
        }
    }
}

/// Sparse terms x_{first + svec(a, b)} · (E_ab + E_ba)/√2 (E_aa alone on the diagonal) for
/// a d×d symmetric matrix variable placed at rows/columns offset.. of its block (M of the
/// full formulation, X of the cost).
fn svec_terms(d: usize, offset: usize, first: usize) -> Vec<SparseTerm> {
    let r = std::f64::consts::FRAC_1_SQRT_2;
    let mut v = Vec::with_capacity(d * (d + 1) / 2);
    for bb in 0..d {
        for aa in 0..=bb {
            let entries = if aa == bb {
                vec![(offset + aa, offset + aa, 1.0)]
            } else {
                vec![(offset + aa, offset + bb, r), (offset + bb, offset + aa, r)]
            };
            v.push(SparseTerm {
                var: first + tri_index(aa, bb),
                entries,
            });
        }
    }
    v
}

/// Theorem 1's blocks in the balanced units and the number of extra variables they use
/// (M's svec in the full formulation): [[λY, Z], [Z, Y]] ⪰ 0, then either the full
/// formulation's two blocks in M or the reduced Σ − W ⪰ 0 (Σ − (1 + δ)W ⪰ 0 with a finite
/// limit or an objective, δ = [`REDUCED_LIMIT_MARGIN`]).
fn theorem1_blocks(
    p: &Problem,
    formulation: Formulation,
    w: &Mat<f64>,
    pl: usize,
    map: &dyn Fn(Vec<Lin>) -> Theorem1Map,
) -> (Vec<Block>, usize) {
    let n = w.nrows();
    let boxed = |parts| Some(Box::new(map(parts)) as Box<dyn LinearMap>);
    let zero = Lin::default();
    let mut blocks = vec![Block {
        constant: Mat::zeros(2 * n, 2 * n),
        map: boxed(vec![lin(p.lambda, 0.0, 0.0), lin(0.0, 0.0, 1.0), lin(1.0, 0.0, 0.0)]),
        sparse: vec![],
    }];
    if formulation == Formulation::Full {
        let c2 = Mat::from_fn(2 * n, 2 * n, |i, j| if i < n && j < n { -w[(i, j)] } else { 0.0 });
        blocks.push(Block {
            constant: c2,
            map: boxed(vec![lin(0.0, 1.0, 0.0), lin(0.0, 0.0, 1.0), zero]),
            sparse: svec_terms(n, n, pl),
        });
        blocks.push(Block {
            constant: Mat::zeros(2 * n, 2 * n),
            map: boxed(vec![zero, lin(1.0, 0.0, 0.0), lin(0.0, 1.0, 0.0)]),
            sparse: svec_terms(n, 0, pl),
        });
        return (blocks, n * (n + 1) / 2);
    }
    let margin = match p.limits.is_active() || p.objective.is_optimisation() {
        true => 1.0 + REDUCED_LIMIT_MARGIN,
        false => 1.0,
    };
    blocks.push(Block {
        constant: w * -margin,
        map: boxed(vec![lin(0.0, 1.0, 0.0)]),
        sparse: vec![],
    });
    (blocks, 0)
}

/// The objective's own blocks in the balanced units (Ŷ = DYD⁻¹… as in [`Units`]) and the
/// number of extra variables they add after the first `pl` (lifted) ones:
///
/// - Cost: (C) [[Ŷ − Ŵ, Ẑ], [Ẑ, Ŷ]] ⪰ 0 (the plant's block is w·diag(D, D)(·)diag(D, D))
///   and (X) [[X̂, F̂], [F̂ᵀ, Ŷ]] ⪰ 0 with X = w·S X̂ S, X̂'s svec the m(m+1)/2 extras;
/// - Effort: (G) [[γ, f̂_i/ŝ_i], [f̂_iᵀ/ŝ_i, Ŷ]] ⪰ 0 per input, ŝ_i = s_i/(S_ii√w)
///   (f_i Y⁻¹ f_iᵀ = w S_ii² f̂_i Ŷ⁻¹ f̂_iᵀ), γ the one extra.
fn objective_blocks(
    p: &Problem,
    units: &Units,
    w: &Mat<f64>,
    pl: usize,
    map: &dyn Fn(Vec<Lin>) -> Theorem1Map,
) -> (Vec<Block>, usize) {
    let (n, m) = (p.a.nrows(), p.b.ncols());
    let limit_map = |kind| Some(Box::new(LimitMap { n, m, kind }) as Box<dyn LinearMap>);
    match &p.objective {
        Objective::Feasible => (vec![], 0),
        Objective::Cost { .. } => {
            let c = Mat::from_fn(2 * n, 2 * n, |i, j| if i < n && j < n { -w[(i, j)] } else { 0.0 });
            let parts = vec![lin(1.0, 0.0, 0.0), lin(0.0, 0.0, 1.0), lin(1.0, 0.0, 0.0)];
            let cost = Block {
                constant: c,
                map: Some(Box::new(map(parts))),
                sparse: vec![],
            };
            let gain = Block {
                constant: Mat::zeros(m + n, m + n),
                map: limit_map(LimitKind::Gain),
                sparse: svec_terms(m, 0, pl),
            };
            (vec![cost, gain], m * (m + 1) / 2)
        }
        Objective::Effort => {
            let rw = units.w.sqrt();
            let blocks = (0..m)
                .map(|i| {
                    let s = p.limits.inputs.get(i).copied().filter(|u| u.is_finite()).unwrap_or(1.0);
                    Block {
                        constant: Mat::zeros(n + 1, n + 1),
                        map: limit_map(LimitKind::Bordered {
                            row: i,
                            coef: units.s[i] * rw / s,
                        }),
                        sparse: vec![SparseTerm {
                            var: pl,
                            entries: vec![(0, 0, 1.0)],
                        }],
                    }
                })
                .collect();
            (blocks, 1)
        }
    }
}

/// The objective c of the lifted SDP and the factor `unit` with J = unit · cᵀx in the
/// plant's units (0 for Feasible, with c = 0).
///
/// Cost: J = w·(tr(Q̂Ŷ) + 2 tr(N̂F̂) + tr(R̂X̂)), Q̂ = DQD, N̂ = DNS, R̂ = SRS; its coefficients
/// g on u = (svec Ŷ, vec F̂) give c_lift = Nᵀg (N the lifting), and X̂'s svec coefficients
/// follow. c is divided by tr(Q̂Ŵ) (≤ the optimum for N = 0, since Ŷ ⪰ Ŵ; else by the largest
/// coefficient) so that the scaled optimum is of order one or more, and unit = w·divisor.
/// Effort: c = e_γ, unit = 1 (γ itself is unit-free: f_iY⁻¹f_iᵀ ≤ γ s_i²).
fn objective_vector(p: &Problem, units: &Units, lift: &Mat<f64>, n_extra: usize) -> (Vec<f64>, f64) {
    let pl = lift.ncols();
    let mut c = vec![0.0; pl + n_extra];
    match &p.objective {
        Objective::Feasible => (c, 0.0),
        Objective::Effort => {
            c[pl] = 1.0;
            (c, 1.0)
        }
        Objective::Cost { q, r, n: cross } => {
            let (d, s) = (&units.d, &units.s);
            let (n, m) = (p.a.nrows(), p.b.ncols());
            let qh = Mat::from_fn(n, n, |i, j| d[i] * q[(i, j)] * d[j]);
            let rh = Mat::from_fn(m, m, |i, j| s[i] * r[(i, j)] * s[j]);
            let nh = Mat::from_fn(n, m, |i, j| d[i] * cross[(i, j)] * s[j]);
            let (mut g, x_coef) = (svec_coefficients(&qh), svec_coefficients(&rh));
            for j in 0..n {
                for l in 0..m {
                    g.push(2.0 * nh[(j, l)]);
                }
            }
            for (k, ck) in c[..pl].iter_mut().enumerate() {
                *ck = lift.col_as_slice(k).iter().zip(&g).map(|(a, b)| a * b).sum();
            }
            c[pl..].copy_from_slice(&x_coef);
            let largest = c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let div = if largest > 0.0 { largest } else { 1.0 };
            c.iter_mut().for_each(|v| *v /= div);
            (c, units.w * div)
        }
    }
}

/// Coefficients of ⟨S, X⟩ on svec X (upper triangle in column order, off-diagonal entries
/// scaled by √2): S_aa, and (S_ab + S_ba)/√2.
fn svec_coefficients(s: &Mat<f64>) -> Vec<f64> {
    let d = s.nrows();
    let r = std::f64::consts::FRAC_1_SQRT_2;
    let mut g = vec![0.0; d * (d + 1) / 2];
    for b in 0..d {
        for a in 0..=b {
            g[tri_index(a, b)] = if a == b { s[(a, a)] } else { r * (s[(a, b)] + s[(b, a)]) };
        }
    }
    g
}

/// Theorem 1 lifted to an [`Sdp`], and how to read Y, F, Σ, M back from its solution.
pub struct Lifted {
    pub sdp: Sdp,
    /// The change of units the SDP is posed in.
    pub units: Units,
    /// J = objective_unit · cᵀx in the plant's units; 0 for [`Objective::Feasible`].
    objective_unit: f64,
    n: usize,
    m: usize,
    a: Mat<f64>,
    b: Mat<f64>,
    alpha: f64,
    formulation: Formulation,
}

/// Y, F, Σ (and M in the full formulation) of a point.
#[derive(Debug, Clone)]
pub struct Point {
    pub y: DMatrix<f64>,
    pub f: DMatrix<f64>,
    pub sigma: DMatrix<f64>,
    /// Some in [`Formulation::Full`]; None in [`Formulation::Reduced`] (M is rebuilt by the caller).
    pub m: Option<DMatrix<f64>>,
}

impl Lifted {
    /// Builds the program for a validated problem: the equality eliminated by the lifting,
    /// Theorem 1's blocks (the reduced ones for an objective), the limit blocks, then the
    /// objective's own blocks and its c (see [`Objective`]), all in the balanced units.
    pub fn new(p: &Problem) -> Lifted {
        let (n, m) = (p.a.nrows(), p.b.ncols());
        let units = Units::balance(&p.a, &p.b, &p.w);
        let (a, b, w, k) = units.apply(p);
        let (a, b, w) = (to_faer(&a), to_faer(&b), to_faer(&w));
        let par = dense::parallelism(n);
        let lift = null_space(&equality_matrix(&a, &b, k.as_ref().map(to_faer).as_ref()), par);
        let formulation = match p.objective.is_optimisation() {
            true => Formulation::Reduced,
            false => p.formulation,
        };
        let map = |parts: Vec<Lin>| Theorem1Map {
            n,
            m,
            a: a.clone(),
            b: b.clone(),
            alpha: p.alpha,
            parts,
        };
        let pl = lift.ncols();
        let (mut blocks, theorem_extra) = theorem1_blocks(p, formulation, &w, pl, &map);
        let always_x0 = p.objective == Objective::Effort;
        blocks.extend(limit_blocks(&p.limits, &units, n, m, always_x0));
        let (obj_blocks, obj_extra) = objective_blocks(p, &units, &w, pl, &map);
        blocks.extend(obj_blocks);
        let n_extra = theorem_extra + obj_extra;
        let (c, objective_unit) = objective_vector(p, &units, &lift, n_extra);
        let mut lifted = Lifted {
            sdp: Sdp {
                lift,
                n_extra,
                c,
                blocks,
                images: Default::default(),
                par,
            },
            units,
            objective_unit,
            n,
            m,
            a,
            b,
            alpha: p.alpha,
            formulation,
        };
        lifted.equilibrate();
        lifted
    }

    /// The objective in the plant's units at the SDP's x (None for [`Objective::Feasible`]):
    /// J = objective_unit · cᵀx (README.md, "Objectives": the units).
    pub fn objective_value(&self, x: &[f64]) -> Option<f64> {
        (self.objective_unit > 0.0)
            .then(|| self.objective_unit * x.iter().zip(&self.sdp.c).map(|(x, c)| x * c).sum::<f64>())
    }

    /// Divides each block by the largest Frobenius norm among its constant and its
    /// constraint matrices (an exact rescaling of the cone).
    fn equilibrate(&mut self) {
        let sdp = &mut self.sdp;
        let pl = sdp.lift.ncols();
        for blk in sdp.blocks.iter_mut() {
            let mut s = crate::sdp::fro_norm(&blk.constant);
            if let Some(m) = &blk.map {
                for k in 0..pl {
                    s = s.max(crate::sdp::fro_norm(&m.apply(sdp.lift.col_as_slice(k))));
                }
            }
            for t in &blk.sparse {
                s = s.max(t.entries.iter().map(|e| e.2 * e.2).sum::<f64>().sqrt());
            }
            if !(s > 0.0 && s.is_finite()) {
                continue;
            }
            let inv = 1.0 / s;
            blk.constant = &blk.constant * inv;
            if let Some(m) = blk.map.take() {
                blk.map = Some(Box::new(Scaled { inner: m, scale: inv }));
            }
            for t in blk.sparse.iter_mut() {
                for e in t.entries.iter_mut() {
                    e.2 *= inv;
                }
            }
        }
    }

    /// Y, F, Σ (original units) and M (full formulation) from the SDP's x.
    pub fn point(&self, x: &[f64]) -> Point {
        let (n, m) = (self.n, self.m);
        let pl = self.sdp.lift.ncols();
        let q = self.sdp.lift.nrows();
        let mut u = vec![0.0; q];
        for (k, &xk) in x[..pl].iter().enumerate() {
            for (ui, ni) in u.iter_mut().zip(self.sdp.lift.col_as_slice(k)) {
                *ui += xk * ni;
            }
        }
        let helper = Theorem1Map {
            n,
            m,
            a: self.a.clone(),
            b: self.b.clone(),
            alpha: self.alpha,
            parts: vec![],
        };
        let (y, f, sigma, _) = helper.matrices(&u);
        let (d, s, t) = (&self.units.d, &self.units.s, self.units.w);
        let back = |x: &Mat<f64>| DMatrix::from_fn(n, n, |i, j| t * d[i] * x[(i, j)] * d[j]);
        let mm = (self.formulation == Formulation::Full).then(|| {
            let r = std::f64::consts::FRAC_1_SQRT_2;
            Mat::from_fn(n, n, |i, j| {
                let v = x[pl + tri_index(i, j)];
                if i == j {
                    v
                } else {
                    v * r
                }
            })
        });
        Point {
            y: back(&y),
            f: DMatrix::from_fn(m, n, |i, j| t * s[i] * f[(i, j)] * d[j]),
            sigma: back(&sigma),
            m: mm.as_ref().map(back),
        }
    }
}

/// A map multiplied by a constant.
struct Scaled {
    inner: Box<dyn LinearMap>,
    scale: f64,
}

impl LinearMap for Scaled {
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn len_in(&self) -> usize {
        self.inner.len_in()
    }
    fn apply(&self, u: &[f64]) -> Mat<f64> {
        self.inner.apply(u) * self.scale
    }
    fn adjoint_add(&self, t: faer::MatRef<'_, f64>, out: &mut [f64]) {
        let tt = t * self.scale;
        self.inner.adjoint_add(tt.as_ref(), out);
    }
}

#[cfg(test)]
mod tests {
    //! The null-space basis on full-rank and rank-deficient constraint matrices.
    use super::*;

    /// A q × r matrix of pseudo-random entries ([`crate::sdp::tests::matrix`]), with column
    /// `copy.1` replaced by column `copy.0` when given.
    fn matrix(q: usize, r: usize, copy: Option<(usize, usize)>) -> Mat<f64> {
        let mut m = crate::sdp::tests::matrix(q, r, 7);
        if let Some((from, to)) = copy {
            for i in 0..q {
                m[(i, to)] = m[(i, from)];
            }
        }
        m
    }

    /// ‖E N‖_max and ‖NᵀN − I‖_max.
    fn errors(et: &Mat<f64>, nb: &Mat<f64>) -> (f64, f64) {
        let en = mul(et.transpose(), nb.as_ref());
        let ntn = mul(nb.transpose(), nb.as_ref());
        let e1 = (0..en.nrows())
            .flat_map(|i| (0..en.ncols()).map(move |j| (i, j)))
            .fold(0.0f64, |m, (i, j)| m.max(en[(i, j)].abs()));
        let e2 = (0..ntn.nrows())
            .flat_map(|i| (0..ntn.ncols()).map(move |j| (i, j)))
            .fold(0.0f64, |m, (i, j)| {
                m.max((ntn[(i, j)] - if i == j { 1.0 } else { 0.0 }).abs())
            });
        (e1, e2)
    }

    /// ⟨t, L(u)⟩ = ⟨L*(t), u⟩ for every map kind (Theorem 1's blocks, the limit blocks, the
    /// cost's (X) block), on pseudo-random u and symmetric t.
    #[test]
    fn every_map_is_the_adjoint_of_its_adjoint() {
        let (n, m) = (4, 2);
        let a = crate::sdp::tests::matrix(n, n, 11);
        let b = crate::sdp::tests::matrix(n, m, 12);
        let parts = vec![lin(0.9, 0.3, -0.7), lin(0.2, 1.0, 0.5), lin(1.0, -0.4, 0.1)];
        let maps: Vec<Box<dyn LinearMap>> = vec![
            Box::new(Theorem1Map {
                n,
                m,
                a: a.clone(),
                b: b.clone(),
                alpha: 0.02,
                parts,
            }),
            Box::new(Theorem1Map {
                n,
                m,
                a,
                b,
                alpha: 0.02,
                parts: vec![lin(0.0, 1.0, 0.0)],
            }),
            Box::new(LimitMap {
                n,
                m,
                kind: LimitKind::Bordered { row: 1, coef: 0.7 },
            }),
            Box::new(LimitMap {
                n,
                m,
                kind: LimitKind::Diagonal { j: 2, coef: 1.3 },
            }),
            Box::new(LimitMap {
                n,
                m,
                kind: LimitKind::Gain,
            }),
        ];
        let q = n * (n + 1) / 2 + m * n;
        let u: Vec<f64> = crate::sdp::tests::matrix(q, 1, 13).col_as_slice(0).to_vec();
        for (k, map) in maps.iter().enumerate() {
            let d = map.dim();
            let t = crate::sdp::sym(crate::sdp::tests::matrix(d, d, 14 + k as u64).as_ref());
            let lu = map.apply(&u);
            let lhs: f64 = (0..d)
                .flat_map(|i| (0..d).map(move |j| (i, j)))
                .map(|(i, j)| t[(i, j)] * lu[(i, j)])
                .sum();
            let mut g = vec![0.0; q];
            map.adjoint_add(t.as_ref(), &mut g);
            let rhs: f64 = g.iter().zip(&u).map(|(a, b)| a * b).sum();
            assert!(
                (lhs - rhs).abs() <= 1e-13 * lhs.abs().max(1.0),
                "map {k}: {lhs} vs {rhs}"
            );
        }
    }

    #[test]
    fn null_space_of_a_full_rank_matrix_is_orthonormal_and_annihilated() {
        let et = matrix(40, 28, None);
        let nb = null_space(&et, Par::Seq);
        assert_eq!(nb.ncols(), 12);
        let (e1, e2) = errors(&et, &nb);
        assert!(e1 < 1e-13 && e2 < 1e-13, "‖E N‖ = {e1:.1e}, ‖NᵀN − I‖ = {e2:.1e}");
    }

    #[test]
    fn null_space_of_a_rank_deficient_matrix_has_the_extra_dimension() {
        // Column 5 repeats column 2: rank 27, so the null space has dimension 13; the
        // unpivoted QR sees R_55 ≈ 0 and the pivoted one decides the rank.
        let et = matrix(40, 28, Some((2, 5)));
        let nb = null_space(&et, Par::Seq);
        assert_eq!(nb.ncols(), 13);
        let (e1, e2) = errors(&et, &nb);
        assert!(e1 < 1e-13 && e2 < 1e-13, "‖E N‖ = {e1:.1e}, ‖NᵀN − I‖ = {e2:.1e}");
    }
}
