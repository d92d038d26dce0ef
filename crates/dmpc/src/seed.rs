//! Every seed a run derives from its one scenario seed, in one place.
//!
//! Each derivation is a SplitMix64 mix of the run's seed with the indices that make a draw
//! distinct (robot, step, plant); two solvers mixing the same indices differently draw
//! independent streams. Changing a derivation changes every seeded result.

use crate::messages::RobotId;

/// SplitMix64's finaliser (Steele, Lea & Flood 2014): a bijective 64-bit mix.
#[inline]
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of robot `id`'s PSO solve at `step` in a run seeded with `seed`.
pub fn pso_solve_seed(seed: u64, id: RobotId, step: u64) -> u64 {
    splitmix64(splitmix64(splitmix64(seed ^ 0x5053_4F5F_444D_5043) ^ u64::from(id)) ^ step)
}

/// The seed of robot `id`'s SQP random start at `step` in a run seeded with `seed`.
pub fn sqp_solve_seed(seed: u64, id: RobotId, step: u64) -> u64 {
    splitmix64(seed ^ splitmix64(u64::from(id) ^ splitmix64(step)))
}

/// The seed of the plant (disturbances, uncertainty) of the robot at `index` in the scenario.
pub fn plant_seed(seed: u64, index: usize) -> u64 {
    splitmix64(seed ^ splitmix64(index as u64))
}

/// The draw deciding the fate of the message of `step` from the robot at index `sender` to the
/// one at index `receiver` (loss, then jitter from its mix), in a run seeded with `seed`.
pub fn network_draw(seed: u64, step: u64, sender: usize, receiver: usize) -> u64 {
    splitmix64(
        splitmix64(splitmix64(seed ^ 0x4E45_5457_4F52_4B00) ^ step)
            ^ ((sender as u64) << 32 | receiver as u64),
    )
}

/// The draw of the sensing error of the robot at `index` at `step`, in a run seeded with `seed`.
pub fn sensing_draw(seed: u64, step: u64, index: usize) -> u64 {
    splitmix64(splitmix64(splitmix64(seed ^ 0x5345_4E53_494E_4700) ^ step) ^ index as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_the_reference_stream() {
        // The first outputs of the reference SplitMix64 generator seeded with 0 are
        // splitmix64(k · golden gamma) for k = 0, 1, 2: 0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, ...
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(0x9E37_79B9_7F4A_7C15), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn derivations_differ_by_robot_and_step() {
        assert_ne!(pso_solve_seed(1, 1, 0), pso_solve_seed(1, 2, 0));
        assert_ne!(pso_solve_seed(1, 1, 0), pso_solve_seed(1, 1, 1));
        assert_ne!(pso_solve_seed(1, 1, 0), sqp_solve_seed(1, 1, 0));
    }
}
