//! The cost of recording: the telemetry driver (the 24-DOF model with its five accelerometer
//! chains and two tachometers) for 20 blocks (0.2 s simulated, default scenario) with and
//! without writing them into a bag (zstd, created and finished within the iteration: what
//! `simulate` does). Target: recording on at most 5 % slower than off.
//!
//! Besides the criterion medians, a paired measurement alternates off / on runs (15 pairs,
//! order swapped every pair, so load drift on a shared machine cancels) and prints the median
//! of the on/off ratios: `cargo bench --bench recording`.

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use criterion::Criterion;
use gearbox_sim::bag::{BagOptions, QosProfile, TelemetryRecorder};
use gearbox_sim::config::load;
use gearbox_sim::gear::mesh::MeshModel;
use gearbox_sim::telemetry::Telemetry;

const BLOCKS: usize = 20;

fn telemetry() -> Telemetry {
    let p = load(None, &[]).expect("default params");
    let tables = MeshModel::new(&p.mesh_params()).tables_for_wear(0.0);
    Telemetry::new(&p, tables).expect("telemetry")
}

/// `BLOCKS` blocks, into a new bag at `dir` when given.
fn run(tele: &mut Telemetry, dir: Option<&Path>) {
    let mut out = Vec::new();
    let mut rec = dir.map(|d| {
        let _ = std::fs::remove_dir_all(d);
        TelemetryRecorder::create(d, BagOptions::default(), "/", QosProfile::reliable(10))
            .expect("bag")
    });
    for _ in 0..BLOCKS {
        out.clear();
        tele.next_block(&mut out).expect("block");
        let t = (tele.simulation().time() * 1e9).round() as u64;
        if let Some(r) = rec.as_mut() {
            r.write_block(t, &out).expect("write");
        }
        black_box(&out);
    }
    if let Some(r) = rec {
        black_box(r.finish().expect("finish"));
    }
}

fn paired_ratio(dir: &Path) {
    let mut tele = telemetry();
    run(&mut tele, None); // warm-up: past the start, caches warm
    let mut ratios = Vec::new();
    let (mut off_s, mut on_s) = (Vec::new(), Vec::new());
    for pair in 0..15 {
        let mut time = |bag: bool| {
            let t = Instant::now();
            run(&mut tele, bag.then_some(dir));
            t.elapsed().as_secs_f64()
        };
        let (off, on) = if pair % 2 == 0 {
            let off = time(false);
            (off, time(true))
        } else {
            let on = time(true);
            (time(false), on)
        };
        ratios.push(on / off);
        off_s.push(off);
        on_s.push(on);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (r, off, on) = (median(&mut ratios), median(&mut off_s), median(&mut on_s));
    println!(
        "recording paired: {BLOCKS} blocks, 15 pairs: median off {:.1} ms, on {:.1} ms, \
         median on/off ratio {r:.4} ({:+.2} %; target ≤ +5 %)",
        off * 1e3,
        on * 1e3,
        (r - 1.0) * 100.0
    );
}

fn main() {
    let dir = std::env::temp_dir().join(format!("gearbox-sim-bench-rec-{}", std::process::id()));
    paired_ratio(&dir);
    let mut c = Criterion::default().sample_size(10).configure_from_args();
    let mut group = c.benchmark_group("telemetry_20_blocks");
    let mut tele = telemetry();
    group.bench_function("recording_off", |b| b.iter(|| run(&mut tele, None)));
    group.bench_function("recording_on_zstd", |b| {
        b.iter(|| run(&mut tele, Some(&dir)))
    });
    group.finish();
    c.final_summary();
    let _ = std::fs::remove_dir_all(&dir);
}
