//! Unit tests of the WGSL kernel wrapper: naga validation of every WGSL file,
//! the host/WGSL struct layouts, the workgroup size.

use super::*;
use naga::valid::{Capabilities, ValidationFlags, Validator};

/// The kernel's source in `precision`, parsed (not validated).
fn module(precision: Precision) -> naga::Module {
    let src = source(precision);
    naga::front::wgsl::parse_str(&src)
        .unwrap_or_else(|e| panic!("{precision:?}: {}", e.emit_to_string(&src)))
}

/// Parses and validates WGSL `src` in `precision` (naga, every flag).
fn validate_source(src: &str, precision: Precision) -> naga::Module {
    let m = naga::front::wgsl::parse_str(src)
        .unwrap_or_else(|e| panic!("{precision:?}: {}", e.emit_to_string(src)));
    let caps = match precision {
        Precision::F32 => Capabilities::empty(),
        Precision::F64 => Capabilities::FLOAT64,
    };
    Validator::new(ValidationFlags::all(), caps)
        .validate(&m)
        .unwrap_or_else(|e| panic!("{precision:?}: {}", e.emit_to_string(src)));
    m
}

fn validate(precision: Precision) -> naga::Module {
    validate_source(&source(precision), precision)
}

#[test]
fn trig_wgsl_validates_alone_in_both_precisions() {
    for precision in [Precision::F32, Precision::F64] {
        let m = validate_source(&format!("{}\n{}", prelude(precision), TRIG_WGSL), precision);
        assert!(m
            .functions
            .iter()
            .any(|(_, f)| f.name.as_deref() == Some("p_atan2")));
    }
}

#[test]
fn wgsl_validates_in_f32() {
    validate(Precision::F32);
}

#[test]
fn wgsl_validates_in_f64() {
    validate(Precision::F64);
}

#[test]
fn f64_variant_needs_the_float64_capability() {
    let m = module(Precision::F64);
    assert!(
        Validator::new(ValidationFlags::all(), Capabilities::empty())
            .validate(&m)
            .is_err()
    );
}

/// The size and member offsets naga gives each WGSL struct.
fn naga_struct(m: &naga::Module, name: &str) -> (u32, Vec<(String, u32)>) {
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(m.to_ctx()).expect("layout");
    for (h, ty) in m.types.iter() {
        if ty.name.as_deref() == Some(name) {
            if let naga::TypeInner::Struct { members, span } = &ty.inner {
                assert_eq!(layouter[h].size, *span);
                return (
                    *span,
                    members
                        .iter()
                        .map(|mb| (mb.name.clone().unwrap_or_default(), mb.offset))
                        .collect(),
                );
            }
        }
    }
    panic!("no struct {name}");
}

fn check_layout<R: Real>(precision: Precision) {
    use std::mem::{offset_of, size_of};
    let m = module(precision);
    let off = |v: &[(String, u32)], f: &str| -> usize {
        v.iter()
            .find(|(n, _)| n == f)
            .map(|(_, o)| *o as usize)
            .unwrap_or_else(|| panic!("no member {f}"))
    };
    let (span, mb) = naga_struct(&m, "Params");
    assert_eq!(span as usize, size_of::<GpuParams<R>>());
    assert_eq!(mb.len(), 35);
    // every scalar member back to back, in the host's field order
    for (n, (_, o)) in mb.iter().enumerate() {
        assert_eq!(*o as usize, n * size_of::<R>());
    }
    assert_eq!(off(&mb, "r0"), offset_of!(GpuParams<R>, r0));
    assert_eq!(off(&mb, "dt"), offset_of!(GpuParams<R>, dt));
    assert_eq!(off(&mb, "profile"), offset_of!(GpuParams<R>, profile));
    assert_eq!(off(&mb, "phase"), offset_of!(GpuParams<R>, phase));
    let (span, mb) = naga_struct(&m, "State");
    assert_eq!(span as usize, size_of::<GpuState<R>>());
    for f in ["q", "q_lo", "v", "v_lo", "touch"] {
        let rust = match f {
            "q" => offset_of!(GpuState<R>, q),
            "q_lo" => offset_of!(GpuState<R>, q_lo),
            "v" => offset_of!(GpuState<R>, v),
            "v_lo" => offset_of!(GpuState<R>, v_lo),
            _ => offset_of!(GpuState<R>, touch),
        };
        assert_eq!(off(&mb, f), rust, "State.{f}");
    }
    let (span, mb) = naga_struct(&m, "Acc");
    assert_eq!(span as usize, size_of::<GpuAcc<R>>());
    assert_eq!(off(&mb, "lo"), offset_of!(GpuAcc<R>, lo));
    assert_eq!(off(&mb, "tau_peak"), offset_of!(GpuAcc<R>, tau_peak));
    assert_eq!(off(&mb, "min_clear"), offset_of!(GpuAcc<R>, min_clear));
    let (span, mb) = naga_struct(&m, "Control");
    assert_eq!(span as usize, size_of::<GpuControl>());
    assert_eq!(off(&mb, "k"), offset_of!(GpuControl, k));
    assert_eq!(off(&mb, "status"), offset_of!(GpuControl, status));
    assert_eq!(off(&mb, "stop_step"), offset_of!(GpuControl, stop_step));
    assert_eq!(off(&mb, "touchdown"), offset_of!(GpuControl, touchdown));
    let (span, mb) = naga_struct(&m, "Globals");
    assert_eq!(span as usize, size_of::<GpuGlobals>());
    assert_eq!(off(&mb, "steps"), offset_of!(GpuGlobals, steps));
    assert_eq!(off(&mb, "one"), offset_of!(GpuGlobals, one));
}

#[test]
fn workgroup_size_matches_the_shader() {
    for precision in [Precision::F32, Precision::F64] {
        let m = module(precision);
        let size = |name: &str| {
            m.entry_points
                .iter()
                .find(|e| e.name == name)
                .unwrap_or_else(|| panic!("no entry point {name}"))
                .workgroup_size
        };
        assert_eq!(
            size("step_chunk"),
            [WORKGROUP_SIZE as u32, 1, 1],
            "{precision:?}"
        );
        assert_eq!(size("probe_sum"), [1, 1, 1], "{precision:?}");
    }
}

#[test]
fn host_structs_match_naga_layout_f32() {
    check_layout::<f32>(Precision::F32);
}

#[test]
fn host_structs_match_naga_layout_f64() {
    check_layout::<f64>(Precision::F64);
}
