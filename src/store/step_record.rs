//! The step check (`sweep::step_check`) as manifests record it beyond a
//! single run's: a check without its per-sample detail (a merge of very
//! many shards, `Manifest::bounded_text`) and the merged verdict.

/// A check (`StepCheck::to_json`) without its per-sample detail: its
/// verdict, figures and counts (a shard's manifest.json keeps the rest).
pub(crate) fn summary_json(check: &serde_json::Value) -> serde_json::Value {
    let mut v = check.clone();
    if let Some(o) = v.as_object_mut() {
        if !o.contains_key("non_convergent_count") {
            let c = o
                .get("non_convergent")
                .and_then(|p| p.as_array())
                .map_or(0, |p| p.len());
            o.insert("non_convergent_count".into(), c.into());
        }
        if !o.contains_key("samples") {
            let c = o
                .get("ids")
                .and_then(|p| p.as_array())
                .map_or(0, |p| p.len());
            o.insert("samples".into(), c.into());
        }
        for k in ["ids", "non_convergent", "status_changed_ids"] {
            o.remove(k);
        }
        if let Some(indices) = o.get_mut("indices").and_then(|i| i.as_array_mut()) {
            for i in indices.iter_mut().filter_map(|i| i.as_object_mut()) {
                i.remove("estimates");
            }
        }
    }
    v
}

/// The merged verdict of shards' checks (`None` for a shard that ran
/// none: `--no-step-check`, or `sim.dt = "auto"`): converged, how many
/// did not converge, and which shards ran no check, never counted as
/// not converged. `None` when no shard ran one.
pub(crate) fn merged_verdict(checks: &[(String, &serde_json::Value)]) -> Option<String> {
    let ran: Vec<&serde_json::Value> = checks
        .iter()
        .map(|(_, c)| *c)
        .filter(|c| !c.is_null())
        .collect();
    if ran.is_empty() {
        return None;
    }
    let bad = ran
        .iter()
        .filter(|c| c.get("converged").and_then(|v| v.as_bool()) != Some(true))
        .count();
    let mut s = if ran.len() == checks.len() {
        format!("step check ({} shards): ", checks.len())
    } else {
        format!("step check ({} of {} shards): ", ran.len(), checks.len())
    };
    if bad == 0 {
        s.push_str("converged");
    } else {
        s.push_str(&format!("{bad} not converged (see manifest.json)"));
    }
    let none: Vec<&str> = checks
        .iter()
        .filter(|(_, c)| c.is_null())
        .map(|(name, _)| name.as_str())
        .collect();
    if !none.is_empty() {
        s.push_str(&format!("; not run on {}", none.join(", ")));
    }
    Some(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_merged_verdict_names_the_shards_that_ran_no_check() {
        let good = serde_json::json!({ "converged": true });
        let bad = serde_json::json!({ "converged": false });
        let none = serde_json::Value::Null;
        let v = |c: &[(&str, &serde_json::Value)]| {
            let named: Vec<(String, &serde_json::Value)> =
                c.iter().map(|(n, c)| (n.to_string(), *c)).collect();
            merged_verdict(&named)
        };
        assert_eq!(
            v(&[("shard-0-of-2", &good), ("shard-1-of-2", &none)]).unwrap(),
            "step check (1 of 2 shards): converged; not run on shard-1-of-2"
        );
        assert_eq!(
            v(&[("shard-0-of-2", &bad), ("shard-1-of-2", &good)]).unwrap(),
            "step check (2 shards): 1 not converged (see manifest.json)"
        );
        assert_eq!(v(&[("shard-0-of-2", &none), ("shard-1-of-2", &none)]), None);
        let s = summary_json(&serde_json::json!({
            "ids": [1, 2], "non_convergent": [{"id": 1, "index": "E_av"}],
            "indices": [{"index": "E_av", "estimates": [0.1, null], "max": 0.1}],
            "converged": false
        }));
        assert_eq!(s["samples"], 2);
        assert_eq!(s["non_convergent_count"], 1);
        assert!(s.get("ids").is_none() && s["indices"][0].get("estimates").is_none());
        assert_eq!(s["indices"][0]["max"], 0.1);
    }
}
