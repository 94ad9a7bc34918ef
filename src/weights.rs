//! LQR weight specs, one per `--lqr` value, e.g. `Q=0.001I,R=100` or
//! `Q=[[9,6],[6,4]],R=1,N=@n.csv`, or the name of a `[lqr.NAME]` table of the plant file.
//!
//! Grammar (whitespace allowed between tokens; keys, `I` and `diag` case-insensitive):
//!
//! ```text
//! spec   := NAME | item ("," item)*          item := ("Q" | "R" | "N") "=" value
//! value  := num | "I" | num ["*"] "I" | "diag(" num ("," num)* ")" | matrix | "@" PATH
//! matrix := "[" row ("," row)* "]"           row  := "[" num ("," num)* "]"
//! NAME   := [a-z0-9_-]+                      (the plant file's [lqr.NAME] table)
//! ```
//!
//! A bare number s means s·I (for R as well); s·I and diag entries are ≥ 0 (R may be
//! singular). A matrix is written like a TOML array of arrays; `@PATH` reads one from a CSV
//! file (ngdctl's own matrix format: an optional header row of names, then numeric rows) or
//! a `.toml` file holding one array of arrays (PATH runs to the next top-level comma). N is
//! a matrix (n×m) or 0. A missing Q or R is the identity, a missing N zero. Numbers are
//! decimal with optional exponent (`1e-3`) and must be finite. Where the plant is known,
//! [`WeightSpec::resolve`] checks shapes (Q n×n, R m×m, N n×m), symmetry of Q and R to
//! 1e-9 relative and [[Q, N], [Nᵀ, R]] ⪰ 0 ([`riccati::check_joint_psd`]).

use crate::error::{Error, Result};
use crate::format;
use crate::plant::{MatrixOrScalar, NamedWeights, Plant};
use crate::riccati::{self, LqrWeights};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// One weight matrix: s·I (any size), diag(d₁, …, d_k) (size k) or a full matrix.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum MatSpec {
    /// s·I of whatever size the plant needs.
    ScaledIdentity(f64),
    /// diag(d₁, …, d_k).
    Diag(Vec<f64>),
    /// A full matrix given inline (`file` = None) or read from `file` (the path as given).
    Full {
        /// The matrix, as rows.
        rows: Vec<Vec<f64>>,
        /// The file it was read from, as given after `@`.
        file: Option<String>,
    },
}

/// Where a spec's weights come from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Source {
    /// Q, R and N written in the spec (N `None` is zero).
    Inline {
        /// The state weight Q (n×n).
        q: MatSpec,
        /// The input weight R (m×m).
        r: MatSpec,
        /// The cross weight N (n×m); `None` is zero.
        n: Option<MatSpec>,
        /// `Qi`: the integrators' weight (p_t×p_t) of a plant augmented for tracking
        /// ([`crate::tracking::augment`]); `None`: I.
        qi: Option<MatSpec>,
    },
    /// The plant file's `[lqr.NAME]` table.
    Plant(String),
}

/// How every error of a spec begins: `weights "<spec>": …` (the CLI names its flag instead,
/// `--lqr` or `--cost`).
pub const SUBJECT: &str = "weights";

/// A parsed weight spec (the CLI's `--lqr` and `--cost` values).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WeightSpec {
    /// Where the weights come from.
    pub source: Source,
    /// Folder-name form (`lqr-<label>`), only `[a-z0-9._-]`: NAME for a plant-file table;
    /// otherwise `q<Q>-r<R>[-n<N>]` where s·I is `<s>i` for Q and `<s>` for R, diag is
    /// `diag<d1>_<d2>…`, a full matrix is `m<8 hex digits>` (a hash of its entries, the same
    /// inline or from a file), and numbers are Rust's shortest round-trip form (`{}` for
    /// 1e-4 ≤ |x| < 1e6 or 0, `{:e}` otherwise). `Q=0.001I,R=100` → `q0.001i-r100`. Distinct
    /// specs get distinct labels (Q's part has no `r`); labels over [`MAX_LABEL`] bytes are
    /// cut and end in `-h<FNV-1a hex>`.
    pub label: String,
}

/// Longest label; a longer one is truncated and suffixed with a 64-bit hash.
pub const MAX_LABEL: usize = 120;

/// Parses one weight spec, reading `@PATH` files. Errors are [`Error::Usage`], one line,
/// naming the key, the offending token and its (1-based) column.
pub fn parse_weight_spec(s: &str) -> Result<WeightSpec> {
    Parser::new(s).spec()
}

impl std::str::FromStr for WeightSpec {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        parse_weight_spec(s)
    }
}

impl WeightSpec {
    /// The weights for `plant`, validated: shapes, symmetry and a positive semidefinite
    /// joint weight. Every problem is one [`Error::Usage`] line naming the spec. For a plant
    /// augmented with p_t integrators ([`crate::tracking::augment`], n = n_x + p_t states) a
    /// Q of the plant's n_x states (s·I means s·I of n_x, diag with n_x entries, an n_x×n_x
    /// matrix) becomes Q_z = blkdiag(Q, Qi) with `Qi` (missing: I; s·I, diag or p_t×p_t), and
    /// an n_x×m N gets zero rows for the integrators; a Q of all n states is used as given
    /// (then `Qi` is an error).
    pub fn resolve(&self, plant: &Plant) -> Result<LqrWeights> {
        let tracked = plant.tracking.as_ref().filter(|t| t.integral).map_or(0, |t| t.p());
        self.resolve_in(plant.n(), plant.m(), tracked, &plant.lqr, &plant.origin)
    }

    /// [`resolve`](Self::resolve) for n states and m inputs without a plant (no `[lqr.*]`
    /// tables: a NAME is an error; no integrators).
    pub fn to_weights(&self, n: usize, m: usize) -> Result<LqrWeights> {
        self.resolve_in(n, m, 0, &[], "the plant")
    }

    /// The weights for n states (the last `tracked` of them integrators) and m inputs.
    fn resolve_in(
        &self,
        n: usize,
        m: usize,
        tracked: usize,
        tables: &[NamedWeights],
        origin: &str,
    ) -> Result<LqrWeights> {
        let what = match &self.source {
            Source::Plant(name) => format!("{SUBJECT} \"{name}\" ([lqr.{name}] in {origin})"),
            Source::Inline { .. } => format!("{SUBJECT} \"{self}\""),
        };
        let nx = n - tracked;
        let (w, qi) = match &self.source {
            Source::Inline { q, r, n: cross, qi } => {
                // s·I and diag of n_x entries are the plant states' weight; of n, all of Q.
                let q_dim = match q {
                    MatSpec::Diag(d) if d.len() == n => n,
                    _ => nx,
                };
                let w = LqrWeights {
                    q: q.build(&what, "Q", q_dim, &format!("n = {q_dim} states"))?,
                    r: r.build(&what, "R", m, &format!("m = {m} inputs"))?,
                    n: match cross {
                        None | Some(MatSpec::ScaledIdentity(_)) => None,
                        Some(c) => Some(c.build(&what, "N", n, "")?),
                    },
                };
                let qi = match qi {
                    Some(_) if tracked == 0 => {
                        return Err(Error::Usage(format!(
                            "{what}: Qi: the integrators' weight is for a plant with integral action (--track)"
                        )))
                    }
                    Some(qi) => Some(qi.build(&what, "Qi", tracked, &format!("p_t = {tracked} tracked outputs"))?),
                    None => None,
                };
                (w, qi)
            }
            Source::Plant(name) => (self.table(name, tables, origin, nx, m)?, None),
        };
        let w = with_integrators(&what, w, qi, nx, tracked)?;
        riccati::check_shapes(&what, &w, n, m)?;
        riccati::check_joint_psd(&what, &w)?;
        Ok(w)
    }

    /// The plant file's `[lqr.NAME]` weights (s·I of `n` states, `m` inputs).
    fn table(&self, name: &str, tables: &[NamedWeights], origin: &str, n: usize, m: usize) -> Result<LqrWeights> {
        let Some(t) = tables.iter().find(|t| t.name == name) else {
            let have: Vec<&str> = tables.iter().map(|t| t.name.as_str()).collect();
            let have = match have.is_empty() {
                true => "it has none".to_string(),
                false => format!("it has {}", have.join(", ")),
            };
            return Err(Error::Usage(format!(
                "{SUBJECT} \"{name}\": {origin} has no [lqr.{name}] table ({have}); inline weights are KEY=VALUE, e.g. Q=I,R=1"
            )));
        };
        let build = |x: &Option<MatrixOrScalar>, dim: usize| match x {
            None => DMatrix::identity(dim, dim),
            Some(MatrixOrScalar::Scalar(s)) => DMatrix::identity(dim, dim) * *s,
            Some(MatrixOrScalar::Matrix(rows)) => from_rows(rows),
        };
        Ok(LqrWeights {
            q: build(&t.q, n),
            r: build(&t.r, m),
            n: t.n.as_deref().map(from_rows),
        })
    }

    /// Whether the weights are more than s·I and diagonal matrices (then the command writes
    /// q.csv, r.csv and n.csv beside the results).
    pub fn is_full(&self) -> bool {
        match &self.source {
            Source::Plant(_) => true,
            Source::Inline { q, r, n, .. } => {
                matches!(q, MatSpec::Full { .. })
                    || matches!(r, MatSpec::Full { .. })
                    || matches!(n, Some(MatSpec::Full { .. }))
            }
        }
    }

    /// "inline", "file" (some matrix from @PATH) or "plant" (a `[lqr.NAME]` table).
    pub fn origin(&self) -> &'static str {
        match &self.source {
            Source::Plant(_) => "plant",
            Source::Inline { q, r, n, .. } => {
                let file = |m: &MatSpec| matches!(m, MatSpec::Full { file: Some(_), .. });
                if file(q) || file(r) || n.as_ref().is_some_and(file) {
                    "file"
                } else {
                    "inline"
                }
            }
        }
    }
}

impl MatSpec {
    /// The matrix for a dimension `dim` (s·I and diag are dim×dim; a full matrix is as
    /// given, its shape checked by [`riccati::check_shapes`]).
    fn build(&self, what: &str, key: &str, dim: usize, plant_has: &str) -> Result<DMatrix<f64>> {
        match self {
            MatSpec::ScaledIdentity(s) => Ok(DMatrix::identity(dim, dim) * *s),
            MatSpec::Diag(d) if d.len() == dim => Ok(DMatrix::from_diagonal(&DVector::from_column_slice(d))),
            MatSpec::Diag(d) => Err(Error::Usage(format!(
                "{what}: {key}: diag has {} entries, expected {dim} (the plant has {plant_has})",
                d.len()
            ))),
            MatSpec::Full { rows, .. } => Ok(from_rows(rows)),
        }
    }
}

/// Q_z = blkdiag(Q, Qi) (Qi missing: I) and N padded with zero rows when Q is the plant
/// states' n_x×n_x weight of a plant with `tracked` integrators; a Q of another size is left
/// for [`riccati::check_shapes`] (with a given Qi it is an error here).
fn with_integrators(
    what: &str,
    w: LqrWeights,
    qi: Option<DMatrix<f64>>,
    nx: usize,
    tracked: usize,
) -> Result<LqrWeights> {
    if tracked == 0 {
        return Ok(w);
    }
    if w.q.nrows() != nx || w.q.ncols() != nx {
        return match qi {
            Some(_) => Err(Error::Usage(format!(
                "{what}: Qi: given with a Q of {}x{}; Qi extends a Q of the {nx} plant states (a Q of all {} states is used as given)",
                w.q.nrows(),
                w.q.ncols(),
                nx + tracked
            ))),
            None => Ok(w),
        };
    }
    let qi = qi.unwrap_or_else(|| DMatrix::identity(tracked, tracked));
    let q = crate::linalg::block2(&w.q, &DMatrix::zeros(nx, tracked), &DMatrix::zeros(tracked, nx), &qi);
    let n = w.n.map(|c| match c.nrows() == nx {
        true => c.insert_rows(nx, tracked, 0.0),
        false => c,
    });
    Ok(LqrWeights { q, r: w.r, n })
}

fn from_rows(rows: &[Vec<f64>]) -> DMatrix<f64> {
    let (r, c) = (rows.len(), rows.first().map_or(0, Vec::len));
    DMatrix::from_fn(r, c, |i, j| rows[i][j])
}

/// Canonical spec text, e.g. `Q=0.001I,R=diag(1,2)` or `Q=[[9,6],[6,4]],R=1,N=@n.csv`; it
/// parses back to the same spec (a file is shown by its path).
impl std::fmt::Display for WeightSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (q, r, n, qi) = match &self.source {
            Source::Plant(name) => return f.write_str(name),
            Source::Inline { q, r, n, qi } => (q, r, n, qi),
        };
        // s·I is `sI` for Q and the bare `s` for R (as in the label).
        let show = |m: &MatSpec, id: &str| match m {
            MatSpec::ScaledIdentity(s) if *s == 1.0 => "I".to_string(),
            MatSpec::ScaledIdentity(s) => format!("{}{id}", format::spec(*s)),
            MatSpec::Diag(d) => format!("diag({})", join(d, ",")),
            MatSpec::Full { file: Some(p), .. } => format!("@{p}"),
            MatSpec::Full { rows, .. } => matrix_text(rows),
        };
        write!(f, "Q={},R={}", show(q, "I"), show(r, ""))?;
        if let Some(n) = n {
            write!(f, ",N={}", show(n, ""))?;
        }
        if let Some(qi) = qi {
            write!(f, ",Qi={}", show(qi, "I"))?;
        }
        Ok(())
    }
}

fn join(d: &[f64], sep: &str) -> String {
    d.iter().map(|&x| format::spec(x)).collect::<Vec<_>>().join(sep)
}

/// `[[a,b],[c,d]]` in shortest round-trip numbers.
fn matrix_text(rows: &[Vec<f64>]) -> String {
    let rows: Vec<String> = rows.iter().map(|r| format!("[{}]", join(r, ","))).collect();
    format!("[{}]", rows.join(","))
}

/// FNV-1a, 64 bit.
fn fnv1a(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, c| {
        (h ^ c as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

fn label(q: &MatSpec, r: &MatSpec, n: Option<&MatSpec>, qi: Option<&MatSpec>) -> String {
    let part = |m: &MatSpec, id_suffix: &str| match m {
        MatSpec::ScaledIdentity(s) => format!("{}{id_suffix}", format::spec(*s)),
        MatSpec::Diag(d) => format!("diag{}", join(d, "_")),
        MatSpec::Full { rows, .. } => format!("m{:08x}", fnv1a(&matrix_text(rows)) >> 32),
    };
    let mut full = format!("q{}-r{}", part(q, "i"), part(r, ""));
    if let Some(n @ MatSpec::Full { .. }) = n {
        full += &format!("-n{}", part(n, ""));
    }
    if let Some(qi) = qi {
        full += &format!("-qi{}", part(qi, "i"));
    }
    if full.len() <= MAX_LABEL {
        return full;
    }
    format!("{}-h{:016x}", &full[..MAX_LABEL - 18], fnv1a(&full))
}

/// Largest weight file read by `@PATH`.
pub const MAX_WEIGHT_FILE_BYTES: u64 = 16 * 1024 * 1024;

/// Reads a matrix from a CSV file (optional header row, then numeric rows) or, for a
/// `.toml` path, from the one array of arrays the file holds. The error is the problem
/// only (the caller names the key and the path).
pub fn read_matrix_file(path: &str) -> std::result::Result<Vec<Vec<f64>>, String> {
    use std::io::Read;
    let why = |e: std::io::Error| format!("{path}: {}", crate::plant::io_problem(&e));
    let file = std::fs::File::open(path).map_err(why)?;
    let mut bytes = Vec::new();
    file.take(MAX_WEIGHT_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(why)?;
    if bytes.len() as u64 > MAX_WEIGHT_FILE_BYTES {
        return Err(format!("{path}: larger than {MAX_WEIGHT_FILE_BYTES} bytes"));
    }
    let text = String::from_utf8(bytes).map_err(|_| format!("{path}: not UTF-8 text"))?;
    let rows = if path.to_ascii_lowercase().ends_with(".toml") {
        toml_matrix(&text).map_err(|e| format!("{path}: {e}"))?
    } else {
        csv_matrix(&text).map_err(|e| format!("{path}: {e}"))?
    };
    let first = rows.first().map(Vec::len).unwrap_or(0);
    if rows.is_empty() || first == 0 {
        return Err(format!("{path}: no matrix rows"));
    }
    if let Some(i) = rows.iter().position(|r| r.len() != first) {
        return Err(format!(
            "{path}: ragged rows: row {} has {} entries, row 1 has {first}",
            i + 1,
            rows[i].len()
        ));
    }
    Ok(rows)
}

fn csv_matrix(text: &str) -> std::result::Result<Vec<Vec<f64>>, String> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let mut rows = Vec::new();
    for (i, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|e| format!("line {}: {e}", i + 1))?;
        if rec.iter().all(str::is_empty) {
            continue;
        }
        let parsed: Vec<std::result::Result<f64, &str>> = rec.iter().map(|c| c.parse::<f64>().map_err(|_| c)).collect();
        if rows.is_empty() && i == 0 && parsed.iter().any(|x| x.is_err()) {
            continue; // the header row of names
        }
        let mut row = Vec::with_capacity(parsed.len());
        for (j, x) in parsed.into_iter().enumerate() {
            match x {
                Ok(x) if x.is_finite() => row.push(x + 0.0),
                Ok(x) => return Err(format!("line {}, column {}: {x} is not finite", i + 1, j + 1)),
                Err(c) => return Err(format!("line {}, column {}: \"{c}\" is not a number", i + 1, j + 1)),
            }
        }
        rows.push(row);
    }
    Ok(rows)
}

fn toml_matrix(text: &str) -> std::result::Result<Vec<Vec<f64>>, String> {
    let table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| format!("malformed TOML: {}", e.message().trim().replace('\n', " ")))?;
    let mut values = table.iter();
    let (Some((key, value)), None) = (values.next(), values.next()) else {
        return Err(format!(
            "expected exactly one key holding an array of arrays, found {} keys",
            table.len()
        ));
    };
    let bad = || format!("{key}: expected an array of arrays of numbers");
    let rows = value.as_array().ok_or_else(bad)?;
    rows.iter()
        .enumerate()
        .map(|(i, row)| {
            row.as_array()
                .ok_or_else(bad)?
                .iter()
                .enumerate()
                .map(|(j, x)| {
                    let v = x
                        .as_float()
                        .or_else(|| x.as_integer().map(|i| i as f64))
                        .ok_or_else(bad)?;
                    match v.is_finite() {
                        true => Ok(v + 0.0),
                        false => Err(format!("{key}: row {}, column {}: {v} is not finite", i + 1, j + 1)),
                    }
                })
                .collect()
        })
        .collect()
}

/// How an entry's sign is restricted.
#[derive(Clone, Copy, PartialEq)]
enum Sign {
    /// Entries of s·I and diag(…): ≥ 0.
    NonNegative,
    /// Entries of a full matrix: any finite number.
    Any,
}

struct Parser<'a> {
    src: &'a str,
    chars: Vec<char>,
}

impl<'a> Parser<'a> {
    fn new(src: &'a str) -> Self {
        Parser {
            src,
            chars: src.chars().collect(),
        }
    }

    fn err(&self, key: Option<&str>, msg: String) -> Error {
        let key = key.map(|k| format!("{k}: ")).unwrap_or_default();
        Error::Usage(format!("{SUBJECT} \"{}\": {key}{msg}", self.src))
    }

    fn text(&self, from: usize, to: usize) -> String {
        self.chars[from..to].iter().collect()
    }

    fn skip_ws(&self, mut i: usize, end: usize) -> usize {
        while i < end && self.chars[i].is_whitespace() {
            i += 1;
        }
        i
    }

    fn trim(&self, from: usize, to: usize) -> (usize, usize) {
        let from = self.skip_ws(from, to);
        let mut to = to;
        while to > from && self.chars[to - 1].is_whitespace() {
            to -= 1;
        }
        (from, to)
    }

    /// A plain NAME (no `=`): the plant file's `[lqr.NAME]`.
    fn plant_name(&self) -> Option<String> {
        let (from, to) = self.trim(0, self.chars.len());
        let name = self.text(from, to);
        let ok = !name.is_empty()
            && name.len() <= 64
            && name
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || "_-".contains(c));
        ok.then_some(name)
    }

    fn spec(&self) -> Result<WeightSpec> {
        let n = self.chars.len();
        if self.trim(0, n).0 == n {
            return Err(self.err(None, "empty weight spec (expected e.g. Q=I,R=1)".into()));
        }
        if let Some(name) = self.plant_name() {
            return Ok(WeightSpec {
                label: name.clone(),
                source: Source::Plant(name),
            });
        }
        // Split at commas outside parentheses and brackets.
        let mut items = Vec::new();
        let (mut depth, mut start) = (0usize, 0);
        for (i, &c) in self.chars.iter().enumerate() {
            match c {
                '(' | '[' => depth += 1,
                ')' | ']' => depth = depth.saturating_sub(1),
                ',' if depth == 0 => {
                    items.push((start, i));
                    start = i + 1;
                }
                _ => {}
            }
        }
        items.push((start, n));
        let mut slots: [Option<(MatSpec, usize)>; 4] = [None, None, None, None];
        for (from, to) in items {
            let (from, to) = self.trim(from, to);
            if from == to {
                return Err(self.err(None, format!("empty item at column {}", from + 1)));
            }
            let Some(eq) = (from..to).find(|&i| self.chars[i] == '=') else {
                return Err(self.err(
                    None,
                    format!(
                        "expected KEY=VALUE or the NAME of a [lqr.NAME] table, found \"{}\" at column {}",
                        self.text(from, to),
                        from + 1
                    ),
                ));
            };
            let (kf, kt) = self.trim(from, eq);
            let (key, slot) = match self.text(kf, kt).as_str() {
                "Q" | "q" => ("Q", 0),
                "R" | "r" => ("R", 1),
                "N" | "n" => ("N", 2),
                "Qi" | "qi" | "QI" => ("Qi", 3),
                other => {
                    return Err(self.err(
                        None,
                        format!("unknown key \"{other}\" at column {} (expected Q, R, N or Qi)", kf + 1),
                    ))
                }
            };
            if let Some((_, col)) = &slots[slot] {
                return Err(self.err(Some(key), format!("given twice (columns {col} and {})", kf + 1)));
            }
            let value = self.value(key, eq + 1, to)?;
            slots[slot] = Some((value, kf + 1));
        }
        let [q, r, cross, qi] = slots.map(|s| s.map(|(m, _)| m));
        let q = q.unwrap_or(MatSpec::ScaledIdentity(1.0));
        let r = r.unwrap_or(MatSpec::ScaledIdentity(1.0));
        let label = label(&q, &r, cross.as_ref(), qi.as_ref());
        Ok(WeightSpec {
            source: Source::Inline { q, r, n: cross, qi },
            label,
        })
    }

    /// `@PATH` (to `to`) as a full matrix.
    fn file(&self, key: &'static str, from: usize, to: usize) -> Result<MatSpec> {
        let (pf, pt) = self.trim(from + 1, to);
        let path = self.text(pf, pt);
        if path.is_empty() {
            return Err(self.err(Some(key), format!("empty file name after @ at column {}", from + 1)));
        }
        let rows = read_matrix_file(&path).map_err(|e| self.err(Some(key), e))?;
        Ok(MatSpec::Full { rows, file: Some(path) })
    }

    /// `[[…],…]` spanning exactly chars[from..to].
    fn matrix(&self, key: &'static str, from: usize, to: usize) -> Result<MatSpec> {
        let garbage = |i: usize, after: &str| {
            self.err(
                Some(key),
                format!("unexpected \"{}\" at column {} after {after}", self.text(i, to), i + 1),
            )
        };
        let mut rows: Vec<Vec<f64>> = Vec::new();
        let mut i = self.skip_ws(from + 1, to);
        loop {
            if i >= to || self.chars[i] != '[' {
                return Err(garbage(i, "\"[\" (expected a row \"[...]\")"));
            }
            let row_col = i + 1;
            i = self.skip_ws(i + 1, to);
            let mut row = Vec::new();
            loop {
                let (x, next) = self.number(key, i, to, Sign::Any)?.ok_or_else(|| {
                    self.err(
                        Some(key),
                        format!(
                            "expected a number in a matrix row, found \"{}\" at column {}",
                            self.text(i, to),
                            i + 1
                        ),
                    )
                })?;
                row.push(x);
                i = self.skip_ws(next, to);
                match self.chars.get(i).filter(|_| i < to) {
                    Some(',') => i = self.skip_ws(i + 1, to),
                    Some(']') => break,
                    _ => return Err(garbage(i, "a matrix entry (expected \",\" or \"]\")")),
                }
            }
            if let Some(first) = rows.first() {
                if first.len() != row.len() {
                    return Err(self.err(
                        Some(key),
                        format!(
                            "ragged rows: the row at column {row_col} has {} entries, row 1 has {}",
                            row.len(),
                            first.len()
                        ),
                    ));
                }
            }
            rows.push(row);
            i = self.skip_ws(i + 1, to);
            match self.chars.get(i).filter(|_| i < to) {
                Some(',') => i = self.skip_ws(i + 1, to),
                Some(']') => break,
                _ => return Err(garbage(i, "a matrix row (expected \",\" or \"]\")")),
            }
        }
        let i = self.skip_ws(i + 1, to);
        if i < to {
            return Err(garbage(i, "the matrix"));
        }
        Ok(MatSpec::Full { rows, file: None })
    }

    /// Parses the value in chars[from..to] (untrimmed).
    fn value(&self, key: &'static str, from: usize, to: usize) -> Result<MatSpec> {
        let (from, to) = self.trim(from, to);
        if from == to {
            return Err(self.err(Some(key), format!("empty value at column {}", from + 1)));
        }
        match self.chars[from] {
            '@' => return self.file(key, from, to),
            '[' => return self.matrix(key, from, to),
            _ => {}
        }
        if key == "N" {
            // N is n×m: a matrix, or 0.
            return match self.number(key, from, to, Sign::Any)? {
                Some((x, next)) if x == 0.0 && self.skip_ws(next, to) == to => Ok(MatSpec::ScaledIdentity(0.0)),
                _ => Err(self.err(
                    Some(key),
                    format!(
                        "expected a matrix [[...]], @FILE or 0, found \"{}\" at column {}",
                        self.text(from, to),
                        from + 1
                    ),
                )),
            };
        }
        let expected = || {
            self.err(
                Some(key),
                format!(
                    "expected a number, I, s*I, diag(...), a matrix [[...]] or @FILE, found \"{}\" at column {}",
                    self.text(from, to),
                    from + 1
                ),
            )
        };
        let garbage = |i: usize, after: &str| {
            self.err(
                Some(key),
                format!("unexpected \"{}\" at column {} after {after}", self.text(i, to), i + 1),
            )
        };
        let word = |i: usize, w: &str| {
            let w: Vec<char> = w.chars().collect();
            i + w.len() <= to
                && self.chars[i..i + w.len()]
                    .iter()
                    .zip(&w)
                    .all(|(c, w)| c.eq_ignore_ascii_case(w))
        };
        if word(from, "diag") {
            let mut i = self.skip_ws(from + 4, to);
            if i == to || self.chars[i] != '(' {
                return Err(garbage(i, "\"diag\" (expected \"(\")"));
            }
            i = self.skip_ws(i + 1, to);
            if i < to && self.chars[i] == ')' {
                return Err(self.err(Some(key), format!("empty diag() at column {}", from + 1)));
            }
            let mut entries = Vec::new();
            loop {
                let (x, next) = self.number(key, i, to, Sign::NonNegative)?.ok_or_else(|| {
                    self.err(
                        Some(key),
                        format!(
                            "expected a number in diag(...), found \"{}\" at column {}",
                            self.text(i, to),
                            i + 1
                        ),
                    )
                })?;
                entries.push(x);
                i = self.skip_ws(next, to);
                match self.chars.get(i).filter(|_| i < to) {
                    Some(',') => i = self.skip_ws(i + 1, to),
                    Some(')') => break,
                    _ => return Err(garbage(i, "a diag entry (expected \",\" or \")\")")),
                }
            }
            let i = self.skip_ws(i + 1, to);
            if i < to {
                return Err(garbage(i, "diag(...)"));
            }
            return Ok(MatSpec::Diag(entries));
        }
        let word_end = |i: usize| i >= to || !self.chars[i].is_alphanumeric();
        if word(from, "I") && word_end(from + 1) {
            let i = self.skip_ws(from + 1, to);
            if i < to {
                return Err(garbage(i, "I"));
            }
            return Ok(MatSpec::ScaledIdentity(1.0));
        }
        let Some((s, next)) = self.number(key, from, to, Sign::NonNegative)? else {
            return Err(expected());
        };
        let mut i = self.skip_ws(next, to);
        if i == to {
            return Ok(MatSpec::ScaledIdentity(s));
        }
        let star = self.chars[i] == '*';
        if star {
            i = self.skip_ws(i + 1, to);
        }
        if word(i, "I") && self.skip_ws(i + 1, to) == to {
            return Ok(MatSpec::ScaledIdentity(s));
        }
        if star {
            return Err(garbage(i, "\"*\" (expected I)"));
        }
        Err(garbage(i, "the number"))
    }

    /// Scans `[+-]? (d+ [. d*] | . d+) ([eE] [+-]? d+)?` at `i`; `None` if no number
    /// starts there. Checks finiteness and the sign rule.
    fn number(&self, key: &'static str, i: usize, to: usize, sign: Sign) -> Result<Option<(f64, usize)>> {
        let c = |j: usize| if j < to { Some(self.chars[j]) } else { None };
        let digits = |mut j: usize| {
            while c(j).is_some_and(|d| d.is_ascii_digit()) {
                j += 1;
            }
            j
        };
        let mut j = i;
        if matches!(c(j), Some('+' | '-')) {
            j += 1;
        }
        let int_end = digits(j);
        let mut end = int_end;
        if c(end) == Some('.') {
            let frac_end = digits(end + 1);
            if int_end == j && frac_end == end + 1 {
                return Ok(None);
            }
            end = frac_end;
        } else if int_end == j {
            return Ok(None);
        }
        if matches!(c(end), Some('e' | 'E')) {
            let mut k = end + 1;
            if matches!(c(k), Some('+' | '-')) {
                k += 1;
            }
            let exp_end = digits(k);
            if exp_end > k {
                end = exp_end;
            }
        }
        let text = self.text(i, end);
        let x: f64 = text.parse().map_err(|_| {
            self.err(
                Some(key),
                format!("cannot read \"{text}\" at column {} as a number", i + 1),
            )
        })?;
        let col = i + 1;
        if !x.is_finite() {
            return Err(self.err(Some(key), format!("{text} at column {col} is not finite")));
        }
        if sign == Sign::NonNegative && x < 0.0 {
            return Err(self.err(
                Some(key),
                format!("s·I and diag entries must be ≥ 0, found {text} at column {col}"),
            ));
        }
        Ok(Some((x + 0.0, end)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(s: &str) -> WeightSpec {
        parse_weight_spec(s).unwrap_or_else(|e| panic!("{s}: {e}"))
    }

    fn err(s: &str) -> String {
        match parse_weight_spec(s) {
            Err(Error::Usage(msg)) => msg,
            other => panic!("{s}: expected a usage error, got {other:?}"),
        }
    }

    use MatSpec::{Diag, ScaledIdentity as Id};

    /// (Q, R) of an inline spec.
    fn qr(spec: &WeightSpec) -> (&MatSpec, &MatSpec) {
        match &spec.source {
            Source::Inline { q, r, .. } => (q, r),
            Source::Plant(name) => panic!("a plant-file name {name}"),
        }
    }

    /// A plant with n states and m inputs (and, from `extra`, [lqr.*] tables).
    fn plant(n: usize, m: usize, extra: &str) -> Plant {
        let rows = |r: usize, c: usize, v: f64| {
            let row = format!("[{}]", vec![v.to_string(); c].join(","));
            format!("[{}]", vec![row; r].join(","))
        };
        let text = format!(
            "name='p'\nsample_time=0.1\nA={}\nB={}\nW=1\n{extra}",
            rows(n, n, 0.5 / n as f64),
            rows(n, m, 1.0)
        );
        crate::plant::validate(crate::plant::parse(&text, "p.toml").unwrap(), "p.toml").unwrap()
    }

    #[test]
    fn accepted_forms() {
        let cases: &[(&str, MatSpec, MatSpec, &str)] = &[
            ("Q=I,R=1", Id(1.0), Id(1.0), "q1i-r1"),
            ("Q=0.001I", Id(0.001), Id(1.0), "q0.001i-r1"),
            ("Q=0.001I,R=100", Id(0.001), Id(100.0), "q0.001i-r100"),
            ("Q=5000*I", Id(5000.0), Id(1.0), "q5000i-r1"),
            (
                "Q=diag(1,1,10,10)",
                Diag(vec![1.0, 1.0, 10.0, 10.0]),
                Id(1.0),
                "qdiag1_1_10_10-r1",
            ),
            ("R=0.001", Id(1.0), Id(0.001), "q1i-r0.001"),
            ("R=diag(1,2)", Id(1.0), Diag(vec![1.0, 2.0]), "q1i-rdiag1_2"),
            (
                "Q=2.5*I,R=diag(1,0.5)",
                Id(2.5),
                Diag(vec![1.0, 0.5]),
                "q2.5i-rdiag1_0.5",
            ),
            (
                "  Q = 2.5 * I ,  R = diag( 1 , 0.5 )  ",
                Id(2.5),
                Diag(vec![1.0, 0.5]),
                "q2.5i-rdiag1_0.5",
            ),
            ("Q=1e-3*I", Id(0.001), Id(1.0), "q0.001i-r1"),
            ("Q=1e-3I,R=1E+2", Id(0.001), Id(100.0), "q0.001i-r100"),
            ("Q=3", Id(3.0), Id(1.0), "q3i-r1"),
            ("Q=1e-7,R=2e7", Id(1e-7), Id(2e7), "q1e-7i-r2e7"),
            ("R=.5,Q=0", Id(0.0), Id(0.5), "q0i-r0.5"),
            ("R=0", Id(1.0), Id(0.0), "q1i-r0"),
            ("Q=diag(0,1),R=0", Diag(vec![0.0, 1.0]), Id(0.0), "qdiag0_1-r0"),
            ("q=i,r=Diag(3)", Id(1.0), Diag(vec![3.0]), "q1i-rdiag3"),
            ("Q=-0", Id(0.0), Id(1.0), "q0i-r1"),
            ("Q=2 I", Id(2.0), Id(1.0), "q2i-r1"),
        ];
        for (s, q, r, label) in cases {
            let spec = p(s);
            assert_eq!(qr(&spec), (q, r), "{s}");
            assert_eq!(spec.label, *label, "{s}");
            assert!(spec
                .label
                .bytes()
                .all(|c| matches!(c, b'a'..=b'z' | b'0'..=b'9' | b'.' | b'_' | b'-')));
            // The canonical text parses back to the same spec.
            assert_eq!(p(&spec.to_string()), spec, "{s} → {spec}");
        }
        assert_eq!(p("Q=0.001I,R=100").to_string(), "Q=0.001I,R=100");
        assert_eq!(p("R=diag(1,2e-9)").to_string(), "Q=I,R=diag(1,2e-9)");
    }

    #[test]
    fn labels_separate_different_specs() {
        let specs = [
            "Q=I,R=1",
            "Q=1I,R=10",
            "Q=11,R=1",
            "Q=diag(1),R=1",
            "Q=I,R=diag(1)",
            "Q=diag(1,1)",
            "Q=diag(11)",
            "Q=0.1",
            "Q=1e-5",
            "Q=1e5",
        ];
        let labels: std::collections::BTreeSet<_> = specs.iter().map(|s| p(s).label).collect();
        assert_eq!(labels.len(), specs.len(), "{labels:?}");
        let long = format!("Q=diag({})", vec!["0.123456789"; 40].join(","));
        let label = p(&long).label;
        assert!(label.len() <= MAX_LABEL && label.contains("-h"), "{label}");
        assert_ne!(label, p(&long.replacen("0.123456789", "0.2", 1)).label);
    }

    #[test]
    fn resolve_builds_matrices_and_checks_sizes() {
        let w = p("Q=diag(1,1,10,10),R=0.5").resolve(&plant(4, 1, "")).unwrap();
        assert_eq!(
            w.q,
            DMatrix::from_diagonal(&DVector::from_vec(vec![1.0, 1.0, 10.0, 10.0]))
        );
        assert_eq!(w.r, DMatrix::from_element(1, 1, 0.5));
        assert_eq!(w.n, None);
        let w = p("Q=0.001I,R=diag(1,2)").resolve(&plant(3, 2, "")).unwrap();
        assert_eq!(w.q, DMatrix::identity(3, 3) * 0.001);
        assert_eq!(w.r, DMatrix::from_diagonal(&DVector::from_vec(vec![1.0, 2.0])));
        let w = p("R=3").resolve(&plant(2, 2, "")).unwrap();
        assert_eq!(w.q, DMatrix::identity(2, 2));
        assert_eq!(w.r, DMatrix::identity(2, 2) * 3.0);
        let e = p("Q=diag(1,2)").resolve(&plant(4, 1, "")).unwrap_err().to_string();
        assert_eq!(
            e,
            "weights \"Q=diag(1,2),R=I\": Q: diag has 2 entries, expected 4 (the plant has n = 4 states)"
        );
        let e = p("R=diag(1,2)").resolve(&plant(4, 1, "")).unwrap_err().to_string();
        assert!(
            e.contains("R: diag has 2 entries, expected 1 (the plant has m = 1 inputs)"),
            "{e}"
        );
    }

    #[test]
    fn full_matrices_inline() {
        let spec = p("Q=[[9,6],[6,4]],R=1");
        assert_eq!(
            qr(&spec).0,
            &MatSpec::Full {
                rows: vec![vec![9.0, 6.0], vec![6.0, 4.0]],
                file: None
            }
        );
        assert!(
            spec.label.starts_with("qm") && spec.label.ends_with("-r1"),
            "{}",
            spec.label
        );
        assert_eq!(spec.label.len(), "qm12345678-r1".len());
        assert_eq!(spec.to_string(), "Q=[[9,6],[6,4]],R=I");
        assert_eq!(p(&spec.to_string()), spec);
        assert!(spec.is_full());
        assert!(!p("Q=diag(1,2),R=3").is_full());
        let w = spec.resolve(&plant(2, 1, "")).unwrap();
        assert_eq!(w.q, DMatrix::from_row_slice(2, 2, &[9.0, 6.0, 6.0, 4.0]));
        // Whitespace, negative entries, a cross term; the label has an N part.
        let spec = p(" Q = [ [2, -1] , [-1, 2] ] , R=[[2,0.5],[0.5,1]], N=[[0.1,0],[0,-0.2]] ");
        let w = spec.resolve(&plant(2, 2, "")).unwrap();
        assert_eq!(w.n, Some(DMatrix::from_row_slice(2, 2, &[0.1, 0.0, 0.0, -0.2])));
        assert!(
            spec.label.contains("-rm") && spec.label.contains("-nm"),
            "{}",
            spec.label
        );
        assert_eq!(
            spec.to_string(),
            "Q=[[2,-1],[-1,2]],R=[[2,0.5],[0.5,1]],N=[[0.1,0],[0,-0.2]]"
        );
        // Different matrices, different labels; N = 0 is no cross term.
        assert_ne!(p("Q=[[9,6],[6,4]]").label, p("Q=[[9,6],[6,5]]").label);
        assert_eq!(p("Q=[[9,6],[6,4]],N=0").label, p("Q=[[9,6],[6,4]]").label);
        assert_eq!(p("Q=[[9,6],[6,4]],N=0").resolve(&plant(2, 1, "")).unwrap().n, None);
    }

    #[test]
    fn full_matrices_from_files() {
        let dir = std::env::temp_dir().join(format!("ngdctl-weights-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let put = |name: &str, text: &str| {
            let path = dir.join(name);
            std::fs::write(&path, text).unwrap();
            path.display().to_string()
        };
        let q = put("q.csv", "x1,x2\n9,6\n6,4\n");
        let r = put("r.toml", "R = [[2]]\n");
        let n = put("n.csv", "0.3\n0.2\n");
        let spec = p(&format!("Q=@{q},R=@{r},N=@{n}"));
        let w = spec.resolve(&plant(2, 1, "")).unwrap();
        assert_eq!(w.q, DMatrix::from_row_slice(2, 2, &[9.0, 6.0, 6.0, 4.0]));
        assert_eq!(w.r, DMatrix::from_element(1, 1, 2.0));
        assert_eq!(w.n, Some(DMatrix::from_column_slice(2, 1, &[0.3, 0.2])));
        assert_eq!(spec.origin(), "file");
        // The label depends on the values, not on how they were given.
        assert_eq!(p(&format!("Q=@{q}")).label, p("Q=[[9,6],[6,4]]").label);
        let bad = [
            (put("nan.csv", "1,nan\nnan,1\n"), "line 1, column 2: NaN is not finite"),
            (
                put("ragged.csv", "1,2\n3\n"),
                "ragged rows: row 2 has 1 entries, row 1 has 2",
            ),
            (put("word.csv", "a,b\n1,x\n"), "line 2, column 2: \"x\" is not a number"),
            (put("two.toml", "A = [[1]]\nB = [[2]]\n"), "expected exactly one key"),
            (put("empty.csv", "a,b\n"), "no matrix rows"),
            (dir.join("missing.csv").display().to_string(), "cannot read"),
        ];
        for (path, want) in bad {
            let e = err(&format!("Q=@{path}"));
            assert!(e.contains(want) && e.contains("Q: "), "{path}: {e}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn plant_file_tables() {
        let tables = "[lqr.output]\nQ = [[9, 6], [6, 4]]\nR = 0\n[lqr.cross]\nN = [[0.1], [0]]\n";
        let pl = plant(2, 1, tables);
        let spec = p("output");
        assert_eq!(spec.source, Source::Plant("output".into()));
        assert_eq!(spec.label, "output");
        let w = spec.resolve(&pl).unwrap();
        assert_eq!(w.q, DMatrix::from_row_slice(2, 2, &[9.0, 6.0, 6.0, 4.0]));
        assert_eq!(w.r, DMatrix::zeros(1, 1));
        let w = p("cross").resolve(&pl).unwrap();
        assert_eq!(w.q, DMatrix::identity(2, 2));
        assert_eq!(w.n, Some(DMatrix::from_column_slice(2, 1, &[0.1, 0.0])));
        let e = p("fast").resolve(&pl).unwrap_err().to_string();
        assert!(
            e.contains("p.toml has no [lqr.fast] table (it has cross, output)"),
            "{e}"
        );
        let pl = plant(3, 1, tables);
        let e = p("output").resolve(&pl).unwrap_err().to_string();
        assert!(
            e.starts_with("weights \"output\" ([lqr.output] in p.toml): Q is 2x2, expected 3x3"),
            "{e}"
        );
    }

    #[test]
    fn resolve_rejects_asymmetric_indefinite_and_misshapen_weights() {
        let pl = plant(2, 1, "");
        let cases = [
            ("Q=[[1,2],[0,1]]", "Q is not symmetric"),
            ("Q=[[1,2],[2,1]]", "Q is not positive semidefinite"),
            (
                "R=[[1]],N=[[2],[0]]",
                "the joint weight [[Q, N], [Nᵀ, R]] is not positive semidefinite",
            ),
            ("Q=[[1,0,0],[0,1,0],[0,0,1]]", "Q is 3x3, expected 2x2"),
            ("N=[[1,0]]", "N is 1x2, expected 2x1"),
            ("R=[[1,0],[0,1]]", "R is 2x2, expected 1x1"),
        ];
        for (s, want) in cases {
            let e = p(s).resolve(&pl).unwrap_err();
            assert_eq!(e.exit_code(), 2, "{s}");
            let e = e.to_string();
            assert!(e.contains(want) && e.starts_with("weights \""), "{s}: {e}");
            assert!(!e.contains('\n'));
        }
        // Symmetric to 1e-9 relative is symmetric.
        p("Q=[[1,0.5],[0.5000000000001,1]]").resolve(&pl).unwrap();
    }

    #[test]
    fn errors_point_at_the_token() {
        assert_eq!(
            err("Q=I,R=abc"),
            "weights \"Q=I,R=abc\": R: expected a number, I, s*I, diag(...), a matrix [[...]] or @FILE, found \"abc\" at column 7"
        );
        let cases: &[(&str, &str)] = &[
            ("", "empty weight spec"),
            ("   ", "empty weight spec"),
            ("S=1", "unknown key \"S\" at column 1 (expected Q, R, N or Qi)"),
            ("Q=I,QQ=1", "unknown key \"QQ\" at column 5"),
            ("=1", "unknown key \"\" at column 1"),
            ("Q=I,Q=2I", "Q: given twice (columns 1 and 5)"),
            ("R=1, r=2", "R: given twice (columns 1 and 6)"),
            ("Q=", "Q: empty value at column 3"),
            ("Q=I,R= ", "R: empty value at column 7"),
            ("Q=I,", "empty item at column 5"),
            ("Q=I,,R=1", "empty item at column 5"),
            (
                "Q",
                "expected KEY=VALUE or the NAME of a [lqr.NAME] table, found \"Q\" at column 1",
            ),
            ("Q=-1", "Q: s·I and diag entries must be ≥ 0, found -1 at column 3"),
            ("R=-2I", "R: s·I and diag entries must be ≥ 0, found -2 at column 3"),
            (
                "R=diag(1,-1)",
                "R: s·I and diag entries must be ≥ 0, found -1 at column 10",
            ),
            (
                "Q=diag(1,-1e-3)",
                "Q: s·I and diag entries must be ≥ 0, found -1e-3 at column 10",
            ),
            (
                "Q=[[1,2],[3]]",
                "Q: ragged rows: the row at column 10 has 1 entries, row 1 has 2",
            ),
            (
                "Q=[[1,nan]]",
                "Q: expected a number in a matrix row, found \"nan]]\" at column 7",
            ),
            ("Q=[[1,1e999]]", "Q: 1e999 at column 7 is not finite"),
            (
                "Q=[1,2]",
                "Q: unexpected \"1,2]\" at column 4 after \"[\" (expected a row",
            ),
            ("Q=[[1]]x", "Q: unexpected \"x\" at column 8 after the matrix"),
            ("Q=[[1]", "Q: unexpected \"\" at column 7 after a matrix row"),
            ("Q=@", "Q: empty file name after @ at column 3"),
            (
                "N=1",
                "N: expected a matrix [[...]], @FILE or 0, found \"1\" at column 3",
            ),
            ("N=I", "N: expected a matrix [[...]], @FILE or 0"),
            ("Q=1e999", "Q: 1e999 at column 3 is not finite"),
            (
                "Q=inf",
                "Q: expected a number, I, s*I, diag(...), a matrix [[...]] or @FILE, found \"inf\"",
            ),
            (
                "Q=NaN*I",
                "Q: expected a number, I, s*I, diag(...), a matrix [[...]] or @FILE, found \"NaN*I\"",
            ),
            ("Q=diag()", "Q: empty diag() at column 3"),
            ("Q=diag( )", "Q: empty diag() at column 3"),
            (
                "Q=diag(1,,2)",
                "Q: expected a number in diag(...), found \",2)\" at column 10",
            ),
            ("Q=diag(1,2", "Q: unexpected \"\" at column 11 after a diag entry"),
            ("Q=diag(1 2)", "Q: unexpected \"2)\" at column 10 after a diag entry"),
            ("Q=diag(1,2)x", "Q: unexpected \"x\" at column 12 after diag(...)"),
            ("Q=diag 1", "Q: unexpected \"1\" at column 8 after \"diag\""),
            ("Q=2I3", "Q: unexpected \"I3\" at column 4 after the number"),
            ("Q=2*J", "Q: unexpected \"J\" at column 5 after \"*\""),
            ("Q=2*", "Q: unexpected \"\" at column 5 after \"*\""),
            ("Q=I I", "Q: unexpected \"I\" at column 5 after I"),
            ("Q=1.5.2", "Q: unexpected \".2\" at column 6 after the number"),
            ("Q=2e", "Q: unexpected \"e\" at column 4 after the number"),
            ("Q=I)", "Q: unexpected \")\" at column 4 after I"),
        ];
        for (s, want) in cases {
            let msg = err(s);
            assert!(msg.starts_with(&format!("weights \"{s}\": ")), "{s}: {msg}");
            assert!(msg.contains(want), "{s}: got {msg:?}, want {want:?}");
            assert!(!msg.contains('\n'));
        }
    }
}
