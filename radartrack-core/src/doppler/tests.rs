use super::*;

/// Seed of the synthetic clouds in this file.
const SEED: u64 = 0xE60_2026;

struct Gen(u64);

impl Gen {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

fn point(range_m: f64, azimuth_rad: f64, radial_velocity_mps: f64) -> Point {
    Point { range_m, azimuth_rad, radial_velocity_mps, snr_db: 30.0, ..Point::default() }
}

/// `n_static` static points seen from velocity `v` with radial noise `noise_mps`, then `movers`
/// points with their own random velocity; returns the cloud and which points are static.
fn cloud(
    v: [f64; 2],
    n_static: usize,
    movers: usize,
    noise_mps: f64,
    seed: u64,
) -> (Vec<Point>, Vec<bool>) {
    let mut g = Gen(seed);
    let mut pts = Vec::new();
    let mut truth = Vec::new();
    for i in 0..n_static + movers {
        let az = (g.uniform() - 0.5) * 100f64.to_radians();
        let range = 0.8 + 8.0 * g.uniform();
        let mut vr = -(v[0] * az.sin() + v[1] * az.cos()) + noise_mps * g.normal();
        let is_static = i < n_static;
        if !is_static {
            // A person walking at up to ±1.5 m/s of their own, at least 0.3 m/s off the static profile.
            let own = (0.3 + 1.2 * g.uniform()) * if g.uniform() < 0.5 { -1.0 } else { 1.0 };
            vr += own;
        }
        pts.push(point(range, az, vr));
        truth.push(is_static);
    }
    (pts, truth)
}

#[test]
fn recovers_velocity_and_separates_movers() {
    let v = [0.3, 1.1];
    let (pts, truth) = cloud(v, 40, 12, 0.004, SEED);
    let ego = DopplerEgo::new(DopplerParams::default()).estimate(&pts).unwrap();
    assert!(
        (ego.velocity_mps[0] - v[0]).abs() < 0.005 && (ego.velocity_mps[1] - v[1]).abs() < 0.005,
        "{ego:?}"
    );
    assert!((ego.heading_rad - v[0].atan2(v[1])).abs() < 0.01);
    assert!(ego.sigma_mps() < 0.005, "{}", ego.sigma_mps());
    let leaked = ego.inliers.iter().filter(|&&i| !truth[i]).count();
    assert_eq!(leaked, 0, "movers among inliers: {:?}", ego.inliers);
    assert_eq!(ego.inliers.len(), 40);
    assert_eq!(ego.outliers.len(), 12);
}

#[test]
fn standstill_reports_zero_with_fixed_covariance() {
    let (mut pts, _) = cloud([0.0, 0.0], 30, 0, 0.0005, SEED);
    pts.push(point(3.0, 0.1, 1.2)); // one person walking by
    let ego = DopplerEgo::new(DopplerParams::default()).estimate(&pts).unwrap();
    assert!(ego.zero_velocity);
    assert!(ego.speed_mps.abs() < 1e-12);
    assert!((ego.covariance[0] - 0.005f64.powi(2)).abs() < 1e-12);
    assert_eq!(ego.outliers, vec![30]);
}

#[test]
fn gates_near_range_snr_and_field_of_view() {
    let mut pts = vec![
        point(0.2, 0.0, -1.0),                          // too near
        point(0.45, 0.0, 0.0),                          // leakage: near and zero Doppler
        point(3.0, 80f64.to_radians(), -0.2),           // outside the field of view
        Point { snr_db: 5.0, ..point(3.0, 0.0, -1.0) }, // too weak
    ];
    let mut ego = DopplerEgo::new(DopplerParams::default());
    let err = ego.estimate(&pts).unwrap_err();
    assert_eq!(err, NoEstimate::TooFewPoints { gated: 0, needed: 5 });
    assert!(ego.labels().iter().all(|&c| c == PointClass::Gated));
    pts.push(point(3.0, 0.0, -1.0));
    assert_eq!(ego.estimate(&pts).unwrap_err(), NoEstimate::TooFewPoints { gated: 1, needed: 5 });
}

#[test]
fn one_direction_is_ill_conditioned() {
    let pts: Vec<Point> = (0..10).map(|i| point(1.0 + f64::from(i), 0.3, -0.8)).collect();
    let err = DopplerEgo::new(DopplerParams::default()).estimate(&pts).unwrap_err();
    assert!(matches!(err, NoEstimate::IllConditioned { .. }), "{err}");
}

#[test]
fn rejects_fit_whose_sigma_exceeds_the_bound() {
    let (pts, _) = cloud([0.0, 1.0], 30, 0, 0.03, SEED);
    let params = DopplerParams { max_sigma_mps: 0.002, ..DopplerParams::default() };
    let mut ego = DopplerEgo::new(params);
    let mut out = EgoVelocity::default();
    let err = ego.estimate_into(&pts, &mut out).unwrap_err();
    assert!(matches!(err, NoEstimate::SigmaTooLarge { .. }), "{err}");
    assert!(out.inliers.is_empty() && out.speed_mps.abs() < 1e-12, "{out:?}");
    assert!(ego.labels().iter().all(|&c| c != PointClass::Static));
    assert!(DopplerEgo::new(DopplerParams::default()).estimate(&pts).is_ok());
}

#[test]
fn ransac_iteration_count_follows_the_formula() {
    assert_eq!(DopplerParams::default().ransac_iterations(), 33);
    let reve = DopplerParams { ransac_outlier_probability: 0.4, ..DopplerParams::default() };
    // ⌈ln(1e-4) / ln(1 − 0.6²)⌉ = ⌈20.6⌉.
    assert_eq!(reve.ransac_iterations(), 21);
}

#[test]
#[expect(
    clippy::float_cmp,
    reason = "the transform only permutes and negates, so the values are exact"
)]
fn rep103_swaps_axes_and_rotates_covariance() {
    // Radar: 1 m/s forward (y) and 0.2 m/s right (x) → REP-103: x = 1 forward, y = −0.2 (left positive).
    let (v, p) = rep103_from_radar([0.2, 1.0], [4.0, 0.5, 0.5, 9.0]);
    assert_eq!(v, [1.0, -0.2]);
    assert_eq!(p, [9.0, -0.5, -0.5, 4.0]);
}

#[test]
fn estimate_into_reuses_its_buffers() {
    let (pts, _) = cloud([0.1, 0.7], 50, 10, 0.004, SEED);
    let mut ego = DopplerEgo::new(DopplerParams::default());
    let mut out = EgoVelocity::default();
    ego.estimate_into(&pts, &mut out).unwrap();
    let (pi, po) = (out.inliers.as_ptr(), out.outliers.as_ptr());
    for _ in 0..3 {
        ego.estimate_into(&pts, &mut out).unwrap();
        assert_eq!((out.inliers.as_ptr(), out.outliers.as_ptr()), (pi, po));
    }
}

#[test]
fn mad_split_leaks_fewer_movers_than_the_kde_split_in_a_crowd() {
    let v = [0.0, 1.0];
    let (mut kde, mut mad) = (SplitCounts::default(), SplitCounts::default());
    let mut labels = Vec::new();
    for k in 0..20 {
        let (pts, truth) = cloud(v, 40, 15, 0.004, SEED + k);
        split_kde(&pts, 0.0, &mut labels);
        kde.add(SplitCounts::tally(&labels, &truth));
        split_mad(&pts, 0.0, 0.01, &mut labels);
        mad.add(SplitCounts::tally(&labels, &truth));
    }
    assert!(mad.static_kept as f64 >= 0.98 * mad.static_total as f64, "{mad:?}");
    assert!(mad.movers_leaked <= kde.movers_leaked, "mad {mad:?} kde {kde:?}");
    assert!(mad.movers_leaked * 20 <= mad.movers_total, "{mad:?}");
}

/// The whole chain on `radar_hal::sim` scenes with moving people: speed within 2 cm/s and heading
/// within 3° of the truth on every sampled frame in the 0.2–1.5 m/s band.
#[test]
fn sim_scenes_give_speed_within_two_cm_per_s_and_heading_within_three_degrees() {
    use radar_hal::{
        AdcFrame, RadarConfig,
        sim::{Scene, SimRadar},
    };

    use crate::{DspOutput, DspPlan};

    let config = RadarConfig::radartrack();
    let mut dsp = DspPlan::new(&config).unwrap();
    let mut out = DspOutput::new(&dsp);
    let mut ego = DopplerEgo::new(DopplerParams::default());
    let mut frame = AdcFrame::new(config.layout());
    for (name, frames) in [("walk", [12, 35, 52]), ("crowd", [3, 20, 41]), ("oblique", [5, 40, 70])]
    {
        let mut sim = SimRadar::new(config.clone(), Scene::builtin(name).unwrap(), SEED).unwrap();
        for idx in frames {
            sim.synthesize(idx, &mut frame);
            dsp.process(&frame, &mut out);
            let truth = sim.truth(idx);
            assert!(
                (0.2..=1.5).contains(&truth.speed_mps),
                "{name} frame {idx}: {}",
                truth.speed_mps
            );
            let v =
                ego.estimate(out.points()).unwrap_or_else(|e| panic!("{name} frame {idx}: {e}"));
            let speed_err = (v.speed_mps - truth.speed_mps).abs();
            let heading_err_deg = (v.heading_rad - truth.heading_rad).abs().to_degrees();
            assert!(speed_err < 0.02, "{name} frame {idx}: {} vs {}", v.speed_mps, truth.speed_mps);
            assert!(heading_err_deg < 3.0, "{name} frame {idx}: heading off by {heading_err_deg}°");
        }
    }
}

/// Points of one rigid set: lines of sight at `azimuths_deg`, seen from velocity `v`.
fn rigid(v: [f64; 2], azimuths_deg: &[f64], range_m: f64) -> Vec<Point> {
    azimuths_deg
        .iter()
        .enumerate()
        .map(|(i, &a)| {
            let az = a.to_radians();
            point(range_m + 0.3 * i as f64, az, -(v[0] * az.sin() + v[1] * az.cos()))
        })
        .collect()
}

#[test]
fn a_compact_group_loses_to_the_wide_static_world_without_a_prior() {
    let world = [0.0, 0.5];
    // Twelve static points across the field of view, eight walkers in a 30° sector whose common
    // velocity makes them a second rigid set (the world as seen from (0.9, 0)).
    let wide = [-55.0, -45.0, -35.0, -25.0, -15.0, -5.0, 5.0, 15.0, 25.0, 35.0, 45.0, 55.0];
    let compact = [-20.0, -16.0, -12.0, -8.0, -4.0, 0.0, 4.0, 8.0];
    let mut pts = rigid(world, &wide, 2.0);
    pts.extend(rigid([0.9, 0.0], &compact, 3.5));
    let ego = DopplerEgo::new(DopplerParams::default()).estimate(&pts).unwrap();
    assert!((ego.velocity_mps[0] - world[0]).abs() < 1e-3, "{:?}", ego.velocity_mps);
    assert!((ego.velocity_mps[1] - world[1]).abs() < 1e-3, "{:?}", ego.velocity_mps);
    // The group's set wins the RANSAC when it has more points, and still loses.
    let mut pts = rigid(world, &wide[..9], 2.0);
    pts.extend(rigid(
        [0.9, 0.0],
        &[-20.0, -17.0, -14.0, -11.0, -8.0, -5.0, -2.0, 1.0, 4.0, 7.0],
        3.5,
    ));
    let ego = DopplerEgo::new(DopplerParams::default()).estimate(&pts).unwrap();
    assert!((ego.velocity_mps[1] - world[1]).abs() < 1e-3, "{:?}", ego.velocity_mps);
}

#[test]
fn a_compact_group_is_not_taken_when_a_few_static_points_surround_it() {
    // A narrow-range configuration: five walkers ahead in a 12° sector share one velocity, and only
    // four static reflectors are left in the field of view, too few to be a set of their own; the
    // group's velocity is so loosely held by its narrow sector that one of them fits it too.
    let world = [0.0, 0.3];
    let group = rigid([0.6, -0.9], &[-15.0, -12.0, -9.0, -6.0, -3.0], 3.0);
    let statics = rigid(world, &[-50.0, -35.0, 28.0, 55.0], 3.5);
    let pts: Vec<Point> = group.iter().chain(&statics).copied().collect();
    let why = DopplerEgo::new(DopplerParams::default()).estimate(&pts).unwrap_err();
    assert!(matches!(why, NoEstimate::RivalConsensus { rival: 3.., .. }), "{why:?}");
    // A prior that vouches for the group's velocity (it has been the estimate) keeps it ...
    let prior = VelocityPrior { velocity_mps: [0.6, -0.9], tolerance_mps: 0.3 };
    let mut ego = DopplerEgo::new(DopplerParams::default());
    let mut out = EgoVelocity::default();
    ego.estimate_with_prior(&pts, Some(prior), &mut out).unwrap();
    assert!((out.velocity_mps[1] + 0.9).abs() < 0.1, "{:?}", out.velocity_mps);
    // ... and the same three points do not veto a static world as wide as they are.
    let wide = rigid(world, &[-45.0, -30.0, -15.0, 0.0, 15.0, 30.0, 45.0], 2.0);
    let movers = rigid([0.6, -0.9], &[-50.0, -35.0, 28.0, 55.0], 3.5);
    let pts: Vec<Point> = wide.iter().chain(&movers).copied().collect();
    let v = DopplerEgo::new(DopplerParams::default()).estimate(&pts).unwrap();
    assert!((v.velocity_mps[1] - world[1]).abs() < 1e-3, "{:?}", v.velocity_mps);
}

#[test]
fn a_few_points_in_a_narrow_sector_with_nothing_to_compare_are_not_taken_for_the_world() {
    // A short-range view filled by a group of five walkers in a 20° sector; of the static world one
    // reflector is left in the field of view and two movers pass: no rival set at all.
    let group = rigid([0.55, -0.6], &[36.0, 44.0, 48.0, 50.0, 54.0], 2.5);
    let others = [
        point(3.2, (-29.0f64).to_radians(), -1.36),
        point(2.1, 0.37, 2.37),
        point(2.1, -0.34, 2.37),
    ];
    let pts: Vec<Point> = group.iter().chain(&others).copied().collect();
    let why = DopplerEgo::new(DopplerParams::default()).estimate(&pts).unwrap_err();
    assert!(matches!(why, NoEstimate::TooFewInliers { inliers: 5, needed: 8 }), "{why:?}");
    // A prior that vouches for the set (it has been the estimate) keeps it ...
    let prior = VelocityPrior { velocity_mps: [0.55, -0.6], tolerance_mps: 0.3 };
    let mut out = EgoVelocity::default();
    DopplerEgo::new(DopplerParams::default())
        .estimate_with_prior(&pts, Some(prior), &mut out)
        .unwrap();
    assert!((out.velocity_mps[1] + 0.6).abs() < 0.05, "{:?}", out.velocity_mps);
    // ... as do eight points in the same sector, and five spread across the view.
    let eight = rigid([0.55, -0.6], &[36.0, 39.0, 42.0, 44.0, 47.0, 48.0, 51.0, 54.0], 2.5);
    let pts: Vec<Point> = eight.iter().chain(&others).copied().collect();
    let v = DopplerEgo::new(DopplerParams::default()).estimate(&pts).unwrap();
    assert!((v.velocity_mps[1] + 0.6).abs() < 0.05, "{:?}", v.velocity_mps);
    let wide = rigid([0.0, 1.5], &[-50.0, -25.0, 0.0, 25.0, 50.0], 2.5);
    let v = DopplerEgo::new(DopplerParams::default()).estimate(&wide).unwrap();
    assert!((v.velocity_mps[1] - 1.5).abs() < 1e-3, "{:?}", v.velocity_mps);
}

#[test]
fn the_walls_beyond_the_azimuth_gate_say_a_compact_group_is_not_the_world() {
    // A narrow room on a short-range configuration: nine walkers ahead within 20°, two static
    // reflectors left within ±60°, the walls at 64–80° (their angles coarse, their radial speeds not).
    let world = [0.07, 1.41];
    let group =
        rigid([-0.45, 0.71], &[-17.0, -15.6, -10.3, -8.9, -5.4, -5.0, -4.8, -2.6, -1.6], 2.0);
    let inside = rigid(world, &[-26.2, -22.8], 2.4);
    let walls = rigid(world, &[-80.1, -78.6, 64.0, 74.2], 4.0);
    let pts: Vec<Point> = group.iter().chain(&inside).chain(&walls).copied().collect();
    let why = DopplerEgo::new(DopplerParams::default()).estimate(&pts).unwrap_err();
    assert!(matches!(why, NoEstimate::RivalConsensus { rival: 3.., .. }), "{why:?}");
    // Without the walls nothing says so: the group is taken (the case this rule is for).
    let pts: Vec<Point> = group.iter().chain(&inside).copied().collect();
    let v = DopplerEgo::new(DopplerParams::default()).estimate(&pts).unwrap();
    assert!((v.velocity_mps[1] - 0.71).abs() < 0.01, "{:?}", v.velocity_mps);
    // Walls that move as the compact set does (a corridor seen far ahead) leave it the world.
    let far = rigid(world, &[-17.0, -15.6, -10.3, -8.9, -5.4, -5.0, -4.8, -2.6, -1.6], 6.0);
    let walls_too = rigid(world, &[-80.1, -78.6, 64.0, 74.2, -70.0, 68.0], 1.0);
    let movers = rigid([-0.45, 0.71], &[-26.2, -22.8, 30.0], 2.4);
    let pts: Vec<Point> = far.iter().chain(&walls_too).chain(&movers).copied().collect();
    let v = DopplerEgo::new(DopplerParams::default()).estimate(&pts).unwrap();
    assert!((v.velocity_mps[1] - world[1]).abs() < 1e-3, "{:?}", v.velocity_mps);
}

#[test]
fn a_prior_taken_from_a_group_does_not_hold_it_against_a_much_wider_world() {
    // Eight walkers within 14° and six static reflectors across the view, each set rigid. The prior
    // agrees with the group (the estimate has been following it): the sets say different things.
    let world = [0.0, 0.3];
    let group = rigid([-0.5, -0.4], &[0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0], 3.0);
    let statics = rigid(world, &[-47.0, -40.0, -25.0, -6.0, 18.0, 46.0], 2.0);
    let pts: Vec<Point> = group.iter().chain(&statics).copied().collect();
    let estimate = |prior: Option<[f64; 2]>| {
        let mut out = EgoVelocity::default();
        let prior = prior.map(|velocity_mps| VelocityPrior { velocity_mps, tolerance_mps: 0.3 });
        DopplerEgo::new(DopplerParams::default())
            .estimate_with_prior(&pts, prior, &mut out)
            .map(|()| out.velocity_mps)
    };
    let why = estimate(Some([-0.5, -0.4])).unwrap_err();
    assert!(matches!(why, NoEstimate::RivalConsensus { .. }), "{why:?}");
    // Without a prior, or with one that agrees with the world, the wide set is the world.
    for prior in [None, Some(world)] {
        let v = estimate(prior).unwrap();
        assert!((v[1] - world[1]).abs() < 1e-3 && v[0].abs() < 1e-3, "{prior:?}: {v:?}");
    }
}

#[test]
fn a_best_set_that_jumps_from_the_prior_while_a_smaller_set_stays_with_it_is_not_taken() {
    // Ten walkers and two static points that happen to fit them make the best set; four static
    // reflectors across the view, too few to be a rival, still move as the last estimate did. At 10
    // frames/s the prior allows 1 m/s of change, and the walkers are 0.8 m/s from it.
    let world = [-0.08, 0.29];
    let group = rigid([-0.5, -0.4], &[-2.0, 0.0, 1.0, 3.0, 4.0, 5.0, 8.0, 10.0, 12.0, 14.0], 3.0);
    let statics = rigid(world, &[-47.0, -25.0, 18.0, 46.0], 2.0);
    let pts: Vec<Point> = group.iter().chain(&statics).copied().collect();
    let estimate = |velocity_mps: [f64; 2]| {
        let mut out = EgoVelocity::default();
        let prior = VelocityPrior { velocity_mps, tolerance_mps: 1.0 };
        DopplerEgo::new(DopplerParams::default())
            .estimate_with_prior(&pts, Some(prior), &mut out)
            .map(|()| out.velocity_mps)
    };
    let why = estimate(world).unwrap_err();
    let NoEstimate::RivalConsensus { rival: 3.., rival_mps, .. } = why else { panic!("{why:?}") };
    assert!((rival_mps[0] - world[0]).hypot(rival_mps[1] - world[1]) < 0.01, "{why:?}");
    // A prior the walkers stay with keeps them (one static point fits them within the gate and
    // pulls the fit a little).
    let v = estimate([-0.45, -0.35]).unwrap();
    assert!((v[0] + 0.5).hypot(v[1] + 0.4) < 0.25, "{v:?}");
}

#[test]
fn two_rigid_sets_of_like_spread_stay_ambiguous_without_a_prior() {
    let a = rigid([0.0, 0.5], &[-50.0, -35.0, -20.0, -5.0, 10.0, 25.0, 40.0, 55.0], 2.0);
    let b = rigid([0.9, 0.0], &[-52.0, -37.0, -22.0, -7.0, 8.0, 23.0, 38.0], 2.1);
    let pts: Vec<Point> = a.into_iter().chain(b).collect();
    let why = DopplerEgo::new(DopplerParams::default()).estimate(&pts).unwrap_err();
    assert!(matches!(why, NoEstimate::RivalConsensus { .. }), "{why:?}");
}

/// Static points a quarter of the cloud (the Doppler skirts of strong near reflectors outnumber them
/// in fast scenes): the draws adapt to the share the best set shows, so the static set is still
/// found in every one of 20 clouds (the fixed 33 draws for an assumed half of outliers miss it in some).
#[test]
fn ransac_finds_a_static_set_that_is_a_quarter_of_the_points() {
    let v = [0.1, 1.6];
    let params = DopplerParams::default();
    let fixed = params.ransac_iterations();
    for seed in 0..20 {
        let (mut pts, truth) = cloud(v, 20, 0, 0.003, SEED + seed);
        // 60 skirt points at a few ranges with random radial velocities over the unambiguous span.
        let mut g = Gen(seed);
        for i in 0..60 {
            let az = (g.uniform() - 0.5) * 20f64.to_radians();
            let vr = (g.uniform() - 0.5) * 2.0 * 4.0;
            pts.push(point(0.8 + 0.4 * (i % 3) as f64, az, vr));
        }
        let ego = DopplerEgo::new(params)
            .estimate(&pts)
            .unwrap_or_else(|e| panic!("seed {seed} ({fixed} draws assumed): {e}"));
        assert!(
            // A wrong consensus is off by tenths of m/s; skirt points that happen to lie within the
            // inlier threshold of the profile may pull the fit by a few cm/s.
            (ego.velocity_mps[0] - v[0]).abs() < 0.05 && (ego.velocity_mps[1] - v[1]).abs() < 0.05,
            "seed {seed}: {:?}",
            ego.velocity_mps
        );
        let static_found = ego.inliers.iter().filter(|&&i| i < truth.len() && truth[i]).count();
        assert!(static_found >= 18, "seed {seed}: {static_found} of 20 static points");
    }
}

/// Ghosts and mixed range cells a few cm/s off the static profile pass the 0.1 m/s static gate; the
/// velocity comes from the points the residuals' own spread keeps, so four of them among thirty
/// static points pull it by less than the static points' noise, not by their share of 40 mm/s.
#[test]
fn ghosts_inside_the_static_gate_do_not_pull_the_fit() {
    let v = [0.2, 0.8];
    let whole_set = DopplerParams { core_gate_sigmas: f64::INFINITY, ..DopplerParams::default() };
    let mut worst_whole_set = 0f64;
    for seed in 0..10 {
        let (mut pts, _) = cloud(v, 30, 0, 0.001, SEED + seed);
        let mut g = Gen(seed + 100);
        for _ in 0..4 {
            let az = (g.uniform() - 0.5) * 100f64.to_radians();
            let vr = -(v[0] * az.sin() + v[1] * az.cos()) + 0.04;
            pts.push(point(2.0 + 4.0 * g.uniform(), az, vr));
        }
        let error =
            |ego: &EgoVelocity| (ego.velocity_mps[0] - v[0]).hypot(ego.velocity_mps[1] - v[1]);
        let ego = DopplerEgo::new(DopplerParams::default()).estimate(&pts).unwrap();
        let err = error(&ego);
        assert!(err < 0.0015, "seed {seed}: {:?} off by {:.2} mm/s", ego.velocity_mps, err * 1e3);
        assert_eq!(ego.inliers.len(), 34, "seed {seed}: the ghosts still count as static support");
        // The σ covers the error that is left.
        assert!(err < 3.0 * ego.sigma_mps() + 1e-4, "seed {seed}: {err} vs σ {}", ego.sigma_mps());
        worst_whole_set =
            worst_whole_set.max(error(&DopplerEgo::new(whole_set).estimate(&pts).unwrap()));
    }
    // Fitted on the whole static set instead, the ghosts pull the velocity by several mm/s.
    assert!(worst_whole_set > 0.004, "whole-set fit off by at most {worst_whole_set}");
}

/// The binomial tail against a direct sum: the fewest `k` with `draws · P(X ≥ k) < 1 %`.
#[test]
fn chance_inliers_is_the_binomial_tail_over_the_draws() {
    let direct = |n: usize, p: f64, draws: usize| {
        let choose =
            |n: usize, k: usize| (0..k).fold(1.0, |c, i| c * (n - i) as f64 / (i + 1) as f64);
        (0..=n)
            .find(|&k| {
                let tail: f64 = (k..=n)
                    .map(|j| choose(n, j) * p.powi(j as i32) * (1.0 - p).powi((n - j) as i32))
                    .sum();
                draws as f64 * tail < CHANCE_FALSE_ALARM
            })
            .unwrap_or(n + 1)
    };
    for &(n, p, draws) in
        &[(4, 0.0847, 15), (16, 0.103, 153), (98, 0.0228, 1600), (3, 0.5, 3), (40, 0.01, 780)]
    {
        assert_eq!(chance_inliers(n, p, draws), direct(n, p, draws), "{n} {p} {draws}");
    }
    // By hand: 4 others at p = 0.0847 over 15 draws: P(X ≥ 3) = 0.0023 (× 15 = 3.4 %), P(X ≥ 4) = 5.1e-5.
    assert_eq!(chance_inliers(4, 0.0847, 15), 4);
    assert_eq!(chance_inliers(0, 0.1, 10), 0);
    assert_eq!(chance_inliers(5, 1.0, 10), 6);
}

/// A short-range configuration whose Doppler field of view is ±1.18 m/s (the fixture
/// `xwr_raw_ros_1843_doppler_v0`): six static points at 42–54° either side and one walker. The
/// chance rule used to ask for 5 + ⌈3·6·0.2/2.36⌉ = 7 inliers, so the right fit of six points was
/// "too few static" in 34 of 80 frames; six points on two sides of a 2-D fit are far beyond chance.
#[test]
fn six_static_points_on_a_narrow_doppler_span_are_a_fit_not_chance() {
    let v = [0.0, 0.4277];
    let mut pts: Vec<Point> = [-50.3, -53.9, -48.9, -45.3, 41.8, 52.7]
        .iter()
        .zip([2.52, 4.20, 4.67, 4.97, 5.24, 4.42])
        .map(|(&az, r)| {
            let a = f64::to_radians(az);
            point(r, a, -(v[0] * a.sin() + v[1] * a.cos()))
        })
        .collect();
    pts.push(point(3.22, f64::to_radians(-20.7), -1.0));
    let params = DopplerParams { max_radial_velocity_mps: 1.18, ..DopplerParams::default() };
    let ego = DopplerEgo::new(params).estimate(&pts).unwrap();
    assert!(
        (ego.velocity_mps[1] - v[1]).abs() < 0.005 && ego.velocity_mps[0].abs() < 0.005,
        "{ego:?}"
    );
    assert_eq!(ego.inliers.len(), 6);
    // Five of them are not enough when they are no tighter than the gate (residuals spread over
    // ±0.08 m/s): a chance velocity meets each point within the gate with probability 0.2/2.36.
    pts.remove(0);
    for (k, p) in pts.iter_mut().take(5).enumerate() {
        p.radial_velocity_mps += -0.08 + 0.04 * k as f64;
    }
    assert!(DopplerEgo::new(params).estimate(&pts).is_err());
}

/// The cloud of `group-hall` on a 2-TX visualizer configuration (±0.973 m/s): ten static points
/// whose residuals are a few mm/s, among eight others spread over the span. At the full gate the
/// chance rule asks for 11 of 18 (a chance velocity meets each point with probability 0.2/1.95), so the
/// ten were "too few static"; at τ/8 a chance set of ten is far rarer, and the set is taken.
#[test]
fn a_set_tight_within_the_gate_beats_chance_at_its_own_tightness() {
    let v = [0.0, 0.5];
    let params = DopplerParams { max_radial_velocity_mps: 0.973, ..DopplerParams::default() };
    let mut g = Gen(SEED);
    let mut pts: Vec<Point> = (0..10)
        .map(|_| {
            let az = (g.uniform() - 0.5) * 110f64.to_radians();
            point(2.0 + 4.0 * g.uniform(), az, -(v[1] * az.cos()) + 0.003 * g.normal())
        })
        .collect();
    let others: Vec<Point> = (0..8)
        .map(|_| {
            let az = (g.uniform() - 0.5) * 110f64.to_radians();
            point(2.0 + 4.0 * g.uniform(), az, (g.uniform() - 0.5) * 1.9)
        })
        .collect();
    pts.extend(others.iter().copied());
    let ego = DopplerEgo::new(params).estimate(&pts).unwrap();
    let err = (ego.velocity_mps[0] - v[0]).hypot(ego.velocity_mps[1] - v[1]);
    assert!(err < 3.0 * ego.sigma_mps() + 0.001, "{:?} σ {}", ego.velocity_mps, ego.sigma_mps());
    assert_eq!(ego.inliers.iter().filter(|&&i| i < 10).count(), 10, "{:?}", ego.inliers);

    // The same ten points spread over the whole gate (residuals up to ±0.09 m/s) are no tighter than
    // chance would make them, and stay too few.
    let mut loose: Vec<Point> = (0..10)
        .map(|k| {
            let az = (g.uniform() - 0.5) * 110f64.to_radians();
            let residual = -0.09 + 0.18 * k as f64 / 9.0;
            point(2.0 + 4.0 * g.uniform(), az, -(v[1] * az.cos()) + residual)
        })
        .collect();
    loose.extend(others);
    assert!(
        matches!(
            DopplerEgo::new(params).estimate(&loose),
            Err(NoEstimate::TooFewInliers { needed: 11, .. })
        ),
        "{:?}",
        DopplerEgo::new(params).estimate(&loose)
    );
}

/// Five static points with Gaussian radial noise: the fit's error against its reported σ is Student's
/// t with 3 degrees of freedom, which leaves 3σ in 5.8 % of frames when σ is the residuals' alone. The
/// widened σ covers as a known σ would (0.27 % outside).
#[test]
fn a_fit_on_five_points_covers_its_error_at_three_sigma() {
    let v = [0.1, 0.6];
    let noise = 0.01;
    let mut g = Gen(SEED);
    let (mut outside, mut outside_unwidened, mut fits) = (0, 0, 0);
    let mut ego = DopplerEgo::new(DopplerParams::default());
    let mut out = EgoVelocity::default();
    for _ in 0..3000 {
        let pts: Vec<Point> = (0..5)
            .map(|_| {
                let az = (g.uniform() - 0.5) * 100f64.to_radians();
                let vr = -(v[0] * az.sin() + v[1] * az.cos()) + noise * g.normal();
                point(1.0 + 6.0 * g.uniform(), az, vr)
            })
            .collect();
        if ego.estimate_into(&pts, &mut out).is_err() || out.inliers.len() != 5 {
            continue;
        }
        fits += 1;
        let err = out.velocity_mps[1] - v[1];
        outside += usize::from(err.abs() > 3.0 * out.covariance[3].sqrt());
        outside_unwidened += usize::from(err.abs() > 3.0 * out.fit_covariance[3].sqrt());
    }
    assert!(fits > 2500, "{fits} fits of five points");
    let share = |n: usize| n as f64 / fits as f64;
    assert!(share(outside) < 0.01, "{:.2} % outside the widened 3σ", 100.0 * share(outside));
    assert!(
        share(outside_unwidened) > 0.03,
        "{:.2} % outside the residuals' 3σ",
        100.0 * share(outside_unwidened)
    );
}

/// The widening against Student's t quantiles at the 3σ level, computed independently (a Simpson
/// integral of the t density, bisected), on both sides of the table's end.
#[test]
fn the_small_sample_widening_is_students_t_over_the_normal() {
    for (dof, t) in
        [(1, 235.8015), (3, 9.2189), (12, 3.7643), (20, 3.4222), (21, 3.3997), (30, 3.2703)]
    {
        let factor = small_sample_variance_factor(dof);
        assert!(
            ((factor.sqrt() * 3.0) / t - 1.0).abs() < 2e-4,
            "{dof}: {} vs {t}",
            factor.sqrt() * 3.0
        );
    }
    assert!((small_sample_variance_factor(100_000) - 1.0).abs() < 1e-4);
    assert!(
        (1..200).all(|d| small_sample_variance_factor(d + 1) < small_sample_variance_factor(d))
    );
}

#[test]
fn the_points_both_sets_explain_count_for_neither_in_their_support_and_spread() {
    // A wall at 52–58° left, seen by both velocities alike (their radial speeds cross there); seven
    // walkers walking away just right of the boresight, with the wall a 14-point set; the rest of
    // the world, six points across the view. Counted with the wall, the world's own six were under
    // half the group's fourteen (no rival) and, as a rival, the wall made the world the narrower
    // set: the group was taken, 0.64 m/s backwards for a true 0.36 forwards (random-67 on the
    // RadarTrack profile, frame 24). On their own points the world is the wider set.
    let world = [-0.101, 0.349];
    let group = [-0.53, -0.30];
    let tau = DopplerParams::default().inlier_threshold_mps;
    let wall = rigid(world, &[-52.0, -53.0, -54.5, -55.5, -56.5, -57.5, -58.0], 4.5);
    for p in &wall {
        assert!(fit::residual(p, group).abs() < tau, "the wall fits the group's velocity too");
    }
    let own = rigid(world, &[-41.0, -33.0, -18.0, 0.0, 18.0, 51.0], 1.7);
    let walkers = rigid(group, &[5.0, 8.0, 9.0, 9.5, 10.0, 17.0, 17.5], 3.0);
    let pts: Vec<Point> = wall.iter().chain(&own).chain(&walkers).copied().collect();
    let v = DopplerEgo::new(DopplerParams::default()).estimate(&pts).unwrap();
    assert!(separation_mps(v.velocity_mps, world) < 1e-3, "{:?}", v.velocity_mps);
    // Walkers spread as wide as the world's own points leave the frame ambiguous.
    let walkers = rigid(group, &[-20.0, -5.0, 5.0, 20.0, 30.0, 40.0, 55.0], 3.0);
    let pts: Vec<Point> = wall.iter().chain(&own).chain(&walkers).copied().collect();
    let why = DopplerEgo::new(DopplerParams::default()).estimate(&pts).unwrap_err();
    assert!(matches!(why, NoEstimate::RivalConsensus { .. }), "{why:?}");
}

#[test]
fn a_best_set_that_jumps_from_the_prior_while_three_points_stay_with_it_is_not_taken() {
    // At 2.5 m/s the static world has shrunk to a wall at 51–54°, one of its points already beyond
    // the azimuth gate: too few and too close together for a fit of their own. Five walkers wider
    // than the wall give a set 0.4 m/s from the prior (random-185, RadarTrack profile).
    let world = [0.14, 2.49];
    let group = [0.29, 2.11];
    let wall = rigid(world, &[-51.0, -53.5, -63.0], 3.0);
    let walkers = rigid(group, &[-41.0, -29.3, -28.8, -13.0, -9.2], 3.5);
    let tau = DopplerParams::default().inlier_threshold_mps;
    for p in &wall {
        assert!(fit::residual(p, group).abs() >= tau, "the wall does not fit the group");
    }
    let pts: Vec<Point> = wall.iter().chain(&walkers).copied().collect();
    let estimate = |prior: Option<VelocityPrior>| {
        let mut out = EgoVelocity::default();
        DopplerEgo::new(DopplerParams::default())
            .estimate_with_prior(&pts, prior, &mut out)
            .map(|()| out.velocity_mps)
    };
    let prior = VelocityPrior { velocity_mps: world, tolerance_mps: 1.0 };
    let why = estimate(Some(prior)).unwrap_err();
    assert!(matches!(why, NoEstimate::RivalConsensus { rival: 3, .. }), "{why:?}");
    // Two points are not enough to say so ...
    let two: Vec<Point> = wall[..2].iter().chain(&walkers).copied().collect();
    let mut out = EgoVelocity::default();
    DopplerEgo::new(DopplerParams::default())
        .estimate_with_prior(&two, Some(prior), &mut out)
        .unwrap();
    assert!(separation_mps(out.velocity_mps, group) < 1e-3, "{:?}", out.velocity_mps);
    // ... and a prior the group's set agrees with keeps it.
    let with_group = VelocityPrior { velocity_mps: [0.3, 2.1], tolerance_mps: 1.0 };
    let v = estimate(Some(with_group)).unwrap();
    assert!(separation_mps(v, group) < 1e-3, "{v:?}");
}
