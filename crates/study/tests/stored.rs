//! The study layer's contracts with what it stored before: identity hashes (results
//! are reused by hash, so a scene hashes to the same bytes in every version), and
//! the JSON of the plans and chain states a sweep stores in the database, byte for
//! byte, so that sweeps stored by earlier versions read and resume unchanged.

use cspm_queue::{JobStatus, ResultRow};
use cspm_solver::scene::{case, Limits, ValidScene, CASES};
use cspm_study::chain::{follow_up, identity, identity_at, Point, StabilityPlan};
use cspm_study::cheapest::Evaluated;
use cspm_study::sweep::SweepSpec;
use cspm_study::{cheapest_of, convergence_of, job_of, orders_of, plan_sweep, stability_of};
use serde_json::{json, Value};
use sha2::{Digest, Sha256};

/// The solver revision the hashes below were taken at (before the study layer left
/// the solver crate).
const R8: &str = "0.1.0+r8";

#[test]
fn every_case_keeps_its_identity() {
    let pinned = [
        (
            "pulse",
            "257c98ffaf7b362ad90bc7dab8b937d9ece7429895c1d7af707dfa122aac5c83",
        ),
        (
            "soft",
            "82876798814adf8cb49780837406770b96ac6f4acd27beffef31e3b565084218",
        ),
        (
            "rigid",
            "3b8c80f2017cfda0f95b5f2bed3466a3aa639b94b0d12a1798c057ba9bf78782",
        ),
        (
            "absorbing",
            "49034dcebc89431bb2c6581bd0e451b30cedad9e847be45e17e11041b2a83741",
        ),
        (
            "bounce",
            "9d7df8c93f6405add963b4d3d8df902695a4bea91546b053b128e74369330b9b",
        ),
        (
            "packet",
            "352da9cecf2763337f3ea553b96940546640016e216395d1ad33e8e24435f945",
        ),
        (
            "interface",
            "35a6468425996e6af2cbba283514cf72d3c0eb0213b55f8096e1f8125ee57048",
        ),
        (
            "source",
            "b437fb875eaa9d6b1b168dec34c0a49c4449d2831d3eb35980aa0db4c17af70c",
        ),
        (
            "pulse2d",
            "4e12ab5cc9e787ddce28adaaafb009003729852841a2d685872ff002549488c2",
        ),
        (
            "duct2d",
            "caf2ac6df79e85634fdcc4400dc2e04274a794058704be94357a851421b88a4e",
        ),
        (
            "plane2d",
            "d08a29c98cc010bc47f763b359c361540556e04c719d3629556e57ec2b4d6de1",
        ),
        // The 3D case came in on main beside the move: pinned as the moved
        // identity computes it, so from here on it cannot change either.
        (
            "pulse3d",
            "850c844971b80015baa4663c768cdd1b4be4eec90e61e37330dd2c2f0693eeb9",
        ),
    ];
    for (name, hash) in pinned {
        let s = ValidScene::new(case(name).unwrap(), &Limits::default()).unwrap();
        assert_eq!(identity_at(R8, &s), hash, "{name}");
        assert_eq!(identity(&s), identity_at(cspm_solver::SOLVER_VERSION, &s));
    }
    assert!(CASES
        .iter()
        .all(|c| pinned.iter().any(|(name, _)| name == c)));
}

/// A cloud is its seed and its kind: two seeds or two clouds are two jobs,
/// while a scene that names the default cloud is the scene that does not (and
/// keeps the identity pinned above).
#[test]
fn the_cloud_and_its_seed_are_part_of_the_identity() {
    let with = |sets: &[(&str, Value)]| {
        let overrides: Vec<(String, Value)> = sets
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect();
        let s = cspm_solver::scene::resolve(
            case("pulse2d").unwrap().to_value(),
            &overrides,
            &Limits::default(),
        )
        .unwrap();
        identity_at(R8, &s)
    };
    let pinned = "4e12ab5cc9e787ddce28adaaafb009003729852841a2d685872ff002549488c2";
    assert_eq!(with(&[]), pinned);
    assert_eq!(with(&[("numerics.cloud", json!("lattice"))]), pinned);
    assert_ne!(with(&[("numerics.seed", json!(2))]), pinned);
    let jittered = |seed: u64, cloud: &str| {
        with(&[
            ("jitter", json!(0.2)),
            ("seed", json!(seed)),
            ("cloud", json!(cloud)),
        ])
    };
    assert_ne!(jittered(1, "lattice"), jittered(2, "lattice"));
    assert_ne!(jittered(1, "relaxed"), jittered(2, "relaxed"));
    assert_ne!(jittered(1, "lattice"), jittered(1, "relaxed"));
    assert_eq!(jittered(3, "relaxed"), jittered(3, "relaxed"));
}

/// What `POST /v1/sweeps` stores of a plain, a search and a target sweep: each
/// job's params, hash and chain state, and the sweep's plan, as the text the
/// database holds.
#[test]
fn a_sweep_stores_the_jobs_and_plan_it_always_stored() {
    let cases = [
        (
            json!({"case": "pulse", "grid": {"dx": [0.05, 0.1]}}),
            r#"{"points":[{"dx":0.05,"h_ratio":1.45,"integrator":"leapfrog","kinematics":"fixed","method":"cspm","params":{"dx":0.05}},{"dx":0.1,"h_ratio":1.45,"integrator":"leapfrog","kinematics":"fixed","method":"cspm","params":{"dx":0.1}}],"search":null}"#,
            vec![
                (
                    r#"{"dx":0.05}"#,
                    "3b1d53c281e71eaf4aaa86f5a90583f55ea07d0f3cca2540241c22398026ec18",
                    None,
                ),
                (
                    r#"{"dx":0.1}"#,
                    "455affc520f6f8463979bc0add4ac364b61defad2ddb8701845d23ed70dedff8",
                    None,
                ),
            ],
        ),
        (
            json!({"case": "pulse", "grid": {"dx": [0.08]},
                   "search": {"key": "cfl", "lo": 0.5, "hi": 2.0, "tol": 0.05}}),
            r#"{"points":[{"dx":0.08,"h_ratio":1.45,"integrator":"leapfrog","kinematics":"fixed","method":"cspm","params":{"cfl":1.25,"dx":0.08}}],"search":{"hi":2.0,"key":"cfl","lo":0.5,"tol":0.05}}"#,
            vec![(
                r#"{"cfl":1.25,"dx":0.08}"#,
                "b469d9d51eaebfc30fa3886a70a15972462c5d2435dddb9a9bae74815e5c8b49",
                Some(
                    r#"{"hi":2.0,"hi_unstable":false,"key":"cfl","lo":0.5,"lo_stable":false,"tol":0.05}"#,
                ),
            )],
        ),
        (
            json!({"case": "pulse", "scene": {"numerics": {"t_end": 0.01}},
                   "grid": {"method": ["cspm"]},
                   "target": {"l_error": 0.01, "h_ratios": [1.0, 1.45]}}),
            r#"{"points":[{"dx":0.08,"h_ratio":1.0,"integrator":"leapfrog","kinematics":"fixed","method":"cspm","params":{"cfl":0.5,"dx":0.08,"h_ratio":1.0,"method":"cspm"}}],"search":null,"target":{"cfl":[0.5,3.0],"cfl_tol":0.005,"coarse_dx":0.08,"h_ratios":[1.0,1.45],"l_error":0.01}}"#,
            vec![(
                r#"{"cfl":0.5,"dx":0.08,"h_ratio":1.0,"method":"cspm"}"#,
                "edecd217aa66fd95907896f703f4b2f5dd70a7614d0d02b247b379d12b5f6e7a",
                Some(
                    r#"{"run":{"cfl":0.5,"dx":0.08,"h_ratio":1.0,"stage":"stability"},"target":{"cfl":[0.5,3.0],"cfl_tol":0.005,"coarse_dx":0.08,"h_ratios":[1.0,1.45],"l_error":0.01},"trials":[]}"#,
                ),
            )],
        ),
    ];
    for (body, plan, jobs) in cases {
        let sweep = plan_sweep(body.clone(), &Limits::default(), 100).unwrap();
        let stored = sweep.plan.as_ref().unwrap();
        assert_eq!(stored.to_string(), plan, "{body}");
        // The plan reads back as itself (a plan stored without `target`, as before
        // target sweeps existed, included).
        let back: StabilityPlan = serde_json::from_value(stored.clone()).unwrap();
        assert_eq!(&serde_json::to_value(back).unwrap(), stored, "{body}");
        assert_eq!(sweep.jobs.len(), jobs.len(), "{body}");
        for (job, (params, hash, chain)) in sweep.jobs.iter().zip(jobs) {
            assert_eq!(job.params.to_string(), params, "{body}");
            assert_eq!(job.hash, hash, "{body}");
            assert_eq!(job.chain.as_ref().map(Value::to_string).as_deref(), chain);
        }
    }
}

/// Runs the chain of a sweep's first point to its end, each job's run given by
/// `model` (stable, and what the run gave), and digests what each job stores
/// (params, hash, chain state); returns the digest, the jobs and the last job.
fn chain_digest(
    body: Value,
    limits: &Limits,
    model: impl Fn(&Point) -> (bool, Evaluated),
) -> (String, usize, Point) {
    let mut job = SweepSpec::from_value(body)
        .unwrap()
        .expand(&Limits::default(), 100)
        .unwrap()
        .remove(0);
    let mut digest = Sha256::new();
    let mut jobs = 0;
    loop {
        jobs += 1;
        assert!(jobs <= 200, "a chain that does not end");
        let stored = job_of(job.clone());
        let chain = stored
            .chain
            .as_ref()
            .map(Value::to_string)
            .unwrap_or_default();
        for text in [&stored.params.to_string(), &stored.hash, &chain] {
            digest.update(text.as_bytes());
            digest.update([b'\n']);
        }
        let (stable, ran) = model(&job);
        match follow_up(&job, stable, ran, limits).unwrap() {
            Some(next) => job = next,
            None => break,
        }
    }
    let hex = digest
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    (hex, jobs, job)
}

/// Every follow-up of a stability search and of a target search (one of whose
/// configurations the limits refuse) is stored as it always was: the jobs'
/// params, hashes and chain states, digested.
#[test]
fn search_and_target_chains_store_the_follow_ups_they_always_stored() {
    let (digest, jobs, _) = chain_digest(
        json!({"case": "pulse", "grid": {"dx": [0.08]},
               "search": {"key": "cfl", "lo": 0.5, "hi": 2.0, "tol": 0.05}}),
        &Limits::default(),
        |job| {
            let stable = job.scene.scene().numerics.cfl <= 1.0;
            let ran = Evaluated {
                l_error: stable.then_some(0.01),
                work: 1.0,
                dx: job.scene.dx(),
                cfl: job.scene.cfl(),
            };
            (stable, ran)
        },
    );
    assert_eq!(
        (jobs, digest.as_str()),
        (
            5,
            "a80468dffa243788ca63bc7d4d330fc2e2f8cfde5eb7be27b728f374fb53b03d"
        )
    );
    // 2501 particles at the coarse 0.08 m pass, 5001 at its half do not: the order
    // stage is refused, and the search goes on from the coarse spacing.
    let limits = Limits {
        max_particles: 4000,
        ..Limits::default()
    };
    let (digest, jobs, last) = chain_digest(
        json!({"case": "pulse", "scene": {"numerics": {"t_end": 0.01}},
               "target": {"l_error": 0.05, "h_ratios": [1.0, 1.2]}}),
        &limits,
        |job| {
            let n = &job.scene.scene().numerics;
            let (h, cfl, dx) = (n.h_ratio, n.cfl, n.dx);
            let l_error = (cfl <= 2.0).then_some(5.0 * h * h * dx * dx);
            let ran = Evaluated {
                l_error,
                work: (200.0 / dx) * (85.0 / cfl),
                dx,
                cfl,
            };
            (l_error.is_some(), ran)
        },
    );
    assert_eq!(
        (jobs, digest.as_str()),
        (
            52,
            "71a1f005e11f9355f729f39084bf990fe6ba8d43695b88bfe41c70ef4e81677c"
        )
    );
    let Some(cspm_study::chain::Chain::Target(state)) = &last.chain else {
        panic!("{last:?}")
    };
    let refused = state.trials.iter().filter(|k| k.refused.is_some()).count();
    assert_eq!(refused, 2);
}

/// The stored row of job `i` of a chain that ran `point` and gave `ran` in
/// `particles` times `steps` particle-steps.
fn row(i: usize, point: &Point, stable: bool, ran: Evaluated, steps: i64) -> ResultRow {
    ResultRow {
        job_id: i as i64 + 1,
        ordinal: i as i64,
        params: Value::Object(point.params.clone()),
        status: if stable {
            JobStatus::Succeeded
        } else {
            JobStatus::Diverged
        },
        l_error: ran.l_error,
        m_error: ran.l_error.map(|l| 10.0 * l),
        wall_s: Some(0.25 + i as f64),
        steps: Some(steps),
        steps_done: Some(steps),
        particles: Some(point.scene.particles() as i64),
        dx_run: Some(ran.dx),
        cfl_run: Some(ran.cfl),
        probes: None,
        shift: None,
        samples: None,
        chain: job_of(point.clone()).chain,
        attempt: 1,
        reused: false,
        reused_from: None,
        reason: None,
    }
}

/// The hex SHA-256 of a served body's JSON text.
fn served(body: impl serde::Serialize) -> String {
    let text = serde_json::to_string(&body).unwrap();
    Sha256::digest(text.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// What `/convergence`, `/stability` and `/cheapest` serve from stored rows is
/// what they always served: the bodies' JSON, digested.
#[test]
fn reads_serve_what_they_always_served() {
    // A target chain run to its end, every job's row stored, one refused.
    let body = json!({"case": "pulse", "scene": {"numerics": {"t_end": 0.01}},
                      "target": {"l_error": 0.05, "h_ratios": [1.0, 1.2]}});
    let limits = Limits {
        max_particles: 4000,
        ..Limits::default()
    };
    let spec = SweepSpec::from_value(body.clone()).unwrap();
    let points = spec.expand(&Limits::default(), 100).unwrap();
    let plan = serde_json::to_value(spec.plan(&points)).unwrap();
    let mut job = points[0].clone();
    let mut rows = Vec::new();
    loop {
        let n = &job.scene.scene().numerics;
        let (h, cfl, dx) = (n.h_ratio, n.cfl, n.dx);
        let l_error = (cfl <= 2.0).then_some(5.0 * h * h * dx * dx);
        let ran = Evaluated {
            l_error,
            work: job.scene.particles() as f64 * job.scene.steps() as f64,
            dx: job.scene.dx(),
            cfl: job.scene.cfl(),
        };
        rows.push(row(
            rows.len(),
            &job,
            l_error.is_some(),
            ran,
            job.scene.steps() as i64,
        ));
        match follow_up(&job, l_error.is_some(), ran, &limits).unwrap() {
            Some(next) => job = next,
            None => break,
        }
    }
    let map = cheapest_of(body.clone(), Some(plan.clone()), &rows)
        .unwrap()
        .unwrap();
    assert!(map.groups[0].resolved && map.groups[0].refused == 2);
    assert_eq!(
        served(&map),
        "d20630f9087f0d71d20fc2bd81736ed7ea4df69d9e5fca1caf334932e2bb4d07"
    );
    // The same runs read as a stability map on cfl.
    let stability = stability_of(body, Some(plan), Some("cfl"), &rows).unwrap();
    assert_eq!(
        served(&stability),
        "542306fe03469c248d482dad87bae2f3942c43717c982f91a6c393b3fd81a97d"
    );
    // A stability search's chain.
    let body = json!({"case": "pulse", "grid": {"dx": [0.08, 0.1]},
                      "search": {"key": "cfl", "lo": 0.5, "hi": 2.0, "tol": 0.05}});
    let spec = SweepSpec::from_value(body.clone()).unwrap();
    let points = spec.expand(&Limits::default(), 100).unwrap();
    let mut rows = Vec::new();
    for first in &points {
        let mut job = first.clone();
        loop {
            let stable = job.scene.cfl() <= 1.0;
            let ran = Evaluated {
                l_error: stable.then_some(0.01 * job.scene.cfl()),
                work: 1.0,
                dx: job.scene.dx(),
                cfl: job.scene.cfl(),
            };
            rows.push(row(rows.len(), &job, stable, ran, 100));
            match follow_up(&job, stable, ran, &Limits::default()).unwrap() {
                Some(next) => job = next,
                None => break,
            }
        }
    }
    // Stored without a plan (as before plans were kept): made again from the spec.
    // Its `search.key` is the dotted path `key` is (issue 39 item 12: `cfl` beside
    // `numerics.cfl` before), the one change to what this read serves.
    let stability = stability_of(body, None, None, &rows).unwrap();
    assert!(stability.groups.iter().all(|g| g.resolved));
    assert_eq!(
        stability.search.as_ref().map(|s| s.key.as_str()),
        Some("numerics.cfl")
    );
    assert_eq!(
        served(&stability),
        "a265916928cb14dad54e7799d7ac0a9456a0687c4471048f13c4e268eed55cb4"
    );
    // Convergence: two methods over four spacings and three CFLs, with probes,
    // samples and shifts; one row diverged, one without a result yet.
    let mut rows = Vec::new();
    for (m, method) in ["cspm", "sph"].into_iter().enumerate() {
        for dx in [0.02, 0.04, 0.08, 0.1] {
            for cfl in [0.1, 0.5, 0.9] {
                let e = (1.0 + m as f64) * dx * dx * (1.0 + 0.1 * cfl);
                let xs: Vec<f64> = (0..5).map(|k| k as f64).collect();
                let p: Vec<Vec<f64>> = [0.1, 0.2]
                    .iter()
                    .map(|t| {
                        xs.iter()
                            .map(|x| x.sin() * t + 3.0 * dx * dx * x.cos())
                            .collect()
                    })
                    .collect();
                let samples = json!({"t": [0.1, 0.2], "x": xs, "p": p,
                                     "p_exact": [[null, null, null, null, null],
                                                 [null, null, null, null, null]]});
                let i = rows.len();
                rows.push(ResultRow {
                    job_id: i as i64 + 1,
                    ordinal: i as i64,
                    params: json!({"method": method, "dx": dx, "cfl": cfl}),
                    status: JobStatus::Succeeded,
                    l_error: Some(e),
                    m_error: Some(10.0 * e),
                    wall_s: Some(1.0 / dx),
                    steps: Some((10.0 / (cfl * dx)) as i64),
                    steps_done: Some((10.0 / (cfl * dx)) as i64),
                    particles: Some((200.0 / dx) as i64 + 1),
                    dx_run: Some(dx),
                    cfl_run: Some(cfl),
                    probes: Some(json!([
                        {"x": 50.0, "t": 0.5, "p": 1.0 + 3.0 * e, "p_exact": 1.0},
                        {"x": 60.0, "t": 0.5, "p": 2.0 - e * e, "p_exact": null},
                    ])),
                    shift: Some(-30.0 * dx * dx + 3.3 * (cfl * dx).powi(2) + 50.0 * dx.powi(4)),
                    samples: Some(samples),
                    chain: None,
                    attempt: 1,
                    reused: false,
                    reused_from: None,
                    reason: None,
                });
            }
        }
    }
    rows[3].status = JobStatus::Diverged;
    rows[7].status = JobStatus::Queued;
    rows[7].particles = None;
    let groups = convergence_of(&rows);
    assert_eq!(groups.len(), 6);
    assert_eq!(
        served(&groups),
        "8bd46ee4694c41a461c6fc5ab956c15086270a70910190d1707e8c5261e7bcf1"
    );
    assert_eq!(
        served(orders_of(&rows)),
        "be1564d6a3a7190c1334e438aeb4c950c9c248707ed387ebf4ca317a0c3ce261"
    );
}
