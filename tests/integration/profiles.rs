//! The shipped configuration profiles (`config/*.toml`): each is a valid configuration that the
//! command accepts, differs from the defaults (or it would not need shipping) and is documented
//! in `config/README.md`.

use std::path::PathBuf;
use std::process::Command;

fn profiles() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("config");
    let mut out: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    out.sort();
    out
}

fn config(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_lidartrack"))
        .arg("config")
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn every_shipped_profile_passes_config_check_and_changes_a_default() {
    let files = profiles();
    assert!(files.len() >= 2, "profiles found: {files:?}");
    let (ok, defaults, e) = config(&["--print-default"]);
    assert!(ok, "{e}");
    let readme =
        std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("config/README.md"))
            .unwrap();
    for f in files {
        let (ok, effective, e) = config(&["--check", f.to_str().unwrap()]);
        assert!(ok, "{}: {e}", f.display());
        assert_ne!(effective, defaults, "{} changes nothing", f.display());
        let name = f.file_name().unwrap().to_str().unwrap();
        assert!(
            readme.contains(&format!("[`{name}`]({name})")),
            "config/README.md does not list {name}"
        );
    }
}

#[test]
fn a_profile_with_an_unknown_field_fails_the_check() {
    // So the test above can fail: the check refuses what it does not know.
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("typo.toml");
    std::fs::write(&p, "[tracking]\nmax_coast = 2.0\n").unwrap();
    let (ok, _, e) = config(&["--check", p.to_str().unwrap()]);
    assert!(!ok && e.contains("max_coast"), "{e}");
}
