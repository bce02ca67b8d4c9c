//! `study_run`: what a study does per run of the analytic loop — the 60 s Table 3.1 run (30
//! steps, cv target, lqr + kf + dg-alg1 + dg-alg2 on the same measurements), then the per-copy
//! summaries its runs.csv rows are made from. Runs per second per core = 1 / time.
//! `scenario_run_default`: the main job's loop — the embedded default scenario run end to end
//! (physics, every copy's camera rendered each step — 360 images — detection, four trackers), no
//! files written; throughput in images.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a bench failure

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use skytrack::run::{RunOptions, analytic, summary::summaries};
use skytrack::scenario::{AnalyticSetup, AnalyticSpec, TargetClass};

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("analytic_run_table_3_1");
    for class in [TargetClass::Cv, TargetClass::Aggressive] {
        let setup = AnalyticSetup::try_from(AnalyticSpec {
            class,
            ..AnalyticSpec::default()
        })
        .unwrap();
        group.bench_function(class.name(), |b| {
            b.iter(|| {
                let record = analytic(&setup, &RunOptions::default()).unwrap();
                black_box(summaries(&record))
            })
        });
    }
    group.finish();
}

fn main_job(c: &mut Criterion) {
    let s = skytrack::scenario::load_default().unwrap();
    let options = RunOptions::default();
    let images = skytrack::run::scenario::scenario(&s, &options)
        .unwrap()
        .images_rendered;
    let mut group = c.benchmark_group("scenario_run_default");
    group.sample_size(10);
    group.throughput(criterion::Throughput::Elements(images as u64));
    group.bench_function("loop", |b| {
        b.iter(|| black_box(skytrack::run::scenario::scenario(&s, &options).unwrap()))
    });
    group.finish();
}

criterion_group!(benches, bench, main_job);
criterion_main!(benches);
