//! Forward kinematics under a profiler: `cargo run --release --example fk_profile -- MODE`
//! with MODE `single` (100,000 single calls), `batch` (one batch of 100,000 rows), `time`
//! (per-row and whole-batch timings), `cold` (whole batches after a cache flush) or
//! `after-loop` (whole batches right after a loop of single calls, as in compare.py), on the
//! UR5-class example arm (`FK_CHAIN=youbot`: the youBot-class one); run it under `valgrind --tool=callgrind` with
//! `RAYON_NUM_THREADS=1` for instruction counts that do not depend on the machine's load.
#![allow(clippy::expect_used, clippy::unwrap_used)]

use basepose_core::kinematics::examples::{ur5, youbot};
use basepose_core::kinematics::FkOptions;
use basepose_core::scene::SceneRng;

fn main() {
    let mode = std::env::args().nth(1).unwrap_or_else(|| "batch".into());
    // FK_CHAIN=youbot profiles the youBot-class arm instead.
    let chain = match std::env::var("FK_CHAIN").as_deref() {
        Ok("youbot") => youbot(),
        _ => ur5(),
    }
    .expect("example arm parses");
    let dof = chain.dof();
    let rows = 100_000;
    let mut rng = SceneRng::new(1);
    let limits: Vec<(f64, f64)> = chain
        .lower()
        .iter()
        .zip(chain.upper())
        .map(|(&lo, &hi)| (lo.max(-3.0), hi.min(3.0)))
        .collect();
    let q: Vec<f64> = (0..rows)
        .flat_map(|_| limits.iter().map(|&(lo, hi)| rng.range(lo, hi)).collect::<Vec<_>>())
        .collect();
    let mut out = vec![0.0; 16 * rows];
    let mut checksum = 0.0;
    match mode.as_str() {
        "time" => {
            // Minimum over many short repeats: an estimate of the unloaded per-row cost
            // on a shared machine (single calls, and one-thread batches of 1,024 rows).
            let block = 1024;
            let best = |f: &mut dyn FnMut()| {
                (0..2000)
                    .map(|_| {
                        let t = std::time::Instant::now();
                        f();
                        t.elapsed().as_secs_f64() * 1e9 / block as f64
                    })
                    .fold(f64::INFINITY, f64::min)
            };
            let (qb, ob) = (&q[..dof * block], &mut out[..16 * block]);
            let single = best(&mut || {
                for row in qb.chunks_exact(dof) {
                    checksum += chain
                        .base_from_tip(std::hint::black_box(row))
                        .expect("in limits")
                        .translation
                        .x;
                }
            });
            let batch = best(&mut || {
                chain
                    .fk_batch_into(std::hint::black_box(qb), &FkOptions::default(), ob)
                    .expect("in limits");
            });
            println!("per row: single {single:.1} ns, batch {batch:.1} ns");
            let whole = (0..30)
                .map(|_| {
                    let t = std::time::Instant::now();
                    chain
                        .fk_batch_into(std::hint::black_box(&q), &FkOptions::default(), &mut out)
                        .expect("in limits");
                    t.elapsed().as_secs_f64() * 1e3
                })
                .fold(f64::INFINITY, f64::min);
            println!(
                "batch of {rows}: {whole:.2} ms (best of 30, {} threads)",
                rayon::current_num_threads()
            );
            let fresh = (0..30)
                .map(|_| {
                    let t = std::time::Instant::now();
                    let mut buf = vec![0.0; 16 * rows];
                    chain
                        .fk_batch_into(std::hint::black_box(&q), &FkOptions::default(), &mut buf)
                        .expect("in limits");
                    std::hint::black_box(&buf);
                    t.elapsed().as_secs_f64() * 1e3
                })
                .fold(f64::INFINITY, f64::min);
            println!("batch of {rows} into a fresh zeroed buffer: {fresh:.2} ms (best of 30)");
        }
        "cold" | "after-loop" => {
            // `fk_batch_matrices` (the Python path) after the caches are flushed, or right
            // after 100,000 single calls on this thread as in compare.py's interleaved
            // timing: median and best of 15, in ms.
            let mut flush = vec![1.0f64; 8_000_000];
            let mut times = Vec::with_capacity(15);
            for _ in 0..15 {
                if mode == "cold" {
                    flush.iter_mut().for_each(|v| *v += 1.0);
                    std::hint::black_box(&flush);
                } else {
                    for row in q.chunks_exact(dof) {
                        checksum += chain.base_from_tip(row).expect("in limits").translation.x;
                    }
                }
                let t = std::time::Instant::now();
                let m = chain
                    .fk_batch_matrices(std::hint::black_box(&q), &FkOptions::default())
                    .expect("in limits");
                times.push(t.elapsed().as_secs_f64() * 1e3);
                checksum += m[3];
            }
            times.sort_by(f64::total_cmp);
            println!(
                "{mode}: batch of {rows}: median {:.2} ms, best {:.2} ms ({} threads)",
                times[7],
                times[0],
                rayon::current_num_threads()
            );
        }
        "single" => {
            for row in q.chunks_exact(dof) {
                checksum += chain.base_from_tip(row).expect("in limits").translation.x;
            }
        }
        _ => {
            chain
                .fk_batch_into(&q, &FkOptions::default(), &mut out)
                .expect("in limits");
            checksum = out.iter().sum();
        }
    }
    println!("{mode}: checksum {checksum:.12}");
}
