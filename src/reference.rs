//! Reference signals r[k] for tracked outputs, sampled at t = k·Ts (docs/cli.md,
//! "ngdctl controller"): a spec per output or a CSV file.
//!
//! ```text
//! spec  := kind ":" OUTPUT ("," key "=" value)*  |  "@" PATH
//! kind  := "square" | "step" | "sine"
//! key   := "amplitude" | "period" | "offset" | "start"
//! value := number [unit]        unit: the output's own unit, "deg" (for a rad output), "s", "ms"
//! ```
//!
//! - square: r = offset + A while ⌊(t − start)/(P/2)⌋ is even, offset − A while odd (it starts
//!   high), offset before `start`; `amplitude` and `period` required.
//! - step: r = offset before `start`, offset + A from `start` on; `amplitude` required.
//! - sine: r = offset + A sin(2π (t − start)/P) from `start` on, offset before.
//!
//! A CSV has a header `k` or `t` then one column per tracked output (named as in the plant's
//! `outputs`), one row per sample from k = 0 (t = k·Ts to 1e-9 s), at least as many rows
//! as the simulation has samples (further rows are not used). Every problem is a usage
//! error naming the spec or the file, the column and the row.

use crate::error::{Error, Result};
use nalgebra::DMatrix;

/// The reference of one tracked output, or a file with several.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    /// A generated signal for one output.
    Signal(Signal),
    /// `@PATH`: a CSV of sampled references.
    File(String),
}

/// A generated reference of one output.
#[derive(Debug, Clone, PartialEq)]
pub struct Signal {
    /// The spec as given (for messages).
    pub text: String,
    /// Square, step or sine.
    pub kind: Kind,
    /// The output's name.
    pub output: String,
    /// A, in the output's unit after [`Signal::resolve`] (degrees converted to radians).
    pub amplitude: Value,
    /// P in seconds (square and sine).
    pub period: Option<f64>,
    /// The level around which it moves, in the output's unit.
    pub offset: Value,
    /// t at which the signal starts, seconds.
    pub start: f64,
}

/// The shape of a [`Signal`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// ± A about the offset, half a period each.
    Square,
    /// offset, then offset + A.
    Step,
    /// offset + A sin(2π t / P).
    Sine,
}

/// A number with the unit it was given in: `deg` or none (the output's own unit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Value {
    /// The number as written.
    pub number: f64,
    /// Whether it was given in degrees (`30deg`).
    pub degrees: bool,
}

/// The references of the tracked outputs: `values` is (N + 1)×t, column j for output
/// `outputs[j]` (an index into the measured outputs).
#[derive(Debug, Clone)]
pub struct Reference {
    /// Indices of the tracked outputs, in the order given.
    pub outputs: Vec<usize>,
    /// r[k] per row k = 0..=N, in the outputs' units.
    pub values: DMatrix<f64>,
    /// The specs as given, one per output (a file's columns share `@PATH`).
    pub specs: Vec<String>,
}

/// Parses one `--reference` value (the syntax only; output names and units are checked by
/// [`sample`]).
pub fn parse(text: &str) -> Result<Source> {
    let err = |p: String| Error::Usage(format!("--reference \"{text}\": {p}"));
    let t = text.trim();
    if let Some(path) = t.strip_prefix('@') {
        return if path.is_empty() {
            Err(err("@ needs a file path".into()))
        } else {
            Ok(Source::File(path.to_string()))
        };
    }
    let (kind, rest) = t
        .split_once(':')
        .ok_or_else(|| err("expected KIND:OUTPUT,key=value,... (KIND square, step or sine) or @FILE.csv".into()))?;
    let kind = match kind.trim().to_ascii_lowercase().as_str() {
        "square" => Kind::Square,
        "step" => Kind::Step,
        "sine" => Kind::Sine,
        other => return Err(err(format!("unknown kind {other:?} (square, step or sine)"))),
    };
    let mut items = rest.split(',');
    let output = items.next().unwrap_or("").trim().to_string();
    if output.is_empty() || output.contains('=') {
        return Err(err(
            "the output name comes first, after the kind (square:theta,...)".into()
        ));
    }
    let mut sig = Signal {
        text: text.to_string(),
        kind,
        output,
        amplitude: Value {
            number: f64::NAN,
            degrees: false,
        },
        period: None,
        offset: Value {
            number: 0.0,
            degrees: false,
        },
        start: 0.0,
    };
    for item in items {
        let (key, value) = item
            .split_once('=')
            .ok_or_else(|| err(format!("expected key=value, found {:?}", item.trim())))?;
        match key.trim().to_ascii_lowercase().as_str() {
            "amplitude" => sig.amplitude = level(value).map_err(|p| err(format!("amplitude: {p}")))?,
            "offset" => sig.offset = level(value).map_err(|p| err(format!("offset: {p}")))?,
            "period" => sig.period = Some(seconds(value).map_err(|p| err(format!("period: {p}")))?),
            "start" => sig.start = seconds(value).map_err(|p| err(format!("start: {p}")))?,
            other => return Err(err(format!("unknown key {other:?} (amplitude, period, offset, start)"))),
        }
    }
    if sig.amplitude.number.is_nan() {
        return Err(err("amplitude= is required".into()));
    }
    match (kind, sig.period) {
        (Kind::Square | Kind::Sine, None) => Err(err("period= is required for square and sine".into())),
        (Kind::Square | Kind::Sine, Some(p)) if p <= 0.0 => Err(err(format!("period: must be > 0, got {p}"))),
        (Kind::Step, Some(_)) => Err(err("period= does not apply to a step".into())),
        _ if sig.start < 0.0 => Err(err(format!("start: must be >= 0 s, got {}", sig.start))),
        _ => Ok(Source::Signal(sig)),
    }
}

/// `30`, `30deg`, `-0.5`: a finite number, optionally in degrees.
fn level(s: &str) -> std::result::Result<Value, String> {
    let t = s.trim();
    let (num, degrees) = match t.strip_suffix("deg") {
        Some(n) => (n, true),
        None => (t.strip_suffix("rad").unwrap_or(t), false),
    };
    finite(num).map(|number| Value { number, degrees })
}

/// `2`, `2s`, `500ms`: a finite number of seconds.
fn seconds(s: &str) -> std::result::Result<f64, String> {
    let t = s.trim();
    if let Some(n) = t.strip_suffix("ms") {
        return finite(n).map(|x| x / 1000.0);
    }
    finite(t.strip_suffix('s').unwrap_or(t))
}

fn finite(s: &str) -> std::result::Result<f64, String> {
    s.trim()
        .parse::<f64>()
        .ok()
        .filter(|x| x.is_finite())
        .ok_or_else(|| format!("expected a finite number, found {:?}", s.trim()))
}

impl Value {
    /// The number in the output's unit: degrees are converted when the unit is `rad`;
    /// otherwise `deg` is an error.
    fn resolve(self, unit: &str) -> std::result::Result<f64, String> {
        match (self.degrees, unit) {
            (false, _) => Ok(self.number),
            (true, "rad") => Ok(self.number.to_radians()),
            (true, u) => Err(format!("given in deg, but the output's unit is {u:?}, not \"rad\"")),
        }
    }
}

impl Signal {
    /// r at time t (seconds), with A and the offset already in the output's unit.
    fn at(&self, t: f64, amplitude: f64, offset: f64) -> f64 {
        let s = t - self.start;
        if s < -1e-9 {
            return offset;
        }
        match self.kind {
            Kind::Step => offset + amplitude,
            Kind::Square => {
                let half = self.period.unwrap_or(1.0) / 2.0;
                let index = (s / half + 1e-9).floor() as i64;
                if index % 2 == 0 {
                    offset + amplitude
                } else {
                    offset - amplitude
                }
            }
            Kind::Sine => offset + amplitude * (2.0 * std::f64::consts::PI * s / self.period.unwrap_or(1.0)).sin(),
        }
    }
}

/// The references over k = 0..=`steps` at Ts for the measured outputs `names` (units
/// `units`): each source's outputs, in order; an unknown or repeated output, a deg amplitude
/// of a non-rad output, or a bad CSV is a usage error.
pub fn sample(sources: &[Source], names: &[String], units: &[String], steps: usize, ts: f64) -> Result<Reference> {
    let mut outputs = Vec::new();
    let mut columns: Vec<Vec<f64>> = Vec::new();
    let mut specs = Vec::new();
    let mut add = |index: usize, col: Vec<f64>, spec: &str, outputs: &mut Vec<usize>| -> Result<()> {
        if outputs.contains(&index) {
            return Err(Error::Usage(format!(
                "--reference \"{spec}\": output {:?} has a reference already",
                names[index]
            )));
        }
        outputs.push(index);
        columns.push(col);
        specs.push(spec.to_string());
        Ok(())
    };
    for source in sources {
        match source {
            Source::Signal(sig) => {
                let err = |p: String| Error::Usage(format!("--reference \"{}\": {p}", sig.text));
                let index = output_index(names, &sig.output).map_err(err)?;
                let unit = units.get(index).map_or("", String::as_str);
                let a = sig
                    .amplitude
                    .resolve(unit)
                    .map_err(|p| err(format!("amplitude: {p}")))?;
                let o = sig.offset.resolve(unit).map_err(|p| err(format!("offset: {p}")))?;
                let col = (0..=steps).map(|k| sig.at(k as f64 * ts, a, o)).collect();
                add(index, col, &sig.text, &mut outputs)?;
            }
            Source::File(path) => {
                for (index, col) in read_csv(path, names, steps, ts)? {
                    add(index, col, &format!("@{path}"), &mut outputs)?;
                }
            }
        }
    }
    let values = DMatrix::from_fn(steps + 1, columns.len(), |k, j| columns[j][k]);
    Ok(Reference { outputs, values, specs })
}

/// The index of `name` among the measured outputs, or a message listing them.
fn output_index(names: &[String], name: &str) -> std::result::Result<usize, String> {
    names.iter().position(|n| n == name).ok_or_else(|| {
        format!(
            "unknown output {name:?} (the plant's measured outputs: {})",
            names.join(", ")
        )
    })
}

/// A reference CSV (module doc): (output index, samples k = 0..=steps) per column.
fn read_csv(path: &str, names: &[String], steps: usize, ts: f64) -> Result<Vec<(usize, Vec<f64>)>> {
    let err = |p: String| Error::Usage(format!("{path}: {p}"));
    let text = std::fs::read_to_string(path).map_err(|e| err(format!("cannot read the reference file: {e}")))?;
    let mut rd = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header: Vec<String> = rd
        .headers()
        .map_err(|e| err(format!("header: {e}")))?
        .iter()
        .map(str::to_string)
        .collect();
    let time_col = match header.first().map(String::as_str) {
        Some("k") => false,
        Some("t") => true,
        _ => return Err(err("header: the first column must be k (sample) or t (seconds)".into())),
    };
    if header.len() < 2 {
        return Err(err("header: no output column after the time column".into()));
    }
    let indices = header[1..]
        .iter()
        .map(|h| output_index(names, h).map_err(|p| err(format!("header: {p}"))))
        .collect::<Result<Vec<_>>>()?;
    let mut cols = vec![Vec::with_capacity(steps + 1); indices.len()];
    for (k, rec) in rd.records().take(steps + 1).enumerate() {
        let row = k + 2;
        let rec = rec.map_err(|e| err(format!("row {row}: {e}")))?;
        if rec.len() != header.len() {
            return Err(err(format!(
                "row {row}: has {} fields, the header {}",
                rec.len(),
                header.len()
            )));
        }
        let cell = |j: usize| -> Result<f64> {
            rec[j].parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| {
                err(format!(
                    "row {row}, {}: expected a finite number, found {:?}",
                    header[j], &rec[j]
                ))
            })
        };
        let when = cell(0)?;
        let expected = if time_col { k as f64 * ts } else { k as f64 };
        if (when - expected).abs() > 1e-9 * expected.abs().max(1.0) {
            return Err(err(format!(
                "row {row}, {}: expected {} (one row per sample from k = 0, Ts = {ts} s), found {when}",
                header[0], expected
            )));
        }
        for (j, col) in cols.iter_mut().enumerate() {
            col.push(cell(j + 1)?);
        }
    }
    let got = cols[0].len();
    if got < steps + 1 {
        return Err(err(format!(
            "has {got} samples, the simulation needs {} (k = 0..={steps}); give a shorter --duration or more rows",
            steps + 1
        )));
    }
    Ok(indices.into_iter().zip(cols).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names() -> (Vec<String>, Vec<String>) {
        (vec!["theta".into(), "delta".into()], vec!["rad".into(), "rad".into()])
    }

    #[test]
    fn square_wave_of_30_degrees_at_half_a_hertz() {
        let s = parse("square:theta,amplitude=30deg,period=2s").unwrap();
        let (n, u) = names();
        let r = sample(&[s], &n, &u, 400, 0.01).unwrap();
        let a = 30f64.to_radians();
        assert_eq!(r.outputs, vec![0]);
        assert_eq!(r.values[(0, 0)], a);
        assert_eq!(r.values[(99, 0)], a);
        assert_eq!(r.values[(100, 0)], -a);
        assert_eq!(r.values[(199, 0)], -a);
        assert_eq!(r.values[(200, 0)], a);
        assert_eq!(r.values[(400, 0)], a);
    }

    #[test]
    fn bad_specs_name_the_problem() {
        let e = |s: &str| parse(s).unwrap_err().to_string();
        assert_eq!(
            e("triangle:theta,amplitude=1"),
            "--reference \"triangle:theta,amplitude=1\": unknown kind \"triangle\" (square, step or sine)"
        );
        assert!(e("square:theta,amplitude=1").ends_with("period= is required for square and sine"));
        assert!(e("square:theta,amplitude=x,period=2").contains("amplitude: expected a finite number, found \"x\""));
        assert!(e("step:theta,amplitude=inf").contains("expected a finite number"));
        assert!(e("step:theta").ends_with("amplitude= is required"));
        let (n, u) = names();
        let s = parse("step:alpha,amplitude=1").unwrap();
        let m = sample(&[s], &n, &u, 10, 0.01).unwrap_err().to_string();
        assert!(
            m.ends_with("unknown output \"alpha\" (the plant's measured outputs: theta, delta)"),
            "{m}"
        );
    }
}
