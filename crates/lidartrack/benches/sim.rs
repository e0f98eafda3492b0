//! Simulator throughput: frames per second for full HDL-32E revolutions (69,440 rays at 10 Hz).
//! `cargo bench --bench sim`; criterion reports time per frame, frames/s = 1 / that, and the
//! element throughput line is in rays per second.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use lidartrack::sim::{Scenario, SimFrame, Simulator};

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("sim_frame");
    for name in ["paper-crossing", "crowd"] {
        let scenario = Scenario::builtin(name).unwrap();
        let mut sim = Simulator::new(&scenario, 1).unwrap();
        group.throughput(Throughput::Elements(sim.rays_per_frame() as u64));
        let mut frame = SimFrame::default();
        let n = sim.num_frames();
        let mut i = 0;
        group.bench_function(name, |b| {
            b.iter(|| {
                // Walk through the scenario so the scene content varies.
                sim.frame_into(i % n, &mut frame);
                i += 37;
                frame.scan.points.len()
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench
}
criterion_main!(benches);
