//! Unit tests of the WGSL kernel wrapper: naga validation of every WGSL file,
//! the host/WGSL struct layouts, the workgroup size.

use super::*;
use crate::backend::gpu::layout::{host_members, params_host_members, WgslType};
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

/// The WGSL spelling of a naga type.
fn naga_type(m: &naga::Module, h: naga::Handle<naga::Type>) -> String {
    use naga::{ArraySize, ScalarKind, TypeInner};
    match &m.types[h].inner {
        TypeInner::Scalar(s) => match (s.kind, s.width) {
            (ScalarKind::Float, 4) => "f32".into(),
            (ScalarKind::Float, 8) => "f64".into(),
            (ScalarKind::Uint, 4) => "u32".into(),
            (ScalarKind::Sint, 4) => "i32".into(),
            other => format!("{other:?}"),
        },
        TypeInner::Array {
            base,
            size: ArraySize::Constant(n),
            ..
        } => format!("array<{}, {n}>", naga_type(m, *base)),
        other => format!("{other:?}"),
    }
}

/// The size and members (name, offset, WGSL type) naga gives a WGSL struct.
fn naga_struct(m: &naga::Module, name: &str) -> (u32, Vec<(String, usize, String)>) {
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
                        .map(|mb| {
                            (
                                mb.name.clone().unwrap_or_default(),
                                mb.offset as usize,
                                naga_type(m, mb.ty),
                            )
                        })
                        .collect(),
                );
            }
        }
    }
    panic!("no struct {name}");
}

/// Every member of every mirrored struct: name, offset and type, in order,
/// and the struct's size.
fn check_layout<R: Real + WgslType>(precision: Precision) {
    use std::mem::size_of;
    let m = module(precision);
    let check = |name: &str, size: usize, host: Vec<(String, usize, String)>| {
        let (span, naga) = naga_struct(&m, name);
        assert_eq!(span as usize, size, "{precision:?}: size of {name}");
        assert_eq!(
            naga.len(),
            host.len(),
            "{precision:?}: members of {name}: WGSL {naga:?}, host {host:?}"
        );
        for (w, h) in naga.iter().zip(&host) {
            assert_eq!(w, h, "{precision:?}: {name} member (name, offset, type)");
        }
    };
    check(
        "Params",
        size_of::<GpuParams<R>>(),
        params_host_members::<R>(),
    );
    check(
        "State",
        size_of::<GpuState<R>>(),
        host_members!(GpuState<R> {
            q, q_lo, v, v_lo, touch, touch_s
        }),
    );
    check(
        "Acc",
        size_of::<GpuAcc<R>>(),
        host_members!(GpuAcc<R> {
            sum, lo, tau_peak, min_clear, tau_inner, tau_edge
        }),
    );
    check(
        "Control",
        size_of::<GpuControl>(),
        host_members!(GpuControl {
            n_warm,
            n_total,
            k,
            status,
            stop_step,
            contact,
            touchdown,
            first_contact,
            n_edge
        }),
    );
    check(
        "Globals",
        size_of::<GpuGlobals>(),
        host_members!(GpuGlobals {
            n_inst,
            steps,
            pad,
            one
        }),
    );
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
