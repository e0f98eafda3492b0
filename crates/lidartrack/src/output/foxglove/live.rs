//! The live view: the writer's channels served over the Foxglove WebSocket protocol by the
//! SDK's own server, so Foxglove (Open connection → Foxglove WebSocket) shows a run as its
//! frames are processed, with exactly the schemas and topics of the MCAP file.
//!
//! The server runs on the SDK's tokio runtime in threads of its own; the frame loop only logs
//! to the channels, which costs nothing while no client subscribes. A slow client loses its
//! oldest queued messages (the SDK's backlog), never slows the run.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{Context, FoxgloveError, WebSocketServer, WebSocketServerHandle};

use crate::error::{Error, Result};

/// How often [`LiveServer::wait_for_subscriber`] looks for a subscription and the stop flag.
const WAIT_POLL: Duration = Duration::from_millis(50);

/// How long the server keeps going after the last frame while a client is connected, so the
/// messages still queued for it are sent before the connection closes (the SDK's shutdown drops
/// them).
const DRAIN: Duration = Duration::from_millis(500);

/// Counts the clients' channel subscriptions.
struct Subscriptions(Arc<AtomicUsize>);

impl ServerListener for Subscriptions {
    fn on_subscribe(&self, _client: Client, _channel: ChannelView) {
        self.0.fetch_add(1, Ordering::SeqCst);
    }

    fn on_unsubscribe(&self, _client: Client, _channel: ChannelView) {
        // Saturating: the SDK reports each unsubscription once, but never go below zero.
        let _ = self
            .0
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |n| {
                Some(n.saturating_sub(1))
            });
    }
}

/// A running Foxglove WebSocket server of one [`Context`].
pub(super) struct LiveServer {
    handle: Option<WebSocketServerHandle>,
    addr: SocketAddr,
    subscriptions: Arc<AtomicUsize>,
}

impl LiveServer {
    /// Starts serving `ctx`'s channels on `addr` (port 0: any free port, see
    /// [`LiveServer::addr`]).
    pub(super) fn start(ctx: &Arc<Context>, addr: SocketAddr) -> Result<Self> {
        let what = format!("Foxglove WebSocket {addr}");
        // The SDK joins host and port as text: an IPv6 host needs its brackets.
        let host = match addr {
            SocketAddr::V4(a) => a.ip().to_string(),
            SocketAddr::V6(a) => format!("[{}]", a.ip()),
        };
        let subscriptions = Arc::new(AtomicUsize::new(0));
        let handle = WebSocketServer::new()
            .name("lidartrack")
            .context(ctx)
            .bind(host, addr.port())
            .listener(Arc::new(Subscriptions(subscriptions.clone())))
            .start_blocking()
            .map_err(|e| match e {
                FoxgloveError::Bind(io) => Error::io(&what, io),
                other => Error::invalid(&what, format!("cannot start the server: {other}")),
            })?;
        Ok(Self {
            addr: SocketAddr::new(addr.ip(), handle.port()),
            handle: Some(handle),
            subscriptions,
        })
    }

    /// The address the server listens on (with the port it was given, if asked for port 0).
    pub(super) fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Blocks until a client has subscribed to a channel, or `stop` is set. True when a client
    /// subscribed.
    pub(super) fn wait_for_subscriber(&self, stop: Option<&AtomicBool>) -> bool {
        loop {
            if self.subscriptions.load(Ordering::SeqCst) > 0 {
                // The client subscribes to its channels in one message, handled one channel at
                // a time: a moment more, so the first frame reaches all of them.
                std::thread::sleep(WAIT_POLL);
                return true;
            }
            if stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
                return false;
            }
            std::thread::sleep(WAIT_POLL);
        }
    }

    /// Closes every connection (after [`DRAIN`] when a client is connected) and stops the
    /// server.
    pub(super) fn stop(&mut self) {
        if let Some(h) = self.handle.take() {
            if h.client_count() > 0 {
                std::thread::sleep(DRAIN);
            }
            h.stop().wait_blocking();
        }
    }
}
