//! `tcpin:HOST:PORT` (listen; every client is a peer while it is connected, at most
//! [`MAX_CLIENTS`]) and `tcpout:HOST:PORT` (connect to one server; when the connection is
//! refused or drops, try again with the shared [`Backoff`], 100 ms doubling to 5 s, for ever:
//! the daemon never exits because an autopilot or a router restarted). Each connection is
//! served by [`Streams::serve`].
//!
//! Owns only the tokio accept and connect tasks and their logging; imports the transport
//! layer, tokio, and [`Streams`] from its sibling.

use std::net::SocketAddr;
use std::sync::Arc;

use skylane_model::transport::backoff::{Backoff, CONNECT_TIMEOUT};
use skylane_model::transport::peers::MAX_CLIENTS;
use tokio::net::{TcpListener, TcpStream};
use tokio::task::JoinSet;
use tokio_util::sync::CancellationToken;

use super::LinkError;
use super::stream::Streams;

/// Binds the listening socket of a `tcpin` link (an error names the URL).
pub(super) async fn listen(url: &str, at: SocketAddr) -> Result<TcpListener, LinkError> {
    TcpListener::bind(at)
        .await
        .map_err(|cause| LinkError::Listen {
            url: url.to_owned(),
            addr: at,
            cause,
        })
}

/// Accepts clients until `cancel`, serving each; waits for them to end before it returns.
pub(super) async fn accept(
    url: String,
    listener: TcpListener,
    streams: Arc<Streams>,
    cancel: CancellationToken,
) {
    let mut clients = JoinSet::new();
    loop {
        let (stream, peer) = tokio::select! {
            _ = cancel.cancelled() => break,
            Some(_) = clients.join_next(), if !clients.is_empty() => continue,
            r = listener.accept() => match r {
                Ok(x) => x,
                Err(e) => {
                    // Out of descriptors, or a client that reset before we took it.
                    tracing::debug!("'{url}': accept failed: {e}");
                    tokio::select! {
                        _ = cancel.cancelled() => break,
                        _ = tokio::time::sleep(Backoff::MIN) => continue,
                    }
                }
            },
        };
        if streams.len() >= MAX_CLIENTS {
            tracing::warn!("'{url}': refused {peer}: {MAX_CLIENTS} clients already");
            continue;
        }
        let _ = stream.set_nodelay(true);
        tracing::info!("'{url}': client {peer} connected");
        let (s, c, u) = (streams.clone(), cancel.clone(), url.clone());
        clients.spawn(async move {
            let (r, w) = stream.into_split();
            s.serve(peer, r, w, &c).await;
            if !c.is_cancelled() {
                tracing::info!("'{u}': client {peer} gone");
            }
        });
    }
    while clients.join_next().await.is_some() {}
}

/// Connects to `server` and serves the connection, again and again, until `cancel`.
pub(super) async fn connect(
    url: String,
    server: SocketAddr,
    streams: Arc<Streams>,
    cancel: CancellationToken,
) {
    let mut backoff = Backoff::new();
    let mut down_logged = false;
    loop {
        let attempt = tokio::time::timeout(CONNECT_TIMEOUT, TcpStream::connect(server));
        let result = tokio::select! {
            _ = cancel.cancelled() => return,
            r = attempt => r,
        };
        match result {
            Ok(Ok(stream)) => {
                let _ = stream.set_nodelay(true);
                tracing::info!("'{url}': connected to {server}");
                let (r, w) = stream.into_split();
                streams.serve(server, r, w, &cancel).await;
                if cancel.is_cancelled() {
                    return;
                }
                tracing::warn!("'{url}': connection to {server} lost; reconnecting");
                backoff.reset();
                down_logged = true;
            }
            Ok(Err(e)) => {
                if !down_logged {
                    tracing::warn!("'{url}': cannot connect to {server}: {e}; retrying");
                    down_logged = true;
                }
            }
            Err(_) => {
                if !down_logged {
                    tracing::warn!("'{url}': no answer from {server}; retrying");
                    down_logged = true;
                }
            }
        }
        tokio::select! {
            _ = cancel.cancelled() => return,
            _ = tokio::time::sleep(backoff.wait()) => {}
        }
        // An attempt that fails again waits twice as long; one that connects resets the wait.
        backoff.failed();
    }
}
