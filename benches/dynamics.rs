//! Benchmarks of the 24-DOF model: one right-hand-side evaluation, one RK4 step, and the
//! real-time factor (simulated seconds per wall second) of the default scenario (5818 rpm,
//! default params, healthy tables) on one core; the bearing kernel, RHS and step also with a
//! 1 mm outer-race spall on bearing 1 (`*_outer_defect`, 1 % cage slip); the RK4 step also
//! with every kind of fault at once (`rk4_step_faulted`: per-tooth tables of ISO 1328 grade 6,
//! a 1 mm root crack on pinion tooth 7, the 1 mm outer-race spall on bearing 1), and the three
//! step costs interleaved on the same machine in the same run (issue 10: faulted ≤ 1.15 ×
//! healthy), with the default run at wear level N_s = 2e8 beside them.
//!
//! `cargo bench --no-default-features --bench dynamics`

use std::hint::black_box;
use std::time::Instant;

use criterion::Criterion;
use gearbox_sim::config::load;
use gearbox_sim::dynamics::bearing::{BearingDefect, DefectKind};
use gearbox_sim::dynamics::rk4::OdeSystem;
use gearbox_sim::dynamics::{CageSlip, Simulation, N_STATE};
use gearbox_sim::gear::mesh::MeshModel;

fn simulation() -> Simulation {
    simulation_with(false)
}

/// The default run, with a 1 mm × 0.1 mm outer-race spall at bearing 1's load-zone centre.
fn simulation_with(defect: bool) -> Simulation {
    simulation_at(defect, 0.0)
}

/// The default run at wear level N_s = `wear_cycles`, with the bearing-1 spall if `defect`.
fn simulation_at(defect: bool, wear_cycles: f64) -> Simulation {
    let p = load(None, &[]).expect("defaults validate");
    let tables = MeshModel::new(&p.mesh_params()).tables_for_wear(wear_cycles);
    let mut sim = Simulation::new(&p.gearbox_params(), tables);
    if defect {
        let d = BearingDefect {
            bearing: 0,
            kind: DefectKind::Outer,
            width: 1e-3,
            depth: 1e-4,
            angle: sim.model().load_zone_angle(0),
        };
        sim.set_bearing_defects(&[d], CageSlip::default())
            .expect("valid defect");
    }
    // Past the start transient: a representative loaded state.
    sim.advance(20_000).expect("default run is finite");
    sim
}

/// The keys of the faulted case.
const FAULTS: [&str; 4] = [
    "gear_accuracy_grade=6",
    "pinion_crack_tooth=7",
    "pinion_crack_depth_mm=1.0",
    "bearing1_outer_race_defect_mm=1.0",
];

/// The default run with per-tooth tables (grade 6), a pinion root crack and a bearing-1
/// outer-race spall, built as the CLI and the node build it.
fn faulted_simulation() -> Simulation {
    let overrides: Vec<String> = FAULTS.iter().map(|s| s.to_string()).collect();
    let p = load(None, &overrides).expect("the faults validate");
    let tables = gearbox_sim::telemetry::mesh_tables(&p, 0.0).expect("tables");
    let mut sim = gearbox_sim::telemetry::faulted_simulation(&p, tables).expect("valid defects");
    sim.advance(20_000).expect("faulted run is finite");
    sim
}

fn benches(c: &mut Criterion) {
    for defect in [false, true] {
        bench_case(c, defect);
    }
    let mut sim = faulted_simulation();
    c.bench_function("rk4_step_faulted", |b| {
        b.iter(|| {
            sim.step().expect("finite");
        })
    });
}

fn bench_case(c: &mut Criterion, defect: bool) {
    let tag = if defect { "_outer_defect" } else { "" };
    let mut sim = simulation_with(defect);
    {
        let set = &sim.model().bearings;
        let cage = [
            [3e-6, -2e-6, 1e-6],
            [-1e-6, 4e-6, -2e-6],
            [2e-6, 1e-6, 3e-6],
            [-3e-6, -1e-6, -1e-6],
        ];
        let mut out = [[0.0; 3]; 4];
        // Roller 0 of bearing 1 half over the spall (the defect's lane is computed either way).
        let angle = set.defects().next().map_or(0.0, |d| d.angle);
        let angles = [[angle + 2e-3, 0.0, 0.0], [0.0; 3], [0.0; 3], [0.0; 3]];
        c.bench_function(&format!("bearing_forces_64_rollers{tag}"), |b| {
            b.iter(|| {
                set.forces(black_box(&cage), black_box(&angles), &mut out);
                black_box(&out);
            })
        });
    }
    {
        let sys = sim.model_at();
        let y = *sim.state();
        let mut dy = [0.0; N_STATE];
        let t = sim.time();
        c.bench_function(&format!("rhs{tag}"), |b| {
            b.iter(|| {
                sys.rhs(black_box(t), black_box(&y), &mut dy);
                black_box(&dy);
            })
        });
    }
    c.bench_function(&format!("rk4_step{tag}"), |b| {
        b.iter(|| {
            sim.step().expect("finite");
        })
    });
}

/// Wall time of 0.2 s simulated, best of 5, printed as a real-time factor.
fn real_time_factor() {
    let mut sim = simulation();
    let n = (0.2 / sim.step_size()).round() as usize;
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t0 = Instant::now();
        sim.advance(n).expect("finite");
        best = best.min(t0.elapsed().as_secs_f64());
    }
    let simulated = n as f64 * sim.step_size();
    println!(
        "real-time factor: {:.2} ({} steps of {:.3} us = {:.3} s simulated in {:.3} s wall; {:.0} ns/step)",
        simulated / best,
        n,
        sim.step_size() * 1e6,
        simulated,
        best,
        best / n as f64 * 1e9
    );
}

/// Healthy vs defect vs all faults step cost, interleaved (robust on a shared machine): 40
/// rounds of 2000 steps of each, ns per step, the median and the fastest round of each.
fn interleaved_step_cost() {
    let mut sims = [
        simulation_with(false),
        simulation_with(true),
        faulted_simulation(),
        simulation_at(false, 2e8),
    ];
    let mut rounds = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
    for _ in 0..40 {
        for (k, sim) in sims.iter_mut().enumerate() {
            let t0 = Instant::now();
            sim.advance(2000).expect("finite");
            rounds[k].push(t0.elapsed().as_secs_f64() / 2000.0 * 1e9);
        }
    }
    let stats = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (v[v.len() / 2], v[0])
    };
    let [h, d, f, w] = rounds.map(|mut v| stats(&mut v));
    let pct = |x: f64, y: f64| 100.0 * (x / y - 1.0);
    println!(
        "interleaved RK4 step, 40 x 2000 steps, median / fastest: healthy {:.0} / {:.0} ns; outer defect on bearing 1 {:.0} / {:.0} ns ({:+.1} % / {:+.1} %); grade 6 + pinion crack + bearing-1 spall {:.0} / {:.0} ns ({:+.1} % / {:+.1} %; target <= +15 %); worn N_s = 2e8 {:.0} / {:.0} ns ({:+.1} % / {:+.1} %)",
        h.0,
        h.1,
        d.0,
        d.1,
        pct(d.0, h.0),
        pct(d.1, h.1),
        f.0,
        f.1,
        pct(f.0, h.0),
        pct(f.1, h.1),
        w.0,
        w.1,
        pct(w.0, h.0),
        pct(w.1, h.1),
    );
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    benches(&mut c);
    c.final_summary();
    real_time_factor();
    interleaved_step_cost();
}
