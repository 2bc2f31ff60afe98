//! The `hexsweep` command line.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;

mod cli;

use cli::{Cli, Command};

/// Exit status (see `EXIT_CODES`): 0 ok, 1 runtime failure, 2 bad input,
/// 3 integrity refusal, 130 interrupted.
fn main() -> ExitCode {
    // Mesa's drivers print a notice when XDG_RUNTIME_DIR is unset: give the
    // process a private one
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let d = std::env::temp_dir().join(format!("hexsweep-runtime-{}", std::process::id()));
        if std::fs::create_dir_all(&d).is_ok() {
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                let _ = std::fs::set_permissions(&d, std::fs::Permissions::from_mode(0o700));
            }
            // set before any other thread is started
            std::env::set_var("XDG_RUNTIME_DIR", &d);
        }
    }
    let cli = Cli::parse();
    let outcome = run(cli);
    if let Some(d) = std::env::var_os("XDG_RUNTIME_DIR") {
        let d = PathBuf::from(d);
        if d.file_name().is_some_and(|n| {
            n.to_string_lossy() == format!("hexsweep-runtime-{}", std::process::id())
        }) {
            let _ = std::fs::remove_dir_all(&d);
        }
    }
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if let hexsweep::Error::Interrupted { .. } = e {
                eprintln!("{}", e.render(&cli::words::CliWords));
            } else {
                eprintln!("error: {}", cli::words::error_line(&e));
            }
            ExitCode::from(e.exit_code())
        }
    }
}

fn run(cli: Cli) -> cli::Result {
    hexsweep::report::plot::set_formats(cli.format);
    match cli.command {
        Command::Simulate(args) => cli::simulate::cmd_simulate(args),
        Command::Bench {
            backends,
            instances,
            steps,
            dt,
            repeats,
            json,
            engine,
        } => cli::bench::bench(
            backends,
            instances,
            steps,
            dt,
            repeats as usize,
            json,
            &engine,
        ),
        Command::Info { json } => {
            cli::info::print_adapters(json);
            Ok(())
        }
        Command::Sweep(args) => cli::sweep::cmd_sweep(args),
        Command::Figures(args) => cli::figures::cmd_figures(args),
        Command::Animate(args) => cli::animate::cmd_animate(args.into(), false),
        Command::Tune(args) => cli::tune::cmd_tune(args),
        Command::Merge {
            dir,
            allow_mixed,
            output_format,
        } => cli::merge::cmd_merge(dir, allow_mixed, output_format),
        Command::Plot {
            dir,
            map,
            fix,
            out,
            force,
        } => cli::plot::cmd_plot(dir, map, fix, out, force),
        Command::Serve {
            dir,
            port,
            host,
            open,
            bin_above,
        } => {
            let host = host.unwrap_or(std::net::IpAddr::from([127, 0, 0, 1]));
            let opts = hexsweep::serve::Options {
                host,
                port,
                bin_above,
                ..hexsweep::serve::Options::new(dir)
            };
            cli::serve::cmd_serve(opts, open)
        }
    }
}
