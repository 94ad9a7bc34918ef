//! The Nyquist figure of the loops at the plant input: each loop's L_i(e^{jθ}) with the
//! critical point −1 and the disk its balanced disk margin keeps the curve out of.

use super::*;

/// One input loop: its name, the curve L_i(e^{jθ}) for θ from −π to π (NaN: a gap), and the
/// exclusion disk of its disk margin as (centre on the real axis, radius), if finite.
pub struct NyquistLoop<'a> {
    /// The input whose loop is broken.
    pub input: &'a str,
    /// L_i(e^{jθ}), θ from −π to π.
    pub points: &'a [Complex<f64>],
    /// (centre, radius) of the exclusion disk (`margins::exclusion_disk`).
    pub disk: Option<(f64, f64)>,
    /// The loop's disk margin α, for the panel's label.
    pub alpha: f64,
}

/// One panel per input loop on a shared Re L axis, a window around −1 wide enough for the
/// largest disk (half-width 2 to 6); points outside it are left out, so the curve shows as
/// pieces where it leaves. Each panel: the curve, the disk's boundary (dashed), the point
/// −1 (a dot) and the real axis (dotted). `size` defaults to [`PlotSize::sweep`] for one
/// loop and one more panel's height per extra loop.
pub fn nyquist_figure(loops: &[NyquistLoop], size: Option<PlotSize>) -> String {
    let reach = loops
        .iter()
        .filter_map(|l| l.disk.map(|(c, r)| -(c - r)))
        .fold(2.0f64, f64::max);
    let half = (1.2 * reach).clamp(2.0, 6.0);
    let window = (-1.0 - half, -1.0 + half);
    let inside = |z: &Complex<f64>| (window.0..=window.1).contains(&z.re) && z.im.abs() <= half && z.im.is_finite();
    let [curve_color, disk_color] = [color(0, 2), color(1, 2)];
    let panels: Vec<PanelSpec> = loops
        .iter()
        .map(|l| {
            let curve = l
                .points
                .iter()
                .map(|z| if inside(z) { (z.re, z.im) } else { (f64::NAN, f64::NAN) })
                .collect();
            let mut lines = vec![LineSpec {
                points: curve,
                color: curve_color,
                width: SERIES_WIDTH,
                markers: false,
            }];
            if let Some((c, r)) = l.disk {
                lines.push(LineSpec {
                    points: (0..=180)
                        .map(|j| {
                            let t = std::f64::consts::TAU * j as f64 / 180.0;
                            (c + r * t.cos(), r * t.sin())
                        })
                        .collect(),
                    color: disk_color,
                    width: SERIES_WIDTH,
                    markers: false,
                });
            }
            lines.push(LineSpec {
                points: vec![(-1.0, 0.0)],
                color: BLACK,
                width: SERIES_WIDTH,
                markers: true,
            });
            PanelSpec {
                name: format!("Im L, loop {} (disk margin {})", l.input, crate::format::sig(l.alpha)),
                lines,
                hlines: vec![(0.0, DOTTED)],
                ..Default::default()
            }
        })
        .collect();
    let legend: Vec<LegendEntry> = [
        (
            "loop transfer L(e^jθ), broken at the plant input".to_string(),
            curve_color,
            Glyph::Line,
        ),
        ("region the disk margin excludes".into(), disk_color, Glyph::Line),
        ("the critical point −1".into(), BLACK, Glyph::Marker(Shape::Circle)),
    ]
    .into_iter()
    .map(|(label, color, glyph)| LegendEntry { label, color, glyph })
    .collect();
    let size = size.unwrap_or_else(|| {
        let s = PlotSize::sweep();
        PlotSize {
            height: s.height + (loops.len().max(1) as u32 - 1) * s.height / 2,
            ..s
        }
    });
    stacked(size, &legend, window, "Re L", panels)
}
