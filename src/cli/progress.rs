//! The command line's observer of a run (`hexsweep::observe::RunObserver`):
//! the progress report on stderr, the run's information lines and its
//! warnings (each printed once).

use std::collections::HashSet;
use std::io::IsTerminal;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use hexsweep::observe::{RunObserver, Warning};
use std::time::Instant;

/// The progress report on stderr: an indicatif bar on a terminal, plain
/// lines (about every 5 % or 10 s) otherwise; none with `quiet`.
pub struct ProgressReport {
    bar: Option<indicatif::ProgressBar>,
    /// The bar's total: the most work the call can take, once told
    /// (`bounded`), so that its share never goes back.
    total: AtomicU64,
    /// What the call does now (a refinement level, a check).
    stage: Mutex<String>,
    /// Instance-steps announced by `grow` (the refinement's levels).
    announced: AtomicU64,
    instances: u64,
    done: AtomicU64,
    start: Instant,
    last_line: Mutex<(Instant, u64)>,
    quiet: bool,
}

impl ProgressReport {
    /// `total` instance-steps over `instances` instances.
    pub fn new(total: u64, instances: u64, label: &str, quiet: bool) -> Self {
        let bar = if !quiet && std::io::stderr().is_terminal() {
            let b = indicatif::ProgressBar::new(total.max(1));
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{prefix} [{elapsed_precise}] {wide_bar:.cyan/blue} {percent:>3}% {msg} (ETA {eta})",
            ) {
                b.set_style(style.progress_chars("█▉▊▋▌▍▎▏ "));
            }
            b.set_prefix(label.to_string());
            b.enable_steady_tick(std::time::Duration::from_millis(200));
            Some(b)
        } else {
            None
        };
        ProgressReport {
            bar,
            total: AtomicU64::new(total.max(1)),
            stage: Mutex::new(String::new()),
            announced: AtomicU64::new(0),
            instances,
            done: AtomicU64::new(0),
            start: Instant::now(),
            last_line: Mutex::new((Instant::now(), 0)),
            quiet,
        }
    }

    fn total(&self) -> u64 {
        self.total.load(Ordering::Relaxed)
    }

    /// The most work the call can take: the total from now on.
    pub fn bounded(&self, most: u64) {
        let total = self.total.fetch_max(most, Ordering::Relaxed).max(most);
        if let Some(b) = &self.bar {
            b.set_length(total);
        }
    }

    /// What the call does now, shown beside the count.
    pub fn stage(&self, what: &str) {
        if let Ok(mut s) = self.stage.lock() {
            what.clone_into(&mut s);
        }
    }

    fn stage_text(&self) -> String {
        match self.stage.lock() {
            Ok(s) if !s.is_empty() => format!(", {s}"),
            _ => String::new(),
        }
    }

    /// Records `steps` more instance-steps to be done (a refinement level
    /// starting): the total grows once the announced work passes it.
    pub fn grow(&self, steps: u64) {
        let announced = self.announced.fetch_add(steps, Ordering::Relaxed) + steps;
        let total = self
            .total
            .fetch_max(announced, Ordering::Relaxed)
            .max(announced);
        if let Some(b) = &self.bar {
            b.set_length(total);
        }
    }

    /// Records `steps` more instance-steps done. The share is of the most
    /// the call can take (its bound, when told), so the time left is at
    /// most the one shown: a refined run usually ends sooner.
    pub fn advance(&self, steps: u64) {
        let done = self.done.fetch_add(steps, Ordering::Relaxed) + steps;
        let el = self.start.elapsed().as_secs_f64().max(1e-9);
        let rate = done as f64 / el;
        if let Some(b) = &self.bar {
            // never 100 % before the run says it finished (levels may remain)
            if done >= self.total() {
                b.set_length(done + done / 100 + 1);
            }
            b.set_position(done);
            b.set_message(format!(
                "{} instances, {rate:.2e} instance-steps/s{}",
                self.instances,
                self.stage_text()
            ));
        } else if !self.quiet {
            let mut last = self.last_line.lock().unwrap_or_else(|e| e.into_inner());
            let total = self.total();
            // never 100 % before the run says it finished (levels may remain)
            let pct = (done * 100 / total).min(99);
            let since = last.0.elapsed().as_secs_f64();
            if (pct >= last.1 + 5 && since >= 1.0) || since >= 10.0 {
                *last = (Instant::now(), pct);
                let left = match done {
                    d if d > 0 && d < total => {
                        format!("at most ~{:.0} s left", el * (total - d) as f64 / d as f64)
                    }
                    _ => "time left unknown".to_string(),
                };
                eprintln!(
                    "progress: {pct}% of at most {total:.3e} instance-steps ({} instances), {rate:.2e} instance-steps/s, {el:.0} s elapsed, {left}{}",
                    self.instances,
                    self.stage_text()
                );
            }
        }
    }

    /// The computing is over: the bar is cleared; without one, a last line
    /// at 100 % (when any line was printed), the work the call took.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        } else if !self.quiet {
            let last = self.last_line.lock().unwrap_or_else(|e| e.into_inner());
            if last.1 > 0 {
                eprintln!(
                    "progress: 100% ({0} instances), {1:.0} s elapsed",
                    self.instances,
                    self.start.elapsed().as_secs_f64()
                );
            }
        }
    }
}

/// What the command line shows of a run: its progress (unless quiet), its
/// information lines and warnings on stderr, each warning once.
#[derive(Default)]
pub struct Printer {
    quiet: bool,
    report: Mutex<Option<ProgressReport>>,
    warned: Mutex<HashSet<String>>,
}

impl Printer {
    /// A printer; `quiet`: no progress report (lines and warnings still).
    pub fn new(quiet: bool) -> Self {
        Printer {
            quiet,
            ..Printer::default()
        }
    }

    fn with_report(&self, f: impl FnOnce(&ProgressReport)) {
        if let Ok(r) = self.report.lock() {
            if let Some(r) = r.as_ref() {
                f(r);
            }
        }
    }

    /// Prints `line` on stderr, above the bar if one is drawn.
    fn line(&self, line: &str) {
        let r = self.report.lock();
        match r
            .as_ref()
            .ok()
            .and_then(|r| r.as_ref())
            .and_then(|r| r.bar.as_ref())
        {
            Some(b) => b.suspend(|| eprintln!("{line}")),
            None => eprintln!("{line}"),
        }
    }
}

impl RunObserver for Printer {
    fn started(&self, label: &str, instances: u64, instance_steps: u64) {
        if let Ok(mut r) = self.report.lock() {
            if let Some(old) = r.take() {
                old.finish();
            }
            *r = Some(ProgressReport::new(
                instance_steps,
                instances,
                label,
                self.quiet,
            ));
        }
    }
    fn grow(&self, instance_steps: u64) {
        self.with_report(|r| r.grow(instance_steps));
    }
    fn bounded(&self, instance_steps: u64) {
        self.with_report(|r| r.bounded(instance_steps));
    }
    fn stage(&self, what: &str) {
        self.with_report(|r| r.stage(what));
    }
    fn advance(&self, instance_steps: u64) {
        self.with_report(|r| r.advance(instance_steps));
    }
    fn finished(&self) {
        if let Ok(mut r) = self.report.lock() {
            if let Some(old) = r.take() {
                old.finish();
            }
        }
    }
    fn info(&self, line: &str) {
        self.line(line);
    }
    fn warning(&self, warning: &Warning) {
        let text = warning.to_string();
        let new = self
            .warned
            .lock()
            .map(|mut w| w.insert(text.clone()))
            .unwrap_or(true);
        if new {
            self.line(&text);
        }
    }
}
