//! The convergence dashboard: `GET /` serves one HTML page and `GET /assets/{file}`
//! its script and style sheet, all compiled into the binary (`include_str!`), so the
//! page works offline with nothing but `cspm serve`. The page reads the same `/v1`
//! API as the clients; the plots are SVG drawn by `assets/dashboard.js`.

use axum::extract::Path;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;

const INDEX_HTML: &str = include_str!("../assets/index.html");

/// The files under `/assets/`: name, content type, content.
const ASSETS: &[(&str, &str, &str)] = &[
    (
        "dashboard.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/dashboard.js"),
    ),
    (
        "dashboard.css",
        "text/css; charset=utf-8",
        include_str!("../assets/dashboard.css"),
    ),
];

/// The dashboard's routes, merged into [`crate::app`].
pub fn routes<S: Clone + Send + Sync + 'static>() -> Router<S> {
    Router::new()
        .route("/", get(index))
        .route("/assets/{file}", get(asset))
}

/// The content type and content of the asset `name`, if there is one.
pub fn asset_named(name: &str) -> Option<(&'static str, &'static str)> {
    ASSETS
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|(_, ty, body)| (*ty, *body))
}

async fn index() -> Response {
    page("text/html; charset=utf-8", INDEX_HTML)
}

async fn asset(Path(file): Path<String>) -> Response {
    match asset_named(&file) {
        Some((ty, body)) => page(ty, body),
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

    async fn get_path(path: &str) -> (StatusCode, String, String) {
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
        (status, ty, String::from_utf8(body.to_vec()).unwrap())
    }

    #[tokio::test]
    async fn the_page_and_every_asset_it_names_are_served() {
        let (status, ty, html) = get_path("/").await;
        assert_eq!(status, StatusCode::OK);
        assert!(ty.starts_with("text/html"));
        for (name, want_ty, _) in ASSETS {
            assert!(
                html.contains(&format!("/assets/{name}")),
                "{name} not linked"
            );
            let (status, ty, body) = get_path(&format!("/assets/{name}")).await;
            assert_eq!(status, StatusCode::OK, "{name}");
            assert_eq!(ty, *want_ty);
            assert!(!body.is_empty());
        }
    }

    #[tokio::test]
    async fn the_page_loads_nothing_from_elsewhere() {
        for body in std::iter::once(INDEX_HTML).chain(ASSETS.iter().map(|a| a.2)) {
            // The SVG namespace is a name, not a download.
            let body = body.replace("\"http://www.w3.org/2000/svg\"", "");
            assert!(!body.contains("http://") && !body.contains("https://"));
            assert!(!body.contains("src=\"//") && !body.contains("href=\"//"));
        }
    }

    #[tokio::test]
    async fn an_unknown_asset_is_a_json_404() {
        let (status, ty, body) = get_path("/assets/nope.js").await;
        assert_eq!(status, StatusCode::NOT_FOUND);
        assert!(ty.starts_with("application/json"), "{ty}");
        assert!(body.contains("not_found"));
    }
}
