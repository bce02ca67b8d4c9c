//! The determinism contract in one place: every random stream of a run derives from the run's
//! seed (or, for the traffic, the scenario's) by a fixed purpose constant, and from nothing else —
//! not the point of a study, the thread, the shard or the clock. Two points of a study therefore
//! see the same noise draws for the same seed, and their comparison is paired.
//!
//! Each derivation XORs the seed with a constant naming its purpose (ASCII, e.g. `"drop"`) and,
//! for per-UAV streams, the UAV index times an odd 64-bit constant (the golden-ratio increment of
//! SplitMix64), so streams of different UAVs and purposes never coincide.

use rand::SeedableRng;
use rand::rngs::StdRng;

/// The odd constant per-UAV streams multiply the UAV index by (⌊2⁶⁴/φ⌋).
const PER_UAV: u64 = 0x9E37_79B9_7F4A_7C15;
/// The analytic loop's gap draws use a second odd constant, so they never meet a noise stream.
const PER_UAV_GAPS: u64 = 0xBF58_476D_1CE4_E5B9;
/// `"gaps"`.
const GAPS: u64 = 0x6761_7073;
/// `"drop"`.
const DROPS: u64 = 0x6472_6f70;
/// `"traf"`.
const TRAFFIC: u64 = 0x7472_6166;
/// `"sensor"`.
const SENSOR: u64 = 0x7365_6e73_6f72;
/// The exploration streams of Q-learners.
const EXPLORATION: u64 = 0xE4F1_0000_0000_0000;

/// The random streams of one run, derived from its seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Streams {
    seed: u64,
}

impl Streams {
    /// The streams of a run with `seed`.
    pub fn new(seed: u64) -> Self {
        Self { seed }
    }

    /// The run's seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// UAV `uav`'s measurement noise: geolocation, pixel and attitude draws, one set per step
    /// whether used or not, shared by every copy of that UAV.
    pub fn uav_noise(&self, uav: usize) -> StdRng {
        StdRng::seed_from_u64(self.seed ^ (uav as u64).wrapping_mul(PER_UAV))
    }

    /// The analytic loop's random gaps of team UAV `uav` (`team_gap_share`).
    pub fn uav_gaps(&self, uav: usize) -> StdRng {
        StdRng::seed_from_u64(self.seed ^ GAPS ^ (uav as u64).wrapping_mul(PER_UAV_GAPS))
    }

    /// A team's message drops, one stream for every team of the run.
    pub fn message_drops(&self) -> StdRng {
        StdRng::seed_from_u64(self.seed ^ DROPS)
    }

    /// The seed of UAV `uav`'s Q-learning exploration (the learner keeps its own generator).
    pub fn exploration_seed(&self, uav: usize) -> u64 {
        self.seed ^ EXPLORATION ^ (uav as u64).wrapping_mul(PER_UAV)
    }

    /// The seed of the renderer's sensor noise.
    pub fn sensor_noise_seed(&self) -> u64 {
        self.seed ^ SENSOR
    }

    /// The distractors' starts and speeds, drawn once when a scenario is loaded from
    /// `traffic_seed` (the `[distractors]` seed, else the scenario file's `seed`): a run's own
    /// seed does not move the traffic.
    pub fn traffic(traffic_seed: u64) -> StdRng {
        StdRng::seed_from_u64(traffic_seed ^ TRAFFIC)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn the_purpose_constants_spell_their_purpose() {
        assert_eq!(GAPS.to_be_bytes()[4..], *b"gaps");
        assert_eq!(DROPS.to_be_bytes()[4..], *b"drop");
        assert_eq!(TRAFFIC.to_be_bytes()[4..], *b"traf");
        assert_eq!(SENSOR.to_be_bytes()[2..], *b"sensor");
    }

    #[test]
    fn streams_depend_on_the_seed_and_purpose_alone() {
        let a = Streams::new(7);
        let draw = |mut r: StdRng| r.random::<u64>();
        assert_eq!(draw(a.uav_noise(1)), draw(Streams::new(7).uav_noise(1)));
        let all = [
            draw(a.uav_noise(0)),
            draw(a.uav_noise(1)),
            draw(a.uav_gaps(0)),
            draw(a.uav_gaps(1)),
            draw(a.message_drops()),
            draw(Streams::traffic(7)),
            draw(Streams::new(8).uav_noise(0)),
        ];
        let distinct: std::collections::HashSet<_> = all.iter().collect();
        assert_eq!(distinct.len(), all.len());
        assert_ne!(a.exploration_seed(0), a.exploration_seed(1));
    }
}
