//! The linear modes (`dynamics::modes`) against an independent reference: the model's own
//! free vibration, integrated by RK4 from the loaded equilibrium displaced along a mode
//! shape. A true mode oscillates at its natural frequency and stays in its shape.

use gearbox_sim::config::{load, Params};
use gearbox_sim::dynamics::model::{steps_per_mesh_period, Switches};
use gearbox_sim::dynamics::modes::{modes, settle_static, Modes};
use gearbox_sim::dynamics::{Dof, Simulation, N_DOF};
use gearbox_sim::gear::mesh::MeshModel;

/// The time-invariant linearisation: mean mesh, no excitation, no friction, rollers fixed.
fn linear(extra: &[&str], damped: bool) -> (Simulation, Modes) {
    linear_worn(extra, damped, 0.0)
}

fn linear_worn(extra: &[&str], damped: bool, wear: f64) -> (Simulation, Modes) {
    let mut sets: Vec<String> = vec!["steps_per_mesh_period=256".into()];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let p: Params = load(None, &sets).unwrap();
    let tables = MeshModel::new(&p.mesh_params()).tables_for_wear(wear);
    let switches = Switches {
        mesh_damping: damped,
        shaft_damping: damped,
        bearing_damping: damped,
        ..Switches::linear()
    };
    let mut sim = Simulation::with_switches(&p.gearbox_params(), tables, switches);
    let residual = settle_static(&mut sim).unwrap();
    assert!(residual < 1e-6, "equilibrium residual {residual}");
    let m = modes(&sim).unwrap();
    (sim, m)
}

/// Displaces the equilibrium along mode `r`'s shape (largest translation `amp` m) and
/// returns (frequency from interpolated zero crossings of the modal coordinate, Hz, ratio of
/// the last to the first oscillation amplitude, largest share of another mode).
fn free_vibration(sim: &mut Simulation, m: &Modes, r: usize, cycles: f64) -> (f64, f64, f64) {
    let eq = *sim.state();
    let shape = m.modes[r].shape;
    let scale = 1e-8 / shape.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    let mut y = eq;
    for k in 0..N_DOF {
        y[k] += scale * shape[k];
    }
    sim.set_state(y);
    // Modal coordinates by mass-weighted projection: q_s = φ_sᵀ M (y − y_eq).
    let mass = sim.model().mass_diagonal();
    let project = |y: &[f64; 48], s: usize| -> f64 {
        (0..N_DOF)
            .map(|k| m.modes[s].shape[k] * mass[k] * (y[k] - eq[k]))
            .sum()
    };
    let period = 1.0 / m.modes[r].frequency_hz;
    let steps = (cycles * period / sim.step_size()).ceil() as usize;
    let (mut prev, mut t_prev) = (project(sim.state(), r), sim.time());
    let mut crossings = Vec::new();
    let mut peaks_first = 0.0_f64;
    let mut peaks_last = 0.0_f64;
    let mut other: f64 = 0.0;
    let q0 = prev.abs();
    for i in 0..steps {
        sim.step().unwrap();
        let q = project(sim.state(), r);
        let t = sim.time();
        if prev > 0.0 && q <= 0.0 {
            crossings.push(t_prev + (t - t_prev) * prev / (prev - q));
        }
        if i < steps / 10 {
            peaks_first = peaks_first.max(q.abs());
        }
        if i > steps - steps / 10 {
            peaks_last = peaks_last.max(q.abs());
        }
        for s in (0..m.modes.len()).filter(|&s| s != r && s != 0) {
            other = other.max(project(sim.state(), s).abs() / q0);
        }
        prev = q;
        t_prev = t;
    }
    let n = crossings.len() - 1;
    let f = n as f64 / (crossings[n] - crossings[0]);
    (f, peaks_last / peaks_first, other)
}

#[test]
fn modes_are_free_vibrations_of_the_model() {
    // Reference: the model's own undamped free vibration (RK4 at T_m/256, ω h ≤ 0.27 for the
    // stiffest mode: phase error (ω h)⁴/120 < 5e-5). Started in a mode's shape it must ring
    // at that mode's frequency (0.2 %), keep its amplitude (no beating with other modes, 2 %;
    // the only damping left is the speed regulation's, through its modal damping ratio)
    // and put < 2 % of its modal amplitude into any other elastic mode.
    let (mut sim, m) = linear(&[], false);
    let eq = *sim.state();
    assert_eq!(m.modes.len(), N_DOF);
    let mesh = m
        .modes
        .iter()
        .position(|md| md.mesh_energy == m.mesh_mode().unwrap().mesh_energy)
        .unwrap();
    for r in [mesh, 1, N_DOF - 1] {
        sim.set_state(eq);
        let (f, ratio, other) = free_vibration(&mut sim, &m, r, 60.0);
        let fn_ = m.modes[r].frequency_hz;
        eprintln!("mode {r}: eigen {fn_:.3} Hz, free {f:.3} Hz, amplitude ratio {ratio:.4}, leak {other:.2e}");
        assert!(
            ((f - fn_) / fn_).abs() < 2e-3,
            "mode {r}: free vibration at {f:.2} Hz, eigenvalue {fn_:.2} Hz"
        );
        // The load's speed regulation (on, it holds the rigid rotation) damps θ₂z a little.
        let expected = (-2.0 * std::f64::consts::PI * m.modes[r].damping_ratio * 0.9 * 60.0).exp();
        assert!(
            (ratio / expected - 1.0).abs() < 0.02,
            "mode {r}: amplitude ratio {ratio}, {expected} from the regulation's modal damping"
        );
        assert!(other < 0.02, "mode {r}: {other:.3} leaks into another mode");
    }
}

#[test]
fn modal_damping_matches_the_free_decay_of_the_mesh_mode() {
    // Reference: the logarithmic decrement of the damped free vibration started in the mesh
    // mode's shape, ζ = ln(A₀/A₁)/(2π n) for n cycles. The modal value φᵀCφ/2ω is the
    // classical-damping approximation (the model's damping is not proportional), 5 % (measured 0.5 %).
    let (mut sim, m) = linear(&[], true);
    let r = m
        .modes
        .iter()
        .position(|md| md.mesh_energy == m.mesh_mode().unwrap().mesh_energy)
        .unwrap();
    let cycles = 20.0;
    let (_, ratio, _) = free_vibration(&mut sim, &m, r, cycles);
    // Amplitude ratio over the 0.9 · cycles between the first and last tenth's peaks.
    let zeta = -ratio.ln() / (2.0 * std::f64::consts::PI * 0.9 * cycles);
    let modal = m.modes[r].damping_ratio;
    eprintln!("mesh mode: free-decay zeta {zeta:.4}, modal {modal:.4}");
    assert!(
        ((zeta - modal) / modal).abs() < 0.05,
        "free decay ζ = {zeta:.4}, modal ζ = {modal:.4}"
    );
}

#[test]
fn mesh_mode_holds_the_mesh_energy_and_scales_with_the_mesh_stiffness() {
    // References: energy bookkeeping (kinetic shares sum to 1, strain shares in [0, 1]); the
    // mesh mode is torsional (θz of both gears carry its kinetic energy with the lateral
    // DOFs along the line of action); and Rayleigh's quotient: a softer mesh lowers the
    // mesh mode in proportion to how much of its strain energy is in the mesh,
    // d(ω²)/ω² = s · dk/k (first order in dk, 5 %; measured 1.5 %).
    let (_, m) = linear(&[], false);
    for md in &m.modes {
        let ke: f64 = md.kinetic_energy.iter().sum();
        assert!((ke - 1.0).abs() < 1e-9, "kinetic shares sum to {ke}");
        assert!((-1e-9..=1.0 + 1e-9).contains(&md.mesh_energy));
    }
    let mesh = m.mesh_mode().unwrap();
    assert!(mesh.mesh_energy > 0.4, "mesh share {}", mesh.mesh_energy);
    let torsion = mesh.kinetic_energy[Dof::G1RZ.pos()] + mesh.kinetic_energy[Dof::G2RZ.pos()];
    assert!(torsion > 0.2, "torsional share {torsion}");
    // Rayleigh: the worn tables' mean stiffness is lower; the mesh mode moves by
    // (f'/f)² − 1 = s (k'/k − 1) to first order, s its mesh strain-energy share.
    let (_, worn) = linear_worn(&[], false, 3e8);
    let dk = worn.mesh_stiffness / m.mesh_stiffness - 1.0;
    let wm = worn.mesh_mode().unwrap();
    let d2 = (wm.frequency_hz / mesh.frequency_hz).powi(2) - 1.0;
    let predicted = mesh.mesh_energy * dk;
    eprintln!("Rayleigh: d(w^2)/w^2 {d2:.4e}, predicted {predicted:.4e}");
    assert!(dk < -0.005, "wear lowers k̄_m: {dk}");
    assert!(
        ((d2 - predicted) / predicted).abs() < 0.05,
        "mesh mode moved by {d2:.3e} in ω², Rayleigh predicts {predicted:.3e} (share {:.3}, dk {dk:.3e})",
        mesh.mesh_energy
    );
}

#[test]
fn the_step_is_capped_at_low_speed() {
    // T_m/64 at 2000 r/min is 19.5 µs: ω h = 3.0 for the stiffest mode (24.7 kHz), beyond
    // RK4's stability limit 2√2 ≈ 2.83 — it diverged (NaN at 1.7 ms). With max_step_us = 6.72
    // the steps per mesh period grow to ceil(T_m / 6.72 µs) and the run stays finite.
    assert_eq!(steps_per_mesh_period(64, 6.72e-6, 1.0 / 2327.2), 64);
    assert_eq!(steps_per_mesh_period(64, 6.72e-6, 1.0 / 800.0), 187);
    assert_eq!(steps_per_mesh_period(64, 1.0e-6, 64e-6), 64);
    let p = load(None, &["speed_rpm=2000".into()]).unwrap();
    let tables = MeshModel::new(&p.mesh_params()).tables_for_wear(3e8);
    // The static solution of the same tables: x_n = b_h + δ, δ the loaded approach past first
    // contact (the loaded TE less the unloaded one), at most.
    let static_x = p.gearbox_params().dynamics.backlash_half_width
        + tables
            .loaded_te
            .iter()
            .zip(&tables.wear_te_raw)
            .map(|(l, e)| l - e)
            .fold(0.0, f64::max);
    let mut sim = Simulation::new(&p.gearbox_params(), tables);
    assert!(sim.step_size() <= 6.72e-6, "step {}", sim.step_size());
    let (_, m) = linear(&["speed_rpm=2000", "steps_per_mesh_period=64"], false);
    let omega_h = 2.0 * std::f64::consts::PI * m.highest_frequency() * sim.step_size();
    assert!(omega_h < 1.1, "ω_max h = {omega_h}");
    sim.advance((0.02 / sim.step_size()) as usize).unwrap();
    // Bounded: within twice the static x_n (a suddenly applied load on an undamped oscillator
    // overshoots to twice its static deflection; a diverging step leaves any bound).
    let x = sim.mesh_displacement();
    assert!(
        x.is_finite() && x.abs() < 2.0 * static_x,
        "x_n = {x:e} m, static up to {static_x:e} m"
    );
    println!("x_n = {x:e} m, static up to {static_x:e} m");
}
