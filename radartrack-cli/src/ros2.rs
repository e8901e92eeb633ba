//! `--ros2`: publishing estimates, point clouds and capture health on DDS for ROS 2 (feature `ros2`; see
//! the radartrack-ros2 crate for the topics, types and QoS). Without the feature the flags still parse, and
//! `--ros2` is a usage error that says how to build with it.

use std::net::IpAddr;

use clap::Args;

/// The ROS 2 flags of `run`, `demo` and `estimate`.
#[derive(Debug, Args, Clone)]
pub(crate) struct Ros2Args {
    /// Publish on ROS 2 (DDS, domain from ROS_DOMAIN_ID): twists on NS/phase/twist and NS/doppler/twist,
    /// the point cloud on NS/points, capture health on /diagnostics; estimate replays at the recording's pace.
    #[arg(long)]
    pub(crate) ros2: bool,
    /// Topic prefix (an absolute ROS 2 namespace).
    #[arg(long, default_value = "/radartrack", value_name = "NS", requires = "ros2")]
    pub(crate) ros2_namespace: String,
    /// header.frame_id of the twists and the point cloud.
    #[arg(long, default_value = "radar", value_name = "ID", requires = "ros2")]
    pub(crate) ros2_frame_id: String,
    /// Use only the network interface with this address (e.g. 127.0.0.1); default: every interface.
    #[arg(long, value_name = "ADDR", requires = "ros2")]
    pub(crate) ros2_interface: Option<IpAddr>,
}

pub(crate) use imp::Ros2Out;

#[cfg(feature = "ros2")]
mod imp {
    use radartrack_core::{Pipeline, SpeedEstimate};
    use radartrack_ros2::{Ros2Error, Ros2Options, Ros2Sink, convert::CaptureHealth};

    use super::Ros2Args;
    use crate::exit::usage;

    /// The running publisher.
    pub(crate) struct Ros2Out {
        sink: Ros2Sink,
    }

    impl Ros2Out {
        /// Starts publishing when `--ros2` was given. `hardware_id` names the source in the diagnostics.
        ///
        /// # Errors
        ///
        /// A usage error for a bad namespace, frame id or `ROS_DOMAIN_ID`; a runtime error when DDS cannot
        /// start.
        pub(crate) fn start(args: &Ros2Args, hardware_id: &str) -> anyhow::Result<Option<Self>> {
            if !args.ros2 {
                return Ok(None);
            }
            let domain_id =
                radartrack_ros2::domain_id_from_env().map_err(|e| usage(e.to_string()))?;
            let options = Ros2Options {
                namespace: args.ros2_namespace.clone(),
                frame_id: args.ros2_frame_id.clone(),
                domain_id,
                interface: args.ros2_interface,
                hardware_id: hardware_id.to_owned(),
            };
            let sink = Ros2Sink::start(options).map_err(|e| match e {
                Ros2Error::Dds(_) => anyhow::Error::new(e),
                other => usage(other.to_string()),
            })?;
            tracing::info!(
                "publishing on ROS 2 domain {domain_id} under {}",
                sink.options().namespace
            );
            Ok(Some(Self { sink }))
        }

        /// Publishes one frame: its twists, its point cloud, and (once a second) the capture health.
        pub(crate) fn frame(
            &mut self,
            e: &SpeedEstimate,
            pipeline: &Pipeline,
            health: &CaptureHealth,
        ) {
            self.sink.publish_estimate(e);
            self.sink.publish_points(e.timestamp_s, pipeline.points(), pipeline.labels());
            self.sink.publish_health(unix_now_s(), health);
        }

        /// Sends what is queued and leaves the domain.
        pub(crate) fn finish(self) {
            let dropped = self.sink.dropped();
            if dropped > 0 {
                tracing::warn!(
                    "{dropped} ROS 2 messages were dropped: the network did not keep up"
                );
            }
            self.sink.finish();
        }
    }

    fn unix_now_s() -> f64 {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64())
    }
}

#[cfg(not(feature = "ros2"))]
mod imp {
    use radartrack_core::{Pipeline, SpeedEstimate};
    use radartrack_ros2::convert::CaptureHealth;

    use super::Ros2Args;

    /// Never built without the `ros2` feature: [`start`](Self::start) refuses `--ros2`.
    pub(crate) enum Ros2Out {}

    impl Ros2Out {
        /// `None` without `--ros2`; with it, a usage error saying how to build with the feature.
        pub(crate) fn start(args: &Ros2Args, _hardware_id: &str) -> anyhow::Result<Option<Self>> {
            if args.ros2 {
                return Err(crate::exit::usage(
                    "--ros2: this radartrack was built without ROS 2 support; build it with \
                     `cargo build --release -p radartrack-cli --features ros2`",
                ));
            }
            Ok(None)
        }

        pub(crate) fn frame(&mut self, _: &SpeedEstimate, _: &Pipeline, _: &CaptureHealth) {
            match *self {}
        }

        pub(crate) fn finish(self) {
            match self {}
        }
    }
}

/// Waits between frames so that a replay goes at the recording's own pace: frame `index` is released
/// `(index − first index) × frame period` after the first one.
pub(crate) struct Pace {
    frame_period_s: f64,
    start: Option<(std::time::Instant, u64)>,
}

impl Pace {
    pub(crate) fn new(frame_period_s: f64) -> Self {
        Self { frame_period_s: frame_period_s.max(0.0), start: None }
    }

    /// Sleeps until frame `index` is due, or `stop` is set.
    pub(crate) fn wait(&mut self, index: u64, stop: &crate::commands::StopFlag) {
        let (t0, first) = *self.start.get_or_insert((std::time::Instant::now(), index));
        let offset_s = index.saturating_sub(first) as f64 * self.frame_period_s;
        let due = t0 + std::time::Duration::from_secs_f64(offset_s.min(1e9));
        loop {
            let now = std::time::Instant::now();
            if now >= due || stop.is_set() {
                return;
            }
            std::thread::sleep((due - now).min(std::time::Duration::from_millis(50)));
        }
    }
}
