//! Stacked panels on a shared x axis with the legend above them: the layout of the
//! trajectory and sweep figures.

use super::*;

#[derive(Default)]
pub(super) struct PanelSpec {
    pub(super) name: String,
    pub(super) unit: String,
    pub(super) lines: Vec<LineSpec>,
    pub(super) bands: Vec<BandSpec>,
    /// Horizontal reference lines (y, placeholder colour DASHED or DOTTED).
    pub(super) hlines: Vec<(f64, RGBColor)>,
}

pub(super) struct LineSpec {
    pub(super) points: Vec<(f64, f64)>,
    pub(super) color: RGBColor,
    pub(super) width: f64,
    pub(super) markers: bool,
}

pub(super) struct BandSpec {
    pub(super) upper: Vec<(f64, f64)>,
    pub(super) lower: Vec<(f64, f64)>,
    pub(super) color: RGBColor,
}

pub(super) fn stacked(
    size: PlotSize,
    legend: &[LegendEntry],
    x_range: (f64, f64),
    x_desc: &str,
    panels: Vec<PanelSpec>,
) -> String {
    let (w, h) = (size.width as f64, size.height as f64);
    let count = panels.len().max(1);
    let legend_layout = layout_legend(legend, 6.0, w - 6.0);
    let top = 4.0 + legend_layout.height;
    let gap = 7.0;
    let bottom = TICK_LEN * 2.0 + TICK_PX * 1.15 + 4.0 + LABEL_PX * 1.25 + 2.0;
    let panel_h = ((h - top - bottom - gap * (count - 1) as f64) / count as f64).max(24.0);

    let ys: Vec<YAxis> = panels.iter().map(|p| y_axis(p, panel_h)).collect();
    let desc_lines = ys.iter().map(|y| y.desc.len()).max().unwrap_or(1) as f64;
    let tick_w = ys
        .iter()
        .flat_map(|y| y.ticks.values.iter().map(|v| text_width(&y.fmt.format(*v), TICK_PX)))
        .fold(0.0, f64::max);
    let desc_w = desc_lines * LABEL_PX * 1.2;
    let left = 3.0 + desc_w + 4.0 + tick_w + TICK_LEN * 2.0;
    // x ticks; the right margin leaves room for half the last label.
    let mut right = 10.0;
    let mut x_ticks = fit_ticks(x_range.0, x_range.1, w - left - right, Axis::X);
    let mut x_fmt = TickFormat::new(&x_ticks.values, x_ticks.step);
    if let Some(last) = x_ticks.values.last() {
        let need = text_width(&x_fmt.format(*last), TICK_PX) / 2.0 + 3.0;
        if need > right {
            right = need;
            x_ticks = fit_ticks(x_range.0, x_range.1, w - left - right, Axis::X);
            x_fmt = TickFormat::new(&x_ticks.values, x_ticks.step);
        }
    }
    let x_desc = if x_fmt.exp != 0 {
        format!("{x_desc} ({})", x_fmt.suffix())
    } else {
        x_desc.to_string()
    };
    let plot_w = w - left - right;
    // Over the plot area when that takes no more rows.
    let aligned = layout_legend(legend, left, w - right);
    let legend_layout = if aligned.height <= legend_layout.height {
        aligned
    } else {
        legend_layout
    };

    let mut buf = String::new();
    {
        let root =
            SVGBackend::with_string(&mut buf, (size.width * OVERSAMPLE, size.height * OVERSAMPLE)).into_drawing_area();
        let draw = || -> Result<(), Box<dyn std::error::Error + '_>> {
            root.fill(&WHITE)?;
            for (i, (p, y)) in panels.iter().zip(&ys).enumerate() {
                let last = i + 1 == panels.len();
                let y0 = top + i as f64 * (panel_h + gap);
                let area_h = panel_h + if last { bottom } else { 0.0 };
                let area = root.clone().shrink((0, u(y0)), (u(w), u(area_h)));
                let mut builder = ChartBuilder::on(&area);
                builder
                    .margin_right(u(right))
                    .set_label_area_size(LabelAreaPosition::Left, u(left));
                if last {
                    builder.set_label_area_size(LabelAreaPosition::Bottom, u(bottom));
                }
                let mut chart =
                    builder.build_cartesian_2d(TickAxis::new(x_range, &x_ticks), TickAxis::new(y.range, &y.ticks))?;
                let xf = |v: &f64| x_fmt.format(*v);
                let yf = |v: &f64| y.fmt.format(*v);
                chart
                    .configure_mesh()
                    .bold_line_style(GRID.stroke_width(u(0.6)))
                    .light_line_style(TRANSPARENT)
                    .axis_style(AXIS.stroke_width(u(0.8)))
                    .label_style(text_style(TICK_PX, &TICK_TEXT))
                    .x_label_formatter(&xf)
                    .y_label_formatter(&yf)
                    .set_all_tick_mark_size(u(TICK_LEN) as i32)
                    .draw()?;
                draw_series(&mut chart, p, x_range, plot_w)?;
                frame(&chart)?;
                for l in p.lines.iter().filter(|l| l.markers) {
                    for q in l.points.iter().filter(|q| q.0.is_finite() && q.1.is_finite()) {
                        let c = chart.backend_coord(q);
                        root.draw(&Circle::new(c, u(1.8), l.color.filled()))?;
                    }
                }
                // The y description, rotated, centred on the panel.
                let (px, py) = chart.plotting_area().get_pixel_range();
                let cy = (py.start + py.end) / 2;
                let lines = y.desc.len() as f64;
                for (k, line) in y.desc.iter().enumerate() {
                    let cx = 3.0 + (desc_w - lines * LABEL_PX * 1.2) / 2.0 + (k as f64 + 0.5) * LABEL_PX * 1.2;
                    let style = text_style(LABEL_PX, &TEXT)
                        .pos(Pos::new(HPos::Center, VPos::Center))
                        .transform(FontTransform::Rotate270);
                    root.draw(&Text::new(line.clone(), (u(cx) as i32, cy), style))?;
                }
                if last {
                    let cx = (px.start + px.end) / 2;
                    let ty = py.end + u(bottom - LABEL_PX * 1.25 - 1.0) as i32;
                    root.draw(&Text::new(
                        x_desc.clone(),
                        (cx, ty),
                        text_style(LABEL_PX, &TEXT).pos(Pos::new(HPos::Center, VPos::Top)),
                    ))?;
                }
            }
            draw_legend(&root, legend, &legend_layout, 4.0)?;
            root.present()?;
            Ok(())
        };
        draw().expect("drawing into an in-memory SVG cannot fail");
    }
    finish(buf, size)
}

/// The y axis of one panel: range, ticks, tick format and its description lines (the
/// name with the unit, split in two lines when one does not fit the panel's height).
struct YAxis {
    range: (f64, f64),
    ticks: Ticks,
    fmt: TickFormat,
    desc: Vec<String>,
}

/// The [`YAxis`] of panel `p`, `panel_h` pixels high, from every finite value it draws.
fn y_axis(p: &PanelSpec, panel_h: f64) -> YAxis {
    let vals = p
        .lines
        .iter()
        .flat_map(|l| l.points.iter().map(|q| q.1))
        .chain(p.bands.iter().flat_map(|b| b.upper.iter().chain(&b.lower).map(|q| q.1)))
        .chain(p.hlines.iter().map(|l| l.0))
        .filter(|v| v.is_finite());
    let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let range = pad_range(lo, hi);
    let ticks = fit_ticks(range.0, range.1, panel_h, Axis::Y);
    let fmt = TickFormat::new(&ticks.values, ticks.step);
    let unit = match (fmt.exp != 0, p.unit.is_empty()) {
        (false, true) => String::new(),
        (false, false) => format!("({})", p.unit),
        (true, true) => format!("({})", fmt.suffix()),
        (true, false) => format!("({} {})", fmt.suffix(), p.unit),
    };
    let one = if unit.is_empty() {
        p.name.clone()
    } else {
        format!("{} {}", p.name, unit)
    };
    let desc = if text_width(&one, LABEL_PX) <= panel_h * 1.02 || unit.is_empty() {
        vec![one]
    } else {
        vec![p.name.clone(), unit]
    };
    YAxis {
        range,
        ticks,
        fmt,
        desc,
    }
}

/// Draws panel `p`'s reference lines, ±2σ bands (shaded, with thin edges) and lines, in
/// that order, decimated to the plot width `plot_w`.
fn draw_series<DB: DrawingBackend>(
    chart: &mut ChartContext<DB, Cartesian2d<TickAxis, TickAxis>>,
    p: &PanelSpec,
    x_range: (f64, f64),
    plot_w: f64,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    for (yv, style) in &p.hlines {
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(x_range.0, *yv), (x_range.1, *yv)],
            style.stroke_width(u(0.9)),
        )))?;
    }
    for b in &p.bands {
        for (up, lo) in finite_runs_pair(&b.upper, &b.lower) {
            let mut poly = decimate(&up, plot_w);
            let mut lower = decimate(&lo, plot_w);
            lower.reverse();
            poly.extend(lower);
            chart.draw_series(std::iter::once(Polygon::new(poly, b.color.mix(0.12).filled())))?;
            // Thin edges in the series colour tell overlapping bands apart.
            for edge in [&up, &lo] {
                chart.draw_series(std::iter::once(PathElement::new(
                    decimate(edge, plot_w),
                    b.color.mix(0.6).stroke_width(u(0.6)),
                )))?;
            }
        }
    }
    for l in &p.lines {
        for run in finite_runs(&l.points) {
            chart.draw_series(std::iter::once(PathElement::new(
                decimate(&run, plot_w),
                l.color.stroke_width(u(l.width)),
            )))?;
        }
    }
    Ok(())
}
