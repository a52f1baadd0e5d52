//! Workspace-level integration tests live in `tests/tests/`; this library
//! holds what several of them share.

use proptest::test_runner::Config as ProptestConfig;

/// The proptest configuration of the fuzz tests: `PROPTEST_CASES` cases per
/// property if set (and a number), else `default_cases`; no failure
/// persistence files (a failing case is printed with its seed instead).
pub fn proptest_config(default_cases: u32) -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default_cases);
    ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}
