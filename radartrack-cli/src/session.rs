//! Running a radar for the duration of a piece of work: configure, start, work, and always stop.

use anyhow::Context as _;
use radar_hal::{FrameLayout, RadarConfig, RadarControl};

/// Configures and starts `radar`, runs `work` with the committed layout, then stops the radar whether
/// `work` succeeded or not (and also when starting failed half-way). The first error wins; a failure to
/// stop after a successful run is reported.
///
/// # Errors
///
/// The configuration, start, work or stop error.
pub(crate) fn with_running_radar<C, T>(
    radar: &mut C,
    config: &RadarConfig,
    work: impl FnOnce(FrameLayout) -> anyhow::Result<T>,
) -> anyhow::Result<T>
where
    C: RadarControl + ?Sized,
{
    let layout = radar.configure(config).context("cannot configure the radar")?;
    if let Err(e) = radar.start() {
        // A radar that half-started may be chirping: stop it before reporting.
        if let Err(stop) = radar.stop() {
            tracing::warn!("could not stop the radar after a failed start: {stop}");
        }
        return Err(e).context("cannot start the radar");
    }
    let result = work(layout);
    let stopped = radar.stop();
    match (result, stopped) {
        (Ok(value), Ok(())) => Ok(value),
        (Ok(_), Err(e)) => Err(e).context("cannot stop the radar"),
        (Err(e), Ok(())) => Err(e),
        (Err(e), Err(stop)) => {
            tracing::warn!("could not stop the radar after a failure: {stop}");
            Err(e)
        }
    }
}

#[cfg(test)]
mod tests {
    use mockall::{Sequence, predicate::always};
    use radar_hal::{Error, ErrorKind, MockRadarControl};

    use super::*;

    fn expect_in_order(mock: &mut MockRadarControl, seq: &mut Sequence, start_ok: bool) {
        let layout = RadarConfig::radartrack().layout();
        mock.expect_configure()
            .with(always())
            .times(1)
            .in_sequence(seq)
            .returning(move |_| Ok(layout));
        mock.expect_start().times(1).in_sequence(seq).returning(move || {
            if start_ok {
                Ok(())
            } else {
                Err(Error::new(ErrorKind::Timeout, "no answer to sensorStart"))
            }
        });
        mock.expect_stop().times(1).in_sequence(seq).returning(|| Ok(()));
    }

    #[test]
    fn configures_starts_works_then_stops() {
        let mut mock = MockRadarControl::new();
        let mut seq = Sequence::new();
        expect_in_order(&mut mock, &mut seq, true);
        let frames =
            with_running_radar(&mut mock, &RadarConfig::radartrack(), |layout| Ok(layout.loops))
                .unwrap();
        assert_eq!(frames, 182);
    }

    #[test]
    fn stops_the_radar_when_the_work_fails() {
        let mut mock = MockRadarControl::new();
        let mut seq = Sequence::new();
        expect_in_order(&mut mock, &mut seq, true);
        let err =
            with_running_radar(&mut mock, &RadarConfig::radartrack(), |_| -> anyhow::Result<()> {
                anyhow::bail!("capture card stopped answering")
            })
            .unwrap_err();
        assert_eq!(err.to_string(), "capture card stopped answering");
    }

    #[test]
    fn stops_the_radar_when_start_fails() {
        let mut mock = MockRadarControl::new();
        let mut seq = Sequence::new();
        expect_in_order(&mut mock, &mut seq, false);
        let mut worked = false;
        let err = with_running_radar(&mut mock, &RadarConfig::radartrack(), |_| {
            worked = true;
            Ok(())
        })
        .unwrap_err();
        assert!(!worked, "no work on a radar that did not start");
        assert!(format!("{err:#}").contains("no answer to sensorStart"), "{err:#}");
    }

    #[test]
    fn never_starts_a_radar_that_refused_its_configuration() {
        let mut mock = MockRadarControl::new();
        mock.expect_configure()
            .returning(|_| Err(Error::new(ErrorKind::InvalidConfig, "Error -50 on frameCfg")));
        mock.expect_start().never();
        mock.expect_stop().never();
        let err =
            with_running_radar(&mut mock, &RadarConfig::radartrack(), |_| Ok(())).unwrap_err();
        assert!(format!("{err:#}").contains("frameCfg"));
    }
}
