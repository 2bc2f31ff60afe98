//! `hexsweep tune`: brute-force tuning of the gains over a grid.

use super::shared::{stdout, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use hexsweep::backend::batch::InstanceResult;
use hexsweep::backend::reference;
use hexsweep::backend::select::BackendChoice;
use hexsweep::model::config::Config;
use hexsweep::model::indices::INDEX_NAMES;
use hexsweep::model::params::Value;
use hexsweep::run::{self};
use hexsweep::sweep::job::{Job, JobOptions};

use super::shared::{backend_parser, EngineArgs};
use super::sweep::print_summary;

#[derive(clap::Args, Debug)]
pub struct TuneArgs {
    /// TOML config whose [sweep] grid spans the gains to try.
    pub config: PathBuf,
    /// Backend: auto, gpu, cpu or reference.
    #[arg(long, value_parser = backend_parser(), default_value = "auto")]
    pub backend: BackendChoice,
    /// Override a config key (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// How many of the best points to print.
    #[arg(long, default_value_t = 10)]
    pub top: usize,
    /// Also write results.csv, manifest.json and plots into DIR (with
    /// --refine, round K into DIR/round-K).
    #[arg(short = 'o', long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Replace the results of an earlier run in DIR.
    #[arg(long)]
    pub force: bool,
    /// Then N rounds of a finer grid around the best point (each numeric
    /// axis narrowed to the best value's neighbours, as many values).
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = clap::value_parser!(u64).range(0..=20))]
    pub refine: u64,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub engine: EngineArgs,
}

pub fn cmd_tune(a: TuneArgs) -> Result<()> {
    a.engine.check()?;
    let file = a.config.display().to_string();
    let cfg = Config::load(&a.config, &a.set)?;
    let job_opts = JobOptions {
        sets: a.set.clone(),
        ..JobOptions::default()
    };
    let mut job = Job::new(cfg.clone(), &file, &job_opts)?;
    // every round is kept: round 1 in DIR, round K in DIR/round-K
    let stale = match &a.out {
        Some(out) => check_rounds(out, a.refine, a.force)?,
        None => Vec::new(),
    };
    let b = super::shared::select_backend(a.backend, &a.engine.options())?;
    let mut out = std::io::stdout().lock();
    let mut rounds = Vec::new();
    let mut best_json = serde_json::Value::Null;
    for round in 0..=a.refine {
        let r = tune_round(&a, &job, b.as_ref(), round, &file, &stale)?;
        let ranked = hexsweep::sweep::tune::rank(&r.results);
        let best = ranked.first();
        let edge = warn_of_best(&job, &r.refined, best, a.refine);
        if a.json {
            let ranking = ranking_json(&job, &r, &ranked, a.top);
            best_json = ranking.first().cloned().unwrap_or(serde_json::Value::Null);
            rounds.push(serde_json::json!({
                "instances": r.results.len(),
                "diverged": r.results.iter().filter(|r| r.indices.is_none()).count(),
                "wall_s": r.wall,
                "backend": b.describe(),
                "ranking": ranking,
                "best_on_edge": edge.iter().map(|(k, _)| k.clone()).collect::<Vec<_>>(),
            }));
        } else {
            print_ranking(&mut out, &job, &r, &ranked, a.top, &b.describe())?;
        }
        if round < a.refine {
            let Some(best) = best else { break };
            let mut next = job.cfg.clone();
            next.sweep = Some(hexsweep::sweep::tune::refined_grid(&job, best.id));
            job = Job::new(next, &file, &job_opts)?;
        }
    }
    print_paper_point(&mut out, &cfg, a.json.then_some((rounds, best_json)))
}

/// The paper's gains at the same settings, for comparison: a line after
/// the tables, or (`json`: the rounds and the best point) the one JSON
/// object of the whole run.
fn print_paper_point(
    out: &mut impl Write,
    cfg: &Config,
    json: Option<(Vec<serde_json::Value>, serde_json::Value)>,
) -> Result<()> {
    let point = reference_point(cfg)?;
    let paper = point.result.indices;
    let verdict = point.evidence.map(|e| e.accuracy.as_str());
    let step = match verdict {
        Some(v) => format!("dt = {} s, {v}", point.dt),
        None => format!("dt = {} s", point.dt),
    };
    if let Some((rounds, best_json)) = json {
        let mut o = serde_json::json!({
            "objective": "J = eps_xH^2 + eps_yH^2 (m^2), lower is better",
            "rounds": rounds,
            "best": best_json,
        });
        if let Some(ix) = paper {
            o["paper"] = serde_json::json!({
                "J": ix.eps_xh * ix.eps_xh + ix.eps_yh * ix.eps_yh,
                "eps_xH": ix.eps_xh, "eps_yH": ix.eps_yh, "E_av": ix.e_av, "tau_p": ix.tau_p,
                "dt": point.dt, "accuracy": verdict,
            });
        }
        writeln!(out, "{o}").map_err(stdout)?;
    } else if let Some(ix) = paper {
        writeln!(
            out,
            "paper's gains (kp = 2000, kd = 50, kf = 0.9) at the same settings ({step}): J = {:.6e} m^2 (eps_xH {:.4e}, eps_yH {:.4e}, E_av {:.4e}, tau_p {:.4e})",
            ix.eps_xh * ix.eps_xh + ix.eps_yh * ix.eps_yh,
            ix.eps_xh,
            ix.eps_yh,
            ix.e_av,
            ix.tau_p
        ).map_err(stdout)?;
    }
    Ok(())
}

/// What one round of `tune` ran: every instance's result and row, the wall
/// time, and the folder it was saved in (with `--out`).
struct Round {
    results: Vec<InstanceResult>,
    refined: Vec<hexsweep::sweep::refine::Refined>,
    wall: f64,
    saved: Option<PathBuf>,
}

/// Runs round `round` (from 0) of the job, saved into its folder with
/// `--out` (the run's summary printed unless `--json`); after the first,
/// the `stale` rounds of an earlier tune are removed and the folder's
/// record of its rounds written.
fn tune_round(
    a: &TuneArgs,
    job: &Job,
    b: &dyn hexsweep::Backend,
    round: u64,
    file: &str,
    stale: &[(PathBuf, Vec<PathBuf>)],
) -> Result<Round> {
    // tune holds its grid and every result in memory
    hexsweep::sweep::expand::check_memory(&job.expanded.memory_all_kept(), file, "sweep")?;
    let batch = job.expanded.full_batch();
    eprintln!(
        "tune{}: {} instances ({} instance-steps) on {}",
        if a.refine > 0 {
            format!(" round {} of {}", round + 1, a.refine + 1)
        } else {
            String::new()
        },
        batch.instances.len(),
        batch.instance_steps(),
        b.describe()
    );
    let start = Instant::now();
    let saved = a.out.as_ref().map(|d| round_dir(d, round));
    let (results, refined) = match &saved {
        Some(dir) => {
            let printer = super::progress::Printer::new(false);
            let opts = run::RunOptions {
                force: a.force,
                keep_results: true,
                observer: Some(&printer),
                ..run::RunOptions::default()
            };
            let s = run::run_job_with(job, b, dir, &opts)?;
            if round == 0 {
                // the earlier tune's later rounds go; the folder's record
                // lists the rounds it owns before any of them is run
                remove_stale_rounds(dir, stale)?;
                let rounds: Vec<String> = (1..=a.refine).map(round_name).collect();
                hexsweep::store::owned::write_record(dir, TUNE, &rounds)?;
            }
            if !a.json {
                print_summary(&s, dir);
            }
            (s.results, s.refined)
        }
        None => run_round(job, b)?,
    };
    Ok(Round {
        results,
        refined,
        wall: start.elapsed().as_secs_f64(),
        saved,
    })
}

/// Warns of a best point not to be trusted: its row not within rtol
/// (`sim.dt = "auto"`), or on the grid's edge (the optimum may lie outside
/// it). Returns the edge's axes and sides.
fn warn_of_best(
    job: &Job,
    refined: &[hexsweep::sweep::refine::Refined],
    best: Option<&hexsweep::sweep::tune::Ranked>,
    refine: u64,
) -> Vec<(String, String)> {
    let keys = job.keys();
    let edge: Vec<(String, String)> = best
        .map(|best| hexsweep::sweep::tune::edge_axes(job, best.id))
        .unwrap_or_default();
    if let Some(ev) = best
        .and_then(|b| refined.get(b.id))
        .and_then(|r| r.evidence)
    {
        if ev.accuracy != hexsweep::sweep::refine::Accuracy::WithinRtol {
            eprintln!(
                "warning: the best point's row is {} (its indices are not within sim.rtol down to sim.dt_min): compare it with its neighbours before trusting it",
                ev.accuracy
            );
        }
    }
    for (k, which) in &edge {
        eprintln!(
            "warning: the best point lies on the edge of the grid: {k} = {} is its {which} value; the optimum may lie outside (widen the axis{})",
            fmt_value(&job.expanded.points.value(
                best.expect("edge of a best point").id,
                keys.iter().position(|x| x == k).expect("an axis")
            )),
            if refine == 0 { ", or use --refine N" } else { "" }
        );
    }
    edge
}

/// The `top` best points of a round as JSON: rank, id, point, J and the
/// indices (and the results.csv they are rows of, when saved).
fn ranking_json(
    job: &Job,
    r: &Round,
    ranked: &[hexsweep::sweep::tune::Ranked],
    top: usize,
) -> Vec<serde_json::Value> {
    let keys = job.keys();
    let point_json = |id: usize| -> serde_json::Value {
        keys.iter()
            .zip(&job.expanded.point(id))
            .map(|(k, v)| (k.clone(), hexsweep::model::config::value_json(v)))
            .collect::<serde_json::Map<_, _>>()
            .into()
    };
    ranked
        .iter()
        .take(top)
        .enumerate()
        .map(|(i, rk)| {
            let ix = r.results[rk.id].indices.expect("ranked instances are ok");
            let mut o = serde_json::json!({"rank": i + 1, "id": rk.id, "point": point_json(rk.id), "J": rk.objective});
            if let Some(d) = &r.saved {
                o["results"] = d.join("results.csv").display().to_string().into();
            }
            for (name, v) in INDEX_NAMES.iter().zip(ix.to_array()) {
                o[*name] = v.into();
            }
            o
        })
        .collect()
}

/// The ranking table and the best point of one round of `tune`.
fn print_ranking(
    out: &mut impl Write,
    job: &Job,
    round: &Round,
    ranked: &[hexsweep::sweep::tune::Ranked],
    top: usize,
    backend: &str,
) -> Result<()> {
    let (results, wall) = (&round.results, round.wall);
    let saved = round.saved.as_deref();
    let keys = job.keys();
    let n_div = results.iter().filter(|r| r.indices.is_none()).count();
    writeln!(
        out,
        "objective J = eps_xH^2 + eps_yH^2 (m^2), lower is better; {} instances, {} fallen or diverged (excluded), {:.1} s on {}",
        results.len(),
        n_div,
        wall,
        backend
    ).map_err(stdout)?;
    let head: Vec<String> = keys
        .iter()
        .cloned()
        .chain([
            "J".to_string(),
            "eps_xH".into(),
            "eps_yH".into(),
            "E_av".into(),
            "tau_p".into(),
        ])
        .collect();
    writeln!(
        out,
        "rank {}",
        head.iter().map(|h| format!("{h:>16}")).collect::<String>()
    )
    .map_err(stdout)?;
    for (i, r) in ranked.iter().take(top).enumerate() {
        let ix = results[r.id].indices.expect("ranked instances are ok");
        let mut cols: Vec<String> = job
            .expanded
            .point(r.id)
            .iter()
            .map(|v| format!("{:>16}", fmt_value(v)))
            .collect();
        for v in [r.objective, ix.eps_xh, ix.eps_yh, ix.e_av, ix.tau_p] {
            cols.push(format!("{v:>16.6e}"));
        }
        writeln!(out, "{:>4} {}", i + 1, cols.concat()).map_err(stdout)?;
    }
    match ranked.first() {
        None => {
            writeln!(out, "no instance stayed up: every point fell or diverged").map_err(stdout)?
        }
        Some(best) => {
            // the id is the row of the saved results.csv (this round's)
            match saved {
                Some(d) => writeln!(
                    out,
                    "\nbest point (instance {} of {}):",
                    best.id,
                    d.join("results.csv").display()
                )
                .map_err(stdout)?,
                None => writeln!(out, "\nbest point (instance {}):", best.id).map_err(stdout)?,
            }
            for (k, v) in keys.iter().zip(&job.expanded.point(best.id)) {
                writeln!(out, "  {k} = {}", fmt_value(v)).map_err(stdout)?;
            }
            writeln!(out, "  J = {:.6e} m^2", best.objective).map_err(stdout)?;
            let ix = results[best.id].indices.expect("ok");
            for (name, v) in INDEX_NAMES.iter().zip(ix.to_array()) {
                writeln!(out, "  {name:<7} {v:>14.6e}").map_err(stdout)?;
            }
        }
    }
    Ok(())
}

/// Where round `round` (from 0) of `tune --out DIR` is saved: DIR for the
/// first, DIR/round-K (K from 2) for each refinement.
pub fn round_dir(out: &Path, round: u64) -> PathBuf {
    if round == 0 {
        out.to_path_buf()
    } else {
        out.join(round_name(round))
    }
}

/// The command whose record (`store::owned`) lists the rounds of DIR.
const TUNE: &str = "tune";

/// The folder name of round `round` (from 1, a refinement): `round-K`.
fn round_name(round: u64) -> String {
    format!("round-{}", round + 1)
}

/// The rounds (K >= 2) of an earlier tune found in `out`, by number.
fn rounds_in(out: &Path) -> Vec<(u64, PathBuf)> {
    let Ok(rd) = std::fs::read_dir(out) else {
        return Vec::new();
    };
    let mut v: Vec<(u64, PathBuf)> = rd
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().to_string();
            let k = name.strip_prefix("round-")?;
            let k: u64 = k.parse().ok().filter(|k| *k >= 2)?;
            (format!("round-{k}") == name).then_some((k, e.path()))
        })
        .collect();
    v.sort();
    v
}

/// Checks `tune --out DIR` before anything runs: each round's folder (not
/// in use; an earlier run's results replaced only with `force`), and the
/// rounds of an earlier tune past this one's last: refused without
/// `force`; with it, those the folder's record lists are returned (with
/// the files of each that hexsweep accounts for) to be removed, any other
/// refused (exit 3).
fn check_rounds(out: &Path, refine: u64, force: bool) -> Result<Vec<(PathBuf, Vec<PathBuf>)>> {
    for round in 0..=refine {
        let d = round_dir(out, round);
        hexsweep::store::lock::check_free(&d)?;
        hexsweep::store::outdir::check_out_dir(&d, force)?;
    }
    // a file by the record's name that is not one is refused, never replaced
    let record = hexsweep::store::owned::read_record(out, TUNE)?;
    let later: Vec<(u64, PathBuf)> = rounds_in(out)
        .into_iter()
        .filter(|(k, _)| *k > refine + 1)
        .collect();
    if later.is_empty() {
        return Ok(Vec::new());
    }
    if !force {
        return Err(hexsweep::Error::input(
            &later[0].1,
            format!(
                "a round of an earlier tune (this one ends at round {}): --force replaces the earlier tune, its later rounds included",
                refine + 1
            ),
        ));
    }
    let mut stale = Vec::new();
    for (k, d) in later {
        if !record
            .as_ref()
            .is_some_and(|r| r.owns(&format!("round-{k}")))
        {
            return Err(hexsweep::error::IntegrityError::new(
                d.display(),
                format!("no record of an earlier tune in {} accounts for it; --force will not remove it (remove it yourself)", out.display()),
            )
            .into());
        }
        let files = hexsweep::store::owned::run_outputs(&d)?;
        stale.push((d, files));
    }
    Ok(stale)
}

/// Removes the earlier tune's later rounds that `check_rounds` found; one
/// that keeps a file hexsweep did not write is refused (exit 3), the file
/// left as it was.
fn remove_stale_rounds(out: &Path, stale: &[(PathBuf, Vec<PathBuf>)]) -> Result<()> {
    for (d, files) in stale {
        if !hexsweep::store::owned::remove_run_folder(d, files) {
            return Err(hexsweep::error::IntegrityError::new(
                d.display(),
                format!("a round of the earlier tune in {}: its own files are removed, but it keeps others hexsweep did not write (remove them yourself)", out.display()),
            )
            .into());
        }
    }
    Ok(())
}

pub fn fmt_value(v: &Value) -> String {
    match v {
        Value::Num(x) => format!("{x:.6}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string(),
        Value::Profile(p) => p.to_string(),
    }
}

/// The paper's gains (Kp 2000, Kd 50, Kf 0.9 unscheduled) on the config's
/// other settings, simulated with the reference.
pub fn reference_point(cfg: &Config) -> Result<hexsweep::Refined> {
    let mut p = cfg.params.clone();
    p.kp = 2000.0;
    p.kd = 50.0;
    p.kf_low = 0.9;
    p.kf_high = 0.9;
    if cfg.step.auto_dt {
        // refined as the rounds' rows are, at its own step
        let s = hexsweep::RefineSettings::new(&cfg.step, false);
        return Ok(hexsweep::refine_one(
            &hexsweep::ReferenceBackend::new(),
            &p,
            &cfg.sim,
            &s,
            None,
        )?);
    }
    Ok(hexsweep::Refined::fixed(
        reference::simulate(&p, &cfg.sim),
        cfg.sim.dt,
        None,
    ))
}

/// One round of `tune` without a folder: the sweep's pipeline in memory
/// (the grid's rows refined per instance for `sim.dt = "auto"`, then with
/// their evidence, else at the config's step).
fn run_round(
    job: &hexsweep::sweep::job::Job,
    b: &dyn hexsweep::Backend,
) -> Result<(
    Vec<hexsweep::InstanceResult>,
    Vec<hexsweep::sweep::refine::Refined>,
)> {
    let printer = super::progress::Printer::new(false);
    let opts = run::RunOptions {
        observer: Some(&printer),
        label: Some("tune"),
        ..run::RunOptions::default()
    };
    let s = run::run_in_memory(job, b, &opts)?;
    Ok((s.results, s.refined))
}
