//! The integration test harness: one test binary (`autotests = false` in Cargo.toml) that
//! declares every test module, so the suite links once. Helpers shared by the modules live
//! in `common` (fixtures, running the binary) and `support` (independent re-verification).
//!
//! The long randomised suites (`properties`, `recovery`, `strings`) run a reduced count by
//! default so a newcomer's `cargo test --release` answers in minutes; `NGDCTL_FULL_TESTS=1`
//! (set by `.ci/run`) runs the full counts.

mod common;
mod support {
    pub mod verify;
}

mod atomic;
mod c2d;
mod cli_conventions;
mod cli_design;
mod cli_limits;
mod cli_lqr;
mod cli_plant;
mod cli_sweep;
mod concurrency;
mod controller;
mod corpus;
mod dare_indefinite;
mod darex;
mod design_oracle;
mod doc_examples;
mod exit_codes;
mod figures;
mod ipm;
mod ipm_limits;
mod kalman;
mod layers;
mod limits;
mod limits_oracle;
mod lqr_oracle;
mod margins;
mod objectives;
mod outputs_doc;
mod progress;
mod properties;
mod recovery;
mod robust;
mod robust_design;
mod strings;
mod theory;
mod tracking;
