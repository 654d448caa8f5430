//! The live condition indicators (`accel/<sensor>/indicators`): one second of the default
//! telemetry (5 sensors, 100 blocks) through [`LiveIndicators`] at the default rate and window
//! (10 windows per second of 8192 samples per sensor: 50 condition reports). The time per
//! iteration is the indicator thread's CPU time per second of telemetry, so 50 ms = 5 % of one
//! core. `cargo bench --bench indicators`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use gearbox_sim::config::load;
use gearbox_sim::diagnosis::LiveIndicators;
use gearbox_sim::telemetry::{mesh_tables, Telemetry, TelemetryMessage};

fn live(c: &mut Criterion) {
    let p = load(None, &[]).expect("default params");
    let mut tele = Telemetry::new(&p, mesh_tables(&p, 0.0).expect("tables")).expect("telemetry");
    let blocks_per_s =
        (p.telemetry.sample_rate / p.telemetry.block_samples as f64).round() as usize;
    // Two seconds: the first fills the window, the second is measured (with the state and the
    // ground truth left out, as the node hands over only samples and pulses).
    let mut blocks: Vec<Vec<TelemetryMessage>> = Vec::new();
    for _ in 0..2 * blocks_per_s {
        let mut m = Vec::new();
        tele.next_block(&mut m).expect("block");
        m.retain(|m| {
            matches!(
                m,
                TelemetryMessage::Acceleration(_) | TelemetryMessage::Tacho(_)
            )
        });
        blocks.push(m);
    }
    let (rate, window) = (p.node.indicator_rate_hz, p.node.indicator_window_samples);
    let mut g = c.benchmark_group("indicators");
    g.sample_size(20);
    g.bench_function(
        format!("1 s of telemetry, {rate} Hz x {window} samples x 5 sensors"),
        |b| {
            b.iter_batched(
                || {
                    let mut live = LiveIndicators::new(&p, rate, window).expect("settings");
                    for blk in &blocks[..blocks_per_s] {
                        live.push(blk);
                    }
                    live
                },
                |mut live| {
                    let mut n = 0;
                    for blk in &blocks[blocks_per_s..] {
                        n += live.push(black_box(blk)).len();
                    }
                    assert_eq!(n, 5 * rate as usize);
                    n
                },
                criterion::BatchSize::LargeInput,
            )
        },
    );
    g.finish();
}

criterion_group!(benches, live);
criterion_main!(benches);
