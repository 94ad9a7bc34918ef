//! Parameter grids for α: `START:STOP:COUNT` (linear), logarithmic `START:STOP:COUNT`,
//! or a comma list `0.01,0.018,0.025`.

use crate::error::{Error, Result};

/// Largest accepted number of grid points.
pub const MAX_POINTS: usize = 1_000_000;

/// How a `START:STOP:COUNT` spec is spaced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Spacing {
    /// Equal differences between neighbours.
    Linear,
    /// Equal ratios between neighbours.
    Log,
}

fn number(option: &str, spec: &str, tok: &str) -> Result<f64> {
    let t = tok.trim();
    let x: f64 = t
        .parse()
        .map_err(|_| Error::Usage(format!("{option} \"{spec}\": expected a number, found \"{t}\"")))?;
    if !x.is_finite() || x <= 0.0 {
        return Err(Error::Usage(format!(
            "{option} \"{spec}\": every alpha must be a finite number > 0, found \"{t}\""
        )));
    }
    Ok(x)
}

/// Parses `START:STOP:COUNT` (COUNT ≥ 1 points including both ends; COUNT = 1 gives START)
/// or, for [`Spacing::Linear`], a comma list. Values must be finite and > 0.
/// Log spacing: αᵢ = exp(ln START + (i/(COUNT−1))·(ln STOP − ln START)).
pub fn parse(option: &str, spec: &str, spacing: Spacing) -> Result<Vec<f64>> {
    let parts: Vec<&str> = spec.split(':').collect();
    match parts.len() {
        1 if spacing == Spacing::Linear => {
            let v = spec
                .split(',')
                .map(|t| number(option, spec, t))
                .collect::<Result<Vec<f64>>>()?;
            if v.len() > MAX_POINTS {
                return Err(Error::Usage(format!("{option}: at most {MAX_POINTS} values")));
            }
            Ok(v)
        }
        3 => {
            let (a, b) = (number(option, spec, parts[0])?, number(option, spec, parts[1])?);
            let c = parts[2].trim();
            let count: usize = c.parse().map_err(|_| {
                Error::Usage(format!(
                    "{option} \"{spec}\": COUNT must be a whole number ≥ 1, found \"{c}\""
                ))
            })?;
            if count == 0 || count > MAX_POINTS {
                return Err(Error::Usage(format!(
                    "{option} \"{spec}\": COUNT must be from 1 to {MAX_POINTS}, found {count}"
                )));
            }
            if count == 1 {
                return Ok(vec![a]);
            }
            let last = (count - 1) as f64;
            let (lo, hi) = (a.min(b), a.max(b));
            Ok((0..count)
                .map(|i| {
                    let s = i as f64 / last;
                    // Convex combinations, ends exact: `a + (b − a)·s` rounds to 0 at s = 1
                    // for 3.3e23:1e-300 (found by the fuzzer); clamped so that rounding
                    // never leaves [lo, hi] (every value stays finite and > 0).
                    let x = match (i, spacing) {
                        (0, _) => a,
                        (i, _) if i == count - 1 => b,
                        (_, Spacing::Linear) => (1.0 - s) * a + s * b,
                        // In logarithms, so that e.g. 1e-300:1e300 does not overflow.
                        (_, Spacing::Log) => ((1.0 - s) * a.ln() + s * b.ln()).exp(),
                    };
                    x.clamp(lo, hi)
                })
                .collect())
        }
        _ => Err(Error::Usage(format!(
            "{option} \"{spec}\": expected START:STOP:COUNT{}",
            if spacing == Spacing::Linear {
                " or a comma list such as 0.01,0.02"
            } else {
                ""
            }
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grids_end_exactly_at_their_ends_and_stay_positive() {
        // The fuzzer's case: a + (b − a)·1 rounded to 0.
        let v = parse("--alpha", "3.333333333333333e23:1e-300:6", Spacing::Linear).unwrap();
        assert_eq!((v[0], v[5]), (3.333333333333333e23, 1e-300));
        assert!(v.iter().all(|x| *x > 0.0), "{v:?}");
        let v = parse("--alpha-log", "5e-324:1e308:7", Spacing::Log).unwrap();
        assert_eq!((v[0], v[6]), (5e-324, 1e308));
        assert!(v.iter().all(|x| *x > 0.0 && x.is_finite()), "{v:?}");
    }

    #[test]
    fn linear_log_and_list() {
        assert_eq!(
            parse("--alpha", "0.01,0.018, 0.025", Spacing::Linear).unwrap(),
            [0.01, 0.018, 0.025]
        );
        let v = parse("--alpha", "0.005:0.05:10", Spacing::Linear).unwrap();
        assert_eq!(v.len(), 10);
        assert_eq!(v[0], 0.005);
        assert!((v[9] - 0.05).abs() < 1e-17);
        assert!((v[1] - 0.01).abs() < 1e-17);
        let l = parse("--alpha-log", "0.001:1:4", Spacing::Log).unwrap();
        for (x, want) in l.iter().zip([0.001, 0.01, 0.1, 1.0]) {
            assert!((x - want).abs() <= 1e-15 * want, "{x} {want}");
        }
        assert_eq!(parse("--alpha", "0.3:0.5:1", Spacing::Linear).unwrap(), [0.3]);
        let wide = parse("--alpha-log", "1e-300:1e300:3", Spacing::Log).unwrap();
        assert!(wide.iter().all(|x| x.is_finite() && *x > 0.0), "{wide:?}");
        assert!((wide[1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn errors_name_the_token() {
        let cases = [
            ("0.01:x:3", "expected a number, found \"x\""),
            ("0.01:0.1:0", "COUNT must be from 1"),
            ("0.01:0.1:2.5", "COUNT must be a whole number"),
            ("0.01:0.1", "expected START:STOP:COUNT"),
            ("-1,0.2", "finite number > 0, found \"-1\""),
            ("0.1,nan", "finite number > 0, found \"nan\""),
            ("", "expected a number, found \"\""),
        ];
        for (spec, want) in cases {
            let e = parse("--alpha", spec, Spacing::Linear).unwrap_err().to_string();
            assert!(e.contains(want), "{spec}: {e}");
            assert!(e.starts_with("--alpha \""), "{e}");
        }
        assert!(parse("--alpha-log", "0.1,0.2", Spacing::Log).is_err());
    }
}
