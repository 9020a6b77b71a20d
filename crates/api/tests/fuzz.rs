//! Property test of the whole router from its own OpenAPI document: random requests
//! to every operation the spec lists (random path ids, query values, JSON bodies
//! built from the spec's property names and the scene's keys, broken bodies, other
//! methods, content types and tokens), sent with `oneshot` to `app(state)` on a
//! temporary database with a token configured. For every answer: no 5xx, no panic,
//! its status is one the spec documents for the operation (or 405 for a method it
//! does not have, 401 for a mutation without the token), and every error body is
//! exactly `{"error": {"code", "field", "message"}}`.
//!
//! 2000 cases a run; `PROPTEST_CASES=N` runs more. A failure prints the smallest
//! request proptest found.

use std::collections::BTreeSet;

use axum::body::Body;
use axum::http::{header, Method, Request};
use axum::Router;
use cspm_api::openapi::ApiDoc;
use cspm_api::{app, ApiConfig, AppState, Token};
use cspm_queue::{Queue, QueueOptions};
use cspm_solver::scene::Limits;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use serde_json::{json, Map, Value};
use tower::ServiceExt;
use utoipa::OpenApi;

const TOKEN: &str = "fuzz-token-0123456789";

/// One operation of the spec.
#[derive(Debug, Clone)]
struct Operation {
    method: Method,
    /// The path template (`/v1/sweeps/{id}/rerun`).
    path: String,
    /// Query parameter names.
    query: Vec<String>,
    has_body: bool,
    /// The statuses the spec documents.
    documented: BTreeSet<u16>,
    /// Whether it names the bearer scheme.
    secured: bool,
}

fn operations(spec: &Value) -> Vec<Operation> {
    let mut ops = Vec::new();
    for (path, item) in spec["paths"].as_object().unwrap() {
        for (method, op) in item.as_object().unwrap() {
            let params = op["parameters"].as_array().cloned().unwrap_or_default();
            ops.push(Operation {
                method: method.to_uppercase().parse().unwrap(),
                path: path.clone(),
                query: params
                    .iter()
                    .filter(|p| p["in"] == "query")
                    .map(|p| p["name"].as_str().unwrap().to_string())
                    .collect(),
                has_body: op.get("requestBody").is_some(),
                documented: op["responses"]
                    .as_object()
                    .unwrap()
                    .keys()
                    .map(|k| k.parse().unwrap())
                    .collect(),
                secured: op.get("security").is_some(),
            });
        }
    }
    ops
}

/// Every property name in the spec's schemas, plus the scene's keys and values a
/// sweep body understands: random bodies then reach past the first unknown field.
fn vocabulary(spec: &Value) -> Vec<String> {
    let mut words: BTreeSet<String> = BTreeSet::new();
    fn walk(v: &Value, words: &mut BTreeSet<String>) {
        match v {
            Value::Object(m) => {
                if let Some(Value::Object(props)) = m.get("properties") {
                    words.extend(props.keys().cloned());
                }
                m.values().for_each(|v| walk(v, words));
            }
            Value::Array(a) => a.iter().for_each(|v| walk(v, words)),
            _ => {}
        }
    }
    walk(&spec["components"], &mut words);
    for w in [
        "dx",
        "cfl",
        "h_ratio",
        "method",
        "numerics",
        "numerics.dx",
        "numerics.cfl",
        "numerics.t_end",
        "t_end",
        "output",
        "times",
        "fields",
        "medium",
        "c0",
        "domain",
        "x_min",
        "x_max",
        "boundary",
        "left",
        "right",
        "kind",
        "variant",
        "wave",
        "pulse",
        "soft",
        "rigid",
        "absorbing",
        "bounce",
        "cspm",
        "sph",
        "all",
        "failed",
        "diverged",
        "select",
        "json",
        "csv",
        "jitter",
        "kinematics",
        "lagrangian",
        "integrator",
    ] {
        words.insert(w.to_string());
    }
    words.into_iter().collect()
}

fn json_value(words: Vec<String>) -> impl Strategy<Value = Value> {
    let word = proptest::sample::select(words);
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        any::<i64>().prop_map(|n| json!(n)),
        (-3i32..3).prop_map(|n| json!(n)),
        prop_oneof![
            Just(0.0),
            Just(-0.04),
            Just(1e-300),
            Just(1e300),
            Just(0.1),
            0.001f64..2.0
        ]
        .prop_map(|x| json!(x)),
        word.clone().prop_map(Value::String),
        "\\PC{0,12}".prop_map(Value::String),
    ];
    leaf.prop_recursive(4, 48, 6, move |inner| {
        prop_oneof![
            proptest::collection::vec(inner.clone(), 0..6).prop_map(Value::Array),
            proptest::collection::vec((word.clone(), inner), 0..6)
                .prop_map(|kv| Value::Object(kv.into_iter().collect::<Map<_, _>>())),
        ]
    })
}

/// A sweep body close to a valid one: most cases get past parsing and reach
/// expansion and validation.
fn sweep_like(words: Vec<String>) -> impl Strategy<Value = Value> {
    let value = json_value(words.clone()).boxed();
    let number = prop_oneof![Just(0.04), Just(0.1), Just(-1.0), Just(0.0), 0.0001f64..1.0]
        .prop_map(|x| json!(x));
    let grid_key = proptest::sample::select(vec![
        "dx",
        "cfl",
        "h_ratio",
        "method",
        "numerics.t_end",
        "numerics.dx",
        "nope",
    ]);
    (
        proptest::option::of(proptest::sample::select(vec!["pulse", "soft", "nope"])),
        proptest::collection::vec((grid_key, proptest::collection::vec(number, 0..4)), 0..3),
        proptest::option::of(value.clone()),
        proptest::option::of(value),
    )
        .prop_map(|(case, grid, scene, extra)| {
            let mut body = Map::new();
            if let Some(case) = case {
                body.insert("case".into(), json!(case));
            }
            let grid: Map<String, Value> = grid
                .into_iter()
                .map(|(k, v)| (k.to_string(), Value::Array(v)))
                .collect();
            body.insert("grid".into(), Value::Object(grid));
            if let Some(scene) = scene {
                body.insert("scene".into(), scene);
            }
            if let Some(extra) = extra {
                body.insert("priority".into(), extra);
            }
            Value::Object(body)
        })
}

/// A request to send.
#[derive(Debug, Clone)]
struct Case {
    op: usize,
    method: Method,
    uri: String,
    content_type: Option<&'static str>,
    authorization: Option<String>,
    body: Vec<u8>,
}

fn path_segment() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("1".to_string()),
        Just("2".to_string()),
        any::<i64>().prop_map(|n| n.to_string()),
        Just("-1".to_string()),
        Just("99999999999999999999".to_string()),
        Just("1.5".to_string()),
        Just("%20".to_string()),
        Just("%E2%9C%93".to_string()),
        "[a-z]{1,6}",
    ]
}

fn query_value() -> impl Strategy<Value = String> {
    prop_oneof![
        (-5i64..2000).prop_map(|n| n.to_string()),
        any::<i64>().prop_map(|n| n.to_string()),
        Just("csv".to_string()),
        Just("json".to_string()),
        Just("%FF".to_string()),
        "[a-z0-9]{0,5}",
    ]
}

fn cases(ops: Vec<Operation>, words: Vec<String>) -> impl Strategy<Value = Case> {
    let n = ops.len();
    let body = prop_oneof![
        4 => sweep_like(words.clone()).prop_map(|v| v.to_string().into_bytes()),
        2 => json_value(words).prop_map(|v| v.to_string().into_bytes()),
        1 => Just(br#"{"select": "failed"}"#.to_vec()),
        1 => Just(br#"{"case": "pulse", "grid": {"dx": [NaN]}}"#.to_vec()),
        1 => proptest::collection::vec(any::<u8>(), 0..64),
    ];
    (
        0..n,
        proptest::option::weighted(
            0.1,
            proptest::sample::select(vec![
                Method::GET,
                Method::POST,
                Method::PUT,
                Method::DELETE,
                Method::PATCH,
            ]),
        ),
        path_segment(),
        proptest::collection::vec((0usize..4, query_value()), 0..3),
        prop_oneof![
            6 => Just(Some("application/json")),
            1 => Just(Some("application/json; charset=utf-8")),
            1 => Just(Some("text/plain")),
            1 => Just(None),
        ],
        prop_oneof![
            6 => Just(Some(format!("Bearer {TOKEN}"))),
            1 => Just(None),
            1 => Just(Some("Bearer wrong".to_string())),
            1 => "\\PC{0,20}".prop_map(|s| Some(format!("Bearer {s}"))),
        ],
        body,
    )
        .prop_map(
            move |(op, method, id, query, content_type, authorization, body)| {
                let o = &ops[op];
                let mut uri = o.path.replace("{id}", &id);
                let names: Vec<String> = o
                    .query
                    .iter()
                    .cloned()
                    .chain(["unknown".to_string()])
                    .collect();
                let pairs: Vec<String> = query
                    .iter()
                    .map(|(i, v)| format!("{}={v}", names[i % names.len()]))
                    .collect();
                if !pairs.is_empty() {
                    uri = format!("{uri}?{}", pairs.join("&"));
                }
                Case {
                    op,
                    method: method.unwrap_or_else(|| o.method.clone()),
                    uri,
                    content_type,
                    authorization: authorization
                        .filter(|a| header::HeaderValue::from_str(a).is_ok()),
                    body: if o.has_body { body } else { Vec::new() },
                }
            },
        )
}

struct Reply {
    status: u16,
    content_type: String,
    body: Vec<u8>,
}

async fn send(app: &Router, case: &Case) -> Reply {
    let mut req = Request::builder()
        .method(case.method.clone())
        .uri(&case.uri);
    if let Some(ct) = case.content_type {
        req = req.header(header::CONTENT_TYPE, ct);
    }
    if let Some(a) = &case.authorization {
        req = req.header(header::AUTHORIZATION, a);
    }
    let response = app
        .clone()
        .oneshot(req.body(Body::from(case.body.clone())).unwrap())
        .await
        .unwrap();
    let status = response.status().as_u16();
    let content_type = response
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    let body = axum::body::to_bytes(response.into_body(), usize::MAX)
        .await
        .unwrap()
        .to_vec();
    Reply {
        status,
        content_type,
        body,
    }
}

fn check(ops: &[Operation], case: &Case, reply: &Reply) -> Result<(), TestCaseError> {
    let op = &ops[case.op];
    let text = String::from_utf8_lossy(&reply.body);
    prop_assert!(reply.status < 500, "{case:?} -> {} {text}", reply.status);
    if reply.status >= 400 {
        prop_assert!(
            reply.content_type.starts_with("application/json"),
            "{case:?} -> {} {}",
            reply.status,
            reply.content_type
        );
        let v: Value = serde_json::from_slice(&reply.body)
            .map_err(|e| TestCaseError::fail(format!("{case:?}: not JSON ({e}): {text}")))?;
        let shaped = v.as_object().is_some_and(|o| o.len() == 1)
            && v["error"].as_object().is_some_and(|e| {
                e.len() == 3
                    && e["code"].is_string()
                    && e["message"].is_string()
                    && (e["field"].is_string() || e["field"].is_null())
            });
        prop_assert!(shaped, "{case:?} -> {} {text}", reply.status);
        prop_assert!(!text.contains(TOKEN), "the token in a body: {text}");
    } else if reply.content_type.starts_with("application/json") {
        prop_assert!(
            serde_json::from_slice::<Value>(&reply.body).is_ok(),
            "{text}"
        );
    }
    let allowed = if case.method != op.method {
        // Another method on the path: 405 (or the operation of that method), 401
        // first for a mutation without the token.
        reply.status == 405
            || ops
                .iter()
                .any(|o| o.method == case.method && o.documented.contains(&reply.status))
            || (reply.status == 401 && case.method != Method::GET)
    } else {
        op.documented.contains(&reply.status) || (reply.status == 401 && op.secured)
    };
    prop_assert!(
        allowed,
        "{case:?} -> {} is not documented for {} {}: {text}",
        reply.status,
        op.method,
        op.path
    );
    Ok(())
}

#[test]
fn random_requests_from_the_spec_never_get_5xx_and_every_error_has_the_documented_shape() {
    let spec = serde_json::to_value(ApiDoc::openapi()).unwrap();
    let ops = operations(&spec);
    assert!(ops.len() >= 11, "{ops:?}");
    let words = vocabulary(&spec);
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let app = rt.block_on(async {
        let queue = Queue::open(dir.path().join("fuzz.db"), QueueOptions::default())
            .await
            .unwrap();
        let config = ApiConfig {
            limits: Limits {
                max_particles: 20_000,
                ..Limits::default()
            },
            max_sweep_points: 20,
            body_limit: 64 * 1024,
            token: Token::new(TOKEN),
            ..ApiConfig::default()
        };
        let app = app(AppState::new(queue, config));
        // Two sweeps, so ids 1 and 2 exist.
        for _ in 0..2 {
            let case = Case {
                op: 0,
                method: Method::POST,
                uri: "/v1/sweeps".into(),
                content_type: Some("application/json"),
                authorization: Some(format!("Bearer {TOKEN}")),
                body: br#"{"case": "pulse", "grid": {"dx": [0.1, 0.05]}}"#.to_vec(),
            };
            assert_eq!(send(&app, &case).await.status, 201);
        }
        app
    });
    let cases_n = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2000);
    let mut runner = TestRunner::new(Config {
        cases: cases_n,
        failure_persistence: None,
        ..Config::default()
    });
    let seen = std::cell::RefCell::new(BTreeSet::new());
    let result = runner.run(&cases(ops.clone(), words), |case| {
        let reply = rt.block_on(send(&app, &case));
        seen.borrow_mut().insert(reply.status);
        check(&ops, &case, &reply)
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    let seen = seen.into_inner();
    eprintln!("fuzz: {cases_n} cases, statuses seen: {seen:?}");
    // The run reached past the edge: some requests were accepted, some refused
    // for a field, some for the token.
    for status in [200, 201, 401, 422] {
        assert!(seen.contains(&status), "no {status} in {seen:?}");
    }
}
