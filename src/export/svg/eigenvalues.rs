//! The eigenvalue map: closed-loop eigenvalues on the unit disk, with √λ and a detail pane
//! when the eigenvalues crowd.

use super::*;

/// Closed-loop eigenvalues on the unit disk: the unit circle solid, the circle of radius
/// `circle_radius` (√λ for NGD) dashed, each series' eigenvalues as hollow markers of its
/// own colour and shape, equal aspect. When the dominant eigenvalues (|z| ≥ ρ/2) crowd a
/// small part of the disk, as NGD's do near z = 1, a detail panel below shows that region
/// (still at equal aspect, with both circles' arcs) and a grey box marks it on the disk.
/// `size` defaults to one column wide and as tall as the content needs
/// ([`PlotSize::eigenvalue_map`] without a detail panel).
pub fn eigenvalue_map(
    series: &[(&str, &[Complex<f64>])],
    circle_radius: Option<f64>,
    size: Option<PlotSize>,
) -> String {
    let radius = circle_radius.filter(|r| r.is_finite() && *r > 0.0);
    let legend = legend_entries(series, radius);
    let finite: Vec<Complex<f64>> = series
        .iter()
        .flat_map(|(_, e)| e.iter().copied())
        .filter(|z| z.re.is_finite() && z.im.is_finite())
        .collect();
    let zmax = finite.iter().map(|z| z.re.abs().max(z.im.abs())).fold(0.0, f64::max);
    let r = (zmax * 1.06).max(radius.unwrap_or(0.0) * 1.06).max(1.12);
    let detail = detail_region(&finite, radius, r);

    let w = size.map_or(COLUMN_WIDTH, |s| s.width) as f64;
    let bottom = TICK_LEN * 2.0 + TICK_PX * 1.15 + 4.0 + LABEL_PX * 1.25 + 2.0;
    let gap = 8.0;
    let right = 12.0;
    // Left label area from the widest tick label of either panel.
    let disk_ticks = fit_ticks(-r, r, w - 70.0, Axis::X);
    let disk_fmt = TickFormat::new(&disk_ticks.values, disk_ticks.step);
    let widest = |t: &Ticks, f: &TickFormat| {
        t.values
            .iter()
            .map(|v| text_width(&f.format(*v), TICK_PX))
            .fold(0.0, f64::max)
    };
    let mut tick_w = widest(&disk_ticks, &disk_fmt);
    let mut left = 3.0 + LABEL_PX * 1.25 + 4.0 + tick_w + TICK_LEN * 2.0;
    let legend_layout = layout_legend(&legend, 6.0, w - 6.0);
    let top = 4.0 + legend_layout.height;
    // The detail view: equal aspect, as wide as the disk's plot area, 60–150 px tall.
    let mut plot_w = w - left - right;
    let mut view = detail_view(detail, plot_w);
    let mut det_ticks = None;
    if let Some((xr, yr, ph)) = view {
        let xt = fit_ticks(xr.0, xr.1, plot_w, Axis::X);
        let yt = fit_ticks(yr.0, yr.1, ph, Axis::Y);
        let (xf, yf) = (
            TickFormat::new(&xt.values, xt.step),
            TickFormat::new(&yt.values, yt.step),
        );
        tick_w = tick_w.max(widest(&yt, &yf));
        left = 3.0 + LABEL_PX * 1.25 + 4.0 + tick_w + TICK_LEN * 2.0;
        plot_w = w - left - right;
        view = detail_view(detail, plot_w);
        det_ticks = Some((xt, yt, xf, yf));
    }
    let det_h = view.map_or(0.0, |v| gap + v.2 + bottom);
    let aligned = layout_legend(&legend, left, w - right);
    let legend_layout = if aligned.height <= legend_layout.height {
        aligned
    } else {
        legend_layout
    };
    let h = match size {
        Some(s) => s.height as f64,
        None => top + plot_w + bottom + det_h + 2.0,
    };
    let side = plot_w.min(h - top - bottom - det_h - 2.0).max(40.0);
    let size = PlotSize {
        width: w as u32,
        height: h.round() as u32,
    };
    let disk_x = ((plot_w - side) / 2.0).max(0.0);

    let mut buf = String::new();
    {
        let root =
            SVGBackend::with_string(&mut buf, (size.width * OVERSAMPLE, size.height * OVERSAMPLE)).into_drawing_area();
        let draw = || -> Result<(), Box<dyn std::error::Error + '_>> {
            root.fill(&WHITE)?;
            let zoom_box = view.map(|(xr, yr, _)| (xr, yr));
            let disk = ZPlane {
                x: disk_x,
                y: top,
                left,
                bottom,
                plot_w: side,
                plot_h: side,
                xr: (-r, r),
                yr: (-r, r),
                xt: &disk_ticks,
                yt: &disk_ticks,
                xf: disk_fmt,
                yf: disk_fmt,
            };
            disk.draw(&root, series, radius, zoom_box, 361)?;
            if let (Some((xr, yr, ph)), Some((xt, yt, xf, yf))) = (view, det_ticks.as_ref()) {
                let y = top + side + bottom + gap;
                let pane = ZPlane {
                    x: 0.0,
                    y,
                    left,
                    bottom,
                    plot_w,
                    plot_h: ph,
                    xr,
                    yr,
                    xt,
                    yt,
                    xf: *xf,
                    yf: *yf,
                };
                pane.draw(&root, series, radius, None, 20_000)?;
            }
            draw_legend(&root, &legend, &legend_layout, 4.0)?;
            root.present()?;
            Ok(())
        };
        draw().expect("drawing into an in-memory SVG cannot fail");
    }
    finish(buf, size)
}

/// One legend entry per series (its colour and marker shape), and the circle |z| = radius.
fn legend_entries(series: &[(&str, &[Complex<f64>])], radius: Option<f64>) -> Vec<LegendEntry> {
    let mut legend = series_entries(series, |i| Glyph::Marker(Shape::nth(i)));
    if let Some(r) = radius {
        legend.push(LegendEntry {
            label: format!("|z| = {}", crate::format::short(r)),
            color: DASHED,
            glyph: Glyph::Line,
        });
    }
    legend
}

/// The detail pane's x range, y range and plot height in pixels.
type DetailView = ((f64, f64), (f64, f64), f64);

/// The detail pane's x range, y range and plot height for the region `detail`
/// (x0, x1, y0, y1) in a plot `plot_w` pixels wide: equal aspect, 60–150 px tall, the
/// region widened in the direction the height limit leaves free.
fn detail_view(detail: Option<(f64, f64, f64, f64)>, plot_w: f64) -> Option<DetailView> {
    detail.map(|(x0, x1, y0, y1)| {
        let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        let (mut dx, mut dy) = (x1 - x0, y1 - y0);
        let mut ph = plot_w * dy / dx;
        if ph < 60.0 {
            ph = 60.0;
            dy = dx * ph / plot_w;
        } else if ph > 150.0 {
            ph = 150.0;
            dx = dy * plot_w / ph;
        }
        ((cx - dx / 2.0, cx + dx / 2.0), (cy - dy / 2.0, cy + dy / 2.0), ph)
    })
}

/// The region the detail panel shows, or None when the dominant eigenvalues already spread
/// over much of the disk: the bounding box of the eigenvalues with |z| ≥ ρ/2 and of the
/// points of the unit and `radius` circles in their direction, padded.
pub(super) fn detail_region(eigs: &[Complex<f64>], radius: Option<f64>, r: f64) -> Option<(f64, f64, f64, f64)> {
    let rho = eigs.iter().map(|z| z.norm()).fold(0.0, f64::max);
    if rho == 0.0 {
        return None;
    }
    let dominant: Vec<Complex<f64>> = eigs.iter().copied().filter(|z| z.norm() >= rho / 2.0).collect();
    let mut pts = dominant.clone();
    for z in &dominant {
        let dir = z / z.norm();
        pts.push(dir);
        if let Some(rad) = radius {
            pts.push(dir * rad);
        }
    }
    let (x0, x1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), z| {
        (a.min(z.re), b.max(z.re))
    });
    let (y0, y1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), z| {
        (a.min(z.im), b.max(z.im))
    });
    let span = (x1 - x0).max(y1 - y0);
    if span > 0.4 * 2.0 * r {
        return None;
    }
    let pad = (0.08 * span).max(0.01);
    Some((x0 - pad, x1 + pad, y0 - pad, y1 + pad))
}

/// One equal-aspect panel of the z plane at (x, y) (output pixels, top left of its label
/// area), plot area `plot_w` × `plot_h` after the left label area.
pub(super) struct ZPlane<'a> {
    pub(super) x: f64,
    pub(super) y: f64,
    pub(super) left: f64,
    pub(super) bottom: f64,
    pub(super) plot_w: f64,
    pub(super) plot_h: f64,
    pub(super) xr: (f64, f64),
    pub(super) yr: (f64, f64),
    pub(super) xt: &'a Ticks,
    pub(super) yt: &'a Ticks,
    pub(super) xf: TickFormat,
    pub(super) yf: TickFormat,
}

impl ZPlane<'_> {
    pub(super) fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        series: &[(&str, &[Complex<f64>])],
        radius: Option<f64>,
        zoom_box: Option<((f64, f64), (f64, f64))>,
        circle_points: usize,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let area = root.clone().shrink(
            (u(self.x), u(self.y)),
            (u(self.left + self.plot_w), u(self.plot_h + self.bottom)),
        );
        let mut builder = ChartBuilder::on(&area);
        builder
            .set_label_area_size(LabelAreaPosition::Left, u(self.left))
            .set_label_area_size(LabelAreaPosition::Bottom, u(self.bottom));
        let mut chart = builder.build_cartesian_2d(TickAxis::new(self.xr, self.xt), TickAxis::new(self.yr, self.yt))?;
        let (xf, yf) = (|v: &f64| self.xf.format(*v), |v: &f64| self.yf.format(*v));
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
        let inside = |q: &(f64, f64)| q.0 >= self.xr.0 && q.0 <= self.xr.1 && q.1 >= self.yr.0 && q.1 <= self.yr.1;
        let circle = |rad: f64| -> Vec<(f64, f64)> {
            (0..=circle_points)
                .map(|k| k as f64 / circle_points as f64 * std::f64::consts::TAU)
                .map(|t| (rad * t.cos(), rad * t.sin()))
                .map(|q| if inside(&q) { q } else { (f64::NAN, f64::NAN) })
                .collect()
        };
        let mut circles = vec![(1.0, REFERENCE)];
        if let Some(rad) = radius {
            circles.push((rad, DASHED));
        }
        for (rad, col) in circles {
            let mut runs = finite_runs(&circle(rad));
            // An arc through angle 0 comes out as the last and the first run: join them.
            let pts = circle(rad);
            if runs.len() > 1 && pts[0].0.is_finite() && pts[pts.len() - 1].0.is_finite() {
                let first = runs.remove(0);
                runs.last_mut().expect("two runs").extend(first.into_iter().skip(1));
            }
            for run in runs {
                chart.draw_series(std::iter::once(PathElement::new(run, col.stroke_width(u(0.9)))))?;
            }
        }
        if let Some(((x0, x1), (y0, y1))) = zoom_box {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)],
                BAND_LEGEND.stroke_width(u(0.7)),
            )))?;
        }
        frame(&chart)?;
        let count = series.len();
        for (i, (_, eigs)) in series.iter().enumerate() {
            for z in eigs
                .iter()
                .map(|z| (z.re, z.im))
                .filter(|q| q.0.is_finite() && q.1.is_finite() && inside(q))
            {
                draw_marker(root, Shape::nth(i), chart.backend_coord(&z), color(i, count))?;
            }
        }
        let (px, py) = chart.plotting_area().get_pixel_range();
        let x_desc = if self.xf.exp != 0 {
            format!("Re ({})", self.xf.suffix())
        } else {
            "Re".into()
        };
        let y_desc = if self.yf.exp != 0 {
            format!("Im ({})", self.yf.suffix())
        } else {
            "Im".into()
        };
        let ty = py.end + u(self.bottom - LABEL_PX * 1.25 - 1.0) as i32;
        root.draw(&Text::new(
            x_desc,
            ((px.start + px.end) / 2, ty),
            text_style(LABEL_PX, &TEXT).pos(Pos::new(HPos::Center, VPos::Top)),
        ))?;
        let yx = u(self.x + 3.0 + LABEL_PX * 0.6) as i32;
        let style = text_style(LABEL_PX, &TEXT)
            .pos(Pos::new(HPos::Center, VPos::Center))
            .transform(FontTransform::Rotate270);
        root.draw(&Text::new(y_desc, (yx, (py.start + py.end) / 2), style))?;
        Ok(())
    }
}
