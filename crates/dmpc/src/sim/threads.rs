//! The number of worker threads a run or a comparison uses. Results never depend on it: every
//! random draw is seeded per (seed, robot, step), and agents only read the previous step's data.

use crate::sim::error::SimError;

/// Most worker threads a caller may ask for.
pub const MAX_THREADS: usize = 1024;

/// Runs `work` on a pool of `threads` workers, or on rayon's global pool (every core, or
/// `RAYON_NUM_THREADS`) when `None`.
///
/// ## Errors
/// [`SimError::Threads`] for a count outside `1..=MAX_THREADS` or a pool the system refuses.
pub fn with_threads<T: Send>(
    threads: Option<usize>,
    work: impl FnOnce() -> T + Send,
) -> Result<T, SimError> {
    let Some(n) = threads else {
        return Ok(work());
    };
    if !(1..=MAX_THREADS).contains(&n) {
        return Err(SimError::Threads(format!(
            "threads = {n}: expected 1 to {MAX_THREADS} worker threads"
        )));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map_err(|e| SimError::Threads(format!("cannot start {n} worker threads: {e}")))?;
    Ok(pool.install(work))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_on_the_asked_number_of_threads() {
        for n in [1, 3] {
            assert_eq!(
                with_threads(Some(n), rayon::current_num_threads).unwrap(),
                n
            );
        }
    }

    #[test]
    fn rejects_zero_and_absurd_counts_naming_threads() {
        for n in [0, MAX_THREADS + 1, usize::MAX] {
            let e = with_threads(Some(n), || ()).unwrap_err().to_string();
            assert!(e.starts_with("threads"), "{e}");
        }
    }
}
