//! One way to run the real binary (as ripgrep's `TestCommand`): a builder
//! of its arguments, environment, working folder and stdin, run with the
//! exit it must give.
//!
//! ```ignore
//! let o = sweep(&cfg, &out).backend("cpu").chunk(2).no_step_check().run();
//! let o = hexsweep("merge").arg(&out).env("HEXSWEEP_FAULT", "merge-manifest").output();
//! let o = hexsweep("plot").arg(&out).args(["--map", "control.kq"]).fails(2);
//! ```

use std::ffi::OsStr;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A run of the binary under construction: no scheduler variables, no
/// fault or pause hooks unless set, stdin empty unless given, run from the
/// repository root unless told otherwise.
pub struct TestCommand {
    cmd: Command,
    args: Vec<String>,
    stdin: Option<Vec<u8>>,
    limit: Option<Duration>,
}

/// The binary with its first argument (a command, or a flag like `--help`).
pub fn hexsweep(first: &str) -> TestCommand {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_hexsweep"));
    cmd.env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .env_remove("HEXSWEEP_FAULT")
        .env_remove("HEXSWEEP_PAUSE")
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdin(Stdio::null());
    TestCommand {
        cmd,
        args: Vec::new(),
        stdin: None,
        limit: None,
    }
    .arg(first)
}

/// `sweep CFG --out OUT`.
pub fn sweep(cfg: impl AsRef<OsStr>, out: impl AsRef<OsStr>) -> TestCommand {
    hexsweep("sweep").arg(cfg).out(out)
}

/// `sweep CFG --out OUT --backend B --chunk 2 --no-step-check`: a sweep cut
/// into chunks of two, for the tests that kill, resume, shard and merge.
pub fn chunked_sweep(cfg: impl AsRef<OsStr>, out: impl AsRef<OsStr>, b: &str) -> TestCommand {
    sweep(cfg, out).backend(b).chunk(2).no_step_check()
}

impl TestCommand {
    /// One more argument.
    pub fn arg(mut self, a: impl AsRef<OsStr>) -> Self {
        self.args.push(a.as_ref().to_string_lossy().into_owned());
        self.cmd.arg(a);
        self
    }

    /// More arguments.
    pub fn args<I: IntoIterator<Item = S>, S: AsRef<OsStr>>(self, args: I) -> Self {
        args.into_iter().fold(self, |c, a| c.arg(a))
    }

    /// `--out DIR`.
    pub fn out(self, dir: impl AsRef<OsStr>) -> Self {
        self.arg("--out").arg(dir)
    }

    /// `--backend NAME`.
    pub fn backend(self, name: &str) -> Self {
        self.arg("--backend").arg(name)
    }

    /// `--chunk N`.
    pub fn chunk(self, n: u64) -> Self {
        self.arg("--chunk").arg(n.to_string())
    }

    /// `--set KEY=VALUE`.
    pub fn set(self, key: &str, value: &str) -> Self {
        self.arg("--set").arg(format!("{key}={value}"))
    }

    /// `--no-step-check`: a sweep without its step-size check (tested in
    /// step_check.rs and sweep_cli.rs), which would triple its time.
    pub fn no_step_check(self) -> Self {
        self.arg("--no-step-check")
    }

    /// An environment variable (HEXSWEEP_FAULT, HEXSWEEP_PAUSE, ...).
    pub fn env(mut self, key: &str, value: impl AsRef<OsStr>) -> Self {
        self.cmd.env(key, value);
        self
    }

    /// Environment variables.
    pub fn envs(self, vars: &[(&str, &str)]) -> Self {
        vars.iter().fold(self, |c, (k, v)| c.env(k, v))
    }

    /// Runs in `dir` instead of the repository root.
    pub fn current_dir(mut self, dir: impl AsRef<Path>) -> Self {
        self.cmd.current_dir(dir);
        self
    }

    /// Feeds `bytes` to its stdin.
    pub fn stdin(mut self, bytes: impl Into<Vec<u8>>) -> Self {
        self.stdin = Some(bytes.into());
        self
    }

    /// Kills it (and fails the test) after `limit`: a run that hangs fails
    /// instead of hanging.
    pub fn within(mut self, limit: Duration) -> Self {
        self.limit = Some(limit);
        self
    }

    /// Its exit, stdout and stderr, whatever the exit.
    pub fn output(mut self) -> Output {
        let (args, limit) = (std::mem::take(&mut self.args), self.limit);
        let mut child = self.piped().expect("run hexsweep");
        let t = Instant::now();
        while let Some(limit) = limit {
            if child.try_wait().unwrap().is_some() {
                break;
            }
            if t.elapsed() > limit {
                let _ = child.kill();
                let o = child.wait_with_output().unwrap();
                panic!(
                    "hexsweep {args:?} hung (killed after {limit:?}): {}",
                    super::stderr_of(&o)
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        child.wait_with_output().unwrap()
    }

    /// Runs it, asserting exit 0; its output.
    pub fn run(self) -> Output {
        let args = self.args.clone();
        let o = self.output();
        assert!(
            o.status.success(),
            "hexsweep {args:?}: exit {:?}\nstdout: {}\nstderr: {}",
            o.status.code(),
            String::from_utf8_lossy(&o.stdout),
            super::stderr_of(&o)
        );
        o
    }

    /// Runs it, asserting exit `code`; its output.
    pub fn fails(self, code: i32) -> Output {
        let args = self.args.clone();
        let o = self.output();
        assert_eq!(
            o.status.code(),
            Some(code),
            "hexsweep {args:?}: {}",
            super::stderr_of(&o)
        );
        o
    }

    /// Starts it, stdout and stderr piped, for a test that acts while it runs.
    pub fn spawn(self) -> Child {
        self.piped().expect("start hexsweep")
    }

    /// Starts it with stderr discarded (and stdout the test's own), for a
    /// run that is killed.
    pub fn spawn_quiet(mut self) -> Child {
        self.cmd
            .stderr(Stdio::null())
            .spawn()
            .expect("start hexsweep")
    }

    /// Spawns with stdout and stderr piped, writing the stdin given.
    fn piped(mut self) -> std::io::Result<Child> {
        if self.stdin.is_some() {
            self.cmd.stdin(Stdio::piped());
        }
        let mut child = self
            .cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()?;
        if let Some(bytes) = self.stdin.take() {
            use std::io::Write;
            let mut pipe = child.stdin.take().unwrap();
            std::thread::spawn(move || {
                let _ = pipe.write_all(&bytes);
            });
        }
        Ok(child)
    }
}
