//! The manifest of a merge (`store::merge`): the first shard's, with the
//! counts and times summed over the shards and each shard's checks side by
//! side.

use std::path::PathBuf;

use crate::store::manifest::Manifest;
use crate::store::shard::Shard;

/// The manifest of a merge: the first shard's, with the counts and times
/// summed over the shards, each shard's checks side by side (one verdict for
/// the plots) and which engine computed which ids.
pub(super) fn merged_manifest(
    manifests: &[Manifest],
    found: &[(Shard, PathBuf)],
    total: usize,
) -> Manifest {
    let sum = |f: fn(&Manifest) -> f64| manifests.iter().map(f).sum::<f64>();
    let mut m = manifests[0].clone();
    m.shard = None;
    // the largest of the shards' processes
    m.peak_memory_bytes = manifests.iter().filter_map(|m| m.peak_memory_bytes).max();
    m.chunk = manifests.iter().filter_map(|m| m.chunk).max();
    m.command = "merge".into();
    m.instances = total;
    m.instance_steps = sum(|m| m.instance_steps as f64) as u64;
    m.diverged = manifests.iter().map(|m| m.diverged).sum();
    m.fallen = manifests.iter().map(|m| m.fallen).sum();
    m.wall_s = sum(|m| m.wall_s);
    m.step_check = merged_step_check(manifests, found);
    let dts: Vec<Option<f64>> = manifests.iter().map(|m| m.dt).collect();
    if dts.iter().any(|d| *d != dts[0]) {
        m.dt = None;
        m.dt_per_shard = Some(dts);
    }
    m.verify = manifests
        .iter()
        .map(|m| m.verify.clone())
        .collect::<Vec<_>>()
        .into();
    // the refinement's tallies (sim.dt = "auto") summed, else side by side
    let tallies: Option<Vec<crate::sweep::tally::Tally>> = manifests
        .iter()
        .map(|m| serde_json::from_value(m.dt_auto.clone()).ok())
        .collect();
    m.dt_auto = match tallies
        .as_deref()
        .and_then(crate::sweep::tally::Tally::merged)
    {
        Some(t) => serde_json::to_value(t).unwrap_or_default(),
        None => manifests
            .iter()
            .map(|m| m.dt_auto.clone())
            .collect::<Vec<_>>()
            .into(),
    };
    m.warnings = manifests.iter().flat_map(|m| m.warnings.clone()).collect();
    // the work done (after resumes, only what each last process ran)
    m.instance_steps_run = sum(|m| m.instance_steps_run as f64) as u64;
    m.instance_steps_per_s = m.instance_steps_run as f64 / m.wall_s.max(1e-9);
    m.segments = manifests.iter().flat_map(|m| m.segments.clone()).collect();
    m.start = manifests
        .iter()
        .map(|m| m.start.clone())
        .min()
        .unwrap_or_default();
    m.end = manifests
        .iter()
        .map(|m| m.end.clone())
        .max()
        .unwrap_or_default();
    m.merged_from = found.iter().map(|(s, _)| s.dir_name()).collect();
    m.backends = manifests.iter().map(|m| m.backend.clone()).collect();
    m.files = vec!["results.csv".into(), "manifest.json".into()];
    m.notes = Vec::new();
    m
}

/// The shards' step checks in a merged manifest: one verdict (which names
/// the shards that ran no check: `--no-step-check`) and each shard's check
/// (`Manifest::bounded_text` leaves their per-sample detail out where a
/// merge of very many shards would exceed what hexsweep reads). Null when
/// no shard ran one.
fn merged_step_check(manifests: &[Manifest], found: &[(Shard, PathBuf)]) -> serde_json::Value {
    let named: Vec<(String, &serde_json::Value)> = found
        .iter()
        .zip(manifests)
        .map(|((s, _), m)| (s.dir_name(), &m.step_check))
        .collect();
    let Some(verdict) = crate::store::step_record::merged_verdict(&named) else {
        return serde_json::Value::Null;
    };
    let per_shard: Vec<serde_json::Value> =
        manifests.iter().map(|m| m.step_check.clone()).collect();
    let not_run: Vec<String> = named
        .iter()
        .filter(|(_, c)| c.is_null())
        .map(|(n, _)| n.clone())
        .collect();
    serde_json::json!({
        "verdict": verdict,
        "per_shard": per_shard,
        "not_run_on": not_run,
    })
}
