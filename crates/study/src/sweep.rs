//! Sweeps: a base scene and a grid of scene keys to lists of values, with a
//! stability search (`search`) or a target search (`target`) over each point,
//! validated and expanded into planned points (their Cartesian product), and the
//! plan stored beside them. Pure functions: the study's plan enqueues what they
//! produce.

use std::collections::{BTreeMap, HashMap};

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use cspm_solver::scene::{
    case, expand_key, explain_unknown_key, follow_t_end, merge, names_times, set_path, Limit,
    Limits, Scene, SceneError, ValidScene, CASES,
};

use crate::chain::{identity, Chain, Point, StabilityPlan};
use crate::search::Search;
use crate::target::{Target, SEARCHED};

/// A sweep as submitted (the HTTP body of `POST /v1/sweeps`, or a sweep file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Free-text name.
    #[serde(default)]
    pub name: String,
    /// Built-in case to start from; without it `scene` is the whole scene.
    #[serde(default)]
    pub case: Option<String>,
    /// Fields of the scene to change (or the whole scene without `case`).
    #[serde(default)]
    pub scene: Option<Value>,
    /// Scene keys (short names or dotted paths) to lists of values.
    #[serde(default)]
    pub grid: BTreeMap<String, Vec<Value>>,
    /// Higher runs first. Default 0.
    #[serde(default)]
    pub priority: i64,
    /// Bisect on a key for every point of the grid instead of listing its values:
    /// each point becomes a chain of jobs that brackets the stability limit.
    #[serde(default)]
    pub search: Option<Search>,
    /// Search h/dx, CFL and dx for the least work that reaches an l_error, for
    /// every point of the grid: each point becomes a chain of jobs that runs
    /// `cspm bench --target`'s search one run per job. Not with `search`.
    #[serde(default)]
    pub target: Option<Target>,
}

impl SweepSpec {
    /// Parses a sweep from JSON, naming the field on error.
    pub fn from_value(value: Value) -> Result<Self, SceneError> {
        serde_path_to_error::deserialize(value).map_err(|e| {
            let path = e.path().to_string();
            SceneError::new(
                if path == "." {
                    "sweep".to_string()
                } else {
                    path
                },
                e.into_inner().to_string(),
            )
        })
    }

    /// Expands the grid into validated points, at most `max_points` of them.
    pub fn expand(&self, limits: &Limits, max_points: usize) -> Result<Vec<Point>, SceneError> {
        let mut base = match &self.case {
            Some(name) => case(name)
                .ok_or_else(|| {
                    SceneError::new(
                        "case",
                        format!("unknown case `{name}` (one of {})", CASES.join(", ")),
                    )
                })?
                .to_value(),
            None => Scene::default().to_value(),
        };
        if let Some(patch) = &self.scene {
            if !patch.is_object() {
                return Err(SceneError::new(
                    "scene",
                    "must be an object of scene fields",
                ));
            }
            merge(&mut base, patch);
            // Check the base on its own first so its errors point into `scene`; its
            // value through the schema has a table wherever a grid path may reach.
            base = Scene::from_value(base)
                .map_err(|e| {
                    SceneError::with_kind(e.kind, format!("scene.{}", e.field), e.message)
                })?
                .to_value();
        }
        // A case's snapshot times follow each point's t_end unless the sweep gives
        // times itself (in `scene` or the grid).
        let times_given = self
            .scene
            .as_ref()
            .is_some_and(|p| p.pointer("/output/times").is_some())
            || self.grid.keys().any(|k| names_times(k));
        let mut total: usize = 1;
        for (key, values) in &self.grid {
            if values.is_empty() {
                return Err(SceneError::new(
                    format!("grid.{key}"),
                    "must list at least one value",
                ));
            }
            total = total.saturating_mul(values.len());
        }
        if total > max_points {
            return Err(SceneError::over_limit(
                Limit::MaxSweepPoints,
                "grid",
                format!("has {total} points, over the limit of {max_points}"),
            ));
        }
        if let Some(search) = &self.search {
            search.validate(&self.grid)?;
            let path = expand_key(&search.key);
            let current = path.split('.').try_fold(&base, |node, part| node.get(part));
            if !current.is_some_and(Value::is_number) {
                return Err(SceneError::new(
                    "search.key",
                    format!("`{}` is not a numeric scene field", search.key),
                ));
            }
            // Every value a bisection runs lies between the ends: if both make valid
            // scenes (particle and step limits are monotone in the key), all do.
            for (field, end) in [("search.lo", search.lo), ("search.hi", search.hi)] {
                let mut value = base.clone();
                set_path(&mut value, &search.key, Value::from(end))
                    .map_err(|e| SceneError::with_kind(e.kind, "search.key", e.message))?;
                if !times_given {
                    follow_t_end(&mut value);
                }
                Scene::from_value(value)
                    .and_then(|s| ValidScene::new(s, limits))
                    .map_err(|e| {
                        let at = format!("{} = {end}", search.key);
                        if e.field == path {
                            SceneError::with_kind(e.kind, field, format!("at {at}: {}", e.message))
                        } else {
                            let message = format!("at {at}: {}: {}", e.field, e.message);
                            SceneError::with_kind(e.kind, field, message)
                        }
                    })?;
            }
        }
        if let Some(target) = &self.target {
            if self.search.is_some() {
                return Err(SceneError::new(
                    "target",
                    "a sweep takes `search` (a stability limit) or `target` (the cheapest \
                     configuration), not both",
                ));
            }
            target.validate(&self.grid)?;
            // Every h/dx at the search's first configuration (the bottom of the
            // CFL range at the coarse spacing) must make a valid scene; finer
            // spacings a limit refuses later count as unreachable.
            let (cfl, dx) = (target.cfl[0], target.coarse_dx);
            for (i, &h) in target.h_ratios.iter().enumerate() {
                let mut value = base.clone();
                for (key, v) in SEARCHED.iter().zip([h, cfl, dx]) {
                    set_path(&mut value, key, Value::from(v))
                        .map_err(|e| SceneError::with_kind(e.kind, "target", e.message))?;
                }
                if !times_given {
                    follow_t_end(&mut value);
                }
                Scene::from_value(value)
                    .and_then(|s| ValidScene::new(s, limits))
                    .map_err(|e| {
                        let field = match e.field.as_str() {
                            "numerics.h_ratio" => format!("target.h_ratios[{i}]"),
                            "numerics.cfl" => "target.cfl".to_string(),
                            _ => "target.coarse_dx".to_string(),
                        };
                        let message = format!(
                            "at h_ratio {h}, cfl {cfl}, dx {dx}: {}: {}",
                            e.field, e.message
                        );
                        SceneError::with_kind(e.kind, field, message)
                    })?;
            }
        }
        let start: Option<Chain> = match (&self.search, &self.target) {
            (Some(search), _) => Some(Chain::Bisection(search.start())),
            (None, Some(target)) => Some(Chain::Target(target.start())),
            (None, None) => None,
        };
        let keys: Vec<&String> = self.grid.keys().collect();
        let mut points = Vec::with_capacity(total);
        let mut index = vec![0usize; keys.len()];
        for _ in 0..total {
            let mut value = base.clone();
            let mut params = Map::new();
            for (k, key) in keys.iter().enumerate() {
                let v = &self.grid[*key][index[k]];
                let field = format!("grid.{key}[{}]", index[k]);
                set_path(&mut value, key, v.clone())
                    .map_err(|e| SceneError::with_kind(e.kind, &field, e.message))?;
                params.insert((*key).clone(), v.clone());
            }
            match &start {
                Some(Chain::Bisection(state)) => {
                    let first = Value::from(state.first());
                    set_path(&mut value, &state.key, first.clone())
                        .map_err(|e| SceneError::with_kind(e.kind, "search.key", e.message))?;
                    params.insert(state.key.clone(), first);
                }
                Some(Chain::Target(state)) => {
                    for (key, v) in state.run.settings() {
                        set_path(&mut value, key, Value::from(v))
                            .map_err(|e| SceneError::with_kind(e.kind, "target", e.message))?;
                        params.insert(key.to_string(), Value::from(v));
                    }
                }
                None => {}
            }
            if !times_given {
                follow_t_end(&mut value);
            }
            let scene = Scene::from_value(value)
                .and_then(|s| ValidScene::new(s, limits))
                .map_err(|e| {
                    // An error in a grid key names the grid entry that set it.
                    match keys.iter().enumerate().find(|(_, key)| {
                        e.field == expand_key(key)
                            || e.field.starts_with(&format!("{}.", expand_key(key)))
                            || e.field.starts_with(&format!("{}[", expand_key(key)))
                    }) {
                        Some((k, key)) => {
                            let e = explain_unknown_key(key, e);
                            SceneError::with_kind(
                                e.kind,
                                format!("grid.{key}[{}]", index[k]),
                                e.message,
                            )
                        }
                        None => {
                            SceneError::with_kind(e.kind, format!("scene.{}", e.field), e.message)
                        }
                    }
                })?;
            if self.target.is_some() && !scene.scene().output.exact {
                // The search reaches an l_error: each of its runs needs the exact
                // solution the point would go without.
                let field = keys
                    .iter()
                    .enumerate()
                    .find(|(_, key)| expand_key(key) == "output.exact")
                    .map_or("scene.output.exact".to_string(), |(k, key)| {
                        format!("grid.{key}[{}]", index[k])
                    });
                return Err(SceneError::new(
                    field,
                    "is false, but a target search reaches target.l_error, which is measured \
                     against the exact solution (drop output.exact = false, or use a plain \
                     sweep or a stability search)",
                ));
            }
            let hash = identity(&scene);
            points.push(Point {
                params,
                scene,
                hash,
                chain: start.clone(),
            });
            // Odometer over the grid, last key fastest.
            for k in (0..keys.len()).rev() {
                index[k] += 1;
                if index[k] < self.grid[keys[k]].len() {
                    break;
                }
                index[k] = 0;
            }
        }
        if start.is_some() {
            refuse_shared_chains(&points)?;
        }
        Ok(points)
    }

    /// What the sweep's reads need of it, once expanded into `points`: stored
    /// beside it at submission.
    pub fn plan(&self, points: &[Point]) -> StabilityPlan {
        StabilityPlan::new(self.search.clone(), self.target.clone(), points)
    }
}

/// A search or target sweep whose grid gives two points the same scene is
/// refused: the queue skips a follow-up whose scene the sweep already has (the
/// runs are shared), so one of the two chains would stop there for good.
fn refuse_shared_chains(points: &[Point]) -> Result<(), SceneError> {
    let mut seen: HashMap<&str, usize> = HashMap::with_capacity(points.len());
    for (i, point) in points.iter().enumerate() {
        if let Some(&j) = seen.get(point.hash.as_str()) {
            let show = |p: &Point| Value::Object(p.params.clone()).to_string();
            return Err(SceneError::new(
                "grid",
                format!(
                    "points {j} {} and {i} {} give the same scene: each point of a \
                     search or target sweep runs its own chain (list each value once)",
                    show(&points[j]),
                    show(point)
                ),
            ));
        }
        seen.insert(&point.hash, i);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chain::follow_up;
    use crate::cheapest::Evaluated;
    use crate::target::MAX_TARGET_RUNS;
    use cspm_solver::scene::ErrorKind;
    use serde_json::json;

    fn spec(v: Value) -> SweepSpec {
        SweepSpec::from_value(v).unwrap()
    }

    #[test]
    fn expands_the_cartesian_product() {
        let s = spec(
            json!({"name": "t", "case": "pulse", "scene": {"numerics": {"h_ratio": 1.45}},
            "grid": {"dx": [0.02, 0.04, 0.1], "method": ["cspm", "sph"]}}),
        );
        let pts = s.expand(&Limits::default(), 100).unwrap();
        assert_eq!(pts.len(), 6);
        assert_eq!(pts[0].params["dx"], json!(0.02));
        assert_eq!(pts[0].params["method"], json!("cspm"));
        assert_eq!(pts[1].params["method"], json!("sph"));
        assert_eq!(pts[5].scene.scene().numerics.dx, 0.1);
        let hashes: std::collections::HashSet<_> = pts.iter().map(|p| &p.hash).collect();
        assert_eq!(hashes.len(), 6);
    }

    #[test]
    fn identity_ignores_how_a_scene_was_spelled() {
        let a = spec(json!({"case": "pulse", "grid": {"dx": [0.05]}}))
            .expand(&Limits::default(), 10)
            .unwrap();
        let b = spec(json!({"case": "pulse", "scene": {"numerics": {"dx": 0.05}}}))
            .expand(&Limits::default(), 10)
            .unwrap();
        let c = spec(json!({"case": "pulse", "grid": {"numerics.dx": [0.05]}}))
            .expand(&Limits::default(), 10)
            .unwrap();
        assert_eq!(a[0].hash, b[0].hash);
        assert_eq!(a[0].hash, c[0].hash);
        let d = spec(json!({"case": "pulse", "grid": {"dx": [0.05], "cfl": [0.2]}}))
            .expand(&Limits::default(), 10)
            .unwrap();
        assert_ne!(a[0].hash, d[0].hash);
    }

    #[test]
    fn bad_sweeps_name_the_field() {
        let cases = [
            (json!({"case": "nope"}), "case"),
            (
                json!({"case": "pulse", "grid": {"dx": [0.02, 0.04, -1.0]}}),
                "grid.dx[2]",
            ),
            (
                json!({"case": "pulse", "grid": {"cfl": [0.1, 0.0]}}),
                "grid.cfl[1]",
            ),
            (
                json!({"case": "pulse", "grid": {"method": ["fem"]}}),
                "grid.method[0]",
            ),
            (json!({"case": "pulse", "grid": {"dx": []}}), "grid.dx"),
            (
                json!({"case": "pulse", "grid": {"dx": [0.1, 0.2], "cfl": [0.1, 0.2], "h_ratio": [1.2, 1.3]}}),
                "grid",
            ),
            (
                json!({"case": "pulse", "scene": {"numerics": {"dx": -1.0}}}),
                "scene.numerics.dx",
            ),
            (
                json!({"case": "pulse", "scene": {"numerics": {"bogus": 1}}}),
                "scene.numerics.bogus",
            ),
            (
                json!({"case": "pulse", "scene": {"output": {"exact": "yes"}}}),
                "scene.output.exact",
            ),
            (
                json!({"case": "pulse", "grid": {"exact": [true, 1]}}),
                "grid.exact[1]",
            ),
            (
                json!({"case": "pulse", "grid": {"numerics.nope": [1]}}),
                "grid.numerics.nope[0]",
            ),
            (
                json!({"case": "pulse", "grid": {"dx": [1e-7]}}),
                "grid.dx[0]",
            ),
            (
                json!({"case": "pulse", "search": {"lo": 1e-7, "hi": 1.0, "tol": 0.5}}),
                "search.lo",
            ),
            (
                json!({"case": "pulse", "search": {"lo": 0.1, "hi": 11.0, "tol": 0.5}}),
                "search.hi",
            ),
            (
                json!({"case": "pulse", "search": {"lo": 0.1, "hi": 1.0, "tol": 0.5, "bogus": 1}}),
                "search.bogus",
            ),
            (
                json!({"case": "pulse", "search": {"key": "method", "lo": 0.1, "hi": 1.0, "tol": 0.5}}),
                "search.key",
            ),
            (
                json!({"case": "pulse", "search": {"key": "numerics.nope", "lo": 0.1, "hi": 1.0, "tol": 0.5}}),
                "search.key",
            ),
            (
                json!({"case": "pulse", "grid": {"cfl": [0.1]}, "search": {"lo": 0.1, "hi": 1.0, "tol": 0.5}}),
                "search.key",
            ),
            (
                json!({"case": "pulse", "search": {"lo": 0.1, "hi": 1.0}}),
                "search",
            ),
            // Two chains on one scene: the second would stop at the first's runs.
            (
                json!({"case": "pulse", "grid": {"dx": [0.04, 0.08, 0.04]}, "search": {"lo": 0.1, "hi": 1.0, "tol": 0.5}}),
                "grid",
            ),
            (
                json!({"case": "pulse", "grid": {"method": ["cspm", "cspm"]},
                       "target": {"l_error": 0.01, "h_ratios": [1.0], "cfl": [0.5, 2.0]}}),
                "grid",
            ),
        ];
        for (v, field) in cases {
            let err = SweepSpec::from_value(v.clone())
                .and_then(|s| s.expand(&Limits::default(), 4))
                .unwrap_err();
            assert_eq!(err.field, field, "{v}: {err}");
        }
        let shared = json!({"case": "pulse", "grid": {"dx": [0.04, 0.04]},
                            "search": {"lo": 0.1, "hi": 1.0, "tol": 0.5}});
        let err = SweepSpec::from_value(shared)
            .unwrap()
            .expand(&Limits::default(), 4)
            .unwrap_err();
        let same = "points 0 {\"cfl\":0.55,\"dx\":0.04} and 1 {\"cfl\":0.55,\"dx\":0.04} give the same scene";
        assert!(err.message.starts_with(same), "{err}");
        // A plain sweep may list a value twice: the points share one run.
        let plain = SweepSpec::from_value(json!({"case": "pulse", "grid": {"dx": [0.04, 0.04]}}));
        assert_eq!(
            plain.unwrap().expand(&Limits::default(), 4).unwrap().len(),
            2
        );
        let err = SweepSpec::from_value(json!({"case": "pulse", "grid": {"dx": 0.1}})).unwrap_err();
        assert_eq!(err.field, "grid.dx");
        let err = SweepSpec::from_value(json!({"cases": "pulse"})).unwrap_err();
        assert_eq!(err.field, "cases");
    }

    fn expand(body: Value) -> Result<Vec<Point>, SceneError> {
        SweepSpec::from_value(body)?.expand(&Limits::default(), 100)
    }

    #[test]
    fn bad_targets_name_the_field() {
        let ok = json!({"case": "pulse", "scene": {"numerics": {"t_end": 0.01}},
                        "grid": {"method": ["cspm", "sph"]}, "target": {"l_error": 1e-2}});
        let points = expand(ok.clone()).unwrap();
        assert_eq!(points.len(), 2);
        for p in &points {
            assert_eq!(p.params["h_ratio"], json!(1.0));
            assert_eq!(p.params["cfl"], json!(0.5));
            assert_eq!(p.params["dx"], json!(0.08));
            assert_eq!(p.scene.scene().numerics.cfl, 0.5);
            assert!(matches!(&p.chain, Some(Chain::Target(c)) if c.trials.is_empty()));
        }
        let cases = [
            (json!({"l_error": -1.0}), "target.l_error"),
            (json!({}), "target"),
            (json!({"l_error": 1e-2, "h_ratios": []}), "target.h_ratios"),
            (
                json!({"l_error": 1e-2, "h_ratios": [1.0, 0.0]}),
                "target.h_ratios[1]",
            ),
            (
                json!({"l_error": 1e-2, "h_ratios": [1.0, 1.0]}),
                "target.h_ratios[1]",
            ),
            (
                json!({"l_error": 1e-2, "h_ratios": [1.0, 99.0]}),
                "target.h_ratios[1]",
            ),
            (json!({"l_error": 1e-2, "cfl": [2.0, 1.0]}), "target.cfl"),
            (json!({"l_error": 1e-2, "cfl": [0.0, 1.0]}), "target.cfl[0]"),
            (json!({"l_error": 1e-2, "cfl": [1.0]}), "target.cfl"),
            (
                json!({"l_error": 1e-2, "coarse_dx": 0.0}),
                "target.coarse_dx",
            ),
            (
                json!({"l_error": 1e-2, "coarse_dx": 1e-5}),
                "target.coarse_dx",
            ),
            (json!({"l_error": 1e-2, "cfl_tol": 1e-9}), "target.cfl_tol"),
            (json!({"l_error": 1e-2, "dx_min": 0.5}), "target.dx_min"),
            (json!({"l_error": 1e-2, "dx": 0.5}), "target.dx"),
        ];
        for (target, field) in cases {
            let mut body = ok.clone();
            body["target"] = target.clone();
            let e = expand(body).unwrap_err();
            assert_eq!(e.field, field, "{target}: {e}");
        }
        for key in ["dx", "numerics.cfl", "h_ratio"] {
            let mut body = ok.clone();
            body["grid"] = json!({ key: [0.1] });
            assert_eq!(expand(body).unwrap_err().field, format!("grid.{key}"));
        }
        let mut both = ok.clone();
        both["search"] = json!({"lo": 0.1, "hi": 1.0, "tol": 0.1});
        assert_eq!(expand(both).unwrap_err().field, "target");
        // A target is an l_error: its runs need their exact solution.
        let mut none = ok.clone();
        none["scene"]["output"] = json!({"exact": false});
        let e = expand(none).unwrap_err();
        assert_eq!(e.field, "scene.output.exact", "{e}");
        assert!(e.message.contains("target.l_error"), "{e}");
        for (key, field) in [
            ("output.exact", "grid.output.exact[1]"),
            ("exact", "grid.exact[1]"),
        ] {
            let mut body = ok.clone();
            body["grid"] = json!({ key: [true, false] });
            assert_eq!(expand(body).unwrap_err().field, field);
        }
        // A stability search reads the blow-up alone: it runs without one.
        let search = json!({"case": "pulse", "scene": {"output": {"exact": false}},
                            "search": {"lo": 0.1, "hi": 1.0, "tol": 0.5}});
        let points = expand(search).unwrap();
        assert!(!points[0].scene.scene().output.exact);
    }

    #[test]
    fn a_configuration_the_limits_refuse_is_unreachable_and_the_chain_goes_on() {
        let body = json!({"case": "pulse", "scene": {"numerics": {"t_end": 0.01}},
                          "target": {"l_error": 0.05, "h_ratios": [1.0, 1.2]}});
        let mut job = expand(body).unwrap().remove(0);
        // 2501 particles at the coarse 0.08 m pass, 5001 at its half do not: the
        // order stage is refused, and the search goes on from the coarse spacing.
        let limits = Limits {
            max_particles: 4000,
            ..Limits::default()
        };
        let mut jobs = 1;
        let mut refused;
        loop {
            let Some(Chain::Target(state)) = job.chain.clone() else {
                panic!("{job:?}")
            };
            let n = &job.scene.scene().numerics;
            assert_eq!(
                (n.h_ratio, n.cfl, n.dx),
                (state.run.h_ratio, state.run.cfl, state.run.dx)
            );
            assert_eq!(job.params["dx"], json!(state.run.dx));
            refused = state.trials.iter().filter(|k| k.refused.is_some()).count();
            let (h, cfl, dx) = (n.h_ratio, n.cfl, n.dx);
            let ran = Evaluated {
                l_error: (cfl <= 2.0).then_some(5.0 * h * h * dx * dx),
                work: (200.0 / dx) * (85.0 / cfl),
                dx,
                cfl,
            };
            match follow_up(&job, ran.l_error.is_some(), ran, &limits).unwrap() {
                Some(next) => {
                    job = next;
                    jobs += 1;
                    assert!(jobs <= MAX_TARGET_RUNS, "{jobs}");
                }
                None => break,
            }
        }
        assert!(refused >= 1, "{refused} refused in {jobs} jobs");
        // A state the replay does not accept is corrupt, not invalid.
        let Some(Chain::Target(state)) = job.chain.clone() else {
            panic!()
        };
        let mut wrong = state.clone();
        wrong.trials[0].h_ratio = 9.0;
        let ran = state.trials[0].evaluated();
        let job = Point {
            chain: Some(Chain::Target(wrong)),
            ..job
        };
        let e = follow_up(&job, ran.l_error.is_some(), ran, &limits).unwrap_err();
        assert_eq!(e.kind, ErrorKind::CorruptState, "{e}");
    }

    #[test]
    fn an_end_of_the_range_over_a_limit_keeps_the_limit() {
        use cspm_solver::scene::Limit;
        use serde_json::json;
        let spec = SweepSpec::from_value(json!({
            "case": "pulse",
            "search": {"key": "cfl", "lo": 0.001, "hi": 1.0, "tol": 0.1},
        }))
        .unwrap();
        let limits = Limits {
            max_steps: 10_000,
            ..Limits::default()
        };
        let e = spec.expand(&limits, 10).unwrap_err();
        assert_eq!(e.field, "search.lo");
        assert_eq!(e.limit(), Some(Limit::MaxSteps), "{e}");
    }
}
