//! The live dashboard: one web page, fed with one JSON estimate per frame over Server-Sent Events.
//!
//! [`Dashboard::start`] binds an address and serves, with [tiny_http]:
//!
//! | path | what |
//! | --- | --- |
//! | `GET /` | the page (embedded; no build step) |
//! | `GET /events` | the event stream: one `data:` message per published frame, each with an `id:` |
//! | `GET /info` | [`DashboardInfo`] as JSON, plus the run id and the program version |
//! | `GET /status` | the server's own counters ([`DashboardStats`]) as JSON |
//! | `GET /dashboard.js`, `/dashboard.css`, `/uPlot.iife.min.js`, `/uPlot.min.css` | the page's code and the vendored plotting library (uPlot 1.6.32, MIT) |
//!
//! [`Dashboard::publish`] takes the frame's JSON object and never waits for a browser.
//!
//! # Design
//!
//! *Why SSE and not WebSockets:* the data flows one way, `EventSource` reconnects by itself and
//! sends `Last-Event-ID`, and it needs nothing but HTTP, so a laptop's browser can watch a
//! headless Jetson through any proxy.
//!
//! *Never blocking the pipeline:* each browser has a bounded queue filled with `try_send`; a
//! browser that falls `client_queue_len` events behind is dropped and counted (its
//! `EventSource` reconnects and resumes from the backlog). Writing to sockets happens on one
//! thread per browser.
//!
//! *Reconnects:* event ids are `{run_id}.{seq}`. A browser that reconnects to the same run gets
//! the events after its `Last-Event-ID`; a new browser, or one that comes back to a restarted
//! program, gets the last `backlog_len` events at once so its plots fill immediately. Each
//! stream starts with an `event: hello` message carrying the run id, so the page knows when to
//! clear its plots.
//!
//! *Shutdown:* dropping the [`Dashboard`] stops the dispatcher (joined), ends every stream
//! (browsers see the end of the response), and joins the writer threads within
//! [`DashboardOptions::shutdown_grace`]; a writer still blocked on a peer that does not read is
//! left detached, logged and counted. tiny_http's own accept thread ends by itself when its
//! server is dropped.
//!
//! # Event fields
//!
//! The page reads these fields of each event (absent values are `null`): `frame`,
//! `timestamp_s`, `phase_speed_mps`, `doppler_speed_mps`, `heading_deg`, `phase_sigma_mps`,
//! `doppler_sigma_mps`, `static_points`, `dynamic_points`, `complete`, `truth_speed_mps`,
//! `latency_ms`, `range_profile_db` (one number per range bin), `range_bin_m`, `points`
//! (`[{x_m, y_m, v_mps, static}]`), `stats` (`{frames, incomplete_frames, packets_lost,
//! frames_dropped, updates_dropped}`: the last two count frames the capture dropped because the
//! estimator fell behind and frames the dashboard's feed dropped unpublished, so the page tells a
//! frame the program reported dropping from one lost on the way), `doppler_bin_mps` (the configuration's Doppler bin, shown beside the speeds)
//! and, in the demo, `scene` and `scene_note` (the scene being played and what to look for). With
//! `truth_speed_mps` the page also plots each method's error against it, in mm/s.
//!
//! # Examples
//!
//! ```
//! use radartrack_cli::dashboard::{Dashboard, DashboardInfo};
//!
//! let info = DashboardInfo {
//!     title: "radartrack demo".into(),
//!     source: "simulated radar, scene corridor".into(),
//!     truth_available: true,
//! };
//! let dashboard = Dashboard::start("127.0.0.1:0".parse()?, info)?;
//! println!("dashboard at {}", dashboard.url());
//! dashboard.publish(r#"{"frame":0,"timestamp_s":0.0,"phase_speed_mps":1.02}"#);
//! # Ok::<(), anyhow::Error>(())
//! ```

mod hub;
mod server;
mod sse;
#[cfg(test)]
mod tests;

use std::net::{SocketAddr, TcpListener};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use anyhow::Context as _;

use self::hub::Hub;
use self::server::{Shared, Workers};

/// What the page shows about the run in its header, served at `GET /info`.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct DashboardInfo {
    /// The page title, e.g. `"radartrack demo"`.
    pub title: String,
    /// Where the frames come from, e.g. `"simulated radar, scene corridor"`.
    pub source: String,
    /// Whether events carry `truth_speed_mps` (simulated data); the page then plots it.
    pub truth_available: bool,
}

/// Tunables of the server; [`Default`] holds the values the CLI uses.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DashboardOptions {
    /// Recent events kept and sent to a browser when it connects (300 = 30 s at 10 frames/s).
    pub backlog_len: usize,
    /// Live events queued per browser before it is dropped as too slow (at least 1).
    pub client_queue_len: usize,
    /// Interval of the keep-alive comments that reveal dead connections.
    pub keep_alive_interval: Duration,
    /// Event streams served at once; more are answered `503` with `Retry-After`.
    pub max_clients: usize,
    /// The reconnection delay the browser is told to use, in milliseconds.
    pub retry_ms: u32,
    /// How long dropping the dashboard waits for writer threads before leaving them detached.
    pub shutdown_grace: Duration,
}

impl Default for DashboardOptions {
    fn default() -> Self {
        Self {
            backlog_len: 300,
            client_queue_len: 64,
            keep_alive_interval: Duration::from_secs(5),
            max_clients: 32,
            retry_ms: 1000,
            shutdown_grace: Duration::from_secs(1),
        }
    }
}

/// The server's own counters since it started.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub struct DashboardStats {
    /// Events published.
    pub events_published: u64,
    /// Event streams being written now.
    pub clients_connected: usize,
    /// Event streams opened since start (reconnections included).
    pub clients_served: u64,
    /// Browsers dropped because they fell `client_queue_len` events behind.
    pub clients_dropped_slow: u64,
    /// Events kept for browsers that connect next.
    pub backlog_events: usize,
}

/// A running dashboard server; see the [module docs](self). Dropping it stops the server.
#[derive(Debug)]
pub struct Dashboard {
    shared: Arc<Shared>,
    workers: Arc<Workers>,
    dispatcher: Option<JoinHandle<()>>,
    local_addr: SocketAddr,
}

impl Dashboard {
    /// Binds `addr` (port 0 picks a free port) and serves with the default [`DashboardOptions`].
    ///
    /// # Errors
    ///
    /// When the address cannot be bound (in use, not local, no permission) or the server's
    /// thread cannot be started.
    pub fn start(addr: SocketAddr, info: DashboardInfo) -> anyhow::Result<Self> {
        Self::start_with(addr, info, DashboardOptions::default())
    }

    /// Binds `addr` and serves with the given options.
    ///
    /// # Errors
    ///
    /// As [`Dashboard::start`].
    pub fn start_with(
        addr: SocketAddr,
        info: DashboardInfo,
        options: DashboardOptions,
    ) -> anyhow::Result<Self> {
        let listener = TcpListener::bind(addr)
            .with_context(|| format!("cannot serve the dashboard on {addr}"))?;
        let local_addr = listener.local_addr().context("dashboard socket has no address")?;
        let server = tiny_http::Server::from_listener(listener, None)
            .map_err(|error| anyhow::anyhow!("cannot serve the dashboard on {addr}: {error}"))?;
        let run_id = new_run_id();
        let info_json = serde_json::json!({
            "title": info.title,
            "source": info.source,
            "truth_available": info.truth_available,
            "run_id": run_id,
            "version": env!("CARGO_PKG_VERSION"),
        })
        .to_string();
        let shared = Arc::new(Shared {
            hub: Mutex::new(Hub::new(run_id, options.backlog_len, options.client_queue_len)),
            shutdown: AtomicBool::new(false),
            streams_live: AtomicUsize::new(0),
            info_json,
            options,
        });
        let workers = Arc::new(Workers::default());
        let dispatcher = {
            let shared = Arc::clone(&shared);
            let workers = Arc::clone(&workers);
            std::thread::Builder::new()
                .name("dashboard".into())
                .spawn(move || server::dispatch(server, &shared, &workers))
                .context("cannot start the dashboard thread")?
        };
        tracing::info!(%local_addr, "dashboard serving");
        Ok(Self { shared, workers, dispatcher: Some(dispatcher), local_addr })
    }

    /// The bound address (with the real port when 0 was asked for).
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// The page's address, e.g. `http://127.0.0.1:8080/`. For an unspecified bind address
    /// (`0.0.0.0`) browsers use the machine's own address instead.
    pub fn url(&self) -> String {
        format!("http://{}/", self.local_addr)
    }

    /// Broadcasts one event, a JSON object (normally one line), to every connected browser and
    /// keeps it for browsers that connect later. Never waits for a browser.
    ///
    /// The text is sent as it is: line breaks in it are framed as SSE continuation lines, so
    /// nothing in it can break the stream.
    pub fn publish(&self, event: &str) {
        self.shared.hub().publish(event);
    }

    /// The server's counters.
    pub fn stats(&self) -> DashboardStats {
        let hub = self.shared.hub();
        let counters = hub.counters();
        DashboardStats {
            events_published: counters.events_published,
            clients_connected: self.shared.streams_live.load(Ordering::Acquire),
            clients_served: counters.subscriptions,
            clients_dropped_slow: counters.dropped_slow,
            backlog_events: hub.backlog_count(),
        }
    }
}

impl Drop for Dashboard {
    fn drop(&mut self) {
        self.shared.shutdown.store(true, Ordering::Release);
        if let Some(dispatcher) = self.dispatcher.take() {
            // A panic there has been reported by the panic hook already.
            let _ = dispatcher.join();
        }
        // No subscription can happen now: ending every queue ends every stream.
        self.shared.hub().close_all();
        let detached = self.workers.join_all(self.shared.options.shutdown_grace);
        if detached > 0 {
            tracing::warn!(
                detached,
                "dashboard stopped; writers blocked on unresponsive peers left detached"
            );
        }
        tracing::debug!(addr = %self.local_addr, "dashboard stopped");
    }
}

// The pipeline publishes from its own thread while the CLI keeps the handle: both must be allowed.
const _: fn() = || {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<Dashboard>();
};

/// A run id unique enough to tell a restarted program from the one a browser last saw.
/// Time, process id and a counter, so two dashboards in one process differ too.
fn new_run_id() -> String {
    static STARTED: AtomicUsize = AtomicUsize::new(0);
    let nanos = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos());
    let count = STARTED.fetch_add(1, Ordering::Relaxed);
    format!("{:x}-{:x}-{count}", nanos & 0xffff_ffff_ffff, std::process::id())
}
