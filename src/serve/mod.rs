//! `hexsweep serve`: a local page over a sweep folder, and the read-only
//! JSON API it draws from (`api`).
//!
//! The folder is verified before a socket is opened and never written: a
//! finished one (its lock free, its results.csv against the manifest's
//! checksum, as `plot` does), or one whose sweep is in progress, read
//! through the rows its progress record proves and read on every
//! `REFRESH` as chunks land (`folder`), until it has finished. Above
//! `bins::BIN_ABOVE` rows the page is sent bins, not rows (`bins`). The server binds 127.0.0.1 unless told otherwise, answers only
//! requests whose Host (and Origin, when sent) name the address it serves
//! (`guard`: a page of another site cannot reach it through DNS
//! rebinding), and stops within a second of the stop flag (Ctrl-C).

mod api;
mod bins;
mod folder;
mod guard;
mod table;

use crate::error::Error;
use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

pub use bins::BIN_ABOVE;
pub use folder::{Folder, Memory, Source};

/// What `serve` serves, and where.
#[derive(Clone, Debug)]
pub struct Options {
    /// A sweep folder: finished, or a sweep's in progress.
    pub dir: PathBuf,
    /// The address to bind: 127.0.0.1 unless the user names another.
    pub host: IpAddr,
    /// The port; 0 picks a free one.
    pub port: u16,
    /// Above this many rows the page is sent bins, not rows (`BIN_ABOVE`).
    pub bin_above: usize,
    /// Rows held in memory to serve instead of the folder `dir` (which
    /// then only names them).
    pub memory: Option<Memory>,
}

impl Options {
    /// `dir` on 127.0.0.1, a free port, bins above `BIN_ABOVE` rows.
    pub fn new(dir: PathBuf) -> Options {
        Options {
            dir,
            host: IpAddr::from([127, 0, 0, 1]),
            port: 0,
            bin_above: BIN_ABOVE,
            memory: None,
        }
    }
}

/// How often the server looks at the stop flag.
const STOP_POLL: Duration = Duration::from_millis(100);
/// How often a folder in progress is read again.
const REFRESH: Duration = Duration::from_millis(500);

/// Serves `opts.dir` until `stop` is set; `ready` gets the bound address
/// once the server accepts connections (the caller prints the URL).
pub fn serve(
    opts: &Options,
    stop: Arc<AtomicBool>,
    ready: impl FnOnce(SocketAddr),
) -> Result<(), Error> {
    let (folder, tail) = match &opts.memory {
        Some(m) => (Folder::memory(&opts.dir, m)?, None),
        None => Folder::load(&opts.dir)?,
    };
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_io()
        .enable_time()
        .build()
        .map_err(|e| Error::io(&opts.dir, e))?;
    let bind = SocketAddr::new(opts.host, opts.port);
    rt.block_on(async move {
        let listener = tokio::net::TcpListener::bind(bind)
            .await
            .map_err(|e| Error::input(bind.to_string(), format!("cannot listen there: {e}")))?;
        let addr = listener.local_addr().map_err(|e| Error::io(&opts.dir, e))?;
        let state = Arc::new(api::State::new(
            folder,
            tail,
            guard::Hosts::of(addr),
            opts.bin_above,
        ));
        ready(addr);
        tokio::spawn(refresh(state.clone()));
        let shutdown = async move {
            while !stop.load(Ordering::Relaxed) {
                tokio::time::sleep(STOP_POLL).await;
            }
        };
        axum::serve(listener, api::router(state))
            .with_graceful_shutdown(shutdown)
            .await
            .map_err(|e| Error::io(&opts.dir, e))
    })
}

/// Reads a folder in progress again every `REFRESH` until its sweep has
/// finished (off the server's thread: a read hashes the new bytes).
async fn refresh(state: Arc<api::State>) {
    while state.in_progress() {
        tokio::time::sleep(REFRESH).await;
        let s = state.clone();
        let _ = tokio::task::spawn_blocking(move || s.refresh()).await;
    }
}
