//! Helpers of the integration tests: finding the real data and the Python interpreter that holds
//! the independent reference packages.
//!
//! Rules: with `LIDARTRACK_TEST_DATA` unset, tests that need real data print a skip message and
//! pass, so a user's clone stays green; with it set, a missing file is a failure. The same holds
//! for `LIDARTRACK_PYTHON` (a Python with numpy, scikit-learn, motmetrics, trackeval, mcap): unset,
//! `.venv/bin/python` in the repository is used if present, else the test skips with a message.

use std::path::PathBuf;

/// The shared data folder, or `None` (after printing why the test is skipped).
/// Panics when the variable is set but the folder does not exist.
pub fn data_dir(test: &str) -> Option<PathBuf> {
    match std::env::var_os("LIDARTRACK_TEST_DATA") {
        Some(dir) => {
            let dir = PathBuf::from(dir);
            assert!(
                dir.is_dir(),
                "LIDARTRACK_TEST_DATA={} is not a folder",
                dir.display()
            );
            Some(dir)
        }
        None => {
            eprintln!("SKIP {test}: LIDARTRACK_TEST_DATA is not set (see README, Tests)");
            None
        }
    }
}

/// A file under the shared data folder; panics when the folder is given but the file is missing.
pub fn data_file(test: &str, relative: &str) -> Option<PathBuf> {
    let path = data_dir(test)?.join(relative);
    assert!(
        path.exists(),
        "{test}: {} is missing from LIDARTRACK_TEST_DATA",
        path.display()
    );
    Some(path)
}

/// The Python interpreter with the reference packages, or `None` (after printing why).
/// Panics when `LIDARTRACK_PYTHON` is set but does not exist.
pub fn python(test: &str) -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("LIDARTRACK_PYTHON") {
        let p = PathBuf::from(p);
        assert!(
            p.exists(),
            "LIDARTRACK_PYTHON={} does not exist",
            p.display()
        );
        return Some(p);
    }
    let venv = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    if venv.exists() {
        return Some(venv);
    }
    eprintln!(
        "SKIP {test}: no Python reference environment (set LIDARTRACK_PYTHON or run .ci/setup-python)"
    );
    None
}
