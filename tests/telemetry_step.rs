//! The telemetry step chosen by what the sensors see (issue 12): the in-band error of every
//! accelerometer's *output* (after its mounted resonance, anti-alias FIR, decimation and
//! high-pass) against a fine-step reference, as a function of the RK4 steps per output sample
//! (`steps_per_sample`, D).
//!
//! Reference: the same run at D = 32 (h = 0.61 µs at 51.2 kHz, 6.4× finer than the default
//! D = 5). Compared: 0.2 s of every sensor after a 0.1 s start transient, noise off (it is
//! drawn at the output rate and would be identical anyway), in the frequency domain with each
//! run's own timing removed (sample k is the input at (k + 1)/f_s − h, delayed by the chain:
//! `PiezoChain::delay`), which differs between D by a few µs and is not an error of the model.
//! Criteria (issue 12): the RMS error over the band 0 … 0.4 f_s ≤ 1 % of the reference's
//! in-band RMS, and the amplitude of every mesh harmonic k f_m in the band (k ≤ 8 at 5818
//! r/min) within 0.5 %, on every sensor.
//!
//! Measured (2026-12-16, defaults: class-6 gears, 5818 r/min, 198 N·m), worst sensor:
//!
//! | D | h | in-band RMS error | worst mesh line |
//! |---|---|---|---|
//! | 3 | 6.51 µs | 1.33 % | 1.91 % |
//! | 4 | 4.88 µs | 0.55 % | 0.53 % |
//! | 5 | 3.91 µs | 0.27 % | 0.23 % |
//! | 6 | 3.26 µs | 0.12 % | 0.10 % |
//! | 8 | 2.44 µs | 0.071 % | 0.029 % |
//! | 16 | 1.22 µs | 0.025 % | 0.0018 % |
//!
//! Both errors converge at about RK4's order (÷ 10–16 per halving of h); the mesh lines near
//! the bearings' axial modes (8 f_m = 18.6 kHz beside the ≈ 19 kHz mode) are the most
//! sensitive. D = 5 is the coarsest that meets both criteria; D = 4 misses the lines by
//! 0.03 pp (bearing 3), D = 3 (6.51 µs, the dynamics' own limit `max_step_us`) by more.
//! Before the friction's reversal at the pitch line was made continuous along the helical
//! contact line (src/gear/mesh.rs, `slice_sides`) the in-band error did not converge (D = 4:
//! 2.0 %, 6: 0.69 %, 8: 1.43 %, 16: 0.54 %): whole slices switching their friction's sign at
//! their centres made the mesh friction step 40 times per mesh period, and how those steps
//! fell on each step grid decided the error. Before the sensor's resonance was matched (the
//! bilinear resonance, pre-warped at 30 kHz) the mesh lines were 2.6 % off at D = 6, from the
//! sensor model alone.

use gearbox_sim::config::{load, Params};
use gearbox_sim::dynamics::dof::N_DOF;
use gearbox_sim::sensor::piezo::PiezoChain;
use gearbox_sim::telemetry::{faulted_simulation, mesh_tables, Telemetry, TelemetryMessage};
use realfft::num_complex::Complex;
use realfft::RealFftPlanner;

const SKIP_S: f64 = 0.1;
const SPAN_S: f64 = 0.2;
const REFERENCE_D: usize = 32;

/// Every sensor's output samples over SKIP_S + SPAN_S at D steps per sample, and the delay of
/// each sample behind k / f_s + 1/f_s (s): the FIR's group delay plus one internal step.
fn run(base: &Params, d: usize) -> Vec<(String, Vec<f64>, f64)> {
    let mut p = base.clone();
    p.telemetry.steps_per_sample = d;
    for s in &mut p.telemetry.sensors {
        s.piezo.noise_density = 0.0;
    }
    let tables = mesh_tables(&p, p.operating.wear_cycles).expect("tables build");
    let mut tele = Telemetry::new(&p, tables).expect("telemetry builds");
    assert_eq!(tele.decimation(), d, "the chosen D is used");
    let fs = tele.sample_rate();
    let n = ((SKIP_S + SPAN_S) * fs).round() as usize;
    let mut out: Vec<(String, Vec<f64>, f64)> = p
        .telemetry
        .sensors
        .iter()
        .map(|s| {
            let chain = PiezoChain::new(s.piezo.clone(), d as f64 * fs, d).unwrap();
            // Sample k is the chain's output after internal input (k + 1) D − 1, at
            // (k + 1)/f_s − h, delayed by the FIR: the physical time is k/f_s + 1/f_s − h − τ.
            (
                s.name.clone(),
                Vec::new(),
                chain.delay() + 1.0 / (d as f64 * fs),
            )
        })
        .collect();
    let mut msgs = Vec::new();
    while out[0].1.len() < n {
        msgs.clear();
        tele.next_block(&mut msgs).expect("block");
        for m in &msgs {
            if let TelemetryMessage::Acceleration(a) = m {
                let ch = out.iter_mut().find(|c| c.0 == a.sensor_id).unwrap();
                ch.1.extend(a.samples.iter().map(|&v| f64::from(v)));
            }
        }
    }
    let skip = (SKIP_S * fs).round() as usize;
    for ch in &mut out {
        ch.1 = ch.1[skip..n].to_vec();
    }
    out
}

/// Hann-windowed spectrum of `x` with the delay `tau` (s) removed (multiplied by e^{iωτ}).
fn spectrum(x: &[f64], fs: f64, tau: f64) -> Vec<Complex<f64>> {
    let n = x.len();
    let mut buf: Vec<f64> = x
        .iter()
        .enumerate()
        .map(|(i, v)| v * (0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos()))
        .collect();
    let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n);
    let mut spec = fft.make_output_vec();
    fft.process(&mut buf, &mut spec).unwrap();
    for (k, c) in spec.iter_mut().enumerate() {
        let w = 2.0 * std::f64::consts::PI * k as f64 * fs / n as f64;
        *c *= Complex::from_polar(1.0, w * tau);
    }
    spec
}

/// (in-band RMS error / in-band RMS, worst mesh-harmonic amplitude error) of `x` vs `r`.
fn errors(x: &[f64], tx: f64, r: &[f64], tr: f64, fs: f64, f_m: f64) -> (f64, f64) {
    let (sx, sr) = (spectrum(x, fs, tx), spectrum(r, fs, tr));
    let n = x.len();
    let band = (0.4 * n as f64) as usize; // bins up to 0.4 f_s
    let (mut e2, mut r2) = (0.0, 0.0);
    for k in 1..=band {
        e2 += (sx[k] - sr[k]).norm_sqr();
        r2 += sr[k].norm_sqr();
    }
    let mut worst_line: f64 = 0.0;
    let mut h = 1.0;
    while h * f_m <= 0.4 * fs {
        let k0 = (h * f_m * n as f64 / fs).round() as usize;
        // The line's peak bin in the reference (±2 bins), compared at the same bin.
        let k = (k0 - 2..=k0 + 2)
            .max_by(|&a, &b| sr[a].norm().total_cmp(&sr[b].norm()))
            .unwrap();
        worst_line = worst_line.max((sx[k].norm() / sr[k].norm() - 1.0).abs());
        h += 1.0;
    }
    ((e2 / r2).sqrt(), worst_line)
}

#[test]
fn the_default_telemetry_step_keeps_every_sensor_within_one_percent_in_band() {
    let base = load(None, &[]).expect("defaults validate");
    let fs = base.telemetry.sample_rate;
    let f_m = base.gear.z1 as f64 * base.operating.pinion_speed / (2.0 * std::f64::consts::PI);
    let reference = run(&base, REFERENCE_D);
    let chosen = base.telemetry.steps_per_sample;
    println!("steps/sample  h (µs)  sensor            in-band RMS error  worst mesh line");
    let mut at_chosen = None;
    let mut below_chosen = None;
    for d in [3usize, 4, 5, 6, 8, 16] {
        let got = run(&base, d);
        let mut worst = (0.0f64, 0.0f64);
        for ((name, x, tx), (_, r, tr)) in got.iter().zip(&reference) {
            let (e, l) = errors(x, *tx, r, *tr, fs, f_m);
            println!(
                "{d:>12}  {:>6.2}  {name:<16}  {:>16.4} %  {:>13.4} %",
                1e6 / (d as f64 * fs),
                100.0 * e,
                100.0 * l
            );
            worst = (worst.0.max(e), worst.1.max(l));
        }
        if d == chosen {
            at_chosen = Some(worst);
        }
        if d + 1 == chosen {
            below_chosen = Some(worst);
        }
    }
    let (e, l) = at_chosen.expect("the default steps_per_sample is one of those measured");
    // The default is the coarsest that meets both: one step per sample fewer misses one.
    let (eb, lb) = below_chosen.expect("D − 1 is measured too");
    assert!(
        eb > 0.01 || lb > 0.005,
        "D = {} also meets both ({:.3} %, {:.3} %): lower steps_per_sample",
        chosen - 1,
        100.0 * eb,
        100.0 * lb
    );
    assert!(
        e <= 0.01,
        "in-band RMS error {:.3} % at D = {chosen}",
        100.0 * e
    );
    assert!(
        l <= 0.005,
        "mesh line error {:.3} % at D = {chosen}",
        100.0 * l
    );
}

/// The two parts of the error above, apart: the sensor chain's own (its resonance, FIR and
/// high-pass discretised at the internal rate D f_s) against the dynamics' (RK4 at h = 1/(D f_s)).
///
/// Reference: one trajectory at D = 60 (h = 0.33 µs); every chain is fed that trajectory's
/// accelerations either at D = 60 or at every (60/D)-th step (the instants a run at D feeds), so
/// the trajectory is the same and only the chain's rate differs. Same window, delay removal and
/// criteria as above.
///
/// Measured (2026-12-17, defaults), worst sensor, chain only: D = 2: 0.91 % RMS / 0.21 % lines;
/// 3: 0.28 / 0.069; 4: 0.12 / 0.014; 5: 0.061 / 0.0092; 6: 0.035 / 0.0025 %. Low-passing the
/// trajectory at 45 kHz before feeding the chain changed none of them (D = 2: 0.92 %), so it is
/// the chain's discretisation, not aliasing of the model's content above the band. Against the totals of
/// the test above (D = 3: 1.33 % / 1.91 %, D = 4: 0.55 % / 0.53 %) the dynamics' step is what
/// sets D; the chain alone would allow D = 3.
#[test]
fn the_sensor_chain_is_not_what_sets_the_telemetry_step() {
    const FINE: usize = 60;
    let base = load(None, &[]).expect("defaults validate");
    let fs = base.telemetry.sample_rate;
    let f_m = base.gear.z1 as f64 * base.operating.pinion_speed / (2.0 * std::f64::consts::PI);
    let mut p = base.clone();
    for s in &mut p.telemetry.sensors {
        s.piezo.noise_density = 0.0;
    }
    let tables = mesh_tables(&p, p.operating.wear_cycles).expect("tables build");
    let mut sim = faulted_simulation(&p, tables).expect("simulation builds");
    sim.set_step_size(1.0 / (FINE as f64 * fs))
        .expect("a finer step is allowed");
    let n_out = ((SKIP_S + SPAN_S) * fs).round() as usize;
    let steps = n_out * FINE;
    let dofs: Vec<usize> = p
        .telemetry
        .sensors
        .iter()
        .map(|s| N_DOF + s.dof.pos())
        .collect();
    let mut accel = vec![Vec::with_capacity(steps); dofs.len()];
    for _ in 0..steps {
        sim.step().expect("step");
        let d = sim.last_step_derivative();
        for (a, &q) in accel.iter_mut().zip(&dofs) {
            a.push(d[q]);
        }
    }
    let skip = (SKIP_S * fs).round() as usize;
    // Sensor i's output with its chain at D, and the delay to remove (as in `run`).
    let feed = |i: usize, d: usize| -> (Vec<f64>, f64) {
        let mut chain =
            PiezoChain::new(p.telemetry.sensors[i].piezo.clone(), d as f64 * fs, d).unwrap();
        let tau = chain.delay() + 1.0 / (d as f64 * fs);
        let out: Vec<f64> = accel[i]
            .iter()
            .step_by(FINE / d)
            .filter_map(|&a| chain.push(a).map(f64::from))
            .collect();
        (out[skip..n_out].to_vec(), tau)
    };
    let reference: Vec<(Vec<f64>, f64)> = (0..dofs.len()).map(|i| feed(i, FINE)).collect();
    let chosen = base.telemetry.steps_per_sample;
    println!("steps/sample  chain-only in-band RMS error  worst mesh line (worst sensor)");
    let mut at_chosen = None;
    for d in [2usize, 3, 4, 5, 6] {
        let mut worst = (0.0f64, 0.0f64);
        for (i, (r, tr)) in reference.iter().enumerate() {
            let (x, tx) = feed(i, d);
            let (e, l) = errors(&x, tx, r, *tr, fs, f_m);
            worst = (worst.0.max(e), worst.1.max(l));
        }
        println!(
            "{d:>12}  {:>26.4} %  {:>13.4} %",
            100.0 * worst.0,
            100.0 * worst.1
        );
        if d == chosen {
            at_chosen = Some(worst);
        }
    }
    let (e, l) = at_chosen.expect("the default steps_per_sample is one of those measured");
    // At the default D the chain's own share is at most a tenth of each criterion.
    assert!(
        e <= 0.001,
        "chain-only in-band RMS error {:.4} % at D = {chosen}",
        100.0 * e
    );
    assert!(
        l <= 0.0005,
        "chain-only mesh line error {:.4} % at D = {chosen}",
        100.0 * l
    );
}
