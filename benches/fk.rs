//! Forward kinematics speed: one call on the 5-joint youBot-class arm and the 6-joint
//! UR5-class arm (targets: < 120 ns and < 150 ns), the Jacobian, and a batch of 100,000
//! configurations (parallel over the cores).
#![allow(clippy::expect_used, clippy::unwrap_used)]

use std::hint::black_box;

use basepose::kinematics::examples::{ur5, youbot, YOUBOT_CANDLE};
use basepose::kinematics::{FkOptions, SerialChain};
use basepose::scene::SceneRng;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn random_rows(chain: &SerialChain, rows: usize, seed: u64) -> Vec<f64> {
    let mut rng = SceneRng::new(seed);
    (0..rows)
        .flat_map(|_| {
            chain
                .lower()
                .iter()
                .zip(chain.upper())
                .map(|(&lo, &hi)| rng.range(lo.max(-3.0), hi.min(3.0)))
                .collect::<Vec<_>>()
        })
        .collect()
}

fn bench_fk(c: &mut Criterion) {
    let youbot = youbot().expect("youBot example parses");
    let ur5 = ur5().expect("UR5 example parses");
    let q5 = YOUBOT_CANDLE.map(|v| v + 0.01);
    let q6 = [0.3, -1.2, 1.4, -0.6, 1.1, 0.2];
    let unchecked = FkOptions::unchecked();

    let mut g = c.benchmark_group("fk");
    g.bench_function("youbot_5dof", |b| b.iter(|| youbot.base_from_tip(black_box(&q5))));
    g.bench_function("youbot_5dof_unchecked", |b| {
        b.iter(|| youbot.base_from_tip_with(black_box(&q5), &unchecked))
    });
    g.bench_function("ur5_6dof", |b| b.iter(|| ur5.base_from_tip(black_box(&q6))));
    g.bench_function("ur5_6dof_unchecked", |b| {
        b.iter(|| ur5.base_from_tip_with(black_box(&q6), &unchecked))
    });
    g.bench_function("ur5_jacobian", |b| b.iter(|| ur5.jacobian(black_box(&q6))));
    g.bench_function("ur5_link_frames", |b| b.iter(|| ur5.link_frames(black_box(&q6))));
    g.finish();

    let rows = 100_000;
    let mut g = c.benchmark_group("fk_batch");
    g.sample_size(20);
    g.throughput(Throughput::Elements(rows as u64));
    let q_ur5 = random_rows(&ur5, rows, 1);
    let q_youbot = random_rows(&youbot, rows, 2);
    g.bench_function("ur5_100000", |b| b.iter(|| ur5.fk_batch(black_box(&q_ur5))));
    let mut out = vec![0.0; 16 * rows];
    g.bench_function("ur5_100000_into_buffer", |b| {
        b.iter(|| ur5.fk_batch_into(black_box(&q_ur5), &FkOptions::default(), &mut out))
    });
    g.bench_function("youbot_100000", |b| b.iter(|| youbot.fk_batch(black_box(&q_youbot))));
    g.finish();
}

criterion_group!(benches, bench_fk);
criterion_main!(benches);
