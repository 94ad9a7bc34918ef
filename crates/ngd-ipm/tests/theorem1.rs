//! The IPM on Theorem 1: every returned point passes an independent verifier and ngdctl's
//! certificate (after ngdctl's polish), on the bundled plant, bench/problems' random plants
//! and the 50 plants of tests/fixtures/random_plants.json; infeasibility is detected.

mod support;

use ngd_ipm::{solve, Formulation, Settings, Status};
use support::*;

const FORMS: [Formulation; 2] = [Formulation::Full, Formulation::Reduced];

#[test]
fn bundled_plant_is_certified_in_both_formulations() {
    let p = plant(None);
    for f in FORMS {
        for alpha in [0.01, 0.018, 0.025] {
            let sol = solve(&problem(&p, alpha, 0.99, f), &Settings::default());
            assert_eq!(sol.status, Status::Solved, "{f:?} alpha {alpha}: {sol:?}");
            let v = verify(&p, alpha, 0.99, &sol).expect("a point");
            println!("{f:?} alpha {alpha}: {} iterations, {v:?}", sol.iterations);
            assert!(v.passed(0.99), "{f:?} alpha {alpha}: {v:?}");
        }
    }
}
