//! SVG figures: closed-loop trajectories (the paper's Figures 2 and 3), closed-loop eigenvalues
//! on the unit disk, and α sweeps. Pure functions: each returns the SVG document as a `String`
//! and writes nothing; the commands put it into their [`FileSet`](super::FileSet).
//!
//! Drawn with plotters' SVG backend. Text is real SVG `<text>` with a generic font-family
//! list (`Helvetica, Arial, sans-serif`): the viewer's fonts render it, so nothing here needs
//! a font file, system fonts or font metrics. Plotters is built without its `ttf`/`ab_glyph`
//! features and uses its built-in width estimate; the layout (label columns, legend rows,
//! tick spacing) uses this module's own conservative estimate of a sans-serif text width, so
//! tick labels keep a gap between them whatever common sans-serif font draws them.
//!
//! Sizes are CSS pixels at 96 dpi ([`PlotSize`]); the default width is one paper column,
//! 3.5 in = 336 px, with 8 pt axis labels and 7 pt tick labels at that size. Internally
//! everything is drawn at [`OVERSAMPLE`]× resolution inside a `viewBox`, so lines are placed to
//! a quarter pixel although plotters works in integer coordinates.

use crate::sim::Trajectory;
use nalgebra::Complex;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::fmt;
use std::ops::Range;
use std::str::FromStr;

mod axis;
mod eigenvalues;
mod legend;
mod nyquist;
mod panels;
mod price;
mod sweep;
mod tracking;
mod trajectories;

pub use eigenvalues::eigenvalue_map;
pub use nyquist::{nyquist_figure, NyquistLoop};
pub use price::price_figure;
pub use sweep::sweep_figure;
pub use tracking::{tracking_figure, TrackedMeta};
pub use trajectories::trajectory_figure;

use axis::*;
use legend::*;
use panels::*;

/// CSS pixels per inch: SVG user units are CSS pixels.
pub const DPI: f64 = 96.0;

/// One paper column, 3.5 in at 96 dpi.
pub const COLUMN_WIDTH: u32 = 336;

/// Internal drawing resolution per output pixel (the SVG's viewBox is this much larger).
pub const OVERSAMPLE: u32 = 4;

/// The colours of the series, in order (Okabe–Ito's colour-blind-safe set, with Tol's indigo
/// and olive instead of black and yellow); more series than this get evenly spaced hues.
pub const PALETTE: [&str; 8] = [
    "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#332288", "#999933",
];

const S: f64 = OVERSAMPLE as f64;

const FAMILY: &str = "Helvetica, Arial, sans-serif";

/// Font sizes in output pixels: 7 pt ticks, 8 pt labels and legend.
const TICK_PX: f64 = 9.33;

const LABEL_PX: f64 = 10.67;

const LEGEND_PX: f64 = 10.0;

/// Conservative average advance of a sans-serif glyph, in em (DejaVu Sans digits are 0.636,
/// Helvetica's 0.556).
const EM_ADVANCE: f64 = 0.62;

const TICK_LEN: f64 = 3.0;

const SERIES_WIDTH: f64 = 1.4;

const TEXT: RGBColor = RGBColor(0, 0, 0);

const TICK_TEXT: RGBColor = RGBColor(0x26, 0x26, 0x26);

const AXIS: RGBColor = RGBColor(0x26, 0x26, 0x26);

const GRID: RGBColor = RGBColor(0xDD, 0xDD, 0xDD);

const REFERENCE: RGBColor = RGBColor(0x44, 0x44, 0x44);

const BAND_LEGEND: RGBColor = RGBColor(0x88, 0x88, 0x88);

/// Placeholder stroke colours that [`finish`] turns into dashed and dotted grey strokes
/// (plotters' SVG backend has no dash attribute; its dashed element would write one
/// polyline per dash).
const DASHED: RGBColor = RGBColor(0x01, 0x02, 0x03);

const DOTTED: RGBColor = RGBColor(0x01, 0x02, 0x04);

const DASHED_SVG: (&str, &str) = ("#010203", "#555555");

const DOTTED_SVG: (&str, &str) = ("#010204", "#222222");

/// Figure size in CSS pixels (1/96 in). Parsed from `WxH`, e.g. `672x900`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlotSize {
    /// Width in CSS pixels.
    pub width: u32,
    /// Height in CSS pixels.
    pub height: u32,
}

impl PlotSize {
    /// Smallest accepted size: below it labels no longer fit.
    pub const MIN: PlotSize = PlotSize {
        width: 200,
        height: 150,
    };
    /// Largest accepted size per side.
    pub const MAX_SIDE: u32 = 20_000;

    /// Trajectory figure default: one column wide (3.5 in), 0.95 in per panel plus the legend
    /// and the time axis (5 panels: 336 × 546 px = 3.5 × 5.7 in).
    pub fn trajectory(panels: usize) -> PlotSize {
        PlotSize {
            width: COLUMN_WIDTH,
            height: (66 + 96 * panels.max(1)) as u32,
        }
    }
    /// Eigenvalue map without a detail panel: one column wide, the square disk under a
    /// one-row legend (3.5 × 3.5 in). Given no size, [`eigenvalue_map`] is one column wide and
    /// as tall as its content (about 3.5 × 5 in with the detail panel and a two-row legend).
    pub fn eigenvalue_map() -> PlotSize {
        PlotSize {
            width: COLUMN_WIDTH,
            height: 337,
        }
    }
    /// Sweep figure default: one column wide, two 1.4 in panels (3.5 × 3.6 in).
    pub fn sweep() -> PlotSize {
        PlotSize {
            width: COLUMN_WIDTH,
            height: 346,
        }
    }
    /// Width in inches at 96 dpi.
    pub fn inches(&self) -> (f64, f64) {
        (self.width as f64 / DPI, self.height as f64 / DPI)
    }
}

impl fmt::Display for PlotSize {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}x{}", self.width, self.height)
    }
}

impl FromStr for PlotSize {
    type Err = String;
    /// `WxH` in pixels (96 dpi), each at least [`PlotSize::MIN`] and at most
    /// [`PlotSize::MAX_SIDE`]; `X` and `×` are accepted for `x`.
    fn from_str(s: &str) -> Result<Self, String> {
        let t = s.trim();
        let (w, h) = t
            .split_once(['x', 'X', '×'])
            .ok_or_else(|| format!("expected WIDTHxHEIGHT in pixels at 96 dpi (e.g. 336x546), got {s:?}"))?;
        let side = |v: &str, what: &str, min: u32| -> Result<u32, String> {
            let n: u32 = v
                .trim()
                .parse()
                .map_err(|_| format!("{what} must be a whole number of pixels, got {:?}", v.trim()))?;
            if n < min || n > PlotSize::MAX_SIDE {
                return Err(format!(
                    "{what} must be between {min} and {} pixels, got {n}",
                    PlotSize::MAX_SIDE
                ));
            }
            Ok(n)
        };
        Ok(PlotSize {
            width: side(w, "width", Self::MIN.width)?,
            height: side(h, "height", Self::MIN.height)?,
        })
    }
}

/// Names, units and limits of the plant's states and inputs (the panel labels and limit lines).
#[derive(Debug, Clone, Copy)]
pub struct PlantMeta<'a> {
    /// State names.
    pub states: &'a [String],
    /// One unit per state (empty for none).
    pub state_units: &'a [String],
    /// Input names.
    pub inputs: &'a [String],
    /// One unit per input.
    pub input_units: &'a [String],
    /// ū_i per input (+∞: unlimited), drawn as dashed lines at ±ū_i when finite.
    pub input_limits: &'a [f64],
    /// x̄_j per state (+∞: unlimited), drawn as dashed lines at ±x̄_j when finite.
    pub state_limits: &'a [f64],
}

impl<'a> From<&'a crate::plant::Plant> for PlantMeta<'a> {
    fn from(p: &'a crate::plant::Plant) -> Self {
        PlantMeta {
            states: &p.states,
            state_units: &p.state_units,
            inputs: &p.inputs,
            input_units: &p.input_units,
            input_limits: &p.limits.inputs,
            state_limits: &p.limits.states,
        }
    }
}

/// The colour of series `i` of `count` as `#RRGGBB` (the same colour in every panel).
pub fn series_color(i: usize, count: usize) -> String {
    let c = color(i, count);
    format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
}

fn color(i: usize, count: usize) -> RGBColor {
    if count <= PALETTE.len() {
        let h = PALETTE[i % PALETTE.len()];
        let v = |k: usize| u8::from_str_radix(&h[k..k + 2], 16).unwrap_or(0);
        RGBColor(v(1), v(3), v(5))
    } else {
        // Evenly spaced hues, alternating lightness so neighbours differ.
        let hue = i as f64 / count as f64;
        let light = if i % 2 == 0 { 0.40 } else { 0.55 };
        hsl_to_rgb(hue, 0.75, light)
    }
}

fn hsl_to_rgb(h: f64, s: f64, l: f64) -> RGBColor {
    let c = (1.0 - (2.0 * l - 1.0).abs()) * s;
    let hp = h * 6.0;
    let x = c * (1.0 - (hp % 2.0 - 1.0).abs());
    let (r, g, b) = match hp as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = l - c / 2.0;
    let q = |v: f64| ((v + m) * 255.0).round().clamp(0.0, 255.0) as u8;
    RGBColor(q(r), q(g), q(b))
}

// ---------------------------------------------------------------------------------------
// Rendering

/// The drawing area of a figure: plotters' SVG backend writing into a string.
type Page<'b> = DrawingArea<SVGBackend<'b>, Shift>;

/// What drawing on a [`Page`] returns.
type Drawn = Result<(), DrawingAreaErrorKind<std::io::Error>>;

/// The SVG document of a figure of `size`: a white page, what `content` draws on it, the
/// `legend` in the rows of `layout` at the top, then [`finish`].
fn render(
    size: PlotSize,
    legend: &[LegendEntry],
    layout: &LegendLayout,
    content: impl FnOnce(&Page) -> Drawn,
) -> String {
    let mut buf = String::new();
    {
        let root =
            SVGBackend::with_string(&mut buf, (size.width * OVERSAMPLE, size.height * OVERSAMPLE)).into_drawing_area();
        let drawn = root
            .fill(&WHITE)
            .and_then(|()| content(&root))
            .and_then(|()| draw_legend(&root, legend, layout, 4.0))
            .and_then(|()| root.present());
        drawn.expect("drawing into an in-memory SVG cannot fail");
    }
    finish(buf, size)
}

/// Post-processing of plotters' output: the root element gets the output size (keeping the
/// oversampled viewBox), placeholder colours become dashed/dotted strokes, polylines get
/// round joins, text loses the newlines around it, and font sizes are rounded.
fn finish(svg: String, size: PlotSize) -> String {
    let (iw, ih) = (size.width * OVERSAMPLE, size.height * OVERSAMPLE);
    let mut s = svg.replacen(
        &format!("<svg width=\"{iw}\" height=\"{ih}\""),
        &format!("<svg width=\"{}\" height=\"{}\"", size.width, size.height),
        1,
    );
    s = s.replace(
        &format!("stroke=\"{}\"", DASHED_SVG.0),
        &format!("stroke=\"{}\" stroke-dasharray=\"{},{}\"", DASHED_SVG.1, u(4.0), u(2.5)),
    );
    s = s.replace(
        &format!("stroke=\"{}\"", DOTTED_SVG.0),
        &format!("stroke=\"{}\" stroke-dasharray=\"{},{}\"", DOTTED_SVG.1, u(1.0), u(1.8)),
    );
    s = s.replace(
        "<polyline fill=\"none\"",
        "<polyline fill=\"none\" stroke-linejoin=\"round\"",
    );
    // Plotters puts each text between newlines; whitespace there would shift anchored text.
    s = s.replace("\n</text>", "</text>");
    let s = strip_after_text_open(&s);
    round_font_sizes(&s)
}

fn strip_after_text_open(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(i) = rest.find("<text ") {
        let Some(close) = rest[i..].find('>') else {
            break;
        };
        let end = i + close + 1;
        out.push_str(&rest[..end]);
        rest = rest[end..].strip_prefix('\n').unwrap_or(&rest[end..]);
    }
    out.push_str(rest);
    out
}

fn round_font_sizes(s: &str) -> String {
    const KEY: &str = "font-size=\"";
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(i) = rest.find(KEY) {
        out.push_str(&rest[..i + KEY.len()]);
        rest = &rest[i + KEY.len()..];
        let end = rest.find('"').unwrap_or(rest.len());
        match rest[..end].parse::<f64>() {
            Ok(v) => out.push_str(&crate::format::short((v * 100.0).round() / 100.0)),
            Err(_) => out.push_str(&rest[..end]),
        }
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plot_size_parses_and_rejects() {
        assert_eq!(
            "672x900".parse::<PlotSize>().unwrap(),
            PlotSize {
                width: 672,
                height: 900
            }
        );
        assert_eq!(
            " 400 X 300 ".parse::<PlotSize>().unwrap(),
            PlotSize {
                width: 400,
                height: 300
            }
        );
        assert_eq!("400×300".parse::<PlotSize>().unwrap().to_string(), "400x300");
        for bad in [
            "",
            "400",
            "x300",
            "400x",
            "4.5x300",
            "-400x300",
            "100x300",
            "400x100",
            "99999x300",
        ] {
            assert!(bad.parse::<PlotSize>().is_err(), "{bad:?}");
        }
        assert_eq!(PlotSize::trajectory(5).inches().0, 3.5);
    }

    #[test]
    fn ticks_are_nice_and_fit() {
        let t = fit_ticks(0.0, 5.0, 260.0, Axis::X);
        assert_eq!(t.values, vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
        let t = fit_ticks(-0.013, 0.104, 70.0, Axis::Y);
        assert!(t.values.len() >= 2 && t.values.len() <= 4, "{:?}", t);
        assert!(t.values.iter().all(|v| (-0.013..=0.104).contains(v)));
        // Labels of any chosen x ticks never overlap by the width estimate.
        for (lo, hi, w) in [
            (0.0, 5.0, 120.0),
            (0.0, 0.003, 200.0),
            (-12345.0, 98765.0, 150.0),
            (0.001, 0.03, 260.0),
        ] {
            let t = fit_ticks(lo, hi, w, Axis::X);
            let f = TickFormat::new(&t.values, t.step);
            let widest = t
                .values
                .iter()
                .map(|v| text_width(&f.format(*v), TICK_PX))
                .fold(0.0, f64::max);
            assert!(
                t.step / (hi - lo) * w >= widest + 10.0 || t.values.len() <= 2,
                "{lo} {hi} {w} {:?}",
                t
            );
        }
    }

    #[test]
    fn small_numbers_get_a_common_exponent() {
        let f = TickFormat::new(&[0.0, 0.002, 0.004], 0.002);
        assert_eq!((f.exp, f.decimals), (-3, 0));
        assert_eq!(f.format(0.004), "4");
        assert_eq!(f.suffix(), "×10⁻³");
        let f = TickFormat::new(&[-0.05, 0.0, 0.05, 0.1], 0.05);
        assert_eq!(f.exp, 0);
        assert_eq!(f.format(-0.05), "\u{2212}0.05");
        assert_eq!(f.format(-1e-17), "0.00");
        let f = TickFormat::new(&[0.0, 20000.0, 40000.0], 20000.0);
        assert_eq!((f.exp, f.format(40000.0)), (4, "4".to_string()));
        assert_eq!(TickFormat::new(&[0.0, 0.5, 1.0], 0.5).format(0.5), "0.5");
    }

    #[test]
    fn ranges_and_helpers() {
        assert_eq!(pad_range(0.0, 0.0), (-1.0, 1.0));
        assert_eq!(pad_range(2.0, 2.0), (1.8, 2.2));
        assert_eq!(pad_range(f64::INFINITY, f64::NEG_INFINITY), (-1.0, 1.0));
        assert_eq!(
            finite_runs(&[(0.0, 1.0), (1.0, f64::NAN), (2.0, 1.0), (3.0, 2.0)]).len(),
            2
        );
        let pts: Vec<(f64, f64)> = (0..100_000).map(|k| (k as f64, (k as f64 * 0.01).sin())).collect();
        let d = decimate(&pts, 300.0);
        assert!(d.len() <= 1300 && d.len() > 300, "{}", d.len());
        assert_eq!(d.first(), pts.first());
        assert_eq!(d.last(), pts.last());
        assert_eq!(crate::format::short(0.99f64.sqrt()), "0.995");
        assert_eq!(series_color(0, 3), "#0072B2");
        assert_eq!(series_color(9, 12).len(), 7);
    }
}
