//! `hexsweep bench`: throughput of the backends on the paper's robot.

use super::shared::Result;
use hexsweep::backend::select::BackendChoice;
use hexsweep::error::ConfigError;

use super::shared::EngineArgs;

pub fn bench(
    choices: Vec<BackendChoice>,
    instances: Vec<u64>,
    steps: u64,
    dt: f64,
    repeats: usize,
    json: bool,
    engine: &EngineArgs,
) -> Result<()> {
    engine.check()?;
    if !(dt > 0.0 && dt <= 0.01) {
        return Err(
            ConfigError::key("--dt", "sim.dt", dt.to_string(), "must be in (0, 0.01]").into(),
        );
    }
    let sizes: Vec<usize> = if instances.is_empty() {
        hexsweep::backend::bench::DEFAULT_INSTANCES.to_vec()
    } else {
        instances.iter().map(|&n| n as usize).collect()
    };
    // every size checked before anything runs: a batch holds every instance
    // and its result at once (the sweep's memory check, exit 2)
    for &n in &sizes {
        if n > hexsweep::sweep::def::MAX_INSTANCES {
            return Err(ConfigError::key(
                "--instances",
                "instances",
                n,
                format!(
                    "more than {} instances",
                    hexsweep::sweep::def::MAX_INSTANCES
                ),
            )
            .into());
        }
        let memory = hexsweep::sweep::expand::MemoryUse {
            chunk: n,
            keep_results: true,
            ..hexsweep::sweep::expand::MemoryUse::new(n, 0, 0)
        };
        hexsweep::sweep::expand::check_memory(&memory, "--instances", "instances")?;
    }
    let explicit = !choices.is_empty();
    let choices = if explicit {
        choices
    } else {
        vec![BackendChoice::Cpu, BackendChoice::Gpu]
    };
    let opts = engine.options();
    if !json {
        println!(
            "{:<10} {:>9} {:>7} {:>14} {:>9}  adapter",
            "backend", "instances", "steps", "inst-steps/s", "wall s"
        );
    }
    for choice in choices {
        let backend = match super::shared::select_backend(choice, &opts) {
            Ok(b) => b,
            Err(e) if !explicit => {
                eprintln!(
                    "bench: skipping {choice:?}: {}",
                    e.render(&super::words::CliWords)
                );
                continue;
            }
            Err(e) => return Err(e),
        };
        let label = choice.name();
        for &n in &sizes {
            let m =
                hexsweep::backend::bench::measure(backend.as_ref(), label, n, steps, dt, repeats)?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string(&m)
                        .map_err(|e| hexsweep::Error::output("standard output", e))?
                );
            } else {
                println!(
                    "{:<10} {:>9} {:>7} {:>14.4e} {:>9.3}  {}",
                    m.backend, m.instances, m.steps, m.instance_steps_per_s, m.wall_s, m.adapter
                );
            }
        }
    }
    Ok(())
}
