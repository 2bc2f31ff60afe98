//! `hexsweep info`: the GPU adapters wgpu finds.

use std::io::Write;

pub fn print_adapters(json: bool) {
    let adapters = hexsweep::backend::gpu::list_adapters();
    let mut out = std::io::stdout().lock();
    if json {
        let _ = writeln!(
            out,
            "{}",
            serde_json::to_string_pretty(&adapters).unwrap_or_default()
        );
        return;
    }
    if adapters.is_empty() {
        let _ = writeln!(out, "no GPU adapter found (the cpu backend still works)");
        return;
    }
    for a in &adapters {
        let _ = writeln!(
            out,
            "[{}] {} ({}, {}), driver {} {}\n    SHADER_F64: {}  max_storage_buffer_binding_size: {}  \
             max_buffer_size: {}  max_compute_workgroups_per_dimension: {}  \
             max_compute_invocations_per_workgroup: {}",
            a.index,
            a.name,
            a.backend,
            a.device_type,
            a.driver,
            a.driver_info,
            if a.shader_f64 { "yes" } else { "no" },
            a.max_storage_buffer_binding_size,
            a.max_buffer_size,
            a.max_compute_workgroups_per_dimension,
            a.max_compute_invocations_per_workgroup
        );
    }
}
