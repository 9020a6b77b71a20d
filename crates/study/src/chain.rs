//! The chain vocabulary: what a job of a sweep is, what it carries and what
//! follows it. A [`Point`] is one planned run (a sweep's point or a chain's next
//! job) with its identity hash; a [`Chain`] is the state a job of a stability or
//! a target search carries; [`follow_up`] is the job after a finished one; a
//! [`StabilityPlan`] is what a sweep stores beside its jobs for its reads. The
//! searches decide the next state ([`crate::search`], [`crate::target`]); this
//! module makes it a job. The queue stores these as JSON: their formats are the
//! database's, and the identity hash is how results are reused.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use sha2::{Digest, Sha256};

use cspm_solver::scene::{
    set_path, Integrator, Kinematics, Limits, Method, Scene, SceneError, ValidScene,
};

use crate::cheapest::Evaluated;
use crate::search::{Bisection, Next, Search};
use crate::target::{Target, TargetChain};

/// The state a job of a chain carries: a stability search's bracket or a target
/// search's runs so far. Stored as JSON in the queue; a bisection's JSON is what
/// it was before target chains existed (no tag), a target chain's is told apart
/// by its `target` field, so states stored earlier decode unchanged.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Chain {
    /// A stability search ([`Search`]).
    Bisection(Bisection),
    /// A target search ([`Target`]).
    Target(TargetChain),
}

impl<'de> Deserialize<'de> for Chain {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let value = Value::deserialize(d)?;
        // Told apart by a field rather than tried in turn, so that a broken state
        // gets its own type's error, not "matches no variant".
        if value.get("target").is_some() {
            TargetChain::deserialize(value)
                .map(Chain::Target)
                .map_err(D::Error::custom)
        } else {
            Bisection::deserialize(value)
                .map(Chain::Bisection)
                .map_err(D::Error::custom)
        }
    }
}

/// One planned run: a point of an expanded sweep, or the next job of a search
/// chain ([`follow_up`]). What a job of the queue holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// The grid values of this point, by the keys as given.
    pub params: Map<String, Value>,
    /// The validated scene.
    pub scene: ValidScene,
    /// Identity for reuse: a hash of the resolved scene and the solver version.
    pub hash: String,
    /// The chain state the job carries, in a search or target sweep.
    pub chain: Option<Chain>,
}

/// Hash of a resolved scene and the solver version: equal for any two runs that
/// must give the same result.
pub fn identity(scene: &ValidScene) -> String {
    identity_at(cspm_solver::SOLVER_VERSION, scene)
}

/// [`identity`] as a solver of version `version` computes it (so a test can pin
/// that a scene's JSON did not change across a version bump).
pub fn identity_at(version: &str, scene: &ValidScene) -> String {
    let mut h = Sha256::new();
    h.update(version.as_bytes());
    h.update([0]);
    // Struct serialisation has a fixed field order, so equal scenes hash equally.
    h.update(serde_json::to_vec(scene.scene()).expect("a scene serialises"));
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// After a job of a chain finished (`stable`: it ran to the end without
/// diverging; `ran`: what it gave, which a target chain keeps), the job that
/// follows it, or `None` when the chain is over or the job is no chain's. Each
/// search decides its next state ([`Bisection::after`], [`TargetChain::after`]);
/// this makes it the next job: its params, scene and identity.
pub fn follow_up(
    job: &Point,
    stable: bool,
    ran: Evaluated,
    limits: &Limits,
) -> Result<Option<Point>, SceneError> {
    match &job.chain {
        None => Ok(None),
        Some(Chain::Bisection(state)) => bisection_follow_up(job, state, stable, limits),
        Some(Chain::Target(state)) => {
            // A diverged run has no l_error, whatever the report holds.
            let ran = Evaluated {
                l_error: ran.l_error.filter(|_| stable),
                ..ran
            };
            let Some((scene, state)) = state.after(job.scene.scene(), ran, limits)? else {
                return Ok(None);
            };
            let mut params = job.params.clone();
            for (key, v) in state.run.settings() {
                params.insert(key.to_string(), Value::from(v));
            }
            Ok(Some(Point {
                params,
                hash: identity(&scene),
                scene,
                chain: Some(Chain::Target(state)),
            }))
        }
    }
}

/// The bisection's follow-up. `job` is the finished job as decoded from the queue:
/// params without the searched key are
/// [`ErrorKind::CorruptState`](cspm_solver::scene::ErrorKind); the next scene over
/// today's limits is an over-limit error as at submission.
fn bisection_follow_up(
    job: &Point,
    state: &Bisection,
    stable: bool,
    limits: &Limits,
) -> Result<Option<Point>, SceneError> {
    let value = job
        .params
        .get(&state.key)
        .and_then(Value::as_f64)
        .ok_or_else(|| {
            SceneError::corrupt(
                "chain",
                format!("params lack the searched key `{}`", state.key),
            )
        })?;
    let Next::Run { value, state } = state.after(value, stable) else {
        return Ok(None);
    };
    // The scene's dotted-path override works on its JSON form, as a sweep's grid does.
    let mut next_scene = job.scene.scene().to_value();
    let corrupt = |e: SceneError| SceneError::corrupt(e.field, e.message);
    set_path(&mut next_scene, &state.key, Value::from(value)).map_err(corrupt)?;
    let scene = ValidScene::new(Scene::from_value(next_scene).map_err(corrupt)?, limits)?;
    let mut params = job.params.clone();
    params.insert(state.key.clone(), Value::from(value));
    Ok(Some(Point {
        params,
        hash: identity(&scene),
        scene,
        chain: Some(Chain::Bisection(state)),
    }))
}

/// What a sweep's reads need of it (the stability map, the target answer),
/// computed once when it is submitted (`SweepSpec::plan`) and stored beside it,
/// so reading them never expands the sweep again (nor under limits changed
/// since). Its JSON is the database's `sweeps.plan`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StabilityPlan {
    /// The sweep's search option, if it has one.
    pub search: Option<Search>,
    /// The sweep's target option, if it has one (absent in plans stored before it
    /// existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<Target>,
    /// The sweep's points, in order.
    pub points: Vec<PlannedPoint>,
}

/// The resolved numerics of one point of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedPoint {
    /// The point's grid values.
    pub params: Map<String, Value>,
    /// Particle spacing run, m.
    pub dx: f64,
    /// h / dx.
    pub h_ratio: f64,
    /// The method.
    pub method: Method,
    /// The time integrator.
    pub integrator: Integrator,
    /// Fixed or moving particles.
    pub kinematics: Kinematics,
}

impl StabilityPlan {
    /// The plan of a sweep with these `search` and `target` options, expanded
    /// into `points`.
    pub fn new(search: Option<Search>, target: Option<Target>, points: &[Point]) -> Self {
        Self {
            search,
            target,
            points: points
                .iter()
                .map(|p| {
                    let n = &p.scene.scene().numerics;
                    PlannedPoint {
                        params: p.params.clone(),
                        dx: p.scene.dx(),
                        h_ratio: n.h_ratio,
                        method: n.method,
                        integrator: n.integrator,
                        kinematics: n.kinematics,
                    }
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn a_bisection_stored_before_target_chains_still_decodes() {
        let stored = json!({"key": "cfl", "lo": 0.1, "hi": 1.0, "tol": 0.01,
                            "lo_stable": true, "hi_unstable": false});
        let chain: Chain = serde_json::from_value(stored.clone()).unwrap();
        let Chain::Bisection(b) = &chain else {
            panic!("{chain:?}")
        };
        assert!(b.lo_stable && b.hi == 1.0);
        // And it is stored as it was.
        assert_eq!(serde_json::to_value(&chain).unwrap(), stored);
        let target = Target {
            l_error: 1e-3,
            h_ratios: vec![1.0],
            cfl: [0.5, 3.0],
            coarse_dx: 0.08,
            cfl_tol: 0.005,
            dx_min: None,
        };
        let chain = Chain::Target(target.start());
        let back: Chain = serde_json::from_value(serde_json::to_value(&chain).unwrap()).unwrap();
        assert_eq!(back, chain);
        // A broken target chain says what is wrong with it.
        let e = serde_json::from_value::<Chain>(json!({"target": {"l_error": 1e-3}}))
            .unwrap_err()
            .to_string();
        assert!(e.contains("trials"), "{e}");
    }

    #[test]
    fn a_job_without_its_searched_key_is_corrupt_state_not_an_invalid_field() {
        use cspm_solver::scene::{case, ErrorKind};
        use serde_json::json;
        let limits = Limits::default();
        let ran = Evaluated {
            l_error: Some(0.1),
            work: 1.0,
            dx: 0.04,
            cfl: 0.5,
        };
        let scene = ValidScene::new(case("pulse").unwrap(), &limits).unwrap();
        let job = Point {
            params: [("cfl".to_string(), json!(0.5))].into_iter().collect(),
            hash: identity(&scene),
            scene,
            chain: Some(Chain::Bisection(
                Search {
                    key: "cfl".into(),
                    lo: 0.1,
                    hi: 1.0,
                    tol: 0.01,
                }
                .start(),
            )),
        };
        let next = follow_up(&job, true, ran, &limits).unwrap().unwrap();
        assert_eq!(next.params["cfl"], json!(0.75));
        assert_eq!(next.scene.scene().numerics.cfl, 0.75);
        assert_eq!(next.hash, identity(&next.scene));
        let e = follow_up(
            &Point {
                params: Map::new(),
                ..job.clone()
            },
            true,
            ran,
            &limits,
        )
        .unwrap_err();
        assert_eq!(
            (e.kind, e.field.as_str()),
            (ErrorKind::CorruptState, "chain")
        );
        let plain = Point { chain: None, ..job };
        assert_eq!(follow_up(&plain, true, ran, &limits).unwrap(), None);
    }
}
