//! `hexsweep serve`: a local page over a finished sweep folder, and the
//! read-only JSON API it draws from (`api`).
//!
//! The folder is verified before a socket is opened (its lock free, its
//! results.csv against the manifest's checksum, as `plot` does) and never
//! written. The server binds 127.0.0.1 unless told otherwise, answers only
//! requests whose Host (and Origin, when sent) name the address it serves
//! (`guard`: a page of another site cannot reach it through DNS
//! rebinding), and stops within a second of the stop flag (Ctrl-C).

mod api;
mod folder;
mod guard;

use crate::error::Error;
use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

pub use folder::Folder;

/// What `serve` serves, and where.
#[derive(Clone, Debug)]
pub struct Options {
    /// A finished sweep folder (results.csv and manifest.json).
    pub dir: PathBuf,
    /// The address to bind: 127.0.0.1 unless the user names another.
    pub host: IpAddr,
    /// The port; 0 picks a free one.
    pub port: u16,
}

/// How often the server looks at the stop flag.
const STOP_POLL: Duration = Duration::from_millis(100);

/// Serves `opts.dir` until `stop` is set; `ready` gets the bound address
/// once the server accepts connections (the caller prints the URL).
pub fn serve(
    opts: &Options,
    stop: Arc<AtomicBool>,
    ready: impl FnOnce(SocketAddr),
) -> Result<(), Error> {
    let folder = Folder::load(&opts.dir)?;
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
        let state = Arc::new(api::State::new(folder, guard::Hosts::of(addr)));
        ready(addr);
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
