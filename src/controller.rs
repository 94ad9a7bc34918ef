//! The whole discrete controller — Kalman estimator, integrator of the tracking error and
//! gain — as one state-space realisation from [y; r] to u (docs/controller.md):
//!
//! q[k+1] = A_c q[k] + B_c [y[k]; r[k]] + E_c (sat(u[k]) − u[k]),
//! u[k]   = C_c q[k] + D_c [y[k]; r[k]],
//!
//! with the controller state q = [x̂[k|k−1]; ξ[k]] (the a-priori estimate, n entries, then,
//! with integral action, one integrator per tracked output; without it q = x̂[k|k−1]), y the p measured outputs and r the t references of the
//! tracked outputs y_t = S y (S selects rows of y). The gains follow MATLAB's `lqi`:
//! ξ[k+1] = ξ[k] + Ts (r[k] − y_t[k]) and u = K_x x̂ + K_i ξ + N̄ r (N̄: feedforward, zero or
//! absent with an integrator). Policy sign u = K x (MATLAB's `dlqr`/`lqi` return −K).
//!
//! *Current form* (MATLAB `kalman`'s M, D = 0): x̂[k|k] = (I − M C) x̂[k|k−1] + M y[k], so
//! u = K_x (I − M C) x̂⁻ + K_i ξ + K_x M y + N̄ r and x̂[k+1|k] = A x̂[k|k] + B sat(u):
//!
//! A_c = [[(A + B K_x)(I − M C), B K_i], [0, I]],  B_c = [[(A + B K_x) M, B N̄], [−Ts S, Ts I]],
//! C_c = [K_x (I − M C), K_i],                     D_c = [K_x M, N̄],   E_c = [B; 0].
//!
//! *Predictor form* (python-control `dlqe`'s L_p): u = K_x x̂⁻ + K_i ξ + N̄ r and
//! x̂[k+1|k] = A x̂⁻ + B sat(u) + L_p (y − C x̂⁻ − D sat(u)), with B̃ = B − L_p D:
//!
//! A_c = [[A − L_p C + B̃ K_x, B̃ K_i], [0, I]],  B_c = [[L_p, B̃ N̄], [−Ts S, Ts I]],
//! C_c = [K_x, K_i],                             D_c = [0, N̄],      E_c = [B̃; 0].
//!
//! (A_c, B_c, C_c, D_c) is the unsaturated linear controller; E_c feeds the estimator the
//! saturated input actually applied (sat(u) − u = 0 while |u_i| ≤ ū_i). The integrator is
//! not clamped (no anti-windup). The current form with D ≠ 0 would make u depend on itself
//! through the innovation y − C x̂ − D u; it is refused (use the predictor form).
//! Unsaturated, the plant and this controller have the closed-loop poles
//! eig(A + B K_z on the augmented plant) ∪ eig(A − L_p C) (the separation principle).

use crate::error::{Error, Result};
use crate::kalman::Kalman;
use crate::plant::{Measurement, Plant};
use nalgebra::{DMatrix, DVector};

/// Which Kalman estimator the controller runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EstimatorForm {
    /// x̂[k|k] from y[k] (MATLAB `kalman`'s M): u[k] uses the current measurement, D_c ≠ 0.
    Current,
    /// x̂[k|k−1] (python-control `dlqe`'s L_p): u[k] uses y up to k − 1, D_c's y block is 0.
    Predictor,
}

impl EstimatorForm {
    /// `current` or `predictor`.
    pub fn name(self) -> &'static str {
        match self {
            EstimatorForm::Current => "current",
            EstimatorForm::Predictor => "predictor",
        }
    }
}

/// Reference tracking of some measured outputs (MATLAB `lqi` convention, module doc).
#[derive(Debug, Clone, Default)]
pub struct Tracking {
    /// Indices into the measured outputs y of the tracked outputs y_t = S y (t of them).
    pub outputs: Vec<usize>,
    /// K_i (m×t): the integrator gain of u = K_x x̂ + K_i ξ; None without integral action.
    pub integral: Option<DMatrix<f64>>,
    /// N̄ (m×t): the reference feedforward of u = … + N̄ r; None for none.
    pub feedforward: Option<DMatrix<f64>>,
}

impl Tracking {
    /// Number of tracked outputs t.
    pub fn len(&self) -> usize {
        self.outputs.len()
    }
    /// Whether no output is tracked.
    pub fn is_empty(&self) -> bool {
        self.outputs.is_empty()
    }
}

/// The controller's realisation (module doc for the equations).
#[derive(Debug, Clone)]
pub struct Realisation {
    /// The estimator form.
    pub form: EstimatorForm,
    /// Ts in seconds: the controller runs once per plant sample.
    pub sample_time: f64,
    /// A_c ((n + t)×(n + t)).
    pub a: DMatrix<f64>,
    /// B_c ((n + t)×(p + t)): columns y, then r.
    pub b: DMatrix<f64>,
    /// C_c (m×(n + t)).
    pub c: DMatrix<f64>,
    /// D_c (m×(p + t)).
    pub d: DMatrix<f64>,
    /// E_c ((n + t)×m): q[k+1] gets E_c (sat(u) − u).
    pub e: DMatrix<f64>,
    /// The estimate x̂ that u[k] uses, x̂ = X_q q + X_y y (x̂[k|k] in the current form,
    /// x̂[k|k−1] in the predictor form): X_q (n×(n + t)).
    pub estimate_q: DMatrix<f64>,
    /// X_y (n×p).
    pub estimate_y: DMatrix<f64>,
    /// ū per input (∞: unlimited): sat(u)_i = clamp(u_i, −ū_i, ū_i).
    pub u_max: Vec<f64>,
    /// The tracked outputs (indices into y).
    pub tracked: Vec<usize>,
    /// n, the plant (and estimate) dimension.
    pub n: usize,
    /// p, the measured outputs.
    pub p: usize,
}

/// One controller step: what it commands, applies and becomes.
#[derive(Debug, Clone)]
pub struct Step {
    /// u[k] = C_c q + D_c [y; r], the linear controller's command.
    pub commanded: DVector<f64>,
    /// sat(u[k]), the input applied to the plant.
    pub applied: DVector<f64>,
    /// q[k+1].
    pub next: DVector<f64>,
}

impl Realisation {
    /// The controller of `plant` with the Kalman filter `kalman`, the state gain K_x (m×n,
    /// u = K_x x̂) and `tracking`, saturating at the plant's input limits. Shapes are
    /// usage errors; the current form with D ≠ 0 is a usage error naming the fix.
    pub fn new(
        plant: &Plant,
        kalman: &Kalman,
        k_x: &DMatrix<f64>,
        tracking: &Tracking,
        form: EstimatorForm,
    ) -> Result<Self> {
        let meas = crate::kalman::measurement(plant)?;
        check(plant, meas, k_x, tracking, form)?;
        let (n, m, p, t) = (plant.n(), plant.m(), meas.p(), tracking.len());
        // One integrator per tracked output with integral action, none without.
        let ti = if tracking.integral.is_some() { t } else { 0 };
        let ts = plant.sample_time;
        let k_i = tracking.integral.clone().unwrap_or_else(|| DMatrix::zeros(m, 0));
        let n_bar = tracking.feedforward.clone().unwrap_or_else(|| DMatrix::zeros(m, t));
        let select = DMatrix::from_fn(ti, p, |i, j| if tracking.outputs[i] == j { 1.0 } else { 0.0 });
        let (a_x, b_y, c_x, d_y, drive, est_q, est_y) = match form {
            EstimatorForm::Current => {
                let mm = &kalman.current_gain;
                let proj = DMatrix::identity(n, n) - mm * &meas.c;
                let acl = &plant.a + &plant.b * k_x;
                (
                    &acl * &proj,
                    &acl * mm,
                    k_x * &proj,
                    k_x * mm,
                    plant.b.clone(),
                    proj,
                    mm.clone(),
                )
            }
            EstimatorForm::Predictor => {
                let lp = &kalman.predictor_gain;
                let bt = &plant.b - lp * &meas.d;
                let a_x = &plant.a - lp * &meas.c + &bt * k_x;
                let est = DMatrix::identity(n, n);
                (
                    a_x,
                    lp.clone(),
                    k_x.clone(),
                    DMatrix::zeros(m, p),
                    bt,
                    est,
                    DMatrix::zeros(n, p),
                )
            }
        };
        let mut a = DMatrix::identity(n + ti, n + ti);
        a.view_mut((0, 0), (n, n)).copy_from(&a_x);
        a.view_mut((0, n), (n, ti)).copy_from(&(&drive * &k_i));
        let mut b = DMatrix::zeros(n + ti, p + t);
        b.view_mut((0, 0), (n, p)).copy_from(&b_y);
        b.view_mut((0, p), (n, t)).copy_from(&(&drive * &n_bar));
        b.view_mut((n, 0), (ti, p)).copy_from(&(-ts * &select));
        b.view_mut((n, p), (ti, ti))
            .copy_from(&(DMatrix::identity(ti, ti) * ts));
        let mut c = DMatrix::zeros(m, n + ti);
        c.view_mut((0, 0), (m, n)).copy_from(&c_x);
        c.view_mut((0, n), (m, ti)).copy_from(&k_i);
        let mut d = DMatrix::zeros(m, p + t);
        d.view_mut((0, 0), (m, p)).copy_from(&d_y);
        d.view_mut((0, p), (m, t)).copy_from(&n_bar);
        let mut e = DMatrix::zeros(n + ti, m);
        e.view_mut((0, 0), (n, m)).copy_from(&drive);
        let mut estimate_q = DMatrix::zeros(n, n + ti);
        estimate_q.view_mut((0, 0), (n, n)).copy_from(&est_q);
        Ok(Realisation {
            form,
            sample_time: ts,
            a,
            b,
            c,
            d,
            e,
            estimate_q,
            estimate_y: est_y,
            u_max: plant.limits.inputs.clone(),
            tracked: tracking.outputs.clone(),
            n,
            p,
        })
    }

    /// Dimension of q: n, plus t with integral action.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// The initial controller state q[0] = 0: x̂[0|−1] = 0 and ξ[0] = 0.
    pub fn initial(&self) -> DVector<f64> {
        DVector::zeros(self.order())
    }

    /// One step from q with measurement y and reference r (module doc): the same operations,
    /// in the same order, as the exported C `step` (src/export/c_code.rs), so the two agree to
    /// rounding: w = [y; r]; u = C_c q + D_c w; u_s = sat(u); q⁺ = A_c q + B_c w + E_c (u_s − u),
    /// each entry a left-to-right sum over columns.
    pub fn step(&self, q: &DVector<f64>, y: &DVector<f64>, r: &DVector<f64>) -> Step {
        let w: Vec<f64> = y.iter().chain(r.iter()).copied().collect();
        let m = self.c.nrows();
        let commanded = DVector::from_fn(m, |i, _| row_dot(&self.c, i, q.as_slice()) + row_dot(&self.d, i, &w));
        let applied = DVector::from_fn(m, |i, _| saturate(commanded[i], self.u_max[i]));
        let excess: Vec<f64> = (0..m).map(|i| applied[i] - commanded[i]).collect();
        let next = DVector::from_fn(self.order(), |i, _| {
            row_dot(&self.a, i, q.as_slice()) + row_dot(&self.b, i, &w) + row_dot(&self.e, i, &excess)
        });
        Step {
            commanded,
            applied,
            next,
        }
    }

    /// The estimate x̂ that u[k] uses from q[k] and y[k] (x̂[k|k] or x̂[k|k−1]).
    pub fn estimate(&self, q: &DVector<f64>, y: &DVector<f64>) -> DVector<f64> {
        &self.estimate_q * q + &self.estimate_y * y
    }
}

/// The unsaturated closed loop of `plant` and `ctrl`, state [x; q]: with u = D_y C x + C_c q
/// (+ r terms; D_y D = 0 in both forms) and y = C x + D u,
/// A_cl = [[A + B D_y C, B C_c], [B_y (C + D D_y C), A_c + B_y D C_c]], B_y, D_y the y columns
/// of B_c, D_c. Its eigenvalues are the loop's poles while no input saturates.
pub fn closed_loop_matrix(plant: &Plant, ctrl: &Realisation) -> Result<DMatrix<f64>> {
    let meas = crate::kalman::measurement(plant)?;
    let (n, nq, p) = (plant.n(), ctrl.order(), ctrl.p);
    let d_y = ctrl.d.columns(0, p).into_owned();
    let b_y = ctrl.b.columns(0, p).into_owned();
    let y_of_x = &meas.c + &meas.d * &d_y * &meas.c;
    let mut a = DMatrix::zeros(n + nq, n + nq);
    a.view_mut((0, 0), (n, n))
        .copy_from(&(&plant.a + &plant.b * &d_y * &meas.c));
    a.view_mut((0, n), (n, nq)).copy_from(&(&plant.b * &ctrl.c));
    a.view_mut((n, 0), (nq, n)).copy_from(&(&b_y * y_of_x));
    a.view_mut((n, n), (nq, nq))
        .copy_from(&(&ctrl.a + &b_y * &meas.d * &ctrl.c));
    Ok(a)
}

/// The state-feedback loop the gains were designed for (MATLAB `lqi`'s augmented plant
/// under u = K_x x + K_i ξ): [[A + B K_x, B K_i], [−Ts (C_t + D_t K_x), I − Ts D_t K_i]];
/// by the separation principle the poles of [`closed_loop_matrix`] are its eigenvalues and
/// the estimator poles eig(A − L_p C).
pub fn state_feedback_matrix(plant: &Plant, k_x: &DMatrix<f64>, tracking: &Tracking) -> Result<DMatrix<f64>> {
    let meas = crate::kalman::measurement(plant)?;
    let (n, m, t) = (plant.n(), plant.m(), tracking.len());
    let k_i = match &tracking.integral {
        Some(k) => k.clone(),
        None => return Ok(&plant.a + &plant.b * k_x),
    };
    let ct = DMatrix::from_fn(t, n, |i, j| meas.c[(tracking.outputs[i], j)]);
    let dt = DMatrix::from_fn(t, m, |i, j| meas.d[(tracking.outputs[i], j)]);
    let ts = plant.sample_time;
    let mut a = DMatrix::identity(n + t, n + t);
    a.view_mut((0, 0), (n, n)).copy_from(&(&plant.a + &plant.b * k_x));
    a.view_mut((0, n), (n, t)).copy_from(&(&plant.b * &k_i));
    a.view_mut((n, 0), (t, n)).copy_from(&(-ts * (&ct + &dt * k_x)));
    a.view_mut((n, n), (t, t))
        .copy_from(&(DMatrix::identity(t, t) - ts * &dt * &k_i));
    Ok(a)
}

/// Σ_j m[i, j] v[j], summed left to right (the order the C code uses).
fn row_dot(m: &DMatrix<f64>, i: usize, v: &[f64]) -> f64 {
    let mut s = 0.0;
    for (j, x) in v.iter().enumerate() {
        s += m[(i, j)] * x;
    }
    s
}

/// clamp(u, −ū, ū); unlimited (ū = ∞) passes u through.
pub fn saturate(u: f64, limit: f64) -> f64 {
    if u > limit {
        limit
    } else if u < -limit {
        -limit
    } else {
        u
    }
}

/// Shapes of K_x, K_i, N̄, the tracked indices, and the current form's D = 0.
fn check(plant: &Plant, meas: &Measurement, k_x: &DMatrix<f64>, tr: &Tracking, form: EstimatorForm) -> Result<()> {
    let (n, m, p, t) = (plant.n(), plant.m(), meas.p(), tr.len());
    let shape = |what: &str, g: &DMatrix<f64>, rows: usize, cols: usize| {
        if g.shape() == (rows, cols) {
            Ok(())
        } else {
            Err(Error::Usage(format!(
                "controller: {what} must be {rows}x{cols}, got {}x{}",
                g.nrows(),
                g.ncols()
            )))
        }
    };
    shape("K_x", k_x, m, n)?;
    for (what, g) in [("K_i", &tr.integral), ("N_bar", &tr.feedforward)] {
        if let Some(g) = g {
            shape(what, g, m, t)?;
        }
    }
    if let Some(&bad) = tr.outputs.iter().find(|&&i| i >= p) {
        return Err(Error::Usage(format!(
            "controller: tracked output index {bad}: the plant has p = {p} measured outputs"
        )));
    }
    if form == EstimatorForm::Current && meas.d.iter().any(|&x| x != 0.0) {
        return Err(Error::Usage(
            "--estimator current: the plant's D is not zero, so u would depend on itself through the innovation y - C xhat - D u; use --estimator predictor".into(),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saturation_clamps_and_passes_unlimited() {
        assert_eq!(saturate(12.0, 10.0), 10.0);
        assert_eq!(saturate(-12.0, 10.0), -10.0);
        assert_eq!(saturate(3.5, 10.0), 3.5);
        assert_eq!(saturate(1e300, f64::INFINITY), 1e300);
    }
}
