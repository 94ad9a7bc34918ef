//! Designs under input and state limits (docs/theory.md (e)): the smallest λ under the
//! limits by bisection, which limits bind, and why a problem with limits is infeasible.
//! The constraints themselves are in [`super::sdp`] and checked by
//! [`super::certificate::evaluate_limits`].
//!
//! With limits, feasibility is monotone in λ (a point feasible at λ is feasible at every
//! λ' ≥ λ: only [[λY, Z], [Z, Y]] ⪰ 0 depends on λ, and it loosens as λ grows), so the set of
//! feasible λ is an interval [λ*, 1) or (λ*, 1), and bisection with one feasibility solve per
//! step finds λ* to within its bracket (a quasi-convex problem: a generalized eigenvalue
//! problem in (Y, F)).

use super::certificate::{LimitProblem, Which};
use super::recovery::Scaling;
use super::solve::Relaxed;
use super::{
    feasibility, solve_refined, Bisection, Certified, DesignOptions, Feasibility, MinLambdaKind, NgdDesign, NgdParams,
};
use super::{retry_sequence, solve, Attempt, ClarabelStep, SolverChoice, Step, Variables, MAX_LAMBDA};
use crate::error::{Error, Result};
use crate::plant::Plant;

/// The bisection of [`min_lambda`] stops when hi − lo ≤ LIMITED_REL_TOL·hi: λ* lies in
/// (lower, λ] with λ − lower ≤ 1e-4·λ, unless the design at the upper end did not certify
/// and λ was moved up ([`super::MinLambda::tolerance`] is the final width).
pub const LIMITED_REL_TOL: f64 = 1e-4;

/// The plant with one limit removed (set to +∞).
fn without(plant: &Plant, which: Which) -> Plant {
    let mut p = plant.clone();
    match which {
        Which::Input(i) => p.limits.inputs[i] = f64::INFINITY,
        Which::State(j) => p.limits.states[j] = f64::INFINITY,
    }
    p
}

/// How much smaller λ is in the relaxed program of [`relaxed_design`] than the λ it is
/// certified at: (L1) then holds with a margin of about this relative size.
pub const RELAXED_LAMBDA_MARGIN: f64 = 1e-6;

/// The Clarabel steps of the retry sequence that decide limits
/// ([`ClarabelStep::decides_limits`]), in order: Clarabel's defaults, on balanced data and
/// with static regularisation 1e-6.
fn limit_steps() -> Vec<ClarabelStep> {
    retry_sequence(SolverChoice::Clarabel)
        .into_iter()
        .filter_map(|s| match s {
            Step::Clarabel(c) if c.decides_limits => Some(c),
            _ => None,
        })
        .collect()
}

/// The Clarabel steps that solve the relaxation: those of [`limit_steps`], each labelled
/// "…, relaxed limits (min gamma)".
pub fn relaxed_steps() -> Vec<ClarabelStep> {
    limit_steps()
        .into_iter()
        .map(|c| ClarabelStep {
            label: format!("{}, relaxed limits (min gamma)", c.label),
            ..c
        })
        .collect()
}

/// The relaxation at `params` by the steps of [`relaxed_steps`] in order, until one solves
/// it, in the reduced formulation: every attempt, and γ* with the optimal point. Adds the
/// solves to `solves`.
fn solve_relaxation(
    plant: &Plant,
    params: NgdParams,
    opts: &DesignOptions,
    solves: &mut usize,
) -> Result<(Vec<Attempt>, Option<Relaxed>)> {
    let balance = Scaling::balance(&plant.a, &plant.b, &plant.w);
    // Σ eliminated and M dropped: the same admissible set, fewer cones (2–3× faster here).
    let opts = &DesignOptions {
        formulation: super::Formulation::Reduced,
        ..opts.clone()
    };
    let mut attempts = Vec::new();
    for cfg in relaxed_steps() {
        if cfg.balanced && balance.is_identity() {
            continue;
        }
        *solves += 1;
        let Some((attempt, optimum)) = solve::relaxation(plant, params, opts, &cfg, cfg.balanced.then_some(&balance))?
        else {
            break;
        };
        attempts.push(attempt);
        if optimum.is_some() {
            return Ok((attempts, optimum));
        }
    }
    Ok((attempts, None))
}

/// γ* of the relaxation ([`super::sdp::LimitRows::relax`]) at `params`: the smallest γ
/// such that Theorem 1 holds with every limit scaled by γ (ū² → γū², x̄² → γx̄²); feasible
/// under the limits exactly when γ* ≤ 1 (to Clarabel's accuracy). None when no step
/// solves it (or no limit is active). Adds the solves to `solves`.
pub fn relaxation(
    plant: &Plant,
    params: NgdParams,
    opts: &DesignOptions,
    solves: &mut usize,
) -> Result<Option<Relaxed>> {
    Ok(solve_relaxation(plant, params, opts, solves)?.1)
}

/// A design under the limits from the relaxation's optimum rather than a feasibility
/// solve (which Clarabel often cannot finish where the feasible set is thin, near the
/// smallest λ): the relaxation solved at λ(1 − [`RELAXED_LAMBDA_MARGIN`]), and when
/// γ* ≤ 1 its point scaled by c = 1/√γ*, which keeps Theorem 1 (homogeneous, and
/// cΣ − W = c(Σ − W) + (c − 1)W) and leaves every limit LMI with slack (x0: cY ⪰ Y;
/// inputs and states: c·γ* = √γ* ≤ 1), then certified at λ. The attempts and the
/// certified point.
pub fn relaxed_design(
    plant: &Plant,
    params: NgdParams,
    opts: &DesignOptions,
    solves: &mut usize,
) -> Result<(Vec<Attempt>, Option<Certified>)> {
    let solved_at = NgdParams {
        lambda: params.lambda * (1.0 - RELAXED_LAMBDA_MARGIN),
        ..params
    };
    let (mut attempts, optimum) = solve_relaxation(plant, solved_at, opts, solves)?;
    let (Some(Relaxed { gamma, point: v, .. }), Some(last)) = (optimum, attempts.last_mut()) else {
        return Ok((attempts, None));
    };
    if !(gamma > 0.0 && gamma <= 1.0) {
        last.certified = Some(false);
        last.failure = Some(format!(
            "gamma* = {gamma:.6} > 1: the limits would have to be {:.4} times larger",
            gamma.sqrt()
        ));
        return Ok((attempts, None));
    }
    let c = 1.0 / gamma.sqrt();
    let v = Variables {
        y: v.y * c,
        f: v.f * c,
        sigma: v.sigma * c,
        m: v.m * c,
    };
    match super::certify(plant, params, v, None, &opts.tolerances) {
        Ok(point) => {
            last.certified = Some(true);
            Ok((attempts, Some(point)))
        }
        Err(reason) => {
            last.certified = Some(false);
            last.failure = Some(reason);
            Ok((attempts, None))
        }
    }
}

/// What one λ's relaxation (and, where it cannot tell, a design) says about feasibility
/// under the limits.
pub enum Verdict {
    /// Feasible: the relaxation's point has γ ≤ 1, or a design certified (then it is here).
    Feasible(Option<Box<NgdDesign>>),
    /// Infeasible to Clarabel's accuracy: with `Some(γ)` the relaxation's point has γ > 1
    /// (Clarabel found no smaller γ); with None no step solved the relaxation and no design
    /// certified.
    Infeasible(Option<f64>),
}

/// Above this γ the relaxation's verdict "infeasible" is taken as it is; below it (and
/// above 1) a feasibility solve is tried too, since Clarabel's relaxed optima scatter there
/// (measured: up to 1.99 where another step finds 0.70, near the minimum at 5 V).
pub const AMBIGUOUS_GAMMA: f64 = 4.0;

/// The [`Verdict`] at `params`: the relaxation's point decides when γ ≤ 1 (feasible) or
/// γ > [`AMBIGUOUS_GAMMA`] (infeasible); in between, and when no step solves the
/// relaxation, the Clarabel feasibility steps that decide limits ([`limit_steps`]: `faer`,
/// `faer, balanced data`, `faer, static regularization 1e-6`) and then
/// [`relaxed_design`] are tried, and a certified design makes it feasible. Clarabel's dual
/// objective is no proof here: it matches the primal one to 1e-5 while the steps' optima
/// differ (the infimum lies at unbounded Y, docs/solver.md). Adds the solves to `solves`.
pub fn decide(plant: &Plant, params: NgdParams, opts: &DesignOptions, solves: &mut usize) -> Result<Verdict> {
    let gamma = relaxation(plant, params, opts, solves)?.map(|r| r.gamma);
    match gamma {
        Some(g) if g <= 1.0 => return Ok(Verdict::Feasible(None)),
        Some(g) if g > AMBIGUOUS_GAMMA => return Ok(Verdict::Infeasible(Some(g))),
        _ => {}
    }
    let balance = Scaling::balance(&plant.a, &plant.b, &plant.w);
    let steps: Vec<Step> = limit_steps().into_iter().map(Step::Clarabel).collect();
    let mut walk = solve::walk(plant, params, opts, &steps, &balance, None)?;
    *solves += walk.attempts.len();
    if let Some((point, achieved)) = walk.design.take() {
        let d = NgdDesign::new(point, walk.attempts, opts.formulation, achieved);
        return Ok(Verdict::Feasible(Some(Box::new(d))));
    }
    if gamma.is_some() {
        return Ok(Verdict::Infeasible(gamma));
    }
    Ok(match relaxed_design(plant, params, opts, solves)? {
        (attempts, Some(point)) => {
            let d = NgdDesign::new(point, attempts, super::Formulation::Reduced, None);
            Verdict::Feasible(Some(Box::new(d)))
        }
        (_, None) => Verdict::Infeasible(None),
    })
}

/// Whether the plant with `which` removed is feasible at `params`: by the theory when no
/// limit remains (docs/theory.md (d)), else by [`decide`].
fn feasible_without(
    plant: &Plant,
    which: Which,
    params: NgdParams,
    opts: &DesignOptions,
    solves: &mut usize,
) -> Result<bool> {
    let p = without(plant, which);
    if !p.limits.is_active() {
        return Ok(feasibility(&p, params.lambda) == Feasibility::Feasible);
    }
    Ok(matches!(decide(&p, params, opts, solves)?, Verdict::Feasible(_)))
}

/// The limits whose removal alone makes `params` feasible, as labels.
fn binding(plant: &Plant, params: NgdParams, opts: &DesignOptions, solves: &mut usize) -> Result<Vec<String>> {
    let Some(lp) = LimitProblem::of(plant) else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for w in lp.finite() {
        if feasible_without(plant, w, params, opts, solves)? {
            out.push(lp.label(w));
        }
    }
    Ok(out)
}

/// The error of a design under limits that found no certified point (`err`). When the
/// plant without limits is feasible at λ (docs/theory.md (d)) and the relaxation finds no
/// point with γ ≤ 1 ([`decide`]): [`Error::Infeasible`] saying that the limits, not the
/// plant, make it so, by about how much they would have to grow (√γ), and each limit whose
/// removal alone restores feasibility. When the relaxation shows a
/// feasible point but Clarabel claimed infeasibility, that claim is a numerical failure
/// ([`Error::SolverFailed`]). Otherwise `err` stands.
pub fn explain_infeasible(plant: &Plant, params: NgdParams, opts: &DesignOptions, err: Error) -> Result<Error> {
    if feasibility(plant, params.lambda) != Feasibility::Feasible {
        return Ok(err);
    }
    let at = format!("alpha = {}, lambda = {}", params.alpha, params.lambda);
    let verdict = decide(plant, params, opts, &mut 0)?;
    let gamma = match (&verdict, &err) {
        (Verdict::Feasible(_), Error::Infeasible(m)) => {
            return Ok(Error::SolverFailed(format!(
                "{m}; but the relaxation of the limits has a feasible point at {at}, so the report of infeasibility is a numerical failure"
            )))
        }
        (Verdict::Infeasible(Some(g)), _) => format!(
            "Clarabel's relaxation (every limit scaled by sqrt(gamma)) finds no point with gamma <= 1, the smallest found is gamma = {g:.6}, so the limits would have to be about {:.4} times larger",
            g.sqrt()
        ),
        (Verdict::Infeasible(None), Error::Infeasible(_)) => "Clarabel reports primal infeasibility".to_string(),
        _ => return Ok(err),
    };
    let binds = binding(plant, params, opts, &mut 0)?;
    let which = match binds.as_slice() {
        [] => "no single limit's removal restores feasibility (several bind together)".to_string(),
        [one] => format!("the binding limit is {one}: without it Theorem 1 is feasible"),
        many => format!(
            "each of {} binds: without any one of them Theorem 1 is feasible",
            many.join(", ")
        ),
    };
    let tried = match err {
        Error::Infeasible(m) | Error::SolverFailed(m) | Error::CertificateFailed(m) => m,
        other => other.to_string(),
    };
    Ok(Error::Infeasible(format!(
        "no design under the limits for {at}: the limits make the problem infeasible, not the plant (without them Theorem 1 is feasible here, docs/theory.md (d)); {gamma}; {which} ({tried})"
    )))
}

/// How [`min_lambda`] decides (its [`super::MinLambda::method`]), for the solver tried first.
pub fn limited_method(first: SolverChoice) -> String {
    let design = match first {
        SolverChoice::Clarabel => "the retry sequence with Clarabel first",
        SolverChoice::Ipm => "the retry sequence with ngd-ipm first",
    };
    format!(
        "bisection on lambda; each step decided by Clarabel's relaxation of the limits (min gamma with every limit scaled by gamma), since neither solver gives an infeasibility certificate near the minimum (ngd-ipm's full-accuracy certificates reach only lambda <= 0.51-0.63 on the bundled plant at 10-2 V); the design at the upper end by {design}, certified"
    )
}

/// The smallest λ under the plant's (active) limits at this α, to within
/// [`LIMITED_REL_TOL`]: bisection on (0, [`MAX_LAMBDA`]] with one [`decide`] per step
/// (usually one relaxation solve; feasibility is monotone in λ), then the certified design
/// at the upper end ([`relaxed_design`], else a design; moved up by the bracket width,
/// doubling, until one certifies), and the binding limits at the lower end
/// ([`super::MinLambda::binding`]). The lower end is infeasible to Clarabel's accuracy (its
/// relaxation found no γ ≤ 1 there), not proven.
pub fn min_lambda(plant: &Plant, alpha: f64, opts: &DesignOptions) -> Result<Bisection> {
    let design_at = |lambda: f64| solve_refined(plant, NgdParams::new(alpha, lambda)?, opts, None);
    let mut solves = 0;
    let (mut lo, mut hi) = (0.0, MAX_LAMBDA);
    let top = NgdParams::new(alpha, hi)?;
    let mut best: Option<NgdDesign> = match decide(plant, top, opts, &mut solves)? {
        Verdict::Infeasible(Some(_)) => {
            let err = Error::Infeasible(format!("not even lambda = {MAX_LAMBDA} is feasible under the limits"));
            return Err(explain_infeasible(plant, top, opts, err)?);
        }
        Verdict::Feasible(d) => d.map(|d| *d),
        Verdict::Infeasible(None) => None,
    };
    while hi - lo > LIMITED_REL_TOL * hi {
        let mid = 0.5 * (lo + hi);
        match decide(plant, NgdParams::new(alpha, mid)?, opts, &mut solves)? {
            Verdict::Feasible(d) => {
                hi = mid;
                if let Some(d) = d {
                    best = Some(*d);
                }
            }
            Verdict::Infeasible(_) => lo = mid,
        }
    }
    let mut step = hi - lo;
    // With ngd-ipm first, its step tries the design at the upper end first (the bisection's
    // verdicts stay Clarabel's); a failed attempt is listed before the design's own.
    let mut ipm_attempts = Vec::new();
    if opts.solver == SolverChoice::Ipm {
        let steps: Vec<Step> = retry_sequence(SolverChoice::Ipm)
            .into_iter()
            .filter(|s| matches!(s, Step::Ipm(_)))
            .collect();
        let balance = Scaling::balance(&plant.a, &plant.b, &plant.w);
        let mut walk = solve::walk(plant, NgdParams::new(alpha, hi)?, opts, &steps, &balance, None)?;
        solves += walk.attempts.len();
        match walk.design.take() {
            Some((point, achieved)) => best = Some(NgdDesign::new(point, walk.attempts, opts.formulation, achieved)),
            None => ipm_attempts = walk.attempts,
        }
    }
    let mut design = loop {
        if let Some(d) = best.take().filter(|d| d.params.lambda == hi) {
            break d;
        }
        if let (attempts, Some(point)) = relaxed_design(plant, NgdParams::new(alpha, hi)?, opts, &mut solves)? {
            break NgdDesign::new(point, attempts, super::Formulation::Reduced, None);
        }
        solves += 1;
        match design_at(hi) {
            Ok(d) => break d,
            Err(Error::Infeasible(_) | Error::SolverFailed(_) | Error::CertificateFailed(_)) if hi < MAX_LAMBDA => {
                hi = (hi + step).min(MAX_LAMBDA);
                step *= 2.0;
            }
            Err(e @ Error::Infeasible(_)) => return Err(explain_infeasible(plant, top, opts, e)?),
            Err(e) => return Err(e),
        }
    };
    if !ipm_attempts.is_empty() {
        design.attempts.splice(0..0, ipm_attempts);
    }
    let binding = match lo > 0.0 {
        true => binding(plant, NgdParams::new(alpha, lo)?, opts, &mut solves)?,
        false => Vec::new(),
    };
    Ok(Bisection {
        method: limited_method(opts.solver),
        design,
        lower: lo,
        solves,
        tolerance: hi - lo,
        kind: MinLambdaKind::Limited,
        binding,
    })
}
