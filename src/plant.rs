//! Plant files: the TOML schema, parsing with field-level errors, validation, and the
//! bundled QUBE-Servo 2 model. Plant: x[k+1] = A x[k] + B u[k] + w[k], w ~ N(0, W).
//! A file with `time = "continuous"` gives dx/dt = Ac x + Bc u + w(t) with noise intensity
//! Wc instead; it is discretised by zero-order hold at `sample_time` ([`crate::c2d`]).
//!
//! Every error is one line naming the file, the field and the problem (`Error::Plant`).
//! The schema is documented in `docs/plant-format.md`.

use crate::c2d::{self, Discretisation};
use crate::error::{Error, Result};
use crate::limits::{self, Limits};
use crate::linalg;
use nalgebra::{DMatrix, DVector};
use std::path::Path;

/// The paper's QUBE-Servo 2 model, embedded so `ngdctl design` works from any directory.
pub const BUNDLED_QUBE_SERVO2: &str = include_str!("../plants/qube_servo2.toml");

/// How the bundled plant is named in messages and summaries.
pub const BUNDLED_ORIGIN: &str = "<bundled qube_servo2>";

/// Largest accepted state or input dimension. The NGD SDP has O(n²) variables and
/// 6n×6n of cone; beyond this a design would take hours, so it is refused up front.
pub const MAX_DIM: usize = 256;

/// Largest accepted |entry|. Anything above overflows the products the solvers form.
pub const MAX_ABS: f64 = 1e100;

/// Relative tolerance for "W is symmetric": ‖W − Wᵀ‖_max ≤ SYM_TOL·max(1, ‖W‖_max).
pub const SYM_TOL: f64 = 1e-9;

/// Modes with |λ| ≥ 1 − UNIT_CIRCLE_TOL count as not asymptotically stable in the PBH test.
pub const UNIT_CIRCLE_TOL: f64 = 1e-9;

/// A validated discrete-time plant (for a continuous-time file: its ZOH discretisation).
#[derive(Debug, Clone)]
pub struct Plant {
    /// Short filesystem-safe name, used for the default output folder.
    pub name: String,
    /// The file's free-text description.
    pub description: Option<String>,
    /// Sample time Ts in seconds.
    pub sample_time: f64,
    /// n×n state matrix.
    pub a: DMatrix<f64>,
    /// n×m input matrix.
    pub b: DMatrix<f64>,
    /// n×n process-noise covariance (symmetric positive definite).
    pub w: DMatrix<f64>,
    /// State names (x1, x2, … when the file gives none).
    pub states: Vec<String>,
    /// Input names (u1, u2, … when the file gives none).
    pub inputs: Vec<String>,
    /// One unit per state (empty strings when the file gives none).
    pub state_units: Vec<String>,
    /// One unit per input.
    pub input_units: Vec<String>,
    /// The initial states (at least one): trajectories and figures start at the first; the
    /// limits are guaranteed from every one (docs/theory.md (e)).
    pub x0: Vec<DVector<f64>>,
    /// Input and state limits (`input_limits`, `state_limits`; unlimited when absent).
    pub limits: Limits,
    /// The file it came from (or [`BUNDLED_ORIGIN`]).
    pub origin: String,
    /// Non-fatal findings (e.g. an uncontrollable but stable mode).
    pub warnings: Vec<String>,
    /// The uncontrollable (necessarily stable) modes of (A, B) by the PBH test of
    /// [`uncontrollable_modes`]; empty for a controllable plant. No gain moves them, so they
    /// decide whether Theorem 1 is feasible (docs/theory.md (d)).
    pub uncontrollable: Vec<linalg::PbhMode>,
    /// For a `time = "continuous"` file: the given Ac, Bc, Wc from which a, b, w were
    /// obtained by zero-order hold; `None` for a discrete-time file.
    pub discretisation: Option<Discretisation>,
    /// The file's `[lqr.NAME]` weight tables, sorted by name (shapes and definiteness are
    /// checked where they are used, by `weights`).
    pub lqr: Vec<NamedWeights>,
    /// The file's uncertain parameters (`[[uncertain]]`), None when it declares none.
    pub uncertainty: Option<crate::uncertainty::Uncertainty>,
    /// The measured outputs y = C x + D u + v (`C`, `D`, `V`, `outputs`, `output_units`);
    /// `None` when the file gives no C (full-state feedback only).
    pub measurement: Option<Measurement>,
    /// The outputs that follow a reference ([`crate::tracking`]): for integral action this
    /// plant is the augmented one (the integrator states ξ after the plant's n states), for
    /// the feedforward the plant itself; `None` for a plant file as read.
    pub tracking: Option<crate::tracking::Tracking>,
}

/// Measured outputs y[k] = C x[k] + D u[k] + v[k], v[k] ~ N(0, V), white and independent of
/// the process noise w. For a `time = "continuous"` file C and D are the same matrices (the
/// outputs are sampled, not integrated) and V is the covariance of one sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// p×n output matrix C (output unit per state unit).
    pub c: DMatrix<f64>,
    /// p×m feedthrough D (zero when the file gives none; output unit per input unit).
    pub d: DMatrix<f64>,
    /// p×p measurement-noise covariance V per sample (output unit²), symmetric positive definite.
    pub v: DMatrix<f64>,
    /// Output names (y1, y2, … when the file gives none).
    pub outputs: Vec<String>,
    /// One unit per output (empty strings when the file gives none).
    pub output_units: Vec<String>,
}

impl Measurement {
    /// Number of outputs p.
    pub fn p(&self) -> usize {
        self.c.nrows()
    }
}

/// One `[lqr.NAME]` table: LQR weights kept with the plant (`--lqr NAME`). A missing Q or R
/// is the identity, a missing N zero; a number s means s·I.
#[derive(Debug, Clone, Default)]
pub struct NamedWeights {
    /// NAME, from a-z 0-9 _ - (it names the output folder lqr-NAME).
    pub name: String,
    /// `Q`: the state weight, a matrix or s meaning s·I (missing: I).
    pub q: Option<MatrixOrScalar>,
    /// `R`: the input weight, a matrix or s meaning s·I (missing: I).
    pub r: Option<MatrixOrScalar>,
    /// `N`: the cross weight (n×m, missing: zero).
    pub n: Option<Vec<Vec<f64>>>,
}

impl Plant {
    /// Number of states n.
    pub fn n(&self) -> usize {
        self.a.nrows()
    }
    /// Number of inputs m.
    pub fn m(&self) -> usize {
        self.b.ncols()
    }
}

/// The parsed file before validation: every field present in the TOML, typed.
#[derive(Debug, Clone, Default)]
pub struct PlantSpec {
    /// `name`: the plant's short name.
    pub name: Option<String>,
    /// `"discrete"` (default) or `"continuous"`.
    pub time: Option<String>,
    /// `description`: free text.
    pub description: Option<String>,
    /// `sample_time`: Ts in seconds.
    pub sample_time: Option<f64>,
    /// `A`, as rows.
    pub a: Option<Vec<Vec<f64>>>,
    /// `B`, as rows.
    pub b: Option<Vec<Vec<f64>>>,
    /// `W`: a matrix or a scalar s meaning s·I.
    pub w: Option<MatrixOrScalar>,
    /// `states`: state names.
    pub states: Option<Vec<String>>,
    /// `inputs`: input names.
    pub inputs: Option<Vec<String>>,
    /// `state_units`: one unit per state.
    pub state_units: Option<Vec<String>>,
    /// `input_units`: one unit per input.
    pub input_units: Option<Vec<String>>,
    /// `x0`: one initial state, or a list of them (as rows).
    pub x0: Option<Vec<Vec<f64>>>,
    /// `input_limits`: ū per input (`inf`: unlimited).
    pub input_limits: Option<Vec<f64>>,
    /// `state_limits`: x̄ per state (`inf`: unlimited).
    pub state_limits: Option<Vec<f64>>,
    /// The `[lqr.NAME]` tables, in file order.
    pub lqr: Vec<NamedWeights>,
    /// The `[[uncertain]]` tables, in file order.
    pub uncertain: Vec<crate::uncertainty::ParameterSpec>,
    /// `C`: the output matrix, as rows.
    pub c: Option<Vec<Vec<f64>>>,
    /// `D`: the feedthrough, as rows.
    pub d: Option<Vec<Vec<f64>>>,
    /// `V`: the measurement-noise covariance, a matrix or s meaning s·I.
    pub v: Option<MatrixOrScalar>,
    /// `outputs`: output names.
    pub outputs: Option<Vec<String>>,
    /// `output_units`: one unit per output.
    pub output_units: Option<Vec<String>>,
}

/// `W` may be a matrix or a scalar s meaning s·I.
#[derive(Debug, Clone)]
pub enum MatrixOrScalar {
    /// A matrix, as rows.
    Matrix(Vec<Vec<f64>>),
    /// s meaning s·I.
    Scalar(f64),
}

const KNOWN_FIELDS: &[&str] = &[
    "name",
    "time",
    "description",
    "sample_time",
    "A",
    "B",
    "W",
    "states",
    "inputs",
    "state_units",
    "input_units",
    "x0",
    "input_limits",
    "state_limits",
    "lqr",
    "uncertain",
    "C",
    "D",
    "V",
    "outputs",
    "output_units",
];

/// Reads and validates a plant file; `None` means the bundled QUBE-Servo 2 model.
pub fn load(path: Option<&Path>) -> Result<Plant> {
    match path {
        None => validate(parse(BUNDLED_QUBE_SERVO2, BUNDLED_ORIGIN)?, BUNDLED_ORIGIN),
        Some(p) => {
            let origin = p.display().to_string();
            let bytes = read_limited(p).map_err(|e| Error::plant(&origin, "file", e))?;
            let text = String::from_utf8(bytes).map_err(|e| {
                Error::plant(
                    &origin,
                    "file",
                    format!(
                        "not UTF-8 text (invalid byte at offset {})",
                        e.utf8_error().valid_up_to()
                    ),
                )
            })?;
            validate(parse(&text, &origin)?, &origin)
        }
    }
}

/// Largest accepted plant file: a 256-state plant (MAX_DIM) with 25 characters per number
/// needs about 5 MB; anything much larger is refused before it is parsed.
pub const MAX_FILE_BYTES: u64 = 16 * 1024 * 1024;

/// Reads at most [`MAX_FILE_BYTES`] (+1, to tell a larger file) without first trusting the
/// size the file system reports (a pipe or /dev/zero has none).
fn read_limited(p: &Path) -> std::result::Result<Vec<u8>, String> {
    use std::io::Read;
    let file = std::fs::File::open(p).map_err(|e| io_problem(&e))?;
    let mut bytes = Vec::new();
    file.take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| io_problem(&e))?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(format!(
            "too large (more than {MAX_FILE_BYTES} bytes; a plant of {MAX_DIM} states needs about 5 MB)"
        ));
    }
    Ok(bytes)
}

/// The reason a file cannot be read, as a short phrase ("cannot read: no such file").
pub(crate) fn io_problem(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "cannot read: no such file".into(),
        std::io::ErrorKind::PermissionDenied => "cannot read: permission denied".into(),
        _ if e.raw_os_error() == Some(21) => "cannot read: is a directory".into(),
        _ => format!("cannot read: {e}"),
    }
}

/// Parses TOML text into a [`PlantSpec`], checking types and the shape of each matrix.
pub fn parse(text: &str, origin: &str) -> Result<PlantSpec> {
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        let (line, col) = e.span().map(|s| line_col(text, s.start)).unwrap_or((1, 1));
        let msg = e.message().trim().replace('\n', " ");
        Error::plant(
            origin,
            format!("line {line}, column {col}"),
            format!("malformed TOML: {msg}"),
        )
    })?;
    for key in table.keys() {
        if !KNOWN_FIELDS.contains(&key.as_str()) {
            return Err(Error::plant(
                origin,
                key,
                format!("unknown field (expected one of: {})", KNOWN_FIELDS.join(", ")),
            ));
        }
    }
    let f = Fields { table: &table, origin };
    Ok(PlantSpec {
        name: f.string("name")?,
        time: f.string("time")?,
        description: f.string("description")?,
        sample_time: f.number("sample_time")?,
        a: f.matrix("A")?,
        b: f.matrix("B")?,
        w: f.matrix_or_scalar("W")?,
        states: f.strings("states")?,
        inputs: f.strings("inputs")?,
        state_units: f.strings("state_units")?,
        input_units: f.strings("input_units")?,
        x0: match table.get("x0") {
            Some(toml::Value::Array(items)) if items.first().is_some_and(toml::Value::is_array) => f.matrix("x0")?,
            _ => f.vector("x0")?.map(|v| vec![v]),
        },
        input_limits: f.limits("input_limits")?,
        state_limits: f.limits("state_limits")?,
        lqr: lqr_tables(&table, origin)?,
        uncertain: crate::uncertainty::parse(&table, origin)?,
        c: f.matrix("C")?,
        d: f.matrix("D")?,
        v: f.matrix_or_scalar("V")?,
        outputs: f.strings("outputs")?,
        output_units: f.strings("output_units")?,
    })
}

/// The optional `[lqr.NAME]` tables, each with Q, R (a matrix or a number) and N (a matrix).
fn lqr_tables(table: &toml::Table, origin: &str) -> Result<Vec<NamedWeights>> {
    let Some(v) = table.get("lqr") else {
        return Ok(Vec::new());
    };
    let err = |field: &str, problem: String| Error::plant(origin, field, problem);
    let lqr = v
        .as_table()
        .ok_or_else(|| err("lqr", format!("expected tables [lqr.NAME], found {}", type_name(v))))?;
    let mut out = Vec::new();
    for (name, t) in lqr {
        let field = format!("lqr.{name}");
        if name.is_empty()
            || name.len() > 64
            || !name
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || "_-".contains(c))
        {
            return Err(err(
                &field,
                "the name must be 1 to 64 characters from a-z 0-9 _ - (it names the folder lqr-NAME)".into(),
            ));
        }
        let t = t
            .as_table()
            .ok_or_else(|| err(&field, format!("expected a table with Q, R, N, found {}", type_name(t))))?;
        if let Some(k) = t.keys().find(|k| !["Q", "R", "N"].contains(&k.as_str())) {
            return Err(err(&format!("{field}.{k}"), "unknown key (expected Q, R or N)".into()));
        }
        let f = Fields { table: t, origin };
        let weight = |key: &str| -> Result<Option<MatrixOrScalar>> {
            let path = format!("{field}.{key}");
            match t.get(key) {
                Some(v) if v.is_integer() || v.is_float() => Ok(Some(MatrixOrScalar::Scalar(f.to_f64(&path, v)?))),
                _ => f
                    .matrix(key)
                    .map(|m| m.map(MatrixOrScalar::Matrix))
                    .map_err(|e| prefixed(e, &field)),
            }
        };
        out.push(NamedWeights {
            name: name.clone(),
            q: weight("Q")?,
            r: weight("R")?,
            n: f.matrix("N").map_err(|e| prefixed(e, &field))?,
        });
    }
    Ok(out)
}

/// A plant-file error on a key of `[lqr.NAME]` names the full path `lqr.NAME.KEY`.
fn prefixed(e: Error, table: &str) -> Error {
    match e {
        Error::Plant { file, field, problem } => Error::Plant {
            file,
            field: format!("{table}.{field}"),
            problem,
        },
        e => e,
    }
}

/// 1-based line and column of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text.as_bytes()[..offset];
    let line = before.iter().filter(|&&c| c == b'\n').count() + 1;
    let col = before.iter().rev().take_while(|&&c| c != b'\n').count() + 1;
    (line, col)
}

fn type_name(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::String(_) => "a string",
        toml::Value::Integer(_) => "an integer",
        toml::Value::Float(_) => "a number",
        toml::Value::Boolean(_) => "a boolean",
        toml::Value::Datetime(_) => "a date",
        toml::Value::Array(_) => "an array",
        toml::Value::Table(_) => "a table",
    }
}

/// Typed access to the top-level table with plant-file errors.
struct Fields<'a> {
    table: &'a toml::Table,
    origin: &'a str,
}

impl Fields<'_> {
    fn err(&self, field: &str, problem: impl Into<String>) -> Error {
        Error::plant(self.origin, field, problem)
    }

    fn string(&self, key: &str) -> Result<Option<String>> {
        match self.table.get(key) {
            None => Ok(None),
            Some(toml::Value::String(s)) => Ok(Some(s.clone())),
            Some(v) => Err(self.err(key, format!("expected a string, found {}", type_name(v)))),
        }
    }

    fn to_f64(&self, field: &str, v: &toml::Value) -> Result<f64> {
        let x = match v {
            toml::Value::Float(x) => *x,
            toml::Value::Integer(i) => *i as f64,
            _ => return Err(self.err(field, format!("expected a number, found {}", type_name(v)))),
        };
        if !x.is_finite() {
            return Err(self.err(field, format!("not a finite number ({x})")));
        }
        if x.abs() > MAX_ABS {
            return Err(self.err(field, format!("|{x:e}| exceeds the accepted magnitude {MAX_ABS:e}")));
        }
        Ok(x)
    }

    fn number(&self, key: &str) -> Result<Option<f64>> {
        self.table.get(key).map(|v| self.to_f64(key, v)).transpose()
    }

    fn array<'v>(&self, field: &str, v: &'v toml::Value, what: &str) -> Result<&'v Vec<toml::Value>> {
        v.as_array()
            .ok_or_else(|| self.err(field, format!("expected {what}, found {}", type_name(v))))
    }

    fn strings(&self, key: &str) -> Result<Option<Vec<String>>> {
        let Some(v) = self.table.get(key) else { return Ok(None) };
        let items = self.array(key, v, "an array of strings")?;
        items
            .iter()
            .enumerate()
            .map(|(i, s)| {
                s.as_str().map(str::to_string).ok_or_else(|| {
                    self.err(
                        key,
                        format!("entry {}: expected a string, found {}", i + 1, type_name(s)),
                    )
                })
            })
            .collect::<Result<Vec<_>>>()
            .map(Some)
    }

    fn vector(&self, key: &str) -> Result<Option<Vec<f64>>> {
        let Some(v) = self.table.get(key) else { return Ok(None) };
        let items = self.array(key, v, "an array of numbers")?;
        items
            .iter()
            .enumerate()
            .map(|(i, x)| self.to_f64(&format!("{key}: entry {}", i + 1), x))
            .collect::<Result<Vec<_>>>()
            .map(Some)
    }

    /// An array of limits: numbers, or `inf` for unlimited (checked in [`validate`]).
    fn limits(&self, key: &str) -> Result<Option<Vec<f64>>> {
        let Some(v) = self.table.get(key) else { return Ok(None) };
        let items = self.array(key, v, "an array of numbers (or inf)")?;
        items
            .iter()
            .enumerate()
            .map(|(i, x)| match x {
                toml::Value::Float(v) if v.is_infinite() => Ok(*v),
                _ => self.to_f64(&format!("{key}: entry {}", i + 1), x),
            })
            .collect::<Result<Vec<_>>>()
            .map(Some)
    }

    /// A covariance field (`W`, `V`): a matrix, or a number s meaning s·I.
    fn matrix_or_scalar(&self, key: &str) -> Result<Option<MatrixOrScalar>> {
        match self.table.get(key) {
            Some(v) if v.is_integer() || v.is_float() => Ok(Some(MatrixOrScalar::Scalar(self.to_f64(key, v)?))),
            _ => Ok(self.matrix(key)?.map(MatrixOrScalar::Matrix)),
        }
    }

    fn matrix(&self, key: &str) -> Result<Option<Vec<Vec<f64>>>> {
        let Some(v) = self.table.get(key) else { return Ok(None) };
        let what = "an array of rows (arrays of numbers)";
        let rows = self.array(key, v, what)?;
        if rows.is_empty() {
            return Err(self.err(key, "empty matrix"));
        }
        let mut out = Vec::with_capacity(rows.len());
        for (i, row) in rows.iter().enumerate() {
            let cells = self.array(key, row, what).map_err(|_| {
                self.err(
                    key,
                    format!("row {}: expected an array of numbers, found {}", i + 1, type_name(row)),
                )
            })?;
            let vals = cells
                .iter()
                .enumerate()
                .map(|(j, x)| self.to_f64(&format!("{key}: row {}, column {}", i + 1, j + 1), x))
                .collect::<Result<Vec<f64>>>()?;
            if vals.is_empty() {
                return Err(self.err(key, format!("row {}: empty row", i + 1)));
            }
            if let Some(first) = out.first().map(|r: &Vec<f64>| r.len()) {
                if vals.len() != first {
                    return Err(self.err(
                        key,
                        format!(
                            "ragged rows: row {} has {} entries, row 1 has {first}",
                            i + 1,
                            vals.len()
                        ),
                    ));
                }
            }
            out.push(vals);
        }
        Ok(Some(out))
    }
}

fn to_dmatrix(rows: &[Vec<f64>]) -> DMatrix<f64> {
    let (r, c) = (rows.len(), rows.first().map_or(0, Vec::len));
    DMatrix::from_fn(r, c, |i, j| rows[i][j])
}

/// Whether a plant file gives discrete- or continuous-time matrices (the `time` field).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Time {
    /// x[k+1] = A x[k] + B u[k] + w[k].
    Discrete,
    /// dx/dt = A x + B u + w(t), discretised by zero-order hold.
    Continuous,
}

/// Checks dimensions, symmetry and definiteness of W, names and stabilizability of (A, B).
/// A continuous-time file is discretised first (Wc must be positive semidefinite and the
/// resulting Wd positive definite); stabilizability is checked on the discrete (Ad, Bd).
pub fn validate(spec: PlantSpec, origin: &str) -> Result<Plant> {
    let err = |field: &str, problem: String| Error::plant(origin, field, problem);
    let name = spec.name.ok_or_else(|| err("name", "missing (required)".into()))?;
    if name.is_empty()
        || name.len() > 64
        || name.starts_with('.')
        || !name.chars().all(|c| c.is_ascii_alphanumeric() || "._-".contains(c))
    {
        return Err(err(
            "name",
            format!("{name:?} must be 1 to 64 characters from A-Z a-z 0-9 . _ - (it names the output folder) and not start with '.'"),
        ));
    }
    let time = match spec.time.as_deref() {
        None | Some("discrete") => Time::Discrete,
        Some("continuous") => Time::Continuous,
        Some(other) => {
            return Err(err(
                "time",
                format!("expected \"discrete\" or \"continuous\", found {other:?}"),
            ))
        }
    };
    let ts = spec
        .sample_time
        .ok_or_else(|| err("sample_time", "missing (required, seconds)".into()))?;
    if ts <= 0.0 {
        return Err(err("sample_time", format!("must be > 0 seconds, got {ts}")));
    }
    let a = to_dmatrix(&spec.a.ok_or_else(|| err("A", "missing (required)".into()))?);
    let n = a.nrows();
    if !a.is_square() {
        return Err(err("A", format!("must be square, got {}x{}", a.nrows(), a.ncols())));
    }
    if n > MAX_DIM {
        return Err(err("A", format!("{n} states exceed the limit of {MAX_DIM}")));
    }
    let b = to_dmatrix(&spec.b.ok_or_else(|| err("B", "missing (required)".into()))?);
    if b.nrows() != n {
        return Err(err("B", format!("has {} rows, A has {n} (B must be n x m)", b.nrows())));
    }
    let m = b.ncols();
    if m > MAX_DIM {
        return Err(err("B", format!("{m} inputs exceed the limit of {MAX_DIM}")));
    }
    let what = match time {
        Time::Discrete => "noise covariance",
        Time::Continuous => "noise intensity, per second",
    };
    let given = spec
        .w
        .ok_or_else(|| err("W", format!("missing (required: {what}, n x n or a scalar s for s*I)")))?;
    let (w, lo, hi) = symmetric_field(origin, "W", given, n, "A")?;
    let (a, b, w, discretisation) = match time {
        Time::Discrete => {
            if !positive_definite(lo, hi, n) {
                return Err(err(
                    "W",
                    format!("not positive definite (smallest eigenvalue {lo:e}, largest {hi:e})"),
                ));
            }
            (a, b, w, None)
        }
        Time::Continuous => {
            if lo < -(n as f64) * linalg::EPS * hi.abs() {
                return Err(err(
                    "W",
                    format!(
                        "noise intensity Wc not positive semidefinite (smallest eigenvalue {lo:e}, largest {hi:e})"
                    ),
                ));
            }
            let d = c2d::discretise(&a, &b, &w, ts).map_err(|(part, e)| {
                let field = if part == c2d::Part::Zoh { "A" } else { "W" };
                let e = if let Error::Numerical(m) = e { m } else { e.to_string() };
                err(field, format!("zero-order hold at sample_time = {ts} s: {e}"))
            })?;
            let (lo, hi) = eigenvalue_range(&d.wd).map_err(|e| err("W", e.to_string()))?;
            if !positive_definite(lo, hi, n) {
                return Err(err(
                    "W",
                    format!(
                        "the discretised noise covariance Wd = ∫₀^Ts e^(As) Wc e^(Aᵀs) ds is not positive definite (smallest eigenvalue {lo:e}, largest {hi:e}): the noise must reach every state"
                    ),
                ));
            }
            (d.ad, d.bd, d.wd, Some(d.record))
        }
    };
    let states = names_or_default(origin, "states", spec.states, n, "x")?;
    let inputs = names_or_default(origin, "inputs", spec.inputs, m, "u")?;
    let units = |field: &str, given: Option<Vec<String>>, len: usize| -> Result<Vec<String>> {
        let v = given.unwrap_or_else(|| vec![String::new(); len]);
        if v.len() != len {
            return Err(err(field, format!("has {} entries, expected {len}", v.len())));
        }
        Ok(v)
    };
    let state_units = units("state_units", spec.state_units, n)?;
    let input_units = units("input_units", spec.input_units, m)?;
    let x0 = match spec.x0 {
        Some(points) => {
            let many = points.len() > 1;
            let mut out = Vec::with_capacity(points.len());
            for (i, v) in points.into_iter().enumerate() {
                if v.len() != n {
                    let point = if many {
                        format!("point {}: ", i + 1)
                    } else {
                        String::new()
                    };
                    return Err(err("x0", format!("{point}has {} entries, expected {n}", v.len())));
                }
                out.push(DVector::from_vec(v));
            }
            out
        }
        None => vec![DVector::from_element(n, DEFAULT_X0)],
    };
    let limit = |field: &str, given: Option<Vec<f64>>, len: usize| -> Result<Vec<f64>> {
        match given {
            None => Ok(vec![f64::INFINITY; len]),
            Some(v) => limits::check_list(&v, len, false).map_err(|p| err(field, p)),
        }
    };
    let limits = Limits {
        inputs: limit("input_limits", spec.input_limits, m)?,
        states: limit("state_limits", spec.state_limits, n)?,
    };
    let measured = Measured {
        c: spec.c,
        d: spec.d,
        v: spec.v,
        outputs: spec.outputs,
        units: spec.output_units,
    };
    let measurement = measurement(measured, n, m, origin)?;
    let (warnings, uncontrollable) = check_stabilizable(&a, &b, origin, discretisation.is_some())?;
    let uncertainty = crate::uncertainty::validate(spec.uncertain, n, m, discretisation.is_none(), origin)?;
    Ok(Plant {
        uncertainty,
        measurement,
        tracking: None,
        uncontrollable,
        name,
        description: spec.description,
        sample_time: ts,
        a,
        b,
        w,
        states,
        inputs,
        state_units,
        input_units,
        x0,
        limits,
        origin: origin.to_string(),
        warnings,
        discretisation,
        lqr: spec.lqr,
    })
}

/// A covariance field (`W`, `V`) as a symmetric `dim`×`dim` matrix with its smallest and
/// largest eigenvalue: a number s means s·I; the shape (the same order as `like`) and the
/// symmetry (max |M − Mᵀ| ≤ [`SYM_TOL`]·max(1, max|M|)) are checked, then M is symmetrized.
fn symmetric_field(
    origin: &str,
    field: &str,
    given: MatrixOrScalar,
    dim: usize,
    like: &str,
) -> Result<(DMatrix<f64>, f64, f64)> {
    let err = |problem: String| Error::plant(origin, field, problem);
    let m = match given {
        MatrixOrScalar::Scalar(s) => DMatrix::identity(dim, dim) * s,
        MatrixOrScalar::Matrix(rows) => to_dmatrix(&rows),
    };
    if m.shape() != (dim, dim) {
        return Err(err(format!(
            "must be {dim}x{dim} like {like}, got {}x{}",
            m.nrows(),
            m.ncols()
        )));
    }
    if !linalg::is_symmetric(&m, SYM_TOL) {
        let d = (&m - m.transpose()).amax();
        return Err(err(format!("not symmetric (max |{field} - {field}^T| = {d:e})")));
    }
    let m = linalg::symmetrize(&m);
    let (lo, hi) = eigenvalue_range(&m).map_err(|e| err(e.to_string()))?;
    Ok((m, lo, hi))
}

/// A name list (`states`, `inputs`, `outputs`): `len` unique, non-empty names, or
/// `{default}1 … {default}len` when the file gives none.
fn names_or_default(
    origin: &str,
    field: &str,
    given: Option<Vec<String>>,
    len: usize,
    default: &str,
) -> Result<Vec<String>> {
    let err = |problem: String| Error::plant(origin, field, problem);
    let v = given.unwrap_or_else(|| (1..=len).map(|i| format!("{default}{i}")).collect());
    if v.len() != len {
        return Err(err(format!("has {} entries, expected {len}", v.len())));
    }
    for (i, s) in v.iter().enumerate() {
        if s.trim().is_empty() {
            return Err(err(format!("entry {} is empty", i + 1)));
        }
        if v[..i].contains(s) {
            return Err(err(format!("duplicate name {s:?}")));
        }
    }
    Ok(v)
}

/// The file's measurement fields, as parsed.
struct Measured {
    c: Option<Vec<Vec<f64>>>,
    d: Option<Vec<Vec<f64>>>,
    v: Option<MatrixOrScalar>,
    outputs: Option<Vec<String>>,
    units: Option<Vec<String>>,
}

/// Checks the measured outputs: C p×n (1 ≤ p ≤ [`MAX_DIM`]), D p×m (zero when absent), V
/// p×p symmetric positive definite (required with C: an estimator needs it), names and
/// units of length p. D, V or the names without C are an error (they would be ignored).
fn measurement(f: Measured, n: usize, m: usize, origin: &str) -> Result<Option<Measurement>> {
    let err = |field: &str, problem: String| Error::plant(origin, field, problem);
    let Some(c) = f.c else {
        let extra = [("D", f.d.is_some()), ("V", f.v.is_some())]
            .into_iter()
            .chain([("outputs", f.outputs.is_some()), ("output_units", f.units.is_some())])
            .find(|(_, given)| *given);
        return match extra {
            Some((field, _)) => Err(err(
                field,
                "given without C (the measured outputs y = C x + D u + v)".into(),
            )),
            None => Ok(None),
        };
    };
    let c = to_dmatrix(&c);
    let p = c.nrows();
    if c.ncols() != n {
        return Err(err(
            "C",
            format!("has {} columns, A has {n} (C must be p x n)", c.ncols()),
        ));
    }
    if p > MAX_DIM {
        return Err(err("C", format!("{p} outputs exceed the limit of {MAX_DIM}")));
    }
    let d = match f.d {
        None => DMatrix::zeros(p, m),
        Some(rows) => to_dmatrix(&rows),
    };
    if d.shape() != (p, m) {
        return Err(err(
            "D",
            format!("must be {p}x{m} (outputs x inputs), got {}x{}", d.nrows(), d.ncols()),
        ));
    }
    let given = f.v.ok_or_else(|| {
        err(
            "V",
            "missing (required with C: the measurement-noise covariance per sample, p x p or a scalar s for s*I)"
                .into(),
        )
    })?;
    let (v, lo, hi) = symmetric_field(origin, "V", given, p, "the rows of C")?;
    if !positive_definite(lo, hi, p) {
        return Err(err(
            "V",
            format!("not positive definite (smallest eigenvalue {lo:e}, largest {hi:e})"),
        ));
    }
    let outputs = names_or_default(origin, "outputs", f.outputs, p, "y")?;
    let output_units = f.units.unwrap_or_else(|| vec![String::new(); p]);
    if output_units.len() != p {
        return Err(err(
            "output_units",
            format!("has {} entries, expected {p}", output_units.len()),
        ));
    }
    Ok(Some(Measurement {
        c,
        d,
        v,
        outputs,
        output_units,
    }))
}

/// Smallest and largest eigenvalue of a symmetric matrix.
fn eigenvalue_range(w: &DMatrix<f64>) -> Result<(f64, f64)> {
    let ev = linalg::sym_eigenvalues(w)?;
    Ok((ev[0], ev[ev.len() - 1]))
}

/// The definiteness test for W: λ_min > n·ε·|λ_max| (and > 0).
fn positive_definite(lo: f64, hi: f64, n: usize) -> bool {
    lo > (n as f64) * linalg::EPS * hi.abs().max(f64::MIN_POSITIVE) && lo > 0.0
}

/// Default initial state when a file gives none: 0.1 (in each state's unit) in every state.
pub const DEFAULT_X0: f64 = 0.1;

/// The modes of A that (A, B) cannot move, by the Popov–Belevitch–Hautus test: λ is
/// uncontrollable when σ_min([Â − λI, B̂]) ≤ [`linalg::PBH_TOL`]·max(1, ‖[Â B̂]‖₂), where
/// Â = T⁻¹AT, B̂ = T⁻¹BS are (A, B) in balanced state and input units
/// ([`linalg::Scaling::balance`], exact powers of two). Controllability and the
/// modes do not depend on the units, but the relative σ_min does: without balancing, a
/// controllable plant whose states have very different units (e.g. m and μm) is reported
/// uncontrollable. B̂'s columns are then scaled to the norm of Â (input units are free).
pub fn uncontrollable_modes(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<Vec<linalg::PbhMode>> {
    let (ab, bb) = pbh_units(a, b);
    Ok(linalg::pbh_modes(&ab, &bb)?
        .into_iter()
        .filter(|m| m.relative_sigma_min <= linalg::PBH_TOL)
        .collect())
}

/// (Â, B̂) of [`uncontrollable_modes`]: (A, B) in balanced state and input units. Also
/// used for observability (the PBH test of (Aᵀ, Q)) by the DARE's weight checks.
pub(crate) fn pbh_units(a: &DMatrix<f64>, b: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
    let no_noise = DMatrix::zeros(a.nrows(), a.nrows());
    let (ab, mut bb, _) = crate::linalg::Scaling::balance(a, b, &no_noise).apply(a, b, &no_noise);
    // Input units are free too: give each column of B̂ the norm of Â (a power of two near
    // it), so that B is not negligible beside a large A merely because of its units.
    let a_norm = ab.norm().max(1.0);
    for mut col in bb.column_iter_mut() {
        let c = col.norm();
        if c > 0.0 {
            col *= 2f64.powi((a_norm / c).log2().round() as i32);
        }
    }
    (ab, bb)
}

/// The stabilizability check shared by plant validation and the DARE solver: an
/// uncontrollable mode with |λ| ≥ 1 − [`UNIT_CIRCLE_TOL`] is [`Error::NotStabilizable`]
/// (naming `origin`, the mode, |λ| and the PBH margin); otherwise returns the uncontrollable
/// but stable modes (stabilizable, not controllable). A failing eigenvalue or SVD iteration
/// is passed on as [`Error::Numerical`].
pub fn require_stabilizable(a: &DMatrix<f64>, b: &DMatrix<f64>, origin: &str) -> Result<Vec<linalg::PbhMode>> {
    let modes = uncontrollable_modes(a, b)?;
    if let Some(mode) = modes.iter().find(|m| m.eigenvalue.norm() >= 1.0 - UNIT_CIRCLE_TOL) {
        return Err(not_stabilizable(mode, origin));
    }
    Ok(modes)
}

/// The error half of [`require_stabilizable`] (the same error for the same (A, B)): the PBH
/// test in the same balanced units, but only at the modes with |λ| ≥ 1 − [`UNIT_CIRCLE_TOL`]
/// (only those can make (A, B) unstabilizable), and each by a Cholesky proof before any SVD
/// ([`linalg::pbh_suspect_modes`]). For callers that do not report the stable uncontrollable
/// modes (the DARE solver). Returns the eigenvalues of A it used (those of Â, a diagonal
/// similarity by powers of two).
pub fn require_unstable_modes_controllable(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    origin: &str,
) -> Result<Vec<nalgebra::Complex<f64>>> {
    let (ab, bb) = pbh_units(a, b);
    let eigenvalues = linalg::eigenvalues(&ab)?;
    let unstable: Vec<_> = eigenvalues
        .iter()
        .copied()
        .filter(|z| z.norm() >= 1.0 - UNIT_CIRCLE_TOL)
        .collect();
    match linalg::pbh_suspect_modes(&ab, &bb, &unstable)?
        .iter()
        .find(|m| m.relative_sigma_min <= linalg::PBH_TOL)
    {
        Some(mode) => Err(not_stabilizable(mode, origin)),
        None => Ok(eigenvalues),
    }
}

fn not_stabilizable(mode: &linalg::PbhMode, origin: &str) -> Error {
    let z = mode.eigenvalue;
    Error::NotStabilizable {
        file: origin.to_string(),
        problem: format!(
            "the mode at {} (|λ| = {:.6}) is uncontrollable (PBH: relative σ_min = {:.1e} ≤ {:.0e})",
            format_complex(z),
            z.norm(),
            mode.relative_sigma_min,
            linalg::PBH_TOL
        ),
    }
}

/// [`require_stabilizable`] for a plant file: a numerical failure becomes a plant-file error
/// on "A, B", and each uncontrollable stable mode becomes a warning (returned with the
/// modes). For a continuous-time file the modes are those of the ZOH discretisation, and
/// the messages say so.
fn check_stabilizable(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    origin: &str,
    discretised: bool,
) -> Result<(Vec<String>, Vec<linalg::PbhMode>)> {
    let of = if discretised {
        " of the zero-order-hold discretisation (Ad, Bd)"
    } else {
        ""
    };
    let stable = require_stabilizable(a, b, origin).map_err(|e| match e {
        Error::NotStabilizable { file, problem } if discretised => Error::NotStabilizable {
            file,
            problem: format!("{problem}, in the zero-order-hold discretisation (Ad, Bd)"),
        },
        e @ Error::NotStabilizable { .. } => e,
        e => Error::plant(origin, "A, B", e.to_string()),
    })?;
    let warnings = stable
        .iter()
        .map(|mode| {
            format!(
                "{origin}: A, B: the stable mode at {}{of} is uncontrollable (stabilizable, but not controllable)",
                format_complex(mode.eigenvalue)
            )
        })
        .collect();
    Ok((warnings, stable))
}

/// `a+bi` with 6 significant digits.
pub fn format_complex(z: nalgebra::Complex<f64>) -> String {
    if z.im == 0.0 {
        format!("{:.6}", z.re)
    } else {
        format!("{:.6}{:+.6}i", z.re, z.im)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_err(text: &str) -> String {
        match parse(text, "t.toml").and_then(|s| validate(s, "t.toml")) {
            Ok(_) => panic!("accepted: {text}"),
            Err(e) => e.to_string(),
        }
    }

    const OK: &str = "name='p'\nsample_time=0.1\nA=[[0.5,1],[0,2]]\nB=[[0],[1]]\nW=[[1,0],[0,1]]\n";

    #[test]
    fn bundled_plant_matches_the_paper() {
        let p = load(None).unwrap();
        assert_eq!((p.n(), p.m()), (4, 1));
        assert_eq!(p.a[(2, 1)], 1.43);
        assert_eq!(p.a[(3, 3)], 1.00);
        assert_eq!(p.b[(3, 0)], 0.47);
        assert_eq!(p.w, DMatrix::identity(4, 4) * 1e-4);
        assert_eq!(p.states, ["theta", "delta", "theta_dot", "delta_dot"]);
        assert_eq!(p.x0[0].as_slice(), &[0.0, 0.1, 0.0, 0.0]);
        assert!(p.warnings.is_empty());
        // The two encoders: θ and δ, quantisation noise q²/12 with q = 2π/2048 rad.
        let y = p.measurement.as_ref().expect("C and V");
        assert_eq!(y.c, DMatrix::identity(2, 4));
        assert_eq!(y.d, DMatrix::zeros(2, 1));
        assert_eq!(y.outputs, ["theta", "delta"]);
        let q = 2.0 * std::f64::consts::PI / 2048.0;
        assert!((&y.v - DMatrix::identity(2, 2) * (q * q / 12.0)).amax() <= 1e-22);
    }

    #[test]
    fn minimal_file_gets_defaults() {
        let p = validate(parse(OK, "t.toml").unwrap(), "t.toml").unwrap();
        assert_eq!(p.states, ["x1", "x2"]);
        assert_eq!(p.inputs, ["u1"]);
        assert_eq!(p.x0[0].as_slice(), &[DEFAULT_X0, DEFAULT_X0]);
    }

    #[test]
    fn scalar_w_means_scaled_identity() {
        let text = OK.replace("W=[[1,0],[0,1]]", "W=0.5");
        let p = validate(parse(&text, "t").unwrap(), "t").unwrap();
        assert_eq!(p.w, DMatrix::identity(2, 2) * 0.5);
    }

    #[test]
    fn errors_name_file_field_and_problem() {
        let cases = [
            ("name='p'\nA=[[1,", "t.toml: line 2, column"),
            (
                &OK.replace("A=[[0.5,1],[0,2]]", "A=[[0.5,1],[0]]"),
                "t.toml: A: ragged rows: row 2 has 1 entries, row 1 has 2",
            ),
            (
                &OK.replace("A=[[0.5,1],[0,2]]", "A=[[0.5,'x'],[0,2]]"),
                "t.toml: A: row 1, column 2: expected a number, found a string",
            ),
            (&OK.replace("A=[[0.5,1],[0,2]]", "A=[]"), "t.toml: A: empty matrix"),
            (
                &OK.replace("A=[[0.5,1],[0,2]]", "A=[[0.5,nan],[0,2]]"),
                "t.toml: A: row 1, column 2: not a finite number (NaN)",
            ),
            (
                &OK.replace("A=[[0.5,1],[0,2]]", "A=[[0.5,1,0],[0,2,0]]"),
                "t.toml: A: must be square, got 2x3",
            ),
            (
                &OK.replace("B=[[0],[1]]", "B=[[0],[1],[2]]"),
                "t.toml: B: has 3 rows, A has 2",
            ),
            (
                &OK.replace("W=[[1,0],[0,1]]", "W=[[1,0.5],[0,1]]"),
                "t.toml: W: not symmetric",
            ),
            (
                &OK.replace("W=[[1,0],[0,1]]", "W=[[1,2],[2,1]]"),
                "t.toml: W: not positive definite",
            ),
            (
                &OK.replace("W=[[1,0],[0,1]]", "W=[[1,0,0],[0,1,0],[0,0,1]]"),
                "t.toml: W: must be 2x2",
            ),
            (
                &OK.replace("B=[[0],[1]]", "B=[[1],[0]]"),
                "t.toml: A, B: not stabilizable: the mode at 2.000000",
            ),
            (
                &OK.replace("sample_time=0.1", "sample_time='fast'"),
                "t.toml: sample_time: expected a number, found a string",
            ),
            (
                &OK.replace("sample_time=0.1", "sample_time=-1"),
                "t.toml: sample_time: must be > 0",
            ),
            (&OK.replace("name='p'", "name='a/b'"), "t.toml: name:"),
            (&format!("{OK}Wz=1\n"), "t.toml: Wz: unknown field"),
            (&format!("{OK}x0=[1]\n"), "t.toml: x0: has 1 entries, expected 2"),
            (&format!("{OK}states=['a','a']\n"), "t.toml: states: duplicate name"),
            (
                &OK.replace("A=[[0.5,1],[0,2]]", "A=[[0.5,1e300],[0,2]]"),
                "exceeds the accepted magnitude",
            ),
            (
                &OK.replace("A=[[0.5,1],[0,2]]", "A=5"),
                "t.toml: A: expected an array of rows",
            ),
            (
                &OK.replace("A=[[0.5,1],[0,2]]", "A=[1,2]"),
                "t.toml: A: row 1: expected an array of numbers, found an integer",
            ),
            ("", "t.toml: name: missing"),
        ];
        for (text, want) in cases {
            let got = parse_err(text);
            assert!(got.contains(want), "for {text:?}\n got: {got}\nwant: {want}");
            assert!(!got.contains('\n'), "multi-line message: {got}");
        }
    }

    #[test]
    fn uncontrollable_stable_mode_is_a_warning() {
        let text = "name='p'\nsample_time=1\nA=[[2,0],[0,0.5]]\nB=[[1],[0]]\nW=1\n";
        let p = validate(parse(text, "t").unwrap(), "t").unwrap();
        assert_eq!(p.warnings.len(), 1, "{:?}", p.warnings);
        assert!(p.warnings[0].contains("0.500000"));
    }

    #[test]
    fn require_stabilizable_is_shared_by_plant_files_and_dare() {
        // One stable uncontrollable mode (0.5): returned, not an error.
        let a = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 0.5]);
        let b = DMatrix::from_column_slice(2, 1, &[1.0, 0.0]);
        let stable = require_stabilizable(&a, &b, "x").unwrap();
        assert_eq!(stable.len(), 1);
        assert!((stable[0].eigenvalue.re - 0.5).abs() < 1e-12);
        // The unstable one uncontrollable: the same message from both callers.
        let b = DMatrix::from_column_slice(2, 1, &[0.0, 1.0]);
        let e = require_stabilizable(&a, &b, "dare").unwrap_err().to_string();
        assert!(
            e.starts_with("dare: A, B: not stabilizable: the mode at 2.000000 (|λ| = 2.000000) is uncontrollable"),
            "{e}"
        );
        let w = crate::riccati::LqrWeights {
            q: DMatrix::identity(2, 2),
            r: DMatrix::identity(1, 1),
            n: None,
        };
        let d = crate::riccati::dare(&a, &b, &w, crate::riccati::Method::Doubling, &Default::default()).unwrap_err();
        assert_eq!(d.to_string(), e);
        assert_eq!(uncontrollable_modes(&a, &b).unwrap().len(), 1);
    }

    /// A continuous-time double integrator (position, velocity; force input).
    const CONT: &str = "name='di'\ntime='continuous'\nsample_time=0.5\nA=[[0,1],[0,0]]\nB=[[0],[1]]\nW=[[0,0],[0,2]]\n";

    #[test]
    fn continuous_file_is_discretised_by_zero_order_hold() {
        let p = validate(parse(CONT, "c.toml").unwrap(), "c.toml").unwrap();
        let t: f64 = 0.5;
        // Ad = [[1, T], [0, 1]], Bd = [T²/2, T], Wd = q [[T³/3, T²/2], [T²/2, T]] for Wc = diag(0, q).
        let want_a = DMatrix::from_row_slice(2, 2, &[1.0, t, 0.0, 1.0]);
        let want_b = DMatrix::from_row_slice(2, 1, &[t * t / 2.0, t]);
        let want_w = DMatrix::from_row_slice(2, 2, &[t.powi(3) / 3.0, t * t / 2.0, t * t / 2.0, t]) * 2.0;
        assert!((&p.a - want_a).amax() <= 1e-15);
        assert!((&p.b - want_b).amax() <= 1e-15);
        assert!((&p.w - &want_w).amax() <= 1e-15 * want_w.amax());
        let d = p.discretisation.as_ref().expect("recorded");
        assert_eq!(d.ac, DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]));
        assert_eq!(d.wc[(1, 1)], 2.0);
        assert_eq!(p.sample_time, 0.5);
        // "discrete" spelled out is the default.
        let p = validate(parse(&format!("time='discrete'\n{OK}"), "t").unwrap(), "t").unwrap();
        assert!(p.discretisation.is_none());
    }

    #[test]
    fn continuous_file_errors() {
        let cases = [
            (
                CONT.replace("time='continuous'", "time='cont'"),
                "c.toml: time: expected \"discrete\" or \"continuous\", found \"cont\"",
            ),
            (
                CONT.replace("time='continuous'", "time=1"),
                "c.toml: time: expected a string, found an integer",
            ),
            (
                CONT.replace("W=[[0,0],[0,2]]", "W=[[1,0],[0,-1]]"),
                "c.toml: W: noise intensity Wc not positive semidefinite",
            ),
            (
                CONT.replace("W=[[0,0],[0,2]]", "W=[[0,1],[0,0]]"),
                "c.toml: W: not symmetric",
            ),
            // Noise on the position only never reaches the velocity: Wd is singular.
            (
                CONT.replace("W=[[0,0],[0,2]]", "W=[[1,0],[0,0]]"),
                "c.toml: W: the discretised noise covariance Wd",
            ),
            (
                CONT.replace("W=[[0,0],[0,2]]", "W=0"),
                "c.toml: W: the discretised noise covariance Wd",
            ),
            (
                CONT.replace("W=[[0,0],[0,2]]\n", ""),
                "c.toml: W: missing (required: noise intensity, per second",
            ),
            (
                "name='x'\ntime='continuous'\nsample_time=1\nA=[[1e4]]\nB=[[1]]\nW=1\n".into(),
                "c.toml: A: zero-order hold at sample_time = 1 s: e^{A·Ts} overflows",
            ),
            // Pathological sampling: an oscillator at ω = π/Ts is sampled to Ad = −I, which one
            // input cannot control, although (Ac, Bc) is controllable.
            (
                format!(
                    "name='osc'\ntime='continuous'\nsample_time=1\nA=[[0,{pi}],[-{pi},0]]\nB=[[0],[1]]\nW=1\n",
                    pi = std::f64::consts::PI
                ),
                "c.toml: A, B: not stabilizable: the mode at -1.000000",
            ),
        ];
        for (text, want) in &cases {
            let got = match parse(text, "c.toml").and_then(|s| validate(s, "c.toml")) {
                Ok(_) => panic!("accepted: {text}"),
                Err(e) => e.to_string(),
            };
            assert!(got.contains(want), "for {text:?}\n got: {got}\nwant: {want}");
            assert!(!got.contains('\n'), "multi-line message: {got}");
        }
        let osc = parse_err(&cases[cases.len() - 1].0.replace("c.toml", "t.toml"));
        assert!(osc.ends_with("in the zero-order-hold discretisation (Ad, Bd)"), "{osc}");
    }

    #[test]
    fn line_col_is_one_based() {
        assert_eq!(line_col("ab\ncd", 4), (2, 2));
        assert_eq!(line_col("ab", 0), (1, 1));
    }
}
