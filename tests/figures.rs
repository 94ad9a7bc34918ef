//! The SVG figures of src/export/svg/: each parses as XML, carries one line per series in
//! every panel (recognised by the series colour) and one legend entry per series, and draws
//! (rasterised once through resvg, the plot area has ink in the series colours).
//!
//! With NGDCTL_FIGURE_DIR set, the figures are also written there as .svg and .png, to look at.

use nalgebra::{Complex, DMatrix};
use ngdctl::export::svg::{self, PlantMeta, PlotSize};
use ngdctl::plant::{self, Plant};
use ngdctl::riccati::{self, DareOptions, LqrWeights, Method};
use ngdctl::sim::{self, Trajectory};

fn bundled() -> Plant {
    plant::load(None).unwrap()
}

/// Three LQR designs on the bundled plant (Q = I, R = r).
fn designs(p: &Plant) -> Vec<(String, DMatrix<f64>)> {
    [0.1, 1.0, 10.0]
        .iter()
        .map(|&r| {
            let w = LqrWeights {
                q: DMatrix::identity(4, 4),
                r: DMatrix::from_element(1, 1, r),
                n: None,
            };
            let sol = riccati::dare(&p.a, &p.b, &w, Method::Doubling, &DareOptions::default()).unwrap();
            (format!("LQR R = {r}"), sol.k)
        })
        .collect()
}

fn trajectories(p: &Plant) -> Vec<(String, DMatrix<f64>, Trajectory)> {
    designs(p)
        .into_iter()
        .map(|(l, k)| {
            let tr = sim::simulate(&p.a, &p.b, &k, &p.x0[0], 500, p.sample_time);
            (l, k, tr)
        })
        .collect()
}

fn parse(svg: &str) -> roxmltree::Document<'_> {
    let doc = roxmltree::Document::parse(svg).unwrap_or_else(|e| panic!("not XML: {e}"));
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    doc
}

/// Stroked elements (polyline, circle) in the given colour.
fn stroked(doc: &roxmltree::Document, color: &str) -> usize {
    doc.descendants()
        .filter(|n| {
            n.is_element()
                && matches!(n.tag_name().name(), "polyline" | "circle")
                && n.attribute("stroke") == Some(color)
                && n.attribute("opacity") == Some("1")
        })
        .count()
}

fn texts(doc: &roxmltree::Document) -> Vec<String> {
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or("").trim().to_string())
        .collect()
}

/// Rasterises at `scale`×.
fn raster(svg: &str, scale: f32) -> resvg::tiny_skia::Pixmap {
    let mut opt = resvg::usvg::Options::default();
    opt.fontdb_mut().load_system_fonts();
    // The generic family resolves to Arial by default; Debian ships DejaVu.
    opt.fontdb_mut().set_sans_serif_family("DejaVu Sans");
    let tree = resvg::usvg::Tree::from_str(svg, &opt).unwrap();
    let size = tree.size().to_int_size();
    let mut pix = resvg::tiny_skia::Pixmap::new(
        (size.width() as f32 * scale) as u32,
        (size.height() as f32 * scale) as u32,
    )
    .unwrap();
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::from_scale(scale, scale),
        &mut pix.as_mut(),
    );
    pix
}

/// Pixels close to `hex` (#RRGGBB).
fn ink(pix: &resvg::tiny_skia::Pixmap, hex: &str) -> usize {
    let v = |k: usize| i32::from_str_radix(&hex[k..k + 2], 16).unwrap();
    let (r, g, b) = (v(1), v(3), v(5));
    pix.pixels()
        .iter()
        .filter(|p| {
            p.alpha() > 200
                && (p.red() as i32 - r).abs() < 40
                && (p.green() as i32 - g).abs() < 40
                && (p.blue() as i32 - b).abs() < 40
        })
        .count()
}

fn save(name: &str, svg: &str) {
    if let Ok(dir) = std::env::var("NGDCTL_FIGURE_DIR") {
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(format!("{dir}/{name}.svg"), svg).unwrap();
        raster(svg, 3.0).save_png(format!("{dir}/{name}.png")).unwrap();
    }
}

#[test]
fn trajectory_figure_has_a_line_per_series_and_panel_and_a_legend() {
    let p = bundled();
    let tr = trajectories(&p);
    let series: Vec<(&str, &Trajectory)> = tr.iter().map(|(l, _, t)| (l.as_str(), t)).collect();
    let out = svg::trajectory_figure(&PlantMeta::from(&p), &series, None, None);
    save("trajectory", &out);
    let doc = parse(&out);
    let size = PlotSize::trajectory(5);
    assert_eq!(
        doc.root_element().attribute("width"),
        Some(size.width.to_string().as_str())
    );
    let panels = p.n() + p.m();
    for i in 0..3 {
        // One line per panel plus the legend sample.
        assert_eq!(stroked(&doc, &svg::series_color(i, 3)), panels + 1, "series {i}");
    }
    let t = texts(&doc);
    for (l, _, _) in &tr {
        assert_eq!(t.iter().filter(|s| s == &l).count(), 1, "legend entry {l}: {t:?}");
    }
    for (name, unit) in p
        .states
        .iter()
        .zip(&p.state_units)
        .chain(p.inputs.iter().zip(&p.input_units))
    {
        assert!(
            t.iter()
                .any(|s| s.starts_with(name.as_str()) && s.contains(unit.as_str()))
                || t.iter().any(|s| s == name),
            "axis label {name}: {t:?}"
        );
    }
    assert!(t.iter().any(|s| s == "time (s)"));
    // Draws: every series colour has ink.
    let pix = raster(&out, 2.0);
    for i in 0..3 {
        let n = ink(&pix, &svg::series_color(i, 3));
        eprintln!("ink {i}: {n}");
        assert!(n > 200, "series {i} not drawn: {n}");
    }
}

#[test]
fn noise_band_adds_one_shaded_polygon_per_series_and_panel() {
    let p = bundled();
    let tr = trajectories(&p);
    let series: Vec<(&str, &Trajectory)> = tr.iter().map(|(l, _, t)| (l.as_str(), t)).collect();
    let band: Vec<Trajectory> = tr
        .iter()
        .map(|(_, k, t)| ngdctl::sim::propagated_sigma(&p.a, &p.b, k, &p.w, t.len() - 1, p.sample_time))
        .collect();
    let out = svg::trajectory_figure(&PlantMeta::from(&p), &series, Some(&band), None);
    save("trajectory_band", &out);
    let doc = parse(&out);
    for i in 0..3 {
        let c = svg::series_color(i, 3);
        let polys = doc
            .descendants()
            .filter(|n| n.has_tag_name("polygon") && n.attribute("fill") == Some(c.as_str()))
            .count();
        assert_eq!(polys, 5, "series {i}");
        let edges = doc
            .descendants()
            .filter(|n| {
                n.has_tag_name("polyline")
                    && n.attribute("stroke") == Some(c.as_str())
                    && n.attribute("opacity") != Some("1")
            })
            .count();
        assert_eq!(edges, 10, "series {i}: two band edges per panel");
        assert_eq!(stroked(&doc, &c), 5 + 1);
    }
    assert!(texts(&doc).iter().any(|s| s == "mean ± 2σ"));
    // σ from Σ∞ is constant in time and matches √diag.
    let sinf = ngdctl::linalg::dlyap(&(&p.a + &p.b * &tr[0].1), &p.w).unwrap();
    let st = ngdctl::sim::stationary_sigma(&tr[0].2, &sinf, &tr[0].1);
    assert_eq!(st.states.shape(), tr[0].2.states.shape());
    assert!((st.states[(7, 1)] - sinf[(1, 1)].sqrt()).abs() < 1e-15);
    let last = band[0].states.row(500);
    assert!(
        (last[1] - sinf[(1, 1)].sqrt()).abs() < 1e-3 * sinf[(1, 1)].sqrt(),
        "propagated σ tends to Σ∞"
    );
}

#[test]
fn eigenvalue_map_has_markers_per_series_and_the_sqrt_lambda_circle() {
    let p = bundled();
    let eigs: Vec<(String, Vec<Complex<f64>>)> = designs(&p)
        .into_iter()
        .map(|(l, k)| (l, ngdctl::linalg::eigenvalues(&(&p.a + &p.b * &k)).unwrap()))
        .collect();
    let series: Vec<(&str, &[Complex<f64>])> = eigs.iter().map(|(l, e)| (l.as_str(), e.as_slice())).collect();
    let out = svg::eigenvalue_map(&series, Some(0.99f64.sqrt()), None);
    save("eigenvalues", &out);
    let doc = parse(&out);
    let t = texts(&doc);
    // The dominant eigenvalues crowd near z = 1: a detail panel repeats those.
    assert_eq!(t.iter().filter(|s| *s == "Re").count(), 2, "{t:?}");
    for (i, (_, e)) in eigs.iter().enumerate() {
        let dominant = e.iter().filter(|z| z.norm() >= 0.5 * 0.99).count();
        let n = stroked(&doc, &svg::series_color(i, 3));
        assert!(n >= e.len() + 2 && n <= e.len() + dominant + 1, "series {i}: {n}");
    }
    let dashed = doc
        .descendants()
        .filter(|n| n.has_tag_name("polyline") && n.attribute("stroke-dasharray").is_some())
        .count();
    assert_eq!(dashed, 3, "the circle, its arc in the detail, and the legend sample");
    assert!(t.iter().any(|s| s == "|z| = 0.995"), "{t:?}");
    for (l, _) in &eigs {
        assert!(t.contains(l));
    }
    let pix = raster(&out, 2.0);
    assert!(ink(&pix, &svg::series_color(0, 3)) > 20);

    // Spread eigenvalues: one panel, every marker once plus its legend sample.
    let spread = [
        Complex::new(0.9, 0.3),
        Complex::new(0.9, -0.3),
        Complex::new(-0.5, 0.0),
        Complex::new(0.1, 0.0),
    ];
    let out = svg::eigenvalue_map(&[("K", &spread)], None, None);
    let doc = parse(&out);
    assert_eq!(texts(&doc).iter().filter(|s| *s == "Re").count(), 1);
    assert_eq!(stroked(&doc, &svg::series_color(0, 1)), spread.len() + 1);
    // Sized to content: about PlotSize::eigenvalue_map() without the detail panel.
    let h: i64 = doc.root_element().attribute("height").unwrap().parse().unwrap();
    assert!((h - svg::PlotSize::eigenvalue_map().height as i64).abs() <= 8, "{h}");
    // Equal aspect: the disk's frame is square.
    let frames: Vec<(f64, f64)> = doc
        .descendants()
        .filter(|n| n.has_tag_name("polyline") && n.attribute("stroke") == Some("#262626"))
        .filter_map(|n| {
            let pts: Vec<(f64, f64)> = n
                .attribute("points")?
                .split_whitespace()
                .map(|p| p.split_once(',').unwrap())
                .map(|(x, y)| (x.parse().unwrap(), y.parse().unwrap()))
                .collect();
            (pts.len() == 5).then(|| (pts[1].0 - pts[0].0, pts[2].1 - pts[1].1))
        })
        .collect();
    assert_eq!(frames.len(), 1, "{frames:?}");
    assert!((frames[0].0 - frames[0].1).abs() <= 1.0, "{frames:?}");
}

#[test]
fn sweep_figure_has_loci_radius_margin_and_bounds() {
    let alphas: Vec<f64> = (1..=12).map(|i| i as f64 * 0.0025).collect();
    let eig: Vec<Vec<f64>> = alphas
        .iter()
        .map(|a| (0..4).map(|j| 1.0 - 2.0 * a * (1.0 + 3.0 * j as f64)).collect())
        .collect();
    let rho: Vec<f64> = eig
        .iter()
        .map(|e| e.iter().fold(0.0f64, |m, v| m.max(v.abs())))
        .collect();
    let bound: Vec<f64> = alphas.iter().map(|_| 1.0 / 7.0).collect();
    let out = svg::sweep_figure(&alphas, &eig, &rho, &bound, Some(0.99f64.sqrt()), None);
    save("sweep", &out);
    let doc = parse(&out);
    // Colours 0, 1, 2 of 3: four loci, ρ and the margin; each line + markers + legend sample.
    assert_eq!(stroked(&doc, &svg::series_color(0, 3)), 4 + 1);
    assert_eq!(stroked(&doc, &svg::series_color(1, 3)), 1 + 1);
    assert_eq!(stroked(&doc, &svg::series_color(2, 3)), 1 + 1);
    let filled = |c: &str| {
        doc.descendants()
            .filter(|n| n.has_tag_name("circle") && n.attribute("fill") == Some(c))
            .count()
    };
    assert_eq!(filled(&svg::series_color(0, 3)), 4 * alphas.len());
    let t = texts(&doc);
    for want in ["eigenvalues of A+BK", "ρ(A+BK)", "α·ρ(ΣP)", "√λ = 0.995", "α"] {
        assert!(t.iter().any(|s| s == want), "{want}: {t:?}");
    }
    let pix = raster(&out, 2.0);
    assert!(ink(&pix, &svg::series_color(1, 3)) > 50);
}

#[test]
fn price_figure_has_both_ratios_and_the_lqr_line_with_gaps() {
    let lambdas = [0.5, 0.7, 0.9, 0.95, 0.99, 0.999];
    let price = [f64::NAN, 277.7, 4.14, 1.82, 1.2165, 1.25];
    let bound = [f64::NAN, 6153.0, 47.2, 15.4, 6.65, 6.57];
    let out = svg::price_figure(&lambdas, &price, &bound, None);
    save("price", &out);
    let doc = parse(&out);
    // Colours 0 and 1 of 2: one line per panel plus its legend sample.
    assert_eq!(stroked(&doc, &svg::series_color(0, 2)), 1 + 1);
    assert_eq!(stroked(&doc, &svg::series_color(1, 2)), 1 + 1);
    let filled = |c: &str| {
        doc.descendants()
            .filter(|n| n.has_tag_name("circle") && n.attribute("fill") == Some(c))
            .count()
    };
    // A marker per finite point: the λ = 0.5 gap has none.
    assert_eq!(filled(&svg::series_color(0, 2)), 5);
    let t = texts(&doc);
    for want in ["LQR (the same weights) = 1", "true cost / LQR", "bound / LQR", "λ"] {
        assert!(t.iter().any(|s| s == want), "{want}: {t:?}");
    }
    assert!(ink(&raster(&out, 2.0), &svg::series_color(1, 2)) > 50);
}

#[test]
fn degenerate_inputs_still_give_valid_figures() {
    let p = bundled();
    let meta = PlantMeta::from(&p);
    // Each figure parses; with NGDCTL_FIGURE_DIR set it is also written there.
    let valid = |name: &str, out: String| {
        save(name, &out);
        parse(&out);
    };
    // No series, a constant trajectory, NaNs, and a tiny custom size.
    valid(
        "degenerate_no_series",
        svg::trajectory_figure(&meta, &[], None, Some(PlotSize::MIN)),
    );
    let flat = Trajectory {
        sample_time: 0.01,
        states: DMatrix::zeros(11, 4),
        inputs: DMatrix::from_element(11, 1, f64::NAN),
    };
    valid(
        "degenerate_flat",
        svg::trajectory_figure(&meta, &[("flat", &flat)], None, None),
    );
    valid("degenerate_no_eigenvalues", svg::eigenvalue_map(&[], None, None));
    valid(
        "degenerate_unstable_eigenvalues",
        svg::eigenvalue_map(
            &[("unstable", &[Complex::new(1.7, 0.4), Complex::new(f64::NAN, 0.0)])],
            Some(0.9),
            Some("400x300".parse().unwrap()),
        ),
    );
    valid(
        "degenerate_empty_sweep",
        svg::sweep_figure(&[], &[], &[], &[], None, None),
    );
    valid(
        "degenerate_one_point_sweep",
        svg::sweep_figure(&[0.01], &[vec![0.9, f64::NAN]], &[0.9], &[0.0], Some(0.995), None),
    );
    // Labels are escaped text.
    let out = svg::trajectory_figure(&meta, &[("K<1 & R>\"0\"", &flat)], None, None);
    assert!(texts(&parse(&out)).iter().any(|s| s == "K<1 & R>\"0\""));
    // Many series get distinct colours.
    let colors: std::collections::HashSet<String> = (0..12).map(|i| svg::series_color(i, 12)).collect();
    assert_eq!(colors.len(), 12);
}

#[test]
fn small_values_use_a_common_exponent_and_text_is_svg_text() {
    let p = bundled();
    let tr = trajectories(&p);
    let mut small = tr[0].2.clone();
    small.states *= 1e-4;
    small.inputs *= 1e-4;
    let out = svg::trajectory_figure(&PlantMeta::from(&p), &[("small", &small)], None, None);
    save("small_values", &out);
    let doc = parse(&out);
    let t = texts(&doc);
    assert!(t.iter().any(|s| s.contains("×10⁻")), "{t:?}");
    // Tick labels are short: no long decimal expansions.
    assert!(t.iter().all(|s| s.chars().count() < 40), "{t:?}");
    assert!(t.iter().all(|s| !s.contains("0000")), "{t:?}");
}

/// The y-axis tick labels of a stacked figure, per panel from the top: (value, y) in the
/// SVG's internal units. A panel's labels go down in value as y grows; the next panel starts
/// where the value jumps up again.
fn y_ticks_per_panel(doc: &roxmltree::Document) -> Vec<Vec<(f64, f64)>> {
    let mut ticks: Vec<(f64, f64)> = doc
        .descendants()
        .filter(|n| n.has_tag_name("text") && n.attribute("text-anchor") == Some("end"))
        .filter_map(|n| {
            let v = n.text()?.trim().replace('\u{2212}', "-").parse::<f64>().ok()?;
            Some((v, n.attribute("y")?.parse::<f64>().ok()?))
        })
        .collect();
    ticks.sort_by(|a, b| a.1.total_cmp(&b.1));
    let mut panels: Vec<Vec<(f64, f64)>> = Vec::new();
    for t in ticks {
        match panels.last_mut() {
            Some(p) if p.last().is_some_and(|l| t.0 < l.0) => p.push(t),
            _ => panels.push(vec![t]),
        }
    }
    panels
}

/// The pixel row of `value` on a panel's y axis, by the straight line through its ticks.
fn y_of(ticks: &[(f64, f64)], value: f64) -> f64 {
    let (a, b) = (ticks[0], ticks[ticks.len() - 1]);
    a.1 + (value - a.0) * (b.1 - a.1) / (b.0 - a.0)
}

/// The y of every horizontal dashed polyline wider than `min_width` (internal units): the
/// limit lines, not the legend sample.
fn dashed_rows(doc: &roxmltree::Document, min_width: f64) -> Vec<f64> {
    doc.descendants()
        .filter(|n| n.has_tag_name("polyline") && n.attribute("stroke-dasharray").is_some())
        .filter_map(|n| {
            let pts: Vec<(f64, f64)> = n
                .attribute("points")?
                .split_whitespace()
                .filter_map(|p| p.split_once(',').map(|(x, y)| (x.parse().unwrap(), y.parse().unwrap())))
                .collect();
            let (first, last) = (pts.first()?, pts.last()?);
            (pts.len() == 2 && first.1 == last.1 && last.0 - first.0 > min_width).then_some(first.1)
        })
        .collect()
}

#[test]
fn finite_limits_are_dashed_lines_at_plus_minus_the_limit() {
    let mut p = bundled();
    p.limits.inputs = vec![10.0];
    p.limits.states = vec![f64::INFINITY, 0.12, f64::INFINITY, f64::INFINITY];
    let tr = trajectories(&p);
    let series: Vec<(&str, &Trajectory)> = tr.iter().map(|(l, _, t)| (l.as_str(), t)).collect();
    let out = svg::trajectory_figure(&PlantMeta::from(&p), &series, None, None);
    save("trajectory_limits", &out);
    let doc = parse(&out);
    let panels = y_ticks_per_panel(&doc);
    assert_eq!(panels.len(), 5, "{panels:?}");
    assert!(texts(&doc).iter().any(|s| s == "limit"), "legend entry");
    // Half the plot width at least: the legend sample is 16 px (64 internal units) wide.
    let mut rows = dashed_rows(&doc, 400.0);
    rows.sort_by(f64::total_cmp);
    // ±0.12 rad on delta (panel 1), ±10 V on u (panel 4), nothing elsewhere; to 1.5 internal
    // units (3/8 px: plotters rounds both the line and the tick to whole units).
    let want = [
        y_of(&panels[1], 0.12),
        y_of(&panels[1], -0.12),
        y_of(&panels[4], 10.0),
        y_of(&panels[4], -10.0),
    ];
    assert_eq!(rows.len(), want.len(), "{rows:?}");
    for (got, want) in rows.iter().zip(want) {
        assert!((got - want).abs() <= 1.5, "dashed line at y = {got}, limit at {want}");
    }
}

#[test]
fn without_finite_limits_there_are_no_limit_lines() {
    let mut p = bundled();
    p.limits.inputs = vec![f64::INFINITY];
    let tr = trajectories(&p);
    let series: Vec<(&str, &Trajectory)> = tr.iter().map(|(l, _, t)| (l.as_str(), t)).collect();
    let out = svg::trajectory_figure(&PlantMeta::from(&p), &series, None, None);
    let doc = parse(&out);
    assert!(dashed_rows(&doc, 0.0).is_empty());
    assert!(!out.contains("stroke-dasharray"));
    assert!(!texts(&doc).iter().any(|s| s == "limit"));
}

#[test]
fn tracking_figure_draws_the_reference_the_estimate_and_the_limits() {
    use ngdctl::controller::{EstimatorForm, Realisation, Tracking};
    let mut p = bundled();
    p.limits.inputs = vec![1.0];
    let (_, k) = designs(&p).remove(1);
    let kal = ngdctl::kalman::design(&p).unwrap();
    let tracking = Tracking {
        outputs: vec![0],
        integral: None,
        feedforward: Some(
            ngdctl::tracking::feedforward(
                &p.a,
                &p.b,
                &k,
                &ngdctl::tracking::tracking(&p, &[0], false).unwrap(),
                "t",
            )
            .unwrap(),
        ),
    };
    let r = Realisation::new(&p, &kal, &k, &tracking, EstimatorForm::Current).unwrap();
    let refs = DMatrix::from_fn(301, 1, |i, _| if i < 150 { 0.5 } else { -0.5 });
    let run = ngdctl::closed_loop::simulate(&p, &r, &refs, Some(1)).unwrap();
    let names = vec!["theta".to_string()];
    let units = vec!["rad".to_string()];
    let tm = svg::TrackedMeta {
        names: &names,
        units: &units,
    };
    let out = svg::tracking_figure(&PlantMeta::from(&p), tm, &run, None);
    save("tracking", &out);
    let doc = parse(&out);
    // Panels: theta tracked, 4 states, 1 input; each series also has its legend sample.
    assert_eq!(
        stroked(&doc, &svg::series_color(0, 2)),
        6 + 1,
        "true outputs, states, applied input"
    );
    assert_eq!(
        stroked(&doc, &svg::series_color(1, 2)),
        4 + 1 + 1,
        "estimates and the command"
    );
    let t = texts(&doc);
    for label in ["reference", "input limit", "estimate; commanded input"] {
        assert!(t.iter().any(|s| s == label), "{label} in {t:?}");
    }
}

/// The Nyquist figure of the bundled plant's LQR loops: one panel per loop with the curve and
/// the exclusion disk, and the curve (sampled densely) never inside the disk its disk margin
/// excludes, while touching it: the nearest sample is within 1e-3 of the boundary (the grid,
/// not the refined peak frequency, sets how close).
#[test]
fn nyquist_figure_has_the_curve_outside_the_disk_margins_disk() {
    let p = bundled();
    for (label, k) in designs(&p) {
        let m = ngdctl::margins::analyse(&p.a, &p.b, &k, p.sample_time, &p.inputs).unwrap();
        let curves = ngdctl::margins::nyquist(&p.a, &p.b, &k, p.sample_time, &p.inputs).unwrap();
        assert_eq!(curves.len(), 1);
        let alpha = m.loops[0].disk.alpha;
        let (c, r) = ngdctl::margins::exclusion_disk(alpha).unwrap();
        // The disk's real intercepts are −1/γ for the guaranteed gains γ of the disk margin.
        let gu = m.loops[0].disk.gain_upper.unwrap();
        assert!(
            (c - r + gu).abs() < 1e-12 && (c + r + 1.0 / gu).abs() < 1e-12,
            "{label}"
        );
        let gap = curves[0]
            .points
            .iter()
            .filter(|z| z.re.is_finite())
            .map(|z| (z - Complex::new(c, 0.0)).norm() - r)
            .fold(f64::INFINITY, f64::min);
        assert!(gap > -1e-9 && gap < 1e-3, "{label}: alpha {alpha}, nearest gap {gap}");
        let out = svg::nyquist_figure(
            &[svg::NyquistLoop {
                input: &curves[0].input,
                points: &curves[0].points,
                disk: Some((c, r)),
                alpha,
            }],
            None,
        );
        save(&format!("nyquist_{}", label.replace([' ', '='], "")), &out);
        let doc = parse(&out);
        // The curve (pieces inside the window: at least one path) and the disk, plus their
        // legend samples.
        assert!(stroked(&doc, &svg::series_color(0, 2)) >= 2, "{label}");
        assert_eq!(stroked(&doc, &svg::series_color(1, 2)), 1 + 1, "{label}");
        let t = texts(&doc);
        assert!(
            t.iter().any(|s| s == "Re L") && t.iter().any(|s| s.contains("disk margin")),
            "{t:?}"
        );
        assert!(ink(&raster(&out, 2.0), &svg::series_color(0, 2)) > 50);
    }
}
