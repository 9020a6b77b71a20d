//! Convergence groups: stored results grouped by every param but dx, each with
//! eq. 42 and the least-squares rate, observed orders with their 95 % intervals,
//! the asymptotic-range verdict, a GCI per probe and self-convergence over the
//! field samples or the probes ([`crate::verify`]'s maths); and the space and
//! time orders of the results that differ only in dx and cfl. Pure functions of
//! the results: the study's reads hand them stored rows, the API serves what
//! they return.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use cspm_solver::metrics::{convergence_rate, Rate};
use cspm_solver::report::{ProbeReport, Samples};
use cspm_solver::scene::expand_key;

use crate::verify::{
    asymptotic, gci, observed_order, self_order, space_time_orders, Asymptotic, Gci, Order,
    SpaceTime,
};

/// One stored result, as convergence grouping needs it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ResultPoint {
    /// The grid values.
    pub params: Map<String, Value>,
    /// Particle spacing run, m (the report's `dx`: the grid's value fitted to the
    /// domain).
    pub dx: f64,
    /// Fluid particles.
    pub particles: u64,
    /// eq. 40; `None` when the run has none.
    pub l_error: Option<f64>,
    /// eq. 41, Pa; `None` when the run has none.
    pub m_error: Option<f64>,
    /// Why the point cannot take part in a fit, when it cannot (not finished,
    /// diverged, ...); `None` for a finished run.
    pub unusable: Option<String>,
    /// The run's probes (empty without).
    pub probes: Vec<ProbeReport>,
    /// Courant number run (`None` for results stored before it was kept).
    pub cfl: Option<f64>,
    /// The run's signed shift at t_end, m (`metrics::shift`).
    pub shift: Option<f64>,
    /// The run's field samples (`output.samples`).
    pub samples: Option<Samples>,
}

/// Celik et al. (2008)'s GCI of one probe over a group's grids.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ProbeGci {
    /// The probe's index in `output.probes`.
    pub probe: usize,
    /// Its position, m.
    pub x: f64,
    /// Its time, s.
    pub t: f64,
    /// The finest grid's value, Pa.
    pub finest: f64,
    /// The exact value where the scene has one, Pa: for checking the
    /// extrapolation, which never uses it.
    pub p_exact: Option<f64>,
    /// Grids with a value for the probe.
    pub grids: usize,
    /// The procedure on the three finest of them.
    #[serde(flatten)]
    pub gci: Gci,
}

/// One point of a convergence group.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct GroupPoint {
    /// Particle spacing run, m.
    pub dx: f64,
    /// Fluid particles.
    pub particles: u64,
    /// eq. 40.
    pub l_error: f64,
    /// eq. 41, Pa.
    pub m_error: f64,
}

/// A point of a group left out of its fits, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ExcludedPoint {
    /// The point's grid values.
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub params: Map<String, Value>,
    /// Particle spacing run, m.
    pub dx: f64,
    /// Why it is left out.
    pub reason: String,
}

/// Points that differ only in dx, with their rates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ConvergenceGroup {
    /// The params shared by the group (every grid key but dx).
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub group: Map<String, Value>,
    /// The points the fits use, coarsest first.
    pub points: Vec<GroupPoint>,
    /// Rate of l_error (null with fewer than two spacings).
    pub rate_l: Option<Rate>,
    /// Rate of m_error.
    pub rate_m: Option<Rate>,
    /// Observed order of l_error against the spacing run, with its 95 % interval
    /// (null with fewer than two spacings).
    pub order_l: Option<Order>,
    /// Observed order of m_error against the spacing run.
    pub order_m: Option<Order>,
    /// Whether the finest points are in the asymptotic range (of l_error).
    pub asymptotic: Asymptotic,
    /// Per probe, in probe order, the GCI over the group's grids (three or more
    /// with a value for it; empty without probes).
    pub gci: Vec<ProbeGci>,
    /// Self-convergence over the field samples or the probes (null without either
    /// on three grids).
    #[serde(rename = "self")]
    pub self_convergence: Option<SelfConvergence>,
    /// The group's points left out of the fits of the errors, each with its
    /// reason (a finished one's probes and samples still count for `gci` and
    /// `self`).
    pub excluded: Vec<ExcludedPoint>,
}

/// The GCI of each probe of the finest point over the points that have it (same
/// position and time, a finite value).
fn probe_gci(points: &[(f64, &[ProbeReport])]) -> Vec<ProbeGci> {
    let Some(&(_, reference)) = points.iter().min_by(|a, b| a.0.total_cmp(&b.0)) else {
        return Vec::new();
    };
    reference
        .iter()
        .enumerate()
        .filter_map(|(k, probe)| {
            let mut grids: Vec<(f64, f64)> = points
                .iter()
                .filter_map(|(dx, probes)| {
                    let other = probes.get(k)?;
                    (other.x == probe.x
                        && other.y == probe.y
                        && other.z == probe.z
                        && other.t == probe.t)
                        .then_some(())
                        .and(other.p)
                        .map(|p| (*dx, p))
                })
                .collect();
            grids.sort_by(|a, b| a.0.total_cmp(&b.0));
            let (h, v): (Vec<f64>, Vec<f64>) = grids.iter().copied().unzip();
            Some(ProbeGci {
                probe: k,
                x: probe.x,
                t: probe.t,
                finest: *v.first()?,
                p_exact: probe.p_exact,
                grids: grids.len(),
                gci: gci(&h, &v)?,
            })
        })
        .collect()
}

/// The order at which a group's grids converge to one another, for scenes with or
/// without an exact solution: each grid's field at common points (the field
/// samples of `output.samples` when every grid has the same ones, else the
/// probes), interpolated there at fourth order; `differences[i]` the RMS over
/// them of grid i minus the finest grid, fitted as `C (h_i^p - h_1^p)`
/// ([`self_order`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SelfConvergence {
    /// The fitted order.
    pub order: f64,
    /// Its 95 % interval (null with three grids, where the fit is exact).
    pub ci95: Option<[f64; 2]>,
    /// The order through the coarsest and the finest difference alone (null
    /// where those two determine none: the difference does not shrink with dx).
    pub endpoints: Option<f64>,
    /// Grids used, the finest included.
    pub points: usize,
    /// What the common points are: `samples` (the field sampled over the domain
    /// at every snapshot time) or `probes`.
    pub over: String,
    /// Common points every grid has (sample points times sample times, or probes).
    pub probes: usize,
    /// Spacing of each coarser grid, m, finest first.
    pub dx: Vec<f64>,
    /// RMS difference of each from the finest grid, Pa.
    pub differences: Vec<f64>,
    /// Why there is no interval, when there is none.
    pub reason: Option<String>,
}

/// A finished point's values at the common points of self-convergence.
#[derive(Clone, Copy)]
struct Fields<'a> {
    dx: f64,
    probes: &'a [ProbeReport],
    samples: Option<&'a Samples>,
}

/// Self-convergence over the samples every finished point has, else its probes.
fn self_convergence(points: &[Fields]) -> Option<SelfConvergence> {
    let mut grids: Vec<Fields> = points.to_vec();
    grids.sort_by(|a, b| a.dx.total_cmp(&b.dx));
    grids.dedup_by(|a, b| a.dx == b.dx);
    if grids.len() < 3 {
        return None;
    }
    let finest = grids[0];
    // The common points, as (grid -> value) readers, with their name.
    let same_samples = finest.samples.filter(|f| {
        grids.iter().all(|g| {
            g.samples
                .is_some_and(|s| s.t == f.t && s.x == f.x && s.p.len() == f.p.len())
        })
    });
    let values: Vec<Vec<f64>> = match same_samples {
        Some(reference) => {
            let finite = |s: &Samples, i: usize, j: usize| {
                s.p.get(i)
                    .and_then(|row| row.get(j).copied().flatten())
                    .filter(|v| v.is_finite())
            };
            let common: Vec<(usize, usize)> = (0..reference.t.len())
                .flat_map(|i| (0..reference.x.len()).map(move |j| (i, j)))
                .filter(|&(i, j)| {
                    grids
                        .iter()
                        .all(|g| finite(g.samples.unwrap(), i, j).is_some())
                })
                .collect();
            grids
                .iter()
                .map(|g| {
                    let s = g.samples.expect("every grid has samples");
                    common
                        .iter()
                        .map(|&(i, j)| finite(s, i, j).unwrap_or(f64::NAN))
                        .collect()
                })
                .collect()
        }
        None => {
            let reference = finest.probes;
            let common: Vec<usize> = (0..reference.len())
                .filter(|&k| {
                    grids.iter().all(|g| {
                        g.probes.get(k).is_some_and(|p| {
                            p.x == reference[k].x
                                && p.t == reference[k].t
                                && p.p.is_some_and(f64::is_finite)
                        })
                    })
                })
                .collect();
            grids
                .iter()
                .map(|g| {
                    common
                        .iter()
                        .map(|&k| g.probes[k].p.unwrap_or(f64::NAN))
                        .collect()
                })
                .collect()
        }
    };
    let count = values[0].len();
    if count == 0 {
        return None;
    }
    let (dx, differences): (Vec<f64>, Vec<f64>) = grids[1..]
        .iter()
        .zip(&values[1..])
        .map(|(g, v)| {
            let ss: f64 = v.iter().zip(&values[0]).map(|(a, b)| (a - b).powi(2)).sum();
            (g.dx, (ss / count as f64).sqrt())
        })
        .unzip();
    let o = self_order(finest.dx, &dx, &differences)?;
    Some(SelfConvergence {
        order: o.fit,
        ci95: o.ci95,
        endpoints: Some(o.endpoints).filter(|e| e.is_finite()),
        points: o.points,
        over: if same_samples.is_some() {
            "samples"
        } else {
            "probes"
        }
        .to_string(),
        probes: count,
        dx,
        differences,
        reason: o.reason,
    })
}

/// Space and time orders of the points that differ only in dx and cfl.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SpaceTimeGroup {
    /// The params shared (every grid key but dx and cfl).
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub group: Map<String, Value>,
    /// The signed error fitted: `shift`, the run's signed shift against the
    /// exact field at t_end, m (`metrics::shift`).
    pub functional: String,
    /// The fit `shift = A dx^p + B (cfl dx)^q`: `space` is p, `time` q (cfl dx
    /// is c0 dt, so q is the order in dt).
    #[serde(flatten)]
    pub orders: SpaceTime,
}

/// Space and time orders for each set of finished points that differ only in dx
/// and cfl, where both vary (see [`space_time_orders`]); in order of first
/// appearance. Points without a shift (no exact solution) or a run CFL take no
/// part.
pub fn space_time(results: &[ResultPoint]) -> Vec<SpaceTimeGroup> {
    // Per set of points, its shared params and its grids (dx, cfl dx, shift).
    type Grids = Vec<(f64, f64, f64)>;
    let mut groups: Vec<(Map<String, Value>, Grids)> = Vec::new();
    for r in results {
        let mut key = r.params.clone();
        key.retain(|k, _| !matches!(expand_key(k).as_str(), "numerics.dx" | "numerics.cfl"));
        let at = match groups.iter().position(|g| g.0 == key) {
            Some(i) => i,
            None => {
                groups.push((key, Vec::new()));
                groups.len() - 1
            }
        };
        if let (None, Some(cfl), Some(shift)) = (&r.unusable, r.cfl, r.shift) {
            groups[at].1.push((r.dx, cfl * r.dx, shift));
        }
    }
    groups
        .into_iter()
        .filter_map(|(group, grids)| {
            Some(SpaceTimeGroup {
                group,
                functional: "shift".to_string(),
                orders: space_time_orders(&grids)?,
            })
        })
        .collect()
}

/// Groups results by every param but dx and computes eq. 42 and the least-squares
/// rate for each group over its usable points (finished, with both errors finite
/// and positive); the others are listed in `excluded` with their reason. The GCI
/// and self-convergence read every finished point's probes and samples, errors
/// or none. Groups keep the order of first appearance.
pub fn convergence(results: &[ResultPoint]) -> Vec<ConvergenceGroup> {
    let mut groups: Vec<ConvergenceGroup> = Vec::new();
    // Per group, the finished points' common-point values.
    let mut fields: Vec<Vec<Fields>> = Vec::new();
    for r in results {
        let mut key = r.params.clone();
        key.retain(|k, _| expand_key(k) != "numerics.dx");
        let index = groups.iter().position(|g| g.group == key);
        let g = match index {
            Some(i) => &mut groups[i],
            None => {
                groups.push(ConvergenceGroup {
                    group: key,
                    points: Vec::new(),
                    rate_l: None,
                    rate_m: None,
                    order_l: None,
                    order_m: None,
                    asymptotic: asymptotic(&[], &[], None),
                    gci: Vec::new(),
                    self_convergence: None,
                    excluded: Vec::new(),
                });
                fields.push(Vec::new());
                groups.last_mut().expect("just pushed")
            }
        };
        let positive = |v: Option<f64>| v.filter(|v| v.is_finite() && *v > 0.0);
        let reason = r.unusable.clone().or_else(|| {
            let missing = |name: &str, v: Option<f64>| match v {
                None => Some(format!("{name} is null (the job's snapshot notes say why)")),
                Some(e) if !(e.is_finite() && e > 0.0) => Some(format!(
                    "{name} is {e}: a log-log fit needs a positive error"
                )),
                Some(_) => None,
            };
            missing("l_error", r.l_error).or_else(|| missing("m_error", r.m_error))
        });
        // A finished run's probes and samples count for the GCI and
        // self-convergence whether or not it has errors (a scene without an
        // exact solution, `output.exact = false`, has none).
        if r.unusable.is_none() {
            let at = index.unwrap_or(fields.len() - 1);
            fields[at].push(Fields {
                dx: r.dx,
                probes: &r.probes,
                samples: r.samples.as_ref(),
            });
        }
        match (reason, positive(r.l_error), positive(r.m_error)) {
            (None, Some(l), Some(m)) => {
                g.points.push(GroupPoint {
                    dx: r.dx,
                    particles: r.particles,
                    l_error: l,
                    m_error: m,
                });
            }
            (reason, _, _) => g.excluded.push(ExcludedPoint {
                params: r.params.clone(),
                dx: r.dx,
                reason: reason.unwrap_or_else(|| "no usable error".into()),
            }),
        }
    }
    for g in &mut groups {
        g.points.sort_by(|a, b| b.dx.total_cmp(&a.dx));
        let l: Vec<(f64, f64)> = g
            .points
            .iter()
            .map(|p| (p.particles as f64, p.l_error))
            .collect();
        let m: Vec<(f64, f64)> = g
            .points
            .iter()
            .map(|p| (p.particles as f64, p.m_error))
            .collect();
        g.rate_l = convergence_rate(&l);
        g.rate_m = convergence_rate(&m);
        let h: Vec<f64> = g.points.iter().map(|p| p.dx).collect();
        let el: Vec<f64> = g.points.iter().map(|p| p.l_error).collect();
        let em: Vec<f64> = g.points.iter().map(|p| p.m_error).collect();
        g.order_l = observed_order(&h, &el);
        g.order_m = observed_order(&h, &em);
        g.asymptotic = asymptotic(&h, &el, g.order_l.as_ref());
    }
    for (g, points) in groups.iter_mut().zip(&fields) {
        let probes: Vec<(f64, &[ProbeReport])> = points.iter().map(|f| (f.dx, f.probes)).collect();
        g.gci = probe_gci(&probes);
        g.self_convergence = self_convergence(points);
    }
    groups
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn convergence_groups_points_that_differ_only_in_dx() {
        let mk = |dx: f64, m: &str, e: f64| ResultPoint {
            params: json!({"dx": dx, "method": m}).as_object().unwrap().clone(),
            dx,
            particles: (200.0 / dx).round() as u64 + 1,
            l_error: Some(e * dx * dx),
            m_error: Some(10.0 * e * dx * dx),
            unusable: None,
            // A probe converging as 1 + 3 e dx^2, and one the coarsest grid lacks.
            probes: [
                (50.0, Some(1.0 + 3.0 * e * dx * dx)),
                (60.0, Some(2.0).filter(|_| dx < 0.1)),
            ]
            .into_iter()
            .map(|(x, p)| ProbeReport {
                x,
                y: None,
                z: None,
                t: 0.5,
                p,
                p_exact: Some(1.0),
            })
            .collect(),
            ..ResultPoint::default()
        };
        let rows = vec![
            mk(0.02, "cspm", 1.0),
            mk(0.02, "sph", 2.0),
            mk(0.04, "cspm", 1.0),
            mk(0.04, "sph", 2.0),
            mk(0.1, "cspm", 1.0),
        ];
        let groups = convergence(&rows);
        assert_eq!(groups.len(), 2);
        assert_eq!(
            groups[0].group,
            *json!({"method": "cspm"}).as_object().unwrap()
        );
        assert_eq!(groups[0].points.len(), 3);
        assert_eq!(groups[0].points[0].dx, 0.1);
        let r = groups[0].rate_l.unwrap();
        assert!(
            (r.endpoints - 2.0).abs() < 0.01 && (r.fit - 2.0).abs() < 0.01,
            "{r:?}"
        );
        assert!(groups[1].rate_m.is_some());
        assert!(groups.iter().all(|g| g.excluded.is_empty()));
        // The observed order against dx, and the probe's GCI over three grids:
        // Richardson recovers the exact 1 from values that converge to it.
        let o = groups[0].order_l.as_ref().unwrap();
        assert!((o.fit - 2.0).abs() < 1e-9 && o.points == 3, "{o:?}");
        let gci = &groups[0].gci;
        assert_eq!(gci.len(), 1, "only the probe three grids have: {gci:?}");
        let g = &gci[0];
        assert_eq!((g.probe, g.x, g.grids), (0, 50.0, 3));
        assert!((g.gci.p - 2.0).abs() < 1e-6, "{g:?}");
        assert!((g.gci.extrapolated - 1.0).abs() < 1e-9, "{g:?}");
        assert!((g.finest - (1.0 + 3.0 * 0.02 * 0.02)).abs() < 1e-12);
        assert!(groups[1].gci.is_empty(), "two grids: no GCI");
        // Self-convergence over the probe the three grids share: differences from
        // the finest are 3 (dx^2 - 0.02^2), order 2 exactly (three grids: no interval).
        let s = groups[0].self_convergence.as_ref().unwrap();
        assert!((s.order - 2.0).abs() < 1e-6, "{s:?}");
        assert_eq!((s.points, s.probes, s.ci95), (3, 1, None));
        assert_eq!(s.over, "probes");
        assert!((s.differences[0] - 3.0 * (0.04f64.powi(2) - 0.02f64.powi(2))).abs() < 1e-12);
        assert!(groups[1].self_convergence.is_none());
    }

    /// Regression: a finished point whose l_error is null (the exact field is zero
    /// at its last snapshot) used to vanish from its group without a word.
    #[test]
    fn points_left_out_of_a_group_are_listed_with_their_reason() {
        let mk = |dx: f64, l: Option<f64>, unusable: Option<&str>| ResultPoint {
            params: json!({"dx": dx}).as_object().unwrap().clone(),
            dx,
            particles: (200.0 / dx).round() as u64 + 1,
            l_error: l,
            m_error: Some(dx * dx),
            unusable: unusable.map(str::to_string),
            ..ResultPoint::default()
        };
        let rows = vec![
            mk(0.1, Some(0.01), None),
            mk(0.05, None, None),
            mk(0.04, None, Some("diverged")),
            mk(0.02, Some(0.0004), None),
            mk(0.01, Some(0.0), None),
        ];
        let g = &convergence(&rows)[0];
        assert_eq!(g.points.len(), 2);
        let reasons: Vec<(f64, &str)> = g
            .excluded
            .iter()
            .map(|e| (e.dx, e.reason.as_str()))
            .collect();
        assert_eq!(reasons.len(), 3, "{reasons:?}");
        assert!(reasons[0].1.starts_with("l_error is null"), "{reasons:?}");
        assert_eq!(reasons[1], (0.04, "diverged"));
        assert!(reasons[2].1.contains("positive"), "{reasons:?}");
        assert!((g.rate_l.unwrap().endpoints - 2.0).abs() < 0.02);
    }

    #[test]
    fn self_convergence_reads_the_field_samples_when_every_grid_has_them() {
        // u_h(x, t) = sin(x) t + 3 dx^2 cos(x): the samples differ from the finest
        // grid's by 3 (dx^2 - dx_1^2) RMS(cos), order 2.
        let xs: Vec<f64> = (0..9).map(|k| k as f64 * 0.5).collect();
        let ts = vec![0.1, 0.2];
        let mk = |dx: f64| ResultPoint {
            params: json!({"dx": dx}).as_object().unwrap().clone(),
            dx,
            particles: 100,
            l_error: Some(dx * dx),
            m_error: Some(dx * dx),
            samples: Some(Samples {
                p: ts
                    .iter()
                    .map(|t| {
                        xs.iter()
                            .map(|x| Some(x.sin() * t + 3.0 * dx * dx * x.cos()))
                            .collect()
                    })
                    .collect(),
                p_exact: vec![vec![None; xs.len()]; ts.len()],
                t: ts.clone(),
                x: xs.clone(),
            }),
            ..ResultPoint::default()
        };
        let groups = convergence(&[mk(0.1), mk(0.05), mk(0.025), mk(0.08)]);
        let s = groups[0].self_convergence.as_ref().unwrap();
        assert_eq!((s.over.as_str(), s.probes, s.points), ("samples", 18, 4));
        assert!((s.order - 2.0).abs() < 1e-6, "{s:?}");
        let rms_cos = (xs.iter().map(|x| x.cos().powi(2)).sum::<f64>() / 9.0).sqrt();
        let want = 3.0 * (0.05f64.powi(2) - 0.025f64.powi(2)) * rms_cos;
        assert!((s.differences[0] - want).abs() < 1e-12, "{s:?}");
        // One grid sampled elsewhere: the samples are not common; no probes either.
        let mut other = mk(0.2);
        other.samples.as_mut().unwrap().x[3] = 1.4;
        assert!(convergence(&[mk(0.1), mk(0.05), other])[0]
            .self_convergence
            .is_none());
    }

    /// Runs without an exact solution (`output.exact = false`): no errors, no
    /// shift, exact probe values null. No order is fitted from the nulls (and
    /// nothing fails over them); each point is listed with its reason, and the
    /// probes still give the GCI and self-convergence.
    #[test]
    fn runs_without_an_exact_solution_give_the_gci_and_self_convergence_alone() {
        let mk = |dx: f64| ResultPoint {
            params: json!({"dx": dx, "cfl": 0.5}).as_object().unwrap().clone(),
            dx,
            particles: (16.0 / dx).round() as u64 + 1,
            cfl: Some(0.5),
            probes: vec![ProbeReport {
                x: 2.0,
                y: Some(-3.0),
                z: None,
                t: 0.5,
                p: Some(0.3 + 2.0 * dx * dx),
                p_exact: None,
            }],
            ..ResultPoint::default()
        };
        let rows: Vec<ResultPoint> = [0.4, 0.2, 0.1, 0.05].into_iter().map(mk).collect();
        let groups = convergence(&rows);
        assert_eq!(groups.len(), 1);
        let g = &groups[0];
        assert!(g.points.is_empty());
        assert!(g.rate_l.is_none() && g.rate_m.is_none());
        assert!(g.order_l.is_none() && g.order_m.is_none());
        assert_eq!(g.excluded.len(), 4);
        assert!(g
            .excluded
            .iter()
            .all(|e| e.reason.starts_with("l_error is null")));
        assert_eq!(g.gci.len(), 1);
        assert_eq!((g.gci[0].grids, g.gci[0].p_exact), (4, None));
        assert!(
            (g.gci[0].gci.extrapolated - 0.3).abs() < 1e-9,
            "{:?}",
            g.gci[0]
        );
        let own = g.self_convergence.as_ref().expect("self-convergence");
        assert!((own.order - 2.0).abs() < 1e-6, "{own:?}");
        assert!(space_time(&rows).is_empty());
    }

    /// Probes that do not converge (a closed box run long without its exact
    /// solution, under-resolved): the differences grow as dx shrinks, their two
    /// ends give no order (null, not NaN), and the groups read back as sent
    /// (the client parses them).
    #[test]
    fn a_self_convergence_without_an_end_point_order_reads_back() {
        let mk = |dx: f64, p: f64| ResultPoint {
            params: json!({ "dx": dx }).as_object().unwrap().clone(),
            dx,
            particles: 100,
            probes: vec![ProbeReport {
                x: 2.0,
                y: None,
                z: None,
                t: 0.5,
                p: Some(p),
                p_exact: None,
            }],
            ..ResultPoint::default()
        };
        let rows = [mk(0.1, 1.0), mk(0.2, 1.5), mk(0.4, 1.2)];
        let groups = convergence(&rows);
        let own = groups[0]
            .self_convergence
            .as_ref()
            .expect("self-convergence");
        assert!((own.differences[0] - 0.5).abs() < 1e-12, "{own:?}");
        assert_eq!(own.endpoints, None, "{own:?}");
        let text = serde_json::to_string(&groups).unwrap();
        let back: Vec<ConvergenceGroup> = serde_json::from_str(&text).unwrap();
        assert_eq!(back[0].self_convergence, groups[0].self_convergence);
        assert_eq!(back[0].gci.len(), 1);
    }

    #[test]
    fn space_and_time_orders_per_set_of_points_that_differ_in_dx_and_cfl() {
        let mk = |dx: f64, cfl: f64, method: &str| ResultPoint {
            params: json!({"dx": dx, "cfl": cfl, "method": method})
                .as_object()
                .unwrap()
                .clone(),
            dx,
            particles: 100,
            l_error: Some(dx * dx),
            m_error: Some(dx * dx),
            cfl: Some(cfl),
            shift: Some(-30.0 * dx * dx + 3.3 * (cfl * dx).powi(2) + 50.0 * dx.powi(4)),
            ..ResultPoint::default()
        };
        let mut rows = Vec::new();
        for dx in [0.02, 0.04, 0.06, 0.08, 0.1] {
            for cfl in [0.1, 0.5, 0.9] {
                rows.push(mk(dx, cfl, "cspm"));
            }
            // A second method at one CFL: its time order is not determined.
            rows.push(mk(dx, 0.5, "sph"));
        }
        rows.push(ResultPoint {
            unusable: Some("diverged".into()),
            shift: Some(1e9),
            ..mk(0.03, 0.3, "cspm")
        });
        let orders = space_time(&rows);
        assert_eq!(orders.len(), 1, "{orders:?}");
        let o = &orders[0];
        assert_eq!(o.group, *json!({"method": "cspm"}).as_object().unwrap());
        assert_eq!(o.orders.space.points, 15);
        let (space, time) = (&o.orders.space, &o.orders.time);
        // The dx^4 term is what the model leaves out: it pulls the space order
        // to 1.98 (the interval, about the fit alone, does not cover that bias).
        assert!((space.fit - 2.0).abs() < 0.05, "{space:?}");
        assert!((time.fit - 2.0).abs() < 0.1, "{time:?}");
        assert!(space.ci95.is_some() && time.ci95.is_some());
        assert!(o.orders.space_coefficient < 0.0 && o.orders.time_coefficient > 0.0);
    }
}
