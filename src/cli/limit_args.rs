//! `--u-max LIST` and `--x-max LIST` of `design`, `sweep`, `compare` and `certify`: input and
//! state limits that override the plant file's `input_limits` / `state_limits` (docs/theory.md
//! (e)). Parsed once (the numbers, by clap) and checked against the plant's m and n when it is
//! loaded, both by [`crate::limits::check_list`], the one validation of a limit list.

use crate::error::{Error, Result};
use crate::limits::check_list;
use crate::plant::Plant;
use clap::Args;

/// A comma-separated list of limits as given: each entry > 0 and finite, or `inf`.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitList(pub Vec<f64>);

/// `--u-max` and `--x-max`.
#[derive(Debug, Clone, Args)]
pub struct LimitArgs {
    /// Input limits |u_i| <= ū_i along the noise-free response from the plant's x0 set, in
    /// input units: one value for every input or exactly m values, comma-separated; `inf` =
    /// unlimited. Overrides the plant file's `input_limits`.
    #[arg(long = "u-max", value_name = "LIST", value_parser = parse_list, allow_negative_numbers = true)]
    pub u_max: Option<LimitList>,
    /// State limits |x_j| <= x̄_j along the noise-free response from the plant's x0 set, in
    /// state units: one value for every state or exactly n values; `inf` = unlimited.
    /// Overrides the plant file's `state_limits`.
    #[arg(long = "x-max", value_name = "LIST", value_parser = parse_list, allow_negative_numbers = true)]
    pub x_max: Option<LimitList>,
}

/// Parses `10`, `10,inf` or `0.5, 0.3, inf, inf` (spaces allowed); entries are checked by
/// [`check_list`] (> 0, not NaN).
pub fn parse_list(s: &str) -> std::result::Result<LimitList, String> {
    let values = s
        .split(',')
        .map(|t| {
            let t = t.trim();
            match t.to_ascii_lowercase().as_str() {
                "inf" | "+inf" | "infinity" => Ok(f64::INFINITY),
                _ => t
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| format!("expected comma-separated numbers > 0 or inf, found {t:?}")),
            }
        })
        .collect::<std::result::Result<Vec<f64>, String>>()?;
    check_list(&values, values.len(), false).map(LimitList)
}

impl LimitArgs {
    /// Overwrites `plant.limits` with the given lists (one value: the same limit for every
    /// input or state). A list of the wrong length is a usage error naming the option.
    pub fn apply(&self, plant: &mut Plant) -> Result<()> {
        let check = |option: &str, list: &LimitList, len: usize, what: &str| {
            check_list(&list.0, len, true)
                .map_err(|p| Error::Usage(format!("{option} {}: {p} (the plant has {what} = {len})", show(list))))
        };
        if let Some(u) = &self.u_max {
            plant.limits.inputs = check("--u-max", u, plant.m(), "m")?;
        }
        if let Some(x) = &self.x_max {
            plant.limits.states = check("--x-max", x, plant.n(), "n")?;
        }
        Ok(())
    }
}

/// The finite limits in words, `|u| <= 10 V, |delta| <= 0.2 rad`, and the x0 set:
/// `x0 set: [0, 0.1, 0, 0]`; None when no limit is finite.
pub fn describe(plant: &Plant) -> Option<String> {
    if !plant.limits.is_active() {
        return None;
    }
    let bound = |names: &[String], units: &[String], values: &[f64]| -> Vec<String> {
        names
            .iter()
            .zip(units)
            .zip(values)
            .filter(|(_, v)| v.is_finite())
            .map(|((n, u), v)| {
                format!(
                    "|{n}| <= {}{}",
                    crate::format::shortest(*v),
                    super::outputs::unit_suffix(u)
                )
            })
            .collect()
    };
    let mut all = bound(&plant.inputs, &plant.input_units, &plant.limits.inputs);
    all.extend(bound(&plant.states, &plant.state_units, &plant.limits.states));
    let points: Vec<String> = plant
        .x0
        .iter()
        .map(|x| {
            format!(
                "[{}]",
                x.iter()
                    .map(|v| crate::format::shortest(*v))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
        .collect();
    Some(format!(
        "limits: {}; x0 set: {} ({})",
        all.join(", "),
        points.join(", "),
        crate::report::LIMIT_GUARANTEE
    ))
}

/// The list as typed back to the user: `10,inf`.
fn show(list: &LimitList) -> String {
    list.0
        .iter()
        .map(|v| crate::format::shortest(*v))
        .collect::<Vec<_>>()
        .join(",")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_parse_and_bad_entries_are_refused() {
        assert_eq!(parse_list("10").unwrap(), LimitList(vec![10.0]));
        assert_eq!(
            parse_list("0.5, inf,Inf,3e-1").unwrap(),
            LimitList(vec![0.5, f64::INFINITY, f64::INFINITY, 0.3])
        );
        for bad in ["0", "-1", "nan", "-inf", "", "1,,2", "ten", "1;2"] {
            assert!(parse_list(bad).is_err(), "{bad:?}");
        }
        assert!(parse_list("0").unwrap_err().contains("entry 1"));
    }

    #[test]
    fn apply_broadcasts_and_checks_the_length() {
        let mut plant = crate::plant::load(None).unwrap();
        let args = LimitArgs {
            u_max: Some(LimitList(vec![10.0])),
            x_max: Some(LimitList(vec![f64::INFINITY, 0.2, f64::INFINITY, f64::INFINITY])),
        };
        args.apply(&mut plant).unwrap();
        assert_eq!(plant.limits.inputs, vec![10.0]);
        assert_eq!(plant.limits.states[1], 0.2);
        let wrong = LimitArgs {
            u_max: None,
            x_max: Some(LimitList(vec![1.0, 2.0])),
        };
        let e = wrong.apply(&mut plant).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert_eq!(
            e.to_string(),
            "--x-max 1,2: has 2 entries, expected 4 (or one for all) (the plant has n = 4)"
        );
    }
}
