//! The DDS publisher (feature `dds`): one ROS 2 node, `radartrack`, in the chosen namespace, with a
//! publisher per topic, on a thread of its own so that the network never holds up the pipeline.
//!
//! | topic                    | type                                         | QoS                          |
//! |--------------------------|----------------------------------------------|------------------------------|
//! | `<ns>/phase/twist`       | `geometry_msgs/msg/TwistWithCovarianceStamped` | reliable, keep last 10, volatile |
//! | `<ns>/doppler/twist`     | `geometry_msgs/msg/TwistWithCovarianceStamped` | reliable, keep last 10, volatile |
//! | `<ns>/points`            | `sensor_msgs/msg/PointCloud2`                 | best effort, keep last 5, volatile (sensor data) |
//! | `/diagnostics`           | `diagnostic_msgs/msg/DiagnosticArray`         | reliable, keep last 10, volatile |
//!
//! Why: a best-effort writer never matches a reliable reader, and a state estimator such as
//! robot_localization subscribes to twists with ROS 2's default (reliable) profile, so twists must be
//! reliable; they are small and every one counts. A point cloud is large and the next frame replaces it, so
//! it follows ROS 2's sensor-data profile (best effort, keep last 5): a lost cloud is not resent late, and
//! readers with the sensor-data or the default-for-`ros2 topic echo` profile both match it. Diagnostics
//! follow the default profile, which `diagnostic_aggregator` uses. Durability is volatile everywhere, as ROS
//! 2's defaults: a reader that joins late gets what is published after it matched.

use std::{
    net::IpAddr,
    sync::{
        Arc,
        atomic::{AtomicU64, Ordering},
        mpsc::{self, SyncSender, TrySendError},
    },
    thread::JoinHandle,
    time::{Duration, Instant},
};

use radartrack_core::{Point, PointClass, SpeedEstimate};
use ros2_client::{
    Context, MessageTypeName, Name, NodeName, NodeOptions, Publisher,
    dds::rustdds::DomainParticipantBuilder,
    qos::{Durability, History, Liveliness, QosProfile, Reliability, WhenFull},
};

use crate::{
    convert::{self, CaptureHealth},
    msg::{DiagnosticArray, PointCloud2, TwistWithCovarianceStamped, TypeName},
};

/// Where and how to publish.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ros2Options {
    /// Prefix of the topics, an absolute ROS 2 namespace (`/radartrack`).
    pub namespace: String,
    /// `header.frame_id` of every twist and point cloud (`radar`).
    pub frame_id: String,
    /// The DDS domain (ROS_DOMAIN_ID, 0 to 232).
    pub domain_id: u16,
    /// Publish and announce only on the interface with this address; `None`: every interface, as ROS does.
    pub interface: Option<IpAddr>,
    /// `hardware_id` of the diagnostics, e.g. the card's address or `simulated`.
    pub hardware_id: String,
}

impl Default for Ros2Options {
    fn default() -> Self {
        Self {
            namespace: DEFAULT_NAMESPACE.into(),
            frame_id: DEFAULT_FRAME_ID.into(),
            domain_id: 0,
            interface: None,
            hardware_id: String::new(),
        }
    }
}

/// Default topic prefix.
pub const DEFAULT_NAMESPACE: &str = "/radartrack";
/// Default `header.frame_id`.
pub const DEFAULT_FRAME_ID: &str = "radar";
/// The largest domain id ROS 2 accepts.
pub const MAX_DOMAIN_ID: u16 = 232;

/// What went wrong setting up the publisher.
#[derive(Debug, thiserror::Error)]
pub enum Ros2Error {
    /// A namespace that is not a valid absolute ROS 2 name.
    #[error(
        "bad ROS 2 namespace {namespace:?}: {why} (expected an absolute name such as /radartrack)"
    )]
    Namespace {
        /// What was given.
        namespace: String,
        /// Why it is refused.
        why: String,
    },
    /// An empty frame id.
    #[error("the ROS 2 frame id must not be empty")]
    FrameId,
    /// `ROS_DOMAIN_ID` is set to something other than 0 to 232.
    #[error("ROS_DOMAIN_ID={0:?} is not a domain id (expected an integer from 0 to 232)")]
    DomainId(String),
    /// The DDS participant, node, topic or publisher could not be created.
    #[error("cannot start the ROS 2 publisher: {0}")]
    Dds(String),
}

impl Ros2Options {
    /// Checks the namespace and frame id before anything is created.
    ///
    /// # Errors
    ///
    /// [`Ros2Error::Namespace`] or [`Ros2Error::FrameId`].
    pub fn validate(&self) -> Result<(), Ros2Error> {
        if !self.namespace.starts_with('/') {
            return Err(Ros2Error::Namespace {
                namespace: self.namespace.clone(),
                why: "it does not start with /".into(),
            });
        }
        let namespace = namespace_without_slash(&self.namespace);
        for base in ["points", "diagnostics"] {
            Name::new(namespace, base).map_err(|e| Ros2Error::Namespace {
                namespace: self.namespace.clone(),
                why: e.to_string(),
            })?;
        }
        if self.frame_id.is_empty() {
            return Err(Ros2Error::FrameId);
        }
        Ok(())
    }
}

/// The domain id in `ROS_DOMAIN_ID` (unset or empty: 0).
///
/// # Errors
///
/// [`Ros2Error::DomainId`] for anything but an integer from 0 to 232.
pub fn domain_id_from_env() -> Result<u16, Ros2Error> {
    match std::env::var("ROS_DOMAIN_ID") {
        Err(std::env::VarError::NotPresent) => Ok(0),
        Err(std::env::VarError::NotUnicode(v)) => {
            Err(Ros2Error::DomainId(v.to_string_lossy().into_owned()))
        }
        Ok(v) => parse_domain_id(&v),
    }
}

fn parse_domain_id(v: &str) -> Result<u16, Ros2Error> {
    let v = v.trim();
    if v.is_empty() {
        return Ok(0);
    }
    v.parse::<u16>()
        .ok()
        .filter(|&d| d <= MAX_DOMAIN_ID)
        .ok_or_else(|| Ros2Error::DomainId(v.to_owned()))
}

/// "/" stays "/", "/a/b/" becomes "/a/b".
fn namespace_without_slash(ns: &str) -> &str {
    let trimmed = ns.trim_end_matches('/');
    if trimmed.is_empty() { "/" } else { trimmed }
}

/// Sensor-data profile: best effort, keep last 5, volatile.
pub fn sensor_data_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::BestEffort)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 5 })
        .liveliness(Liveliness::Automatic)
}

/// ROS 2's default profile: reliable, keep last 10, volatile. A full send window (a reader that stopped
/// acknowledging) makes a write wait at most 20 ms on the publisher's own thread before it is dropped.
pub fn reliable_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::Reliable { when_full: WhenFull::Wait(Duration::from_millis(20)) })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
        .liveliness(Liveliness::Automatic)
}

/// Messages waiting for the publisher thread; more are dropped (and counted) rather than queued.
const QUEUE: usize = 16;

/// How often diagnostics go out.
pub const DIAGNOSTICS_PERIOD: Duration = Duration::from_secs(1);

enum Outgoing {
    Phase(TwistWithCovarianceStamped),
    Doppler(TwistWithCovarianceStamped),
    Points(PointCloud2),
    Diagnostics(DiagnosticArray),
}

/// Publishes estimates, point clouds and capture health on DDS. Every `publish_*` call returns at once:
/// the messages go to a publisher thread through a short queue, and are dropped (counted in
/// [`dropped`](Self::dropped) and in the diagnostics) when it is full.
pub struct Ros2Sink {
    tx: Option<SyncSender<Outgoing>>,
    worker: Option<JoinHandle<()>>,
    dropped: Arc<AtomicU64>,
    options: Ros2Options,
    last_diagnostics: Option<(Instant, CaptureHealth)>,
}

impl std::fmt::Debug for Ros2Sink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ros2Sink").field("options", &self.options).finish_non_exhaustive()
    }
}

/// The node's publishers, owned by the publisher thread.
struct Publishers {
    phase: Publisher<TwistWithCovarianceStamped>,
    doppler: Publisher<TwistWithCovarianceStamped>,
    points: Publisher<PointCloud2>,
    diagnostics: Publisher<DiagnosticArray>,
    // Dropped last: the node and its context keep the participant alive.
    _node: ros2_client::Node,
    _context: Context,
}

impl Ros2Sink {
    /// Joins the DDS domain and creates the node and its publishers.
    ///
    /// # Errors
    ///
    /// Bad options, or DDS could not start (no usable interface, no free port).
    pub fn start(options: Ros2Options) -> Result<Self, Ros2Error> {
        options.validate()?;
        let (tx, rx) = mpsc::sync_channel::<Outgoing>(QUEUE);
        let (ready_tx, ready_rx) = mpsc::channel::<Result<(), Ros2Error>>();
        let dropped = Arc::new(AtomicU64::new(0));
        let worker_dropped = Arc::clone(&dropped);
        let worker_options = options.clone();
        let worker = std::thread::Builder::new()
            .name("ros2-publish".into())
            .spawn(move || {
                let publishers = match Publishers::create(&worker_options) {
                    Ok(p) => {
                        let _ = ready_tx.send(Ok(()));
                        p
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return;
                    }
                };
                for message in rx {
                    if !publishers.publish(message) {
                        worker_dropped.fetch_add(1, Ordering::Relaxed);
                    }
                }
            })
            .map_err(|e| Ros2Error::Dds(format!("cannot start the publisher thread: {e}")))?;
        match ready_rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                let _ = worker.join();
                return Err(e);
            }
            Err(_) => {
                let _ = worker.join();
                return Err(Ros2Error::Dds("the publisher thread stopped while starting".into()));
            }
        }
        Ok(Self { tx: Some(tx), worker: Some(worker), dropped, options, last_diagnostics: None })
    }

    /// The options it was started with.
    pub fn options(&self) -> &Ros2Options {
        &self.options
    }

    /// Publishes the phase and Doppler twists of a frame (those it has; nothing without an estimate).
    pub fn publish_estimate(&self, e: &SpeedEstimate) {
        let (phase, doppler) = convert::twists(e, &self.options.frame_id);
        if let Some(t) = phase {
            self.send(Outgoing::Phase(t));
        }
        if let Some(t) = doppler {
            self.send(Outgoing::Doppler(t));
        }
    }

    /// Publishes a frame's point cloud, stamped with its capture time.
    pub fn publish_points(&self, stamp_s: f64, points: &[Point], labels: &[PointClass]) {
        let cloud = convert::point_cloud(stamp_s, &self.options.frame_id, points, labels);
        self.send(Outgoing::Points(cloud));
    }

    /// Publishes capture health on `/diagnostics` when [`DIAGNOSTICS_PERIOD`] has passed since the last
    /// time (and on the first call); `stamp_s` is the current time.
    pub fn publish_health(&mut self, stamp_s: f64, health: &CaptureHealth) {
        let now = Instant::now();
        if self.last_diagnostics.as_ref().is_some_and(|(at, _)| now - *at < DIAGNOSTICS_PERIOD) {
            return;
        }
        let previous = self.last_diagnostics.take().map(|(_, h)| h).unwrap_or_default();
        let mut health = health.clone();
        health.messages_dropped = self.dropped();
        let array = convert::diagnostics(stamp_s, &self.options.hardware_id, &health, &previous);
        self.send(Outgoing::Diagnostics(array));
        self.last_diagnostics = Some((now, health));
    }

    /// Messages dropped so far: queue full, or the network did not take them in time.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    fn send(&self, message: Outgoing) {
        let Some(tx) = &self.tx else { return };
        match tx.try_send(message) {
            Ok(()) => {}
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }

    /// Publishes what is queued, then leaves the domain.
    pub fn finish(mut self) {
        self.stop();
    }

    fn stop(&mut self) {
        drop(self.tx.take());
        if let Some(worker) = self.worker.take() {
            let _ = worker.join();
        }
    }
}

impl Drop for Ros2Sink {
    fn drop(&mut self) {
        self.stop();
    }
}

impl Publishers {
    fn create(options: &Ros2Options) -> Result<Self, Ros2Error> {
        let dds = |e: &dyn std::fmt::Display| Ros2Error::Dds(e.to_string());
        let mut builder = DomainParticipantBuilder::new(options.domain_id);
        if let Some(ip) = options.interface {
            builder = builder.with_only_networks([ip]);
        }
        let participant = builder.build().map_err(|e| dds(&e))?;
        let context = Context::from_domain_participant(participant).map_err(|e| dds(&e))?;
        let namespace = namespace_without_slash(&options.namespace);
        let node_name = NodeName::new(namespace, "radartrack").map_err(|e| dds(&e))?;
        let mut node = context
            .new_node(node_name, NodeOptions::new().enable_rosout(false))
            .map_err(|e| dds(&e))?;
        let name = |ns: &str, base: &str| Name::new(ns, base).map_err(|e| dds(&e));
        let phase_ns = format!("{}/phase", namespace.trim_end_matches('/'));
        let doppler_ns = format!("{}/doppler", namespace.trim_end_matches('/'));
        let twist_type = type_name::<TwistWithCovarianceStamped>();
        let reliable = reliable_qos();
        let publisher = |topic: Name, type_name: MessageTypeName, qos: &QosProfile| {
            node.create_topic(&topic, type_name, qos).map_err(|e| dds(&e))
        };
        let phase_topic = publisher(name(&phase_ns, "twist")?, twist_type.clone(), &reliable)?;
        let doppler_topic = publisher(name(&doppler_ns, "twist")?, twist_type, &reliable)?;
        let points_topic =
            publisher(name(namespace, "points")?, type_name::<PointCloud2>(), &sensor_data_qos())?;
        let diagnostics_topic =
            publisher(name("/", "diagnostics")?, type_name::<DiagnosticArray>(), &reliable)?;
        Ok(Self {
            phase: node
                .create_publisher(&phase_topic, Some(reliable.clone()))
                .map_err(|e| dds(&e))?,
            doppler: node
                .create_publisher(&doppler_topic, Some(reliable.clone()))
                .map_err(|e| dds(&e))?,
            points: node
                .create_publisher(&points_topic, Some(sensor_data_qos()))
                .map_err(|e| dds(&e))?,
            diagnostics: node
                .create_publisher(&diagnostics_topic, Some(reliable))
                .map_err(|e| dds(&e))?,
            _node: node,
            _context: context,
        })
    }

    /// Writes one message; false when it was not taken.
    fn publish(&self, message: Outgoing) -> bool {
        let result = match message {
            Outgoing::Phase(t) => self.phase.publish(t).map_err(|e| e.to_string()),
            Outgoing::Doppler(t) => self.doppler.publish(t).map_err(|e| e.to_string()),
            Outgoing::Points(c) => self.points.publish(c).map_err(|e| e.to_string()),
            Outgoing::Diagnostics(d) => self.diagnostics.publish(d).map_err(|e| e.to_string()),
        };
        match result {
            Ok(()) => true,
            Err(e) => {
                tracing::debug!("ROS 2 message dropped: {e}");
                false
            }
        }
    }
}

fn type_name<T: TypeName>() -> MessageTypeName {
    MessageTypeName::new(T::PACKAGE, T::NAME)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_refuse_bad_namespaces_and_an_empty_frame() {
        assert!(Ros2Options::default().validate().is_ok());
        let ns = |n: &str| Ros2Options { namespace: n.into(), ..Ros2Options::default() };
        assert!(ns("/robot1/radar").validate().is_ok());
        assert!(ns("/").validate().is_ok());
        for bad in ["radartrack", "/a//b", "/9lives", "/with space"] {
            let err = ns(bad).validate().unwrap_err();
            assert!(err.to_string().contains(bad), "{err}");
        }
        let no_frame = Ros2Options { frame_id: String::new(), ..Ros2Options::default() };
        assert!(matches!(no_frame.validate(), Err(Ros2Error::FrameId)));
    }

    #[test]
    fn domain_ids_are_0_to_232() {
        assert_eq!(parse_domain_id("").unwrap(), 0);
        assert_eq!(parse_domain_id("42").unwrap(), 42);
        assert_eq!(parse_domain_id(" 232 ").unwrap(), 232);
        for bad in ["233", "-1", "one", "70000"] {
            assert!(parse_domain_id(bad).unwrap_err().to_string().contains(bad));
        }
    }

    #[test]
    fn the_qos_profiles_are_the_documented_ones() {
        let s = sensor_data_qos();
        assert_eq!(s.reliability, Reliability::BestEffort);
        assert_eq!(s.history, History::KeepLast { depth: 5 });
        assert_eq!(s.durability, Durability::Volatile);
        let r = reliable_qos();
        assert!(matches!(r.reliability, Reliability::Reliable { .. }));
        assert_eq!(r.history, History::KeepLast { depth: 10 });
        assert_eq!(r.durability, Durability::Volatile);
    }
}
