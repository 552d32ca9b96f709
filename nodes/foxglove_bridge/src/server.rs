//! The WebSocket side: a listener thread that accepts connections, and one thread per client
//! that does the handshake (subprotocol `foxglove.websocket.v1` required), passes the
//! client's text messages to the [`Hub`] and writes what the hub queued for it.
//!
//! A client's queue is bounded ([`QUEUE_DEPTH`]): a client that cannot keep up loses
//! messages (counted, logged when it leaves) and never slows the DDS side.

use std::io::ErrorKind;
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{sync_channel, Receiver};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::http::{HeaderValue, StatusCode};
use tungstenite::{Error as WsError, Message, WebSocket};

use crate::{Hub, Outgoing, SUBPROTOCOL};

/// Messages queued per client before new ones are dropped (about 2 s of every topic of the
/// suite at lock-step speed).
pub const QUEUE_DEPTH: usize = 8192;

/// How long a client thread waits for the client's next message before it looks at its
/// queue again: the added latency of a forwarded message, at most.
const READ_SLICE: Duration = Duration::from_millis(5);

/// A client that takes no data for this long is dropped.
const WRITE_TIMEOUT: Duration = Duration::from_secs(5);

/// The hub, locked (a panic in another thread leaves it usable).
pub fn lock(hub: &Mutex<Hub>) -> MutexGuard<'_, Hub> {
    hub.lock().unwrap_or_else(|p| p.into_inner())
}

/// Serves connections on `listener` until `stop` is set.
pub fn spawn(
    listener: TcpListener,
    hub: Arc<Mutex<Hub>>,
    stop: Arc<AtomicBool>,
) -> std::io::Result<JoinHandle<()>> {
    listener.set_nonblocking(true)?;
    std::thread::Builder::new()
        .name("foxglove-listen".into())
        .spawn(move || {
            let mut clients: Vec<JoinHandle<()>> = Vec::new();
            while !stop.load(Ordering::Relaxed) {
                match listener.accept() {
                    Ok((stream, peer)) => {
                        let (hub, stop) = (hub.clone(), stop.clone());
                        let t = std::thread::Builder::new()
                            .name(format!("foxglove-{peer}"))
                            .spawn(move || serve_client(stream, peer.to_string(), &hub, &stop));
                        match t {
                            Ok(t) => clients.push(t),
                            Err(e) => log::error!("cannot start a thread for {peer}: {e}"),
                        }
                    }
                    Err(e) if e.kind() == ErrorKind::WouldBlock => {
                        std::thread::sleep(Duration::from_millis(50));
                    }
                    Err(e) => {
                        log::warn!("accept: {e}");
                        std::thread::sleep(Duration::from_millis(50));
                    }
                }
                clients.retain(|t| !t.is_finished());
            }
            for t in clients {
                let _ = t.join();
            }
        })
}

fn serve_client(stream: TcpStream, peer: String, hub: &Mutex<Hub>, stop: &AtomicBool) {
    if let Err(e) = stream
        .set_nonblocking(false)
        .and_then(|()| stream.set_read_timeout(Some(WRITE_TIMEOUT)))
        .and_then(|()| stream.set_write_timeout(Some(WRITE_TIMEOUT)))
    {
        log::warn!("{peer}: {e}");
        return;
    }
    let _ = stream.set_nodelay(true);
    let mut ws = match tungstenite::accept_hdr(stream, select_subprotocol) {
        Ok(ws) => ws,
        Err(e) => {
            log::warn!("{peer}: handshake refused or failed: {e}");
            return;
        }
    };
    if let Err(e) = ws.get_ref().set_read_timeout(Some(READ_SLICE)) {
        log::warn!("{peer}: {e}");
        return;
    }
    let (tx, rx) = sync_channel(QUEUE_DEPTH);
    let id = lock(hub).connect(tx);
    log::info!("client {id} connected from {peer}");
    let reason = session(&mut ws, id, hub, &rx, stop);
    let dropped = lock(hub).disconnect(id);
    let _ = ws.close(None);
    let _ = ws.flush();
    if dropped > 0 {
        log::warn!(
            "client {id} ({peer}) left ({reason}); {dropped} messages dropped, it was too slow"
        );
    } else {
        log::info!("client {id} ({peer}) left ({reason})");
    }
}

/// Accepts the handshake only if the client offers the protocol's subprotocol, and selects
/// it.
#[allow(clippy::result_large_err)]
fn select_subprotocol(req: &Request, mut resp: Response) -> Result<Response, ErrorResponse> {
    let offered = req
        .headers()
        .get_all("Sec-WebSocket-Protocol")
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|p| p.trim() == SUBPROTOCOL);
    if offered {
        resp.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            HeaderValue::from_static(SUBPROTOCOL),
        );
        Ok(resp)
    } else {
        let mut err = ErrorResponse::new(Some(format!("subprotocol {SUBPROTOCOL} required")));
        *err.status_mut() = StatusCode::BAD_REQUEST;
        Err(err)
    }
}

/// Runs one client until it leaves, fails or `stop`; why it ended.
fn session(
    ws: &mut WebSocket<TcpStream>,
    id: u64,
    hub: &Mutex<Hub>,
    rx: &Receiver<Outgoing>,
    stop: &AtomicBool,
) -> String {
    loop {
        if stop.load(Ordering::Relaxed) {
            return "server stopping".into();
        }
        match ws.read() {
            Ok(Message::Text(t)) => lock(hub).handle(id, t.as_str()),
            Ok(Message::Close(_)) => return "closed by the client".into(),
            // Client publishing is not offered; pings are answered by tungstenite.
            Ok(_) => {}
            Err(WsError::Io(e))
                if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
            Err(WsError::ConnectionClosed | WsError::AlreadyClosed) => {
                return "connection closed".into()
            }
            Err(e) => return format!("read: {e}"),
        }
        let mut wrote = false;
        while let Ok(out) = rx.try_recv() {
            let msg = match out {
                Outgoing::Text(t) => Message::text(t),
                Outgoing::Binary(b) => Message::binary(b),
            };
            if let Err(e) = ws.write(msg) {
                return format!("write: {e}");
            }
            wrote = true;
        }
        if wrote {
            if let Err(e) = ws.flush() {
                return format!("write: {e}");
            }
        }
    }
}
