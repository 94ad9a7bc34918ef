//! Uncertain plants: the `[[uncertain]]` tables of a plant file (docs/plant-format.md,
//! "Uncertain parameters"). A discrete-time plant file may declare real parameters
//! δ_i ∈ [lo_i, hi_i] with A(δ) = A + Σ δ_i A_i and B(δ) = B + Σ δ_i B_i, the affine form of
//! robust-control tools; (A, B) of the file is the nominal plant δ = 0, which must lie in
//! the box. The set of plants is the image of the box, a polytope whose vertices are the
//! images of the box's 2^k corners: A(δ) + B(δ)K is affine in δ for a fixed K, so a
//! property convex in (A, B) (an LMI in them) that holds at the corners holds on the set.

use crate::error::{Error, Result};
use nalgebra::DMatrix;

/// At most this many parameters (2^12 = 4096 corners).
pub const MAX_PARAMETERS: usize = 12;

/// One `[[uncertain]]` table as written.
#[derive(Debug, Clone, Default)]
pub struct ParameterSpec {
    /// `name`.
    pub name: Option<String>,
    /// `range = [lo, hi]`.
    pub range: Option<Vec<f64>>,
    /// `A`: A_i, as rows (zero when absent).
    pub a: Option<Vec<Vec<f64>>>,
    /// `B`: B_i, as rows (zero when absent).
    pub b: Option<Vec<Vec<f64>>>,
}

/// One uncertain parameter, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Its name (unique in the file).
    pub name: String,
    /// δ ∈ [lo, hi], lo < hi, 0 inside.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// ∂A/∂δ (n×n).
    pub a: DMatrix<f64>,
    /// ∂B/∂δ (n×m).
    pub b: DMatrix<f64>,
}

/// The affine uncertainty of a plant: A(δ) = A + Σ δ_i A_i, B(δ) = B + Σ δ_i B_i.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Uncertainty {
    /// The parameters, in file order.
    pub parameters: Vec<Parameter>,
}

impl Uncertainty {
    /// (A(δ), B(δ)) around the nominal (a, b).
    pub fn plant_at(&self, a: &DMatrix<f64>, b: &DMatrix<f64>, delta: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
        let (mut ad, mut bd) = (a.clone(), b.clone());
        for (p, d) in self.parameters.iter().zip(delta) {
            ad += &p.a * *d;
            bd += &p.b * *d;
        }
        (ad, bd)
    }

    /// The same parameters on a plant with `extra` states appended that no parameter moves
    /// (zero rows and columns of every A_i, zero rows of every B_i): the integrators of
    /// set-point tracking, whose rows −Ts C_t, I do not depend on δ.
    pub fn padded(&self, extra: usize) -> Uncertainty {
        let pad = |m: &DMatrix<f64>, cols: usize| {
            DMatrix::from_fn(m.nrows() + extra, cols, |i, j| match i < m.nrows() && j < m.ncols() {
                true => m[(i, j)],
                false => 0.0,
            })
        };
        Uncertainty {
            parameters: self
                .parameters
                .iter()
                .map(|p| Parameter {
                    a: pad(&p.a, p.a.ncols() + extra),
                    b: pad(&p.b, p.b.ncols()),
                    ..p.clone()
                })
                .collect(),
        }
    }

    /// The 2^k corners of the box, corner j taking hi_i where bit i of j is set.
    pub fn corners(&self) -> Vec<Vec<f64>> {
        let k = self.parameters.len();
        (0..1usize << k)
            .map(|j| {
                let pick = |(i, p): (usize, &Parameter)| if j >> i & 1 == 1 { p.hi } else { p.lo };
                self.parameters.iter().enumerate().map(pick).collect()
            })
            .collect()
    }

    /// (δ, A(δ), B(δ)) at each of the 2^k corners of the box, in [`Uncertainty::corners`]'s
    /// order, around the nominal (a, b).
    pub fn corner_plants(&self, a: &DMatrix<f64>, b: &DMatrix<f64>) -> Vec<Corner> {
        self.corners()
            .into_iter()
            .enumerate()
            .map(|(index, delta)| {
                let (a, b) = self.plant_at(a, b, &delta);
                Corner { index, delta, a, b }
            })
            .collect()
    }

    /// A corner's δ in words: "name = value, …" (the parameters' file order).
    pub fn describe(&self, delta: &[f64]) -> String {
        self.parameters
            .iter()
            .zip(delta)
            .map(|(p, d)| format!("{} = {d}", p.name))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// δ for uniform u ∈ [0, 1)^k: lo + u (hi − lo) per parameter.
    pub fn at_unit(&self, u: &[f64]) -> Vec<f64> {
        self.parameters
            .iter()
            .zip(u)
            .map(|(p, u)| p.lo + u * (p.hi - p.lo))
            .collect()
    }
}

/// One corner of the box with its plant: δ (every parameter at lo or hi), A(δ), B(δ).
#[derive(Debug, Clone, PartialEq)]
pub struct Corner {
    /// Its index j in [`Uncertainty::corners`] (bit i set: parameter i at hi).
    pub index: usize,
    /// δ.
    pub delta: Vec<f64>,
    /// A(δ).
    pub a: DMatrix<f64>,
    /// B(δ).
    pub b: DMatrix<f64>,
}

/// The `[[uncertain]]` tables of a parsed file (empty when absent).
pub fn parse(table: &toml::Table, origin: &str) -> Result<Vec<ParameterSpec>> {
    let Some(v) = table.get("uncertain") else {
        return Ok(Vec::new());
    };
    let err = |field: String, problem: String| Error::plant(origin, field, problem);
    let items = v
        .as_array()
        .ok_or_else(|| err("uncertain".into(), "expected [[uncertain]] tables".into()))?;
    let mut out = Vec::new();
    for (i, item) in items.iter().enumerate() {
        let field = |key: &str| format!("uncertain[{}].{key}", i + 1);
        let t = item
            .as_table()
            .ok_or_else(|| err(format!("uncertain[{}]", i + 1), "expected a table".into()))?;
        if let Some(k) = t.keys().find(|k| !["name", "range", "A", "B"].contains(&k.as_str())) {
            return Err(err(field(k), "unknown key (expected name, range, A or B)".into()));
        }
        let name = match t.get("name") {
            None => None,
            Some(toml::Value::String(s)) => Some(s.clone()),
            Some(_) => return Err(err(field("name"), "expected a string".into())),
        };
        let range = t
            .get("range")
            .map(|v| numbers(v).ok_or_else(|| err(field("range"), "expected [lo, hi], two numbers".into())))
            .transpose()?;
        let matrix = |key: &str| -> Result<Option<Vec<Vec<f64>>>> {
            t.get(key)
                .map(|v| {
                    let rows = v
                        .as_array()
                        .ok_or_else(|| err(field(key), "expected a matrix (an array of rows)".into()))?;
                    rows.iter()
                        .map(|r| numbers(r).ok_or_else(|| err(field(key), "expected rows of numbers".into())))
                        .collect()
                })
                .transpose()
        };
        out.push(ParameterSpec {
            name,
            range,
            a: matrix("A")?,
            b: matrix("B")?,
        });
    }
    Ok(out)
}

/// An array of TOML numbers (integers or floats) as f64.
fn numbers(v: &toml::Value) -> Option<Vec<f64>> {
    v.as_array()?
        .iter()
        .map(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)))
        .collect()
}

/// Checks the specs against the plant's n states and m inputs: a name each (unique), lo < hi
/// finite with 0 in [lo, hi], A_i n×n and B_i n×m with finite entries, at least one of them
/// given and nonzero; at most [`MAX_PARAMETERS`]. `discrete`: only a discrete-time file
/// may carry them (the affine form is in the discrete (A, B)).
pub fn validate(
    specs: Vec<ParameterSpec>,
    n: usize,
    m: usize,
    discrete: bool,
    origin: &str,
) -> Result<Option<Uncertainty>> {
    if specs.is_empty() {
        return Ok(None);
    }
    let err = |field: String, problem: String| Error::plant(origin, field, problem);
    if !discrete {
        return Err(err("uncertain".into(), "needs a discrete-time plant file: the affine form is in the discrete A and B (discretise the vertices first)".into()));
    }
    if specs.len() > MAX_PARAMETERS {
        return Err(err(
            "uncertain".into(),
            format!(
                "{} parameters exceed the limit of {MAX_PARAMETERS} (2^k corners)",
                specs.len()
            ),
        ));
    }
    let mut parameters: Vec<Parameter> = Vec::new();
    for (i, s) in specs.into_iter().enumerate() {
        let field = |key: &str| format!("uncertain[{}].{key}", i + 1);
        let name = s.name.ok_or_else(|| err(field("name"), "missing (required)".into()))?;
        if name.is_empty() || parameters.iter().any(|p| p.name == name) {
            return Err(err(field("name"), format!("{name:?} must be non-empty and unique")));
        }
        let range = s
            .range
            .ok_or_else(|| err(field("range"), "missing (required: [lo, hi])".into()))?;
        let [lo, hi] = range[..] else {
            return Err(err(
                field("range"),
                format!("expected [lo, hi], got {} numbers", range.len()),
            ));
        };
        if !(lo.is_finite() && hi.is_finite() && lo < hi && lo <= 0.0 && 0.0 <= hi) {
            return Err(err(
                field("range"),
                format!(
                    "[{lo}, {hi}] must be finite with lo < hi and lo <= 0 <= hi (the file's A, B are the plant at 0)"
                ),
            ));
        }
        let mat = |key: &str, rows: Option<Vec<Vec<f64>>>, r: usize, c: usize| -> Result<DMatrix<f64>> {
            let Some(rows) = rows else {
                return Ok(DMatrix::zeros(r, c));
            };
            if rows.len() != r || rows.iter().any(|row| row.len() != c) {
                let got = format!("{}x{}", rows.len(), rows.first().map_or(0, Vec::len));
                return Err(err(
                    field(key),
                    format!("must be {r}x{c} like the plant's {key}, got {got}"),
                ));
            }
            let m = DMatrix::from_fn(r, c, |i, j| rows[i][j]);
            match m.iter().find(|x| !x.is_finite()) {
                Some(x) => Err(err(field(key), format!("has the entry {x}, expected finite numbers"))),
                None => Ok(m),
            }
        };
        let (a, b) = (mat("A", s.a, n, n)?, mat("B", s.b, n, m)?);
        if a.amax() == 0.0 && b.amax() == 0.0 {
            return Err(err(
                field("A"),
                "A and B are both zero or missing: the parameter changes nothing".into(),
            ));
        }
        parameters.push(Parameter { name, lo, hi, a, b });
    }
    Ok(Some(Uncertainty { parameters }))
}
