//! Debug: reasons per frame.
use radar_hal::{
    AdcFrame, FrameSource as _, RadarConfig,
    sim::{Scene, SimRadar},
};
use radartrack_core::Pipeline;
#[expect(clippy::print_stdout, reason = "debug")]
fn main() {
    let name = std::env::args().nth(1).unwrap_or_else(|| "corridor".into());
    let config = RadarConfig::radartrack();
    let mut sim = SimRadar::new(config.clone(), Scene::builtin(&name).unwrap(), 1)
        .unwrap()
        .with_frame_limit(5);
    let mut o = radartrack_core::PipelineOptions::default();
    let a: Vec<f64> = std::env::args().skip(2).map(|x| x.parse().unwrap()).collect();
    if a.len() == 3 {
        o.dsp.cfar.guard_cells = a[0] as usize;
        o.dsp.cfar.training_cells = a[1] as usize;
        o.dsp.cfar.threshold_db = a[2];
    }
    let mut p = Pipeline::with_options(&config, o).unwrap();
    let mut f = AdcFrame::new(config.layout());
    while let Ok(m) = sim.read_frame(&mut f) {
        let e = p.process(&f, &m);
        if m.index == 0 {
            for q in p.points() {
                println!(
                    "  r {:.2} az {:.1} v {:.3} snr {:.1}",
                    q.range_m,
                    q.azimuth_rad.to_degrees(),
                    q.radial_velocity_mps,
                    q.snr_db
                );
            }
        }
        println!(
            "{} truth {:.4} phase {:?} {:?} doppler {:?} {:?} pts {} static {} dyn {}",
            m.index,
            sim.truth(m.index).speed_mps,
            e.phase_speed_mps,
            e.phase_absent,
            e.doppler_speed_mps,
            e.doppler_absent,
            p.points().len(),
            e.static_points,
            e.dynamic_points
        );
    }
}
