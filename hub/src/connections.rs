//! The hub's HTTP/1.1 listener: hyper connections with the limits that
//! keep one client from exhausting the hub ([`ConnLimits`]).
//!
//! - A request's headers must arrive within `header_timeout` (hyper's
//!   header read timeout), else the connection is closed.
//! - A connection with no request in flight and no byte read or written
//!   for `idle_timeout` is closed.
//! - A request body must keep coming: no gap longer than `body_timeout`
//!   between its bytes and, once `body_timeout` has passed, at least
//!   `min_body_rate` bytes a second on average; else the request is
//!   answered `request_timeout` 408 ([`body_timed_out`]) and the
//!   connection closed.
//! - At most `max_connections` connections are served. When they are all
//!   taken, the one idle the longest is closed to make room; when none is
//!   idle, up to [`OVERFLOW`] more are served by a stand-in that answers
//!   `GET /healthz` as usual and everything else `unavailable` 503 with
//!   `Retry-After`, then closes. Beyond that a connection is closed at
//!   once.
//!
//! The one thing to know before changing it: "in flight" is counted by the
//! service wrapper from a request's arrival to its response's headers;
//! a streamed response (events) counts as activity through its writes, so
//! an event stream's keep-alive comments keep it open.

use crate::http::{ApiError, AppState, app};
use axum::body::Body;
use axum::http::{Request, Response};
use bytes::Bytes;
use http_body::{Body as HttpBody, Frame, SizeHint};
use hyper::body::Incoming;
use hyper_util::rt::{TokioIo, TokioTimer};
use std::collections::HashMap;
use std::future::Future;
use std::pin::Pin;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::{Duration, Instant};
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tower::ServiceExt;

/// How many connections beyond `max_connections` the stand-in serves.
pub const OVERFLOW: usize = 64;

/// Seconds a client is told to wait when every connection is taken.
pub const RETRY_AFTER_SECONDS: u64 = 1;

/// Connection and request-reading limits of `hub serve`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConnLimits {
    /// Most connections served at once (keep it below `ulimit -n`).
    pub max_connections: usize,
    /// Longest wait for a request's headers.
    pub header_timeout: Duration,
    /// Longest a connection may sit with no request in flight.
    pub idle_timeout: Duration,
    /// Longest gap between a request body's bytes, and the grace period
    /// before `min_body_rate` applies.
    pub body_timeout: Duration,
    /// Slowest average rate a body may arrive at, in bytes per second.
    pub min_body_rate: u64,
}

impl ConnLimits {
    /// The documented defaults: 512 connections, 10 s for headers, 60 s
    /// idle, 10 s between body bytes, 1,024 bytes/s.
    pub const DEFAULT: ConnLimits = ConnLimits {
        max_connections: 512,
        header_timeout: Duration::from_secs(10),
        idle_timeout: Duration::from_secs(60),
        body_timeout: Duration::from_secs(10),
        min_body_rate: 1024,
    };
}

impl Default for ConnLimits {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// One served connection as the registry sees it.
#[derive(Debug)]
struct Conn {
    /// Requests between arrival and response headers.
    active: AtomicUsize,
    /// Last byte read or written, in ms since `epoch`.
    last_io: AtomicU64,
    epoch: Instant,
    close: tokio::sync::Notify,
}

impl Conn {
    fn new() -> Conn {
        Conn {
            active: AtomicUsize::new(0),
            last_io: AtomicU64::new(0),
            epoch: Instant::now(),
            close: tokio::sync::Notify::new(),
        }
    }

    fn touch(&self) {
        let ms = self.epoch.elapsed().as_millis() as u64;
        self.last_io.store(ms, Ordering::Relaxed);
    }

    fn idle_for(&self) -> Option<Duration> {
        if self.active.load(Ordering::Acquire) > 0 {
            return None;
        }
        let now = self.epoch.elapsed().as_millis() as u64;
        Some(Duration::from_millis(
            now.saturating_sub(self.last_io.load(Ordering::Relaxed)),
        ))
    }
}

/// Where a new connection goes.
enum Admission {
    Serve(u64, Arc<Conn>),
    Overflow,
    Refuse,
}

#[derive(Debug, Default)]
struct Registry {
    conns: Mutex<HashMap<u64, Arc<Conn>>>,
    next: AtomicU64,
    overflow: AtomicUsize,
}

impl Registry {
    fn admit(&self, max: usize) -> Admission {
        let mut conns = self.conns.lock().unwrap_or_else(|e| e.into_inner());
        if conns.len() >= max {
            // Make room by closing the connection idle the longest.
            let idlest = conns
                .iter()
                .filter_map(|(id, c)| c.idle_for().map(|d| (d, *id)))
                .max();
            match idlest {
                Some((_, id)) => {
                    if let Some(c) = conns.remove(&id) {
                        c.close.notify_one();
                    }
                }
                None => {
                    return if self.overflow.fetch_add(1, Ordering::AcqRel) < OVERFLOW {
                        Admission::Overflow
                    } else {
                        self.overflow.fetch_sub(1, Ordering::AcqRel);
                        Admission::Refuse
                    };
                }
            }
        }
        let id = self.next.fetch_add(1, Ordering::Relaxed);
        let conn = Arc::new(Conn::new());
        conns.insert(id, Arc::clone(&conn));
        Admission::Serve(id, conn)
    }

    fn leave(&self, id: u64) {
        self.conns
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .remove(&id);
    }

    fn len(&self) -> usize {
        self.conns.lock().unwrap_or_else(|e| e.into_inner()).len()
    }
}

/// A socket that records when bytes last moved.
struct Tracked {
    inner: TcpStream,
    conn: Option<Arc<Conn>>,
}

impl AsyncRead for Tracked {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<std::io::Result<()>> {
        let before = buf.filled().len();
        let r = Pin::new(&mut self.inner).poll_read(cx, buf);
        if buf.filled().len() > before
            && let Some(c) = &self.conn
        {
            c.touch();
        }
        r
    }
}

impl AsyncWrite for Tracked {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        data: &[u8],
    ) -> Poll<std::io::Result<usize>> {
        let r = Pin::new(&mut self.inner).poll_write(cx, data);
        if let (Poll::Ready(Ok(n)), Some(c)) = (&r, &self.conn)
            && *n > 0
        {
            c.touch();
        }
        r
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        Pin::new(&mut self.inner).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        Pin::new(&mut self.inner).poll_shutdown(cx)
    }
}

/// A request body cut off when it stalls or trickles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error(
    "the request body came too slowly: more than {gap_s} s without a byte, or under {min_rate} bytes/s after the first {gap_s} s"
)]
pub struct BodyTimeout {
    pub gap_s: u64,
    pub min_rate: u64,
}

/// The [`BodyTimeout`] somewhere in an error's sources, if any.
pub fn body_timed_out(e: &(dyn std::error::Error + 'static)) -> Option<BodyTimeout> {
    let mut cur = Some(e);
    while let Some(e) = cur {
        if let Some(t) = e.downcast_ref::<BodyTimeout>() {
            return Some(*t);
        }
        cur = e.source();
    }
    None
}

/// A body with the gap and rate limits of [`ConnLimits`].
struct TimedBody {
    inner: Incoming,
    limits: ConnLimits,
    started: Instant,
    received: u64,
    gap: Pin<Box<tokio::time::Sleep>>,
}

impl TimedBody {
    fn new(inner: Incoming, limits: ConnLimits) -> Self {
        TimedBody {
            inner,
            limits,
            started: Instant::now(),
            received: 0,
            gap: Box::pin(tokio::time::sleep(limits.body_timeout)),
        }
    }

    fn error(&self) -> BodyTimeout {
        BodyTimeout {
            gap_s: self.limits.body_timeout.as_secs(),
            min_rate: self.limits.min_body_rate,
        }
    }
}

impl HttpBody for TimedBody {
    type Data = Bytes;
    type Error = Box<dyn std::error::Error + Send + Sync>;

    fn poll_frame(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Bytes>, Self::Error>>> {
        match Pin::new(&mut self.inner).poll_frame(cx) {
            Poll::Ready(Some(Ok(frame))) => {
                if let Some(d) = frame.data_ref() {
                    self.received += d.len() as u64;
                }
                let elapsed = self.started.elapsed();
                if elapsed > self.limits.body_timeout {
                    let secs = elapsed.as_secs_f64();
                    if (self.received as f64) < self.limits.min_body_rate as f64 * secs {
                        return Poll::Ready(Some(Err(Box::new(self.error()))));
                    }
                }
                let next = tokio::time::Instant::now() + self.limits.body_timeout;
                self.gap.as_mut().reset(next);
                Poll::Ready(Some(Ok(frame)))
            }
            Poll::Ready(Some(Err(e))) => Poll::Ready(Some(Err(Box::new(e)))),
            Poll::Ready(None) => Poll::Ready(None),
            Poll::Pending => match self.gap.as_mut().poll(cx) {
                Poll::Ready(()) => Poll::Ready(Some(Err(Box::new(self.error())))),
                Poll::Pending => Poll::Pending,
            },
        }
    }

    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }

    fn size_hint(&self) -> SizeHint {
        self.inner.size_hint()
    }
}

/// Counts a request as in flight until its response headers.
struct InFlight(Arc<Conn>);

impl InFlight {
    fn new(conn: &Arc<Conn>) -> Self {
        conn.active.fetch_add(1, Ordering::AcqRel);
        conn.touch();
        InFlight(Arc::clone(conn))
    }
}

impl Drop for InFlight {
    fn drop(&mut self) {
        self.0.touch();
        self.0.active.fetch_sub(1, Ordering::AcqRel);
    }
}

/// The stand-in's answer: `/healthz` as usual, else 503.
async fn overflow_answer(hub: AppState, req: Request<Body>, limits: ConnLimits) -> Response<Body> {
    if req.uri().path() == "/healthz" {
        let router = app(hub);
        match router.oneshot(req).await {
            Ok(r) => r,
            Err(never) => match never {},
        }
    } else {
        let mut r = axum::response::IntoResponse::into_response(ApiError::unavailable(
            format!(
                "the hub serves its limit of {} connections; retry shortly",
                limits.max_connections
            ),
            RETRY_AFTER_SECONDS,
        ));
        r.headers_mut().insert(
            axum::http::header::CONNECTION,
            axum::http::HeaderValue::from_static("close"),
        );
        r
    }
}

/// Serves `hub` on `listener` within `limits` until `stop` resolves, then
/// stops accepting, lets in-flight requests finish and closes idle
/// connections; returns once every connection is closed.
pub async fn serve(
    listener: TcpListener,
    hub: AppState,
    limits: ConnLimits,
    stop: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let registry = Arc::new(Registry::default());
    let (stopping, _) = tokio::sync::watch::channel(false);
    let mut tasks = tokio::task::JoinSet::new();
    let router = app(Arc::clone(&hub));
    tokio::pin!(stop);
    loop {
        let accepted = tokio::select! {
            r = listener.accept() => r,
            () = &mut stop => break,
        };
        // Reap finished connection tasks as we go.
        while tasks.try_join_next().is_some() {}
        let stream = match accepted {
            Ok((s, _)) => s,
            Err(e) => {
                // Out of descriptors or a reset during the handshake: the
                // listener stays; wait a moment rather than spin.
                tracing::warn!(error = %e, connections = registry.len(), "accept failed");
                tokio::time::sleep(Duration::from_millis(50)).await;
                continue;
            }
        };
        let _ = stream.set_nodelay(true);
        match registry.admit(limits.max_connections) {
            Admission::Refuse => drop(stream),
            Admission::Overflow => {
                let (hub, registry) = (Arc::clone(&hub), Arc::clone(&registry));
                tasks.spawn(async move {
                    let service = hyper::service::service_fn(move |req: Request<Incoming>| {
                        let req = req.map(Body::new);
                        let hub = Arc::clone(&hub);
                        async move {
                            Ok::<_, std::convert::Infallible>(
                                overflow_answer(hub, req, limits).await,
                            )
                        }
                    });
                    let io = TokioIo::new(Tracked {
                        inner: stream,
                        conn: None,
                    });
                    let conn = hyper::server::conn::http1::Builder::new()
                        .timer(TokioTimer::new())
                        .header_read_timeout(Duration::from_secs(2))
                        .keep_alive(false)
                        .serve_connection(io, service);
                    let _ = tokio::time::timeout(Duration::from_secs(5), conn).await;
                    registry.overflow.fetch_sub(1, Ordering::AcqRel);
                });
            }
            Admission::Serve(id, conn) => {
                let router = router.clone();
                let registry = Arc::clone(&registry);
                let mut stop_rx = stopping.subscribe();
                tasks.spawn(async move {
                    let for_service = Arc::clone(&conn);
                    let service = hyper::service::service_fn(move |req: Request<Incoming>| {
                        let in_flight = InFlight::new(&for_service);
                        let req = req.map(|b| Body::new(TimedBody::new(b, limits)));
                        let router = router.clone();
                        async move {
                            let response = match router.oneshot(req).await {
                                Ok(r) => r,
                                Err(never) => match never {},
                            };
                            drop(in_flight);
                            Ok::<_, std::convert::Infallible>(response)
                        }
                    });
                    let io = TokioIo::new(Tracked {
                        inner: stream,
                        conn: Some(Arc::clone(&conn)),
                    });
                    let served = hyper::server::conn::http1::Builder::new()
                        .timer(TokioTimer::new())
                        .header_read_timeout(limits.header_timeout)
                        .keep_alive(true)
                        .serve_connection(io, service)
                        .with_upgrades();
                    tokio::pin!(served);
                    let mut closing = false;
                    loop {
                        let idle_check =
                            tokio::time::sleep(limits.idle_timeout.min(Duration::from_secs(1)));
                        tokio::select! {
                            _ = served.as_mut() => break,
                            () = conn.close.notified(), if !closing => {
                                closing = true;
                                served.as_mut().graceful_shutdown();
                            }
                            _ = stop_rx.changed(), if !closing => {
                                closing = true;
                                served.as_mut().graceful_shutdown();
                            }
                            () = idle_check, if !closing => {
                                if conn.idle_for().is_some_and(|d| d >= limits.idle_timeout) {
                                    closing = true;
                                    served.as_mut().graceful_shutdown();
                                }
                            }
                        }
                    }
                    registry.leave(id);
                });
            }
        }
    }
    drop(listener);
    stopping.send_replace(true);
    while tasks.join_next().await.is_some() {}
    Ok(())
}
