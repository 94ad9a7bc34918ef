//! Shared by the tests and the bench: plants, the IPM problem for a plant, and an
//! independent verifier of Theorem 1 at a returned point.
#![allow(dead_code)]

use nalgebra::DMatrix;
use ngd_ipm::{Formulation, Problem, Solution};
use ngdctl::ngd;
use ngdctl::plant::Plant;
use std::path::{Path, PathBuf};

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The bundled plant (n = 4) or bench/problems/ngd_random_n{n}.toml.
pub fn plant(n: Option<usize>) -> Plant {
    match n {
        None => ngdctl::plant::load(None).unwrap(),
        Some(n) => {
            let p = root().join(format!("bench/problems/ngd_random_n{n}.toml"));
            ngdctl::plant::load(Some(&p)).unwrap()
        }
    }
}

/// The IPM problem for the plant, with its limits and x0 set when a limit is active.
pub fn problem(p: &Plant, alpha: f64, lambda: f64, formulation: Formulation) -> Problem {
    Problem {
        a: p.a.clone(),
        b: p.b.clone(),
        w: p.w.clone(),
        alpha,
        lambda,
        fixed_gain: None,
        formulation,
        limits: limits_of(p),
        objective: Default::default(),
    }
}

/// The plant's limits for the IPM (none when no limit is finite).
pub fn limits_of(p: &Plant) -> ngd_ipm::Limits {
    match p.limits.is_active() {
        true => ngd_ipm::Limits {
            inputs: p.limits.inputs.clone(),
            states: p.limits.states.clone(),
            x0: p.x0.clone(),
        },
        false => ngd_ipm::Limits::default(),
    }
}

/// The plant with |u_i| ≤ u_max for every input (x0 as in its file).
pub fn with_u_max(p: &Plant, u_max: f64) -> Plant {
    let mut p = p.clone();
    p.limits.inputs = vec![u_max; p.m()];
    p
}

/// What the verifier found at the polished point.
#[derive(Debug)]
pub struct Verdict {
    pub equality_residual: f64,
    /// λ_min/‖block‖₂ of the three LMIs of Theorem 1.
    pub lmi_rel: [f64; 3],
    pub rho: f64,
    /// The limit LMIs as ratios (each ≤ 1 when it holds): x0ᵀY⁻¹x0 per x0 point,
    /// f_iY⁻¹f_iᵀ/ū_i² per finite input limit, Y_jj/x̄_j² per finite state limit; empty
    /// without limits.
    pub limit_ratios: Vec<f64>,
    pub k: DMatrix<f64>,
    /// ngdctl's own certificate on the same point.
    pub ngdctl_passed: bool,
    pub ngdctl_failures: String,
}

impl Verdict {
    pub fn passed(&self, lambda: f64) -> bool {
        self.equality_residual <= 1e-9
            && self.lmi_rel.iter().all(|&l| l >= -1e-9)
            && self.rho <= lambda.sqrt() + 1e-9
            && self.limit_ratios.iter().all(|&r| r <= 1.0 + 1e-7)
            && self.ngdctl_passed
    }
}

fn lmin_rel(m: &DMatrix<f64>) -> f64 {
    let ev = nalgebra::SymmetricEigen::new(m.clone()).eigenvalues;
    let lo = ev.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = ev.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    lo / hi.max(f64::MIN_POSITIVE)
}

/// K = F Y⁻¹, ngdctl's polish, then the checks (M rebuilt with ngdctl's formula for the
/// reduced formulation).
pub fn verify(p: &Plant, alpha: f64, lambda: f64, sol: &Solution) -> Option<Verdict> {
    verify_with(p, alpha, lambda, sol, true)
}

/// [`verify`], optionally without ngdctl's polish (its dense SVD of an n(n−1)/2 × n(n+1)/2
/// matrix takes minutes at n = 64; the IPM's points satisfy the equality to rounding).
pub fn verify_with(p: &Plant, alpha: f64, lambda: f64, sol: &Solution, polish: bool) -> Option<Verdict> {
    let pt = sol.point.as_ref()?;
    let chol = nalgebra::Cholesky::new(pt.y.clone())?;
    let k = chol.solve(&pt.f.transpose()).transpose();
    // The reduced formulation's M is completed by ngdctl's own rule, then the point is
    // polished (unless asked not to) as ngdctl polishes every solver point.
    let raw = match &pt.m {
        Some(m) => ngd::Variables {
            y: pt.y.clone(),
            f: pt.f.clone(),
            sigma: pt.sigma.clone(),
            m: m.clone(),
        },
        None => ngd::sdp::complete_reduced(pt.y.clone(), pt.f.clone(), pt.sigma.clone(), &p.w, alpha),
    };
    let v = if polish { ngd::polish(p, alpha, &k, raw) } else { raw };
    let (y, f, sigma, m) = (&v.y, &v.f, &v.sigma, &v.m);
    let fro = |x: &DMatrix<f64>| x.norm();
    let (a, b, w) = (&p.a, &p.b, &p.w);
    let resid = a * y + b * f - y + sigma * (2.0 * alpha);
    let scale = fro(a) * fro(y) + fro(b) * fro(f) + fro(y) + 2.0 * alpha * fro(sigma);
    let z = y - sigma * (2.0 * alpha);
    let blk = |a11: &DMatrix<f64>, a12: &DMatrix<f64>, a22: &DMatrix<f64>| {
        let n = a11.nrows();
        let mut out = DMatrix::zeros(2 * n, 2 * n);
        out.view_mut((0, 0), (n, n)).copy_from(a11);
        out.view_mut((0, n), (n, n)).copy_from(a12);
        out.view_mut((n, 0), (n, n)).copy_from(&a12.transpose());
        out.view_mut((n, n), (n, n)).copy_from(a22);
        out
    };
    let lmi_rel = [
        lmin_rel(&blk(&(y * lambda), &z, y)),
        lmin_rel(&blk(&(sigma - w), &z, m)),
        lmin_rel(&blk(m, y, sigma)),
    ];
    let acl = a + b * &k;
    let rho = acl.complex_eigenvalues().iter().map(|c| c.norm()).fold(0.0, f64::max);
    let limit_ratios = match p.limits.is_active() {
        true => {
            let yinv = nalgebra::Cholesky::new(y.clone())?.inverse();
            let quad = |x: &nalgebra::DVector<f64>| x.dot(&(&yinv * x));
            let x0 = p.x0.iter().map(quad);
            let ins = p
                .limits
                .finite_inputs()
                .map(|(i, u)| quad(&f.row(i).transpose()) / (u * u));
            let sts = p.limits.finite_states().map(|(j, x)| y[(j, j)] / (x * x));
            x0.chain(ins).chain(sts).collect()
        }
        false => vec![],
    };
    let problem = ngd::certificate::Problem { a, b, w, alpha, lambda };
    let limits = ngd::certificate::LimitProblem::of(p);
    // The solver's own point, judged as a reference point: an objective's optimum sits on
    // the boundary of Theorem 1 (LMI 1 binds, ρ = √λ), where no point is proven feasible
    // beyond rounding, so a deficit of 1e-9 is accepted here. ngdctl itself solves with the
    // margin δ (docs/theory.md (f)) and certifies with the default rule (tests/objectives.rs).
    let reference = ngd::certificate::Tolerances {
        lmi: 1e-9,
        spectral_radius: 1e-9,
        ..Default::default()
    };
    let evaluation = ngd::certificate::evaluate_with_limits(&problem, limits.as_ref(), &v, &k, &reference);
    let (ngdctl_passed, ngdctl_failures) = match evaluation {
        Ok(c) => (c.certificate.passed, c.certificate.failures()),
        Err(e) => (false, e.to_string()),
    };
    Some(Verdict {
        equality_residual: fro(&resid) / scale.max(f64::MIN_POSITIVE),
        lmi_rel,
        rho,
        limit_ratios,
        k,
        ngdctl_passed,
        ngdctl_failures,
    })
}
