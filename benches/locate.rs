//! The whole job from image bytes: decode a 768×494 PNG of the paper's 150° view seen by
//! the youBot-class arm, detect, label, estimate (f, S free and known), FK, base pose; and
//! the health checks alone, whose cost is compared with the whole job in BENCHMARKS.md.
#![allow(clippy::expect_used, clippy::unwrap_used)]
use basepose::decode_image;
use basepose::locate::{HealthChecks, Locator};
use basepose::scene::ArmScene;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let s = ArmScene::paper_150_youbot().expect("demo scene");
    let img = s.view.render(2.0, 1).expect("render");
    let png = img.to_png().expect("png");
    let free = Locator::for_arm_scene(&s, false, Some(0.01));
    let known = Locator::for_arm_scene(&s, true, Some(0.01));
    c.bench_function("locate from PNG bytes (f, S free)", |b| {
        b.iter(|| free.locate(&decode_image(black_box(&png)).unwrap(), &s.joints).unwrap())
    });
    c.bench_function("locate from PNG bytes (known f, S)", |b| {
        b.iter(|| {
            known
                .locate(&decode_image(black_box(&png)).unwrap(), &s.joints)
                .unwrap()
        })
    });
    // The checks `locate` runs on its result (already included in the two benches above).
    let l = known.locate(&img, &s.joints).unwrap();
    let checks = HealthChecks::default();
    c.bench_function("locate health checks", |b| {
        b.iter(|| {
            checks.evaluate(
                black_box(&l.camera),
                black_box(Some(0.01)),
                black_box(&l.out_of_plane),
                black_box(l.planar_std),
            )
        })
    });
    c.bench_function("decode PNG 768x494", |b| {
        b.iter(|| decode_image(black_box(&png)).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
