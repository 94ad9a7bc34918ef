//! Stability margins of a state-feedback loop broken at the plant input (issue 29).
//!
//! Plant x[k+1] = A x[k] + B u[k], policy u = K x, sample time Ts. Broken at the plant input,
//! the loop transfer in the negative-feedback convention of python-control and MATLAB is
//! L(z) = −K (zI − A)⁻¹ B (m×m), so the return difference is I + L and the sensitivity
//! S = (I + L)⁻¹ = I + K (zI − A_cl)⁻¹ B with A_cl = A + BK (matrix inversion lemma). Loop i
//! broken with the others closed sees L_i = −S_ii⁻¹·(K (zI − A_cl)⁻¹ B)_ii, since
//! 1/(1 + L_i) = S_ii. Frequencies are ω = θ/Ts in rad/s, θ ∈ [0, π] (z = e^{jθ}).
//!
//! What is computed, for a closed loop with ρ(A_cl) < 1 (otherwise none of it: a margin of
//! an unstable loop means nothing):
//!
//! - **Disk margin**, balanced (skew σ = 0, python-control's `disk_margins(L, ω, skew=0)` and
//!   MATLAB's `diskmargin`): α = 1/max_ω ‖S − I/2‖, for each loop (the scalar S_ii − ½) and, for
//!   m > 1, for all inputs at once, where ‖·‖ is the upper bound of the structured singular
//!   value for m independent complex scalars, inf over diagonal D > 0 of σ̄(D M D⁻¹) (what
//!   python-control computes with SLICOT's AB13MD; equal to μ for m ≤ 3). Each input may
//!   then be multiplied by any f = (1 + δ/2)/(1 − δ/2) with |δ| < α: every real gain in
//!   ((2 − α)/(2 + α), (2 + α)/(2 − α)) and every phase within ±2·atan(α/2), simultaneously.
//! - **Classical margins** per loop: gain margins at the phase crossovers (L_i real and
//!   negative, including ω = 0 and π/Ts), the largest below 1 (`lower`: the gain may fall to
//!   it, for an open-loop unstable loop) and the smallest above 1 (`upper`); the phase margin
//!   180° + ∠L_i ∈ [−180°, 180°) at the gain crossover (|L_i| = 1) of smallest |PM|, as
//!   python-control's `stability_margins`; the delay margin, the smallest extra delay that
//!   puts a pole on the unit circle, min over crossovers of (PM mod 360°)/θ_c samples.
//! - **Complex stability radius** of A_cl: r = min_θ σ_min(e^{jθ}I − A_cl), the norm of the
//!   smallest complex perturbation Δ with A_cl + Δ not Schur stable.
//!
//! **Why no peak is missed.** Every search is a grid on θ (uniform, plus points packed
//! around the angle of every open- and closed-loop pole at spacings down to 10⁻³ of its
//! distance to the circle), then each gap is *bounded*: σ_min(zI − A_cl) moves by at most
//! |Δθ| (singular values are 1-Lipschitz), and within δ of a sample z' where
//! σ_min(z'I − A_cl) ≥ s (the exact value, or the cheaper 1/‖R(z')‖_F off the stability
//! radius's search), S moves by at most ‖K R(z')‖‖R(z') B‖·δ/(1 − δ/s) (the resolvent
//! identity R(z) − R(z') = (z' − z)R(z)R(z'), R(z) = (zI − A_cl)⁻¹; per loop with k_i and b_i;
//! for the structured bound times κ(D) of the sample's scaling). Gaps whose bound could
//! exceed the best value found by a relative [`CERT_TOL`] are split (up to [`BUDGET`] points), then every local extremum is
//! refined by golden-section search to |Δθ| < 10⁻¹³. The result is reported with its
//! guaranteed bound (`alpha_lower_bound`, `lower_bound`): the true value lies between the
//! two. Crossings are sign changes of ln|L_i| or Im L_i between grid points, refined by
//! bisection to |Δθ| ≤ 10⁻¹⁴ rad; a pair of crossings closer than the local grid spacing
//! cancels and is not seen (the dense points around every pole make this rare; the disk
//! margin, which is bounded, is the robust summary).

use crate::error::{Error, Result};
use crate::linalg;
use nalgebra::{Complex, DMatrix};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::HashMap;

type C = Complex<f64>;

/// A gap is split while its bound exceeds the best value by more than this (relative).
pub const CERT_TOL: f64 = 1e-3;

/// Most grid points one search may use before it stops splitting and reports the bound.
pub const BUDGET: usize = 40_000;

/// How the frequency axis is searched; [`Settings::default`] is what every report uses.
/// The other values exist so tests can show what the refinement buys.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Points of the uniform grid on θ ∈ [0, π] (at least 2).
    pub uniform_points: usize,
    /// Whether points are packed around the angle of every open- and closed-loop pole.
    pub pole_clusters: bool,
    /// Whether gaps are split until bounded and extrema and crossings refined.
    pub refine: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            uniform_points: 1024,
            pole_clusters: true,
            refine: true,
        }
    }
}

/// The margins of one closed loop (A, B, K), loop broken at the plant input.
#[derive(Debug, Clone, Serialize)]
pub struct Margins {
    /// Where the loop is broken and in which convention.
    pub convention: &'static str,
    /// `computed`; `unstable`: ρ(A + BK) ≥ 1, margins of an unstable loop mean nothing and
    /// none is given; or `not computed: <reason>` (a numerical failure).
    pub status: String,
    /// Whether ρ(A + BK) < 1; when false every margin below is null and `loops` is empty.
    pub closed_loop_stable: bool,
    /// ρ(A + BK) (null when not computed).
    pub spectral_radius: f64,
    /// One per input: loop i broken, the others closed.
    pub loops: Vec<LoopMargins>,
    /// m > 1: the disk margin for independent variations of all inputs at once (null for m = 1,
    /// where it is `loops[0].disk`).
    pub simultaneous: Option<DiskMargin>,
    /// The complex stability radius of A + BK (null when unstable).
    pub stability_radius: Option<StabilityRadius>,
}

impl Margins {
    /// The document of a loop whose margins could not be computed, saying why.
    pub fn not_computed(reason: &str) -> Self {
        Margins {
            convention: CONVENTION,
            status: format!("not computed: {reason}"),
            closed_loop_stable: false,
            spectral_radius: f64::NAN,
            loops: Vec::new(),
            simultaneous: None,
            stability_radius: None,
        }
    }

    /// The worst margins over the loops, for one-line summaries (compare's metrics.csv):
    /// the disk margin for all inputs at once (loop 1's for m = 1), the lower gain margin
    /// closest to 1 (0 when no loop has one), the smallest upper gain margin, |PM| and delay
    /// margin (None = infinite), and the stability radius. None when not stable.
    pub fn worst(&self) -> Option<Worst> {
        let radius = self.stability_radius?;
        let disk = self.simultaneous.or_else(|| self.loops.first().map(|l| l.disk))?;
        let min = |v: Vec<f64>| v.into_iter().reduce(f64::min);
        let each = |f: &dyn Fn(&LoopMargins) -> Option<f64>| self.loops.iter().filter_map(f).collect::<Vec<_>>();
        Some(Worst {
            disk_margin: disk.alpha,
            gain_margin_lower: each(&|l| l.gain_margin_lower).into_iter().fold(0.0, f64::max),
            gain_margin_upper: min(each(&|l| l.gain_margin_upper)),
            phase_margin_deg: min(each(&|l| l.phase_margin_deg.map(f64::abs))),
            delay_margin_samples: min(each(&|l| l.delay_margin_samples)),
            stability_radius: radius.value,
        })
    }
}

/// [`Margins::worst`]: the summary of every loop in six numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Worst {
    /// α (all inputs at once for m > 1).
    pub disk_margin: f64,
    /// The largest lower gain margin over the loops (0: no lower limit).
    pub gain_margin_lower: f64,
    /// The smallest upper gain margin (None: unbounded).
    pub gain_margin_upper: Option<f64>,
    /// The smallest |PM| in degrees (None: no gain crossover).
    pub phase_margin_deg: Option<f64>,
    /// The smallest delay margin in samples (None: no gain crossover).
    pub delay_margin_samples: Option<f64>,
    /// The complex stability radius of A + BK.
    pub stability_radius: f64,
}

/// Wording of [`Margins::convention`].
pub const CONVENTION: &str =
    "loop broken at the plant input, u = K x: L(z) = -K (zI - A)^-1 B, return difference I + L";

/// A balanced (skew 0) disk margin and the variations it guarantees.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct DiskMargin {
    /// α = 1/max_ω ‖S − I/2‖ (structured bound for all inputs at once).
    pub alpha: f64,
    /// Guaranteed: the true α is at least this (the gap bound of the search).
    pub alpha_lower_bound: f64,
    /// Smallest guaranteed gain factor, max(0, (2 − α)/(2 + α)).
    pub gain_lower: f64,
    /// Largest guaranteed gain factor (2 + α)/(2 − α); null (unbounded) for α ≥ 2.
    pub gain_upper: Option<f64>,
    /// Guaranteed phase variation ±2·atan(α/2), degrees.
    pub phase_deg: f64,
    /// ω of the peak of ‖S − I/2‖, rad/s.
    pub frequency: f64,
}

/// The classical and disk margins of one input loop.
#[derive(Debug, Clone, Serialize)]
pub struct LoopMargins {
    /// The input whose loop is broken.
    pub input: String,
    /// Its disk margin (the others closed).
    pub disk: DiskMargin,
    /// Largest phase-crossover gain below 1 (null: the gain may fall to 0).
    pub gain_margin_lower: Option<f64>,
    /// ω of `gain_margin_lower`, rad/s.
    pub gain_margin_lower_frequency: Option<f64>,
    /// Smallest phase-crossover gain above 1 (null: no upper limit).
    pub gain_margin_upper: Option<f64>,
    /// ω of `gain_margin_upper`, rad/s.
    pub gain_margin_upper_frequency: Option<f64>,
    /// 180° + ∠L at the gain crossover of smallest |PM|, degrees (null: |L| never 1).
    pub phase_margin_deg: Option<f64>,
    /// The gain crossover frequency of `phase_margin_deg`, rad/s.
    pub phase_margin_frequency: Option<f64>,
    /// Smallest added delay, in samples of Ts, that puts a pole on the unit circle.
    pub delay_margin_samples: Option<f64>,
    /// min_ω |1 + L_i| = 1/‖S_ii‖∞ (python-control's stability margin `sm`).
    pub modulus_margin: f64,
}

/// The complex stability radius min_θ σ_min(e^{jθ}I − A_cl).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct StabilityRadius {
    /// The radius found (attained at `frequency`).
    pub value: f64,
    /// Guaranteed: the true radius is at least this.
    pub lower_bound: f64,
    /// ω of the minimum, rad/s.
    pub frequency: f64,
}

/// The margins of u = K x on x[k+1] = A x + B u with sample time `ts` seconds (inputs named
/// `inputs`), searched with the default [`Settings`]. Errors for mismatched shapes or
/// non-finite data, never a panic.
pub fn analyse(a: &DMatrix<f64>, b: &DMatrix<f64>, k: &DMatrix<f64>, ts: f64, inputs: &[String]) -> Result<Margins> {
    analyse_with(a, b, k, ts, inputs, Settings::default())
}

/// [`analyse`] with explicit search [`Settings`].
pub fn analyse_with(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    k: &DMatrix<f64>,
    ts: f64,
    inputs: &[String],
    settings: Settings,
) -> Result<Margins> {
    check(a, b, k, ts, inputs)?;
    let a_cl = a + b * k;
    let spectral_radius = linalg::spectral_radius(&a_cl)?;
    let mut out = Margins {
        convention: CONVENTION,
        status: if spectral_radius < 1.0 { "computed" } else { "unstable" }.to_string(),
        closed_loop_stable: spectral_radius < 1.0,
        spectral_radius,
        loops: Vec::new(),
        simultaneous: None,
        stability_radius: None,
    };
    if !out.closed_loop_stable {
        return Ok(out);
    }
    let mut lp = Loop::new(a, b, k, settings)?;
    let base = lp.grid(a, &a_cl)?;
    let loop_grids = (0..lp.m)
        .map(|i| lp.loop_grid(&base, &(&a_cl - b.column(i) * k.row(i))))
        .collect::<Result<Vec<_>>>()?;
    lp.fill(&tidy(loop_grids.iter().flatten().chain(&base).copied().collect()));
    let radius = lp.stability_radius(&base);
    out.stability_radius = Some(StabilityRadius {
        value: radius.value,
        lower_bound: radius.bound.max(0.0),
        frequency: radius.theta / ts,
    });
    for ((i, name), grid) in inputs.iter().enumerate().zip(&loop_grids) {
        out.loops.push(lp.loop_margins(i, name, grid, ts));
    }
    if lp.m > 1 {
        out.simultaneous = Some(lp.simultaneous(&base, ts));
    }
    Ok(out)
}

/// The loop transfer L_i(e^{jθ}) = −G_ii/(1 + G_ii) of one input loop (the others
/// closed) on the search grid of [`analyse`] (uniform plus the pole clusters), mirrored to
/// θ ∈ [−π, π] by L(e^{−jθ}) = conj L(e^{jθ}): the Nyquist curve of that loop. A point where
/// zI − A_cl or 1 + G_ii is numerically singular is NaN (a gap in the curve).
#[derive(Debug, Clone)]
pub struct NyquistCurve {
    /// The input whose loop is broken.
    pub input: String,
    /// L_i at θ from −π to π, in order.
    pub points: Vec<C>,
}

/// The Nyquist curve of every input loop of u = K x (empty for an unstable closed loop,
/// whose margins mean nothing).
pub fn nyquist(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    k: &DMatrix<f64>,
    ts: f64,
    inputs: &[String],
) -> Result<Vec<NyquistCurve>> {
    check(a, b, k, ts, inputs)?;
    let a_cl = a + b * k;
    if linalg::spectral_radius(&a_cl)? >= 1.0 {
        return Ok(Vec::new());
    }
    let lp = Loop::new(a, b, k, Settings::default())?;
    let base = lp.grid(a, &a_cl)?;
    let nan = C::new(f64::NAN, f64::NAN);
    inputs
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let grid = lp.loop_grid(&base, &(&a_cl - b.column(i) * k.row(i)))?;
            let upper: Vec<C> = grid
                .par_iter()
                .map(|&t| lp.g_ii(t, i).map_or(nan, |g| -g / (g + 1.0)))
                .map(|l| if l.re.is_finite() && l.im.is_finite() { l } else { nan })
                .collect();
            let lower = upper.iter().rev().map(|l| l.conj());
            Ok(NyquistCurve {
                input: name.clone(),
                points: lower.chain(upper.iter().copied()).collect(),
            })
        })
        .collect()
}

/// The disk of L-plane points a loop with balanced disk margin α keeps out of (open):
/// L = −1/f for the factors f of [`DiskMargin`], centre −(γ₊ + γ₋)/2 and radius
/// (γ₊ − γ₋)/2 on the real axis from −γ₊ to −γ₋, γ± = (2 ± α)/(2 ∓ α); None for α ≥ 2
/// (a half-plane) or a non-finite α.
pub fn exclusion_disk(alpha: f64) -> Option<(f64, f64)> {
    if !(alpha.is_finite() && alpha > 0.0 && alpha < 2.0) {
        return None;
    }
    let (up, down) = ((2.0 + alpha) / (2.0 - alpha), (2.0 - alpha) / (2.0 + alpha));
    Some((-(up + down) / 2.0, (up - down) / 2.0))
}

/// Shapes and finiteness of the data (the CLI's plants are validated already).
fn check(a: &DMatrix<f64>, b: &DMatrix<f64>, k: &DMatrix<f64>, ts: f64, inputs: &[String]) -> Result<()> {
    let (n, m) = (a.nrows(), b.ncols());
    let shapes = a.ncols() == n && b.nrows() == n && k.nrows() == m && k.ncols() == n && inputs.len() == m;
    if !shapes || n == 0 || m == 0 {
        return Err(Error::Usage(format!(
            "margins: A {}x{}, B {}x{}, K {}x{} and {} input names do not fit together",
            a.nrows(),
            a.ncols(),
            b.nrows(),
            b.ncols(),
            k.nrows(),
            k.ncols(),
            inputs.len()
        )));
    }
    let finite = linalg::all_finite(a) && linalg::all_finite(b) && linalg::all_finite(k);
    if !(finite && ts.is_finite() && ts > 0.0) {
        return Err(Error::Numerical("margins: non-finite A, B, K or sample time".into()));
    }
    Ok(())
}

impl DiskMargin {
    /// The margin α with its bound, gain and phase ranges, at θ (rad/s = θ/ts).
    fn new(alpha: f64, alpha_lower_bound: f64, theta: f64, ts: f64) -> Self {
        DiskMargin {
            alpha,
            alpha_lower_bound,
            gain_lower: ((2.0 - alpha) / (2.0 + alpha)).max(0.0),
            gain_upper: (alpha < 2.0).then(|| (2.0 + alpha) / (2.0 - alpha)),
            phase_deg: 2.0 * (alpha / 2.0).atan().to_degrees(),
            frequency: theta / ts,
        }
    }
}

/// The closed loop in complex arithmetic, with what every frequency evaluation needs.
struct Loop {
    a_cl: DMatrix<C>,
    b: DMatrix<C>,
    k: DMatrix<C>,
    m: usize,
    settings: Settings,
    /// [`Loop::at`] on every search grid (keyed by θ's bits), evaluated once in parallel and
    /// shared by the searches; a θ off the grids (a split or a refinement) is evaluated anew.
    cache: HashMap<u64, Option<Point>>,
}

/// One frequency: σ_min(zI − A_cl), G = K (zI − A_cl)⁻¹ B (m×m), so S = I + G, and the
/// gap-bound constants ‖K R‖₂‖R B‖₂ and per loop ‖k_i R‖·‖R b_i‖ (R = (zI − A_cl)⁻¹).
struct Point {
    s_min: f64,
    g: DMatrix<C>,
    spread: f64,
    spread_loop: Vec<f64>,
}

/// (zI − A)ᵀ.
fn shifted_t(a: &DMatrix<C>, z: C) -> DMatrix<C> {
    DMatrix::<C>::identity(a.nrows(), a.nrows()) * z - a.transpose()
}

/// The complex copy of a real matrix.
fn complex(m: &DMatrix<f64>) -> DMatrix<C> {
    m.map(|x| C::new(x, 0.0))
}

impl Loop {
    fn new(a: &DMatrix<f64>, b: &DMatrix<f64>, k: &DMatrix<f64>, settings: Settings) -> Result<Self> {
        Ok(Loop {
            a_cl: complex(&(a + b * k)),
            b: complex(b),
            k: complex(k),
            m: b.ncols(),
            settings,
            cache: HashMap::new(),
        })
    }

    /// Evaluates [`Loop::at`] at every θ of `thetas` (in parallel) into the cache.
    fn fill(&mut self, thetas: &[f64]) {
        let pts: Vec<(u64, Option<Point>)> = thetas.par_iter().map(|&t| (t.to_bits(), self.at(t, true))).collect();
        self.cache.extend(pts);
    }

    /// `f` of the point at θ, from the cache (exact σ_min) when θ is on a grid, else
    /// evaluated with `exact` as asked.
    fn cached<R>(&self, theta: f64, exact: bool, f: impl FnOnce(Option<&Point>) -> R) -> R {
        match self.cache.get(&theta.to_bits()) {
            Some(p) => f(p.as_ref()),
            None => f(self.at(theta, exact).as_ref()),
        }
    }

    /// G_ii = (K (zI − A_cl)⁻¹ B)_ii at z = e^{jθ}.
    fn g_ii(&self, theta: f64, i: usize) -> Option<C> {
        match self.cache.get(&theta.to_bits()) {
            Some(p) => p.as_ref().map(|p| p.g[(i, i)]),
            None => self.g(theta).map(|g| g[(i, i)]),
        }
    }

    /// G = K (zI − A_cl)⁻¹ B alone at z = e^{jθ} (one LU): for crossings and refinements.
    fn g(&self, theta: f64) -> Option<DMatrix<C>> {
        let shifted = shifted_t(&self.a_cl, C::from_polar(1.0, theta)).transpose();
        let g = &self.k * shifted.lu().solve(&self.b)?;
        g.iter().all(|c| c.re.is_finite() && c.im.is_finite()).then_some(g)
    }

    /// The loop at z = e^{jθ}; None when zI − A_cl is numerically singular. With `exact`,
    /// `s_min` is σ_min(zI − A_cl) (an SVD: the stability radius needs it); without, the
    /// lower bound 1/‖R‖_F ≤ σ_min, which keeps every gap bound valid (they grow as s
    /// falls, only at second order in δ/s) at a fraction of the cost.
    fn at(&self, theta: f64, exact: bool) -> Option<Point> {
        let shifted = shifted_t(&self.a_cl, C::from_polar(1.0, theta)).transpose();
        let r = shifted.clone().lu().try_inverse()?;
        let x = &r * &self.b;
        let kr = &self.k * &r;
        let g = &self.k * &x;
        let finite = |m: &DMatrix<C>| m.iter().all(|c| c.re.is_finite() && c.im.is_finite());
        if !(finite(&r) && finite(&g)) {
            return None;
        }
        let s_min = match exact {
            true => *linalg::singular_values(&shifted).ok()?.last()?,
            false => 1.0 / r.norm(),
        };
        if s_min.is_nan() || s_min <= 0.0 {
            return None;
        }
        // Frobenius norms: upper bounds of the spectral ones, so the gap bound stays valid.
        let spread = kr.norm() * x.norm();
        let spread_loop = (0..self.m).map(|i| kr.row(i).norm() * x.column(i).norm()).collect();
        Some(Point {
            s_min,
            g,
            spread,
            spread_loop,
        })
    }
}

/// The clustered points around a pole at angle φ and distance d from the circle: φ ± d·t
/// for t from 10⁻³ to 10³, log-spaced (the width of a resonance is about d).
fn cluster(pole: C, out: &mut Vec<f64>) {
    let phi = pole.im.atan2(pole.re).abs();
    let d = (1.0 - pole.norm()).abs().max(1e-12);
    for j in 0..=48 {
        let t = 10f64.powf(-3.0 + 6.0 * j as f64 / 48.0) * d;
        out.extend([phi - t, phi + t]);
    }
    out.push(phi);
}

/// Sorted, de-duplicated points of [0, π] (out-of-range ones dropped).
fn tidy(mut pts: Vec<f64>) -> Vec<f64> {
    pts.retain(|t| (0.0..=std::f64::consts::PI).contains(t));
    pts.sort_by(f64::total_cmp);
    pts.dedup_by(|a, b| (*a - *b).abs() <= 1e-15);
    pts
}

impl Loop {
    /// The search grid: uniform on [0, π] plus clusters at the poles of A and of A_cl.
    fn grid(&self, a: &DMatrix<f64>, a_cl: &DMatrix<f64>) -> Result<Vec<f64>> {
        let u = self.settings.uniform_points.max(2);
        let mut pts: Vec<f64> = (0..u)
            .map(|j| std::f64::consts::PI * j as f64 / (u - 1) as f64)
            .collect();
        if self.settings.pole_clusters {
            for pole in linalg::eigenvalues(a)?.into_iter().chain(linalg::eigenvalues(a_cl)?) {
                cluster(pole, &mut pts);
            }
        }
        Ok(tidy(pts))
    }

    /// `base` plus clusters at the poles of loop i's open loop A_i = A_cl − b_i k_i.
    fn loop_grid(&self, base: &[f64], a_i: &DMatrix<f64>) -> Result<Vec<f64>> {
        let mut pts = base.to_vec();
        if self.settings.pole_clusters {
            linalg::eigenvalues(a_i)?.into_iter().for_each(|p| cluster(p, &mut pts));
        }
        Ok(tidy(pts))
    }
}

/// A sample of a function of θ with what bounds it nearby: within δ of θ the function is at
/// most `value + lin·δ + res·δ/(s(s − δ))` (∞ once δ ≥ s).
#[derive(Debug, Clone, Copy)]
struct Sample {
    theta: f64,
    value: f64,
    lin: f64,
    res: f64,
    s: f64,
}

impl Sample {
    /// The bound on the function within δ of this sample.
    fn reach(&self, delta: f64) -> f64 {
        let res = match (self.res == 0.0, delta < self.s) {
            (true, _) => 0.0,
            (false, true) => self.res * delta / (self.s * (self.s - delta)),
            (false, false) => f64::INFINITY,
        };
        self.value + self.lin * delta + res
    }
}

/// The maximum found, where, and the guaranteed upper bound on the true maximum.
#[derive(Debug, Clone, Copy)]
struct Peak {
    value: f64,
    theta: f64,
    bound: f64,
}

/// Golden-section search for a maximum of `f` on [lo, hi], to |hi − lo| < 10⁻¹³.
fn golden(f: &dyn Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> (f64, f64) {
    const R: f64 = 0.618_033_988_749_894_8;
    let (mut x1, mut x2) = (hi - R * (hi - lo), lo + R * (hi - lo));
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..200 {
        if hi - lo < 1e-13 {
            break;
        }
        if f1 >= f2 {
            (hi, x2, f2) = (x2, x1, f1);
            x1 = hi - R * (hi - lo);
            f1 = f(x1);
        } else {
            (lo, x1, f1) = (x1, x2, f2);
            x2 = lo + R * (hi - lo);
            f2 = f(x2);
        }
    }
    if f1 >= f2 {
        (x1, f1)
    } else {
        (x2, f2)
    }
}

/// The largest bound over the gaps between consecutive samples (each point of a gap is
/// within half the gap of one of its ends), and the gaps whose bound exceeds `level`.
fn gap_bounds(pts: &[Sample], level: f64) -> (f64, Vec<f64>) {
    let mut worst = pts.iter().map(|p| p.value).fold(f64::NEG_INFINITY, f64::max);
    let mut split = Vec::new();
    for w in pts.windows(2) {
        let half = (w[1].theta - w[0].theta) / 2.0;
        let ub = w[0].reach(half).max(w[1].reach(half));
        worst = worst.max(ub);
        if ub > level && half > 1e-13 {
            split.push(w[0].theta + half);
        }
    }
    (worst, split)
}

/// Maximises the sampled function over [0, π]: samples `grid`, splits the gaps whose bound
/// could beat the best value by more than [`CERT_TOL`] (up to [`BUDGET`] points), then
/// refines the largest local maxima by golden section. `None` samples count as +∞.
fn maximise(f: &(dyn Fn(f64) -> Sample + Sync), value: &dyn Fn(f64) -> f64, grid: &[f64], refine: bool) -> Peak {
    let mut pts: Vec<Sample> = grid.iter().map(|&t| f(t)).collect();
    let best = |pts: &[Sample]| pts.iter().map(|p| p.value).fold(f64::NEG_INFINITY, f64::max);
    // Each round halves the gaps that fail; 64 rounds reach the 1e-13 floor from any gap.
    for _ in 0..if refine { 64 } else { 0 } {
        let b = best(&pts);
        let (_, split) = gap_bounds(&pts, b + CERT_TOL * b.abs().max(1e-300));
        if split.is_empty() || !b.is_finite() || pts.len() + split.len() > BUDGET {
            break;
        }
        pts.par_extend(split.into_par_iter().map(f));
        pts.sort_by(|p, q| p.theta.total_cmp(&q.theta));
    }
    let (bound, _) = gap_bounds(&pts, f64::INFINITY);
    let mut peak = pts.iter().fold(
        Peak {
            value: f64::NEG_INFINITY,
            theta: 0.0,
            bound,
        },
        |acc, p| match p.value > acc.value {
            true => Peak {
                value: p.value,
                theta: p.theta,
                ..acc
            },
            false => acc,
        },
    );
    if refine {
        for (lo, hi) in local_maxima(&pts) {
            let (theta, v) = golden(value, lo, hi);
            if v > peak.value {
                (peak.theta, peak.value) = (theta, v);
            }
        }
    }
    peak.bound = peak.bound.max(peak.value);
    peak
}

/// Brackets [θ_{i−1}, θ_{i+1}] of the (at most 16 largest) strict local maxima of the samples.
fn local_maxima(pts: &[Sample]) -> Vec<(f64, f64)> {
    let n = pts.len();
    let mut idx: Vec<usize> = (0..n)
        .filter(|&i| {
            let left = if i > 0 { pts[i - 1].value } else { f64::NEG_INFINITY };
            let right = if i + 1 < n { pts[i + 1].value } else { f64::NEG_INFINITY };
            pts[i].value >= left && pts[i].value >= right && (pts[i].value > left || pts[i].value > right)
        })
        .collect();
    idx.sort_by(|&i, &j| pts[j].value.total_cmp(&pts[i].value));
    idx.truncate(16);
    idx.into_iter()
        .map(|i| (pts[i.saturating_sub(1)].theta, pts[(i + 1).min(n - 1)].theta))
        .collect()
}

/// A sample that is +∞ with no bound (zI − A_cl numerically singular at θ).
fn infinite(theta: f64) -> Sample {
    Sample {
        theta,
        value: f64::INFINITY,
        lin: 0.0,
        res: 0.0,
        s: 0.0,
    }
}

impl Loop {
    /// min_θ σ_min(e^{jθ}I − A_cl): maximises −σ_min, which is 1-Lipschitz in θ.
    fn stability_radius(&self, grid: &[f64]) -> Peak {
        let f = |theta: f64| {
            self.cached(theta, true, |p| match p {
                Some(p) => Sample {
                    theta,
                    value: -p.s_min,
                    lin: 1.0,
                    res: 0.0,
                    s: p.s_min,
                },
                None => Sample {
                    value: 0.0,
                    ..infinite(theta)
                },
            })
        };
        let value = |theta: f64| f(theta).value;
        let p = maximise(&f, &value, grid, self.settings.refine);
        Peak {
            value: -p.value,
            theta: p.theta,
            bound: -p.bound,
        }
    }

    /// The disk margin and classical margins of loop `i` on `grid`.
    fn loop_margins(&self, i: usize, name: &str, grid: &[f64], ts: f64) -> LoopMargins {
        let f = |theta: f64| {
            self.cached(theta, false, |p| match p {
                Some(p) => Sample {
                    theta,
                    value: (p.g[(i, i)] + 0.5).norm(),
                    lin: 0.0,
                    res: p.spread_loop[i] * p.s_min * p.s_min,
                    s: p.s_min,
                },
                None => infinite(theta),
            })
        };
        let entry = |theta: f64, shift: f64| self.g_ii(theta, i).map_or(f64::INFINITY, |g| (g + shift).norm());
        let peak = maximise(&f, &|t| entry(t, 0.5), grid, self.settings.refine);
        let sens = |theta: f64| entry(theta, 1.0);
        let plain = |t: f64| Sample {
            value: sens(t),
            ..infinite(t)
        };
        let modulus = maximise(&plain, &sens, grid, self.settings.refine);
        let l = |theta: f64| self.g_ii(theta, i).map(|g| -g / (g + 1.0));
        let c = Crossings::of(&l, grid, self.settings.refine);
        LoopMargins {
            input: name.to_string(),
            disk: DiskMargin::new(1.0 / peak.value, 1.0 / peak.bound, peak.theta, ts),
            gain_margin_lower: c.lower.map(|(g, _)| g),
            gain_margin_lower_frequency: c.lower.map(|(_, t)| t / ts),
            gain_margin_upper: c.upper.map(|(g, _)| g),
            gain_margin_upper_frequency: c.upper.map(|(_, t)| t / ts),
            phase_margin_deg: c.phase.map(|(pm, _)| pm),
            phase_margin_frequency: c.phase.map(|(_, t)| t / ts),
            delay_margin_samples: c.delay,
            modulus_margin: 1.0 / modulus.value,
        }
    }
}

/// The crossings of one loop's L(e^{jθ}): (gain, θ) of the nearest phase crossovers below
/// and above 1, (PM in degrees, θ) of the gain crossover of smallest |PM|, and the delay
/// margin in samples.
#[derive(Debug, Default)]
struct Crossings {
    lower: Option<(f64, f64)>,
    upper: Option<(f64, f64)>,
    phase: Option<(f64, f64)>,
    delay: Option<f64>,
}

/// Bisection for a sign change of `f` on [lo, hi] (f(lo)·f(hi) ≤ 0), to |Δθ| ≤ 10⁻¹⁴.
fn bisect(f: &dyn Fn(f64) -> Option<f64>, mut lo: f64, mut hi: f64) -> f64 {
    let f_lo = f(lo).unwrap_or(0.0);
    for _ in 0..100 {
        if hi - lo <= 1e-14 {
            break;
        }
        let mid = 0.5 * (lo + hi);
        match f(mid) {
            Some(v) if (v < 0.0) == (f_lo < 0.0) && v != 0.0 => lo = mid,
            _ => hi = mid,
        }
    }
    0.5 * (lo + hi)
}

impl Crossings {
    /// Sign changes of ln|L| (gain crossovers) and Im L with Re L < 0 (phase crossovers,
    /// plus the real ends θ = 0, π) between consecutive finite samples, refined by bisection.
    fn of(l: &dyn Fn(f64) -> Option<C>, grid: &[f64], refine: bool) -> Self {
        let vals: Vec<(f64, C)> = grid.iter().filter_map(|&t| l(t).map(|v| (t, v))).collect();
        let mag = |t: f64| l(t).map(|v| v.norm().ln());
        let imag = |t: f64| l(t).map(|v| v.im);
        let root =
            |f: &dyn Fn(f64) -> Option<f64>, a: f64, b: f64| if refine { bisect(f, a, b) } else { 0.5 * (a + b) };
        let mut c = Crossings::default();
        let mut phase_points: Vec<f64> = Vec::new();
        for ends in [vals.first(), vals.last()].into_iter().flatten() {
            let at_end = ends.0 == 0.0 || ends.0 == std::f64::consts::PI;
            if at_end && ends.1.re < 0.0 {
                phase_points.push(ends.0);
            }
        }
        for w in vals.windows(2) {
            let ((ta, la), (tb, lb)) = (w[0], w[1]);
            if (la.norm().ln() < 0.0) != (lb.norm().ln() < 0.0) {
                c.gain_crossover(l, root(&mag, ta, tb));
            }
            if (la.im < 0.0) != (lb.im < 0.0) {
                phase_points.push(root(&imag, ta, tb));
            }
        }
        let tol = if refine { 1e-6 } else { f64::INFINITY };
        for t in phase_points {
            c.phase_crossover(l, t, tol);
        }
        c
    }

    /// Records the gain crossover at θ: its phase margin and the delay it allows.
    fn gain_crossover(&mut self, l: &dyn Fn(f64) -> Option<C>, theta: f64) {
        let Some(v) = l(theta) else { return };
        let pm = (v.im.atan2(v.re).to_degrees()).rem_euclid(360.0) - 180.0;
        if self.phase.map_or(true, |(best, _)| pm.abs() < best.abs()) {
            self.phase = Some((pm, theta));
        }
        if theta > 0.0 {
            let delay = pm.rem_euclid(360.0).to_radians() / theta;
            self.delay = Some(self.delay.map_or(delay, |d: f64| d.min(delay)));
        }
    }

    /// Records the phase crossover at θ when L is negative there and real to `tol`
    /// (relative; a sign change of Im L through a pole on the circle is not a crossover).
    fn phase_crossover(&mut self, l: &dyn Fn(f64) -> Option<C>, theta: f64, tol: f64) {
        let Some(v) = l(theta) else { return };
        if !(v.re < 0.0 && v.im.abs() <= tol * v.norm()) {
            return;
        }
        let g = 1.0 / v.norm();
        if g < 1.0 && self.lower.map_or(true, |(b, _)| g > b) {
            self.lower = Some((g, theta));
        }
        if g > 1.0 && self.upper.map_or(true, |(b, _)| g < b) {
            self.upper = Some((g, theta));
        }
    }
}

/// σ̄(D M D⁻¹) with D = diag(1, e^{x₁}, …).
fn scaled_norm(m: &DMatrix<C>, x: &[f64]) -> f64 {
    let d = |i: usize| if i == 0 { 0.0 } else { x[i - 1] };
    let s = DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)] * (d(i) - d(j)).exp());
    linalg::singular_values(&s).map_or(f64::INFINITY, |v| v[0])
}

/// Half-width of the search box of each ln dᵢ (d from e⁻¹⁸ to e¹⁸).
const LOG_D: f64 = 18.0;

/// Golden-section minimisation of `f` over [−LOG_D, LOG_D] (convex: exact to 10⁻⁹).
fn golden_min(f: &mut dyn FnMut(f64) -> f64) -> (f64, f64) {
    const R: f64 = 0.618_033_988_749_894_8;
    let (mut lo, mut hi) = (-LOG_D, LOG_D);
    let (mut x1, mut x2) = (hi - R * (hi - lo), lo + R * (hi - lo));
    let (mut f1, mut f2) = (f(x1), f(x2));
    while hi - lo > 1e-9 {
        if f1 <= f2 {
            (hi, x2, f2) = (x2, x1, f1);
            x1 = hi - R * (hi - lo);
            f1 = f(x1);
        } else {
            (lo, x1, f1) = (x1, x2, f2);
            x2 = lo + R * (hi - lo);
            f2 = f(x2);
        }
    }
    if f1 <= f2 {
        (x1, f1)
    } else {
        (x2, f2)
    }
}

/// inf over diagonal D > 0 of σ̄(D M D⁻¹), the upper bound of μ for m independent complex
/// scalars (equal to μ for m ≤ 3), and κ(D) at the minimiser. ln σ̄(e^X M e^−X) is convex in
/// the diagonal X, so nested golden sections (one per free dᵢ) find the infimum for m ≤ 3;
/// from m = 4 on, cyclic coordinate sweeps give a valid but possibly larger bound.
fn mu_upper(m: &DMatrix<C>) -> (f64, f64) {
    let free = m.nrows().saturating_sub(1);
    let mut x = vec![0.0; free];
    let value = if free <= 2 {
        nested(m, &mut x, 0)
    } else {
        let mut v = scaled_norm(m, &x);
        for _ in 0..6 {
            for i in 0..free {
                let (xi, vi) = golden_min(&mut |t| {
                    let mut y = x.clone();
                    y[i] = t;
                    scaled_norm(m, &y)
                });
                if vi < v {
                    (x[i], v) = (xi, vi);
                }
            }
        }
        v
    };
    let (lo, hi) = x.iter().fold((0.0f64, 0.0f64), |(a, b), &t| (a.min(t), b.max(t)));
    (value, (hi - lo).exp())
}

/// min over x[level..] of σ̄(D M D⁻¹), leaving the minimiser in x.
fn nested(m: &DMatrix<C>, x: &mut Vec<f64>, level: usize) -> f64 {
    if level == x.len() {
        return scaled_norm(m, x);
    }
    let mut inner = x.clone();
    let (best, value) = golden_min(&mut |t| {
        inner[level] = t;
        nested(m, &mut inner, level + 1)
    });
    x[level] = best;
    nested(m, x, level + 1);
    value
}

impl Loop {
    /// The disk margin for all inputs at once: maximises μ_ub(S(θ) − I/2). μ is only
    /// computed where σ̄(S − I/2), an upper bound of it, reaches the best lower bound
    /// max(ρ, maxᵢ|Mᵢᵢ|) seen anywhere; elsewhere σ̄ with D = I bounds the gap.
    fn simultaneous(&self, grid: &[f64], ts: f64) -> DiskMargin {
        let half = DMatrix::<C>::identity(self.m, self.m) * C::new(0.5, 0.0);
        let mat = |theta: f64| self.cached(theta, false, |p| p.map(|p| (&p.g + &half, p.s_min, p.spread)));
        let samples: Vec<(f64, Option<AtFrequency>)> = grid.iter().map(|&t| (t, mat(t))).collect();
        let floor = samples
            .iter()
            .filter_map(|(_, v)| v.as_ref())
            .map(|(mm, ..)| lower_mu(mm))
            .fold(0.0, f64::max);
        let pts: Vec<Sample> = samples
            .iter()
            .map(|(t, v)| match v {
                None => infinite(*t),
                Some((mm, s, spread)) => mu_sample(*t, mm, *s, *spread, floor),
            })
            .collect();
        let (bound, _) = gap_bounds(&pts, f64::INFINITY);
        let best = pts.iter().fold(&pts[0], |a, p| if p.value > a.value { p } else { a });
        let mut peak = Peak {
            value: best.value,
            theta: best.theta,
            bound,
        };
        if self.settings.refine {
            let mu = |t: f64| self.g(t).map_or(f64::INFINITY, |g| mu_upper(&(g + &half)).0);
            let i = pts.iter().position(|p| p.theta == best.theta).unwrap_or(0);
            let (lo, hi) = (pts[i.saturating_sub(1)].theta, pts[(i + 1).min(pts.len() - 1)].theta);
            let (theta, value) = golden(&mu, lo, hi);
            if value > peak.value {
                (peak.theta, peak.value) = (theta, value);
            }
        }
        DiskMargin::new(1.0 / peak.value, 1.0 / peak.bound.max(peak.value), peak.theta, ts)
    }
}

/// μ_ub(M) with its gap bound where σ̄(M) ≥ `floor`, else σ̄(M) with D = I; `spread` is
/// ‖K R‖‖R B‖ at θ, so that within δ of θ, ‖M‖ moves by at most κ(D)·spread·δ/(1 − δ/s).
fn mu_sample(theta: f64, mm: &DMatrix<C>, s: f64, spread: f64, floor: f64) -> Sample {
    let top = linalg::singular_values(mm).map_or(f64::INFINITY, |v| v[0]);
    let (value, kappa) = match top >= floor {
        true => mu_upper(mm),
        false => (top, 1.0),
    };
    let (value, kappa) = if value < top { (value, kappa) } else { (top, 1.0) };
    Sample {
        theta,
        value,
        lin: 0.0,
        res: spread * kappa * s * s,
        s,
    }
}

/// S − I/2 at one frequency, with σ_min(zI − A_cl) and ‖K R‖‖R B‖ there.
type AtFrequency = (DMatrix<C>, f64, f64);

/// A lower bound of μ for diagonal complex scalars: max(ρ(M), maxᵢ |Mᵢᵢ|).
fn lower_mu(m: &DMatrix<C>) -> f64 {
    let diag = (0..m.nrows()).map(|i| m[(i, i)].norm()).fold(0.0, f64::max);
    let rho = nalgebra::Schur::try_new(m.clone(), linalg::EPS, 10_000)
        .and_then(|s| s.eigenvalues())
        .map_or(0.0, |e| e.iter().map(|z| z.norm()).fold(0.0, f64::max));
    diag.max(rho)
}
