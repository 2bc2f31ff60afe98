//! The integration tests, one binary (as ripgrep's `tests/tests.rs`): each
//! module below was a test binary of its own, and each linked wgpu, plotters
//! and nalgebra; one link instead of fifteen is most of a cold test build.
//! Run one module with `cargo test --test tests MODULE::`.

#[path = "suite/animate_cli.rs"]
mod animate_cli;
#[path = "suite/architecture.rs"]
mod architecture;
#[path = "suite/cli_conventions.rs"]
mod cli_conventions;
#[path = "suite/cli_simulate.rs"]
mod cli_simulate;
#[path = "suite/common/mod.rs"]
mod common;
#[path = "suite/conformance.rs"]
mod conformance;
#[path = "suite/cpu_backend.rs"]
mod cpu_backend;
#[path = "suite/docs_tables.rs"]
mod docs_tables;
#[path = "suite/feedback_cli.rs"]
mod feedback_cli;
#[path = "suite/fuzz_parsers.rs"]
mod fuzz_parsers;
#[path = "suite/gpu.rs"]
mod gpu;
#[path = "suite/integrity_cli.rs"]
mod integrity_cli;
#[path = "suite/memory_cli.rs"]
mod memory_cli;
#[path = "suite/nothing_lost.rs"]
mod nothing_lost;
#[path = "suite/parquet_cli.rs"]
mod parquet_cli;
#[path = "suite/reference_model.rs"]
mod reference_model;
#[path = "suite/refinement.rs"]
mod refinement;
#[path = "suite/robustness_cli.rs"]
mod robustness_cli;
#[path = "suite/round_three.rs"]
mod round_three;
#[path = "suite/round_three_outputs.rs"]
mod round_three_outputs;
#[path = "suite/round_three_store.rs"]
mod round_three_store;
#[path = "suite/serve_browser.rs"]
mod serve_browser;
#[path = "suite/serve_browser_live.rs"]
mod serve_browser_live;
#[path = "suite/serve_cli.rs"]
mod serve_cli;
#[path = "suite/serve_live.rs"]
mod serve_live;
#[path = "suite/step_check.rs"]
mod step_check;
#[path = "suite/step_policy.rs"]
mod step_policy;
#[path = "suite/sweep_cli.rs"]
mod sweep_cli;
