//! The wear excitation as a contact problem of tooth pairs in parallel (see `gear::mesh`,
//! "Wear gaps and the wear transmission error"). References: closed forms of springs in
//! parallel with initial gaps (the loaded-TE model of Chen & Shao, Mech. Mach. Theory 62
//! (2013) 63–74), and the rigid-body argument that a uniform wear depth only shifts the gear
//! angle.

use gearbox_sim::config::load;
use gearbox_sim::dynamics::{Simulation, Switches};
use gearbox_sim::gear::mesh::{
    loaded_approach, slice_force, MeshModel, MeshSample, WearState, MAX_PAIRS,
};
use gearbox_sim::gear::summary::peak_to_peak;

fn model() -> MeshModel {
    MeshModel::new(&load(None, &[]).expect("defaults validate").mesh_params())
}

#[test]
fn loaded_approach_closed_forms() {
    let (k, f) = (3.0e8, 9000.0);
    // Two identical pairs with the same wear h: δ = h + F / 2k (the wear only shifts).
    let h = 40e-6;
    let d = loaded_approach(&[k, k], &[h, h], f);
    assert!((d - (h + f / (2.0 * k))).abs() < 1e-15, "{d}");
    // A pair with an extra gap g carries nothing while F / k₁ ≤ g …
    let g = 50e-6;
    let d = loaded_approach(&[k, 2.0e8], &[0.0, g], f);
    assert!((d - f / k).abs() < 1e-15, "{d}");
    // … and shares once the approach closes it: δ = (F + k₂ g) / (k₁ + k₂).
    let g = 10e-6;
    let d = loaded_approach(&[k, 2.0e8], &[0.0, g], f);
    let expect = (f + 2.0e8 * g) / (k + 2.0e8);
    assert!((d - expect).abs() < 1e-15 && d > g, "{d} vs {expect}");
    // The root solves Σ k_i max(δ − g_i, 0) = F; order of the pairs does not matter; pairs
    // with no stiffness do not count; no force: first contact; no pair: no contact.
    let (ks, gs) = ([1e8, 0.0, 2e8, 3e8], [30e-6, 0.0, 5e-6, 12e-6]);
    let d = loaded_approach(&ks, &gs, f);
    let sum: f64 = ks.iter().zip(&gs).map(|(k, g)| k * (d - g).max(0.0)).sum();
    assert!((sum / f - 1.0).abs() < 1e-12, "{sum}");
    assert_eq!(loaded_approach(&ks, &gs, 0.0), 5e-6);
    assert_eq!(loaded_approach(&[0.0], &[1e-6], f), f64::INFINITY);
}

#[test]
fn drive_force_matches_the_static_solution() {
    // A table sample's force law Σ k_i max(a − r_i, 0) is what loaded_approach inverts.
    let s = MeshSample {
        k_pair: [3.4e8, 1.2e8, 0.5e8, 0.0],
        gap: [0.0, 8e-6, 30e-6, 0.0],
        ..MeshSample::default()
    };
    for f in [1e3, 5e3, 9e3, 2e4] {
        let a = loaded_approach(&s.k_pair, &s.gap, f);
        let (force, k) = s.drive_force(a);
        assert!((force / f - 1.0).abs() < 1e-12, "{force} vs {f}");
        let engaged: f64 = (0..MAX_PAIRS)
            .filter(|&i| a > s.gap[i])
            .map(|i| s.k_pair[i])
            .sum();
        assert_eq!(k, engaged);
    }
    assert_eq!(s.drive_force(-1e-6), (0.0, 0.0));
}

fn uniform(m: &MeshModel, h: f64) -> WearState {
    let mut w = m.healthy();
    w.pinion.iter_mut().for_each(|v| *v = h);
    w.wheel.iter_mut().for_each(|v| *v = h);
    w.cycles = 1.0;
    w
}

#[test]
fn uniform_wear_gives_no_fluctuating_te() {
    // Both flanks worn by h everywhere: every pair's gap is 2h, so e_wear = 2h at every phase,
    // no pair has a relative gap, and the loaded TE is e_wear + F_n / k_m.
    let m = model();
    let h = 20e-6;
    let t = m.tables(&uniform(&m, h));
    let c = m.curves(&uniform(&m, h), t.len());
    assert!(peak_to_peak(t.wear_te_raw.iter().copied()) < 1e-15);
    assert!((t.wear_te_fourier[0] - 2.0 * h).abs() < 1e-15);
    assert!(c.gap.iter().all(|&r| r.abs() < 1e-15));
    let f_n = m.normal_load();
    for (k, &lte) in c.loaded_te.iter().enumerate() {
        let expect = 2.0 * h + f_n / c.k_m[k];
        assert!((lte / expect - 1.0).abs() < 1e-12, "{lte} vs {expect}");
    }
    // SPEC §2's literal sum would swing by a whole gap (2h) as pairs enter and leave.
    let sum_pp =
        peak_to_peak((0..64).map(|k| m.wear_te_sum_of_pairs(&uniform(&m, h), k as f64 / 64.0)));
    assert!(sum_pp > 1.9 * h, "sum of pairs p-p {sum_pp}");
}

#[test]
fn uniform_wear_only_shifts_the_gear_angle_in_the_dynamics() {
    // Same tables, wear TE on (e_wear = 2h, no relative gaps) and off: x_n must follow the
    // same trajectory (the offset is in θ₁z, which the initial state accounts for).
    let p = load(None, &[]).unwrap();
    let m = MeshModel::new(&p.mesh_params());
    let t = m.tables(&uniform(&m, 25e-6));
    let mut on = Simulation::new(&p.gearbox_params(), t.clone());
    let mut off = Simulation::with_switches(
        &p.gearbox_params(),
        t,
        Switches {
            wear_te: false,
            ..Switches::default()
        },
    );
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 0.0;
    for _ in 0..100 {
        on.advance(64).unwrap();
        off.advance(64).unwrap();
        let (a, b) = (on.mesh_state(), off.mesh_state());
        worst = worst.max((a.x_n - b.x_n).abs());
        scale = scale.max(b.x_n.abs());
    }
    println!("max |Δx_n| {worst:e} m of |x_n| up to {scale:e} m");
    assert!(worst < 1e-9 * scale, "{worst:e}");
}

#[test]
fn worn_pairs_lose_load_and_the_table_wraps_with_the_pairs_renumbered() {
    let m = model();
    let wear = m.wear_after(1e8);
    let t = m.tables(&wear);
    // Across φ = 1 → 0 pair i becomes pair i + 1: the force law is continuous there.
    let (a, b) = (t.sample(1.0 - 1e-9), t.sample(1e-9));
    for approach in [5e-6, 20e-6, 60e-6] {
        let (fa, fb) = (a.drive_force(approach).0, b.drive_force(approach).0);
        assert!((fa / fb - 1.0).abs() < 1e-5, "{fa} vs {fb} at {approach:e}");
        // The slices' laws wrap the same way.
        let (fa, fb) = (t.drive_force(&a, approach).0, t.drive_force(&b, approach).0);
        assert!(
            (fa / fb - 1.0).abs() < 1e-5,
            "slices: {fa} vs {fb} at {approach:e}"
        );
    }
    // The least-worn pair has no relative gap, and at the nominal load some pair is out of
    // contact at some phase (its wear gap exceeds the approach): the load sharing is not k_i/k_m.
    let c = m.curves(&wear, t.len());
    let pairs = m.pairs;
    let f_n = m.normal_load();
    let mut unloaded = 0;
    for row in 0..t.len() {
        let k = &c.k_pair[row * pairs..(row + 1) * pairs];
        let r = &c.gap[row * pairs..(row + 1) * pairs];
        assert!(
            r.iter().zip(k).any(|(&r, &k)| r == 0.0 && k > 0.0),
            "row {row}"
        );
        let d = loaded_approach(k, r, f_n);
        unloaded += r.iter().zip(k).filter(|(&r, &k)| k > 0.0 && r >= d).count();
    }
    assert!(unloaded > 0);
    // The loaded TE is the unloaded one plus an elastic approach at least F_n / k_m.
    for row in 0..t.len() {
        assert!(c.loaded_te[row] >= c.e_wear[row] + f_n / c.k_m[row] * (1.0 - 1e-12));
    }
}

#[test]
fn wear_history_torque_decouples_the_wear_from_the_operating_load() {
    // Reference: the Archard law (SPEC §1) takes the contact pressure of the load the wear
    // accrued under. With wear_load_torque_nm = 198, a run at 100 N·m has exactly the wear
    // profiles of N_s cycles at 198 N·m (bit for bit), while without it the wear is that of
    // the lighter load: h_w ∝ p a_H ∝ F, so about half the depth.
    let rated = MeshModel::new(
        &load(None, &["load_torque_nm=198".into()])
            .unwrap()
            .mesh_params(),
    );
    let part_worn_rated = MeshModel::new(
        &load(
            None,
            &[
                "load_torque_nm=100".into(),
                "wear_load_torque_nm=198".into(),
            ],
        )
        .unwrap()
        .mesh_params(),
    );
    let part = MeshModel::new(
        &load(None, &["load_torque_nm=100".into()])
            .unwrap()
            .mesh_params(),
    );
    let w_rated = rated.wear_after(1e8);
    assert_eq!(w_rated.pinion, part_worn_rated.wear_after(1e8).pinion);
    assert_eq!(w_rated.wheel, part_worn_rated.wear_after(1e8).wheel);
    let max = |v: &[f64]| v.iter().copied().fold(0.0_f64, f64::max);
    let ratio = max(&part.wear_after(1e8).pinion) / max(&w_rated.pinion);
    assert!(
        (0.4..0.6).contains(&ratio),
        "wear at 100 N·m / at 198 N·m = {ratio}"
    );
    // The operating load still sets the loaded TE: the same gaps closed by half the force.
    let te = |m: &MeshModel| {
        let t = m.tables(&w_rated);
        t.loaded_te.iter().copied().fold(0.0_f64, f64::max)
    };
    assert!(te(&part_worn_rated) < te(&rated));
}

// ---- Per-slice worn contact (issue 14 part 1) ----
//
// Each slice of each engaged pair is a spring with its own wear gap (the least summed wear of
// both flanks over its stretch of the contact line); the pair's force is Σ_j k_ij max(d − s_ij, 0)
// past its first contact. References: the same closed forms of springs in parallel with initial
// gaps, now per slice (Chen & Shao 2013's loaded TE with a lead deviation along the face).

#[test]
fn without_wear_the_slices_are_the_pair_model_bit_for_bit() {
    let m = model();
    let t = m.tables(&m.healthy());
    let c = m.curves(&m.healthy(), t.len());
    assert!(c.spread.iter().all(|&s| s == 0.0));
    let f_n = m.normal_load();
    for row in 0..t.len() {
        // The loaded TE and shares of the pairs as one spring each, exactly.
        let k = &c.k_pair[row * m.pairs..(row + 1) * m.pairs];
        let expect = loaded_approach(k, &c.gap[row * m.pairs..(row + 1) * m.pairs], f_n);
        assert_eq!(c.loaded_te[row], expect, "row {row}");
        for (&share, &k_i) in c.loaded_share[row * m.pairs..].iter().zip(k) {
            assert_eq!(share, k_i * expect.max(0.0) / f_n);
        }
    }
    assert_eq!(
        t.law_bytes(),
        t.len() * MAX_PAIRS * 8,
        "no slice law is kept"
    );
    // MeshSample::drive_force is the pair model's law Σ_i k_i max(a − r_i, 0).
    for q in 0..997 {
        let s = t.sample(q as f64 / 997.0);
        for a in [-1e-6, 0.0, 1e-9, 3e-6, 7.5e-6, 40e-6] {
            assert_eq!(
                t.drive_force(&s, a),
                s.drive_force(a),
                "phase {q}/997, a {a:e}"
            );
        }
    }
}

#[test]
fn uniform_wear_leaves_every_pair_one_spring() {
    // A uniform depth gives every slice the same gap: no spread, the force law of no wear.
    let m = model();
    let w = uniform(&m, 20e-6);
    let c = m.curves(&w, 256);
    assert!(
        c.spread.iter().all(|&s| s.abs() < 1e-18),
        "{:e}",
        c.spread.iter().fold(0.0f64, |a, &b| a.max(b))
    );
    // (The worn teeth are thinner, so k_i differs from the healthy tables'; the law is the
    // pairs' Σ k_i max(a − r_i, 0) of these tables.)
    let t = m.tables(&w);
    for q in 0..200 {
        let s = t.sample(q as f64 / 200.0);
        for d in [2e-6, 9e-6] {
            let (fa, fb) = (t.drive_force(&s, d).0, s.drive_force(d).0);
            assert!((fa / fb - 1.0).abs() < 1e-12, "{fa} vs {fb}");
        }
    }
}

/// Wear growing linearly across the face: summed depth α z_j on slice j (pinion flank only),
/// the same at every profile point. A lead-type gap ramp along each contact line.
fn ramp(m: &MeshModel, alpha: f64) -> WearState {
    let mut w = m.healthy();
    let p = m.u.len();
    for (j, &z) in m.slice_z.iter().enumerate() {
        w.pinion[j * p..(j + 1) * p]
            .iter_mut()
            .for_each(|v| *v = alpha * z);
    }
    w.cycles = 1.0;
    w
}

#[test]
fn a_gap_ramp_along_the_contact_line_engages_it_slice_by_slice() {
    let m = model();
    let alpha = 0.2e-3; // 0.2 µm per mm of face: 5 µm across the 25 mm face
    let w = ramp(&m, alpha);
    let ks = m.slice_stiffness(&w);
    let db = m.slice_width;
    let cb = m.geo.base_helix_angle.cos();
    // The pair in mid-engagement, where its whole slices are in contact.
    let mut checked = 0;
    for q in 0..64 {
        let psi = 0.5 + q as f64 / 64.0;
        let c = m.pair_contact(&ks, &w, psi);
        let full: Vec<_> = c
            .iter()
            .filter(|s| (s.length - db / cb).abs() < 1e-15)
            .collect();
        if full.len() < 10 {
            continue;
        }
        // Gap of slice j: α z_j exactly (a constant profile has its least value everywhere).
        for s in &c {
            assert!((s.gap - alpha * m.slice_z[s.slice]).abs() < 1e-18, "{s:?}");
        }
        let g0 = c.iter().map(|s| s.gap).fold(f64::INFINITY, f64::min);
        let j0 = c.iter().map(|s| s.slice).min().unwrap();
        // At approach d past first contact the slices with α (z_j − z_j0) < d are engaged:
        // n_e = ⌈d / (α Δb)⌉ of consecutive slices, the engaged length Σ of theirs, and the
        // force Σ_j k_j (d − α Δb (j − j0)).
        for d in [0.3, 1.7, 4.2, 11.5].map(|x| x * alpha * db) {
            let (f, n) = slice_force(&c, g0 + d);
            let n_e = ((d / (alpha * db)).ceil() as usize).min(c.len());
            assert_eq!(n, n_e, "ψ {psi}, d {d:e}");
            let engaged: Vec<_> = c.iter().filter(|s| s.slice < j0 + n_e).collect();
            let length: f64 = engaged.iter().map(|s| s.length).sum();
            let f_closed: f64 = engaged
                .iter()
                .map(|s| s.k * (d - alpha * db * (s.slice - j0) as f64))
                .sum();
            assert!((f / f_closed - 1.0).abs() < 1e-12, "{f} vs {f_closed}");
            assert!(length > 0.0 && length <= c.iter().map(|s| s.length).sum::<f64>());
        }
        checked += 1;
    }
    assert!(checked > 10, "{checked} engagements with a full line");

    // The tables evaluate the same slices: at their rows, the per-slice sum to rounding.
    let t = m.tables(&w);
    let n = t.len();
    for row in 0..n {
        let phase = row as f64 / n as f64;
        let s = t.sample(phase);
        let contacts: Vec<_> = (0..m.pairs)
            .map(|i| m.pair_contact(&ks, &w, phase + i as f64))
            .collect();
        let e = contacts
            .iter()
            .flatten()
            .map(|c| c.gap)
            .fold(f64::INFINITY, f64::min);
        for a in [0.5e-6, 2e-6, 4e-6, 8e-6] {
            let exact: f64 = contacts.iter().map(|c| slice_force(c, e + a).0).sum();
            let table = t.drive_force(&s, a).0;
            assert!(
                (table - exact).abs() <= 1e-12 * exact.max(1.0),
                "row {row}, a {a:e}: {table} vs {exact}"
            );
        }
    }
}

#[test]
fn worn_tables_follow_the_slices_and_the_loaded_te_balances_the_load() {
    // The study's wear (N_s = 2e8 at the defaults): the loaded TE solves Σ_ij k_ij
    // max(δ − r_i − s_ij, 0) = F_n over every slice in contact, the static shares sum to 1,
    // and the tables' force law stays within the interpolation bound of the per-slice sum.
    let m = model();
    let w = m.wear_after(2e8);
    let ks = m.slice_stiffness(&w);
    let c = m.curves(&w, 512);
    let t = m.tables(&w);
    let f_n = m.normal_load();
    let pairs = m.pairs;
    let (mut spread_max, mut worst): (f64, f64) = (0.0, 0.0);
    for row in 0..512 {
        let phase = row as f64 / 512.0;
        let contacts: Vec<_> = (0..pairs)
            .map(|i| m.pair_contact(&ks, &w, phase + i as f64))
            .collect();
        let total: f64 = contacts
            .iter()
            .map(|cs| slice_force(cs, c.loaded_te[row]).0)
            .sum();
        assert!(
            (total / f_n - 1.0).abs() < 1e-9,
            "row {row}: {total} vs {f_n}"
        );
        let shares: f64 = c.loaded_share[row * pairs..(row + 1) * pairs].iter().sum();
        assert!((shares - 1.0).abs() < 1e-9, "row {row}: Σ shares {shares}");
        let s = t.sample(phase);
        for a in [1e-6, 3e-6, 6e-6, 12e-6] {
            let exact: f64 = contacts
                .iter()
                .map(|cs| slice_force(cs, c.e_wear[row] + a).0)
                .sum();
            let err = (t.drive_force(&s, a).0 - exact).abs();
            assert!(err <= 1e-12 * exact.max(1.0), "row {row}, a {a:e}");
            worst = worst.max(err / exact.max(1.0));
        }
        spread_max = spread_max.max(s.spread.iter().copied().fold(0.0, f64::max));
    }
    println!(
        "N_s = 2e8: slice gaps spread up to {:.3} µm in a pair; tables' force within {:e} of the per-slice sum at the rows; {} kB of slice laws",
        spread_max * 1e6,
        worst,
        t.law_bytes() / 1024
    );
    assert!(spread_max > 0.0, "the worn slices of a pair differ");
}
