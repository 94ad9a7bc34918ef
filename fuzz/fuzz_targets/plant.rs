//! Plant files: any bytes through the same steps as `plant::load` (UTF-8, `plant::parse`,
//! `plant::validate`). Errors are fine; a panic, a hang or an abort is a finding. Every
//! error must be one line.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    match ngdctl::plant::parse(text, "fuzz.toml").and_then(|spec| ngdctl::plant::validate(spec, "fuzz.toml")) {
        Ok(p) => assert!(p.n() >= 1 && p.n() <= ngdctl::plant::MAX_DIM),
        Err(e) => assert!(!e.to_string().chars().any(char::is_control), "error with a control character: {e:?}"),
    }
});
