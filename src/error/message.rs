//! A message in no front end's words: its own text, and the things each
//! front end names in its own (an argument such as the remedy of resuming
//! or replacing a run, an instance of a run).
//!
//! The library never spells a command-line flag: a message that names one,
//! such as how to go on from an interrupted run, holds an `Arg`
//! (`Arg::Resume`), and the front end that shows the message renders it
//! (`Words`): the command line as `--resume`, Python as `resume=True`. The
//! library's own `Display` uses `Plain`, its neutral words.

use std::fmt;

/// An argument that a front end takes from its user and a message names:
/// a remedy (resume, replace, allow mixed engines), or where a value came
/// from (an override, a points file). The command line spells each as a
/// flag, Python as a parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Arg {
    /// Continue an interrupted run (the command line's `resume`).
    Resume,
    /// Replace an earlier run or figures.
    Force,
    /// Merge or resume over chunks computed on different engines.
    AllowMixed,
    /// A `KEY=VALUE` override of the config.
    Set,
    /// A CSV of points to run instead of the `[sweep]` table.
    Points,
    /// The engine to run on.
    Backend,
    /// The engine's floating-point precision.
    Precision,
    /// The instances per durable chunk.
    Chunk,
    /// The CPU threads.
    Threads,
    /// The shard `K/N` of a sweep to compute.
    Shard,
    /// The number of shards.
    Shards,
    /// The output folder.
    Out,
    /// The axis values fixed for the plots.
    Fix,
    /// The axes of the plots' maps.
    Map,
    /// The two indices of the Pareto figure.
    Pareto,
    /// The key and values an animation compares.
    Compare,
    /// An animation's still frames.
    Frames,
    /// The row of a sweep folder to animate.
    Id,
    /// An animation's frames per second.
    Fps,
    /// An animation's speed-up.
    Speed,
    /// The leg an animation follows.
    Leg,
    /// The start of an animation's window.
    From,
    /// The end of an animation's window.
    To,
    /// The step of the figures' own sweeps.
    SweepDt,
    /// The format of the results table (`csv`, `parquet`).
    OutputFormat,
}

impl Arg {
    /// Every argument, for the front ends' tests of their renderings.
    pub const ALL: [Arg; 25] = [
        Arg::Resume,
        Arg::Force,
        Arg::AllowMixed,
        Arg::Set,
        Arg::Points,
        Arg::Backend,
        Arg::Precision,
        Arg::Chunk,
        Arg::Threads,
        Arg::Shard,
        Arg::Shards,
        Arg::Out,
        Arg::Fix,
        Arg::Map,
        Arg::Pareto,
        Arg::Compare,
        Arg::Frames,
        Arg::Id,
        Arg::Fps,
        Arg::Speed,
        Arg::Leg,
        Arg::From,
        Arg::To,
        Arg::SweepDt,
        Arg::OutputFormat,
    ];

    /// The argument's neutral name, in lower case with hyphens
    /// (`allow-mixed`): the library's own words (`Plain`).
    pub fn name(self) -> &'static str {
        match self {
            Arg::Resume => "resume",
            Arg::Force => "force",
            Arg::AllowMixed => "allow-mixed",
            Arg::Set => "set",
            Arg::Points => "points",
            Arg::Backend => "backend",
            Arg::Precision => "precision",
            Arg::Chunk => "chunk",
            Arg::Threads => "threads",
            Arg::Shard => "shard",
            Arg::Shards => "shards",
            Arg::Out => "out",
            Arg::Fix => "fix",
            Arg::Map => "map",
            Arg::Pareto => "pareto",
            Arg::Compare => "compare",
            Arg::Frames => "frames",
            Arg::Id => "id",
            Arg::Fps => "fps",
            Arg::Speed => "speed",
            Arg::Leg => "leg",
            Arg::From => "from",
            Arg::To => "to",
            Arg::SweepDt => "sweep-dt",
            Arg::OutputFormat => "output-format",
        }
    }
}

/// A piece of a message.
#[derive(Clone, Debug, PartialEq)]
pub enum Part {
    /// The message's own words.
    Words(String),
    /// An argument, as given or turned on (the command line's `--resume`,
    /// Python's `resume=True`).
    Arg(Arg),
    /// An argument with a value (`--precision f64`, `precision="f64"`);
    /// the value may be a placeholder, such as `K/N`.
    ArgValue(Arg, String),
    /// The instance at this position of a run: an instance id on the
    /// command line, a row in Python.
    Instance(usize),
}

impl From<&str> for Part {
    fn from(s: &str) -> Self {
        Part::Words(s.to_string())
    }
}

impl From<String> for Part {
    fn from(s: String) -> Self {
        Part::Words(s)
    }
}

impl From<Arg> for Part {
    fn from(a: Arg) -> Self {
        Part::Arg(a)
    }
}

impl From<(Arg, &str)> for Part {
    fn from((a, v): (Arg, &str)) -> Self {
        Part::ArgValue(a, v.to_string())
    }
}

/// How a front end names the parts of a message that are not words.
pub trait Words {
    /// An argument, as given or turned on.
    fn arg(&self, a: Arg) -> String;
    /// An argument with a value (or a placeholder for one).
    fn arg_value(&self, a: Arg, value: &str) -> String;
    /// The instance at position `i` of a run.
    fn instance(&self, i: usize) -> String;
}

/// The library's own words, as its `Display` shows a message: an argument
/// by its name in backquotes (`` `resume` ``).
pub struct Plain;

impl Words for Plain {
    fn arg(&self, a: Arg) -> String {
        format!("`{}`", a.name())
    }
    fn arg_value(&self, a: Arg, value: &str) -> String {
        format!("`{}` {value}", a.name())
    }
    fn instance(&self, i: usize) -> String {
        format!("instance {i}")
    }
}

/// A message: words and the parts each front end names in its own.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Text(Vec<Part>);

impl Text {
    /// The message of these parts.
    pub fn from_parts(parts: Vec<Part>) -> Self {
        Text(parts)
    }

    /// The message with `part` added at its end.
    pub fn then(mut self, part: impl Into<Part>) -> Self {
        self.0.push(part.into());
        self
    }

    /// The message with `other`'s parts added at its end.
    pub fn append(mut self, other: Text) -> Self {
        self.0.extend(other.0);
        self
    }

    /// The message's parts.
    pub fn parts(&self) -> &[Part] {
        &self.0
    }

    /// Whether the message names an argument (its `Arg` or `ArgValue`).
    pub fn names(&self, a: Arg) -> bool {
        self.0
            .iter()
            .any(|p| matches!(p, Part::Arg(b) | Part::ArgValue(b, _) if *b == a))
    }

    /// The message in a front end's words.
    pub fn render(&self, w: &dyn Words) -> String {
        let mut s = String::new();
        for p in &self.0 {
            match p {
                Part::Words(t) => s.push_str(t),
                Part::Arg(a) => s.push_str(&w.arg(*a)),
                Part::ArgValue(a, v) => s.push_str(&w.arg_value(*a, v)),
                Part::Instance(i) => s.push_str(&w.instance(*i)),
            }
        }
        s
    }
}

impl From<&str> for Text {
    fn from(s: &str) -> Self {
        Text(vec![s.into()])
    }
}

impl From<String> for Text {
    fn from(s: String) -> Self {
        Text(vec![s.into()])
    }
}

impl From<&String> for Text {
    fn from(s: &String) -> Self {
        Text(vec![s.as_str().into()])
    }
}

impl From<Arg> for Text {
    fn from(a: Arg) -> Self {
        Text(vec![a.into()])
    }
}

impl fmt::Display for Text {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.render(&Plain))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_message_renders_its_arguments_in_the_words_given() {
        struct Shout;
        impl Words for Shout {
            fn arg(&self, a: Arg) -> String {
                a.name().to_uppercase()
            }
            fn arg_value(&self, a: Arg, value: &str) -> String {
                format!("{}<{value}>", a.name().to_uppercase())
            }
            fn instance(&self, i: usize) -> String {
                format!("#{i}")
            }
        }
        let t = crate::error::text!("continue with ", Arg::Resume, " or ", (Arg::Shard, "K/N"))
            .then(" at ")
            .then(Part::Instance(3));
        assert_eq!(t.render(&Shout), "continue with RESUME or SHARD<K/N> at #3");
        assert_eq!(
            t.to_string(),
            "continue with `resume` or `shard` K/N at instance 3"
        );
        assert!(t.names(Arg::Shard) && t.names(Arg::Resume) && !t.names(Arg::Force));
        let names: std::collections::BTreeSet<&str> = Arg::ALL.iter().map(|a| a.name()).collect();
        assert_eq!(names.len(), Arg::ALL.len(), "every argument once");
        assert!(names.iter().all(|n| !n.starts_with('-')));
    }
}
