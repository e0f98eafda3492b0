//! The live ROS 2 node against Cyclone DDS, an independent DDS implementation (its Python
//! binding, `tests/py/ros2_node_check.py`): the messages byte for byte, the tracks equal to
//! `run`'s on the same scans, and bad input counted while the node goes on.
//!
//! Network rule: every test that starts a DDS participant runs inside a network namespace of
//! its own (`unshare --net`, only loopback up, multicast routed to it), so no packet leaves the
//! machine and parallel tests do not discover each other.

mod codec;
mod node;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The Python with cyclonedds, or `None` (the test skips, saying why).
pub fn cyclone_python(test: &str) -> Option<PathBuf> {
    let py = crate::common::python(test)?;
    let ok = Command::new(&py)
        .args(["-c", "import cyclonedds, numpy"])
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        // The CI environment installs it (.ci/requirements.txt): there its absence is a failure.
        assert!(
            std::env::var_os("LIDARTRACK_PYTHON").is_none(),
            "{test}: LIDARTRACK_PYTHON={} has no cyclonedds (pip install cyclonedds numpy)",
            py.display()
        );
        eprintln!("SKIP {test}: {} has no cyclonedds", py.display());
        return None;
    }
    Some(py)
}

pub fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py/ros2_node_check.py")
}

/// Runs `args` inside a new network namespace with only loopback, multicast on it; as root
/// with `unshare --net`, else with a user namespace mapping this user to root.
pub fn in_netns(args: &[&std::ffi::OsStr]) -> Output {
    let setup = "ip link set lo up && ip link set lo multicast on && \
                 ip route add 224.0.0.0/4 dev lo && exec \"$@\"";
    let mut last = None;
    for prefix in [&["--net"][..], &["--net", "--map-root-user"][..]] {
        let out = Command::new("unshare")
            .args(prefix)
            .args(["sh", "-c", setup, "sh"])
            .args(args)
            .output()
            .expect("unshare runs (util-linux)");
        let err = String::from_utf8_lossy(&out.stderr);
        if out.status.success() || !err.contains("unshare failed") {
            return out;
        }
        last = Some(out);
    }
    last.expect("tried")
}

pub fn show(out: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}
