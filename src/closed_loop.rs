//! The plant under the whole controller ([`crate::controller::Realisation`]), with actuator
//! saturation and seeded noise:
//!
//! x[k+1] = A x[k] + B sat(u[k]) + w[k],   y[k] = C x[k] + D sat(u[k]) + v[k],
//!
//! w ~ N(0, W), v ~ N(0, V) white, from x[0] = the plant's first x0 and q[0] = 0. With D ≠ 0
//! the measurement uses the input of the same sample: the predictor-form controller computes
//! u[k] before y[k] is needed (u[k] depends on q[k] and r[k] only), so y[k] is formed with
//! sat(u[k]). The saturation makes the loop nonlinear: the LMI guarantees of
//! docs/theory.md (e) are for state feedback without estimation error and do not cover it.
//!
//! Noise: `ChaCha8Rng::seed_from_u64(seed)`; per sample k, p standard normals for v[k] then
//! n for w[k] (`rand_distr::StandardNormal`), v = L_V z, w = L_W z (Cholesky factors).
//!
//! Metrics of each tracked output y_t (the noise-free C_t x + D_t sat(u), in its unit) against
//! its reference: the reference is split into segments of constant value; a segment that
//! starts with a change Δ ≠ 0 (the first: from y_t[0]) has an overshoot
//! max_k (y_t − r)·sign(Δ)/|Δ| (≥ 0, a fraction) and a settling time: the first sample after
//! the change from which |y_t − r| ≤ 2 %·|Δ| to the end of the segment (None if it never
//! settles there). The worst over segments is reported, with the RMS and max |y_t − r| over
//! every sample, the peak |u| (commanded and applied) and the fraction of samples at which
//! some input saturates (|u_i| > ū_i).

use crate::controller::{EstimatorForm, Realisation};
use crate::error::Result;
use crate::metrics::noise_factor;
use crate::plant::Plant;
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The settling band of a reference step: 2 % of the step.
pub const SETTLING_FRACTION: f64 = 0.02;

/// A closed-loop run: rows are samples k = 0..=N.
#[derive(Debug, Clone)]
pub struct Run {
    /// Ts in seconds.
    pub sample_time: f64,
    /// x[k] (N + 1)×n, the true state.
    pub states: DMatrix<f64>,
    /// x̂ used by u[k] (x̂[k|k] current form, x̂[k|k−1] predictor form), (N + 1)×n.
    pub estimates: DMatrix<f64>,
    /// ξ[k], (N + 1)×t with integral action, (N + 1)×0 without.
    pub integrators: DMatrix<f64>,
    /// y[k] measured (with v and D sat(u)), (N + 1)×p.
    pub measured: DMatrix<f64>,
    /// r[k], (N + 1)×t.
    pub reference: DMatrix<f64>,
    /// u[k] commanded by the linear controller, (N + 1)×m.
    pub commanded: DMatrix<f64>,
    /// sat(u[k]) applied, (N + 1)×m.
    pub applied: DMatrix<f64>,
    /// The noise-free tracked outputs C_t x + D_t sat(u), (N + 1)×t.
    pub tracked: DMatrix<f64>,
}

/// Simulates `plant` under `ctrl` for the references `r` ((N + 1)×t, t = ctrl's tracked
/// outputs), with noise from `seed` (None: noise-free).
pub fn simulate(plant: &Plant, ctrl: &Realisation, r: &DMatrix<f64>, seed: Option<u64>) -> Result<Run> {
    let meas = crate::kalman::measurement(plant)?;
    let (n, m, p, t) = (plant.n(), plant.m(), meas.p(), ctrl.tracked.len());
    let ti = ctrl.order() - n;
    let rows = r.nrows();
    let mut noise = match seed {
        Some(s) => Some((
            ChaCha8Rng::seed_from_u64(s),
            noise_factor(&meas.v)?,
            noise_factor(&plant.w)?,
        )),
        None => None,
    };
    let mut run = Run {
        sample_time: plant.sample_time,
        states: DMatrix::zeros(rows, n),
        estimates: DMatrix::zeros(rows, n),
        integrators: DMatrix::zeros(rows, ti),
        measured: DMatrix::zeros(rows, p),
        reference: r.clone(),
        commanded: DMatrix::zeros(rows, m),
        applied: DMatrix::zeros(rows, m),
        tracked: DMatrix::zeros(rows, t),
    };
    let mut x = plant.x0[0].clone();
    let mut q = ctrl.initial();
    for k in 0..rows {
        let (v, w) = match noise.as_mut() {
            Some((rng, lv, lw)) => {
                let zv = DVector::from_fn(p, |_, _| StandardNormal.sample(rng));
                let zw = DVector::from_fn(n, |_, _| StandardNormal.sample(rng));
                (&*lv * zv, &*lw * zw)
            }
            None => (DVector::zeros(p), DVector::zeros(n)),
        };
        let rk = r.row(k).transpose();
        // u[k] before y[k] (the predictor form needs no y[k]; the current form has D = 0).
        let probe = ctrl.step(&q, &(&meas.c * &x + &v), &rk);
        let y_clean = match ctrl.form {
            EstimatorForm::Current => &meas.c * &x,
            EstimatorForm::Predictor => &meas.c * &x + &meas.d * &probe.applied,
        };
        let y = &y_clean + &v;
        let s = if ctrl.form == EstimatorForm::Predictor {
            ctrl.step(&q, &y, &rk)
        } else {
            probe
        };
        run.states.row_mut(k).copy_from(&x.transpose());
        run.estimates.row_mut(k).copy_from(&ctrl.estimate(&q, &y).transpose());
        run.integrators.row_mut(k).copy_from(&q.rows(ctrl.n, ti).transpose());
        run.measured.row_mut(k).copy_from(&y.transpose());
        run.commanded.row_mut(k).copy_from(&s.commanded.transpose());
        run.applied.row_mut(k).copy_from(&s.applied.transpose());
        for (j, &i) in ctrl.tracked.iter().enumerate() {
            run.tracked[(k, j)] = y_clean[i];
        }
        x = &plant.a * &x + &plant.b * &s.applied + w;
        q = s.next;
    }
    Ok(run)
}

/// What a run achieved on each tracked output, and on the inputs (`tracking` in the reports).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Tracking {
    /// Per tracked output: RMS of y_t − r over every sample (output unit).
    pub error_rms: Vec<f64>,
    /// Per tracked output: max |y_t − r| (output unit).
    pub error_max: Vec<f64>,
    /// Per tracked output: the largest overshoot over the reference's steps (a fraction of the
    /// step; None without a step).
    pub overshoot: Vec<Option<f64>>,
    /// Per tracked output: the longest 2 % settling time over the steps, seconds (None when
    /// some step does not settle before the next one or the end, or there is no step).
    pub settling_time: Vec<Option<f64>>,
    /// Per input: max |u_i| commanded.
    pub peak_commanded: Vec<f64>,
    /// Per input: max |sat(u_i)| applied.
    pub peak_applied: Vec<f64>,
    /// Fraction of samples with some |u_i| > ū_i (the input saturated).
    pub saturated_fraction: f64,
}

/// The metrics of a run (module doc); `u_max` the input limits.
pub fn tracking(run: &Run, u_max: &[f64]) -> Tracking {
    let rows = run.reference.nrows();
    let t = run.reference.ncols();
    let mut out = Tracking {
        error_rms: vec![],
        error_max: vec![],
        overshoot: vec![],
        settling_time: vec![],
        peak_commanded: peaks(&run.commanded),
        peak_applied: peaks(&run.applied),
        saturated_fraction: 0.0,
    };
    for j in 0..t {
        let y: Vec<f64> = run.tracked.column(j).iter().copied().collect();
        let r: Vec<f64> = run.reference.column(j).iter().copied().collect();
        let e2: f64 = y.iter().zip(&r).map(|(a, b)| (a - b) * (a - b)).sum();
        out.error_rms.push((e2 / rows.max(1) as f64).sqrt());
        out.error_max
            .push(y.iter().zip(&r).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max));
        let (os, st) = steps_response(&y, &r, run.sample_time);
        out.overshoot.push(os);
        out.settling_time.push(st);
    }
    let saturated = (0..rows)
        .filter(|&k| (0..run.commanded.ncols()).any(|i| run.commanded[(k, i)].abs() > u_max[i]))
        .count();
    out.saturated_fraction = saturated as f64 / rows.max(1) as f64;
    out
}

fn peaks(m: &DMatrix<f64>) -> Vec<f64> {
    m.column_iter()
        .map(|c| c.iter().fold(0.0f64, |a, x| a.max(x.abs())))
        .collect()
}

/// Worst overshoot and settling time over the constant segments of r (module doc).
fn steps_response(y: &[f64], r: &[f64], ts: f64) -> (Option<f64>, Option<f64>) {
    let mut starts = vec![0];
    starts.extend((1..r.len()).filter(|&k| r[k] != r[k - 1]));
    let mut overshoot: Option<f64> = None;
    let mut settling: Option<f64> = Some(0.0);
    let mut any = false;
    for (i, &s) in starts.iter().enumerate() {
        let end = starts.get(i + 1).copied().unwrap_or(r.len());
        let before = if s == 0 { y[0] } else { r[s - 1] };
        let delta = r[s] - before;
        if delta == 0.0 {
            continue;
        }
        any = true;
        let os = (s..end)
            .map(|k| (y[k] - r[s]) * delta.signum() / delta.abs())
            .fold(0.0, f64::max);
        overshoot = Some(overshoot.map_or(os, |o: f64| o.max(os)));
        let band = SETTLING_FRACTION * delta.abs();
        let inside = (s..end).rev().take_while(|&k| (y[k] - r[s]).abs() <= band).last();
        settling = match (settling, inside) {
            (Some(worst), Some(k)) if (y[end - 1] - r[s]).abs() <= band => Some(worst.max((k - s) as f64 * ts)),
            _ => None,
        };
    }
    if any {
        (overshoot, settling)
    } else {
        (None, None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_first_order_step_has_no_overshoot_and_settles_by_hand() {
        // y[k] = 1 − 0.5^k towards r = 1: |y − r| = 0.5^k ≤ 0.02 from k = 6 (0.5^6 = 0.0156).
        let r = vec![1.0; 20];
        let y: Vec<f64> = (0..20).map(|k| 1.0 - 0.5f64.powi(k)).collect();
        let (os, st) = steps_response(&y, &r, 0.1);
        assert_eq!(os, Some(0.0));
        assert!((st.unwrap() - 0.6).abs() < 1e-12);
    }

    #[test]
    fn overshoot_is_a_fraction_of_the_step_and_the_worst_segment_counts() {
        // Two steps: 0 → 2 overshooting to 2.5 (25 %), then 2 → 0 undershooting to −0.2 (10 %).
        let r = [2.0, 2.0, 2.0, 2.0, 0.0, 0.0, 0.0, 0.0];
        let y = [0.0, 2.5, 2.0, 2.0, 2.0, -0.2, 0.0, 0.0];
        let (os, st) = steps_response(&y, &r, 1.0);
        assert!((os.unwrap() - 0.25).abs() < 1e-15);
        assert_eq!(st, Some(2.0));
    }
}
