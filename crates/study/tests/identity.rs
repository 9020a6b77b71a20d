//! Scenes keep their identity across the solver's revisions: results are reused
//! by the hash of the resolved scene and the revision, so a scene's JSON must not
//! change when the schema grows (new fields at their defaults are left out).

use cspm_solver::scene::{case, Limits, Scene, ValidScene, CASES};
use cspm_study::chain::{identity, identity_at};
use serde_json::json;

/// The scenes that were there before these fields keep their JSON: the hashes
/// below are those of the built-in cases before issue 18 (`sweep::identity` at
/// commit 75ec30e, solver 0.1.0+r5), so a scene's identity changes only with the
/// solver's revision, which is bumped when results can change.
/// The solver revision the pinned hashes were taken at.
const R5: &str = "0.1.0+r5";

#[test]
fn existing_scenes_keep_their_identity() {
    let before = [
        (
            "pulse",
            "0f4b6434419e36790d96e6ed7dcef6ba26d6ea1cbf11040fa11ebcd070256d8c",
        ),
        (
            "soft",
            "21cd339900e855fd9e232d7a2a79ac0c5155022038e98a7c522a42ae5986f96a",
        ),
        (
            "rigid",
            "1364c48ca7d2f89b002f0dec07555108c9c858f23e79ef4c37a3c9d1d56e0713",
        ),
        (
            "absorbing",
            "8a320817f08514b6b163cccfa32e035d7d1d830bdc03e457b4a33cb32e7af5d7",
        ),
        (
            "bounce",
            "ab74753d48893b3256075643b9f2754a9dab714408c108b36289465156f88ebc",
        ),
    ];
    for (name, hash) in before {
        let s = ValidScene::new(case(name).unwrap(), &Limits::default()).unwrap();
        assert_eq!(identity_at(R5, &s), hash, "{name}");
        assert_ne!(
            identity(&s),
            hash,
            "{name}: the revision is in the identity"
        );
    }
    // New fields at their defaults are not written, whichever way they were
    // spelled (absent, or given as an empty list).
    let mut v = case("pulse").unwrap().to_value();
    v["output"]["probes"] = json!([]);
    v["output"]["receivers"] = json!([]);
    v["medium"]["layers"] = json!([]);
    let s = ValidScene::new(Scene::from_value(v).unwrap(), &Limits::default()).unwrap();
    assert_eq!(identity_at(R5, &s), before[0].1);
    assert!(CASES.len() > before.len());
}
