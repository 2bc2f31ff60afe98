//! `hexsweep serve DIR`: the local page and API over a sweep folder
//! (`hexsweep::serve`).

use super::shared::Result;

pub fn cmd_serve(opts: hexsweep::serve::Options, open: bool) -> Result<()> {
    let host = opts.host;
    if !host.is_loopback() {
        eprintln!(
            "warning: serving on {host}, not loopback: anyone who can reach this machine can read the sweep and make it simulate"
        );
    }
    // Ctrl-C stops the server within a second (status 0: that is how a
    // server is stopped); a second one ends the process at once (130)
    let stop =
        super::shared::install_stop_flag_saying("stopping the server (Ctrl-C again to stop now)");
    hexsweep::serve::serve(&opts, stop, |addr| {
        let url = format!("http://{addr}/");
        println!("serving {} at {url} (Ctrl-C stops)", opts.dir.display());
        if open {
            open_browser(&url);
        }
    })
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
