//! The command line's words for what the library's messages name: each
//! argument (`hexsweep::Arg`) as its flag, an instance by its id.

use hexsweep::{Arg, Words};

/// The command line's words: `Arg::Resume` is `--resume`.
pub struct CliWords;

/// The flag of an argument.
pub fn flag(a: Arg) -> &'static str {
    match a {
        Arg::Resume => "--resume",
        Arg::Force => "--force",
        Arg::AllowMixed => "--allow-mixed",
        Arg::Set => "--set",
        Arg::Points => "--points",
        Arg::Backend => "--backend",
        Arg::Precision => "--precision",
        Arg::Chunk => "--chunk",
        Arg::Threads => "--threads",
        Arg::Shard => "--shard",
        Arg::Shards => "--shards",
        Arg::Out => "--out",
        Arg::Fix => "--fix",
        Arg::Map => "--map",
        Arg::Pareto => "--pareto",
        Arg::Compare => "--compare",
        Arg::Frames => "--frames",
        Arg::Id => "--id",
        Arg::Fps => "--fps",
        Arg::Speed => "--speed",
        Arg::Leg => "--leg",
        Arg::From => "--from",
        Arg::To => "--to",
        Arg::SweepDt => "--sweep-dt",
        Arg::OutputFormat => "--output-format",
    }
}

impl Words for CliWords {
    fn arg(&self, a: Arg) -> String {
        flag(a).to_string()
    }
    fn arg_value(&self, a: Arg, value: &str) -> String {
        format!("{} {value}", flag(a))
    }
    fn instance(&self, i: usize) -> String {
        format!("instance {i}")
    }
}

/// A library error as the command line says it, on one line (after
/// `error: `).
pub fn error_line(e: &hexsweep::Error) -> String {
    hexsweep::one_line(&e.render(&CliWords))
}

/// The key list of `--help`, with how to give a key.
pub fn keys_help() -> String {
    format!(
        "Config keys (any may be given with --set KEY=VALUE):\n{}",
        hexsweep::model::keys::help_text()
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    /// Every long flag of every subcommand.
    fn all_flags() -> std::collections::BTreeSet<String> {
        let mut out = std::collections::BTreeSet::new();
        for sub in crate::cli::Cli::command().get_subcommands() {
            for a in sub.get_arguments() {
                if let Some(l) = a.get_long() {
                    out.insert(format!("--{l}"));
                }
            }
        }
        out
    }

    #[test]
    fn every_argument_renders_as_a_flag_the_command_line_has() {
        let flags = all_flags();
        for a in Arg::ALL {
            let f = CliWords.arg(a);
            assert!(
                flags.contains(&f),
                "{a:?} renders as {f}, not a flag: {flags:?}"
            );
            assert_eq!(f, format!("--{}", a.name()));
        }
        assert_eq!(CliWords.arg_value(Arg::Shard, "K/N"), "--shard K/N");
        assert_eq!(CliWords.instance(3), "instance 3");
    }

    #[test]
    fn errors_say_their_remedies_as_flags() {
        let e = hexsweep::Error::Interrupted {
            dir: "out".into(),
            done: 2,
            total: 5,
        };
        assert_eq!(
            e.render(&CliWords),
            "out: interrupted after 2 of 5 instances; continue with --resume"
        );
        let e = hexsweep::Error::input(
            "out",
            hexsweep::Text::from("holds an interrupted run (continue it with ")
                .then(Arg::Resume)
                .then(", or replace it with ")
                .then(Arg::Force)
                .then(")"),
        )
        .context("sweep failed");
        assert_eq!(
            error_line(&e),
            "sweep failed: out: holds an interrupted run (continue it with --resume, or replace it with --force)"
        );
        let k = hexsweep::ConfigError::key("c.toml", "control.kp", "x\ny", "bad").at(Arg::Set);
        assert_eq!(
            error_line(&k.into()),
            "--set: control.kp = x\\ny: bad",
            "one line"
        );
        assert!(keys_help().starts_with("Config keys (any may be given with --set KEY=VALUE):\n  "));
    }
}
