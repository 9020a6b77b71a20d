//! Crash test of `cspm serve`: two workers run a sweep of 100 short jobs while the
//! server is killed with SIGKILL at 10 random moments (a seeded schedule: start-up,
//! mid-job, mid-write) and started again each time. At the end every job has exactly
//! one current result, the results equal those of an uninterrupted `cspm sweep run`
//! of the same file (status, l_error and m_error per point), and the database passes
//! `PRAGMA integrity_check`, also after every kill.
//!
//! The seed is printed; `CSPM_CRASH_SEED=N` replays a schedule.

use crate::common;

use std::collections::BTreeMap;
use std::time::Duration;

use common::{
    db_check, results, spawn_serve, submit, sweep_run_json, wait_finished, Server, SplitMix64,
};
use serde_json::{json, Value};

/// The schedule CI runs.
const DEFAULT_SEED: u64 = 0x5eed_0009;
const KILLS: usize = 10;

#[test]
fn a_server_killed_ten_times_mid_sweep_loses_nothing_and_matches_an_uninterrupted_run() {
    let seed = std::env::var("CSPM_CRASH_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(DEFAULT_SEED);
    eprintln!("crash test: seed {seed} (CSPM_CRASH_SEED={seed} replays it)");
    let mut rng = SplitMix64(seed);
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("crash.db");
    // 5 x 10 x 2 = 100 points, sized so that the sweep outlasts the kill schedule
    // (at most 15 s of server life) even on a fast, quiet machine: with dx 0.03-0.05
    // a release build on an idle core finished all 100 before the last kill. About
    // 30 s of work on two idle cores.
    let cfl: Vec<f64> = (0..10).map(|i| 0.1 + 0.02 * f64::from(i)).collect();
    let body = json!({"name": "crash", "case": "pulse",
        "grid": {"dx": [0.015, 0.0175, 0.02, 0.0225, 0.025], "cfl": cfl, "method": ["cspm", "sph"]}});
    // A killed job's lease runs out after 1 s and it is rescued; enough attempts that
    // no job runs out of them however often the schedule interrupts it.
    let env = [
        ("CSPM_WORKERS_LEASE_S", "1"),
        ("CSPM_WORKERS_MAX_ATTEMPTS", "1000"),
    ];

    let server = Server::start(&db, &env);
    let id = submit(&server, &body);
    let mut listening_at_kill = 0;
    let mut finished_at_kill = Vec::new();
    std::thread::sleep(Duration::from_secs_f64(rng.range_f64(0.2, 1.2)));
    server.kill();
    for kill in 1..KILLS {
        let check = db_check(&db);
        assert_eq!(check.integrity, "ok", "after kill {kill}");
        assert_eq!(check.with_several_current, 0, "after kill {kill}");
        finished_at_kill.push(check.with_one_current);
        // From the spawn, so some kills land in start-up (migrations, rescue).
        let (mut child, _log, listening) = spawn_serve(&db, &env);
        std::thread::sleep(Duration::from_secs_f64(rng.range_f64(0.05, 1.5)));
        if listening.try_recv().is_ok() {
            listening_at_kill += 1;
        }
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
    }
    let check = db_check(&db);
    assert_eq!(check.integrity, "ok", "after the last kill");
    finished_at_kill.push(check.with_one_current);
    eprintln!(
        "crash test: {KILLS} kills ({listening_at_kill} of the restarts were listening), \
         jobs with a result after each kill: {finished_at_kill:?}"
    );
    assert!(
        check.with_one_current < 100,
        "the sweep was still running when the last kill came (else the kills tested nothing)"
    );

    let server = Server::start(&db, &env);
    let status = wait_finished(&server, id);
    let rows = results(&server, id);
    assert!(server.stop().success());
    assert_eq!(status["total"], 100, "{status}");
    assert_eq!(rows.len(), 100);
    let check = db_check(&db);
    assert_eq!(
        (
            check.jobs,
            check.with_one_current,
            check.with_several_current
        ),
        (100, 100, 0)
    );
    assert_eq!(check.integrity, "ok");
    let retried = rows
        .iter()
        .filter(|r| r["attempt"].as_i64() > Some(1))
        .count();
    eprintln!("crash test: {retried} jobs needed more than one attempt");
    assert!(retried > 0, "some job was interrupted and run again");

    // The same points without interruption.
    let file = dir.path().join("crash.json");
    std::fs::write(&file, body.to_string()).unwrap();
    let reference = sweep_run_json(&file, &dir.path().join("reference.db"));
    let by_params = |rows: &[Value]| -> BTreeMap<String, (Value, Value, Value)> {
        rows.iter()
            .map(|r| {
                (
                    r["params"].to_string(),
                    (
                        r["status"].clone(),
                        r["l_error"].clone(),
                        r["m_error"].clone(),
                    ),
                )
            })
            .collect()
    };
    let expected = by_params(reference["results"].as_array().unwrap());
    assert_eq!(expected.len(), 100);
    assert!(
        expected.values().all(|(s, _, _)| s == "succeeded"),
        "{expected:?}"
    );
    assert_eq!(by_params(&rows), expected);
}
