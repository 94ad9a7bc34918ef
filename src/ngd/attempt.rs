//! The record of one step of the retry sequence (docs/solver.md): which method ran with
//! which settings, how it ended, and whether the certificate accepted its point.

use super::recovery::Scaling;
use clarabel::solver::SolverStatus;
use serde::Serialize;

/// How one attempt ended. The first twelve variants mirror Clarabel's `SolverStatus` (a
/// solver step); the last two belong to the solver-free construction (docs/theory.md (c)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Status {
    /// Clarabel: the problem was not solved (the solver did not run).
    Unsolved,
    /// Clarabel: terminated with a solution.
    Solved,
    /// Clarabel: the problem is primal infeasible (a certificate of infeasibility was returned).
    PrimalInfeasible,
    /// Clarabel: the problem is dual infeasible.
    DualInfeasible,
    /// Clarabel: terminated with a solution of reduced accuracy.
    AlmostSolved,
    /// Clarabel: primal infeasible, certificate of reduced accuracy.
    AlmostPrimalInfeasible,
    /// Clarabel: dual infeasible, certificate of reduced accuracy.
    AlmostDualInfeasible,
    /// Clarabel: iteration limit reached before a solution or certificate.
    MaxIterations,
    /// Clarabel: time limit reached before a solution or certificate.
    MaxTime,
    /// Clarabel: terminated with a numerical error.
    NumericalError,
    /// Clarabel: terminated for lack of progress.
    InsufficientProgress,
    /// Clarabel: terminated by a user callback.
    CallbackTerminated,
    /// No solver ran: a point was built from a gain by docs/theory.md (c)'s construction.
    Constructed,
    /// No solver ran, and no point could be built (the pole placement was singular, or
    /// A + BK is not diagonalizable with real eigenvalues).
    NotConstructed,
}

impl From<SolverStatus> for Status {
    fn from(s: SolverStatus) -> Self {
        match s {
            SolverStatus::Unsolved => Status::Unsolved,
            SolverStatus::Solved => Status::Solved,
            SolverStatus::PrimalInfeasible => Status::PrimalInfeasible,
            SolverStatus::DualInfeasible => Status::DualInfeasible,
            SolverStatus::AlmostSolved => Status::AlmostSolved,
            SolverStatus::AlmostPrimalInfeasible => Status::AlmostPrimalInfeasible,
            SolverStatus::AlmostDualInfeasible => Status::AlmostDualInfeasible,
            SolverStatus::MaxIterations => Status::MaxIterations,
            SolverStatus::MaxTime => Status::MaxTime,
            SolverStatus::NumericalError => Status::NumericalError,
            SolverStatus::InsufficientProgress => Status::InsufficientProgress,
            SolverStatus::CallbackTerminated => Status::CallbackTerminated,
        }
    }
}

impl Status {
    /// Clarabel's (full accuracy) certificate of primal infeasibility.
    pub fn is_infeasible(&self) -> bool {
        *self == Status::PrimalInfeasible
    }
    /// Clarabel's reduced-accuracy certificate of primal infeasibility.
    pub fn is_almost_infeasible(&self) -> bool {
        *self == Status::AlmostPrimalInfeasible
    }
    /// Whether the step returned a point to certify.
    pub fn has_point(&self) -> bool {
        matches!(self, Status::Solved | Status::AlmostSolved | Status::Constructed)
    }
    /// Whether no solver ran (the construction's statuses).
    pub fn is_constructive(&self) -> bool {
        matches!(self, Status::Constructed | Status::NotConstructed)
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Debug::fmt(self, f)
    }
}

/// One solver configuration of the retry sequence.
#[derive(Debug, Clone, Serialize)]
pub struct SolverConfig {
    /// The step's name, as listed in docs/solver.md.
    pub label: &'static str,
    /// Clarabel's `direct_solve_method` ("faer" or "qdldl").
    pub direct_solve_method: &'static str,
    /// Clarabel's `static_regularization_constant`.
    pub static_regularization_constant: f64,
    /// Clarabel's `max_iter`.
    pub max_iter: u32,
    /// Whether the data is rescaled first ([`Scaling::balance`], exact).
    pub balanced: bool,
}

/// A solver-free step: a point built from a gain by docs/theory.md (c)'s construction.
#[derive(Debug, Clone, Serialize)]
pub struct Construction {
    /// The step's name, e.g. "pole placement (Chebyshev points of [0, 0.99] sqrt(lambda))".
    pub label: String,
    /// "pole placement" (a design's fallback) or "eigenvector basis" (`certify`'s first step).
    pub method: &'static str,
    /// The closed-loop poles placed, ascending (empty for a given gain). They depend on λ
    /// only, so the constructed gain does not depend on α.
    pub poles: Vec<f64>,
    /// Always "none": no solver runs.
    pub solver: &'static str,
    /// Whether the gain and point were built in balanced units and mapped back exactly.
    pub balanced: bool,
}

/// What was run in one attempt: a Clarabel configuration or a construction.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum Step {
    /// A Clarabel solve of the conic program.
    Solver(SolverConfig),
    /// A solver-free construction.
    Construction(Construction),
}

impl Step {
    /// The step's name.
    pub fn label(&self) -> &str {
        match self {
            Step::Solver(c) => c.label,
            Step::Construction(c) => &c.label,
        }
    }
    /// Whether the step ran on balanced data.
    pub fn balanced(&self) -> bool {
        match self {
            Step::Solver(c) => c.balanced,
            Step::Construction(c) => c.balanced,
        }
    }
}

/// What one attempt produced.
#[derive(Debug, Clone, Serialize)]
pub struct Attempt {
    /// The step that ran (its settings, or the construction and its pole set).
    pub settings: Step,
    /// How it ended.
    pub status: Status,
    /// Interior-point iterations (0 for a construction).
    pub iterations: u32,
    /// Wall time of building + solving (or constructing), seconds.
    pub solve_time: f64,
    /// Whether our certificate accepted the point (None when no point was returned).
    pub certified: Option<bool>,
    /// The failed checks when the certificate rejected the point, or why no point was built.
    pub failure: Option<String>,
    /// The exact rescaling the step worked in, for a balanced step (the point was mapped
    /// back before certification on the original data).
    pub scaling: Option<Scaling>,
}

impl Attempt {
    /// Whether the point came from a solver (false for a construction).
    pub fn from_solver(&self) -> bool {
        matches!(self.settings, Step::Solver(_))
    }
    /// "label → status", with ", balanced data" for a balanced construction (a solver
    /// step's label already says so).
    pub fn summary(&self) -> String {
        match (&self.settings, self.settings.balanced()) {
            (Step::Construction(c), true) => format!("{}, balanced data → {}", c.label, self.status),
            (s, _) => format!("{} → {}", s.label(), self.status),
        }
    }
}

/// The documented retry sequence (docs/solver.md): Clarabel's defaults with the faer
/// solver, the same on balanced data, then larger static regularisation (which cures
/// NumericalError at the first iteration), qdldl, and regularisation on balanced data. A
/// balanced step whose scaling is the identity is skipped. After the sequence, a design
/// tries the solver-free points of [`super::construction`].
pub fn retry_sequence() -> Vec<SolverConfig> {
    let cfg = |label, direct_solve_method, static_regularization_constant, max_iter, balanced| SolverConfig {
        label,
        direct_solve_method,
        static_regularization_constant,
        max_iter,
        balanced,
    };
    vec![
        cfg("faer", "faer", 1e-8, 200, false),
        cfg("faer, balanced data", "faer", 1e-8, 200, true),
        cfg("faer, static regularization 1e-6", "faer", 1e-6, 400, false),
        cfg("faer, static regularization 1e-4", "faer", 1e-4, 400, false),
        cfg("qdldl, static regularization 1e-6", "qdldl", 1e-6, 400, false),
        cfg(
            "faer, balanced data, static regularization 1e-6",
            "faer",
            1e-6,
            400,
            true,
        ),
    ]
}
