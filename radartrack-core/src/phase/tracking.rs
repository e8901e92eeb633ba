//! Static reflectors followed across frames (the paper's Algorithm 1 keeps range bins consistent from
//! frame to frame; here the reflectors themselves are carried).
//!
//! A static reflector's position relative to the radar changes only by the platform's own motion, so a
//! track is moved by `−v·Δt` between frames with the last speed estimate; a reflector reported for the
//! new frame re-anchors the nearest track. A track that no reflector confirms keeps contributing for a
//! few frames (`max_misses`), which covers the frames in which the Doppler stage sees no static points
//! (for example a sub-Doppler creep, where static clutter sits in the removed zero-Doppler bin).

use super::StaticReflector;

/// One followed reflector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Track {
    /// Position relative to the radar at the current frame start, m (x right, y forward, z up).
    pub(crate) position_m: [f64; 3],
    /// Consecutive frames no reflector confirmed it.
    pub(crate) misses: u32,
    matched: bool,
}

impl Track {
    pub(crate) fn range_m(&self) -> f64 {
        norm(self.position_m)
    }

    fn azimuth_rad(&self) -> f64 {
        self.position_m[0].atan2(self.position_m[1])
    }
}

/// The set of followed reflectors; capacity fixed at construction.
#[derive(Debug, Clone)]
pub(crate) struct Tracker {
    tracks: Vec<Track>,
    capacity: usize,
    max_misses: u32,
}

impl Tracker {
    pub(crate) fn new(capacity: usize, max_misses: u32) -> Self {
        Self { tracks: Vec::with_capacity(capacity), capacity, max_misses }
    }

    pub(crate) fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// Buffer address and capacity, for the no-allocation test.
    #[cfg(test)]
    pub(crate) fn buffer_fingerprint(&self) -> (usize, usize) {
        (self.tracks.as_ptr() as usize, self.tracks.capacity())
    }

    pub(crate) fn clear(&mut self) {
        self.tracks.clear();
    }

    /// Moves every track by the platform's displacement `displacement_m` since the last frame start.
    pub(crate) fn advance(&mut self, displacement_m: [f64; 3]) {
        for t in &mut self.tracks {
            for (p, d) in t.position_m.iter_mut().zip(displacement_m) {
                *p -= d;
            }
        }
    }

    /// Re-anchors tracks on this frame's reflectors, starts tracks for new ones, ages the rest, and drops
    /// tracks missed too often or outside `[min_range_m, max_range_m]` or behind the antenna plane.
    pub(crate) fn merge(
        &mut self,
        reflectors: &[StaticReflector],
        gate_range_m: f64,
        gate_azimuth_rad: f64,
        min_range_m: f64,
        max_range_m: f64,
    ) {
        for t in &mut self.tracks {
            t.matched = false;
        }
        for r in reflectors {
            let best = self
                .tracks
                .iter_mut()
                .filter(|t| !t.matched)
                .filter_map(|t| {
                    // The cheap range gate first: the azimuth needs an atan2.
                    let dr = (t.range_m() - r.range_m).abs();
                    let inside = dr <= gate_range_m
                        && wrap_pi(t.azimuth_rad() - r.azimuth_rad).abs() <= gate_azimuth_rad;
                    inside.then_some((dr, t))
                })
                .min_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((_, t)) = best {
                t.position_m = r.position_m();
                t.misses = 0;
                t.matched = true;
            } else if self.tracks.len() < self.capacity {
                self.tracks.push(Track { position_m: r.position_m(), misses: 0, matched: true });
            }
        }
        let max_misses = self.max_misses;
        for t in &mut self.tracks {
            if !t.matched {
                t.misses += 1;
            }
        }
        self.tracks.retain(|t| {
            let r = t.range_m();
            t.misses <= max_misses && r >= min_range_m && r <= max_range_m && t.position_m[1] > 0.0
        });
    }
}

/// `x` wrapped into [−π, π).
pub(crate) fn wrap_pi(x: f64) -> f64 {
    (x + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

pub(crate) fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracks_follow_platform_motion_and_expire() {
        let mut tracker = Tracker::new(4, 2);
        tracker.merge(
            &[StaticReflector::new(3.0, 0.0), StaticReflector::new(2.0, 0.5)],
            0.13,
            0.2,
            0.3,
            10.0,
        );
        assert_eq!(tracker.tracks().len(), 2);
        // The platform moves 5 cm forward: the reflector ahead comes 5 cm closer.
        tracker.advance([0.0, 0.05, 0.0]);
        assert!((tracker.tracks()[0].range_m() - 2.95).abs() < 1e-12);
        // Only the first is reported again (slightly off); the second coasts.
        tracker.merge(&[StaticReflector::new(2.96, 0.01)], 0.13, 0.2, 0.3, 10.0);
        assert_eq!(tracker.tracks().len(), 2);
        assert_eq!(tracker.tracks()[0].misses, 0);
        assert_eq!(tracker.tracks()[1].misses, 1);
        for _ in 0..2 {
            tracker.merge(&[StaticReflector::new(2.96, 0.01)], 0.13, 0.2, 0.3, 10.0);
        }
        assert_eq!(tracker.tracks().len(), 1, "the unconfirmed track expires after max_misses");
    }

    #[test]
    fn capacity_is_never_exceeded() {
        let mut tracker = Tracker::new(2, 1);
        let many: Vec<_> = (0..5).map(|i| StaticReflector::new(1.0 + f64::from(i), 0.0)).collect();
        let before = tracker.tracks.capacity();
        tracker.merge(&many, 0.13, 0.2, 0.3, 10.0);
        assert_eq!(tracker.tracks().len(), 2);
        assert_eq!(tracker.tracks.capacity(), before);
    }
}
