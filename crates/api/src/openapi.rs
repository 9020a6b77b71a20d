//! The OpenAPI document, generated from the handlers' `#[utoipa::path]` attributes
//! and the bodies of [`crate::model`], and `/openapi.json`, which serves it. The
//! document names every handler, so it sits above them all: no handler module
//! imports from here.

use axum::Json;
use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};
use utoipa::{Modify, OpenApi};

use crate::model;

/// Declares the `bearer` scheme the mutating operations name: with `auth.token`
/// set, they need `Authorization: Bearer TOKEN`; without it they are open.
#[derive(Debug)]
struct BearerScheme;

impl Modify for BearerScheme {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(
                HttpBuilder::new()
                    .scheme(HttpAuthScheme::Bearer)
                    .description(Some(
                        "`auth.token` of the server; required by every mutating request \
                         when set",
                    ))
                    .build(),
            ),
        );
    }
}

/// The API's OpenAPI document (served at `/openapi.json`).
#[derive(Debug, OpenApi)]
#[openapi(
    modifiers(&BearerScheme),
    info(
        title = "cspm-sweep",
        description = "Convergence sweeps of the corrective smoothed particle method \
                       (CSPM) for acoustics in 1D, 2D and 3D: submit sweeps, watch them, \
                       read results and convergence rates, rerun and cancel."
    ),
    paths(
        crate::sweeps::submit_sweep,
        crate::sweeps::list_sweeps,
        crate::sweeps::sweep_status,
        crate::sweeps::sweep_results,
        crate::sweeps::sweep_convergence,
        crate::sweeps::sweep_stability,
        crate::sweeps::sweep_cheapest,
        crate::sweeps::rerun_sweep,
        crate::sweeps::cancel_sweep,
        crate::jobs::job_detail,
        crate::ops::healthz,
        crate::ops::metrics,
        openapi_json,
        crate::dashboard::index,
        crate::dashboard::asset,
        crate::dashboard::vendor_asset,
    ),
    components(schemas(
        model::SweepBody,
        cspm_queue::SweepCreated,
        model::SweepListBody,
        cspm_queue::SweepSummary,
        cspm_queue::SweepStatus,
        cspm_queue::StatusCounts,
        model::ResultsBody,
        cspm_queue::ResultRow,
        model::ConvergenceBody,
        cspm_study::convergence::ConvergenceGroup,
        cspm_study::convergence::SpaceTimeGroup,
        cspm_study::convergence::GroupPoint,
        cspm_study::convergence::ExcludedPoint,
        cspm_solver::metrics::Rate,
        cspm_study::search::Search,
        model::StabilityBody,
        cspm_study::stability::StabilityGroup,
        cspm_study::target::Target,
        model::CheapestBody,
        cspm_study::target_map::TargetGroup,
        cspm_study::target_map::TargetTrial,
        cspm_study::cheapest::Limit,
        model::RerunBody,
        model::SelectName,
        model::Format,
        model::FieldsForm,
        model::RerunResponse,
        model::CancelResponse,
        model::JobBody,
        cspm_queue::AttemptRecord,
        model::StoredResultBody,
        model::HealthBody,
        model::ErrorBody,
        model::ErrorDetail,
        cspm_queue::JobStatus,
        cspm_queue::AttemptOutcome,
        cspm_solver::scene::Method,
        cspm_solver::scene::Integrator,
        cspm_solver::scene::Kinematics,
    )),
    tags(
        (name = "sweeps", description = "Submit, watch, query, rerun and cancel sweeps"),
        (name = "jobs", description = "One point of a sweep"),
        (name = "ops", description = "Health, metrics and this document"),
        (name = "dashboard", description = "The web page over this API and the files it loads, \
                                             all embedded in the binary"),
    )
)]
pub struct ApiDoc;

/// The OpenAPI 3 document of this API.
#[utoipa::path(get, path = "/openapi.json", tag = "ops",
    responses((status = 200, description = "OpenAPI document", body = Object)))]
pub async fn openapi_json() -> Json<utoipa::openapi::OpenApi> {
    Json(ApiDoc::openapi())
}
