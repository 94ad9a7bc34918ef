//! The solver half of a design: one solver step ([`solve`]: Clarabel, or ngd-ipm by
//! [`solve_ipm`]) returns an uncertified point, and [`walk`] runs the retry sequence,
//! judging each point with [`super::certify`].

use super::attempt::{Attempt, ClarabelStep, IpmStep, Status, Step};
use super::progress::Progress;
use super::recovery::Scaling;
use super::{sdp, Achieved, Certified, DesignOptions, NgdParams, Variables};
use crate::error::{Error, Result};
use crate::plant::Plant;
use clarabel::solver::{DefaultInfo, DefaultSettings, DefaultSolver, IPSolver};
use nalgebra::DMatrix;
use std::time::Instant;

/// One solver step: Theorem 1 (with F = K Y when a gain is given, u = K x) built on the
/// plant's data, or on the balanced data when `scaling` is given, solved by the step's
/// solver with its settings, and the point (if any) mapped back to the original
/// coordinates. Not certified.
pub fn solve(
    plant: &Plant,
    params: NgdParams,
    opts: &DesignOptions,
    step: &Step,
    scaling: Option<&Scaling>,
    fixed_gain: Option<&DMatrix<f64>>,
) -> Result<(Attempt, Option<Variables>)> {
    let cfg = match step {
        Step::Clarabel(cfg) => cfg,
        Step::Ipm(cfg) => return Ok(solve_ipm(plant, params, opts, cfg, fixed_gain)),
        Step::Construction(c) => {
            return Err(Error::SolverFailed(format!(
                "{}: a construction is not a solver step",
                c.label
            )))
        }
    };
    let t0 = Instant::now();
    let limits = opts.objective.limit_rows(plant);
    let (solver, data, (a, b, w)) = clarabel_solve(plant, params, opts, cfg, scaling, fixed_gain, limits.as_ref())?;
    let sol = &solver.solution;
    let status = Status::from(sol.status);
    let point = status
        .has_point()
        .then(|| plant_point(&data, &sol.x, (&a, &b, &w), params.alpha, scaling));
    let mut attempt = Attempt::of_solver_step(step, status, sol.iterations, t0, None, scaling.cloned());
    attempt.objective_value = (opts.objective.is_optimum() && point.is_some()).then_some(sol.obj_val);
    Ok((attempt, point))
}

/// The point of a solution vector `x` of a program built on the step's data `abw`, mapped
/// back to the plant's coordinates when the step solved on balanced data.
fn plant_point(
    data: &sdp::ConicData,
    x: &[f64],
    (a, b, w): (&DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>),
    alpha: f64,
    scaling: Option<&Scaling>,
) -> Variables {
    let v = sdp::read_point(&data.layout, x, a, b, w, alpha);
    match scaling {
        Some(s) => s.unscale(&v),
        None => v,
    }
}

/// Clarabel's gap and feasibility tolerances for an objective program (its default, 1e-8,
/// for Theorem 1 alone). On the bundled plant 1e-9 reaches Solved in 24 iterations; 3e-10
/// and below end AlmostSolved (Clarabel's reduced accuracy, 5e-5), a worse point.
pub const OBJECTIVE_TOL: f64 = 1e-9;

/// The data (A, B, W) of a step: the plant's, or the balanced data.
type StepData = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);

/// Builds Theorem 1 (with `limits` in the plant's units, mapped to the balanced ones when
/// `scaling` is given) on the step's data and runs Clarabel with the step's settings,
/// showing its progress under the step's label when [`DesignOptions::progress`] is set.
#[allow(clippy::too_many_arguments)]
fn clarabel_solve(
    plant: &Plant,
    params: NgdParams,
    opts: &DesignOptions,
    cfg: &ClarabelStep,
    scaling: Option<&Scaling>,
    fixed_gain: Option<&DMatrix<f64>>,
    limits: Option<&sdp::LimitRows>,
) -> Result<(DefaultSolver<f64>, sdp::ConicData, StepData)> {
    // From the start of the step (building the program included); not with `verbose`, where
    // Clarabel's own log shows the iterations.
    let progress = Progress::new(opts.progress && !opts.verbose, "Clarabel", &cfg.label);
    let vertices = sdp::VertexRows::of(plant);
    let (abw, gain, limits, vertices) = match scaling {
        Some(s) => (
            s.apply(&plant.a, &plant.b, &plant.w),
            fixed_gain.map(|k| s.gain_to_scaled(k)),
            limits.map(|r| r.scaled(s)),
            vertices.map(|v| v.scaled(s)),
        ),
        None => (
            (plant.a.clone(), plant.b.clone(), plant.w.clone()),
            fixed_gain.cloned(),
            limits.cloned(),
            vertices,
        ),
    };
    let (a, b, w) = &abw;
    let data = match opts.objective.rows(plant) {
        Some(rows) => sdp::build_objective(
            a,
            b,
            w,
            params.alpha,
            params.lambda,
            &rows,
            limits.as_ref(),
            vertices.as_ref(),
        ),
        None => sdp::build(
            a,
            b,
            w,
            params.alpha,
            params.lambda,
            gain.as_ref(),
            opts.formulation,
            limits.as_ref(),
            vertices.as_ref(),
        ),
    };
    // An optimum is compared across solvers (tests/objectives.rs): tighter than Clarabel's
    // default 1e-8.
    let mut settings = DefaultSettings {
        max_threads: opts.max_threads,
        direct_solve_method: cfg.direct_solve_method.name().to_string(),
        static_regularization_constant: cfg.static_regularization_constant,
        max_iter: cfg.max_iter,
        verbose: opts.verbose,
        iterative_refinement_enable: opts.refinement(),
        ..DefaultSettings::default()
    };
    if opts.objective.is_optimum() {
        settings.tol_gap_abs = OBJECTIVE_TOL;
        settings.tol_gap_rel = OBJECTIVE_TOL;
        settings.tol_feas = OBJECTIVE_TOL;
    }
    let mut solver = DefaultSolver::new(&data.p, &data.q, &data.a, &data.b, &data.cones, settings)
        .map_err(|e| Error::SolverFailed(format!("Clarabel rejected the problem: {e}")))?;
    if opts.verbose {
        // Clarabel logs to stdout by default; stdout is reserved for results.
        clarabel::io::ConfigurablePrintTarget::print_to_stream(&mut solver, Box::new(std::io::stderr()));
    }
    let report = progress.clone();
    solver.set_termination_callback(move |info: &DefaultInfo<f64>| {
        report.update(info.iterations, info.res_primal, info.res_dual, info.gap_abs);
        false // never stops the solve
    });
    solver.solve();
    progress.finish();
    Ok((solver, data, abw))
}

/// The outcome of one relaxation solve ([`relaxation`]).
#[derive(Debug, Clone)]
pub struct Relaxed {
    /// γ at the returned point: an upper bound on γ* (to the primal feasibility tolerance).
    pub gamma: f64,
    /// Clarabel's dual objective. Not a usable lower bound here: the infimum is often
    /// approached only as Y grows without bound in directions no limit sees, Clarabel stops
    /// with AlmostSolved, and the dual objective then matches γ while the optima of
    /// different steps differ (reported, not used).
    pub dual_bound: f64,
    /// The returned point, in the plant's coordinates (uncertified).
    pub point: Variables,
}

/// The relaxation of the limits ([`sdp::LimitRows::relax`]) solved by one Clarabel step:
/// its attempt record and, when (almost) solved, bounds on γ* = inf γ such that Theorem 1
/// holds with every limit scaled by γ (ū² → γū², x̄² → γx̄²), with the returned point.
/// None for a plant without active limits.
pub fn relaxation(
    plant: &Plant,
    params: NgdParams,
    opts: &DesignOptions,
    cfg: &ClarabelStep,
    scaling: Option<&Scaling>,
) -> Result<Option<(Attempt, Option<Relaxed>)>> {
    let Some(mut limits) = sdp::LimitRows::of(plant) else {
        return Ok(None);
    };
    limits.relax = true;
    let t0 = Instant::now();
    let (solver, data, (a, b, w)) = clarabel_solve(plant, params, opts, cfg, scaling, None, Some(&limits))?;
    let sol = &solver.solution;
    let status = Status::from(sol.status);
    let optimum = matches!(status, Status::Solved | Status::AlmostSolved).then(|| Relaxed {
        gamma: sol.x[data.layout.len()],
        dual_bound: sol.obj_val_dual,
        point: plant_point(&data, &sol.x, (&a, &b, &w), params.alpha, scaling),
    });
    let attempt = Attempt::of_solver_step(
        &Step::Clarabel(cfg.clone()),
        status,
        sol.iterations,
        t0,
        None,
        scaling.cloned(),
    );
    Ok(Some((attempt, optimum)))
}

/// One ngd-ipm step on the plant's data and limits (ngd-ipm balances them itself, exactly,
/// and returns the point in the plant's units). A reduced point's M is completed by
/// [`sdp::complete_reduced`], as for Clarabel's. Not certified.
pub fn solve_ipm(
    plant: &Plant,
    params: NgdParams,
    opts: &DesignOptions,
    cfg: &IpmStep,
    fixed_gain: Option<&DMatrix<f64>>,
) -> (Attempt, Option<Variables>) {
    let t0 = Instant::now();
    let objective = match opts.objective.rows(plant) {
        None => ngd_ipm::Objective::Feasible,
        Some(sdp::ObjectiveRows::Cost { q, r, n }) => ngd_ipm::Objective::Cost { q, r, n },
        Some(sdp::ObjectiveRows::Effort { cap: None, .. }) => ngd_ipm::Objective::Effort,
        Some(_) => {
            let failure = Some(format!("ngd-ipm has no rows for the {} program", opts.objective.name()));
            let attempt = Attempt::of_solver_step(&Step::Ipm(cfg.clone()), Status::InvalidInput, 0, t0, failure, None);
            return (attempt, None);
        }
    };
    // ngd-ipm poses an objective program exactly; ngdctl's carries the margin δ of
    // sdp::OBJECTIVE_MARGIN, so it is handed λ(1 − δ) and (1 + δ)W: (L1) and (C) then match
    // sdp::build_objective's rows exactly, and Σ − (1 + δ)W ⪰ 0 becomes Σ − (1 + δ)²W ⪰ 0,
    // 1e-12 tighter.
    let optimum = opts.objective.is_optimum();
    let (lambda, w) = match optimum {
        true => (
            params.lambda * (1.0 - sdp::OBJECTIVE_MARGIN),
            &plant.w * (1.0 + sdp::OBJECTIVE_MARGIN),
        ),
        false => (params.lambda, plant.w.clone()),
    };
    let problem = ngd_ipm::Problem {
        a: plant.a.clone(),
        b: plant.b.clone(),
        w,
        alpha: params.alpha,
        lambda,
        fixed_gain: fixed_gain.cloned(),
        objective,
        formulation: match opts.formulation {
            sdp::Formulation::Full => ngd_ipm::Formulation::Full,
            sdp::Formulation::Reduced => ngd_ipm::Formulation::Reduced,
        },
        // The same constraints as sdp::LimitRows::of: none unless a limit is finite (the
        // effort objective always has its x0 rows).
        // An optimum's limits carry the margin δ as sdp::LimitRows::tightened: ū√(1 − δ),
        // x̄√(1 − δ), x0/√(1 − δ).
        limits: match plant.limits.is_active() || opts.objective.limit_rows(plant).is_some() {
            true => {
                let root = if optimum {
                    (1.0 - sdp::OBJECTIVE_MARGIN).sqrt()
                } else {
                    1.0
                };
                ngd_ipm::Limits {
                    inputs: plant.limits.inputs.iter().map(|u| u * root).collect(),
                    states: plant.limits.states.iter().map(|x| x * root).collect(),
                    x0: plant.x0.iter().map(|x| x / root).collect(),
                }
            }
            false => ngd_ipm::Limits::default(),
        },
    };
    let settings = ngd_ipm::Settings {
        max_iter: opts.ipm_max_iter.unwrap_or(cfg.max_iter),
        static_reg: cfg.static_reg,
        eps_rel_objective: cfg.eps_rel_objective,
        ..ngd_ipm::Settings::default()
    };
    let progress = Progress::new(opts.progress, "ngd-ipm", &cfg.label);
    let mut report =
        |it: &ngd_ipm::Iteration| progress.update(it.iteration, it.primal_residual, it.dual_residual, it.gap);
    let sol = ngd_ipm::solve_with_progress(&problem, &settings, &mut report);
    progress.finish();
    let status = Status::from(sol.status);
    let point = sol.point.filter(|_| status.has_point()).map(|p| match p.m {
        Some(m) => Variables {
            y: p.y,
            f: p.f,
            sigma: p.sigma,
            m,
        },
        None => sdp::complete_reduced(p.y, p.f, p.sigma, &plant.w, params.alpha),
    });
    let failure = sol.message.filter(|_| point.is_none());
    let mut attempt = Attempt::of_solver_step(&Step::Ipm(cfg.clone()), status, sol.iterations, t0, failure, None);
    attempt.objective_value = sol.objective_value.filter(|_| optimum && point.is_some());
    (attempt, point)
}

/// An objective program's optimum refined on its active face ([`super::kkt::refine`]) from
/// the solver's point v, in the plant's coordinates and on the program the Clarabel path
/// builds (so the same refinement, whichever solver returned v): the refined point, its
/// objective value and what was done. None for Theorem 1 alone, or when no refined point
/// is accepted.
fn refined(
    plant: &Plant,
    params: NgdParams,
    opts: &DesignOptions,
    v: &Variables,
) -> Option<(Variables, f64, super::kkt::Refinement)> {
    let rows = opts.objective.rows(plant)?;
    let limits = opts.objective.limit_rows(plant);
    let data = sdp::build_objective(
        &plant.a,
        &plant.b,
        &plant.w,
        params.alpha,
        params.lambda,
        &rows,
        limits.as_ref(),
        sdp::VertexRows::of(plant).as_ref(),
    );
    let x = sdp::pack_objective(&data.layout, &rows, &v.y, &v.f)?;
    let (xr, refinement) = super::kkt::refine(&data, &x)?;
    let value = data.q.iter().zip(&xr).map(|(q, x)| q * x).sum();
    let point = sdp::read_point(&data.layout, &xr, &plant.a, &plant.b, &plant.w, params.alpha);
    Some((point, value, refinement))
}

/// The outcome of [`walk`].
pub struct Walk {
    /// Every attempt, in order.
    pub attempts: Vec<Attempt>,
    /// The certified point and what its objective achieved (the point of the last attempt).
    pub design: Option<(Certified, Option<Achieved>)>,
    /// Whether some step reported (almost) primal infeasibility.
    pub claimed_infeasible: bool,
    /// The certificate's reason for the last rejected solver point.
    pub certificate_failure: Option<String>,
}

/// Runs the solver steps in order until one returns a point the certificate accepts. A
/// balanced step whose scaling is the identity is skipped. PrimalInfeasible on balanced
/// data (ngd-ipm's, which balances itself, or data that balancing leaves unchanged) ends
/// the walk; Clarabel's on unbalanced data only skips to the balanced steps, because
/// Clarabel reports it for feasible but badly scaled plants (docs/solver.md).
/// AlmostPrimalInfeasible ends nothing. For an objective program a certified point whose
/// status is not Solved and whose refinement ([`refined`]) was not accepted is kept and used
/// only when no later step reaches Solved.
pub fn walk(
    plant: &Plant,
    params: NgdParams,
    opts: &DesignOptions,
    steps: &[Step],
    balance: &Scaling,
    fixed_gain: Option<&DMatrix<f64>>,
) -> Result<Walk> {
    let mut out = Walk {
        attempts: Vec::new(),
        design: None,
        claimed_infeasible: false,
        certificate_failure: None,
    };
    let mut infeasible = false;
    // An optimum at reduced accuracy (AlmostSolved) is not yet the optimum to the stated
    // tolerance: unless its refinement on the active face was accepted (then it is the
    // optimum to rounding), it is kept, and used only when no later step reaches Solved.
    let mut reduced: Option<(Attempt, (Certified, Option<Achieved>))> = None;
    for step in steps {
        if step.balanced() && balance.is_identity() || infeasible && !step.on_balanced_data() {
            continue;
        }
        let scaling = step.balanced().then_some(balance);
        let (mut attempt, point) = solve(plant, params, opts, step, scaling, fixed_gain)?;
        if let Some(v) = point {
            // The program's value at the point the certificate judges.
            let mut value = attempt.objective_value.unwrap_or(f64::NAN);
            let certified = match refined(plant, params, opts, &v) {
                Some((r, refined_value, refinement)) => {
                    match super::certify(plant, params, r, fixed_gain, &opts.tolerances) {
                        Ok(c) => {
                            (value, attempt.refinement) = (refined_value, Some(refinement));
                            Ok(c)
                        }
                        Err(_) => super::certify(plant, params, v, fixed_gain, &opts.tolerances),
                    }
                }
                None => super::certify(plant, params, v, fixed_gain, &opts.tolerances),
            };
            match certified {
                Ok(point) => {
                    let achieved =
                        super::objective::achieved(plant, &opts.objective, &point, value, attempt.refinement.clone())?;
                    let d = (point, achieved);
                    attempt.certified = Some(true);
                    if opts.objective.is_optimum() && attempt.status != Status::Solved && attempt.refinement.is_none() {
                        reduced.get_or_insert((attempt.clone(), d));
                        out.attempts.push(attempt);
                        continue;
                    }
                    out.attempts.push(attempt);
                    out.design = Some(d);
                    return Ok(out);
                }
                Err(reason) => {
                    attempt.certified = Some(false);
                    attempt.failure = Some(reason.clone());
                    out.certificate_failure = Some(reason);
                }
            }
        }
        infeasible |= attempt.status.is_infeasible();
        out.claimed_infeasible |= attempt.status.is_infeasible() || attempt.status.is_almost_infeasible();
        out.attempts.push(attempt);
        if infeasible && (step.on_balanced_data() || balance.is_identity()) {
            break;
        }
    }
    if let Some((mut attempt, d)) = reduced {
        // Listed again last, as the attempt the design comes from.
        attempt.failure = Some(format!(
            "{}: no step reached Solved, so this reduced-accuracy optimum is the design",
            attempt.status
        ));
        out.attempts.push(attempt);
        out.design = Some(d);
    }
    Ok(out)
}
