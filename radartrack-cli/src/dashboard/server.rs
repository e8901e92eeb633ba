//! The HTTP side: routing, the embedded assets, the event-stream writer, and the worker threads.
//!
//! One dispatcher thread takes requests from tiny_http; every response is written on a worker
//! thread of its own, so a peer that stops reading never stalls the dispatcher or `publish`.

use std::borrow::Cow;
use std::io::Write;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use tiny_http::{HTTPVersion, Method, Request};

use super::DashboardOptions;
use super::hub::{Hub, Subscription};
use super::sse::{self, SseStream};

/// How often the dispatcher looks at the shutdown flag while no request comes.
const DISPATCH_POLL: Duration = Duration::from_millis(100);

/// A file served from the binary.
struct Asset {
    path: &'static str,
    content_type: &'static str,
    body: &'static [u8],
}

/// The page and what it loads; no build step, everything embedded.
const ASSETS: &[Asset] = &[
    Asset {
        path: "/",
        content_type: "text/html; charset=utf-8",
        body: include_bytes!("../../assets/index.html"),
    },
    Asset {
        path: "/index.html",
        content_type: "text/html; charset=utf-8",
        body: include_bytes!("../../assets/index.html"),
    },
    Asset {
        path: "/dashboard.js",
        content_type: "text/javascript; charset=utf-8",
        body: include_bytes!("../../assets/dashboard.js"),
    },
    Asset {
        path: "/dashboard.css",
        content_type: "text/css; charset=utf-8",
        body: include_bytes!("../../assets/dashboard.css"),
    },
    Asset {
        path: "/uPlot.iife.min.js",
        content_type: "text/javascript; charset=utf-8",
        body: include_bytes!("../../assets/uPlot.iife.min.js"),
    },
    Asset {
        path: "/uPlot.min.css",
        content_type: "text/css; charset=utf-8",
        body: include_bytes!("../../assets/uPlot.min.css"),
    },
];

/// State shared by the dashboard handle, the dispatcher and the workers.
#[derive(Debug)]
pub(super) struct Shared {
    /// The broadcast state; locked briefly by `publish`, new clients and statistics.
    pub(super) hub: Mutex<Hub>,
    /// Set when the dashboard is dropped.
    pub(super) shutdown: AtomicBool,
    /// Event streams being written right now.
    pub(super) streams_live: AtomicUsize,
    /// `GET /info`, serialised once.
    pub(super) info_json: String,
    /// Tunables.
    pub(super) options: DashboardOptions,
}

impl Shared {
    /// The hub, even if a thread panicked while holding it: its state stays consistent because
    /// every mutation is a single push, pop or retain.
    pub(super) fn hub(&self) -> MutexGuard<'_, Hub> {
        self.hub.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// Worker threads, counted so that shutdown can wait for them with a deadline.
#[derive(Debug, Default)]
pub(super) struct Workers {
    handles: Mutex<Vec<JoinHandle<()>>>,
    live: Arc<(Mutex<usize>, Condvar)>,
}

/// Decrements the live count when a worker ends, even by a panic.
struct LiveGuard(Arc<(Mutex<usize>, Condvar)>);

impl Drop for LiveGuard {
    fn drop(&mut self) {
        let (count, ended) = &*self.0;
        let mut count = count.lock().unwrap_or_else(PoisonError::into_inner);
        *count = count.saturating_sub(1);
        ended.notify_all();
    }
}

impl Workers {
    /// Runs `work` on a new thread; handles of finished workers are reaped here, so the list
    /// stays as long as the number of open connections.
    pub(super) fn spawn(&self, name: &str, work: impl FnOnce() + Send + 'static) {
        let mut handles = self.handles.lock().unwrap_or_else(PoisonError::into_inner);
        let (finished, running): (Vec<_>, Vec<_>) =
            handles.drain(..).partition(JoinHandle::is_finished);
        *handles = running;
        for handle in finished {
            // A worker's panic has been reported by the panic hook already.
            let _ = handle.join();
        }
        let (count, _) = &*self.live;
        *count.lock().unwrap_or_else(PoisonError::into_inner) += 1;
        let guard = LiveGuard(Arc::clone(&self.live));
        let spawned = thread::Builder::new().name(name.to_owned()).spawn(move || {
            let _guard = guard;
            work();
        });
        match spawned {
            Ok(handle) => handles.push(handle),
            // The closure, its guard and its request are dropped: tiny_http answers 500.
            Err(error) => tracing::warn!(%error, "dashboard: cannot start a worker thread"),
        }
    }

    /// Waits up to `grace` for every worker to end and joins them; returns how many were still
    /// running (blocked writing to a peer that does not read) and are left detached.
    pub(super) fn join_all(&self, grace: Duration) -> usize {
        let deadline = Instant::now() + grace;
        let (count, ended) = &*self.live;
        let mut live = count.lock().unwrap_or_else(PoisonError::into_inner);
        while *live > 0 {
            let now = Instant::now();
            if now >= deadline {
                break;
            }
            live =
                ended.wait_timeout(live, deadline - now).unwrap_or_else(PoisonError::into_inner).0;
        }
        drop(live);
        let handles =
            std::mem::take(&mut *self.handles.lock().unwrap_or_else(PoisonError::into_inner));
        let mut detached = 0;
        for handle in handles {
            if handle.is_finished() {
                let _ = handle.join();
            } else {
                detached += 1;
            }
        }
        detached
    }
}

/// Takes requests until shutdown; dropping the server afterwards closes the listening socket.
pub(super) fn dispatch(server: tiny_http::Server, shared: &Arc<Shared>, workers: &Workers) {
    while !shared.shutdown.load(Ordering::Acquire) {
        match server.recv_timeout(DISPATCH_POLL) {
            Ok(Some(request)) => route(request, shared, workers),
            Ok(None) => {}
            Err(error) => {
                tracing::warn!(%error, "dashboard: accepting connections failed; no longer serving");
                break;
            }
        }
    }
}

/// A complete response, written raw so that it can say `Connection: close`.
///
/// tiny_http refuses to set that header itself, and a kept-alive connection would be served by
/// a tiny_http thread that outlives the dashboard: a browser reusing it after a restart in the
/// same process would wait forever. The dashboard makes a handful of requests per page, so one
/// connection per request costs nothing.
struct Reply {
    status: u16,
    content_type: &'static str,
    body: Cow<'static, [u8]>,
    extra_headers: &'static str,
}

impl Reply {
    fn new(status: u16, content_type: &'static str, body: impl Into<Cow<'static, [u8]>>) -> Self {
        Self { status, content_type, body: body.into(), extra_headers: "" }
    }

    fn text(status: u16, body: &'static str) -> Self {
        Self::new(status, "text/plain; charset=utf-8", body.as_bytes())
    }

    fn json(body: String) -> Self {
        Self::new(200, "application/json", body.into_bytes())
    }

    fn with_headers(self, extra_headers: &'static str) -> Self {
        Self { extra_headers, ..self }
    }

    fn write(&self, mut writer: impl Write, with_body: bool) -> std::io::Result<()> {
        let reason = match self.status {
            200 => "OK",
            204 => "No Content",
            404 => "Not Found",
            405 => "Method Not Allowed",
            503 => "Service Unavailable",
            _ => "",
        };
        write!(
            writer,
            "HTTP/1.1 {} {reason}\r\nContent-Type: {}\r\nContent-Length: {}\r\n\
             Cache-Control: no-cache\r\nX-Content-Type-Options: nosniff\r\n\
             Connection: close\r\n{}\r\n",
            self.status,
            self.content_type,
            self.body.len(),
            self.extra_headers,
        )?;
        if with_body {
            writer.write_all(&self.body)?;
        }
        writer.flush()
    }
}

fn route(request: Request, shared: &Arc<Shared>, workers: &Workers) {
    let path = request.url().split(['?', '#']).next().unwrap_or("/").to_owned();
    let with_body = *request.method() != Method::Head;
    let readable = matches!(request.method(), Method::Get | Method::Head);
    if readable && path == "/events" {
        start_stream(request, shared, workers);
        return;
    }
    let reply = if !readable {
        Reply::text(405, "method not allowed: the dashboard only answers GET")
            .with_headers("Allow: GET, HEAD\r\n")
    } else if let Some(asset) = ASSETS.iter().find(|asset| asset.path == path) {
        Reply::new(200, asset.content_type, asset.body)
    } else if path == "/info" {
        Reply::json(shared.info_json.clone())
    } else if path == "/status" {
        Reply::json(status_json(shared))
    } else if path == "/favicon.ico" {
        Reply::new(204, "image/x-icon", &[][..])
    } else {
        Reply::text(404, "not found: the dashboard serves /, /events, /info and /status")
    };
    send(request, reply, with_body, workers);
}

/// Writes `reply` on a worker thread; the peer may have gone, and nothing is to be done then.
fn send(request: Request, reply: Reply, with_body: bool, workers: &Workers) {
    workers.spawn("dashboard-http", move || {
        let _ = reply.write(request.into_writer(), with_body);
    });
}

fn start_stream(request: Request, shared: &Arc<Shared>, workers: &Workers) {
    let live = shared.streams_live.fetch_add(1, Ordering::AcqRel);
    if live >= shared.options.max_clients {
        shared.streams_live.fetch_sub(1, Ordering::AcqRel);
        tracing::warn!(live, "dashboard: too many event streams; refusing one more");
        let reply = Reply::text(503, "too many dashboard clients; retry later")
            .with_headers("Retry-After: 5\r\n");
        send(request, reply, true, workers);
        return;
    }
    let last_event_id = request
        .headers()
        .iter()
        .find(|h| h.field.equiv("Last-Event-ID"))
        .map(|h| h.value.as_str().to_owned());
    // Subscribing here, on the dispatcher, means that no client registers after shutdown began.
    let (subscription, run_id) = {
        let mut hub = shared.hub();
        (hub.subscribe(last_event_id.as_deref()), hub.run_id().to_owned())
    };
    let live = StreamCount(Arc::clone(shared));
    workers.spawn("dashboard-sse", move || {
        let chunked = *request.http_version() != HTTPVersion(1, 0);
        let writer = request.into_writer();
        stream_events(writer, chunked, &subscription, &run_id, &live.0.options);
        drop(live);
    });
}

/// Counts one event stream in `streams_live` until dropped (also when its thread cannot start).
struct StreamCount(Arc<Shared>);

impl Drop for StreamCount {
    fn drop(&mut self) {
        self.0.streams_live.fetch_sub(1, Ordering::AcqRel);
    }
}

/// Writes one client's event stream until its queue is disconnected or a write fails.
pub(super) fn stream_events<W: Write>(
    writer: W,
    chunked: bool,
    subscription: &Subscription,
    run_id: &str,
    options: &DashboardOptions,
) {
    let Ok(mut stream) = SseStream::start(writer, chunked) else { return };
    let hello = format!(r#"{{"run_id":"{run_id}"}}"#);
    let mut first = sse::retry(options.retry_ms);
    first.push_str(&sse::frame(Some("hello"), None, &hello));
    let mut result = stream.write(&first);
    for event in &subscription.backlog {
        if result.is_err() {
            return;
        }
        result = stream.write(&event.framed);
    }
    if result.and_then(|()| stream.flush()).is_err() {
        return;
    }
    loop {
        let result = match subscription.events.recv_timeout(options.keep_alive_interval) {
            Ok(event) => {
                let mut result = stream.write(&event.framed);
                // Batch whatever else is queued into the same flush.
                while let (Ok(()), Ok(event)) = (&result, subscription.events.try_recv()) {
                    result = stream.write(&event.framed);
                }
                result
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => stream.write(sse::KEEP_ALIVE),
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
        };
        if result.and_then(|()| stream.flush()).is_err() {
            // The peer is gone; the hub forgets its queue at the next publish.
            return;
        }
    }
    let _ = stream.finish();
}

fn status_json(shared: &Shared) -> String {
    let (counters, clients, backlog) = {
        let hub = shared.hub();
        (hub.counters(), hub.client_count(), hub.backlog_count())
    };
    serde_json::json!({
        "events_published": counters.events_published,
        "clients_connected": shared.streams_live.load(Ordering::Acquire),
        "client_queues": clients,
        "clients_served": counters.subscriptions,
        "clients_dropped_slow": counters.dropped_slow,
        "backlog_events": backlog,
    })
    .to_string()
}
