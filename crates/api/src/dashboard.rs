//! The convergence dashboard: `GET /` serves one HTML page, `GET /assets/{file}` its
//! script and style sheet, and `GET /assets/vendor/{file}` the plotting library
//! (uPlot, vendored unchanged from npm with its licence: `assets/vendor/README.md`),
//! all compiled into the binary (`include_str!`), so the page works offline with
//! nothing but `cspm serve`. The page reads the same `/v1` API as the clients.

use axum::extract::Path;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;

use crate::model::ErrorBody;

const INDEX_HTML: &str = include_str!("../assets/index.html");

const JS: &str = "text/javascript; charset=utf-8";
const CSS: &str = "text/css; charset=utf-8";
const TEXT: &str = "text/plain; charset=utf-8";

/// An embedded file: its name under its route, content type and content.
type Asset = (&'static str, &'static str, &'static str);

/// The files under `/assets/`.
const ASSETS: &[Asset] = &[
    ("dashboard.js", JS, include_str!("../assets/dashboard.js")),
    (
        "dashboard.css",
        CSS,
        include_str!("../assets/dashboard.css"),
    ),
];

/// The files under `/assets/vendor/`: third-party code as published, byte for byte.
const VENDOR: &[Asset] = &[
    (
        "uPlot.iife.min.js",
        JS,
        include_str!("../assets/vendor/uPlot.iife.min.js"),
    ),
    (
        "uPlot.min.css",
        CSS,
        include_str!("../assets/vendor/uPlot.min.css"),
    ),
    (
        "uPlot.LICENSE",
        TEXT,
        include_str!("../assets/vendor/uPlot.LICENSE"),
    ),
];

/// The dashboard's routes, merged into [`crate::app`].
pub fn routes<S: Clone + Send + Sync + 'static>() -> Router<S> {
    Router::new()
        .route("/", get(index))
        .route("/assets/{file}", get(asset))
        .route("/assets/vendor/{file}", get(vendor_asset))
}

/// The content type and content of the asset `name` (`dashboard.js`, or
/// `vendor/uPlot.iife.min.js` for a vendored file), if there is one.
pub fn asset_named(name: &str) -> Option<(&'static str, &'static str)> {
    let (list, name) = match name.strip_prefix("vendor/") {
        Some(rest) => (VENDOR, rest),
        None => (ASSETS, name),
    };
    list.iter()
        .find(|(n, _, _)| *n == name)
        .map(|(_, ty, body)| (*ty, *body))
}

/// The dashboard page (sweeps, submit form, plots); it loads only `/assets/...`.
#[utoipa::path(get, path = "/", tag = "dashboard",
    responses((status = 200, description = "The dashboard's HTML page", body = String,
        content_type = "text/html")))]
pub async fn index() -> Response {
    page("text/html; charset=utf-8", INDEX_HTML)
}

/// The dashboard's own script and style sheet.
#[utoipa::path(get, path = "/assets/{file}", tag = "dashboard",
    params(("file" = String, Path, description = "`dashboard.js` or `dashboard.css`")),
    responses(
        (status = 200, description = "The file", content((String = "text/javascript"), (String = "text/css"))),
        (status = 404, description = "No such asset", body = ErrorBody),
    ))]
pub async fn asset(Path(file): Path<String>) -> Response {
    served(ASSETS, &file).await
}

/// The plotting library the page uses, uPlot (MIT), vendored from npm, and its licence.
#[utoipa::path(get, path = "/assets/vendor/{file}", tag = "dashboard",
    params(("file" = String, Path,
        description = "`uPlot.iife.min.js`, `uPlot.min.css` or `uPlot.LICENSE`")),
    responses(
        (status = 200, description = "The file as published on npm",
            content((String = "text/javascript"), (String = "text/css"), (String = "text/plain"))),
        (status = 404, description = "No such asset", body = ErrorBody),
    ))]
pub async fn vendor_asset(Path(file): Path<String>) -> Response {
    served(VENDOR, &file).await
}

async fn served(list: &[Asset], file: &str) -> Response {
    match list.iter().find(|(n, _, _)| *n == file) {
        Some((_, ty, body)) => page(ty, body),
        // The API's own 404 body, as for any unknown route.
        None => crate::error::unknown_route().await.into_response(),
    }
}

fn page(content_type: &'static str, body: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, content_type),
            // Assets change with the binary, not with a version in their name.
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
        .into_response()
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::body::Body;
    use axum::http::{Request, StatusCode};
    use tower::ServiceExt;

    async fn get_path(path: &str) -> (StatusCode, String, Vec<u8>) {
        let response = routes::<()>()
            .oneshot(Request::get(path).body(Body::empty()).unwrap())
            .await
            .unwrap();
        let status = response.status();
        let ty = response
            .headers()
            .get(header::CONTENT_TYPE)
            .map(|v| v.to_str().unwrap().to_string())
            .unwrap_or_default();
        let body = axum::body::to_bytes(response.into_body(), 1 << 22)
            .await
            .unwrap();
        (status, ty, body.to_vec())
    }

    fn every_asset() -> impl Iterator<Item = (String, &'static Asset)> {
        ASSETS
            .iter()
            .map(|a| (format!("/assets/{}", a.0), a))
            .chain(
                VENDOR
                    .iter()
                    .map(|a| (format!("/assets/vendor/{}", a.0), a)),
            )
    }

    #[tokio::test]
    async fn the_page_and_every_asset_it_names_are_served() {
        let (status, ty, _) = get_path("/").await;
        assert_eq!(status, StatusCode::OK);
        assert!(ty.starts_with("text/html"));
        for (path, (name, want_ty, _)) in every_asset() {
            // The licence is linked from the page's footer like the rest.
            assert!(INDEX_HTML.contains(&path), "{path} not linked");
            let (status, ty, body) = get_path(&path).await;
            assert_eq!(status, StatusCode::OK, "{name}");
            assert_eq!(ty, *want_ty);
            assert!(!body.is_empty());
            assert_eq!(
                asset_named(path.trim_start_matches("/assets/")).unwrap().0,
                ty
            );
        }
    }

    #[tokio::test]
    async fn the_served_vendor_files_are_the_vendored_files() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/vendor");
        for (name, _, _) in VENDOR {
            let on_disk = std::fs::read(dir.join(name)).unwrap();
            let (status, _, served) = get_path(&format!("/assets/vendor/{name}")).await;
            assert_eq!(status, StatusCode::OK, "{name}");
            assert!(
                served == on_disk,
                "/assets/vendor/{name} is not assets/vendor/{name}"
            );
        }
    }

    #[test]
    fn the_vendored_uplot_is_the_version_its_readme_names() {
        let readme = include_str!("../assets/vendor/README.md");
        let version = readme
            .lines()
            .find_map(|l| l.strip_prefix("version: "))
            .expect("a `version: X.Y.Z` line in assets/vendor/README.md")
            .trim();
        let (_, script) = asset_named("vendor/uPlot.iife.min.js").unwrap();
        let banner = script.lines().next().unwrap();
        assert_eq!(
            banner,
            format!("/*! https://github.com/leeoniya/uPlot (v{version}) */"),
            "the script's banner and README.md's version disagree"
        );
        let (_, licence) = asset_named("vendor/uPlot.LICENSE").unwrap();
        assert!(licence.starts_with("The MIT License") && licence.contains("Leon Sorokin"));
    }

    #[tokio::test]
    async fn the_page_loads_nothing_from_elsewhere() {
        for (path, (_, _, body)) in every_asset().chain(std::iter::once((
            "/".into(),
            &("index.html", "", INDEX_HTML),
        ))) {
            // uPlot names its home in a leading comment (the banner above); a name,
            // not a download.
            let body = match body.strip_prefix("/*!") {
                Some(rest) => rest.split_once("*/").map_or(rest, |(_, code)| code),
                None => body,
            };
            assert!(
                !body.contains("http://") && !body.contains("https://"),
                "{path} names a URL"
            );
            assert!(
                !body.contains("src=\"//") && !body.contains("href=\"//"),
                "{path}"
            );
            assert!(
                !body.contains("url(//") && !body.contains("@import"),
                "{path}"
            );
        }
    }

    #[tokio::test]
    async fn an_unknown_asset_is_a_json_404() {
        for path in [
            "/assets/nope.js",
            "/assets/vendor/nope.js",
            "/assets/vendor/dashboard.js",
        ] {
            let (status, ty, body) = get_path(path).await;
            assert_eq!(status, StatusCode::NOT_FOUND, "{path}");
            assert!(ty.starts_with("application/json"), "{ty}");
            assert!(String::from_utf8(body).unwrap().contains("not_found"));
        }
    }
}
