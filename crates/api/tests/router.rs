//! The router without a socket (`tower::ServiceExt::oneshot`) on a temporary SQLite
//! file: every bad input gets its status and names its field; the endpoints answer
//! with the fields of DESIGN.md; a sweep runs to the end under workers with a stand-in
//! executor (errors proportional to dx², so the rates are known).

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::body::Body;
use axum::http::{header, Method, Request, StatusCode};
use axum::Router;
use cspm_api::{app, ApiConfig, AppState, MeteredExecutor};
use cspm_queue::{
    Claimed, ExecOutcome, Executor, JobContext, Outcome, Queue, QueueOptions, ResultStatus,
    WorkerOptions,
};
use cspm_solver::scene::Limits;
use serde_json::{json, Value};
use tokio_util::sync::CancellationToken;
use tower::ServiceExt;

struct Harness {
    _dir: tempfile::TempDir,
    state: AppState,
    app: Router,
}

async fn harness() -> Harness {
    let dir = tempfile::tempdir().unwrap();
    let queue = Queue::open(dir.path().join("api.db"), QueueOptions::default())
        .await
        .unwrap();
    let config = ApiConfig {
        limits: Limits {
            max_particles: 20_000,
            ..Limits::default()
        },
        max_sweep_points: 50,
        body_limit: 16 * 1024,
        ..ApiConfig::default()
    };
    let state = AppState::new(queue, config);
    Harness {
        _dir: dir,
        app: app(state.clone()),
        state,
    }
}

struct Reply {
    status: StatusCode,
    content_type: String,
    text: String,
}

impl Reply {
    fn json(&self) -> Value {
        serde_json::from_str(&self.text).unwrap_or_else(|e| panic!("{e}: {}", self.text))
    }

    /// The lines of a CSV answer, checking its status and type.
    fn csv_lines(&self) -> Vec<&str> {
        assert_eq!(self.status, StatusCode::OK, "{}", self.text);
        assert!(
            self.content_type.starts_with("text/csv"),
            "{}",
            self.content_type
        );
        self.text.lines().collect()
    }

    /// The `field` of an error body, checking its shape.
    fn error_field(&self) -> Option<String> {
        let v = self.json();
        let e = &v["error"];
        assert!(e["code"].is_string() && e["message"].is_string(), "{v}");
        e["field"].as_str().map(str::to_string)
    }
}

async fn send(
    app: &Router,
    method: Method,
    uri: &str,
    content_type: Option<&str>,
    body: impl Into<Body>,
) -> Reply {
    let mut req = Request::builder().method(method).uri(uri);
    if let Some(ct) = content_type {
        req = req.header(header::CONTENT_TYPE, ct);
    }
    let resp = app
        .clone()
        .oneshot(req.body(body.into()).unwrap())
        .await
        .unwrap();
    let status = resp.status();
    let content_type = resp
        .headers()
        .get(header::CONTENT_TYPE)
        .map(|v| v.to_str().unwrap().to_string())
        .unwrap_or_default();
    let bytes = axum::body::to_bytes(resp.into_body(), usize::MAX)
        .await
        .unwrap();
    Reply {
        status,
        content_type,
        text: String::from_utf8(bytes.to_vec()).unwrap(),
    }
}

async fn get(app: &Router, uri: &str) -> Reply {
    send(app, Method::GET, uri, None, Body::empty()).await
}

async fn post_json(app: &Router, uri: &str, body: &Value) -> Reply {
    send(
        app,
        Method::POST,
        uri,
        Some("application/json"),
        body.to_string(),
    )
    .await
}

#[tokio::test]
async fn each_bad_sweep_gets_its_status_and_names_its_field() {
    let h = harness().await;
    let json = Some("application/json");
    let big_grid: Vec<f64> = (1..=8).map(|i| 0.01 * f64::from(i)).collect();
    let cases: Vec<(&str, Option<&str>, String, StatusCode, &str)> = vec![
        (
            "unknown case",
            json,
            json!({"case": "nope", "grid": {"dx": [0.1]}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "case",
        ),
        (
            "negative dx in the grid",
            json,
            json!({"case": "pulse", "grid": {"dx": [0.1, 0.05, -0.02]}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "grid.dx[2]",
        ),
        (
            "zero dx in the grid",
            json,
            json!({"case": "pulse", "grid": {"dx": [0.0]}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "grid.dx[0]",
        ),
        (
            "zero cfl in the grid",
            json,
            json!({"case": "pulse", "grid": {"cfl": [0.1, 0.0]}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "grid.cfl[1]",
        ),
        (
            "negative cfl in the scene",
            json,
            json!({"case": "pulse", "scene": {"numerics": {"cfl": -1.0}}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "scene.numerics.cfl",
        ),
        (
            "empty grid list",
            json,
            json!({"case": "pulse", "grid": {"dx": []}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "grid.dx",
        ),
        (
            "grid list not a list",
            json,
            json!({"case": "pulse", "grid": {"dx": 0.1}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "grid.dx",
        ),
        (
            "grid over max points",
            json,
            json!({"case": "pulse", "grid": {"dx": big_grid, "cfl": big_grid}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "grid",
        ),
        (
            "output.exact not a boolean",
            json,
            json!({"case": "pulse", "scene": {"output": {"exact": "yes"}}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "scene.output.exact",
        ),
        (
            "a 2D field on a 1D scene",
            json,
            json!({"case": "pulse", "scene": {"boundary": {"top": {"kind": "rigid"}}}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "scene.boundary.top",
        ),
        (
            "a perfectly matched layer's reflection outside (0, 1)",
            json,
            json!({"case": "pulse2d", "scene": {"boundary": {"left": {"kind": "pml", "reflection": 1.5}}}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "scene.boundary.left.reflection",
        ),
        (
            "a layer's thickness in the grid, one of them zero",
            json,
            json!({"case": "pulse2d", "scene": {"domain": {"x_min": -5.0, "x_max": 5.0, "y_min": -5.0, "y_max": 5.0}, "boundary": {"top": {"kind": "pml"}}}, "grid": {"boundary.top.thickness": [8, 0]}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "grid.boundary.top.thickness[1]",
        ),
        (
            "an empty 2D rectangle",
            json,
            json!({"case": "pulse2d", "scene": {"domain": {"y_min": 5.0, "y_max": 5.0}}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "scene.domain.y_max",
        ),
        (
            "a 2D spacing that does not divide the rectangle",
            json,
            json!({"case": "pulse2d", "scene": {"domain": {"x_min": -5.0, "x_max": 5.0, "y_min": -5.0, "y_max": 5.0}}, "grid": {"dx": [0.1, 0.3]}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "grid.dx[1]",
        ),
        (
            "a 2D spacing over the particle limit",
            json,
            json!({"case": "pulse2d", "scene": {"domain": {"x_min": -5.0, "x_max": 5.0, "y_min": -5.0, "y_max": 5.0}}, "grid": {"dx": [0.1, 0.05]}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "grid.dx[1]",
        ),
        (
            "grid point over the particle limit",
            json,
            json!({"case": "pulse", "grid": {"dx": [0.04, 0.005]}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "grid.dx[1]",
        ),
        (
            "scene over the particle limit",
            json,
            json!({"case": "pulse", "scene": {"numerics": {"dx": 0.005}}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "scene.numerics.dx",
        ),
        (
            "unknown scene field",
            json,
            json!({"case": "pulse", "scene": {"numerics": {"bogus": 1}}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "scene.numerics.bogus",
        ),
        (
            "unknown cloud in the grid",
            json,
            json!({"case": "pulse2d", "scene": {"numerics": {"dx": 1.0}}, "grid": {"cloud": ["relaxed", "voronoi"]}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "grid.cloud[1]",
        ),
        (
            "a relaxed cloud on a 1D scene",
            json,
            json!({"case": "pulse", "scene": {"numerics": {"cloud": "relaxed"}}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "scene.numerics.cloud",
        ),
        (
            "jitter out of range on a relaxed cloud",
            json,
            json!({"case": "pulse2d", "scene": {"numerics": {"dx": 1.0, "cloud": "relaxed", "jitter": 0.6}}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "scene.numerics.jitter",
        ),
        (
            "unknown grid key",
            json,
            json!({"case": "pulse", "grid": {"numerics.nope": [1]}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "grid.numerics.nope[0]",
        ),
        (
            "unknown method",
            json,
            json!({"case": "pulse", "grid": {"method": ["cspm", "fem"]}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "grid.method[1]",
        ),
        (
            "unknown top-level field",
            json,
            json!({"cases": "pulse"}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "cases",
        ),
        (
            "body not an object",
            json,
            "[1, 2]".to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "sweep",
        ),
        (
            "NaN",
            json,
            r#"{"case": "pulse", "grid": {"dx": [NaN]}}"#.to_string(),
            StatusCode::BAD_REQUEST,
            "body",
        ),
        (
            "Infinity",
            json,
            r#"{"case": "pulse", "grid": {"cfl": [Infinity]}}"#.to_string(),
            StatusCode::BAD_REQUEST,
            "body",
        ),
        (
            "a number past f64",
            json,
            r#"{"case": "pulse", "grid": {"dx": [1e400]}}"#.to_string(),
            StatusCode::BAD_REQUEST,
            "body",
        ),
        (
            "malformed JSON",
            json,
            r#"{"case": "pulse", "grid": "#.to_string(),
            StatusCode::BAD_REQUEST,
            "body",
        ),
        (
            "empty body",
            json,
            String::new(),
            StatusCode::BAD_REQUEST,
            "body",
        ),
        (
            "wrong content type",
            Some("text/plain"),
            json!({"case": "pulse"}).to_string(),
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "content-type",
        ),
        (
            "no content type",
            None,
            json!({"case": "pulse"}).to_string(),
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "content-type",
        ),
        (
            "body over the limit",
            json,
            format!(r#"{{"name": "{}", "case": "pulse"}}"#, "x".repeat(20_000)),
            StatusCode::PAYLOAD_TOO_LARGE,
            "body",
        ),
    ];
    for (what, content_type, body, status, field) in cases {
        let r = send(&h.app, Method::POST, "/v1/sweeps", content_type, body).await;
        assert_eq!(r.status, status, "{what}: {}", r.text);
        assert!(
            r.content_type.starts_with("application/json"),
            "{what}: {}",
            r.content_type
        );
        assert_eq!(
            r.error_field().as_deref(),
            Some(field),
            "{what}: {}",
            r.text
        );
    }
    // Nothing invalid reached the queue.
    assert!(h.state.queue.list_sweeps(10, 0).await.unwrap().is_empty());
}

#[tokio::test]
async fn error_messages_say_what_is_wrong() {
    let h = harness().await;
    let r = post_json(
        &h.app,
        "/v1/sweeps",
        &json!({"case": "pulse", "grid": {"dx": [0.04, -0.1]}}),
    )
    .await;
    let v = r.json();
    assert_eq!(v["error"]["code"], "invalid");
    assert!(
        v["error"]["message"].as_str().unwrap().contains("positive"),
        "{v}"
    );
    let r = send(
        &h.app,
        Method::POST,
        "/v1/sweeps",
        Some("application/json"),
        r#"{"grid": {"dx": [NaN]}}"#,
    )
    .await;
    let v = r.json();
    assert_eq!(v["error"]["code"], "malformed_json");
    assert!(
        v["error"]["message"].as_str().unwrap().contains("NaN"),
        "{v}"
    );
    let r = post_json(&h.app, "/v1/sweeps", &json!({"case": "pulse", "grid": {"dx": [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8], "cfl": [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]}})).await;
    assert!(
        r.json()["error"]["message"]
            .as_str()
            .unwrap()
            .contains("56 points, over the limit of 50"),
        "{}",
        r.text
    );
}

#[tokio::test]
async fn unknown_ids_are_404_and_bad_ids_400() {
    let h = harness().await;
    for (method, uri) in [
        (Method::GET, "/v1/sweeps/999"),
        (Method::GET, "/v1/sweeps/999/results"),
        (Method::GET, "/v1/sweeps/999/results?format=csv"),
        (Method::GET, "/v1/sweeps/999/convergence"),
        (Method::GET, "/v1/sweeps/999/cheapest"),
        (Method::POST, "/v1/sweeps/999/cancel"),
        (Method::GET, "/v1/jobs/999"),
    ] {
        let r = send(&h.app, method.clone(), uri, None, Body::empty()).await;
        assert_eq!(
            r.status,
            StatusCode::NOT_FOUND,
            "{method} {uri}: {}",
            r.text
        );
        assert_eq!(r.error_field().as_deref(), Some("id"), "{uri}");
        assert_eq!(r.json()["error"]["code"], "not_found");
    }
    let r = post_json(&h.app, "/v1/sweeps/999/rerun", &json!({"select": "all"})).await;
    assert_eq!(r.status, StatusCode::NOT_FOUND, "{}", r.text);
    assert_eq!(r.error_field().as_deref(), Some("id"));

    let r = get(&h.app, "/v1/sweeps/abc").await;
    assert_eq!(r.status, StatusCode::BAD_REQUEST);
    assert_eq!(r.error_field().as_deref(), Some("id"));
    // Routes and methods that do not exist answer in the same JSON shape.
    let r = get(&h.app, "/v2/nothing").await;
    assert_eq!(r.status, StatusCode::NOT_FOUND);
    assert_eq!(r.error_field(), None);
    let r = send(&h.app, Method::DELETE, "/v1/sweeps", None, Body::empty()).await;
    assert_eq!(r.status, StatusCode::METHOD_NOT_ALLOWED);
    assert_eq!(r.json()["error"]["code"], "method_not_allowed");
}

#[tokio::test]
async fn bad_rerun_selects_and_query_parameters_name_their_field() {
    let h = harness().await;
    let r = post_json(
        &h.app,
        "/v1/sweeps",
        &json!({"case": "pulse", "grid": {"dx": [0.1]}}),
    )
    .await;
    assert_eq!(r.status, StatusCode::CREATED, "{}", r.text);
    let id = r.json()["id"].as_i64().unwrap();
    let rerun = format!("/v1/sweeps/{id}/rerun");
    for (body, field) in [
        (json!({"select": "some"}), "select"),
        (json!({"select": ["failed"]}), "select"),
        (json!({}), "select"),
        (json!({"selct": "all"}), "selct"),
    ] {
        let r = post_json(&h.app, &rerun, &body).await;
        assert_eq!(
            r.status,
            StatusCode::UNPROCESSABLE_ENTITY,
            "{body}: {}",
            r.text
        );
        assert_eq!(r.error_field().as_deref(), Some(field), "{body}");
    }
    let r = send(
        &h.app,
        Method::POST,
        &rerun,
        Some("text/plain"),
        "select=all",
    )
    .await;
    assert_eq!(r.status, StatusCode::UNSUPPORTED_MEDIA_TYPE);
    let r = post_json(&h.app, &rerun, &json!({"select": "failed"})).await;
    assert_eq!(r.status, StatusCode::OK);
    assert_eq!(
        r.json(),
        json!({"sweep_id": id, "select": "failed", "queued": 0})
    );

    for (uri, status, field) in [
        (
            "/v1/sweeps?limit=0",
            StatusCode::UNPROCESSABLE_ENTITY,
            "limit",
        ),
        (
            "/v1/sweeps?limit=5000",
            StatusCode::UNPROCESSABLE_ENTITY,
            "limit",
        ),
        ("/v1/sweeps?limit=ten", StatusCode::BAD_REQUEST, "limit"),
        (
            "/v1/sweeps?offset=-1",
            StatusCode::UNPROCESSABLE_ENTITY,
            "offset",
        ),
    ] {
        let r = get(&h.app, uri).await;
        assert_eq!(r.status, status, "{uri}: {}", r.text);
        assert_eq!(r.error_field().as_deref(), Some(field), "{uri}");
    }
    let r = get(&h.app, &format!("/v1/sweeps/{id}/results?format=xml")).await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(r.error_field().as_deref(), Some("format"));
}

#[tokio::test]
async fn sweeps_are_listed_newest_first_in_pages() {
    let h = harness().await;
    let mut ids = Vec::new();
    for dx in [0.1, 0.08, 0.05] {
        let r = post_json(
            &h.app,
            "/v1/sweeps",
            &json!({"name": format!("dx {dx}"), "case": "pulse", "grid": {"dx": [dx]}}),
        )
        .await;
        assert_eq!(r.status, StatusCode::CREATED);
        ids.push(r.json()["id"].as_i64().unwrap());
    }
    let page = |v: Value| -> Vec<i64> {
        v["sweeps"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["id"].as_i64().unwrap())
            .collect()
    };
    assert_eq!(
        page(get(&h.app, "/v1/sweeps").await.json()),
        [ids[2], ids[1], ids[0]]
    );
    let first = get(&h.app, "/v1/sweeps?limit=2").await.json();
    assert_eq!(page(first.clone()), [ids[2], ids[1]]);
    assert_eq!(
        (first["limit"].as_i64(), first["offset"].as_i64()),
        (Some(2), Some(0))
    );
    assert_eq!(
        page(get(&h.app, "/v1/sweeps?limit=2&offset=2").await.json()),
        [ids[0]]
    );
    let s = &first["sweeps"][0];
    assert_eq!(s["name"], "dx 0.05");
    assert_eq!(s["total"], 1);
    assert_eq!(s["counts"]["queued"], 1);
    assert_eq!(s["finished"], false);
}

/// Stands in for the solver: errors proportional to dx² (rate 2 in particle count up
/// to the +1 particle), m_error ten times l_error. A point with `cfl` above 1
/// "diverges". A point whose `name` is `slow` runs until cancelled.
struct FakeSolver;

impl Executor for FakeSolver {
    fn execute(&self, job: &Claimed, ctx: &JobContext) -> ExecOutcome {
        if job.scene["name"] == "slow" {
            while !ctx.cancel_flag().load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(5));
            }
            return ExecOutcome::Cancelled;
        }
        let n = &job.scene["numerics"];
        let d = &job.scene["domain"];
        let dx = n["dx"].as_f64().unwrap();
        let particles =
            ((d["x_max"].as_f64().unwrap() - d["x_min"].as_f64().unwrap()) / dx).round() as i64 + 1;
        let diverged = n["cfl"].as_f64().unwrap() > 1.0;
        let l = (!diverged).then_some(5.0 * dx * dx);
        ExecOutcome::Done(Outcome {
            status: if diverged {
                ResultStatus::Diverged
            } else {
                ResultStatus::Succeeded
            },
            l_error: l,
            m_error: l.map(|l| 10.0 * l),
            wall_s: 0.001,
            steps: 10,
            particles,
            dx: Some(dx),
            cfl: n["cfl"].as_f64(),
            probes: None,
            shift: None,
            samples: None,
            report: if diverged {
                json!({"fake": true, "status": "diverged", "steps": 1000, "steps_done": 10,
                       "reason": "the pressure grew past 1e6 times the initial peak"})
            } else {
                json!({"fake": true})
            },
        })
    }
}

fn start_workers(state: &AppState) -> (CancellationToken, tokio::task::JoinHandle<()>) {
    let stop = CancellationToken::new();
    let exec = Arc::new(MeteredExecutor::new(FakeSolver, Arc::clone(&state.metrics)));
    let opts = WorkerOptions {
        workers: 2,
        lease: Duration::from_secs(5),
        heartbeat: Duration::from_millis(50),
        poll: Duration::from_millis(20),
        shutdown_grace: Duration::from_millis(100),
        ..WorkerOptions::default()
    };
    let handle = tokio::spawn({
        let (queue, stop) = (state.queue.clone(), stop.clone());
        async move {
            cspm_queue::run_workers(queue, exec, opts, stop)
                .await
                .unwrap();
        }
    });
    (stop, handle)
}

async fn wait_finished(app: &Router, id: i64) -> Value {
    let start = Instant::now();
    loop {
        let v = get(app, &format!("/v1/sweeps/{id}")).await.json();
        if v["finished"] == true {
            return v;
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "sweep {id} did not finish: {v}"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

#[tokio::test]
async fn a_sweep_runs_to_results_convergence_rerun_and_metrics() {
    let h = harness().await;
    let (stop, workers) = start_workers(&h.state);
    let body = json!({"name": "conv", "case": "pulse",
        "grid": {"dx": [0.02, 0.04, 0.08], "cfl": [0.1, 2.0], "method": ["cspm", "sph"]}});
    let r = post_json(&h.app, "/v1/sweeps", &body).await;
    assert_eq!(r.status, StatusCode::CREATED, "{}", r.text);
    let created = r.json();
    assert_eq!(created["jobs"], 12);
    assert_eq!(created["reused"], 0);
    assert_eq!(
        (&created["points"], &created["max_jobs"]),
        (&json!(12), &json!(12))
    );
    let id = created["id"].as_i64().unwrap();

    let status = wait_finished(&h.app, id).await;
    assert_eq!(
        status["counts"],
        json!({"queued": 0, "running": 0, "succeeded": 6, "diverged": 6, "failed": 0, "cancelled": 0})
    );
    assert_eq!(status["progress"], 1.0);
    assert_eq!(status["spec"], body);
    assert_eq!(status["total"], 12);

    let results = get(&h.app, &format!("/v1/sweeps/{id}/results"))
        .await
        .json();
    let rows = results["results"].as_array().unwrap();
    assert_eq!(rows.len(), 12);
    for row in rows {
        for key in [
            "job_id",
            "params",
            "status",
            "l_error",
            "m_error",
            "wall_s",
            "steps",
            "particles",
            "attempt",
        ] {
            assert!(row.get(key).is_some(), "{key} missing in {row}");
        }
        let dx = row["params"]["dx"].as_f64().unwrap();
        if row["params"]["cfl"] == 0.1 {
            assert_eq!(row["status"], "succeeded");
            assert_eq!(row["l_error"].as_f64().unwrap(), 5.0 * dx * dx);
        } else {
            assert_eq!(row["status"], "diverged");
            assert!(
                row["l_error"].is_null() && row["m_error"].is_null(),
                "{row}"
            );
        }
        assert_eq!(row["attempt"], 1);
    }

    // CSV: a header row and one row per point, the same numbers as the JSON.
    let csv = get(&h.app, &format!("/v1/sweeps/{id}/results?format=csv")).await;
    let lines = csv.csv_lines();
    assert_eq!(lines.len(), 13);
    assert_eq!(
        lines[0],
        "job_id,ordinal,cfl,dx,method,status,l_error,m_error,wall_s,steps,particles,dx_run,cfl_run,attempt,reused,reused_from,shift,reason,steps_done"
    );
    let first: Vec<&str> = lines[1].split(',').collect();
    assert_eq!(first[0], rows[0]["job_id"].to_string());
    assert_eq!(
        first[6].parse::<f64>().unwrap(),
        rows[0]["l_error"].as_f64().unwrap()
    );

    // Convergence: the two cfl 0.1 groups (one per method) with rate 2; the diverged
    // points have no errors: their groups fit nothing and list each point as
    // excluded, with the reason.
    let conv = get(&h.app, &format!("/v1/sweeps/{id}/convergence"))
        .await
        .json();
    let groups = conv["convergence"].as_array().unwrap();
    assert_eq!(groups.len(), 4, "{conv}");
    let (fitted, diverged): (Vec<&Value>, Vec<&Value>) =
        groups.iter().partition(|g| g["group"]["cfl"] == 0.1);
    assert_eq!(fitted.len(), 2, "{conv}");
    for g in &diverged {
        assert!(g["points"].as_array().unwrap().is_empty(), "{g}");
        assert!(g["rate_l"].is_null() && g["rate_m"].is_null(), "{g}");
        let excluded = g["excluded"].as_array().unwrap();
        assert_eq!(excluded.len(), 3, "{g}");
        assert!(excluded.iter().all(|e| e["reason"] == "diverged"), "{g}");
    }
    for g in fitted {
        assert!(g["excluded"].as_array().unwrap().is_empty(), "{g}");
        let points = g["points"].as_array().unwrap();
        assert_eq!(points.len(), 3);
        assert_eq!(points[0]["dx"], 0.08, "coarsest first");
        for rate in ["rate_l", "rate_m"] {
            for est in ["endpoints", "fit"] {
                let v = g[rate][est].as_f64().unwrap();
                assert!((v - 2.0).abs() < 0.01, "{rate}.{est} = {v}");
            }
        }
        // The stand-in's errors are C dx^2: the observed order against dx is 2,
        // inside its interval, on the three points.
        for order in ["order_l", "order_m"] {
            let o = &g[order];
            let fit = o["fit"].as_f64().unwrap();
            let (lo, hi) = (
                o["ci95"][0].as_f64().unwrap(),
                o["ci95"][1].as_f64().unwrap(),
            );
            assert!(
                (fit - 2.0).abs() < 1e-6 && lo <= fit && fit <= hi,
                "{order}: {o}"
            );
            assert!(hi - lo < 1e-3, "{order}: {o}");
            assert_eq!(o["points"], 3, "{o}");
        }
        assert_eq!(g["asymptotic"]["in_range"], true, "{g}");
    }
    for g in &diverged {
        assert!(
            g["order_l"].is_null() && g["asymptotic"]["in_range"].is_null(),
            "{g}"
        );
    }
    // The same table as CSV: a header and one row per group.
    let csv = get(&h.app, &format!("/v1/sweeps/{id}/convergence?format=csv")).await;
    let lines = csv.csv_lines();
    assert_eq!(lines.len(), 1 + groups.len(), "{}", csv.text);
    assert!(
        lines[0].starts_with("cfl,method,points,excluded,order_l,"),
        "{}",
        lines[0]
    );
    let bad = get(&h.app, &format!("/v1/sweeps/{id}/convergence?format=xml")).await;
    assert_eq!(bad.status, StatusCode::UNPROCESSABLE_ENTITY);

    // Rerun the diverged subset: new attempts, history kept.
    let r = post_json(
        &h.app,
        &format!("/v1/sweeps/{id}/rerun"),
        &json!({"select": "diverged"}),
    )
    .await;
    assert_eq!(
        r.json(),
        json!({"sweep_id": id, "select": "diverged", "queued": 6})
    );
    wait_finished(&h.app, id).await;
    let rows = get(&h.app, &format!("/v1/sweeps/{id}/results"))
        .await
        .json()["results"]
        .clone();
    let diverged: Vec<&Value> = rows
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["status"] == "diverged")
        .collect();
    assert_eq!(diverged.len(), 6);
    assert!(diverged.iter().all(|r| r["attempt"] == 2), "{rows}");
    let job = get(&h.app, &format!("/v1/jobs/{}", diverged[0]["job_id"]))
        .await
        .json();
    assert_eq!(job["attempt"], 2);
    assert_eq!(job["attempts"].as_array().unwrap().len(), 2, "{job}");
    assert!(job["attempts"]
        .as_array()
        .unwrap()
        .iter()
        .all(|a| a["outcome"] == "diverged" && a["status"] == a["outcome"]));
    let history = job["history"].as_array().unwrap();
    assert_eq!(history.len(), 2, "{job}");
    assert_eq!(
        (
            history[0]["current"].as_bool(),
            history[1]["current"].as_bool()
        ),
        (Some(false), Some(true))
    );
    assert_eq!(job["result"]["report"]["fake"], true);
    assert_eq!(job["result"]["report"]["status"], "diverged");
    assert_eq!(job["sweep_id"], id);
    assert_eq!(job["params"], diverged[0]["params"]);

    // The same body again reuses every computed point.
    let again = post_json(&h.app, "/v1/sweeps", &body).await.json();
    assert_eq!(
        (again["jobs"].as_i64(), again["reused"].as_i64()),
        (Some(12), Some(12))
    );

    // Metrics: stored job counts, run times of this process, requests by route.
    let m = get(&h.app, "/metrics").await;
    assert!(
        m.content_type.starts_with("text/plain"),
        "{}",
        m.content_type
    );
    for line in [
        "cspm_jobs{status=\"succeeded\"} 12",
        "cspm_jobs{status=\"diverged\"} 12",
        "cspm_queue_depth 0",
        "cspm_job_run_seconds_count{outcome=\"succeeded\"} 6",
        "cspm_job_run_seconds_count{outcome=\"diverged\"} 12",
        "cspm_http_requests_total{method=\"POST\",route=\"/v1/sweeps\",status=\"201\"} 2",
    ] {
        assert!(
            m.text.lines().any(|l| l == line),
            "missing {line} in\n{}",
            m.text
        );
    }
    assert!(
        m.text.contains("route=\"/v1/sweeps/{id}\",status=\"200\""),
        "{}",
        m.text
    );

    stop.cancel();
    workers.await.unwrap();
}

#[tokio::test]
async fn cancel_stops_queued_and_running_jobs() {
    let h = harness().await;
    let (stop, workers) = start_workers(&h.state);
    let r = post_json(&h.app, "/v1/sweeps", &json!({"case": "pulse", "scene": {"name": "slow"}, "grid": {"dx": [0.1, 0.09, 0.08, 0.07, 0.06]}})).await;
    let id = r.json()["id"].as_i64().unwrap();
    let start = Instant::now();
    while get(&h.app, &format!("/v1/sweeps/{id}")).await.json()["counts"]["running"] != 2 {
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "workers did not start"
        );
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let r = post_json(&h.app, &format!("/v1/sweeps/{id}/cancel"), &json!({})).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text);
    // The 3 queued jobs are cancelled now; the 2 running ones are asked to stop
    // and may still finish first (here they are too slow to).
    assert_eq!(
        r.json(),
        json!({"sweep_id": id, "cancelled": 3, "running": 2})
    );
    let status = wait_finished(&h.app, id).await;
    assert_eq!(status["counts"]["cancelled"], 5, "{status}");
    stop.cancel();
    workers.await.unwrap();
}

#[tokio::test]
async fn health_and_openapi_describe_the_service() {
    let h = harness().await;
    let r = get(&h.app, "/healthz").await;
    assert_eq!(r.status, StatusCode::OK);
    let v = r.json();
    assert_eq!(v["status"], "ok");
    assert_eq!(v["solver_version"], cspm_solver::SOLVER_VERSION);

    let doc = get(&h.app, "/openapi.json").await.json();
    assert!(doc["openapi"].as_str().unwrap().starts_with("3."), "{doc}");
    let paths = doc["paths"].as_object().unwrap();
    for (path, method) in [
        ("/v1/sweeps", "post"),
        ("/v1/sweeps", "get"),
        ("/v1/sweeps/{id}", "get"),
        ("/v1/sweeps/{id}/results", "get"),
        ("/v1/sweeps/{id}/convergence", "get"),
        ("/v1/sweeps/{id}/stability", "get"),
        ("/v1/sweeps/{id}/cheapest", "get"),
        ("/v1/sweeps/{id}/rerun", "post"),
        ("/v1/sweeps/{id}/cancel", "post"),
        ("/v1/jobs/{id}", "get"),
        ("/healthz", "get"),
        ("/metrics", "get"),
        ("/openapi.json", "get"),
        ("/", "get"),
        ("/assets/{file}", "get"),
        ("/assets/vendor/{file}", "get"),
    ] {
        assert!(
            paths.get(path).and_then(|p| p.get(method)).is_some(),
            "{method} {path} missing"
        );
    }
    // The documented sweep body has exactly the fields the solver's SweepSpec parses.
    let spec = cspm_study::sweep::SweepSpec::from_value(json!({})).unwrap();
    let mut parsed: Vec<String> = serde_json::to_value(spec)
        .unwrap()
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect();
    let mut documented: Vec<String> = doc["components"]["schemas"]["SweepBody"]["properties"]
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect();
    parsed.sort();
    documented.sort();
    assert_eq!(documented, parsed);
    let error = &doc["components"]["schemas"]["ErrorDetail"]["properties"];
    for key in ["code", "field", "message"] {
        assert!(error.get(key).is_some(), "{key}");
    }
}

#[tokio::test]
async fn the_whole_app_serves_the_dashboard_and_the_vendored_plotting_library() {
    let h = harness().await;
    let page = get(&h.app, "/").await;
    assert_eq!(page.status, StatusCode::OK);
    assert!(
        page.content_type.starts_with("text/html"),
        "{}",
        page.content_type
    );
    assert!(page.text.contains("/assets/vendor/uPlot.iife.min.js"));
    // Through every layer (JSON error bodies, metrics, body limit), byte for byte.
    let js = get(&h.app, "/assets/vendor/uPlot.iife.min.js").await;
    assert_eq!(js.status, StatusCode::OK);
    assert!(
        js.content_type.starts_with("text/javascript"),
        "{}",
        js.content_type
    );
    assert!(js.text == include_str!("../assets/vendor/uPlot.iife.min.js"));
    let missing = get(&h.app, "/assets/vendor/d3.min.js").await;
    assert_eq!(missing.status, StatusCode::NOT_FOUND);
    assert_eq!(missing.json()["error"]["code"], "not_found");
}

#[tokio::test]
async fn a_declared_body_over_the_limit_is_refused_before_it_is_read() {
    let h = harness().await;
    let body = format!(r#"{{"name": "{}", "case": "pulse"}}"#, "x".repeat(20_000));
    let req = Request::builder()
        .method(Method::POST)
        .uri("/v1/sweeps")
        .header(header::CONTENT_TYPE, "application/json")
        .header(header::CONTENT_LENGTH, body.len())
        .body(Body::from(body))
        .unwrap();
    let resp = h.app.clone().oneshot(req).await.unwrap();
    assert_eq!(resp.status(), StatusCode::PAYLOAD_TOO_LARGE);
    let bytes = axum::body::to_bytes(resp.into_body(), usize::MAX)
        .await
        .unwrap();
    let v: Value = serde_json::from_slice(&bytes).unwrap();
    assert_eq!(v["error"]["code"], "payload_too_large");
    assert_eq!(v["error"]["field"], "body");
}

#[tokio::test]
async fn a_request_past_the_timeout_gets_408_and_enqueues_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let queue = Queue::open(dir.path().join("t.db"), QueueOptions::default())
        .await
        .unwrap();
    let state = AppState::new(
        queue.clone(),
        ApiConfig {
            request_timeout: Duration::from_millis(1),
            ..ApiConfig::default()
        },
    );
    // 2000 points to resolve, validate and hash: far longer than 1 ms.
    let dx: Vec<f64> = (0..40).map(|i| 0.05 + 0.001 * f64::from(i)).collect();
    let cfl: Vec<f64> = (0..50).map(|i| 0.1 + 0.01 * f64::from(i)).collect();
    let r = post_json(
        &app(state),
        "/v1/sweeps",
        &json!({"case": "pulse", "grid": {"dx": dx, "cfl": cfl}}),
    )
    .await;
    assert_eq!(r.status, StatusCode::REQUEST_TIMEOUT, "{}", r.text);
    assert_eq!(r.json()["error"]["code"], "timeout");
    // The abandoned request never reaches the queue.
    tokio::time::sleep(Duration::from_millis(500)).await;
    assert!(queue.list_sweeps(10, 0).await.unwrap().is_empty());
}

#[tokio::test]
async fn openapi_documents_results_as_json_and_csv() {
    let h = harness().await;
    let doc = get(&h.app, "/openapi.json").await.json();
    let ok = &doc["paths"]["/v1/sweeps/{id}/results"]["get"]["responses"]["200"]["content"];
    assert_eq!(
        ok["application/json"]["schema"]["$ref"], "#/components/schemas/ResultsBody",
        "{ok}"
    );
    assert!(ok["text/csv"].is_object(), "{ok}");
    let created = &doc["paths"]["/v1/sweeps"]["post"]["responses"];
    for status in ["201", "400", "413", "415", "422"] {
        assert!(
            created.get(status).is_some(),
            "POST /v1/sweeps documents {status}"
        );
    }
}

/// A state with every limit small enough to reach with a cheap request.
async fn limited(dir: &tempfile::TempDir, config: ApiConfig) -> AppState {
    let queue = Queue::open(dir.path().join("limits.db"), QueueOptions::default())
        .await
        .unwrap();
    AppState::new(queue, config)
}

fn counter(metrics: &str, line_prefix: &str) -> Option<u64> {
    metrics
        .lines()
        .find_map(|l| l.strip_prefix(line_prefix))
        .and_then(|n| n.trim().parse().ok())
}

#[tokio::test]
async fn every_limit_refuses_with_its_status_names_the_field_and_counts_in_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let state = limited(
        &dir,
        ApiConfig {
            limits: Limits {
                max_particles: 30_000,
                max_steps: 100_000,
                max_snapshots: 3,
                max_field_values: 50_000,
                max_particle_steps: 200_000_000,
            },
            max_sweep_points: 50,
            body_limit: 16 * 1024,
            ..ApiConfig::default()
        },
    )
    .await;
    let app = app(state.clone());
    let big_grid: Vec<f64> = (1..=8).map(|i| 0.01 * f64::from(i)).collect();
    let cases: Vec<(&str, String, StatusCode, &str)> = vec![
        (
            "body_limit_bytes",
            format!(r#"{{"name": "{}", "case": "pulse"}}"#, "x".repeat(20_000)),
            StatusCode::PAYLOAD_TOO_LARGE,
            "body",
        ),
        (
            "max_sweep_points",
            json!({"case": "pulse", "grid": {"dx": big_grid, "cfl": big_grid}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "grid",
        ),
        (
            "max_particles",
            json!({"case": "pulse", "grid": {"dx": [0.04, 0.005]}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "grid.dx[1]",
        ),
        (
            "max_steps",
            json!({"case": "pulse", "scene": {"numerics": {"t_end": 10.0}}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "scene.numerics.t_end",
        ),
        (
            "max_snapshots",
            json!({"case": "pulse", "scene": {"output": {"times": [0.1, 0.15, 0.2, 0.25]}}})
                .to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "scene.output.times",
        ),
        (
            "max_field_values",
            json!({"case": "pulse", "scene": {"output": {"fields": true}}, "grid": {"dx": [0.01]}})
                .to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "scene.output.fields",
        ),
        (
            "max_particle_steps",
            json!({"case": "pulse", "scene": {"numerics": {"t_end": 0.5}}}).to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "scene.numerics.t_end",
        ),
    ];
    for (limit, body, status, field) in &cases {
        let r = send(
            &app,
            Method::POST,
            "/v1/sweeps",
            Some("application/json"),
            body.clone(),
        )
        .await;
        assert_eq!(r.status, *status, "{limit}: {}", r.text);
        assert_eq!(
            r.error_field().as_deref(),
            Some(*field),
            "{limit}: {}",
            r.text
        );
        assert!(
            r.json()["error"]["message"]
                .as_str()
                .unwrap()
                .contains("limit"),
            "{limit}: {}",
            r.text
        );
    }
    // The same points under the limits go through.
    let ok = post_json(
        &app,
        "/v1/sweeps",
        &json!({"case": "pulse", "scene": {"output": {"fields": true}}, "grid": {"dx": [0.04]}}),
    )
    .await;
    assert_eq!(ok.status, StatusCode::CREATED, "{}", ok.text);

    let metrics = get(&app, "/metrics").await.text;
    for (limit, ..) in &cases {
        let prefix = format!("cspm_rejected_requests_total{{reason=\"{limit}\"}} ");
        assert_eq!(counter(&metrics, &prefix), Some(1), "{limit}:\n{metrics}");
    }
    let prefix = "cspm_rejected_requests_total{reason=\"max_in_flight\"} ";
    assert_eq!(counter(&metrics, prefix), Some(0), "{metrics}");
    assert_eq!(state.queue.list_sweeps(10, 0).await.unwrap().len(), 1);
}

/// A request body that never arrives: the request holds its place in flight.
struct Stalled;

impl http_body::Body for Stalled {
    type Data = axum::body::Bytes;
    type Error = std::convert::Infallible;

    fn poll_frame(
        self: std::pin::Pin<&mut Self>,
        _: &mut std::task::Context<'_>,
    ) -> std::task::Poll<Option<Result<http_body::Frame<Self::Data>, Self::Error>>> {
        std::task::Poll::Pending
    }
}

#[tokio::test]
async fn past_max_in_flight_a_request_gets_429_until_one_finishes() {
    let dir = tempfile::tempdir().unwrap();
    let state = limited(
        &dir,
        ApiConfig {
            max_in_flight: 2,
            ..ApiConfig::default()
        },
    )
    .await;
    let app = app(state);
    let stalled = || {
        let req = Request::builder()
            .method(Method::POST)
            .uri("/v1/sweeps")
            .header(header::CONTENT_TYPE, "application/json")
            .body(Body::new(Stalled))
            .unwrap();
        tokio::spawn(app.clone().oneshot(req))
    };
    let held = [stalled(), stalled()];
    // The test runtime has one thread: the stalled requests get as far as their
    // body when this task yields. Ask until the third is refused.
    let mut refused = None;
    for _ in 0..1000 {
        tokio::task::yield_now().await;
        let r = get(&app, "/healthz").await;
        if r.status == StatusCode::TOO_MANY_REQUESTS {
            refused = Some(r);
            break;
        }
        assert_eq!(r.status, StatusCode::OK, "{}", r.text);
    }
    let r = refused.expect("a request past the cap is refused");
    assert_eq!(r.json()["error"]["code"], "too_many_requests");
    assert!(r.content_type.starts_with("application/json"));
    assert_eq!(r.error_field(), None);
    // One finishes (here: its client goes away): there is room again.
    held[0].abort();
    let [first, _second] = held;
    let _ = first.await;
    tokio::task::yield_now().await;
    assert_eq!(get(&app, "/healthz").await.status, StatusCode::OK);
    let metrics = get(&app, "/metrics").await.text;
    let n = counter(
        &metrics,
        "cspm_rejected_requests_total{reason=\"max_in_flight\"} ",
    );
    assert!(n >= Some(1), "{metrics}");
}

#[tokio::test]
async fn with_a_token_only_reads_are_open() {
    let dir = tempfile::tempdir().unwrap();
    let state = limited(
        &dir,
        ApiConfig {
            token: cspm_api::Token::new("in-process-token"),
            ..ApiConfig::default()
        },
    )
    .await;
    let app = app(state.clone());
    let body = json!({"case": "pulse", "grid": {"dx": [0.1]}}).to_string();
    let post = |auth: Option<&'static str>| {
        let mut req = Request::builder()
            .method(Method::POST)
            .uri("/v1/sweeps")
            .header(header::CONTENT_TYPE, "application/json");
        if let Some(a) = auth {
            req = req.header(header::AUTHORIZATION, a);
        }
        app.clone()
            .oneshot(req.body(Body::from(body.clone())).unwrap())
    };
    let r = post(None).await.unwrap();
    assert_eq!(r.status(), StatusCode::UNAUTHORIZED);
    assert_eq!(r.headers()[header::WWW_AUTHENTICATE], "Bearer");
    let r = post(Some("Bearer in-process-tokem")).await.unwrap();
    assert_eq!(r.status(), StatusCode::UNAUTHORIZED);
    assert!(state.queue.list_sweeps(10, 0).await.unwrap().is_empty());
    let r = post(Some("Bearer in-process-token")).await.unwrap();
    assert_eq!(r.status(), StatusCode::CREATED);
    for uri in [
        "/v1/sweeps",
        "/v1/sweeps/1",
        "/healthz",
        "/metrics",
        "/openapi.json",
    ] {
        assert_eq!(get(&app, uri).await.status, StatusCode::OK, "{uri}");
    }
    // Unknown routes and methods answer as before once the token is right, and a
    // mutation without it is refused before the route is looked at.
    let r = send(&app, Method::DELETE, "/v1/sweeps/1", None, Body::empty()).await;
    assert_eq!(r.status, StatusCode::UNAUTHORIZED, "{}", r.text);
}

#[tokio::test]
async fn the_stability_map_reads_the_plan_stored_at_submission_not_todays_limits() {
    let h = harness().await;
    let body = json!({"case": "pulse", "grid": {"dx": [0.1, 0.07], "cfl": [0.2, 0.4]}});
    let created = post_json(&h.app, "/v1/sweeps", &body).await;
    assert_eq!(created.status, StatusCode::CREATED, "{}", created.text);
    let id = created.json()["id"].as_i64().unwrap();
    let before = get(&h.app, &format!("/v1/sweeps/{id}/stability")).await;
    assert_eq!(before.status, StatusCode::OK, "{}", before.text);
    let map = before.json();
    let groups = map["groups"].as_array().unwrap();
    assert_eq!(groups.len(), 2, "{map}");
    // 0.07 does not divide the domain: the group's spacing is the one run.
    let dx: Vec<f64> = groups.iter().map(|g| g["dx"].as_f64().unwrap()).collect();
    assert_eq!(dx[0], 0.1);
    assert!(dx[1] < 0.07 && dx[1] > 0.0699, "{dx:?}");
    assert!(groups.iter().all(|g| g["pending"] == json!(2)), "{map}");

    // The same database under limits that would refuse the sweep now.
    let tight = AppState::new(
        h.state.queue.clone(),
        ApiConfig {
            limits: Limits {
                max_particles: 10,
                ..Limits::default()
            },
            max_sweep_points: 1,
            ..ApiConfig::default()
        },
    );
    let refused = post_json(&app(tight.clone()), "/v1/sweeps", &body).await;
    assert_eq!(refused.status, StatusCode::UNPROCESSABLE_ENTITY);
    let after = get(&app(tight), &format!("/v1/sweeps/{id}/stability")).await;
    assert_eq!(after.status, StatusCode::OK, "{}", after.text);
    assert_eq!(after.json(), map);

    // A sweep stored without a plan (before plans were kept) reads the same map.
    let mut legacy = cspm_study::plan_sweep(body.clone(), &Limits::default(), 10).unwrap();
    legacy.plan = None;
    let legacy_id = h.state.queue.create_sweep(legacy).await.unwrap().id;
    let old = get(&h.app, &format!("/v1/sweeps/{legacy_id}/stability")).await;
    assert_eq!(old.status, StatusCode::OK, "{}", old.text);
    assert_eq!(old.json()["groups"], map["groups"]);
}

/// What the server checks that OpenAPI can state is in the document (issue 21
/// item 8: schemathesis found four requests the spec called valid that the server
/// refused), and each stated bound is the one the server enforces.
#[tokio::test]
async fn the_openapi_document_states_the_bounds_the_server_checks() {
    let h = harness().await;
    let doc = get(&h.app, "/openapi.json").await.json();
    let param = |path: &str, method: &str, name: &str| -> Value {
        doc["paths"][path][method]["parameters"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == name)
            .unwrap_or_else(|| panic!("{method} {path} has no {name}"))["schema"]
            .clone()
    };
    let limit = param("/v1/sweeps", "get", "limit");
    assert_eq!(
        (&limit["minimum"], &limit["maximum"]),
        (&json!(1), &json!(1000))
    );
    assert_eq!(param("/v1/sweeps", "get", "offset")["minimum"], 0);
    let schemas = &doc["components"]["schemas"];
    for path in ["/v1/sweeps/{id}/results", "/v1/sweeps/{id}/convergence"] {
        let format = param(path, "get", "format");
        let name = format.to_string();
        assert!(name.contains("Format"), "{path}: {format}");
    }
    assert_eq!(schemas["Format"]["enum"], json!(["json", "csv"]));
    assert_eq!(
        schemas["SelectName"]["enum"],
        json!(["all", "failed", "diverged"])
    );
    assert_eq!(schemas["RerunBody"]["additionalProperties"], false);
    assert_eq!(schemas["RerunBody"]["required"], json!(["select"]));
    let body = &schemas["SweepBody"];
    assert_eq!(body["additionalProperties"], false);
    assert_eq!(body["properties"]["grid"]["type"], "object", "never null");
    assert_eq!(
        body["properties"]["grid"]["additionalProperties"]["minItems"],
        1
    );
    // Issue 39 item 23: the keys a grid may have, as the server checks them.
    let pattern = body["properties"]["grid"]["propertyNames"]["pattern"]
        .as_str()
        .expect("grid keys are constrained");
    for key in [
        "dx",
        "h_ratio",
        "numerics.kinematics",
        "boundary.right.kind",
    ] {
        assert!(
            pattern.contains(key.split('.').next().unwrap()),
            "{key}: {pattern}"
        );
    }
    assert!(!pattern.contains("x-schemathesis"), "{pattern}");
    // Item 22: an order's end points can be null (no number from them).
    let endpoints = &schemas["Order"]["properties"]["endpoints"];
    assert!(
        endpoints.to_string().contains("null"),
        "Order.endpoints is nullable: {endpoints}"
    );
    assert_eq!(body["properties"]["name"]["type"], "string");
    assert_eq!(body["properties"]["priority"]["type"], "integer");
    let cases = body["properties"]["case"]["enum"].as_array().unwrap();
    for case in cspm_solver::scene::CASES {
        assert!(cases.contains(&json!(case)), "{case}");
    }
    assert!(cases.contains(&Value::Null));
    for key in ["lo", "hi", "tol"] {
        assert_eq!(
            schemas["Search"]["properties"][key]["exclusiveMinimum"], 0.0,
            "{key}"
        );
    }
    let description = body["description"].as_str().unwrap();
    for limit in [
        "max_sweep_points",
        "max_particles",
        "max_steps",
        "max_particle_steps",
    ] {
        assert!(description.contains(limit), "{limit} in {description}");
    }

    // Each bound is where the server refuses: just past it is a 422 naming the
    // field, at it is accepted.
    for (uri, status) in [
        ("/v1/sweeps?offset=-1", StatusCode::UNPROCESSABLE_ENTITY),
        ("/v1/sweeps?offset=0", StatusCode::OK),
        ("/v1/sweeps?limit=0", StatusCode::UNPROCESSABLE_ENTITY),
        ("/v1/sweeps?limit=1000", StatusCode::OK),
        ("/v1/sweeps?limit=1001", StatusCode::UNPROCESSABLE_ENTITY),
    ] {
        assert_eq!(get(&h.app, uri).await.status, status, "{uri}");
    }
    for (body, field) in [
        (json!({"case": "pulse", "grid": null}), "grid"),
        (json!({"case": "pulse", "name": null}), "name"),
        (json!({"case": "pulse", "grid": {"dx": []}}), "grid.dx"),
        (
            json!({"case": "pulse", "search": {"lo": 0.0, "hi": 1.0, "tol": 0.1}}),
            "search.lo",
        ),
        (json!({"case": "nope"}), "case"),
    ] {
        let r = post_json(&h.app, "/v1/sweeps", &body).await;
        assert_eq!(
            r.status,
            StatusCode::UNPROCESSABLE_ENTITY,
            "{body}: {}",
            r.text
        );
        assert_eq!(r.json()["error"]["field"], field, "{body}");
    }
}

/// A search sweep's submit answer counts points and jobs apart and says how far
/// its jobs can grow (issue 21 item 1: `{"jobs": 12}` for a sweep that grew to 132).
#[tokio::test]
async fn a_search_sweeps_answer_counts_points_jobs_and_the_most_jobs_apart() {
    let h = harness().await;
    let body = json!({"name": "limits", "case": "pulse",
        "scene": {"numerics": {"t_end": 0.01}},
        "grid": {"h_ratio": [1.0, 1.45, 2.0]},
        "search": {"key": "cfl", "lo": 0.1, "hi": 4.5, "tol": 0.004}});
    let r = post_json(&h.app, "/v1/sweeps", &body).await;
    assert_eq!(r.status, StatusCode::CREATED, "{}", r.text);
    let created = r.json();
    // ceil(log2(4.4 / 0.004)) + 1 = 12 runs per point at most.
    assert_eq!(
        (&created["points"], &created["jobs"], &created["max_jobs"]),
        (&json!(3), &json!(3), &json!(36)),
        "{created}"
    );
    let id = created["id"].as_i64().unwrap();
    let status = get(&h.app, &format!("/v1/sweeps/{id}")).await.json();
    assert_eq!(
        (&status["points"], &status["total"], &status["max_jobs"]),
        (&json!(3), &json!(3), &json!(36))
    );
    let listed = get(&h.app, "/v1/sweeps").await.json();
    assert_eq!(listed["sweeps"][0]["points"], 3);
    assert_eq!(listed["sweeps"][0]["max_jobs"], 36);
}

/// "Rerun all", then "Cancel" before the reruns ran (issue 21 item 1): the jobs go
/// back to the results they still show, so the body says 4 succeeded, not
/// `cancelled` beside succeeded numbers; and a sweep cancelled before its jobs ran
/// is finished with progress 0, not 1.
#[tokio::test]
async fn rerun_then_cancel_leaves_counts_and_progress_that_match_the_rows() {
    let h = harness().await;
    let body = json!({"case": "pulse", "scene": {"numerics": {"t_end": 0.01}},
        "grid": {"dx": [0.1, 0.2, 0.4, 0.5]}});
    let id = post_json(&h.app, "/v1/sweeps", &body).await.json()["id"]
        .as_i64()
        .unwrap();
    let (stop, workers) = start_workers(&h.state);
    wait_finished(&h.app, id).await;
    stop.cancel();
    workers.await.unwrap();

    let r = post_json(
        &h.app,
        &format!("/v1/sweeps/{id}/rerun"),
        &json!({"select": "all"}),
    )
    .await;
    assert_eq!(r.json()["queued"], 4);
    let queued = get(&h.app, &format!("/v1/sweeps/{id}")).await.json();
    assert_eq!(queued["counts"]["queued"], 4);
    assert_eq!(
        queued["progress"], 0.0,
        "rerun jobs are not done until they run again"
    );
    let r = post_json(&h.app, &format!("/v1/sweeps/{id}/cancel"), &json!({})).await;
    assert_eq!(r.json()["cancelled"], 4);
    let status = get(&h.app, &format!("/v1/sweeps/{id}")).await.json();
    assert_eq!(
        status["counts"],
        json!({"queued": 0, "running": 0, "succeeded": 4, "diverged": 0, "failed": 0, "cancelled": 0}),
        "{status}"
    );
    assert_eq!(
        (&status["progress"], &status["finished"]),
        (&json!(1.0), &json!(true))
    );
    let rows = get(&h.app, &format!("/v1/sweeps/{id}/results"))
        .await
        .json();
    for row in rows["results"].as_array().unwrap() {
        assert_eq!(row["status"], "succeeded", "{row}");
        assert!(row["l_error"].is_number() && row["attempt"] == 1, "{row}");
    }

    // A sweep cancelled before anything ran: finished, nothing done.
    let other = json!({"case": "pulse", "scene": {"numerics": {"t_end": 0.02}},
        "grid": {"dx": [0.1, 0.2]}});
    let id = post_json(&h.app, "/v1/sweeps", &other).await.json()["id"]
        .as_i64()
        .unwrap();
    post_json(&h.app, &format!("/v1/sweeps/{id}/cancel"), &json!({})).await;
    let status = get(&h.app, &format!("/v1/sweeps/{id}")).await.json();
    assert_eq!(status["counts"]["cancelled"], 2);
    assert_eq!(
        (&status["progress"], &status["finished"]),
        (&json!(0.0), &json!(true))
    );

    // A point computed before is reused: done at once, its row naming the attempt
    // and the job that computed it.
    let again = post_json(&h.app, "/v1/sweeps", &body).await.json();
    assert_eq!((&again["jobs"], &again["reused"]), (&json!(4), &json!(4)));
    let rows = get(&h.app, &format!("/v1/sweeps/{}/results", again["id"]))
        .await
        .json();
    for row in rows["results"].as_array().unwrap() {
        assert_eq!(
            (&row["reused"], &row["attempt"]),
            (&json!(true), &json!(1)),
            "{row}"
        );
        assert!(row["reused_from"].is_i64(), "{row}");
    }
}

/// A target sweep: each bad field of `target` is a 422 naming it; a good one is
/// one chain per point of the rest of the grid, its first job at the search's
/// first configuration; `/cheapest` answers for it (unresolved until the chains
/// end), 409 naming `target` for a sweep without the option, 404 for none.
#[tokio::test]
async fn a_target_sweep_is_validated_and_its_cheapest_read_served() {
    let h = harness().await;
    let scene = json!({"numerics": {"t_end": 0.01}});
    let with = |target: Value| json!({"case": "pulse", "scene": scene, "target": target});
    for (body, field) in [
        (with(json!({"l_error": 0.0})), "target.l_error"),
        (with(json!({"h_ratios": [1.0]})), "target"),
        (
            with(json!({"l_error": 1e-2, "h_ratios": []})),
            "target.h_ratios",
        ),
        (
            with(json!({"l_error": 1e-2, "h_ratios": [1.0, -1.0]})),
            "target.h_ratios[1]",
        ),
        (
            with(json!({"l_error": 1e-2, "cfl": [3.0, 0.5]})),
            "target.cfl",
        ),
        (
            with(json!({"l_error": 1e-2, "coarse_dx": -0.08})),
            "target.coarse_dx",
        ),
        (
            with(json!({"l_error": 1e-2, "coarse_dx": 1e-6})),
            "target.coarse_dx",
        ),
        (
            with(json!({"l_error": 1e-2, "cfl_tol": 1e-8})),
            "target.cfl_tol",
        ),
        (
            with(json!({"l_error": 1e-2, "dx_min": 1.0})),
            "target.dx_min",
        ),
        (with(json!({"l_error": 1e-2, "tol": 1.0})), "target.tol"),
        (
            json!({"case": "pulse", "grid": {"dx": [0.1]}, "target": {"l_error": 1e-2}}),
            "grid.dx",
        ),
        (
            json!({"case": "pulse", "target": {"l_error": 1e-2},
                   "search": {"lo": 0.1, "hi": 1.0, "tol": 0.1}}),
            "target",
        ),
        // An l_error needs the exact solution the scene goes without.
        (
            json!({"case": "pulse", "scene": {"numerics": {"t_end": 0.01}, "output": {"exact": false}},
                   "target": {"l_error": 1e-2}}),
            "scene.output.exact",
        ),
    ] {
        let r = post_json(&h.app, "/v1/sweeps", &body).await;
        assert_eq!(
            r.status,
            StatusCode::UNPROCESSABLE_ENTITY,
            "{body}: {}",
            r.text
        );
        assert_eq!(r.json()["error"]["field"], field, "{body}: {}", r.text);
    }
    let body = json!({"case": "pulse", "scene": scene, "grid": {"method": ["cspm", "sph"]},
                      "target": {"l_error": 1e-2, "h_ratios": [1.0, 1.45]}});
    let r = post_json(&h.app, "/v1/sweeps", &body).await;
    assert_eq!(r.status, StatusCode::CREATED, "{}", r.text);
    let created = r.json();
    assert_eq!(
        (&created["points"], &created["jobs"]),
        (&json!(2), &json!(2))
    );
    let max_jobs = created["max_jobs"].as_u64().unwrap();
    assert!((2 * 10..=2 * 200).contains(&max_jobs), "{created}");
    let id = created["id"].as_i64().unwrap();
    let rows = get(&h.app, &format!("/v1/sweeps/{id}/results"))
        .await
        .json();
    for row in rows["results"].as_array().unwrap() {
        let p = &row["params"];
        assert_eq!(
            (&p["h_ratio"], &p["cfl"], &p["dx"]),
            (&json!(1.0), &json!(0.5), &json!(0.08))
        );
    }
    let r = get(&h.app, &format!("/v1/sweeps/{id}/cheapest")).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text);
    let v = r.json();
    assert_eq!(v["sweep_id"], id);
    assert_eq!(v["target"]["l_error"], 1e-2);
    assert_eq!(
        v["target"]["cfl"],
        json!([0.5, 3.0]),
        "the defaults are stated"
    );
    let groups = v["groups"].as_array().unwrap();
    assert_eq!(groups.len(), 2);
    for g in groups {
        assert_eq!(
            (&g["resolved"], &g["pending"], &g["runs"]),
            (&json!(false), &json!(1), &json!(0)),
            "{g}"
        );
        assert!(g["pick"].is_null() && g["front"] == json!([]), "{g}");
    }
    let r = get(&h.app, &format!("/v1/sweeps/{id}/cheapest?key=cfl")).await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(r.error_field().as_deref(), Some("key"));

    let plain = post_json(
        &h.app,
        "/v1/sweeps",
        &json!({"case": "pulse", "scene": scene}),
    )
    .await;
    let plain = plain.json()["id"].as_i64().unwrap();
    let r = get(&h.app, &format!("/v1/sweeps/{plain}/cheapest")).await;
    assert_eq!(r.status, StatusCode::CONFLICT, "{}", r.text);
    assert_eq!(r.error_field().as_deref(), Some("target"));
    assert!(r.text.contains("no `target` option"), "{}", r.text);
    let doc = get(&h.app, "/openapi.json").await.json();
    assert_eq!(
        doc["components"]["schemas"]["Target"]["properties"]["l_error"]["exclusiveMinimum"],
        0.0
    );
}

/// Issue 39 items 6 and 8: a second sweep of the same points reuses every result,
/// and says so in its submit answer, its status, the list and its rows.
#[tokio::test]
async fn reuse_is_counted_in_the_status_the_list_and_the_rows() {
    let h = harness().await;
    let (stop, workers) = start_workers(&h.state);
    let body = json!({"name": "first", "case": "pulse", "scene": {"numerics": {"t_end": 0.02}},
        "grid": {"dx": [0.1, 0.2, 0.3]}});
    let first = post_json(&h.app, "/v1/sweeps", &body).await.json();
    let first_id = first["id"].as_i64().unwrap();
    let status = wait_finished(&h.app, first_id).await;
    assert_eq!(status["reused"], 0, "{status}");
    let mut again = body.clone();
    again["name"] = json!("again");
    let second = post_json(&h.app, "/v1/sweeps", &again).await.json();
    assert_eq!(second["reused"], 3, "{second}");
    let id = second["id"].as_i64().unwrap();
    let status = wait_finished(&h.app, id).await;
    assert_eq!(status["reused"], 3, "{status}");
    assert_eq!(status["counts"]["succeeded"], 3, "{status}");
    let listed = get(&h.app, "/v1/sweeps").await.json();
    assert_eq!(listed["sweeps"][0]["id"], id);
    assert_eq!(listed["sweeps"][0]["reused"], 3);
    assert_eq!(listed["sweeps"][1]["reused"], 0);
    let rows = get(&h.app, &format!("/v1/sweeps/{id}/results"))
        .await
        .json();
    for row in rows["results"].as_array().unwrap() {
        assert_eq!(row["reused"], true, "{row}");
    }
    stop.cancel();
    workers.await.unwrap();
}

/// Issue 39 items 10 and 11: a diverged row says why, in JSON and in the CSV, and
/// the CSV carries the shift column.
#[tokio::test]
async fn a_diverged_row_carries_its_reason() {
    let h = harness().await;
    let (stop, workers) = start_workers(&h.state);
    let body = json!({"case": "pulse", "scene": {"numerics": {"t_end": 0.02}},
        "grid": {"dx": [0.1], "cfl": [0.5, 2.0]}});
    let id = post_json(&h.app, "/v1/sweeps", &body).await.json()["id"]
        .as_i64()
        .unwrap();
    wait_finished(&h.app, id).await;
    let rows = get(&h.app, &format!("/v1/sweeps/{id}/results"))
        .await
        .json();
    let rows = rows["results"].as_array().unwrap();
    assert_eq!(rows[0]["status"], "succeeded");
    assert!(rows[0].get("reason").is_none(), "{}", rows[0]);
    assert_eq!(rows[1]["status"], "diverged");
    assert_eq!(
        rows[1]["reason"], "the pressure grew past 1e6 times the initial peak",
        "{}",
        rows[1]
    );
    let csv = get(&h.app, &format!("/v1/sweeps/{id}/results?format=csv")).await;
    let lines: Vec<&str> = csv.text.lines().collect();
    assert!(
        lines[0].ends_with(",shift,reason,steps_done"),
        "{}",
        lines[0]
    );
    assert!(
        lines[2].ends_with(",the pressure grew past 1e6 times the initial peak,10"),
        "{}",
        lines[2]
    );
    // Item 9: `steps` is the plan wherever it appears (the report's), `steps_done`
    // the steps taken: 10 of 1000 for the run that diverged, all for the other.
    assert_eq!(
        (&rows[1]["steps"], &rows[1]["steps_done"]),
        (&json!(1000), &json!(10))
    );
    assert_eq!(
        (&rows[0]["steps"], &rows[0]["steps_done"]),
        (&json!(10), &json!(10))
    );
    let job = get(&h.app, &format!("/v1/jobs/{}", rows[1]["job_id"]))
        .await
        .json();
    assert_eq!(
        job["result"]["steps"], job["result"]["report"]["steps"],
        "{job}"
    );
    assert_eq!(job["result"]["steps_done"], 10, "{job}");
    stop.cancel();
    workers.await.unwrap();
}

/// Issue 39 item 24: the submit form's case menu offers every built-in case.
#[tokio::test]
async fn the_submit_form_offers_every_built_in_case() {
    let h = harness().await;
    let page = get(&h.app, "/").await;
    assert_eq!(page.status, StatusCode::OK);
    for case in cspm_solver::scene::CASES {
        assert!(
            page.text.contains(&format!("<option value=\"{case}\"")),
            "the case menu lacks {case}"
        );
    }
}

/// Issue 39 item 12: a stability answer spells its key one way, `key` and
/// `search.key` alike.
#[tokio::test]
async fn a_stability_answer_spells_its_key_one_way() {
    let h = harness().await;
    let body = json!({"case": "pulse", "scene": {"numerics": {"t_end": 0.01}},
        "grid": {"h_ratio": [1.0]},
        "search": {"key": "cfl", "lo": 0.1, "hi": 4.5, "tol": 0.5}});
    let id = post_json(&h.app, "/v1/sweeps", &body).await.json()["id"]
        .as_i64()
        .unwrap();
    let map = get(&h.app, &format!("/v1/sweeps/{id}/stability"))
        .await
        .json();
    assert_eq!(map["key"], "numerics.cfl", "{map}");
    assert_eq!(map["search"]["key"], map["key"], "{map}");
}

/// Issue 39 item 17: a grid key that is no scene key is refused with the keys a
/// grid may have, not the scene's sections alone.
#[tokio::test]
async fn an_unknown_grid_key_lists_the_short_keys_and_dotted_paths() {
    let h = harness().await;
    let body = json!({"case": "pulse", "grid": {"h/dx": [1.45]}});
    let r = post_json(&h.app, "/v1/sweeps", &body).await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{}", r.text);
    let e = &r.json()["error"];
    assert_eq!(e["field"], "grid.h/dx[0]", "{e}");
    let message = e["message"].as_str().unwrap();
    for word in ["short key", "dx, h_ratio, cfl, method", "dotted path"] {
        assert!(message.contains(word), "{word}: {message}");
    }
}

/// Issue 39 item 25: `?fields=` of a job is `full` or `compact`; anything else is
/// refused naming the field.
#[tokio::test]
async fn a_jobs_fields_form_is_full_or_compact() {
    let h = harness().await;
    let body = json!({"case": "pulse", "grid": {"dx": [0.1]}});
    post_json(&h.app, "/v1/sweeps", &body).await;
    for form in ["", "?fields=full", "?fields=compact"] {
        let r = get(&h.app, &format!("/v1/jobs/1{form}")).await;
        assert_eq!(r.status, StatusCode::OK, "{form}: {}", r.text);
    }
    let r = get(&h.app, "/v1/jobs/1?fields=tiny").await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{}", r.text);
    assert_eq!(r.json()["error"]["field"], "fields");
}
