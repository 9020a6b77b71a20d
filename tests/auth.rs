//! End-to-end tests of the bearer token: the real `cspm serve` with `CSPM_TOKEN`
//! refuses mutating requests without it (401, the documented error body), accepts
//! them with it, leaves reads open, and never writes the token to its log (at debug
//! level) or into a response; the `cspm sweep` client sends it; and a server on a
//! non-loopback address without a token refuses to start.

use crate::common;

use common::{cspm, get, http, wait_finished, Server};
use serde_json::{json, Value};

/// Long enough that a stray substring match is impossible by chance.
const TOKEN: &str = "tok-9f3c1e7a52d84b06-ccbe";

fn post(server: &Server, path: &str, auth: Option<&str>, body: &Value) -> (u16, String, Value) {
    let mut request = http()
        .post(server.url(path))
        .header("content-type", "application/json");
    if let Some(value) = auth {
        request = request.header("authorization", value);
    }
    let r = common::reply(request.send(body.to_string()));
    let (status, www, text) = (r.status, r.header("www-authenticate").to_string(), r.text);
    assert!(!text.contains(TOKEN), "the token is in a body: {text}");
    (status, www, serde_json::from_str(&text).unwrap())
}

/// `{"error": {"code", "field", "message"}}` and nothing else.
fn assert_error_shape(v: &Value) {
    let top = v.as_object().unwrap();
    assert_eq!(top.len(), 1, "{v}");
    let e = v["error"].as_object().unwrap();
    assert_eq!(e.len(), 3, "{v}");
    assert!(e["code"].is_string() && e["message"].is_string(), "{v}");
    assert!(e["field"].is_string() || e["field"].is_null(), "{v}");
}

#[test]
fn with_a_token_mutations_need_it_reads_stay_open_and_the_token_is_never_logged() {
    let dir = tempfile::tempdir().unwrap();
    // Debug level: the most the server would log in production troubleshooting.
    let server = Server::start(
        &dir.path().join("a.db"),
        &[("CSPM_TOKEN", TOKEN), ("RUST_LOG", "debug")],
    );
    let sweep = json!({"case": "pulse", "scene": {"numerics": {"t_end": 0.01}, "output": {"times": [0.01]}},
        "grid": {"dx": [0.1]}});
    let wrong = format!("Bearer {TOKEN}x");
    let near = format!("Bearer {}", &TOKEN[..TOKEN.len() - 1]);
    let other_scheme = format!("Basic {TOKEN}");
    let lower = format!("bearer {TOKEN}");
    for (auth, what) in [
        (None, "no header"),
        (Some(wrong.as_str()), "a longer token"),
        (Some(near.as_str()), "a prefix of the token"),
        (Some("Bearer "), "an empty token"),
        (Some(other_scheme.as_str()), "another scheme"),
        (Some(TOKEN), "no scheme"),
    ] {
        for path in ["/v1/sweeps", "/v1/sweeps/1/rerun", "/v1/sweeps/1/cancel"] {
            let (status, www, body) = post(&server, path, auth, &sweep);
            assert_eq!(status, 401, "{what} on {path}: {body}");
            assert_eq!(www, "Bearer", "{what}");
            assert_error_shape(&body);
            assert_eq!(body["error"]["code"], "unauthorized");
            assert_eq!(body["error"]["field"], "authorization");
        }
    }
    // Nothing was created by the refused requests.
    let (status, text) = get(&server.url("/v1/sweeps"));
    assert_eq!(status, 200, "reads stay open: {text}");
    let list: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(list["sweeps"], json!([]));

    // With the token (the scheme is case-insensitive) it goes through.
    let right = format!("Bearer {TOKEN}");
    let (status, _, created) = post(&server, "/v1/sweeps", Some(&right), &sweep);
    assert_eq!(status, 201, "{created}");
    let id = created["id"].as_i64().unwrap();
    let (status, _, rerun) = post(
        &server,
        &format!("/v1/sweeps/{id}/rerun"),
        Some(&lower),
        &json!({"select": "failed"}),
    );
    assert_eq!(status, 200, "{rerun}");
    wait_finished(&server, id);
    for path in [
        format!("/v1/sweeps/{id}"),
        format!("/v1/sweeps/{id}/results"),
        "/healthz".to_string(),
        "/openapi.json".to_string(),
    ] {
        let (status, text) = get(&server.url(&path));
        assert_eq!(status, 200, "GET {path} without a token: {text}");
        assert!(!text.contains(TOKEN), "{path}");
    }
    let (_, metrics) = get(&server.url("/metrics"));
    assert!(
        metrics
            .lines()
            .any(|l| l == "cspm_rejected_requests_total{reason=\"unauthorized\"} 18"),
        "{metrics}"
    );

    // The client sends the token from --token or CSPM_TOKEN, and fails without it.
    let file = dir.path().join("s.json");
    std::fs::write(&file, sweep.to_string()).unwrap();
    let submit = |token_arg: Option<&str>, env_token: Option<&str>| {
        let mut c = cspm();
        c.args([
            "sweep",
            "submit",
            file.to_str().unwrap(),
            "--server",
            &server.url,
        ])
        .env_remove("CSPM_TOKEN");
        if let Some(t) = token_arg {
            c.args(["--token", t]);
        }
        if let Some(t) = env_token {
            c.env("CSPM_TOKEN", t);
        }
        c.output().unwrap()
    };
    let out = submit(None, None);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("HTTP 401 unauthorized"), "{err}");
    for (arg, env) in [(Some(TOKEN), None), (None, Some(TOKEN))] {
        let out = submit(arg, env);
        assert!(
            out.status.success(),
            "{arg:?} {env:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let created: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(created["jobs"], 1);
    }
    let out = submit(Some("not-the-token"), None);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(!err.contains(TOKEN), "{err}");
    let out = cspm()
        .args(["sweep", "cancel", &id.to_string(), "--server", &server.url])
        .env("CSPM_TOKEN", TOKEN)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let log = server.log_text();
    assert!(server.stop().success());
    // The debug log saw every request above, and not the token.
    assert!(log.contains("DEBUG"), "debug lines were logged: {log}");
    assert!(log.contains("401"), "the refusals were logged: {log}");
    assert!(!log.contains(TOKEN), "the token is in the log");
    assert!(
        !log.contains(&TOKEN[4..]),
        "part of the token is in the log"
    );
}

#[test]
fn a_reachable_address_without_a_token_is_refused_at_start() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("r.db");
    let out = cspm()
        .args(["serve", "--port", "0", "--database"])
        .arg(&db)
        .env("CSPM_SERVER_BIND", "0.0.0.0")
        .env_remove("CSPM_TOKEN")
        .env_remove("CSPM_AUTH_TOKEN")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("refusing to listen on 0.0.0.0 without a token") && err.contains("CSPM_TOKEN"),
        "{err}"
    );
    assert!(!db.exists(), "refused before opening the database");
}
