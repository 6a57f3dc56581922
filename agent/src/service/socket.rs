//! The KB-API socket: a TCP listener and one reader thread plus one writer
//! thread per client. The reader frames requests (`protocol::Framer`),
//! runs each with the knowledge base locked (`api::call`) and queues the
//! answer; the writer sends answers and events in the order they were
//! queued, so an event fired by a client's own `add` may arrive before
//! that `add`'s `ok`, as with KnowledgeCore.
//!
//! The one thing to know: a subscription's callback runs inside the Kb's
//! mutation, with the Kb locked; it only queues the event for the writer
//! (and the service-wide event stream), it never touches the socket.

use super::api::{self, Session};
use super::protocol::{self, Framer};
use super::{ServiceEvent, Shared};
use std::io::{ErrorKind, Read, Write};
use std::net::{Shutdown, TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How often a blocked read wakes to look at the stop flag.
const POLL: Duration = Duration::from_millis(200);

/// Accepts clients until the service stops.
pub(super) fn serve(listener: TcpListener, shared: Arc<Shared>) {
    let mut clients: Vec<JoinHandle<()>> = Vec::new();
    for stream in listener.incoming() {
        if shared.stop.load(Ordering::SeqCst) {
            break;
        }
        let Ok(stream) = stream else { continue };
        let shared = shared.clone();
        clients.retain(|c| !c.is_finished());
        if let Ok(h) = std::thread::Builder::new()
            .name("kb-api-client".into())
            .spawn(move || client(stream, shared))
        {
            clients.push(h);
        }
    }
    for c in clients {
        let _ = c.join();
    }
}

fn client(stream: TcpStream, shared: Arc<Shared>) {
    let _ = stream.set_nodelay(true);
    let Ok(mut writer) = stream.try_clone() else {
        return;
    };
    let (tx, rx) = mpsc::channel::<String>();
    let writer_thread = std::thread::Builder::new()
        .name("kb-api-writer".into())
        .spawn(move || {
            for msg in rx {
                if writer.write_all(msg.as_bytes()).is_err() {
                    break;
                }
            }
            let _ = writer.shutdown(Shutdown::Write);
        });
    let events_tx = std::sync::Mutex::new(tx.clone());
    let broadcast = shared.events.clone();
    let sink: api::EventSink = Arc::new(move |id: &str, content, e| {
        if let Ok(tx) = events_tx.lock() {
            let _ = tx.send(protocol::event(id, &content));
        }
        let _ = broadcast.send(ServiceEvent::Kb {
            id: id.to_owned(),
            model: e.model.to_string(),
            became_true: e.became_true,
            bindings: content,
        });
    });
    let mut session = Session::new(sink, shared.event_counter.clone());
    read_loop(stream, &shared, &mut session, &tx);
    if let Ok(mut kb) = shared.kb.lock() {
        session.end(&mut kb);
    }
    drop(session);
    drop(tx);
    if let Ok(h) = writer_thread {
        let _ = h.join();
    }
}

fn read_loop(
    mut stream: TcpStream,
    shared: &Shared,
    session: &mut Session,
    tx: &mpsc::Sender<String>,
) {
    let _ = stream.set_read_timeout(Some(POLL));
    let mut framer = Framer::new(shared.options.max_request);
    let mut buf = vec![0u8; 64 * 1024];
    let mut waiting_since: Option<Instant> = None;
    loop {
        if shared.stop.load(Ordering::SeqCst) {
            return;
        }
        let n = match stream.read(&mut buf) {
            Ok(0) => {
                if let Some(e) = framer.abandon() {
                    let _ = tx.send(protocol::error(e.exception(), &e.to_string()));
                }
                return;
            }
            Ok(n) => n,
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                if let Some(since) = waiting_since
                    && since.elapsed() >= shared.options.frame_timeout
                    && let Some(e) = framer.abandon()
                {
                    let _ = tx.send(protocol::error(e.exception(), &e.to_string()));
                    waiting_since = None;
                }
                continue;
            }
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            Err(_) => return,
        };
        for frame in framer.push(&buf[..n]) {
            let answer = match frame {
                Err(e) => protocol::error(e.exception(), &e.to_string()),
                Ok(req) if req.method == "close" => return,
                Ok(req) => {
                    let result = match shared.kb.lock() {
                        Ok(mut kb) => {
                            let names = shared.names();
                            api::call(&mut kb, &names, session, &req)
                        }
                        Err(_) => Err(api::ApiError {
                            exception: "KbError",
                            message: "the knowledge base is unavailable (a thread panicked)".into(),
                        }),
                    };
                    match result {
                        Ok(v) => protocol::ok(&v),
                        Err(e) => protocol::error(e.exception, &e.message),
                    }
                }
            };
            if tx.send(answer).is_err() {
                return;
            }
        }
        waiting_since = framer
            .pending()
            .then(|| waiting_since.unwrap_or_else(Instant::now));
    }
}
