//! The α-sweep figure: eigenvalue loci and ρ(A+BK) against α, with Theorem 2's margin.

use super::*;

/// An α sweep in two panels on a shared α axis: the eigenvalue loci (real eigenvalues of
/// A+BK per α, `eigenvalues[j]` for `alphas[j]`), and ρ(A+BK) with Theorem 2's margin
/// α·ρ(ΣP) = α / `theorem2_bound[j]` (the theorem requires it below 1, drawn dotted) and
/// the line `sqrt_lambda` (Theorem 1's guarantee ρ ≤ √λ, dashed). Non-finite entries (α where
/// no design was found) leave gaps. `size` defaults to [`PlotSize::sweep`].
pub fn sweep_figure(
    alphas: &[f64],
    eigenvalues: &[Vec<f64>],
    rho: &[f64],
    theorem2_bound: &[f64],
    sqrt_lambda: Option<f64>,
    size: Option<PlotSize>,
) -> String {
    let size = size.unwrap_or_else(PlotSize::sweep);
    let markers = alphas.len() <= 40;
    let eig_color = color(0, 3);
    let rho_color = color(1, 3);
    let margin_color = color(2, 3);
    let loci = eigenvalues.iter().map(|e| e.len()).max().unwrap_or(0);
    let mut eig_panel = PanelSpec {
        name: "eig(A+BK)".into(),
        ..Default::default()
    };
    for j in 0..loci {
        let pts = alphas
            .iter()
            .zip(eigenvalues)
            .map(|(&a, e)| (a, e.get(j).copied().unwrap_or(f64::NAN)))
            .collect();
        eig_panel.lines.push(LineSpec {
            points: pts,
            color: eig_color,
            width: 1.1,
            markers,
        });
    }
    let mut rho_panel = PanelSpec {
        name: "ρ(A+BK), α·ρ(ΣP)".into(),
        ..Default::default()
    };
    rho_panel.lines.push(LineSpec {
        points: alphas.iter().zip(rho).map(|(&a, &r)| (a, r)).collect(),
        color: rho_color,
        width: SERIES_WIDTH,
        markers,
    });
    let margin: Vec<(f64, f64)> = alphas
        .iter()
        .zip(theorem2_bound)
        .map(|(&a, &b)| (a, if b > 0.0 { a / b } else { f64::NAN }))
        .collect();
    rho_panel.lines.push(LineSpec {
        points: margin,
        color: margin_color,
        width: SERIES_WIDTH,
        markers,
    });
    rho_panel.hlines.push((1.0, DOTTED));
    let mut legend = vec![
        LegendEntry {
            label: "eigenvalues of A+BK".into(),
            color: eig_color,
            glyph: Glyph::Line,
        },
        LegendEntry {
            label: "ρ(A+BK)".into(),
            color: rho_color,
            glyph: Glyph::Line,
        },
        LegendEntry {
            label: "α·ρ(ΣP)".into(),
            color: margin_color,
            glyph: Glyph::Line,
        },
        LegendEntry {
            label: "Theorem 2 limit α·ρ(ΣP) = 1".into(),
            color: DOTTED,
            glyph: Glyph::Line,
        },
    ];
    if let Some(s) = sqrt_lambda.filter(|s| s.is_finite()) {
        rho_panel.hlines.push((s, DASHED));
        legend.push(LegendEntry {
            label: format!("√λ = {}", crate::format::short(s)),
            color: DASHED,
            glyph: Glyph::Line,
        });
    }
    let finite: Vec<f64> = alphas.iter().copied().filter(|a| a.is_finite()).collect();
    let (lo, hi) = (
        finite.iter().copied().fold(f64::INFINITY, f64::min),
        finite.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    let x_range = if finite.is_empty() {
        (0.0, 1.0)
    } else if hi > lo {
        let pad = (hi - lo) * 0.03;
        (lo - pad, hi + pad)
    } else {
        pad_range(lo, hi)
    };
    stacked(size, &legend, x_range, "α", vec![eig_panel, rho_panel])
}

// ---------------------------------------------------------------------------------------
// Stacked panels on a shared x axis
