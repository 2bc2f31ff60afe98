//! The input of `hexsweep animate`: the request, its checks, and the
//! robots it draws (from a config, a sweep folder, `--compare`). Every
//! check runs before anything is simulated or written.

use std::path::{Path, PathBuf};

use crate::error::Error;
use crate::error::{Arg, ConfigError, Text};
use crate::model::config::{parse_cli_value, Config};
use crate::model::keys::key_kind;
use crate::model::params::{Params, SimSettings, Value};

/// The highest frame rate (GIF delays are in hundredths of a second, and
/// viewers slow down delays under 2/100 s).
pub(crate) const MAX_FPS: u32 = 50;
/// The most frames one animation may hold.
pub(crate) const MAX_FRAMES: usize = 3000;
/// The latest simulated time an animation may reach (s).
pub(crate) const MAX_SIM_TIME: f64 = 300.0;
/// The most instants of a filmstrip.
pub(crate) const MAX_STILLS: usize = 12;

/// What `hexsweep animate` was asked.
#[derive(Clone, Debug)]
pub struct Request {
    /// A TOML config, or a finished sweep's output folder (with `id`).
    pub target: PathBuf,
    /// The instance of a sweep folder.
    pub id: Option<usize>,
    /// `--set KEY=VALUE` overrides of the config's keys.
    pub sets: Vec<String>,
    /// `--out FILE`: the GIF (or filmstrip) to write; None: `walk.gif`, or `DIR/animate-N.gif`.
    pub out: Option<PathBuf>,
    /// `--force`: replace an existing output file.
    pub force: bool,
    /// `--fps N`: frames per second of playback, 1 to `MAX_FPS`.
    pub fps: u32,
    /// `--speed X`: simulated seconds per second of playback (1 is real time).
    pub speed: f64,
    /// `--from T`: the first simulated instant shown, s (None: 0).
    pub from: Option<f64>,
    /// `--to T`: the last simulated instant shown, s (None: the end of the warm-up and evaluation).
    pub to: Option<f64>,
    /// `--leg N`: the leg (0…5) whose applied torques the caption shows.
    pub leg: usize,
    /// `--frames t1,t2,...`: a filmstrip instead of a GIF.
    pub frames: Option<String>,
    /// `--compare KEY=V1,V2[,V3]`.
    pub compare: Option<String>,
}

impl Default for Request {
    fn default() -> Self {
        Request {
            target: PathBuf::new(),
            id: None,
            sets: Vec::new(),
            out: None,
            force: false,
            fps: 25,
            speed: 1.0,
            from: None,
            to: None,
            leg: 0,
            frames: None,
            compare: None,
        }
    }
}

/// One robot to draw: its parameters, step and caption label.
#[derive(Clone, Debug)]
pub(crate) struct Source {
    pub label: String,
    pub params: Params,
    pub sim: SimSettings,
    /// Whether its step was chosen for this robot (a sweep row's own step,
    /// or refined with "auto"): its label then names the step, and the
    /// command says it.
    pub own_step: bool,
}

pub(super) fn bad(
    flag: Arg,
    value: impl std::fmt::Display,
    message: impl Into<Text>,
) -> ConfigError {
    ConfigError::key("animate", flag, value.to_string(), message)
}

/// Parses `--compare KEY=V1,V2[,V3]`: the key and its 2 or 3 values.
pub(crate) fn parse_compare(s: &str) -> Result<(String, Vec<(String, Value)>), ConfigError> {
    let Some((key, vals)) = s.split_once('=') else {
        return Err(bad(Arg::Compare, s, "expected KEY=V1,V2[,V3]"));
    };
    let key = key.trim();
    if key_kind(key).is_none() {
        return Err(bad(
            Arg::Compare,
            s,
            crate::model::keys::unknown_key_message(key),
        ));
    }
    let vals: Vec<&str> = vals.split(',').map(str::trim).collect();
    if !(2..=3).contains(&vals.len()) || vals.iter().any(|v| v.is_empty()) {
        return Err(bad(
            Arg::Compare,
            s,
            format!(
                "takes two or three values (got {}): KEY=V1,V2[,V3]",
                vals.len()
            ),
        ));
    }
    let parsed = vals
        .iter()
        .map(|v| {
            parse_cli_value(key, v)
                .map(|x| (v.to_string(), x))
                .map_err(|m| bad(Arg::Compare, s, m))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((key.to_string(), parsed))
}

/// Parses `--frames t1,t2,...` (seconds, ascending after sorting).
pub(crate) fn parse_times(s: &str) -> Result<Vec<f64>, ConfigError> {
    let mut v = Vec::new();
    for part in s.split(',').map(str::trim) {
        match part.parse::<f64>() {
            Ok(t) if t.is_finite() && t >= 0.0 => v.push(t),
            _ => {
                return Err(bad(
                    Arg::Frames,
                    s,
                    format!("`{part}` is not a time in seconds (>= 0)"),
                ))
            }
        }
    }
    if v.is_empty() || v.len() > MAX_STILLS {
        return Err(bad(
            Arg::Frames,
            s,
            format!("takes 1 to {MAX_STILLS} times"),
        ));
    }
    v.sort_by(f64::total_cmp);
    Ok(v)
}

/// The robots a request draws (one, or one per `--compare` value), after
/// every check on its input: nothing is simulated or written before.
pub(crate) fn sources(req: &Request) -> Result<Vec<Source>, Error> {
    let from_row = req.target.is_dir();
    let (base, label) = if from_row {
        row_source(req)?
    } else {
        if req.id.is_some() {
            return Err(bad(
                Arg::Id,
                req.target.display(),
                "takes a sweep output folder, not a config file",
            )
            .into());
        }
        let cfg = Config::load(&req.target, &req.sets)?;
        let name = req
            .target
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        let label = if req.sets.is_empty() {
            name
        } else {
            format!("{name}: {}", req.sets.join(", "))
        };
        (cfg, label)
    };
    let Some(cmp) = &req.compare else {
        return Ok(vec![own_step(label, &base, from_row)?]);
    };
    let (key, values) = parse_compare(cmp)?;
    values
        .into_iter()
        .map(|(raw, v)| {
            let mut c = base.clone();
            c.set(&key, v).map_err(|m| bad(Arg::Compare, cmp, m))?;
            c.validate("").map_err(|e| e.at(Arg::Compare))?;
            own_step(format!("{key} = {raw}; {label}"), &c, from_row)
        })
        .collect()
}

/// The robot of row `--id` of the sweep folder `req.target`, at the row's
/// own step (a refined row's, else the run's), and its label: the row's
/// status, step and verdict, and its values.
fn row_source(req: &Request) -> Result<(Config, String), Error> {
    let Some(id) = req.id else {
        return Err(bad(
            Arg::Id,
            req.target.display(),
            crate::error::text!(
                "animating a sweep folder needs ",
                (Arg::Id, "N"),
                " (the row of its results.csv)"
            ),
        )
        .into());
    };
    row_config(&req.target, id, &req.sets)
}

/// The robot of row `id` of the finished sweep folder `target` at the
/// row's own step (a refined row's, else the run's), with `sets` applied,
/// and its label: the row's status, step and verdict, and its values
/// (`animate --id`, and the trace of `hexsweep serve`).
pub(crate) fn row_config(
    target: &std::path::Path,
    id: usize,
    sets: &[String],
) -> Result<(Config, String), Error> {
    // a folder a run is writing is that run's, not one to resume
    crate::store::lock::check_free(target)?;
    let (job, m) = crate::store::manifest::load_finished(target, None, Vec::new())?;
    let n = job.expanded.len();
    if id >= n {
        return Err(bad(
            Arg::Id,
            id,
            format!("the sweep has {n} instances (0 to {})", n - 1),
        )
        .into());
    }
    // its row of the results file (read row by row, its ids checked)
    let kept = crate::report::collect::collect(
        &job,
        &target.join(m.results_file()),
        0..n,
        &crate::report::collect::Wants {
            samples: vec![id],
            ..Default::default()
        },
    )?;
    let status = kept.sampled[0].status;
    let mut cfg = job.cfg.clone();
    cfg.params = job.expanded.instance(id);
    cfg.sim = job.expanded.sim.clone();
    // the row's own step (a refined row's, else the run's), and its verdict
    cfg.sim.dt = match m.dt {
        Some(dt) if !job.cfg.step.auto_dt => dt,
        _ => kept.sampled_dt[0],
    };
    cfg.step.auto_dt = false;
    let verdict = match kept.sampled_evidence[0] {
        Some(e) => format!(", {}", e.accuracy.as_str()),
        None => String::new(),
    };
    cfg.sweep = None;
    for s in sets {
        cfg.apply_set(s)?;
    }
    cfg.validate("").map_err(|e| e.at(Arg::Set))?;
    let values: Vec<String> = job
        .keys()
        .iter()
        .zip(&job.expanded.point(id))
        .map(|(k, v)| format!("{k} = {}", value_text(v)))
        .collect();
    let label = format!(
        "instance {id} ({status} in the sweep at dt = {} s{verdict}): {}",
        cfg.sim.dt,
        values.join(", ")
    );
    Ok((cfg, label))
}

/// The robot of `cfg` at its own step: with `sim.dt = "auto"` refined on
/// the reference as `simulate` refines it, the step and the verdict then
/// named in its label.
fn own_step(label: String, cfg: &Config, from_row: bool) -> Result<Source, Error> {
    let mut sim = cfg.sim.clone();
    let mut label = label;
    let own_step = from_row || cfg.step.auto_dt;
    if cfg.step.auto_dt {
        let s = crate::sweep::refine::RefineSettings::new(&cfg.step, false);
        let reference = crate::backend::reference::ReferenceBackend::new();
        let r = crate::sweep::refine::refine_one(&reference, &cfg.params, &sim, &s, None)?;
        sim.dt = r.dt;
        let verdict = r.evidence.map_or("", |e| e.accuracy.as_str());
        label = format!("{label} (dt auto: {} s, {verdict})", r.dt);
    }
    Ok(Source {
        label,
        params: cfg.params.clone(),
        sim,
        own_step,
    })
}

fn value_text(v: &Value) -> String {
    match v {
        Value::Num(x) => format!("{x}"),
        Value::Profile(p) => p.to_string(),
    }
}

pub(super) fn check_flags(req: &Request) -> Result<(), ConfigError> {
    if !(1..=MAX_FPS).contains(&req.fps) {
        return Err(bad(Arg::Fps, req.fps, format!("must be 1 to {MAX_FPS}")));
    }
    if !(req.speed.is_finite() && req.speed > 0.0 && req.speed <= 1000.0) {
        return Err(bad(Arg::Speed, req.speed, "must be in (0, 1000]"));
    }
    if req.leg >= 6 {
        return Err(bad(Arg::Leg, req.leg, "legs are 0 to 5"));
    }
    for (flag, v) in [(Arg::From, req.from), (Arg::To, req.to)] {
        if let Some(t) = v {
            if !(t.is_finite() && t >= 0.0) {
                return Err(bad(flag, t, "must be a time in seconds (>= 0)"));
            }
        }
    }
    if let (Some(a), Some(b)) = (req.from, req.to) {
        if a >= b {
            return Err(bad(
                Arg::From,
                a,
                crate::error::text!("must be before ", Arg::To, format!(" = {b}")),
            ));
        }
    }
    if req.frames.is_some() && (req.from.is_some() || req.to.is_some()) {
        return Err(bad(
            Arg::Frames,
            req.frames.as_deref().unwrap_or(""),
            crate::error::text!(
                "takes its own instants: leave out ",
                Arg::From,
                " and ",
                Arg::To
            ),
        ));
    }
    Ok(())
}

pub(super) fn check_out(path: &Path, force: bool) -> Result<(), ConfigError> {
    let io = |m: Text| ConfigError::Io {
        file: path.display().to_string(),
        message: m,
    };
    if path.is_dir() {
        return Err(io("is a directory, not an output file".into()));
    }
    if path.exists() && !force {
        return Err(io(crate::error::text!(
            "exists: animate does not replace a file without ",
            Arg::Force
        )));
    }
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() && !d.is_dir() => {
            Err(io("its folder does not exist".into()))
        }
        _ => Ok(()),
    }
}

/// The output of a request: `--out`, else `DIR/animate-ID.gif` for a sweep
/// folder, else `walk.gif` (a filmstrip: the same name as `.png`).
pub(crate) fn out_path(req: &Request) -> PathBuf {
    let p = match (&req.out, req.id) {
        (Some(o), _) => o.clone(),
        (None, Some(id)) if req.target.is_dir() => req.target.join(format!("animate-{id}.gif")),
        _ => PathBuf::from("walk.gif"),
    };
    if req.frames.is_some() {
        p.with_extension("png")
    } else {
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compare_takes_two_or_three_values_of_a_known_key() {
        assert_eq!(parse_compare("control.kf_low=0.4,0.9").unwrap().1.len(), 2);
        assert_eq!(
            parse_compare("gait.profile=cycloid,sinusoid,cycloid")
                .unwrap()
                .1
                .len(),
            3
        );
        for bad in [
            "control.kf_low=0.4",
            "control.kf_low=0.1,0.2,0.3,0.4",
            "control.kf_lo=0.4,0.9",
            "control.kf_low",
            "control.kf_low=0.4,x",
        ] {
            assert!(parse_compare(bad).is_err(), "{bad}");
        }
        assert_eq!(parse_times("0.5, 0.1").unwrap(), vec![0.1, 0.5]);
        assert!(parse_times("a").is_err() && parse_times("-1").is_err());
    }
}
