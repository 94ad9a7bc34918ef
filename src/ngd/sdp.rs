//! Theorem 1 as a Clarabel conic program, in one of three equivalent formulations.
//!
//! Clarabel's form is A x + s = b, s ∈ K. Symmetric variables are stored as their upper
//! triangles (column-major, i ≤ j), F (m×n) column-major. PSD cones hold svec(S): the
//! upper triangle column by column with off-diagonal entries scaled by √2.
//!
//! - [`Formulation::Full`]: x = [Y, Σ, M, F]; zero cone A Y + B F − Y + 2αΣ = 0 (n² rows);
//!   PSD cones [[λY, Z], [Z, Y]], [[Σ − W, Z], [Z, M]], [[M, Y], [Y, Σ]], Z = Y − 2αΣ.
//! - [`Formulation::Reduced`]: Σ substituted from the equality, Σ = sym(S)/(2α) with
//!   S = (I − A) Y − B F, leaving S − Sᵀ = 0 (n(n−1)/2 rows), and M dropped: for Σ ≻ W a
//!   large enough M satisfies both M-blocks (they say only M ⪰ YΣ⁻¹Y and M ⪰ Z(Σ−W)⁻¹Z),
//!   so a gain is admissible exactly when it is admissible for [[λY, Z], [Z, Y]] ⪰ 0 and
//!   Σ − W ⪰ 0 (proof in docs/solver.md, "The reduced formulation"; W ≻ 0 lets a boundary
//!   point be scaled strictly inside). M is rebuilt afterwards by [`complete_reduced`]. The
//!   same set of admissible gains, but a different (smaller) problem, so Clarabel returns a
//!   different point.
//!
//! With limits ([`LimitRows`], docs/theory.md (e)) both formulations add, on Y and F:
//! [[c, ξᵀ], [ξ, Y]] ⪰ 0 for each initial state ξ (ξᵀY⁻¹ξ ≤ c, c = 1 in the plant's units),
//! [[ū_i², f_i], [f_iᵀ, Y]] ⪰ 0 for each finite input limit (f_i the i-th row of F), and
//! Y_jj ≤ x̄_j² (a nonnegative-cone row) for each finite state limit, each written with a
//! unit constant ([[1, ξᵀ/√c], [ξ/√c, Y]], [[1, f_i/ū_i], [f_iᵀ/ū_i, Y]], Y_jj/x̄_j² ≤ 1); the reduced one then
//! asks Σ − W ⪰ δW ([`REDUCED_LIMIT_MARGIN`]) so that M is rebuilt without rescaling
//! (Y, F, Σ), which the limits forbid.
//!
//! (Substituting Σ alone, keeping M, was measured too: no faster, since the three cones
//! dominate the cost, and Clarabel's scaling then lands on a different point than CVXPY's.)

use super::Variables;
use clarabel::algebra::CscMatrix;
use clarabel::solver::SupportedConeT;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// The limit constraints of docs/theory.md (e) in the program's coordinates.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LimitRows {
    /// (c, ξ): [[c, ξᵀ], [ξ, Y]] ⪰ 0, i.e. ξᵀ Y⁻¹ ξ ≤ c (one per initial state).
    pub x0: Vec<(f64, DVector<f64>)>,
    /// (i, ū_i²): [[ū_i², f_i], [f_iᵀ, Y]] ⪰ 0, i.e. f_i Y⁻¹ f_iᵀ ≤ ū_i².
    pub inputs: Vec<(usize, f64)>,
    /// (j, x̄_j²): Y_jj ≤ x̄_j².
    pub states: Vec<(usize, f64)>,
    /// The relaxation: every limit scaled by a variable γ ≥ 0 (ū_i² → γ·ū_i²,
    /// x̄_j² → γ·x̄_j²), appended to x after the layout's variables, and the objective
    /// min γ. Feasible under the limits exactly when γ* ≤ 1; always strictly feasible where
    /// Theorem 1 is, so the solver answers with an optimum instead of an (often failing)
    /// infeasibility certificate ([`super::limited::relaxation`]).
    pub relax: bool,
}

impl LimitRows {
    /// The plant's limits and x0 set in its own units; None when no limit is active (then
    /// nothing is added, not even the x0 rows).
    pub fn of(plant: &crate::plant::Plant) -> Option<LimitRows> {
        plant.limits.is_active().then(|| LimitRows {
            x0: plant.x0.iter().map(|x| (1.0, x.clone())).collect(),
            inputs: plant.limits.finite_inputs().map(|(i, u)| (i, u * u)).collect(),
            states: plant.limits.finite_states().map(|(j, x)| (j, x * x)).collect(),
            relax: false,
        })
    }

    /// Every limit tightened by the relative margin δ, not relaxed: ξᵀY⁻¹ξ ≤ (1 − δ)c,
    /// f_iY⁻¹f_iᵀ ≤ (1 − δ)ū_i², Y_jj ≤ (1 − δ)x̄_j² (the objective programs' margin,
    /// [`OBJECTIVE_MARGIN`]).
    pub fn tightened(&self, delta: f64) -> LimitRows {
        let shrink = 1.0 - delta;
        LimitRows {
            x0: self.x0.iter().map(|(c, x)| (c * shrink, x.clone())).collect(),
            inputs: self.inputs.iter().map(|&(i, u2)| (i, u2 * shrink)).collect(),
            states: self.states.iter().map(|&(j, x2)| (j, x2 * shrink)).collect(),
            relax: false,
        }
    }

    /// The same constraints for the balanced problem (x = T x̂, u = S û, Y = s·TŶTᵀ,
    /// F = s·SF̂Tᵀ; docs/solver.md): ξᵀY⁻¹ξ ≤ c ⇔ (T⁻¹ξ)ᵀŶ⁻¹(T⁻¹ξ) ≤ s·c,
    /// f_iY⁻¹f_iᵀ ≤ ū² ⇔ f̂_iŶ⁻¹f̂_iᵀ ≤ ū²/(s·S_ii²), Y_jj ≤ x̄² ⇔ Ŷ_jj ≤ x̄²/(s·t_j²).
    /// Exact: every factor is a power of two.
    pub fn scaled(&self, sc: &super::recovery::Scaling) -> LimitRows {
        let s = sc.noise;
        LimitRows {
            x0: self
                .x0
                .iter()
                .map(|(c, x)| (c * s, DVector::from_fn(x.len(), |j, _| x[j] / sc.t[j])))
                .collect(),
            inputs: self
                .inputs
                .iter()
                .map(|&(i, u2)| (i, u2 / (s * sc.s_in[i] * sc.s_in[i])))
                .collect(),
            states: self
                .states
                .iter()
                .map(|&(j, x2)| (j, x2 / (s * sc.t[j] * sc.t[j])))
                .collect(),
            relax: self.relax,
        }
    }
}

/// The robust design's vertex constraints (docs/theory.md (g)): with Theorem 1's Y and F,
/// [[λY, A_vY + B_vF], [(A_vY + B_vF)ᵀ, Y]] ⪰ 0 at every corner (A_v, B_v) of the
/// uncertainty box. A_vY + B_vF is affine in (A_v, B_v), so the LMI then holds at every
/// plant of the box, and K = FY⁻¹ contracts at rate √λ over the whole set.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VertexRows {
    /// (A_v, B_v) per corner, in the program's coordinates.
    pub corners: Vec<(DMatrix<f64>, DMatrix<f64>)>,
}

/// The feasibility program asks the vertex LMIs at λ(1 − VERTEX_MARGIN), so that its point
/// still certifies at λ for the written numbers (as `robust::MARGIN` for a given gain); the
/// objective programs ask them at their own λ(1 − [`OBJECTIVE_MARGIN`]).
pub const VERTEX_MARGIN: f64 = 1e-6;

impl VertexRows {
    /// The corners the plant's designs must contract at ([`crate::plant::Plant::robust`]);
    /// None for a nominal design.
    pub fn of(plant: &crate::plant::Plant) -> Option<VertexRows> {
        let corners: Vec<_> = plant.robust_corners().into_iter().map(|c| (c.a, c.b)).collect();
        (!corners.is_empty()).then_some(VertexRows { corners })
    }

    /// The same constraints for the balanced problem: Â_v = T⁻¹A_vT, B̂_v = T⁻¹B_vS, exactly
    /// as A and B (the block is s·diag(T, T)·(its hatted block)·diag(T, T)ᵀ, a congruence).
    pub fn scaled(&self, sc: &super::recovery::Scaling) -> VertexRows {
        let n = sc.t.len();
        let w = DMatrix::identity(n, n);
        VertexRows {
            corners: self
                .corners
                .iter()
                .map(|(a, b)| {
                    let (a, b, _) = sc.apply(a, b, &w);
                    (a, b)
                })
                .collect(),
        }
    }
}

/// δ of the reduced formulation's Σ − W ⪰ δW when limits are active (see the module doc):
/// it tightens every limit by a factor √(1 + δ) at most, far inside the bisection bracket.
pub const REDUCED_LIMIT_MARGIN: f64 = 1e-6;

/// How little the reduced formulation's gain depends on α, as the help, the n ≥ 16 hint,
/// README and docs/cli.md state it (measured by
/// tests/theory.rs::reduced_gain_barely_moves_with_alpha).
pub const REDUCED_ALPHA_NOTE: &str = "The reduced formulation's gain barely moves with α: on the bundled plant, over α = 0.005 to 0.05, ‖K(α) − K(0.018)‖/‖K(0.018)‖ stays below 7.4 % (the full formulation's reaches 52 %).";

/// Which equivalent conic program is handed to Clarabel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Formulation {
    /// Theorem 1 exactly as printed: Y, Σ, M, F.
    #[default]
    Full,
    /// Σ eliminated and M dropped (Σ ⪰ W instead of the two M-blocks); M rebuilt after.
    Reduced,
}

/// Which symmetric variable a term refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sym {
    /// Y = P⁻¹.
    Y,
    /// Σ.
    Sigma,
    /// M.
    M,
}

/// Index layout of the decision vector.
#[derive(Debug, Clone, Copy)]
pub struct Layout {
    /// Number of states.
    pub n: usize,
    /// Number of inputs.
    pub m: usize,
    /// Which variables are in the vector (full: Y, Σ, M, F; reduced: Y, F).
    pub formulation: Formulation,
}

impl Layout {
    /// n(n+1)/2 entries of one symmetric variable.
    pub fn tri(&self) -> usize {
        self.n * (self.n + 1) / 2
    }
    /// Whether Σ and M are decision variables (only in [`Formulation::Full`]).
    fn full(&self) -> bool {
        self.formulation == Formulation::Full
    }
    fn n_sym(&self) -> usize {
        if self.full() {
            3
        } else {
            1
        }
    }
    /// Total number of decision variables.
    pub fn len(&self) -> usize {
        self.n_sym() * self.tri() + self.m * self.n
    }
    /// Whether there are no variables (never, for n ≥ 1).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Position of entry (i, j) of a symmetric variable (either triangle). Panics if the
    /// formulation does not have that variable (a programming error).
    pub fn sym(&self, v: Sym, i: usize, j: usize) -> usize {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        let slot = match v {
            Sym::Y => 0,
            Sym::Sigma | Sym::M => {
                assert!(self.full(), "no Σ or M variable in {:?}", self.formulation);
                if v == Sym::Sigma {
                    1
                } else {
                    2
                }
            }
        };
        slot * self.tri() + j * (j + 1) / 2 + i
    }
    /// Position of F(i, j), 0 ≤ i < m, 0 ≤ j < n.
    pub fn f(&self, i: usize, j: usize) -> usize {
        self.n_sym() * self.tri() + j * self.m + i
    }
    /// Reads a symmetric variable out of a solution vector.
    pub fn read_sym(&self, x: &[f64], v: Sym) -> DMatrix<f64> {
        DMatrix::from_fn(self.n, self.n, |i, j| x[self.sym(v, i, j)])
    }
    /// Reads F out of a solution vector.
    pub fn read_f(&self, x: &[f64]) -> DMatrix<f64> {
        DMatrix::from_fn(self.m, self.n, |i, j| x[self.f(i, j)])
    }
}

/// An affine scalar: Σ coef·x[col] + constant.
type Aff = (Vec<(usize, f64)>, f64);

/// Conic data ready for `DefaultSolver::new(P, q, A, b, cones, settings)`.
pub struct ConicData {
    /// Where each variable's entries are in x.
    pub layout: Layout,
    /// The objective's quadratic part (zero: a feasibility problem).
    pub p: CscMatrix<f64>,
    /// The objective's linear part (zero).
    pub q: Vec<f64>,
    /// The constraint matrix of A x + s = b.
    pub a: CscMatrix<f64>,
    /// The constraint right-hand side b.
    pub b: Vec<f64>,
    /// The cones of s: one zero cone, then the PSD cones.
    pub cones: Vec<SupportedConeT<f64>>,
}

/// Triplet accumulator for the constraint matrix.
struct Rows {
    i: Vec<usize>,
    j: Vec<usize>,
    v: Vec<f64>,
    b: Vec<f64>,
}

impl Rows {
    /// Appends the row for the slack s = rhs − entries·x, i.e. A-row = entries, b = rhs.
    fn push_row(&mut self, entries: impl IntoIterator<Item = (usize, f64)>, rhs: f64) {
        let row = self.b.len();
        for (col, val) in merge(entries.into_iter().collect()) {
            if val != 0.0 {
                self.i.push(row);
                self.j.push(col);
                self.v.push(val);
            }
        }
        self.b.push(rhs);
    }

    /// Appends svec rows of the d×d symmetric affine matrix `entry(r, c)` ⪰ 0, as s = b − A x.
    fn push_psd(&mut self, d: usize, entry: impl Fn(usize, usize) -> Aff) {
        let sqrt2 = std::f64::consts::SQRT_2;
        for c in 0..d {
            for r in 0..=c {
                let scale = if r == c { 1.0 } else { sqrt2 };
                let (terms, constant) = entry(r, c);
                self.push_row(terms.into_iter().map(|(k, v)| (k, -v * scale)), constant * scale);
            }
        }
    }
}

/// [[X11, X12], [X12, X22]] of n×n symmetric affine blocks, as a 2n×2n entry function.
fn block<'a>(
    n: usize,
    x11: &'a dyn Fn(usize, usize) -> Aff,
    x12: &'a dyn Fn(usize, usize) -> Aff,
    x22: &'a dyn Fn(usize, usize) -> Aff,
) -> impl Fn(usize, usize) -> Aff + 'a {
    move |r, c| match (r < n, c < n) {
        (true, true) => x11(r, c),
        (true, false) => x12(r, c - n),
        (false, true) => x12(c, r - n),
        (false, false) => x22(r - n, c - n),
    }
}

fn scaled((t, c): Aff, s: f64) -> Aff {
    (t.into_iter().map(|(k, v)| (k, v * s)).collect(), c * s)
}

fn sum((mut t1, c1): Aff, (t2, c2): Aff) -> Aff {
    t1.extend(t2);
    (t1, c1 + c2)
}

/// Builds Theorem 1 for A (n×n), B (n×m), W, α and λ with a zero objective (a
/// feasibility problem, as in the paper). With `fixed_gain = Some(K)` it adds the m·n
/// equalities F = K Y (the search for Y, Σ, M representing a given gain); with `limits`
/// the constraints of [`LimitRows`] (after Theorem 1's cones); with `vertices` the vertex
/// LMIs of [`VertexRows`] at λ(1 − [`VERTEX_MARGIN`]) (last).
#[allow(clippy::too_many_arguments)]
pub fn build(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    w: &DMatrix<f64>,
    alpha: f64,
    lambda: f64,
    fixed_gain: Option<&DMatrix<f64>>,
    formulation: Formulation,
    limits: Option<&LimitRows>,
    vertices: Option<&VertexRows>,
) -> ConicData {
    let lay = Layout {
        n: a.nrows(),
        m: b.ncols(),
        formulation,
    };
    let entries = Entries {
        lay: &lay,
        a,
        b,
        w,
        alpha,
        lambda,
        w_factor: match (limits, formulation) {
            (Some(_), Formulation::Reduced) => 1.0 + REDUCED_LIMIT_MARGIN,
            _ => 1.0,
        },
    };
    let (mut rows, mut cones) = theorem_rows(&entries, fixed_gain, limits);
    if let Some(v) = vertices {
        push_vertices(&mut rows, &mut cones, &lay, v, lambda * (1.0 - VERTEX_MARGIN));
    }
    assemble(rows, cones, lay, limits.is_some_and(|l| l.relax))
}

/// The affine entries (i, j) of Theorem 1's matrices over the variables of `lay`.
struct Entries<'a> {
    lay: &'a Layout,
    a: &'a DMatrix<f64>,
    b: &'a DMatrix<f64>,
    w: &'a DMatrix<f64>,
    alpha: f64,
    lambda: f64,
    /// W's factor in Σ − W ⪰ 0: 1, or 1 + [`REDUCED_LIMIT_MARGIN`] for the reduced
    /// formulation under limits.
    w_factor: f64,
}

impl Entries<'_> {
    /// Y_ij.
    fn y(&self, i: usize, j: usize) -> Aff {
        (vec![(self.lay.sym(Sym::Y, i, j), 1.0)], 0.0)
    }

    /// S_ij = ((I − A) Y − B F)_ij.
    fn s(&self, i: usize, j: usize) -> Aff {
        let lay = self.lay;
        let mut t: Vec<(usize, f64)> = (0..lay.n).map(|k| (lay.sym(Sym::Y, k, j), -self.a[(i, k)])).collect();
        t.push((lay.sym(Sym::Y, i, j), 1.0));
        t.extend((0..lay.m).map(|l| (lay.f(l, j), -self.b[(i, l)])));
        (t, 0.0)
    }

    /// Σ_ij: the variable (full formulation) or (S + Sᵀ)_ij / (4α) (reduced).
    fn sigma(&self, i: usize, j: usize) -> Aff {
        if self.lay.full() {
            (vec![(self.lay.sym(Sym::Sigma, i, j), 1.0)], 0.0)
        } else {
            scaled(sum(self.s(i, j), self.s(j, i)), 0.25 / self.alpha)
        }
    }

    /// Z_ij = (Y − 2αΣ)_ij.
    fn z(&self, i: usize, j: usize) -> Aff {
        sum(self.y(i, j), scaled(self.sigma(i, j), -2.0 * self.alpha))
    }

    /// M_ij (full formulation only).
    fn m(&self, i: usize, j: usize) -> Aff {
        (vec![(self.lay.sym(Sym::M, i, j), 1.0)], 0.0)
    }

    /// λ Y_ij.
    fn lambda_y(&self, i: usize, j: usize) -> Aff {
        scaled(self.y(i, j), self.lambda)
    }

    /// (Σ − W)_ij, W scaled by `w_factor`.
    fn sigma_minus_w(&self, i: usize, j: usize) -> Aff {
        sum(self.sigma(i, j), (vec![], -self.w_factor * self.w[(i, j)]))
    }
}

/// The rows an objective adds to the reduced formulation, after Theorem 1's cones and the
/// limits' (docs/theory.md (f)); its own variables come after the layout's in x.
#[derive(Debug, Clone, PartialEq)]
pub enum ObjectiveRows {
    /// `cost`: (C) [[Y − (1 + δ)W, Z], [Z, Y]] ⪰ 0 and (X) [[X, F], [Fᵀ, Y]] ⪰ 0 with X ∈ 𝕊ᵐ (its
    /// upper triangle after the layout's variables); minimise tr(QY) + 2 tr(NF) + tr(RX).
    Cost {
        /// Q (n×n, symmetric).
        q: DMatrix<f64>,
        /// R (m×m, symmetric).
        r: DMatrix<f64>,
        /// N (n×m).
        n: DMatrix<f64>,
    },
    /// `effort`: (G) [[γ, f_i/s_i], [f_iᵀ/s_i, Y]] ⪰ 0 for every input i with γ one
    /// variable after the layout's, and tr(W⁻¹Y) ≤ cap when a cap is given; minimise γ. The
    /// limits passed with it include the x0 rows.
    Effort {
        /// s_i > 0 per input: the input limit where finite, else 1.
        scales: Vec<f64>,
        /// (W⁻¹, cap): the row tr(W⁻¹Y) ≤ cap.
        cap: Option<(DMatrix<f64>, f64)>,
    },
    /// The effort tie-break's first stage: minimise tr(W⁻¹Y) (no rows of its own).
    Spread {
        /// W⁻¹.
        w_inv: DMatrix<f64>,
    },
}

impl ObjectiveRows {
    /// Number of the objective's own variables.
    pub fn extra(&self, m: usize) -> usize {
        match self {
            ObjectiveRows::Cost { .. } => m * (m + 1) / 2,
            ObjectiveRows::Effort { .. } => 1,
            ObjectiveRows::Spread { .. } => 0,
        }
    }
}

/// The rows and cones of Theorem 1 over `e` (its equalities, with F = K Y for a fixed gain,
/// then its cones) followed by those of the limits.
fn theorem_rows(
    e: &Entries,
    fixed_gain: Option<&DMatrix<f64>>,
    limits: Option<&LimitRows>,
) -> (Rows, Vec<SupportedConeT<f64>>) {
    let mut rows = Rows {
        i: vec![],
        j: vec![],
        v: vec![],
        b: vec![],
    };
    let zero_rows = push_equalities(&mut rows, e, fixed_gain);
    let mut cones = vec![SupportedConeT::ZeroConeT(zero_rows)];
    push_theorem_cones(&mut rows, &mut cones, e);
    if let Some(lim) = limits {
        push_limits(&mut rows, &mut cones, e.lay, lim);
    }
    (rows, cones)
}

/// The relative margin of the objective programs: Σ − (1 + δ)W ⪰ 0 (so that M is completed
/// without rescaling, [`complete_reduced`]), [[λ(1 − δ)Y, Z], [Z, Y]] ⪰ 0,
/// [[Y − (1 + δ)W, Z], [Z, Y]] ⪰ 0 and every limit tightened by δ ([`LimitRows::tightened`]),
/// so that an optimum on the boundary of these cones still certifies ρ(A+BK) ≤ √λ, Y ⪰ Σ∞
/// and the limits for the written numbers, with a margin of about δ.
pub const OBJECTIVE_MARGIN: f64 = 1e-6;

/// Builds an objective program (docs/theory.md (f)) on the reduced formulation: S = Sᵀ,
/// [[λ(1 − δ)Y, Z], [Z, Y]] ⪰ 0, Σ − (1 + δ)W ⪰ 0 with δ = [`OBJECTIVE_MARGIN`], the
/// limit rows if any, the vertex LMIs at λ(1 − δ) if any ([`VertexRows`]), and the
/// objective's rows and linear objective.
#[allow(clippy::too_many_arguments)]
pub fn build_objective(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    w: &DMatrix<f64>,
    alpha: f64,
    lambda: f64,
    objective: &ObjectiveRows,
    limits: Option<&LimitRows>,
    vertices: Option<&VertexRows>,
) -> ConicData {
    let lay = Layout {
        n: a.nrows(),
        m: b.ncols(),
        formulation: Formulation::Reduced,
    };
    let e = Entries {
        lay: &lay,
        a,
        b,
        w,
        alpha,
        lambda: lambda * (1.0 - OBJECTIVE_MARGIN),
        w_factor: 1.0 + OBJECTIVE_MARGIN,
    };
    let limits = limits.map(|l| l.tightened(OBJECTIVE_MARGIN));
    let (mut rows, mut cones) = theorem_rows(&e, None, limits.as_ref());
    if let Some(v) = vertices {
        push_vertices(&mut rows, &mut cones, &lay, v, e.lambda);
    }
    let mut q = vec![0.0; lay.len() + objective.extra(lay.m)];
    push_objective(&mut rows, &mut cones, &e, objective, &mut q);
    let ncols = q.len();
    ConicData {
        layout: lay,
        p: CscMatrix::zeros((ncols, ncols)),
        q,
        a: CscMatrix::new_from_triplets(rows.b.len(), ncols, rows.i, rows.j, rows.v),
        b: rows.b,
        cones,
    }
}

/// Position of X_kl (either triangle) among the cost objective's variables, after `base`.
fn x_index(base: usize, k: usize, l: usize) -> usize {
    let (k, l) = if k <= l { (k, l) } else { (l, k) };
    base + l * (l + 1) / 2 + k
}

/// The objective's cones and its linear objective q (tr(QY) counts Y_ij, i ≠ j, twice).
fn push_objective(
    rows: &mut Rows,
    cones: &mut Vec<SupportedConeT<f64>>,
    e: &Entries,
    objective: &ObjectiveRows,
    q: &mut [f64],
) {
    let lay = e.lay;
    let (n, m, base) = (lay.n, lay.m, lay.len());
    let y = |i: usize, j: usize| e.y(i, j);
    let f = |i: usize, j: usize| -> Aff { (vec![(lay.f(i, j), 1.0)], 0.0) };
    let sym_weight = |i: usize, j: usize, w: f64| if i == j { w } else { 2.0 * w };
    match objective {
        ObjectiveRows::Cost { q: qw, r, n: nw } => {
            let y_minus_w = |i: usize, j: usize| sum(e.y(i, j), (vec![], -e.w_factor * e.w[(i, j)]));
            rows.push_psd(2 * n, block(n, &y_minus_w, &|i, j| e.z(i, j), &y));
            cones.push(SupportedConeT::PSDTriangleConeT(2 * n));
            rows.push_psd(m + n, |r_, c| match (r_ < m, c < m) {
                (true, true) => (vec![(x_index(base, r_, c), 1.0)], 0.0),
                (true, false) => f(r_, c - m),
                (false, true) => f(c, r_ - m),
                (false, false) => y(r_ - m, c - m),
            });
            cones.push(SupportedConeT::PSDTriangleConeT(m + n));
            for (k, v) in trace_terms(lay, qw) {
                q[k] += v;
            }
            for j in 0..n {
                for l in 0..m {
                    // 2 tr(N F) = 2 Σ_jl N_jl F_lj.
                    q[lay.f(l, j)] += 2.0 * nw[(j, l)];
                }
            }
            for l in 0..m {
                for k in 0..=l {
                    q[x_index(base, k, l)] += sym_weight(k, l, r[(k, l)]);
                }
            }
        }
        ObjectiveRows::Effort { scales, cap } => {
            for (i, s) in scales.iter().enumerate() {
                rows.push_psd(n + 1, |r_, c| match (r_, c) {
                    (0, 0) => (vec![(base, 1.0)], 0.0),
                    (0, j) => scaled(f(i, j - 1), 1.0 / s),
                    (r_, j) => y(r_ - 1, j - 1),
                });
                cones.push(SupportedConeT::PSDTriangleConeT(n + 1));
            }
            if let Some((w_inv, cap)) = cap {
                // s = 1 − tr(W⁻¹Y)/cap ≥ 0 (a row of order one).
                let t = trace_terms(lay, w_inv).into_iter().map(|(k, v)| (k, v / cap));
                rows.push_row(t, 1.0);
                cones.push(SupportedConeT::NonnegativeConeT(1));
            }
            q[base] = 1.0;
        }
        ObjectiveRows::Spread { w_inv } => {
            // tr(W⁻¹Y)/max diag(W⁻¹): the same minimiser, an objective of the order of Y.
            let scale = (0..n).map(|i| w_inv[(i, i)]).fold(0.0, f64::max);
            for (k, v) in trace_terms(lay, w_inv) {
                q[k] += v / scale;
            }
        }
    }
}

/// tr(CY) = Σ_ij C_ij Y_ij as coefficients of Y's upper triangle (C symmetric).
fn trace_terms(lay: &Layout, c: &DMatrix<f64>) -> Vec<(usize, f64)> {
    let mut t = Vec::new();
    for j in 0..lay.n {
        for i in 0..=j {
            t.push((lay.sym(Sym::Y, i, j), if i == j { c[(i, j)] } else { 2.0 * c[(i, j)] }));
        }
    }
    t
}

/// The zero-cone rows: A Y + B F = Y − 2αΣ (full) or S = Sᵀ (reduced, Σ eliminated), then
/// F = K Y for a fixed gain. Returns their number.
fn push_equalities(rows: &mut Rows, e: &Entries, fixed_gain: Option<&DMatrix<f64>>) -> usize {
    let (n, m) = (e.lay.n, e.lay.m);
    let mut zero_rows = 0;
    if e.lay.full() {
        // (A Y + B F − Y + 2αΣ)_{ij} = −S_ij + 2αΣ_ij = 0.
        for j in 0..n {
            for i in 0..n {
                let (t, _) = sum(scaled(e.s(i, j), -1.0), scaled(e.sigma(i, j), 2.0 * e.alpha));
                rows.push_row(t, 0.0);
                zero_rows += 1;
            }
        }
    } else {
        // S − Sᵀ = 0 (strict upper triangle).
        for j in 0..n {
            for i in 0..j {
                let (t, _) = sum(e.s(i, j), scaled(e.s(j, i), -1.0));
                rows.push_row(t, 0.0);
                zero_rows += 1;
            }
        }
    }
    // (F − K Y)_{ij} = 0.
    if let Some(k) = fixed_gain {
        for j in 0..n {
            for i in 0..m {
                let mut t: Vec<(usize, f64)> = (0..n).map(|l| (e.lay.sym(Sym::Y, l, j), -k[(i, l)])).collect();
                t.push((e.lay.f(i, j), 1.0));
                rows.push_row(t, 0.0);
                zero_rows += 1;
            }
        }
    }
    zero_rows
}

/// Theorem 1's PSD cones: [[λY, Z], [Z, Y]], then [[Σ − W, Z], [Z, M]] and [[M, Y], [Y, Σ]]
/// (full) or Σ − W alone (reduced).
fn push_theorem_cones(rows: &mut Rows, cones: &mut Vec<SupportedConeT<f64>>, e: &Entries) {
    let n = e.lay.n;
    let (y, z, sigma) = (|i, j| e.y(i, j), |i, j| e.z(i, j), |i, j| e.sigma(i, j));
    let (m, sigma_w) = (|i, j| e.m(i, j), |i, j| e.sigma_minus_w(i, j));
    rows.push_psd(2 * n, block(n, &|i, j| e.lambda_y(i, j), &z, &y));
    cones.push(SupportedConeT::PSDTriangleConeT(2 * n));
    if e.lay.full() {
        rows.push_psd(2 * n, block(n, &sigma_w, &z, &m));
        rows.push_psd(2 * n, block(n, &m, &y, &sigma));
        cones.push(SupportedConeT::PSDTriangleConeT(2 * n));
        cones.push(SupportedConeT::PSDTriangleConeT(2 * n));
    } else {
        rows.push_psd(n, sigma_w);
        cones.push(SupportedConeT::PSDTriangleConeT(n));
    }
}

/// The conic data of the accumulated rows; with `relaxed` limits one more variable γ (after
/// the layout's) is the objective, minimised.
fn assemble(rows: Rows, cones: Vec<SupportedConeT<f64>>, lay: Layout, relaxed: bool) -> ConicData {
    let nrows = rows.b.len();
    let ncols = lay.len() + usize::from(relaxed);
    let a = CscMatrix::new_from_triplets(nrows, ncols, rows.i, rows.j, rows.v);
    let mut q = vec![0.0; ncols];
    if ncols > lay.len() {
        q[lay.len()] = 1.0;
    }
    ConicData {
        layout: lay,
        p: CscMatrix::zeros((ncols, ncols)),
        q,
        a,
        b: rows.b,
        cones,
    }
}

/// The rows and cones of [`LimitRows`]: an (n+1)×(n+1) PSD cone per x0 point and per
/// finite input limit, one nonnegative cone for the state limits (γ's column is
/// `lay.len()` when relaxed).
fn push_limits(rows: &mut Rows, cones: &mut Vec<SupportedConeT<f64>>, lay: &Layout, lim: &LimitRows) {
    let n = lay.n;
    // The bound b as an affine term: b, or b·γ when relaxed.
    let bound = |b: f64| -> Aff {
        match lim.relax {
            true => (vec![(lay.len(), b)], 0.0),
            false => (vec![], b),
        }
    };
    let y = |i: usize, j: usize| -> Aff { (vec![(lay.sym(Sym::Y, i, j), 1.0)], 0.0) };
    // Each bordered block with a unit corner (a congruence by diag(1/√corner, I)), so that a
    // tiny or huge limit does not scale its rows away from the rest of the program.
    for (c, x) in &lim.x0 {
        let r = c.sqrt();
        rows.push_psd(n + 1, |row, col| match (row, col) {
            (0, 0) => (vec![], 1.0),
            (0, j) => (vec![], x[j - 1] / r),
            (i, j) => y(i - 1, j - 1),
        });
        cones.push(SupportedConeT::PSDTriangleConeT(n + 1));
    }
    for &(i, u2) in &lim.inputs {
        let u = u2.sqrt();
        rows.push_psd(n + 1, |r, col| match (r, col) {
            (0, 0) => bound(1.0),
            (0, j) => (vec![(lay.f(i, j - 1), 1.0 / u)], 0.0),
            (r, j) => y(r - 1, j - 1),
        });
        cones.push(SupportedConeT::PSDTriangleConeT(n + 1));
    }
    for &(j, x2) in &lim.states {
        // s = 1 − Y_jj/x̄² ≥ 0 (γ − Y_jj/x̄² when relaxed).
        let (t, c) = bound(1.0);
        let terms = t.into_iter().map(|(k, v)| (k, -v));
        rows.push_row(terms.chain([(lay.sym(Sym::Y, j, j), 1.0 / x2)]), c);
    }
    if !lim.states.is_empty() {
        cones.push(SupportedConeT::NonnegativeConeT(lim.states.len()));
    }
}

/// The rows and cones of [`VertexRows`] at `lambda`: one 2n×2n PSD cone per corner,
/// [[λY, G_v], [G_vᵀ, Y]] with G_v = A_vY + B_vF.
fn push_vertices(rows: &mut Rows, cones: &mut Vec<SupportedConeT<f64>>, lay: &Layout, v: &VertexRows, lambda: f64) {
    let (n, m) = (lay.n, lay.m);
    let y = |i: usize, j: usize| -> Aff { (vec![(lay.sym(Sym::Y, i, j), 1.0)], 0.0) };
    let lambda_y = |i: usize, j: usize| scaled(y(i, j), lambda);
    for (a, b) in &v.corners {
        // (A_vY + B_vF)_rc = Σ_k A_rk Y_kc + Σ_l B_rl F_lc.
        let g = |r: usize, c: usize| -> Aff {
            let mut t: Vec<(usize, f64)> = (0..n).map(|k| (lay.sym(Sym::Y, k, c), a[(r, k)])).collect();
            t.extend((0..m).map(|l| (lay.f(l, c), b[(r, l)])));
            (t, 0.0)
        };
        rows.push_psd(2 * n, block(n, &lambda_y, &g, &y));
        cones.push(SupportedConeT::PSDTriangleConeT(2 * n));
    }
}

/// Reads Y, F, Σ and M of Theorem 1 from a solution vector, as the solver returned them
/// (Y and, in the full formulation, Σ and M are symmetric by the layout). Where Σ was
/// eliminated it is ((I − A) Y − B F)/(2α), not symmetrised (its asymmetry is the residual
/// of the rows S − Sᵀ = 0, which the certificate reports); where M was dropped the point is
/// completed by [`complete_reduced`].
pub fn read_point(
    lay: &Layout,
    x: &[f64],
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    w: &DMatrix<f64>,
    alpha: f64,
) -> Variables {
    let n = lay.n;
    let y = lay.read_sym(x, Sym::Y);
    let f = lay.read_f(x);
    if lay.full() {
        return Variables {
            y,
            f,
            sigma: lay.read_sym(x, Sym::Sigma),
            m: lay.read_sym(x, Sym::M),
        };
    }
    let sigma = ((DMatrix::identity(n, n) - a) * &y - b * &f) / (2.0 * alpha);
    complete_reduced(y, f, sigma, w, alpha)
}

/// The solution vector of an objective program of [`build_objective`] at (Y, F), the
/// objective's own variables at their smallest values for (Y, F): X = F Y⁻¹ Fᵀ (cost),
/// γ = max_i f_i Y⁻¹ f_iᵀ / s_i² (effort). None when Y is not positive definite.
pub fn pack_objective(lay: &Layout, rows: &ObjectiveRows, y: &DMatrix<f64>, f: &DMatrix<f64>) -> Option<Vec<f64>> {
    let chol = nalgebra::Cholesky::new(crate::linalg::symmetrize(y))?;
    let fy = f * chol.inverse() * f.transpose();
    let base = lay.len();
    let mut x = vec![0.0; base + rows.extra(lay.m)];
    for j in 0..lay.n {
        for i in 0..=j {
            x[lay.sym(Sym::Y, i, j)] = 0.5 * (y[(i, j)] + y[(j, i)]);
        }
        for i in 0..lay.m {
            x[lay.f(i, j)] = f[(i, j)];
        }
    }
    match rows {
        ObjectiveRows::Cost { .. } => {
            for l in 0..lay.m {
                for k in 0..=l {
                    x[x_index(base, k, l)] = 0.5 * (fy[(k, l)] + fy[(l, k)]);
                }
            }
        }
        ObjectiveRows::Effort { scales, .. } => {
            x[base] = scales
                .iter()
                .enumerate()
                .map(|(i, s)| fy[(i, i)] / (s * s))
                .fold(0.0, f64::max);
        }
        ObjectiveRows::Spread { .. } => {}
    }
    Some(x)
}

/// Largest power of two by which [`complete_reduced`] scales a reduced point.
const MAX_REDUCED_SCALE_EXP: i32 = 64;

/// M for a point of the reduced formulation: M = 2 (Y Σ⁻¹ Y + Z (Σ − W)⁻¹ Z), Z = Y − 2αΣ,
/// with Σ its symmetric part. Then M ⪰ 2·YΣ⁻¹Y and M ⪰ 2·Z(Σ−W)⁻¹Z, so both M-blocks of
/// Theorem 1 hold with margin whenever Σ ≻ W. When Σ − W is singular (a boundary point) or
/// slightly indefinite, (Y, F, Σ) is first scaled by the smallest c = 2^k (k ≤ 64) that
/// makes cΣ − W positive definite: (E) and the first LMI are homogeneous, and
/// cΣ − W = c(Σ − W) + (c − 1)W ≻ 0 for c > 1 when Σ ⪰ W, since W ≻ 0; K = FY⁻¹ is
/// unchanged (docs/solver.md, "The reduced formulation"). Never NaN: when no such c exists
/// (Σ far from Σ ⪰ W), M = 2YΣ⁻¹Y where Σ ≻ 0, else 0, and the certificate fails.
pub fn complete_reduced(
    y: DMatrix<f64>,
    f: DMatrix<f64>,
    sigma: DMatrix<f64>,
    w: &DMatrix<f64>,
    alpha: f64,
) -> Variables {
    let n = y.nrows();
    let sym = crate::linalg::symmetrize(&sigma);
    for k in 0..=MAX_REDUCED_SCALE_EXP {
        let c = 2f64.powi(k);
        let (yc, sc) = (&y * c, &sym * c);
        let (Some(cs), Some(cw)) = (nalgebra::Cholesky::new(sc.clone()), nalgebra::Cholesky::new(&sc - w)) else {
            continue;
        };
        let z = &yc - &sc * (2.0 * alpha);
        let m = crate::linalg::symmetrize(&((&yc * cs.solve(&yc) + &z * cw.solve(&z)) * 2.0));
        if crate::linalg::all_finite(&m) {
            return Variables {
                y: yc,
                f: &f * c,
                sigma: sigma * c,
                m,
            };
        }
    }
    let m = match nalgebra::Cholesky::new(sym) {
        Some(cs) => crate::linalg::symmetrize(&(&y * cs.solve(&y) * 2.0)),
        None => DMatrix::zeros(n, n),
    };
    let m = if crate::linalg::all_finite(&m) {
        m
    } else {
        DMatrix::zeros(n, n)
    };
    Variables { y, f, sigma, m }
}

/// Sums coefficients of repeated columns (Y_kj appears in several terms).
fn merge(mut e: Vec<(usize, f64)>) -> Vec<(usize, f64)> {
    e.sort_by_key(|t| t.0);
    let mut out: Vec<(usize, f64)> = Vec::with_capacity(e.len());
    for (c, v) in e {
        match out.last_mut() {
            Some(last) if last.0 == c => last.1 += v,
            _ => out.push((c, v)),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_indices_are_a_bijection() {
        let lay = Layout {
            n: 3,
            m: 2,
            formulation: Formulation::Full,
        };
        let mut seen = vec![false; lay.len()];
        for v in [Sym::Y, Sym::Sigma, Sym::M] {
            for j in 0..3 {
                for i in 0..=j {
                    let k = lay.sym(v, i, j);
                    assert!(!seen[k]);
                    seen[k] = true;
                    assert_eq!(k, lay.sym(v, j, i));
                }
            }
        }
        for i in 0..2 {
            for j in 0..3 {
                assert!(!seen[lay.f(i, j)]);
                seen[lay.f(i, j)] = true;
            }
        }
        assert!(seen.iter().all(|&s| s));
    }

    /// s = b − A x of the conic data at x.
    fn slack(data: &ConicData, x: &[f64]) -> Vec<f64> {
        let mut ax = vec![0.0; data.b.len()];
        for (col, xc) in x.iter().enumerate() {
            for idx in data.a.colptr[col]..data.a.colptr[col + 1] {
                ax[data.a.rowval[idx]] += data.a.nzval[idx] * xc;
            }
        }
        data.b.iter().zip(&ax).map(|(b, ax)| b - ax).collect()
    }

    /// The svec rows of `blk` starting at `row` match the slack; returns the next row.
    fn check_psd_rows(slack: &[f64], mut row: usize, blk: &DMatrix<f64>) -> usize {
        for c in 0..blk.ncols() {
            for r in 0..=c {
                let scale = if r == c { 1.0 } else { 2f64.sqrt() };
                assert!((slack[row] - scale * blk[(r, c)]).abs() < 1e-14, "row {row}");
                row += 1;
            }
        }
        row
    }

    #[test]
    fn reduced_rows_reproduce_the_symmetry_constraint_and_lmis() {
        // As below, for the reduced formulation: S − Sᵀ = 0 with S = (I − A) Y − B F, then
        // [[λY, Z], [Z, Y]] ⪰ 0 and Σ − W ⪰ 0 with Σ = sym(S)/(2α), Z = Y − 2αΣ.
        let a = DMatrix::from_row_slice(3, 3, &[1.0, 0.2, 0.1, -0.3, 0.9, 0.4, 0.05, -0.2, 0.7]);
        let b = DMatrix::from_row_slice(3, 2, &[0.5, 0.1, 1.0, -0.4, 0.2, 0.3]);
        let w = DMatrix::from_row_slice(3, 3, &[0.2, 0.05, 0.0, 0.05, 0.1, 0.01, 0.0, 0.01, 0.3]);
        let (alpha, lambda) = (0.3, 0.8);
        let data = build(&a, &b, &w, alpha, lambda, None, Formulation::Reduced, None, None);
        let lay = data.layout;
        assert_eq!(lay.len(), 6 + 6);
        let x: Vec<f64> = (0..lay.len()).map(|k| 0.1 * (k as f64 + 1.0).sin()).collect();
        let (y, f) = (lay.read_sym(&x, Sym::Y), lay.read_f(&x));
        let s = (DMatrix::identity(3, 3) - &a) * &y - &b * &f;
        let slack = slack(&data, &x);
        let mut row = 0;
        for j in 0..3 {
            for i in 0..j {
                assert!((slack[row] + (s[(i, j)] - s[(j, i)])).abs() < 1e-15, "row {row}");
                row += 1;
            }
        }
        let sigma = crate::linalg::symmetrize(&s) / (2.0 * alpha);
        let z = &y - &sigma * (2.0 * alpha);
        row = check_psd_rows(&slack, row, &crate::linalg::block2(&(&y * lambda), &z, &z, &y));
        row = check_psd_rows(&slack, row, &(&sigma - &w));
        assert_eq!(row, data.b.len());
        assert_eq!(
            data.cones.len(),
            3,
            "zero cone, the 2n block and the n block: {:?}",
            data.cones.len()
        );
    }

    #[test]
    fn limit_rows_reproduce_the_unit_corner_blocks() {
        // After Theorem 1's rows: [[1, x0ᵀ/√c], [x0/√c, Y]], [[γ, f/ū], [fᵀ/ū, Y]] (γ = 1
        // unless relaxed), and γ − Y_jj/x̄² ≥ 0, in that order.
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.2, -0.3, 0.9]);
        let b = DMatrix::from_row_slice(2, 1, &[0.5, 1.0]);
        let w = DMatrix::identity(2, 2) * 0.1;
        for relax in [false, true] {
            let lim = LimitRows {
                x0: vec![(4.0, DVector::from_row_slice(&[0.3, -0.2]))],
                inputs: vec![(0, 9.0)],
                states: vec![(1, 0.25)],
                relax,
            };
            let plain = build(&a, &b, &w, 0.3, 0.8, None, Formulation::Full, None, None);
            let data = build(&a, &b, &w, 0.3, 0.8, None, Formulation::Full, Some(&lim), None);
            let lay = data.layout;
            let gamma = 0.7;
            let mut x: Vec<f64> = (0..lay.len()).map(|k| 0.1 * (k as f64 + 1.0).sin()).collect();
            if relax {
                x.push(gamma);
            }
            let g = if relax { gamma } else { 1.0 };
            let (y, f) = (lay.read_sym(&x, Sym::Y), lay.read_f(&x));
            let slack = slack(&data, &x);
            let bordered = |corner: f64, row: [f64; 2]| {
                DMatrix::from_fn(3, 3, |r, c| match (r, c) {
                    (0, 0) => corner,
                    (0, j) => row[j - 1],
                    (i, 0) => row[i - 1],
                    (i, j) => y[(i - 1, j - 1)],
                })
            };
            let mut row = plain.b.len();
            row = check_psd_rows(&slack, row, &bordered(1.0, [0.15, -0.1]));
            row = check_psd_rows(&slack, row, &bordered(g, [f[(0, 0)] / 3.0, f[(0, 1)] / 3.0]));
            assert!((slack[row] - (g - y[(1, 1)] / 0.25)).abs() < 1e-14);
            assert_eq!(row + 1, data.b.len());
            assert_eq!(data.q.iter().sum::<f64>(), if relax { 1.0 } else { 0.0 });
        }
    }

    #[test]
    fn rebuilding_m_at_a_boundary_point_scales_instead_of_nan() {
        // Σ − W singular (Σ = W exactly): M needs (Σ − W)⁻¹, so the point is scaled by 2,
        // which keeps K = FY⁻¹ and makes 2Σ − W = W ≻ 0.
        let w = DMatrix::from_row_slice(2, 2, &[0.2, 0.05, 0.05, 0.1]);
        let y = DMatrix::from_row_slice(2, 2, &[1.0, 0.1, 0.1, 2.0]);
        let f = DMatrix::from_row_slice(1, 2, &[0.3, -0.2]);
        let v = complete_reduced(y.clone(), f.clone(), w.clone(), &w, 0.1);
        assert!(crate::linalg::all_finite(&v.m), "{}", v.m);
        assert_eq!(v.y, &y * 2.0);
        assert_eq!(v.f, &f * 2.0);
        assert!(crate::linalg::min_eigenvalue_sym(&(&v.sigma - &w)).unwrap() > 0.0);
        // Far from Σ ⪰ W: still finite (the certificate fails on it).
        let v = complete_reduced(y.clone(), f, -&w, &w, 0.1);
        assert!(crate::linalg::all_finite(&v.m));
    }

    #[test]
    fn constraint_rows_reproduce_the_equality_and_lmis() {
        // Evaluate b − A x at a chosen point and compare with the matrices built directly.
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.2, -0.3, 0.9]);
        let b = DMatrix::from_row_slice(2, 1, &[0.5, 1.0]);
        let w = DMatrix::from_row_slice(2, 2, &[0.2, 0.05, 0.05, 0.1]);
        let (alpha, lambda) = (0.3, 0.8);
        let data = build(&a, &b, &w, alpha, lambda, None, Formulation::Full, None, None);
        let lay = data.layout;
        let x: Vec<f64> = (0..lay.len()).map(|k| 0.1 * (k as f64 + 1.0).sin()).collect();
        let (y, s, m, f) = (
            lay.read_sym(&x, Sym::Y),
            lay.read_sym(&x, Sym::Sigma),
            lay.read_sym(&x, Sym::M),
            lay.read_f(&x),
        );
        let slack = slack(&data, &x);
        // Equality rows hold A Y + B F − Y + 2αΣ column by column, with s = −(that).
        let eq = &a * &y + &b * &f - &y + &s * (2.0 * alpha);
        for j in 0..2 {
            for i in 0..2 {
                assert!((slack[j * 2 + i] + eq[(i, j)]).abs() < 1e-15);
            }
        }
        // First PSD block, unscaled from svec.
        let z = &y - &s * (2.0 * alpha);
        let blocks = [
            crate::linalg::block2(&(&y * lambda), &z, &z, &y),
            crate::linalg::block2(&(&s - &w), &z, &z, &m),
            crate::linalg::block2(&m, &y, &y, &s),
        ];
        let mut row = 4;
        for blk in &blocks {
            row = check_psd_rows(&slack, row, blk);
        }
        assert_eq!(row, data.b.len());
    }
}
