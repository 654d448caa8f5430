//! The virtual accelerometer chain per sample: one default sensor (mounted resonance, Kaiser
//! FIR anti-alias decimator by the default D = `steps_per_sample`, IEPE high-pass, seeded noise,
//! clipping, 24-bit ADC) fed one block's worth of model accelerations at the internal rate
//! (D × 512 inputs → 512 outputs), and the tachometer over the same steps.
//! `cargo bench --profile release --bench sensor`; divide by D × 512 for the cost per internal
//! sample, by 512 per output sample.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use gearbox_sim::config::load;
use gearbox_sim::sensor::piezo::PiezoChain;
use gearbox_sim::sensor::tacho::Tachometer;

const OUT: usize = 512;

fn chain(c: &mut Criterion) {
    let p = load(None, &[]).expect("default params");
    let fs = p.telemetry.sample_rate;
    let decimation = p.telemetry.steps_per_sample;
    let config = p.telemetry.sensors[0].piezo.clone();
    let mut chain = PiezoChain::new(config, decimation as f64 * fs, decimation).expect("chain");
    // A 2327 Hz mesh tone with a harmonic, 100 m/s², at the internal rate.
    let h = 1.0 / (decimation as f64 * fs);
    let input: Vec<f64> = (0..decimation * OUT)
        .map(|i| {
            let t = i as f64 * h;
            100.0 * (2.0 * std::f64::consts::PI * 2327.2 * t).sin()
                + 30.0 * (2.0 * std::f64::consts::PI * 4654.4 * t).sin()
        })
        .collect();
    let mut g = c.benchmark_group("sensor");
    g.throughput(Throughput::Elements((decimation * OUT) as u64));
    let name = format!(
        "piezo chain, {} internal samples -> {OUT} outputs",
        decimation * OUT
    );
    g.bench_function(name.as_str(), |b| {
        b.iter(|| {
            let mut n = 0usize;
            for &a in &input {
                if let Some(v) = chain.push(black_box(a)) {
                    n += 1;
                    black_box(v);
                }
            }
            assert_eq!(n, OUT);
        })
    });
    let mut tacho = Tachometer::new(1);
    let omega = 5818.0 * 2.0 * std::f64::consts::PI / 60.0;
    let mut t = 0.0;
    let mut pulses = Vec::with_capacity(8);
    g.bench_function(
        format!("tachometer, {} steps", decimation * OUT).as_str(),
        |b| {
            b.iter(|| {
                pulses.clear();
                for _ in 0..decimation * OUT {
                    tacho.advance(t, h, omega * h, &mut pulses);
                    t += h;
                }
                black_box(&pulses);
            })
        },
    );
    g.finish();
}

criterion_group!(benches, chain);
criterion_main!(benches);
