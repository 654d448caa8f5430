//! Mesh benchmarks: building the tables of one wear level (wear evolution in `wear_steps`
//! load-redistribution steps + stiffness + tables; target ≤ 1 s in release), and one table
//! sample (the dynamics calls it four times per RK4 step, ~10⁶ times per simulated second).
//!
//! With faults (issue target: all tables of a default gearbox with faults ≤ 1 s, ≤ 64 MB):
//! `tables_faulted_3e8` builds the worn tables with ISO class 6 pitch deviations, a run-out and
//! a root crack, a spall and a chipped tip on three teeth (`telemetry::mesh_tables`); the heap
//! the per-tooth layer adds is printed once.
//!
//! Run: `cargo bench --bench mesh`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use gearbox_sim::config::load;
use gearbox_sim::gear::mesh::MeshModel;

fn bench(c: &mut Criterion) {
    let params = load(None, &[]).expect("defaults validate");
    let model = MeshModel::new(&params.mesh_params());
    let mut g = c.benchmark_group("mesh");
    g.sample_size(10);
    g.bench_function("tables_healthy", |b| {
        b.iter(|| black_box(model.tables_for_wear(black_box(0.0))))
    });
    g.bench_function("tables_wear_3e8", |b| {
        b.iter(|| black_box(model.tables_for_wear(black_box(3e8))))
    });
    let faulted = load(
        None,
        &[
            "gear_accuracy_grade=6".into(),
            "pinion_runout_um=20".into(),
            "pinion_crack_depth_mm=1.0".into(),
            "pinion_crack_tooth=3".into(),
            "pinion_spall_length_mm=2".into(),
            "pinion_spall_width_mm=5".into(),
            "pinion_spall_tooth=9".into(),
            "wheel_chip_depth_mm=0.4".into(),
            "wheel_chip_tooth=20".into(),
        ],
    )
    .expect("faults validate");
    let t = gearbox_sim::telemetry::mesh_tables(&faulted, 3e8).expect("tables");
    eprintln!(
        "per-tooth layer: hunting period {} mesh periods, {} faulted-pair curves, {} bytes of heap",
        t.hunting_period(),
        t.teeth().map_or(0, |l| l.curve_count()),
        t.teeth().map_or(0, |l| l.heap_bytes())
    );
    g.bench_function("tables_faulted_3e8", |b| {
        b.iter(|| {
            black_box(gearbox_sim::telemetry::mesh_tables(
                &faulted,
                black_box(3e8),
            ))
        })
    });
    g.finish();
    let tables = model.tables_for_wear(1e8);
    let mut phase = 0.0f64;
    c.bench_function("mesh_table_sample", |b| {
        b.iter(|| {
            phase += 0.000_732_1;
            black_box(tables.sample(black_box(phase)))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
