//! Bounded property tests over arbitrary text (issue 8; the unbounded search is the
//! cargo-fuzz targets in fuzz/): plant files through `plant::parse` + `plant::validate`,
//! the `--lqr` and `--alpha` spec parsers, and option values through the binary. Nothing
//! may panic; every error is one printable line (no newline, no control character);
//! whatever is accepted satisfies the documented invariants.
//!
//! Fixed seed, like tests/properties.rs; `NGDCTL_PROPTEST_SEED=random` explores.

use crate::common::*;
use ngdctl::grid::{self, Spacing};
use ngdctl::plant;
use proptest::prelude::*;

/// One printable line.
fn one_line(e: &ngdctl::Error) -> std::result::Result<(), TestCaseError> {
    let m = e.to_string();
    prop_assert!(!m.is_empty() && !m.chars().any(char::is_control), "{m:?}");
    Ok(())
}

/// The bundled plant file with random edits: each edit replaces a byte range with a
/// fragment that is common in TOML and in this schema, so most files stay close to valid.
fn mutated_plant() -> impl Strategy<Value = String> {
    let common = prop::sample::select(vec![
        "",
        "[",
        "]",
        ",",
        "\n",
        "=",
        "\"",
        "nan",
        "-inf",
        "1e308",
        "1e-320",
        "0",
        "-1",
        "[[1.0]]",
        "[]",
        "W = 1e-4",
        "time = \"continuous\"",
        "sample_time = 0",
        "x0 = [1, 2]",
        "states = [\"a\", \"a\"]",
    ])
    .prop_map(String::from);
    let fragments = prop_oneof![4 => common, 1 => "[0-9.eE+-]{1,12}", 1 => "(?s:.){1,8}"];
    let text = plant::BUNDLED_QUBE_SERVO2;
    prop::collection::vec((0..text.len(), 0usize..40, fragments), 1..6).prop_map(move |edits| {
        let mut s = text.as_bytes().to_vec();
        for (at, len, frag) in edits {
            let at = at.min(s.len());
            let end = (at + len).min(s.len());
            s.splice(at..end, frag.bytes());
        }
        String::from_utf8_lossy(&s).into_owned()
    })
}

fn check_plant_text(text: &str) -> std::result::Result<(), TestCaseError> {
    match plant::parse(text, "p.toml").and_then(|s| plant::validate(s, "p.toml")) {
        Ok(p) => {
            let n = p.n();
            prop_assert!((1..=plant::MAX_DIM).contains(&n) && (1..=plant::MAX_DIM).contains(&p.m()));
            prop_assert_eq!(p.b.nrows(), n);
            prop_assert_eq!(p.w.shape(), (n, n));
            prop_assert!(p.a.iter().chain(p.b.iter()).chain(p.w.iter()).all(|x| x.is_finite()));
            prop_assert!(p.sample_time.is_finite() && p.sample_time > 0.0);
            prop_assert_eq!(p.states.len(), n);
            prop_assert_eq!(p.x0[0].len(), n);
            prop_assert!(
                nalgebra::Cholesky::new(p.w.clone()).is_some(),
                "W must be positive definite"
            );
        }
        Err(e) => one_line(&e)?,
    }
    Ok(())
}

proptest! {
    #![proptest_config(crate::common::proptest_config(256, 256, 1213))]

    #[test]
    fn arbitrary_text_as_a_plant_file_is_a_plant_or_a_one_line_error(text in "(?s:.){0,300}") {
        check_plant_text(&text)?;
    }

    #[test]
    fn edited_plant_files_are_a_plant_or_a_one_line_error(text in mutated_plant()) {
        check_plant_text(&text)?;
    }

    #[test]
    fn weight_specs_parse_back_or_fail_in_one_line(
        spec in prop_oneof!["(?s:.){0,40}", "(Q|R|q|r|=|,|I|i|diag|\\(|\\)|[0-9.eE+-]{1,6}| ){0,14}"]
    ) {
        match ngdctl::weights::parse_weight_spec(&spec) {
            Ok(w) => {
                let again = ngdctl::weights::parse_weight_spec(&w.to_string());
                prop_assert_eq!(again.ok(), Some(w.clone()), "canonical text {} of {:?}", w, spec);
                prop_assert!(w.label.len() <= ngdctl::weights::MAX_LABEL);
                prop_assert!(w.label.bytes().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || b"._-".contains(&c)));
                if let Err(e) = w.to_weights(3, 2) {
                    one_line(&e)?;
                }
            }
            Err(e) => one_line(&e)?,
        }
    }

    #[test]
    fn alpha_grids_are_positive_and_bounded_or_fail_in_one_line(
        spec in prop_oneof!["(?s:.){0,30}", "([0-9.eE+-]{1,8}(:|,)){0,3}[0-9.eE+-]{0,8}"],
        log in any::<bool>(),
    ) {
        let spacing = if log { Spacing::Log } else { Spacing::Linear };
        match grid::parse("--alpha", &spec, spacing) {
            Ok(v) => prop_assert!(
                !v.is_empty() && v.len() <= grid::MAX_POINTS && v.iter().all(|a| a.is_finite() && *a > 0.0),
                "{:?} → {:?}", spec, v
            ),
            Err(e) => one_line(&e)?,
        }
    }
}

/// The exit codes `design --alpha 0.018 OPTION VALUE` may give, from the documented rules:
/// 2 for a value the option refuses; 0 for one it accepts, or also the numerical codes 5–7
/// where the value is valid but extreme (α outside [1e-4, 1e4], λ below 0.05, where the
/// numerical minimum λ lies: docs/theory.md (d)).
fn expected_codes(option: &str, value: &str) -> &'static [i32] {
    const OK: &[i32] = &[0];
    const USAGE: &[i32] = &[2];
    const NUMERICAL: &[i32] = &[0, 5, 6, 7];
    match option {
        "--alpha" => match value.parse::<f64>() {
            Ok(a) if a.is_finite() && (1e-4..=1e4).contains(&a) => OK,
            Ok(a) if a.is_finite() && a > 0.0 => NUMERICAL,
            _ => USAGE,
        },
        "--lambda" if value.eq_ignore_ascii_case("min") => OK,
        "--lambda" => match value.parse::<f64>() {
            Ok(l) if (0.05..1.0).contains(&l) => OK,
            Ok(l) if l > 0.0 && l < 1.0 => NUMERICAL,
            _ => USAGE,
        },
        // --plot-size requires --plot, which the test never gives.
        "--plot-size" => USAGE,
        "--formulation" if value == "full" || value == "reduced" => OK,
        "--steps" => match value.parse::<usize>() {
            Ok(n) if n <= ngdctl::cli::MAX_STEPS => OK,
            _ => USAGE,
        },
        _ => USAGE,
    }
}

proptest! {
    #![proptest_config(crate::common::proptest_config(64, 256, 1213))]

    /// Option values through the real command line: the exit code is the one the documented
    /// rules give for that value ([`expected_codes`]) and stderr is one printable line.
    #[test]
    fn option_values_give_a_documented_exit_code_and_one_line(
        (option, value) in prop_oneof![
            (
                prop_oneof![Just("--alpha"), Just("--lambda"), Just("--plot-size"), Just("--formulation")],
                prop_oneof![
                    "\\PC{0,20}",
                    "[0-9.eE+-]{1,10}",
                    Just("min".to_string()),
                    // Numbers on both sides of every documented bound (0, 0.05, 1, 1e-4, 1e4).
                    (-2.0f64..3.0).prop_map(|x| x.to_string()),
                    (-8i32..8).prop_map(|e| format!("1e{e}")),
                ],
            ),
            // Small step counts only: a valid huge one is a long (correct) run, not a test.
            (Just("--steps"), prop_oneof!["[0-9]{1,4}", "\\PC{0,10}", "-[0-9]{1,3}", "[0-9]{9,12}"]),
        ],
    ) {
        let dir = tempfile::tempdir().unwrap();
        let mut args = vec!["design", "--out", "o", "--quiet"];
        if option != "--alpha" {
            args.extend(["--alpha", "0.018"]);
        }
        args.extend([option, value.as_str()]);
        let o = run_in(dir.path(), &args);
        let (_, err) = text(&o);
        let code = o.status.code();
        let want = expected_codes(option, &value);
        prop_assert!(
            code.is_some_and(|c| want.contains(&c)),
            "{:?}: exit {:?}, expected one of {:?}: {}", args, code, want, err
        );
        if code == Some(0) {
            prop_assert!(dir.path().join("o/summary.json").is_file());
        } else {
            prop_assert_eq!(err.lines().count(), 1, "{:?}: {}", args, err);
            prop_assert!(err.starts_with("ngdctl: error: "), "{}", err);
            prop_assert!(!err.trim_end().chars().any(char::is_control), "{:?}", err);
            prop_assert!(!err.contains("panicked"), "{}", err);
            prop_assert!(!dir.path().join("o").exists(), "files written on failure: {:?}", args);
        }
    }
}
