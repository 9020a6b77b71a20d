//! Faults of the storage under `cspm serve`: the disk filling up while jobs run, and
//! a database on a read-only file system. Each needs a real file system in that
//! state, made with `mount` (a size-limited tmpfs; a read-only bind mount), so these
//! tests need root (CI runs as root); elsewhere without it they say so on stderr
//! and pass without checking anything (under `CI` they fail instead).
//!
//! A database that turns read-only *while* the server has it open cannot be made
//! here: the server's open files keep their write access after a chmod, and a
//! read-only remount is refused while files are open for writing. SQLite reports
//! that case as SQLITE_READONLY, which maps to the same 503 as a full disk
//! (`cspm_queue::QueueError::is_unavailable`, unit-tested with a real read-only
//! connection).

use crate::common;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use common::{
    cspm, db_check, get, get_json, post_json, results, submit, wait_finished, wait_for, Server,
};
use serde_json::{json, Value};

/// Whether the fault can be made here. Without root the tests pass without
/// checking anything, except under CI (`CI` set), which runs as root: there a
/// missing privilege is a failure, not a silent skip.
fn can_mount(what: &str) -> bool {
    if is_root() {
        return true;
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "{what} needs root, and CI runs as root"
    );
    eprintln!("skipped: {what} needs root");
    false
}

fn is_root() -> bool {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("Uid:"))
                .map(|l| l.split_whitespace().nth(2) == Some("0"))
        })
        .unwrap_or(false)
}

/// A mount point, unmounted (lazily, so a stray open file cannot block it) on drop.
struct Mount(PathBuf);

impl Mount {
    fn run(args: &[&str]) {
        let out = Command::new("mount")
            .args(args)
            .output()
            .expect("mount runs");
        assert!(
            out.status.success(),
            "mount {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }

    /// A tmpfs of `size` (`8m`) at `at`.
    fn tmpfs(at: &Path, size: &str) -> Mount {
        std::fs::create_dir_all(at).unwrap();
        Self::run(&[
            "-t",
            "tmpfs",
            "-o",
            &format!("size={size}"),
            "tmpfs",
            at.to_str().unwrap(),
        ]);
        Mount(at.to_path_buf())
    }

    /// `from` seen read-only at `at`.
    fn read_only_view(from: &Path, at: &Path) -> Mount {
        std::fs::create_dir_all(at).unwrap();
        Self::run(&["--bind", from.to_str().unwrap(), at.to_str().unwrap()]);
        let mount = Mount(at.to_path_buf());
        Self::run(&["-o", "remount,bind,ro", at.to_str().unwrap()]);
        mount
    }
}

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg("-l").arg(&self.0).status();
    }
}

/// Writes zeros to `file` until the file system is full; returns the bytes written.
fn fill(file: &Path) -> u64 {
    let mut f = std::fs::File::create(file).unwrap();
    let chunk = vec![0u8; 64 * 1024];
    let mut written = 0u64;
    loop {
        match f.write(&chunk) {
            Ok(0) => break,
            Ok(n) => written += n as u64,
            Err(e) if e.kind() == std::io::ErrorKind::StorageFull => break,
            Err(e) => panic!("filling {}: {e}", file.display()),
        }
    }
    let _ = f.sync_all();
    written
}

/// `{"error": {"code", "field", "message"}}` and nothing else.
fn assert_error_shape(v: &Value) {
    assert_eq!(v.as_object().map(|o| o.len()), Some(1), "{v}");
    let e = v["error"].as_object().unwrap();
    assert_eq!(e.len(), 3, "{v}");
    assert!(e["code"].is_string() && e["message"].is_string(), "{v}");
    assert!(e["field"].is_string() || e["field"].is_null(), "{v}");
}

#[test]
fn a_full_disk_gets_503_workers_carry_on_and_all_recovers_once_space_is_freed() {
    if !can_mount("mounting a size-limited tmpfs") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let disk = dir.path().join("disk");
    let _mount = Mount::tmpfs(&disk, "8m");
    let db = disk.join("full.db");
    let env = [
        ("CSPM_WORKERS_LEASE_S", "1"),
        ("CSPM_WORKERS_MAX_ATTEMPTS", "100"),
    ];
    let mut server = Server::start(&db, &env);
    // 20 jobs of 0.1-0.4 s, running while the disk fills.
    let cfl: Vec<f64> = (0..10).map(|i| 0.1 + 0.02 * f64::from(i)).collect();
    let a = submit(
        &server,
        &json!({"name": "before", "case": "pulse",
                "grid": {"dx": [0.04], "cfl": cfl, "method": ["cspm", "sph"]}}),
    );
    wait_for(&server, a, Duration::from_secs(30), |s| {
        s["counts"]["running"].as_i64() >= Some(1)
    });
    let filler = disk.join("filler");
    let filled = fill(&filler);
    assert!(filled > 0);

    // Writes are refused cleanly, reads go on.
    let dx: Vec<f64> = (0..50).map(|i| 0.05 + 0.001 * f64::from(i)).collect();
    let b_body = json!({"name": "during", "case": "pulse", "grid": {"dx": dx}});
    let r = common::post(&server.url("/v1/sweeps"), &b_body);
    assert_eq!(r.status, 503, "{}", r.text);
    assert_eq!(r.header("retry-after"), "5");
    let refused = r.json();
    assert_error_shape(&refused);
    assert_eq!(refused["error"]["code"], "unavailable");
    let status = get_json(&server.url(&format!("/v1/sweeps/{a}")));
    assert_eq!(status["total"], 20);
    assert_eq!(get(&server.url("/v1/sweeps")).0, 200);
    // The workers keep trying (claims, heartbeats and results all fail) for a while.
    std::thread::sleep(Duration::from_secs(2));
    assert!(server.is_running(), "the server survived a full disk");
    let log = server.log_text();
    assert!(
        log.contains("database or disk is full"),
        "the disk really was full: {log}"
    );

    // Space comes back: the same server takes writes again and finishes everything.
    std::fs::remove_file(&filler).unwrap();
    let (code, created) = post_json(&server.url("/v1/sweeps"), &b_body);
    assert_eq!(code, 201, "{created}");
    let b = created["id"].as_i64().unwrap();
    for (id, n) in [(a, 20), (b, 50)] {
        let status = wait_finished(&server, id);
        assert_eq!(status["counts"]["succeeded"], n, "{status}");
        assert!(results(&server, id)
            .iter()
            .all(|r| r["l_error"].as_f64().is_some_and(|e| e > 0.0)));
    }
    let (_, metrics) = get(&server.url("/metrics"));
    let unavailable = metrics
        .lines()
        .find_map(|l| l.strip_prefix("cspm_rejected_requests_total{reason=\"unavailable\"} "))
        .and_then(|n| n.parse::<u64>().ok());
    assert!(unavailable >= Some(1), "{metrics}");
    assert!(server.stop().success());
    let check = db_check(&db);
    assert_eq!(
        (
            check.jobs,
            check.with_one_current,
            check.with_several_current
        ),
        (70, 70, 0)
    );
    assert_eq!(check.integrity, "ok");
}

#[test]
fn a_database_on_a_read_only_file_system_is_refused_clearly_and_left_intact() {
    if !can_mount("a read-only bind mount") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    std::fs::create_dir_all(&data).unwrap();
    let db = data.join("r.db");
    let server = Server::start(&db, &[]);
    let id = submit(
        &server,
        &json!({"case": "pulse", "grid": {"dx": [0.08, 0.1]}}),
    );
    wait_finished(&server, id);
    let before = results(&server, id);
    assert!(server.stop().success());

    let ro = dir.path().join("ro");
    let view = Mount::read_only_view(&data, &ro);
    let start = Instant::now();
    let out = cspm()
        .args(["serve", "--port", "0", "--database"])
        .arg(ro.join("r.db"))
        .output()
        .unwrap();
    assert!(start.elapsed() < Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("ro/r.db") && err.contains("Read-only file system"),
        "a clear message: {err}"
    );
    drop(view);

    let check = db_check(&db);
    assert_eq!((check.jobs, check.with_one_current), (2, 2));
    assert_eq!(check.integrity, "ok");
    // Writable again: the same results, and it takes new work.
    let server = Server::start(&db, &[]);
    assert_eq!(results(&server, id), before);
    let again = submit(&server, &json!({"case": "pulse", "grid": {"dx": [0.09]}}));
    assert_eq!(wait_finished(&server, again)["counts"]["succeeded"], 1);
    assert!(server.stop().success());
}
