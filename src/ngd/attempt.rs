//! The record of one step of the retry sequence (docs/solver.md): which method ran with
//! which settings, how it ended, and whether the certificate accepted its point.

use super::recovery::Scaling;
use clarabel::solver::SolverStatus;
use serde::Serialize;

/// How one attempt ended. The first twelve variants mirror Clarabel's `SolverStatus` (a
/// solver step; ngd-ipm's statuses map onto the same names, see [`From<ngd_ipm::Status>`]),
/// `InvalidInput` is ngd-ipm's own, and the last two belong to the solver-free construction
/// (docs/theory.md (c)).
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
    /// ngd-ipm: the problem data or the settings were rejected before any iteration.
    InvalidInput,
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

impl From<ngd_ipm::Status> for Status {
    fn from(s: ngd_ipm::Status) -> Self {
        match s {
            ngd_ipm::Status::Solved => Status::Solved,
            ngd_ipm::Status::AlmostSolved => Status::AlmostSolved,
            ngd_ipm::Status::PrimalInfeasible => Status::PrimalInfeasible,
            ngd_ipm::Status::AlmostPrimalInfeasible => Status::AlmostPrimalInfeasible,
            ngd_ipm::Status::DualInfeasible => Status::DualInfeasible,
            ngd_ipm::Status::MaxIterations => Status::MaxIterations,
            ngd_ipm::Status::NumericalError => Status::NumericalError,
            ngd_ipm::Status::InvalidInput => Status::InvalidInput,
        }
    }
}

impl Status {
    /// A solver's (full accuracy) certificate of primal infeasibility.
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

/// Which conic solver a design tries first (the other one is its fallback, docs/solver.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SolverChoice {
    /// Clarabel (sparse KKT interior point): the default, and the reference of the tests.
    #[default]
    Clarabel,
    /// ngd-ipm (crates/ngd-ipm): the interior-point method that eliminates Theorem 1's
    /// equality and works on the dense Schur complement; much faster from n ≈ 16 on.
    Ipm,
}

impl SolverChoice {
    /// The solver's name as summary.json's `solver.name` gives it.
    pub fn name(self) -> &'static str {
        match self {
            SolverChoice::Clarabel => "Clarabel",
            SolverChoice::Ipm => "ngd-ipm",
        }
    }
}

/// One solver configuration of the retry sequence.
#[derive(Debug, Clone, Serialize)]
pub struct SolverConfig {
    /// The step's name, as listed in docs/solver.md.
    pub label: &'static str,
    /// The solver that runs ("clarabel" or "ipm").
    pub solver: SolverChoice,
    /// Clarabel's `direct_solve_method` ("blocks", "faer" or "qdldl"); "faer" (its dense
    /// Cholesky) for ngd-ipm.
    pub direct_solve_method: &'static str,
    /// Clarabel's `static_regularization_constant`, or ngd-ipm's `static_reg`.
    pub static_regularization_constant: f64,
    /// The solver's iteration limit.
    pub max_iter: u32,
    /// Whether the data is rescaled first ([`Scaling::balance`], exact). Always false for
    /// ngd-ipm, which balances the data itself (exactly, in powers of two).
    pub balanced: bool,
}

/// The largest state dimension n for which the `blocks` step runs. Its KKT solver
/// (vendor/clarabel/README.ngdctl.md) factors the PSD cones' dense blocks first, each with
/// (2n)(2n+1)/2 rows, and then a dense block of the variables and the zero cone's rows:
/// faster than faer's sparse LDLᵀ for small n (Clarabel's build + solve 0.69× of faer's time
/// at n = 4 and 0.66× at n = 8, full formulation: docs/benchmarks.md, round 5), but at
/// n = 16 one solve takes 1.86 s (200 ms an iteration), and its dense storage grows as n⁴.
pub const BLOCKS_MAX_STATES: usize = 8;

impl SolverConfig {
    /// Whether the step runs for a plant of `n` states (`blocks` only up to
    /// [`BLOCKS_MAX_STATES`]).
    pub fn runs_for(&self, n: usize) -> bool {
        self.direct_solve_method != "blocks" || n <= BLOCKS_MAX_STATES
    }

    /// Whether the step solved balanced data (its own balancing for ngd-ipm): a primal
    /// infeasibility certificate from such a step ends the retry sequence.
    pub fn on_balanced_data(&self) -> bool {
        self.balanced || self.solver == SolverChoice::Ipm
    }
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

/// What was run in one attempt: a solver configuration or a construction.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum Step {
    /// A solve of the conic program (Clarabel or ngd-ipm).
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
    /// The record of a solver step that ran `cfg` for `iterations` since `started`, before the
    /// certificate has judged its point (`certified` is set by the caller).
    pub fn of_solver_step(
        cfg: &SolverConfig,
        status: Status,
        iterations: u32,
        started: std::time::Instant,
        failure: Option<String>,
        scaling: Option<Scaling>,
    ) -> Self {
        Attempt {
            settings: Step::Solver(cfg.clone()),
            status,
            iterations,
            solve_time: started.elapsed().as_secs_f64(),
            certified: None,
            failure,
            scaling,
        }
    }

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

/// The documented retry sequence (docs/solver.md) for `first`, the solver tried first.
/// Clarabel's steps: its defaults with the block LDLᵀ KKT solver (small plants only,
/// [`SolverConfig::runs_for`]), the same with faer's, the same on balanced data, then
/// larger static regularisation (which cures NumericalError at the first iteration), qdldl,
/// and regularisation on balanced data. ngd-ipm's one step ("ipm", its defaults) comes
/// first with [`SolverChoice::Ipm`] and after Clarabel's steps with
/// [`SolverChoice::Clarabel`]. A balanced step whose scaling is the identity is skipped.
/// After the sequence, a design tries the solver-free points of [`super::construction`].
pub fn retry_sequence(first: SolverChoice) -> Vec<SolverConfig> {
    let cfg = |label, direct_solve_method, static_regularization_constant, max_iter, balanced| SolverConfig {
        label,
        solver: SolverChoice::Clarabel,
        direct_solve_method,
        static_regularization_constant,
        max_iter,
        balanced,
    };
    let defaults = ngd_ipm::Settings::default();
    let ipm = SolverConfig {
        label: "ipm",
        solver: SolverChoice::Ipm,
        direct_solve_method: "faer",
        static_regularization_constant: defaults.static_reg,
        max_iter: defaults.max_iter,
        balanced: false,
    };
    let clarabel = [
        cfg("blocks", "blocks", 1e-8, 200, false),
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
    ];
    match first {
        SolverChoice::Ipm => std::iter::once(ipm).chain(clarabel).collect(),
        SolverChoice::Clarabel => clarabel.into_iter().chain(std::iter::once(ipm)).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chosen_solver_goes_first_and_the_other_follows_before_the_construction() {
        let labels = |s: SolverChoice| {
            retry_sequence(s)
                .iter()
                .map(|c| (c.label, c.solver))
                .collect::<Vec<_>>()
        };
        let clarabel = labels(SolverChoice::Clarabel);
        let ipm = labels(SolverChoice::Ipm);
        assert_eq!(clarabel.len(), 8);
        assert_eq!(clarabel[0], ("blocks", SolverChoice::Clarabel));
        assert_eq!(clarabel[1], ("faer", SolverChoice::Clarabel));
        assert_eq!(clarabel[7], ("ipm", SolverChoice::Ipm));
        assert_eq!(ipm[0], ("ipm", SolverChoice::Ipm));
        assert_eq!(ipm[1..], clarabel[..7]);
        let step = &retry_sequence(SolverChoice::Ipm)[0];
        assert!(!step.balanced && step.on_balanced_data());
        assert!(!retry_sequence(SolverChoice::Clarabel)[0].on_balanced_data());
    }

    #[test]
    fn the_blocks_step_runs_for_small_plants_only() {
        let seq = retry_sequence(SolverChoice::Clarabel);
        let runs = |n| {
            seq.iter()
                .filter(|c| c.runs_for(n))
                .map(|c| c.label)
                .collect::<Vec<_>>()
        };
        assert_eq!(runs(BLOCKS_MAX_STATES)[..2], ["blocks", "faer"]);
        assert_eq!(runs(BLOCKS_MAX_STATES + 1)[0], "faer");
        assert_eq!(runs(BLOCKS_MAX_STATES + 1).len(), seq.len() - 1);
    }

    #[test]
    fn ipm_statuses_map_onto_the_same_names() {
        use ngd_ipm::Status as S;
        let cases = [
            (S::Solved, Status::Solved),
            (S::AlmostSolved, Status::AlmostSolved),
            (S::PrimalInfeasible, Status::PrimalInfeasible),
            (S::AlmostPrimalInfeasible, Status::AlmostPrimalInfeasible),
            (S::DualInfeasible, Status::DualInfeasible),
            (S::MaxIterations, Status::MaxIterations),
            (S::NumericalError, Status::NumericalError),
            (S::InvalidInput, Status::InvalidInput),
        ];
        for (from, to) in cases {
            assert_eq!(Status::from(from), to);
        }
        assert!(Status::from(S::PrimalInfeasible).is_infeasible());
        assert!(!Status::from(S::MaxIterations).has_point());
        assert_eq!(SolverChoice::Ipm.name(), "ngd-ipm");
        assert_eq!(serde_json::to_value(SolverChoice::Ipm).unwrap(), "ipm");
    }
}
