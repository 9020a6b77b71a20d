//! Criterion benches of the solver's hot paths: the stencil kernels and whole
//! short runs per configuration. `cargo bench -p cspm-solver`.

// criterion_group! generates an undocumented function.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use cspm_solver::operators::Banded;
use cspm_solver::run::{run, Control};
use cspm_solver::scene::{case, resolve, Limits};
use serde_json::{json, Value};

fn scene(sets: &[(&str, Value)]) -> cspm_solver::scene::ValidScene {
    let overrides: Vec<(String, Value)> = sets
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    resolve(
        case("pulse").unwrap().to_value(),
        &overrides,
        &Limits::default(),
    )
    .unwrap()
}

/// 1,000 steps of the Table 1 pulse (5,001 particles) per configuration.
fn steps(c: &mut Criterion) {
    let mut g = c.benchmark_group("pulse_1000_steps");
    g.throughput(Throughput::Elements(5001 * 1000));
    g.sample_size(20);
    let t_end = json!(1000.0 * 0.1 * 0.04 / 340.0);
    let configs: [(&str, Vec<(&str, Value)>); 5] = [
        ("cspm_fixed", vec![]),
        ("cspm_fixed_no_skip", vec![("numerics.skip", json!(false))]),
        ("sph_fixed", vec![("method", json!("sph"))]),
        ("cspm_lagrangian", vec![("kinematics", json!("lagrangian"))]),
        ("cspm_liu", vec![("integrator", json!("liu-leapfrog"))]),
    ];
    for (name, mut sets) in configs {
        sets.push(("t_end", t_end.clone()));
        sets.push(("times", json!([])));
        let s = scene(&sets);
        g.bench_function(name, |b| b.iter(|| run(&s, &Control::default())));
    }
    g.finish();
}

/// One fused step's stencils over the Table 1 lattice's 5,001 rows (K = 2, no
/// ends): the two constant stencils block by block against the paired kernel
/// (`Banded::apply_add_pair_rows`), which gives the same bits.
fn stencils(c: &mut Criterion) {
    let (k, rows) = (2, 5001);
    let stencil = |c: &[f64]| {
        let mut op = Banded::zeros(k, k, rows);
        for i in 0..rows {
            op.set_row(i, c);
        }
        assert!(op.detect_uniform());
        op
    };
    let (div, grad) = (stencil(&[0.61, 0.05]), stencil(&[0.61, 0.05]));
    let mut p: Vec<f64> = (0..rows + 2 * k).map(|i| (i as f64 * 0.01).sin()).collect();
    let mut v = vec![0.0; rows + 2 * k];
    let (a, b) = (-1e-3, -1e-3);
    let mut g = c.benchmark_group("stencils_5001_rows");
    g.throughput(Throughput::Elements(rows as u64));
    g.bench_function("block_by_block", |bench| {
        bench.iter(|| {
            div.apply_add_rows(&v, a, &mut p, 0..2 * k);
            grad.apply_add_rows(&p, b, &mut v, 0..k);
            let mut i = 2 * k;
            while i < rows {
                let e = (i + 256).min(rows);
                div.apply_add_rows(&v, a, &mut p, i..e);
                grad.apply_add_rows(&p, b, &mut v, i - k..e - k);
                i = e;
            }
            grad.apply_add_rows(&p, b, &mut v, rows - k..rows);
        })
    });
    g.bench_function("paired", |bench| {
        bench.iter(|| {
            div.apply_add_rows(&v, a, &mut p, 0..2 * k);
            grad.apply_add_rows(&p, b, &mut v, 0..k);
            div.apply_add_pair_rows(a, &grad, b, &mut v, &mut p, 2 * k..rows);
            grad.apply_add_rows(&p, b, &mut v, rows - k..rows);
        })
    });
    g.finish();
}

criterion_group!(benches, steps, stencils);
criterion_main!(benches);
