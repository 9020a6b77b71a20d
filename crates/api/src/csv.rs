//! Results as CSV (`GET /v1/sweeps/{id}/results?format=csv`): a header row, then one
//! row per job. The grid keys become columns between `ordinal` and `status`;
//! numbers are written as in the JSON (shortest round-trip form), null as empty.
//! The convergence table (`GET /v1/sweeps/{id}/convergence?format=csv`) likewise:
//! one row per group, its keys as columns, then the orders with their intervals.

use cspm_queue::ResultRow;
use cspm_study::convergence::{ConvergenceGroup, SpaceTimeGroup};
use cspm_study::verify::Order;
use serde_json::Value;

/// The columns of the convergence table after the group's keys.
const CONVERGENCE_COLUMNS: [&str; 27] = [
    "points",
    "excluded",
    "order_l",
    "order_l_ci95_lo",
    "order_l_ci95_hi",
    "order_l_endpoints",
    "order_m",
    "order_m_ci95_lo",
    "order_m_ci95_hi",
    "order_m_endpoints",
    "rate_l_fit",
    "rate_l_endpoints",
    "rate_m_fit",
    "rate_m_endpoints",
    "asymptotic",
    "asymptotic_reason",
    "excluded_reasons",
    "self_order",
    "self_ci95_lo",
    "self_ci95_hi",
    "self_over",
    "gci_fine",
    "gci_p",
    "gci_extrapolated",
    "order_space",
    "order_time",
    "orders_functional",
];

/// The convergence groups as CSV text with a header row: per group its keys, the
/// counts of points used and left out, the orders with their intervals, eq. 42's
/// rates, the asymptotic verdict and its reason, each excluded point's reason
/// (`dx=0.1: diverged; ...`), the self-convergence order, the GCI of each probe
/// (`;`-separated in probe order) and the space and time orders of the set of
/// groups (`orders_by_group`) this group belongs to.
pub fn convergence_csv(groups: &[ConvergenceGroup], orders: &[SpaceTimeGroup]) -> String {
    let mut keys: Vec<String> = Vec::new();
    for g in groups {
        for key in g.group.keys() {
            if !keys.contains(key) {
                keys.push(key.clone());
            }
        }
    }
    let mut out = String::new();
    let header: Vec<&str> = keys
        .iter()
        .map(String::as_str)
        .chain(CONVERGENCE_COLUMNS)
        .collect();
    push_record(&mut out, header.iter().map(|s| field(s)));
    let float = |v: Option<f64>| v.map(json_number).unwrap_or_default();
    let order = |o: &Option<Order>| {
        let ci = o.as_ref().and_then(|o| o.ci95);
        [
            float(o.as_ref().map(|o| o.fit)),
            float(ci.map(|c| c[0])),
            float(ci.map(|c| c[1])),
            float(o.as_ref().map(|o| o.endpoints)),
        ]
    };
    for g in groups {
        let mut record: Vec<String> = keys
            .iter()
            .map(|k| g.group.get(k).map(param).unwrap_or_default())
            .collect();
        record.push(g.points.len().to_string());
        record.push(g.excluded.len().to_string());
        record.extend(order(&g.order_l));
        record.extend(order(&g.order_m));
        record.extend([
            float(g.rate_l.map(|r| r.fit)),
            float(g.rate_l.map(|r| r.endpoints)),
            float(g.rate_m.map(|r| r.fit)),
            float(g.rate_m.map(|r| r.endpoints)),
            g.asymptotic
                .in_range
                .map_or(String::new(), |b| b.to_string()),
            g.asymptotic.reason.clone(),
            g.excluded
                .iter()
                .map(|e| format!("dx={}: {}", json_number(e.dx), e.reason))
                .collect::<Vec<_>>()
                .join("; "),
        ]);
        let own = g.self_convergence.as_ref();
        let ci = own.and_then(|o| o.ci95);
        record.extend([
            float(own.map(|o| o.order)),
            float(ci.map(|c| c[0])),
            float(ci.map(|c| c[1])),
            own.map(|o| o.over.clone()).unwrap_or_default(),
        ]);
        let per_probe = |f: &dyn Fn(&cspm_study::convergence::ProbeGci) -> f64| {
            g.gci
                .iter()
                .map(|p| json_number(f(p)))
                .collect::<Vec<_>>()
                .join(";")
        };
        record.extend([
            per_probe(&|p| p.gci.gci_fine),
            per_probe(&|p| p.gci.p),
            per_probe(&|p| p.gci.extrapolated),
        ]);
        // The space-time set this group is part of: its params are the group's
        // but dx and cfl.
        let set = orders
            .iter()
            .find(|o| o.group.iter().all(|(k, v)| g.group.get(k) == Some(v)));
        record.extend([
            float(set.map(|o| o.orders.space.fit)),
            float(set.map(|o| o.orders.time.fit)),
            set.map(|o| o.functional.clone()).unwrap_or_default(),
        ]);
        push_record(&mut out, record.iter().map(|s| field(s)));
    }
    out
}

/// The columns after the grid keys.
const RESULT_COLUMNS: [&str; 14] = [
    "status",
    "l_error",
    "m_error",
    "wall_s",
    "steps",
    "particles",
    "dx_run",
    "cfl_run",
    "attempt",
    "reused",
    "reused_from",
    "shift",
    "reason",
    "steps_done",
];

/// The rows as CSV text with a header row.
pub fn results_csv(rows: &[ResultRow]) -> String {
    // The grid keys, in order of first appearance.
    let mut keys: Vec<String> = Vec::new();
    for row in rows {
        for key in row.params.as_object().into_iter().flat_map(|m| m.keys()) {
            if !keys.contains(key) {
                keys.push(key.clone());
            }
        }
    }
    let mut out = String::new();
    let header: Vec<&str> = ["job_id", "ordinal"]
        .into_iter()
        .chain(keys.iter().map(String::as_str))
        .chain(RESULT_COLUMNS)
        .collect();
    push_record(&mut out, header.iter().map(|s| field(s)));
    for row in rows {
        let float = |v: Option<f64>| v.map(json_number).unwrap_or_default();
        let int = |v: Option<i64>| v.map(|v| v.to_string()).unwrap_or_default();
        let mut record = vec![row.job_id.to_string(), row.ordinal.to_string()];
        record.extend(
            keys.iter()
                .map(|k| row.params.get(k).map(param).unwrap_or_default()),
        );
        record.extend([
            row.status.as_str().to_string(),
            float(row.l_error),
            float(row.m_error),
            float(row.wall_s),
            int(row.steps),
            int(row.particles),
            float(row.dx_run),
            float(row.cfl_run),
            row.attempt.to_string(),
            row.reused.to_string(),
            int(row.reused_from),
            float(row.shift),
            row.reason.clone().unwrap_or_default(),
            int(row.steps_done),
        ]);
        push_record(&mut out, record.iter().map(|s| field(s)));
    }
    out
}

/// A number as serde_json writes it (`0.04`, `1e-7`), so CSV and JSON agree.
fn json_number(v: f64) -> String {
    serde_json::Number::from_f64(v).map_or_else(String::new, |n| n.to_string())
}

/// A grid value: strings bare, anything else as JSON.
fn param(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Null => String::new(),
        other => other.to_string(),
    }
}

/// RFC 4180 quoting: fields with a comma, quote or line break are quoted, quotes doubled.
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn push_record(out: &mut String, fields: impl Iterator<Item = String>) {
    let line: Vec<String> = fields.collect();
    out.push_str(&line.join(","));
    out.push_str("\r\n");
}

#[cfg(test)]
mod tests {
    use super::*;
    use cspm_queue::JobStatus;
    use serde_json::json;

    fn row(job_id: i64, params: Value, l: Option<f64>) -> ResultRow {
        ResultRow {
            job_id,
            ordinal: job_id - 1,
            params,
            status: if l.is_some() {
                JobStatus::Succeeded
            } else {
                JobStatus::Diverged
            },
            l_error: l,
            m_error: l.map(|l| l * 10.0),
            wall_s: Some(0.5),
            steps: Some(100),
            steps_done: Some(100),
            particles: Some(2001),
            dx_run: Some(0.1).filter(|_| l.is_some()).or(Some(1e-7)),
            cfl_run: Some(0.1),
            probes: None,
            shift: None,
            samples: None,
            chain: None,
            attempt: 1,
            reused: false,
            reused_from: None,
            reason: None,
        }
    }

    #[test]
    fn header_then_one_row_per_point() {
        let mut ok = row(1, json!({"dx": 0.1, "method": "cspm"}), Some(0.0207));
        ok.shift = Some(-0.0125);
        let mut blew_up = row(2, json!({"dx": 1e-7, "method": "a,\"b\""}), None);
        blew_up.reason = Some("the pressure grew by 1e3, past the bound".into());
        let text = results_csv(&[ok, blew_up]);
        let lines: Vec<&str> = text.split("\r\n").collect();
        assert_eq!(
            lines[0],
            "job_id,ordinal,dx,method,status,l_error,m_error,wall_s,steps,particles,dx_run,cfl_run,attempt,reused,reused_from,shift,reason,steps_done"
        );
        assert_eq!(
            lines[1],
            "1,0,0.1,cspm,succeeded,0.0207,0.207,0.5,100,2001,0.1,0.1,1,false,,-0.0125,,100"
        );
        assert_eq!(
            lines[2],
            "2,1,1e-7,\"a,\"\"b\"\"\",diverged,,,0.5,100,2001,1e-7,0.1,1,false,,,\"the pressure grew by 1e3, past the bound\",100"
        );
        assert_eq!(lines[3], "");
        assert_eq!(lines.len(), 4);
    }

    #[test]
    fn the_convergence_table_has_one_row_per_group_with_its_orders() {
        // E = dx^2 exactly on three spacings: order 2 with a zero-width interval.
        let rows: Vec<ResultRow> = [0.1, 0.05, 0.025]
            .iter()
            .enumerate()
            .map(|(i, &dx)| {
                let mut r = row(
                    i as i64 + 1,
                    json!({"dx": dx, "method": "cspm"}),
                    Some(dx * dx),
                );
                r.dx_run = Some(dx);
                r
            })
            .collect();
        let groups = cspm_study::convergence_of(&rows);
        let text = convergence_csv(&groups, &[]);
        let lines: Vec<&str> = text.split("\r\n").collect();
        assert_eq!(
            lines[0],
            format!("method,{}", CONVERGENCE_COLUMNS.join(","))
        );
        let cells: Vec<&str> = lines[1].split(',').collect();
        assert_eq!(&cells[..3], &["cspm", "3", "0"]);
        for c in [3, 4, 5, 6] {
            let v: f64 = cells[c].parse().unwrap();
            assert!(
                (v - 2.0).abs() < 1e-9,
                "column {}: {v}",
                CONVERGENCE_COLUMNS[c - 1]
            );
        }
        let header: Vec<&str> = lines[0].split(',').collect();
        let at = |name: &str| header.iter().position(|h| *h == name).unwrap();
        // The columns after the verdict: a reason (quoted, it has commas), no
        // exclusions, no probes and no space-time set here.
        assert!(lines[1].contains("agree within"), "{}", lines[1]);
        let tail: Vec<&str> = lines[1].rsplitn(12, ',').collect();
        assert_eq!(tail.len(), 12, "{}", lines[1]);
        assert!(tail[..11].iter().all(|c| c.is_empty()), "{}", lines[1]);
        assert_eq!(header.len() - at("excluded_reasons"), 11);
        assert_eq!(lines.len(), 3);
    }
}
