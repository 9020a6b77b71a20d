//! The convergence dashboard: `GET /` serves one HTML page, `GET /assets/{file}` its
//! ES modules (one per job: `router.js`, the entry point, imports the rest) and
//! style sheet, and `GET /assets/vendor/{file}` the plotting library (uPlot,
//! vendored unchanged from npm with its licence: `assets/vendor/README.md`), all
//! compiled into the binary (`include_str!`) and served as they are (no bundler),
//! so the page works offline with nothing but `cspm serve`. The page reads the same
//! `/v1` API as the clients.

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

/// `(name, type, the file assets/<name>)`.
macro_rules! asset {
    ($name:literal, $ty:expr) => {
        ($name, $ty, include_str!(concat!("../assets/", $name)))
    };
}

/// The files under `/assets/`: the page's script, one ES module per job
/// (`router.js` is the one `index.html` loads; it imports the rest), each served
/// with a JavaScript type (a module with another type does not run), and its style
/// sheet.
const ASSETS: &[Asset] = &[
    asset!("router.js", JS),
    asset!("api.js", JS),
    asset!("format.js", JS),
    asset!("dom.js", JS),
    asset!("status.js", JS),
    asset!("plots.js", JS),
    asset!("sweeps.js", JS),
    asset!("sweep.js", JS),
    asset!("convergence.js", JS),
    asset!("orders.js", JS),
    asset!("stability.js", JS),
    asset!("cheapest.js", JS),
    asset!("signals.js", JS),
    asset!("map.js", JS),
    asset!("dashboard.css", CSS),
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

/// The content type and content of the asset `name` (`router.js`, or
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

/// The dashboard's own script (ES modules: `router.js` imports the others) and style
/// sheet.
#[utoipa::path(get, path = "/assets/{file}", tag = "dashboard",
    params(("file" = String, Path, description = "`router.js` (the page's entry module), \
        `api.js`, `format.js`, `dom.js`, `status.js`, `plots.js`, `sweeps.js`, `sweep.js`, \
        `convergence.js`, `orders.js`, `stability.js`, `cheapest.js`, `signals.js`, `map.js` or \
        `dashboard.css`")),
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

    /// The `./x.js` files a module imports (`import ... from "./x.js"`).
    fn imports(module: &str) -> Vec<&str> {
        module
            .split("from \"./")
            .skip(1)
            .filter_map(|rest| rest.split_once('"').map(|(name, _)| name))
            .collect()
    }

    #[tokio::test]
    async fn the_page_and_every_asset_it_names_are_served() {
        let (status, ty, _) = get_path("/").await;
        assert_eq!(status, StatusCode::OK);
        assert!(ty.starts_with("text/html"));
        assert!(INDEX_HTML.contains(r#"<script type="module" src="/assets/router.js">"#));
        for (path, (name, want_ty, body)) in every_asset() {
            // Linked from the page (the licence from its footer), or a module that
            // another module imports.
            let imported = ASSETS.iter().any(|(_, _, m)| imports(m).contains(name));
            assert!(
                INDEX_HTML.contains(&path) || (!path.contains("/vendor/") && imported),
                "{path} is neither linked nor imported"
            );
            let (status, ty, body_served) = get_path(&path).await;
            assert_eq!(status, StatusCode::OK, "{name}");
            assert_eq!(ty, *want_ty);
            assert!(!body_served.is_empty());
            assert_eq!(
                asset_named(path.trim_start_matches("/assets/")).unwrap().0,
                ty
            );
            // Every module it imports is served, as JavaScript.
            for import in imports(body) {
                let (ty, _) = asset_named(import)
                    .unwrap_or_else(|| panic!("{name} imports {import}, which is not served"));
                assert_eq!(ty, JS, "{import}");
            }
        }
    }

    #[test]
    fn every_module_is_imported_from_the_entry_point() {
        let mut seen = vec!["router.js"];
        let mut next = 0;
        while let Some(&name) = seen.get(next) {
            let (_, body) = asset_named(name).unwrap();
            for import in imports(body) {
                if !seen.contains(&import) {
                    seen.push(import);
                }
            }
            next += 1;
        }
        for (name, ty, _) in ASSETS {
            assert!(*ty != JS || seen.contains(name), "{name} is never loaded");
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
