//! `hexsweep serve DIR`: the local page and API over a sweep folder
//! (`hexsweep::serve`).

use super::shared::Result;
use std::net::IpAddr;
use std::path::PathBuf;

pub fn cmd_serve(dir: PathBuf, host: Option<IpAddr>, port: u16, open: bool) -> Result<()> {
    let host = host.unwrap_or(IpAddr::from([127, 0, 0, 1]));
    if !host.is_loopback() {
        eprintln!(
            "warning: serving on {host}, not loopback: anyone who can reach this machine can read the sweep and make it simulate"
        );
    }
    let opts = hexsweep::serve::Options { dir, host, port };
    hexsweep::serve::serve(&opts, install_stop(), |addr| {
        let url = format!("http://{addr}/");
        println!("serving {} at {url} (Ctrl-C stops)", opts.dir.display());
        if open {
            open_browser(&url);
        }
    })
}

/// The flag Ctrl-C sets: the server stops within a second and the command
/// ends with status 0 (Ctrl-C is how a server is stopped); a second Ctrl-C
/// ends the process at once (130).
fn install_stop() -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    use std::sync::atomic::Ordering;
    let stop = super::shared::stop_flag();
    let flag = stop.clone();
    let _ = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\nstopping the server (Ctrl-C again to stop now)");
    });
    stop
}

/// Opens `url` in the desktop's browser, or says why not.
fn open_browser(url: &str) {
    let opener = match std::env::consts::OS {
        "macos" => "open",
        "windows" => "explorer",
        _ => "xdg-open",
    };
    if let Err(e) = std::process::Command::new(opener).arg(url).spawn() {
        eprintln!("warning: could not open a browser ({opener}: {e}); open {url} yourself");
    }
}
