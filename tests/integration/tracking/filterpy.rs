//! The Kalman steps against filterpy (an independent implementation): the same sequence of
//! predictions with varying Δt and position updates, with filterpy's own white-acceleration
//! `Q_continuous_white_noise` and its Joseph-form update. Skips without the Python environment.

use std::io::Write;
use std::process::{Command, Stdio};

use lidartrack::track::kalman::{self, Covariance, State};

const SCRIPT: &str = r#"
import json, sys
import numpy as np
from filterpy.kalman import KalmanFilter
from filterpy.common import Q_continuous_white_noise
d = json.load(sys.stdin)
kf = KalmanFilter(dim_x=4, dim_z=2)
kf.x = np.array(d["x0"], dtype=float).reshape(4, 1)
kf.P = np.array(d["p0"], dtype=float)
kf.H = np.array([[1, 0, 0, 0], [0, 1, 0, 0]], dtype=float)
kf.R = np.eye(2) * d["r"]
out = []
for dt, z in zip(d["dts"], d["zs"]):
    kf.F = np.array([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float)
    # order_by_dim=False: state ordered [x, y, vx, vy] like ours.
    kf.Q = Q_continuous_white_noise(dim=2, dt=dt, spectral_density=d["q"], block_size=2,
                                    order_by_dim=False)
    kf.predict()
    kf.update(np.array(z, dtype=float))
    out.append({"x": kf.x.ravel().tolist(), "p": kf.P.ravel().tolist()})
print(json.dumps(out))
"#;

#[test]
fn kalman_matches_filterpy() {
    let Some(python) = crate::common::python("kalman_matches_filterpy") else {
        return;
    };
    let (q, r) = (0.7, 0.03);
    let x0 = [1.0, -2.0, 0.5, 0.2];
    let p0 = [
        [0.5, 0.1, 0.0, 0.0],
        [0.1, 0.4, 0.0, 0.0],
        [0.0, 0.0, 2.0, 0.3],
        [0.0, 0.0, 0.3, 1.5],
    ];
    // Irregular time steps, as when scans are dropped or the rate changes.
    let dts: Vec<f64> = (0..40)
        .map(|k| 0.05 + 0.02 * ((k * 7) % 9) as f64)
        .collect();
    let zs: Vec<[f64; 2]> = (0..40)
        .map(|k| {
            let t = k as f64 * 0.1;
            [1.0 + 0.6 * t + 0.05 * (k as f64).sin(), -2.0 + 0.3 * t * t]
        })
        .collect();
    let input = serde_json::json!({ "x0": x0, "p0": p0, "q": q, "r": r, "dts": dts, "zs": zs });
    let mut child = Command::new(&python)
        .args(["-c", SCRIPT])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start python");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.to_string().as_bytes())
        .unwrap();
    let output = child.wait_with_output().unwrap();
    assert!(
        output.status.success(),
        "filterpy script failed (is filterpy installed? see .ci/requirements.txt): {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let reference: Vec<serde_json::Value> = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(reference.len(), dts.len());

    let mut x = State::from_row_slice(&x0);
    let mut p = Covariance::from_fn(|i, j| p0[i][j]);
    for (k, (dt, z)) in dts.iter().zip(&zs).enumerate() {
        kalman::predict(&mut x, &mut p, *dt, q);
        assert!(kalman::update(&mut x, &mut p, *z, r));
        let rx: Vec<f64> = serde_json::from_value(reference[k]["x"].clone()).unwrap();
        let rp: Vec<f64> = serde_json::from_value(reference[k]["p"].clone()).unwrap();
        for i in 0..4 {
            assert!(
                (x[i] - rx[i]).abs() < 1e-9,
                "step {k} x[{i}]: {} vs {}",
                x[i],
                rx[i]
            );
            for j in 0..4 {
                assert!(
                    (p[(i, j)] - rp[i * 4 + j]).abs() < 1e-9,
                    "step {k} P[{i}][{j}]: {} vs {}",
                    p[(i, j)],
                    rp[i * 4 + j]
                );
            }
        }
    }
}
