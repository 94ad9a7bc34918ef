//! A primal-dual interior-point solver for the conic programs of natural gradient descent
//! control (Theorem 1 of the paper), exploiting their structure: the equality
//! A Y + B F = Y − 2αΣ is eliminated once (an orthonormal basis of its solutions), each
//! PSD cone is scaled as V·X·V with O(d³) products, and the Newton system is the small
//! dense Schur complement in the remaining variables (see README.md).
//!
//! [`sdp`] is the general block-diagonal SDP solver; [`theorem1`] poses Theorem 1 on it,
//! as a feasibility problem or with a design [`Objective`] (the cost bound or the input
//! effort, on the reduced program); [`solve`] does both and returns Y, F, Σ, M in the plant's
//! units, and the objective's value.

pub mod dense;
pub mod sdp;
pub mod theorem1;

pub use sdp::{Iteration, Settings, Status};
pub use theorem1::{Formulation, Limits, Objective, Point, Problem};

/// The result of [`solve`].
#[derive(Debug, Clone)]
pub struct Solution {
    pub status: Status,
    /// The last iterate (Y, F, Σ and, for [`Formulation::Full`], M; original units), for every
    /// status that ran at least one iteration except the infeasibility ones. Only
    /// [`Status::Solved`] promises the tolerances; every point still needs the caller's
    /// certificate.
    pub point: Option<Point>,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Relative primal residual ‖s − 𝒜x − C‖/max(1, …) of the scaled program.
    pub primal_residual: f64,
    /// Relative dual residual.
    pub dual_residual: f64,
    /// Absolute duality gap of the scaled program.
    pub gap: f64,
    /// The objective at the returned point, in the plant's units: J = tr(QY) + 2 tr(NF) +
    /// tr(RX) of [`Objective::Cost`] (X the program's own, X ⪰ F Y⁻¹ Fᵀ), γ of
    /// [`Objective::Effort`]; None for [`Objective::Feasible`] or without a point.
    pub objective_value: Option<f64>,
    /// Why the problem or settings were rejected, or what failed numerically.
    pub message: Option<String>,
    /// Wall time of setup (null-space basis, data scaling), seconds.
    pub setup_time: f64,
    /// Wall time of the iterations, seconds.
    pub solve_time: f64,
}

/// Solves Theorem 1 for `problem`: a feasibility problem as in the paper, or the optimum of
/// the program of `problem.objective` (see [`Objective`]).
pub fn solve(problem: &Problem, settings: &Settings) -> Solution {
    solve_with_progress(problem, settings, &mut |_| {})
}

/// [`solve`], calling `progress` once per iteration (iteration number, residuals, gap).
pub fn solve_with_progress(problem: &Problem, settings: &Settings, progress: &mut dyn FnMut(&Iteration)) -> Solution {
    let rejected = |msg: String| Solution {
        status: Status::InvalidInput,
        point: None,
        iterations: 0,
        primal_residual: f64::NAN,
        dual_residual: f64::NAN,
        gap: f64::NAN,
        objective_value: None,
        message: Some(msg),
        setup_time: 0.0,
        solve_time: 0.0,
    };
    if let Err(e) = problem.validate().and_then(|_| settings.validate()) {
        return rejected(e);
    }
    solve_inner(problem, settings, progress)
}

fn solve_inner(problem: &Problem, settings: &Settings, progress: &mut dyn FnMut(&Iteration)) -> Solution {
    let t0 = std::time::Instant::now();
    let lifted = theorem1::Lifted::new(problem);
    let setup_time = t0.elapsed().as_secs_f64();
    let t1 = std::time::Instant::now();
    let sol = sdp::solve(&lifted.sdp, settings, progress);
    let has_point = !sol.x.is_empty() && !sol.status.is_infeasible();
    Solution {
        status: sol.status,
        point: has_point.then(|| lifted.point(&sol.x)),
        objective_value: lifted.objective_value(&sol.x).filter(|_| has_point),
        iterations: sol.iterations,
        primal_residual: sol.primal_residual,
        dual_residual: sol.dual_residual,
        gap: sol.gap,
        message: sol.message,
        setup_time,
        solve_time: t1.elapsed().as_secs_f64(),
    }
}
