//! Bag write throughput: AccelerationBlock messages of 512 samples, zstd and lz4 chunks.
//! Throughput is in CDR bytes written per second (criterion prints MiB/s / MB/s).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use gearbox_sim::bag::{cdr, BagOptions, BagWriter, Compression, QosProfile};
use gearbox_sim::msgs::{AccelerationBlock, Header, Time};

const MESSAGES: usize = 2_000;

fn block(i: usize) -> AccelerationBlock {
    // A deterministic, noisy-looking signal (LCG noise on two tones): compresses like data.
    let mut x: u32 = 0x1234_5678 ^ i as u32;
    let samples = (0..512)
        .map(|k| {
            x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let t = (i * 512 + k) as f32 / 51_200.0;
            (t * 2_300.0).sin() * 3.0 + (t * 450.0).sin() + (x >> 8) as f32 / 16_777_216.0 - 0.5
        })
        .collect();
    AccelerationBlock {
        header: Header {
            stamp: Time::from_nanos(i as u64 * 10_000_000),
            frame_id: "bearing1".into(),
        },
        sensor_id: "bearing1_radial".into(),
        sample_rate: 51_200.0,
        first_sample_index: (i * 512) as u64,
        unit: "m/s^2".into(),
        sensitivity: 0.010_197,
        samples,
    }
}

fn write_throughput(c: &mut Criterion) {
    let blocks: Vec<AccelerationBlock> = (0..MESSAGES).map(block).collect();
    let bytes: u64 = blocks
        .iter()
        .map(|b| cdr::encode(b).map_or(0, |v| v.len() as u64))
        .sum();
    let root = std::env::temp_dir().join(format!("gearbox-sim-bench-bag-{}", std::process::id()));
    let mut group = c.benchmark_group("bag_write_accel512");
    group.throughput(Throughput::Bytes(bytes));
    group.sample_size(10);
    for (name, compression) in [("zstd", Compression::Zstd), ("lz4", Compression::Lz4)] {
        let mut run = 0;
        group.bench_function(name, |b| {
            b.iter(|| {
                run += 1;
                let dir = root.join(format!("{name}-{run}"));
                let options = BagOptions {
                    compression,
                    ..BagOptions::default()
                };
                let mut w = BagWriter::create(&dir, options).expect("bag");
                let id = w
                    .add_topic::<AccelerationBlock>("/gearbox/accel", QosProfile::sensor_data())
                    .expect("topic");
                for (i, m) in blocks.iter().enumerate() {
                    let t = i as u64 * 10_000_000;
                    w.write(id, t, t, m).expect("write");
                }
                black_box(w.finish().expect("finish"));
                let _ = std::fs::remove_dir_all(&dir);
            })
        });
    }
    group.finish();
    let _ = std::fs::remove_dir_all(&root);
}

criterion_group!(benches, write_throughput);
criterion_main!(benches);
