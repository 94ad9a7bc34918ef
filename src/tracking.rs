//! Set-point tracking: integral action on the tracking error (the augmented plant) and the
//! reference feedforward N̄ of a state-feedback loop (docs/theory.md (h)).
//!
//! The tracked outputs are rows of the measured outputs y = C x + D u ([`Measurement`]):
//! y_t = C_t x + D_t u, p_t of them. Integral action, MATLAB `lqi`'s forward-Euler form:
//!
//! ```text
//! ξ[k+1] = ξ[k] + Ts (r[k] − y_t[k]),     z = [x; ξ]  (n + p_t states)
//! A_z = [[A, 0], [−Ts C_t, I]],  B_z = [[B], [−Ts D_t]],  reference input [[0], [Ts I]]
//! W_z = blkdiag(W, Ts² V_tt)              (ξ integrates the measured y_t, noise v through Ts)
//! u = K_z z = K_x x + K_i ξ               (u = K z; MATLAB's lqi K is −K_z)
//! ```
//!
//! (A_z, B_z) is stabilizable iff (A, B) is and the Rosenbrock matrix
//! [[A − I, B], [C_t, D_t]] has full row rank n + p_t, i.e. the tracked outputs have no
//! transmission zero at z = 1 (which needs p_t ≤ m): at every λ ≠ 1,
//! rank [A_z − λI, B_z] = p_t + rank [A − λI, B], and at λ = 1 it is the Rosenbrock rank.
//!
//! Without the integrator, a stabilizing u = K x + N̄ r holds y_t at a constant r in steady
//! state when N̄ = [(C_t + D_t K)(I − A − BK)⁻¹ B + D_t]⁻¹ (p_t = m): the closed loop's DC
//! gain from N̄ r to y_t, inverted (x = (I − A − BK)⁻¹ B N̄ r and y_t = (C_t + D_t K) x +
//! D_t N̄ r, since u itself feeds through D_t; with D_t = 0 it is the textbook
//! [C_t (I − A − BK)⁻¹ B]⁻¹). It exists iff that DC gain is nonsingular, which for a stable A + BK
//! is again "no transmission zero at z = 1" (state feedback moves no zero).

use crate::error::{Error, Result};
use crate::linalg;
use crate::plant::{Measurement, Plant};
use nalgebra::{DMatrix, DVector};

/// The tracked outputs of a plant and how their reference enters.
#[derive(Debug, Clone, PartialEq)]
pub struct Tracking {
    /// The tracked rows of C (0-based), in the order given.
    pub outputs: Vec<usize>,
    /// Their names (the plant's `outputs`).
    pub names: Vec<String>,
    /// Their units (the plant's `output_units`; empty strings where none were given).
    pub units: Vec<String>,
    /// C_t (p_t×n): the tracked rows of C, in the original (unaugmented) states.
    pub c_t: DMatrix<f64>,
    /// D_t (p_t×m): the tracked rows of D.
    pub d_t: DMatrix<f64>,
    /// Ts in seconds (the integrator's step).
    pub sample_time: f64,
    /// True: the plant carrying this is the augmented plant of [`augment`] (integral action);
    /// false: the plant is unaugmented and the reference enters by the feedforward N̄
    /// ([`feedforward`]).
    pub integral: bool,
}

impl Tracking {
    /// Number of tracked outputs p_t.
    pub fn p(&self) -> usize {
        self.c_t.nrows()
    }

    /// Number of states of the unaugmented plant n.
    pub fn n_x(&self) -> usize {
        self.c_t.ncols()
    }

    /// The integrator states' names, `int_e_<output>` (ξ_i = Ts·Σ(r_i − y_i)).
    pub fn integrator_names(&self) -> Vec<String> {
        self.names.iter().map(|n| format!("int_e_{n}")).collect()
    }

    /// The integrator states' units, `<output unit>·s` (`s` for an output without a unit).
    pub fn integrator_units(&self) -> Vec<String> {
        self.units
            .iter()
            .map(|u| {
                if u.is_empty() {
                    "s".to_string()
                } else {
                    format!("{u}·s")
                }
            })
            .collect()
    }

    /// (K_x, K_i) of an augmented gain K_z = [K_x, K_i] (m×n and m×p_t): u = K_x x + K_i ξ.
    pub fn split(&self, k_z: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = self.n_x();
        (
            k_z.columns(0, n).into_owned(),
            k_z.columns(n, k_z.ncols() - n).into_owned(),
        )
    }
}

/// The tracked outputs named in `requested`: an output name of the plant or its 1-based
/// index. Unknown, out-of-range and repeated entries are [`Error::Usage`] (the caller names
/// its option).
pub fn resolve(plant: &Plant, requested: &[String]) -> Result<Vec<usize>> {
    let y = measurement(plant)?;
    let known = y.outputs.join(", ");
    let mut out: Vec<usize> = Vec::new();
    for r in requested {
        let r = r.trim();
        let i = match y.outputs.iter().position(|o| o == r) {
            Some(i) => i,
            None => match r.parse::<usize>() {
                Ok(i) if (1..=y.p()).contains(&i) => i - 1,
                Ok(i) => {
                    return Err(Error::Usage(format!(
                        "{i}: no output {i} (the plant has {} outputs: {known})",
                        y.p()
                    )))
                }
                Err(_) => {
                    return Err(Error::Usage(format!(
                        "\"{r}\": no such output (the plant's outputs: {known}; or a 1-based index)"
                    )))
                }
            },
        };
        if out.contains(&i) {
            return Err(Error::Usage(format!("\"{r}\": output {} given twice", y.outputs[i])));
        }
        out.push(i);
    }
    if out.is_empty() {
        return Err(Error::Usage("no output given".into()));
    }
    Ok(out)
}

/// The plant's measured outputs, or a plant-file error naming `C` (exit code 3).
fn measurement(plant: &Plant) -> Result<&Measurement> {
    plant.measurement.as_ref().ok_or_else(|| {
        Error::plant(
            &plant.origin,
            "C",
            "missing (a tracked output is a row of C: give C and V, docs/plant-format.md)",
        )
    })
}

/// The [`Tracking`] of rows `outputs` of the plant's C (`integral`: whether it describes
/// the augmented plant), after the check that they have no transmission zero at z = 1
/// ([`require_no_zero_at_one`]).
pub fn tracking(plant: &Plant, outputs: &[usize], integral: bool) -> Result<Tracking> {
    if plant.tracking.is_some() {
        return Err(Error::Usage("the plant already tracks outputs".into()));
    }
    let y = measurement(plant)?;
    let rows = |m: &DMatrix<f64>| DMatrix::from_fn(outputs.len(), m.ncols(), |i, j| m[(outputs[i], j)]);
    let t = Tracking {
        outputs: outputs.to_vec(),
        names: outputs.iter().map(|&i| y.outputs[i].clone()).collect(),
        units: outputs.iter().map(|&i| y.output_units[i].clone()).collect(),
        c_t: rows(&y.c),
        d_t: rows(&y.d),
        sample_time: plant.sample_time,
        integral,
    };
    require_no_zero_at_one(plant, &t)?;
    Ok(t)
}

/// Relative rank tolerance of the Rosenbrock test: σ_min ≤ this × σ_max (rows and columns
/// scaled to unit norm first, so units do not decide) counts as rank-deficient.
pub const ZERO_TOL: f64 = 1e-9;

/// σ_{rows}/σ_max of [[A − I, B], [C_t, D_t]] restricted to the first `k` tracked outputs,
/// with every row and column scaled to unit 2-norm (neither changes the rank).
fn rosenbrock_margin(plant: &Plant, t: &Tracking, k: usize) -> Result<f64> {
    let (n, m) = (plant.n(), plant.m());
    let mut r = DMatrix::zeros(n + k, n + m);
    r.view_mut((0, 0), (n, n))
        .copy_from(&(&plant.a - DMatrix::identity(n, n)));
    r.view_mut((0, n), (n, m)).copy_from(&plant.b);
    r.view_mut((n, 0), (k, n)).copy_from(&t.c_t.rows(0, k));
    r.view_mut((n, n), (k, m)).copy_from(&t.d_t.rows(0, k));
    for mut row in r.row_iter_mut() {
        let s = row.norm();
        if s > 0.0 {
            row /= s;
        }
    }
    for mut col in r.column_iter_mut() {
        let s = col.norm();
        if s > 0.0 {
            col /= s;
        }
    }
    let sv = linalg::singular_values(&r)?;
    Ok(sv.get(n + k - 1).copied().unwrap_or(0.0) / sv[0].max(f64::MIN_POSITIVE))
}

/// Checks that no gain is kept from holding the tracked outputs at a constant reference: p_t ≤
/// m, and the Rosenbrock matrix [[A − I, B], [C_t, D_t]] has full row rank (no transmission
/// zero at z = 1). The first tracked output whose row makes the rank drop is named: for
/// integral action as [`Error::NotStabilizable`] (exit code 4: it is the augmented plant's
/// mode z = 1 that no gain reaches), for the feedforward as [`Error::Plant`] on `C` (exit
/// code 3: N̄ does not exist for any K).
pub fn require_no_zero_at_one(plant: &Plant, t: &Tracking) -> Result<()> {
    let fail = |problem: String| Error::NotStabilizable {
        file: plant.origin.clone(),
        problem,
    };
    if t.p() > plant.m() {
        return Err(fail(format!(
            "tracking {} outputs ({}) needs at least as many inputs, the plant has m = {}: the integrator of {} cannot be stabilized",
            t.p(),
            t.names.join(", "),
            plant.m(),
            t.names[plant.m()]
        )));
    }
    for k in 1..=t.p() {
        let margin = rosenbrock_margin(plant, t, k)?;
        if margin <= ZERO_TOL {
            let zero = format!(
                "the tracked output {} has a transmission zero at z = 1 ([[A - I, B], [C_t, D_t]] loses rank: relative sigma_min = {margin:.1e} <= {ZERO_TOL:.0e}): no input holds it at a constant reference",
                t.names[k - 1]
            );
            return Err(match t.integral {
                true => fail(format!("{zero}, and its integrator's mode z = 1 is uncontrollable")),
                false => Error::plant(&plant.origin, "C", format!("{zero}, so no feedforward N̄ exists")),
            });
        }
    }
    Ok(())
}

/// The augmented plant for integral action on the tracked rows `outputs` of C (module doc):
/// A_z, B_z, W_z = blkdiag(W, Ts² V_tt), states `int_e_<output>` appended (unit
/// `<output unit>·s`), every x0 extended with ξ0 = 0, the state limits padded with +∞ (the
/// integrators are unlimited), the input limits unchanged; the measured outputs become
/// y = [C, 0] z + D u + v. The name gains `-track-<outputs>` (so its results go to their own
/// folder). The uncontrollable modes are the plant's (the module doc's rank argument); a
/// transmission zero at z = 1 is [`Error::NotStabilizable`]. The plant file's continuous-time
/// model and `[[uncertain]]` parameters describe the unaugmented plant and are not carried.
pub fn augment(plant: &Plant, outputs: &[usize]) -> Result<Plant> {
    let t = tracking(plant, outputs, true)?;
    let y = measurement(plant)?;
    let (n, m, p, ts) = (plant.n(), plant.m(), t.p(), plant.sample_time);
    let nz = n + p;
    let a = linalg::block2(
        &plant.a,
        &DMatrix::zeros(n, p),
        &(&t.c_t * -ts),
        &DMatrix::identity(p, p),
    );
    let mut b = DMatrix::zeros(nz, m);
    b.view_mut((0, 0), (n, m)).copy_from(&plant.b);
    b.view_mut((n, 0), (p, m)).copy_from(&(&t.d_t * -ts));
    let v_tt = DMatrix::from_fn(p, p, |i, j| y.v[(outputs[i], outputs[j])]);
    let w = linalg::block2(
        &plant.w,
        &DMatrix::zeros(n, p),
        &DMatrix::zeros(p, n),
        &(v_tt * (ts * ts)),
    );
    let mut c = DMatrix::zeros(y.p(), nz);
    c.view_mut((0, 0), (y.p(), n)).copy_from(&y.c);
    let mut states = plant.states.clone();
    states.extend(t.integrator_names());
    let mut state_units = plant.state_units.clone();
    state_units.extend(t.integrator_units());
    let mut limits = plant.limits.clone();
    limits.states.extend(std::iter::repeat(f64::INFINITY).take(p));
    let x0 = plant
        .x0
        .iter()
        .map(|x| DVector::from_fn(nz, |i, _| if i < n { x[i] } else { 0.0 }))
        .collect();
    Ok(Plant {
        name: augmented_name(&plant.name, &t.names),
        a,
        b,
        w,
        states,
        state_units,
        x0,
        limits,
        measurement: Some(Measurement { c, ..y.clone() }),
        discretisation: None,
        uncertainty: None,
        tracking: Some(t),
        ..plant.clone()
    })
}

/// `<name>-track-<output>-<output>…`, every character outside A-Z a-z 0-9 . _ - replaced by
/// `_`, at most 64 characters (a plant name's rules).
fn augmented_name(name: &str, outputs: &[String]) -> String {
    let full = format!("{name}-track-{}", outputs.join("-"));
    full.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .take(64)
        .collect()
}

/// The plant with the feedforward reference of the tracked rows `outputs` (p_t = m; the
/// plant itself unchanged): every state-feedback gain K of it gets N̄ ([`feedforward`]).
pub fn with_feedforward(plant: &Plant, outputs: &[usize]) -> Result<Plant> {
    if outputs.len() != plant.m() {
        return Err(Error::Usage(format!(
            "the feedforward N̄ = [(C_t + D_t K) (I - A - BK)^-1 B + D_t]^-1 needs as many tracked outputs as inputs (m = {}), got {}",
            plant.m(),
            outputs.len()
        )));
    }
    let t = tracking(plant, outputs, false)?;
    Ok(Plant {
        tracking: Some(t),
        ..plant.clone()
    })
}

/// The reference feedforward N̄ = [(C_t + D_t K)(I − A − BK)⁻¹ B + D_t]⁻¹ (m×p_t, input unit per
/// output unit) of u = K x + N̄ r on the unaugmented plant (A, B): in steady state y_t = r.
/// An eigenvalue of A + BK at 1 is [`Error::Numerical`]; a singular DC gain (σ_min ≤ 1e-12
/// σ_max: the tracked outputs have a zero at z = 1) is [`Error::Plant`] on `C`.
pub fn feedforward(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    k: &DMatrix<f64>,
    t: &Tracking,
    origin: &str,
) -> Result<DMatrix<f64>> {
    let n = a.nrows();
    let lu = (DMatrix::identity(n, n) - a - b * k).lu();
    let x = lu
        .solve(b)
        .ok_or_else(|| Error::Numerical("feedforward: A + BK has an eigenvalue at z = 1".into()))?;
    let dc = (&t.c_t + &t.d_t * k) * x + &t.d_t;
    let sv = linalg::singular_values(&dc)?;
    let smallest = sv.last().copied().unwrap_or(0.0);
    if sv.len() != dc.nrows() || smallest <= 1e-12 * sv[0] || smallest.is_nan() || smallest <= 0.0 {
        return Err(Error::plant(
            origin,
            "C",
            format!(
                "the closed-loop DC gain (C_t + D_t K) (I - A - BK)^-1 B + D_t of {} is singular (the output has a zero at z = 1): no feedforward N̄ exists",
                t.names.join(", ")
            ),
        ));
    }
    dc.try_inverse()
        .ok_or_else(|| Error::Numerical("feedforward: the DC gain did not invert".into()))
}

/// The reference gains of a gain K of `plant`: (K_x, K_i) of an augmented plant, N̄ of a
/// plant with a feedforward reference; None for a plant that tracks nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceGains {
    /// K_x (m×n): u's part on the plant states (augmented plant only).
    pub k_x: Option<DMatrix<f64>>,
    /// K_i (m×p_t): u's part on the integrators ξ (augmented plant only).
    pub k_i: Option<DMatrix<f64>>,
    /// N̄ (m×p_t) of u = K x + N̄ r (feedforward plant only).
    pub n_bar: Option<DMatrix<f64>>,
}

/// [`ReferenceGains`] of K on `plant` (None when it tracks nothing).
pub fn reference_gains(plant: &Plant, k: &DMatrix<f64>) -> Result<Option<ReferenceGains>> {
    let Some(t) = &plant.tracking else { return Ok(None) };
    Ok(Some(match t.integral {
        true => {
            let (k_x, k_i) = t.split(k);
            ReferenceGains {
                k_x: Some(k_x),
                k_i: Some(k_i),
                n_bar: None,
            }
        }
        false => ReferenceGains {
            k_x: None,
            k_i: None,
            n_bar: Some(feedforward(&plant.a, &plant.b, k, t, &plant.origin)?),
        },
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn qube() -> Plant {
        crate::plant::load(None).unwrap()
    }

    #[test]
    fn augmented_qube_has_the_convention_s_blocks() {
        let p = qube();
        let z = augment(&p, &[0]).unwrap();
        let ts = 0.01;
        assert_eq!((z.n(), z.m()), (5, 1));
        assert_eq!(z.a.view((0, 0), (4, 4)), p.a);
        assert_eq!(
            z.a.row(4).iter().copied().collect::<Vec<_>>(),
            [-ts, 0.0, 0.0, 0.0, 1.0]
        );
        assert_eq!(z.a.column(4).rows(0, 4).amax(), 0.0);
        assert_eq!(z.b[(4, 0)], 0.0);
        let v = p.measurement.as_ref().unwrap().v[(0, 0)];
        assert_eq!(z.w[(4, 4)], ts * ts * v);
        assert_eq!(z.states[4], "int_e_theta");
        assert_eq!(z.state_units[4], "rad·s");
        assert_eq!(z.x0[0].as_slice(), &[0.0, 0.1, 0.0, 0.0, 0.0]);
        assert_eq!(z.limits.states.len(), 5);
        assert_eq!(z.name, "qube_servo2-track-theta");
        let t = z.tracking.as_ref().unwrap();
        let k = DMatrix::from_row_slice(1, 5, &[1.0, 2.0, 3.0, 4.0, 5.0]);
        let (kx, ki) = t.split(&k);
        assert_eq!((kx.ncols(), ki[(0, 0)]), (4, 5.0));
    }

    #[test]
    fn two_outputs_and_one_input_cannot_be_tracked() {
        let e = augment(&qube(), &[0, 1]).unwrap_err();
        assert_eq!(e.exit_code(), 4);
        assert!(e.to_string().contains("tracking 2 outputs (theta, delta)"), "{e}");
    }

    #[test]
    fn a_zero_at_one_is_named() {
        // y = x1 − x2 of x[k+1] = diag(0.5, 0.5) x + [1; 1] u: the input moves x1 − x2 not at
        // all, so no input holds y at r ≠ 0 (a transmission zero everywhere, so at z = 1).
        let text = "name='z'\nsample_time=1\nA=[[0.5,0],[0,0.5]]\nB=[[1],[1]]\nW=1\nC=[[1,-1],[1,0]]\nV=1\noutputs=['diff','x1']\n";
        let p = crate::plant::validate(crate::plant::parse(text, "z.toml").unwrap(), "z.toml").unwrap();
        let e = augment(&p, &[0]).unwrap_err().to_string();
        assert!(
            e.starts_with("z.toml: A, B: not stabilizable: the tracked output diff has a transmission zero at z = 1"),
            "{e}"
        );
        assert!(augment(&p, &[1]).is_ok());
        let e = with_feedforward(&p, &[0]).unwrap_err();
        assert_eq!(e.exit_code(), 3);
        assert!(
            e.to_string()
                .starts_with("z.toml: C: the tracked output diff has a transmission zero at z = 1"),
            "{e}"
        );
    }

    #[test]
    fn outputs_resolve_by_name_or_index() {
        let p = qube();
        assert_eq!(resolve(&p, &["delta".into(), "1".into()]).unwrap(), [1, 0]);
        for (bad, want) in [
            ("alpha", "\"alpha\": no such output (the plant's outputs: theta, delta"),
            ("3", "3: no output 3 (the plant has 2 outputs: theta, delta)"),
            ("0", "0: no output 0"),
        ] {
            let e = resolve(&p, &[bad.into()]).unwrap_err();
            assert_eq!(e.exit_code(), 2);
            assert!(e.to_string().starts_with(want), "{e}");
        }
        let e = resolve(&p, &["theta".into(), "1".into()]).unwrap_err().to_string();
        assert!(e.contains("given twice"), "{e}");
    }

    #[test]
    fn feedforward_makes_the_dc_gain_one() {
        let p = qube();
        let f = with_feedforward(&p, &[0]).unwrap();
        let k = crate::riccati::dlqr(
            &p,
            &crate::riccati::LqrWeights::new(DMatrix::identity(4, 4), DMatrix::identity(1, 1)),
            crate::riccati::Method::Doubling,
            &Default::default(),
        )
        .unwrap()
        .solution
        .k;
        let g = reference_gains(&f, &k).unwrap().unwrap();
        let nbar = g.n_bar.unwrap();
        // Steady state of x = (A+BK) x + B N̄ r: x = (I − A − BK)⁻¹ B N̄ r, y = C_t x = r.
        let x = (DMatrix::identity(4, 4) - &p.a - &p.b * &k)
            .lu()
            .solve(&(&p.b * &nbar))
            .unwrap();
        assert!((x[(0, 0)] - 1.0).abs() < 1e-12, "{x}");
    }
}
