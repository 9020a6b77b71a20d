//! Criterion benches of the solver's hot paths: the stencil kernels and whole
//! short runs per configuration. `cargo bench -p cspm-solver`.

// criterion_group! generates an undocumented function.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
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

criterion_group!(benches, steps);
criterion_main!(benches);
